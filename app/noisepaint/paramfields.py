"""Parameter fields: a value per vertex of a surface, read anywhere on it.

A :class:`ScalarField` is what a layer's painted or computed parameter is stored as: one value
per vertex of a :class:`~noisepaint.Surface`, interpolated with the barycentrics of any sample
(every sampler gives the face and barycentrics: texels, camera pixels, vertices, random points).
It is set from arrays, from functions of position (:func:`from_function`), as a constant
(:func:`constant`) and by brush dabs (:meth:`ScalarField.with_dab`).
Per vertex, like the direction fields, because a field then needs no atlas (solid and surface
noise on meshes without uvs), has no seams and is not shared by mirrored uv charts, and its value
at a sample is exact and cheap. Its detail is the mesh's: paint finer than the triangles on a
subdivided copy.

The fields a layer takes (``Layers.with_field``):

=============  ===========  ======================================================================
name           range        meaning
=============  ===========  ======================================================================
``mask``       [0, 1]       where the layer shows: its weight is multiplied by the mask at each
                            sample (it blends, it changes no phase, so it is taken at the sample)
``frequency``  [1/16, 16]   a multiplier of the layer's frequency, taken at each impulse: every
                            kernel keeps its own frequency (:meth:`GaborNoise.varying`), read
                            from the field splatted into voxels around the surface
                            (:meth:`ScalarField.voxels`); surface and solid domains
``isotropy``   [0, 1]       the layer's isotropy, taken at each impulse like the frequency: 0
                            kernels along the direction field, 1 every orientation; replaces the
                            layer's own; surface (with a direction field) and solid domains
``bandwidth``  [1/4, 4]     the layer's bandwidth in octaves, taken at each impulse: the kernel
                            keeps its frequency and widens or narrows (the impulse density with
                            it); replaces the layer's own; surface and solid domains
=============  ===========  ======================================================================

>>> import numpy as np, noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
>>> near = lambda p: np.linalg.norm(p - p.mean(0), axis=1) < 0.3 * surface.diagonal
>>> disc = from_function(surface, near, "mask")                  # 1 on a disc, 0 elsewhere
>>> round(float(disc.values.mean()), 2), disc.at(np.array([0]), np.array([[1.0, 0, 0]])).shape
(0.55, (1,))
"""
from __future__ import annotations

import math

import numpy as np

from . import sets

__all__ = ["ScalarField", "TexelField", "VoxelGrid", "DirectionVoxels", "constant", "from_function", "FIELDS"]

_MAX_VOXELS = 1_000_000

# name: (lowest, highest) value; what each field means is in the module doc
FIELDS = {"mask": (0.0, 1.0), "frequency": (1.0 / 16.0, 16.0), "isotropy": (0.0, 1.0), "bandwidth": (0.25, 4.0)}


# a mask at or below this hides its layer: a bilinear lookup next to painted texels reads a zero
# texel as ~1e-14, which the stack's normalisation would otherwise turn into the layer in full
MASK_HIDDEN = 1e-6


def mask_weights(values) -> np.ndarray:
    """Mask values as the stack weighs its layer: those at or below MASK_HIDDEN are 0."""
    v = np.asarray(values, np.float64)
    return np.where(v > MASK_HIDDEN, v, 0.0)


def check_name(name: str) -> None:
    if name not in FIELDS:
        raise ValueError(f"unknown parameter field {name!r}; fields: {', '.join(FIELDS)}")


def check_values(name: str, values, n_vertices: int | None = None, where: str = "") -> np.ndarray:
    """The values of field `name` as float64 (n,), or ValueError naming what is wrong."""
    check_name(name)
    label = f"{where}{name}"
    try:
        v = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{label} must be numbers, one per vertex") from None
    if v.ndim != 1:
        raise ValueError(f"{label} must be one value per vertex, shape (n,), got shape {v.shape}")
    if n_vertices is not None and len(v) != n_vertices:
        raise ValueError(f"{label} has {len(v)} values, the mesh has {n_vertices} vertices")
    bad = np.flatnonzero(~np.isfinite(v))
    if len(bad):
        raise ValueError(f"{label} must be finite: vertex {bad[0]} (0-based) is {v[bad[0]]}, {len(bad)} in all")
    lo, hi = FIELDS[name]
    out = np.flatnonzero((v < lo) | (v > hi))
    if len(out):
        raise ValueError(f"{label} must lie in [{lo:g}, {hi:g}]: vertex {out[0]} (0-based) is {v[out[0]]:g}, "
                         f"{len(out)} in all")
    return v


