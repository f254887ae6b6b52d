"""The `noisepaint` command."""
from __future__ import annotations

import argparse
import sys

from . import __version__


def _demo(args):
    from .demo import run_demo

    out = run_demo(args.output, mesh=args.mesh, frequency=args.frequency, bandwidth=args.bandwidth,
                   seed=args.seed, size=args.size, progress=not args.quiet)
    print(f"wrote {out}")


def _meshes(args):
    from .data import bundled_meshes

    for name, path in bundled_meshes().items():
        print(f"{name:14s} {path}")


def _inspect(args):
    import warnings

    import numpy as np

    from .data import mesh_path
    from .surface import SurfaceWarning, load_surface

    path = mesh_path(args.mesh)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SurfaceWarning)
        surface = load_surface(path)
    print(f"{path}")
    print(f"  {surface.report}")
    for w in caught:
        print(f"  warning: {w.message}")
    lo, hi = surface.vertices.min(axis=0), surface.vertices.max(axis=0)
    print(f"  bounds {np.round(lo, 4).tolist()} .. {np.round(hi, 4).tolist()}, area {surface.area:.6g}")
    if args.atlas:
        surface.ensure_uvs(resolution=args.resolution, force=surface.has_uvs, progress=not args.quiet)
        info = surface.atlas_info
        took = "from the cache" if info["cached"] else f"{info['seconds']:.1f} s"
        print(f"  atlas: {info['charts']} charts in {info['atlases']} atlas(es), utilisation "
              f"{100 * info['utilization']:.0f} %, {took}")
        for line in info["attempts"]:
            print(f"    {line}")
    if surface.has_uvs:
        d = surface.uv_distortion()
        area, angle = d["area"], d["angle"]
        tiles = np.unique(surface.uv_tiles)
        print(f"  uvs: {len(surface.uvs)} coordinates, UDIM tiles {tiles.tolist()}, "
              f"{int(d['mirrored'].sum())} mirrored faces, {int(np.isnan(area).sum())} faces without uv area")
        print(f"  uv distortion: area ratio 5/50/95 % {np.nanpercentile(area, [5, 50, 95]).round(3).tolist()}, "
              f"angle (sigma max/min) 50/95 % {np.nanpercentile(angle, [50, 95]).round(3).tolist()}")
    else:
        print("  uvs: none (add --atlas to make an xatlas atlas)")


def build_parser():
    parser = argparse.ArgumentParser(
        prog="noisepaint",
        description="Mesh texturing with procedural noise: Gabor noise on surfaces with exact analytic "
                    "anisotropic filtering.",
        epilog="Run `noisepaint COMMAND --help` for a command's options.")
    parser.add_argument("--version", action="version", version=f"noisepaint {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = sub.add_parser(
        "demo", help="render solid vs surface noise on a bundled mesh, with 2D swatches and a spectrum",
        description="Render one picture: a mesh with isotropic solid noise, isotropic surface noise and "
                    "surface noise along a direction field, plus 2D swatches and their measured power "
                    "spectrum against the analytic one. Vertex colours are filtered analytically.")
    demo.add_argument("-o", "--output", default="noisepaint-demo.png", help="PNG to write (default: %(default)s)")
    demo.add_argument("--mesh", default="straw_hat",
                      help="a bundled mesh name (see `noisepaint meshes`) or a mesh file (default: %(default)s)")
    demo.add_argument("--frequency", type=float, default=9.0,
                      help="cycles per world unit on the mesh (default: %(default)s)")
    demo.add_argument("--bandwidth", type=float, default=1.0, help="octaves (default: %(default)s)")
    demo.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    demo.add_argument("--size", type=int, default=480, help="pixels per rendered view (default: %(default)s)")
    demo.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(func=_demo)

    inspect = sub.add_parser(
        "inspect", help="load a mesh and report what validation finds, its uvs and their distortion",
        description="Load a mesh (OBJ, PLY, STL, OFF, GLB/glTF) as noisepaint does and print its report: "
                    "components, boundary and non-manifold edges, dropped zero-area faces, welded "
                    "positions; its uvs (UDIM tiles, mirrored faces) and their area and angle distortion. "
                    "With --atlas, make an xatlas atlas (in a worker process, cached).")
    inspect.add_argument("mesh", help="a mesh file, or a bundled mesh name (see `noisepaint meshes`)")
    inspect.add_argument("--atlas", action="store_true",
                         help="compute an xatlas atlas (replacing the file's uvs for this report)")
    inspect.add_argument("--resolution", type=int, default=2048,
                         help="atlas resolution in texels the charts are packed for (default: %(default)s)")
    inspect.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    inspect.set_defaults(func=_inspect)

    meshes = sub.add_parser("meshes", help="list the bundled meshes")
    meshes.set_defaults(func=_meshes)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        args.func(args)
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f"noisepaint {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"noisepaint {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
