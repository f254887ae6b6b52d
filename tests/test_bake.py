"""Baking: rasterisation, lookups against direct evaluation, seams, padding, mip levels against a
supersampled reference, distortion compensation, and the files."""
import math

import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import _core, baking, texio, udim


def lookup(image, uv):
    """Bilinear lookup as a renderer does it: texel centres at ((i + 1/2) / W, 1 - (j + 1/2) / H)."""
    h, w = image.shape[:2]
    x = uv[:, 0] * w - 0.5
    y = (1.0 - uv[:, 1]) * h - 0.5
    x0 = np.clip(np.floor(x).astype(int), 0, w - 2)
    y0 = np.clip(np.floor(y).astype(int), 0, h - 2)
    fx = np.clip(x - x0, 0, 1)
    fy = np.clip(y - y0, 0, 1)
    if image.ndim == 3:
        fx, fy = fx[:, None], fy[:, None]
    return ((1 - fy) * ((1 - fx) * image[y0, x0] + fx * image[y0, x0 + 1])
            + fy * ((1 - fx) * image[y0 + 1, x0] + fx * image[y0 + 1, x0 + 1]))


def cross2(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


@pytest.fixture(scope="module")
def capsule():
    return nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))


@pytest.fixture(scope="module")
def plane():
    return nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))


# --- rasterisation --------------------------------------------------------------------------
def test_rasteriser_covers_every_texel_a_bilinear_lookup_reads():
    rng = np.random.default_rng(3)
    tris = rng.random((40, 3, 2)) * 30.0
    face, bary, cover, _ = _core.rasterize(np.ascontiguousarray(tris), 0, 0, 32, 32)
    ys, xs = np.mgrid[0:32, 0:32]
    centres = np.stack([xs + 0.5, ys + 0.5], axis=-1)
    # a lookup at a point of a triangle reads texels whose centres are within one texel (in x
    # and y): every texel with a triangle point in [c - 1, c + 1]^2 must be covered — checked
    # with points sampled densely over that square
    sub = np.linspace(-1.0, 1.0, 17)
    needed = np.zeros((32, 32), bool)
    for dy in sub:
        for dx in sub:
            p = (centres + [dx, dy]).reshape(-1, 2)
            for t in tris:
                a, b, c = t
                d1 = cross2(b - a, p - a)
                d2 = cross2(c - b, p - b)
                d3 = cross2(a - c, p - c)
                inside = ((d1 >= 0) & (d2 >= 0) & (d3 >= 0)) | ((d1 <= 0) & (d2 <= 0) & (d3 <= 0))
                needed |= inside.reshape(32, 32)
    assert not (needed & (face < 0)).any(), "a texel a bilinear lookup reads was left out"
    # claimed texels carry the barycentrics of their centre: inside for cover 2; for a border
    # texel (cover 1) outside, on the triangle's plane, with the centre within a texel diagonal
    sel = face >= 0
    pts = np.einsum("kc,kcd->kd", bary[sel], tris[face[sel]])
    assert np.abs(pts - centres[sel]).max() < 1e-9
    assert np.allclose(bary[sel].sum(axis=1), 1.0)
    inside = cover[sel] == 2
    assert inside.any() and (bary[sel][inside] >= -1e-12).all()
    border = ~inside
    assert border.any() and (bary[sel][border].min(axis=1) < 0).all()
    c = centres[sel][border]
    t = tris[face[sel][border]]
    dist = np.full(len(c), np.inf)
    for k in range(3):
        a, e = t[:, k], t[:, (k + 1) % 3] - t[:, k]
        s = np.clip(np.einsum("kd,kd->k", c - a, e) / np.einsum("kd,kd->k", e, e), 0, 1)
        dist = np.minimum(dist, np.linalg.norm(c - a - s[:, None] * e, axis=1))
    assert dist.max() <= math.sqrt(2.0) + 1e-9
    # tiles and thread counts give the same claims
    f2, b2, c2, _ = _core.rasterize(np.ascontiguousarray(tris), 0, 16, 32, 16, threads=1)
    assert (f2 == face[16:]).all() and (b2 == bary[16:]).all() and (c2 == cover[16:]).all()


