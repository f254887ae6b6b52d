"""Start-up and whole-command times: what a user waits for, beside what the work itself takes.

    python benchmarks/bench_startup.py [--repeat 5] [--size 1024]

Prints the best of --repeat runs of

  python -c pass                 the interpreter alone on this machine (site hooks included)
  import noisepaint              and which heavy modules it pulled in (none should be listed)
  noisepaint --help              the command line's start (the console script's import and parser)
  load the bunny                 load_surface on ../shared/meshes/stanford-bunny.obj (69,451 faces;
                                 the bundled straw hat without it): in a fresh process, and in
                                 this one once warm
  noisepaint preview / bake      the whole command on that mesh (1024 x 768 filtered preview;
                                 a --size bake to EXR + PNG, its atlas cached beforehand) beside
                                 nzp.preview / nzp.bake in this process, warm, without files
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BUNNY = Path(__file__).resolve().parents[2] / "shared" / "meshes" / "stanford-bunny.obj"
HEAVY = ("numpy", "scipy", "scipy.stats", "matplotlib", "trimesh", "pyvista", "noisepaint._core")


def best_process(args, repeat, cwd=None) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True, cwd=cwd)
        best = min(best, time.perf_counter() - t)
    return best


def best_call(fn, repeat) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure, best kept (default 5)")
    ap.add_argument("--size", type=int, default=1024, help="texels per side of the bake (default 1024)")
    args = ap.parse_args()
    py = sys.executable
    mesh = BUNNY if BUNNY.is_file() else None
    import noisepaint as nzp

    mesh = mesh or nzp.data.bundled_mesh("straw_hat")
    print(f"# noisepaint bench_startup  {mesh.name}  ({os.cpu_count()} cores, best of {args.repeat})")
    rows = [("python -c pass", best_process([py, "-c", "pass"], args.repeat))]
    probe = f"import sys, noisepaint; print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    pulled = subprocess.run([py, "-c", probe], check=True, capture_output=True, text=True).stdout.strip()
    rows.append(("import noisepaint", best_process([py, "-c", "import noisepaint"], args.repeat)))
    rows.append(("noisepaint --help",
                 best_process([py, "-c", "import sys; from noisepaint.cli import main; sys.exit(main(['--help']))"],
                              args.repeat)))
    load = f"import noisepaint as nzp; nzp.load_surface({str(mesh)!r})"
    rows.append((f"load {mesh.name} (process)", best_process([py, "-c", load], args.repeat)))
    surface = nzp.load_surface(mesh)
    rows.append((f"load {mesh.name} (warm)", best_call(lambda: nzp.load_surface(mesh), args.repeat)))
    for label, value in rows:
        print(f"{label:34s} {value:7.3f} s")
    print(f"  import noisepaint pulled in: {pulled or 'none of ' + ', '.join(HEAVY)}")

    layers = nzp.Layers.preset("granite")
    camera = nzp.Camera.framing(surface, 1024, 768)
    atlas = surface if surface.has_uvs else surface.with_atlas(resolution=args.size)  # cached for the CLI too
    nzp.preview(surface, layers, camera)
    nzp.bake(atlas, layers, size=args.size)
    with tempfile.TemporaryDirectory() as tmp:
        cli = [py, "-c", "import sys; from noisepaint.cli import main; sys.exit(main(sys.argv[1:]))"]
        commands = {
            "preview": (cli + ["preview", str(mesh), "-o", "p.png", "-q"],
                        lambda: nzp.preview(nzp.load_surface(mesh), layers, camera)),
            "bake": (cli + ["bake", str(mesh), "--size", str(args.size), "-o", "b.exr", "-o", "b.png", "-q"],
                     lambda: nzp.bake(atlas, layers, size=args.size, variance=True)),
        }
        print(f"{'command':34s} {'process':>9s} {'in process':>11s}")
        for name, (argv, fn) in commands.items():
            whole = best_process(argv, args.repeat, cwd=tmp)
            inside = best_call(fn, args.repeat)
            print(f"noisepaint {name:23s} {whole:7.3f} s {inside:9.3f} s")


if __name__ == "__main__":
    main()
