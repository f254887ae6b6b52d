"""Colour maps for noise values, filtered by the variance the pixel filter removed.

A filtered sample carries the mean of the noise over its footprint, and the fraction ``s`` of the
unit variance that survived the filter. The colour a supersampled pixel would show is the mean
of the colour map over the values inside the footprint; modelling those as Gaussian around the
filtered value with the lost variance ``1 - s`` (Lagae et al. 2009, colour-map filtering):

    colour(v, s) = E[ cmap(v + sqrt(1 - s) z) ],   z ~ N(0, 1)

So a thresholded or banded map blurs its edges exactly where the footprint is large and stays
crisp where it is small. The map is blurred in *linear* light (then encoded back to sRGB): that is
what averaging light over a pixel does. Colours are returned sRGB-encoded in [0, 1].

>>> import numpy as np
>>> rgb = apply(np.array([-3.0, 0.0, 3.0]), cmap="threshold")
>>> rgb[:, 0].round(3).tolist()
[0.0, 1.0, 1.0]
>>> soft = apply(np.array([0.0]), np.array([0.0]), cmap="threshold")  # all variance lost: the mean
>>> round(float(soft[0, 0]), 2)                                      # 50 % linear white, in sRGB
0.74
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["apply", "apply_reference", "names", "VALUE_RANGE", "srgb_to_linear", "linear_to_srgb"]

VALUE_RANGE = (-2.5, 2.5)  # the noise values mapped onto the colour map's [0, 1]
_SPAN = 6.0                # the table covers |value| <= 6
_N_VALUE = 2049
_N_SIGMA = 33


def _builtin(name: str):
    """Colour maps defined here (sRGB-encoded, sampled on [0, 1])."""
    t = np.linspace(0.0, 1.0, 4096)
    if name == "threshold":  # black below 0, white above: the hardest case to anti-alias
        g = (t >= 0.5).astype(float)
        return np.stack([g, g, g], axis=1)
    if name == "bands":  # six flat bands from a dark to a light earth tone
        levels = np.floor(np.clip(t, 0, 1 - 1e-9) * 6) / 5
        lo, hi = np.array([0.16, 0.10, 0.06]), np.array([0.93, 0.82, 0.62])
        return lo + levels[:, None] * (hi - lo)
    return None


def names() -> list[str]:
    import matplotlib

    return ["threshold", "bands"] + sorted(matplotlib.colormaps)


def srgb_to_linear(c):
    """sRGB-encoded values in [0, 1] to linear light."""
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c):
    """Linear light to sRGB-encoded values (clipped to [0, 1])."""
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


TABLE_VERSION = 1  # bump when _make_table computes something else


@lru_cache(maxsize=16)
def _table(cmap: str) -> np.ndarray:
    """(sigma levels, values, 3) linear-light table of the blurred map, from the cache folder when
    it is there (making one imports scipy.ndimage and matplotlib and blurs 33 copies of the map:
    about a second at every command's start otherwise)."""
    import hashlib
    import warnings

    from .io_util import atomic_path, cache_dir

    if _builtin(cmap) is None:
        from importlib.metadata import PackageNotFoundError, version

        try:
            source = f"matplotlib {version('matplotlib')}"
        except PackageNotFoundError:
            source = "matplotlib"
    else:
        source = "noisepaint"
    key = hashlib.sha256(repr((cmap, source, TABLE_VERSION, _SPAN, _N_VALUE, _N_SIGMA, VALUE_RANGE)).encode())
    path = cache_dir() / f"colormap-{key.hexdigest()[:24]}.npy"
    try:
        table = np.load(path)
        if table.shape == (_N_SIGMA, _N_VALUE, 3) and table.dtype == np.float64:
            return table
    except (OSError, ValueError):  # not cached yet, or damaged: made again (and replaced)
        pass
    table = _make_table(cmap)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path, output=False) as tmp:
            np.save(tmp, table)
    except OSError as exc:
        warnings.warn(f"colour-map cache {path.parent} is not writable ({exc}); the table is not cached",
                      RuntimeWarning, stacklevel=3)
    return table


