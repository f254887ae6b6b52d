"""Make noisepaint's bundled demo meshes (OBJ, all < 50k faces). Run: python meshes/make_meshes.py

Deterministic: the same files every run. See meshes/README.md for what each one shows.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def revolve(profile, segments):
    """Surface of revolution about +y of a (m, 2) profile of (radius, height) points.

    Returns vertices, triangular faces and (u, v) = (angle / 2 pi, arc length fraction) per
    vertex of a grid whose seam column is duplicated (so that uvs stay continuous)."""
    profile = np.asarray(profile, float)
    m = len(profile)
    theta = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    r, y = profile[:, 0], profile[:, 1]
    X = r[:, None] * np.cos(theta)[None, :]
    Z = -r[:, None] * np.sin(theta)[None, :]
    Y = np.repeat(y[:, None], segments + 1, axis=1)
    verts = np.stack([X, Y, Z], -1).reshape(-1, 3)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(profile, axis=0), axis=1))])
    U, Vv = np.meshgrid(theta / (2 * math.pi), arc / arc[-1])
    uvs = np.stack([U, Vv], -1).reshape(-1, 2)
    idx = np.arange(m * (segments + 1)).reshape(m, segments + 1)
    a, b = idx[:-1, :-1], idx[:-1, 1:]
    c, d = idx[1:, :-1], idx[1:, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([b, d, c], -1).reshape(-1, 3)])
    # drop triangles collapsed on the axis (radius 0 rows)
    area = np.linalg.norm(np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]]), axis=1)
    return verts, faces[area > 1e-12], uvs


def weld(verts, faces, tol=1e-9):
    """Merge coincident vertices (for meshes that should be closed)."""
    key = np.round(verts / tol).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    faces = inverse[faces]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return verts[first], faces[keep]


def straw_hat():
    """Crown and brim: the classic case where solid noise cuts across the brim's curvature
    while surface noise follows the straw around."""
    prof = []
    for t in np.linspace(0, 1, 40):  # brim, from the rim inwards, gently curled up at the rim
        r = 1.7 - 0.85 * t
        prof.append((r, 0.12 * (1 - t) ** 3))
    for t in np.linspace(0, 1, 30)[1:]:  # the crown's side
        prof.append((0.85 - 0.08 * t, 0.95 * t))
    for t in np.linspace(0, 1, 24)[1:]:  # the crown's top, rounded into a cap
        a = t * math.pi / 2
        prof.append((0.77 * math.cos(a), 0.95 + 0.18 * math.sin(a)))
    v, f, _ = revolve(prof, 192)
    return weld(v, f)


def vase():
    prof = []
    for t in np.linspace(0, 1, 90):
        h = 2.0 * t
        r = 0.55 + 0.3 * math.sin(math.pi * t * 1.6 + 0.3) - 0.18 * t
        prof.append((max(r, 0.12), h))
    prof = [(0.0, 0.0)] + prof
    v, f, _ = revolve(prof, 160)
    return weld(v, f)


def torus(R=1.0, r=0.35, nu=160, nv=64):
    u = np.linspace(0, 2 * math.pi, nu, endpoint=False)
    w = np.linspace(0, 2 * math.pi, nv, endpoint=False)
    U, W = np.meshgrid(u, w, indexing="ij")
    verts = np.stack([(R + r * np.cos(W)) * np.cos(U), r * np.sin(W), (R + r * np.cos(W)) * np.sin(U)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = i * nv + j
    b = ((i + 1) % nu) * nv + j
    c = i * nv + (j + 1) % nv
    d = ((i + 1) % nu) * nv + (j + 1) % nv
    faces = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)])
    return verts, faces


def sphere(subdivisions=4):
    """Icosphere, then its vertices nudged off the exact icosahedral symmetry (xatlas
    segfaults on some exactly symmetric spheres; see docs)."""
    t = (1 + 5**0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(subdivisions):
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(edges, axis=0, return_inverse=True)
        inv = inv.ravel()
        mid = v[uniq].mean(axis=1)
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = len(f)
        e01, e12, e20 = inv[:m] + len(v), inv[m:2 * m] + len(v), inv[2 * m:] + len(v)
        v = np.vstack([v, mid])
        f = np.concatenate([np.stack([f[:, 0], e01, e20], -1), np.stack([f[:, 1], e12, e01], -1),
                            np.stack([f[:, 2], e20, e12], -1), np.stack([e01, e12, e20], -1)])
    rng = np.random.default_rng(0)
    v = v + rng.normal(0, 1e-4, v.shape)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v, f


def tilted_plane(n=64, size=8.0, tilt_deg=20.0):
    """A square seen by a camera at grazing angles: the filtering case. Has uvs in [0, 1]."""
    s = np.linspace(-size / 2, size / 2, n + 1)
    X, Z = np.meshgrid(s, s, indexing="ij")
    a = math.radians(tilt_deg)
    Y = Z * math.sin(a)
    Zc = Z * math.cos(a)
    verts = np.stack([X, Y, Zc], -1).reshape(-1, 3)
    uvs = np.stack([(X + size / 2) / size, (Z + size / 2) / size], -1).reshape(-1, 2)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a0, b0, c0, d0 = idx[:-1, :-1], idx[1:, :-1], idx[:-1, 1:], idx[1:, 1:]
    faces = np.concatenate([np.stack([a0, c0, b0], -1).reshape(-1, 3), np.stack([b0, c0, d0], -1).reshape(-1, 3)])
    return verts, faces, uvs


def capsule_with_uvs():
    """A capsule whose own uvs (cylindrical, with a seam) are distorted towards the poles: the
    mesh that brings its own parameterisation (for uv noise with distortion compensation)."""
    prof = []
    for t in np.linspace(-math.pi / 2, 0, 20):
        prof.append((0.5 * math.cos(t), 0.5 * math.sin(t)))
    for t in np.linspace(0, 1, 30)[1:]:
        prof.append((0.5, 1.2 * t))
    for t in np.linspace(0, math.pi / 2, 20)[1:]:
        prof.append((0.5 * math.cos(t), 1.2 + 0.5 * math.sin(t)))
    prof[0] = (1e-3, prof[0][1])
    prof[-1] = (1e-3, prof[-1][1])
    return revolve(prof, 96)


def write_obj(path: Path, verts, faces, uvs=None, comment=""):
    lines = [f"# {comment}", f"# {len(verts)} vertices, {len(faces)} faces; made by meshes/make_meshes.py"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in verts]
    if uvs is not None:
        lines += [f"vt {u:.6f} {v:.6f}" for u, v in uvs]
        lines += [f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}" for a, b, c in faces]
    else:
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    tmp = path.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def main():
    v, f = straw_hat()
    write_obj(HERE / "straw_hat.obj", v, f, comment="straw hat: crown + brim")
    v, f = vase()
    write_obj(HERE / "vase.obj", v, f, comment="vase: a surface of revolution with a waist")
    v, f = torus()
    write_obj(HERE / "torus.obj", v, f, comment="torus R=1, r=0.35")
    v, f = sphere()
    write_obj(HERE / "sphere.obj", v, f, comment="unit icosphere, 4 subdivisions, slightly jittered")
    v, f, uv = tilted_plane()
    write_obj(HERE / "tilted_plane.obj", v, f, uv, comment="8x8 plane tilted 20 degrees, uvs in [0,1]")
    v, f, uv = capsule_with_uvs()
    write_obj(HERE / "capsule_uv.obj", v, f, uv, comment="capsule with its own cylindrical uvs (seam at u=0/1)")


if __name__ == "__main__":
    main()
