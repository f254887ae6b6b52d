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
    except (ValueError, FileNotFoundError) as exc:
        print(f"noisepaint {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"noisepaint {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