def test_overlapping_uvs_are_detected_and_warn():
    """Two separate squares mapped onto the same uv square (a mirrored or stacked chart): a
    surface bake can hold only one of them, and says so."""
    quad = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    V = np.concatenate([quad, quad + [0, 0, 2.0]])
    F = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    uv = np.array([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]])
    surface = nzp.Surface(V, F, uvs=np.concatenate([uv, uv]), uv_faces=F, name="stacked")
    with pytest.warns(nzp.SurfaceWarning, match="overlapping uv triangles"):
        nzp.bake(surface, nzp.Layers.single(frequency=2.0), size=64)
    # an atlas made by noisepaint is not sent back to make a fresh one
    ours = surface.with_uvs(surface.uvs, surface.uv_faces, atlas_info={"resolution": 1024, "padding": 2})
    with pytest.warns(nzp.SurfaceWarning, match="reached from two charts: the atlas was packed for 1024") as caught:
        nzp.bake(ours, nzp.Layers.single(frequency=2.0), size=64)
    assert not any("fresh atlas" in str(w.message) for w in caught)
    _, _, _, overlaps = _core.rasterize(nzp.samples.texel_triangles(surface, 64, 64), 0, 0, 64, 64)
    assert overlaps > 0.5 * 51 * 51
    # apart in uv space: no overlap counted, not even along the shared diagonal of each square
    surface = nzp.Surface(V, F, uvs=np.concatenate([uv * 0.5, uv * 0.5 + 0.5]), uv_faces=F, name="apart")
    _, _, _, overlaps = _core.rasterize(nzp.samples.texel_triangles(surface, 64, 64), 0, 0, 64, 64)
    assert overlaps == 0


