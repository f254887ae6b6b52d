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
=============  ===========  ======================================================================

>>> import numpy as np, noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
>>> near = lambda p: np.linalg.norm(p - p.mean(0), axis=1) < 0.3 * surface.diagonal
>>> disc = from_function(surface, near, "mask")                  # 1 on a disc, 0 elsewhere
>>> round(float(disc.values.mean()), 2), disc.at(np.array([0]), np.array([[1.0, 0, 0]])).shape
(0.55, (1,))
"""
from __future__ import annotations

import numpy as np

__all__ = ["ScalarField", "VoxelGrid", "DirectionVoxels", "constant", "from_function", "FIELDS"]

_MAX_VOXELS = 1_000_000

# name: (lowest, highest) value; what each field means is in the module doc
FIELDS = {"mask": (0.0, 1.0), "frequency": (1.0 / 16.0, 16.0)}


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
        """The field in 3D, for values at impulses off the surface: voxels over the bounding box
        grown by `reach`, each holding the field at its closest surface point (cached per reach
        and spacing). `spacing` default: the mean edge length (a per-vertex field has no finer
        detail), coarsened to keep the grid within about a million voxels."""
        key = (round(float(reach), 12), None if spacing is None else round(float(spacing), 12))
        cache = self.__dict__.setdefault("_voxels", {})
        if key not in cache:
            lower, upper, spacing = _box(self.surface, reach, spacing)
            cache[key] = VoxelGrid.from_function(_closest_values(self.surface, self.at), lower, upper, spacing, reach,
                                                 self.range)
        return cache[key]

    def __repr__(self) -> str:
        return (f"ScalarField({self.name!r}, {len(self.values)} vertices, "
                f"range {self.values.min():g}..{self.values.max():g})")


def constant(surface, value: float, name: str = "mask") -> ScalarField:
    """Field `name` equal to `value` everywhere (the canvas a brush starts from)."""
    return ScalarField(surface, np.full(len(surface.vertices), float(value)), name)


def from_function(surface, function, name: str = "mask") -> ScalarField:
    """Field `name` from ``function(positions (n, 3)) -> (n,)`` at the surface's vertices."""
    values = np.asarray(function(np.asarray(surface.vertices)), dtype=np.float64)
    return ScalarField(surface, values, name)


def _box(surface, reach: float, spacing: float | None):
    """The voxels' box, the bounding box grown by `reach`, and their spacing: default the mean
    edge length (a per-vertex field has no finer detail), coarsened to about a million voxels."""
    lower = surface.vertices.min(axis=0) - reach
    upper = surface.vertices.max(axis=0) + reach
    if spacing is None:
        edges = surface.vertices[surface.faces[:, [1, 2, 0]]] - surface.vertices[surface.faces]
        spacing = max(float(np.linalg.norm(edges, axis=2).mean()),
                      float(np.prod(upper - lower) / _MAX_VOXELS) ** (1.0 / 3.0))
    return lower, upper, spacing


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


def _closest_values(surface, at):
    """function(points) -> `at(face, barycentrics)` at each point's closest surface point."""
    def values(points):
        loc = surface.locate(points)
        return at(loc.face, loc.barycentrics)

    return values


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
        if not np.isfinite(self.values).all() or not (self.values > 0).all():
            raise ValueError("voxel values must be finite and > 0")
        self.reach = float(reach)
        self.lo, self.hi = (float(self.values.min()), float(self.values.max())) if value_range is None \
            else (float(value_range[0]), float(value_range[1]))
        from scipy.ndimage import maximum_filter, minimum_filter

        # a point within `reach` of p lies within reach + 2 sqrt(3) h of the corners of p's cell
        r = int(np.ceil(self.reach / self.spacing + 2.0 * np.sqrt(3.0)))
        self.low = np.ascontiguousarray(minimum_filter(self.values, size=2 * r + 1, mode="nearest"))
        self.high = np.ascontiguousarray(maximum_filter(self.values, size=2 * r + 1, mode="nearest"))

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
            cache[key] = cls.from_function(_closest_values(field.surface, field.at), lower, upper, spacing,
                                           lines=field.symmetry == 2)
        return cache[key]
