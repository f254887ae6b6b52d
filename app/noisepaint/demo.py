"""The demo: solid versus surface Gabor noise on a bundled mesh, and 2D swatches with their
spectra, in one picture. `noisepaint demo` runs it."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from . import analysis
from .data import mesh_path
from .io_util import atomic_path
from .noise.layers import Layers
from .samples import Samples, vertices


def _load(path: Path, min_faces: int):
    """The mesh as a Surface, subdivided until it has `min_faces` (per-vertex noise then
    interpolates smoothly)."""
    import trimesh

    from .meshio import load_surface
    from .surface import Surface

    surface = load_surface(path)
    if len(surface.faces) >= min_faces:
        return surface
    v, f = surface.vertices, surface.faces
    while len(f) < min_faces:
        v, f = trimesh.remesh.subdivide(v, f)
    return Surface(v, f, name=surface.name, source=surface.source)


def _azimuthal(points, normals, up=(0.0, 1.0, 0.0), centre=(0.0, 0.0, 0.0)):
    """Directions around the vertical axis through `centre` (a straw-like flow); a fixed
    direction where that one has no tangential part (on the axis, or along the normal)."""
    d = np.cross(points - np.asarray(centre), np.asarray(up, np.float64))
    for fallback in ([1.0, 0.0, 0.3], [0.3, 1.0, 0.0]):
        tangential = d - np.sum(d * normals, axis=1, keepdims=True) * normals
        d[np.linalg.norm(tangential, axis=1) < 1e-3] = fallback
    return d


def render_offscreen(poly, size, view=(0.0, 1.5, 2.2), up=(0.0, 1.0, 0.0), **mesh_kwargs):
    """A white-background off-screen pyvista render (size x size, RGB array) of `poly`, looking
    at its bounding box's centre from `view` (world axes) times the half-diagonal, `up` the
    view-up; mesh_kwargs go to add_mesh."""
    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkLogger

    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)  # no "bad X server" chatter off screen
    plotter = pv.Plotter(off_screen=True, window_size=(size, size))
    plotter.set_background("white")
    plotter.add_mesh(poly, **mesh_kwargs)
    lo, hi = np.array(poly.bounds[::2]), np.array(poly.bounds[1::2])
    centre = 0.5 * (lo + hi)
    radius = 0.5 * np.linalg.norm(hi - lo)
    plotter.camera.focal_point = centre
    plotter.camera.position = centre + radius * np.array(view)
    plotter.camera.up = tuple(up)
    plotter.camera.view_angle = 30.0
    image = plotter.screenshot(return_img=True)
    plotter.close()
    return image


def _render(mesh, scalars, cmap, size, frame):
    import pyvista as pv

    faces = np.c_[np.full(len(mesh.faces), 3), mesh.faces].ravel()
    poly = pv.PolyData(np.asarray(mesh.vertices), faces)
    poly.point_data["noise"] = scalars
    right, up, front = frame
    return render_offscreen(poly, size, view=1.5 * up + 2.2 * front, up=tuple(up), scalars="noise", cmap=cmap,
                            clim=(-2.5, 2.5), smooth_shading=True,
                            show_scalar_bar=False, ambient=0.25, diffuse=0.8, specular=0.1)


DEMO_FREQUENCY = 45.0  # cycles per bounding-box diagonal: 9 per unit on the straw hat


def run_demo(out="noisepaint-demo.png", mesh="straw_hat", frequency=None, bandwidth=1.0, seed=0, size=480,
             progress=True, up="auto"):
    """Render the demo picture to `out` (PNG). Returns the output path.

    Top row: the mesh with isotropic solid noise, isotropic surface noise, and surface noise
    along a direction field around the vertical axis. Bottom row: anisotropic and isotropic 2D
    noise swatches and the measured power spectrum of the first against the analytic lobes.
    Vertex colours are filtered analytically to the vertex spacing.

    frequency : cycles per world unit on the mesh (default: DEMO_FREQUENCY per bounding-box
        diagonal, so any mesh shows the same number of features)
    up : the mesh's up axis, as for Camera.framing ("auto": noisepaint.upaxis)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .progress import bar as progress_bar

    from . import upaxis

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise ValueError(f"the demo writes a PNG picture; got {out}")
    path = mesh_path(mesh)
    steps = progress_bar(total=7, desc="noisepaint demo", unit="step", disable=not progress)
    m = _load(path, 100_000)
    axis = upaxis.up_axis(m)[0] if up == "auto" else upaxis.parse_up(up)
    u, front = np.array(upaxis.AXES[axis]), np.array(upaxis.AXES[upaxis.front_of(axis)])
    frame = (np.cross(u, front), u, front)
    if frequency is None:
        frequency = DEMO_FREQUENCY / m.diagonal
    at = vertices(m)  # filtered to the vertex spacing
    steps.update()
    iso = Layers.single(frequency=frequency, bandwidth=bandwidth, isotropy=1.0, seed=seed)
    # orientation 90 degrees from the field: stripes run along it, like straw around the hat
    straw = Layers.single(frequency=frequency, bandwidth=bandwidth, orientation=math.pi / 2, isotropy=0.08, seed=seed)
    solid = iso.evaluate(at, "solid")
    surface = iso.evaluate(at, "surface")
    centre = m.centre
    flow = straw.evaluate(dataclasses.replace(at, directions=_azimuthal(at.positions, at.normals, u, centre)),
                          "surface")
    steps.update()
    renders = []
    for values in (solid, surface, flow):
        renders.append(_render(m, values, "YlOrBr_r", size, frame))
        steps.update()
    # 2D swatches and a spectrum
    n = 256
    ys, xs = np.mgrid[0:n, 0:n] / n
    grid = np.c_[xs.ravel(), ys.ravel()]
    f2 = 16.0
    aniso2 = Layers.single(frequency=f2, bandwidth=bandwidth, orientation=math.radians(30), seed=seed)
    iso2 = Layers.single(frequency=f2, bandwidth=bandwidth, isotropy=1.0, seed=seed)

    def swatch(layers, uv):
        return layers.evaluate(Samples(uvs=uv), "uv", filtered=False, compensate=False).reshape(n, n)

    sw_a = swatch(aniso2, grid)
    sw_i = swatch(iso2, grid)
    tiles = np.array([swatch(aniso2, grid * 2.0 + [5.0 * k, 3.0 * k]) for k in range(8)])
    fx, fy, S = analysis.power_spectrum(tiles, 2.0 / n)
    Sa = analysis.gabor_spectrum(fx, fy, f2, bandwidth, math.radians(30))
    steps.update()

    fig, axes = plt.subplots(2, 3, figsize=(12, 8.4), dpi=100)
    titles = ["solid noise (isotropic)", "surface noise (isotropic)", "surface noise along a direction field"]
    for ax, img, title in zip(axes[0], renders, titles):
        ax.imshow(img)
        ax.set_title(title, fontsize=11)
    axes[1, 0].imshow(sw_a, cmap="gray", vmin=-2.5, vmax=2.5, origin="lower", extent=(0, 1, 0, 1))
    axes[1, 0].set_title(f"2D anisotropic, F0 = {f2:g}, 30°", fontsize=11)
    axes[1, 1].imshow(sw_i, cmap="gray", vmin=-2.5, vmax=2.5, origin="lower", extent=(0, 1, 0, 1))
    axes[1, 1].set_title("2D isotropic", fontsize=11)
    lim = 2.2 * f2
    keep_x, keep_y = np.abs(fx) <= lim, np.abs(fy) <= lim
    axes[1, 2].imshow(np.log10(S[np.ix_(keep_y, keep_x)] + 1e-6), cmap="magma", origin="lower",
                      extent=(fx[keep_x][0], fx[keep_x][-1], fy[keep_y][0], fy[keep_y][-1]), vmin=-4)
    axes[1, 2].contour(fx[keep_x], fy[keep_y], Sa[np.ix_(keep_y, keep_x)],
                       levels=[0.5 * Sa.max()], colors="cyan", linewidths=1.0)
    axes[1, 2].set_title("measured spectrum, analytic half-max (cyan)", fontsize=11)
    axes[1, 2].set_xlabel("cycles / unit")
    for ax in axes.ravel()[:5]:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(f"noisepaint — Gabor noise on {path.stem}: F0 = {frequency:.3g} cycles/unit, "
                 f"{bandwidth:g} octave, filtered per vertex", fontsize=13)
    fig.tight_layout()
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    steps.update()
    steps.close()
    return out