def _make_table(cmap: str) -> np.ndarray:
    from scipy.ndimage import gaussian_filter1d

    samples = _builtin(cmap)
    if samples is None:
        import matplotlib

        if cmap not in matplotlib.colormaps:
            raise ValueError(f"unknown colour map {cmap!r}; use 'threshold', 'bands' or a matplotlib "
                             "colour map name (e.g. viridis, gray, YlOrBr_r)")
        samples = matplotlib.colormaps[cmap](np.linspace(0.0, 1.0, 4096))[:, :3]
    values = np.linspace(-_SPAN, _SPAN, _N_VALUE)
    lo, hi = VALUE_RANGE
    t = np.clip((values - lo) / (hi - lo), 0.0, 1.0)
    base = srgb_to_linear(samples[np.minimum((t * (len(samples) - 1) + 0.5).astype(int), len(samples) - 1)])
    step = values[1] - values[0]
    table = np.empty((_N_SIGMA, _N_VALUE, 3))
    for j, sigma in enumerate(np.linspace(0.0, 1.0, _N_SIGMA)):
        s = sigma / step
        table[j] = base if s < 0.05 else gaussian_filter1d(base, s, axis=0, mode="nearest", truncate=5.0)
    return table


def apply(values, variance=None, cmap: str = "gray") -> np.ndarray:
    """sRGB colours (..., 3) in [0, 1] (float32) for noise `values`; `variance` is the surviving
    variance fraction per value (None: unfiltered, nothing lost). NaN values give NaN colours.
    The C++ lookup (``_core.colormap``), in parallel; :func:`apply_reference` is the same in NumPy."""
    from . import _core

    v = np.asarray(values)
    dtype = np.float32 if v.dtype == np.float32 else np.float64
    shape = v.shape
    v = np.ascontiguousarray(v.ravel(), dtype=dtype)
    table = _table(cmap)
    s = None
    if variance is not None:
        s = np.ascontiguousarray(np.asarray(variance).ravel(), dtype=dtype)
        if s.shape != v.shape:
            raise ValueError(f"variance must have the shape of values {shape}, got {np.shape(variance)}")
    return _core.colormap(v, s, table, _SPAN).reshape(shape + (3,))


def apply_reference(values, variance=None, cmap: str = "gray") -> np.ndarray:
    """:func:`apply` in NumPy, float64: the readable version the C++ one is tested against.
    A bilinear lookup in the (sigma, value) table, in linear light, then the sRGB encoding."""
    v = np.asarray(values, dtype=np.float64)
    shape = v.shape
    v = v.ravel()
    table = _table(cmap)
    if variance is None:
        sigma = np.zeros_like(v)
    else:
        s = np.asarray(variance, dtype=np.float64).ravel()
        if s.shape != v.shape:
            raise ValueError(f"variance must have the shape of values {shape}, got {np.shape(variance)}")
        sigma = np.sqrt(np.clip(1.0 - s, 0.0, 1.0))
    x = (np.clip(v, -_SPAN, _SPAN) + _SPAN) / (2 * _SPAN) * (_N_VALUE - 1)
    y = sigma * (_N_SIGMA - 1)
    bad = ~np.isfinite(x)
    x = np.where(bad, 0.0, x)
    y = np.where(np.isfinite(y), y, 0.0)
    x0 = np.minimum(x.astype(np.int64), _N_VALUE - 2)
    y0 = np.minimum(y.astype(np.int64), _N_SIGMA - 2)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    lin = ((1 - fy) * ((1 - fx) * table[y0, x0] + fx * table[y0, x0 + 1])
           + fy * ((1 - fx) * table[y0 + 1, x0] + fx * table[y0 + 1, x0 + 1]))
    rgb = linear_to_srgb(lin)
    rgb[bad] = np.nan
    return rgb.reshape(shape + (3,))
