"""Sets of integers (texel rows, indices) by sorting.

NumPy 2.4's ``np.unique`` of a plain integer array, without return arguments, takes a hashing
path that is about 20x slower than a sort on these sizes (300k random rows: 44 ms against 2 ms on
the 2-core machines), and the canvas takes such sets on every dab. ``unique`` is the same set,
sorted, as ``np.unique`` gives (tests/test_sets.py holds them equal).
"""
from __future__ import annotations

import numpy as np

__all__ = ["unique"]


def unique(values) -> np.ndarray:
    """The sorted distinct values of a 1-D integer array (np.unique(values), by a sort)."""
    a = np.sort(np.asarray(values).ravel())
    if len(a) < 2:
        return a
    return a[np.r_[True, a[1:] != a[:-1]]]
