"""The sample record, its samplers and the one evaluator."""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import samples as S


@pytest.fixture(scope="module")
def capsule():
    return nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))


def test_samples_check_shapes_and_name_the_array():
    pts = np.zeros((5, 3))
    with pytest.raises(ValueError, match=r"normals must have shape \(5, 3\) to match the samples, got \(4, 3\)"):
        S.Samples(positions=pts, normals=np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"footprints must have shape \(5, 3, 2\)"):
        S.Samples(positions=pts, footprints=np.zeros((5, 2, 2)))
    with pytest.raises(ValueError, match="face must be a \\(n,\\) integer array"):
        S.Samples(face=np.zeros(5), positions=pts)
    with pytest.raises(ValueError, match="at least one array"):
        S.Samples()
    s = S.Samples(positions=pts.tolist(), uvs=np.zeros((5, 2), np.float32))
    assert len(s) == 5 and s.positions.dtype == np.float64 and s.uvs.dtype == np.float64


def test_take_and_shifted(capsule):
    tex = S.texels(capsule, 32, 32)
    s = tex.samples
    sub = s.take(np.arange(0, len(s), 7))
    assert len(sub) == len(range(0, len(s), 7)) and np.array_equal(sub.positions, s.positions[::7])
    moved = s.shifted(0.25, -0.5)
    assert np.allclose(moved.positions, s.positions + s.footprints @ [0.25, -0.5])
    assert np.allclose(moved.uvs, s.uvs + [0.25 / 32, 0.5 / 32])
    assert moved.normals is s.normals


def test_texels_cover_the_image_and_agree_band_by_band(capsule):
    whole = S.texels(capsule, 96, 64)
    assert whole.index.max() < 96 * 64 and len(np.unique(whole.index)) == len(whole)
    assert set(np.unique(whole.cover)) <= {1, 2}
    parts = [S.texels(capsule, 96, 64, rows=(y, min(64, y + 10))) for y in range(0, 64, 10)]
    index = np.concatenate([p.index for p in parts])
    assert np.array_equal(np.sort(index), np.sort(whole.index))
    order = np.argsort(index)
    pos = np.concatenate([p.samples.positions for p in parts])[order]
    assert np.array_equal(pos, whole.samples.positions[np.argsort(whole.index)])
    with pytest.raises(ValueError, match="rows must be"):
        S.texels(capsule, 96, 64, rows=(10, 80))
    with pytest.raises(nzp.SurfaceError, match="has no uvs: texels needs them"):
        S.texels(nzp.load_surface(nzp.data.bundled_mesh("sphere")), 16, 16)


def test_texels_near_a_point_are_exactly_those_within_the_radius(capsule):
    tex = S.texels(capsule, 128, 128)
    rng = np.random.default_rng(2)
    for centre in tex.samples.positions[rng.choice(len(tex), 5, replace=False)]:
        for radius in (0.0, 0.05, 0.3):
            near = tex.near(centre, radius)
            d = np.linalg.norm(tex.samples.positions - centre, axis=1)
            assert np.array_equal(np.sort(near.index), np.sort(tex.index[d <= radius]))
            assert np.array_equal(near.samples.positions, tex.samples.positions[np.isin(tex.index, near.index)])
    with pytest.raises(ValueError, match="radius must be >= 0"):
        tex.near(centre, -1.0)
    with pytest.raises(ValueError, match="point must be 3 finite numbers"):
        tex.near((0, np.nan, 0), 1.0)


def test_vertex_samples_sit_on_their_faces(capsule):
    v = S.vertices(capsule)
    assert len(v) == len(capsule.vertices)
    on = v.face >= 0
    corners = capsule.vertices[capsule.faces[v.face[on]]]
    assert np.allclose(np.einsum("kc,kcd->kd", v.barycentrics[on], corners), v.positions[on])
    uv_corners = capsule.uvs[capsule.uv_faces[v.face[on]]]
    assert np.allclose(np.einsum("kc,kcd->kd", v.barycentrics[on], uv_corners), v.uvs[on])
    # footprints span the tangent plane, half the mean incident edge long
    assert np.allclose(np.einsum("kd,kdj->kj", v.normals, v.footprints), 0.0, atol=1e-12)


def test_pixels_carry_what_each_domain_reads(capsule):
    cam = nzp.Camera.framing(capsule, 48, 36)
    hits = nzp.raycast.pixels(capsule, cam, uv=True, face_jacobians=nzp.fields.uv_jacobians(capsule))
    s = hits.samples
    assert len(s) == len(hits.index) > 0
    assert s.uvs.shape == (len(s), 2) and s.uv_footprints.shape == (len(s), 2, 2)
    # the uv footprint maps the pixel's surface footprint back to uv: D uv_fp = fp on the plane
    D = capsule.uv_to_surface[s.face]
    assert np.allclose(D @ s.uv_footprints, s.footprints, atol=1e-9 * np.abs(s.footprints).max())
    assert s.uv_jacobians.shape == (len(s), 2, 2)


