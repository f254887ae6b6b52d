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
    from .meshio import load_surface
    from .surface import SurfaceWarning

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
        surface = surface.with_atlas(resolution=args.resolution, progress=not args.quiet)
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


def _layers_from_args(args):
    from .noise.layers import Layers

    single = {k: getattr(args, k) for k in ("frequency", "bandwidth", "isotropy", "orientation", "seed")
              if getattr(args, k) is not None}
    if (args.preset or args.layers) and single:
        raise ValueError(f"--{'preset' if args.preset else 'layers'} describes the layers already; drop "
                         + ", ".join("--" + k for k in single))
    if args.layers:
        return Layers.load(args.layers)
    if args.preset:
        return Layers.preset(args.preset)
    if not single:
        return Layers.preset("granite")
    if "frequency" in single:
        return Layers.single(**single)
    return Layers.single(frequency=24.0, units="diagonal", **single)


def _direction_of(text):
    if text is None or text == "curvature":
        return text
    try:
        axis = tuple(float(x) for x in text.split(","))
    except ValueError:
        axis = ()
    if len(axis) != 3:
        raise ValueError(f"--direction must be 'curvature' or an axis 'x,y,z', got {text!r}")
    return axis


def _field_of(direction, surface):
    """--direction as parsed by _direction_of, made a field on `surface` where it names one."""
    if direction == "curvature":
        from .fields import curvature_directions

        return curvature_directions(surface)
    return direction


def _check_folders(*targets):
    """Fail before any work if an output's folder is missing: (path or None, option) pairs."""
    from pathlib import Path

    for target, what in targets:
        if target is None:
            continue
        folder = Path(target).parent
        if str(folder) and not folder.is_dir():
            raise FileNotFoundError(f"{what} {target}: folder {folder} does not exist")


def _bake(args):
    import time
    from pathlib import Path

    from . import colormaps, meshio, texio
    from .baking import bake, normal_map
    from .data import mesh_path

    outputs = [Path(p) for p in (args.output or ["noisepaint-bake.exr", "noisepaint-bake.png"])]
    for out in outputs:
        if out.suffix.lower() not in texio.DATA_EXTS + texio.COLOR_EXTS:
            raise ValueError(f"-o {out}: the extension picks the output: {', '.join(texio.DATA_EXTS)} for raw noise, "
                             f"{', '.join(texio.COLOR_EXTS)} for a colour-mapped image")
        if out.suffix.lower() == ".tx" and not args.mipmaps:
            raise ValueError(f"-o {out}: a .tx texture is mip-mapped: add --mipmaps (or write .exr)")
    _check_folders((args.normal_map, "--normal-map"), (args.mesh_out, "--mesh-out"), *((o, "-o") for o in outputs))
    if args.mesh_out and Path(args.mesh_out).suffix.lower() not in meshio.MESH_EXTS:
        raise ValueError(f"--mesh-out {args.mesh_out}: must end in .glb or .obj")
    if args.normal_map and Path(args.normal_map).suffix.lower() not in texio.COLOR_EXTS:
        raise ValueError(f"--normal-map {args.normal_map}: must end in .png, .tif or .tiff")
    layers = _layers_from_args(args)
    direction = _direction_of(args.direction)
    colormaps.apply([0.0], cmap=args.colormap)  # an unknown name fails before the bake, not after
    path = mesh_path(args.mesh)
    surface = meshio.load_surface(path)
    colour_out = [o for o in outputs if o.suffix.lower() in texio.COLOR_EXTS]
    start = time.perf_counter()
    if args.atlas or not surface.has_uvs:
        surface = surface.with_atlas(resolution=args.size, progress=not args.quiet)
    direction = _field_of(direction, surface)
    from .baking import udim_tiles

    tiles = udim_tiles(surface)
    if len(tiles) > 1 and args.mesh_out:
        raise ValueError(f"the uvs span UDIM tiles {tiles}: GLB and OBJ materials take one texture each; bake one "
                         "atlas (--atlas) for --mesh-out")
    results, normals = {}, {}
    for tile in tiles:
        results[tile] = bake(surface, layers, size=args.size, domain=args.domain, filtered=not args.no_filter,
                             aa=args.aa, padding=args.padding, mipmaps=args.mipmaps, directions=direction,
                             compensate=not args.no_compensation,
                             variance=bool(colour_out) or args.variance_channel, filter_width=args.filter_width,
                             threads=args.threads, udim=tile, progress=not args.quiet)
        if args.normal_map:
            normals[tile] = normal_map(results[tile], args.bump_strength, threads=args.threads)
    took = time.perf_counter() - start

    def tile_path(p, tile):
        """The file for one tile: <UDIM> in the name replaced, or .NNNN before the extension."""
        p = Path(p)
        if len(tiles) == 1 and "<UDIM>" not in p.name:
            return p
        name = p.name.replace("<UDIM>", str(tile)) if "<UDIM>" in p.name else f"{p.stem}.{tile}{p.suffix}"
        return p.with_name(name)

    # everything is computed: now the files, each written whole or not at all
    written = []
    for tile, result in results.items():
        for out in outputs:
            target = tile_path(out, tile)
            if out.suffix.lower() in texio.DATA_EXTS:
                texio.write_data(target, result, half=not args.float, variance=args.variance_channel)
            else:
                texio.write_color(target, result, args.colormap, bits=args.bits)
            written.append(target)
        if args.normal_map:
            written.append(texio.write_normal_map(tile_path(args.normal_map, tile), normals[tile], bits=args.bits))
    normal_path = tile_path(args.normal_map, tiles[0]) if args.normal_map else None
    result = results[tiles[0]]
    if args.mesh_out:
        mesh_out = Path(args.mesh_out)
        colour = next((o for o in colour_out if o.suffix.lower() == ".png"), None)
        if colour is None:
            colour = mesh_out.with_name(mesh_out.stem + "-color.png")
            texio.write_color(colour, result, args.colormap, bits=8)
            written.append(colour)
        meshio.write_mesh(mesh_out, surface, colour, normal_path)
        written.append(mesh_out)
        if mesh_out.suffix.lower() == ".obj":
            written.append(mesh_out.with_suffix(".mtl"))
    w, h = result.options["size"]
    freqs = ", ".join(f"{layer.frequency:.4g}" for layer in result.layers.layers)
    udims = f" x {len(tiles)} UDIM tiles" if len(tiles) > 1 else ""
    print(f"baked {path.name}: {w} x {h}{udims}, {args.domain} noise, "
          f"{'filtered' if not args.no_filter else 'unfiltered'}"
          f"{', %d mip levels' % len(result.levels) if args.mipmaps else ''}, frequencies {freqs} cycles/unit, "
          f"{took:.2f} s")
    for out in written:
        print(f"wrote {out}")


