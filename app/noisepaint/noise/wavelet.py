"""Wavelet noise (Cook and DeRose 2005): a tile of random coefficients minus its projection onto
the twice coarser quadratic B-splines, read through quadratic B-splines: a band-pass noise of
one octave, without the low frequencies that make Perlin noise blur when it is scaled down.

>>> import numpy as np
>>> from noisepaint.noise.wavelet import WaveletNoise
>>> v = WaveletNoise(frequency=0.5).plane(np.random.default_rng(0).random((20000, 2)) * 200)
>>> bool(abs(float(v.std()) - 1.0) < 0.05)
True

The tile (side `tile`, periodic) holds white Gaussian coefficients r. Their function
f(x) = Σ rᵢ N(x − i) (N the quadratic B-spline on [0, 3)) is projected, in L², onto the space of
the coarse B-splines N((x − 2j)/2) = Σₖ pₖ N(x − 2j − k), p = (1, 3, 3, 1)/4: the coarse
coefficients solve G₁ c = b, with bⱼ = ⟨f, N₁ⱼ⟩ and G₁ the coarse Gram matrix (twice the fine one,
whose band is (1, 26, 66, 26, 1)/120). Everything is circulant on the periodic tile, so the
projection is exact by FFT: Cook and DeRose's 32-tap down-sampling filter approximates this
inverse. The residual r − P r (P the product of the projections along each axis, as their
down- and up-sampling one axis after the other) is the noise's coefficients: its function is
orthogonal to the coarse space, so little power lies below ¼ cycle per cell. What the product
space removes is a cube of low frequencies, not a ball, and the reconstruction is a product of
B-splines: the spectrum has a square's symmetry, not a circle's (`noisepaint analyze` measures
the diagonals carrying more than the axes around the band's middle). One cell is 0.375 /
frequency, which puts the band's middle at `frequency`.
"""
from __future__ import annotations

import numpy as np

from .. import _validate as V

__all__ = ["WaveletNoise", "wavelet_tile"]

_GRAM = np.array([1.0, 26.0, 66.0, 26.0, 1.0]) / 120.0  # <N(x), N(x - m)>, m = -2..2
_REFINE = np.array([1.0, 3.0, 3.0, 1.0]) / 4.0          # N(x/2) = sum_k p_k N(x - k)
_CELLS_PER_PERIOD = 0.375                                 # the band (1/4 .. 1/2 cycle per cell)'s middle


def _circular(kernel, offsets, n):
    """The first column of the n-periodic circulant of `kernel` at integer `offsets`."""
    col = np.zeros(n)
    for k, o in zip(kernel, offsets):
        col[o % n] += k
    return col


