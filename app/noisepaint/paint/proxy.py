"""A coarse stand-in for a large mesh while the view moves.

Software OpenGL (llvmpipe, no GPU) draws about ten million triangles a second here: a scan of a
million faces orbits at 6–8 frames a second. While the user orbits, pans or zooms by dragging, the
paint window draws this proxy instead: the mesh's vertices clustered on a grid (vertex clustering,
Rossignac and Borrel 1993) to about a target number of faces, coloured per vertex with the mean of
the painted texture at the corners it merges. The proxy only ever shows while the view moves;
painting, picking and the texture stay on the full mesh.
"""
from __future__ import annotations

import numpy as np


def _clusters(vertices: np.ndarray, cells: int, lo: np.ndarray, hi: np.ndarray):
    """Each vertex's grid cell (cells along the longest side of the box lo..hi, into which
    vertices beyond it are clamped), as consecutive labels, and the number of cells in use."""
    extent = float((hi - lo).max()) or 1.0
    ijk = np.clip(np.floor((vertices - lo) * (cells / extent)).astype(np.int64), 0, cells - 1)
    key = (ijk[:, 0] * cells + ijk[:, 1]) * cells + ijk[:, 2]
    _, label = np.unique(key, return_inverse=True)
    label = label.ravel()
    return label, int(label.max()) + 1 if len(label) else 0


def clustered(vertices, faces, target_faces: int):
    """The mesh's vertices merged per grid cell so that about `target_faces` faces remain:
    (points (m, 3), the mean of each cluster's vertices; triangles (t, 3), each kept once and
    with its winding, without the faces that collapsed; cluster (n,), each vertex's point). A
    closed surface keeps about two faces per point, so the grid is sized for target / 2 points."""
    V = np.asarray(vertices, np.float64)
    F = np.asarray(faces, np.int64)
    if target_faces >= len(F):
        return V.copy(), F.copy(), np.arange(len(V))
    # the box of the vertices the faces use, and their means alone: a stray vertex would
    # coarsen the grid and pull its cluster's point away
    used_vertex = np.zeros(len(V))
    used_vertex[F.ravel()] = 1.0
    corners = V[used_vertex > 0]
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    cells = 64
    for _ in range(3):  # points grow with the square of the cells on a surface
        _, used = _clusters(V, cells, lo, hi)
        cells = int(np.clip(round(cells * np.sqrt(0.5 * target_faces / max(used, 1))), 2, 1 << 20))
    label, used = _clusters(V, cells, lo, hi)
    counts = np.bincount(label, weights=used_vertex, minlength=used)
    points = np.stack([np.bincount(label, weights=V[:, a] * used_vertex, minlength=used) for a in range(3)], axis=1)
    points /= np.maximum(counts, 1.0)[:, None]  # a cluster of strays alone: no face uses its point
    tri = label[F]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])]
    # one copy of each triangle: turned so that its smallest label comes first (winding kept)
    first = np.argmin(tri, axis=1)
    tri = np.take_along_axis(tri, (first[:, None] + np.arange(3)) % 3, axis=1)
    tri = np.unique(tri, axis=0)
    return points, tri, label


class Colours:
    """Each proxy point's colour: the mean of the texture at the face corners it merges (the
    nearest texel; the atlas's padding keeps corners on painted texels). Which texels those are
    is worked out once; :meth:`of` then reads them from a texture (n, n, 3, row 0 at v = 1)."""

    def __init__(self, cluster, faces, corner_uvs, size: int):
        uv = np.asarray(corner_uvs, np.float64).reshape(-1, 2)
        col = np.clip(np.floor(np.mod(uv[:, 0], 1.0) * size), 0, size - 1).astype(np.int64)
        row = np.clip(np.floor((1.0 - np.mod(uv[:, 1], 1.0)) * size), 0, size - 1).astype(np.int64)
        at = np.asarray(cluster)[np.asarray(faces).ravel()]
        order = np.argsort(at, kind="stable")
        self.texels = (row * size + col)[order]
        self.points = int(np.max(cluster)) + 1
        counts = np.bincount(at, minlength=self.points)
        self.starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self.counts = counts
        self.size = size

    def of(self, rgb) -> np.ndarray:
        """(m, 3) uint8 colours from the texture `rgb`."""
        out = np.zeros((self.points, 3), np.int64)
        used = self.counts > 0
        for c in range(3):  # a channel at a time: reduceat along one axis is several times faster
            texel = np.ascontiguousarray(rgb[..., c]).ravel()[self.texels].astype(np.int32)
            out[used, c] = np.add.reduceat(texel, self.starts[used])
        return ((out + self.counts[:, None] // 2) // np.maximum(self.counts, 1)[:, None]).astype(np.uint8)
