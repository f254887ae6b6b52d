"""The order the paint view draws its mesh in: triangles near each other drawn together.

Software OpenGL (llvmpipe) shades vertices in batches and keeps each batch's shaded vertices in
a small cache, so a triangle whose corners were shaded moments ago costs only its set-up. A
file's face order is the modeller's or the scanner's, sometimes far from local (a subdivided
mesh's, a shuffled export's): Morton order of the face centres, with the vertices numbered as
the faces first use them, keeps neighbours together whatever the file did. The picture is the
same in any order, but for fragments at exactly equal depth.
"""
from __future__ import annotations

import numpy as np


def _spread(x: np.ndarray) -> np.ndarray:
    """The low 21 bits of each of `x` (uint64) moved to every third bit."""
    x = x & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        x = (x | (x << np.uint64(shift))) & np.uint64(mask)
    return x


def morton(points: np.ndarray, bits: int = 16) -> np.ndarray:
    """(n,) uint64 Morton codes of `points` (n, 3) on a grid of 2^bits cells a side over their
    box (bits <= 21)."""
    p = np.asarray(points, np.float64)
    lo = p.min(axis=0)
    span = float((p.max(axis=0) - lo).max()) or 1.0
    cells = np.clip((p - lo) * ((1 << bits) / span), 0, (1 << bits) - 1).astype(np.uint64)
    return _spread(cells[:, 0]) | (_spread(cells[:, 1]) << np.uint64(1)) | (_spread(cells[:, 2]) << np.uint64(2))


def local_order(positions: np.ndarray, triangles: np.ndarray):
    """(vertex order (k,), triangles (m, 3)): the triangles in Morton order of their centres,
    indexing the vertices renumbered in the order those triangles first use them (``positions[
    vertex order]`` are the new vertices; vertices no triangle uses are left out)."""
    tri = np.asarray(triangles, np.int64)
    if not len(tri):
        return np.zeros(0, np.int64), tri.reshape(0, 3)
    P = np.asarray(positions, np.float64)
    tri = tri[np.argsort(morton(P[tri[:, 0]] + P[tri[:, 1]] + P[tri[:, 2]]), kind="stable")]
    # each vertex's first use: the first of its run once the corners are sorted by vertex
    corners = tri.ravel()
    by_vertex = np.argsort(corners, kind="stable")
    sorted_corners = corners[by_vertex]
    starts = np.flatnonzero(np.r_[True, sorted_corners[1:] != sorted_corners[:-1]])
    first = by_vertex[starts]
    vertex_order = sorted_corners[starts][np.argsort(first)]
    new = np.empty(int(sorted_corners[-1]) + 1, np.int64)
    new[vertex_order] = np.arange(len(vertex_order))
    return vertex_order, new[tri]
