"""The lattice noises and the measured comparison (noisepaint analyze): the literature's findings
come out of the measurements, and the noises hold the properties their constructions promise."""
import json

import numpy as np
import pytest

from noisepaint import cli, noisecompare
from noisepaint.noise.lattice import FAMILIES, LatticeNoise, fractal


@pytest.fixture(scope="module")
def measured():
    return noisecompare.analyze(tiles=40, size=256)


def test_perlin_is_not_gaussian_and_gabor_is(measured):
    perlin, gabor = measured["perlin"], measured["gabor"]
    assert perlin["ks_distance"] > 0.01 and perlin["excess_kurtosis"] < -0.3, perlin
    assert gabor["ks_distance"] < 0.006 and abs(gabor["excess_kurtosis"]) < 0.15, gabor


def test_gabor_is_band_pass_and_perlin_only_weakly(measured):
    # measured: Gabor 0.91-0.92, Perlin 0.70-0.71, value 0.43-0.45 (tiles of 256², 40-100 of them)
    scores = {n: m["band_pass_score"] for n, m in measured.items()}
    assert scores["gabor"] > 0.85 and scores["gabor"] - scores["perlin"] > 0.12, scores
    assert scores["value"] == min(scores[n] for n in ("perlin", "simplex", "value", "worley")), scores


def test_sparse_convolution_noise_is_gaussian_and_low_pass(measured):
    # a positive kernel's |K(f)|^2: most power at the lowest frequencies
    sc, gabor = measured["sparse_convolution"], measured["gabor"]
    assert sc["ks_distance"] < 0.01 and abs(sc["excess_kurtosis"]) < 0.1, sc
    assert sc["low_band_fraction"] > 0.5 > 0.05 > gabor["low_band_fraction"], (sc, gabor)


def test_wavelet_noise_is_band_pass_with_axis_aligned_anisotropy(measured):
    """Its tile is orthogonal to the coarse B-splines: almost no power below F0/2 (Cook and
    DeRose's point against Perlin noise); the coarse space is a product of axes, so what it
    removes is a square of low frequencies, not a disc: just below F0 the axes keep 2.6 times the
    diagonals' power (measured), where Gabor noise's ratio stays within 1.3."""
    wavelet, perlin, gabor = measured["wavelet"], measured["perlin"], measured["gabor"]
    assert wavelet["low_band_fraction"] < 0.01 < 0.1 < perlin["low_band_fraction"], (wavelet, perlin)
    assert abs(np.log(wavelet["axis_anisotropy"])) > np.log(1.3) > abs(np.log(gabor["axis_anisotropy"])), wavelet
    assert "tile" in wavelet["storage"]


def test_better_gradient_noise_is_band_pass_and_nearly_isotropic(measured):
    """Kensler et al.'s radial kernel of radius 2 against Perlin's tensor-product fade: band-pass
    (measured 0.88 against 0.69) and without the square lattice's axes (1.16 against 4.6)."""
    bg, perlin = measured["better_gradient"], measured["perlin"]
    assert bg["band_pass_score"] > perlin["band_pass_score"] + 0.15, (bg, perlin)
    assert abs(np.log(bg["axis_anisotropy"])) < np.log(1.3) < np.log(2.0) < np.log(perlin["axis_anisotropy"])


def test_anisotropic_noise_has_no_low_frequencies(measured):
    # its sub-bands are an octave apart, each window two octaves wide: a broader ring than
    # Gabor noise's (band-pass 0.72 against 0.91), but nothing below F0/2 (measured 0.011)
    a = measured["anisotropic"]
    assert a["low_band_fraction"] < 0.03 < measured["perlin"]["low_band_fraction"] and a["ks_distance"] < 0.02, a


def test_the_wavelet_tile_repeats_and_is_continuous():
    from noisepaint.noise.wavelet import WaveletNoise

    w = WaveletNoise(frequency=0.5, seed=2, tile=32)
    period = 32 * 0.375 / 0.5  # tile cells times the cell length
    p = np.random.default_rng(0).random((5_000, 3)) * 30.0
    assert np.allclose(w.solid(p), w.solid(p + [period, 0.0, -period]), atol=1e-5)
    assert np.max(np.abs(w.solid(p + 1e-6) - w.solid(p))) < 1e-4
    v = w.plane(p[:, :2] * 7.0)
    assert abs(v.std() - 1.0) < 0.1


