"""Surfaces: the triangle meshes every sampler (bake, preview, viewer) samples from.

>>> import noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
>>> surface.faces.shape, surface.has_uvs
((8192, 3), True)
>>> J, sign = surface.uv_jacobians()   # per face: uv -> tangent frame, and the handedness
>>> loc = surface.locate(surface.vertices[:3] + 0.01 * surface.vertex_normals[:3])
>>> bool(abs(loc.distance - 0.01).max() < 1e-9)
True

A Surface does not change: it is validated once, its arrays and everything derived from them are
read-only, and a new atlas makes a new surface (:meth:`Surface.with_atlas`, :meth:`with_uvs`),
which shares the geometry's derived data with the old one.

Conventions
-----------
- ``faces`` index ``vertices`` (positions, welded where the file repeats a position exactly, so
  that normals and impulse processes see one connected surface); ``uv_faces`` index ``uvs``
  separately, so UV seams stay seams.
- Faces keep the file's order: polygons (OBJ, PLY, OFF) are fanned in place. Faces of zero area are
  dropped with a warning; ``source_faces`` gives each kept face's index in the file's
  triangle list, so per-face data of the file can still be aligned.
- Tangent frames are rows (t, b, n): orthonormal and right-handed, n the normal.
"""
from __future__ import annotations

import dataclasses
import hashlib
import warnings
from functools import cached_property
from pathlib import Path

import numpy as np

from . import _validate


class SurfaceError(ValueError):
    """A mesh that cannot be used, with the reason (and the file, when there is one)."""


class SurfaceWarning(UserWarning):
    """Something about a mesh worth knowing that does not stop it from being used."""


@dataclasses.dataclass(frozen=True)
class MeshReport:
    """What validation found. Every count is also in the warnings it raised."""
    vertices: int
    faces: int
    dropped_faces: int          # zero-area faces removed
    welded_vertices: int        # exact duplicate positions merged (uv seams keep their uvs)
    unreferenced_vertices: int  # vertices no face uses
    non_manifold_edges: int     # edges shared by more than two faces
    boundary_edges: int         # edges of one face only (open surfaces have them)
    components: int             # connected pieces (through shared vertices)
    turned_faces: int = 0       # faces wound against their neighbours, turned to agree
    repeated_faces: int = 0     # faces on the corners of an earlier one, removed

    def __str__(self) -> str:
        repeated = f"{self.repeated_faces} repeated faces dropped, " if self.repeated_faces else ""
        return (f"{self.vertices} vertices, {self.faces} faces, {self.components} component(s), "
                f"{self.boundary_edges} boundary edges, {self.non_manifold_edges} non-manifold edges, "
                f"{self.dropped_faces} zero-area faces dropped, {repeated}{self.welded_vertices} duplicate "
                f"positions welded, {self.unreferenced_vertices} unreferenced vertices, "
                f"{self.turned_faces} faces turned to their neighbours' winding")


@dataclasses.dataclass(frozen=True)
class Location:
    """Closest surface points: face index, barycentrics (n, 3), the point, and its distance."""
    face: np.ndarray
    barycentrics: np.ndarray
    points: np.ndarray
    distance: np.ndarray


