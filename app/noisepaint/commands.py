"""What each `noisepaint` command does, given its parsed arguments (noisepaint.cli parses them).

Each command takes the arguments and the command's :class:`~noisepaint.io_util.Outputs`: every
file it writes goes through that transaction, and it prints "wrote" only for what the
transaction wrote. Imports are local so that `noisepaint --help` starts fast.
"""
from __future__ import annotations

import sys

def demo(args, outputs):
    from .demo import run_demo
    from .io_util import check_outputs

    if args.mesh_option and args.mesh:
        raise ValueError("give the mesh once: as MESH or with --mesh")
    mesh = args.mesh or args.mesh_option or "straw_hat"
    up = _up_of(args)
    check_outputs([(args.output, "-o")])
    with outputs:
        out = run_demo(args.output, mesh=mesh, frequency=args.frequency, bandwidth=args.bandwidth,
                       seed=args.seed, size=args.size, progress=not args.quiet, up=up)
    print(f"wrote {out}")


def meshes(args, outputs):
    from .data import bundled_meshes

    for name, path in bundled_meshes().items():
        print(f"{name:14s} {path}")


def inspect(args, outputs):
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
    lo, hi = surface.bounds
    print(f"  bounds {np.round(lo, 4).tolist()} .. {np.round(hi, 4).tolist()}, area {surface.area:.6g}")
    from .upaxis import up_axis

    axis, why = up_axis(surface)
    print(f"  up: {axis} ({why}; previews and the viewer frame it so, --up overrides)")
    if args.atlas:
        surface = surface.with_atlas(resolution=args.resolution, progress=not args.quiet, mode=args.atlas_mode)
        info = surface.atlas_info
        took = "from the cache" if info["cached"] else f"{info['seconds']:.1f} s"
        how = ("xatlas's charts" if "packer" not in info
               else f"projection charts packed by {info['packer']}, {info['folds_cut']} cut where they fold")
        print(f"  atlas: {info['charts']} charts ({how}) in {info['atlases']} atlas(es), utilisation "
              f"{100 * info['utilization']:.0f} %, {took}")
        for line in info.get("attempts", []):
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
        print("  uvs: none (add --atlas to make an atlas)")


# the single layer's noise on the command line: option attribute -> Layer field
_SINGLE_NOISE = {"noise": "family", "profile": "profile", "kernel": "kernel", "phasor_output": "output",
                 "octaves": "octaves", "lacunarity": "lacunarity", "gain": "gain"}


def _layers_from_args(args):
    from .noise.layers import Layers

    single = {k: getattr(args, k) for k in ("frequency", "bandwidth", "isotropy", "orientation", "seed")
              if getattr(args, k) is not None}
    for attr, key in _SINGLE_NOISE.items():  # the single layer's noise
        if getattr(args, attr, None) is not None:
            if args.preset or args.layers:
                raise ValueError(f"--{attr.replace('_', '-')} sets the single layer's noise: drop it with --preset or "
                                 f"--layers (a layers file gives each layer its own \"{key}\")")
            single[key] = getattr(args, attr)
    for k in ("lacunarity", "gain"):
        if k in single and single.get("octaves", 1) < 2:
            raise ValueError(f"--{k} shapes a fractal sum: give --octaves 2 or more with it")
    if (args.preset or args.layers) and single:
        raise ValueError(f"--{'preset' if args.preset else 'layers'} describes the layers already; drop "
                         + ", ".join("--" + k for k in single))
    if args.layers:
        layers = Layers.load(args.layers)
    elif args.preset:
        layers = Layers.preset(args.preset)
    elif not single:
        layers = Layers.preset("granite")
    elif "frequency" in single:
        layers = Layers.single(**single)
    else:
        layers = Layers.single(frequency=24.0, units="diagonal", **single)
    if getattr(args, "domain", None):  # a family that cannot be evaluated there says so before any work
        layers.check_domain(args.domain, compensate=not getattr(args, "no_compensation", False))
    return layers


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
            targets += [(_tile_path(_mesh_texture(mesh_out), t, tiles), "--mesh-out (its texture)") for t in tiles]
    return targets


