"""Golden values: Gabor noise at fixed parameters and samples, every domain and mode, as committed.

tests/data/golden_gabor.npz holds each case's inputs and outputs (tests/make_golden.py made it; its
cases: uv aligned / isotropic / spread, uv with Jacobians aligned and spread, solid aligned / on a
cap / isotropic, surface along a direction field aligned and spread, isotropic projected surface,
and the Poisson process in 2D and 3D; each unfiltered and filtered with the surviving variance, at
coherent samples, random ones and degenerate footprints). A change to the hash, the impulse order,
the kernel or the filter moves values by O(1); float rounding moves them by ~1e-7.

Values are checked to 1e-6 of the case's largest value (max-norm relative error), variances to
1e-6: on a build that rounds as the goldens' did (FMA contraction, AVX-512; _core.build_info), any
change beyond float rounding fails. A build that rounds otherwise (the portable build has no FMA)
differs by up to ~1e-6 of the peak from summation order alone; it gets 4e-6.
"""
import json
from pathlib import Path

import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import _core

DATA = Path(__file__).resolve().parent / "data" / "golden_gabor.npz"
# the SHA-256 of the file's arrays (make_golden.digest): changing a golden value, or remaking the
# file, changes it; a deliberate remake updates it here in the same commit
DIGEST = "8ff816b1703fb627a842eeb92ee89201460561d8c84831b5e1b4defb19cea5c0"
GOLDEN_BUILD = {"fma": True, "avx512f": True}


def _tolerance() -> float:
    info = _core.build_info()
    return 1e-6 if all(info[k] == v for k, v in GOLDEN_BUILD.items()) else 4e-6


def _cases():
    with np.load(DATA) as z:
        cases = json.loads(str(z["cases"]))
    return [(name, kw, dom, filtered) for name, (kw, dom) in cases.items() for filtered in (False, True)]


def _evaluate(kwargs, domain, data, filtered):
    noise = nzp.GaborNoise(**kwargs)
    fp = data["footprints"] if filtered else None
    if domain in ("uv", "uv+J"):
        jac = data["jacobians"] if domain == "uv+J" else None
        return noise.uv(data["points"], jacobians=jac, footprints=fp, return_variance=True)
    if domain == "solid":
        return noise.solid(data["points"], footprints=fp, return_variance=True)
    dirs = None if domain == "projected" else data["directions"]
    return noise.surface(data["points"], data["normals"], dirs, footprints=fp, return_variance=True)


def _max_norm_error(value, golden) -> float:
    return float(np.nanmax(np.abs(value - golden)) / np.nanmax(np.abs(golden)))


@pytest.fixture(scope="module")
def golden():
    with np.load(DATA) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("name, kwargs, domain, filtered", _cases(),
                         ids=[f"{c[0]}-{'filtered' if c[3] else 'unfiltered'}" for c in _cases()])
def test_noise_equals_its_golden_values(golden, name, kwargs, domain, filtered):
    dim = 2 if domain.startswith("uv") else 3
    data = {k.split("_", 1)[1]: v for k, v in golden.items() if k.startswith(f"input{dim}_")}
    tag = f"{name}_{'filtered' if filtered else 'unfiltered'}"
    value, variance = _evaluate(kwargs, domain, data, filtered)
    g_value, g_variance = golden[f"{tag}_value"], golden[f"{tag}_variance"]
    np.testing.assert_array_equal(np.isnan(value), np.isnan(g_value))
    tol = _tolerance()
    assert _max_norm_error(value, g_value) <= tol
    assert np.nanmax(np.abs(variance - g_variance)) <= tol


def test_golden_file_is_the_committed_one():
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from make_golden import digest

    assert digest(DATA) == DIGEST, "tests/data/golden_gabor.npz changed: remake it only on purpose, and pin its digest"


def test_a_changed_golden_value_fails(golden):
    """The check itself can fail: one value moved by 1e-5 of the peak is beyond the tolerance."""
    g = golden["solid_isotropic_filtered_value"].copy()
    moved = g.copy()
    moved[17] += 1e-5 * np.nanmax(np.abs(g))
    assert _max_norm_error(moved, g) > _tolerance()
