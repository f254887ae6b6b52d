"""UV atlases from xatlas: coverage, determinism, the crash-proof worker, the cache, UDIM tiles."""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint.atlas import AtlasError
from noisepaint.data import bundled_mesh, bundled_meshes


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NOISEPAINT_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("NOISEPAINT_ATLAS_TEST_CRASH", raising=False)


def grid_plane(n=8):
    """A plane whose vertices sit on a grid of 1/64 (the crash hook's 'exact' test)."""
    ys, xs = np.mgrid[0:n + 1, 0:n + 1] / n
    V = np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size)]
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.r_[np.c_[a, b, c], np.c_[a, c, d]]
    return nzp.Surface(V, F, name="grid")


def check_atlas_covers(surface):
    uv = surface.uvs[surface.uv_faces]  # (m, 3, 2)
    tiles = surface.uv_tiles
    assert np.isfinite(uv).all()
    # every face is in a chart: a uv triangle of positive area inside its UDIM tile
    a, b = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    area = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    assert area.min() > 0
    offset = np.stack([(tiles - 1001) % 10, (tiles - 1001) // 10], axis=1)[:, None, :]
    local = uv - offset
    assert local.min() >= -1e-6 and local.max() <= 1 + 1e-6
    J, sign = surface.uv_jacobians()
    assert np.isfinite(J).all() and np.all(sign != 0)
    # charts do not overlap: total uv area (per tile) at most the tile's
    for t in np.unique(tiles):
        assert area[tiles == t].sum() <= 1.0


@pytest.mark.parametrize("name", sorted(bundled_meshes()))
def test_atlas_covers_every_face(name):
    s = nzp.load_surface(bundled_mesh(name)).with_atlas(resolution=1024)
    assert s.atlas_info["attempts"] == ["attempt 1 (perturbation 0): ok"]
    check_atlas_covers(s)
    d = s.uv_distortion()
    # xatlas charts are nearly isometric up to a global scale on these smooth meshes: half the
    # faces within 30 % of the mean texel density and within 1.5:1 of conformal
    assert 0.7 < np.nanmedian(d["area"]) < 1.3
    assert np.all(d["angle"] >= 1.0) and np.nanmedian(d["angle"]) < 1.5
    # mixed winding in uv space is normal for xatlas; handedness follows it
    J, sign = s.uv_jacobians()
    assert np.array_equal(sign < 0, d["mirrored"])


def test_atlas_is_deterministic_and_cached(tmp_path):
    s1 = nzp.load_surface(bundled_mesh("sphere")).with_atlas(resolution=512)
    assert s1.atlas_info["cached"] is False
    s2 = nzp.load_surface(bundled_mesh("sphere")).with_atlas(resolution=512)
    assert s2.atlas_info["cached"] is True
    # exactly: a bake's texels must not depend on whether its atlas was made or read back
    assert np.array_equal(s1.uv_faces, s2.uv_faces) and np.array_equal(s1.uvs, s2.uvs)
    s3 = nzp.load_surface(bundled_mesh("sphere")).with_atlas(resolution=512, cache=False)
    assert s3.atlas_info["cached"] is False
    assert np.array_equal(s1.uv_faces, s3.uv_faces) and np.array_equal(s1.uvs, s3.uvs)


def test_damaged_cache_is_recomputed(tmp_path):
    s = nzp.load_surface(bundled_mesh("sphere")).with_atlas(resolution=256)
    entries = list((tmp_path / "cache").glob("atlas-*.npz"))
    assert len(entries) == 1
    entries[0].write_bytes(b"not an npz")
    again = nzp.load_surface(bundled_mesh("sphere")).with_atlas(resolution=256)
    assert again.atlas_info["cached"] is False
    assert np.allclose(again.uvs, s.uvs, atol=1e-7)


def test_unwritable_cache_warns_and_still_gives_an_atlas(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("NOISEPAINT_CACHE", str(blocker / "sub"))  # a folder under a file
    with pytest.warns(RuntimeWarning, match="not writable"):
        s = grid_plane().with_atlas(resolution=256)
    check_atlas_covers(s)


def test_a_crashing_xatlas_is_retried_on_a_perturbed_copy(monkeypatch):
    monkeypatch.setenv("NOISEPAINT_ATLAS_TEST_CRASH", "exact")  # the worker segfaults on exact positions
    s = grid_plane().with_atlas(resolution=256)
    attempts = s.atlas_info["attempts"]
    assert attempts[0] == "attempt 1 (perturbation 0): xatlas crashed (SIGSEGV)"
    assert attempts[1].endswith(": ok")
    check_atlas_covers(s)
    # the uvs belong to the unperturbed mesh: positions are untouched
    assert np.all(s.vertices * 64 == np.round(s.vertices * 64))


def test_an_xatlas_that_always_crashes_gives_a_clear_error(monkeypatch):
    monkeypatch.setenv("NOISEPAINT_ATLAS_TEST_CRASH", "always")
    s = grid_plane()
    with pytest.raises(AtlasError, match=r"grid: xatlas produced no atlas; attempt 1 \(perturbation 0\): "
                                         r"xatlas crashed \(SIGSEGV\); attempt 2"):
        s.with_atlas(resolution=256)
    assert not s.has_uvs  # the surface does not change


def test_several_atlases_map_to_udim_tiles():
    # a fixed texel density too high for one 256² atlas: charts spill into more atlases
    s = nzp.load_surface(bundled_mesh("sphere")).with_atlas(resolution=256, texels_per_unit=400.0)
    assert s.atlas_info["atlases"] > 1
    tiles = np.unique(s.uv_tiles)
    assert len(tiles) == s.atlas_info["atlases"] and tiles[0] == 1001
    check_atlas_covers(s)


def test_an_atlas_makes_a_new_surface_and_leaves_the_old_one():
    """A Surface does not change: with_atlas returns a new one, which shares the geometry's derived
    data (normals, the ray-casting scene) but not the uvs; the old one keeps its file's uvs."""
    s = nzp.load_surface(bundled_mesh("capsule_uv"))
    before = s.uvs.copy()
    normals = s.vertex_normals
    atlas = s.with_atlas(resolution=256)
    assert np.array_equal(s.uvs, before) and s.atlas_info is None
    assert atlas is not s and atlas.atlas_info["charts"] > 0 and not np.array_equal(atlas.uvs, before)
    assert atlas.vertex_normals is normals and atlas.vertices is s.vertices
    check_atlas_covers(atlas)
    with pytest.raises(AttributeError, match="does not change"):
        s.uvs = atlas.uvs
    with pytest.raises(ValueError, match="read-only"):
        s.vertices[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        atlas.uv_to_surface[0] = 0.0


def test_bad_atlas_options():
    s = grid_plane()
    with pytest.raises(ValueError, match=r"resolution must be an integer in \[16, 65536\]"):
        s.with_atlas(resolution=0)
    with pytest.raises(ValueError, match="texels_per_unit must be a positive number"):
        s.with_atlas(texels_per_unit=-1)
    with pytest.raises(ValueError, match="padding must be an integer"):
        s.with_atlas(padding=-3)


def test_faces_xatlas_ignores_stay_in_the_first_tile():
    """xatlas reports vertices of faces it ignores (degenerate to it) in atlas -1, as the unsigned
    0xFFFFFFFF; they must not become a UDIM tile 429 million rows up (the Stanford bunny has 13
    such faces at a 512 atlas)."""
    from noisepaint.atlas import udim_offsets

    uvs = np.array([[0.25, 0.5], [0.5, 0.5], [0.0, 0.0], [0.75, 0.25]])
    atlas = np.array([0, 1, 0xFFFFFFFF, 12])
    out = udim_offsets(uvs, atlas, 13)
    assert np.allclose(out, [[0.25, 0.5], [1.5, 0.5], [0.0, 0.0], [2.75, 1.25]])
    assert np.array_equal(udim_offsets(uvs, np.array([0, 0, 0xFFFFFFFF, 0]), 1), uvs)


def test_an_elongated_chart_keeps_square_texels():
    """xatlas packs a flat 8 x 1.4 strip into a tall rectangle; in the square texture its texels
    must stay square: as many per unit along the strip as across it."""
    ys, xs = np.mgrid[0:8, 0:33]
    V = np.c_[xs.ravel() * 0.25, ys.ravel() * 0.2, np.zeros(xs.size)]
    idx = np.arange(V.shape[0]).reshape(ys.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    strip = nzp.Surface(V, np.r_[np.c_[a, b, c], np.c_[a, c, d]], name="strip").with_atlas(resolution=512)
    info = strip.atlas_info
    assert max(info["width"], info["height"]) > 3 * min(info["width"], info["height"])  # the case at hand
    J, _ = strip.uv_jacobians()  # d(position)/d(u, v) per face: columns along u and v
    lengths = np.linalg.norm(J, axis=1)  # world units per uv unit, along u and along v
    assert np.allclose(lengths[:, 0], lengths[:, 1], rtol=0.01), np.percentile(lengths[:, 0] / lengths[:, 1], [0, 100])
    check_atlas_covers(strip)
    assert 0.1 < info["utilization"] < 0.35  # the square's share the strip fills, honestly reported


def test_a_mesh_far_from_the_origin_gets_the_same_atlas():
    """Survey and map coordinates lie some 10^7 from the origin, where float32 (xatlas's) keeps
    about one unit: positions go to xatlas about their box's centre, so the charts are those of
    the same mesh at the origin (before, a 10-unit triangle there collapsed to a point)."""
    s = nzp.load_surface(bundled_mesh("sphere"))
    far = nzp.Surface(s.vertices * 10.0 + np.array([7.1e6, 9.8e6, 1.0e2]), s.faces, name="far")
    near = nzp.Surface(s.vertices * 10.0, s.faces, name="near")
    a, b = far.with_atlas(resolution=512), near.with_atlas(resolution=512)
    check_atlas_covers(a)
    assert np.abs(a.uvs[a.uv_faces] - b.uvs[b.uv_faces]).max() < 1e-3
