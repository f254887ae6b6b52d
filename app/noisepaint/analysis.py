"""Analysis tools of the noise literature: power spectrum estimates, analytic Gabor spectra and
amplitude distributions. Everything takes and returns NumPy arrays.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["power_spectrum", "gabor_spectrum", "radial_profile", "amplitude_stats", "kernel_width"]


def kernel_width(frequency: float, bandwidth: float) -> float:
    """Gaussian width a of a Gabor kernel with `bandwidth` octaves at `frequency`."""
    b2 = 2.0 ** bandwidth
    return frequency * (b2 - 1.0) / (b2 + 1.0) * math.sqrt(math.pi / math.log(2.0))


def power_spectrum(tiles, spacing: float = 1.0):
    """Bartlett's estimate: the average periodogram of a stack of tiles.

    Parameters
    ----------
    tiles : (k, h, w) or (h, w) float array
        Independent (or distant) tiles of a field sampled on a grid of `spacing`.
    spacing : float
        Distance between neighbouring samples (units of the domain).

    Returns
    -------
    fx : (w,) cycles per unit, ascending (zero in the middle)
    fy : (h,)
    S : (h, w) power spectral density: sums to the field's variance times ``1 / (dfx dfy)``,
        i.e. ``S.sum() * dfx * dfy`` is the mean variance of the tiles.
    """
    t = np.asarray(tiles, dtype=np.float64)
    if t.ndim == 2:
        t = t[None]
    if t.ndim != 3 or t.shape[1] < 2 or t.shape[2] < 2:
        raise ValueError(f"tiles must be (k, h, w) or (h, w) with h, w >= 2, got {np.shape(tiles)}")
    k, h, w = t.shape
    t = t - t.mean(axis=(1, 2), keepdims=True)
    spec = np.abs(np.fft.fft2(t)) ** 2
    spec = spec.mean(axis=0) / (h * w)  # periodogram: mean |X|^2 / N sums to the variance * N / N
    fx = np.fft.fftshift(np.fft.fftfreq(w, d=spacing))
    fy = np.fft.fftshift(np.fft.fftfreq(h, d=spacing))
    dfx, dfy = 1.0 / (w * spacing), 1.0 / (h * spacing)
    S = np.fft.fftshift(spec) / (h * w * dfx * dfy)
    return fx, fy, S


def gabor_spectrum(fx, fy, frequency: float, bandwidth: float, orientation: float = 0.0,
                   isotropy: float = 0.0, samples: int = 256):
    """The analytic power spectrum of unit-variance 2D Gabor noise with random phases.

    Two Gaussian lobes exp(−2π |f ∓ F0 u|² / a²) at ±F0 u, averaged over the orientation
    distribution of `isotropy` (as in :class:`noisepaint.GaborNoise`); the window that cuts the
    kernel is ignored (it changes the spectrum by well under 1 %). Normalised so that
    ``S.sum() * dfx * dfy == 1`` over the whole plane.

    Parameters
    ----------
    fx : (w,), fy : (h,) frequency axes. Returns S : (h, w).
    """
    a = kernel_width(frequency, bandwidth)
    FX, FY = np.meshgrid(np.asarray(fx, float), np.asarray(fy, float))
    if isotropy <= 0.0:
        angles = np.array([orientation])
    else:
        angles = orientation + isotropy * 0.5 * math.pi * ((np.arange(samples) + 0.5) / samples * 2.0 - 1.0)
    S = np.zeros_like(FX)
    for ang in angles:
        mx, my = frequency * math.cos(ang), frequency * math.sin(ang)
        S += np.exp(-2.0 * math.pi * ((FX - mx) ** 2 + (FY - my) ** 2) / a**2)
        S += np.exp(-2.0 * math.pi * ((FX + mx) ** 2 + (FY + my) ** 2) / a**2)
    # each lobe integrates to a^2 / 2 over the plane
    return S / (len(angles) * 2 * a * a / 2.0)


def radial_profile(S, fx, fy, bins):
    """Average of S over rings of |f|: returns (bin centres, mean S per ring)."""
    FX, FY = np.meshgrid(fx, fy)
    r = np.hypot(FX, FY).ravel()
    edges = np.asarray(bins, float)
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < len(edges) - 1)
    total = np.bincount(idx[ok], weights=np.asarray(S).ravel()[ok], minlength=len(edges) - 1)
    count = np.bincount(idx[ok], minlength=len(edges) - 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    with np.errstate(invalid="ignore"):
        return centres, total / np.maximum(count, 1)


def amplitude_stats(values) -> dict:
    """Mean, standard deviation, skewness, excess kurtosis and the Kolmogorov–Smirnov distance
    of the standardised values to a standard normal. NaNs are ignored."""
    from scipy import stats

    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    if v.size < 8:
        raise ValueError(f"amplitude_stats needs at least 8 finite values, got {v.size}")
    mean, std = float(v.mean()), float(v.std())
    z = (v - mean) / std if std > 0 else v - mean
    ks = float(stats.kstest(z, "norm").statistic)
    return {
        "mean": mean,
        "std": std,
        "skewness": float(stats.skew(v)),
        "excess_kurtosis": float(stats.kurtosis(v)),
        "ks": ks,
    }


def ring_energy_below(frequency: float, bandwidth: float, cutoff: float, dim: int) -> float:
    """Fraction of the power of isotropic Gabor noise seen on a plane below |f| < cutoff.

    dim=2: the noise's own 2D ring spectrum (surface noise). dim=3: the slice of isotropic 3D
    noise by a plane, whose 2D spectrum is the projection of the 3D shell (slice–projection
    theorem). Computed by quadrature from the analytic spectra.
    """
    from scipy import special

    a = kernel_width(frequency, bandwidth)
    f = np.linspace(0.0, frequency + 8.0 * a, 4001)
    if dim == 2:
        # radial density of a ring of Gaussian lobes: 2π f * mean over angle of exp(-2π|f-μ|²/a²)
        dens = 2 * np.pi * f * np.exp(-2 * np.pi * (f - frequency) ** 2 / a**2) * special.i0e(
            4 * np.pi * f * frequency / a**2)
    elif dim == 3:
        # project the 3D shell density onto the plane: S2(ρ) = ∫ S3(sqrt(ρ² + fz²)) dfz
        fz = np.linspace(-(frequency + 8 * a), frequency + 8 * a, 2001)
        R3 = np.sqrt(f[:, None] ** 2 + fz[None, :] ** 2)
        # isotropic 3D: the sphere average of a Gaussian lobe, as a function of |f|:
        # exp(-2π(|f|² + F0²)/a²) sinh(x)/x = exp(-2π(|f| - F0)²/a²) (1 - e^{-2x}) / (2x)
        x = 4 * np.pi * R3 * frequency / a**2
        safe = np.where(x > 1e-8, x, 1.0)
        shell = np.exp(-2 * np.pi * (R3 - frequency) ** 2 / a**2) * np.where(
            x > 1e-8, -np.expm1(-2 * safe) / (2 * safe), 1.0)
        dens = 2 * np.pi * f * np.trapezoid(shell, fz, axis=1)
    else:
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    total = np.trapezoid(dens, f)
    below = np.trapezoid(np.where(f < cutoff, dens, 0.0), f)
    return float(below / total)
