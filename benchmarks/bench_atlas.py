"""Atlas modes: xatlas's charts against projection charts, time and texture used, in one run.

    python benchmarks/bench_atlas.py                       # shared meshes, 278k and 1.3M faces
    python benchmarks/bench_atlas.py --quality-limit 300000 --resolution 2048

For ../shared/meshes (spot, fandisk, the Stanford bunny) when present, the bunny subdivided once
(278k faces) and a jittered icosphere of 1.3M faces (radius noise 1e-4, as a clean scan): the
atlas `with_atlas(mode=...)` makes at --resolution, without a cache, whole (worker start, file
exchange and checks included). Prints per mesh and mode the seconds, the charts, the share of the
square inside charts ("used") and fast's speed-up over quality. Quality is skipped above
--quality-limit faces (xatlas takes about 0.27 ms a face), and says what it would take.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def meshes():
    import trimesh

    import noisepaint as nzp

    out = []
    for name in ("spot.obj", "fandisk.obj", "stanford-bunny.obj"):
        if (SHARED / name).is_file():
            out.append((name[:-4], nzp.load_surface(SHARED / name)))
    if (SHARED / "stanford-bunny.obj").is_file():
        bunny = trimesh.load(SHARED / "stanford-bunny.obj", process=False).subdivide()
        out.append(("bunny x4", nzp.Surface(bunny.vertices, bunny.faces, name="bunny x4")))
    sphere = trimesh.creation.icosphere(subdivisions=8)
    rng = np.random.default_rng(0)
    V = sphere.vertices * (1 + 1e-4 * rng.standard_normal((len(sphere.vertices), 1)))
    out.append(("sphere 1.3M", nzp.Surface(V, sphere.faces, name="sphere")))
    return out


def timed(surface, resolution, mode):
    t = time.perf_counter()
    a = surface.with_atlas(resolution=resolution, mode=mode, cache=False)
    return time.perf_counter() - t, a.atlas_info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--resolution", type=int, default=2048)
    ap.add_argument("--quality-limit", type=int, default=300_000, help="largest mesh xatlas's charts are timed on")
    args = ap.parse_args()
    os.environ["NOISEPAINT_CACHE"] = tempfile.mkdtemp(prefix="npbench-atlas-")
    from noisepaint.atlas import expected_seconds

    print(f"{'mesh':12s} {'faces':>8s} {'mode':8s} {'s':>7s} {'charts':>7s} {'used':>5s} {'speed-up':>8s}")
    for name, s in meshes():
        s.face_pairs, s.face_normals  # geometry both modes share, outside the timing
        quality = None
        if len(s.faces) <= args.quality_limit:
            quality, info = timed(s, args.resolution, "quality")
            print(f"{name:12s} {len(s.faces):8d} {'quality':8s} {quality:7.2f} {info['charts']:7d} "
                  f"{100 * info['utilization']:4.0f}%")
        else:
            print(f"{name:12s} {len(s.faces):8d} {'quality':8s} skipped (expected about "
                  f"{expected_seconds(len(s.faces)):.0f} s)")
        fast, info = timed(s, args.resolution, "fast")
        ratio = f"{quality / fast:7.1f}x" if quality else ""
        print(f"{name:12s} {len(s.faces):8d} {'fast':8s} {fast:7.2f} {info['charts']:7d} "
              f"{100 * info['utilization']:4.0f}% {ratio:>8s}", flush=True)


if __name__ == "__main__":
    main()