def _preview(args):
    import time
    from pathlib import Path

    from . import colormaps, texio
    from .data import mesh_path
    from .meshio import load_surface
    from .previews import preview
    from .raycast import Camera

    out = Path(args.output)
    if out.suffix.lower() not in texio.COLOR_EXTS:
        raise ValueError(f"-o {out}: a preview is a .png, .tif or .tiff image")
    _check_folders((out, "-o"), (args.exr, "--exr"))
    if args.exr and Path(args.exr).suffix.lower() != ".exr":
        raise ValueError(f"--exr {args.exr}: must end in .exr")
    layers = _layers_from_args(args)
    direction = _direction_of(args.direction)
    colormaps.apply([0.0], cmap=args.colormap)
    surface = load_surface(mesh_path(args.mesh))
    direction = _field_of(direction, surface)
    if args.domain == "uv" and not surface.has_uvs:
        surface = surface.with_atlas(progress=not args.quiet)
    camera = (Camera.parse(args.camera, args.width, args.height) if args.camera
              else Camera.framing(surface, args.width, args.height))
    start = time.perf_counter()
    result = preview(surface, layers, camera, mode=args.mode, spp=args.spp, domain=args.domain, directions=direction,
                     compensate=not args.no_compensation,
                     filter_width=args.filter_width, cmap=args.colormap, threads=args.threads,
                     progress=not args.quiet)
    took = time.perf_counter() - start
    texio.write_rgb(out, result.image)
    print(f"{args.mode} preview of {Path(args.mesh).name}: {args.width} x {args.height}, {args.domain} noise, "
          f"{took:.2f} s")
    print(f"wrote {out}")
    if args.exr:
        texio.write_channels(args.exr, {"noise": result.noise, "coverage": result.coverage,
                                        "footprint": result.footprint})
        print(f"wrote {args.exr}")


def _view(args):
    import os

    from .data import mesh_path
    from .meshio import load_surface
    from .viewer import show

    if not args.screenshot and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError("no display to open a window on (DISPLAY is not set): use --screenshot FILE, or "
                           "`noisepaint preview` for an image, or run under Xvfb (xvfb-run noisepaint view ...)")
    surface = load_surface(mesh_path(args.mesh))
    direction = _direction_of(args.direction)
    direction = _field_of(direction, surface)
    plotter = show(surface, _layers_from_args(args), off_screen=bool(args.screenshot), screenshot=args.screenshot,
                   directions=direction)
    if args.screenshot:
        plotter.close()
        print(f"wrote {args.screenshot}")


