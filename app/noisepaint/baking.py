"""Bake noise into uv textures: atlas rasterisation, per-texel footprints, padding, mip levels.

Every texel a bilinear lookup inside a chart can read — its centre within one texel of a uv
triangle — is a sample (rasterised in C++, ``noisepaint._core.rasterize``): its surface point is
the texel centre mapped through that triangle (on the triangle's extended plane for border
texels, so lookups across a chart border interpolate), with the interpolated position, shading
normal, uv and direction there. Texels inside two triangles (overlapping uvs) warn. Its footprint is
the Jacobian of that point with respect to the texel: the face's dP/d(u, v) times the texel size
in uv (1/width, -1/height; rows run down while v runs up). Each layer is evaluated in the chosen
domain with that footprint — so every texel is filtered analytically by its own footprint — and
mip level k is evaluated the same way at its own size, not box-filtered from level 0.

* ``surface``: seam-free by construction: both sides of a uv seam are the same surface point.
* ``solid``: the same, with features fixed in space.
* ``uv``: 2D noise in the atlas; with ``compensate`` (the default) each texel passes its face's
  uv Jacobian, so the pattern keeps its size (cycles per world unit) and orientation on the
  surface; without it, frequencies are cycles per uv unit and the atlas's distortion shows.

Texels no triangle touches are padding: filled by pull-push (``padding="infinite"``, the
default: every texel gets a value, so box-filtered mips and bilinear lookups never read black)
or from the nearest covered texel up to N texels away (``padding=N``).

Images are arrays (height, width) with row 0 at the top (v = 1), as image files store them.

>>> import noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))
>>> result = nzp.bake(surface, nzp.Layers.single(frequency=3.0, isotropy=1.0), size=64)
>>> result.value.shape, result.value.dtype.name, bool(np.isfinite(result.value).all())
((64, 64), 'float32', True)
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from . import _core
from . import _validate as V
from . import fields
from . import resources
from . import samples as S
from .noise.layers import DOMAINS, Layers
from .udim import layout as _udim_layout
from .udim import tiles as udim_tiles  # noqa: F401 (part of this module's API)

__all__ = ["bake", "plan_bake", "BakePlan", "bake_tiles", "udim_tiles", "BakeResult", "BakeLevel", "pad", "normal_map", "DOMAINS"]


@dataclass
class BakeLevel:
    """One mip level: the noise (normalised: zero mean, unit variance before filtering), the
    surviving variance fraction (None unless asked for), and coverage (2 texel centre on a
    triangle, 1 texel square touches one, 0 padding)."""

    value: np.ndarray
    variance: np.ndarray | None
    cover: np.ndarray

    @property
    def size(self) -> tuple[int, int]:
        return self.value.shape[1], self.value.shape[0]


@dataclass
class BakeResult:
    levels: list[BakeLevel]
    domain: str
    filtered: bool
    layers: Layers            # frequencies resolved to cycles per world unit
    surface: object = None    # the surface baked: the given one, or it with the atlas the bake made
    options: dict = field(default_factory=dict)

    @property
    def value(self) -> np.ndarray:
        return self.levels[0].value

    @property
    def variance(self) -> np.ndarray | None:
        return self.levels[0].variance

    @property
    def cover(self) -> np.ndarray:
        return self.levels[0].cover


def _size_of(size) -> tuple[int, int]:
    if isinstance(size, (numbers.Integral, np.integer)) and not isinstance(size, bool):
        w = h = int(size)
    else:
        try:
            w, h = (int(s) for s in size)
        except (TypeError, ValueError):
            raise ValueError(f"size must be an integer or (width, height), got {size!r}") from None
    if not (1 <= w <= 65536 and 1 <= h <= 65536):
        raise ValueError(f"texture size must be between 1 and 65536 texels per side, got {w} x {h}")
    return w, h


def _check_tile(surface, udim):
    tiles = udim_tiles(surface)
    if not tiles:
        lay = _udim_layout(surface)
        raise ValueError(f"{surface.name}: no face's uvs lie in the UDIM range (u 0..10, v >= 0; they span "
                         f"u {lay.lo[0]:.3g}..{lay.hi[0]:.3g}, v {lay.lo[1]:.3g}..{lay.hi[1]:.3g}): move them "
                         "into it (udim.wrap, `noisepaint bake --wrap-uvs`) or make an atlas (surface.with_atlas(), "
                         "`--atlas`)")
    if udim is None:
        if len(tiles) > 1:
            raise ValueError(f"{surface.name}: its uvs span UDIM tiles {tiles}; bake one with udim=N (or all with "
                             "bake_tiles), or make one atlas with surface.with_atlas() "
                             "(`noisepaint bake --atlas`)")
        return tiles[0]
    if isinstance(udim, bool) or not isinstance(udim, (numbers.Integral, np.integer)) or int(udim) not in tiles:
        raise ValueError(f"udim must be one of the surface's UDIM tiles {tiles}, got {udim!r}")
    return int(udim)


def bake(surface, layers=None, *, size=2048, domain: str = "surface", filtered: bool = True, aa: int = 1,
         padding="infinite", mipmaps: bool = False, directions=None, compensate: bool = True,
         variance: bool = False, filter_width: float = 0.5, threads=None, tile: int = 512,
         udim: int | None = None, progress: bool = False, sharpness: float = 4.0) -> BakeResult:
    """Bake `layers` (a :class:`Layers`, default the ``granite`` preset) on `surface`.

    Parameters
    ----------
    size : int or (width, height) in texels.
    domain : ``"surface"`` (default), ``"solid"``, ``"uv"`` or ``"triplanar"`` (three axis
        projections blended by the normal, ``sharpness`` the blend's exponent: see
        :mod:`noisepaint.noise.triplanar`).
    filtered : filter every texel analytically by its footprint (default). False: point samples.
    aa : with ``filtered=False``, average aa x aa point samples per texel (box filter) — for
        comparison with the analytic filter.
    padding : ``"infinite"`` (pull-push; default) or a number of texels (0: none; empty texels 0).
    mipmaps : also bake every mip level down to 1 x 1, each with its own footprints.
    directions : a :class:`~noisepaint.fields.DirectionField` or a 3-vector axis for anisotropic
        layers (default: the y axis for surface noise; the charts' u axis for uv noise).
    compensate : uv domain: pass the uv Jacobians (pattern uniform on the surface).
    variance : also return the surviving variance fraction (for colour-map filtering).
    filter_width : the pixel filter's standard deviation in texels.
    threads : worker threads (default all cores). tile : texels are processed in bands of whole
        rows of about tile² texels (bounds memory).
    udim : the UDIM tile to bake (1001 + u + 10 v), needed when the uvs span several;
        :func:`bake_tiles` bakes them all.
    progress : show a progress bar (texels done, time left).

    A surface without uvs is baked with an xatlas atlas (``surface.with_atlas``), which the
    result's ``surface`` carries.
    """
    from .progress import bar as progress_bar

    plan = plan_bake(surface, layers, size=size, domain=domain, filtered=filtered, aa=aa, padding=padding,
                     mipmaps=mipmaps, directions=directions, compensate=compensate, variance=variance,
                     filter_width=filter_width, threads=threads, udim=udim, progress=progress, sharpness=sharpness)
    tile = V.integer("tile", tile, 16, 8192)
    bar = progress_bar(total=plan.texels, desc=f"bake {domain}", unit="texel", unit_scale=True, disable=not progress,
                       smoothing=0.1)
    levels = []
    try:
        for level, (w, h) in enumerate(plan.sizes):
            tris = plan.triangles(level)
            value = np.zeros((h, w), np.float32)
            var = np.ones((h, w), np.float32) if plan.variance else None
            cover = np.zeros((h, w), np.uint8)
            # bands of whole rows, about tile² texels each: a band is contiguous in the images
            rows = max(1, min(h, (tile * tile) // w))
            overlapping = 0
            for y0 in range(0, h, rows):
                y1 = min(h, y0 + rows)
                v, sv, c, overlaps = plan.rows(level, y0, y1, triangles=tris)
                value[y0:y1], cover[y0:y1] = v, c
                if var is not None:
                    var[y0:y1] = sv
                overlapping += overlaps
                bar.update(w * (y1 - y0))
            levels.append(plan.finish(level, value, var, cover, overlapping))
    finally:
        bar.close()
    return plan.result(levels)


@dataclass
class BakePlan:
    """A bake resolved before its first texel: the surface (with its atlas), the layers bound to
    it, the direction field and Jacobians, the mip sizes. :func:`bake` is ``rows`` over bands of
    every level, ``finish`` per level and ``result``; a batch bake runs the same steps as
    separate tasks, so its files are those of ``noisepaint bake``."""

    surface: object
    layers: Layers
    domain: str
    filtered: bool
    aa: int
    padding: object
    variance: bool
    filter_width: float
    threads: object
    sharpness: float
    compensate: bool
    udim: int
    field: object
    jacobians: np.ndarray | None
    sizes: list

    @property
    def texels(self) -> int:
        """Texels of every level."""
        return sum(w * h for w, h in self.sizes)

    def triangles(self, level: int):
        w, h = self.sizes[level]
        return S.texel_triangles(self.surface, w, h, self.udim)

    def samples(self, level: int, y0: int, y1: int, *, triangles=None):
        """The texel samples of rows y0..y1 of mip level `level` (a :class:`~noisepaint.samples.Texels`)."""
        w, h = self.sizes[level]
        return S.texels(self.surface, w, h, rows=(y0, y1), udim=self.udim,
                        triangles=self.triangles(level) if triangles is None else triangles,
                        field=self.field if self.domain == "surface" else None, face_jacobians=self.jacobians,
                        threads=self.threads)

    def rows(self, level: int, y0: int, y1: int, *, triangles=None, texels=None):
        """Rows y0..y1 of mip level `level`: value, surviving variance (None unless the plan
        keeps it) and coverage, each (y1 - y0, width), before padding; and how many texels
        two triangles claim. `texels`: those rows' samples, when they are at hand."""
        w, h = self.sizes[level]
        value = np.zeros((y1 - y0) * w, np.float32)
        var = np.ones((y1 - y0) * w, np.float32) if self.variance else None
        cover = np.zeros((y1 - y0) * w, np.uint8)
        tex = self.samples(level, y0, y1, triangles=triangles) if texels is None else texels
        if len(tex):
            jacobians = self.domain == "uv" and self.compensate
            v, sv = _evaluate(self.layers, self.domain, tex.samples, self.filtered, jacobians, self.aa, self.variance,
                              self.filter_width, self.threads, self.sharpness)
            at = tex.index - y0 * w
            value[at], cover[at] = v, tex.cover
            if var is not None:
                var[at] = sv
        shape = (y1 - y0, w)
        return value.reshape(shape), None if var is None else var.reshape(shape), cover.reshape(shape), tex.overlaps

    def finish(self, level: int, value, var, cover, overlapping: int = 0) -> BakeLevel:
        """A level's images, all rows filled: padded in place (a warning first where level 0's
        uvs overlap)."""
        filled = cover > 0
        if level == 0 and overlapping > 1e-3 * max(1, int(filled.sum())) and self.domain != "uv":
            self._warn_overlaps(overlapping, filled)
        pad([value] + ([var] if var is not None else []), filled, self.padding)
        return BakeLevel(value, var, cover)

    def _warn_overlaps(self, overlapping: int, filled: np.ndarray) -> None:
        import warnings

        from .surface import SurfaceWarning

        w, h = self.sizes[0]
        share = f"{overlapping} texels ({100 * overlapping / filled.sum():.1f} % of the covered ones)"
        info = self.surface.atlas_info
        if info is None:  # the file's own uvs
            why = ("lie in overlapping uv triangles (mirrored or stacked charts): a "
                   f"{self.domain} bake holds one side's noise there; make a fresh atlas (surface.with_atlas(), "
                   "`noisepaint bake --atlas`) for both")
        else:  # an atlas made here: charts closer than the texels of this size reach
            why = (f"are reached from two charts: the atlas was packed for {info['resolution']} texels with "
                   f"{info['padding']} of padding, and at {w} x {h} its charts lie closer than a texel; "
                   f"bake at {info['resolution']} or more, or make the atlas for this size "
                   f"(surface.with_atlas(resolution={max(w, h)}))")
        warnings.warn(f"{self.surface.name}: {share} {why}", SurfaceWarning, stacklevel=4)

    def result(self, levels: list) -> BakeResult:
        return BakeResult(levels, self.domain, self.filtered, self.layers, self.surface,
                          {"size": self.sizes[0], "padding": self.padding, "aa": self.aa,
                           "compensate": self.compensate, "udim": self.udim, "filter_width": self.filter_width,
                           "directions": self.field, "sharpness": self.sharpness})


def plan_bake(surface, layers=None, *, size=2048, domain: str = "surface", filtered: bool = True, aa: int = 1,
              padding="infinite", mipmaps: bool = False, directions=None, compensate: bool = True,
              variance: bool = False, filter_width: float = 0.5, threads=None, udim: int | None = None,
              progress: bool = False, sharpness: float = 4.0) -> BakePlan:
    """What :func:`bake` resolves before its first texel (its arguments checked, the atlas made
    where the surface has none), as a :class:`BakePlan`."""
    if domain not in DOMAINS:
        raise ValueError(f"domain must be one of {DOMAINS}, got {domain!r}")
    sharpness = V.positive("sharpness", sharpness, upper=64.0)
    width, height = _size_of(size)
    resources.require(resources.bake_bytes(width, height, mipmaps=mipmaps, variance=variance),
                      f"a {width} x {height} bake" + (" with its mip levels" if mipmaps else ""),
                      "bake a smaller size" + ("" if not variance else ", or without the variance"))
    aa = V.integer("aa", aa, 1, 16)
    if aa > 1 and filtered:
        raise ValueError("aa (supersampling) compares point samples with the analytic filter: use it with "
                         "filtered=False")
    padding = _padding_of(padding)
    if layers is None:
        layers = Layers.preset("granite")
    if not isinstance(layers, Layers):
        raise ValueError(f"layers must be a noisepaint.Layers, got {type(layers).__name__}")
    if not surface.has_uvs:
        surface = surface.with_atlas(resolution=max(width, height), progress=progress)
    udim = _check_tile(surface, udim)
    # plain uv noise lives in uv units: a preset's "per diagonal" is then the uv square's diagonal
    layers = layers.resolve(math.sqrt(2.0) if domain == "uv" and not compensate else surface.diagonal).bind(surface)
    field_ = fields.for_layers(surface, directions, layers, domain)
    layers = layers.for_field(field_)
    J = fields.corner_uv_jacobians(surface, field_) if domain == "uv" and compensate else None
    if not filtered:
        _check_point_samples(surface, layers, domain, compensate, width, height, aa)
    sizes = [(width, height)]
    while mipmaps and sizes[-1] != (1, 1):
        w, h = sizes[-1]
        sizes.append((max(1, w // 2), max(1, h // 2)))
    return BakePlan(surface, layers, domain, filtered, aa, padding, variance, filter_width, threads, sharpness,
                    compensate, udim, field_, J, sizes)


ALIASING_CYCLES = 0.5   # cycles per point sample above which an unfiltered bake warns that it aliases
REFUSED_CYCLES = 1000.0  # and above which it is refused: nothing of the noise is left in it


def _check_point_samples(surface, layers, domain, compensate, width, height, aa):
    """An unfiltered bake samples the noise once per texel (aa² times with aa): the cycles per
    sample on the mean texel of the surface (its area over the texels its uvs cover) of the
    finest layer decide whether it is nothing but aliasing (refused, before any work), and of the
    finest octave of any layer whether it aliases (a warning)."""
    if domain == "uv" and not compensate:  # frequencies per uv unit
        step = 1.0 / (max(width, height) * aa)
    else:
        uv_area = float(np.abs(surface.uv_areas).sum())
        if not uv_area > 0:
            return
        step = math.sqrt(surface.area / (uv_area * width * height)) / aa
    frequency = layers.max_frequency
    cycles = frequency * step
    if cycles > REFUSED_CYCLES:
        raise ValueError(f"frequency {frequency:.4g} cycles per unit is {cycles:.3g} cycles per texel: point samples "
                         "of it (an unfiltered bake) hold nothing of the noise, only aliasing; bake it filtered "
                         f"(drop --no-filter / filtered=False), or give a frequency below {frequency * 0.5 / cycles:.3g} "
                         "(half a cycle per texel)")
    frequency = layers.finest_frequency  # a fractal layer's finest octave aliases first
    cycles = frequency * step
    if cycles > ALIASING_CYCLES:
        import warnings

        warnings.warn(f"frequency {frequency:.4g} cycles per unit is {cycles:.2g} cycles per "
                      f"{'texel' if aa == 1 else 'sample'}: unfiltered, the bake aliases (a filtered one does not)",
                      RuntimeWarning, stacklevel=4)


def bake_tiles(surface, layers=None, **kwargs) -> dict[int, BakeResult]:
    """:func:`bake` every UDIM tile of the surface's uvs: {tile: result}."""
    if not surface.has_uvs:
        surface = surface.with_atlas(resolution=max(_size_of(kwargs.get("size", 2048))),
                                     progress=kwargs.get("progress", False))
    return {t: bake(surface, layers, udim=t, **kwargs) for t in udim_tiles(surface)}


def _evaluate(layers, domain, samples, filtered, compensate, aa, want_var, filter_width, threads, sharpness):
    """The stack at the texels; with aa > 1 the mean of aa x aa point samples spread over each
    texel (a box filter, for comparison with the analytic one)."""
    offsets = [None] if aa == 1 else [((i + 0.5) / aa - 0.5, (j + 0.5) / aa - 0.5)
                                      for j in range(aa) for i in range(aa)]
    total = var = None
    for offset in offsets:
        s = samples if offset is None else samples.shifted(*offset)
        out = layers.evaluate(s, domain, filtered=filtered, compensate=compensate, filter_width=filter_width,
                              return_variance=want_var, threads=threads, sharpness=sharpness)
        v, sv = out if want_var else (out, None)
        total = v.astype(np.float64) if total is None else total + v
        if want_var:
            var = sv if var is None else var + sv
    n = len(offsets)
    return (total / n).astype(np.float32), (None if var is None else (var / n).astype(np.float32))


def _padding_of(padding):
    if isinstance(padding, str):
        if padding == "infinite":
            return padding
        try:
            padding = int(padding)
        except ValueError:
            raise ValueError(f"padding must be 'infinite' or a number of texels, got {padding!r}") from None
    if isinstance(padding, bool) or not isinstance(padding, (numbers.Integral, np.integer)) or padding < 0:
        raise ValueError(f"padding must be 'infinite' or a number of texels >= 0, got {padding!r}")
    return int(padding)


def pad(channels, filled: np.ndarray, padding="infinite", band: int = 512) -> None:
    """Fill the texels of `channels` ((h, w) float arrays, in place) where `filled` is False.

    ``"infinite"``: pull-push — average the filled texels down a pyramid, then fill each empty
    texel from the first coarser level that has data; every texel gets a value. ``N``: the value
    of the nearest filled texel (Euclidean), for empty texels at most N texels away (others 0).
    Works in row bands, so memory stays bounded for large textures.
    """
    padding = _padding_of(padding)
    if filled.all() or padding == 0:
        return
    if not filled.any():
        return
    if padding == "infinite":
        mask = np.ascontiguousarray(filled, dtype=np.uint8)
        for ch in channels:
            if ch.dtype == np.float32 and ch.flags.c_contiguous:
                _core.pull_push(ch, mask)
            else:
                tmp = np.ascontiguousarray(ch, dtype=np.float32)
                _core.pull_push(tmp, mask)
                ch[...] = tmp
        return
    from scipy.ndimage import distance_transform_edt

    h = filled.shape[0]
    for r0 in range(0, h, band):
        r1 = min(h, r0 + band)
        a, b = max(0, r0 - padding), min(h, r1 + padding)
        empty = ~filled[a:b]
        if not empty[r0 - a:r1 - a].any():
            continue
        dist, (iy, ix) = distance_transform_edt(empty, return_indices=True)
        sel = empty[r0 - a:r1 - a] & (dist[r0 - a:r1 - a] <= padding)
        rows, cols = np.nonzero(sel)
        src_r, src_c = iy[r0 - a:r1 - a][sel] + a, ix[r0 - a:r1 - a][sel]
        for ch in channels:
            ch[r0 + rows, cols] = ch[src_r, src_c]


def normal_map(result: BakeResult, strength: float = 0.5, *, band: int = 256, threads=None) -> np.ndarray:
    """A tangent-space normal map (h, w, 3) in [-1, 1] from level 0 of `result` used as a bump
    (on ``result.surface``, the surface baked).

    The height is ``strength / (2π F)`` times the noise, F the stack's highest frequency, so
    `strength` is about the typical slope. Tangent space as Blender's normal map node expects
    (OpenGL convention, +y along +v): t along dP/du in the tangent plane, b = sign · n x t with
    the uv handedness sign, n the shading normal. Padding texels get the padding of the
    covered ones.
    """
    V = _validate_strength(strength)
    level = result.levels[0]
    value = level.value
    h, w = value.shape
    height = V / (2 * math.pi * result.layers.max_frequency)
    surface = result.surface
    D = surface.uv_to_surface
    grad_uv_of_face = surface.uv_gradients
    _, sign = surface.uv_jacobians()
    tris = S.texel_triangles(surface, w, h, result.options.get("udim", 1001))
    out = np.zeros((h, w, 3), np.float32)
    out[..., 2] = 1.0
    padded = np.pad(value.astype(np.float64), 1, mode="edge")
    for r0 in range(0, h, band):
        th = min(band, h - r0)
        tex = S.texels(surface, w, h, rows=(r0, r0 + th), udim=result.options.get("udim", 1001), triangles=tris,
                       threads=threads)
        if not len(tex):
            continue
        s = tex.samples
        r, c = np.divmod(tex.index, w)
        R, C = r + 1, c + 1
        # central differences in texels -> derivatives in u and v (rows run against v)
        dh_du = 0.5 * (padded[R, C + 1] - padded[R, C - 1]) * w * height
        dh_dv = -0.5 * (padded[R + 1, C] - padded[R - 1, C]) * h * height
        Df = D[s.face]                                           # (k, 3, 2): dP/du, dP/dv
        # surface gradient of the height: dh/du grad u + dh/dv grad v
        grad = np.einsum("kia,ki->ka", grad_uv_of_face[s.face], np.stack([dh_du, dh_dv], 1))
        n = s.normals
        t = Df[:, :, 0] - np.einsum("ka,ka->k", Df[:, :, 0], n)[:, None] * n
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        b = np.cross(n, t) * np.where(sign[s.face] < 0, -1.0, 1.0)[:, None]
        local = np.stack([-np.einsum("ka,ka->k", grad, t), -np.einsum("ka,ka->k", grad, b), np.ones(len(t))], 1)
        local /= np.linalg.norm(local, axis=1, keepdims=True)
        bad = ~np.isfinite(local).all(axis=1)
        local[bad] = (0.0, 0.0, 1.0)
        out[R - 1, C - 1] = local
    filled = level.cover > 0
    pad([out[..., k] for k in range(3)], filled, result.options.get("padding", "infinite"))
    norm = np.linalg.norm(out, axis=2, keepdims=True)
    out /= np.where(norm > 0, norm, 1.0)
    return out


def _validate_strength(strength) -> float:
    from . import _validate as V

    s = V.real("strength", strength)
    if s < 0:
        raise ValueError(f"strength must be >= 0, got {strength!r}")
    return s
