"""Small meshes for the painting tests, made here: what a dab must not reach.

* :func:`two_sheets` — two parallel squares 0.1 apart, separate parts (an ear behind an ear)
* :func:`slab` — a closed thin box 0.1 thick: its bottom is connected to its top but faces away
* :func:`coarse_sphere` — an 80-face icosphere: chords between cursor positions cut deep into it
The sheets have planar uvs (each part in its own half of the uv square); the others none.
"""
import numpy as np

from noisepaint.surface import Surface


def _grid(n, z, u0):
    """An n x n grid of squares over [0, 1]^2 at height z, facing +z, uvs in u0 .. u0 + 0.5."""
    ys, xs = np.mgrid[0:n + 1, 0:n + 1] / n
    v = np.c_[xs.ravel(), ys.ravel(), np.full(xs.size, z)]
    uv = np.c_[u0 + 0.02 + 0.46 * xs.ravel(), 0.02 + 0.96 * ys.ravel()]
    i = np.arange(n * (n + 1)).reshape(n, n + 1)[:, :n].ravel()
    f = np.r_[np.c_[i, i + 1, i + n + 2], np.c_[i, i + n + 2, i + n + 1]]
    return v, f, uv


def two_sheets(n=24, gap=0.1):
    """Two squares [0, 1]^2, at z = 0 and z = -gap, both facing +z (the lower one seen through
    the gap only by a dab's ball, never by the camera's ray)."""
    va, fa, ua = _grid(n, 0.0, 0.0)
    vb, fb, ub = _grid(n, -gap, 0.5)
    v = np.r_[va, vb]
    f = np.r_[fa, fb + len(va)]
    return Surface(v, f, np.r_[ua, ub], f, name="two_sheets")


def slab(n=24, thickness=0.1):
    """A closed box [0, 1]^2 x [-thickness, 0]: top facing +z, bottom facing -z, thin walls."""
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 1.0, thickness))
    box = box.subdivide_to_size(1.0 / n)
    v = np.asarray(box.vertices) + [0.5, 0.5, -thickness / 2]
    f = np.asarray(box.faces)
    return Surface(v, f, name="slab")


def coarse_sphere():
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=1)
    return Surface(np.asarray(ico.vertices), np.asarray(ico.faces), name="coarse_sphere")


def write_obj(surface, path):
    """An OBJ with the surface's positions, faces and (when it has them) uvs (v/vt)."""
    with open(path, "w") as fh:
        for p in surface.vertices:
            fh.write(f"v {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n")
        if not surface.has_uvs:
            for f in surface.faces + 1:
                fh.write(f"f {f[0]} {f[1]} {f[2]}\n")
            return path
        for t in surface.uvs:
            fh.write(f"vt {t[0]:.9g} {t[1]:.9g}\n")
        for f, t in zip(surface.faces + 1, surface.uv_faces + 1):
            fh.write(f"f {f[0]}/{t[0]} {f[1]}/{t[1]} {f[2]}/{t[2]}\n")
    return path
