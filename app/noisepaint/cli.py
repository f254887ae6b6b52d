"""The `noisepaint` command."""
from __future__ import annotations

import argparse
import signal
import sys

from . import __version__
from .io_util import Outputs, WriteError


def _demo(args, outputs):
    from .demo import run_demo
    from .io_util import check_outputs

    check_outputs([(args.output, "-o")])
    with outputs:
        out = run_demo(args.output, mesh=args.mesh, frequency=args.frequency, bandwidth=args.bandwidth,
                       seed=args.seed, size=args.size, progress=not args.quiet)
    print(f"wrote {out}")


def _meshes(args, outputs):
    from .data import bundled_meshes

    for name, path in bundled_meshes().items():
        print(f"{name:14s} {path}")


def _inspect(args, outputs):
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
    from .upaxis import up_axis

    axis, why = up_axis(surface)
    print(f"  up: {axis} ({why}; previews and the viewer frame it so, --up overrides)")
    if args.atlas:
        surface = surface.with_atlas(resolution=args.resolution, progress=not args.quiet)
        info = surface.atlas_info
        took = "from the cache" if info["cached"] else f"{info['seconds']:.1f} s"
        print(f"  atlas: {info['charts']} charts in {info['atlases']} atlas(es), utilisation "
              f"{100 * info['utilization']:.0f} %, {took}")
        for line in info["attempts"]:
            print(f"    {line}")
    if surface.has_uvs:
        from . import udim

        d = surface.uv_distortion()
        area, angle = d["area"], d["angle"]
        lay = udim.layout(surface)
        print(f"  uvs: {len(surface.uvs)} coordinates spanning u {lay.lo[0]:.4g}..{lay.hi[0]:.4g}, "
              f"v {lay.lo[1]:.4g}..{lay.hi[1]:.4g}; UDIM tiles {lay.tiles}, "
              f"{int(d['mirrored'].sum())} mirrored faces, {int(np.isnan(area).sum())} faces without uv area")
        for line in lay.lines():
            print(f"  warning: {line}")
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


def _up_of(args):
    """--up as Camera.framing takes it ("auto" or an axis), checked before any work."""
    from .upaxis import parse_up

    if args.up == "auto":
        return "auto"
    if getattr(args, "camera", None):
        raise ValueError("--camera gives its own view-up: drop --up")
    return parse_up(args.up)


def _up_argument(parser):
    parser.add_argument("--up", default="auto", metavar="AXIS",
                        help="the mesh's up axis for the camera: x, y, z, -x, -y, -z, or auto (default: glTF "
                             "files are y-up; else the side the mesh stands on, a flat mesh's normal, or y)")


def _field_of(direction, surface):
    """--direction as parsed by _direction_of, made a field on `surface` where it names one."""
    if direction == "curvature":
        from .fields import curvature_directions

        return curvature_directions(surface)
    return direction


def _tile_path(path, tile, tiles):
    """The file of one UDIM tile: <UDIM> in the name replaced, or .NNNN before the extension
    (the name itself when the uvs lie in one tile)."""
    from pathlib import Path

    path = Path(path)
    if len(tiles) == 1 and "<UDIM>" not in path.name:
        return path
    name = path.name.replace("<UDIM>", str(tile)) if "<UDIM>" in path.name else f"{path.stem}.{tile}{path.suffix}"
    return path.with_name(name)


def _bake_targets(args, images, tiles):
    """Every file the bake writes, as (path, option) pairs: the images of each tile, the normal
    maps, the mesh (with its .mtl, and the colour PNG it needs when -o names none)."""
    from pathlib import Path

    targets = [(_tile_path(o, t, tiles), "-o") for t in tiles for o in images]
    if args.normal_map:
        targets += [(_tile_path(args.normal_map, t, tiles), "--normal-map") for t in tiles]
    if args.mesh_out:
        mesh_out = Path(args.mesh_out)
        targets.append((mesh_out, "--mesh-out"))
        if mesh_out.suffix.lower() == ".obj":
            targets.append((mesh_out.with_suffix(".mtl"), "--mesh-out (its .mtl)"))
        if not any(o.suffix.lower() == ".png" for o in images):
            targets.append((mesh_out.with_name(mesh_out.stem + "-color.png"), "--mesh-out (its texture)"))
    return targets


