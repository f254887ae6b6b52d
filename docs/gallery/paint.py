"""The paint window as the README shows it: the straw hat with the 'brushed' preset, its stripes
combed around the crown and painted out of a band of it (the isotropic undertone shows there),
the brush ring under the mouse. Writes docs/images/paint.png; needs a display (xvfb-run works).

    xvfb-run -s "-screen 0 1600x1000x24" python docs/gallery/paint.py
"""
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image
from PySide6 import QtWidgets

HERE = Path(__file__).resolve().parent
app = QtWidgets.QApplication([])
from noisepaint.data import mesh_path  # noqa: E402 (Qt's application first)
from noisepaint.noise.layers import Layers  # noqa: E402
from noisepaint.paint.window import PaintWindow  # noqa: E402

w = PaintWindow(None, size=1024)
w.dialogs = False
w.resize(1300, 760)
w.show()
w.open_mesh(mesh_path("straw_hat"), Layers.preset("brushed"))
w.wait(600)
view = w.view
cam = view.camera
cam.Zoom(1.25)
w.draw()
app.processEvents()
W, H = view.width(), view.height()


def stroke(mode, layer, pts, radius):
    """A stroke through widget points `pts` on layer `layer`."""
    w.set_brush(mode=mode, radius=radius, strength=1.0)
    w.layer_list.setCurrentRow(layer)
    hits = [h for h in (w.pick(x, y) for x, y in pts) if h is not None]
    w.begin_stroke(hits[0])
    for h in hits[1:]:
        w.continue_stroke(h)
    w.end_stroke()
    w.wait(600)


# comb the stripes around the crown
pts = [(W * (0.3 + 0.4 * t), H * (0.40 + 0.05 * np.sin(np.pi * t))) for t in np.linspace(0, 1, 30)]
stroke("comb", 0, pts, 0.1)
# paint the fine stripes out of a band of the crown
pts = [(W * (0.15 + 0.7 * t), H * 0.68) for t in np.linspace(0, 1, 40)]
stroke("erase", 0, pts, 0.7)
w.set_brush(mode="mask", radius=0.6)
w.layer_list.setCurrentRow(0)
w._move_ring(w.pick(W * 0.62, H * 0.35))
w.draw()
app.processEvents()
time.sleep(0.5)
app.processEvents()
raw = HERE / "paint-raw.png"
app.primaryScreen().grabWindow(w.winId()).save(str(raw))
out = HERE.parent / "images" / "paint.png"
Image.open(raw).convert("RGB").resize((1040, 608), Image.LANCZOS).save(out, optimize=True)
raw.unlink()
print(f"wrote {out}", *w.errors, sep="\n")
w.dirty = False
w.close()
