"""Frequency fields taken at each impulse (GaborNoise.varying, Layers frequency fields).

Measured: the local spectrum's frequency along a ramp ×1 → ×4 on a plane and on a sphere,
continuity along the ramp and across a sharp step, unit variance on both sides of the step,
filtering against Gaussian supersampling, and the refusals.
"""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import paramfields
from noisepaint.data import bundled_mesh

F0 = 6.0
W = 12.0  # the plane ramp: s = 1 + 3 x / W on [0, W], x4 at x = W
UP, ALONG = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])


def ramp_scale(P):
    return 1.0 + 3.0 * np.clip(P[:, 0] / W, 0.0, 1.0)


def grid(function, lower, upper, spacing, value_range=None):
    """The field as voxels, reaching a kernel's support at scale 1 (the lowest used here)."""
    return paramfields.VoxelGrid.from_function(function, lower, upper, spacing,
                                               reach=nzp.GaborNoise(frequency=F0).field_reach(),
                                               value_range=value_range)


RAMP = grid(ramp_scale, (-1.0, -1.0, -0.5), (W + 1.0, 70.0, 0.5), 0.25)  # linear: exact at any spacing


def centroid(img, h):
    """The local frequency of aligned noise along the grid's first axis: the power-weighted mean
    of |f_x| of a Hann-windowed periodogram (a lobe's centre, finer than the bins)."""
    n = img.shape[0]
    w = np.hanning(n)
    spec = np.abs(np.fft.fft2((img - img.mean()) * np.outer(w, w))) ** 2
    f = np.fft.fftfreq(n, h)
    fx = np.abs(np.broadcast_to(f[None, :], spec.shape))
    return float((fx * spec).sum() / spec.sum())


def plane_patch(noise, cx, cy, size, field, n=64):
    u = (np.arange(n) - n / 2 + 0.5) * (size / n)
    X, Y = np.meshgrid(cx + u, cy + u)
    P = np.c_[X.ravel(), Y.ravel(), np.zeros(n * n)]
    v = noise.varying(P, np.tile(UP, (n * n, 1)), np.tile(ALONG, (n * n, 1)), field=field)
    return v.reshape(n, n), size / n


@pytest.mark.parametrize("kwargs, solid", [(dict(orientation=0.2), False), (dict(orientation=0.2, isotropy=0.5), False),
                                          (dict(isotropy=1.0), False), (dict(orientation=(1.0, 2.0, 3.0)), True)])
def test_a_field_of_ones_is_the_plain_noise(kwargs, solid):
    """At scale 1 everywhere only octave grid 0 — the plain noise's impulses — has weight, so the
    varying evaluation (each kernel filtered in the footprint's eigenbasis) must equal the plain
    one (filter.h's algebra through the fast path), unfiltered and filtered."""
    rng = np.random.default_rng(0)
    n = 1500
    P = rng.random((n, 3)) * 4
    normals = None if solid else rng.normal(size=(n, 3))
    dirs = None if solid or kwargs.get("isotropy") == 1.0 else np.cross(normals, rng.normal(size=(n, 3)))
    F = rng.normal(size=(n, 3, 2)) * np.exp(rng.uniform(np.log(1e-3), np.log(0.5), n))[:, None, None]
    ones = grid(lambda Q: np.ones(len(Q)), (-1.0, -1.0, -1.0), (5.0, 5.0, 5.0), 1.0)
    noise = nzp.GaborNoise(frequency=5.0, **kwargs)
    for fp in (None, F):
        plain = noise.solid(P, footprints=fp, return_variance=True) if solid else \
            noise.surface(P, normals, dirs, footprints=fp, return_variance=True)
        varying = noise.varying(P, normals, dirs, fp, field=ones, return_variance=True)
        assert np.abs(plain[0] - varying[0]).max() < 1e-5 and np.abs(plain[1] - varying[1]).max() < 1e-5


def test_a_constant_direction_taken_at_the_impulses_is_the_plain_noise():
    """Each kernel builds its frame from the direction where its impulse lies; a constant field
    gives every kernel the sample's frame, so the noise is the plain noise along it."""
    rng = np.random.default_rng(1)
    n = 1500
    P = np.c_[rng.random((n, 2)) * 4, np.full(n, 0.3)]
    normals = np.tile(UP, (n, 1))
    d = np.array([1.0, 0.5, 0.0]) / np.sqrt(1.25)
    along = paramfields.DirectionVoxels.from_function(lambda Q: np.tile(d, (len(Q), 1)), (-1, -1, -1), (5, 5, 2), 0.5)
    F = rng.normal(size=(n, 3, 2)) * np.exp(rng.uniform(np.log(1e-3), np.log(0.5), n))[:, None, None]
    F[:, 2, :] = 0.0
    for kwargs in (dict(orientation=0.2), dict(orientation=0.2, isotropy=0.5)):
        noise = nzp.GaborNoise(frequency=5.0, **kwargs)
        for fp in (None, F):
            plain = noise.surface(P, normals, np.tile(d, (n, 1)), footprints=fp)
            assert np.abs(plain - noise.varying(P, normals, None, fp, direction_field=along)).max() < 1e-5
    with pytest.raises(ValueError, match="not both"):
        noise.varying(P, normals, np.tile(d, (n, 1)), direction_field=along)


