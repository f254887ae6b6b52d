"""Parameter fields on layers: a painted mask decides where a layer shows.

The stack with masks is Σ wᵢ mᵢ nᵢ / sqrt(Σ (wᵢ mᵢ)²): measured here as the layers' own noises
where the masks are 0 or 1, unit variance in every region, continuity across the mask's edge,
and the same through bake, files and the command line.
"""
import json
from dataclasses import replace

import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import cli, paramfields
from noisepaint.data import bundled_mesh

BASE = nzp.Layer(frequency=6.0, isotropy=1.0, seed=1)  # the plane is 8 x 8: 48 and 128 cycles across
DETAIL = nzp.Layer(frequency=16.0, isotropy=1.0, seed=2, weight=0.8)


@pytest.fixture(scope="module")
def plane():
    return nzp.load_surface(bundled_mesh("tilted_plane"))


def disc(surface, radius=0.2, edge=0.1):
    """1 inside `radius` diagonals of the plane's centre, 0 beyond radius + edge, smoothstep
    between."""
    centre = surface.vertices.mean(axis=0)

    def mask(p):
        t = np.clip((np.linalg.norm(p - centre, axis=1) / surface.diagonal - radius) / edge, 0.0, 1.0)
        return 1.0 - t * t * (3.0 - 2.0 * t)

    return paramfields.from_function(surface, mask, "mask")


def test_a_mask_shows_the_layer_inside_and_nothing_outside(plane):
    field = disc(plane)
    masked = nzp.Layers((BASE, DETAIL)).with_field(1, "mask", field)
    s = nzp.samples.random_points(plane, 100_000, seed=4)
    m = field.at(s.face, s.barycentrics)
    got = masked.evaluate(s, "surface", filtered=False)
    base = nzp.Layers((BASE,)).evaluate(s, "surface", filtered=False)
    detail = nzp.Layers((DETAIL,)).evaluate(s, "surface", filtered=False)
    both = nzp.Layers((BASE, DETAIL)).evaluate(s, "surface", filtered=False)
    outside, inside, between = m < 1e-12, m > 1 - 1e-12, (m > 0.05) & (m < 0.95)
    assert outside.sum() > 30_000 and inside.sum() > 10_000 and between.sum() > 5_000
    assert np.abs(got[outside] - base[outside]).max() < 1e-5   # the detail adds nothing outside
    assert np.abs(got[inside] - both[inside]).max() < 1e-5     # and its full weight inside
    # between: the blend of the two layers' own noises, with the per-sample weights
    w = DETAIL.weight * m
    expect = (BASE.weight * base + w * detail) / np.sqrt(BASE.weight ** 2 + w * w)
    assert np.abs(got - expect).max() < 1e-5


def test_a_stack_with_fields_gives_the_plain_stack_bit_for_bit_where_they_are_neutral(plane):
    """Where a mask is 1 on every layer, a stack with fields sums what the stack without them
    sums, in the same order and precision: the same bits. (A painting that gains its first field
    keeps its cached texels exact where the field changes nothing.)"""
    s = nzp.samples.random_points(plane, 20_000, seed=6)
    plain = nzp.Layers((BASE, DETAIL)).evaluate(s, "surface", filtered=False, return_variance=True)
    ones = paramfields.from_function(plane, lambda p: np.ones(len(p)), "mask")
    fielded = nzp.Layers((BASE, DETAIL)).with_field(0, "mask", ones).with_field(1, "mask", ones)
    got = fielded.evaluate(s, "surface", filtered=False, return_variance=True)
    assert np.array_equal(got[0], plain[0]) and np.array_equal(got[1], plain[1])


