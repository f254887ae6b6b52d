"""Samples: points on a surface, and what evaluating noise at them needs.

Every consumer asks one question — what is the noise at these points, filtered over these
footprints? — so there is one record, :class:`Samples`, and one evaluator that takes it,
:meth:`noisepaint.Layers.evaluate`. Samplers make the record:

* :func:`texels` — the texels of a uv atlas a bilinear lookup inside a chart can read (bakes, the
  paint window's texture); :meth:`Texels.near` — those within a brush's radius of a point
* :func:`noisepaint.raycast.pixels` — camera rays through pixel points, with ray-differential
  footprints (previews)
* :func:`vertices` — the mesh's vertices, filtered to their spacing (quick looks, the viewer)
* :func:`random_points` — points uniformly distributed by area (tests, statistics)
* :func:`closest_points` — the surface points closest to given ones (patches, a cursor)

A footprint is the Jacobian of the sample's coordinates with respect to the pixel or texel: (3, 2)
for positions (solid and surface noise), (2, 2) for uvs. No footprint: point samples.

>>> import noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))
>>> s = nzp.samples.random_points(surface, 1000, seed=0)
>>> len(s), s.positions.shape, s.uvs.shape
(1000, (1000, 3), (1000, 2))
>>> tex = nzp.samples.texels(surface, 64, 64)
>>> tex.samples.footprints.shape[1:], bool(tex.index.max() < 64 * 64)
((3, 2), True)
"""
from __future__ import annotations

import dataclasses
import numbers
from functools import cached_property

import numpy as np

from . import _validate as V
from .fields import jacobians_at

__all__ = ["Samples", "Texels", "texels", "texel_triangles", "vertices", "random_points", "closest_points"]

# field: (trailing shape, dtype)
_FIELDS = {
    "face": ((), np.int64),
    "barycentrics": ((3,), np.float64),
    "positions": ((3,), np.float64),
    "normals": ((3,), np.float64),
    "uvs": ((2,), np.float64),
    "footprints": ((3, 2), np.float64),
    "uv_footprints": ((2, 2), np.float64),
    "uv_jacobians": ((2, 2), np.float64),
    "directions": ((3,), np.float64),
}


@dataclasses.dataclass(frozen=True)
class Samples:
    """Points on a surface: the inputs of every noise domain. Every array is optional (a sampler
    fills what it knows); all given arrays have one row per sample.

    face : (n,) int64 — the triangle of each sample
    barycentrics : (n, 3) — its position in the triangle
    positions : (n, 3) — solid and surface noise
    normals : (n, 3) — unit shading normals (surface noise)
    uvs : (n, 2) — uv noise
    footprints : (n, 3, 2) — d position / d (pixel or texel): filters solid and surface noise
    uv_footprints : (n, 2, 2) — d uv / d (pixel or texel): filters uv noise
    uv_jacobians : (n, 2, 2) — d (tangent frame) / d uv at the sample: uv noise's distortion
        compensation (see GaborNoise.uv)
    directions : (n, 3) — the direction field, unit tangent vectors (anisotropic surface noise)
    """

    face: np.ndarray | None = None
    barycentrics: np.ndarray | None = None
    positions: np.ndarray | None = None
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    footprints: np.ndarray | None = None
    uv_footprints: np.ndarray | None = None
    uv_jacobians: np.ndarray | None = None
    directions: np.ndarray | None = None

    def __post_init__(self):
        n = None
        for name, (trailing, dtype) in _FIELDS.items():
            value = getattr(self, name)
            if value is None:
                continue
            if dtype is np.int64:
                arr = np.asarray(value)
                if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer):
                    raise ValueError(f"face must be a (n,) integer array, got shape {arr.shape} and dtype {arr.dtype}")
                arr = np.ascontiguousarray(arr, dtype=np.int64)
                if n is not None and len(arr) != n:
                    raise ValueError(f"face must have one row per sample ({n}), got {len(arr)}")
            else:
                arr = V.as_samples(name, value, trailing, n)
            n = len(arr)
            object.__setattr__(self, name, arr)
        if n is None:
            raise ValueError("samples need at least one array (positions, uvs, ...)")
        object.__setattr__(self, "_n", n)

    def __len__(self) -> int:
        return self._n

    def take(self, index) -> "Samples":
        """The samples at `index` (an integer array or a boolean mask)."""
        return Samples(**{name: None if getattr(self, name) is None else getattr(self, name)[index]
                          for name in _FIELDS})

    def shifted(self, dx: float, dy: float) -> "Samples":
        """The samples moved by (dx, dy) pixels or texels along their footprints: positions by
        footprints @ (dx, dy), uvs by uv_footprints @ (dx, dy) (a supersampling offset; the
        frame, normals and directions are kept)."""
        step = np.array([dx, dy], np.float64)
        changes = {}
        if self.positions is not None and self.footprints is not None:
            changes["positions"] = self.positions + self.footprints @ step
        if self.uvs is not None and self.uv_footprints is not None:
            changes["uvs"] = self.uvs + self.uv_footprints @ step
        return dataclasses.replace(self, **changes)


