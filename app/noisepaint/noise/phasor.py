"""Phasor noise (Tricard et al. 2019) from the Gabor core: the phase of the complex sum of the
same Gabor kernels, through a periodic profile.

The Gabor kernels' cosines are the real part of a complex sum
G = Σ wᵢ φ(x − xᵢ) e^{2πi(m·(x − xᵢ) + θᵢ)}; :meth:`GaborNoise.quadrature` gives its imaginary
part, the same impulses with sines. Gabor noise is Re G, whose amplitude follows |G| (it fades
where kernels cancel); phasor noise keeps
only the argument, the phase ψ = arg G / 2π in [0, 1), and draws a profile of it: an oscillation
of constant amplitude along the kernels' frequency, its contrast independent of the sum's
magnitude (the intensity |G| is returned beside it, as Blender's Gabor node does).

>>> import numpy as np
>>> from noisepaint.noise.phasor import PhasorNoise
>>> out = PhasorNoise(frequency=4.0).uv(np.random.default_rng(0).random((1000, 2)))
>>> bool(out.value.min() >= -1 and out.value.max() <= 1), out.phase.dtype
(True, dtype('float32'))

Filtering (an approximation, not exact): the phase of a filtered sum is defined where the
value is not, so a footprint fades the profile toward its mean by the fraction of the band it
removes, 1 − the surviving variance v of the Gabor sum: value = mean + v · (profile(ψ) − mean).
A footprint that removes nothing leaves the profile as it is; one that removes the whole band
gives the mean.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .gabor import GaborNoise

__all__ = ["PROFILES", "OUTPUTS", "PhasorNoise", "Phasor", "PhasorLayer"]

PROFILES = ("sine", "square", "sawtooth")


class Phasor(NamedTuple):
    """What phasor noise gives per sample (float32 (n,) each): the profile's value (its mean
    where the sum is 0, NaN where a sample is not finite), the phase in [0, 1) (NaN where the
    sum is 0 or a sample is not finite), the intensity |G| / √2 (its root mean square 1
    unfiltered) and the surviving variance of the Gabor sum."""
    value: np.ndarray
    phase: np.ndarray
    intensity: np.ndarray
    variance: np.ndarray


def _profile(profile):
    """(function of the phase in [0, 1), its mean over a period) for a name or a curve: an
    array of samples over one period (periodic, read linearly)."""
    if isinstance(profile, str):
        if profile == "sine":
            return (lambda p: np.sin(2 * np.pi * p)), 0.0
        if profile == "square":
            return (lambda p: np.where(p < 0.5, 1.0, -1.0)), 0.0
        if profile == "sawtooth":
            return (lambda p: 2.0 * p - 1.0), 0.0
        raise ValueError(f"profile must be one of {', '.join(PROFILES)} or an array of samples over a period, "
                         f"got {profile!r}")
    curve = np.asarray(profile, dtype=np.float64)
    if curve.ndim != 1 or len(curve) < 2 or not np.isfinite(curve).all():
        raise ValueError(f"a profile curve must be 1-D, at least 2 finite samples over one period, "
                         f"got shape {curve.shape}")
    k = len(curve)
    ring = np.append(curve, curve[0])  # periodic: the last sample runs back to the first
    return (lambda p: np.interp(p * k, np.arange(k + 1), ring)), float(curve.mean())


class PhasorNoise:
    """Phasor noise of a Gabor noise's kernels: `profile` ("sine", "square", "sawtooth" or an
    array of samples over one period) and GaborNoise's parameters (frequency, bandwidth,
    orientation, isotropy, impulses, seed, process, filter_width). Each domain method takes
    that of :class:`GaborNoise` and returns a :class:`Phasor`."""

    def __init__(self, profile="sine", **gabor):
        if gabor.get("phase", "random") != "random":
            raise ValueError("phasor noise takes the phase of the sum: its kernels keep random phases")
        self.gabor = GaborNoise(**gabor)
        self.profile = profile
        self._fn, self.mean = _profile(profile)
        self._quadrature = self.gabor.quadrature()

    def _combine(self, re, im, var) -> Phasor:
        re64, im64 = np.asarray(re, np.float64), np.asarray(im, np.float64)
        intensity = np.hypot(re64, im64) / np.sqrt(2.0)
        with np.errstate(invalid="ignore"):
            phase = np.where(intensity > 0, np.mod(np.arctan2(im64, re64) / (2 * np.pi), 1.0), np.nan)
        phase = np.where(phase >= 1.0, 0.0, phase)  # mod can round up to 1
        v = np.ones_like(re64) if var is None else np.clip(np.asarray(var, np.float64), 0.0, 1.0)
        # where the sum is 0 (filtered to its mean) there is no phase: the profile's mean
        shape = np.where(np.isfinite(phase), self._fn(np.nan_to_num(phase)), self.mean)
        value = np.where(np.isfinite(re64), self.mean + v * (shape - self.mean), np.nan)
        return Phasor(value.astype(np.float32), phase.astype(np.float32), intensity.astype(np.float32),
                      v.astype(np.float32))

    def _both(self, method, *args, footprints=None, threads=None):
        re, var = getattr(self.gabor, method)(*args, footprints=footprints, threads=threads, return_variance=True)
        im = getattr(self._quadrature, method)(*args, footprints=footprints, threads=threads)
        return self._combine(re, im, None if footprints is None else var)

    def uv(self, uv, jacobians=None, footprints=None, threads=None) -> Phasor:
        """Phasor noise on the uv plane (:meth:`GaborNoise.uv`)."""
        return self._both("uv", uv, jacobians, footprints=footprints, threads=threads)

    def solid(self, points, footprints=None, threads=None) -> Phasor:
        """Phasor noise in 3D (:meth:`GaborNoise.solid`)."""
        return self._both("solid", points, footprints=footprints, threads=threads)

    def surface(self, points, normals, directions=None, footprints=None, threads=None) -> Phasor:
        """Phasor noise on a surface (:meth:`GaborNoise.surface`)."""
        return self._both("surface", points, normals, directions, footprints=footprints, threads=threads)

    def varying(self, points, normals=None, directions=None, footprints=None, threads=None, **fields) -> Phasor:
        """Phasor noise of kernels whose parameters painted fields set where their impulses lie
        (:meth:`GaborNoise.varying` and its fields): the sum and its quadrature partner share
        those impulses, so the phase follows the painted frequency as the kernels do."""
        re, var = self.gabor.varying(points, normals, directions, footprints, threads=threads, return_variance=True,
                                     **fields)
        im = self._quadrature.varying(points, normals, directions, footprints, threads=threads, **fields)
        return self._combine(re, im, None if footprints is None else var)


OUTPUTS = ("value", "phase", "intensity")


class PhasorLayer:
    """Phasor noise as a layer of a stack evaluates it (GaborNoise's domain methods): the
    profile's value standardised (its mean subtracted, divided by its standard deviation over a
    period), and the surviving variance that of the faded profile, v². With `output` "phase" or
    "intensity" the layer gives that instead, as it is (the phase in [0, 1), 0 where the sum
    has none; the intensity, root mean square 1 unfiltered) for a bake to store, with the
    surviving variance 1 (a colour map reads them unblurred)."""

    def __init__(self, profile="sine", output="value", **gabor):
        if output not in OUTPUTS:
            raise ValueError(f"a phasor layer's output must be one of {', '.join(OUTPUTS)}, got {output!r}")
        self.output = output
        self.phasor = PhasorNoise(profile, **gabor)
        shape, mean = _profile(profile)
        period = (np.arange(4096) + 0.5) / 4096
        self.mean, self.sd = mean, float(np.sqrt(np.mean((shape(period) - mean) ** 2)))
        if not self.sd > 0:
            raise ValueError("a phasor profile must not be constant")
        g = self.phasor.gabor
        self.frequency, self.bandwidth, self.radius, self.field_reach = g.frequency, g.bandwidth, g.radius, \
            g.field_reach

    def _out(self, out: Phasor, return_variance):
        if self.output == "value":
            value = ((out.value.astype(np.float64) - self.mean) / self.sd).astype(np.float32)
            var = out.variance * out.variance
        else:
            value = out.phase if self.output == "phase" else out.intensity
            value = np.where(np.isnan(value) & np.isfinite(out.value), 0.0, value).astype(np.float32)
            var = np.ones_like(value)
        return (value, var.astype(np.float32)) if return_variance else value

    def uv(self, uv, jacobians=None, footprints=None, threads=None, return_variance=False):
        return self._out(self.phasor.uv(uv, jacobians, footprints, threads), return_variance)

    def solid(self, points, footprints=None, threads=None, return_variance=False):
        return self._out(self.phasor.solid(points, footprints, threads), return_variance)

    def surface(self, points, normals, directions=None, footprints=None, threads=None, return_variance=False):
        return self._out(self.phasor.surface(points, normals, directions, footprints, threads), return_variance)

    def varying(self, points, normals=None, directions=None, footprints=None, threads=None, return_variance=False,
                **fields):
        return self._out(self.phasor.varying(points, normals, directions, footprints, threads, **fields),
                         return_variance)