def test_a_masked_stack_keeps_unit_variance_in_every_region(plane):
    """Over 8 realisations (seeds), the variance inside, outside and in the transition is 1
    within 5 % (one realisation's estimate over a region scatters by about 4 %)."""
    field = disc(plane)
    s = nzp.samples.random_points(plane, 100_000, seed=6)
    m = field.at(s.face, s.barycentrics)
    regions = {"outside": m < 1e-12, "inside": m > 1 - 1e-12, "between": (m > 0.05) & (m < 0.95)}
    found = {name: [] for name in regions}
    for seed in range(8):
        stack = nzp.Layers((replace(BASE, seed=10 + seed), replace(DETAIL, seed=20 + seed)))
        v = stack.with_field(1, "mask", field).evaluate(s, "surface", filtered=False)
        for name, region in regions.items():
            found[name].append(v[region].var())
    for name, variances in found.items():
        assert abs(np.mean(variances) - 1.0) < 0.05, (name, variances)


def test_the_mask_edge_is_continuous(plane):
    """Along a line across the soft edge, the masked stack steps no more between neighbours
    than the unmasked stack does (band-limited noise: steps scale with the spacing)."""
    field = disc(plane, radius=0.2, edge=0.15)
    centre = plane.vertices.mean(axis=0)
    ends = plane.vertices[np.argsort(np.linalg.norm(plane.vertices - centre, axis=1))[[0, -1]]]
    points = ends[0] + np.linspace(0.0, 1.0, 4000)[:, None] * (ends[1] - ends[0])
    s = nzp.samples.closest_points(plane, points)
    face, bary = s.face, s.barycentrics
    masked = nzp.Layers((BASE, DETAIL)).with_field(1, "mask", field).evaluate(s, "surface", filtered=False)
    plain = nzp.Layers((BASE, DETAIL)).evaluate(s, "surface", filtered=False)
    m = field.at(face, bary)
    assert m.max() > 1 - 1e-9 and m.min() < 1e-9  # the line crosses the whole edge
    assert np.abs(np.diff(masked)).max() < 1.5 * np.abs(np.diff(plain)).max()


def test_a_single_masked_layer_is_the_mean_where_hidden(plane):
    field = disc(plane)
    s = nzp.samples.random_points(plane, 50_000, seed=5)
    m = field.at(s.face, s.barycentrics)
    v, var = nzp.Layers((DETAIL,)).with_field(0, "mask", field).evaluate(s, "surface", return_variance=True,
                                                                         filtered=False)
    hidden = m <= 0.0
    assert hidden.sum() > 10_000 and np.all(v[hidden] == 0.0) and np.all(var[hidden] == 1.0)
    assert abs(v[~hidden].var() - 1.0) < 0.1  # one realisation over the disc


def test_a_masked_bake_is_the_base_bake_outside_the_mask(plane):
    field = disc(plane)
    masked = nzp.bake(plane, nzp.Layers((BASE, DETAIL)).with_field(1, "mask", field), size=128)
    base = nzp.bake(plane, nzp.Layers((BASE,)), size=128)
    both = nzp.bake(plane, nzp.Layers((BASE, DETAIL)), size=128)
    tex = nzp.samples.texels(plane, 128, 128)
    m = np.full(128 * 128, np.nan)
    m[tex.index] = field.at(tex.samples.face, tex.samples.barycentrics)
    m = m.reshape(128, 128)
    assert np.abs(masked.value - base.value)[m == 0.0].max() < 1e-5
    assert np.abs(masked.value - both.value)[m == 1.0].max() < 1e-5
    assert (m == 0.0).sum() > 4000 and (m == 1.0).sum() > 1000


def test_fields_go_through_layers_files_and_the_command_line(plane, tmp_path):
    stack = nzp.Layers((BASE, DETAIL)).with_field(1, "mask", disc(plane))
    path = stack.save(tmp_path / "stack.json")
    assert json.loads(path.read_text())["layers"][1]["fields"] == {"mask": "layer1_mask"}
    back = nzp.Layers.load(path).bind(plane)
    assert np.array_equal(back.fields[1]["mask"].values, stack.fields[1]["mask"].values) and not back.fields[0]
    code = cli.main(["bake", "tilted_plane", "--layers", str(path), "--size", "64", "-q",
                     "-o", str(tmp_path / "masked.exr")])
    assert code == 0
    from noisepaint import texio

    baked = texio.read_image(tmp_path / "masked.exr")[..., 0]
    expect = nzp.bake(plane, stack, size=64).value
    assert np.abs(baked - expect).max() < 2e-3  # half floats in the EXR


