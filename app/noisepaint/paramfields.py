"""Parameter fields: a value per vertex of a surface, read anywhere on it.

A :class:`ScalarField` is what a layer's painted or computed parameter is stored as: one value
per vertex of a :class:`~noisepaint.Surface`, interpolated with the barycentrics of any sample
(every sampler gives the face and barycentrics: texels, camera pixels, vertices, random points).
Per vertex, like the direction fields, because a field then needs no atlas (solid and surface
noise on meshes without uvs), has no seams and is not shared by mirrored uv charts, and its value
at a sample is exact and cheap. Its detail is the mesh's: paint finer than the triangles on a
subdivided copy.

The fields a layer takes (``Layers.with_field``):

=========  ===========  ==========================================================================
name       range        meaning
=========  ===========  ==========================================================================
``mask``   [0, 1]       where the layer shows: its weight is multiplied by the mask at each
                        sample (it blends, it changes no phase, so it is taken at the sample)
=========  ===========  ==========================================================================

>>> import numpy as np, noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
>>> near = lambda p: np.linalg.norm(p - p.mean(0), axis=1) < 0.3 * surface.diagonal
>>> disc = from_function(surface, near, "mask")                  # 1 on a disc, 0 elsewhere
>>> round(float(disc.values.mean()), 2), disc.at(np.array([0]), np.array([[1.0, 0, 0]])).shape
(0.55, (1,))
"""
from __future__ import annotations

import numpy as np

__all__ = ["ScalarField", "from_function", "FIELDS"]

# name: (lowest, highest) value; what each field means is in the module doc
FIELDS = {"mask": (0.0, 1.0)}


def check_name(name: str) -> None:
    if name not in FIELDS:
        raise ValueError(f"unknown parameter field {name!r}; fields: {', '.join(FIELDS)}")


def check_values(name: str, values, n_vertices: int | None = None, where: str = "") -> np.ndarray:
    """The values of field `name` as float64 (n,), or ValueError naming what is wrong."""
    check_name(name)
    label = f"{where}{name}"
    try:
        v = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{label} must be numbers, one per vertex") from None
    if v.ndim != 1:
        raise ValueError(f"{label} must be one value per vertex, shape (n,), got shape {v.shape}")
    if n_vertices is not None and len(v) != n_vertices:
        raise ValueError(f"{label} has {len(v)} values, the mesh has {n_vertices} vertices")
    bad = np.flatnonzero(~np.isfinite(v))
    if len(bad):
        raise ValueError(f"{label} must be finite: vertex {bad[0]} (0-based) is {v[bad[0]]}, {len(bad)} in all")
    lo, hi = FIELDS[name]
    out = np.flatnonzero((v < lo) | (v > hi))
    if len(out):
        raise ValueError(f"{label} must lie in [{lo:g}, {hi:g}]: vertex {out[0]} (0-based) is {v[out[0]]:g}, "
                         f"{len(out)} in all")
    return v


class ScalarField:
    """Field `name` on `surface`: values (n_vertices,), interpolated at (face, barycentrics)."""

    def __init__(self, surface, values, name: str = "mask"):
        self.surface = surface
        self.name = name
        self.values = check_values(name, values, len(surface.vertices))
        self.values.setflags(write=False)

    def at(self, face, barycentrics) -> np.ndarray:
        """(k,) values at the samples (face (k,), barycentrics (k, 3))."""
        face = np.asarray(face, dtype=np.int64)
        bary = np.asarray(barycentrics, dtype=np.float64)
        if face.ndim != 1 or bary.shape != (len(face), 3):
            raise ValueError(f"face must be (k,) and barycentrics (k, 3); got {face.shape} and {bary.shape}")
        corners = self.values[self.surface.faces[face]]  # (k, 3)
        return np.einsum("kc,kc->k", bary, corners)

    def __repr__(self) -> str:
        return (f"ScalarField({self.name!r}, {len(self.values)} vertices, "
                f"range {self.values.min():g}..{self.values.max():g})")


def from_function(surface, function, name: str = "mask") -> ScalarField:
    """Field `name` from ``function(positions (n, 3)) -> (n,)`` at the surface's vertices."""
    values = np.asarray(function(np.asarray(surface.vertices)), dtype=np.float64)
    return ScalarField(surface, values, name)