def test_a_constant_field_scales_the_frequency_and_keeps_unit_variance():
    rng = np.random.default_rng(0)
    P = np.c_[rng.random((8_000, 2)) * 40, np.zeros(8_000)]
    for s in (0.5, 2.5):
        field = grid(lambda Q: np.full(len(Q), s), (-1.0, -1.0, -1.0), (41.0, 41.0, 1.0), 1.0)
        values, found = [], []
        for seed in range(3):
            noise = nzp.GaborNoise(frequency=F0, seed=seed)
            v = noise.varying(P, np.tile(UP, (len(P), 1)), np.tile(ALONG, (len(P), 1)), field=field)
            values.append(v.var())
            found.append(centroid(*plane_patch(noise, 20.0, 10.0 + 7 * seed, 10 / (F0 * s), field)))
        assert abs(np.mean(found) / (F0 * s) - 1) < 0.1, (s, found)
        assert abs(np.mean(values) - 1.0) < 0.06, (s, values)


def test_between_octave_grids_the_amplitudes_stay_gaussian():
    """A scale between two octave grids: the coarser grid alone up to a quarter of the octave,
    then the blend (varying.h). The sparsest mix, halfway (its kernels 2^0.5 times smaller than
    the coarser grid's density is made for), keeps unit variance and a distribution as close to
    a normal as the paper's Poisson process of 64 (measured on 150k solid samples: excess
    kurtosis +0.13, KS 0.0044, against +0.05 to +0.24 and 0.004 to 0.010 for the process); a
    blend that left the coarser grid alone over most of the octave (from 0.375) measured +0.21."""
    from noisepaint import analysis

    rng = np.random.default_rng(1)
    P = rng.random((60_000, 3)) * 40.0
    for isotropy in (0.0, 1.0):
        noise = nzp.GaborNoise(frequency=8.0, isotropy=isotropy)
        s = 2.0 ** 0.55
        # two voxels apart by a hair: a field of one value would be read without its voxels
        values = np.full((2, 2, 2), s)
        values[0, 0, 0] *= 1.0 + 1e-7
        field = paramfields.VoxelGrid((-1.0, -1.0, -1.0), 50.0, values, reach=noise.field_reach(s))
        v = noise.varying(P, field=field)
        st = analysis.amplitude_stats(v)
        assert abs(v.std() - 1.0) < 0.02 and abs(v.mean()) < 0.02
        assert abs(st["skewness"]) < 0.05
        assert st["excess_kurtosis"] < 0.19 and st["ks"] < 0.008, (isotropy, st)


def test_the_local_frequency_follows_a_ramp_on_a_plane():
    """Patches of ten local periods along the ramp: the measured frequency within 10 % of
    F0 s(x) everywhere (averaged over three realisations)."""
    for cx in (1.0, 4.0, 7.0, 10.0, 11.5):
        s = 1.0 + 3.0 * cx / W
        found = np.mean([centroid(*plane_patch(nzp.GaborNoise(frequency=F0, seed=k), cx, 15.0 * k + 5.0,
                                               10 / (F0 * s), RAMP, n=48)) for k in range(3)])
        assert abs(found / (F0 * s) - 1.0) < 0.1, (cx, found, F0 * s)


def test_the_local_frequency_follows_a_ramp_on_a_sphere():
    """A per-vertex field x1 at the sphere's bottom to x4 at its top; tangent patches of ten
    periods at several heights, mapped onto the surface, through Layers with the field."""
    sphere = nzp.load_surface(bundled_mesh("sphere"))
    field = paramfields.from_function(sphere, lambda p: 2.5 + 1.5 * p[:, 2], "frequency")
    axis = nzp.fields.from_axis(sphere, (0.0, 0.0, 1.0))
    f0 = 24.0
    n = 48
    for z in (-0.6, 0.0, 0.6):
        s = 2.5 + 1.5 * z
        size = 10 / (f0 * s)
        p = np.array([np.sqrt(1 - z * z), 0.0, z])
        t = np.array([-z, 0.0, np.sqrt(1 - z * z)])  # the field's direction there (towards the pole)
        b = np.cross(p, t)
        u = (np.arange(n) - n / 2 + 0.5) * (size / n)
        grid = p + u[None, :, None] * t + u[:, None, None] * b
        samples = nzp.samples.closest_points(sphere, grid.reshape(-1, 3), axis)
        found = []
        for seed in range(3):
            layers = nzp.Layers.single(frequency=f0, seed=seed).with_field(0, "frequency", field).bind(sphere)
            img = layers.evaluate(samples, "surface", filtered=False).reshape(n, n)
            found.append(centroid(img, size / n))
        centre = n * n // 2 + n // 2
        assert abs(field.at(samples.face[centre:centre + 1], samples.barycentrics[centre:centre + 1])[0] - s) < 0.05
        assert abs(np.mean(found) / (f0 * s) - 1) < 0.1, (z, found, f0 * s)


def _bernstein(v):
    """A line's largest step over its largest value: Bernstein's inequality bounds it by 2 pi f_max
    times the spacing for a band-limited signal, whatever its amplitude; a seam makes it large."""
    return float(np.abs(np.diff(v)).max() / np.abs(v).max())


