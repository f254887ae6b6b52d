"""Filtered, unfiltered and supersampled previews: noise on a mesh seen by a camera.

Three modes, one pixel filter — a Gaussian of standard deviation ``filter_width`` pixels:

* ``filtered``: one ray per pixel; the noise evaluated with the pixel's footprint (ray
  differentials on the hit triangle), so each kernel is filtered analytically by the pixel's
  Gaussian — the image the supersampled one converges to, at the cost of one sample.
* ``unfiltered``: one ray per pixel, point-sampled noise: what aliasing looks like.
* ``reference``: ``spp`` rays per pixel at Gaussian-distributed offsets (the same filter),
  point-sampled noise averaged: the ground truth ``filtered`` must match.

Silhouettes and depth steps are supersampled in every mode (no texture filter fixes a
geometric edge): pixels whose neighbours differ in hit or depth get ``edge_samples``² rays on a
Gaussian-weighted grid. Colour: the noise through a colour map — filtered by the variance the
pixel filter removed, as in bakes — times a headlight Lambert term, over a plain background;
the samples of a pixel are averaged in linear light and the image is sRGB-encoded.

>>> import noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("sphere"))
>>> layers = nzp.Layers.single(frequency=4.0, isotropy=1.0)
>>> result = nzp.preview(surface, layers, nzp.Camera.framing(surface, 80, 60))
>>> result.image.shape, result.image.dtype.name, float(result.coverage.max())
((60, 80, 3), 'float32', 1.0)
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import _validate as V
from . import fields, resources
from .noise.layers import DOMAINS, Layers
from .raycast import Camera, pixels

__all__ = ["preview", "PreviewResult", "MODES"]

MODES = ("filtered", "unfiltered", "reference")


@dataclass
class PreviewResult:
    """image (h, w, 3) sRGB in [0, 1]; noise (h, w): the pixel's noise value (coverage-weighted
    mean over its samples; 0 where nothing was hit); coverage (h, w): the fraction of the pixel
    filter on the mesh; footprint (h, w): the pixel's size on the surface in world units
    (sqrt of the footprint's area; 0 off the mesh); variance (h, w): surviving variance fraction."""

    image: np.ndarray
    noise: np.ndarray
    coverage: np.ndarray
    footprint: np.ndarray
    variance: np.ndarray
    camera: Camera
    mode: str


def _edges(hits, components: np.ndarray) -> np.ndarray:
    """Pixels at silhouettes, depth steps and meeting lines: a 4-neighbour differs in hit, its hit
    point is farther than twice the footprint's step along that axis predicts (on a continuous
    surface the distance to the camera changes by at most |dP/dx| per pixel, however grazing), or
    it lies on another piece of the surface (`components`, per face: pieces connected through
    edges), whose noise does not continue this one's (eyes set in a head: no depth step)."""
    hit = hits.hit
    piece = np.where(hits.face >= 0, components[np.maximum(hits.face, 0)], -1)
    fp = hits.samples.footprints
    dist = np.full(hit.size, np.inf)
    dist[hits.index] = hits.t * np.linalg.norm(hits.rays, axis=1)
    dist = dist.reshape(hit.shape)
    edge = np.zeros(hit.shape, bool)
    for axis, column in ((0, 1), (1, 0)):  # rows step in y (dP/dy), columns in x (dP/dx)
        step = np.zeros(hit.size)
        step[hits.index] = np.linalg.norm(fp[:, :, column], axis=1)
        step = step.reshape(hit.shape)
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis], b[axis] = slice(1, None), slice(None, -1)
        a, b = tuple(a), tuple(b)
        diff = hit[a] != hit[b]
        both = hit[a] & hit[b]
        with np.errstate(invalid="ignore"):
            jump = both & (np.abs(dist[a] - dist[b]) > 2.0 * np.maximum(step[a], step[b]))
        mark = diff | jump | (both & (piece[a] != piece[b]))
        edge[a] |= mark
        edge[b] |= mark
    return edge