def _udim_quads():
    """Two unit squares side by side, the second one's uvs in UDIM tile 1002."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    UV = np.array([[0.05, 0.05], [0.95, 0.05], [0.95, 0.95], [0.05, 0.95],
                   [1.05, 0.05], [1.95, 0.05], [1.95, 0.95], [1.05, 0.95]])
    UF = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    return nzp.Surface(V, F, uvs=UV, uv_faces=UF, name="udim")


def _write_obj(surface, path):
    """The surface as a plain OBJ of positions, uvs and faces."""
    lines = [f"v {x} {y} {z}" for x, y, z in surface.vertices] + [f"vt {u} {v}" for u, v in surface.uvs]
    lines += [f"f {a+1}/{ta+1} {b+1}/{tb+1} {c+1}/{tc+1}" for (a, b, c), (ta, tb, tc) in
              zip(surface.faces.tolist(), surface.uv_faces.tolist())]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_udim_tiles_bake_one_texture_each(tmp_path):
    surface = _udim_quads()
    layers = nzp.Layers.single(frequency=1.5, isotropy=1.0, seed=2)
    with pytest.raises(ValueError, match="UDIM tiles"):
        nzp.bake(surface, layers, size=64)
    results = baking.bake_tiles(surface, layers, size=128, filtered=False)
    assert sorted(results) == [1001, 1002]
    s = nzp.samples.random_points(surface, 4000, seed=3)
    direct = layers.evaluate(s, "surface", filtered=False)
    for tile, result in results.items():
        on = surface.uv_tiles[s.face] == tile
        local = s.uvs[on] - [(tile - 1001) % 10, (tile - 1001) // 10]
        err = np.abs(lookup(result.value, local) - direct[on])
        assert on.sum() > 1000 and err.max() < 0.02, (tile, err.max())
    # the command line writes a file per tile
    obj = _write_obj(surface, tmp_path / "quads.obj")
    from noisepaint import cli

    assert cli.main(["bake", str(obj), "--size", "32", "-o", str(tmp_path / "n.<UDIM>.exr"),
                     "-o", str(tmp_path / "c.png"), "-q"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["c.1001.png", "c.1002.png", "n.1001.exr", "n.1002.exr", "quads.obj"], names


@pytest.mark.parametrize("ext", [".glb", ".obj"])
def test_a_udim_mesh_exports_a_material_per_tile(tmp_path, ext):
    """--mesh-out of uvs over tiles 1001 and 1002: in a GLB one mesh whose two primitives each
    carry the material of their tile, in an OBJ one usemtl per tile; reloaded, every face's
    corners keep their (position, uv) pairs and its material's texture is its tile's image."""
    import json
    import struct

    import trimesh
    from PIL import Image
    from scipy.spatial import cKDTree

    from noisepaint import cli

    surface = _udim_quads()
    obj = _write_obj(surface, tmp_path / "quads.obj")
    out = tmp_path / f"m{ext}"
    assert cli.main(["bake", str(obj), "--size", "32", "-o", str(tmp_path / "n.exr"), "--mesh-out", str(out),
                     "--colormap", "bands", "-q"]) == 0
    images = {t: np.asarray(Image.open(tmp_path / f"m-color.{t}.png").convert("RGB")) for t in (1001, 1002)}
    assert not np.array_equal(images[1001], images[1002])  # the tiles' noise differs: a swap would show
    if ext == ".glb":
        data = out.read_bytes()
        length = struct.unpack_from("<I", data, 12)[0]
        doc = json.loads(data[20:20 + length])
        assert len(doc["meshes"]) == 1 and len(doc["meshes"][0]["primitives"]) == 2 and len(doc["nodes"]) == 1
        assert sorted(m["name"] for m in doc["materials"]) == ["noisepaint.1001", "noisepaint.1002"]
    else:
        mtl = (tmp_path / "m.mtl").read_text()
        assert "newmtl noisepaint.1001" in mtl and "map_Kd m-color.1002.png" in mtl
        assert out.read_text().count("usemtl ") == 2
    scene = trimesh.load(out, force="scene", process=False)
    corners = []
    for geom in scene.geometry.values():
        uv = geom.visual.uv[geom.faces.ravel()]
        tile = set(udim.tile_of(uv).tolist())
        assert len(tile) == 1, tile
        mat = geom.visual.material
        image = getattr(mat, "baseColorTexture", None) or getattr(mat, "image", None)
        assert np.array_equal(np.asarray(image.convert("RGB")), images[tile.pop()])
        corners.append(np.concatenate([geom.vertices[geom.faces.ravel()], uv], axis=1))
    theirs = np.concatenate(corners)
    ours = np.concatenate([surface.vertices[surface.faces.ravel()], surface.uvs[surface.uv_faces.ravel()]], axis=1)
    assert len(theirs) == len(ours)
    assert cKDTree(theirs).query(ours)[0].max() < 1e-5 and cKDTree(ours).query(theirs)[0].max() < 1e-5


# --- values ---------------------------------------------------------------------------------
def test_bilinear_lookup_matches_direct_evaluation(capsule):
    """Low-frequency noise baked unfiltered, looked up bilinearly at random surface points, matches
    the noise evaluated there. Bilinear interpolation of a signal with wavelength λ on texels of
    size h errs by about (π h / λ)² / 2 of its amplitude; at 512² on the capsule h ≈ 0.005 and
    λ = 0.5 (frequency 2), so about 5e-4 — the bounds below leave room for the anisotropic texels
    near the poles, and fail at once if a texel were off by one, flipped in v, or took another face."""
    layers = nzp.Layers.single(frequency=2.0, isotropy=1.0, seed=5)
    result = nzp.bake(capsule, layers, size=512, filtered=False)
    s = nzp.samples.random_points(capsule, 20_000, seed=1)
    baked = lookup(result.value, s.uvs)
    direct = layers.evaluate(s, "surface", filtered=False)
    err = np.abs(baked - direct)
    assert np.sqrt(np.mean(err ** 2)) < 0.01, np.sqrt(np.mean(err ** 2))
    assert np.percentile(err, 99.9) < 0.05, np.percentile(err, 99.9)
    # the same lookup in a bake of another seed is unrelated: the comparison can fail
    other = nzp.bake(capsule, nzp.Layers.single(frequency=2.0, isotropy=1.0, seed=6), size=512, filtered=False)
    assert np.sqrt(np.mean((lookup(other.value, s.uvs) - direct) ** 2)) > 0.5


def _seam_points(surface, per_edge=5):
    """Points on uv seam edges, with their uv on each side: (uv_a, uv_b)."""
    F, UF = surface.faces, surface.uv_faces
    edges = {}
    for f in range(len(F)):
        for k in range(3):
            a, b = F[f, k], F[f, (k + 1) % 3]
            key = (min(a, b), max(a, b))
            uva, uvb = UF[f, k], UF[f, (k + 1) % 3]
            if a > b:
                uva, uvb = uvb, uva
            edges.setdefault(key, []).append((uva, uvb))
    t = (np.arange(per_edge) + 0.5) / per_edge
    side_a, side_b = [], []
    for sides in edges.values():
        if len(sides) == 2 and sides[0] != sides[1]:
            (a0, a1), (b0, b1) = sides
            UV = surface.uvs
            side_a.append(UV[a0] + t[:, None] * (UV[a1] - UV[a0]))
            side_b.append(UV[b0] + t[:, None] * (UV[b1] - UV[b0]))
    return np.concatenate(side_a), np.concatenate(side_b)


@pytest.fixture(scope="module")
def sphere():
    surface = nzp.load_surface(nzp.data.bundled_mesh("sphere"))
    return surface.with_atlas(resolution=512)


def test_surface_bake_is_continuous_across_uv_seams(sphere):
    """Both sides of a seam are the same surface point: a surface-domain bake looked up on either
    side of every seam of an xatlas atlas agrees to interpolation accuracy (about the error of a
    lookup inside a chart), while a uv-domain bake jumps."""
    uv_a, uv_b = _seam_points(sphere)
    assert len(uv_a) > 500
    layers = nzp.Layers.single(frequency=3.0, isotropy=1.0, seed=2)
    surf = nzp.bake(sphere, layers, size=512, filtered=False)
    jump = np.abs(lookup(surf.value, uv_a) - lookup(surf.value, uv_b))
    s = nzp.samples.random_points(sphere, 5000, seed=1)
    inner = np.abs(lookup(surf.value, s.uvs) - layers.evaluate(s, "surface", filtered=False))
    uvb = nzp.bake(sphere, layers, size=512, domain="uv")
    jump_uv = np.abs(lookup(uvb.value, uv_a) - lookup(uvb.value, uv_b))
    assert np.percentile(jump, 99) < 3 * np.percentile(inner, 99) + 0.005, (np.percentile(jump, 99),
                                                                            np.percentile(inner, 99))
    assert jump.max() < 0.03, jump.max()
    assert np.median(jump_uv) > 0.3


def test_surface_bake_of_a_coarse_mesh_is_seamless_through_the_exported_glb(tmp_path):
    """An 80-face icosphere: its vertex normals turn 20° across every face, where surface noise
    (whose kernels lie in the tangent plane) is most sensitive to them. Baked at 1024² with the
    default preset, the jump at each seam vertex of the exported GLB, its two uvs looked up
    bilinearly, over the noise's sd: surface noise as seamless as solid noise (measured RMS 0.017
    against 0.023, max 0.046 against 0.055), within the bounds RMS 0.02 and max 0.2; uv noise
    jumps (RMS 1.5: the test can fail)."""
    import trimesh

    from noisepaint import meshio, texio

    ico = trimesh.creation.icosphere(subdivisions=1)
    surface = nzp.Surface(ico.vertices, ico.faces, name="icosphere").with_atlas(resolution=1024)
    layers = nzp.Layers.preset("granite")
    bakes = {d: nzp.bake(surface, layers, size=1024, domain=d) for d in ("surface", "solid", "uv")}
    png = tmp_path / "colour.png"
    texio.write_color(png, bakes["surface"], "viridis")
    meshio.write_mesh(tmp_path / "ico.glb", surface, png)
    mesh = trimesh.load(tmp_path / "ico.glb", force="mesh", process=False)
    # seam vertices: one position, several uvs in the GLB
    pos = np.round(mesh.vertices, 6)
    _, key = np.unique(pos, axis=0, return_inverse=True)
    key = key.ravel()
    order = np.argsort(key, kind="stable")
    same = key[order][1:] == key[order][:-1]
    a, b = order[:-1][same], order[1:][same]
    uv_a, uv_b = mesh.visual.uv[a], mesh.visual.uv[b]
    moved = np.abs(uv_a - uv_b).max(axis=1) > 1e-6
    uv_a, uv_b = uv_a[moved], uv_b[moved]
    assert len(uv_a) >= 30
    jump = {}
    for d, r in bakes.items():
        sd = r.value[r.cover > 0].std()
        jump[d] = np.abs(lookup(r.value, uv_a) - lookup(r.value, uv_b)) / sd
    rms = {d: float(np.sqrt(np.mean(j ** 2))) for d, j in jump.items()}
    assert rms["surface"] <= 0.02 and jump["surface"].max() <= 0.2, (rms, jump["surface"].max())
    assert rms["surface"] <= 1.5 * rms["solid"] + 0.005, rms
    assert rms["uv"] > 0.3, rms


def test_unfiltered_bakes_of_noise_finer_than_a_texel_warn_or_are_refused(capsule, tmp_path, capsys):
    """Point samples of noise finer than half a cycle per texel alias (a warning); of noise a
    thousand cycles per texel finer, they hold nothing of it (refused before any work, naming the
    frequency). The capsule at 64² has texels of 0.041 units on the surface (its area over the
    texels its uvs cover)."""
    import warnings

    from noisepaint import cli

    fine = nzp.Layers.single(frequency=40.0, isotropy=1.0)  # 1.6 cycles per texel
    with pytest.warns(RuntimeWarning, match="cycles per texel: unfiltered, the bake aliases"):
        nzp.bake(capsule, fine, size=64, filtered=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nzp.bake(capsule, fine, size=64)  # filtered: fine
        nzp.bake(capsule, nzp.Layers.single(frequency=2.0, isotropy=1.0), size=64, filtered=False)
    with pytest.raises(ValueError, match=r"frequency 1e\+09 cycles per unit is .* cycles per texel"):
        nzp.bake(capsule, nzp.Layers.single(frequency=1e9), size=64, filtered=False)
    out = tmp_path / "x.exr"
    assert cli.main(["bake", "capsule_uv", "--frequency", "1e9", "--no-filter", "--size", "64", "-o", str(out)]) == 2
    assert "--no-filter" in capsys.readouterr().err and not out.exists()


def test_outputs_are_finite_and_deterministic(capsule):
    layers = nzp.Layers.preset("granite")
    for domain in nzp.baking.DOMAINS:
        r = nzp.bake(capsule, layers, size=96, domain=domain, mipmaps=True, variance=True)
        for level in r.levels:
            assert np.isfinite(level.value).all() and np.isfinite(level.variance).all()
            assert ((level.variance >= 0) & (level.variance <= 1.0 + 1e-6)).all()
    a = nzp.bake(capsule, layers, size=200, threads=1, tile=64)
    b = nzp.bake(capsule, layers, size=200, threads=2, tile=512)
    assert np.array_equal(a.value, b.value), "tiles or threads changed a value"


def test_padding_covers_what_it_promises(capsule):
    from scipy.ndimage import distance_transform_edt

    layers = nzp.Layers.single(frequency=4.0, isotropy=1.0)
    sphere = nzp.load_surface(nzp.data.bundled_mesh("sphere")).with_atlas(resolution=256)
    none = nzp.bake(sphere, layers, size=256, padding=0)
    four = nzp.bake(sphere, layers, size=256, padding=4)
    full = nzp.bake(sphere, layers, size=256, padding="infinite")
    covered = none.cover > 0
    assert 0.2 < covered.mean() < 0.95
    assert (none.value[~covered] == 0).all()
    dist, (iy, ix) = distance_transform_edt(~covered, return_indices=True)
    near = ~covered & (dist <= 4)
    # within 4 texels: the nearest covered texel's value; beyond: untouched
    assert np.array_equal(four.value[near], none.value[iy[near], ix[near]])
    assert (four.value[~covered & (dist > 4)] == 0).all()
    assert np.array_equal(four.value[covered], none.value[covered])
    # infinite: every texel, covered ones unchanged, fill within the covered values' range
    assert np.array_equal(full.value[covered], none.value[covered])
    gap = full.value[~covered]
    assert (gap != 0).mean() > 0.99
    assert gap.min() >= none.value[covered].min() - 1e-6 and gap.max() <= none.value[covered].max() + 1e-6


def test_pad_fills_smoothly():
    img = np.zeros((64, 64), np.float32)
    filled = np.zeros((64, 64), bool)
    filled[20:40, 20:40] = True
    yy, xx = np.mgrid[0:64, 0:64]
    img[filled] = (0.05 * xx)[filled]
    out = img.copy()
    baking.pad([out], filled, "infinite")
    assert np.array_equal(out[filled], img[filled])
    # the fill continues a ramp without jumps of more than a few of its steps
    assert np.abs(np.diff(out, axis=1)).max() < 0.3


# --- filtering ------------------------------------------------------------------------------
def _reference_level(surface, result, level, count=1500, n=24):
    """Reference for one level at `count` random interior texels: the unfiltered noise averaged
    under the texel's Gaussian filter (std filter_width texels) on the texel's plane, by an
    n x n Gaussian-weighted grid over +-3.5 std (a quadrature of a smooth integrand: its error is
    far below the bounds tested, unlike Monte Carlo's)."""
    lv = result.levels[level]
    w, h = lv.size
    tex = nzp.samples.texels(surface, w, h)
    keep = np.flatnonzero(tex.cover == 2)
    keep = np.random.default_rng(0).choice(keep, size=min(count, len(keep)), replace=False)
    idx, s = tex.index[keep], tex.samples.take(keep)
    sigma = result.options["filter_width"]
    x = np.linspace(-3.5, 3.5, n)
    wts = np.exp(-0.5 * x ** 2)
    acc = np.zeros(len(idx))
    total = 0.0
    for i, dx in enumerate(x):
        for j, dy in enumerate(x):
            wij = wts[i] * wts[j]
            acc += wij * result.layers.evaluate(s.shifted(sigma * dx, sigma * dy), "surface", filtered=False)
            total += wij
    return idx, acc / total


def test_mip_levels_match_a_supersampled_reference(plane):
    """Level k of a filtered mip chain, evaluated with level k's footprints, agrees with the
    supersampled unfiltered noise under the same Gaussian texel filter; point samples alias.
    On the plane the texel footprint is exact, so the filter should match to float precision."""
    layers = nzp.Layers.single(frequency=6.0, isotropy=1.0, seed=4)
    filt = nzp.bake(plane, layers, size=256, mipmaps=True)
    point = nzp.bake(plane, layers, size=256, mipmaps=True, filtered=False)
    # 0.19 cycles per texel at level 0, so 0.375 at level 1 and 0.75 (above Nyquist) at level 2
    for level in (1, 2):
        idx, ref = _reference_level(plane, filt, level)
        f = filt.levels[level].value.ravel()[idx]
        p = point.levels[level].value.ravel()[idx]
        scale = ref.std()
        err_f = np.sqrt(np.mean((f - ref) ** 2)) / scale
        err_p = np.sqrt(np.mean((p - ref) ** 2)) / scale
        # the kernels are windowed (tapered to zero at the support radius), which the analytic
        # filter treats as plain Gaussians: measured 2 % where half the amplitude survives
        # (level 1) and 6 % where an eighth does (level 2), in every domain
        assert err_f < (0.04, 0.1)[level - 1], (level, err_f)
        assert err_p > 1.0, (level, err_p)


def test_mip_file_levels_are_the_baked_levels(plane, tmp_path):
    r = nzp.bake(plane, nzp.Layers.single(frequency=4.0, isotropy=1.0), size=128, mipmaps=True, variance=True)
    exr = texio.write_data(tmp_path / "n.exr", r, variance=True)
    tx = texio.write_data(tmp_path / "n.tx", r)
    for k in (0, 3, len(r.levels) - 1):
        a = texio.read_image(exr, k)
        assert a.shape == r.levels[k].value.shape + (2,)
        assert np.allclose(a[..., 0], r.levels[k].value, atol=2e-3 * max(1, np.abs(r.levels[k].value).max()))
        assert np.allclose(a[..., 1], r.levels[k].variance, atol=2e-3)
        assert np.allclose(texio.read_image(tx, k)[..., 0], r.levels[k].value, atol=1e-6)
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(exr))
    assert buf.nmiplevels == len(r.levels) == 8 and buf.spec().channelnames == ("noise", "variance")
    assert buf.spec().tile_width > 0


