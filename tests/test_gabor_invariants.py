"""Invariants: continuity across impulse-grid cells, seeds, determinism, precision."""
import math

import numpy as np
import pytest

import noisepaint as nzp

F0 = 8.0


def _line(start, direction, n, step):
    t = np.arange(n) * step
    return np.asarray(start, float)[None, :] + t[:, None] * np.asarray(direction, float)[None, :]


def _domains(noise, pts3):
    """Evaluate a (n, 3) point set in every domain (uv takes x, y)."""
    n = len(pts3)
    normals = np.tile([0.2, -0.3, 1.0], (n, 1))
    dirs = np.tile([1.0, 0.4, 0.0], (n, 1))
    jac = np.tile([[1.3, 0.4], [-0.2, 0.7]], (n, 1, 1))
    return {
        "uv": noise.uv(pts3[:, :2]),
        "uv+J": noise.uv(pts3[:, :2], jacobians=jac),
        "solid": noise.solid(pts3),
        "surface": noise.surface(pts3, normals, dirs if noise.isotropy < 1 else None),
    }


@pytest.mark.parametrize("isotropy", [0.0, 1.0])
@pytest.mark.parametrize("offset", [0.0, 1e6])
def test_continuous_across_cell_boundaries(isotropy, offset):
    """Fine steps along a line crossing many impulse cells: no jumps, and C1 (the window).

    A band-limited unit-variance field has |dN/dx| of order 2 pi F0 (measured maxima over these
    lines: 1.4-1.8x), so |delta| <= 5 * 2 pi F0 * step is a safe bound, while a kernel cut at 5 %
    (a single impulse popping in or out), or a coordinate quantised to float32 at 1e6, jumps by
    1e-2 or more (10x the bound). The second difference is bounded likewise by (2 pi F0 step)^2
    (measured maxima 3.4-4.6x; a kink in the window would add a term linear in the step).
    """
    noise = nzp.GaborNoise(frequency=F0, isotropy=isotropy, seed=3)
    step = 2e-5
    n = 40000
    pts = _line([offset + 0.123, offset - 0.456, offset + 0.789], [0.8, 0.5, 0.33], n, step)
    cells_crossed = n * step / noise._model.cell_3d
    assert cells_crossed > 4  # the line really crosses cell boundaries in every axis
    w = 2 * math.pi * F0
    for name, v in _domains(noise, pts).items():
        v = v.astype(np.float64)
        d1 = np.abs(np.diff(v))
        d2 = np.abs(np.diff(v, 2))
        assert d1.max() <= 5 * w * step, f"{name}: jump {d1.max():.2e} > {5 * w * step:.2e}"
        assert d2.max() <= 20 * (w * step) ** 2 + 2e-7, f"{name}: kink {d2.max():.2e}"
        assert v.std() > 0.2  # and it is not flat


@pytest.mark.parametrize("isotropy", [0.0, 1.0])
@pytest.mark.parametrize("frequency", [1.0, 4.0])
def test_surface_noise_is_continuous_along_a_curved_surface(isotropy, frequency):
    """Along a great circle of the unit sphere, with the normal turning with the point, surface
    noise changes smoothly. Isotropic surface noise projects uniform 3D directions onto the
    tangent plane; without the weight that fades kernels whose direction is nearly normal, such a
    kernel's direction swings round within a small turn of the normal: over these four seeds the
    steepest step was 8.5x (F0 = 1) and 20x (F0 = 4) the flat-case scale 2 pi F0 step, against
    1.7-2.6x with the weight (and for aligned noise). Bound: 5x, as on the plane."""
    n = 60000
    step = 1e-4
    ang = np.arange(n) * step
    axis_a, axis_b = np.array([0.6, 0.8, 0.0]), np.array([0.0, 0.0, 1.0])
    pts = np.cos(ang)[:, None] * axis_a + np.sin(ang)[:, None] * axis_b
    tangent = -np.sin(ang)[:, None] * axis_a + np.cos(ang)[:, None] * axis_b
    dirs = tangent + 0.3 * np.cross(pts, tangent)
    w = 2 * math.pi * frequency
    for seed in range(4):
        noise = nzp.GaborNoise(frequency=frequency, isotropy=isotropy, seed=seed)
        v = noise.surface(pts, pts, None if isotropy == 1 else dirs).astype(np.float64)
        d1 = np.abs(np.diff(v))
        assert d1.max() <= 5 * w * step, f"seed {seed}: step {d1.max() / (w * step):.1f} x 2 pi F0 step"
        assert v.std() > 0.3


