"""Gabor noise: sparse Gabor convolution (Lagae et al. 2009) in three domains, with exact
analytic anisotropic filtering. The kernels are C++ (``noisepaint._core``); this module
checks arguments and documents the contract.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from .. import _core
from .. import _validate as V

PROCESSES = {"stratified": 0, "poisson": 1}


class GaborNoise:
    r"""Gabor noise with exact analytic filtering, on uv, solid and surface samples.

    Each impulse adds a kernel ``w · φ(q) · cos(2π f·δ + φ_i)`` where δ is the offset from
    the impulse and ``q = π a² |δ|²``: ``φ(q) = exp(-q)``, the Gaussian of width ``a``,
    untouched above 5 % of its peak and tapered by a smoothstep to exactly zero at 1 %
    (``ln 20 ≤ q ≤ ln 100``), C¹ everywhere (no crease in bump maps). Phases are uniformly
    random, which makes the power spectrum two Gaussian lobes of width ``a`` at ±f (a ring for
    isotropic noise; the taper moves the half-maximum bandwidth by under 5 %) and the variance
    independent of the frequency.

    Parameters
    ----------
    frequency : float, default 8.0
        F0, cycles per unit length of the domain: world units for ``solid`` and ``surface``,
        uv units for plain ``uv``, tangent-frame units when ``uv`` gets ``jacobians``. > 0.
    bandwidth : float, default 1.0
        Octaves between the half-maximum points of a lobe, relative to F0: the kernel width is
        ``a = F0 · (2^b − 1)/(2^b + 1) · sqrt(π / ln 2)``. In (0, 8].
    orientation : float or (3,) array, default 0.0
        An angle in radians: the kernel direction in the uv plane (``uv``), or measured from
        the direction field in the tangent plane (``surface``); ``solid`` uses
        (cos, sin, 0). A 3-vector gives the direction for ``solid`` (it is normalised);
        ``uv`` and ``surface`` then use the angle of its x, y part.
    isotropy : float, default 0.0
        0: every kernel along ``orientation``. 1: uniformly random orientations (uniform on
        the sphere for ``solid``). In between: 2D angles uniform within ±isotropy·90° of the
        orientation; 3D directions uniform on the cap whose height is ``isotropy``.
    impulses : float, optional
        Expected number of impulses inside one kernel's support: the disk (2D) or ball (3D) of
        the radius where the Gaussian falls to 5 %, R5 = sqrt(ln 20 / π) / a. In [1, 1024].
        Default: 24 for uv noise, 16 for solid and surface noise (3D impulse processes, whose
        kernels overlap more) — each measured at least as close to a normal distribution as the
        paper's process at 64 (see docs/gabor.md).
    seed : int, default 0
        Any integer in [0, 2⁶⁴). Another seed gives an independent field.
    process : {"stratified", "poisson"}, default "stratified"
        ``"stratified"``: a fixed number of jittered impulses per cell (one per 8 expected
        in 2D, one per 16 in 3D: cells of about 0.64 R5)
        with ±1 weights — converges to a Gaussian with far fewer impulses (Tavernier et al.
        2019). ``"poisson"``: the paper's process, a Poisson count per cell of size R with
        weights uniform in [−1, 1].
    filter_width : float, default 0.5
        Standard deviation of the Gaussian pixel filter, in units of the footprint (pixels or
        texels). Used only where footprints are given.
    phase : {"random", "zero"}, default "random"
        ``"zero"``: kernels ``w · φ(q) · cos(2π f·δ)``, which do not change when the direction
        turns to its opposite — for line fields (symmetry 2), whose combed directions flip
        along cuts: the noise stays continuous there. The variance formula gains the
        envelope's spectrum at 2·F0, ``exp(−2π F0² / a²)`` (4·10⁻⁶ at 1 octave, 0.02 at 2),
        which the normalisation includes; the filtered variance is the random-phase one
        (the lobes' overlap near zero frequency is left out: a relative error of
        ``exp(−2π F0² p² / (a² (a² + p²)))`` for a filter of frequency width p, small until
        the filter has removed most of the variance).

    Output
    ------
    ``float32`` arrays of shape (n,). Normalised by the analytic variance of the unfiltered
    noise (window included) to zero mean and unit variance; the distribution is close to a
    standard normal, so about 99.7 % of values fall in [−3, 3] and values beyond ±5 are very
    rare. Filtered values have less variance; ``return_variance=True`` also returns, per
    sample, the fraction of the unit variance that survives the filter (1 when unfiltered).
    A sample with a non-finite coordinate gives NaN. Results are a pure function of (sample,
    parameters, seed): bit-identical for any thread count, batch size or order.

    Examples
    --------
    >>> import numpy as np, noisepaint as nzp
    >>> noise = nzp.GaborNoise(frequency=4.0, bandwidth=1.0, orientation=0.3)
    >>> uv = np.random.default_rng(0).random((1000, 2))
    >>> v = noise.uv(uv)
    >>> v.shape, v.dtype
    ((1000,), dtype('float32'))
    >>> round(float(noise.kernel_width), 4)
    2.8386
    """

    DEFAULT_IMPULSES = (24.0, 16.0)  # 2D, 3D

    def __init__(self, frequency=8.0, bandwidth=1.0, orientation=0.0, isotropy=0.0, impulses=None,
                 seed=0, process="stratified", filter_width=0.5, phase="random"):
        self.frequency = V.positive("frequency", frequency, upper=1e9)
        self.bandwidth = V.in_range("bandwidth", bandwidth, 0.0, 8.0)
        if self.bandwidth <= 0.0:
            raise ValueError(f"bandwidth must be > 0 octaves, got {bandwidth!r}")
        self.isotropy = V.in_range("isotropy", isotropy, 0.0, 1.0)
        self.impulses = None if impulses is None else V.in_range("impulses", impulses, 1.0, 1024.0)
        if isinstance(seed, bool) or not isinstance(seed, (numbers.Integral, np.integer)) or not 0 <= int(seed) < 2**64:
            raise ValueError(f"seed must be an integer in [0, 2**64), got {seed!r}")
        self.seed = int(seed)
        if process not in PROCESSES:
            raise ValueError(f"process must be one of {sorted(PROCESSES)}, got {process!r}")
        self.process = process
        self.filter_width = V.real("filter_width", filter_width)
        if self.filter_width < 0.0:
            raise ValueError(f"filter_width must be >= 0 (pixels), got {filter_width!r}")
        self.orientation, self.axis = _orientation(orientation)
        if phase not in ("random", "zero"):
            raise ValueError(f"phase must be 'random' or 'zero' (line fields), got {phase!r}")
        self.phase = phase

        p = _core.GaborParams()
        p.frequency = self.frequency
        p.bandwidth = self.bandwidth
        p.orientation = self.orientation
        p.set_axis(*self.axis)
        p.isotropy = self.isotropy
        p.impulses, p.impulses_3d = self.DEFAULT_IMPULSES if self.impulses is None else (self.impulses,) * 2
        p.process = PROCESSES[process]
        p.seed = self.seed
        p.filter_sigma = self.filter_width
        p.zero_phase = phase == "zero"
        self._params = p  # the raw parameters (the tests build variants of the model from them)
        self._model = _core.GaborModel(p)

    def quadrature(self) -> "GaborNoise":
        """The noise of the same impulses whose kernels are sines where this one's are cosines
        (every phase a quarter turn back): its quadrature partner. With it, ``self + i·quadrature``
        is the complex sum whose argument phasor noise takes (:mod:`noisepaint.noise.phasor`)."""
        twin = object.__new__(GaborNoise)
        twin.__dict__.update(self.__dict__)
        p = _core.GaborParams()
        for name in ("frequency", "bandwidth", "orientation", "isotropy", "impulses", "impulses_3d", "process",
                     "seed", "filter_sigma", "zero_phase"):
            setattr(p, name, getattr(self._params, name))
        p.set_axis(*self.axis)
        p.phase_offset = self._params.phase_offset - 0.25
        twin._params = p
        twin._model = _core.GaborModel(p)
        return twin

    # -- derived constants ---------------------------------------------------------------
    @property
    def kernel_width(self) -> float:
        """The Gaussian width a (1 / length): envelope exp(−π a² |x|²)."""
        return self._model.kernel_width

    @property
    def radius(self) -> float:
        """Support radius R = sqrt(ln 100 / π) / a, where the tapered envelope reaches zero (the
        Gaussian's 1 %); the paper's kernel radius, where it falls to 5 %, is sqrt(ln 20 / π) / a."""
        return self._model.radius

    def field_reach(self, lowest_scale: float = 1.0) -> float:
        """The `reach` a frequency field's voxels should have for :meth:`varying`: the support
        radius at the field's lowest scale, 1.5 times, so that the support of kernels filtered by
        footprints up to about a kernel's width stays within it (beyond, a sample falls back to
        the field's whole range: right, slower)."""
        return 1.5 * self._model.radius / float(lowest_scale)

    def __repr__(self) -> str:
        return (f"GaborNoise(frequency={self.frequency:g}, bandwidth={self.bandwidth:g}, "
                f"orientation={self.orientation:g}, isotropy={self.isotropy:g}, impulses={self.impulses}, "
                f"seed={self.seed}, process={self.process!r}" + (", phase='zero')" if self.phase == "zero" else ")"))

    # -- evaluation ----------------------------------------------------------------------
    def uv(self, uv, jacobians=None, footprints=None, threads=None, return_variance=False):
        """2D noise at texture coordinates.

        Parameters
        ----------
        uv : (n, 2) float array
        jacobians : (n, 2, 2) float array, optional
            ``J[i] = d(tangent frame) / d(uv)`` at each sample (row r, column c: ∂t_r/∂u_c).
            With it the kernel is pre-distorted — envelope metric JᵀJ, frequency Jᵀf, impulse
            density following |det J| — so the pattern keeps its feature size and orientation
            on the surface. Without it: plain 2D noise in uv. A singular Jacobian (no surface
            under the sample) gives 0; a non-finite one, one of |det J| or squared norm from
            1e300 on, or one that puts the sample 1e12 periods or more from the origin
            (max |uv| · frequency · 2^((k+1)/2) for 2^k ≤ |det J| < 2^(k+1): the finer density
            level's periods) gives NaN for that sample.
        footprints : (n, 2, 2) float array, optional
            ``d(uv) / d(pixel)``: column c is the uv step of one pixel along screen axis c.
            Each kernel is then filtered exactly by the footprint's Gaussian pixel filter.
            A non-finite footprint falls back to the unfiltered kernel.
        threads : int, optional
            Worker threads (default: all cores). Results do not depend on it.
        return_variance : bool, default False
            Also return the surviving variance fraction per sample.

        Returns
        -------
        values : (n,) float32, or (values, variance) with ``return_variance``.
        """
        uv = V.as_samples("uv", uv, (2,))
        n = uv.shape[0]
        jac = None if jacobians is None else V.as_samples("jacobians", jacobians, (2, 2), n)
        fp = None if footprints is None else V.as_samples("footprints", footprints, (2, 2), n)
        values, var = self._model.uv(uv, jac, fp, V.threads(threads), bool(return_variance))
        return (values, var) if return_variance else values

    def solid(self, points, footprints=None, threads=None, return_variance=False):
        """3D (solid) noise at points: the texture is carved out of a block.

        Parameters
        ----------
        points : (n, 3) float array
        footprints : (n, 3, 2) float array, optional
            ``d(point) / d(pixel)``: the two screen-axis steps on the surface. The filter is
            the pixel's Gaussian spread over the plane they span (exact for rank-2 footprints).
        threads, return_variance : as in :meth:`uv`.
        """
        pts = V.as_samples("points", points, (3,))
        fp = None if footprints is None else V.as_samples("footprints", footprints, (3, 2), pts.shape[0])
        values, var = self._model.solid(pts, fp, V.threads(threads), bool(return_variance))
        return (values, var) if return_variance else values

    def surface(self, points, normals, directions=None, footprints=None, threads=None, return_variance=False):
        """Surface noise: 2D Gabor kernels in each tangent plane, from a 3D impulse process.

        Needs no parameterisation, so it has no seams. The kernel at a point uses the 3D
        offset for its envelope and a frequency vector in the tangent plane: along the
        direction field rotated by ``orientation`` (with the isotropy spread), or uniformly
        random when ``directions`` is None (then ``isotropy`` must be 1).

        Parameters
        ----------
        points : (n, 3) float array
        normals : (n, 3) float array, nonzero (normalised here)
        directions : (n, 3) float array, optional
            A direction field; only its tangential part is used, which must be nonzero.
        footprints : (n, 3, 2) float array, optional — as in :meth:`solid`.
        threads, return_variance : as in :meth:`uv`.
        """
        pts = V.as_samples("points", points, (3,))
        n = pts.shape[0]
        nrm = V.as_samples("normals", normals, (3,), n)
        dirs = None if directions is None else V.as_samples("directions", directions, (3,), n)
        if dirs is None and self.isotropy < 1.0:
            raise ValueError(
                f"surface noise with isotropy {self.isotropy:g} < 1 needs directions (n, 3): a direction "
                "field to orient the kernels; pass isotropy=1 for isotropic noise without one")
        fp = None if footprints is None else V.as_samples("footprints", footprints, (3, 2), n)
        values, var = self._model.surface(pts, nrm, dirs, fp, V.threads(threads), bool(return_variance))
        _check_frames(values, nrm, dirs)
        return (values, var) if return_variance else values

    def varying(self, points, normals=None, directions=None, footprints=None, *, field=None, direction_field=None,
                isotropy_field=None, bandwidth_field=None, threads=None, return_variance=False):
        """Noise whose frequency is scaled by a field, taken at each impulse: every kernel is a
        rigid Gabor kernel of frequency ``F0 · s(xᵢ)`` and width ``a · s(xᵢ)`` (the bandwidth in
        octaves kept), so the local spectrum follows the field without a chirp, and the impulse
        density follows s³ so that the noise keeps unit variance. Surface noise with
        `normals` (and `directions` for anisotropic kernels), solid noise without.

        Parameters
        ----------
        points, normals, directions, footprints : as in :meth:`surface` (normals None: solid).
        field : noisepaint.paramfields.VoxelGrid, optional
            The frequency multiplier s (> 0) in 3D, read trilinearly where each impulse lies
            (:meth:`noisepaint.paramfields.ScalarField.voxels` splats a surface field); its
            `reach` should be :meth:`field_reach` of its lowest scale (samples whose kernels
            reach farther fall back to the field's whole range: right, slower). None: 1
            everywhere.
        direction_field : noisepaint.paramfields.DirectionVoxels, optional
            Surface noise: the direction field taken where each impulse lies instead of
            `directions` at the samples (``DirectionVoxels.of(field, reach)`` splats a
            DirectionField); each kernel turns its direction into the sample's tangent plane,
            weighted by the squared length of what remains of it there.
        isotropy_field : noisepaint.paramfields.VoxelGrid, optional
            The isotropy (in [0, 1]) where each impulse lies, replacing the noise's own: 0
            kernels along the direction, 1 every orientation. Its `reach` as `field`'s. Surface
            noise needs directions or `direction_field` for it (isotropic kernels without a
            direction are isotropic already); solid noise spreads around its axis.
        bandwidth_field : noisepaint.paramfields.VoxelGrid, optional
            The bandwidth in octaves (in (0, 8]) where each impulse lies, replacing the noise's
            own: the kernel keeps its frequency ``F0 · s(xᵢ)`` and takes the width that
            bandwidth gives, ``a · s(xᵢ) · c(b(xᵢ)) / c(b₀)`` with ``c(b) = (2ᵇ − 1) / (2ᵇ + 1)``,
            and the impulse density follows the width. On `field`'s voxels when both are given
            (same origin, spacing and shape); its `reach` as `field`'s, at the smallest width.
        threads, return_variance : as in :meth:`uv`. The surviving variance is that of the
            kernel at the sample's own scale.

        Samples where the field is 1 within a kernel's reach (every kernel that reaches them at
        scale 1) are the plain noise and take :meth:`surface` / :meth:`solid`'s fast path; the
        others the varying path (each kernel filtered with its own lobe, summed in float lanes):
        5 to 10 times the cost of :meth:`surface` at the constant frequency on coherent samples
        (texels, pixels) under a frequency or bandwidth ramp, 3 to 6 times that of the same noise
        evaluated at each sample's own frequency or bandwidth, 26 to 60 times on scattered ones;
        isotropy and direction fields alone 1.0 to 2.1 times on coherent samples (13 to 19 on
        scattered ones)
        (benchmarks/bench_gabor.py).
        """
        from ..paramfields import DirectionVoxels, VoxelGrid

        pts = V.as_samples("points", points, (3,))
        n = pts.shape[0]
        nrm = None if normals is None else V.as_samples("normals", normals, (3,), n)
        dirs = None if directions is None else V.as_samples("directions", directions, (3,), n)
        if nrm is None and (dirs is not None or direction_field is not None):
            raise ValueError("directions need normals (surface noise); solid noise takes neither")
        if direction_field is not None:
            if not isinstance(direction_field, DirectionVoxels):
                raise ValueError(f"direction_field must be a noisepaint.paramfields.DirectionVoxels, got "
                                 f"{type(direction_field).__name__}")
            if dirs is not None:
                raise ValueError("give directions (at the samples) or direction_field (at the impulses), not both")
        iso = isotropy_field
        if iso is not None:
            if not isinstance(iso, VoxelGrid):
                raise ValueError(f"isotropy_field must be a noisepaint.paramfields.VoxelGrid, got {type(iso).__name__}")
            if iso.lo < 0.0 or iso.hi > 1.0:
                raise ValueError(f"isotropy_field must lie in [0, 1], its voxels span {iso.lo:g}..{iso.hi:g}")
            if nrm is not None and dirs is None and direction_field is None:
                raise ValueError("an isotropy field on surface noise needs directions (n, 3) or direction_field: "
                                 "kernels without a direction are isotropic already")
        ratio = None
        if bandwidth_field is not None:
            field, ratio = self._width_and_ratio(field, bandwidth_field)
        if field is None:
            reach = 0.0 if iso is None else iso.reach
            field = VoxelGrid((0.0, 0.0, 0.0), 1.0, np.ones((1, 1, 1)), reach=reach)
        if nrm is not None and dirs is None and direction_field is None and self.isotropy < 1.0 and iso is None:
            raise ValueError(
                f"surface noise with isotropy {self.isotropy:g} < 1 needs directions (n, 3): a direction "
                "field to orient the kernels; pass isotropy=1 for isotropic noise without one")
        fp = None if footprints is None else V.as_samples("footprints", footprints, (3, 2), n)
        if not isinstance(field, VoxelGrid):
            raise ValueError(f"field must be a noisepaint.paramfields.VoxelGrid, got {type(field).__name__}")
        if not field.lo > 0.0:
            raise ValueError(f"field (the frequency scale) must be > 0 everywhere, its voxels reach {field.lo:g}")
        if field.hi / field.lo > 2.0 ** 12:
            raise ValueError(f"the field spans {math.log2(field.hi / field.lo):.1f} octaves; at most 12 are supported")
        dv = direction_field
        grid = (field.values, field.low, field.high, field.origin, field.spacing, field.reach, field.lo, field.hi)
        iso_grid = (None, None, None, np.zeros(3), 1.0, 0.0) if iso is None else \
            (iso.values, iso.low, iso.high, iso.origin, iso.spacing, iso.reach)
        # where the field is 1 (and the isotropy the noise's) within a kernel's reach the noise is
        # the plain noise: the fast path's
        plain = self._model.varying_plain(pts, fp, *grid, *iso_grid, ratio) if dv is None and n else np.zeros(n, bool)
        rows = np.flatnonzero(~plain)
        values = np.empty(n, np.float32)
        var = np.empty(n, np.float32) if return_variance else None
        if len(rows) < n:
            take = (lambda a: None if a is None else np.ascontiguousarray(a[plain])) if len(rows) else (lambda a: a)
            out = self.surface(take(pts), take(nrm), take(dirs), take(fp), threads, True) if nrm is not None else \
                self.solid(take(pts), take(fp), threads, True)
            values[plain] = out[0]
            if return_variance:
                var[plain] = out[1]
        if len(rows):
            take = (lambda a: None if a is None else np.ascontiguousarray(a[rows])) if len(rows) < n else (lambda a: a)
            v, s = self._model.varying(take(pts), take(nrm), take(dirs), take(fp), *grid,
                                       None if dv is None else dv.values,
                                       np.zeros(3) if dv is None else dv.origin, 1.0 if dv is None else dv.spacing,
                                       False if dv is None else dv.lines, *iso_grid, ratio, V.threads(threads),
                                       bool(return_variance))
            values[rows] = v
            if return_variance:
                var[rows] = s
        if nrm is not None:
            _check_frames(values, nrm, dirs)
        return (values, var) if return_variance else values

    def _width_and_ratio(self, field, bandwidths):
        """A bandwidth field as varying.h takes it: the kernels' width scale (the frequency
        scale times c(b) / c(b0), on whose grids and bounds the impulses lie) and the ratio of
        each kernel's frequency to it, c(b0) / c(b), with its grids for the C++ call."""
        from ..paramfields import VoxelGrid

        if not isinstance(bandwidths, VoxelGrid):
            raise ValueError(f"bandwidth_field must be a noisepaint.paramfields.VoxelGrid, got "
                             f"{type(bandwidths).__name__}")
        if not (bandwidths.lo > 0.0 and bandwidths.hi <= 8.0):
            raise ValueError(f"bandwidth_field must lie in (0, 8] octaves, its voxels span "
                             f"{bandwidths.lo:g}..{bandwidths.hi:g}")
        if field is not None and (field.values.shape != bandwidths.values.shape or field.spacing != bandwidths.spacing
                                  or not np.array_equal(field.origin, bandwidths.origin)):
            raise ValueError("bandwidth_field must lie on field's voxels (the same origin, spacing and shape)")
        # kept on the bandwidth grid: a preview's passes and a bake's tiles ask again
        held = bandwidths.__dict__.setdefault("_composed", {})
        key = (id(field), float(np.float32(self.bandwidth)))
        if key in held and held[key][0] is field:
            return held[key][1]

        # the noise's own bandwidth as the float voxels hold it: where they equal it, width 1 exactly
        width = width_factor(bandwidths.values) / width_factor(np.float32(self.bandwidth))
        scale = width if field is None else field.values * width
        reach = bandwidths.reach if field is None else field.reach
        scale_grid = VoxelGrid(bandwidths.origin, bandwidths.spacing, scale, reach)
        r = VoxelGrid(bandwidths.origin, bandwidths.spacing, 1.0 / width, reach)
        out = scale_grid, (r.values, r.low, r.high, r.origin, r.spacing, r.reach, r.lo, r.hi)
        if len(held) >= 4:
            held.pop(next(iter(held)))
        held[key] = (field, out)
        return out


def width_factor(bandwidth):
    """A Gabor kernel's width over its frequency for a half-maximum bandwidth of b octaves, up to
    the constant sqrt(pi / ln 2): c(b) = (2^b - 1) / (2^b + 1) (kernel.h's a = F0 c(b) sqrt(pi /
    ln 2)). Ratios of it scale kernels whose bandwidth varies."""
    t = np.exp2(np.asarray(bandwidth, np.float64))
    return (t - 1.0) / (t + 1.0)


def _check_frames(values, normals, directions):
    """Surface noise gives NaN for degenerate frames: find them only then (NaN samples give NaN
    too) and say which."""
    if not np.isnan(values).any():
        return
    zero_n, first_n, bad_d, first_d = _core.degenerate_frames(normals, directions)
    if zero_n:
        raise ValueError(f"normals must be nonzero: {zero_n} zero-length normal(s), first at index {first_n}")
    if bad_d:
        raise ValueError(
            f"directions must have a tangential part: {bad_d} direction(s) are zero or parallel "
            f"to the normal, first at index {first_d}")


def _orientation(value):
    """Return (angle, unit 3-vector) from an angle or a 3-vector."""
    if isinstance(value, (numbers.Real, np.floating, np.integer)) and not isinstance(value, bool):
        angle = V.real("orientation", value)
        return angle, (math.cos(angle), math.sin(angle), 0.0)
    arr = np.asarray(value, dtype=object)
    if arr.shape != (3,):
        raise ValueError(f"orientation must be an angle in radians or a 3-vector, got {value!r}")
    try:
        vec = np.array([float(x) for x in arr])
    except (TypeError, ValueError):
        raise ValueError(f"orientation must be an angle in radians or a 3-vector, got {value!r}") from None
    norm = float(np.linalg.norm(vec))
    if not np.all(np.isfinite(vec)) or norm == 0.0:
        raise ValueError(f"orientation 3-vector must be finite and nonzero, got {value!r}")
    vec = vec / norm
    return math.atan2(vec[1], vec[0]) if (vec[0] or vec[1]) else 0.0, tuple(vec)
