"""Exact analytic filtering: against supersampled references under the same Gaussian filter."""
import numpy as np
import pytest

import noisepaint as nzp
from camera import PlaneCamera

SIGMA = 0.5  # the default pixel filter: N(0, 0.5^2 px^2) per screen axis


def _affine_reference(fn, centres, F, spp, rng):
    """Monte Carlo Gaussian filtering through an affine footprint F (d sample / d pixel):
    the exact answer the analytic filter must reproduce. Returns mean and its standard error."""
    n = len(centres)
    acc = np.zeros(n)
    acc2 = np.zeros(n)
    for _ in range(spp):
        xi = rng.normal(0.0, SIGMA, (n, 2))
        v = fn(centres + np.einsum("nij,nj->ni", F, xi)).astype(np.float64)
        acc += v
        acc2 += v * v
    mean = acc / spp
    stderr = np.sqrt(np.maximum(acc2 / spp - mean**2, 0.0) / spp)
    return mean, stderr


def _footprints(rng, n, dim, size, anisotropy):
    """Random footprints of a given size (largest singular value, in kernel periods) and ratio."""
    F = np.zeros((n, dim, 2))
    for i in range(n):
        q, _ = np.linalg.qr(rng.normal(size=(dim, 2)))
        r, _ = np.linalg.qr(rng.normal(size=(2, 2)))
        F[i] = q @ np.diag([size, size / anisotropy]) @ r
    return F


