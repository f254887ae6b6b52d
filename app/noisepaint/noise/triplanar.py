"""Triplanar projection: what most painting tools put on a surface without uvs.

A 2D noise N is projected along each axis, onto the planes x = const (coordinates (y, z)),
y = const ((z, x)) and z = const ((x, y)), and the three are blended by the normal:

    T(P, n) = Σ_k w_k N(q_k(P) + o_k) / sqrt(Σ_k w_k²),   w_k = |n_k|^s / Σ_j |n_j|^s

q_k drops coordinate k; o_k shifts each plane's pattern far apart (thousands of periods), so the
three are independent draws of N and the blend has variance Σ w_k² before the division: the
output keeps unit variance everywhere (the contract of every domain), and what the blend does
shows in its spectrum instead, as two or three stretched copies mixed. s is the blend sharpness
(default 4; larger: narrower blend zones). Frequencies are in cycles per world unit, as for solid
noise; direction fields are not used (an anisotropic layer keeps its fixed angle in each plane).

Filtering is exact per projection: a plane's 2D kernel is filtered by the footprint's rows for
its two coordinates (d q_k / d pixel). The surviving variance is Σ w_k² s_k / Σ w_k². The blend
weights themselves are taken at the sample, not filtered.
"""
from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT_SHARPNESS", "PLANES", "weights", "evaluate"]

DEFAULT_SHARPNESS = 4.0
PLANES = ((1, 2), (2, 0), (0, 1))  # the coordinates each projection keeps: along x, y, z
_OFFSETS = ((0.0, 0.0), (4099.5, 2053.25), (8209.75, 6151.5))  # in periods of the layer's frequency


def weights(normals: np.ndarray, sharpness: float) -> np.ndarray:
    """(n, 3) blend weights |n_k|^s / Σ_j |n_j|^s of unit normals (n, 3); rows sum to 1."""
    a = np.abs(np.asarray(normals, np.float64)) ** sharpness
    return a / a.sum(axis=1, keepdims=True)


def evaluate(noise, positions, normals, footprints=None, *, sharpness: float = DEFAULT_SHARPNESS,
             threads=None, return_variance: bool = False):
    """Triplanar `noise` (a GaborNoise, its uv evaluation used on each plane) at `positions`
    (n, 3) with unit `normals` (n, 3); `footprints` (n, 3, 2) d(position)/d(pixel) filter each
    projection exactly. Returns float32 values of unit variance, or (values, surviving variance)."""
    w = weights(normals, sharpness)
    n = len(w)
    value = np.zeros(n)
    var = np.zeros(n) if return_variance else None
    period = 1.0 / noise.frequency
    for k, (i, j) in enumerate(PLANES):
        rows = np.flatnonzero(w[:, k] > 1e-12)  # a plane that does not show is not evaluated
        if not len(rows):
            continue
        q = np.ascontiguousarray(positions[rows][:, [i, j]] + np.asarray(_OFFSETS[k]) * period)
        fp = None if footprints is None else np.ascontiguousarray(footprints[rows][:, [i, j], :])
        out = noise.uv(q, footprints=fp, threads=threads, return_variance=return_variance)
        v, s = out if return_variance else (out, None)
        value[rows] += w[rows, k] * v
        if return_variance:
            var[rows] += w[rows, k] ** 2 * s
    w2 = (w ** 2).sum(axis=1)
    value = (value / np.sqrt(w2)).astype(np.float32)
    if return_variance:
        return value, (var / w2).astype(np.float32)
    return value
