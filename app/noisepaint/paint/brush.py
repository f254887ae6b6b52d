"""What a brush dab reaches: the texels within its radius on the connected, front-facing surface
under the cursor.

A ball around the hit point also holds surface that is not under the cursor: the back of a thin
part, an ear behind an ear, the far wall of a narrow gap. So a dab grows from the face the ray
hit, across shared edges (welded positions: a uv seam is no border), to faces that come within
the radius and face the camera; it paints the texels of those faces within the radius, by the
smooth falloff ``(1 − t²)²`` (1 at the centre, 0 with a zero slope at the rim).

>>> import numpy as np, noisepaint as nzp
>>> s = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
>>> reach = Reach(s)
>>> faces = reach.faces(s.vertices[s.faces[0]].mean(0), 0, np.array([0.0, 0.0, -1.0]), 0.1 * s.diagonal)
>>> bool(0 in faces and len(faces) < len(s.faces))
True
"""
from __future__ import annotations

import numpy as np
from scipy import sparse

__all__ = ["Reach", "Spacing", "falloff", "triangle_distances"]


def falloff(t: np.ndarray) -> np.ndarray:
    """The dab's weight at distance t (radius units): (1 − t²)² inside, 0 outside."""
    t = np.asarray(t, np.float64)
    return np.where(t < 1.0, (1.0 - t * t) ** 2, 0.0)


def _segment_distances(p, a, b):
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    t = np.einsum("ij,ij->i", p - a, ab) / np.where(length2 > 0, length2, 1.0)
    closest = a + np.clip(t, 0.0, 1.0)[:, None] * ab
    return np.linalg.norm(p - closest, axis=1)


def triangle_distances(p, a, b, c) -> np.ndarray:
    """The distance from point p (3,) to each triangle (a, b, c) (k, 3): to the plane where p's
    projection falls inside, else to the nearest edge (degenerate triangles: edges only)."""
    p = np.broadcast_to(np.asarray(p, np.float64), a.shape)
    n = np.cross(b - a, c - a)
    area2 = np.linalg.norm(n, axis=1)
    ok = area2 > 1e-300
    unit = n / np.where(ok, area2, 1.0)[:, None]
    height = np.einsum("ij,ij->i", p - a, unit)
    q = p - height[:, None] * unit
    # q inside when it lies on the inner side of all three edges
    inside = ok.copy()
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ij,ij->i", np.cross(v - u, q - u), unit) >= 0.0
    edges = np.minimum(np.minimum(_segment_distances(p, a, b), _segment_distances(p, b, c)),
                       _segment_distances(p, c, a))
    return np.where(inside, np.abs(height), edges)


class Reach:
    """Face adjacency of a surface, for growing dabs over it."""

    def __init__(self, surface):
        self.surface = surface
        f = surface.faces
        m = len(f)
        a, b = surface.face_pairs.T
        adj = sparse.coo_matrix((np.ones(2 * len(a), np.int8), (np.r_[a, b], np.r_[b, a])), shape=(m, m)).tocsr()
        adj.sum_duplicates()
        self._adjacency = adj
        # faces' bounding spheres around their centroids, in a tree: a dab's candidates at once
        from scipy.spatial import cKDTree

        corners = surface.vertices[f]
        self._centroids = corners.mean(axis=1)
        self._radii = np.linalg.norm(corners - self._centroids[:, None], axis=2).max(axis=1)
        self._widest = float(self._radii.max(initial=0.0))
        self._tree = cKDTree(self._centroids)

    def faces(self, centre, face: int, view, radius: float, eye=None) -> np.ndarray:
        """The faces a dab at `centre` (on face `face`) reaches: connected to `face` through faces
        within `radius` of the centre that face the camera (sorted; `face` always among them).
        Facing: seen from the camera at `eye` (a perspective view: each face along its own line of
        sight), else along the direction `view` (a parallel one)."""
        from scipy.sparse.csgraph import connected_components

        s = self.surface
        centre = np.asarray(centre, np.float64)
        near = np.asarray(self._tree.query_ball_point(centre, radius + self._widest), np.int64)
        near = near[np.linalg.norm(self._centroids[near] - centre, axis=1) < radius + self._radii[near]]
        tri = s.vertices[s.faces[near]]
        sight = np.asarray(view, np.float64) if eye is None else self._centroids[near] - np.asarray(eye, np.float64)
        facing = np.einsum("ij,ij->i", s.face_normals[near], np.broadcast_to(sight, (len(near), 3))) < 0.0
        ok = (triangle_distances(centre, tri[:, 0], tri[:, 1], tri[:, 2]) < radius) & facing
        ok |= near == face
        candidates = np.sort(near[ok])
        if not len(candidates) or candidates[np.searchsorted(candidates, face) % len(candidates)] != face:
            return np.array([face], np.int64)
        _, labels = connected_components(self._adjacency[candidates][:, candidates], directed=False)
        return candidates[labels == labels[np.searchsorted(candidates, face)]]


class Spacing:
    """Which points of a stroke get a dab: the first, then each one whose distance along the
    stroke (the sum of the steps between the points fed) since the last dab reaches `spacing`.
    Fed surface points under the mouse (rays every few pixels), so every dab lies on the
    surface the cursor passed over, never on a chord through the mesh."""

    def __init__(self, spacing: float):
        self.spacing = float(spacing)
        self.last = None
        self.run = 0.0

    def take(self, point) -> bool:
        point = np.asarray(point, np.float64)
        if self.last is None:
            self.last, self.run = point, 0.0
            return True
        self.run += float(np.linalg.norm(point - self.last))
        self.last = point
        if self.run >= self.spacing:
            self.run = 0.0
            return True
        return False

    def lift(self) -> None:
        """The cursor left the mesh: the next point it hits starts afresh (with a dab)."""
        self.last = None