def test_the_noise_is_continuous_along_a_ramp():
    """Along a dense line up the ramp the steps between neighbours, for the line's amplitude,
    stay below 1.5 times those of plain noise at the ramp's top frequency (0.84-1.2 measured over
    three seeds): band-limited, no seam where octave grids hand over."""
    x = np.linspace(2.0, 3.0, 10_001)  # s 1.5 .. 1.75; then 2 .. 2.25, through s = 2 (grid 1 alone)
    for seed in (3, 4):
        for y0, x0 in ((0.3, 0.0), (1.3, 2.0)):
            P = np.c_[x + x0, np.full_like(x, y0), np.zeros_like(x)]
            noise = nzp.GaborNoise(frequency=F0, seed=seed)
            normals, dirs = np.tile(UP, (len(x), 1)), np.tile(ALONG, (len(x), 1))
            top = nzp.GaborNoise(frequency=F0 * ramp_scale(P).max(), seed=seed).surface(P, normals, dirs)
            got = _bernstein(noise.varying(P, normals, dirs, field=RAMP))
            assert got < 1.5 * _bernstein(top), (seed, x0, got, _bernstein(top))


def step_scale(P, width=0.05):
    """x1 below x = 0, x2 above, a smoothstep of `width` between: far narrower than a kernel."""
    t = np.clip(P[:, 0] / width + 0.5, 0.0, 1.0)
    return 1.0 + t * t * (3 - 2 * t)


def test_a_sharp_step_is_continuous_with_unit_variance_on_both_sides():
    field = grid(step_scale, (-3.5, -0.5, -0.5), (3.5, 10.5, 0.5), 0.02)
    x = np.linspace(-0.5, 0.5, 10_001)
    P = np.c_[x, np.full_like(x, 5.0), np.zeros_like(x)]
    normals = np.tile(UP, (len(x), 1))
    noise = nzp.GaborNoise(frequency=F0, isotropy=1.0, seed=4)
    top = nzp.GaborNoise(frequency=2 * F0, isotropy=1.0, seed=4).surface(P, normals)
    assert _bernstein(noise.varying(P, normals, field=field)) < 1.5 * _bernstein(top)
    rng = np.random.default_rng(1)
    regions = {"below": (-3.0, -0.5), "step": (-0.15, 0.15), "above": (0.5, 3.0)}
    for name, (a, b) in regions.items():
        Q = np.c_[rng.uniform(a, b, 8_000), rng.uniform(0, 10, 8_000), np.zeros(8_000)]
        variances = [nzp.GaborNoise(frequency=F0, isotropy=1.0, seed=10 + k).varying(
            Q, np.tile(UP, (len(Q), 1)), field=field).var() for k in range(6)]
        assert abs(np.mean(variances) - 1.0) < 0.05, (name, variances)