def test_colour_map_is_filtered_by_the_lost_variance(plane):
    """A threshold map of heavily filtered noise: the variance-filtered colour matches the mean
    colour of supersamples; applying the map to the filtered value (or to a point sample) does not."""
    from noisepaint import colormaps

    layers = nzp.Layers.single(frequency=24.0, isotropy=1.0, seed=4)
    r = nzp.bake(plane, layers, size=256, mipmaps=True, variance=True)
    level = 3
    lv = r.levels[level]
    w, h = lv.size
    tex = nzp.samples.texels(plane, w, h)
    keep = tex.cover == 2
    idx, s = tex.index[keep], tex.samples.take(keep)
    g = np.random.default_rng(1).standard_normal((400, 2)) * 0.5
    ref = np.zeros(len(idx))
    lin = colormaps.srgb_to_linear
    for d in g:
        v = r.layers.evaluate(s.shifted(*d), "surface", filtered=False)
        ref += lin(colormaps.apply(v, cmap="threshold")[:, 0])
    ref /= len(g)
    ours = lin(colormaps.apply(lv.value.ravel()[idx], lv.variance.ravel()[idx], cmap="threshold")[:, 0])
    naive = lin(colormaps.apply(lv.value.ravel()[idx], cmap="threshold")[:, 0])
    e_ours = np.sqrt(np.mean((ours - ref) ** 2))
    e_naive = np.sqrt(np.mean((naive - ref) ** 2))
    assert e_ours < 0.08 and e_naive > 3 * e_ours, (e_ours, e_naive)