def _bake(args, outputs):
    import time
    from pathlib import Path

    from . import colormaps, meshio, texio, udim
    from .baking import bake, normal_map
    from .data import mesh_path
    from .io_util import check_outputs

    images = [Path(p) for p in (args.output or ["noisepaint-bake.exr", "noisepaint-bake.png"])]
    for out in images:
        if out.suffix.lower() not in texio.DATA_EXTS + texio.COLOR_EXTS:
            raise ValueError(f"-o {out}: the extension picks the output: {', '.join(texio.DATA_EXTS)} for raw noise, "
                             f"{', '.join(texio.COLOR_EXTS)} for a colour-mapped image")
        if out.suffix.lower() == ".tx" and not args.mipmaps:
            raise ValueError(f"-o {out}: a .tx texture is mip-mapped: add --mipmaps (or write .exr)")
    if args.mesh_out and Path(args.mesh_out).suffix.lower() not in meshio.MESH_EXTS:
        raise ValueError(f"--mesh-out {args.mesh_out}: must end in .glb or .obj")
    if args.normal_map and Path(args.normal_map).suffix.lower() not in texio.COLOR_EXTS:
        raise ValueError(f"--normal-map {args.normal_map}: must end in .png, .tif or .tiff")
    if args.wrap_uvs and args.atlas:
        raise ValueError("--wrap-uvs moves the file's uvs and --atlas replaces them: give one of them")
    layers = _layers_from_args(args)
    direction = _direction_of(args.direction)
    colormaps.apply([0.0], cmap=args.colormap)  # an unknown name fails before the bake, not after
    path = mesh_path(args.mesh)
    check_outputs(_bake_targets(args, images, [1001]), inputs=[(path, "mesh")])
    surface = meshio.load_surface(path)
    colour_out = [o for o in images if o.suffix.lower() in texio.COLOR_EXTS]
    start = time.perf_counter()
    if args.atlas or not surface.has_uvs:
        surface = surface.with_atlas(resolution=args.size, progress=not args.quiet)
    elif args.wrap_uvs:
        surface, (du, dv) = udim.wrap(surface)
        if (du, dv) != (0, 0):
            print(f"moved the uvs by ({du:+d}, {dv:+d}) tiles into the UDIM range: tile 1001 holds what lay at "
                  f"u {-du}..{1 - du}, v {-dv}..{1 - dv}")
    for line in udim.layout(surface).lines():
        print(f"noisepaint bake: warning: {line}", file=sys.stderr)
    direction = _field_of(direction, surface)
    tiles = udim.tiles(surface)
    if not tiles:
        raise ValueError(f"{path.name}: no face's uvs lie in the UDIM range (u 0..10, v >= 0): --wrap-uvs moves "
                         "them into it, --atlas makes a new atlas")
    if len(tiles) > 1 and args.mesh_out:
        raise ValueError(f"the uvs span UDIM tiles {tiles}: GLB and OBJ materials take one texture each; bake one "
                         "atlas (--atlas) for --mesh-out")
    check_outputs(_bake_targets(args, images, tiles), inputs=[(path, "mesh")])  # the tiles' names too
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
    covered = udim.coverage(surface, results)

    # everything is computed: now the files, renamed over their targets together at the end
    with outputs:
        for tile, result in results.items():
            for out in images:
                target = _tile_path(out, tile, tiles)
                if out.suffix.lower() in texio.DATA_EXTS:
                    texio.write_data(target, result, half=not args.float, variance=args.variance_channel)
                else:
                    texio.write_color(target, result, args.colormap, bits=args.bits)
            if args.normal_map:
                texio.write_normal_map(_tile_path(args.normal_map, tile, tiles), normals[tile], bits=args.bits)
        result = results[tiles[0]]
        if args.mesh_out:
            mesh_out = Path(args.mesh_out)
            colour = next((o for o in colour_out if o.suffix.lower() == ".png"), None)
            if colour is None:
                colour = mesh_out.with_name(mesh_out.stem + "-color.png")
                texio.write_color(colour, result, args.colormap, bits=8)
            normal_path = _tile_path(args.normal_map, tiles[0], tiles) if args.normal_map else None
            meshio.write_mesh(mesh_out, surface, colour, normal_path)
    w, h = result.options["size"]
    freqs = ", ".join(f"{layer.frequency:.4g}" for layer in result.layers.layers)
    udims = f" x {len(tiles)} UDIM tiles" if len(tiles) > 1 else ""
    print(f"baked {path.name}: {w} x {h}{udims}, {args.domain} noise, "
          f"{'filtered' if not args.no_filter else 'unfiltered'}"
          f"{', %d mip levels' % len(result.levels) if args.mipmaps else ''}, frequencies {freqs} cycles/unit, "
          f"{took:.2f} s; the textures cover {100 * covered:.1f} % of the surface")
    if covered < 0.99:
        print(f"noisepaint bake: warning: {100 * (1 - covered):.1f} % of the surface has no baked texel under it "
              "(uvs outside the UDIM range or past their tile, or faces without uv area); see `noisepaint inspect "
              f"{args.mesh}`", file=sys.stderr)
    for out in outputs.written:
        print(f"wrote {out}")