def test_uv_jacobian_levels_blend_continuously():
    """The impulse density follows |det J| through levels 4^k; sweeping the Jacobian's scale
    across level boundaries changes the value smoothly."""
    noise = nzp.GaborNoise(frequency=F0, isotropy=0.3, seed=1)
    uv = np.tile([[0.31, 0.77]], (6000, 1))
    scale = np.exp(np.linspace(np.log(0.3), np.log(5.0), 6000))  # crosses det J = 1/4, 1, 4, 16
    jac = scale[:, None, None] * np.array([[1.0, 0.2], [0.1, 0.9]])[None]
    v = noise.uv(uv, jacobians=jac).astype(float)
    # the value changes with the kernel's scale at rate ~ 2 pi F0 |u| per unit log-scale
    dlog = np.diff(np.log(scale))[0]
    assert np.abs(np.diff(v)).max() < 8 * 2 * math.pi * F0 * scale.max() * np.abs(uv[0]).max() * dlog


def test_same_seed_same_field_other_seed_other_field():
    pts = np.random.default_rng(0).random((20000, 3)) * 20
    for iso in (0.0, 1.0):
        a = _domains(nzp.GaborNoise(seed=11, isotropy=iso), pts)
        b = _domains(nzp.GaborNoise(seed=11, isotropy=iso), pts)
        c = _domains(nzp.GaborNoise(seed=12, isotropy=iso), pts)
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
            r = np.corrcoef(a[name], c[name])[0, 1]
            assert abs(r) < 0.05, f"{name}: seeds 11 and 12 correlate ({r:.3f})"


def test_bit_identical_for_any_threads_batch_and_order():
    rng = np.random.default_rng(5)
    # a coherent block (exercises the cell cache) followed by random points
    g = (np.stack(np.meshgrid(np.arange(60), np.arange(60)), -1).reshape(-1, 2) + 0.5) / 60.0
    pts = np.vstack([np.c_[g, np.full(len(g), 0.3)], rng.random((6000, 3)) * 10])
    n = len(pts)
    fp = rng.normal(0, 0.02, (n, 3, 2))
    normals = rng.normal(size=(n, 3))
    dirs = np.cross(normals, rng.normal(size=(n, 3)))
    jac = np.tile(np.eye(2), (n, 1, 1)) + rng.normal(0, 0.2, (n, 2, 2))
    noise = nzp.GaborNoise(isotropy=0.6, frequency=6.0)
    iso = nzp.GaborNoise(isotropy=1.0, frequency=6.0)
    calls = {
        "uv": lambda idx, t: noise.uv(pts[idx, :2], jacobians=jac[idx], footprints=fp[idx, :2], threads=t),
        # without Jacobian: set-ups eight at a time in vector lanes, as for solid and surface
        "uv plain": lambda idx, t: iso.uv(pts[idx, :2], footprints=fp[idx, :2], threads=t),
        "solid": lambda idx, t: noise.solid(pts[idx], footprints=fp[idx], threads=t),
        "surface": lambda idx, t: iso.surface(pts[idx], normals[idx], footprints=fp[idx], threads=t),
        "surface framed": lambda idx, t: noise.surface(pts[idx], normals[idx], dirs[idx], footprints=fp[idx],
                                                       threads=t),
    }
    perm = rng.permutation(n)
    for name, fn in calls.items():
        ref = fn(np.arange(n), 1)
        np.testing.assert_array_equal(fn(np.arange(n), 2), ref, err_msg=name)
        np.testing.assert_array_equal(fn(np.arange(n), 7), ref, err_msg=name)
        np.testing.assert_array_equal(fn(perm, 2), ref[perm], err_msg=name)
        half = np.concatenate([fn(np.arange(0, 1001), 1), fn(np.arange(1001, n), 2)])
        np.testing.assert_array_equal(half, ref, err_msg=name)


def test_the_benchmarks_scaling_probe_does_the_same_work_on_any_threads():
    """bench_gabor sets each row's 2-thread ratio beside _verify.scaling_probe's: its samples must
    be the same work whatever the threads (values depend on the sample alone, and differ)."""
    from noisepaint import _verify

    one = _verify.scaling_probe(5000, 1)
    assert one.shape == (5000,) and np.isfinite(one).all() and np.ptp(one) > 0
    np.testing.assert_array_equal(_verify.scaling_probe(5000, 2), one)
    np.testing.assert_array_equal(_verify.scaling_probe(3000, 3), one[:3000])


