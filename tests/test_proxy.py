"""The orbit proxy (paint/proxy.py): clustered to about its target, windings kept, colours the
texture's means."""
import numpy as np

import noisepaint as nzp
from noisepaint.data import bundled_mesh
from noisepaint.paint import proxy


def test_clustering_keeps_the_shape_and_its_winding():
    s = nzp.load_surface(bundled_mesh("torus"))
    points, tri, cluster = proxy.clustered(s.vertices, s.faces, 4000)
    assert 0.6 * 4000 < len(tri) < 1.4 * 4000, len(tri)
    assert len(cluster) == len(s.vertices) and cluster.max() == len(points) - 1
    # no collapsed and no repeated faces
    assert (tri[:, 0] != tri[:, 1]).all() and (tri[:, 1] != tri[:, 2]).all() and (tri[:, 2] != tri[:, 0]).all()
    assert len(np.unique(np.sort(tri, axis=1), axis=0)) >= 0.99 * len(tri)
    # every point near the surface (within a cell), and the faces turned as the surface's nearby
    cell = np.ptp(s.vertices, axis=0).max() / 40
    from scipy.spatial import cKDTree

    assert cKDTree(s.vertices).query(points)[0].max() < cell
    a, b, c = (points[tri[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    centre = (a + b + c) / 3
    _, near = cKDTree(s.vertices).query(centre)
    agree = np.einsum("kd,kd->k", n, s.vertex_normals[near]) > 0
    assert agree.mean() > 0.95, agree.mean()


def test_a_stray_vertex_neither_coarsens_the_proxy_nor_pulls_its_points():
    s = nzp.load_surface(bundled_mesh("torus"))
    V = np.r_[s.vertices, [[40.0, -30.0, 55.0]]]
    clean = proxy.clustered(s.vertices, s.faces, 4000)
    points, tri, cluster = proxy.clustered(V, s.faces, 4000)
    assert abs(len(tri) / len(clean[1]) - 1) < 0.02, (len(tri), len(clean[1]))
    shown = points[np.unique(tri)]
    lo, hi = s.vertices.min(axis=0), s.vertices.max(axis=0)
    assert ((shown >= lo) & (shown <= hi)).all()


def test_colours_are_the_texture_means_at_the_merged_corners():
    s = nzp.load_surface(bundled_mesh("capsule_uv"))
    points, tri, cluster = proxy.clustered(s.vertices, s.faces, len(s.faces) // 4)
    corners = s.uvs[s.uv_faces]
    n = 64
    rgb = np.full((n, n, 3), 10, np.uint8)
    rgb[:, : n // 2, 0] = 200  # red where u < 1/2
    rgb[: n // 2, :, 1] = 200  # green in the top rows: v > 1/2 (row 0 at v = 1)
    got = proxy.Colours(cluster, s.faces, corners, n).of(rgb).astype(float)
    # the mean by hand: each corner's texel, averaged per point
    u, v = np.mod(corners[..., 0].ravel(), 1.0), np.mod(corners[..., 1].ravel(), 1.0)
    at = cluster[s.faces.ravel()]
    count = np.bincount(at, minlength=len(points))
    left = np.bincount(at, weights=(np.floor(u * n) < n // 2), minlength=len(points)) / count
    top = np.bincount(at, weights=(np.floor((1 - v) * n) < n // 2), minlength=len(points)) / count
    want = np.c_[10 + 190 * left, 10 + 190 * top, np.full(len(points), 10.0)]
    assert np.abs(got - want).max() <= 0.5 + 1e-9
    assert (left == 1).any() and (left == 0).any() and (top == 1).any() and (top == 0).any()