def _preview(args, outputs):
    import time
    from pathlib import Path

    from . import colormaps, texio
    from .data import mesh_path
    from .io_util import check_outputs
    from .meshio import load_surface
    from .previews import preview
    from .raycast import Camera

    out = Path(args.output)
    if out.suffix.lower() not in texio.COLOR_EXTS:
        raise ValueError(f"-o {out}: a preview is a .png, .tif or .tiff image")
    if args.exr and Path(args.exr).suffix.lower() != ".exr":
        raise ValueError(f"--exr {args.exr}: must end in .exr")
    up = _up_of(args)
    layers = _layers_from_args(args)
    direction = _direction_of(args.direction)
    colormaps.apply([0.0], cmap=args.colormap)
    path = mesh_path(args.mesh)
    check_outputs([(out, "-o"), (args.exr, "--exr")], inputs=[(path, "mesh")])
    surface = load_surface(path)
    direction = _field_of(direction, surface)
    if args.domain == "uv" and not surface.has_uvs:
        surface = surface.with_atlas(progress=not args.quiet)
    camera = (Camera.parse(args.camera, args.width, args.height) if args.camera
              else Camera.framing(surface, args.width, args.height, up=up))
    start = time.perf_counter()
    result = preview(surface, layers, camera, mode=args.mode, spp=args.spp, domain=args.domain, directions=direction,
                     compensate=not args.no_compensation,
                     filter_width=args.filter_width, cmap=args.colormap, threads=args.threads,
                     progress=not args.quiet)
    took = time.perf_counter() - start
    with outputs:
        texio.write_rgb(out, result.image)
        if args.exr:
            texio.write_channels(args.exr, {"noise": result.noise, "coverage": result.coverage,
                                            "footprint": result.footprint})
    print(f"{args.mode} preview of {Path(args.mesh).name}: {args.width} x {args.height}, {args.domain} noise, "
          f"{took:.2f} s")
    for written in outputs.written:
        print(f"wrote {written}")


def _view(args, outputs):
    import os
    from pathlib import Path

    from . import texio
    from .data import mesh_path
    from .io_util import check_outputs
    from .meshio import load_surface
    from .viewer import show

    if not args.screenshot and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError("no display to open a window on (DISPLAY is not set): use --screenshot FILE, or "
                           "`noisepaint preview` for an image, or run under Xvfb (xvfb-run noisepaint view ...)")
    if args.screenshot and Path(args.screenshot).suffix.lower() not in texio.COLOR_EXTS:
        raise ValueError(f"--screenshot {args.screenshot}: a screenshot is a .png, .tif or .tiff image")
    path = mesh_path(args.mesh)
    check_outputs([(args.screenshot, "--screenshot")], inputs=[(path, "mesh")])
    surface = load_surface(path)
    direction = _direction_of(args.direction)
    direction = _field_of(direction, surface)
    up = _up_of(args)
    if not args.screenshot:
        show(surface, _layers_from_args(args), directions=direction, up=up)
        return
    with outputs:
        plotter = show(surface, _layers_from_args(args), off_screen=True, screenshot=args.screenshot,
                       directions=direction, up=up)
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
    bake.add_argument("--wrap-uvs", action="store_true",
                      help="move the file's uv layout by whole tiles into the UDIM range (u 0..10, v >= 0) "
                           "when some of it lies outside (below 0, say); each tile keeps its content")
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
    _up_argument(prev)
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
    _up_argument(view)
    _layer_arguments(view)
    view.set_defaults(func=_view)

    meshes = sub.add_parser("meshes", help="list the bundled meshes")
    meshes.set_defaults(func=_meshes)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM (what kill, timeout and CI send), raised where Python next runs, so that it
    cleans up as Ctrl-C does: the atlas worker stopped, temporary files and folders removed."""


def _on_sigterm(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one must not cut the clean-up short
    raise Terminated()


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    outputs = Outputs()
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        args.func(args, outputs)
    except WriteError as exc:
        settled = exc.settled or outputs.written
        print(f"noisepaint {args.command}: error: {exc}{'' if settled else '; no file was written'}", file=sys.stderr)
        return 1
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        print(f"noisepaint {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        what = "terminated" if isinstance(exc, Terminated) else "interrupted"
        if outputs.written:
            done = f"it had written {', '.join(map(str, outputs.written))}"
        else:
            done = "no file was written" + (" or replaced" if args.command not in ("meshes", "inspect") else "")
        print(f"noisepaint {args.command}: {what}; {done}", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == "__main__":
    sys.exit(main())
