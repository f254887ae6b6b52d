"""Noise along line fields: no seam where the combed direction flips.

A line field (symmetry 2) has no consistent sign around a singularity of index 1/2: combing
leaves a cut where the vectors flip. Random-phase kernels change under d -> -d, so the noise
jumps along the cut; zero-phase kernels (``phase="zero"``, which ``Layers.for_field`` picks for
line fields) do not.
"""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint.data import bundled_mesh

STRIPES = nzp.Layers.single(frequency=3.0, isotropy=0.1, seed=5)  # 24 periods across the 8-wide plane


@pytest.fixture(scope="module")
def cut():
    """The tilted plane with the line field theta = atan2(y, x) / 2 around its centre, signs as
    atan2 gives them: the vectors flip along the ray x < 0, y = 0."""
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    centre = plane.vertices.mean(axis=0)
    n = plane.vertex_normals.mean(axis=0)
    n /= np.linalg.norm(n)
    e1 = np.cross(n, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    x, y = (plane.vertices - centre) @ e1, (plane.vertices - centre) @ e2
    theta = 0.5 * np.arctan2(y, x)
    field = nzp.fields.DirectionField(plane, np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2,
                                      symmetry=2, comb=False)
    return plane, field, centre, e1, e2


def _steps(plane, field, centre, e1, e2, x, layers):
    """On a segment across y = 0 at x, samples 0.001 apart: the step between neighbours where
    the direction flips, and the largest step elsewhere (None, 0 where it never flips)."""
    y = np.linspace(-0.4, 0.4, 801)
    s = nzp.samples.closest_points(plane, centre + x * e1 + y[:, None] * e2, field)
    flip = np.flatnonzero(np.einsum("kd,kd->k", s.directions[1:], s.directions[:-1]) < 0)
    steps = np.abs(np.diff(layers.evaluate(s, "surface", filtered=False)))
    if len(flip) != 1:
        return None, len(flip)
    return steps[flip[0]], np.delete(steps, flip[0]).max()


def test_line_field_noise_has_no_seam_along_the_comb_cut(cut):
    plane, field, centre, e1, e2 = cut
    lines = STRIPES.for_field(field)
    assert all(layer.phase == "zero" for layer in lines.layers)
    jumps = []
    for x in (-3.5, -3.0, -2.5, -2.0, -1.5, -1.0):
        at_cut, elsewhere = _steps(plane, field, centre, e1, e2, x, lines)
        assert at_cut is not None, "the segment crosses the cut once"
        assert at_cut < 1.5 * elsewhere, (x, at_cut, elsewhere)  # the cut is where nothing happens
        jump, elsewhere_random = _steps(plane, field, centre, e1, e2, x, STRIPES)
        jumps.append(jump / elsewhere_random)
    # random phases jump there: by a random amount, now and then a small one, mostly by far more
    # than a step
    assert np.median(jumps) > 10 and np.mean(np.array(jumps) > 5) >= 2 / 3, jumps
    assert _steps(plane, field, centre, e1, e2, 2.0, lines)[0] is None  # no cut where x > 0


def test_zero_phase_kernels_keep_the_statistics(cut):
    """Unit variance, as random-phase kernels have: the variance over the plane averaged over 4
    seeds within 5 % (one seed's varies by about 0.06 over this plane's 24 x 24 periods)."""
    plane = cut[0]
    s = nzp.samples.random_points(plane, 200_000, seed=2)
    axis = nzp.fields.from_axis(plane, (1.0, 0.0, 0.0))
    s = nzp.Samples(face=s.face, barycentrics=s.barycentrics, positions=s.positions, normals=s.normals,
                    directions=axis.at(s.face, s.barycentrics))
    for bandwidth in (1.0, 2.0):
        for phase in ("random", "zero"):
            var = [nzp.GaborNoise(frequency=3.0, bandwidth=bandwidth, phase=phase, seed=seed).surface(
                s.positions, s.normals, s.directions).var() for seed in (9, 10, 11, 12)]
            assert abs(np.mean(var) - 1.0) < 0.05, (bandwidth, phase, var)
    noise = nzp.GaborNoise(frequency=3.0, phase="zero")
    d = s.directions
    assert np.array_equal(noise.surface(s.positions, s.normals, d), noise.surface(s.positions, s.normals, -d))
    with pytest.raises(ValueError, match="phase must be 'random' or 'zero'"):
        nzp.GaborNoise(phase="fixed")