def preview(surface, layers: Layers | None = None, camera: Camera | None = None, *, mode: str = "filtered",
            spp: int = 16, domain: str = "surface", directions=None, compensate: bool = True,
            filter_width: float = 0.5, cmap: str = "YlOrBr_r", background=(1.0, 1.0, 1.0), edge_samples: int = 4,
            seed: int = 0, threads=None, progress: bool = False, sharpness: float = 4.0) -> PreviewResult:
    """Render `layers` (default: the granite preset) on `surface` as `camera` sees it.

    mode: 'filtered' (default), 'unfiltered' or 'reference' (spp Gaussian-jittered samples per
    pixel). domain: 'surface', 'solid', 'uv' or 'triplanar' (its blend: ``sharpness``).
    directions: as in :func:`noisepaint.bake`.
    progress: a progress bar over the passes (one per reference sample, or the primary rays and
    the silhouette samples).
    """
    from .progress import bar as progress_bar

    from . import colormaps

    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if domain not in DOMAINS:
        raise ValueError(f"domain must be one of {DOMAINS}, got {domain!r}")
    spp = V.integer("spp", spp, 1, 4096)
    sharpness = V.positive("sharpness", sharpness, upper=64.0)
    edge_samples = V.integer("edge_samples", edge_samples, 1, 16)
    bg = np.asarray(background, np.float64)
    if bg.shape != (3,) or not np.isfinite(bg).all():
        raise ValueError(f"background must be 3 numbers in [0, 1], got {background!r}")
    if layers is None:
        layers = Layers.preset("granite")
    if not isinstance(layers, Layers):
        raise ValueError(f"layers must be a noisepaint.Layers, got {type(layers).__name__}")
    if camera is None:
        camera = Camera.framing(surface)
    if not isinstance(camera, Camera):
        raise ValueError(f"camera must be a noisepaint.Camera, got {type(camera).__name__}")
    colormaps.apply(np.zeros(1), cmap=cmap)
    resources.require(resources.preview_bytes(camera.width, camera.height, mode),
                      f"a {camera.width} x {camera.height} {mode} preview", "render a smaller image")
    # plain uv noise lives in uv units: a preset's "per diagonal" is then the uv square's diagonal
    layers = layers.resolve(math.sqrt(2.0) if domain == "uv" and not compensate else surface.diagonal).bind(surface)
    field = fields.for_layers(surface, directions, layers, domain)
    layers = layers.for_field(field)
    compensate = compensate and domain == "uv"
    J = None
    if domain == "uv":  # per corner, once: the passes below all use them
        surface.require_uvs("a uv-domain preview")
        if compensate:
            J = fields.corner_uv_jacobians(surface, field)
    W, H = camera.width, camera.height
    filtered = mode == "filtered"

    def shade(hits, value, var):
        """Linear-light colour of the hits: colour map times a headlight Lambert term (samples
        of a pixel are averaged in linear light, as light is; the image is encoded at the end)."""
        d = hits.rays / np.linalg.norm(hits.rays, axis=1, keepdims=True)
        lam = np.abs(np.einsum("kd,kd->k", hits.samples.normals, d))
        rgb = colormaps.srgb_to_linear(colormaps.apply(value, var, cmap=cmap))
        return rgb * (0.25 + 0.75 * lam)[:, None]

    def render_points(x, y, width=filter_width):
        """(value, variance, colour, hit) per ray through image points x, y, each filtered by a
        Gaussian of `width` pixels (filtered mode)."""
        hits = pixels(surface, camera, x, y, field=field if domain == "surface" else None, face_jacobians=J,
                        uv=domain == "uv")
        sel = hits.index
        n = len(x)
        value = np.zeros(n)
        var = np.ones(n)
        colour = np.zeros((n, 3))
        if len(sel):
            v, sv = layers.evaluate(hits.samples, domain, filtered=filtered, compensate=compensate,
                                    filter_width=width, return_variance=True, threads=threads, sharpness=sharpness)
            value[sel] = v
            var[sel] = sv
            colour[sel] = shade(hits, v, None if mode != "filtered" else sv)
        return value, var, colour, hits

    ys, xs = np.mgrid[0:H, 0:W]
    px, py = xs.ravel() + 0.5, ys.ravel() + 0.5
    npx = W * H
    rng = np.random.default_rng(seed)
    passes = spp if mode == "reference" else 1 + edge_samples ** 2
    bar = progress_bar(total=passes, desc=f"preview {mode}", unit="pass", disable=not progress)
    if mode == "reference":
        acc_v = np.zeros(npx)
        acc_c = np.zeros((npx, 3))
        acc_w = np.zeros(npx)
        for k in range(spp):
            off = rng.standard_normal((npx, 2)) * filter_width
            v, _, c, hits = render_points(px + off[:, 0], py + off[:, 1])
            h = hits.hit.astype(np.float64)
            acc_v += v * h
            acc_c += c
            acc_w += h
            bar.update()
        coverage = acc_w / spp
        with np.errstate(invalid="ignore", divide="ignore"):
            noise = np.where(acc_w > 0, acc_v / np.maximum(acc_w, 1), 0.0)
        colour = acc_c / spp
        variance = np.ones(npx)
        centre = pixels(surface, camera)
    else:
        value, var, colour, centre = render_points(px, py)
        centre = dataclasses.replace(centre, face=centre.face.reshape(H, W))  # image-shaped, for edge detection
        coverage = centre.hit.reshape(-1).astype(np.float64)
        noise = value
        variance = var
        edge = _edges(centre, surface.face_components).ravel()
        if not (edge.any() and edge_samples > 1):
            bar.total = 1
        bar.update()
        if edge.any() and edge_samples > 1:
            idx = np.flatnonzero(edge)
            g = (np.arange(edge_samples) + 0.5) / edge_samples * 4.0 - 2.0   # +-2 std of the filter
            gx, gy = np.meshgrid(g, g)
            offs = np.stack([gx.ravel(), gy.ravel()], axis=1) * filter_width
            wts = np.exp(-0.5 * (offs ** 2).sum(axis=1) / filter_width ** 2)
            wts /= wts.sum()
            # the weighted grid is most of the pixel's Gaussian already (its variance per axis,
            # 0.79 of it at 4 x 4): each sub-sample is filtered by the rest, so that grid and
            # filter together are the pixel's filter, not a blur on top of it
            grid = float(wts @ offs[:, 0] ** 2)
            rest = math.sqrt(max(filter_width ** 2 - grid, (0.25 * filter_width) ** 2))
            acc_v = np.zeros(len(idx))
            acc_c = np.zeros((len(idx), 3))
            acc_w = np.zeros(len(idx))
            acc_s = np.zeros(len(idx))
            for (ox, oy), wt in zip(offs, wts):
                v, sv, c, hits = render_points(px[idx] + ox, py[idx] + oy, rest)
                h = hits.hit.astype(np.float64)
                acc_v += wt * v * h
                acc_s += wt * sv * h
                acc_c += wt * c
                acc_w += wt * h
                bar.update()
            coverage[idx] = acc_w
            with np.errstate(invalid="ignore", divide="ignore"):
                noise[idx] = np.where(acc_w > 0, acc_v / np.maximum(acc_w, 1e-300), 0.0)
                variance[idx] = np.where(acc_w > 0, acc_s / np.maximum(acc_w, 1e-300), 1.0)
            colour[idx] = acc_c
    bar.close()
    image = np.empty((npx, 3))
    image[:] = bg
    on = coverage > 0  # encode only where the mesh shows; elsewhere the background as given
    image[on] = colormaps.linear_to_srgb(colour[on] + (1.0 - coverage[on])[:, None] *
                                         colormaps.srgb_to_linear(bg)[None, :])
    fp = centre.samples.footprints
    fpa = np.zeros(npx)
    fpa[centre.index] = np.nan_to_num(np.sqrt(np.linalg.norm(np.cross(fp[:, :, 0], fp[:, :, 1]), axis=1)), nan=0.0)
    return PreviewResult(np.clip(image, 0, 1).reshape(H, W, 3).astype(np.float32),
                         noise.reshape(H, W).astype(np.float32), coverage.reshape(H, W).astype(np.float32),
                         fpa.reshape(H, W).astype(np.float32), variance.reshape(H, W).astype(np.float32),
                         camera, mode)
