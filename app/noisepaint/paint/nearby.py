"""Which points lie within a distance of a set of voxel centres: what a repainted impulse field
reaches.

A dab changes a few thousand voxels of a frequency or isotropy field, and the canvas must find,
among some 10⁵ texels, those within a hop of any of them. A nearest-neighbour query per texel
costs about 25 ms on the 2-core machines. The voxels lie on a lattice, so a Euclidean distance
transform of their marks gives every lattice point's distance to the nearest changed voxel and
which one it is; a texel then has bounds from the lattice point it rounds to: at most its
distance to that voxel, at least the transform's distance less its offset from the point. Only
texels whose bounds straddle their hop (a shell about a voxel thick) are queried exactly, so the
answer is the query's, in a fraction of its time.
"""
from __future__ import annotations

import math

import numpy as np

_MAX_LATTICE = 1 << 22  # lattice points (25 bytes each in the transform: about 100 MB at most)


def within(centres, spacing: float | None, points, hops) -> np.ndarray:
    """Boolean (k,): whether each of `points` (k, 3) lies within `hops` (k,) of some row of
    `centres` (m, 3), voxel centres on a lattice of `spacing` (others are right too, only
    slower; None: a query per point, for a few points far apart). The same answer as a
    nearest-neighbour query's ``distance <= hop``."""
    centres = np.asarray(centres, np.float64).reshape(-1, 3)
    points = np.asarray(points, np.float64).reshape(-1, 3)
    hops = np.broadcast_to(np.asarray(hops, np.float64), (len(points),))
    out = np.zeros(len(points), bool)
    if not len(centres) or not len(points):
        return out
    top = float(hops.max())
    if not top >= 0.0:
        return out
    g = 0.0 if spacing is None else float(spacing)
    if not g > 0.0 or top / g > 1e4:
        return _queried(centres, points, hops)
    lo = centres.min(axis=0)
    pad = int(math.ceil(top / g)) + 1
    marks = np.rint((centres - lo) / g).astype(np.int64) + pad
    shape = marks.max(axis=0) + pad + 1
    if int(np.prod(shape)) > _MAX_LATTICE:
        return _queried(centres, points, hops)
    from scipy import ndimage

    # how far a centre lies from its mark: 0 on the lattice, up to rounding
    slack = float(np.linalg.norm(centres - (lo + g * (marks - pad)), axis=1).max())
    strides = np.array([shape[1] * shape[2], shape[2], 1], np.int64)
    flat = marks @ strides
    marked = np.zeros(int(np.prod(shape)), bool)
    marked[flat] = True
    which = np.full(len(marked), -1, np.int32)
    which[flat] = np.arange(len(centres), dtype=np.int32)
    dist, nearest = ndimage.distance_transform_edt(~marked.reshape(tuple(shape)), return_indices=True)
    nearest = nearest.reshape(3, -1).T @ strides  # each lattice point's nearest mark, flat
    at = np.rint((points - lo) / g).astype(np.int64) + pad
    # points rounding outside the lattice lie more than (pad - 1/2) g >= top from every centre
    inside = np.flatnonzero(((at >= 0) & (at < shape)).all(axis=1))
    at = at[inside]
    p = points[inside]
    h = hops[inside]
    key = at @ strides
    upper = np.linalg.norm(p - centres[which[nearest[key]]], axis=1)
    offset = np.linalg.norm(p - (lo + g * (at - pad)), axis=1)
    lower = dist.reshape(-1)[key] * g - offset - slack
    yes = upper <= h
    open_ = ~yes & (lower <= h)
    if open_.any():
        yes[open_] = _queried(centres, p[open_], h[open_])
    out[inside] = yes
    return out


def _queried(centres, points, hops) -> np.ndarray:
    """within() by a nearest-neighbour query per point; points farther than their hop from the
    centres' bounding box (no nearer to any centre) are answered without one."""
    from scipy.spatial import cKDTree

    out = np.zeros(len(points), bool)
    lo, hi = centres.min(axis=0), centres.max(axis=0)
    near = np.flatnonzero(np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=1) <= hops)
    if len(near):
        d, _ = cKDTree(centres).query(points[near], distance_upper_bound=float(np.max(hops[near])) * (1 + 1e-12)
                                      + 1e-300, workers=2 if len(near) > 4096 else 1)
        out[near] = d <= hops[near]
    return out