# --- uv domain ------------------------------------------------------------------------------
def _local_frequency(surface, image, faces_mask, rng, n=20_000):
    """sqrt(E|dn/ds|^2 / (2 pi^2 E n^2)) over the faces in the mask, by central differences of
    bilinear lookups in `image` along random tangent directions on the surface (isotropic noise
    of a ring at F0: E[(dn/ds)^2] = 2 pi^2 F0^2 E[n^2] along any one direction). The variance is
    the region's own: a cap a few periods across realises a variance far from the global one."""
    s = nzp.samples.random_points(surface, n * 30, seed=int(rng.integers(1 << 30)))
    sel = faces_mask[s.face]
    face, bary = s.face[sel][:n], s.barycentrics[sel][:n]
    D = surface.uv_to_surface[face]                            # dP/duv
    fr = surface.face_frames()[face]
    ang = rng.random(len(face)) * 2 * np.pi
    t = np.cos(ang)[:, None] * fr[:, 0] + np.sin(ang)[:, None] * fr[:, 1]
    duv = np.einsum("kij,kj->ki", np.linalg.pinv(D), t)          # uv step per unit of surface length
    uv = np.einsum("kc,kcd->kd", bary, surface.uvs[surface.uv_faces[face]])
    eps = 0.01
    d = (lookup(image, uv + eps * duv) - lookup(image, uv - eps * duv)) / (2 * eps)
    return math.sqrt(np.mean(d ** 2) / (2 * np.mean(lookup(image, uv) ** 2))) / math.pi