# --- texels -----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Texels:
    """The covered texels of rows [y0, y0 + rows) of a width x height texture: their samples,
    their flat indices into the (height, width) image (row 0 at the top, v = 1), and coverage
    (2: centre inside a uv triangle, 1: within one texel of one). ``overlaps``: texels of the
    rasterised rows inside two uv triangles (overlapping charts)."""

    samples: Samples
    index: np.ndarray
    cover: np.ndarray
    width: int
    height: int
    y0: int = 0
    rows: int | None = None
    overlaps: int = 0

    def __len__(self) -> int:
        return len(self.index)

    def take(self, index) -> "Texels":
        return dataclasses.replace(self, samples=self.samples.take(index), index=self.index[index],
                                   cover=self.cover[index])

    @cached_property
    def _tree(self):
        from scipy.spatial import cKDTree

        return cKDTree(self.samples.positions)

    def near(self, point, radius: float) -> "Texels":
        """The texels whose surface points lie within `radius` (world units) of `point`: a brush's
        reach (the 3D ball; which of them a dab paints is the brush's decision)."""
        p = np.asarray(point, np.float64)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise ValueError(f"point must be 3 finite numbers, got {point!r}")
        r = V.real("radius", radius)
        if r < 0:
            raise ValueError(f"radius must be >= 0, got {radius!r}")
        return self.take(self.rows_near(p, r))

    def rows_near(self, point, radius: float) -> np.ndarray:
        """The rows (sorted) of :meth:`near`, without taking them."""
        if len(self) == 0:
            return np.empty(0, np.int64)
        p = np.asarray(point, np.float64)
        # the tree lists its answer as Python ints (about 75 ns each): past a quarter of the
        # texels one pass over all of them is cheaper, and counting first costs under a millisecond
        if 4 * self._tree.query_ball_point(p, radius, return_length=True) > len(self):
            d = self.samples.positions - p
            return np.flatnonzero(np.einsum("ij,ij->i", d, d) <= radius * radius)
        return np.sort(np.asarray(self._tree.query_ball_point(p, radius), np.int64))


def texel_triangles(surface, width: int, height: int, udim: int = 1001) -> np.ndarray:
    """(m, 3, 2) uv triangles in texel coordinates of UDIM tile `udim` (x = (u - u0) W,
    y = (1 - (v - v0)) H); faces of other tiles are NaN, which the rasteriser skips."""
    surface.require_uvs("texels")
    tri = surface.uvs[surface.uv_faces].astype(np.float64)
    u0, v0 = (udim - 1001) % 10, (udim - 1001) // 10
    out = np.empty_like(tri)
    out[..., 0] = (tri[..., 0] - u0) * width
    out[..., 1] = (1.0 - (tri[..., 1] - v0)) * height
    if (surface.uv_tiles != udim).any():
        out[surface.uv_tiles != udim] = np.nan
    return np.ascontiguousarray(out)


def texels(surface, width: int, height: int, *, rows=None, udim: int = 1001, field=None, face_jacobians=None,
           triangles=None, threads=None) -> Texels:
    """The texels of `surface`'s uv atlas (UDIM tile `udim`) at width x height that a bilinear
    lookup inside a chart reads: every texel whose centre is within one texel of a uv triangle.

    Each is the texel centre mapped through its triangle — on the triangle's extended plane for
    border texels, so lookups across a chart border interpolate — with the interpolated position,
    shading normal and uv there; its footprint is the face's dP/d(u, v) times the texel size in uv
    (1/width, -1/height: rows run down while v runs up). Rasterised in C++, deterministically
    (claims are ranked by centre inside, distance, face index).

    rows : (y0, y1), optional — only these rows (a band, to bound memory)
    field : a DirectionField — also its unit vectors at the samples (``directions``)
    face_jacobians : (m, 2, 2) per-face uv Jacobians (``fields.uv_jacobians``) or (m, 3, 2, 2)
        per-corner ones (``fields.corner_uv_jacobians``, interpolated) — also ``uv_jacobians`` at
        the samples (uv noise with distortion compensation)
    triangles : texel_triangles(surface, width, height, udim), when the caller has them
    """
    from . import _core

    width = V.integer("width", width, 1, 65536, " texels")
    height = V.integer("height", height, 1, 65536, " texels")
    y0, y1 = (0, height) if rows is None else (int(rows[0]), int(rows[1]))
    if not 0 <= y0 <= y1 <= height:
        raise ValueError(f"rows must be (y0, y1) with 0 <= y0 <= y1 <= {height}, got {rows!r}")
    tris = texel_triangles(surface, width, height, udim) if triangles is None else triangles
    face_img, bary_img, cover_img, overlaps = _core.rasterize(tris, 0, y0, width, y1 - y0, threads=threads)
    flow = field is not None and field.symmetry == 1
    index, face, bary, cover, pos, normals, uvs, fp, dirs = _core.texel_samples(
        face_img, bary_img, cover_img, surface.vertices, surface.faces, surface.vertex_normals,
        surface.face_normals, surface.uvs, surface.uv_faces, surface.uv_to_surface, 1.0 / width,
        -1.0 / height, vertex_directions=field.vectors if flow else None, threads=threads)
    if field is not None:
        if dirs is None:  # line fields: their own (tensor) interpolation
            dirs = field.at(face, bary)
        else:
            # a flow field interpolates linearly; where the blend cancels, the field's own rules
            length = np.linalg.norm(dirs, axis=1)
            weak = ~(length > 1e-9)
            dirs /= np.where(weak, 1.0, length)[:, None]
            if weak.any():
                dirs[weak] = field.at(face[weak], bary[weak])
    uv_fp = np.broadcast_to(np.array([[1.0 / width, 0.0], [0.0, -1.0 / height]]), (len(index), 2, 2))
    s = Samples(face=face, barycentrics=bary, positions=pos, normals=normals, uvs=uvs, footprints=fp,
                uv_footprints=uv_fp, directions=dirs,
                uv_jacobians=None if face_jacobians is None else jacobians_at(face_jacobians, face, bary))
    return Texels(s, index.astype(np.int64) + y0 * width, cover, width, height, y0, y1 - y0, int(overlaps))


