"""Phasor noise: a uniform phase, an oscillation of constant amplitude, its profiles and its
approximate filtering, in every domain."""
import numpy as np
import pytest
from scipy import stats

import noisepaint as nzp
from noisepaint.noise.phasor import PhasorNoise

F0 = 4.0


@pytest.fixture(scope="module")
def plane():
    uv = np.random.default_rng(0).random((200_000, 2)) * 10.0
    return uv, PhasorNoise(frequency=F0).uv(uv)


def test_the_phase_is_uniform_and_the_intensity_has_unit_rms(plane):
    uv, out = plane
    assert stats.kstest(out.phase, "uniform").statistic < 0.01  # measured 0.003
    assert abs(np.sqrt(np.mean(out.intensity.astype(np.float64) ** 2)) - 1.0) < 0.03
    # the intensity bounds the Gabor noise it comes from: |Re G| <= |G|
    g = nzp.GaborNoise(frequency=F0).uv(uv)
    assert np.all(np.abs(g) <= np.sqrt(2.0) * out.intensity + 1e-4)


def test_the_sine_profile_is_an_oscillation_of_constant_amplitude(plane):
    _, out = plane
    # a sine of a uniform phase: the arcsine distribution, P(|v| > 0.9) = 1 - (2/pi) asin(0.9)
    assert abs(np.mean(np.abs(out.value) > 0.9) - (1 - 2 / np.pi * np.arcsin(0.9))) < 0.01
    # along the kernels' direction every period swings from -1 to 1; Gabor noise's swing follows its envelope
    x = np.linspace(0.0, 400.0 / F0, 400 * 32)
    line = np.c_[x, np.full_like(x, 3.3)]
    phasor = PhasorNoise(frequency=F0).uv(line).value.reshape(400, 32)
    gabor = nzp.GaborNoise(frequency=F0).uv(line).reshape(400, 32)
    swing_p = phasor.max(axis=1) - phasor.min(axis=1)
    swing_g = gabor.max(axis=1) - gabor.min(axis=1)
    assert np.mean(swing_p > 1.8) > 0.9
    assert swing_p.std() / swing_p.mean() < 0.1 < 0.3 < swing_g.std() / swing_g.mean()


def test_profiles():
    uv = np.random.default_rng(1).random((20_000, 2))
    sine = PhasorNoise("sine", frequency=F0).uv(uv)
    square = PhasorNoise("square", frequency=F0).uv(uv)
    saw = PhasorNoise("sawtooth", frequency=F0).uv(uv)
    assert np.array_equal(sine.phase, square.phase)
    assert set(np.unique(square.value)) <= {-1.0, 1.0}
    assert np.allclose(saw.value, 2 * saw.phase - 1, atol=1e-6)
    curve = np.sin(2 * np.pi * np.arange(1024) / 1024)
    drawn = PhasorNoise(curve, frequency=F0).uv(uv)
    assert np.abs(drawn.value - sine.value).max() < 1e-4


def test_filtering_fades_the_profile_to_its_mean():
    uv = np.random.default_rng(2).random((5_000, 2))
    noise = PhasorNoise("sawtooth", frequency=F0)
    plain = noise.uv(uv)
    tiny = noise.uv(uv, footprints=np.tile(np.eye(2) * 1e-5, (len(uv), 1, 1)))
    wide = noise.uv(uv, footprints=np.tile(np.eye(2) * 10.0 / F0, (len(uv), 1, 1)))
    assert np.abs(tiny.value - plain.value).max() < 1e-3
    assert np.abs(wide.value).max() < 0.05 and wide.variance.max() < 0.05


def test_every_domain():
    rng = np.random.default_rng(3)
    p = rng.random((2_000, 3))
    n = rng.normal(size=(2_000, 3))
    noise = PhasorNoise(frequency=F0, isotropy=1.0)
    for out in (noise.solid(p), noise.surface(p, n)):
        assert np.isfinite(out.value).all() and stats.kstest(out.phase, "uniform").statistic < 0.05


def test_bad_input():
    with pytest.raises(ValueError, match="profile must be one of"):
        PhasorNoise("triangle")
    with pytest.raises(ValueError, match="profile curve"):
        PhasorNoise(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="random phases"):
        PhasorNoise(phase="zero")
    assert np.isnan(PhasorNoise().uv(np.array([[np.nan, 0.0]])).phase[0])