def _stretch_bands(surface):
    """Faces by the uv map's σmax/σmin: near-conformal, and three bands of stretch."""
    a = surface.uv_distortion()["angle"]
    return {"mild": a <= 1.2, "1.5-3": (a > 1.5) & (a <= 3), "3-6": (a > 3) & (a <= 6), ">6": a > 6}


def test_uv_compensation_keeps_frequency_uniform_on_the_surface(capsule):
    """The capsule's cylindrical uvs stretch the caps anisotropically (σmax/σmin of the uv map
    from 1 on the barrel to over 10 at the poles). With the uv Jacobians the noise's local
    frequency on the surface is the requested one on near-conformal faces; on faces stretched
    1.5-3x it is 13-25 % above the mild faces' (seeds 0-3: the kernels, radius 0.57, reach the
    pole from there; see the next test) where without them it is 70-90 % high."""
    bands = _stretch_bands(capsule)
    mild, stretched = bands["mild"], bands["1.5-3"]
    assert mild.sum() > 1000 and stretched.sum() > 500
    F0 = 3.0
    # without compensation the frequency is in cycles per uv unit: pick it to match the mild
    # faces (uv length per world length there: sqrt(area ratio / surface area), the uvs
    # filling [0, 1]^2)
    d = capsule.uv_distortion()
    per_uv = F0 * math.sqrt(capsule.area / np.nanmedian(d["area"][mild]))
    ratios = {True: [], False: []}
    for seed in (0, 1):
        for compensate, f in ((True, F0), (False, per_uv)):
            r = nzp.bake(capsule, nzp.Layers.single(frequency=f, isotropy=1.0, seed=seed), size=1024, domain="uv",
                         compensate=compensate)
            f_mild = _local_frequency(capsule, r.value, mild, np.random.default_rng(0))
            f_str = _local_frequency(capsule, r.value, stretched, np.random.default_rng(1))
            assert abs(f_mild / F0 - 1) < 0.1, (seed, compensate, f_mild)
            ratios[compensate].append(f_str / f_mild)
    comp, plain = np.mean(ratios[True]), np.mean(ratios[False])
    assert comp < 1.3 and plain > 1.5 and comp - 1 < 0.4 * (plain - 1), ratios