def _mesh_texture(mesh_out):
    """The colour image --mesh-out writes when no PNG is asked for (per tile: .NNNN before .png)."""
    return mesh_out.with_name(mesh_out.stem + "-color.png")


def bake(args, outputs):
    import time
    from pathlib import Path

    from . import baking, colormaps, meshio, resources, texio, udim
    from .data import mesh_path
    from .io_util import check_outputs

    images = [Path(p) for p in (args.output or ["noisepaint-bake.exr", "noisepaint-bake.png"])]
    if args.session:
        return _bake_session(args, outputs, images)
    args.mesh = args.mesh or "straw_hat"
    args.colormap = args.colormap or "YlOrBr_r"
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
    if args.aa > 1 and not args.no_filter:
        raise ValueError(f"--aa {args.aa} averages {args.aa} x {args.aa} point samples per texel, for comparison "
                         "with the analytic filter: add --no-filter")
    layers = _layers_from_args(args)
    direction = _direction_of(args.direction)
    colormaps.apply([0.0], cmap=args.colormap)  # an unknown name fails before the bake, not after
    path = mesh_path(args.mesh)
    check_outputs(_bake_targets(args, images, [1001]), inputs=[(path, "mesh")])
    colour_out = [o for o in images if o.suffix.lower() in texio.COLOR_EXTS]
    variance = bool(colour_out) or args.variance_channel
    each = resources.bake_bytes(args.size, args.size, mipmaps=args.mipmaps, variance=variance)
    resources.require(each, f"a {args.size} x {args.size} bake", "give a smaller --size")  # before the atlas
    surface = meshio.load_surface(path)
    start = time.perf_counter()
    if args.atlas or not surface.has_uvs:
        if args.size < 16:
            why = "--atlas" if args.atlas else f"{path.name} has no uvs"
            raise ValueError(f"--size {args.size}: an atlas ({why}) needs at least 16 texels per side")
        surface = surface.with_atlas(resolution=args.size, progress=not args.quiet, mode=args.atlas_mode)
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
    check_outputs(_bake_targets(args, images, tiles), inputs=[(path, "mesh")])  # the tiles' names too
    if len(tiles) > 1:  # every tile's result is held until the files are written together
        resources.require(len(tiles) * each, f"a {args.size} x {args.size} bake of {len(tiles)} UDIM tiles",
                          "give a smaller --size")
    results, normals = {}, {}
    for tile in tiles:
        results[tile] = baking.bake(surface, layers, size=args.size, domain=args.domain, filtered=not args.no_filter,
                             aa=args.aa, padding=args.padding, mipmaps=args.mipmaps, directions=direction,
                             compensate=not args.no_compensation,
                             variance=variance, filter_width=args.filter_width,
                             threads=args.threads, udim=tile, progress=not args.quiet, sharpness=args.sharpness)
        if args.normal_map:
            normals[tile] = baking.normal_map(results[tile], args.bump_strength, threads=args.threads)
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
        if args.mesh_out:  # a material per UDIM tile, each wired to its tile's images
            mesh_out = Path(args.mesh_out)
            png = next((o for o in colour_out if o.suffix.lower() == ".png"), None)
            colours = {}
            for tile in tiles:
                if png is None:
                    colours[tile] = _tile_path(_mesh_texture(mesh_out), tile, tiles)
                    texio.write_color(colours[tile], results[tile], args.colormap, bits=8)
                else:
                    colours[tile] = _tile_path(png, tile, tiles)
            normal_paths = {t: _tile_path(args.normal_map, t, tiles) for t in tiles} if args.normal_map else None
            if len(tiles) == 1:
                meshio.write_mesh(mesh_out, surface, colours[tiles[0]], normal_paths and normal_paths[tiles[0]])
            else:
                meshio.write_mesh(mesh_out, surface, colours, normal_paths)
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