class ScalarField:
    """Field `name` on `surface`: values (n_vertices,), interpolated at (face, barycentrics)."""

    def __init__(self, surface, values, name: str = "mask"):
        self.surface = surface
        self.name = name
        self.values = check_values(name, values, len(surface.vertices))
        self.values.setflags(write=False)

    def at(self, face, barycentrics) -> np.ndarray:
        """(k,) values at the samples (face (k,), barycentrics (k, 3))."""
        face, bary = self._where(face, barycentrics)
        corners = self.values[self.surface.faces[face]]  # (k, 3)
        return np.einsum("kc,kc->k", bary, corners)

    def with_dab(self, centre, radius: float, value: float, strength: float = 1.0) -> "ScalarField":
        """A brush dab: the field moved toward `value` within `radius` (world units) of `centre`,
        by ``strength · w(r / radius)`` with the smooth falloff ``w = (1 − t²)²`` (1 at the
        centre, 0 with a zero slope at the rim). Every vertex within the ball is reached; the
        paint window limits a dab to the connected surface under the cursor."""
        c = np.asarray(centre, dtype=np.float64)
        if c.shape != (3,) or not np.isfinite(c).all():
            raise ValueError(f"centre must be a finite 3-vector, got {centre!r}")
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"radius must be > 0 (world units), got {radius!r}")
        if not (0.0 <= strength <= 1.0):
            raise ValueError(f"strength must be in [0, 1], got {strength!r}")
        lo, hi = FIELDS[self.name]
        if not (lo <= value <= hi):
            raise ValueError(f"a {self.name} dab's value must lie in [{lo:g}, {hi:g}], got {value!r}")
        t = np.linalg.norm(self.surface.vertices - c, axis=1) / radius
        w = strength * np.where(t < 1.0, (1.0 - t * t) ** 2, 0.0)
        return ScalarField(self.surface, self.values + w * (value - self.values), self.name)

    @property
    def range(self) -> tuple[float, float]:
        """(lowest, highest) value over the vertices: what every interpolated value lies within."""
        return float(self.values.min()), float(self.values.max())

    def _where(self, face, barycentrics):
        face = np.asarray(face, dtype=np.int64)
        bary = np.asarray(barycentrics, dtype=np.float64)
        if face.ndim != 1 or bary.shape != (len(face), 3):
            raise ValueError(f"face must be (k,) and barycentrics (k, 3); got {face.shape} and {bary.shape}")
        return face, bary

    def voxels(self, reach: float, spacing: float | None = None) -> "VoxelGrid":
        """The field in 3D, for values at impulses off the surface (see :func:`_voxels_of`)."""
        return _voxels_of(self, reach, spacing)

    def __repr__(self) -> str:
        return (f"ScalarField({self.name!r}, {len(self.values)} vertices, "
                f"range {self.values.min():g}..{self.values.max():g})")


class _Reads:
    """Which texels a field's voxels read: each voxel's uv, and the voxels grouped by the texel
    their bilinear lookups start from (``order[offsets[s]:offsets[s + 1]]`` start at texel s), so
    a dab finds the voxels it changes without visiting every voxel."""

    def __init__(self, uv, order, offsets):
        self.uv, self.order, self.offsets = uv, order, offsets

    @classmethod
    def of(cls, uv, start, texels: int) -> "_Reads":
        order = np.argsort(start, kind="stable").astype(np.int32)
        offsets = np.zeros(texels + 1, np.int32 if len(start) < 2 ** 31 else np.int64)
        np.cumsum(np.bincount(start, minlength=texels), out=offsets[1:])
        return cls(uv, order, offsets)

    def starting_at(self, texels) -> np.ndarray:
        """The voxels (sorted flat indices) whose lookups start at any of `texels`."""
        first = self.offsets[texels].astype(np.int64)
        count = self.offsets[np.asarray(texels) + 1] - first
        at = np.repeat(first - (np.cumsum(count) - count), count) + np.arange(int(count.sum()))
        return sets.unique(self.order[at]).astype(np.int64)


