"""Preview speed: rays/s and seconds per frame for each mode, and the error each buys.

    python benchmarks/bench_preview.py [--width 1024 --height 768] [--spp 16] [--repeat 4]

On the bundled straw hat and on ../shared/meshes/stanford-bunny.obj when present, each framed by
the default camera, one isotropic Gabor layer in the surface domain (24 cycles per bounding-box
diagonal): filtered (1 ray per pixel), unfiltered (1 ray), reference with --spp rays per pixel;
then the default preset (granite, three layers) filtered, as `noisepaint preview` renders it.
Prints the frame time, primary rays/s (pixels x rays per pixel, silhouette rays not counted), the
filtered frame's speed-up over the reference, and — at a quarter of the resolution, against
a converged estimate (two 256-sample references, their Monte Carlo variance removed) — each
mode's RMS error over the reference's standard deviation.
"""
from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import noisepaint as nzp

BUNNY = Path(__file__).resolve().parents[2] / "shared" / "meshes" / "stanford-bunny.obj"


def timed(fn, repeat):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best


def errors(surface, layers, camera, spp):
    a = nzp.preview(surface, layers, camera, mode="reference", spp=256, seed=1)
    b = nzp.preview(surface, layers, camera, mode="reference", spp=256, seed=2)
    inside = (a.coverage > 0.999) & (b.coverage > 0.999)
    ra, rb = a.noise[inside].astype(float), b.noise[inside].astype(float)
    ref, mc, sd = 0.5 * (ra + rb), np.mean((ra - rb) ** 2) / 4, (0.5 * (ra + rb)).std()
    out = {}
    for name, kw in (("filtered", {}), ("unfiltered", {}), ("reference", {"spp": spp, "seed": 3})):
        r = nzp.preview(surface, layers, camera, mode=name, **kw)
        out[name] = np.sqrt(max(np.mean((r.noise[inside] - ref) ** 2) - mc, 0)) / sd
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--width", type=int, default=1024)
    ap.add_argument("--height", type=int, default=768)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=4, help="runs per mode, best kept (default 4; the machine is shared and noisy)")
    args = ap.parse_args()
    print(f"# noisepaint bench_preview  {args.width}x{args.height}, reference {args.spp} spp  "
          f"({platform.machine()}, {os.cpu_count()} cores)")
    meshes = [("straw_hat", nzp.data.bundled_mesh("straw_hat"))]
    if BUNNY.is_file():
        meshes.append(("bunny", BUNNY))
    layers = nzp.Layers.single(frequency=24.0, isotropy=1.0, units="diagonal")
    granite = nzp.Layers.preset("granite")
    print(f"{'mesh':10s} {'mode':11s} {'coverage':>8s} {'s/frame':>8s} {'Mrays/s':>8s} {'speed-up':>9s} {'rms err':>8s}")
    for name, path in meshes:
        surface = nzp.load_surface(path)
        cam = nzp.Camera.framing(surface, args.width, args.height)
        small = nzp.Camera.framing(surface, args.width // 4, args.height // 4)
        nzp.preview(surface, layers, small)  # BVH, normals, warm caches
        err = errors(surface, layers, small, args.spp)
        times = {}
        for mode in ("filtered", "unfiltered", "reference"):
            r, t = timed(lambda: nzp.preview(surface, layers, cam, mode=mode, spp=args.spp), args.repeat)
            times[mode] = t
            rays = args.width * args.height * (args.spp if mode == "reference" else 1)
            speed = f"{times['reference'] / times['filtered']:8.1f}x" if mode == "reference" else ""
            print(f"{name:10s} {mode:11s} {r.coverage.mean():8.0%} {t:8.2f} {rays / t / 1e6:8.2f} {speed:>9s} "
                  f"{err[mode]:8.3f}", flush=True)
        # what `noisepaint preview` renders by default: the granite preset, three layers
        r, t = timed(lambda: nzp.preview(surface, granite, cam), args.repeat)
        print(f"{name:10s} {'granite':11s} {r.coverage.mean():8.0%} {t:8.2f} {args.width * args.height / t / 1e6:8.2f}",
              flush=True)


if __name__ == "__main__":
    main()
