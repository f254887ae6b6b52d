"""Surfaces: the triangle meshes every sampler (bake, preview, viewer) samples from.

>>> import noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
>>> surface.faces.shape, surface.has_uvs
((8192, 3), True)
>>> J, sign = surface.uv_jacobians()   # per face: uv -> tangent frame, and the handedness
>>> loc = surface.locate(surface.vertices[:3] + 0.01 * surface.vertex_normals[:3])
>>> bool(abs(loc.distance - 0.01).max() < 1e-9)
True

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

SUPPORTED_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")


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

    def __str__(self) -> str:
        return (f"{self.vertices} vertices, {self.faces} faces, {self.components} component(s), "
                f"{self.boundary_edges} boundary edges, {self.non_manifold_edges} non-manifold edges, "
                f"{self.dropped_faces} zero-area faces dropped, {self.welded_vertices} duplicate "
                f"positions welded, {self.unreferenced_vertices} unreferenced vertices")


@dataclasses.dataclass(frozen=True)
class Location:
    """Closest surface points: face index, barycentrics (n, 3), the point, and its distance."""
    face: np.ndarray
    barycentrics: np.ndarray
    points: np.ndarray
    distance: np.ndarray


@dataclasses.dataclass(frozen=True)
class SurfaceSamples:
    """Points on a surface: face, barycentrics, position, interpolated unit normal, uv (or None)."""
    face: np.ndarray
    barycentrics: np.ndarray
    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None

    def __len__(self) -> int:
        return len(self.face)


def _describe(name: str, arr) -> str:
    a = np.asarray(arr)
    return f"{name} has shape {a.shape} and dtype {a.dtype}"


def _as_vertices(value, name: str, width: int) -> np.ndarray:
    try:
        arr = np.asarray(value)
    except Exception as exc:
        raise SurfaceError(f"{name} must be an array of shape (n, {width}): {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != width or not (np.issubdtype(arr.dtype, np.floating)
                                                       or np.issubdtype(arr.dtype, np.integer)):
        raise SurfaceError(f"{name} must be a real array of shape (n, {width}); {_describe(name, arr)}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise SurfaceError(f"{name} holds NaN or infinite values in {int(bad.sum())} rows "
                           f"(first: row {first}, {arr[first].tolist()})")
    return arr


def _as_faces(value, name: str, count: int, target: str) -> np.ndarray:
    try:
        arr = np.asarray(value)
    except Exception as exc:
        raise SurfaceError(f"{name} must be an integer array of shape (m, 3): {exc}") from None
    if arr.size == 0:
        raise SurfaceError(f"{name} is empty: a surface needs at least one triangle")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise SurfaceError(f"{name} must have shape (m, 3) (triangles); {_describe(name, arr)}")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.issubdtype(arr.dtype, np.floating) or not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise SurfaceError(f"{name} must hold integer indices; {_describe(name, arr)}")
    arr = np.ascontiguousarray(arr, dtype=np.int64)
    lo, hi = int(arr.min()), int(arr.max())
    if lo < 0 or hi >= count:
        bad = np.flatnonzero(((arr < 0) | (arr >= count)).any(axis=1))
        raise SurfaceError(f"{name} index {lo if lo < 0 else hi} is out of range: {target} has {count} rows "
                           f"(valid 0..{count - 1}); {len(bad)} faces affected, first face {int(bad[0])}")
    return arr


def _weld_exact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge vertices with bit-identical positions, keeping first-occurrence order."""
    _, first, inverse = np.unique(vertices, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    if len(first) == len(vertices):
        return vertices, faces, 0
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return vertices[np.sort(first)], rank[inverse][faces], len(vertices) - len(first)


def _frames_from(t: np.ndarray, n: np.ndarray) -> np.ndarray:
    """(k, 3, 3) frames with rows t, b = n x t, n from tangent guesses t and unit normals n."""
    t = t - np.einsum("ij,ij->i", t, n)[:, None] * n
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    return np.stack([t, b, n], axis=1)


def _reference_tangents(n: np.ndarray) -> np.ndarray:
    """A tangent guess per normal: the x axis, or the y axis where n is close to x."""
    t = np.zeros_like(n)
    near_x = np.abs(n[:, 0]) > 0.9
    t[~near_x, 0] = 1.0
    t[near_x, 1] = 1.0
    return t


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
    """

    def __init__(self, vertices, faces, uvs=None, uv_faces=None, *, name: str = "mesh",
                 normal_weighting: str = "angle", _welded: int = 0):
        if normal_weighting not in ("angle", "area"):
            raise SurfaceError(f"normal_weighting must be 'angle' or 'area', got {normal_weighting!r}")
        self.name = str(name)
        self.normal_weighting = normal_weighting
        V = _as_vertices(vertices, "vertices", 3)
        if len(V) == 0:
            raise SurfaceError(f"{self.name}: vertices is empty: a surface needs at least three vertices")
        F = _as_faces(faces, "faces", len(V), "vertices")
        UV = UVF = None
        if uvs is not None:
            UV = _as_vertices(uvs, "uvs", 2)
            UVF = F.copy() if uv_faces is None else _as_faces(uv_faces, "uv_faces", len(UV), "uvs")
            if UVF.shape != F.shape:
                raise SurfaceError(f"uv_faces must have one row per face: faces has {len(F)}, uv_faces {len(UVF)}")
            if uv_faces is None and len(UV) != len(V):
                raise SurfaceError(f"uvs without uv_faces must have one row per vertex: {len(V)} vertices, "
                                   f"{len(UV)} uvs")
        elif uv_faces is not None:
            raise SurfaceError("uv_faces given without uvs")

        # zero-area faces (including repeated indices): dropped, counted
        scale = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
        dbl = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
        keep = dbl > 1e-12 * max(scale, 1e-300) ** 2
        dropped = int(len(F) - keep.sum())
        if not keep.any():
            raise SurfaceError(f"{self.name}: all {len(F)} faces have zero area: nothing to texture")
        self.source_faces = np.flatnonzero(keep)
        if dropped:
            warnings.warn(f"{self.name}: dropped {dropped} zero-area faces of {len(F)} "
                          "(source_faces maps kept faces to the original order)", SurfaceWarning, stacklevel=2)
            F = F[keep]
            if UVF is not None:
                UVF = UVF[keep]
        self.vertices = V
        self.faces = F
        self.uvs = UV
        self.uv_faces = UVF
        self.uv_tiles = None if UV is None else self._tiles_of(UV, UVF)
        self._double_areas = dbl[keep]
        self.report = self._analyse(dropped, _welded)
        if self.report.non_manifold_edges or self.report.components > 1:
            warnings.warn(f"{self.name}: {self.report.non_manifold_edges} non-manifold edges, "
                          f"{self.report.components} connected components (still usable)",
                          SurfaceWarning, stacklevel=2)

    # --- validation ---------------------------------------------------------------------
    def _analyse(self, dropped: int, welded: int) -> MeshReport:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        F = self.faces
        edges, counts = _unique_edges(F, len(self.vertices))
        self._edges = edges
        used = np.zeros(len(self.vertices), bool)
        used[F.ravel()] = True
        nv = len(self.vertices)
        adj = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(nv, nv))
        _, labels = connected_components(adj, directed=False)
        components = len(np.unique(labels[used]))
        return MeshReport(vertices=nv, faces=len(F), dropped_faces=dropped, welded_vertices=welded,
                          unreferenced_vertices=int((~used).sum()), non_manifold_edges=int((counts > 2).sum()),
                          boundary_edges=int((counts == 1).sum()), components=components)

    @staticmethod
    def _tiles_of(uvs: np.ndarray, uv_faces: np.ndarray) -> np.ndarray:
        """UDIM tile number (1001 + u_tile + 10 v_tile) per face, from the uv centroid."""
        c = uvs[uv_faces].mean(axis=1)
        tu = np.clip(np.floor(c[:, 0]), 0, 9).astype(np.int64)
        tv = np.maximum(np.floor(c[:, 1]), 0).astype(np.int64)
        return 1001 + tu + 10 * tv

    # --- geometry -------------------------------------------------------------------------
    @property
    def edges(self) -> np.ndarray:
        """(k, 2) every undirected edge once, the smaller vertex index first."""
        return self._edges

    @property
    def has_uvs(self) -> bool:
        return self.uvs is not None

    @cached_property
    def face_areas(self) -> np.ndarray:
        return 0.5 * self._double_areas

    @cached_property
    def area(self) -> float:
        return float(self.face_areas.sum())

    @cached_property
    def face_normals(self) -> np.ndarray:
        V, F = self.vertices, self.faces
        n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        return n / self._double_areas[:, None]

    @cached_property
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

    def face_frames(self) -> np.ndarray:
        """(m, 3, 3) rows (t, b, n): t along the face's first edge, n its normal."""
        V, F = self.vertices, self.faces
        return _frames_from(V[F[:, 1]] - V[F[:, 0]], self.face_normals)

    def vertex_frames(self) -> np.ndarray:
        """(n, 3, 3) rows (t, b, n): t the world x axis projected to the tangent plane (the y
        axis where the normal is within 26° of x), n the vertex normal."""
        n = self.vertex_normals
        return _frames_from(_reference_tangents(n), n)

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
        from ._validate import as_samples

        P = as_samples("points", points, (3,))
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

    def sample(self, n: int, seed: int = 0) -> SurfaceSamples:
        """`n` points uniformly distributed by area (deterministic for a seed)."""
        import numbers

        if isinstance(n, bool) or not isinstance(n, (numbers.Integral, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n!r}")
        if isinstance(seed, bool) or not isinstance(seed, (numbers.Integral, np.integer)):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        rng = np.random.default_rng(int(seed))
        cdf = np.cumsum(self.face_areas)
        face = np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), len(cdf) - 1)
        r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
        bary = np.stack([1.0 - r1, r1 * (1.0 - r2), r1 * r2], axis=1)
        pos = np.einsum("kc,kcd->kd", bary, self.vertices[self.faces[face]])
        uvs = None
        if self.has_uvs:
            uvs = np.einsum("kc,kcd->kd", bary, self.uvs[self.uv_faces[face]])
        return SurfaceSamples(face.astype(np.int64), bary, pos, self.shading_normals(face, bary), uvs)

    # --- UVs --------------------------------------------------------------------------------
    def ensure_uvs(self, resolution: int = 2048, *, force: bool = False, texels_per_unit: float | None = None,
                   padding: int | None = None, cache: bool = True, progress: bool = False) -> "Surface":
        """Give the surface an xatlas atlas if it has no UVs (or always, with ``force``).

        ``resolution`` is the atlas size in texels the charts are packed for; ``padding`` the
        gutter between charts in texels (default resolution / 512, at least 2). With
        ``texels_per_unit`` the texel density is fixed and charts that do not fit one atlas go
        to further atlases, mapped to UDIM tiles (atlas k at u offset k % 10, v offset k // 10).
        xatlas runs in a worker process (it can crash on some meshes) and is retried on tiny
        perturbations of the positions; atlases are cached by mesh hash and options.
        """
        if self.has_uvs and not force:
            return self
        from .atlas import compute_atlas

        uvs, uv_faces, info = compute_atlas(self, resolution=resolution, texels_per_unit=texels_per_unit,
                                            padding=padding, cache=cache, progress=progress)
        self.uvs, self.uv_faces = uvs, uv_faces
        self.uv_tiles = self._tiles_of(uvs, uv_faces)
        self.atlas_info = info
        return self

    def _require_uvs(self, what: str) -> None:
        if not self.has_uvs:
            raise SurfaceError(f"{self.name} has no uvs: {what} needs them; call surface.ensure_uvs() first")

    def uv_to_surface(self) -> np.ndarray:
        """(m, 3, 2): dP/d(u, v) per face (NaN rows for faces whose uv triangle has no area)."""
        self._require_uvs("uv_to_surface")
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

    def uv_gradients(self) -> np.ndarray:
        """(m, 2, 3): the surface gradients of u and v per face — the pseudo-inverse of
        dP/d(u, v), so d(u, v) = G dP for a tangent step dP (NaN where the uv triangle has no area)."""
        D = self.uv_to_surface()
        M = np.einsum("kai,kaj->kij", D, D)  # the uv map's metric
        det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] ** 2
        Minv = np.stack([np.stack([M[:, 1, 1], -M[:, 0, 1]], 1), np.stack([-M[:, 0, 1], M[:, 0, 0]], 1)], 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            Minv = Minv / det[:, None, None]
        return np.einsum("kij,kaj->kia", Minv, D)

    def uv_frames(self) -> np.ndarray:
        """(m, 3, 3) per-face frames (t, b, n) with t along the image of the u axis (dP/du):
        smooth within a chart, so anisotropic uv noise keeps its orientation across faces."""
        D = self.uv_to_surface()
        t = D[:, :, 0].copy()
        bad = ~np.isfinite(t).all(axis=1) | ~(np.linalg.norm(t, axis=1) > 0)
        V, F = self.vertices, self.faces
        t[bad] = (V[F[:, 1]] - V[F[:, 0]])[bad]
        return _frames_from(t, self.face_normals)

    def uv_jacobians(self, frames: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Per face the 2×2 Jacobian J = d(tangent coordinates)/d(u, v), and its handedness.

        The tangent coordinates are along (t, b) of ``frames`` (default :meth:`uv_frames`). On a
        mirrored chart (uv triangles wound against the surface) det J < 0 and the sign is -1;
        ``GaborNoise.uv(jacobians=J)`` handles either sign. Faces whose uv triangle has no area
        get NaN and sign 0.
        """
        D = self.uv_to_surface()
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
        D = self.uv_to_surface()
        s = np.full((len(D), 2), np.nan)
        ok = np.isfinite(D).all(axis=(1, 2))
        s[ok] = np.linalg.svd(D[ok], compute_uv=False)
        UV, UF = self.uvs, self.uv_faces
        a = UV[UF[:, 1]] - UV[UF[:, 0]]
        b = UV[UF[:, 2]] - UV[UF[:, 0]]
        uv_area = 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        area = (np.abs(uv_area) / np.abs(uv_area).sum()) / (self.face_areas / self.area)
        area[~ok] = np.nan
        return {"area": area, "angle": s[:, 0] / s[:, 1], "mirrored": uv_area < 0}

    # --- ray casting --------------------------------------------------------------------------
    @cached_property
    def bvh(self):
        """The embree scene of the surface (built on first use)."""
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene, np.ascontiguousarray(self.vertices[self.faces], dtype=np.float32))
        # a first query commits (builds) the scene
        scene.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32), output=False)
        return scene

    def __repr__(self) -> str:
        uv = f", uvs {len(self.uvs)}" if self.has_uvs else ", no uvs"
        return f"Surface({self.name!r}: {len(self.vertices)} vertices, {len(self.faces)} faces{uv})"


def load_surface(path, *, normal_weighting: str = "angle") -> Surface:
    """Load a triangle mesh (OBJ, PLY, STL, OFF, GLB/glTF) through trimesh.

    UVs are kept when the file has them (with their seams); positions repeated exactly are
    welded so the surface is connected; polygons are triangulated in file order. Raises
    FileNotFoundError for a missing file and SurfaceError naming the file and the reason for
    an unsupported, corrupt or unusable one.
    """
    import trimesh

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"mesh file not found: {path}")
    if path.is_dir():
        raise SurfaceError(f"{path} is a folder, not a mesh file")
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise SurfaceError(f"{path}: unsupported mesh format {suffix or '(no extension)'!r}; "
                           f"supported: {', '.join(SUPPORTED_SUFFIXES)}")
    raw = _read_polygons(path, suffix) if suffix in (".ply", ".off") else None
    if suffix == ".obj":
        V, F, UV, UVF = _read_obj(path)
    elif raw is not None:  # PLY / OFF with polygons: fanned here, in file order
        V, F, UV, UVF = raw
    else:
        try:
            loaded = trimesh.load(str(path), process=False, maintain_order=True)
        except Exception as exc:  # trimesh raises many kinds
            raise SurfaceError(f"{path}: cannot read the file as {suffix[1:].upper()}: "
                               f"{type(exc).__name__}: {exc}") from None
        meshes = _meshes_of(loaded)
        if not meshes:
            raise SurfaceError(f"{path}: the file holds no triangle mesh (no faces)")
        verts, faces, uvs, offset = [], [], [], 0
        has_uv = [_uv_of(m) is not None for m in meshes]
        all_uv = all(has_uv)
        if any(has_uv) and not all_uv:
            warnings.warn(f"{path.name}: {sum(has_uv)} of {len(meshes)} meshes have uvs; uvs ignored "
                          "(call ensure_uvs for an atlas of the whole surface)", SurfaceWarning, stacklevel=2)
        for m in meshes:
            verts.append(np.asarray(m.vertices, np.float64))
            faces.append(np.asarray(m.faces, np.int64) + offset)
            if all_uv:
                uvs.append(_uv_of(m))
            offset += len(m.vertices)
        V, F = np.concatenate(verts), np.concatenate(faces)
        UV = np.concatenate(uvs) if all_uv else None
        UVF = F if all_uv else None  # trimesh splits vertices at uv seams: uvs index as faces do
    if len(F) == 0:
        raise SurfaceError(f"{path}: the file holds no faces")
    try:
        V = _as_vertices(V, "vertices", 3)
    except SurfaceError as exc:
        raise SurfaceError(f"{path}: {exc}") from None
    if F.min() < 0 or F.max() >= len(V):
        raise SurfaceError(f"{path}: face index out of range ({int(F.min())}..{int(F.max())} for {len(V)} vertices)")
    V, F, welded = _weld_exact(V, F)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            surface = Surface(V, F, UV, UVF, name=path.name, normal_weighting=normal_weighting, _welded=welded)
    except SurfaceError as exc:
        raise SurfaceError(f"{path}: {exc}") from None
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=2)
    surface.path = path
    return surface


def _read_obj(path: Path):
    """Positions, triangles (polygons fanned in file order), uvs and uv triangles of an OBJ.

    Our own reader, not trimesh's: trimesh puts the second triangles of all quads after all the
    first ones, and splits vertices at uv seams; here faces stay in file order and uvs keep
    their own indices. Normals, groups and materials are ignored.
    """
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise SurfaceError(f"{path}: cannot read the file: {exc}") from None
    fast = _read_obj_fast(text)
    if fast is not None:
        return fast
    verts, texs, faces, tfaces = [], [], [], []
    missing_uv = False
    for lineno, line in enumerate(text.splitlines(), 1):
        if len(line) < 2:
            continue
        head = line[:2]
        try:
            if head == "v ":
                verts.append([float(x) for x in line.split()[1:4]])
            elif head == "vt":
                parts = line.split()
                if parts[0] == "vt":
                    texs.append([float(parts[1]), float(parts[2]) if len(parts) > 2 else 0.0])
            elif head == "f ":
                toks = line.split()[1:]
                if len(toks) < 3:
                    raise ValueError(f"a face needs 3 or more vertices, got {len(toks)}")
                vi, ti = [], []
                for tok in toks:
                    parts = tok.split("/")
                    k = int(parts[0])
                    vi.append(k - 1 if k > 0 else len(verts) + k)
                    if len(parts) > 1 and parts[1]:
                        k = int(parts[1])
                        ti.append(k - 1 if k > 0 else len(texs) + k)
                if len(ti) != len(vi):
                    missing_uv = True
                    ti = [0] * len(vi)
                for c in range(1, len(vi) - 1):  # fan: polygons stay in file order
                    faces.append((vi[0], vi[c], vi[c + 1]))
                    tfaces.append((ti[0], ti[c], ti[c + 1]))
        except (ValueError, IndexError) as exc:
            raise SurfaceError(f"{path}: line {lineno} is not valid OBJ ({line.strip()[:60]!r}): {exc}") from None
    if not faces:
        raise SurfaceError(f"{path}: the file holds no faces")
    V = np.asarray(verts, np.float64).reshape(-1, 3) if all(len(v) == 3 for v in verts) else None
    if V is None:
        raise SurfaceError(f"{path}: every 'v' line needs three coordinates")
    F = np.asarray(faces, np.int64)
    UV = UVF = None
    if texs and not missing_uv:
        UV = np.asarray(texs, np.float64)
        UVF = np.asarray(tfaces, np.int64)
        if UVF.min() < 0 or UVF.max() >= len(UV):
            raise SurfaceError(f"{path}: uv index out of range ({int(UVF.min()) + 1}..{int(UVF.max()) + 1} "
                               f"for {len(UV)} 'vt' lines)")
    elif texs and missing_uv:
        warnings.warn(f"{path.name}: some faces have uvs and some do not; uvs ignored", SurfaceWarning, stacklevel=3)
    return V, F, UV, UVF


def _fan(polygons) -> np.ndarray:
    """Triangles of polygons (arrays of vertex indices), fanned from each one's first vertex,
    polygon after polygon."""
    tris = []
    for poly in polygons:
        poly = np.asarray(poly, np.int64)
        if len(poly) < 3:
            raise ValueError(f"a face needs 3 or more vertices, got {len(poly)}")
        k = np.arange(1, len(poly) - 1)
        tris.append(np.stack([np.full(len(k), poly[0]), poly[k], poly[k + 1]], axis=1))
    return np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)


def _read_polygons(path: Path, suffix: str):
    """PLY and OFF files whose faces include polygons, triangulated in file order (trimesh
    puts the second triangles of all quads after all the first ones). None when every face is
    a triangle (trimesh's order is then the file's) or the file is beyond this reader (PLY
    with per-face uvs): trimesh reads it."""
    if suffix == ".off":
        try:
            tokens = [ln.split("#")[0].split() for ln in path.read_text(errors="replace").splitlines()]
        except OSError as exc:
            raise SurfaceError(f"{path}: cannot read the file: {exc}") from None
        tokens = [t for t in tokens if t]
        if not tokens or not tokens[0][0].endswith("OFF"):
            return None
        rest = tokens[0][1:] if len(tokens[0]) > 1 else None
        rows = tokens[1:] if rest is None else [rest] + tokens[1:]
        try:
            nv, nf = int(rows[0][0]), int(rows[0][1])
            V = np.array([[float(x) for x in r[:3]] for r in rows[1:1 + nv]], np.float64)
            polys = [[int(x) for x in r[1:1 + int(r[0])]] for r in rows[1 + nv:1 + nv + nf]]
        except (ValueError, IndexError) as exc:
            raise SurfaceError(f"{path}: cannot read the file as OFF: {exc}") from None
        if all(len(p) == 3 for p in polys):
            return None
        try:
            return V.reshape(-1, 3), _fan(polys), None, None
        except ValueError as exc:
            raise SurfaceError(f"{path}: {exc}") from None
    try:  # PLY through trimesh's own element reader, to see the polygons before it splits them
        import trimesh.exchange.ply as ply

        with open(path, "rb") as f:
            elements, is_ascii, _ = ply._parse_header(f)
            (ply._ply_ascii if is_ascii else ply._ply_binary)(elements, f)
        faces = elements["face"]["data"]
        key = "vertex_indices" if "vertex_indices" in faces else "vertex_index"
        polys = faces[key]
        if isinstance(polys, np.ndarray) and polys.ndim == 2 and polys.shape[1] == 3:
            return None
        if any(k in faces for k in ("texcoord", "texcoords")):
            return None
        vd = elements["vertex"]["data"]
        V = np.stack([np.asarray(vd[c], np.float64).ravel() for c in ("x", "y", "z")], axis=1)
        UV = None
        for u, v in (("s", "t"), ("u", "v"), ("texture_u", "texture_v")):
            if u in vd and v in vd:
                UV = np.stack([np.asarray(vd[u], np.float64).ravel(), np.asarray(vd[v], np.float64).ravel()], axis=1)
                break
        F = _fan(list(polys))
        return V, F, UV, (F if UV is not None else None)
    except SurfaceError:
        raise
    except Exception:  # a PLY this reader does not follow: trimesh reads it (its own messages)
        return None


def _read_obj_fast(text: str):
    """The common case, vectorised: only 'v x y z' and 'f a b c' lines with positive indices
    (no uvs, no polygons). None when the file is anything else (the general reader takes it)."""
    lines = text.splitlines()
    vlines = [ln[2:] for ln in lines if ln.startswith("v ")]
    flines = [ln[2:] for ln in lines if ln.startswith("f ")]
    if not flines or any(ln.startswith("vt") for ln in lines) or any("/" in ln for ln in flines):
        return None
    try:
        V = np.array(" ".join(vlines).split(), dtype=np.float64)
        F = np.array(" ".join(flines).split(), dtype=np.int64)
    except ValueError:
        return None
    if V.size != 3 * len(vlines) or F.size != 3 * len(flines) or F.min() <= 0:
        return None
    if any(len(ln.split()) != 3 for ln in flines):  # a quad beside a line of two: same token count
        return None
    return V.reshape(-1, 3), F.reshape(-1, 3) - 1, None, None


def _unique_edges(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Every undirected edge once, (k, 2) with the smaller index first, and how many faces use
    it (one 1-D sort on an integer key)."""
    nv = np.int64(n_vertices)
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    key, counts = np.unique(e[:, 0] * nv + e[:, 1], return_counts=True)
    return np.stack([key // nv, key % nv], axis=1), counts


def _meshes_of(loaded) -> list:
    import trimesh

    if isinstance(loaded, trimesh.Trimesh):
        return [loaded] if len(loaded.faces) else []
    if isinstance(loaded, trimesh.Scene):
        out = []
        for node in loaded.graph.nodes_geometry:
            transform, name = loaded.graph[node]
            geom = loaded.geometry[name]
            if isinstance(geom, trimesh.Trimesh) and len(geom.faces):
                g = geom.copy()
                g.apply_transform(transform)
                out.append(g)
        return out
    return []


def _uv_of(mesh) -> np.ndarray | None:
    visual = getattr(mesh, "visual", None)
    uv = getattr(visual, "uv", None) if visual is not None and getattr(visual, "kind", None) == "texture" else None
    if uv is None:
        return None
    uv = np.asarray(uv, np.float64)
    if uv.shape != (len(mesh.vertices), 2):
        return None
    return uv