class TexelField:
    """Field `name` painted per texel: an image (height, width) over the uv square, read at a
    sample through `uvs`, the corner uvs (m, 3, 2) of the surface's faces (the atlas it was
    painted on, kept with the field so a bake or preview reads it whatever uvs the surface has),
    bilinearly, texel centres at ((x + ½) / W, 1 − (y + ½) / H) as in a bake.

    What the paint window stores: detail finer than the triangles (a brush smaller than a face
    of a low-poly mesh). Lookups inside a chart read only texels the paint atlas rasterises
    (within a texel of a triangle), which a dab reaches like any other."""

    def __init__(self, surface, uvs, image, name: str = "mask"):
        check_name(name)
        self.surface = surface
        self.name = name
        uv = np.asarray(uvs, dtype=np.float64)
        if uv.shape != (len(surface.faces), 3, 2):
            raise ValueError(f"a texel field's uvs must be (faces, 3, 2) = ({len(surface.faces)}, 3, 2), "
                             f"got shape {uv.shape}")
        if not np.isfinite(uv).all():
            raise ValueError("a texel field's uvs must be finite")
        self.uvs = uv
        self.image, self._range = _checked_image(name, image)  # the image is read-only: its range holds
        self.uvs.setflags(write=False)

    def at(self, face, barycentrics) -> np.ndarray:
        """(k,) values at the samples (face (k,), barycentrics (k, 3))."""
        face = np.asarray(face, dtype=np.int64)
        bary = np.asarray(barycentrics, dtype=np.float64)
        if face.ndim != 1 or bary.shape != (len(face), 3):
            raise ValueError(f"face must be (k,) and barycentrics (k, 3); got {face.shape} and {bary.shape}")
        uv = np.einsum("kc,kcd->kd", bary, self.uvs[face])
        return bilinear(self.image, uv)

    @property
    def range(self) -> tuple[float, float]:
        return self._range

    def voxels(self, reach: float, spacing: float | None = None) -> "VoxelGrid":
        return _voxels_of(self, reach, spacing)

    def voxel_spacing(self, reach: float) -> float:
        """The spacing :meth:`voxels` gives by default, without making them."""
        return _field_box(self, reach)[2]

    def voxel_box(self, reach: float) -> tuple:
        """What identifies the voxels :meth:`voxels` gives by default (their box and spacing):
        voxels of two reaches with the same box hold the same values."""
        return _box_key(*_field_box(self, reach))

    def _lookups(self, n, face, bary):
        """The voxel values at closest points (face, bary) of a grid of `n` voxels, and what
        :meth:`repainted` needs to redo them (:class:`_Reads`)."""
        uv = np.einsum("kc,kcd->kd", bary, self.uvs[face])
        values = np.asarray(bilinear(self.image, uv), np.float32).reshape(n)
        x0, y0, _, _ = _bilinear_corner(self.image.shape, uv)
        return values, _Reads.of(uv, (y0 * self.image.shape[1] + x0).astype(np.int32), self.image.size)

    def repainted(self, image, pixels) -> tuple:
        """This field with `image`, which differs from this field's image only at the flat texel
        indices `pixels` (a brush dab): the voxels made so far are carried over, looked up again
        only where they read those texels (bilinearly: a texel and its three successors) and
        dilated again only around them. Also returns the voxels whose value changed — their
        centres (k, 3) and distances to the surface (k,): what the changed texels can reach —
        or None, None when no voxels had been made (nothing to compare with)."""
        new = TexelField(self.surface, self.uvs, image, self.name)
        if new.image.shape != self.image.shape:
            raise ValueError(f"a repainted field keeps its size {self.image.shape}, got {new.image.shape}")
        # snapshots: a worker may be making this field's voxels meanwhile
        held = list(self.__dict__.get("_voxel_values", {}).items())
        if not held:
            return new, None, None
        h, w = self.image.shape
        # a lookup starting at texel s reads s, s + 1, s + w and s + w + 1: the starts that read a
        # changed texel p are p and its neighbours to the left and above
        p = np.asarray(pixels, np.int64).reshape(-1)
        x, y = p % w, p // w
        starts = np.concatenate([p, (p - 1)[x > 0], (p - w)[y > 0], (p - w - 1)[(x > 0) & (y > 0)]])
        grids = list(self.__dict__.get("_voxels", {}).items())
        points, depths = [], []
        new_values, new_grids = {}, {}
        for box, (values, reads) in held:
            idx = reads.starting_at(starts)
            uv = reads.uv
            looked = np.asarray(bilinear(new.image, uv[idx]), np.float32)
            changed = idx[looked != values.reshape(-1)[idx]]
            values = values.copy()
            values.reshape(-1)[idx] = looked
            new_values[box] = (values, reads)
            for key, grid in grids:
                if key[0] == box:
                    new_grids[key] = grid.repainted(values, changed, new.range)
            lower, upper, spacing = np.asarray(box[:3]), np.asarray(box[3:6]), box[6]
            centres = lower + spacing * np.stack(np.unravel_index(changed, values.shape), axis=1)
            _, face, bary = _closest_map(self.surface, lower, upper, spacing)
            closest = np.einsum("kc,kcd->kd", bary[changed], self.surface.vertices[self.surface.faces[face[changed]]])
            points.append(centres)
            depths.append(np.linalg.norm(centres - closest, axis=1))
        new.__dict__["_voxel_values"] = new_values
        new.__dict__["_voxels"] = new_grids
        return new, np.concatenate(points), np.concatenate(depths)

    def _detail(self) -> float:
        """A texel's size on the surface, were the atlas to fill the uv square."""
        return math.sqrt(self.surface.area / self.image.size)

    def __repr__(self) -> str:
        h, w = self.image.shape
        return f"TexelField({self.name!r}, {w} x {h} texels, range {self.range[0]:g}..{self.range[1]:g})"


