#!/bin/bash
# A real window check of `noisepaint view` (manual; not part of the tests): starts Xvfb, opens
# the viewer on a bundled mesh, orbits the left view with the mouse, presses p, and writes
# viewer-before.xwd / viewer-after.xwd; fails unless the preview (right half) followed the new view.
#   tools/check_viewer_window.sh [MESH] [OUTDIR]
set -euo pipefail
MESH=${1:-capsule_uv}
OUT=${2:-.}
if ! command -v Xvfb >/dev/null || ! command -v xdotool >/dev/null || ! command -v xwd >/dev/null; then
  apt-get install -y -q xvfb xdotool x11-apps >/dev/null
fi
Xvfb :97 -screen 0 1400x760x24 >/dev/null 2>&1 &
XPID=$!
trap 'kill $XPID 2>/dev/null || true' EXIT
sleep 1
export DISPLAY=:97
noisepaint view "$MESH" >/dev/null 2>&1 &
VPID=$!
sleep 8
WID=$(xdotool search --name "PyVista" | head -1)
xwd -root -silent > "$OUT/viewer-before.xwd"
xdotool mousemove 300 380 mousedown 1 mousemove 420 330 mousemove 480 300 mouseup 1
sleep 1
xdotool key --window "$WID" p
sleep 5
xwd -root -silent > "$OUT/viewer-after.xwd"
kill $VPID
python - "$OUT" <<'PY'
import struct, sys
from pathlib import Path
import numpy as np
out = Path(sys.argv[1])
halves = []
for name in ("viewer-before", "viewer-after"):
    raw = (out / f"{name}.xwd").read_bytes()
    h = struct.unpack(">25I", raw[:100])
    size, width, height, bpl, ncolors = h[0], h[4], h[5], h[12], h[19]
    px = np.frombuffer(raw[size + 12 * ncolors: size + 12 * ncolors + bpl * height], ">u4" if h[7] else "<u4")
    px = px.reshape(height, bpl // 4)[:, :width]
    halves.append((px[:, : width // 2], px[:, width // 2:]))  # the viewer fills the 1400-pixel screen
left_moved = (halves[0][0] != halves[1][0]).mean()
right_changed = (halves[0][1] != halves[1][1]).mean()
print(f"left view changed in {left_moved:.0%} of its pixels, the preview in {right_changed:.0%}")
print(f"screens: {out}/viewer-before.xwd, {out}/viewer-after.xwd (view with xwud -in FILE)")
sys.exit(0 if right_changed > 0.05 else 1)
PY