def test_the_cubic_lattice_shows_in_the_spectrum_and_simplex_and_gabor_do_not(measured):
    # tensor-product interpolation on a square lattice: power along the axes (measured 4.5-4.8)
    axis = {n: m["axis_anisotropy"] for n, m in measured.items()}
    assert axis["perlin"] > 2.0 and axis["value"] > 2.0, axis
    assert 0.85 < axis["simplex"] < 1.2 and 0.85 < axis["gabor"] < 1.2, axis


def test_the_gabor_estimate_matches_the_analytic_spectrum(measured):
    assert measured["gabor"]["analytic_error"] < 0.1  # measured 0.05-0.07


def test_speed_is_relative_to_perlin_measured_in_the_run(measured):
    assert measured["perlin"]["relative_speed"] == 1.0
    assert all(m["relative_speed"] > 0 for m in measured.values())


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("dim", [2, 3])
def test_lattice_noises_are_continuous_deterministic_and_bounded(family, dim):
    rng = np.random.default_rng(dim)
    p = rng.random((20_000, dim)) * 50.0
    n = LatticeNoise(family, frequency=1.0, seed=5)
    v = n.solid(p) if dim == 3 else n.plane(p)
    again = n.solid(p) if dim == 3 else n.plane(p)
    assert np.array_equal(v, again)
    other = LatticeNoise(family, frequency=1.0, seed=6)
    assert np.corrcoef(v, other.solid(p) if dim == 3 else other.plane(p))[0, 1] < 0.05  # seeds are independent
    assert np.all(np.abs(v) <= 1.8)  # Worley's F1 is below sqrt(3), the others within [-1, 1]
    # continuity: a step of 1e-6 cells moves the value by at most a slope bound times it
    step = rng.normal(size=p.shape)
    step *= 1e-6 / np.linalg.norm(step, axis=1, keepdims=True)
    w = n.solid(p + step) if dim == 3 else n.plane(p + step)
    assert np.max(np.abs(w - v)) < 1e-4