def check_image(name: str, image) -> np.ndarray:
    """A texel field's image as float32 (h, w), or ValueError naming what is wrong."""
    return _checked_image(name, image)[0]


def _checked_image(name: str, image) -> tuple:
    """check_image's image (a read-only copy) and its (min, max)."""
    check_name(name)
    try:
        v = np.array(image, dtype=np.float32)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an image of numbers (height, width)") from None
    if v.ndim != 2 or min(v.shape) < 1:
        raise ValueError(f"{name} must be an image (height, width), got shape {v.shape}")
    # NaN propagates through min and max, so one pass each finds it
    low, high = v.min(), v.max()
    if not (np.isfinite(low) and np.isfinite(high)):
        raise ValueError(f"{name} must be finite: {int((~np.isfinite(v)).sum())} texels are not")
    lo, hi = FIELDS[name]
    if low < np.float32(lo) or high > np.float32(hi):
        raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}], its texels span {low:g}..{high:g}")
    v.setflags(write=False)
    return v, (float(low), float(high))


def _bilinear_corner(shape, uv):
    """Where a bilinear lookup at uvs (k, 2) of an image of `shape` starts: the texel (x0, y0) it
    reads with its successors, and the fractions (fx, fy) towards them."""
    h, w = shape
    x = np.clip(uv[:, 0] * w - 0.5, 0.0, w - 1.0)
    y = np.clip((1.0 - uv[:, 1]) * h - 0.5, 0.0, h - 1.0)
    x0 = np.minimum(x.astype(np.int64), max(w - 2, 0))
    y0 = np.minimum(y.astype(np.int64), max(h - 2, 0))
    return x0, y0, (x - x0) if w > 1 else 0.0 * x, (y - y0) if h > 1 else 0.0 * y