def test_bad_fields_are_refused_naming_them(plane, tmp_path):
    n = len(plane.vertices)
    stack = nzp.Layers((BASE, DETAIL))
    cases = [
        (lambda: stack.with_field(1, "mask", np.ones((n, 2))), r"layers\[1\]\.mask must be one value per vertex"),
        (lambda: stack.with_field(1, "mask", np.r_[np.nan, np.ones(n - 1)]), r"mask must be finite: vertex 0"),
        (lambda: stack.with_field(1, "mask", np.full(n, 1.5)), r"mask must lie in \[0, 1\]"),
        (lambda: stack.with_field(1, "orientation", np.ones(n)), r"unknown parameter field 'orientation'"),
        (lambda: stack.with_field(2, "mask", np.ones(n)), r"layer index must be in \[0, 1\]"),
        (lambda: stack.with_field(1, "mask", np.ones(n - 1)).bind(plane), r"has %d values, the mesh" % (n - 1)),
        (lambda: stack.with_field(1, "mask", np.ones(n)).evaluate(nzp.samples.random_points(plane, 10), "surface",
                                                                  filtered=False),
         r"bind the stack to its surface first"),
        (lambda: stack.with_field(1, "mask", disc(plane)).evaluate(
            nzp.Samples(positions=plane.vertices, normals=plane.vertex_normals), "surface", filtered=False),
         "need the samples' face and barycentrics"),
    ]
    for make, message in cases:
        with pytest.raises(ValueError, match=message):
            make()
    (tmp_path / "s.json").write_text(json.dumps({"layers": [{"frequency": 4, "fields": {"mask": "m"}}]}))
    with pytest.raises(FileNotFoundError, match=r"s\.npz, which does not exist"):
        nzp.Layers.load(tmp_path / "s.json")
    np.savez(tmp_path / "s.npz", other=np.ones(n))
    with pytest.raises(ValueError, match=r"names array 'm', which the arrays file does not hold"):
        nzp.Layers.load(tmp_path / "s.json")


def test_saving_a_stack_writes_both_files_or_neither(plane, tmp_path, monkeypatch):
    old = nzp.Layers((BASE, DETAIL)).with_field(1, "mask", disc(plane))
    path = old.save(tmp_path / "stack.json")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert sorted(before) == ["stack.json", "stack.npz"]
    new = nzp.Layers((BASE, DETAIL)).with_field(1, "mask", disc(plane, radius=0.1))
    real = type(path).write_text

    def full(self, *args, **kwargs):  # the JSON, written after the arrays, meets a full disk
        if self.suffix == ".json":
            raise OSError(28, "No space left on device")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(type(path), "write_text", full)
    with pytest.raises(OSError, match=r"cannot write .*stack\.json: no space left on device"):
        new.save(path)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # no temporary left either


