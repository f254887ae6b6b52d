"""Which points lie within a distance of a set of voxel centres: what a repainted impulse field
reaches.

A dab changes a few thousand voxels of a frequency or isotropy field, and the canvas must find,
among some 10⁴ texels, those within a hop of any of them. A nearest-neighbour query per texel
costs about 25 ms on the 2-core machines. The voxels lie on a lattice, so a Euclidean distance
transform of their marks gives every lattice point's distance to the nearest changed voxel and
which one it is; a texel then has bounds from the lattice point it rounds to: at most its
distance to that voxel, at least the transform's distance less its offset from the point. Only
texels whose bounds straddle their hop (a shell about a voxel thick) are checked exactly, so the
answer is the query's, in a fraction of its time (noisepaint/within.h, in C++). A few points far
apart, or a lattice too large, take the query itself (a k-d tree).
"""
from __future__ import annotations

import numpy as np

_MAX_LATTICE = 1 << 22  # lattice points (24 bytes each in the transform: about 100 MB at most)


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
    reach = hops >= 0.0  # NaN and negative hops reach nothing
    if not reach.all():
        if reach.any():
            out[reach] = within(centres, spacing, points[reach], hops[reach])
        return out
    top = float(hops.max())
    g = 0.0 if spacing is None else float(spacing)
    if not g > 0.0 or top / g > 1e4:
        return _queried(centres, points, hops)
    from .. import _core

    found = _core.lattice_within(np.ascontiguousarray(centres), g, np.ascontiguousarray(points),
                                 np.ascontiguousarray(hops), _MAX_LATTICE)
    return _queried(centres, points, hops) if found is None else found


def _queried(centres, points, hops) -> np.ndarray:
    """within() by a nearest-neighbour query per point; points farther than their hop from the
    centres' bounding box (no nearer to any centre) are answered without one."""
    from scipy.spatial import cKDTree

    out = np.zeros(len(points), bool)
    lo, hi = centres.min(axis=0), centres.max(axis=0)
    near = np.flatnonzero(np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=1) <= hops)
    if len(near):
        # the tree compares squared distances: a bound of 0 (or 1e-300, squared) finds nothing
        bound = max(float(np.max(hops[near])) * (1 + 1e-12), 1e-150)
        d, _ = cKDTree(centres).query(points[near], distance_upper_bound=bound, workers=2 if len(near) > 4096 else 1)
        out[near] = d <= hops[near]
    return out