def bilinear(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """`image` (h, w) read bilinearly at uvs (k, 2), clamped at its border; texel (x, y) centred at
    ((x + ½) / w, 1 − (y + ½) / h): row 0 is the top (v = 1), as bakes store it."""
    h, w = image.shape
    x0, y0, fx, fy = _bilinear_corner(image.shape, uv)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    top = image[y0, x0] * (1 - fx) + image[y0, x1] * fx
    bottom = image[y1, x0] * (1 - fx) + image[y1, x1] * fx
    return top * (1 - fy) + bottom * fy


def _voxels_of(f, reach: float, spacing: float | None) -> "VoxelGrid":
    """Field `f` in 3D, for values at impulses off the surface: voxels over the bounding box
    grown by `reach` (see :func:`_box`), each holding the field at its closest surface point,
    then dilated by `reach` (cached on `f`; the closest points are cached on the surface, so a
    repainted field costs only its lookups). `spacing` default: the field's detail (a vertex
    field's mean edge, a texel field's texel), coarsened to keep the grid within about a million
    voxels."""
    lower, upper, spacing = _field_box(f, reach, spacing)
    box = _box_key(lower, upper, spacing)
    grids = f.__dict__.setdefault("_voxels", {})
    key = (box, round(float(reach), 12))
    if key not in grids:
        values = f.__dict__.setdefault("_voxel_values", {})
        if box not in values:
            n, face, bary = _closest_map(f.surface, lower, upper, spacing)
            if isinstance(f, TexelField):
                values[box] = f._lookups(n, face, bary)
            else:
                values[box] = (np.asarray(f.at(face, bary), np.float32).reshape(n), None)
        grids[key] = VoxelGrid(lower, spacing, values[box][0], reach, f.range)
    return grids[key]


def _box_key(lower, upper, spacing) -> tuple:
    return tuple(np.round(np.r_[lower, upper, spacing], 12))


def _closest_map(surface, lower, upper, spacing):
    """The closest surface point (face, barycentrics) of every voxel centre of the box, cached on
    the surface: (counts per axis, face, barycentrics)."""
    key = _box_key(lower, upper, spacing)
    maps = surface.__dict__.setdefault("_closest_maps", {})
    if key not in maps:
        if len(maps) >= 4:
            maps.pop(next(iter(maps)))
        n, points = _grid_points(lower, upper, spacing)
        loc = surface.locate(points)
        maps[key] = (n, loc.face, loc.barycentrics)
    return maps[key]


def prepare(field, reach: float) -> None:
    """Make the closest-point map that ``field.voxels(reach)`` reads (cached on the surface),
    without the voxels: what a worker can do before a field is painted."""
    _closest_map(field.surface, *_field_box(field, reach))


def prepared(field, reach: float) -> bool:
    """Whether :func:`prepare` has nothing left to do."""
    box = _box_key(*_field_box(field, reach))
    return box in field.surface.__dict__.get("_closest_maps", {})


def _field_box(field, reach: float, spacing: float | None = None):
    """:func:`_box` of a field's voxels: at its own detail (a texel field's texel) by default."""
    return _box(field.surface, reach, spacing, field._detail() if isinstance(field, TexelField) else None)


def constant(surface, value: float, name: str = "mask") -> ScalarField:
    """Field `name` equal to `value` everywhere (the canvas a brush starts from)."""
    return ScalarField(surface, np.full(len(surface.vertices), float(value)), name)


def from_function(surface, function, name: str = "mask") -> ScalarField:
    """Field `name` from ``function(positions (n, 3)) -> (n,)`` at the surface's vertices."""
    values = np.asarray(function(np.asarray(surface.vertices)), dtype=np.float64)
    return ScalarField(surface, values, name)


def _box(surface, reach: float, spacing: float | None, detail: float | None = None):
    """The voxels' box, the bounding box grown by `reach` rounded up to a power of two (so that
    fields whose reach differs a little, a painted frequency's lowest scale moving, share one
    box and its closest-point map), and their spacing: `spacing` if given, else `detail` —
    default the mean edge length (a per-vertex field has no finer detail) — coarsened to about a
    million voxels."""
    reach = float(reach)
    grow = 2.0 ** math.ceil(math.log2(reach)) if reach > 0 else 0.0
    lower = surface.bounds[0] - grow
    upper = surface.bounds[1] + grow
    if spacing is not None:
        return lower, upper, float(spacing)
    if detail is None:  # the mean edge, kept on the (immutable) surface
        detail = surface.__dict__.get("_mean_edge")
        if detail is None:
            edges = surface.vertices[surface.faces[:, [1, 2, 0]]] - surface.vertices[surface.faces]
            detail = surface.__dict__["_mean_edge"] = float(np.linalg.norm(edges, axis=2).mean())
    return lower, upper, max(float(detail), float(np.prod(upper - lower) / _MAX_VOXELS) ** (1.0 / 3.0))


def _grid_points(lower, upper, spacing: float):
    """The voxel centres over `lower`..`upper`: their counts per axis and the points (k, 3)."""
    lower, upper = np.asarray(lower, np.float64), np.asarray(upper, np.float64)
    if not (spacing > 0):
        raise ValueError(f"voxel spacing must be > 0, got {spacing!r}")
    n = np.maximum(np.ceil((upper - lower) / spacing).astype(np.int64) + 1, 1)
    if int(np.prod(n)) > 64_000_000:
        raise ValueError(f"a voxel grid of {' x '.join(map(str, n))} is too large: give a larger spacing")
    axes = [lower[a] + spacing * np.arange(n[a]) for a in range(3)]
    return tuple(n), np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def dilated_reference(values, r: int):
    """The minimum and maximum of `values` over (2 r + 1)^3 windows, clamped at the border: the
    readable version of :func:`_dilated`, which the tests compare with it."""
    from scipy.ndimage import maximum_filter, minimum_filter

    return (minimum_filter(values, size=2 * r + 1, mode="nearest"),
            maximum_filter(values, size=2 * r + 1, mode="nearest"))


def _dilated(values, r: int):
    """:func:`dilated_reference` in C++ (noisepaint/dilate.h): a dab redoes the bounds around
    the voxels it changed, and scipy's filters were most of that."""
    from . import _core

    return _core.dilate_min_max(np.ascontiguousarray(values, np.float32), int(r))


class VoxelGrid:
    """A scalar field on voxels (what :meth:`GaborNoise.varying` reads at each impulse):
    ``values[i, j, k]`` at ``origin + spacing · (i, j, k)``, read trilinearly, and its dilated
    minimum and maximum, which bound the field within `reach` of any point (so that a sample
    knows which scales its impulses can have)."""

    def __init__(self, origin, spacing: float, values, reach: float, value_range=None):
        self.origin = np.asarray(origin, dtype=np.float64).reshape(3)
        self.spacing = float(spacing)
        self.values = np.ascontiguousarray(values, dtype=np.float32)
        if self.values.ndim != 3:
            raise ValueError(f"voxel values must be a 3D array, got shape {self.values.shape}")
        if not (self.spacing > 0 and np.isfinite(self.spacing)):
            raise ValueError(f"voxel spacing must be > 0, got {spacing!r}")
        if not np.isfinite(self.values).all() or not (self.values >= 0).all():
            raise ValueError("voxel values must be finite and >= 0")
        self.reach = float(reach)
        self.lo, self.hi = (float(self.values.min()), float(self.values.max())) if value_range is None \
            else (float(value_range[0]), float(value_range[1]))
        self.low, self.high = (np.ascontiguousarray(b) for b in _dilated(self.values, self._dilation()))

    def repainted(self, values, changed, value_range) -> "VoxelGrid":
        """This grid with `values`, which differ from its own only at the flat voxel indices
        `changed`: the dilated bounds redone only within their reach."""
        new = object.__new__(VoxelGrid)
        new.__dict__.update(self.__dict__)
        new.values = np.ascontiguousarray(values, dtype=np.float32)
        new.lo, new.hi = float(value_range[0]), float(value_range[1])
        new.low, new.high = self.low.copy(), self.high.copy()
        if len(changed):
            r = self._dilation()
            ijk = np.stack(np.unravel_index(changed, self.values.shape))
            shape = np.array(self.values.shape)
            a, b = np.maximum(ijk.min(axis=1) - r, 0), np.minimum(ijk.max(axis=1) + r + 1, shape)
            # the slab around the region holds every voxel a window inside the region reads
            sa, sb = np.maximum(a - r, 0), np.minimum(b + r, shape)
            slab = new.values[sa[0]:sb[0], sa[1]:sb[1], sa[2]:sb[2]]
            inner = tuple(slice(x - y, z - y) for x, y, z in zip(a, sa, b))
            region = tuple(slice(x, z) for x, z in zip(a, b))
            low, high = _dilated(slab, r)
            new.low[region], new.high[region] = low[inner], high[inner]
        return new

    def _dilation(self) -> int:
        """The dilation's half-width in voxels: a point within `reach` of p lies within
        reach + 2 sqrt(3) h of the corners of p's cell."""
        return int(np.ceil(self.reach / self.spacing + 2.0 * np.sqrt(3.0)))

    @classmethod
    def from_function(cls, function, lower, upper, spacing: float, reach: float, value_range=None) -> "VoxelGrid":
        """Voxels from ``function(points (k, 3)) -> (k,)`` over the box `lower`..`upper`."""
        n, points = _grid_points(lower, upper, spacing)
        values = np.asarray(function(points), dtype=np.float64).reshape(n)
        return cls(lower, spacing, values, reach, value_range)


class DirectionVoxels:
    """A direction field on voxels (what :meth:`GaborNoise.varying` reads where each impulse
    lies): ``values[i, j, k]`` (3-vectors) at ``origin + spacing · (i, j, k)``, blended
    trilinearly; for a line field (``lines``) the corners are first turned to one sign."""

    def __init__(self, origin, spacing: float, values, lines: bool = False):
        self.origin = np.asarray(origin, dtype=np.float64).reshape(3)
        self.spacing = float(spacing)
        self.values = np.ascontiguousarray(values, dtype=np.float32)
        if self.values.ndim != 4 or self.values.shape[3] != 3:
            raise ValueError(f"direction voxels must be (n0, n1, n2, 3), got shape {self.values.shape}")
        if not (self.spacing > 0 and np.isfinite(self.spacing)):
            raise ValueError(f"voxel spacing must be > 0, got {spacing!r}")
        if not np.isfinite(self.values).all():
            raise ValueError("direction voxels must be finite")
        self.lines = bool(lines)

    @classmethod
    def from_function(cls, function, lower, upper, spacing: float, lines: bool = False) -> "DirectionVoxels":
        """Voxels from ``function(points (k, 3)) -> (k, 3)`` over the box `lower`..`upper`."""
        n, points = _grid_points(lower, upper, spacing)
        values = np.asarray(function(points), dtype=np.float64).reshape(n + (3,))
        return cls(lower, spacing, values, lines)

    @classmethod
    def of(cls, field, reach: float, spacing: float | None = None) -> "DirectionVoxels":
        """A :class:`~noisepaint.fields.DirectionField` in 3D: each voxel holds the field at its
        closest surface point, over the bounding box grown by `reach` (cached on the field)."""
        key = (round(float(reach), 12), None if spacing is None else round(float(spacing), 12))
        cache = field.__dict__.setdefault("_voxels", {})
        if key not in cache:
            lower, upper, spacing = _box(field.surface, reach, spacing)
            n, face, bary = _closest_map(field.surface, lower, upper, spacing)
            cache[key] = cls(lower, spacing, field.at(face, bary).reshape(n + (3,)), lines=field.symmetry == 2)
        return cache[key]
