"""Projection charts and the atlas modes: windings kept, bounded stretch, no texel claimed twice,
folds cut, noise absorbed, UDIM tiles at a fixed density; auto, quality and fast chosen as
documented."""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import atlas, charts, samples
from noisepaint.data import bundled_mesh, bundled_meshes


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NOISEPAINT_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("NOISEPAINT_ATLAS_TEST_CRASH", raising=False)


def signed_areas(uvs, uv_faces):
    t = uvs[uv_faces]
    a, b = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def grid(n, height):
    """An n x n grid of the unit square lifted to z = height(x, y), two triangles a cell, wound
    counter-clockwise seen from +z."""
    ys, xs = np.mgrid[0:n + 1, 0:n + 1] / n
    V = np.c_[xs.ravel(), ys.ravel(), height(xs, ys).ravel()]
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    return V, np.r_[np.c_[a, b, c], np.c_[a, c, d]]


def helicoid(turns=1.6, steps=160, rings=6, pitch=0.05):
    """A spiral ramp whose normals stay within 20° of +z: one chart by its normals, whose turns
    lie over each other when projected along z."""
    theta = np.linspace(0.0, 2 * np.pi * turns, steps + 1)
    r = np.linspace(0.5, 1.0, rings + 1)
    T, Rr = np.meshgrid(theta, r, indexing="ij")
    V = np.c_[(Rr * np.cos(T)).ravel(), (Rr * np.sin(T)).ravel(), (pitch * T).ravel()]
    idx = np.arange(V.shape[0]).reshape(steps + 1, rings + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.r_[np.c_[a, c, b], np.c_[a, d, c]]
    s = nzp.Surface(V, F, name="helicoid")
    assert (s.face_normals[:, 2] > 0.9).all()  # every face may take +z
    return s


@pytest.mark.parametrize("name", sorted(bundled_meshes()))
def test_charts_keep_windings_bound_stretch_and_claim_no_texel_twice(name):
    s = nzp.load_surface(bundled_mesh(name))
    R = 512
    uvs, uv_faces, info = charts.projection_atlas(s, resolution=R, padding=2)
    area = signed_areas(uvs, uv_faces)
    # every face keeps its winding (no mirrored texels, normal maps need no flip)
    assert (area > 0).all()
    # uv area / surface area is n · axis times the density²: at most 1, at least cos 84° (a noisy
    # face absorbed), and cos 60° or more for almost all of the surface
    tilt = area * R ** 2 / info["texels_per_unit"] ** 2 / s.face_areas
    assert tilt.max() <= 1 + 1e-9 and tilt.min() >= 0.1 - 1e-9
    assert s.face_areas[tilt < 0.5 - 1e-9].sum() <= 0.01 * s.area
    # charts lie inside the square, apart: no texel centre inside two triangles at the resolution
    assert uvs.min() >= 0 and uvs.max() <= 1
    assert samples.texels(s.with_uvs(uvs, uv_faces), R, R).overlaps == 0
    assert info["overlapping_texels"] == 0
    # a few charts, and at least 40 % of the square inside them even on shelves (the sphere's six
    # disc-like charts: 50 %)
    assert info["charts"] <= 12 and info["utilization"] >= 0.4


def test_a_chart_that_folds_over_itself_is_cut_until_no_texel_is_shared():
    s = helicoid()
    labels = charts.face_axes(s.face_normals, s.face_areas, s.face_pairs)
    assert (labels == 4).all() and charts.charts_of(labels, s.face_pairs).max() == 0  # one +z chart
    uvs, uv_faces, info = charts.projection_atlas(s, resolution=512, padding=2, max_splits=0)
    assert info["overlapping_texels"] > 1000  # 0.6 of a turn lies over the first
    uvs, uv_faces, info = charts.projection_atlas(s, resolution=512, padding=2)
    assert info["folds_cut"] >= 1 and info["charts"] >= 2
    assert info["overlapping_texels"] == 0
    assert samples.texels(s.with_uvs(uvs, uv_faces), 512, 512).overlaps == 0
    assert (signed_areas(uvs, uv_faces) > 0).all()


def test_noisy_normals_do_not_shatter_the_charts():
    rng = np.random.default_rng(3)
    bumps = rng.normal(0.0, 0.6 / 64, (65, 65))  # slopes of about 0.6 a cell: some faces tilt past 60°
    V, F = grid(64, lambda x, y: bumps)
    s = nzp.Surface(V, F, name="noisy plane")
    steep = s.face_normals[:, 2] < 0.5
    assert steep.sum() >= 20  # faces that may not take +z by the 60° rule alone
    uvs, uv_faces, info = charts.projection_atlas(s, resolution=512, padding=2)
    labels = charts.face_axes(s.face_normals, s.face_areas, s.face_pairs)
    # the steep faces joined the plane's chart where their normals allow it
    assert (labels == 4).mean() >= 0.995
    assert info["charts"] <= 0.2 * steep.sum()
    assert (signed_areas(uvs, uv_faces) > 0).all()


def test_a_fixed_texel_density_spreads_charts_over_udim_tiles():
    s = nzp.load_surface(bundled_mesh("torus"))
    uvs, uv_faces, info = charts.projection_atlas(s, resolution=256, padding=2, texels_per_unit=100.0)
    assert info["atlases"] >= 2
    surface = s.with_uvs(uvs, uv_faces)
    tiles = np.unique(surface.uv_tiles)
    assert tiles.tolist() == list(range(1001, 1001 + info["atlases"]))
    # the density is the one asked for: uv area = n · axis × surface area × density²
    tilt = signed_areas(uvs, uv_faces) * 256 ** 2 / 100.0 ** 2 / s.face_areas
    assert tilt.max() <= 1 + 1e-9 and np.median(tilt) > 0.7
    for t in tiles:
        assert samples.texels(surface, 256, 256, udim=int(t)).overlaps == 0
    with pytest.raises(ValueError, match="texels_per_unit"):
        charts.projection_atlas(s, resolution=64, padding=2, texels_per_unit=1e4)


def test_projection_charts_are_deterministic():
    s = nzp.load_surface(bundled_mesh("vase"))
    a = charts.projection_atlas(s, resolution=512, padding=2)
    b = charts.projection_atlas(s, resolution=512, padding=2)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_face_pairs_are_the_shared_edges():
    V, F = grid(3, lambda x, y: 0 * x)
    s = nzp.Surface(V, F, name="grid")
    pairs = s.face_pairs
    # an n x n grid of split squares: interior edges 3n² - 2n (3 per cell, less the border's 4n,
    # plus the border counted once: 2n(n+1) + n² - 4n)
    assert len(pairs) == 3 * 9 - 2 * 3
    for f, g in pairs:
        assert len(set(F[f]) & set(F[g])) == 2
    assert not pairs.flags.writeable


def test_fast_atlas_is_packed_by_xatlas_without_mirroring():
    s = nzp.load_surface(bundled_mesh("straw_hat"))
    fast = s.with_atlas(resolution=512, mode="fast")
    info = fast.atlas_info
    assert info["mode"] == "fast" and info["packer"] == "xatlas"
    shelves = charts.projection_atlas(s, resolution=512, padding=2)[2]
    assert info["utilization"] > shelves["utilization"] + 0.05  # measured 0.66 against 0.53
    assert (signed_areas(fast.uvs, fast.uv_faces) > 0).all()
    assert samples.texels(fast, 512, 512).overlaps == 0


def chart_gap(surface, side, per_edge=8):
    """The least distance, in texels of a side² texture, between the borders of two charts
    (pieces of uv triangles joined through shared uv vertices), sampled along border edges."""
    from scipy.spatial import cKDTree

    UF = surface.uv_faces
    flat = nzp.Surface(np.c_[surface.uvs, np.zeros(len(surface.uvs))], UF, name="uv layout")
    chart = flat.face_components
    e = np.sort(np.concatenate([UF[:, [0, 1]], UF[:, [1, 2]], UF[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(UF)), 3)
    _, inverse, count = np.unique(e[:, 0] * (len(surface.uvs) + 1) + e[:, 1], return_inverse=True,
                                  return_counts=True)
    e, owner = e[count[inverse] == 1], owner[count[inverse] == 1]
    t = np.linspace(0.0, 1.0, per_edge)[None, :, None]
    UV = surface.uvs * side
    points = (UV[e[:, 0]][:, None] + t * (UV[e[:, 1]] - UV[e[:, 0]])[:, None]).reshape(-1, 2)
    label = np.repeat(chart[owner], per_edge)
    return min(cKDTree(points[label != c]).query(points[label == c])[0].min() for c in np.unique(label))


def test_fast_atlas_keeps_its_gutter_between_charts():
    """xatlas packs the charts wider than the resolution and the square scales the layout back:
    what is left between charts must still be the padding asked for (measured: 5.7 texels of 4
    on the bunny at 2048²), or a bilinear lookup at one chart's border reads the next chart."""
    s = nzp.load_surface(bundled_mesh("torus"))
    fast = s.with_atlas(resolution=512, mode="fast")
    assert fast.atlas_info["packer"] == "xatlas" and fast.atlas_info["padding"] == 2
    assert chart_gap(fast, 512) >= 2.0


def test_fast_atlas_keeps_the_shelves_when_the_packer_crashes(monkeypatch):
    monkeypatch.setenv("NOISEPAINT_ATLAS_TEST_CRASH", "always")
    s = nzp.load_surface(bundled_mesh("torus"))
    fast = s.with_atlas(resolution=256, mode="fast")
    assert fast.atlas_info["packer"] == "shelves"
    assert samples.texels(fast, 256, 256).overlaps == 0


def test_auto_takes_xatlas_charts_for_small_meshes_and_projection_charts_above(monkeypatch):
    s = nzp.load_surface(bundled_mesh("torus"))
    small = s.with_atlas(resolution=256)
    assert small.atlas_info["mode"] == "auto" and "packer" not in small.atlas_info
    assert len(small.atlas_info["attempts"]) == 1
    monkeypatch.setattr(atlas, "AUTO_QUALITY_FACES", len(s.faces) - 1)
    # auto's atlas is cached as auto's, however it was made (a timed-out mesh does not wait again)
    assert s.with_atlas(resolution=256).atlas_info["cached"]
    large = s.with_atlas(resolution=256, cache=False)
    assert "packer" in large.atlas_info


def test_auto_turns_to_projection_charts_when_xatlas_runs_out_of_time(capsys):
    s = nzp.load_surface(bundled_mesh("straw_hat"))
    uvs, uv_faces, info = atlas.compute_atlas(s, resolution=256, timeout=0.05, mode="auto", progress=True)
    assert "packer" in info
    assert "projection charts instead" in capsys.readouterr().err


def test_quality_does_not_retry_a_timeout():
    s = nzp.load_surface(bundled_mesh("straw_hat"))
    with pytest.raises(atlas.AtlasError, match="no atlas after") as err:
        atlas.compute_atlas(s, resolution=256, timeout=0.05, mode="quality")
    assert "attempt 2" not in str(err.value)


def test_an_unknown_mode_is_refused():
    s = nzp.load_surface(bundled_mesh("torus"))
    with pytest.raises(ValueError, match="mode must be one of auto, quality, fast"):
        s.with_atlas(resolution=256, mode="quick")


def test_inconsistent_winding_does_not_shatter_the_charts():
    """A third of the faces wound the other way (a bad PLY): the Surface turns them to agree with
    their neighbours, so the charts are the consistent mesh's; unturned, every flipped face
    would vote for the opposite axis (the bunny: 15,593 charts instead of 61)."""
    s = nzp.load_surface(bundled_mesh("vase"))
    F = s.faces.copy()
    flip = np.random.default_rng(0).random(len(F)) < 0.3
    F[flip] = F[flip][:, ::-1]
    with pytest.warns(nzp.SurfaceWarning, match=f"{flip.sum()} of {len(F)} faces were wound against"):
        bad = nzp.Surface(s.vertices, F, name="vase, flipped")
    assert bad.report.turned_faces == flip.sum()
    assert np.allclose(bad.face_normals, s.face_normals)  # the larger sheet (the given winding) is kept
    good = charts.projection_atlas(s, resolution=512, padding=2)[2]
    uvs, uv_faces, info = charts.projection_atlas(bad, resolution=512, padding=2)
    assert info["charts"] == good["charts"] and info["overlapping_texels"] == 0
    assert (signed_areas(uvs, uv_faces) > 0).all()  # no face mirrored in uv