def _bake_session(args, outputs, images):
    """`noisepaint bake --session FILE`: the painting at --size, to the same outputs."""
    import time
    from pathlib import Path

    from . import meshio, resources, texio
    from .data import mesh_path
    from .io_util import check_outputs
    from .paint import session as SF
    from .paint.bake import bake_canvas

    mixed = [f"--{name.replace('_', '-')}" for name in ("preset", "layers", "frequency", "bandwidth", "isotropy",
                                                        "orientation", "seed", "atlas", "wrap_uvs", "normal_map",
                                                        "mipmaps", "direction")
             if getattr(args, name, None) not in (None, False)]
    if getattr(args, "atlas_mode", "auto") != "auto":
        mixed.append("--atlas-mode")
    if mixed:
        raise ValueError(f"--session holds the layers, atlas and directions: drop {', '.join(mixed)}")
    for out in images:
        if out.suffix.lower() not in texio.DATA_EXTS + texio.COLOR_EXTS or out.suffix.lower() == ".tx":
            raise ValueError(f"-o {out}: a session bakes to {', '.join(texio.DATA_EXTS[:1] + texio.COLOR_EXTS)}")
    if args.mesh_out and Path(args.mesh_out).suffix.lower() not in meshio.MESH_EXTS:
        raise ValueError(f"--mesh-out {args.mesh_out}: must end in .glb or .obj")
    session = SF.load(args.session)
    mesh = mesh_path(args.mesh) if args.mesh else session.mesh_path
    check_outputs([(o, "-o") for o in images] + [(args.mesh_out, "--mesh-out")],
                  inputs=[(Path(args.session), "--session"), (mesh, "mesh")])
    resources.require(resources.bake_bytes(args.size, args.size, variance=True) * 4,
                      f"a {args.size} x {args.size} bake of a session", "give a smaller --size")
    surface = SF.surface_for(session, mesh)
    start = time.perf_counter()
    canvas = SF.canvas_for(session, surface, threads=args.threads) if args.size == session.size else None
    if canvas is None:
        canvas = SF.canvas_for(session, surface, size=args.size, threads=args.threads)
    result = bake_canvas(canvas)
    took = time.perf_counter() - start
    with outputs:
        for out in images:
            if out.suffix.lower() in texio.DATA_EXTS:
                texio.write_data(out, result, half=not args.float, variance=args.variance_channel)
            else:
                texio.write_color(out, result, args.colormap or session.colormap, bits=args.bits)
        if args.mesh_out:
            mesh_out = Path(args.mesh_out)
            colour = next((o for o in images if o.suffix.lower() == ".png"), None)
            if colour is None:
                colour = mesh_out.with_name(mesh_out.stem + "-color.png")
                texio.write_color(colour, result, args.colormap or session.colormap, bits=8)
            meshio.write_mesh(mesh_out, surface, colour, None)
    print(f"baked session {Path(args.session).name} ({mesh.name}, {len(session.layers)} layers): {args.size} x "
          f"{args.size}, {took:.2f} s")
    for written in outputs.written:
        print(f"wrote {written}")


def batch(args, outputs):
    """`noisepaint batch JOBS`: its exit status is the batch's (some bakes may fail alone)."""
    from .batch import run

    return run(args.jobs, scheduler=args.scheduler, workers=args.workers, resume=args.resume, summary=args.summary,
               quiet=args.quiet)


def paint(args, outputs):
    import os

    from .data import mesh_path

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) and \
            os.environ.get("QT_QPA_PLATFORM") != "offscreen":
        raise RuntimeError("no display to open the paint window on (DISPLAY is not set): run it on a desktop, or "
                           "under Xvfb (xvfb-run noisepaint paint ...); `noisepaint bake --session` bakes a session "
                           "without one")
    from . import resources

    size = args.size or 1024
    resources.require(resources.paint_bytes(size, 3), f"a {size} x {size} painting",
                      "give a smaller --size")  # before the window opens
    session = None
    if args.session:
        from pathlib import Path

        from .paint import session as SF

        session = Path(args.session)
        SF.load(session)  # a bad file is refused here, before the window opens
    mesh = None if session and not args.mesh else mesh_path(args.mesh or "straw_hat")
    try:
        from .paint.window import run
    except ImportError as exc:
        raise RuntimeError(f"the paint window needs PySide6 and pyvistaqt ({exc}): pip install PySide6 pyvistaqt") \
            from None
    if args.atlas and session:
        raise ValueError("--atlas makes a new atlas for a new painting; a session keeps the atlas it was painted on")
    run(mesh, session, size, args.threads, atlas=args.atlas, session_size=args.size)
    return None


