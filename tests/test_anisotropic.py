"""Anisotropic noise (Goldberg et al. 2008): its oriented sub-bands give the asked-for spectrum,
compensated for a uv Jacobian and filtered anisotropically, all through per-sample weights."""
import numpy as np
import pytest

from noisepaint import analysis
from noisepaint.noise.anisotropic import AnisotropicNoise

F0 = 1 / 32  # cycles per pixel


def _spectrum(fn, tiles=6, size=256):
    """The averaged periodogram of `fn` on tiles of size² points a pixel apart (Hann-windowed)."""
    y, x = np.mgrid[0:size, 0:size].astype(float)
    t = np.array([fn(np.c_[x.ravel() + 0.5 + 5000.0 * k, y.ravel() + 0.5]).reshape(size, size) for k in range(tiles)],
                 float)
    hann = np.outer(np.hanning(size), np.hanning(size))
    fx, fy, S = analysis.power_spectrum((t - t.mean(axis=(1, 2), keepdims=True)) * hann / np.sqrt((hann ** 2).mean()))
    return fx, fy, S, t


def _lobe(fx, fy, S):
    """(angle mod pi from the spectrum's second moments, the frequency where its density peaks)."""
    FX, FY = np.meshgrid(fx, fy)
    angle = 0.5 * np.arctan2(2 * (S * FX * FY).sum(), (S * FX ** 2).sum() - (S * FY ** 2).sum())
    edges = np.arange(0.5, len(fx) // 2) * (fx[1] - fx[0])
    centres, ring = analysis.radial_profile(S, fx, fy, edges)
    return np.mod(angle, np.pi), float(centres[np.argmax(ring)])


def _centroid(fx, fy, S):
    FX, FY = np.meshgrid(fx, fy)
    return float((S * np.hypot(FX, FY)).sum() / S.sum())


@pytest.mark.parametrize("orientation", [0.0, 0.6, 1.2])
def test_the_lobe_follows_the_orientation(orientation):
    """The lobe's angle within 3 degrees; its spectral centroid within 20 % of Gabor noise's of
    the same parameters (measured 9-14 % above it: sub-bands an octave apart, each two wide)."""
    from noisepaint import GaborNoise

    noise = AnisotropicNoise(frequency=F0, orientation=orientation)
    fx, fy, S, t = _spectrum(noise.uv)
    angle, _ = _lobe(fx, fy, S)
    err = abs((angle - orientation + np.pi / 2) % np.pi - np.pi / 2)
    assert err < np.radians(3), (angle, orientation)
    gabor = _centroid(*_spectrum(GaborNoise(frequency=F0, orientation=orientation).uv)[:3])
    assert abs(_centroid(fx, fy, S) / gabor - 1) < 0.2
    st = analysis.amplitude_stats(t)
    assert st["ks"] < 0.01 and abs(t.std() - 1) < 0.1


def test_a_uv_jacobian_is_compensated_per_sample():
    """uv = J x on the surface: with the Jacobians, the noise seen in surface coordinates x has
    the spectrum it has without distortion (its lobe's angle and centroid, measured alike);
    without them, the atlas's stretch shows (measured: the centroid 1.7 % off compensated,
    twice as high without)."""
    J = np.array([[2.0, 0.0], [0.6, 1.0]])
    noise = AnisotropicNoise(frequency=F0, orientation=0.3)
    plain = _spectrum(noise.uv, tiles=4)[:3]
    to_surface = np.linalg.inv(J)  # the Jacobian uv noise takes: d(surface)/d(uv)
    comp = _spectrum(lambda x: noise.uv(x @ J.T, jacobians=np.broadcast_to(to_surface, (len(x), 2, 2))),
                     tiles=4)[:3]
    raw = _spectrum(lambda x: noise.uv(x @ J.T), tiles=4)[:3]
    turn = lambda a: abs((a - 0.3 + np.pi / 2) % np.pi - np.pi / 2)  # noqa: E731
    assert turn(_lobe(*comp)[0]) < np.radians(4) and turn(_lobe(*plain)[0]) < np.radians(4)
    assert abs(_centroid(*comp) / _centroid(*plain) - 1) < 0.1
    assert abs(_centroid(*raw) / _centroid(*plain) - 1) > 0.3


def test_a_long_footprint_removes_the_sub_bands_across_it():
    """A footprint 4 periods long along x and tiny along y: an isotropic noise keeps the
    sub-bands along y only; its variance is the surviving variance it reports."""
    noise = AnisotropicNoise(frequency=F0, isotropy=1.0)
    F = np.zeros((1, 2, 2))
    F[0, 0, 0], F[0, 1, 1] = 4.0 / F0, 1e-3
    uv = np.random.default_rng(0).random((40_000, 2)) * 4000
    v, s = noise.uv(uv, footprints=np.broadcast_to(F, (len(uv), 2, 2)), return_variance=True)
    assert 0.05 < s[0] < 0.6 and np.allclose(s, s[0])
    assert abs(v.var() / s[0] - 1) < 0.1
    fx, fy, S, _ = _spectrum(lambda x: noise.uv(x, footprints=np.broadcast_to(F, (len(x), 2, 2))), tiles=3)
    FX, FY = np.meshgrid(fx, fy)
    assert (S * FY ** 2).sum() > 5 * (S * FX ** 2).sum()  # what is left varies along y


def test_bad_input():
    with pytest.raises(ValueError, match="frequency"):
        AnisotropicNoise(frequency=-1)
    with pytest.raises(ValueError, match="jacobians"):
        AnisotropicNoise().uv(np.zeros((3, 2)), jacobians=np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="no surface domain"):
        AnisotropicNoise().surface(np.zeros((3, 3)), np.zeros((3, 3)))
    assert np.isnan(AnisotropicNoise().uv(np.array([[np.nan, 0.0]]))[0])


def test_the_cpp_sum_is_the_numpy_one():
    """_core sums the sub-bands per sample (noisepaint/anisotropic.h): the values and surviving
    variances of AnisotropicNoise.uv_reference, with and without Jacobians (sheared, mirrored,
    spanning density octaves) and footprints, NaN where a uv is not finite."""
    rng = np.random.default_rng(7)
    a = AnisotropicNoise(frequency=6.0, orientation=0.4, isotropy=0.3, seed=2)
    n = 20_000
    uv = rng.uniform(-5, 5, (n, 2))
    uv[::997] = np.nan
    J = rng.normal(size=(n, 2, 2)) * 0.6 + np.eye(2) * np.exp(rng.uniform(-2, 2, (n, 1, 1)))
    F = rng.normal(size=(n, 2, 2)) * np.exp(rng.uniform(-7, -2, (n, 1, 1)))
    for args in ({}, {"jacobians": J}, {"footprints": F}, {"jacobians": J, "footprints": F}):
        v, s = a.uv(uv, return_variance=True, **args)
        r, rs = a.uv_reference(uv, return_variance=True, **args)
        assert np.array_equal(np.isnan(v), np.isnan(r)) and np.isnan(v[::997]).all()
        assert np.allclose(v, r, atol=1e-5, equal_nan=True) and np.allclose(s, rs, atol=1e-6), list(args)
