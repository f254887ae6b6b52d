"""Bake throughput: texels/s for 2048² bakes, against the paper's algorithm in the same run.

    python benchmarks/bench_bake.py [--size 2048] [--repeat 4] [--big 8192] [--no-big]

For a bundled mesh (straw_hat, xatlas atlas) and ../shared/meshes/spot.obj when present: surface,
solid and uv bakes of one isotropic and one aligned Gabor layer (24 cycles per bounding-box
diagonal, 1 octave), filtered and unfiltered. Prints

  s         the bake's wall time (rasterisation, texel attributes, noise, padding; no file)
  Mtex/s    texels of the whole texture per second (what "a 2048² bake in N s" means)
  vs base   the time the straightforward implementation of Lagae et al. 2009 (compiled into the
            same module; Poisson process, 64 impulses per kernel, 3^d cells; 3D for solid and
            surface, 2D for uv) needs for the same covered texels — timed on a sample of them in
            this run and scaled — divided by the whole bake's time

and, unless --no-big, the peak memory of an 8192² filtered surface bake written to EXR (in a
fresh process: its VmHWM, and the same process's peak before baking).
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import noisepaint as nzp
from noisepaint import _verify

SPOT = Path(__file__).resolve().parents[2] / "shared" / "meshes" / "spot.obj"


def best(fn, repeat):
    out, t_best = None, float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return out, t_best


def baseline_rate(surface, size, domain, layer, n=60_000):
    """Samples/s of the reference algorithm at covered texels of this bake."""
    tex = nzp.samples.texels(surface, size, size)
    pick = np.random.default_rng(0).choice(len(tex), size=min(n, len(tex)), replace=False)
    pts = tex.samples.uvs[pick] if domain == "uv" else tex.samples.positions[pick]
    pts = np.ascontiguousarray(pts)
    t = time.perf_counter()
    _verify.lagae2009(pts, layer.frequency, layer.bandwidth, 0.0, layer.isotropy >= 1.0, 64.0, 0, threads=1)
    return len(pick) / (time.perf_counter() - t), len(tex)


BIG = """
import resource, sys, time
import noisepaint as nzp
from noisepaint import texio
def peak_mb():
    for line in open('/proc/self/status'):
        if line.startswith('VmHWM:'):
            return int(line.split()[1]) / 1024
surface = nzp.load_surface(sys.argv[1])
if not surface.has_uvs:
    surface = surface.with_atlas(resolution=int(sys.argv[2]))
layers = nzp.Layers.single(frequency=24.0, isotropy=1.0, units='diagonal')
before = peak_mb()
t = time.perf_counter()
r = nzp.bake(surface, layers, size=int(sys.argv[2]))
texio.write_data(sys.argv[3], r)
print(f'{time.perf_counter() - t:.1f} {before:.0f} {peak_mb():.0f}')
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--repeat", type=int, default=4, help="runs per bake, best kept (default 4; the machine is shared and noisy)")
    ap.add_argument("--big", type=int, default=8192)
    ap.add_argument("--no-big", action="store_true")
    args = ap.parse_args()
    print(f"# noisepaint bench_bake  {args.size}^2  ({platform.machine()}, {os.cpu_count()} cores)")
    meshes = [("straw_hat", nzp.data.bundled_mesh("straw_hat"))]
    if SPOT.is_file():
        meshes.append(("spot", SPOT))
    print(f"{'mesh':10s} {'domain':8s} {'iso':>3s} {'mode':11s} {'covered':>8s} {'s':>7s} {'Mtex/s':>7s} "
          f"{'base':>8s} {'vs base':>8s}")
    for name, path in meshes:
        surface = nzp.load_surface(path)
        if not surface.has_uvs:
            surface = surface.with_atlas(resolution=args.size)
        diag = float(np.linalg.norm(np.ptp(surface.vertices, axis=0)))
        for domain in ("surface", "solid", "uv"):
            for iso in (1.0, 0.0):
                layers = nzp.Layers.single(frequency=24.0, isotropy=iso, units="diagonal")
                layer = layers.resolve(diag).layers[0]
                base, covered = baseline_rate(surface, args.size, domain, layer)
                for filtered in (False, True):
                    nzp.bake(surface, layers, size=256, domain=domain, filtered=filtered)  # warm caches
                    _, t = best(lambda: nzp.bake(surface, layers, size=args.size, domain=domain,
                                                 filtered=filtered), args.repeat)
                    texels = args.size * args.size
                    print(f"{name:10s} {domain:8s} {int(iso):3d} {'filtered' if filtered else 'unfiltered':11s} "
                          f"{covered / texels:8.0%} {t:7.2f} {texels / t / 1e6:7.2f} {base / 1e6:7.3f}M "
                          f"{covered / base / t:8.1f}", flush=True)
    if not args.no_big:
        import tempfile

        path = SPOT if SPOT.is_file() else nzp.data.bundled_mesh("straw_hat")
        with tempfile.TemporaryDirectory() as tmp:
            out = subprocess.run([sys.executable, "-c", BIG, str(path), str(args.big), str(Path(tmp) / "big.exr")],
                                 capture_output=True, text=True, check=True).stdout.split()
        print(f"# {args.big}^2 filtered surface bake of {Path(path).name} + EXR: {out[0]} s, peak memory "
              f"{out[2]} MB (process before the bake: {out[1]} MB)")


if __name__ == "__main__":
    main()
