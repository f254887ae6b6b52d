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