def test_a_run_of_samples_equals_its_samples_one_by_one():
    # Within a call each sample's set-up is staged before the previous one's sum (filtered
    # solid: computed with seven others in vector lanes), and memo hits skip comparing what a
    # run keeps constant; a one-sample call does neither. Samples
    # in pairs sharing a footprint (memo hits) and normals turning from sample to sample (set-ups
    # shared but for the normal), with the surviving variance, which that sharing recomputes.
    rng = np.random.default_rng(21)
    n = 120
    pts = rng.random((n, 3)) * 3
    fp = np.repeat(rng.normal(0, 0.03, (n // 2, 3, 2)), 2, axis=0)
    normals = np.c_[0.3 * np.sin(np.arange(n) * 0.1), 0.2 * np.cos(np.arange(n) * 0.07), np.ones(n)]
    dirs = np.tile([1.0, 0.3, 0.0], (n, 1))
    pts[7] = np.nan  # a non-finite sample inside the run
    # footprints the fast set-ups decline, between ones they take: zero (unfiltered), huge
    # (filtered to the mean, or a shrunk filter), and a repeat of the footprint before them
    fp[20] = 0.0
    fp[30:32] = 50.0 * np.eye(3, 2)
    fp[41] = 2.0 * np.eye(3, 2)
    fp[42] = fp[29]
    aligned = nzp.GaborNoise(isotropy=0.0, frequency=6.0)
    iso = nzp.GaborNoise(isotropy=1.0, frequency=6.0)
    turned = nzp.GaborNoise(isotropy=0.5, frequency=6.0, orientation=0.7)
    calls = {
        "uv": lambda s: iso.uv(pts[s, :2], footprints=fp[s, :2], return_variance=True, threads=1),
        "uv turned": lambda s: turned.uv(pts[s, :2], footprints=fp[s, :2], return_variance=True, threads=1),
        "solid": lambda s: aligned.solid(pts[s], footprints=fp[s], return_variance=True, threads=1),
        "solid isotropic": lambda s: iso.solid(pts[s], footprints=fp[s], return_variance=True, threads=1),
        "surface aligned": lambda s: aligned.surface(pts[s], normals[s], dirs[s], footprints=fp[s],
                                                     return_variance=True, threads=1),
        "surface turned": lambda s: turned.surface(pts[s], normals[s], dirs[s], footprints=fp[s],
                                                   return_variance=True, threads=1),
        "surface isotropic": lambda s: iso.surface(pts[s], normals[s], footprints=fp[s], return_variance=True,
                                                   threads=1),
    }
    for name, fn in calls.items():
        values, var = fn(slice(None))
        ones = [fn(slice(i, i + 1)) for i in range(n)]
        np.testing.assert_array_equal(values, np.concatenate([o[0] for o in ones]), err_msg=name)
        np.testing.assert_array_equal(var, np.concatenate([o[1] for o in ones]), err_msg=name)
        assert np.isnan(values[7]) and np.isfinite(np.delete(values, 7)).all(), name


def test_values_do_not_depend_on_what_was_evaluated_before():
    # Each worker keeps its scratch (gathered impulses, cell cache, set-up and frame memos)
    # from call to call, and noises of other parameters may run in between: each call's
    # values must be those of that noise alone. Two noises whose fields differ, alternated
    # on the same samples (a plane with one normal and one direction, so every memo repeats).
    rng = np.random.default_rng(9)
    pts = np.c_[rng.random((3000, 2)) * 4, np.zeros(3000)]
    n = len(pts)
    normals, dirs = np.tile([0.0, 0.0, 1.0], (n, 1)), np.tile([1.0, 0.0, 0.0], (n, 1))
    fp = np.tile([[0.01, 0.0], [0.0, 0.01], [0.0, 0.0]], (n, 1, 1))
    a = nzp.GaborNoise(frequency=F0, orientation=0.0, isotropy=0.0)
    b = nzp.GaborNoise(frequency=F0, orientation=1.2, isotropy=0.0)
    for name, fn in {
        "uv": lambda nz: nz.uv(pts[:, :2], threads=1),
        "solid": lambda nz: nz.solid(pts, footprints=fp, threads=1),
        "surface": lambda nz: nz.surface(pts, normals, dirs, threads=1),
        "surface filtered": lambda nz: nz.surface(pts, normals, dirs, footprints=fp, threads=1),
    }.items():
        first_a, first_b = fn(a), fn(b)
        assert np.abs(first_a - first_b).max() > 1.0, f"{name}: the two noises should differ"
        np.testing.assert_array_equal(fn(a), first_a, err_msg=f"{name}: a after b")
        np.testing.assert_array_equal(fn(b), first_b, err_msg=f"{name}: b after a")


def test_large_coordinates_keep_statistics():
    rng = np.random.default_rng(2)
    noise = nzp.GaborNoise(frequency=F0, isotropy=1.0)
    for offset in (1e3, 1e6):
        pts = offset + rng.random((40000, 3)) * 50
        for name, v in _domains(noise, pts).items():
            assert abs(v.std() - 1.0) < 0.05, f"{name} at {offset:g}: std {v.std():.3f}"
