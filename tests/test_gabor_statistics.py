"""Measured statistics against the analytic ones: variance, amplitude distribution, spectra."""

import numpy as np
import pytest
from scipy.ndimage import uniform_filter

import noisepaint as nzp
from noisepaint import _verify, analysis

RNG = np.random.default_rng(123)
N = 150_000
PTS = RNG.random((N, 3)) * 300.0  # far larger than a kernel: nearly independent samples


def _evaluate(domain, noise, pts=PTS):
    n = len(pts)
    if domain == "uv":
        return noise.uv(pts[:, :2])
    if domain == "uv+J":  # a sheared, stretched map with |det J| between density levels
        jac = np.tile([[1.7, 0.6], [-0.3, 0.9]], (n, 1, 1))
        return noise.uv(pts[:, :2], jacobians=jac)
    if domain == "solid":
        return noise.solid(pts)
    # every orientation of tangent plane; a fixed seed, so that the samples do not depend on
    # which tests ran before in this process (they did, and a bound was met or not by chance)
    rng = np.random.default_rng(7)
    normals = rng.normal(size=(n, 3))
    if noise.isotropy == 1.0:
        return noise.surface(pts, normals)
    return noise.surface(pts, normals, rng.normal(size=(n, 3)))


DOMAINS = ["uv", "uv+J", "solid", "surface"]


