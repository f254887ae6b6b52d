"""Triplanar projection: one plane where the normal is an axis, unit variance in the blend zones,
the stretched copies its blends mix, exact filtering per projection, bad input refused."""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import analysis, cli
from noisepaint.noise import triplanar
from noisepaint.samples import Samples

SPACING = 1.0 / 64.0
TILE = 128


def samples_on_plane(points, normal, footprints=None):
    n = np.tile(np.asarray(normal, np.float64) / np.linalg.norm(normal), (len(points), 1))
    return Samples(positions=np.asarray(points, np.float64), normals=n, footprints=footprints)


def test_a_plane_facing_an_axis_is_that_axis_projection():
    layers = nzp.Layers.single(frequency=6.0, isotropy=0.3, orientation=0.4, seed=3)
    rng = np.random.default_rng(0)
    pts = np.c_[rng.random((2000, 2)) * 3.0, np.full(2000, 0.7)]
    got = layers.evaluate(samples_on_plane(pts, (0, 0, -1)), "triplanar", filtered=False)
    noise = layers.layers[0].noise()
    offset = np.asarray(triplanar._OFFSETS[2]) / noise.frequency
    want = noise.uv(np.ascontiguousarray(pts[:, :2] + offset))
    assert np.array_equal(got, want)
    # and the x-facing plane is another, independent pattern
    other = layers.evaluate(samples_on_plane(pts[:, [2, 0, 1]], (1, 0, 0)), "triplanar", filtered=False)
    assert abs(np.corrcoef(other, got)[0, 1]) < 0.1


def test_unit_variance_in_the_blend_zones_and_beside_them():
    """Independent projections blended by w have variance Σ w² before the division by its root:
    the output keeps unit variance where the projections mix (the max weight below 0.6) as where
    one plane shows (above 0.95). 40,000 samples on the unit sphere at 8 cycles per unit: each zone
    holds a few hundred independent features, so the sd's standard error is about 3 %; measured
    0.97 and 1.01."""
    rng = np.random.default_rng(1)
    n = rng.normal(size=(40_000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    layers = nzp.Layers.single(frequency=8.0, isotropy=1.0, seed=5)
    v = layers.evaluate(Samples(positions=n, normals=n), "triplanar", filtered=False)
    w = triplanar.weights(n, triplanar.DEFAULT_SHARPNESS).max(axis=1)
    blend, single = w < 0.6, w > 0.95
    assert blend.sum() > 4000 and single.sum() > 4000
    for zone in (blend, single):
        assert abs(v[zone].std() - 1.0) < 0.05 and abs(v[zone].mean()) < 0.05


def _tangent_tiles(fn, s_axis, t_axis, k=24):
    ys, xs = np.mgrid[0:TILE, 0:TILE] * SPACING
    out = []
    for j in range(k):
        p = (xs.ravel() + 37.3 * j)[:, None] * s_axis + (ys.ravel() + 11.1 * j)[:, None] * t_axis
        out.append(fn(p).reshape(TILE, TILE))
    return np.array(out)


def test_a_blend_zone_mixes_copies_stretched_across_the_tilt():
    """On a plane at 45° between x and z both projections show, each seeing the plane
    foreshortened by cos 45° across the tilt: an isotropic ring at F0 on its plane lies on the
    surface at F0 along the plane's y and F0 cos 45° = 0.71 F0 across. Measured as the ratio of
    the power-weighted RMS frequency across the tilt to that along y: measured 0.72 for
    triplanar, 0.99 for surface noise, which lives in the tangent plane."""
    normal = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    s_axis, t_axis = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0), np.array([0.0, 1.0, 0.0])
    layers = nzp.Layers.single(frequency=8.0, isotropy=1.0, seed=2)

    def ratio(domain):
        def fn(p):
            return layers.evaluate(samples_on_plane(p, normal), domain, filtered=False)
        fx, fy, S = analysis.power_spectrum(_tangent_tiles(fn, s_axis, t_axis), SPACING)
        FX, FY = np.meshgrid(fx, fy)
        return np.sqrt((S * FX ** 2).sum() / (S * FY ** 2).sum())

    assert ratio("triplanar") == pytest.approx(np.cos(np.pi / 4), abs=0.05)
    assert ratio("surface") == pytest.approx(1.0, abs=0.06)


def test_filtered_triplanar_is_the_supersampled_mean():
    """On the 45° plane, a footprint spanning about a period: the filtered value against the mean
    of 400 point samples at Gaussian offsets (σ = half the footprint, the pixel filter). The
    difference is the point samples' Monte Carlo error (their sd / 20) and the taper's few per
    cent, far below the point samples' own spread."""
    normal = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    s_axis, t_axis = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0), np.array([0.0, 1.0, 0.0])
    rng = np.random.default_rng(4)
    m = 300
    pts = rng.random((m, 1)) * 5 * s_axis + rng.random((m, 1)) * 5 * t_axis
    fp = np.tile(np.stack([0.12 * s_axis, 0.05 * t_axis], axis=1), (m, 1, 1))  # (m, 3, 2)
    layers = nzp.Layers.single(frequency=8.0, isotropy=1.0, seed=9)
    filtered = layers.evaluate(samples_on_plane(pts, normal, fp), "triplanar")
    g = rng.standard_normal((400, 2)) * 0.5
    jitter = pts[None] + np.einsum("mij,kj->kmi", fp, g)
    point = layers.evaluate(samples_on_plane(jitter.reshape(-1, 3), normal), "triplanar", filtered=False)
    point = point.reshape(400, m)
    mean, spread = point.mean(axis=0), point.std(axis=0)
    err = np.sqrt(np.mean((filtered - mean) ** 2))
    assert err < 0.25 * np.sqrt(np.mean(spread ** 2))
    assert err < 0.1 and filtered.std() < 0.8  # filtering removed a good part of the variance


def test_bad_sharpness_and_samples_are_refused(tmp_path):
    layers = nzp.Layers.single(frequency=4.0)
    s = samples_on_plane(np.zeros((4, 3)), (0, 0, 1))
    for bad in (0.0, -1.0, float("nan"), 100.0):
        with pytest.raises(ValueError, match="sharpness"):
            layers.evaluate(s, "triplanar", filtered=False, sharpness=bad)
    with pytest.raises(ValueError, match="normals"):
        layers.evaluate(Samples(positions=np.zeros((4, 3))), "triplanar", filtered=False)
    out = tmp_path / "t.exr"
    assert cli.main(["bake", "sphere", "--domain", "triplanar", "--sharpness", "8", "--size", "64", "-o", str(out),
                     "-q"]) == 0
    assert out.stat().st_size > 0
    assert cli.main(["bake", "sphere", "--domain", "triplanar", "--sharpness", "0", "-o", str(tmp_path / "u.exr")]) == 2
    assert not (tmp_path / "u.exr").exists()
