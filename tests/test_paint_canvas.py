"""Painting without a window: what a dab reaches, what it changes, undo and redo, combing.

The canvas's cached recombination is checked against the readable evaluator (Layers.evaluate
with the painted masks as texel fields), and a frequency dab's local re-evaluation against a
full one, so that the shortcuts the paint window takes are measured, not assumed.
"""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint.noise.layers import Layer
from noisepaint.paint.brush import Reach, Spacing, falloff, triangle_distances
from noisepaint.paint.canvas import Canvas, PaintLayer
from noisepaint.paint import nearby
from noisepaint.paint.history import History, Change
from noisepaint.paramfields import bilinear

from paint_meshes import slab, two_sheets

DOWN = np.array([0.0, 0.0, -1.0])  # the camera looks down at the +z faces


def _layers(frequency=12.0, n=2, isotropy=1.0):
    return [PaintLayer(Layer(frequency * (1 + k), isotropy=isotropy, seed=k), "surface", f"layer {k + 1}")
            for k in range(n)]


@pytest.fixture(scope="module")
def sheets():
    return Canvas(two_sheets(), _layers(), 128, threads=1)


def _face_at(surface, point):
    return int(surface.locate(np.asarray(point, float)[None]).face[0])


def test_triangle_distance_against_dense_sampling():
    rng = np.random.default_rng(1)
    tri = rng.normal(size=(200, 3, 3))
    p = rng.normal(size=3)
    d = triangle_distances(p, tri[:, 0], tri[:, 1], tri[:, 2])
    # the closest of many points spread over each triangle: never nearer than the exact distance
    u, v = np.meshgrid(np.linspace(0, 1, 81), np.linspace(0, 1, 81))
    keep = u + v <= 1
    u, v = u[keep], v[keep]
    pts = tri[:, None, 0] + u[None, :, None] * (tri[:, None, 1] - tri[:, None, 0]) + \
        v[None, :, None] * (tri[:, None, 2] - tri[:, None, 0])
    sampled = np.linalg.norm(pts - p, axis=2).min(axis=1)
    assert (sampled >= d - 1e-9).all()
    edge = np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1).max()
    assert np.abs(sampled - d).max() < edge / 40


def test_falloff_and_dab_spacing():
    assert falloff(np.array([0.0]))[0] == 1.0 and falloff(np.array([1.0]))[0] == 0.0
    t = np.linspace(0, 1, 101)
    assert (np.diff(falloff(t)) <= 0).all()
    # points 0.01 apart along a path: a dab at the start, then every 0.3 of the way
    path = np.c_[np.linspace(0, 1, 101), np.zeros(101), np.zeros(101)]
    spacing = Spacing(0.3)
    dabs = [p for p in path if spacing.take(p)]
    assert np.allclose(np.array(dabs)[:, 0], [0.0, 0.3, 0.6, 0.9], atol=0.011)
    # leaving the mesh and coming back starts afresh with a dab
    spacing.lift()
    assert spacing.take(np.array([5.0, 0, 0])) and not spacing.take(np.array([5.1, 0, 0]))


def test_dab_stays_on_the_part_under_the_cursor(sheets):
    """The two sheets are 0.1 apart and the radius 0.2: the ball reaches the lower sheet, the dab
    must not (it is a separate part)."""
    c = sheets
    s = c.surface
    centre = np.array([0.5, 0.5, 0.0])
    rows, w = c.dab_rows(centre, _face_at(s, centre), DOWN, 0.2)
    pos = c.texels.samples.positions[rows]
    assert len(rows) > 50
    assert np.abs(pos[:, 2]).max() < 1e-9                    # the top sheet only
    assert np.linalg.norm(pos - centre, axis=1).max() < 0.2   # within the radius
    ball = np.linalg.norm(c.texels.samples.positions - centre, axis=1) < 0.2
    assert (c.texels.samples.positions[ball, 2] < -0.05).sum() > 50  # the ball did hold lower texels
    assert np.all(w > 0) and w.max() > 0.95