def _uv_bake(surface, frequency, seed, jacobians, size=1024):
    """Unfiltered uv noise at the texels of a size² atlas image, with the given uv Jacobians."""
    tex = nzp.samples.texels(surface, size, size, face_jacobians=jacobians)
    v = nzp.Layers.single(frequency=frequency, isotropy=1.0, seed=seed).evaluate(tex.samples, "uv", filtered=False)
    image = np.zeros(size * size, np.float32)
    image[tex.index] = v
    return image.reshape(size, size)


def test_interpolated_jacobians_follow_the_stretch_between_faces(capsule):
    """Per-face Jacobians step at every edge, so kernels straddling edges change shape there; on
    the capsule's caps, where the stretch changes from face to face, the per-corner Jacobians
    (interpolated) keep the local frequency near the mild faces' where the per-face ones do not.
    A kernel that reaches the pole cannot stay rigid on the surface with any Jacobian (the polar
    map turns within it), so the bands are those its radius clears: at F0 = 6 (radius 0.28)
    σmax/σmin 1.5-3 (pole distance 0.15-0.28; measured 1-5 % high with corners, 10-14 % per face),
    at F0 = 12 (radius 0.14) also 3-6 (0.07-0.14; 3-7 % against 7-11 %)."""
    bands = _stretch_bands(capsule)
    corner, face = nzp.fields.corner_uv_jacobians(capsule), nzp.fields.uv_jacobians(capsule)
    excess = {}
    for F0, band in ((6.0, "1.5-3"), (12.0, "3-6")):
        for name, J in (("corner", corner), ("face", face)):
            ratios = []
            for seed in (0, 1, 2):
                img = _uv_bake(capsule, F0, seed, J)
                rng = np.random.default_rng(seed)
                ratios.append(_local_frequency(capsule, img, bands[band], rng)
                              / _local_frequency(capsule, img, bands["mild"], rng))
            excess[F0, name] = np.mean(ratios) - 1
    for F0 in (6.0, 12.0):
        assert abs(excess[F0, "corner"]) < 0.08 and excess[F0, "face"] > 1.4 * excess[F0, "corner"], excess


# --- normal maps and files ------------------------------------------------------------------
def test_normal_map_tilts_against_the_height_gradient(plane):
    """Tangent space (OpenGL): x along +u, y along +v. Where the height rises with u the normal
    leans towards -u; likewise for v."""
    r = nzp.bake(plane, nzp.Layers.single(frequency=1.0, isotropy=1.0), size=128)
    nm = nzp.normal_map(r, strength=0.5)
    h = r.value.astype(np.float64)
    dh_du = np.gradient(h, axis=1)
    dh_dv = -np.gradient(h, axis=0)  # rows run down, v up
    inner = (slice(2, -2), slice(2, -2))
    cx = np.corrcoef(nm[..., 0][inner].ravel(), -dh_du[inner].ravel())[0, 1]
    cy = np.corrcoef(nm[..., 1][inner].ravel(), -dh_dv[inner].ravel())[0, 1]
    assert cx > 0.95 and cy > 0.95, (cx, cy)
    assert np.allclose(np.linalg.norm(nm, axis=2), 1.0, atol=1e-5)