def test_brush_dabs_paint_and_erase_with_a_smooth_falloff(plane):
    centre = plane.vertices.mean(axis=0)
    radius = 0.15 * plane.diagonal
    field = paramfields.constant(plane, 0.0, "mask").with_dab(centre, radius, 1.0)
    r = np.linalg.norm(plane.vertices - centre, axis=1) / radius
    assert np.all(field.values[r >= 1] == 0.0) and field.values[np.argmin(r)] > 0.99
    # the falloff is (1 - t^2)^2: monotone in the distance, with no step at the rim
    order = np.argsort(r)
    assert np.all(np.diff(field.values[order]) <= 1e-12)
    near_rim = (r > 0.95) & (r < 1.0)
    assert near_rim.any() and field.values[near_rim].max() < 0.01
    half = field.with_dab(centre, radius, 0.0, strength=0.5)  # erasing at half strength
    assert abs(half.values[np.argmin(r)] - 0.5 * field.values[np.argmin(r)]) < 0.01
    finer = paramfields.constant(plane, 1.0, "frequency").with_dab(centre, radius, 4.0)
    assert finer.range == (1.0, pytest.approx(4.0, abs=0.05))
    for kwargs, message in [(dict(radius=0.0), "radius must be > 0"), (dict(value=2.0), r"must lie in \[0, 1\]"),
                            (dict(strength=1.5), r"strength must be in \[0, 1\]")]:
        args = dict(centre=centre, radius=radius, value=1.0) | kwargs
        with pytest.raises(ValueError, match=message):
            field.with_dab(**args)


def test_texel_field_reads_its_texels_and_checks_input(tmp_path):
    """A painted image read through the corner uvs: at texel centres it gives the texels, at any
    sample the bilinear blend; through Layers a mask per texel weighs the layer as a vertex mask
    does. Bad images are refused naming what is wrong; a layers file refuses to hold one."""
    from noisepaint.paramfields import TexelField, bilinear

    plane = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
    uvs = plane.uvs[plane.uv_faces]
    img = np.random.default_rng(0).random((16, 16)).astype(np.float32)
    f = TexelField(plane, uvs, img, "mask")
    ys, xs = np.mgrid[0:16, 0:16]
    uv = np.c_[(xs.ravel() + 0.5) / 16, 1 - (ys.ravel() + 0.5) / 16]
    assert np.allclose(bilinear(img, uv), img.ravel())
    s = nzp.samples.random_points(plane, 500, seed=1)
    direct = bilinear(img, np.einsum("kc,kcd->kd", s.barycentrics, uvs[s.face]))
    assert np.allclose(f.at(s.face, s.barycentrics), direct)
    assert f.range == (float(img.min()), float(img.max()))
    # a constant mask of 0.5 on one of two layers: the same as a vertex mask of 0.5
    stack = nzp.Layers((nzp.Layer(0.7, isotropy=1.0, seed=1), nzp.Layer(1.3, isotropy=1.0, seed=2)))
    by_texel = stack.with_field(0, "mask", TexelField(plane, uvs, np.full((8, 8), 0.5), "mask")).bind(plane)
    by_vertex = stack.with_field(0, "mask", paramfields.constant(plane, 0.5, "mask")).bind(plane)
    assert np.abs(by_texel.evaluate(s, "surface", filtered=False) -
                  by_vertex.evaluate(s, "surface", filtered=False)).max() < 1e-6
    for bad, message in ((img + 2, "mask must lie in"), (np.full((4, 4), np.nan), "finite"),
                         (np.ones(5), r"an image \(height, width\)")):
        with pytest.raises(ValueError, match=message):
            TexelField(plane, uvs, bad, "mask")
    with pytest.raises(ValueError, match=r"\(faces, 3, 2\)"):
        TexelField(plane, uvs[:3], img, "mask")
    with pytest.raises(ValueError, match="painted per texel"):
        by_texel.save(tmp_path / "never.json")
    assert not (tmp_path / "never.json").exists()