def preview(args, outputs):
    import time
    from pathlib import Path

    from . import colormaps, texio
    from .data import mesh_path
    from .io_util import check_outputs
    from .meshio import load_surface
    from . import previews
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
        surface = surface.with_atlas(progress=not args.quiet, mode=args.atlas_mode)
    camera = (Camera.parse(args.camera, args.width, args.height) if args.camera
              else Camera.framing(surface, args.width, args.height, up=up))
    start = time.perf_counter()
    result = previews.preview(surface, layers, camera, mode=args.mode, spp=args.spp, domain=args.domain, directions=direction,
                     compensate=not args.no_compensation,
                     filter_width=args.filter_width, cmap=args.colormap, threads=args.threads,
                     progress=not args.quiet, sharpness=args.sharpness)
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


def _figure_and_report(output, what: str, option: str, report):
    """The figure's path (-o must be a .png) after checking that the report, if any, is .json."""
    from pathlib import Path

    out = Path(output)
    if out.suffix.lower() != ".png":
        raise ValueError(f"-o {out}: the {what} is a .png figure")
    if report and Path(report).suffix.lower() != ".json":
        raise ValueError(f"{option} {report}: must end in .json")
    return out


def compare(args, outputs):
    import json
    import sys
    import time
    from pathlib import Path

    from . import compare as C
    from .data import mesh_path
    from .io_util import atomic_path, check_outputs
    from .meshio import load_surface
    from .noise.layers import Layers
    from .raycast import Camera

    out = _figure_and_report(args.output, "comparison", "--report", args.report)
    up = _up_of(args)
    single = {k: getattr(args, k) for k in ("frequency", "bandwidth", "isotropy", "orientation", "seed")
              if getattr(args, k) is not None}
    if args.preset or args.layers or "frequency" in single:
        layers = _layers_from_args(args)
    else:  # features small against the mesh's curvature, so that tangent patches lie flat
        family = {key: getattr(args, attr) for attr, key in _SINGLE_NOISE.items()
                  if getattr(args, attr, None) is not None}
        layers = Layers.single(**{"frequency": 64.0, "isotropy": 1.0, "units": "diagonal", **single, **family})
    # the modes the layers' families support: all of them unless --modes named one they do not
    args.modes_given = args.modes is not None
    args.modes = list(args.modes) if args.modes is not None else list(C.MODES)
    supported = []
    for mode in args.modes:
        domain, compensate = ("uv", False) if mode == "uv-uncompensated" else (mode, True)
        try:
            layers.check_domain(domain, compensate)
            supported.append(mode)
        except ValueError as exc:
            if args.modes_given:
                raise ValueError(f"--modes {mode}: {exc}") from None
    if not supported:
        raise ValueError("the layers' noise supports none of the modes asked for")
    if len(supported) < len(args.modes) and not args.quiet:
        missing = ", ".join(m for m in args.modes if m not in supported)
        print(f"comparing {', '.join(supported)}: the layers' noise has no {missing} mode", file=sys.stderr)
    args.modes = supported
    direction = _direction_of(args.direction)
    path = mesh_path(args.mesh)
    check_outputs([(out, "-o"), (args.report, "--report")], inputs=[(path, "mesh")])
    surface = load_surface(path)
    direction = _field_of(direction, surface)
    if any(m.startswith("uv") for m in args.modes) and not surface.has_uvs:
        surface = surface.with_atlas(progress=not args.quiet, mode=args.atlas_mode)
    start = time.perf_counter()
    report, where = C.measure(surface, layers, args.modes, direction=direction, count=args.patches,
                              return_patches=True)
    camera = Camera.framing(surface, args.width, args.height, up=up)
    fig = C.figure(surface, layers, report, where, direction=direction, width=args.width, height=args.height,
                   camera=camera, threads=args.threads)
    took = time.perf_counter() - start
    with outputs:
        with atomic_path(out) as tmp:
            fig.savefig(tmp)
        if args.report:
            with atomic_path(args.report) as tmp:
                Path(tmp).write_text(json.dumps(report, indent=1) + "\n")
    F0 = report["frequency"]
    if report["patches"] < 24:
        print(f"warning: only {report['patches']} tangent patches lie flat on {Path(args.mesh).name} at this "
              "frequency: the measures are rough; raise --frequency (features small against the mesh's "
              "curvature) or --patches", file=sys.stderr)
    print(f"compared {', '.join(report['modes'])} on {Path(args.mesh).name}: F0 {F0:.4g} cycles/unit, "
          f"{report['patches']} tangent patches, {took:.1f} s")
    for mode, m in report["modes"].items():
        lobe = "" if m["lobe_angle_error_deg"] is None else f", lobe {m['lobe_angle_error_deg']:.1f}°"
        seam = "" if m["seam_jump"] is None else f", seam jump {m['seam_jump']:.2f} sd"
        print(f"  {mode:17s} below F0/2 {m['low_band_fraction']:.3f}, peak {m['peak_frequency']:.2f} F0, "
              f"spread {m['peak_frequency_spread']:.3f}{lobe}{seam}")
    for written in outputs.written:
        print(f"wrote {written}")