@pytest.mark.parametrize("process", ["stratified", "poisson"])
@pytest.mark.parametrize("isotropy", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("domain", DOMAINS)
def test_unit_variance_zero_mean(domain, isotropy, process):
    """The analytic normalisation (window included) gives variance 1. The standard error of a
    standard deviation from 150k nearly independent samples is ~0.2 %; 3 % leaves room only for
    genuine normalisation mistakes (e.g. ignoring the window costs > 3 %)."""
    noise = nzp.GaborNoise(frequency=6.0, isotropy=isotropy, process=process, seed=4)
    v = _evaluate(domain, noise)
    assert abs(v.std() - 1.0) < 0.03, f"std {v.std():.4f}"
    assert abs(v.mean()) < 0.02


@pytest.mark.parametrize("domain", DOMAINS)
def test_amplitude_distribution_is_gaussian_at_the_default_impulses(domain):
    """At the default impulses (24 in 2D, 16 in 3D) the distribution is at least as close to a
    normal as the paper's process at 64 (measured on 1M samples: |skew| < 0.01, |excess
    kurtosis| 0.05-0.08, KS 0.002-0.003, against 0.12-0.18 and 0.003-0.005 for the reference).
    With 2 impulses it is not: the thresholds bite."""
    for isotropy in (0.0, 1.0):
        st = analysis.amplitude_stats(_evaluate(domain, nzp.GaborNoise(isotropy=isotropy)))
        assert abs(st["skewness"]) < 0.03
        assert abs(st["excess_kurtosis"]) < 0.12
        assert st["ks"] < 0.004
    few = analysis.amplitude_stats(_evaluate(domain, nzp.GaborNoise(isotropy=1.0, impulses=2)))
    assert abs(few["excess_kurtosis"]) > 0.12 or few["ks"] > 0.004


def test_reference_baseline_is_less_gaussian_than_the_default():
    uv = PTS[:, :2]
    ref = analysis.amplitude_stats(_verify.lagae2009(uv, 8.0, 1.0, 0.0, True, 64.0, 0, None))
    ours = analysis.amplitude_stats(nzp.GaborNoise(isotropy=1.0).uv(uv))
    assert ours["ks"] <= ref["ks"] and abs(ours["excess_kurtosis"]) <= abs(ref["excess_kurtosis"])


# -- spectra -------------------------------------------------------------------------------

SPACING = 1.0 / 64.0  # Nyquist 32 cycles/unit: the lobes at 8 +- 5 sigma are well inside
TILE = 128


def _tiles(fn, k=32):
    """k tiles of TILE^2 samples, far apart: independent periodograms for Bartlett's estimate."""
    ys, xs = np.mgrid[0:TILE, 0:TILE] * SPACING
    out = []
    for t in range(k):
        pts = np.c_[xs.ravel() + 37.3 * t, ys.ravel() + 11.1 * t]
        out.append(fn(pts).reshape(TILE, TILE))
    return np.array(out)


def _spectrum_corr(tiles, freq, bw, ori, iso):
    fx, fy, S = analysis.power_spectrum(tiles, SPACING)
    Sa = analysis.gabor_spectrum(fx, fy, freq, bw, ori, iso)
    # 3x3 smoothing averages 9 bins: with 32 tiles each bin's relative error 1/sqrt(32 * 9) ~ 6 %
    c = np.corrcoef(uniform_filter(S, 3).ravel(), uniform_filter(Sa, 3).ravel())[0, 1]
    df = fx[1] - fx[0]
    return c, S.sum() * df * df


@pytest.mark.parametrize("isotropy, orientation", [(0.0, 0.5), (1.0, 0.0), (0.5, 0.3)])
def test_uv_spectrum_matches_the_analytic_gabor_spectrum(isotropy, orientation):
    """Measured correlation 0.997-0.998. A spectrum 10 % off in frequency correlates 0.94, one
    at 1.3 octaves instead of 1 about 0.98-0.99, one rotated by 0.1 rad 0.94 (anisotropic):
    0.993 separates them."""
    noise = nzp.GaborNoise(frequency=8.0, bandwidth=1.0, orientation=orientation, isotropy=isotropy)
    tiles = _tiles(noise.uv)
    corr, power = _spectrum_corr(tiles, 8.0, 1.0, orientation, isotropy)
    assert corr > 0.993
    assert power == pytest.approx(1.0, abs=0.05)
    wrong, _ = _spectrum_corr(tiles, 8.8, 1.0, orientation, isotropy)
    assert wrong < 0.97


def test_surface_noise_on_a_plane_has_the_2d_spectrum():
    """Surface noise on a tilted plane, sampled in the plane's own frame: the 2D Gabor spectrum
    (anisotropic along the projected direction field, and isotropic)."""
    n = np.array([0.3, -0.2, 0.93])
    n /= np.linalg.norm(n)
    t = np.cross(n, [0.0, 0.0, 1.0])
    t /= np.linalg.norm(t)
    b = np.cross(n, t)
    for isotropy in (0.0, 1.0):
        noise = nzp.GaborNoise(frequency=8.0, orientation=0.4, isotropy=isotropy)

        def on_plane(p2):
            pts = 5.0 * n + p2[:, :1] * t + p2[:, 1:] * b
            normals = np.tile(n, (len(pts), 1))
            dirs = None if isotropy == 1.0 else np.tile(t + 0.5 * n, (len(pts), 1))
            return noise.surface(pts, normals, dirs)

        corr, power = _spectrum_corr(_tiles(on_plane), 8.0, 1.0, 0.4, isotropy)
        assert corr > 0.993
        assert power == pytest.approx(1.0, abs=0.05)


def test_solid_slice_leaks_low_frequencies_surface_noise_does_not():
    """Slice-projection theorem: a plane through isotropic 3D noise sees the projection of the
    spectral shell, a disk, so ~14 % of the power falls below F0/2 (1 octave); surface noise
    keeps the 2D ring (0.4 %). Both measured fractions match the analytic predictions."""
    F = 8.0
    noise = nzp.GaborNoise(frequency=F, isotropy=1.0)
    nz = np.array([0.0, 0.0, 1.0])

    def sliced(p2):
        return noise.solid(np.c_[p2, np.full(len(p2), 2.5)])

    def surf(p2):
        return noise.surface(np.c_[p2, np.full(len(p2), 2.5)], np.tile(nz, (len(p2), 1)))

    def below(tiles):
        fx, fy, S = analysis.power_spectrum(tiles, SPACING)
        FX, FY = np.meshgrid(fx, fy)
        return S[np.hypot(FX, FY) < F / 2].sum() / S.sum()

    solid_frac, surf_frac = below(_tiles(sliced)), below(_tiles(surf))
    pred3 = analysis.ring_energy_below(F, 1.0, F / 2, dim=3)
    pred2 = analysis.ring_energy_below(F, 1.0, F / 2, dim=2)
    assert pred3 > 0.12 and pred2 < 0.01
    assert solid_frac == pytest.approx(pred3, abs=0.025)
    assert surf_frac == pytest.approx(pred2, abs=0.01)


def test_uv_compensation_gives_the_surface_spectrum_through_a_distorted_map():
    """uv noise with a constant Jacobian J, sampled on a grid of surface (tangent-frame)
    coordinates x = J u, has the plain 2D spectrum in x: the pre-distortion undoes the map.
    Without the Jacobian the pattern is distorted and the spectrum does not match."""
    J = np.array([[2.2, 0.7], [-0.4, 0.6]])  # stretched 4:1 and sheared; det 1.6
    Jinv = np.linalg.inv(J)
    noise = nzp.GaborNoise(frequency=8.0, orientation=0.3, isotropy=0.0)

    def compensated(x):
        return noise.uv(x @ Jinv.T, jacobians=np.tile(J, (len(x), 1, 1)))

    def plain(x):
        return noise.uv(x @ Jinv.T)

    corr, power = _spectrum_corr(_tiles(compensated), 8.0, 1.0, 0.3, 0.0)
    assert corr > 0.993
    assert power == pytest.approx(1.0, abs=0.05)
    bad, _ = _spectrum_corr(_tiles(plain), 8.0, 1.0, 0.3, 0.0)
    assert bad < 0.5