def test_dab_does_not_paint_through_to_the_back_faces():
    """On a closed slab 0.1 thick, a dab of radius 0.2 on the top reaches its bottom through the
    walls, which face away from the camera: nothing below the top is painted."""
    surface = slab(12)
    reach = Reach(surface)
    centre = np.array([0.5, 0.5, 0.0])
    faces = reach.faces(centre, _face_at(surface, centre), DOWN, 0.2)
    n = surface.face_normals[faces]
    assert len(faces) > 4
    assert np.allclose(n[:, 2], 1.0)  # only faces looking up at the camera
    # near an edge of the top, the walls beyond it face sideways: not reached either
    edge = np.array([0.98, 0.5, 0.0])
    faces = reach.faces(edge, _face_at(surface, edge), DOWN, 0.2)
    assert np.allclose(surface.face_normals[faces][:, 2], 1.0)


def test_mask_dab_changes_only_what_it_reaches(sheets):
    c = Canvas(sheets.surface, _layers(), 128, threads=1)
    before_value = c.value_image().copy()
    before_rgb = c.rgb.copy()
    centre = np.array([0.3, 0.6, 0.0])
    rows, w = c.dab_rows(centre, _face_at(c.surface, centre), DOWN, 0.15)
    rec = c.stroke("erase")
    c.dab(0, "erase", centre, _face_at(c.surface, centre), DOWN, 0.15, 1.0, recorder=rec)
    c.end_stroke(rec)
    after = c.value_image()
    touched = np.zeros(c.size * c.size, bool)
    touched[c.texels.index[rows]] = True
    changed = (after != before_value).ravel()
    assert changed.any() and not (changed & ~touched).any()   # nothing beyond the dab moved
    rgb_changed = (c.rgb != before_rgb).any(axis=2).ravel()
    covered = c.row_of_pixel >= 0
    assert not (rgb_changed & covered & ~touched).any()
    # the mask follows the falloff, 1 - w for an erase at full strength, and weighs layer 0
    mask = c.image(0, "mask").ravel()[c.texels.index[rows]]
    assert np.allclose(mask, 1.0 - w, atol=1e-6)
    n0, n1 = c.noise[0][rows], c.noise[1][rows]
    expected = (mask * n0 + n1) / np.sqrt(mask ** 2 + 1.0)
    assert np.abs(after.ravel()[c.texels.index[rows]] - expected).max() < 1e-5
    centre_row = np.argmax(w)  # at the centre layer 0 is all but gone
    assert abs(after.ravel()[c.texels.index[rows[centre_row]]] - n1[centre_row]) < 0.05


def test_canvas_recombination_matches_the_evaluator(sheets):
    """The canvas recombines cached per-layer noise with the masks; Layers.evaluate with the masks
    as texel fields (bilinear lookups at the texels' uvs) must give the same values."""
    c = Canvas(sheets.surface, _layers(n=3), 128, threads=1)
    s = c.surface
    rec = c.stroke("paint")
    for k, (x, y) in enumerate(((0.3, 0.3), (0.6, 0.5), (0.5, 0.7))):
        centre = np.array([x, y, 0.0])
        c.dab(k, "mask" if k else "erase", centre, _face_at(s, centre), DOWN, 0.2, 0.7, recorder=rec)
    c.end_stroke(rec)
    value, var = c.combined()
    ref, ref_var = c.layers_stack().evaluate(c._samples(None), "surface", return_variance=True, threads=1)
    assert np.abs(value - ref).max() < 2e-5
    assert np.abs(var - ref_var).max() < 2e-5