def test_the_evaluator_equals_the_noise_it_stacks(capsule):
    """One layer: Layers.evaluate is GaborNoise's call on the samples' arrays; two layers: their
    weighted sum over sqrt(sum w^2); the variance combines with the weights squared."""
    tex = S.texels(capsule, 64, 64, face_jacobians=nzp.fields.uv_jacobians(capsule))
    s = tex.samples
    one = nzp.Layers.single(frequency=3.0, isotropy=1.0, seed=3)
    noise = one.layers[0].noise()
    assert np.array_equal(one.evaluate(s, "solid"), noise.solid(s.positions, footprints=s.footprints))
    assert np.array_equal(one.evaluate(s, "surface", filtered=False), noise.surface(s.positions, s.normals))
    assert np.array_equal(one.evaluate(s, "uv"), noise.uv(s.uvs, jacobians=s.uv_jacobians, footprints=s.uv_footprints))
    assert np.array_equal(one.evaluate(s, "uv", compensate=False, filtered=False), noise.uv(s.uvs))
    two = nzp.Layers((nzp.Layer(3.0, isotropy=1.0, seed=3, weight=2.0), nzp.Layer(6.0, isotropy=1.0, seed=4)))
    a, va = two.layers[0].noise().solid(s.positions, footprints=s.footprints, return_variance=True)
    b, vb = two.layers[1].noise().solid(s.positions, footprints=s.footprints, return_variance=True)
    v, var = two.evaluate(s, "solid", return_variance=True)
    assert np.allclose(v, (2 * a + b) / np.sqrt(5.0), atol=1e-6)
    assert np.allclose(var, (4 * va + vb) / 5.0, atol=1e-6)


def test_models_are_built_once_per_layer():
    layer = nzp.Layer(4.0, orientation=[1.0, 2.0, 3.0], isotropy=0.3, seed=5)
    assert layer.orientation == (1.0, 2.0, 3.0)  # a tuple: the layer hashes
    assert layer.noise() is layer.noise() is nzp.Layer(4.0, orientation=(1, 2, 3), isotropy=0.3, seed=5).noise()
    assert layer.noise(0.25) is not layer.noise()


def test_the_evaluator_says_what_the_samples_lack(capsule):
    layers = nzp.Layers.single(frequency=3.0, isotropy=1.0)
    pts = S.Samples(positions=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="surface noise needs the samples' normals"):
        layers.evaluate(pts, "surface", filtered=False)
    with pytest.raises(ValueError, match=r"solid noise needs the samples' footprints \(filtering; or filtered=False\)"):
        layers.evaluate(pts, "solid")
    with pytest.raises(ValueError, match="uv noise needs the samples' uvs"):
        layers.evaluate(pts, "uv")
    uv = S.Samples(uvs=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="uv noise needs the samples' uv_jacobians"):
        layers.evaluate(uv, "uv", filtered=False)
    aligned = nzp.Layers.single(frequency=3.0)
    with pytest.raises(ValueError, match="needs the samples' directions"):
        aligned.evaluate(S.Samples(positions=np.zeros((3, 3)), normals=np.ones((3, 3))), "surface", filtered=False)
    with pytest.raises(ValueError, match="domain must be one of"):
        layers.evaluate(pts, "volume", filtered=False)
    with pytest.raises(ValueError, match="resolve the stack first"):
        nzp.Layers.preset("granite").evaluate(pts, "solid", filtered=False)


def test_closest_points_lie_on_the_surface_with_its_normals_and_field(capsule):
    surface = capsule
    rng = np.random.default_rng(2)
    on = nzp.samples.random_points(surface, 500, seed=3)
    off = on.positions + 0.01 * on.normals * rng.uniform(-1, 1, (500, 1))  # just off the surface
    field = nzp.fields.from_axis(surface, (0.0, 1.0, 0.0))
    s = nzp.samples.closest_points(surface, off, field)
    assert np.abs(s.positions - on.positions).max() < 2e-3  # back onto the surface
    assert np.allclose(np.linalg.norm(s.normals, axis=1), 1.0)
    assert (np.einsum("kd,kd->k", s.normals, on.normals) > 0.99).all()
    assert s.uvs.shape == (500, 2) and np.allclose(s.directions, field.at(s.face, s.barycentrics))