def test_a_bake_stores_the_phase_and_the_intensity_of_the_same_noise():
    """`--phasor-output phase` / `intensity`: a stack of that one layer bakes the quantity as it
    is, at the same texels as the value; the phase uniform on [0, 1), the intensity of root mean
    square 1, and the sine profile's standardised value √2 sin(2π phase) of the same seed."""
    surface = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
    out = {}
    for output in ("value", "phase", "intensity"):
        layers = nzp.Layers.single(6.0, isotropy=1.0, seed=4, family="phasor", output=output)
        r = nzp.bake(surface, layers, size=256, filtered=False, domain="solid")
        out[output] = r.value[r.cover == 2].astype(np.float64)
    phase, intensity = out["phase"], out["intensity"]
    assert phase.min() >= 0 and phase.max() < 1
    assert stats.kstest(phase, "uniform").statistic < 0.03
    assert abs(np.sqrt(np.mean(intensity ** 2)) - 1) < 0.1 and intensity.min() >= 0
    assert np.allclose(out["value"], np.sqrt(2) * np.sin(2 * np.pi * phase), atol=2e-3)


def test_phase_and_intensity_are_refused_where_they_would_be_mixed():
    with pytest.raises(ValueError, match="only layer, of one octave"):
        nzp.Layers((nzp.Layer(4.0, family="phasor", output="phase"), nzp.Layer(8.0)))
    with pytest.raises(ValueError, match="only layer, of one octave"):
        nzp.Layers.single(4.0, family="phasor", output="intensity", octaves=3)
    with pytest.raises(ValueError, match="phasor noise's: a perlin layer gives its value"):
        nzp.Layer(4.0, family="perlin", output="phase")
    with pytest.raises(ValueError, match="output must be one of value, phase, intensity"):
        nzp.Layers.single(4.0, family="phasor", output="angle")


def test_a_painted_frequency_scales_phasor_noise_where_its_impulses_lie():
    """A frequency field ×2.5 (GaborNoise.varying's fields): the sum and its quadrature partner
    share the scaled impulses, so the aligned profile oscillates 2.5 times as fast (a Hann-windowed
    periodogram's centroid along the kernels, within 10 %) with its phase still uniform; a
    phasor layer takes it through a stack's painted frequency."""
    from noisepaint import paramfields

    noise = PhasorNoise(frequency=F0, seed=3)
    field = paramfields.VoxelGrid.from_function(lambda Q: np.full(len(Q), 2.5), (-1, -1, -1), (12, 12, 1), 0.5,
                                                reach=noise.gabor.field_reach())
    n, size = 128, 4.0  # 16 and 40 periods across, 4096 samples per unit area
    u = (np.arange(n) + 0.5) * (size / n)
    X, Y = np.meshgrid(u, u)
    P = np.c_[X.ravel(), Y.ravel(), np.zeros(n * n)]
    up, along = np.tile([0.0, 0.0, 1.0], (n * n, 1)), np.tile([1.0, 0.0, 0.0], (n * n, 1))

    def centroid(v):
        w = np.hanning(n)
        spec = np.abs(np.fft.fft2((v - v.mean()) * np.outer(w, w))) ** 2
        fx = np.abs(np.fft.fftfreq(n, size / n))[None, :]
        return float((fx * spec).sum() / spec.sum())

    plain = noise.surface(P, up, along)
    scaled = noise.varying(P, up, along, field=field)
    # the centroid sits below F0 alike in both (the phase's jumps where the sum vanishes add low
    # frequencies): their ratio is the field's
    ratio = centroid(scaled.value.reshape(n, n)) / centroid(plain.value.reshape(n, n))
    assert abs(ratio / 2.5 - 1) < 0.1, ratio  # measured 2.49
    assert stats.kstest(scaled.phase[np.isfinite(scaled.phase)], "uniform").statistic < 0.05
    # through a stack: a phasor layer with a painted frequency (per vertex, bound to a surface)
    surface = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
    layers = nzp.Layers.single(F0, isotropy=1.0, family="phasor").with_field(
        0, "frequency", np.full(len(surface.vertices), 2.0)).bind(surface)
    s = nzp.samples.random_points(surface, 2000, seed=1)
    v = layers.evaluate(s, "surface", filtered=False)
    assert np.isfinite(v).all() and abs(v.std() - 1) < 0.1