def test_perlin_is_zero_on_the_lattice_and_worley_is_a_distance():
    grid = np.stack(np.meshgrid(*[np.arange(-3.0, 4.0)] * 3, indexing="ij"), -1).reshape(-1, 3) / 4.0
    assert np.all(LatticeNoise("perlin", frequency=4.0).solid(grid) == 0.0)
    v = LatticeNoise("worley", 1.0).plane(np.random.default_rng(0).random((10_000, 2)) * 20)
    assert v.min() >= 0.0 and v.max() < np.sqrt(2.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_worley_lanes_give_the_point_by_point_search(dim):
    """_core evaluates Worley noise 8 points at a time over the 3^d block and finishes the points
    whose nearest feature may lie farther out one by one: the same values (to float32) as the
    scalar search of each point, including those finished points (near block corners, where
    the 5^d shell holds the nearest feature) and the padded last group (n not a multiple of 8)."""
    from noisepaint import _core, _verify

    rng = np.random.default_rng(dim)
    p = rng.uniform(-300, 300, (200_003, dim))
    ref = _verify.worley_reference(p, 0.7, 11)
    got = _core.lattice_noise("worley", p, 0.7, 11, 2)
    assert np.array_equal(got, ref.astype(np.float32))
    fl = p * 0.7 - np.floor(p * 0.7)
    reach = 1 + np.minimum(fl, 1 - fl).min(axis=1)
    assert (ref > reach).sum() > 0  # some points went on to the 5^d shell


def test_wavelet_reads_in_cpp_are_the_numpy_sums():
    """_core reads wavelet noise's tile (2D, 3D) and integrates it along normals (surfaces): the
    same sums as the readable NumPy versions, to float32, at negative and distant cells, with
    NaN where a cell or a normal is not finite."""
    from noisepaint.noise.wavelet import WaveletNoise

    w = WaveletNoise(0.7, seed=3)
    rng = np.random.default_rng(4)
    for dim in (2, 3):
        w._coefficients(dim)
        cells = rng.uniform(-3000, 3000, (20_001, dim))
        cells[::1000, 0] = np.nan
        got = w._read(cells, dim)
        finite = np.isfinite(cells).all(axis=1)
        assert np.isnan(got[~finite]).all() and np.isfinite(got[finite]).all()
        assert np.allclose(got[finite], w._read_reference(cells[finite], dim), atol=1e-6, rtol=1e-6)
    unit = rng.normal(size=(5_001, 3))
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    unit[7] = np.nan
    cells = rng.uniform(-300, 300, (5_001, 3))
    got = w._projected(cells, unit)
    assert np.isnan(got[7]) and np.isfinite(np.delete(got, 7)).all()
    keep = np.arange(len(cells)) != 7
    assert np.allclose(got[keep], w._projected_reference(cells[keep], unit[keep]), atol=1e-6, rtol=1e-6)


def test_fractal_clamping_drops_the_octaves_a_footprint_cannot_hold():
    p = np.random.default_rng(1).random((5_000, 3)) * 10
    base = LatticeNoise("perlin", 1.0, seed=2)
    full = fractal(base, p, octaves=6)
    first = fractal(base, p, octaves=1)
    # a footprint of 0.3 cells: octave 0 (0.3 periods) fades, the finer ones vanish
    clamped = fractal(base, p, octaves=6, footprint=0.3)
    assert np.allclose(clamped, 0.8 * first, atol=1e-6)
    assert np.allclose(fractal(base, p, octaves=6, footprint=0.001), full, atol=1e-6)  # 32 x 0.001 < 1/4


def test_bad_input_is_refused_with_a_clear_message():
    with pytest.raises(ValueError, match="no lattice noise named"):
        LatticeNoise("curl")
    with pytest.raises(ValueError, match=r"points must be \(n, 3\)"):
        LatticeNoise("perlin").solid(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="frequency"):
        LatticeNoise("value", frequency=0.0)
    assert np.isnan(LatticeNoise("simplex").plane(np.array([[np.nan, 0.0]])))[0]


def test_the_command_writes_the_figure_and_the_json(tmp_path, capsys):
    png, js = tmp_path / "a.png", tmp_path / "a.json"
    assert cli.main(["analyze", "perlin", "gabor", "--tiles", "4", "--size", "64", "-q", "-o", str(png),
                     "--json", str(js)]) == 0
    from PIL import Image

    assert Image.open(png).size[0] > 600
    data = json.loads(js.read_text())
    keys = {"band_pass_score", "ks_distance", "excess_kurtosis", "axis_anisotropy", "relative_speed",
            "radial_spectrum"}
    assert set(data["noises"]) == {"perlin", "gabor"} and keys <= set(data["noises"]["gabor"])
    assert cli.main(["analyze", "curl", "-o", str(tmp_path / "b.png")]) == 2
    assert "no noise named 'curl'" in capsys.readouterr().err
    assert cli.main(["analyze", "perlin", "--size", "16", "-o", str(tmp_path / "b.png")]) == 2
    assert "the spectra need at least 2" in capsys.readouterr().err
    assert not (tmp_path / "b.png").exists()


def test_the_command_line_knows_every_noise():
    assert cli.NOISE_NAMES == tuple(noisecompare.NOISES)


# --- the families as layers ------------------------------------------------------------------------


def _samples(n=20_000, seed=0):
    from noisepaint.samples import Samples

    rng = np.random.default_rng(seed)
    p = rng.random((n, 3)) * 20.0
    normals = np.tile([0.0, 0.0, 1.0], (n, 1))
    return Samples(positions=p, normals=normals, uvs=p[:, :2], footprints=np.zeros((n, 3, 2)),
                   uv_footprints=np.zeros((n, 2, 2)))


@pytest.mark.parametrize("family", FAMILIES + ("phasor", "sparse_convolution", "wavelet", "anisotropic"))
def test_a_layer_of_each_family_is_standardised(family):
    from noisepaint.noise.layers import Layers

    stack = Layers.single(frequency=2.0, family=family, isotropy=1.0)
    domain = "uv" if family == "anisotropic" else "solid"  # 2D sub-bands
    v = stack.evaluate(_samples(), domain, filtered=False, compensate=False)
    assert abs(v.mean()) < 0.05 and abs(v.std() - 1.0) < 0.05, (family, v.mean(), v.std())
    # a layers file keeps the family (and phasor's profile)
    again = Layers.from_dict(stack.to_dict())
    assert again.layers == stack.layers


def test_the_lattice_layers_refuse_what_they_cannot_do_before_any_work():
    from noisepaint.noise.layers import Layer, Layers

    stack = Layers.single(frequency=2.0, family="value")
    with pytest.raises(ValueError, match="no surface domain"):
        stack.check_domain("surface")
    with pytest.raises(ValueError, match="cannot compensate"):
        stack.check_domain("uv")
    stack.check_domain("uv", compensate=False)
    stack.check_domain("triplanar")
    Layers.single(frequency=2.0, family="wavelet").check_domain("surface")  # projected onto the tangent plane
    v = stack.evaluate(_samples(), "uv", compensate=False, filtered=False)
    assert np.isfinite(v).all()
    with pytest.raises(ValueError, match="family must be one of"):
        Layer(frequency=1.0, family="curl")


def test_frequency_clamping_fades_a_lattice_layer_with_its_footprint():
    from noisepaint.noise.lattice import LatticeLayer

    layer = LatticeLayer("perlin", frequency=2.0)
    p = np.random.default_rng(4).random((2_000, 3))
    for width, fade in ((0.01, 1.0), (0.15, 0.8), (0.5, 0.0)):  # periods per footprint: 0.02, 0.3, 1
        F = np.zeros((len(p), 3, 2))
        F[:, 0, 0] = F[:, 1, 1] = width
        v, s = layer.solid(p, footprints=F, return_variance=True)
        plain = layer.solid(p)
        assert np.allclose(v, fade * plain, atol=1e-5) and np.allclose(s, fade * fade, atol=1e-6)


def test_the_command_line_bakes_a_family_and_refuses_a_domain_it_lacks(tmp_path, capsys):
    out = tmp_path / "b.png"
    assert cli.main(["bake", "--noise", "perlin", "--domain", "solid", "--size", "64", "-q", "-o", str(out)]) == 0
    assert out.exists()
    kernel = tmp_path / "k.png"
    assert cli.main(["bake", "--noise", "sparse_convolution", "--kernel", "quartic", "--domain", "solid",
                     "--size", "64", "-q", "-o", str(kernel)]) == 0
    assert kernel.exists()
    assert cli.main(["bake", "--noise", "worley", "--size", "64", "-q", "-o", str(tmp_path / "c.png")]) == 2
    assert "worley noise has no surface domain" in capsys.readouterr().err
    assert not (tmp_path / "c.png").exists()
    assert cli.NOISE_NAMES == tuple(noisecompare.NOISES) and set(cli.LAYER_FAMILIES) == \
        set(__import__("noisepaint.noise.layers", fromlist=["FAMILIES"]).FAMILIES)


@pytest.mark.parametrize("kernel", ["lewis", "quartic", "gaussian"])
@pytest.mark.parametrize("dim", [2, 3])
def test_sparse_convolution_has_unit_variance_and_is_continuous(kernel, dim):
    from noisepaint.noise.sparse import SparseConvolutionNoise

    n = SparseConvolutionNoise(kernel, frequency=1.0, seed=3)
    p = np.random.default_rng(dim).random((100_000, dim)) * 200.0
    v = n.solid(p) if dim == 3 else n.plane(p)
    assert abs(v.mean()) < 0.03 and abs(v.std() - 1.0) < 0.03
    step = p + 1e-6
    w = n.solid(step) if dim == 3 else n.plane(step)
    assert np.max(np.abs(w - v)) < 1e-4
    with pytest.raises(ValueError, match="kernel must be one of"):
        SparseConvolutionNoise("box")


def test_on_a_surface_sliced_noise_gains_low_frequencies_and_projected_or_surface_noise_does_not(measured):
    """Tangent patches of a bundled mesh (noisecompare.measure_on_mesh): a 3D noise sliced by the
    surface mixes in the frequencies across it, so it is less band-pass than in the plane;
    surface Gabor noise keeps its ring."""
    from noisepaint.data import bundled_mesh
    from noisepaint.meshio import load_surface

    surface = load_surface(bundled_mesh("capsule_uv"))
    on = noisecompare.measure_on_mesh(surface, ["perlin", "gabor", "wavelet", "better_gradient"], frequency=48.0,
                                      count=64)
    perlin, gabor, wavelet, bg = on["perlin"], on["gabor"], on["wavelet"], on["better_gradient"]
    # better gradient noise's stencil projected onto the tangent plane: more band-pass than its
    # slice (measured 0.88 against 0.69 at 64 per diagonal)
    assert bg["band_pass_score"] > bg["sliced"]["band_pass_score"] + 0.1, bg
    # 3D wavelet noise: band-pass when projected onto the surface (Cook and DeRose's point), not
    # when sliced (measured 0.010 and 0.156 below F0/2 at 64 per diagonal)
    assert wavelet["domain"] == "solid, projected" and wavelet["sliced"]["domain"] == "solid, sliced"
    assert wavelet["low_band_fraction"] < 0.03 < 0.08 < wavelet["sliced"]["low_band_fraction"], wavelet
    assert perlin["domain"] == "solid, sliced" and gabor["domain"] == "surface"
    assert perlin["low_band_fraction"] > measured["perlin"]["low_band_fraction"] + 0.05, (perlin, measured["perlin"])
    # measured at 64 per diagonal: Perlin 0.54 below F0/2, Gabor 0.017
    assert gabor["low_band_fraction"] < 0.05 < 0.3 < perlin["low_band_fraction"]
    assert gabor["band_pass_score"] > perlin["band_pass_score"] + 0.2
    assert abs(gabor["peak_frequency"] - 1.0) < 0.15