# --- vertices and random points -----------------------------------------------------------------

def vertex_footprints(surface) -> np.ndarray:
    """(n, 3, 2) per vertex: its tangent plane scaled by half the mean incident edge length, so
    that noise at the vertices is filtered to what the vertex spacing can show."""
    Vx, edges = surface.vertices, surface.edges
    length = np.linalg.norm(Vx[edges[:, 0]] - Vx[edges[:, 1]], axis=1)
    total = np.zeros(len(Vx))
    count = np.zeros(len(Vx))
    for k in (0, 1):
        np.add.at(total, edges[:, k], length)
        np.add.at(count, edges[:, k], 1)
    h = 0.5 * total / np.maximum(count, 1)
    frames = surface.vertex_frames()
    return np.stack([frames[:, 0] * h[:, None], frames[:, 1] * h[:, None]], axis=2)


def vertices(surface, *, filtered: bool = True, field=None) -> Samples:
    """The mesh's vertices: positions, vertex normals, uvs (a vertex on a uv seam takes those of
    its first face), an incident face and its barycentrics; footprints of the vertex spacing
    (unless ``filtered=False``), so per-vertex colours show what the mesh can; with `field` its
    vectors. Unreferenced vertices get face -1."""
    nv = len(surface.vertices)
    face = np.full(nv, -1, np.int64)
    corner = np.zeros(nv, np.int64)
    F = surface.faces
    # the first face (and corner) of each vertex: written last-to-first so the first one stays
    order = np.arange(F.size)[::-1]
    face[F.ravel()[order]] = order // 3
    corner[F.ravel()[order]] = order % 3
    bary = np.zeros((nv, 3))
    bary[np.arange(nv), corner] = 1.0
    uvs = None
    if surface.has_uvs:
        uvs = np.zeros((nv, 2))
        used = face >= 0
        uvs[used] = surface.uvs[surface.uv_faces[face[used], corner[used]]]
    return Samples(face=face, barycentrics=bary, positions=surface.vertices, normals=surface.vertex_normals, uvs=uvs,
                   footprints=vertex_footprints(surface) if filtered else None,
                   directions=None if field is None else field.vectors)


def random_points(surface, n: int, seed: int = 0) -> Samples:
    """`n` points uniformly distributed by area (deterministic for a seed): face, barycentrics,
    position, interpolated unit normal and (when the surface has them) uv. No footprints."""
    if isinstance(n, bool) or not isinstance(n, (numbers.Integral, np.integer)) or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (numbers.Integral, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    cdf = np.cumsum(surface.face_areas)
    face = np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), len(cdf) - 1)
    r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
    bary = np.stack([1.0 - r1, r1 * (1.0 - r2), r1 * r2], axis=1)
    pos = np.einsum("kc,kcd->kd", bary, surface.vertices[surface.faces[face]])
    uvs = np.einsum("kc,kcd->kd", bary, surface.uvs[surface.uv_faces[face]]) if surface.has_uvs else None
    return Samples(face=face.astype(np.int64), barycentrics=bary, positions=pos,
                   normals=surface.shading_normals(face, bary), uvs=uvs)


def closest_points(surface, points, field=None) -> Samples:
    """The surface points closest to `points` (k, 3): face, barycentrics, position, interpolated
    unit normal, uv (when the surface has them) and, with a direction `field`, its directions
    there. No footprints: a patch of a tangent grid mapped onto the surface, a point under a
    cursor."""
    loc = surface.locate(points)
    face, bary = loc.face, loc.barycentrics
    uvs = np.einsum("kc,kcd->kd", bary, surface.uvs[surface.uv_faces[face]]) if surface.has_uvs else None
    return Samples(face=face, barycentrics=bary, positions=loc.points, normals=surface.shading_normals(face, bary),
                   uvs=uvs, directions=None if field is None else field.at(face, bary))