def test_undo_and_redo_restore_exact_states(sheets):
    c = Canvas(sheets.surface, _layers(), 128, threads=1)
    s = c.surface
    states = [(c.rgb.copy(), {k: v.copy() for k, v in c.images.items()})]
    for k, (x, brush) in enumerate(((0.3, "mask"), (0.5, "erase"), (0.7, "mask"))):
        rec = c.stroke(brush)
        for y in np.linspace(0.3, 0.7, 9):
            centre = np.array([x, y, 0.0])
            c.dab(k % 2, brush, centre, _face_at(s, centre), DOWN, 0.1, 0.8, recorder=rec)
        c.end_stroke(rec)
        states.append((c.rgb.copy(), {key: v.copy() for key, v in c.images.items()}))

    def same(state):
        rgb, images = state
        return np.array_equal(c.rgb, rgb) and images.keys() == c.images.keys() and \
            all(np.array_equal(images[key], c.images[key]) for key in images)

    for back in range(3, 0, -1):
        assert c.undo() is not None
        assert same(states[back - 1]), f"undo to state {back - 1}"
    assert c.undo() is None
    for forward in range(1, 4):
        assert c.redo() is not None
        assert same(states[forward]), f"redo to state {forward}"
    assert c.redo() is None
    # a new stroke after an undo drops the redo steps
    c.undo()
    rec = c.stroke("mask")
    centre = np.array([0.5, 0.5, 0.0])
    c.dab(1, "erase", centre, _face_at(s, centre), DOWN, 0.1, 0.5, recorder=rec)
    c.end_stroke(rec)
    assert c.redo() is None


def test_history_keeps_fifty_steps_in_bounded_memory():
    h = History(min_steps=50, max_bytes=1 << 20)
    for j in range(120):
        idx = np.arange(j * 1000, j * 1000 + 4000, dtype=np.int32)
        h.push(Change(f"s{j}", {(1, "mask"): (idx, np.zeros(4000, np.float32), np.ones(4000, np.float32))}))
    assert len(h.undo_steps) == 50                   # 50 steps of 48 kB exceed 1 MB: the floor holds
    assert h.undo_steps[-1].label == "s119" and h.undo_steps[0].label == "s70"
    small = History(min_steps=50, max_bytes=1 << 30)
    for j in range(120):
        small.push(Change(f"s{j}", {(1, "mask"): (np.arange(10, dtype=np.int32), np.zeros(10, np.float32),
                                                  np.ones(10, np.float32))}))
    assert len(small.undo_steps) == 120              # within the budget nothing is dropped


def test_points_within_reach_of_changed_voxels_match_brute_force(monkeypatch):
    """nearby.within (a distance transform of the voxel lattice, queried exactly only where its
    bounds straddle a hop) must give exactly the points within their hop of some voxel centre:
    against every distance computed, for points near and far, per-point hops, off-lattice
    centres, a lattice too large for the transform, and a query without one."""
    from scipy.spatial.distance import cdist

    rng = np.random.default_rng(11)
    h = 0.02
    ijk = rng.integers(0, 25, (4000, 3))
    ijk = ijk[np.linalg.norm(ijk - 12, axis=1) < 10]
    ijk[:, 2] //= 5  # a slab of voxels, as beneath a dab
    centres = np.array([0.31, -0.27, 0.05]) + h * ijk
    points = centres.mean(axis=0) + rng.normal(0.0, 0.25, (20000, 3))
    hops = rng.uniform(0.05, 0.15, len(points))
    want = cdist(points, centres).min(axis=1) <= hops
    assert 0.05 < want.mean() < 0.95
    assert np.array_equal(nearby.within(centres, h, points, hops), want)
    assert np.array_equal(nearby.within(centres, None, points, hops), want)
    shifted = centres + rng.uniform(-0.4, 0.4, centres.shape) * h  # not on the lattice: still exact
    assert np.array_equal(nearby.within(shifted, h, points, hops), cdist(points, shifted).min(axis=1) <= hops)
    monkeypatch.setattr(nearby, "_MAX_LATTICE", 1000)
    assert np.array_equal(nearby.within(centres, h, points, hops), want)
    assert not nearby.within(np.empty((0, 3)), h, points, hops).any()
    assert nearby.within(centres, h, np.empty((0, 3)), np.empty(0)).shape == (0,)
    # ties and degenerate hops: a centre itself at hop 0 is within, a point between two is not;
    # a NaN hop or a non-finite point never is
    probe = np.r_[centres[:3], centres[:1] + 0.5 * h, [[np.nan, 0.0, 0.0]], [[np.inf, 0.0, 0.0]]]
    got = nearby.within(centres, h, probe, np.r_[0.0, 0.0, np.nan, 0.0, 1.0, 1.0])
    assert got.tolist() == [True, True, False, False, False, False]
    for trial in range(40):  # small random lattices, one hop for all points or one each
        g = rng.uniform(0.01, 0.2)
        lattice = rng.integers(-20, 20, (rng.integers(1, 200), 3)) * g
        near = rng.uniform(-25 * g, 25 * g, (400, 3))
        reach = rng.uniform(0, 8 * g, 400) if trial % 2 else np.full(400, rng.uniform(0, 6 * g))
        assert np.array_equal(nearby.within(lattice, g, near, reach), cdist(near, lattice).min(axis=1) <= reach)