def tangent_frames(t: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(k, 3, 3) frames with rows t, b = n x t, n from tangent guesses t (k, 3) and unit normals n."""
    t = t - np.einsum("ij,ij->i", t, n)[:, None] * n
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    return np.stack([t, b, n], axis=1)


def reference_tangents(n: np.ndarray) -> np.ndarray:
    """A tangent guess per unit normal (k, 3): the x axis, or the y axis where n is within 26° of x."""
    t = np.zeros_like(n)
    near_x = np.abs(n[:, 0]) > 0.9
    t[~near_x, 0] = 1.0
    t[near_x, 1] = 1.0
    return t


def _frozen(a: np.ndarray, given=None) -> np.ndarray:
    """`a`, made read-only (a Surface's arrays never change); a copy first where it is (or shares
    memory with) the caller's array `given`, which stays as it was."""
    if given is not None and isinstance(given, np.ndarray) and np.may_share_memory(a, given):
        a = a.copy()
    a.setflags(write=False)
    return a


class frozen_property(cached_property):
    """A cached property whose array (or arrays, in a tuple) is read-only."""

    def __get__(self, instance, owner=None):
        if instance is None:
            return self
        if self.attrname in instance.__dict__:
            return instance.__dict__[self.attrname]
        value = self.func(instance)
        for a in (value if isinstance(value, tuple) else (value,)):
            if isinstance(a, np.ndarray):
                a.setflags(write=False)
        instance.__dict__[self.attrname] = value
        return value


# what the geometry determines: a new atlas (with_uvs) keeps these
_FARTHEST = 1e15  # the largest coordinate: squared lengths stay finite in float32 (embree) and areas exact

_GEOMETRY_CACHES = ("face_areas", "area", "used_vertices", "bounds", "diagonal", "face_normals", "vertex_normals",
                    "face_pairs", "face_pair_starts", "face_components", "encloses", "back_faces", "hash", "_aabb",
                    "bvh")


class Surface:
    """A validated triangle mesh with normals, frames, optional UVs, and surface queries.

    Parameters
    ----------
    vertices : (n, 3) real array
    faces : (m, 3) integer array into ``vertices``
    uvs : (k, 2) real array, optional
    uv_faces : (m, 3) integer array into ``uvs``; defaults to ``faces`` (then ``uvs`` has one
        row per vertex)
    name : str, used in messages
    normal_weighting : ``"angle"`` (default) or ``"area"``: how face normals are averaged into
        vertex normals
    source : the file it was read from (``load_surface`` sets it), or None

    Attributes (read-only): ``vertices``, ``faces``, ``uvs``, ``uv_faces`` and ``uv_tiles`` (the
    UDIM tile of each face, 0 outside the UDIM range) as validated; ``source_faces`` (each kept face's index among the
    given ones); ``edges`` (every undirected edge once, sorted, smaller index first);
    ``report`` (a MeshReport); ``source``; ``atlas_info`` (what xatlas did, for a surface made
    by with_atlas, else None).
    """

    def __init__(self, vertices, faces, uvs=None, uv_faces=None, *, name: str = "mesh",
                 normal_weighting: str = "angle", source=None, _welded: int = 0):
        if normal_weighting not in ("angle", "area"):
            raise SurfaceError(f"normal_weighting must be 'angle' or 'area', got {normal_weighting!r}")
        name = str(name)
        V = _validate.real_rows("vertices", vertices, 3, SurfaceError)
        if len(V) == 0:
            raise SurfaceError(f"{name}: vertices is empty: a surface needs at least three vertices")
        F = _validate.index_rows("faces", faces, len(V), "vertices", SurfaceError)
        UV, UVF = _checked_uvs(uvs, uv_faces, F, len(V))

        # coordinates whose squares overflow cannot be measured, let alone rendered in float32
        far = np.flatnonzero(np.abs(V).max(axis=1) > _FARTHEST)
        if len(far):
            where = ", ".join(f"{x:g}" for x in V[far[0]])
            others = "" if len(far) == 1 else f" ({len(far) - 1} more {'is' if len(far) == 2 else 'are'})"
            raise SurfaceError(f"{name}: vertex number {far[0] + 1} of {len(V)} lies at ({where}){others}: coordinates "
                               f"must be within ±{_FARTHEST:g}; rescale the mesh")
        # zero-area faces (including repeated indices): dropped, counted
        scale = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
        dbl = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
        keep = dbl > 1e-12 * max(scale, 1e-300) ** 2
        dropped = int(len(F) - keep.sum())
        if not keep.any():
            raise SurfaceError(f"{name}: all {len(F)} faces have zero area: nothing to texture")
        if dropped:
            warnings.warn(f"{name}: dropped {dropped} zero-area faces of {len(F)} "
                          "(source_faces maps kept faces to the original order)", SurfaceWarning, stacklevel=2)
            F = F[keep]
            if UVF is not None:
                UVF = UVF[keep]
        kept = np.flatnonzero(keep)
        dbl = dbl[keep]
        repeated = 0
        edges, counts, components = _topology(F, len(V))
        # a face on the corners of an earlier one, wound the same way (a doubled export, merged
        # scans), repeats its surface: dropped, counted (wound the other way it is a back face).
        # Only an edge of three or more faces can hold one.
        if len(counts) and counts.max() > 2:
            start = np.argmin(F, axis=1)[:, None]  # each face turned to start at its least corner
            _, first = np.unique(np.take_along_axis(F, (start + np.arange(3)) % 3, axis=1), axis=0, return_index=True)
            if len(first) < len(F):
                alone = np.zeros(len(F), bool)
                alone[first] = True
                warnings.warn(f"{name}: dropped {len(F) - len(first)} faces that repeat the corners of another "
                              "(source_faces maps kept faces to the original order)", SurfaceWarning, stacklevel=2)
                F, kept, dbl = F[alone], kept[alone], dbl[alone]
                if UVF is not None:
                    UVF = UVF[alone]
                repeated = int((~alone).sum())
                edges, counts, components = _topology(F, len(V))
        d = self.__dict__
        d["name"] = name
        d["normal_weighting"] = normal_weighting
        d["source"] = None if source is None else Path(source)
        d["source_faces"] = _frozen(kept)
        d["vertices"] = _frozen(V, vertices)
        d["faces"] = _frozen(np.ascontiguousarray(F), faces)
        d["_double_areas"] = _frozen(dbl)
        d["atlas_info"] = None
        # faces wound against their neighbours (a bad export's) would turn their normals, and so
        # the vertex normals, frames and charts around them, the other way: they are turned
        # (edges, counts and components are the same after any turning)
        turn = None if _no_edge_twice(self.faces, len(V)) else \
            _against_neighbours(V, self.faces, self.face_pairs, self.face_pair_starts, self._double_areas, edges,
                                counts)
        turned = 0 if turn is None else int(turn.sum())
        if turned:
            F = self.faces.copy()
            F[turn] = F[turn][:, [0, 2, 1]]
            d["faces"] = _frozen(F)
            d.pop("face_pair_starts")  # the pairs themselves do not depend on the winding
            if UVF is not None:
                UVF = UVF.copy()
                UVF[turn] = UVF[turn][:, [0, 2, 1]]
            warnings.warn(f"{name}: {turned} of {len(F)} faces were wound against their neighbours and are turned "
                          f"to agree with them{' (with their uvs)' if UVF is not None else ''}", SurfaceWarning,
                          stacklevel=2)
        self._set_uvs(UV, UVF, uvs, uv_faces)
        d["edges"] = _frozen(edges)
        used = np.zeros(len(V), bool)
        used[self.faces.ravel()] = True
        d["report"] = MeshReport(vertices=len(V), faces=len(self.faces), dropped_faces=dropped, welded_vertices=_welded,
                                 unreferenced_vertices=int((~used).sum()), non_manifold_edges=int((counts > 2).sum()),
                                 boundary_edges=int((counts == 1).sum()), components=components,
                                 turned_faces=turned, repeated_faces=repeated)
        if self.report.non_manifold_edges:  # several components are no problem: the report counts them
            warnings.warn(f"{name}: {self.report.non_manifold_edges} non-manifold edges (shared by three or more "
                          "faces): vertex normals there average all of them; the mesh is still usable",
                          SurfaceWarning, stacklevel=2)

    def __setattr__(self, name, value):
        raise AttributeError(f"a Surface does not change ({name!r}): with_uvs or with_atlas make a new one")

    def _set_uvs(self, UV, UVF, given_uvs=None, given_uv_faces=None) -> None:
        d = self.__dict__
        d["uvs"] = None if UV is None else _frozen(UV, given_uvs)
        d["uv_faces"] = None if UVF is None else _frozen(np.ascontiguousarray(UVF), given_uv_faces)
        d["uv_tiles"] = None if UV is None else _frozen(_tiles_of(UV, UVF))

    # --- new uvs: a new surface -----------------------------------------------------------
    def with_uvs(self, uvs, uv_faces=None, *, atlas_info: dict | None = None) -> "Surface":
        """The same surface with other uvs (``uv_faces`` one row per face, into ``uvs``). The
        geometry and what is derived from it (normals, the ray-casting scene) are shared."""
        UV, UVF = _checked_uvs(uvs, uv_faces, self.faces, len(self.vertices))
        new = object.__new__(Surface)
        keep = ("name", "normal_weighting", "source", "source_faces", "vertices", "faces", "_double_areas", "edges",
                "report") + _GEOMETRY_CACHES
        new.__dict__.update({k: v for k, v in self.__dict__.items() if k in keep})
        new.__dict__["atlas_info"] = atlas_info
        new._set_uvs(UV, UVF, uvs, uv_faces)
        return new

    def with_atlas(self, resolution: int = 2048, *, texels_per_unit: float | None = None, padding: int | None = None,
                   cache: bool = True, progress: bool = False, mode: str = "auto") -> "Surface":
        """The same surface with a new uv atlas (replacing any uvs it has).

        ``resolution`` is the atlas size in texels the charts are packed for; ``padding`` the
        gutter between charts in texels (default resolution / 512, at least 2). With
        ``texels_per_unit`` the texel density is fixed and charts that do not fit one atlas go
        to further atlases, mapped to UDIM tiles (atlas k at u offset k % 10, v offset k // 10).
        ``mode``: ``"quality"`` xatlas's charts (about 0.27 ms a face), ``"fast"`` projection
        charts packed by xatlas (seconds for a million faces, about two thirds of the square
        used against xatlas's charts' four fifths), ``"auto"`` (default) xatlas's charts up to
        100k faces and within three times their expected time, projection charts otherwise
        (noisepaint.atlas). xatlas runs in a worker process (it can crash on some meshes) and is
        retried on tiny perturbations of the positions; atlases are cached by mesh hash and
        options. ``atlas_info`` of the new surface says what was done.
        """
        from .atlas import compute_atlas

        uvs, uv_faces, info = compute_atlas(self, resolution=resolution, texels_per_unit=texels_per_unit,
                                            padding=padding, cache=cache, progress=progress, mode=mode)
        return self.with_uvs(uvs, uv_faces, atlas_info=info)

    # --- geometry -------------------------------------------------------------------------
    @property
    def has_uvs(self) -> bool:
        return self.uvs is not None

    @frozen_property
    def face_areas(self) -> np.ndarray:
        return 0.5 * self._double_areas

    @cached_property
    def area(self) -> float:
        return float(self.face_areas.sum())

    @frozen_property
    def used_vertices(self) -> np.ndarray:
        """The vertices some face uses: all of them, unless the file holds strays (a modeller's
        leftover, a scan's outlier), which the bounds, the framing and the up axis leave out."""
        if self.report.unreferenced_vertices == 0:
            return self.vertices
        used = np.zeros(len(self.vertices), bool)
        used[self.faces.ravel()] = True
        return self.vertices[used]

    @frozen_property
    def bounds(self) -> tuple:
        """(lowest, highest) corners of the bounding box of the surface (its used vertices): a
        stray vertex would stretch the diagonal presets measure frequencies in, and the voxels
        of painted fields."""
        return self.used_vertices.min(axis=0), self.used_vertices.max(axis=0)

    @cached_property
    def diagonal(self) -> float:
        """The length of the bounding box's diagonal (presets measure frequencies in it)."""
        lo, hi = self.bounds
        return float(np.linalg.norm(hi - lo))

    @cached_property
    def centre(self) -> np.ndarray:
        """The centre of the bounding box. What goes to float32 code (embree, xatlas, glTF) is
        taken about it: float32 keeps about one unit at 10⁷ from the origin (map coordinates)."""
        lo, hi = self.bounds
        return 0.5 * (lo + hi)

    @frozen_property
    def face_normals(self) -> np.ndarray:
        V, F = self.vertices, self.faces
        n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        return n / self._double_areas[:, None]

    @frozen_property
    def vertex_normals(self) -> np.ndarray:
        """Unit vertex normals, face normals averaged by incident angle (or area), via libigl.
        Unreferenced vertices get (0, 0, 1)."""
        import igl

        kind = (igl.PerVertexNormalsWeightingType.PER_VERTEX_NORMALS_WEIGHTING_TYPE_ANGLE
                if self.normal_weighting == "angle"
                else igl.PerVertexNormalsWeightingType.PER_VERTEX_NORMALS_WEIGHTING_TYPE_AREA)
        N = np.asarray(igl.per_vertex_normals(self.vertices, self.faces, kind, self.face_normals), dtype=np.float64)
        length = np.linalg.norm(N, axis=1)
        bad = ~(length > 1e-12) | ~np.isfinite(length)
        if bad.any():
            # unreferenced vertices, or normals that cancel (a vertex where opposite sheets meet):
            # fall back to the first incident face's normal, else +z
            N[bad] = 0.0
            fallback = np.zeros((len(N), 3))
            fallback[:, 2] = 1.0
            fallback[self.faces[::-1].ravel()] = np.repeat(self.face_normals[::-1], 3, axis=0)
            N[bad] = fallback[bad]
            length = np.linalg.norm(N, axis=1)
        return N / length[:, None]

    @frozen_property
    def face_pairs(self) -> np.ndarray:
        """(k, 2) int64: the faces that share an edge, a row per shared edge. The faces around a
        non-manifold edge form a chain (each paired with the next), so they stay connected
        without a pair for every two of them."""
        f = self.faces
        m = len(f)
        e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        key = e[:, 0].astype(np.int64) * (len(self.vertices) + 1) + e[:, 1]
        owner = np.tile(np.arange(m, dtype=np.int64), 3)
        order = np.argsort(key, kind="stable")
        key, owner = key[order], owner[order]
        same = key[1:] == key[:-1]
        return np.stack([owner[:-1][same], owner[1:][same]], axis=1)

    @frozen_property
    def face_pair_starts(self) -> np.ndarray:
        """(k, 2) int: for each row of :attr:`face_pairs`, the corner (0, 1, 2) of each of its two
        faces where their shared edge starts: it runs from that corner to the next (0 -> 1 -> 2 ->
        0). The two faces wind consistently where the edge starts at different vertices."""
        F, pairs = self.faces, self.face_pairs

        def start(face, other):
            shared = (F[face][:, :, None] == F[other][:, None, :]).any(axis=2)  # (k, 3) corners on the edge
            return np.argmax(shared & np.roll(shared, -1, axis=1), axis=1)  # the one whose successor is too

        return np.stack([start(pairs[:, 0], pairs[:, 1]), start(pairs[:, 1], pairs[:, 0])], axis=1)

    @frozen_property
    def face_components(self) -> np.ndarray:
        """(m,) int64: each face's piece of the surface connected through shared edges (0, 1, ...
        in order of their first face). Parts that only touch at a vertex or cross each other (a
        character's eyes in its head) are pieces of their own, though ``report.components``,
        which counts pieces through shared vertices, may count them as one."""
        from . import _core

        return _core.connected_pieces(np.ascontiguousarray(self.face_pairs), len(self.faces))[1]

    @frozen_property
    def encloses(self) -> bool:
        """Whether every piece is closed (each edge shared by two faces), its faces wound alike
        and turned out of the volume it bounds: then, seen from outside, the nearest face along
        any ray faces the viewer, and a renderer may skip the faces turned away (about half the
        paint view's render)."""
        r = self.report
        if r.boundary_edges or r.non_manifold_edges or not _no_edge_twice(self.faces, len(self.vertices)):
            return False
        # six times each piece's volume (divergence theorem; any origin, the piece being closed),
        # about the box centre to keep the products small
        signed = six_volumes(self.vertices[self.faces] - self.centre)
        return bool((np.bincount(self.face_components, signed) > 0).all())

    @cached_property
    def back_faces(self):
        """From which cameras the faces turned away cannot show (a `backfaces.BackFaces`): from
        outside for a surface that encloses its volume, from above its holes for an open one."""
        from .backfaces import BackFaces

        return BackFaces(self)

    @frozen_property
    def uv_areas(self) -> np.ndarray:
        """(m,) signed area of each face's uv triangle (negative: wound against the surface)."""
        self.require_uvs("uv areas")
        t = self.uvs[self.uv_faces]
        a, b = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
        return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])

    def face_frames(self) -> np.ndarray:
        """(m, 3, 3) rows (t, b, n): t along the face's first edge, n its normal."""
        V, F = self.vertices, self.faces
        return tangent_frames(V[F[:, 1]] - V[F[:, 0]], self.face_normals)

    def vertex_frames(self) -> np.ndarray:
        """(n, 3, 3) rows (t, b, n): t the world x axis projected to the tangent plane (the y
        axis where the normal is within 26° of x), n the vertex normal."""
        n = self.vertex_normals
        return tangent_frames(reference_tangents(n), n)

    @cached_property
    def hash(self) -> str:
        """SHA-256 of the positions and faces (what an atlas depends on)."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.vertices, np.float64).tobytes())
        h.update(np.ascontiguousarray(self.faces, np.int64).tobytes())
        return h.hexdigest()

    def interpolate(self, per_vertex: np.ndarray, face, barycentrics) -> np.ndarray:
        """Barycentric interpolation of per-vertex data (n_vertices, ...) at (face, barycentrics)."""
        face = np.asarray(face, dtype=np.int64)
        bary = np.asarray(barycentrics, dtype=np.float64)
        corners = np.asarray(per_vertex)[self.faces[face]]  # (k, 3, ...)
        return np.einsum("kc,kc...->k...", bary, corners)

    def shading_normals(self, face, barycentrics) -> np.ndarray:
        """Interpolated vertex normals, renormalised (the face normal where they cancel)."""
        n = self.interpolate(self.vertex_normals, face, barycentrics)
        length = np.linalg.norm(n, axis=1)
        bad = ~(length > 1e-12)
        if bad.any():
            n[bad] = self.face_normals[np.asarray(face)[bad]]
            length[bad] = 1.0
        return n / length[:, None]

    # --- queries --------------------------------------------------------------------------
    @cached_property
    def _aabb(self):
        import igl

        tree = igl.AABB()
        tree.init(self.vertices, self.faces)
        return tree

    def locate(self, points) -> Location:
        """Closest surface point of each query point: face, barycentrics, point, distance."""
        P = _validate.as_samples("points", points, (3,))
        if not np.isfinite(P).all():
            raise ValueError("points must be finite (NaN or infinite coordinates received)")
        if len(P) == 0:
            return Location(np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
        sqr, face, closest = self._aabb.squared_distance(self.vertices, self.faces, P)
        face = np.asarray(face, dtype=np.int64)
        closest = np.asarray(closest, dtype=np.float64)
        bary = self.barycentrics(face, closest)
        return Location(face, bary, closest, np.sqrt(np.maximum(np.asarray(sqr), 0.0)))

    def barycentrics(self, face, points) -> np.ndarray:
        """Barycentric coordinates of points (projected to the face's plane), clipped to the face."""
        V, F = self.vertices, self.faces[np.asarray(face, dtype=np.int64)]
        a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        e0, e1, d = b - a, c - a, np.asarray(points, np.float64) - a
        d00 = np.einsum("ij,ij->i", e0, e0)
        d01 = np.einsum("ij,ij->i", e0, e1)
        d11 = np.einsum("ij,ij->i", e1, e1)
        d20 = np.einsum("ij,ij->i", d, e0)
        d21 = np.einsum("ij,ij->i", d, e1)
        den = d00 * d11 - d01 * d01
        v = (d11 * d20 - d01 * d21) / den
        w = (d00 * d21 - d01 * d20) / den
        bary = np.clip(np.stack([1.0 - v - w, v, w], axis=1), 0.0, 1.0)
        return bary / bary.sum(axis=1, keepdims=True)

    def require_uvs(self, what: str) -> None:
        """Raise SurfaceError saying that `what` needs uvs, unless the surface has them."""
        if not self.has_uvs:
            raise SurfaceError(f"{self.name} has no uvs: {what} needs them; make an atlas with "
                               "surface.with_atlas() (`--atlas` on the command line)")

    @frozen_property
    def uv_to_surface(self) -> np.ndarray:
        """(m, 3, 2): dP/d(u, v) per face (NaN rows for faces whose uv triangle has no area)."""
        self.require_uvs("uv_to_surface")
        V, F, UV, UF = self.vertices, self.faces, self.uvs, self.uv_faces
        E = np.stack([V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]], axis=2)       # (m, 3, 2)
        U = np.stack([UV[UF[:, 1]] - UV[UF[:, 0]], UV[UF[:, 2]] - UV[UF[:, 0]]], axis=2)  # (m, 2, 2)
        det = U[:, 0, 0] * U[:, 1, 1] - U[:, 0, 1] * U[:, 1, 0]
        scale = np.einsum("kij,kij->k", U, U)
        ok = np.abs(det) > 1e-14 * np.maximum(scale, 1e-300)
        Uinv = np.full_like(U, np.nan)
        d = det[ok]
        Uinv[ok, 0, 0] = U[ok, 1, 1] / d
        Uinv[ok, 0, 1] = -U[ok, 0, 1] / d
        Uinv[ok, 1, 0] = -U[ok, 1, 0] / d
        Uinv[ok, 1, 1] = U[ok, 0, 0] / d
        return np.einsum("kij,kjl->kil", E, Uinv)

    @frozen_property
    def uv_gradients(self) -> np.ndarray:
        """(m, 2, 3): the surface gradients of u and v per face — the pseudo-inverse of
        dP/d(u, v), so d(u, v) = G dP for a tangent step dP (NaN where the uv triangle has no area)."""
        D = self.uv_to_surface
        M = np.einsum("kai,kaj->kij", D, D)  # the uv map's metric
        det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] ** 2
        Minv = np.stack([np.stack([M[:, 1, 1], -M[:, 0, 1]], 1), np.stack([-M[:, 0, 1], M[:, 0, 0]], 1)], 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            Minv = Minv / det[:, None, None]
        return np.einsum("kij,kaj->kia", Minv, D)

    def uv_frames(self) -> np.ndarray:
        """(m, 3, 3) per-face frames (t, b, n) with t along the image of the u axis (dP/du):
        smooth within a chart, so anisotropic uv noise keeps its orientation across faces."""
        D = self.uv_to_surface
        t = D[:, :, 0].copy()
        bad = ~np.isfinite(t).all(axis=1) | ~(np.linalg.norm(t, axis=1) > 0)
        V, F = self.vertices, self.faces
        t[bad] = (V[F[:, 1]] - V[F[:, 0]])[bad]
        return tangent_frames(t, self.face_normals)

    def uv_jacobians(self, frames: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Per face the 2×2 Jacobian J = d(tangent coordinates)/d(u, v), and its handedness.

        The tangent coordinates are along (t, b) of ``frames`` (default :meth:`uv_frames`). On a
        mirrored chart (uv triangles wound against the surface) det J < 0 and the sign is -1;
        ``GaborNoise.uv(jacobians=J)`` handles either sign. Faces whose uv triangle has no area
        get NaN and sign 0.
        """
        D = self.uv_to_surface
        fr = self.uv_frames() if frames is None else np.asarray(frames, np.float64)
        if fr.shape != (len(self.faces), 3, 3):
            raise ValueError(f"frames must have shape ({len(self.faces)}, 3, 3), got {fr.shape}")
        J = np.einsum("kai,kil->kal", fr[:, :2, :], D)
        det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        sign = np.where(np.isfinite(det), np.sign(det), 0.0).astype(np.int8)
        return J, sign

    def uv_distortion(self) -> dict[str, np.ndarray]:
        """Per-face distortion of the uv map.

        ``area``: (uv area share) / (surface area share) — 1 where the texel density is the
        average, < 1 where the surface gets fewer texels. ``angle``: σ_max / σ_min of the map
        (1 = conformal). ``mirrored``: uv triangle wound against the surface. NaN for faces
        whose uv triangle has no area.
        """
        D = self.uv_to_surface
        s = np.full((len(D), 2), np.nan)
        ok = np.isfinite(D).all(axis=(1, 2))
        s[ok] = np.linalg.svd(D[ok], compute_uv=False)
        uv_area = self.uv_areas
        area = (np.abs(uv_area) / np.abs(uv_area).sum()) / (self.face_areas / self.area)
        area[~ok] = np.nan
        return {"area": area, "angle": s[:, 0] / s[:, 1], "mirrored": uv_area < 0}

    # --- ray casting --------------------------------------------------------------------------
    @cached_property
    def bvh(self):
        """The embree scene of the surface (built on first use), its vertices less
        :attr:`centre` (embree is float32): rays go in from their origins less it."""
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene, np.ascontiguousarray(self.vertices[self.faces] - self.centre, dtype=np.float32))
        # a first query commits (builds) the scene
        scene.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32), output=False)
        return scene

    def __repr__(self) -> str:
        uv = f", uvs {len(self.uvs)}" if self.has_uvs else ", no uvs"
        return f"Surface({self.name!r}: {len(self.vertices)} vertices, {len(self.faces)} faces{uv})"


def six_volumes(corners: np.ndarray) -> np.ndarray:
    """(k,) six times the signed volume of the tetrahedron each triangle (k, 3, 3) spans with the
    origin, p0 · (p1 × p2): summed over a closed piece's faces, six times the volume it bounds
    (the divergence theorem), positive when its faces turn out of it. Take the corners about a
    point near the piece (its box centre) to keep the products small."""
    return np.einsum("ij,ij->i", corners[:, 0], np.cross(corners[:, 1], corners[:, 2]))


def _no_edge_twice(F: np.ndarray, n_vertices: int) -> bool:
    """Whether no two faces run an edge in the same direction: then every two neighbours agree
    in their winding (the common case, decided without the face pairs)."""
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    key = np.sort(a.astype(np.int64) * n_vertices + b)
    return not (key[1:] == key[:-1]).any()


def _against_neighbours(V: np.ndarray, F: np.ndarray, pairs: np.ndarray, starts: np.ndarray,
                        double_areas: np.ndarray, edges: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(m,) bool: the faces to turn so that every two faces sharing an edge agree, i.e. run it in
    opposite directions (pairs: Surface.face_pairs, starts: face_pair_starts; edges and counts:
    _topology's). Each face is a
    pair of nodes, one per winding, joined straight for neighbours that agree and crosswise for
    those that do not: an orientable piece falls into two sheets, its two consistent windings.
    A piece that encloses a volume keeps the sheet whose normals point out of it (a closed mesh,
    or one with a few holes); a nearly flat one, the sheet that turns the least area. A
    non-orientable piece (one sheet) is left as it is."""
    from . import _core

    m, n = len(F), len(V)
    # pairs around a non-manifold edge (three faces or more) cannot all agree: they do not vote
    a, b = F[pairs[:, 0], starts[:, 0]], F[pairs[:, 0], (starts[:, 0] + 1) % 3]
    key = np.minimum(a, b).astype(np.int64) * n + np.maximum(a, b)
    faces_on = counts[np.searchsorted(edges[:, 0].astype(np.int64) * n + edges[:, 1], key)]
    pairs, starts = pairs[faces_on == 2], starts[faces_on == 2]
    f, g = pairs[:, 0], pairs[:, 1]
    agree = F[f, starts[:, 0]] != F[g, starts[:, 1]]
    if agree.all():
        return np.zeros(m, bool)
    straight = np.stack([f, g], axis=1)[agree]
    cross = np.stack([f, g], axis=1)[~agree]
    doubled = np.concatenate([straight, straight + m, cross + [0, m], cross + [m, 0]])
    label = _core.connected_pieces(np.ascontiguousarray(doubled, np.int64), 2 * m)[1]
    given, other = label[:m], label[m:]
    piece = np.minimum(given, other)
    # per piece, six times the volume the given winding encloses (the divergence theorem over its
    # faces, about the piece's centroid: exact for a closed piece, nearly so with small holes)
    corners = V[F]
    middle = corners.mean(axis=1)
    area = np.bincount(piece, double_areas, 2 * m)
    centre = np.stack([np.bincount(piece, double_areas * middle[:, k], 2 * m) for k in range(3)], axis=1)
    centre /= np.maximum(area, 1e-300)[:, None]
    signed = six_volumes(corners - centre[piece][:, None, :])
    volume = np.bincount(given, signed, 2 * m) - np.bincount(other, signed, 2 * m)  # per sheet
    encloses = np.abs(volume[given]) > 0.06 * (0.5 * area[piece]) ** 1.5  # a sphere's is 0.56, a disc's 0
    kept = np.bincount(given, double_areas, 2 * m)  # per sheet, the area keeping its winding there
    by_area = (kept[given] < kept[other]) | ((kept[given] == kept[other]) & (given > other))
    return (given != other) & np.where(encloses, volume[given] < 0, by_area)


def _checked_uvs(uvs, uv_faces, F: np.ndarray, n_vertices: int):
    """uvs (k, 2) and uv_faces (m, 3) validated against faces F, or (None, None)."""
    if uvs is None:
        if uv_faces is not None:
            raise SurfaceError("uv_faces given without uvs")
        return None, None
    UV = _validate.real_rows("uvs", uvs, 2, SurfaceError)
    UVF = F.copy() if uv_faces is None else _validate.index_rows("uv_faces", uv_faces, len(UV), "uvs",
                                                                 SurfaceError)
    if UVF.shape != F.shape:
        raise SurfaceError(f"uv_faces must have one row per face: faces has {len(F)}, uv_faces {len(UVF)}")
    if uv_faces is None and len(UV) != n_vertices:
        raise SurfaceError(f"uvs without uv_faces must have one row per vertex: {n_vertices} vertices, "
                           f"{len(UV)} uvs")
    return UV, UVF


def _tiles_of(uvs: np.ndarray, uv_faces: np.ndarray) -> np.ndarray:
    """UDIM tile number (1001 + u_tile + 10 v_tile) per face; 0 for a face outside the UDIM
    range (noisepaint.udim.face_tiles)."""
    from .udim import face_tiles

    return face_tiles(uvs, uv_faces)


def _topology(faces: np.ndarray, n_vertices: int):
    """Every undirected edge once (k, 2), sorted, the smaller vertex index first; how many faces
    use each; and the number of connected components (through shared vertices) among the used
    vertices (noisepaint/mesh.h)."""
    from . import _core

    return _core.mesh_topology(np.ascontiguousarray(faces, np.int64), int(n_vertices))