@pytest.mark.parametrize("anisotropy", [1.0, 20.0])
@pytest.mark.parametrize("isotropy", [0.0, 1.0])
@pytest.mark.parametrize("domain", ["uv", "solid", "surface"])
def test_filtered_equals_gaussian_supersampling_through_affine_footprints(domain, isotropy, anisotropy):
    """For an affine map the analytic filter is exact (up to the kernel's 1 % taper). With 2048
    samples the reference's own error is ~1-2 % of a unit std; the filtered value must sit
    within a few of those standard errors. The equal-area circle of earlier implementations
    misses by 23-46 % at 20:1."""
    rng = np.random.default_rng(int(anisotropy) * 10 + int(isotropy))
    F0 = 8.0
    noise = nzp.GaborNoise(frequency=F0, isotropy=isotropy)
    n = 300
    dim = 2 if domain.startswith("uv") else 3
    centres = rng.random((n, dim)) * 20
    # footprints from a tenth to a whole period: the range where filtering matters
    F = np.concatenate([_footprints(rng, n // 3, dim, s / F0, anisotropy) for s in (0.1, 0.3, 1.0)])
    normals = np.cross(F[:, :, 0], F[:, :, 1]) if dim == 3 else None
    dirs = None if isotropy == 1.0 or dim == 2 else F[:, :, 0] + 0.3 * F[:, :, 1]

    if domain == "uv":
        fn = noise.uv
        filt = noise.uv(centres, footprints=F)
    elif domain == "solid":
        fn = noise.solid
        filt = noise.solid(centres, footprints=F)
    else:
        def fn(p):
            return noise.surface(p, normals, dirs)
        filt = noise.surface(centres, normals, dirs, footprints=F)
    ref, stderr = _affine_reference(fn, centres, F, 2048, rng)
    err = filt - ref
    # errors in units of the reference's standard error, plus 1.5 % of a unit std for the taper
    assert np.sqrt(np.mean(err**2)) < 2.0 * np.sqrt(np.mean(stderr**2)) + 0.015
    assert np.abs(err).max() < 6.0 * stderr.max() + 0.05


@pytest.mark.parametrize("isotropy", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("domain", ["uv", "solid", "surface"])
def test_surviving_variance_matches_the_measured_variance(domain, isotropy):
    """Under one fixed footprint, the variance of filtered values over many points equals the
    predicted surviving fraction (random phases make it exact for the Gaussian part)."""
    rng = np.random.default_rng(3)
    n = 60000
    noise = nzp.GaborNoise(frequency=8.0, isotropy=isotropy)
    for fp in ([[0.03, 0.01], [0.0, 0.02]], [[0.08, 0.0], [0.0, 0.005]]):
        F2 = np.array(fp)
        if domain == "uv":
            F = np.tile(F2, (n, 1, 1))
            v, var = noise.uv(rng.random((n, 2)) * 200, footprints=F, return_variance=True)
        else:
            F = np.tile(np.vstack([F2, [0.0, 0.0]]), (n, 1, 1))  # in the z = const plane
            pts = np.c_[rng.random((n, 2)) * 200, np.full(n, 1.5)]
            if domain == "solid":
                v, var = noise.solid(pts, footprints=F, return_variance=True)
            else:
                normals = np.tile([0.0, 0.0, 1.0], (n, 1))
                dirs = None if isotropy == 1.0 else np.tile([1.0, 0.2, 0.0], (n, 1))
                v, var = noise.surface(pts, normals, dirs, footprints=F, return_variance=True)
        assert np.ptp(var) < 1e-5  # one footprint, one prediction
        assert 0.02 < var[0] < 0.98
        assert v.var() == pytest.approx(float(var[0]), rel=0.06)


def test_degenerate_footprints_fall_back_to_unfiltered():
    rng = np.random.default_rng(0)
    noise = nzp.GaborNoise(frequency=5.0, isotropy=0.5)
    pts = rng.random((200, 3)) * 4
    unf = noise.solid(pts)
    nan_fp = np.full((200, 3, 2), np.nan)
    np.testing.assert_array_equal(noise.solid(pts, footprints=nan_fp), unf)
    zero = noise.solid(pts, footprints=np.zeros((200, 3, 2)))
    np.testing.assert_array_equal(zero, unf)
    # rank-1 footprints (a pixel seen exactly edge-on) filter along one axis only: finite
    rank1 = np.zeros((200, 3, 2))
    rank1[:, 0, 0] = 0.05
    v, var = noise.solid(pts, footprints=rank1, return_variance=True)
    assert np.isfinite(v).all() and np.all((var > 0) & (var < 1))
    # huge footprints filter to the mean, with no variance left, and cost bounded work
    huge = np.tile([[50.0, 0.0], [0.0, 50.0], [0.0, 0.0]], (200, 1, 1))
    v, var = noise.solid(pts, footprints=huge, return_variance=True)
    assert np.abs(v).max() < 1e-3 and var.max() < 1e-6
    v = noise.uv(pts[:, :2], footprints=np.tile([[1e3, 0.0], [0.0, 1e-4]], (200, 1, 1)))
    assert np.isfinite(v).all()


@pytest.mark.parametrize("isotropy, orientation", [(0.0, 0.0), (0.0, 0.7), (0.5, 0.0), (0.5, 0.7), (1.0, 0.0)])
def test_degenerate_uv_footprints_fall_back_to_unfiltered(isotropy, orientation):
    """uv kernels without a Jacobian take their set-ups from vector lanes (aligned or isotropic, at
    any orientation), which fold the footprint checks into their results: a zero, NaN or infinite footprint, or one
    with a single such entry, must still give exactly the unfiltered value, and a sound one next
    to it its own."""
    rng = np.random.default_rng(1)
    noise = nzp.GaborNoise(frequency=5.0, isotropy=isotropy, orientation=orientation)
    uv = rng.random((300, 2)) * 4
    unf = noise.uv(uv)
    sound = np.array([[0.02, 0.005], [-0.004, 0.03]])
    for bad in (0.0, np.nan, np.inf):
        for entry in (None, (0, 0), (0, 1), (1, 0), (1, 1)):
            fp = np.tile(sound, (300, 1, 1))
            if entry is None:
                fp[::2] = bad
            else:
                fp[::2, entry[0], entry[1]] = bad
            if bad == 0.0 and entry is not None:
                continue  # one zero entry leaves a footprint that still filters
            v = noise.uv(uv, footprints=fp)
            np.testing.assert_array_equal(v[::2], unf[::2])
            filtered = noise.uv(uv[1::2], footprints=fp[1::2])
            np.testing.assert_array_equal(v[1::2], filtered)
            assert np.abs(filtered - unf[1::2]).max() > 1e-3


@pytest.fixture(scope="module")
def camera():
    cam = PlaneCamera(64, 48, fov_deg=50.0, height=1.0, pitch=0.2)  # the horizon is in view
    px, py = cam.pixels()
    points = cam.hit(px, py)
    return cam, points, cam.footprints(px, py), np.isfinite(points[:, 0])


@pytest.mark.parametrize("isotropy", [0.0, 1.0])
@pytest.mark.parametrize("domain", ["uv", "solid", "surface"])
def test_grazing_plane_filtered_is_close_to_supersampled(camera, domain, isotropy):
    """A pinhole camera over a plane, grazing towards the horizon: filtered 1-sample against a
    512-sample Gaussian-jittered reference of the unfiltered noise, RMS / reference std.
    Measured: filtered 0.09-0.11 (most of it the reference's own Monte Carlo noise, which falls
    to ~0.07 against 1024 samples; the rest the linearisation of the perspective map across the
    filter), 16 samples 0.43-0.61, unfiltered 1.4-2.2. Bounds: filtered < 0.15 and 5x better
    than unfiltered; 16 samples in between."""
    cam, points, F, hit = camera
    noise = nzp.GaborNoise(frequency=6.0, isotropy=isotropy)
    nz = np.array([0.0, 0.0, 1.0])

    def fn(p, footprints=None):
        p = np.nan_to_num(p)
        if domain == "uv":
            return noise.uv(p[:, :2], footprints=None if footprints is None else footprints[:, :2])
        if domain == "solid":
            return noise.solid(p, footprints=footprints)
        normals = np.tile(nz, (len(p), 1))
        dirs = None if isotropy == 1.0 else np.tile([1.0, 0.3, 0.0], (len(p), 1))
        return noise.surface(p, normals, dirs, footprints=footprints)

    ref = cam.reference(fn, 512)
    s16 = cam.reference(fn, 16, seed=99)
    filt = fn(points, np.nan_to_num(F))
    unf = fn(points)
    scale = ref[hit].std()

    def err(x):
        return np.sqrt(np.mean((x[hit] - ref[hit]) ** 2)) / scale

    assert err(filt) < 0.15
    assert err(unf) > 5 * err(filt)
    assert err(filt) < err(s16) < err(unf)


def test_filtering_through_a_distorted_uv_map_matches_supersampling():
    """uv noise with a Jacobian (pre-distorted kernel, two density levels) filtered by affine
    uv footprints equals Gaussian supersampling through the same footprints."""
    rng = np.random.default_rng(21)
    n = 300
    noise = nzp.GaborNoise(frequency=8.0, isotropy=0.4)
    J = np.tile([[1.8, 0.5], [-0.2, 0.7]], (n, 1, 1))  # |det J| = 1.36: between levels
    centres = rng.random((n, 2)) * 10
    F = np.concatenate([_footprints(rng, n // 3, 2, s / 8.0, 4.0) for s in (0.1, 0.3, 1.0)])

    def fn(uv):
        return noise.uv(uv, jacobians=J)

    filt = noise.uv(centres, jacobians=J, footprints=F)
    ref, stderr = _affine_reference(fn, centres, F, 2048, rng)
    err = filt - ref
    assert np.sqrt(np.mean(err**2)) < 2.0 * np.sqrt(np.mean(stderr**2)) + 0.015
    assert np.abs(err).max() < 6.0 * stderr.max() + 0.05
