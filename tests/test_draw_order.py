"""The paint view's draw order (paint/draw_order.py): the same triangles, drawn near each other."""
from collections import deque

import numpy as np

import noisepaint as nzp
from noisepaint.data import bundled_mesh
from noisepaint.paint.draw_order import local_order, morton


def _misses_per_triangle(tri, size=32):
    """Vertices a FIFO cache of `size` shaded vertices misses, per triangle (3 when no corner is
    ever shared in time, 0.5 the ideal of a large regular mesh)."""
    cache, held, misses = deque(), set(), 0
    for v in np.asarray(tri).ravel().tolist():
        if v not in held:
            misses += 1
            if len(cache) == size:
                held.discard(cache.popleft())
            cache.append(v)
            held.add(v)
    return misses / len(tri)


def test_the_draw_order_keeps_every_triangle_and_its_winding():
    torus = nzp.load_surface(bundled_mesh("torus"))
    V = np.r_[torus.vertices, [[9.0, 9.0, 9.0]]]  # and a vertex no face uses
    keep, tri = local_order(V, torus.faces)
    assert len(keep) == len(torus.vertices) and len(np.unique(keep)) == len(keep)
    assert len(V) - 1 not in keep
    assert tri.min() == 0 and tri.max() == len(keep) - 1

    def corners(points, faces):  # each triangle by its corners, turned to start at the smallest
        f = np.asarray(faces)
        f = np.take_along_axis(f, (np.argmin(f, axis=1)[:, None] + np.arange(3)) % 3, axis=1)
        return np.unique(points[f].reshape(len(f), 9), axis=0)

    # the same triangles (the new vertices are V[keep]), each wound as it was: turning a triangle
    # to start at its smallest index keeps its winding
    assert np.array_equal(corners(V, torus.faces), corners(V, keep[tri]))


def test_the_draw_order_shades_each_vertex_about_once():
    """A shuffled mesh drawn in the file's order misses a 32-vertex cache at almost every corner;
    in draw order fewer than one vertex a triangle (measured 2.99 and 0.76 on the torus)."""
    torus = nzp.load_surface(bundled_mesh("torus"))
    shuffled = torus.faces[np.random.default_rng(0).permutation(len(torus.faces))]
    before = _misses_per_triangle(shuffled)
    after = _misses_per_triangle(local_order(torus.vertices, shuffled)[1])
    assert before > 2.5 and after < 1.0, (before, after)


def test_morton_codes_interleave_the_axes():
    """Codes on a 2-cell grid: x is the lowest bit, then y, then z; along each axis the code grows."""
    corners = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    assert morton(corners, bits=1).tolist() == list(range(8))
    line = np.c_[np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)]
    assert (np.diff(morton(line).astype(np.int64)) >= 0).all()
    assert morton(np.zeros((3, 3))).tolist() == [0, 0, 0]  # one point: no box to divide
