"""The painted state: an atlas's texels, each layer's noise there, painted fields, the texture.

A :class:`Canvas` holds one texture of `size`² texels on the surface's atlas (its own uvs, or an
xatlas atlas). Every covered texel — what a bake evaluates — is a sample, kept with each layer's
noise and surviving variance there, so that

* a **mask** dab changes only the weights of the texels it reaches: the stack is recombined
  there (``Σ wᵢ mᵢ nᵢ / sqrt(Σ (wᵢ mᵢ)²)``, as :meth:`Layers.evaluate` does) with no noise
  evaluated;
* a **frequency** or **isotropy** dab updates the field's voxels where they read the painted
  texels and re-evaluates its layer (kernels take the field where their impulses lie) at the
  texels a changed voxel can reach;
* a **comb** stroke re-solves its layer's direction field (:func:`noisepaint.fields.from_strokes`,
  a line field) and re-evaluates that layer, if it is aligned, at its end.

Painted fields are images over the atlas, one per layer and field (:class:`TexelField`), so a
brush smaller than a triangle paints what it covers; a bake of any size reads them bilinearly.
The texture (``rgb``, row 0 at the top) is updated in place; :attr:`Canvas.changed` collects the
flat pixel indices a display must refresh.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from .. import colormaps, resources, sets
from .. import fields as F
from .. import samples as S
from ..noise.layers import DOMAINS, IMPULSE_FAMILIES, Layer, Layers, oriented
from ..paramfields import FIELDS, TexelField, mask_weights, prepare, prepared
from ..udim import tiles as udim_tiles
from . import nearby
from .brush import Reach, falloff
from .history import Change, History, Recorder

__all__ = ["PaintLayer", "Canvas", "NeedsAtlas", "BRUSHES", "PAINTED_FIELDS"]

# brush name: (field it paints, the value it moves the field toward; None: the brush's value)
BRUSHES = {"mask": ("mask", 1.0), "erase": ("mask", 0.0), "frequency": ("frequency", None),
           "isotropy": ("isotropy", None), "comb": (None, None)}
# the fields kernels take where their impulses lie: a change re-evaluates the layer around it
IMPULSE_FIELDS = ("frequency", "isotropy")
IMPULSE_DOMAINS = ("surface", "solid")  # the domains whose kernels take painted fields at their impulses
FIELD_DOMAINS = ("surface", "uv")       # the domains a direction field (a comb) orients
# what a painting holds per layer (a bandwidth field has no brush: layers files and the API set it)
PAINTED_FIELDS = ("mask",) + IMPULSE_FIELDS

_uid = itertools.count(1)


class NeedsAtlas(ValueError):
    """A surface whose uvs cannot hold a painting (they span UDIM tiles); `reason` says so in a
    sentence. A fresh atlas (Surface.with_atlas) can hold one."""

    def __init__(self, reason: str):
        super().__init__(f"{reason}: paint it on a fresh atlas (`noisepaint paint --atlas`, surface.with_atlas())")
        self.reason = reason


@dataclass
class PaintLayer:
    """One layer of the painting: its noise (frequency in cycles per world unit), the domain it
    lives in, its name and visibility; ``uid`` names its painted images."""

    layer: Layer
    domain: str = "surface"
    name: str = "layer"
    visible: bool = True
    uid: int = field(default_factory=lambda: next(_uid))

    def __post_init__(self):
        if self.domain not in DOMAINS:
            raise ValueError(f"a layer's domain must be one of {DOMAINS}, got {self.domain!r}")


def comb_polyline(stroke) -> np.ndarray:
    """A comb stroke as a (k, 3) float array, or ValueError: a finite polyline, k >= 2."""
    p = np.asarray(stroke, np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2 or not np.isfinite(p).all():
        raise ValueError(f"must be a finite (k, 3) polyline with k >= 2, got shape {p.shape}")
    return p


_Q_MAX = math.log(100.0)  # the kernel's envelope ends at q = ln 100 (its Gaussian's 1 %)
_SIGMA = 0.5  # the pixel filter's width in texels: Layers.evaluate's default, which the canvas takes


def _hop(radius, spacing, footprint):
    """How far from a voxel a texel of footprint size |F| (its Frobenius norm, at least its
    largest singular value) sees it: through an impulse within its filtered kernel support
    R' = sqrt(R² + 2 q_max σ² |F|²) (R the kernel radius at the field's lowest scale; the filter
    widens the envelope's covariance by 4π²σ² F Fᵀ) reading the voxels of its cell, within h√3
    (h the voxel spacing). Scalars or arrays."""
    return np.sqrt(radius * radius + 2.0 * _Q_MAX * _SIGMA ** 2 * np.square(footprint)) + math.sqrt(3.0) * spacing


def _two_hops(radius, spacing, footprint):
    """How far from a changed texel of an impulse field a texel's noise can change where the
    changed voxels are not known: two hops and a texel's bilinear reach. A voxel reads the texel
    from its closest surface point, within √2 texels of it (2 |F| bounds that); a texel that
    sees the voxel lies a hop from it, and the voxel lies no farther from its closest point than
    from that texel."""
    return 2.0 * _hop(radius, spacing, footprint) + 2.0 * np.asarray(footprint)


def colours8(value, variance, cmap):
    """8-bit sRGB colours of noise values through colour map `cmap`, filtered by the surviving
    variance (what the texture and the comparison show)."""
    return np.clip(np.rint(colormaps.apply(value, variance, cmap) * 255.0), 0, 255).astype(np.uint8)


class Canvas:
    """See the module doc. `layers`: PaintLayers, or a :class:`Layers` stack (diagonal units are
    resolved on the surface); `images`: painted fields, {(layer index, field name): (size, size)};
    `combs`: comb strokes, polylines (k, 3): {layer index: strokes}, or one list every layer
    follows."""

    def __init__(self, surface, layers, size: int = 1024, *, colormap: str = "gray", images=None, combs=(),
                 filtered: bool = True, threads=None, progress=None):
        if isinstance(layers, Layers):
            stack = layers.resolve(surface.diagonal)
            layers = [PaintLayer(l, "surface", f"layer {k + 1}") for k, l in enumerate(stack.layers)]
        if not layers:
            raise ValueError("a painting needs at least one layer")
        colormaps.apply(np.zeros(1), None, colormap)  # an unknown colour map says so now
        self.size = int(size)
        if not 16 <= self.size <= 16384:
            raise ValueError(f"a painting's size must be 16 to 16384 texels per side, got {size!r}")
        resources.require(resources.paint_bytes(self.size, len(layers)), f"a {self.size} x {self.size} painting",
                          "paint at a smaller --size")
        if not surface.has_uvs:
            surface = surface.with_atlas(resolution=self.size)
        tiles = udim_tiles(surface)
        if tiles != [1001]:
            raise NeedsAtlas(f"{surface.name}: its uvs span UDIM tiles {tiles}; painting needs one atlas in tile 1001")
        self.surface = surface
        self.colormap = colormap
        self.filtered = filtered
        self.threads = threads
        self.layers: list[PaintLayer] = list(layers)
        self.history = History()
        # re-evaluations a change needs, {layer uid: texel rows or None (all)}: done at once, or
        # with `deferred` (the paint window) left for the caller to run on a worker
        self.pending: dict = {}
        self.deferred = False
        self.reach = Reach(surface)
        n = self.size
        self.texels = S.texels(surface, n, n, threads=threads)
        t = self.texels
        # texel rows by face (a dab's faces -> its texels) and by pixel (a pixel -> its texel)
        self._by_face = np.argsort(t.samples.face, kind="stable")
        self._face_start = np.searchsorted(t.samples.face[self._by_face], np.arange(len(surface.faces) + 1))
        self.row_of_pixel = np.full(n * n, -1, np.int64)
        self.row_of_pixel[t.index] = np.arange(len(t))
        self.uv_corners = np.ascontiguousarray(surface.uvs[surface.uv_faces], np.float64)
        # footprint sizes: a frequency change reaches as far as a texel's filter widens its kernels;
        # the few texels wider than nearly all (slivers in uv space) are checked one by one
        norms = np.linalg.norm(t.samples.footprints, axis=(1, 2)) if len(t) else np.zeros(1)
        self._footprint_cap = float(np.percentile(norms, 99.9))
        self._wide = np.flatnonzero(norms > self._footprint_cap)
        self._footprint_norms = norms
        self.images: dict = {}
        self._fields: dict = {}    # (layer uid, field) -> (version, TexelField of that image)
        self._blank = None         # a TexelField of ones at the canvas's size (prepare_fields)
        self._versions: dict = {}  # (layer uid, field) -> how often that image changed
        # deferred: the impulse fields a stroke painted, refreshed once when it ends (_flush)
        self._unrefreshed: dict = {}  # (layer uid, field) -> (pixel arrays, kernel reach before)
        for (k, name), image in (images or {}).items():
            self.images[(self.layers[k].uid, name)] = self._check_image(name, image)
        if not isinstance(combs, dict):
            combs = {k: combs for k in range(len(self.layers))}
        # comb strokes per layer uid; a layer with some follows their line field, the rest the y axis
        self.combs = {self.layers[k].uid: [np.asarray(c, np.float64) for c in strokes]
                      for k, strokes in combs.items() if len(strokes)}
        self._own_fields: dict = {}  # layer uid -> (its combed field, its directions at the texels, its uv Jacobians)
        self._set_field()
        for uid in list(self.combs):
            self._set_own_field(uid)
        self.noise = [None] * len(self.layers)
        self.var = [None] * len(self.layers)
        for k in range(len(self.layers)):
            if progress:
                progress(k, len(self.layers))
            self.store_layer(k, *self.evaluate_layer(k), combine=False)
        self.rgb = np.zeros((n, n, 3), np.uint8)
        self.changed: list[np.ndarray] = []
        self._unpadded: list[np.ndarray] = []  # texel pixels recoloured since the last pad
        self._pad_from = self._padding_sources()
        self._pad_by_source = None
        self.combine()
        self.pad()

    # --- state -----------------------------------------------------------------------------

    def _check_image(self, name, image):
        if name not in PAINTED_FIELDS:
            raise ValueError(f"unknown painted field {name!r}; fields: {', '.join(PAINTED_FIELDS)}")
        img = np.array(TexelField(self.surface, self.uv_corners, image, name).image, np.float32)
        if img.shape != (self.size, self.size):
            raise ValueError(f"a painted {name} must be {self.size} x {self.size} texels, got {img.shape}")
        return img

    def image(self, k: int, name: str, create: float | None = None):
        """Layer k's painted `name` (size, size), or None; created filled with `create` if asked."""
        key = (self.layers[k].uid, name)
        if key not in self.images and create is not None:
            self.images[key] = np.full((self.size, self.size), create, np.float32)
        return self.images.get(key)

    def _layer(self, k) -> PaintLayer:
        """Layer k: an index, or the PaintLayer itself (a worker holds it while the list changes)."""
        return self.layers[k] if isinstance(k, (int, np.integer)) else k

    def _impulse_field(self, pl: PaintLayer, name: str):
        """Layer `pl`'s `name` image (frequency, isotropy) as a TexelField (its voxels cached until
        the image changes), or None."""
        image = self.images.get((pl.uid, name))
        if image is None:
            return None
        key = (pl.uid, name)
        version = self._versions.get(key, 0)
        held = self._fields.get(key)
        if held is None or held[0] != version:
            held = self._fields[key] = (version, TexelField(self.surface, self.uv_corners, image, name))
        return held[1]

    def _field_changed(self, k: int, name: str, pix=None):
        """Layer k's `name` image changed (at the flat texels `pix`; None: anywhere). Returns the
        voxels whose values changed (centres, distances to the surface), when the field's voxels
        so far could be carried over (TexelField.repainted), else None."""
        key = (self.layers[k].uid, name)
        version = self._versions.get(key, 0)
        self._versions[key] = version + 1
        held, image = self._fields.get(key), self.images.get(key)
        if pix is None or image is None or held is None or held[0] != version:
            return None
        field, points, depths = held[1].repainted(image, pix)
        self._fields[key] = (version + 1, field)
        return None if points is None else (points, depths)

    def stack(self, k) -> Layers:
        """Layer k (an index or a PaintLayer) alone as a Layers stack with its frequency and
        isotropy fields, bound to the surface."""
        pl = self._layer(k)
        own = {}
        for name in IMPULSE_FIELDS:
            f = self._impulse_field(pl, name)
            if f is not None:
                own[name] = f
        stack = Layers((pl.layer,), "world", (own,)).bind(self.surface)
        return stack.for_field(self.layer_field(pl)) if pl.domain == "surface" else stack

    def layers_stack(self) -> Layers:
        """The visible layers as one stack with their painted masks, frequency and isotropy fields
        and combed direction fields, on the surface: what a bake or a preview evaluates
        (surface-domain layers; the rest follow :attr:`field`)."""
        chosen = [k for k, pl in enumerate(self.layers) if pl.visible] or [0]
        fields_ = []
        for k in chosen:
            own = {name: TexelField(self.surface, self.uv_corners, self.image(k, name), name)
                   for name in PAINTED_FIELDS if self.image(k, name) is not None}
            if self.layers[k].uid in self._own_fields:
                own["direction"] = self._own_fields[self.layers[k].uid][0]
            fields_.append(own)
        return Layers(tuple(self.layers[k].layer for k in chosen), "world", tuple(fields_)).bind(self.surface)

    def _set_field(self):
        """The direction field of layers not combed: the y axis (as bakes default)."""
        self.field = F.from_axis(self.surface, (0.0, 1.0, 0.0))
        s = self.texels.samples
        self.directions = self.field.at(s.face, s.barycentrics)
        self.jacobians = F.corner_uv_jacobians(self.surface, self.field)

    def _set_own_field(self, uid) -> None:
        """Layer `uid`'s direction field from its comb strokes: their line field, re-solved smoothly
        over the whole surface (none: it follows :attr:`field` again)."""
        strokes = self.combs.get(uid)
        if not strokes:
            self.combs.pop(uid, None)
            self._own_fields.pop(uid, None)
            return
        f = F.from_strokes(self.surface, strokes, symmetry=2)
        s = self.texels.samples
        self._own_fields[uid] = (f, f.at(s.face, s.barycentrics), F.corner_uv_jacobians(self.surface, f))

    def layer_field(self, k):
        """The direction field layer k (an index or a PaintLayer) follows: its combed one, else
        :attr:`field`."""
        pl = self._layer(k)
        return self._own_fields[pl.uid][0] if pl.uid in self._own_fields else self.field

    def layer_directions(self, k) -> np.ndarray:
        """Layer k's directions at the texels (k, 3)."""
        pl = self._layer(k)
        return self._own_fields[pl.uid][1] if pl.uid in self._own_fields else self.directions

    def _samples(self, rows, pl: PaintLayer | None = None, domain: str | None = None):
        """The texels at `rows` (all: None) as samples, with layer `pl`'s directions; for
        `domain`, only what it reads (Layers.evaluate; None: everything). A dab's rows lie
        scattered over the texels, so each array gathered costs a wait on memory."""
        s = self.texels.samples
        rows = slice(None) if rows is None else rows
        _, directions, jacobians = self._own_fields.get(getattr(pl, "uid", None),
                                                        (None, self.directions, self.jacobians))
        face, bary = s.face[rows], s.barycentrics[rows]
        out = dict(face=face, barycentrics=bary, directions=directions[rows])
        if domain != "uv":
            out.update(positions=s.positions[rows], normals=s.normals[rows], footprints=s.footprints[rows])
        if domain in ("uv", None):
            out.update(uvs=s.uvs[rows], uv_footprints=s.uv_footprints[rows],
                       uv_jacobians=F.jacobians_at(jacobians, face, bary))
        return S.Samples(**out)

    # --- evaluation ----------------------------------------------------------------------------

    def evaluate_layer(self, k, rows=None):
        """Layer k's (an index or a PaintLayer) noise and surviving variance at texel `rows`
        (all: None). Reads the canvas, changes nothing: a worker thread may run it."""
        pl = self._layer(k)
        v, s = self.stack(pl).evaluate(self._samples(rows, pl, pl.domain), pl.domain, filtered=self.filtered,
                                       return_variance=True, threads=self.threads)
        return v, s

    def store_layer(self, k: int, v, s, rows=None, combine: bool = True) -> None:
        if rows is None:
            self.noise[k], self.var[k] = np.asarray(v, np.float32), np.asarray(s, np.float32)
        else:
            self.noise[k][rows], self.var[k][rows] = v, s
        if combine:
            self.combine(rows)

    def combined(self, rows=None):
        """The stack's value and surviving variance at texel `rows` (all: None), from the layers'
        cached noise and the masks: ``Σ wᵢ mᵢ nᵢ / sqrt(Σ (wᵢ mᵢ)²)``, 0 (variance 1) where no
        layer shows."""
        t = self.texels
        rows = np.arange(len(t)) if rows is None else np.asarray(rows, np.int64)
        pix = t.index[rows]
        num, w2, var = np.zeros(len(rows)), np.zeros(len(rows)), np.zeros(len(rows))
        for k, pl in enumerate(self.layers):
            if not pl.visible:
                continue
            w = np.full(len(rows), pl.layer.weight)
            mask = self.image(k, "mask")
            if mask is not None:
                w *= mask_weights(mask.reshape(-1)[pix])
            num += w * self.noise[k][rows]
            w2 += w * w
            var += w * w * self.var[k][rows]
        shown = w2 > 0
        safe = np.where(shown, w2, 1.0)
        return (np.where(shown, num / np.sqrt(safe), 0.0).astype(np.float32),
                np.where(shown, var / safe, 1.0).astype(np.float32))

    def combine(self, rows=None) -> None:
        """:meth:`combined` at texel `rows` into the texture; their pixels join :attr:`changed`."""
        rows = np.arange(len(self.texels)) if rows is None else np.asarray(rows, np.int64)
        pix = self.texels.index[rows]
        self.rgb.reshape(-1, 3)[pix] = colours8(*self.combined(rows), self.colormap)
        self.changed.append(pix)
        self._unpadded.append(pix)

    def _padding_sources(self):
        """For every pixel no texel covers, the nearest covered one (its colour is copied there, so
        the display's bilinear lookups and mip levels read no black)."""
        from scipy.ndimage import distance_transform_edt

        n = self.size
        empty = (self.row_of_pixel < 0).reshape(n, n)
        if not empty.any() or empty.all():
            return np.empty(0, np.int64), np.empty(0, np.int64)
        _, (iy, ix) = distance_transform_edt(empty, return_indices=True)
        dst = np.flatnonzero(empty)
        return dst, (iy * n + ix).reshape(-1)[dst]

    def pad(self) -> None:
        """Refresh the padding pixels whose covered neighbour was recoloured since the last pad
        (after a stroke); they join :attr:`changed`."""
        if not self._unpadded:
            return
        if self._pad_by_source is None:  # the padding pixels by their source, for searchsorted
            dst, src = self._pad_from
            order = np.argsort(src, kind="stable")
            self._pad_by_source = src[order], dst[order]
        src, dst = self._pad_by_source
        recoloured = sets.unique(np.concatenate(self._unpadded)).astype(src.dtype)  # else searchsorted converts src
        self._unpadded = []
        take = sets.ranges(np.searchsorted(src, recoloured, "left"), np.searchsorted(src, recoloured, "right"))
        flat = self.rgb.reshape(-1, 3)
        flat[dst[take]] = flat[src[take]]
        self.changed.append(dst[take])

    def take_changed(self) -> np.ndarray:
        """The flat pixel indices changed since the last call (unique, sorted)."""
        if not self.changed:
            return np.empty(0, np.int64)
        pieces, self.changed = self.changed, []
        if sum(len(p) for p in pieces) < self.size * self.size // 32:  # a dab's: a sort of its few
            return sets.unique(np.concatenate(pieces)).astype(np.int64)
        mark = np.zeros(self.size * self.size, bool)  # cheaper than sorting half a million indices
        for pix in pieces:
            mark[pix] = True
        return np.flatnonzero(mark)

    # --- painting ------------------------------------------------------------------------------

    def dab_rows(self, centre, face: int, view, radius: float, eye=None):
        """The texels a dab reaches and their falloff weights (rows, w): on the connected,
        front-facing faces within `radius` (world units) of `centre` (facing the camera at `eye`,
        or along the direction `view`)."""
        faces = self.reach.faces(centre, face, view, radius, eye)
        starts, ends = self._face_start[faces], self._face_start[faces + 1]
        counts = ends - starts
        rows = self._by_face[np.repeat(starts - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())]
        d = np.linalg.norm(self.texels.samples.positions[rows] - np.asarray(centre, np.float64), axis=1)
        inside = d < radius
        return rows[inside], falloff(d[inside] / radius)

    def dab(self, k: int, brush: str, centre, face: int, view, radius: float, strength: float = 1.0,
            value: float | None = None, recorder: Recorder | None = None, eye=None) -> int:
        """One dab of `brush` (mask, erase, frequency, isotropy) on layer k, seen along `view` or
        from the camera at `eye`; returns the texels it changed."""
        name, target = BRUSHES[brush]
        if name is None:
            raise ValueError(f"the {brush} brush paints strokes, not dabs (Canvas.comb)")
        if name in IMPULSE_FIELDS and self.layers[k].layer.family not in IMPULSE_FAMILIES:
            raise ValueError(f"the {brush} brush paints Gabor kernels where their impulses lie (gabor and phasor "
                             "layers): "
                             f"{self.layers[k].name} is {self.layers[k].layer.family} noise")
        target = float(value if target is None else target)
        lo, hi = FIELDS[name]
        if not lo <= target <= hi:
            raise ValueError(f"a {name} brush's value must lie in [{lo:g}, {hi:g}], got {target:g}")
        rows, w = self.dab_rows(centre, face, view, radius, eye)
        if not len(rows):
            return 0
        # a layer's first mask stroke paints it in (the rest hidden) or erases it (the rest shown);
        # a first isotropy stroke starts from the layer's own
        key = (self.layers[k].uid, name)
        fill = {"mask": 1.0 - target, "isotropy": self.layers[k].layer.isotropy}.get(name, 1.0)
        fresh = key not in self.images
        # a layer that comes to take its directions where each impulse lies (Layers: an aligned
        # surface layer with an impulse field, or one with an isotropy field) changes its noise
        # everywhere, not only near the dab
        switches = name in IMPULSE_FIELDS and not self._directions_at_impulses(k) and \
            self._directions_at_impulses(k, also=name)
        # the reach before the change (a deferred stroke's: before its first dab)
        before = self._kernel_reach(k) if name in IMPULSE_FIELDS and not (
            self.deferred and key in self._unrefreshed) else None
        image = self.image(k, name, create=fill)
        pix = self.texels.index[rows]
        if recorder is not None:
            if fresh:
                recorder.create(key, fill)
            recorder.touch(key, image, pix)
        flat = image.reshape(-1)
        flat[pix] += (strength * w * (target - flat[pix])).astype(np.float32)
        if fresh and name == "mask":
            self.combine()  # the whole layer changed
        elif name == "mask":
            self.combine(rows)
        elif switches:
            self._field_changed(k, name)
            self._schedule(k, None)
        elif self.deferred:  # a stroke's dabs only paint; its end refreshes the field once
            held = self._unrefreshed.setdefault(key, ([], before))
            held[0].append(pix)
        else:
            self._refresh_impulse_field(k, name, pix, before)
        return len(rows)

    def _directions_at_impulses(self, k: int, also: str | None = None) -> bool:
        """Whether layer k (with an image `also` besides its own) takes its directions where each
        impulse lies, as Layers.evaluate does for an aligned surface layer with a frequency or
        isotropy field."""
        pl = self.layers[k]
        painted = self._impulse_images(pl) | ({also} if also else set())
        return pl.domain == "surface" and bool(painted) and oriented(pl.layer, painted)

    def _impulse_images(self, pl: PaintLayer) -> set:
        """The impulse fields (frequency, isotropy) layer `pl` has painted images of."""
        return {n for n in IMPULSE_FIELDS if (pl.uid, n) in self.images}

    def _kernel_reach(self, k: int) -> tuple:
        """(radius, spacing, boxes) of layer k: the support radius of its widest kernels (at its
        frequency field's lowest scale), the spacing of its fields' voxels and their boxes
        (frequency, isotropy; None where a field is not painted)."""
        pl = self.layers[k]
        freq, iso = self._impulse_field(pl, "frequency"), self._impulse_field(pl, "isotropy")
        noise = pl.layer.noise()
        lowest = 1.0 if freq is None else freq.range[0]
        reach = noise.field_reach(lowest)
        spacing = max([f.voxel_spacing(reach) for f in (freq, iso) if f is not None], default=0.0)
        boxes = tuple(None if f is None else f.voxel_box(reach) for f in (freq, iso))
        return noise.radius / lowest, spacing, boxes

    def _field_box(self, k: int):
        """A field at the canvas's size (blank: its voxel box depends only on the reach) and the
        reach layer k's frequency and isotropy voxels are made at. Reads the images only, so a
        worker may call it while the UI thread paints."""
        pl = self.layers[k]
        if self._blank is None:
            self._blank = TexelField(self.surface, self.uv_corners, np.ones((self.size, self.size), np.float32),
                                     "frequency")
        freq = self.images.get((pl.uid, "frequency"))
        return self._blank, pl.layer.noise().field_reach(1.0 if freq is None else float(freq.min()))

    def fields_prepared(self, k: int) -> bool:
        """Whether layer k's frequency and isotropy voxels have their closest-point map (and the
        texels their search tree)."""
        return prepared(*self._field_box(k)) and "_tree" in vars(self.texels)

    def prepare_fields(self, k: int) -> None:
        """Make the closest-point map layer k's frequency and isotropy voxels read (cached on
        the surface; the first frequency or isotropy dab would otherwise wait for it), and the
        texels' search tree that finds what a dab reaches. Changes nothing of the canvas: a
        worker thread may run it."""
        prepare(*self._field_box(k))
        if len(self.texels):
            self.texels.rows_near(self.texels.samples.positions[0], 0.0)  # builds the tree

    def _reach(self, k: int, footprint: float | None = None) -> float:
        """How far from a changed texel of layer k's frequency or isotropy field its noise can
        change, for a texel whose footprint is at most `footprint` (default: nearly every
        texel's, the 99.9th percentile): :func:`_two_hops`. (Where the changed voxels are known,
        :meth:`_refresh_impulse_field` needs one hop from them.)"""
        radius, spacing, _ = self._kernel_reach(k)
        return _two_hops(radius, spacing, self._footprint_cap if footprint is None else footprint)

    def _refresh_impulse_field(self, k: int, name: str, pix, before=None) -> None:
        """Re-evaluate layer k where changed pixels `pix` of its `name` field (frequency,
        isotropy) can reach its kernels, before (`before`, the :meth:`_kernel_reach` before the
        change) or after it: within R' + h√3 of a voxel whose value changed (a sample sees
        impulses within its filtered support R', each reading the voxels of its cell), or, where
        those voxels are not known (a field's first voxels), within :func:`_two_hops` of the
        changed texels (the larger kernels and voxels of before and after). Where the change moved a field's voxel box (its lowest scale crossed a
        power of two of reach), every texel reads new voxels."""
        from scipy.spatial import cKDTree

        voxels = self._field_changed(k, name, pix)
        radius, spacing, boxes = self._kernel_reach(k)
        if before is not None:
            if any(b is not None and b != a for a, b in zip(boxes, before[2])):
                self._schedule(k, None)
                return
            radius, spacing = max(radius, before[0]), max(spacing, before[1])
        positions = self.texels.samples.positions
        wide = self._footprint_norms[self._wide]
        if voxels is not None:
            # nearly every texel changes within one hop at the capped footprint of a changed voxel,
            # so only voxels that near the surface are looked for; the few wider texels alone
            reach = _hop(radius, spacing, self._footprint_cap)
            points, depths = voxels
            close = points[depths <= reach]
            parts = [np.empty(0, np.int64)]
            if len(close):
                centre = close.mean(axis=0)
                span = float(np.linalg.norm(close - centre, axis=1).max())
                near = self.texels.rows_near(centre, span + reach)
                hops = np.minimum(_hop(radius, spacing, self._footprint_norms[near]), reach)
                parts.append(near[nearby.within(close, spacing, positions[near], hops)])
            if len(self._wide) and len(points):
                far = _hop(radius, spacing, wide)
                parts.append(self._wide[nearby.within(points, None, positions[self._wide], far)])
            self._schedule(k, sets.unique(np.concatenate(parts)))
            return
        rows = self.row_of_pixel[pix]
        rows = rows[rows >= 0]
        if not len(rows):
            return
        pos = positions[rows]
        reach = _two_hops(radius, spacing, self._footprint_cap)
        centre = pos.mean(axis=0)
        span = float(np.linalg.norm(pos - centre, axis=1).max())
        near = self.texels.rows_near(centre, span + reach)
        changed = cKDTree(pos) if span > reach or len(self._wide) else None
        if span > reach:  # a long set (an undone stroke): keep the texels near one of them
            d, _ = changed.query(positions[near], distance_upper_bound=reach)
            near = near[np.isfinite(d)]
        if len(self._wide):  # the few texels with wider footprints reach farther
            d, _ = changed.query(positions[self._wide])
            near = sets.unique(np.concatenate([near, self._wide[d <= _two_hops(radius, spacing, wide)]]))
        self._schedule(k, near)

    # --- re-evaluation, now or on a worker -------------------------------------------------------

    def _schedule(self, k: int, rows) -> None:
        """Layer k needs re-evaluating at texel `rows` (None: all of them): now, or — with
        ``deferred`` (the window) — when the caller runs :meth:`take_pending` on a worker."""
        uid = self.layers[k].uid
        if rows is None or (uid in self.pending and self.pending[uid] is None):
            self.pending[uid] = None
        elif uid in self.pending:
            self.pending[uid] = sets.unique(np.concatenate([self.pending[uid], rows]))
        else:
            self.pending[uid] = sets.unique(rows)
        if not self.deferred:
            self.store_results(self.evaluate_rows(self.take_pending()))

    def _flush(self) -> None:
        """Refresh the impulse fields deferred dabs painted, once for all their pixels (the
        voxels reading them, and what those reach, scheduled)."""
        held, self._unrefreshed = self._unrefreshed, {}
        uids = {pl.uid: k for k, pl in enumerate(self.layers)}
        for (uid, name), (pixels, before) in held.items():
            if uid in uids:
                self._refresh_impulse_field(uids[uid], name, sets.unique(np.concatenate(pixels)), before)

    def take_pending(self) -> dict:
        """The pending re-evaluations ({layer uid: rows or None}), now no longer pending."""
        self._flush()
        work, self.pending = self.pending, {}
        return work

    def evaluate_rows(self, work: dict) -> list:
        """Evaluate `work` (from take_pending); changes nothing, so a worker thread may run it."""
        layers = {pl.uid: pl for pl in self.layers}  # taken once: the list may change meanwhile
        return [(uid, rows, *self.evaluate_layer(layers[uid], rows)) for uid, rows in work.items() if uid in layers]

    def store_results(self, results: list) -> None:
        """Store what evaluate_rows gave (layers removed since are skipped) and recombine."""
        uids = {pl.uid: k for k, pl in enumerate(self.layers)}
        everything = False
        touched = []
        for uid, rows, v, s in results:
            if uid not in uids:
                continue
            self.store_layer(uids[uid], v, s, rows, combine=False)
            everything |= rows is None
            touched.append(rows)
        if everything:
            self.combine()
        elif touched:
            self.combine(sets.unique(np.concatenate(touched)))
        self.pad()

    def comb(self, stroke, k: int) -> Change:
        """Add a comb stroke (a polyline (k, 3) drawn along the wanted direction) to layer k, one
        step of the history: the layer's line field is re-solved and, if it is aligned, the layer
        re-evaluated everywhere."""
        try:
            p = comb_polyline(stroke)
        except ValueError as exc:
            raise ValueError(f"a comb stroke {exc}") from None
        uid = self.layers[k].uid
        before = list(self.combs.get(uid, []))
        self.set_combs(k, before + [p])
        change = Change("comb", {}, (uid, before, list(self.combs[uid])))
        self.history.push(change)
        return change

    def set_combs(self, k: int, combs) -> None:
        """Layer k's comb strokes (none: it follows :attr:`field`); an aligned layer is
        re-evaluated."""
        pl = self.layers[k]
        self.combs[pl.uid] = [np.asarray(c, np.float64) for c in combs]
        self._set_own_field(pl.uid)
        if oriented(pl.layer, self._impulse_images(pl)) and pl.domain in FIELD_DOMAINS:
            self._schedule(k, None)

    def combs_of(self, k: int) -> list:
        """Layer k's comb strokes."""
        return list(self.combs.get(self.layers[k].uid, []))

    # --- history -------------------------------------------------------------------------------

    def stroke(self, label: str) -> Recorder:
        return Recorder(label)

    def end_stroke(self, recorder: Recorder) -> Change:
        """Close a stroke: its change joins the history, the fields it painted are refreshed
        (deferred), the padding too."""
        self._flush()
        change = recorder.finish(self.images)
        self.history.push(change)
        self.pad()
        return change

    def undo(self) -> Change | None:
        self._flush()
        change = self.history.undo()
        if change is not None:
            self._apply(change, before=True)
        return change

    def redo(self) -> Change | None:
        self._flush()
        change = self.history.redo()
        if change is not None:
            self._apply(change, before=False)
        return change

    def _apply(self, change: Change, before: bool) -> None:
        uids = {pl.uid: k for k, pl in enumerate(self.layers)}
        keys = set(change.images) | set(change.created)
        for key in keys:
            uid, name = key
            if uid not in uids:
                continue  # the layer was removed since
            if key in change.created:  # the step made this image: undo removes it, redo remakes it
                if before:
                    self.images.pop(key, None)
                else:
                    self.images[key] = np.full((self.size, self.size), change.created[key], np.float32)
            reach_was = self._kernel_reach(uids[uid]) if name in IMPULSE_FIELDS and key in self.images else None
            if key in change.images and key in self.images:
                idx, old, new = change.images[key]
                self.images[key].reshape(-1)[idx] = old if before else new
            if name == "mask":
                if key in change.created:
                    self.combine()
                elif key in change.images:
                    rows = self.row_of_pixel[change.images[key][0]]
                    self.combine(rows[rows >= 0])
            elif key in change.created:
                self._field_changed(uids[uid], name)
                self._schedule(uids[uid], None)
            elif key in change.images:
                self._refresh_impulse_field(uids[uid], name, change.images[key][0], reach_was)
        if change.combs is not None and change.combs[0] in uids:
            uid, strokes_before, strokes_after = change.combs
            self.set_combs(uids[uid], strokes_before if before else strokes_after)
        self.pad()

    # --- layers --------------------------------------------------------------------------------

    def set_layer(self, k: int, layer: Layer | None = None, **changes) -> None:
        """Change layer k's noise (a Layer, or fields of it) or its domain / name / visibility, and
        re-evaluate what that changes."""
        pl = self.layers[k]
        noise_changes = {key: v for key, v in changes.items() if key not in ("domain", "name", "visible")}
        new_layer = replace(layer or pl.layer, **noise_changes)
        new_layer.noise()  # the parameters are checked before anything changes
        domain = changes.get("domain", pl.domain)
        if domain not in DOMAINS:
            raise ValueError(f"a layer's domain must be one of {DOMAINS}, got {domain!r}")
        painted = [name for name in IMPULSE_FIELDS if self.image(k, name) is not None]
        if painted and domain not in IMPULSE_DOMAINS:
            raise ValueError(f"a layer with a painted {painted[0]} lives in the surface or solid domain, not {domain}")
        if painted and new_layer.family not in IMPULSE_FAMILIES:
            raise ValueError(f"a layer with a painted {painted[0]} stays Gabor or phasor noise (its kernels take it "
                             f"where their impulses lie); clear it or add a {new_layer.family} layer")
        Layers((new_layer,)).check_domain(domain)  # a family that has no such domain says so
        iso_image = self.image(k, "isotropy")
        if iso_image is not None and new_layer.isotropy != pl.layer.isotropy:
            # the painted isotropy moves with the layer's: where nothing was painted it is the layer's
            shifted = np.clip(iso_image + np.float32(new_layer.isotropy - pl.layer.isotropy), 0.0, 1.0)
            self.images[(pl.uid, "isotropy")] = shifted.astype(np.float32)
            self._field_changed(k, "isotropy")
        reevaluate = replace(new_layer, weight=1.0) != replace(pl.layer, weight=1.0) or domain != pl.domain
        self.layers[k] = replace(pl, layer=new_layer, domain=domain, name=changes.get("name", pl.name),
                                 visible=changes.get("visible", pl.visible), uid=pl.uid)
        if reevaluate:  # a weight only recombines
            self._schedule(k, None)
        if not self.pending:
            self.combine()

    def add_layer(self, layer: Layer, domain: str = "surface", name: str | None = None, at: int | None = None) -> int:
        at = len(self.layers) if at is None else int(at)
        pl = PaintLayer(layer, domain, name or f"layer {len(self.layers) + 1}")
        self.layers.insert(at, pl)
        self.noise.insert(at, np.zeros(len(self.texels), np.float32))  # until it is evaluated
        self.var.insert(at, np.ones(len(self.texels), np.float32))
        self._schedule(at, None)
        return at

    def duplicate_layer(self, k: int) -> int:
        pl = self.layers[k]
        at = k + 1
        copy = PaintLayer(pl.layer, pl.domain, f"{pl.name} copy", pl.visible)
        self.layers.insert(at, copy)
        self.noise.insert(at, self.noise[k].copy())
        self.var.insert(at, self.var[k].copy())
        for name in PAINTED_FIELDS:
            if self.image(k, name) is not None:
                self.images[(copy.uid, name)] = self.image(k, name).copy()
        if pl.uid in self.combs:
            self.combs[copy.uid] = list(self.combs[pl.uid])
            self._own_fields[copy.uid] = self._own_fields[pl.uid]
        self.combine()
        return at

    def remove_layer(self, k: int) -> None:
        if len(self.layers) == 1:
            raise ValueError("a painting keeps at least one layer")
        pl = self.layers.pop(k)
        self.noise.pop(k)
        self.var.pop(k)
        for name in PAINTED_FIELDS:
            self.images.pop((pl.uid, name), None)
        self.combs.pop(pl.uid, None)
        self._own_fields.pop(pl.uid, None)
        self.combine()

    def move_layer(self, k: int, to: int) -> None:
        for seq in (self.layers, self.noise, self.var):
            seq.insert(to, seq.pop(k))
        self.combine()  # the sum does not depend on the order; the display list does

    def set_colormap(self, name: str) -> None:
        colormaps.apply(np.zeros(1), None, name)
        self.colormap = name
        self.combine()
        self.pad()

    def value_image(self) -> np.ndarray:
        """The stack's value per pixel (size, size), 0 where no texel is."""
        out = np.zeros(self.size * self.size, np.float32)
        out[self.texels.index] = self.combined()[0]
        return out.reshape(self.size, self.size)

    @property
    def memory(self) -> int:
        """Bytes the canvas holds in arrays (texels, caches, images, history)."""
        s = self.texels.samples
        total = sum(getattr(s, n).nbytes for n in ("face", "barycentrics", "positions", "normals", "uvs", "footprints"))
        total += sum(a.nbytes for a in self.noise + self.var if a is not None) + self.rgb.nbytes
        total += sum(a.nbytes for a in self.images.values()) + self.history.nbytes
        return int(total)