@pytest.mark.parametrize("ext", [".glb", ".obj"])
def test_exported_mesh_reloads_with_its_uvs_and_texture(capsule, tmp_path, ext):
    import trimesh
    from PIL import Image

    r = nzp.bake(capsule, nzp.Layers.single(frequency=3.0, isotropy=1.0), size=64, variance=True)
    png = texio.write_color(tmp_path / "c.png", r, "viridis")
    out = nzp.meshio.write_mesh(tmp_path / f"m{ext}", capsule, png)
    loaded = trimesh.load(out, force="mesh", process=False)
    # every face corner: the same (position, uv) pairs, as sets
    ours = np.concatenate([capsule.vertices[capsule.faces.ravel()], capsule.uvs[capsule.uv_faces.ravel()]], axis=1)
    theirs = np.concatenate([loaded.vertices[loaded.faces.ravel()], loaded.visual.uv[loaded.faces.ravel()]], axis=1)
    from scipy.spatial import cKDTree

    # GLB stores float32: match within 1e-5 both ways
    assert cKDTree(theirs).query(ours)[0].max() < 1e-5
    assert cKDTree(ours).query(theirs)[0].max() < 1e-5
    mat = loaded.visual.material
    image = getattr(mat, "baseColorTexture", None) or getattr(mat, "image", None)
    assert image is not None
    assert np.array_equal(np.asarray(image.convert("RGB")), np.asarray(Image.open(png).convert("RGB")))


@pytest.mark.parametrize("ext", [".glb", ".obj"])
def test_an_exported_mesh_far_from_the_origin_keeps_its_shape(capsule, tmp_path, ext):
    """Map coordinates (10^7) in float32 keep about a unit: a GLB holds the positions about the
    box's centre with the node's translation putting them back, an OBJ as many digits as they
    need. Reloaded (transforms applied), every corner within 1e-6 of the mesh's size."""
    import trimesh

    offset = np.array([7.1e6, 9.8e6, 123.0])
    far = nzp.Surface(capsule.vertices + offset, capsule.faces, uvs=capsule.uvs, uv_faces=capsule.uv_faces,
                      name="far")
    r = nzp.bake(capsule, nzp.Layers.single(frequency=3.0), size=32)
    png = texio.write_color(tmp_path / "c.png", r, "viridis")
    out = nzp.meshio.write_mesh(tmp_path / f"m{ext}", far, png)
    loaded = trimesh.load(out, force="mesh", process=False)
    from scipy.spatial import cKDTree

    size = np.ptp(capsule.vertices, axis=0).max()
    assert cKDTree(loaded.vertices - offset).query(capsule.vertices)[0].max() < 1e-6 * size
    assert cKDTree(capsule.vertices).query(loaded.vertices - offset)[0].max() < 1e-6 * size


def test_writers_are_atomic_and_check_their_input(plane, tmp_path):
    r = nzp.bake(plane, nzp.Layers.single(frequency=2.0), size=32)
    target = tmp_path / "keep.png"
    target.write_bytes(b"precious")
    with pytest.raises(ValueError, match="unknown colour map"):
        texio.write_color(target, r, "no-such-map")
    with pytest.raises(ValueError, match="must be one of"):
        texio.write_data(tmp_path / "x.jpg", r)
    with pytest.raises(ValueError, match="mip-mapped"):
        texio.write_data(tmp_path / "x.tx", r)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        texio.write_data(tmp_path / "missing" / "x.exr", r)
    assert target.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.png"]


def test_bake_rejects_bad_arguments(plane):
    layers = nzp.Layers.single(frequency=2.0)
    with pytest.raises(ValueError, match="domain"):
        nzp.bake(plane, layers, domain="volume")
    with pytest.raises(ValueError, match="texture size"):
        nzp.bake(plane, layers, size=0)
    with pytest.raises(ValueError, match="padding"):
        nzp.bake(plane, layers, padding="lots")
    with pytest.raises(ValueError, match="aa"):
        nzp.bake(plane, layers, aa=4)  # supersampling is for unfiltered comparisons
    with pytest.raises(ValueError, match="layers"):
        nzp.bake(plane, {"frequency": 2})
    with pytest.raises(ValueError, match="weight"):
        nzp.Layers((nzp.Layer(2.0, weight=0.0),))
    with pytest.raises(ValueError, match="frequency"):
        nzp.Layers.single(frequency=-1.0)
    with pytest.raises(ValueError, match="unknown preset"):
        nzp.Layers.preset("marble")


def test_layers_file_round_trip_and_errors(tmp_path):
    import json

    stack = nzp.Layers.preset("woven")
    path = tmp_path / "layers.json"
    path.write_text(json.dumps(stack.to_dict()))
    assert nzp.Layers.load(path) == stack
    path.write_text('{"layers": [{"frequency": 3, "colour": 1}]}')
    with pytest.raises(ValueError, match="unknown keys"):
        nzp.Layers.load(path)
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        nzp.Layers.load(path)
    with pytest.raises(FileNotFoundError):
        nzp.Layers.load(tmp_path / "none.json")


def test_layer_stack_keeps_unit_variance(plane):
    r = nzp.bake(plane, nzp.Layers.preset("granite"), size=256, filtered=False)
    v = r.value[r.cover == 2]
    assert abs(v.std() - 1.0) < 0.1 and abs(v.mean()) < 0.1