def _layer_arguments(parser):
    from .noise.presets import PRESETS

    group = parser.add_mutually_exclusive_group()
    group.add_argument("--preset", choices=sorted(PRESETS), help="a named layer stack")
    group.add_argument("--layers", metavar="FILE", help="a JSON layers file")
    parser.add_argument("--direction", default=None,
                        help="direction field for anisotropic surface noise: an axis 'x,y,z' (default 0,1,0) or "
                             "'curvature' (principal curvature lines)")
    single = parser.add_argument_group("a single Gabor layer")
    single.add_argument("--frequency", type=float, help="cycles per world unit (default: 24 per bounding-box diagonal)")
    single.add_argument("--bandwidth", type=float, help="octaves (default 1)")
    single.add_argument("--isotropy", type=float, help="0 aligned .. 1 isotropic (default 0)")
    single.add_argument("--orientation", type=float, help="radians from the direction field (default 0)")
    single.add_argument("--seed", type=int, help="random seed (default 0)")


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

    from .noise.presets import PRESETS

    bake = sub.add_parser(
        "bake", help="bake noise into uv textures: EXR, colour-mapped PNG/TIFF, normal map, GLB/OBJ",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Bake noise into the mesh's uv atlas (made with xatlas when the mesh has none). Every texel "
                    "touched by a triangle is evaluated at its surface point, filtered analytically by its own "
                    "footprint (the texel's Jacobian on the surface); empty texels are padded. The -o extension "
                    "picks the output: .exr raw noise (half float, channel 'noise'; linear data), .tx a tiled "
                    "mip-mapped texture (with --mipmaps), .png/.tif/.tiff the noise through --colormap, sRGB, "
                    "its colours filtered by the variance the texel filter removed.",
        epilog="layers: --preset NAME, --layers FILE (JSON), or one Gabor layer from --frequency/--bandwidth/"
               "--isotropy/--orientation/--seed; with none of them, the 'granite' preset.\npresets "
               "(frequencies in cycles per bounding-box diagonal):\n"
               + "\n".join(f"  {name:9s} {desc}" for name, (desc, _) in PRESETS.items())
               + "\nlayers file: {\"units\": \"world\"|\"diagonal\", \"layers\": [{\"frequency\": 8, "
                 "\"bandwidth\": 1, \"orientation\": 0, \"isotropy\": 0, \"seed\": 0, \"weight\": 1}, ...]}")
    bake.add_argument("mesh", nargs="?", default="straw_hat",
                      help="a mesh file, or a bundled mesh name (default: %(default)s)")
    bake.add_argument("-o", "--output", action="append", metavar="FILE",
                      help="an output image; repeat for several (default: noisepaint-bake.exr and "
                           "noisepaint-bake.png); uvs on several UDIM tiles give a file per tile: <UDIM> in the "
                           "name is replaced, or .1001 etc. goes before the extension")
    bake.add_argument("--size", type=int, default=2048, help="texels per side (default: %(default)s)")
    bake.add_argument("--atlas", action="store_true",
                      help="ignore the file's uvs and make an xatlas atlas (for meshes whose uvs overlap, "
                           "tile or spread over UDIM tiles)")
    bake.add_argument("--domain", choices=("surface", "solid", "uv"), default="surface",
                      help="surface: 2D noise in every tangent plane, seam-free; solid: 3D noise; uv: 2D noise in "
                           "the atlas, distortion-compensated (default: %(default)s)")
    _layer_arguments(bake)
    bake.add_argument("--padding", default="infinite",
                      help="texels to fill around the charts, or 'infinite' (pull-push, every texel; default)")
    bake.add_argument("--no-filter", action="store_true", help="point samples instead of analytic filtering")
    bake.add_argument("--aa", type=int, default=1, choices=(1, 2, 4, 8),
                      help="with --no-filter: N x N point samples per texel, box-averaged (for comparison)")
    bake.add_argument("--filter-width", type=float, default=0.5,
                      help="the texel filter's Gaussian standard deviation, in texels (default: %(default)s)")
    bake.add_argument("--mipmaps", action="store_true",
                      help="bake every mip level procedurally (each with its own footprints) into the .exr/.tx")
    bake.add_argument("--colormap", default="YlOrBr_r",
                      help="colour map for .png/.tif outputs: a matplotlib name, 'threshold' or 'bands' "
                           "(default: %(default)s; noise values -2.5..2.5 span the map)")
    bake.add_argument("--bits", type=int, choices=(8, 16), default=8, help="bits per channel of PNG/TIFF (default: 8)")
    bake.add_argument("--float", action="store_true", help="32-bit float EXR instead of half")
    bake.add_argument("--variance-channel", action="store_true",
                      help="add the surviving-variance channel 'variance' to .exr outputs")
    bake.add_argument("--normal-map", metavar="FILE", help="also write a tangent-space normal map (OpenGL, +y up; "
                                                            "linear: Non-Color in Blender) from the noise as a bump")
    bake.add_argument("--bump-strength", type=float, default=0.5,
                      help="the bump's typical slope for --normal-map (default: %(default)s)")
    bake.add_argument("--mesh-out", metavar="FILE",
                      help="write the mesh with uvs and textures wired: .glb, or .obj (+ .mtl)")
    bake.add_argument("--no-compensation", action="store_true",
                      help="uv domain: plain 2D noise in the atlas (frequency in cycles per uv unit)")
    bake.add_argument("--threads", type=int, default=None, help="worker threads (default: all cores)")
    bake.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    bake.set_defaults(func=_bake)

    prev = sub.add_parser(
        "preview", help="render noise on a mesh through a camera: filtered, unfiltered or supersampled",
        description="Ray-cast the mesh (embree) and shade noise on it. 'filtered': one ray per pixel, the noise "
                    "filtered analytically by the pixel's footprint (ray differentials); 'unfiltered': point "
                    "samples; 'reference': --spp Gaussian-jittered rays per pixel, the ground truth 'filtered' "
                    "converges to. Silhouettes are supersampled in every mode. The colour map is filtered by the "
                    "variance the pixel filter removed; a headlight Lambert term shades it.",
        epilog="layers: as for `noisepaint bake` (--preset, --layers, or one layer; default the 'granite' preset).")
    prev.add_argument("mesh", nargs="?", default="straw_hat",
                      help="a mesh file, or a bundled mesh name (default: %(default)s)")
    prev.add_argument("-o", "--output", default="noisepaint-preview.png", help="PNG/TIFF to write (default: %(default)s)")
    prev.add_argument("--mode", choices=("filtered", "unfiltered", "reference"), default="filtered",
                      help="(default: %(default)s)")
    prev.add_argument("--spp", type=int, default=64, help="rays per pixel for --mode reference (default: %(default)s)")
    prev.add_argument("--width", type=int, default=1024, help="pixels (default: %(default)s)")
    prev.add_argument("--height", type=int, default=768, help="pixels (default: %(default)s)")
    prev.add_argument("--camera", metavar='"px,py,pz;fx,fy,fz;ux,uy,uz;fov"',
                      help="position; focal point; view-up; vertical field of view in degrees (pyvista's camera "
                           "model; default: frame the whole mesh)")
    prev.add_argument("--domain", choices=("surface", "solid", "uv"), default="surface",
                      help="(default: %(default)s)")
    prev.add_argument("--colormap", default="YlOrBr_r", help="a matplotlib name, 'threshold' or 'bands'")
    prev.add_argument("--filter-width", type=float, default=0.5,
                      help="the pixel filter's Gaussian standard deviation in pixels (default: %(default)s)")
    prev.add_argument("--exr", metavar="FILE", help="also write raw channels noise, coverage, footprint (world units)")
    prev.add_argument("--no-compensation", action="store_true",
                      help="uv domain: plain 2D noise in the atlas (frequency in cycles per uv unit)")
    prev.add_argument("--threads", type=int, default=None, help="worker threads (default: all cores)")
    _layer_arguments(prev)
    prev.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    prev.set_defaults(func=_preview)

    view = sub.add_parser(
        "view", help="open the viewer: the mesh in 3D beside its filtered preview (key p refreshes it)",
        description="An interactive pyvista window: left, the mesh with the noise per vertex (orbit, zoom); right, "
                    "the filtered preview of the left view, ray-cast with per-pixel footprints. Press p to render "
                    "the preview of the current view. Needs a display; --screenshot renders once off screen.")
    view.add_argument("mesh", nargs="?", default="straw_hat", help="a mesh file or a bundled mesh name")
    view.add_argument("--screenshot", metavar="PNG", help="render the window once off screen into this file")
    _layer_arguments(view)
    view.set_defaults(func=_view)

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