def test_frequency_dab_reevaluates_everything_it_changes():
    """After each frequency dab, and after each undo, the cached noise must equal a fresh
    evaluation of the layer at every texel, and a bake's (fields made afresh, their voxels
    built whole): the re-evaluated region reaches as far as the changed kernels (farther for a
    lower frequency, whose kernels are wider). Once the field has voxels, a dab re-evaluates only
    around the voxels it changed, a region smaller than the changed texels grown by the
    conservative reach."""
    layer = [PaintLayer(Layer(12.0, isotropy=1.0), "surface", "one")]
    c = Canvas(two_sheets(n=8), layer, 128, threads=2)
    s = c.surface
    plain = c.noise[0].copy()
    scheduled = []
    schedule = c._schedule
    c._schedule = lambda k, rows: (scheduled.append(rows), schedule(k, rows))

    def check(when):
        fresh, _ = c.evaluate_layer(0)
        assert np.abs(fresh - c.noise[0]).max() < 1e-5, when
        baked = c.layers_stack().evaluate(c._samples(None), "surface", filtered=c.filtered)
        assert np.abs(baked - c.combined()[0]).max() < 1e-5, when

    for x, scale, radius in ((0.4, 2.0, 0.15), (0.65, 0.5, 0.15), (0.3, 1.5, 0.1)):
        centre = np.array([x, 0.5, 0.0])
        rec = c.stroke("frequency")
        scheduled.clear()
        c.dab(0, "frequency", centre, _face_at(s, centre), DOWN, radius, 1.0, scale, recorder=rec)
        c.end_stroke(rec)
        check(f"after the x{scale} dab")
    d = np.linalg.norm(c.texels.samples.positions - centre, axis=1)
    conservative = np.count_nonzero(d <= 0.1 + c._reach(0))
    assert scheduled[-1] is not None and 0 < len(scheduled[-1]) < 0.8 * conservative
    field = c.image(0, "frequency").ravel()[c.texels.index]
    assert field.max() > 1.9 and field.min() < 0.55
    for step in ("x1.5", "x0.5"):
        c.undo()
        check(f"after undoing the {step} dab")
    c.undo()
    assert c.image(0, "frequency") is None
    assert np.abs(c.noise[0] - plain).max() < 1e-5


def test_deferred_frequency_strokes_reevaluate_what_all_their_dabs_change():
    """As the window paints: the canvas defers its re-evaluations, a stroke lays several dabs
    that only paint (the field is refreshed once, when the stroke ends: the field's voxels not
    yet made in the first stroke), then a second stroke over the evaluated field; after each,
    running what is pending gives a fresh evaluation's values."""
    layer = [PaintLayer(Layer(12.0, isotropy=1.0), "surface", "one")]
    c = Canvas(two_sheets(n=8), layer, 96, threads=2)
    c.deferred = True
    s = c.surface
    for xs, scale in (((0.3, 0.4, 0.5), 2.0), ((0.45, 0.55, 0.7), 0.75)):
        rec = c.stroke("frequency")
        for x in xs:
            centre = np.array([x, 0.5, 0.0])
            c.dab(0, "frequency", centre, _face_at(s, centre), DOWN, 0.1, 0.7, scale, recorder=rec)
        assert not c.pending  # the dabs painted; nothing is refreshed or scheduled yet
        c.end_stroke(rec)
        assert c.pending
        c.store_results(c.evaluate_rows(c.take_pending()))
        baked = c.layers_stack().evaluate(c._samples(None), "surface", filtered=c.filtered)
        assert np.abs(baked - c.combined()[0]).max() < 1e-5, f"after the x{scale} stroke"