def analyze(args, outputs):
    import json
    import sys
    import time
    from pathlib import Path

    from . import noisecompare as N
    from .io_util import atomic_path, check_outputs

    out = _figure_and_report(args.output, "analysis", "--json", args.json)
    mesh = None
    if args.mesh:
        from .data import mesh_path

        mesh = mesh_path(args.mesh)
    check_outputs([(out, "-o"), (args.json, "--json")], inputs=[(mesh, "mesh")] if mesh else [])
    # the tiles (8 bytes a pixel, with their points and spectra about 8 times that)
    from .resources import require

    require(64 * args.tiles * args.size * args.size, f"analyzing {args.tiles} tiles of {args.size}²",
            "give fewer --tiles or a smaller --size")

    def progress(k, n, name):
        if not args.quiet:
            print(f"measuring {name} ({k + 1}/{n})", file=sys.stderr, flush=True)

    start = time.perf_counter()
    results = N.analyze(args.noises or None, args.frequency, args.tiles, args.size, args.seed, progress=progress)
    on_mesh = None
    if mesh:
        from .meshio import load_surface

        progress(0, 1, f"every noise on tangent patches of {Path(mesh).name}")
        on_mesh = N.measure_on_mesh(load_surface(mesh), list(results), args.mesh_frequency, seed=args.seed)
        for name, m in on_mesh.items():
            results[name]["surface"] = m
    fig = N.figure(results, args.frequency)
    with outputs:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format="png", dpi=80)
        if args.json:
            public = {n: {k: v for k, v in m.items() if not k.startswith("_")} for n, m in results.items()}
            with atomic_path(args.json) as tmp:
                Path(tmp).write_text(json.dumps({"frequency": args.frequency, "tiles": args.tiles, "size": args.size,
                                                 "noises": public}, indent=1) + "\n")
    print(f"analyzed {len(results)} noises on {args.tiles} tiles of {args.size}² at {args.frequency:.4g} "
          f"cycles/pixel, {time.perf_counter() - start:.1f} s")
    print(N.table(results))
    if on_mesh:
        first = next(iter(on_mesh.values()))
        print(f"\non {Path(mesh).name}, {first['patches']} tangent patches, {args.mesh_frequency:g} cycles per "
              "diagonal:")
        print(f"{'noise':23s} {'domain':16s} {'band-pass':>9s} {'< F0/2':>7s} {'peak/F0':>7s}")
        for name, m in on_mesh.items():
            for label, row in [(name, m)] + ([(f"{name}, sliced", m["sliced"])] if "sliced" in m else []):
                print(f"{label:23s} {row['domain']:16s} {row['band_pass_score']:9.2f} {row['low_band_fraction']:7.3f} "
                      f"{row['peak_frequency']:7.2f}")
    for written in outputs.written:
        print(f"wrote {written}")


def view(args, outputs):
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
