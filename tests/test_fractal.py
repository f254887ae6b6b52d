"""Fractal layers: octaves of any family summed with weights gainᵏ at frequencies F·Lᵏ, each
filtered as its family is; unit variance, the octaves' powers in the measured spectrum, the
surviving variance that the filtered values show, the layers file and the command line."""
import json

import numpy as np
import pytest

from noisepaint import analysis, cli
from noisepaint.noise.fractal import Fractal
from noisepaint.noise.layers import Layer, Layers


def _grid(n=256, tiles=6, spacing=1.0):
    """tiles of n² points a pixel apart, far from each other, as (tiles n², 2) uv points."""
    y, x = np.mgrid[0:n, 0:n] * spacing
    return np.concatenate([np.stack([x.ravel() + 1000.0 * t, y.ravel() - 700.0 * t], 1) for t in range(tiles)])


@pytest.mark.parametrize("family", ["gabor", "perlin", "simplex", "value", "worley", "better_gradient", "phasor",
                                    "wavelet", "sparse_convolution"])
def test_a_fractal_layer_has_unit_variance(family):
    noise = Layer(0.7, isotropy=1.0, family=family, octaves=4, gain=0.6).noise()
    assert isinstance(noise, Fractal) and len(noise.octaves) == 4
    v = noise.solid(np.random.default_rng(1).random((60_000, 3)) * 40)
    assert abs(v.std() - 1) < 0.06 and abs(v.mean()) < 0.05, (v.std(), v.mean())


def test_each_octave_carries_gain_squared_of_the_power_before_it():
    """Gabor octaves at 1/32, 1/16 and 1/8 cycles per pixel: the fractal's power in each octave's
    band is Σₖ wₖ² Pₖ(band), Pₖ octave k's own power there (their Gaussian spectra overlap), with
    wₖ² ∝ gain^(2k); a sum weighted by gainᵏ² or left unweighted is far from it."""
    n, tiles = 256, 6
    pts = _grid(n, tiles)
    centres = (1 / 32, 1 / 16, 1 / 8)

    def bands(v):
        fx, fy, S = analysis.power_spectrum(v.reshape(tiles, n, n))
        r = np.hypot(*np.meshgrid(fx, fy))
        return np.array([S[(r > f / 2 ** 0.5) & (r <= f * 2 ** 0.5)].sum() for f in centres])

    for gain in (0.5, 0.8):
        fractal = Layer(1 / 32, isotropy=1.0, octaves=3, gain=gain, seed=3).noise()
        own = np.array([bands(o.uv(pts)) for o in fractal.octaves])  # (octave, band)
        w2 = gain ** (2.0 * np.arange(3))
        w2 /= w2.sum()
        expected = w2 @ own
        measured = bands(fractal.uv(pts))
        assert np.all(np.abs(measured / expected - 1) < 0.08), (gain, measured / expected)
        wrong = (gain ** (4.0 * np.arange(3)) / np.sum(gain ** (4.0 * np.arange(3)))) @ own
        assert np.max(np.abs(wrong / expected - 1)) > 0.2


@pytest.mark.parametrize("family", ["gabor", "perlin", "phasor"])
def test_the_surviving_variance_is_the_filtered_values_variance(family):
    """Footprints that hold octave 0 and fade the finer ones: the variance of the filtered values
    matches the mean surviving variance the fractal reports (Σ g²ᵏ sₖ / Σ g²ᵏ), below 1."""
    noise = Layer(1.0, isotropy=1.0, family=family, octaves=5).noise()
    p = np.random.default_rng(2).random((80_000, 3)) * 60
    fp = np.zeros((len(p), 3, 2))
    fp[:, 0, 0] = fp[:, 1, 1] = 0.12
    v, s = noise.solid(p, footprints=fp, return_variance=True)
    assert s.mean() < 0.95, s.mean()  # the finer octaves faded (measured 0.70-0.94)
    assert abs(v.var() / s.mean() - 1) < 0.03, (v.var(), s.mean())  # measured within 0.6 %
    full = noise.solid(p)
    assert abs(full.var() - 1) < 0.06


@pytest.mark.parametrize("family, domains", [("gabor", ("surface", "solid", "uv", "triplanar")),
                                             ("phasor", ("surface", "solid", "uv", "triplanar")),
                                             ("perlin", ("solid", "triplanar")), ("anisotropic", ("uv", "triplanar"))])
def test_a_fractal_layer_evaluates_in_every_domain_of_its_family(family, domains):
    """Through a stack, filtered, with the surviving variance: unit variance unfiltered and a
    variance below 1 where the texels' footprints drop octaves (a 64² atlas of the capsule)."""
    import noisepaint as nzp

    surface = nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))
    s = nzp.samples.texels(surface, 64, 64, field=nzp.fields.from_axis(surface, (0.0, 1.0, 0.0)),
                           face_jacobians=nzp.fields.corner_uv_jacobians(surface)).samples
    layers = Layers.single(6.0, isotropy=1.0, family=family, octaves=4)
    for domain in domains:
        v = layers.evaluate(s, domain, filtered=False)
        assert abs(v.std() - 1) < 0.25 and np.isfinite(v).all(), (domain, v.std())
        fv, sv = layers.evaluate(s, domain, return_variance=True)
        assert np.isfinite(fv).all() and 0 < sv.mean() < 0.99, (domain, sv.mean())


def test_compare_and_preview_take_a_fractal_layer(tmp_path):
    assert cli.main(["compare", "capsule_uv", "--noise", "phasor", "--octaves", "2", "--patches", "4", "-q",
                     "-o", str(tmp_path / "c.png")]) == 0
    assert cli.main(["preview", "capsule_uv", "--noise", "perlin", "--domain", "triplanar", "--octaves", "3",
                     "--width", "64", "--height", "48", "-q", "-o", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "c.png").exists() and (tmp_path / "p.png").exists()


def test_layers_files_keep_the_octaves_and_refuse_bad_ones(tmp_path):
    stack = Layers((Layer(3.0, family="perlin", octaves=6, lacunarity=2.5, gain=0.4), Layer(5.0)))
    path = stack.save(tmp_path / "fbm.json")
    data = json.loads(path.read_text())
    assert data["layers"][0]["octaves"] == 6 and "octaves" not in data["layers"][1]
    back = Layers.load(path)
    assert back.layers == stack.layers
    assert back.finest_frequency == pytest.approx(3.0 * 2.5 ** 5)
    for bad, what in (({"octaves": 0}, "octaves"), ({"octaves": 2.5}, "octaves"), ({"lacunarity": 1.0}, "lacunarity"),
                      ({"gain": -1}, "gain"), ({"gain": float("nan")}, "gain")):
        with pytest.raises(ValueError, match=what):
            Layers.from_dict({"layers": [{"frequency": 1.0, **bad}]})


def test_bake_takes_octaves_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "fbm.exr"
    assert cli.main(["bake", "capsule_uv", "--noise", "perlin", "--domain", "solid", "--octaves", "4", "--gain",
                     "0.6", "--frequency", "2", "--size", "64", "-q", "-o", str(out)]) == 0
    assert out.exists()
    assert cli.main(["bake", "capsule_uv", "--gain", "0.6", "--size", "64", "-q", "-o",
                     str(tmp_path / "x.exr")]) == 2
    assert "--gain shapes a fractal sum: give --octaves 2 or more" in capsys.readouterr().err
    assert not (tmp_path / "x.exr").exists()
