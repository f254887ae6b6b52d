"""The `noisepaint` command line: its parser, and how a command's end is reported.

The commands themselves are in noisepaint.commands, imported only once the arguments parse (so
`noisepaint --help` starts fast). Every argument is checked here, by its type, before any work:
a bad value ends the command with one line naming the option and the expected form, exit 2.
Write failures exit 1, Ctrl-C 130, SIGTERM 143; each says which files were written.
"""
from __future__ import annotations

import argparse
import math
import signal
import sys

from . import __version__
from .io_util import Outputs, WriteError

# options whose values may begin with '-' ("-20,0,0;0,0,0;0,1,0;30", "-1,0,0", "-z"): argparse
# would take such a value for an option of its own
_VALUES_WITH_DASHES = ("--camera", "--direction", "--up")


class _Formatter(argparse.HelpFormatter):
    """Help at most 80 columns wide; line breaks in descriptions and epilogs kept, each line
    wrapped (an indented line, "  name      what it is", under its text)."""

    def __init__(self, prog):
        import shutil

        super().__init__(prog, width=min(80, shutil.get_terminal_size((80, 24)).columns), max_help_position=28)

    def _fill_text(self, text, width, indent):
        import textwrap

        lines = []
        for line in text.splitlines():
            lead = line[:len(line) - len(line.lstrip())]
            lines.append(textwrap.fill(line.strip(), width, initial_indent=indent + lead,
                                       subsequent_indent=indent + lead + (" " * 10 if lead else "")) if line.strip()
                         else "")
        return "\n".join(lines)