def test_isotropy_dab_reevaluates_everything_it_changes_and_bakes_alike():
    """An isotropy dab on an aligned layer: the painted isotropy starts from the layer's own, only
    the layer's texels within reach change, the cache equals a fresh evaluation after the dab, a
    change of the layer's isotropy (which moves the painted one with it) and an undo; a bake of
    the canvas (Layers.evaluate of layers_stack, the fields read where the impulses lie) gives the
    same values at the texels."""
    layer = [PaintLayer(Layer(10.0, isotropy=0.0), "surface", "one")]
    c = Canvas(two_sheets(n=8), layer, 48, threads=2)
    s = c.surface
    plain = c.noise[0].copy()
    centre = np.array([0.45, 0.5, 0.0])
    rec = c.stroke("isotropy")
    c.dab(0, "isotropy", centre, _face_at(s, centre), DOWN, 0.15, 1.0, 1.0, recorder=rec)
    c.end_stroke(rec)
    iso = c.image(0, "isotropy").ravel()[c.texels.index]
    assert iso.max() > 0.95 and iso.min() == 0.0  # painted to 1 at the centre, the layer's 0 elsewhere
    fresh, _ = c.evaluate_layer(0)
    assert np.abs(fresh - c.noise[0]).max() < 1e-5
    moved = np.abs(c.noise[0] - plain) > 1e-6
    d = np.linalg.norm(c.texels.samples.positions - centre, axis=1)
    assert moved[d < 0.1].mean() > 0.9 and not moved[d > 0.15 + c._reach(0)].any()
    baked = c.layers_stack().evaluate(c._samples(None), "surface", filtered=c.filtered)
    assert np.abs(baked - c.combined()[0]).max() < 1e-5
    c.set_layer(0, isotropy=0.25)
    assert abs(float(c.image(0, "isotropy").ravel()[c.texels.index].min()) - 0.25) < 1e-6
    fresh, _ = c.evaluate_layer(0)
    assert np.abs(fresh - c.noise[0]).max() < 1e-5
    with pytest.raises(ValueError, match="painted isotropy lives in the surface or solid domain"):
        c.set_layer(0, domain="uv")
    c.undo()
    fresh, _ = c.evaluate_layer(0)
    assert np.abs(fresh - c.noise[0]).max() < 1e-5


def test_comb_turns_the_field_along_the_stroke(tmp_path):
    """A comb stroke belongs to one layer: its line field follows the stroke, it is re-evaluated,
    and the other aligned layer keeps the default field and its noise; a bake of the canvas
    (each layer's own direction field in the stack) gives the canvas's values; undo restores."""
    layers = [PaintLayer(Layer(10.0, isotropy=0.0), "surface", "lines"),
              PaintLayer(Layer(14.0, isotropy=0.0, seed=4), "surface", "other lines")]
    c = Canvas(two_sheets(n=12), layers, 64, threads=2)
    y_before = c.directions.copy()
    stroke = np.array([[0.1, 0.5, 0.0], [0.5, 0.5, 0.0], [0.9, 0.5, 0.0]])
    before = [n.copy() for n in c.noise]
    c.comb(stroke, 0)
    top = c.texels.samples.positions[:, 2] > -0.01
    along = np.abs(c.layer_directions(0)[top] @ np.array([1.0, 0.0, 0.0]))
    assert np.median(along) > 0.95        # the top sheet's lines follow the stroke's x
    assert np.median(np.abs(y_before[top, 1])) > 0.95
    assert c.layer_directions(1) is c.directions and c.layer_field(1) is c.field
    assert np.abs(c.noise[0] - before[0]).max() > 0.5  # the combed layer was re-evaluated
    assert np.array_equal(c.noise[1], before[1])        # the other one was not
    baked = c.layers_stack().for_field(c.field).evaluate(c._samples(None), "surface", filtered=c.filtered)
    assert np.abs(baked - c.combined()[0]).max() < 1e-5
    with pytest.raises(ValueError, match=r"layers\[0\] has its own direction field .* save a paint session"):
        c.layers_stack().save(tmp_path / "stack.json")
    assert not list(tmp_path.iterdir())
    k = c.duplicate_layer(0)
    assert len(c.combs_of(k)) == 1 and c.layer_field(k) is c.layer_field(0)
    c.remove_layer(k)
    c.undo()
    assert c.combs_of(0) == [] and c.layer_directions(0) is c.directions
    assert np.array_equal(c.noise[0], before[0]) and np.array_equal(c.noise[1], before[1])