def test_filtered_varying_noise_equals_gaussian_supersampling():
    """Each kernel is rigid and filtered with its own lobe: through affine footprints the
    filtered value is the Gaussian average of point samples (as for constant frequencies)."""
    rng = np.random.default_rng(5)
    n, spp, sigma = 60, 400, 0.5
    P = np.c_[rng.uniform(0, W, n), rng.uniform(0, 10, n), np.zeros(n)]
    size = np.repeat([0.1, 0.3, 1.0], n // 3) / (F0 * ramp_scale(P))
    F = np.zeros((n, 3, 2))
    F[:, 0, 0], F[:, 1, 1] = size, size * 0.5
    noise = nzp.GaborNoise(frequency=F0, isotropy=0.3, seed=6)
    N, D = np.tile(UP, (n, 1)), np.tile(ALONG, (n, 1))
    filt = noise.varying(P, N, D, F, field=RAMP)
    acc, acc2 = np.zeros(n), np.zeros(n)
    for _ in range(spp):
        Q = P + np.einsum("nij,nj->ni", F, rng.normal(0.0, sigma, (n, 2)))
        v = noise.varying(Q, N, D, field=RAMP).astype(np.float64)
        acc += v
        acc2 += v * v
    ref = acc / spp
    stderr = np.sqrt(np.maximum(acc2 / spp - ref ** 2, 0.0) / spp)
    err = filt - ref
    assert np.sqrt(np.mean(err ** 2)) < 2.0 * np.sqrt(np.mean(stderr ** 2)) + 0.015
    assert np.abs(err).max() < 6.0 * stderr.max() + 0.05


def test_frequency_fields_through_layers_bake_and_files(tmp_path):
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    field = paramfields.from_function(plane, lambda p: 1.0 + 3.0 * (p[:, 0] + 4.0) / 8.0, "frequency")
    stack = nzp.Layers.single(frequency=0.5, isotropy=1.0, seed=2).with_field(0, "frequency", field)
    baked = nzp.bake(plane, stack, size=48)
    back = nzp.Layers.load(stack.save(tmp_path / "ramp.json"))
    again = nzp.bake(plane, back, size=48)
    assert np.array_equal(baked.value, again.value) and baked.value.std() > 0.3
    tex = nzp.samples.texels(plane, 48, 48)
    direct = stack.bind(plane).evaluate(tex.samples, "surface")
    assert np.abs(baked.value.ravel()[tex.index] - direct).max() < 1e-6
    with pytest.raises(ValueError, match=r"frequency field, which surface and solid noise take; the uv domain"):
        nzp.bake(plane, stack, size=16, domain="uv")


def test_a_field_of_ones_through_layers_is_the_plain_stack():
    """A frequency field of ones changes nothing, for every layer of a mixed stack, whether the
    samples carry directions or not: isotropic surface layers take no direction in either path
    (their kernels are projected 3D directions), aligned ones the samples'."""
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    stack = nzp.Layers((nzp.Layer(0.6, isotropy=1.0, seed=1), nzp.Layer(1.1, isotropy=0.0, seed=2)))
    field = nzp.fields.from_axis(plane, (1.0, 0.2, 0.0))
    tex = nzp.samples.texels(plane, 40, 40, field=field)
    plain = stack.evaluate(tex.samples, "surface")
    ones = paramfields.constant(plane, 1.0, "frequency")
    for k in range(2):
        varied = stack.with_field(k, "frequency", ones).bind(plane).evaluate(tex.samples, "surface")
        assert np.abs(varied - plain).max() < 1e-5, f"layer {k}"
    # the isotropic layer alone does not depend on the direction field at all
    other = nzp.samples.texels(plane, 40, 40, field=nzp.fields.from_axis(plane, (0.0, 1.0, 0.3)))
    iso = nzp.Layers((stack.layers[0],))
    assert np.array_equal(iso.evaluate(tex.samples, "surface"), iso.evaluate(other.samples, "surface"))


def test_samples_where_the_field_is_one_take_the_fast_path():
    """A bump of x2 on a plane of ones: samples farther than a kernel's reach from it are the
    plain noise, which varying() evaluates by the fast path; the whole result equals the varying
    evaluation of every sample, unfiltered and filtered, values and variance."""
    rng = np.random.default_rng(3)
    n = 6000
    P = np.c_[rng.random((n, 2)) * 8.0, np.zeros(n)]
    N = np.tile(UP, (n, 1))
    noise = nzp.GaborNoise(frequency=F0, isotropy=1.0)
    bump = paramfields.VoxelGrid.from_function(
        lambda q: 1.0 + np.where(np.sum((q[:, :2] - 2.0) ** 2, axis=1) < 1.0, 1.0, 0.0), (-1, -1, -1), (9, 9, 1), 0.1,
        reach=noise.field_reach())
    for F in (None, rng.normal(size=(n, 3, 2)) * 0.01):
        plain = noise._model.varying_plain(P, F, bump.values, bump.low, bump.high, bump.origin, bump.spacing,
                                           bump.reach, bump.lo, bump.hi, *_iso_args(None))
        assert 0.3 < plain.mean() < 0.95  # most of the plane is far from the bump
        far = np.linalg.norm(P[:, :2] - 2.0, axis=1) > 1.0 + 2 * noise.field_reach() + 0.5
        assert plain[far].all() and not plain[np.linalg.norm(P[:, :2] - 2.0, axis=1) < 1.0].any()
        routed = noise.varying(P, N, None, F, field=bump, return_variance=True)
        grid_args = (bump.values, bump.low, bump.high, bump.origin, bump.spacing, bump.reach, bump.lo, bump.hi)
        direct = noise._model.varying(P, N, None, F, *grid_args, None, np.zeros(3), 1.0, False, *_iso_args(None),
                                      None, True)
        assert np.abs(routed[0] - direct[0]).max() < 1e-5 and np.abs(routed[1] - direct[1]).max() < 1e-5


def _concentration(img):
    """How aligned the spectrum is: |sum P(f) e^{2i theta(f)}| / sum P(f) of a Hann-windowed
    periodogram (1: a single lobe, 0: every orientation alike)."""
    n = img.shape[0]
    w = np.hanning(n)
    spec = np.abs(np.fft.fft2((img - img.mean()) * np.outer(w, w))) ** 2
    f = np.fft.fftfreq(n)
    theta = np.arctan2(*np.meshgrid(f, f)[::-1])
    return float(np.abs((spec * np.exp(2j * theta)).sum()) / spec.sum())


def _band_patches(cx, u):
    """Four square patches of a band at x = cx, up the plane: samples at cx + u, cy + u for
    cy = 2, 5, 8, 11, with the plane's normal and the x axis as direction."""
    for cy in (2.0, 5.0, 8.0, 11.0):
        X, Y = np.meshgrid(cx + u, cy + u)
        m = X.size
        yield np.c_[X.ravel(), Y.ravel(), np.zeros(m)], np.tile(UP, (m, 1)), np.tile(ALONG, (m, 1))


def _across_bands(noise, plains, **fields):
    """Along y = 6 across three bands (steps at x = 4 and 8): the positions, the samples, the
    varying noise under `fields`, and the largest of the plain noises' (one per band) steps for
    their amplitude along the same line (_bernstein), the continuity bound."""
    x = np.linspace(1.0, 11.0, 4001)
    P = np.c_[x, np.full_like(x, 6.0), np.zeros_like(x)]
    up, along = np.tile(UP, (len(x), 1)), np.tile(ALONG, (len(x), 1))
    v = noise.varying(P, up, along, **fields)
    return x, P, v, max(_bernstein(p.surface(P, up, along)) for p in plains)


def test_an_isotropy_field_spreads_the_kernels_where_their_impulses_lie():
    """Isotropy 0 | 0.5 | 1 in three bands across a plane: on each band the spectrum's alignment
    is that of plain noise of that isotropy (the same impulses, each spread by the field where it
    lies), and falls from band to band; across the steps the noise stays continuous (no jump
    larger than the plain noise's largest step along the same line)."""
    bands = lambda Q: np.select([Q[:, 0] < 4.0, Q[:, 0] < 8.0], [0.0, 0.5], 1.0)
    n, size = 64, 2.0
    u = (np.arange(n) - n / 2 + 0.5) * (size / n)
    found = {}
    for seed in range(2):
        noise = nzp.GaborNoise(frequency=F0, orientation=0.3, seed=seed)
        iso = grid(bands, (-1.0, -1.0, -0.5), (13.0, 13.0, 0.5), 0.05)
        for cx, level in ((2.0, 0.0), (6.0, 0.5), (10.0, 1.0)):
            plain = nzp.GaborNoise(frequency=F0, orientation=0.3, seed=seed, isotropy=level)
            for P, up, along in _band_patches(cx, u):
                got = _concentration(noise.varying(P, up, along, isotropy_field=iso).reshape(n, n))
                want = _concentration(plain.surface(P, up, along).reshape(n, n))
                assert abs(got - want) < 1e-3, (cx, cy, got, want)
                found.setdefault(level, []).append(got)
    means = [np.mean(found[level]) for level in (0.0, 0.5, 1.0)]
    assert means[0] > 0.8 and means[0] - means[1] > 0.2 and means[1] - means[2] > 0.3, means
    noise = nzp.GaborNoise(frequency=F0, orientation=0.3)
    x, P, v, bound = _across_bands(noise, [nzp.GaborNoise(frequency=F0, orientation=0.3, isotropy=a)
                                           for a in (0.0, 0.5, 1.0)],
                                   isotropy_field=grid(bands, (-1.0, -1.0, -0.5), (13.0, 13.0, 0.5), 0.05))
    assert _bernstein(v) < 1.5 * bound
    up, along = np.tile(UP, (len(x), 1)), np.tile(ALONG, (len(x), 1))
    near_step = np.abs(x - 4.0) < 0.3  # kernels from both sides: neither band's noise
    zero = nzp.GaborNoise(frequency=F0, orientation=0.3).surface(P, up, along)
    half = nzp.GaborNoise(frequency=F0, orientation=0.3, isotropy=0.5).surface(P, up, along)
    assert np.abs(v - zero)[near_step].max() > 0.05 and np.abs(v - half)[near_step].max() > 0.05


def test_an_isotropy_field_through_layers_and_its_plain_samples():
    """A layer's isotropy field (per vertex, as a layers file stores it) reaches the kernels;
    where it equals the layer's isotropy within a kernel's reach the samples take the plain
    path, and the stack's values there are the plain stack's."""
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    v = plane.vertices
    c = v.mean(axis=0)
    near = np.linalg.norm(v - c, axis=1) < 0.15 * plane.diagonal
    stack = nzp.Layers.single(3.0, isotropy=0.2).with_field(0, "isotropy", np.where(near, 1.0, 0.2))
    stack = stack.resolve(plane.diagonal).bind(plane)
    from noisepaint import fields

    s = nzp.samples.texels(plane, 192, 192, field=fields.from_axis(plane, (1.0, 0.0, 0.0))).samples
    _painted_only_near(plane, s, c, stack, nzp.Layers.single(3.0, isotropy=0.2))


def _painted_only_near(plane, s, c, stack, plain):
    """A stack with a field painted within 0.15 diagonals of c: beyond that and a kernel's reach
    its samples are the plain stack's (to float rounding), within 0.1 they differ."""
    painted = stack.evaluate(s, "surface")
    plain = plain.resolve(plane.diagonal).evaluate(s, "surface")
    d = np.linalg.norm(s.positions - c, axis=1)
    far = d > 0.15 * plane.diagonal + 3 * stack.layers[0].noise().field_reach()
    assert far.mean() > 0.1
    assert np.abs(painted - plain)[far].max() < 1e-5
    assert np.abs(painted - plain)[d < 0.1 * plane.diagonal].mean() > 0.3


def _lobe(img, h):
    """The spectral lobe of aligned noise along the grid's first axis: its centre and its spread,
    the power-weighted mean and standard deviation of |f_x| of a Hann-windowed periodogram."""
    n = img.shape[0]
    w = np.hanning(n)
    spec = np.abs(np.fft.fft2((img - img.mean()) * np.outer(w, w))) ** 2
    fx = np.abs(np.broadcast_to(np.fft.fftfreq(n, h)[None, :], spec.shape))
    centre = (fx * spec).sum() / spec.sum()
    return float(centre), float(np.sqrt((((fx - centre) ** 2) * spec).sum() / spec.sum()))


def test_a_bandwidth_field_widens_the_spectrum_where_its_impulses_lie():
    """Bandwidth 0.5 | 1 | 2 octaves in three bands across a plane: on each band the spectral lobe
    is centred on F0 (kernels keep their frequency) and spreads as plain noise of that bandwidth
    does (within 15 %, over 16 patches of 4 seeds: the narrowest lobe is near the window's
    resolution, one seed's estimate varies by about 12 %), wider from band to band (as
    c(b) = (2^b - 1) / (2^b + 1): 0.17, 0.33, 0.6), with unit variance within 5 %; across the
    steps the noise stays continuous."""
    bands = lambda Q: np.select([Q[:, 0] < 4.0, Q[:, 0] < 8.0], [0.5, 1.0], 2.0)
    c = lambda b: (2.0 ** b - 1.0) / (2.0 ** b + 1.0)
    n, size = 64, 2.0
    u = (np.arange(n) - n / 2 + 0.5) * (size / n)
    got, want, sd = {}, {}, {}
    for seed in range(4):
        noise = nzp.GaborNoise(frequency=F0, orientation=0.0, seed=seed)
        widths = paramfields.VoxelGrid.from_function(bands, (-1.0, -1.0, -0.5), (13.0, 13.0, 0.5), 0.05,
                                                     reach=noise.field_reach(c(0.5) / c(1.0)))
        for cx, level in ((2.0, 0.5), (6.0, 1.0), (10.0, 2.0)):
            plain = nzp.GaborNoise(frequency=F0, orientation=0.0, seed=seed, bandwidth=level)
            for P, up, along in _band_patches(cx, u):
                v = noise.varying(P, up, along, bandwidth_field=widths)
                got.setdefault(level, []).append(_lobe(v.reshape(n, n), size / n))
                want.setdefault(level, []).append(_lobe(plain.surface(P, up, along).reshape(n, n), size / n))
                sd.setdefault(level, []).append(v.std())
    spreads = []
    for level in (0.5, 1.0, 2.0):
        (centre, spread), (_, plain_spread) = np.mean(got[level], axis=0), np.mean(want[level], axis=0)
        assert abs(centre - F0) < 0.03 * F0, (level, centre)
        assert abs(spread / plain_spread - 1.0) < 0.15, (level, spread, plain_spread)
        assert abs(np.sqrt(np.mean(np.square(sd[level]))) - 1.0) < 0.05, (level, sd[level])
        spreads.append(spread)
    assert spreads[1] / spreads[0] > 1.5 and spreads[2] / spreads[1] > 1.4, spreads
    noise = nzp.GaborNoise(frequency=F0, orientation=0.0)
    widths = paramfields.VoxelGrid.from_function(bands, (-1.0, -1.0, -0.5), (13.0, 13.0, 0.5), 0.05,
                                                 reach=noise.field_reach(c(0.5) / c(1.0)))
    _, _, v, bound = _across_bands(noise, [nzp.GaborNoise(frequency=F0, orientation=0.0, bandwidth=b)
                                           for b in (0.5, 1.0, 2.0)], bandwidth_field=widths)
    assert _bernstein(v) < 1.5 * bound


def test_a_bandwidth_field_through_layers_and_its_plain_samples(tmp_path):
    """A layer's bandwidth field per vertex (saved and loaded with a layers file) reaches the
    kernels; where it is the layer's bandwidth within reach the samples are the plain stack's,
    elsewhere they differ; out-of-range bandwidths are refused naming the field."""
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    v = plane.vertices
    c = v.mean(axis=0)
    near = np.linalg.norm(v - c, axis=1) < 0.15 * plane.diagonal
    stack = nzp.Layers.single(3.0, isotropy=1.0).with_field(0, "bandwidth", np.where(near, 2.5, 1.0))
    stack.save(tmp_path / "bw.json")
    stack = nzp.Layers.load(tmp_path / "bw.json").resolve(plane.diagonal).bind(plane)
    _painted_only_near(plane, nzp.samples.texels(plane, 160, 160).samples, c, stack,
                       nzp.Layers.single(3.0, isotropy=1.0))
    with pytest.raises(ValueError, match=r"bandwidth must lie in \[0.25, 4\]"):
        nzp.Layers.single(3.0).with_field(0, "bandwidth", np.full(len(v), 6.0))
    noise = nzp.GaborNoise(frequency=F0, isotropy=1.0)
    with pytest.raises(ValueError, match="bandwidth_field must lie in \\(0, 8\\] octaves"):
        noise.varying(np.zeros((2, 3)), bandwidth_field=grid(lambda Q: np.full(len(Q), 9.0), (-1, -1, -1), (1, 1, 1), 0.5))
    with pytest.raises(ValueError, match="bandwidth_field must lie on field's voxels"):
        noise.varying(np.zeros((2, 3)), field=RAMP,
                      bandwidth_field=grid(lambda Q: np.ones(len(Q)), (-1, -1, -1), (1, 1, 1), 0.5))


def _readable(noise, P, N, D, F, field, dirs=None, iso=None, ratio=None):
    """gabor/varying.h's eval_varying in double: every impulse drawn and its fields read afresh."""
    from noisepaint import _verify
    from gabor_params import params_of

    return _verify.varying_reference(params_of(noise), P, N, D, F, *_grid_args(field), *_dir_args(dirs),
                                     *_iso_args(iso, ratio))


@pytest.mark.parametrize("kwargs, domain", [
    (dict(orientation=0.2), "surface"), (dict(orientation=0.2, isotropy=0.5), "surface"),
    (dict(isotropy=1.0), "surface"), (dict(orientation=(1.0, 2.0, 3.0)), "solid"),
    (dict(orientation=(1.0, 2.0, 3.0), isotropy=0.4), "solid"), (dict(isotropy=0.3), "field"),
    (dict(phase="zero"), "lines"), (dict(isotropy=1.0, process="poisson"), "surface"),
    (dict(orientation=0.2), "surface+iso"), (dict(orientation=(1.0, 2.0, 3.0)), "solid+iso"),
    (dict(isotropy=0.3), "field+iso"), (dict(orientation=0.2), "surface+bw"), (dict(isotropy=1.0), "surface+bw"),
    (dict(orientation=(1.0, 2.0, 3.0), isotropy=0.4), "solid+bw"), (dict(isotropy=0.3), "field+iso+bw")])
def test_the_fast_varying_path_equals_the_readable_one(kwargs, domain):
    """varying_fast.h keeps each impulse's fields per cell, gathers the impulses of the
    cells near each sample and sums in float lanes: it must give eval_varying's values (double,
    every impulse afresh) to float rounding, on coherent rows (cells reused) and on the same
    samples shuffled on two threads (cells drawn anew: the same values, bit for bit),
    unfiltered and filtered, with the variance;
    "+iso": an isotropy field 0 -> 1 across the samples, taken at the impulses too; "+bw": a
    bandwidth field 0.5 -> 2 octaves (the kernels' widths and their frequencies' ratio)."""
    rng = np.random.default_rng(7)
    domain, *extras = domain.split("+")
    iso = grid(lambda Q: np.clip(Q[:, 1] / 20.0, 0.0, 1.0), (-1.0, -1.0, -0.5), (W + 1.0, 30.0, 0.5), 0.25) \
        if "iso" in extras else None
    n = 40
    u = np.arange(n) * (W / n)
    X, Y = np.meshgrid(u, u[:20] + 3.0)
    P = np.c_[X.ravel(), Y.ravel(), 0.05 * np.sin(X.ravel())]
    m = len(P)
    solid = domain == "solid"
    N = None if solid else np.tile(UP, (m, 1)) + 0.1 * rng.normal(size=(m, 3))
    dirs = None
    if domain in ("field", "lines"):
        dirs = paramfields.DirectionVoxels.from_function(
            lambda Q: np.c_[np.cos(0.3 * Q[:, 1]), np.sin(0.3 * Q[:, 1]), 0.1 * Q[:, 0]], (-1, -1, -1), (W + 1, 30, 1),
            0.25, lines=domain == "lines")
    D = None if solid or dirs is not None or kwargs.get("isotropy") == 1.0 else np.cross(N, rng.normal(size=(m, 3)))
    F = rng.normal(size=(m, 3, 2)) * np.exp(rng.uniform(np.log(1e-3), np.log(0.3), m))[:, None, None]
    noise = nzp.GaborNoise(frequency=F0, **kwargs)
    field, ratio = RAMP, None
    if "bw" in extras:
        bands = paramfields.VoxelGrid(RAMP.origin, RAMP.spacing, 0.5 + 1.5 * np.clip(
            (RAMP.origin[1] + RAMP.spacing * np.arange(RAMP.values.shape[1]))[None, :, None] / 20.0, 0.0, 1.0)
            * np.ones_like(RAMP.values), RAMP.reach)
        field, ratio = noise._width_and_ratio(RAMP, bands)
    order = rng.permutation(m)
    for fp in (None, F):
        want, want_var = _readable(noise, P, N, D, fp, field, dirs, iso, ratio)
        assert want.std() > 0.5  # the samples see the ramp, not a degenerate field
        got, got_var = noise._model.varying(P, N, D, fp, *_grid_args(field), *_dir_args(dirs), *_iso_args(iso, ratio),
                                            1, True)
        assert np.abs(got - want).max() < 2e-4 and np.abs(got_var - want_var).max() < 1e-5
        if iso is not None:  # the field is what is read: without it the values differ
            assert np.abs(_readable(noise, P, N, D, fp, field, dirs, None, ratio)[0] - want).max() > 0.1
        if ratio is not None:  # and the ratio, without which kernels keep their scale's frequency
            assert np.abs(_readable(noise, P, N, D, fp, field, dirs, iso)[0] - want).max() > 0.1
        rows = lambda a: None if a is None else a[order]
        shuffled = noise._model.varying(P[order], rows(N), rows(D), rows(fp), *_grid_args(field), *_dir_args(dirs),
                                        *_iso_args(iso, ratio), 2, False)[0]
        assert np.abs(shuffled - want[order]).max() < 2e-4
        # each sample's impulses are gathered for it alone: the same bits in any order, on any threads
        assert np.array_equal(shuffled, got[order])


@pytest.mark.parametrize("kwargs, domain", [(dict(orientation=0.2), "surface"), (dict(isotropy=1.0), "surface"),
                                            (dict(orientation=(1.0, 2.0, 3.0), isotropy=0.4), "solid")])
def test_texel_dense_samples_sum_their_sub_cubes_candidates_exactly(kwargs, domain):
    """Samples a sixteenth of a kernel radius apart with footprints of that size (texels) share
    their home cell's box, and each sums only the candidates of its sub-cube of that cell (the
    impulses whose support can reach it, varying_fast.h): the readable path's values, which sum
    every impulse, to float rounding; the same bits in any order, on two threads."""
    noise = nzp.GaborNoise(frequency=F0, **kwargs)
    h = noise.radius / 16.0
    u = np.arange(48) * h
    X, Y = np.meshgrid(u + 5.0, u + 3.0)
    P = np.c_[X.ravel(), Y.ravel(), 0.3 * h * np.sin(X.ravel() / noise.radius)]
    m = len(P)
    rng = np.random.default_rng(11)
    solid = domain == "solid"
    N = None if solid else np.tile(UP, (m, 1))
    D = None if solid or kwargs.get("isotropy") == 1.0 else np.tile(ALONG, (m, 1))
    F = np.zeros((m, 3, 2))
    F[:, 0, 0], F[:, 1, 1] = h * rng.uniform(0.7, 1.4, m), h * rng.uniform(0.7, 1.4, m)
    order = rng.permutation(m)
    for fp in (None, F):
        want, want_var = _readable(noise, P, N, D, fp, RAMP)
        got, got_var = noise._model.varying(P, N, D, fp, *_grid_args(RAMP), *_dir_args(None), *_iso_args(None), 1,
                                            True)
        assert want.std() > 0.5
        assert np.abs(got - want).max() < 2e-4 and np.abs(got_var - want_var).max() < 1e-5
        rows = lambda a: None if a is None else a[order]
        shuffled = noise._model.varying(P[order], rows(N), rows(D), rows(fp), *_grid_args(RAMP), *_dir_args(None),
                                        *_iso_args(None), 2, False)[0]
        assert np.array_equal(shuffled, got[order])


def test_varying_samples_are_visited_in_any_order_with_the_same_values():
    """The fast path visits samples cell by cell (sample_order.h): a non-finite sample among
    them gives NaN and changes no other sample's bits; a sample beyond 1e12 periods is refused."""
    noise = nzp.GaborNoise(frequency=F0, isotropy=1.0)
    rng = np.random.default_rng(3)
    P = np.c_[rng.uniform(0.0, W, (2000, 2)), rng.uniform(-0.5, 0.5, 2000)]
    N = np.tile(UP, (len(P), 1))
    want = noise.varying(P, N, field=RAMP, threads=2)
    assert np.isfinite(want).all() and want.std() > 0.5
    bad = P.copy()
    bad[[5, 700]] = np.nan
    bad[1500, 2] = np.inf
    got = noise.varying(bad, N, field=RAMP, threads=2)
    assert np.isnan(got[[5, 700, 1500]]).all()
    keep = np.ones(len(P), bool)
    keep[[5, 700, 1500]] = False
    assert np.array_equal(got[keep], want[keep])
    far = P.copy()
    far[11] = 1e15
    with pytest.raises(ValueError, match="1e12"):
        noise.varying(far, N, field=RAMP)


def _grid_args(field):
    return field.values, field.low, field.high, field.origin, field.spacing, field.reach, field.lo, field.hi


def _dir_args(dirs):
    return (None, np.zeros(3), 1.0, False) if dirs is None else (dirs.values, dirs.origin, dirs.spacing, dirs.lines)


def _iso_args(iso, ratio=None):
    """The isotropy field's arguments of the bindings, and the ratio field's (GaborNoise._width_and_ratio)."""
    return ((None, None, None, np.zeros(3), 1.0, 0.0) if iso is None else
            (iso.values, iso.low, iso.high, iso.origin, iso.spacing, iso.reach)) + (ratio,)


def test_bad_frequency_fields_are_refused_naming_them():
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    n = len(plane.vertices)
    noise = nzp.GaborNoise(frequency=F0, isotropy=1.0)
    P = np.zeros((4, 3))
    N = np.tile(UP, (4, 1))
    box = ((-1, -1, -1), (1, 1, 1))
    cases = [
        (lambda: nzp.Layers.single(4.0).with_field(0, "frequency", np.full(n, -1.0)), r"frequency must lie in"),
        (lambda: nzp.Layers.single(4.0).with_field(0, "frequency", np.zeros(n)), r"frequency must lie in"),
        (lambda: noise.varying(P, N, field=np.ones((3, 3, 3))), r"field must be a noisepaint.paramfields.VoxelGrid"),
        (lambda: grid(lambda Q: np.where(Q[:, 0] > 0, np.nan, 1.0), *box, 0.5), r"voxel values must be finite"),
        (lambda: grid(lambda Q: -np.ones(len(Q)), *box, 0.5), r"voxel values must be finite and >= 0"),
        (lambda: noise.varying(P, N, field=grid(lambda Q: np.zeros(len(Q)), *box, 0.5)),
         r"field \(the frequency scale\) must be > 0"),
        (lambda: noise.varying(P, N, isotropy_field=grid(lambda Q: np.ones(len(Q)), *box, 0.5)),
         r"an isotropy field on surface noise needs directions"),
        (lambda: noise.varying(P, N, np.tile(ALONG, (4, 1)), isotropy_field=grid(lambda Q: np.full(len(Q), 2.0),
                                                                                  *box, 0.5)),
         r"isotropy_field must lie in \[0, 1\]"),
        (lambda: noise.varying(P, N, np.tile(ALONG, (4, 1)), isotropy_field=np.ones((3, 3, 3))),
         r"isotropy_field must be a noisepaint.paramfields.VoxelGrid"),
        (lambda: grid(lambda Q: np.ones(len(Q)), *box, 0.0), r"voxel spacing must be > 0"),
        (lambda: grid(lambda Q: np.ones(len(Q)), *box, 1e-4), r"too large: give a larger spacing"),
        (lambda: noise.varying(P, N, field=grid(lambda Q: 1e-3 + (Q[:, 0] > 0) * 10, *box, 0.5)),
         r"at most 12 are supported"),
        (lambda: noise.varying(P, None, np.tile(ALONG, (4, 1)), field=RAMP), r"directions need normals"),
    ]
    for make, message in cases:
        with pytest.raises(ValueError, match=message):
            make()