def test_a_repainted_texel_field_carries_its_voxels_exactly():
    """TexelField.repainted redoes only the voxels whose lookups read the changed texels and
    their dilated bounds around them: its voxels must equal a field made afresh from the new
    image, bit for bit (values, bounds, range), and the voxels it reports changed must be
    exactly those whose values differ, with their distance to the surface. Two dabs in a row
    (a stroke) and a new reach (another box size: made afresh from the carried values) too."""
    from noisepaint.paramfields import TexelField

    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    uvs = plane.uvs[plane.uv_faces]
    image = np.ones((64, 64), np.float32)
    field = TexelField(plane, uvs, image, "frequency")
    reach = 0.05 * plane.diagonal
    assert field.repainted(image, [0])[1] is None  # no voxels made yet: nothing to compare
    field.voxels(reach)
    ys, xs = np.mgrid[0:64, 0:64]
    for cx, cy, value in ((20, 30, 2.0), (28, 34, 0.5)):
        disc = np.flatnonzero(((xs - cx) ** 2 + (ys - cy) ** 2 < 36).ravel())
        image = image.copy()
        image.reshape(-1)[disc] = value
        old = field.voxels(reach).values.copy()
        new, points, depths = field.repainted(image, disc)
        fresh = TexelField(plane, uvs, image, "frequency").voxels(reach)
        got = new.voxels(reach)
        for name in ("values", "low", "high"):
            assert np.array_equal(getattr(got, name), getattr(fresh, name)), name
        assert (got.lo, got.hi) == (fresh.lo, fresh.hi) == (float(image.min()), float(image.max()))
        assert np.array_equal(field.voxels(reach).values, old)  # the old field's voxels untouched
        differ = np.argwhere(got.values != old)
        assert len(differ) > 0
        centres = fresh.origin + fresh.spacing * differ
        assert np.allclose(np.sort(points, axis=0), np.sort(centres, axis=0))
        assert np.allclose(depths, plane.locate(points).distance, atol=1e-9)
        field = new
    wider = 1.7 * reach
    assert np.array_equal(field.voxels(wider).low, TexelField(plane, uvs, image, "frequency").voxels(wider).low)


@pytest.mark.parametrize("shape", [(1, 1, 1), (1, 6, 1), (7, 1, 3), (9, 10, 11), (40, 3, 70), (33, 34, 35)])
def test_the_fast_dilation_is_the_reference_bit_for_bit(shape):
    """The bounds a voxel field keeps (the C++ van Herk / Gil-Werman passes) against scipy's
    minimum and maximum filters: equal for half-widths from none to wider than the grid, on
    random values and on plateaus (ties), whatever the grid's shape."""
    rng = np.random.default_rng(sum(shape))
    for values in (rng.random(shape, np.float32), np.floor(4 * rng.random(shape, np.float32))):
        for r in (0, 1, 2, 3, 5, 8, 50):
            low, high = paramfields._dilated(values, r)
            ref_low, ref_high = paramfields.dilated_reference(values, r)
            assert low.dtype == high.dtype == np.float32 and low.shape == values.shape
            assert np.array_equal(low, ref_low) and np.array_equal(high, ref_high), (shape, r)
    sliced = rng.random((20, 30, 40), np.float32)[2:15, ::2, 5:31]  # a slab: not contiguous
    assert np.array_equal(paramfields._dilated(sliced, 4)[1], paramfields.dilated_reference(sliced, 4)[1])
    with pytest.raises(ValueError, match="half-width"):
        nzp._core.dilate_min_max(np.zeros((2, 2, 2), np.float32), -1)


def test_a_mask_that_rounds_to_almost_zero_hides_its_layer(plane):
    """A lone layer is normalised back to full strength wherever its mask is above 0, so a mask
    read as 1e-14 beside painted texels (bilinear rounding) would show it in full where the
    painter hid it: masks at or below MASK_HIDDEN (1e-6) hide the layer, in the evaluator and
    the paint canvas alike."""
    s = nzp.samples.random_points(plane, 2000, seed=3)
    n = len(plane.vertices)
    for tiny, shown in ((1e-14, False), (1e-9, False), (1e-3, True)):
        stack = nzp.Layers((BASE,)).with_field(0, "mask", np.full(n, tiny)).bind(plane)
        v, var = stack.evaluate(s, "surface", filtered=False, return_variance=True)
        if shown:
            assert np.abs(v).max() > 1.0
        else:
            assert np.abs(v).max() == 0.0 and np.all(var == 1.0), tiny
    assert paramfields.mask_weights([0.0, 1e-14, 1e-6, 2e-6]).tolist() == [0.0, 0.0, 0.0, 2e-6]