def test_seam_stroke_paints_both_sides_without_a_step():
    """A stroke across uv seams of an atlas (the sphere's): the painted mask, looked up from either
    side of a seam, agrees (the dab reaches the texels of both charts), and the baked texture jumps
    across those seams no more than it did before the stroke."""
    from noisepaint.paint.bake import bake_canvas
    from test_bake import _seam_points

    surface = nzp.load_surface(nzp.data.bundled_mesh("sphere"))
    c = Canvas(surface, _layers(n=2), 256, threads=2)
    s = c.surface
    uv_a, uv_b = _seam_points(s, per_edge=3)
    assert len(uv_a) > 100
    unpainted = bake_canvas(c).value
    rec = c.stroke("erase")  # a broad stroke around the equator, crossing many seams
    for theta in np.linspace(0, 2 * np.pi, 40, endpoint=False):
        p = np.array([np.cos(theta), np.sin(theta), 0.0])
        c.dab(0, "erase", p, _face_at(s, p), -p, 0.4, 0.9, recorder=rec)
    c.end_stroke(rec)
    mask = c.image(0, "mask")
    a, b = bilinear(mask, uv_a), bilinear(mask, uv_b)
    painted = (a < 0.9) | (b < 0.9)
    assert painted.sum() > 30
    assert np.abs(a - b)[painted].max() < 0.05
    value = bake_canvas(c).value
    jump = np.abs(bilinear(value, uv_a) - bilinear(value, uv_b))[painted]
    before = np.abs(bilinear(unpainted, uv_a) - bilinear(unpainted, uv_b))[painted]
    assert np.sqrt(np.mean(jump ** 2)) < 1.2 * np.sqrt(np.mean(before ** 2)) + 0.01
    assert np.abs(value - unpainted).max() > 0.3  # the stroke did change the texture


def test_preparing_a_layer_makes_the_map_its_first_frequency_dab_reads():
    """prepare_fields (the window runs it on a worker when the frequency or isotropy brush is
    chosen) makes the closest-point map the layer's voxels will read; the first dab then makes
    no other map."""
    c = Canvas(two_sheets(n=8), [PaintLayer(Layer(12.0, isotropy=1.0), "surface", "one")], 64, threads=2)
    maps = c.surface.__dict__.setdefault("_closest_maps", {})
    maps.clear()
    assert not c.fields_prepared(0)
    c.prepare_fields(0)
    assert c.fields_prepared(0) and len(maps) == 1
    centre = np.array([0.5, 0.5, 0.0])
    c.dab(0, "frequency", centre, _face_at(c.surface, centre), DOWN, 0.15, 1.0, 2.0)
    assert len(maps) == 1 and (c.layers[0].uid, "frequency") in c.images


