"""Each fast filtered set-up (core_ext gabor/fast_setups.h) against the reference set-up (filter.h).

Per footprint, noisepaint._verify.setups computes the set-up both ways and returns what the sums
read: the envelope form M, the support's extents, the amplitude, the frequency (aligned kernels)
or frequency maps LE, QE (per-impulse orientations), the candidates' radius bound r2 (3D) and the
surviving variance. The 2D set-ups compute the reference's expressions in double: they agree to
the float rounding of the values the sums read (one unit in the last place). The 3D lanes compute
in float: they agree to 1e-5 relative (measured 1e-6; 3e-5 for the small exponent of aligned
surface kernels, a difference of tiny numbers).
"""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import _verify

from gabor_params import params_of

N = 4000
K_EXTENT2 = np.log(100.0) / (2.0 * np.pi**2)  # the support: q = 2 pi^2 d^T P^-1 d reaches ln 100


def _footprints(rng, dim):
    size = np.exp(rng.uniform(np.log(1e-4), np.log(10.0), N))
    return rng.normal(size=(N, dim, 2)) * size[:, None, None]


def _rel(a, b):
    """Relative difference per sample, in the Frobenius norm of each sample's entries."""
    a, b = a.reshape(len(a), -1), b.reshape(len(b), -1)
    num, den = np.linalg.norm(a - b, axis=1), np.linalg.norm(b, axis=1)
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), num)


def _setups(kwargs, domain, seed=5):
    rng = np.random.default_rng(seed)
    noise = nzp.GaborNoise(**kwargs)
    p = params_of(noise)
    dim = 2 if domain.startswith("uv") else 3
    fp = _footprints(rng, dim)
    if domain == "uv":
        r = _verify.setups(p, "uv", fp)
    elif domain == "uv+J":
        s, t = np.exp(rng.uniform(-1.2, 0.8, N)), rng.uniform(0.0, np.pi, N)
        J = np.stack([np.stack([2 * s * np.cos(t), -s * np.sin(t)], 1),
                      np.stack([2 * s * np.sin(t), s * np.cos(t)], 1)], 1)
        r = _verify.setups(p, "uv", fp, jacobians=J)
    elif domain == "solid":
        r = _verify.setups(p, "solid", fp)
    else:
        normals = rng.normal(size=(N, 3))
        dirs = None if domain == "projected" else np.cross(normals, rng.normal(size=(N, 3)))
        r = _verify.setups(p, "surface", fp, normals=normals, directions=dirs)
    return noise, r


CASES = [
    (dict(frequency=5.0, orientation=0.4), "uv"),            # 2D lanes, aligned
    (dict(frequency=5.0, orientation=0.4, isotropy=1.0), "uv"),  # 2D lanes, per-impulse orientations
    (dict(frequency=5.0, orientation=0.4), "uv+J"),          # prepare_aligned_2d
    (dict(frequency=5.0, orientation=0.4, isotropy=0.5), "uv+J"),  # prepare_framed_2d
    (dict(frequency=5.0, orientation=(1.0, 2.0, 0.5)), "solid"),  # 3D lanes, aligned
    (dict(frequency=5.0, isotropy=1.0), "solid"),            # 3D lanes, plain
    (dict(frequency=5.0, orientation=0.4), "surface"),       # 3D lanes, aligned along a field
    (dict(frequency=5.0, orientation=0.4, isotropy=0.5), "surface"),  # 3D lanes, framed
    (dict(frequency=5.0, isotropy=1.0), "projected"),        # 3D lanes, plain, projected
]


@pytest.mark.parametrize("kwargs, domain", CASES, ids=[f"{d}-{i}" for i, (_, d) in enumerate(CASES)])
def test_fast_setups_equal_the_reference_setup(kwargs, domain):
    noise, r = _setups(kwargs, domain)
    take = (r["fast_ok"] > 0) & (r["ref_zero"] == 0)
    # the fast set-ups take the footprints of moderate size; the reference decides the others
    assert 0.6 < take.mean() < 0.95
    f = {k[5:]: v[take] for k, v in r.items() if k.startswith("fast_")}
    g = {k[4:]: v[take] for k, v in r.items() if k.startswith("ref_")}
    two_d = domain.startswith("uv")
    bound = 2.5e-7 if two_d else 1e-5  # one float ulp (2D, double arithmetic); float arithmetic (3D)
    F0 = noise.frequency
    assert _rel(f["M"], g["M"]).max() < bound
    assert _rel(f["ext"], g["ext"]).max() < (1e-12 if two_d else 2e-6)
    assert _rel(f["amp"], g["amp"]).max() < bound
    assert _rel(f["surviving"], g["surviving"]).max() < (bound if two_d else 1e-5)
    if noise.isotropy == 0.0:  # aligned: one frequency and the amplitude's exponent
        assert (np.linalg.norm(f["m"] - g["m"], axis=1) / F0).max() < bound
        e_scale = max(1.0, np.abs(g["e_half"]).max())
        assert np.abs(f["e_half"] - g["e_half"]).max() < (bound if two_d else 3e-5) * e_scale
    else:  # per-impulse orientations: the frequency map and the exponent's form
        assert (np.linalg.norm((f["LE"] - g["LE"]).reshape(len(g["LE"]), -1), axis=1) / F0).max() < bound
        qe_scale = np.maximum(np.linalg.norm(g["QE"].reshape(len(g["QE"]), -1), axis=1), 1.0)
        assert (np.linalg.norm((f["QE"] - g["QE"]).reshape(len(g["QE"]), -1), axis=1) / qe_scale).max() < bound
    if not two_d:
        # r2 bounds the support's squared radius in cells^2 (both are bounds, not the same one)
        P = 2.0 * np.pi**2 * np.linalg.inv(g["M"])
        radius2 = K_EXTENT2 * np.linalg.eigvalsh(P)[:, -1] / noise._model.cell_3d ** 2
        assert np.all(f["r2"] >= radius2 * (1 - 1e-6)) and np.all(g["r2"] >= radius2 * (1 - 1e-6))


def test_the_setup_comparison_sees_a_small_error():
    """The bounds mean something: the reference set-up of a pixel filter 1e-4 wider differs from
    the lanes' beyond them."""
    _, r = _setups(dict(frequency=5.0, isotropy=1.0), "solid")
    noise = nzp.GaborNoise(frequency=5.0, isotropy=1.0, filter_width=0.5 * (1 + 1e-4))
    rng = np.random.default_rng(5)
    wider = _verify.setups(params_of(noise), "solid", _footprints(rng, 3))
    take = (r["fast_ok"] > 0) & (r["ref_zero"] == 0)
    assert _rel(r["fast_M"][take], wider["ref_M"][take]).max() > 10 * 1e-5