class _Parser(argparse.ArgumentParser):
    """A parser whose errors are one line (the usage block is what --help is for)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Formatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (`{self.prog} --help` lists the options)\n")


def _integer(lo: int, hi: int, unit: str = ""):
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number from {lo} to {hi}{unit}, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be from {lo} to {hi}{unit}, got {value}")
        return value

    return parse


def _number(lo: float, hi: float = math.inf, *, above: bool = False):
    """A finite number in [lo, hi] (in (lo, hi] with ``above``)."""
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        low = f"> {lo:g}" if above else f">= {lo:g}"
        expected = "a finite number" if lo == -math.inf and hi == math.inf else \
            f"a number {low}" if hi == math.inf else f"a number {low} and <= {hi:g}"
        if not math.isfinite(value) or value < lo or (above and value == lo) or value > hi:
            raise argparse.ArgumentTypeError(f"must be {expected}, got {text!r}")
        return value

    return parse


def _modes(known):
    def parse(text):
        modes = [m.strip() for m in text.split(",") if m.strip()]
        unknown = [m for m in modes if m not in known]
        if not modes or unknown:
            raise argparse.ArgumentTypeError(f"must be a comma-separated list of {', '.join(known)}, got {text!r}")
        return tuple(dict.fromkeys(modes))

    return parse


def _padding(text):
    if text == "infinite":
        return text
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 'infinite' or a whole number of texels >= 0, got {text!r}")
    return value


def _join_dashed_values(argv):
    """--camera -20,0,0;... as --camera=-20,0,0;... (argparse would take the value for an option)."""
    out, k = [], 0
    while k < len(argv):
        if argv[k] in _VALUES_WITH_DASHES and k + 1 < len(argv) and argv[k + 1].startswith("-") \
                and len(argv[k + 1]) > 1 and not argv[k + 1].startswith("--"):
            out.append(f"{argv[k]}={argv[k + 1]}")
            k += 2
        else:
            out.append(argv[k])
            k += 1
    return out


def _up_argument(parser):
    parser.add_argument("--up", default="auto", metavar="AXIS",
                        help="the mesh's up axis for the camera: x, y, z, -x, -y, -z or auto (default: glTF is "
                             "y-up; else away from the base it stands on; a flat mesh from above; else y)")


# the parser names its choices itself (importing the modules that define them would import NumPy
# for every command, --help too); tests/test_cli.py holds them equal to theirs
ATLAS_MODES = ("auto", "quality", "fast")                                   # atlas.MODES
AUTO_QUALITY_FACES = 100_000                                                # atlas.AUTO_QUALITY_FACES
COMPARE_MODES = ("solid", "surface", "uv", "uv-uncompensated", "triplanar")  # compare.MODES
# noisecompare.NOISES and noise.layers.FAMILIES, named here so that start-up imports no numpy
NOISE_NAMES = ("perlin", "simplex", "value", "better_gradient", "worley", "sparse_convolution", "wavelet",
               "anisotropic", "gabor", "phasor")
LAYER_FAMILIES = ("gabor", "phasor", "perlin", "simplex", "value", "worley", "better_gradient", "sparse_convolution",
                  "wavelet", "anisotropic")
DOMAINS = ("surface", "solid", "uv", "triplanar")                            # noise.layers.DOMAINS


def _atlas_mode_argument(parser):
    parser.add_argument("--atlas-mode", choices=ATLAS_MODES, default="auto",
                        help="how a new atlas is made: quality, xatlas's charts (about 0.3 ms a face: the 69k-face "
                             "bunny 18 s); fast, projection charts packed by xatlas (a million faces in seconds, "
                             "about a fifth less of the texture used); auto, quality up to "
                             f"{AUTO_QUALITY_FACES // 1000}k faces and within 3x its expected time, else fast "
                             "(default: %(default)s)")


def _domain_arguments(parser, text):
    parser.add_argument("--domain", choices=DOMAINS, default="surface", help=text)
    parser.add_argument("--sharpness", type=_number(0.0, 64.0, above=True), default=4.0,
                        help="triplanar: the blend's exponent, weights |n_k|^s; larger narrows the zones where "
                             "projections mix (default: %(default)s)")


def _layer_arguments(parser):
    from .noise.presets import PRESETS

    group = parser.add_mutually_exclusive_group()
    group.add_argument("--preset", choices=sorted(PRESETS), metavar="NAME",
                       help=f"a named layer stack: {', '.join(sorted(PRESETS))}")
    group.add_argument("--layers", metavar="FILE", help="a JSON layers file")
    parser.add_argument("--direction", default=None,
                        help="direction field for anisotropic surface noise: an axis 'x,y,z' (default 0,1,0) or "
                             "'curvature' (principal curvature lines)")
    single = parser.add_argument_group("a single layer (Gabor noise unless --noise says otherwise)")
    single.add_argument("--frequency", type=_number(0.0, above=True),
                        help="cycles per world unit (default: 24 per bounding-box diagonal)")
    single.add_argument("--bandwidth", type=_number(0.0, above=True), help="octaves (default 1)")
    single.add_argument("--isotropy", type=_number(0.0, 1.0), help="0 aligned .. 1 isotropic (default 0)")
    single.add_argument("--orientation", type=_number(-math.inf), help="radians from the direction field (default 0)")
    single.add_argument("--seed", type=_integer(0, 2 ** 64 - 1), help="random seed (default 0)")
    single.add_argument("--noise", choices=LAYER_FAMILIES, metavar="FAMILY",
                        help="the layer's noise: " + ", ".join(LAYER_FAMILIES) + " (default gabor; perlin, simplex, "
                             "value, worley, sparse_convolution and wavelet take --frequency and --seed alone (and "
                             "--kernel), "
                             "in the solid, uv and triplanar domains)")
    single.add_argument("--kernel", choices=("lewis", "quartic", "gaussian"),
                        help="sparse convolution noise's kernel (default lewis)")
    single.add_argument("--profile", choices=("sine", "square", "sawtooth"),
                        help="phasor noise's profile of its phase (default sine)")
    single.add_argument("--phasor-output", choices=("value", "phase", "intensity"),
                        help="phasor noise's output to bake: its profile's value (default), its phase in [0, 1) "
                             "or its intensity (root mean square 1), as Blender's Gabor node gives them")
    single.add_argument("--octaves", type=_integer(1, 16),
                        help="a fractal sum of this many octaves of the noise, each filtered as its family is "
                             "(default 1)")
    single.add_argument("--lacunarity", type=_number(1.0, 16.0, above=True),
                        help="with --octaves: each octave's frequency over the one before (default 2)")
    single.add_argument("--gain", type=_number(0.0, 4.0, above=True),
                        help="with --octaves: each octave's weight over the one before (default 0.5)")


def build_parser():
    parser = _Parser(
        prog="noisepaint",
        description="Mesh texturing with procedural noise: Gabor noise on surfaces with exact analytic "
                    "anisotropic filtering.",
        epilog="Run `noisepaint COMMAND --help` for a command's options.")
    parser.add_argument("--version", action="version", version=f"noisepaint {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    demo = sub.add_parser(
        "demo", help="render solid vs surface noise on a mesh, with 2D swatches and a spectrum",
        description="Render one picture: a mesh with isotropic solid noise, isotropic surface noise and "
                    "surface noise along a direction field, plus 2D swatches and their measured power "
                    "spectrum against the analytic one. Vertex colours are filtered analytically.")
    demo.add_argument("mesh", nargs="?", default=None,
                      help="a mesh file, or a bundled mesh name (default: straw_hat)")
    demo.add_argument("--mesh", dest="mesh_option", default=None, help=argparse.SUPPRESS)  # the old spelling
    demo.add_argument("-o", "--output", default="noisepaint-demo.png", help="PNG to write (default: %(default)s)")
    demo.add_argument("--frequency", type=_number(0.0, above=True), default=None,
                      help="cycles per world unit (default: 45 per bounding-box diagonal, 9 per unit on the "
                           "straw hat)")
    demo.add_argument("--bandwidth", type=_number(0.0, above=True), default=1.0, help="octaves (default: %(default)s)")
    demo.add_argument("--seed", type=_integer(0, 2 ** 64 - 1), default=0, help="random seed (default: %(default)s)")
    demo.add_argument("--size", type=_integer(64, 4096, " pixels"), default=480, help="pixels per rendered view (default: %(default)s)")
    _up_argument(demo)
    demo.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(func="demo")

    inspect = sub.add_parser(
        "inspect", help="load a mesh and report what validation finds, its uvs and their distortion",
        description="Load a mesh (OBJ, PLY, STL, OFF, GLB/glTF) as noisepaint does and print its report: "
                    "components, boundary and non-manifold edges, dropped zero-area faces, welded "
                    "positions; its uvs (UDIM tiles, mirrored faces) and their area and angle distortion. "
                    "With --atlas, make an atlas (xatlas or projection charts, see --atlas-mode; cached).")
    inspect.add_argument("mesh", help="a mesh file, or a bundled mesh name (see `noisepaint meshes`)")
    inspect.add_argument("--atlas", action="store_true",
                         help="compute an atlas (replacing the file's uvs for this report)")
    inspect.add_argument("--resolution", type=_integer(16, 65536, " texels"), default=2048,
                         help="atlas resolution in texels the charts are packed for (default: %(default)s)")
    _atlas_mode_argument(inspect)
    inspect.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    inspect.set_defaults(func="inspect")

    from .noise.presets import PRESETS

    bake = sub.add_parser(
        "bake", help="bake noise into uv textures: EXR, colour-mapped PNG/TIFF, normal map, GLB/OBJ",
        description="Bake noise into the mesh's uv atlas (made anew when the mesh has none: --atlas-mode). Every texel "
                    "touched by a triangle is evaluated at its surface point, filtered analytically by its own "
                    "footprint (the texel's Jacobian on the surface); empty texels are padded. The -o extension "
                    "picks the output: .exr raw noise (half float, channel 'noise'; linear data), .tx a tiled "
                    "mip-mapped texture (with --mipmaps), .png/.tif/.tiff the noise through --colormap, sRGB, "
                    "its colours filtered by the variance the texel filter removed.",
        epilog="layers: --preset NAME, --layers FILE (JSON), or one layer from --frequency/--bandwidth/"
               "--isotropy/--orientation/--seed (and --noise, --profile, --kernel: another family than Gabor "
               "noise's); with none of them, the 'granite' preset.\npresets "
               "(frequencies in cycles per bounding-box diagonal):\n"
               + "\n".join(f"  {name:9s} {desc}" for name, (desc, _) in PRESETS.items())
               + "\nlayers file: {\"units\": \"world\"|\"diagonal\", \"layers\": [{\"frequency\": 8, "
                 "\"bandwidth\": 1, \"orientation\": 0, \"isotropy\": 0, \"seed\": 0, \"weight\": 1}, ...]}")
    bake.add_argument("mesh", nargs="?", default=None,
                      help="a mesh file, or a bundled mesh name (default: straw_hat; with --session, the "
                           "session's mesh)")
    bake.add_argument("-o", "--output", action="append", metavar="FILE",
                      help="an output image; repeat for several (default: noisepaint-bake.exr and "
                           "noisepaint-bake.png); uvs on several UDIM tiles give a file per tile: <UDIM> in the "
                           "name is replaced, or .1001 etc. goes before the extension")
    bake.add_argument("--size", type=_integer(1, 65536, " texels per side"), default=2048, help="texels per side (default: %(default)s)")
    bake.add_argument("--session", metavar="FILE",
                      help="bake a paint session (.noisepaint, from `noisepaint paint`): its mesh, atlas, layers and "
                           "painted fields, at --size (the fields resampled)")
    bake.add_argument("--atlas", action="store_true",
                      help="ignore the file's uvs and make an atlas (for meshes whose uvs overlap, "
                           "tile or spread over UDIM tiles)")
    _atlas_mode_argument(bake)
    bake.add_argument("--wrap-uvs", action="store_true",
                      help="move the file's uv layout by whole tiles into the UDIM range (u 0..10, v >= 0) "
                           "when some of it lies outside (below 0, say); each tile keeps its content")
    _domain_arguments(bake, "surface: 2D noise in every tangent plane, seam-free; solid: 3D noise; uv: 2D noise "
                            "in the atlas, distortion-compensated; triplanar: 2D noise projected along x, y and z, "
                            "blended by the normal (default: %(default)s)")
    _layer_arguments(bake)
    bake.add_argument("--padding", default="infinite", type=_padding,
                      help="texels to fill around the charts, or 'infinite' (pull-push, every texel; default)")
    bake.add_argument("--no-filter", action="store_true", help="point samples instead of analytic filtering")
    bake.add_argument("--aa", type=_integer(1, 8), default=1, metavar="N",
                      help="with --no-filter: N x N point samples per texel, box-averaged (for comparison)")
    bake.add_argument("--filter-width", type=_number(0.0, 16.0), default=0.5,
                      help="the texel filter's Gaussian standard deviation, in texels (default: %(default)s)")
    bake.add_argument("--mipmaps", action="store_true",
                      help="bake every mip level procedurally (each with its own footprints) into the .exr/.tx")
    bake.add_argument("--colormap", default=None,
                      help="colour map for .png/.tif outputs: a matplotlib name, 'threshold' or 'bands' "
                           "(default: YlOrBr_r, or the session's; noise values -2.5..2.5 span the map)")
    bake.add_argument("--bits", type=int, choices=(8, 16), default=8, help="bits per channel of PNG/TIFF (default: 8)")
    bake.add_argument("--float", action="store_true", help="32-bit float EXR instead of half")
    bake.add_argument("--variance-channel", action="store_true",
                      help="add the surviving-variance channel 'variance' to .exr outputs")
    bake.add_argument("--normal-map", metavar="FILE", help="also write a tangent-space normal map (OpenGL, +y up; "
                                                            "linear: Non-Color in Blender) from the noise as a bump")
    bake.add_argument("--bump-strength", type=_number(0.0, 100.0), default=0.5,
                      help="the bump's typical slope for --normal-map (default: %(default)s)")
    bake.add_argument("--mesh-out", metavar="FILE",
                      help="write the mesh with uvs and textures wired: .glb, or .obj (+ .mtl); over UDIM tiles "
                           "a material per tile")
    bake.add_argument("--no-compensation", action="store_true",
                      help="uv domain: plain 2D noise in the atlas (frequency in cycles per uv unit)")
    bake.add_argument("--threads", type=_integer(1, 4096), default=None, help="worker threads (default: all cores)")
    bake.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    bake.set_defaults(func="bake")

    batch = sub.add_parser(
        "batch", help="bake a library of meshes, maps, sizes and UDIM tiles from a job file, on Dask",
        description="Run the bakes a job file lists (TOML or JSON: meshes or globs, layers, presets or sessions, "
                    "sizes, outputs with <UDIM> patterns; see docs/batch.md) as independent tiles on Dask "
                    "distributed: a local cluster of one worker process per core, or a running cluster with "
                    "--scheduler. The whole file is checked first: every error in it is listed and nothing runs. "
                    "A bake that fails (a broken mesh, a full disk, a worker that keeps dying) fails alone; the "
                    "rest go on. The files are those `noisepaint bake` writes with the same options.",
        epilog="exit status: 0 every bake done or skipped, 1 some failed (the table says why), 2 a job file "
               "with errors, 130 interrupted (what was done is kept: --resume goes on from there).")
    batch.add_argument("jobs", metavar="JOBS", help="the job file (.toml or .json)")
    batch.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler (tcp://host:8786) whose workers see the job's files at the "
                            "same paths (default: a local cluster)")
    batch.add_argument("--workers", type=_integer(1, 256), default=None,
                       help="worker processes of the local cluster (default: one per core)")
    batch.add_argument("--resume", action="store_true",
                       help="skip the bakes whose files exist as an earlier run of this job file wrote them, from "
                            "the same mesh, layers and options (JOBS.state.json records them)")
    batch.add_argument("--summary", metavar="JSON",
                       help="where the summary goes (default: JOBS.summary.json beside the job file)")
    batch.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    batch.set_defaults(func="batch")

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
    prev.add_argument("--spp", type=_integer(1, 4096), default=64, help="rays per pixel for --mode reference (default: %(default)s)")
    prev.add_argument("--width", type=_integer(1, 16384, " pixels"), default=1024, help="pixels (default: %(default)s)")
    prev.add_argument("--height", type=_integer(1, 16384, " pixels"), default=768, help="pixels (default: %(default)s)")
    prev.add_argument("--camera", metavar='"px,py,pz;fx,fy,fz;ux,uy,uz;fov"',
                      help="position; focal point; view-up; vertical field of view in degrees (pyvista's camera "
                           "model; default: frame the whole mesh)")
    _up_argument(prev)
    _atlas_mode_argument(prev)
    _domain_arguments(prev, "surface, solid, uv or triplanar, as in `noisepaint bake` (default: %(default)s)")
    prev.add_argument("--colormap", default="YlOrBr_r",
                      help="a matplotlib name, 'threshold' or 'bands' (default: %(default)s)")
    prev.add_argument("--filter-width", type=_number(0.0, 16.0), default=0.5,
                      help="the pixel filter's Gaussian standard deviation in pixels (default: %(default)s)")
    prev.add_argument("--exr", metavar="FILE", help="also write raw channels noise, coverage, footprint (world units)")
    prev.add_argument("--no-compensation", action="store_true",
                      help="uv domain: plain 2D noise in the atlas (frequency in cycles per uv unit)")
    prev.add_argument("--threads", type=_integer(1, 4096), default=None, help="worker threads (default: all cores)")
    _layer_arguments(prev)
    prev.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    prev.set_defaults(func="preview")

    comp = sub.add_parser(
        "compare", help="solid, surface, uv and triplanar noise side by side, measured on the surface",
        description="Render the same layers in each mode (filtered previews from one camera, and a close-up where "
                    "their local frequencies differ most) and measure each on tangent patches spread over the mesh: "
                    "the radial spectrum, the power below F0/2, the peak frequency and its spread over the surface, "
                    "the spectral lobe's angle to the direction field (anisotropic layers), the jump across uv seams. "
                    "Writes a figure (-o) and the numbers as JSON (--report; the schema is in docs/compare.md).",
        epilog="layers: as for `noisepaint bake`, except the single layer's defaults here: 64 cycles per bounding-box "
               "diagonal and isotropy 1 (patches must lie flat on the mesh: features small against its curvature); "
               "--frequency, when given, is per world unit as everywhere.")
    comp.add_argument("mesh", nargs="?", default="straw_hat",
                      help="a mesh file, or a bundled mesh name (default: %(default)s)")
    comp.add_argument("-o", "--output", default="noisepaint-compare.png", help="the figure, PNG (default: %(default)s)")
    comp.add_argument("--report", metavar="FILE", help="also write the measures as JSON")
    comp.add_argument("--modes", type=_modes(COMPARE_MODES), default=None,
                      help="comma-separated, of " + ", ".join(COMPARE_MODES) + " (default: all)")
    comp.add_argument("--patches", type=_integer(4, 4096), default=96,
                      help="tangent patches to keep (centres are drawn until half as many lie flat, up to eight "
                           "times as many; default: %(default)s)")
    comp.add_argument("--width", type=_integer(64, 2048, " pixels"), default=300,
                      help="each preview's width (default: %(default)s)")
    comp.add_argument("--height", type=_integer(64, 2048, " pixels"), default=240,
                      help="each preview's height (default: %(default)s)")
    _up_argument(comp)
    _atlas_mode_argument(comp)
    comp.add_argument("--threads", type=_integer(1, 4096), default=None, help="worker threads (default: all cores)")
    _layer_arguments(comp)
    comp.add_argument("-q", "--quiet", action="store_true", help="no progress display")
    comp.set_defaults(func="compare")

    an = sub.add_parser(
        "analyze", help="the noise families side by side: spectra, amplitudes, anisotropy, speed",
        description="Measure each noise on 2D tiles at one principal frequency: its image, its amplitude "
                    "distribution against the Gaussian, a periodogram, the power spectrum from averaged periodograms, "
                    "the radial spectrum, and a table of band-pass score, KS distance, excess kurtosis, axis "
                    "anisotropy and speed relative to Perlin noise (measured in the same run). Writes a figure (-o) "
                    "and the measures as JSON (--json; the keys are in docs/analyze.md).")
    an.add_argument("noises", nargs="*", metavar="NOISE",
                    help="noises to measure, of " + ", ".join(NOISE_NAMES) + " (default: all)")
    an.add_argument("-o", "--output", default="noisepaint-analysis.png", help="the figure, PNG (default: %(default)s)")
    an.add_argument("--json", metavar="FILE", help="also write the measures as JSON")
    an.add_argument("--frequency", type=_number(0.0, 0.25, above=True), default=1 / 32,
                    help="principal frequency in cycles per pixel (default: 1/32)")
    an.add_argument("--tiles", type=_integer(1, 10000), default=100,
                    help="tiles whose periodograms are averaged (default: %(default)s)")
    an.add_argument("--size", type=_integer(16, 4096, " pixels"), default=256,
                    help="pixels per tile side (default: %(default)s)")
    an.add_argument("--seed", type=_integer(0, 2 ** 32 - 1), default=0, help="random seed (default: %(default)s)")
    an.add_argument("--mesh", metavar="MESH",
                    help="also measure each noise on tangent patches of this mesh (a file or a bundled mesh's name): "
                         "3D noises sliced by the surface, Gabor and phasor noise as surface noise")
    an.add_argument("--mesh-frequency", type=_number(0.0, above=True), default=64.0,
                    help="the principal frequency on the mesh, cycles per bounding-box diagonal (default: %(default)s)")
    an.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    an.set_defaults(func="analyze")

    view = sub.add_parser(
        "view", help="open the viewer: the mesh in 3D beside its filtered preview (key p refreshes it)",
        description="An interactive pyvista window: left, the mesh with the noise per vertex (orbit, zoom); right, "
                    "the filtered preview of the left view, ray-cast with per-pixel footprints. Press p to render "
                    "the preview of the current view. Needs a display; --screenshot renders once off screen.")
    view.add_argument("mesh", nargs="?", default="straw_hat", help="a mesh file or a bundled mesh name")
    view.add_argument("--screenshot", metavar="PNG", help="render the window once off screen into this file")
    _up_argument(view)
    _layer_arguments(view)
    view.set_defaults(func="view")

    paint = sub.add_parser(
        "paint", help="open the paint window: paint noise layers, masks and directions onto a mesh",
        description="Open the paint window: the mesh with its noise as a texture at atlas resolution, a panel of "
                    "layers (noise, weight, visibility, painted fields) and brushes (mask, erase, frequency, "
                    "comb). Drag on the mesh to paint, beside it to orbit; P shows the filtered preview of the "
                    "view; Ctrl+S saves a session, which `noisepaint bake --session FILE` bakes. F1 in the "
                    "window lists every shortcut.")
    paint.add_argument("mesh", nargs="?", default=None,
                       help="a mesh file or a bundled mesh name (default: straw_hat; with --session, the "
                            "session's mesh)")
    paint.add_argument("--session", metavar="FILE", help="open a saved session (.noisepaint)")
    paint.add_argument("--atlas", action="store_true",
                       help="paint on a fresh xatlas atlas, not the file's uvs (uvs that overlap, mirror or span "
                            "several UDIM tiles)")
    paint.add_argument("--size", type=_integer(64, 8192, " texels per side"), default=None,
                       help="texels per side of the painted texture (default: 1024; a session opens at its own "
                            "size, or at this one with its painted fields resampled)")
    paint.add_argument("--threads", type=_integer(1, 1024), default=None,
                       help="worker threads (default: all cores)")
    paint.set_defaults(func="paint")

    meshes = sub.add_parser("meshes", help="list the bundled meshes",
                            description="List the meshes that come with noisepaint, by name and file: every "
                                        "command takes a name where it takes a mesh file.")
    meshes.set_defaults(func="meshes")
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM (what kill, timeout and CI send), raised where Python next runs, so that it
    cleans up as Ctrl-C does: the atlas worker stopped, temporary files and folders removed."""


def _on_sigterm(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one must not cut the clean-up short
    raise Terminated()


def _one_line_warnings(command):
    """Warnings as the command's own lines ("noisepaint bake: warning: ..."), not Python's
    file-and-source-line form."""
    def show(message, category, filename, lineno, file=None, line=None):
        print(f"noisepaint {command}: warning: {message}", file=sys.stderr if file is None else file)

    return show


def main(argv=None):
    import warnings

    parser = build_parser()
    try:
        args = parser.parse_args(_join_dashed_values(sys.argv[1:] if argv is None else list(argv)))
    except SystemExit as exc:  # --help, --version (0) or a bad argument (2, its line printed)
        return exc.code
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    from . import commands

    outputs = Outputs()
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    shown = warnings.showwarning
    warnings.showwarning = _one_line_warnings(args.command)
    try:
        status = getattr(commands, args.func)(args, outputs)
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
    except BrokenPipeError:  # `noisepaint inspect x | head`: the reader left, nothing to say
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        warnings.showwarning = shown
        signal.signal(signal.SIGTERM, previous)
    return status or 0


if __name__ == "__main__":
    sys.exit(main())