def _projection_1d(r, axis: int) -> np.ndarray:
    """The least-squares projection of r's function onto the coarse B-splines along `axis`
    (periodic), as fine coefficients."""
    n = r.shape[axis]
    x = np.moveaxis(r, axis, -1)
    F = np.fft.fft(x, axis=-1)
    # b_j = sum_k p_k (g * r)[2 j + k]: correlate with g, then with p, then keep the even entries
    g = np.fft.fft(_circular(_GRAM, range(-2, 3), n))
    p = np.fft.fft(_circular(_REFINE, range(4), n))
    gr = np.fft.ifft(F * g, axis=-1)                              # (g * r)[m] (g is symmetric)
    b = np.fft.ifft(np.fft.fft(gr, axis=-1) * np.conj(p), axis=-1)[..., ::2]  # sum_k p_k gr[m + k]
    # G1 c = b, G1 = 2 g on the coarse grid
    g1 = np.fft.fft(2.0 * _circular(_GRAM, range(-2, 3), n // 2))
    c = np.fft.ifft(np.fft.fft(b, axis=-1) / g1, axis=-1)
    up = np.zeros(x.shape, complex)
    up[..., ::2] = c
    q = np.fft.ifft(np.fft.fft(up, axis=-1) * p, axis=-1).real  # q[m] = sum_j c_j p[m - 2 j]
    return np.moveaxis(q, -1, axis)


def wavelet_tile(dim: int, tile: int, seed: int) -> np.ndarray:
    """The noise's coefficients: a periodic tile (tile^dim) of white Gaussian values minus their
    projection onto the coarse space, the product of the projections along each axis (Cook and
    DeRose's down-sampling, then up-sampling, one axis after the other)."""
    r = np.random.default_rng(seed).standard_normal((tile,) * dim)
    coarse = r
    for axis in range(dim):
        coarse = _projection_1d(coarse, axis)
    return r - coarse


class WaveletNoise:
    """Wavelet noise with its band centred on `frequency`, from a periodic tile of `tile` cells a
    side (even; default 128 in 2D, 64 in 3D: 64 KB and 1 MB), normalised to unit variance."""

    def __init__(self, frequency: float = 1.0, seed: int = 0, tile: int | None = None):
        frequency = V.positive("frequency", frequency)
        if tile is not None and not (isinstance(tile, (int, np.integer)) and 8 <= tile <= 512 and tile % 2 == 0):
            raise ValueError(f"tile must be an even integer in 8..512, got {tile!r}")
        if not (isinstance(seed, (int, np.integer)) and 0 <= int(seed) < 2 ** 63):
            raise ValueError(f"seed must be an integer in [0, 2^63), got {seed!r}")
        self.frequency, self.seed, self.tile = frequency, int(seed), tile
        self._tiles = {}

    def _coefficients(self, dim):
        if dim not in self._tiles:
            n = self.tile or (128 if dim == 2 else 64)
            t = wavelet_tile(dim, n, self.seed)
            t = np.ascontiguousarray(t, np.float32)
            self._tiles[dim] = (t, 1.0)
            # the unit variance of the function, measured on a fixed set of points over the tile
            probe = np.random.default_rng(12345).random((200_000, dim)) * n
            sd = float(self._read(probe, dim).std())
            self._tiles[dim] = (t, 1.0 / sd)
        return self._tiles[dim]

    @property
    def storage(self) -> dict:
        """Bytes per tile as float32, by dimension."""
        return {d: 4 * (self.tile or (128 if d == 2 else 64)) ** d for d in (2, 3)}

    def _read(self, cells, dim, threads=None):
        """Σ nᵢ N(x − i) at `cells` (k, dim) in tile cells, in C++ (noisepaint/wavelet.h); the
        same sum as :meth:`_read_reference`."""
        from .. import _core

        t, scale = self._tiles[dim]
        return _core.wavelet_read(t, np.ascontiguousarray(cells, np.float64), threads).astype(np.float64) * scale

    def _read_reference(self, cells, dim):
        """Σ nᵢ N(x − i) at `cells` (k, dim) in tile cells: 3^dim coefficients each."""
        t, scale = self._tiles[dim]
        n = t.shape[0]
        fl = np.floor(cells)
        f = cells - fl
        base = fl.astype(np.int64)
        # the three B-spline weights of the cells floor(x) - 2, - 1, - 0
        w = np.stack([(1 - f) ** 2 / 2, (-2 * f * f + 2 * f + 1) / 2, f * f / 2], axis=0)  # (3, k, dim)
        out = np.zeros(len(cells))
        for offs in np.ndindex(*(3,) * dim):
            weight = np.ones(len(cells))
            idx = []
            for a, o in enumerate(offs):
                weight = weight * w[o, :, a]
                idx.append((base[:, a] - 2 + o) % n)
            out += weight * t[tuple(idx)]
        return out * scale

    def _eval(self, points, dim, threads=None):
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != dim:
            raise ValueError(f"points must be (n, {dim}), got shape {np.shape(points)}")
        self._coefficients(dim)
        return self._read(p * (self.frequency / _CELLS_PER_PERIOD), dim, threads).astype(np.float32)

    def plane(self, points, threads=None) -> np.ndarray:
        """The 2D noise at `points` (n, 2)."""
        return self._eval(points, 2, threads)

    def surface(self, points, normals, threads=None) -> np.ndarray:
        """The 3D noise projected onto the tangent plane at `points` (n, 3) with `normals` (n, 3):
        the integral of the 3D noise along the normal, weighted by a Gaussian of σ = 2 cells. By
        the Fourier slice theorem its spectrum is the 3D spectrum's slice through the plane,
        blurred along the normal by the window's, exp(−4π²σ²s²): 5·10⁻⁵ at the band's lower edge
        (¼ cycle per cell), so the low frequencies a slice of 3D noise picks up stay out — the
        surface noise stays band-pass. 25 samples along the normal over ±3σ (a Simpson rule);
        normalised by its variance over random directions."""
        p = np.asarray(points, dtype=np.float64)
        n = np.asarray(normals, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3 or n.shape != p.shape:
            raise ValueError(f"points and normals must both be (n, 3), got {np.shape(points)} and {np.shape(normals)}")
        self._coefficients(3)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit = n / np.linalg.norm(n, axis=1, keepdims=True)
        cells = p * (self.frequency / _CELLS_PER_PERIOD)
        return (self._projected(cells, unit, threads) * self._projection_scale()).astype(np.float32)

    _SIGMA = 2.0  # cells
    _STEPS = np.linspace(-6.0, 6.0, 25)
    # Simpson weights times the Gaussian window, normalised to integrate to 1
    _WEIGHTS = np.where(np.arange(25) % 2 == 1, 4.0, 2.0)
    _WEIGHTS[[0, -1]] = 1.0
    _WEIGHTS = _WEIGHTS * np.exp(-0.5 * (_STEPS / _SIGMA) ** 2)
    _WEIGHTS = _WEIGHTS / _WEIGHTS.sum()

    def _projected(self, cells, unit, threads=None):
        """The window's sum along the unit normals, in C++ (:meth:`_projected_reference`'s)."""
        from .. import _core

        t, scale = self._tiles[3]
        out = _core.wavelet_projected(t, np.ascontiguousarray(cells, np.float64),
                                      np.ascontiguousarray(unit, np.float64), self._STEPS, self._WEIGHTS, threads)
        return out.astype(np.float64) * scale

    def _projected_reference(self, cells, unit):
        total = np.zeros(len(cells))
        for t, w in zip(self._STEPS, self._WEIGHTS):
            total += w * self._read_reference(cells + t * unit, 3)
        return total

    def _projection_scale(self) -> float:
        if "projection" not in self._tiles:
            rng = np.random.default_rng(54321)
            probe = rng.random((40_000, 3)) * self._tiles[3][0].shape[0]
            d = rng.normal(size=(40_000, 3))
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            self._tiles["projection"] = 1.0 / float(self._projected(probe, d).std())
        return self._tiles["projection"]

    def solid(self, points, threads=None) -> np.ndarray:
        """The 3D noise at `points` (n, 3)."""
        return self._eval(points, 3, threads)