def test_an_aligned_layers_first_field_on_a_curved_mesh_reevaluates_it_all():
    """On a curved mesh an aligned layer with a frequency field takes its directions where each
    impulse lies (the direction field's value at the impulse's closest surface point), not at the
    sample: its first frequency dab changes its noise everywhere, and the canvas re-evaluates it
    all; later dabs only around them. After each, the cache equals a fresh evaluation and a bake."""
    capsule = nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))
    c = Canvas(capsule, [PaintLayer(Layer(6.0, isotropy=0.0), "surface", "aligned")], 64, threads=2)
    before = c.noise[0].copy()
    s = c.texels.samples
    for step, i in enumerate((len(s.positions) // 3, len(s.positions) // 2)):
        centre, face, normal = s.positions[i], int(s.face[i]), s.normals[i]
        c.dab(0, "frequency", centre, face, -normal, 0.1 * capsule.diagonal, 1.0, 2.0)
        fresh, _ = c.evaluate_layer(0)
        assert np.abs(fresh - c.noise[0]).max() < 1e-5, step
        baked = c.layers_stack().for_field(c.field).evaluate(c._samples(None), "surface", filtered=c.filtered)
        assert np.abs(baked - c.combined()[0]).max() < 1e-5, step
        if step == 0:
            far = np.linalg.norm(s.positions - centre, axis=1) > 0.5 * capsule.diagonal
            assert np.abs(c.noise[0] - before)[far].mean() > 0.05  # the directions moved everywhere


def test_an_isotropy_field_on_an_isotropic_layer_with_a_frequency_field_reevaluates_it_all():
    """An isotropic layer with a frequency field takes no direction; its first isotropy dab makes
    it take them where each impulse lies, which changes its noise wherever the frequency field
    is painted, far from the isotropy dab too: the canvas re-evaluates it all, and the cache
    equals a fresh evaluation and a bake."""
    capsule = nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))
    c = Canvas(capsule, [PaintLayer(Layer(6.0, isotropy=1.0), "surface", "isotropic")], 64, threads=2)
    s = c.texels.samples
    a = int(np.argmin(s.positions[:, 1]))  # the capsule's two ends
    b = int(np.argmax(s.positions[:, 1]))
    painted = None
    for name, value, i in (("frequency", 2.0, a), ("isotropy", 0.0, b)):
        c.dab(0, name, s.positions[i], int(s.face[i]), -s.normals[i], 0.2 * capsule.diagonal, 1.0, value)
        fresh, _ = c.evaluate_layer(0)
        assert np.abs(fresh - c.noise[0]).max() < 1e-5, name
        baked = c.layers_stack().for_field(c.field).evaluate(c._samples(None), "surface", filtered=c.filtered)
        assert np.abs(baked - c.combined()[0]).max() < 1e-5, name
        if painted is None:
            painted = c.noise[0].copy()
    near_a = np.linalg.norm(s.positions - s.positions[a], axis=1) < 0.1 * capsule.diagonal
    assert np.abs(c.noise[0] - painted)[near_a].mean() > 0.05  # changed by the far isotropy dab


def test_padding_pixels_follow_their_texels_after_every_kind_of_change(sheets):
    """Every pixel no texel covers shows its nearest covered pixel's colour (the display's
    bilinear lookups and mip levels read no black): after mask strokes, a frequency stroke, an
    undo and a colour map change, only recoloured texels' padding is refreshed, and all of it
    still matches."""
    c = Canvas(sheets.surface, _layers(), 96, threads=2)
    dst, src = c._pad_from
    flat = c.rgb.reshape(-1, 3)
    assert len(dst) > 300 and np.array_equal(flat[dst], flat[src])
    s = c.surface
    for brush, x in (("mask", 0.3), ("erase", 0.6), ("frequency", 0.45)):
        rec = c.stroke(brush)
        for y in np.linspace(0.2, 0.8, 5):
            centre = np.array([x, y, 0.0])
            c.dab(0, brush, centre, _face_at(s, centre), DOWN, 0.12, 0.8, 2.0 if brush == "frequency" else None,
                  recorder=rec)
        c.end_stroke(rec)
        assert np.array_equal(flat[dst], flat[src]), brush
    c.undo()
    assert np.array_equal(flat[dst], flat[src]), "undo"
    c.set_colormap("viridis")
    c.pad()
    assert np.array_equal(flat[dst], flat[src]), "colour map"
    changed = c.take_changed()
    assert np.isin(dst, changed).all()  # the colour map moved every padding pixel: all reported
