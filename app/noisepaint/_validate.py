"""Argument checking shared by the public API: coerce, check, reject with a clear message."""
from __future__ import annotations

import math
import numbers

import numpy as np


def as_samples(name: str, value, trailing: tuple[int, ...], n: int | None = None) -> np.ndarray:
    """Return `value` as a C-contiguous float64 array of shape (n, *trailing).

    Raises ValueError naming `name`, the expected shape and what was received.
    """
    expected = "(" + ", ".join(["n" if n is None else str(n)] + [str(t) for t in trailing]) + ")"
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged lists and the like
        raise ValueError(f"{name} must be an array of shape {expected}: {exc}") from None
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"{name} must hold real numbers (float32 or float64), got dtype {arr.dtype}")
    if arr.ndim != 1 + len(trailing) or tuple(arr.shape[1:]) != tuple(trailing):
        raise ValueError(f"{name} must have shape {expected}, got {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must have shape {expected} to match the samples, got {arr.shape}")
    return np.ascontiguousarray(arr, dtype=np.float64)


def positive(name: str, value, upper: float | None = None) -> float:
    v = real(name, value)
    if not v > 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    if upper is not None and v > upper:
        raise ValueError(f"{name} must be at most {upper:g}, got {value!r}")
    return v


def real(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def in_range(name: str, value, lo: float, hi: float) -> float:
    v = real(name, value)
    if not lo <= v <= hi:
        raise ValueError(f"{name} must be in [{lo:g}, {hi:g}], got {value!r}")
    return v


def integer(name: str, value, lo: int, hi: int, unit: str = "") -> int:
    """`value` as an int in [lo, hi]; ValueError naming `name` otherwise (bools are refused)."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)) or not lo <= int(value) <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}]{unit}, got {value!r}")
    return int(value)


def threads(value) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (numbers.Integral, np.integer)) or not 1 <= int(value) <= 4096:
        raise ValueError(f"threads must be None (all cores) or an integer in [1, 4096], got {value!r}")
    return int(value)


def describe(name: str, arr) -> str:
    """"NAME has shape S and dtype D", for messages."""
    a = np.asarray(arr)
    return f"{name} has shape {a.shape} and dtype {a.dtype}"


def real_rows(name: str, value, width: int, error=ValueError) -> np.ndarray:
    """`value` as a C-contiguous float64 (n, width) array of finite numbers; `error` (naming the
    array, its shape, or its first bad row) otherwise."""
    try:
        arr = np.asarray(value)
    except Exception as exc:
        raise error(f"{name} must be an array of shape (n, {width}): {exc}") from None
    if arr.ndim != 2 or arr.shape[1] != width or not (np.issubdtype(arr.dtype, np.floating)
                                                       or np.issubdtype(arr.dtype, np.integer)):
        raise error(f"{name} must be a real array of shape (n, {width}); {describe(name, arr)}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise error(f"{name} holds NaN or infinite values in {int(bad.sum())} rows "
                    f"(first: row {first}, {arr[first].tolist()})")
    return arr


def index_rows(name: str, value, count: int, target: str, error=ValueError) -> np.ndarray:
    """`value` as a C-contiguous int64 (m, 3) array of indices into `count` rows of `target`;
    `error` (naming the array and the offending index and face) otherwise."""
    try:
        arr = np.asarray(value)
    except Exception as exc:
        raise error(f"{name} must be an integer array of shape (m, 3): {exc}") from None
    if arr.size == 0:
        raise error(f"{name} is empty: a surface needs at least one triangle")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise error(f"{name} must have shape (m, 3) (triangles); {describe(name, arr)}")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.issubdtype(arr.dtype, np.floating) or not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
            raise error(f"{name} must hold integer indices; {describe(name, arr)}")
    arr = np.ascontiguousarray(arr, dtype=np.int64)
    lo, hi = int(arr.min()), int(arr.max())
    if lo < 0 or hi >= count:
        bad = np.flatnonzero(((arr < 0) | (arr >= count)).any(axis=1))
        raise error(f"{name} index {lo if lo < 0 else hi} is out of range: {target} has {count} rows "
                    f"(valid 0..{count - 1}); {len(bad)} faces affected, first face {int(bad[0])}")
    return arr
