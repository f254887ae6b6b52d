"""UDIM layouts: faces outside the range found and measured, moved into it by whole tiles, and
the fraction of the surface a bake covers measured as a renderer would look it up."""
import re

import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import baking, cli, udim


def _grid(tiles_u=range(-3, 3), tiles_v=range(-1, 1), area_of=None):
    """A flat grid of unit quads, one per uv tile (i, j), sharing its vertices (one component);
    each quad's uvs fill its tile with a 0.05 margin. `area_of(i, j)` scales a quad's height,
    so areas differ from tile to tile."""
    area_of = area_of or (lambda i, j: 1.0)
    cols, rows = list(tiles_u), list(tiles_v)
    heights = np.cumsum([0.0] + [area_of(cols[0], j) for j in rows])
    V = np.array([[x, y, 0.0] for y in heights for x in range(len(cols) + 1)], float)
    n = len(cols) + 1
    F, UV, UF = [], [], []
    for r, j in enumerate(rows):
        for c, i in enumerate(cols):
            a, b, d, e = r * n + c, r * n + c + 1, (r + 1) * n + c + 1, (r + 1) * n + c
            k = len(UV)
            UV += [[i + 0.05, j + 0.05], [i + 0.95, j + 0.05], [i + 0.95, j + 0.95], [i + 0.05, j + 0.95]]
            F += [[a, b, d], [a, d, e]]
            UF += [[k, k + 1, k + 2], [k, k + 2, k + 3]]
    return nzp.Surface(V, np.array(F), uvs=np.array(UV), uv_faces=np.array(UF), name="grid")


def test_faces_outside_the_range_are_found_and_measured():
    # rows of heights 1 (v = -1) and 3 (v = 0): the v < 0 row is a quarter of the area
    surface = _grid(range(-2, 2), range(-1, 1), area_of=lambda i, j: 1.0 if j < 0 else 3.0)
    lay = udim.layout(surface)
    assert lay.tiles == [1001, 1002]
    # outside: the v = -1 row (8 faces, area 4 of 16) and the u < 0 half of the v = 0 row (4 faces, 6)
    assert lay.outside_faces == 12 and lay.outside_area == pytest.approx(10 / 16)
    assert lay.reaching_faces == 0 and lay.shift == (2, 1)
    assert np.allclose(lay.lo, (-1.95, -0.95)) and np.allclose(lay.hi, (1.95, 0.95))
    (line,) = lay.lines()
    assert "12 of 16 faces (62.5 % of the area)" in line and "u < 0, v < 0" in line and "(+2, +1)" in line
    assert surface.uv_tiles.tolist().count(0) == 12


def test_wrapping_moves_every_tile_whole():
    surface = _grid()
    moved, shift = udim.wrap(surface)
    assert shift == (3, 1)
    assert udim.layout(moved).outside_faces == 0
    assert np.array_equal(moved.uvs - surface.uvs, np.broadcast_to([3.0, 1.0], surface.uvs.shape))
    # each source tile (i, j) became tile (i + 3, j + 1): its content, not a mixture
    expected = 1001 + (np.floor(surface.uvs[surface.uv_faces].mean(axis=1)) + [3, 1]) @ np.array([1, 10])
    assert np.array_equal(moved.uv_tiles, expected.astype(np.int64))
    assert udim.wrap(moved) == (moved, (0, 0))


def test_a_layout_wider_than_ten_columns_cannot_be_moved():
    surface = _grid(range(-6, 6), range(0, 1))
    assert udim.layout(surface).shift is None
    with pytest.raises(ValueError, match="more than the UDIM range's 10 columns"):
        udim.wrap(surface)


def test_faces_reaching_past_their_tile_are_reported():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    surface = nzp.Surface(V, np.array([[0, 1, 2]]), uvs=np.array([[0.1, 0.1], [1.4, 0.1], [0.1, 0.9]]),
                          uv_faces=np.array([[0, 1, 2]]))
    lay = udim.layout(surface)
    assert lay.tiles == [1001] and lay.reaching_faces == 1 and lay.reaching_area == pytest.approx(1.0)
    assert "reach past their UDIM tile's square" in lay.lines()[0]
    # a face whose centroid hangs over the range's edge (u < 0) belongs to the tile it overlaps
    over = nzp.Surface(V, np.array([[0, 1, 2]]), uvs=np.array([[-0.3, 0.1], [0.1, 0.1], [-0.3, 0.5]]),
                       uv_faces=np.array([[0, 1, 2]]))
    assert over.uv_tiles.tolist() == [1001]
    assert udim.layout(over).outside_faces == 0 and udim.layout(over).reaching_faces == 1


def test_coverage_is_what_a_lookup_finds():
    """The measured coverage of a bake of the grid is the in-range area (a quarter here); after
    the move it is all of it, less the 0.05 margins' texels the bake pads (cover 0)."""
    layers = nzp.Layers.single(frequency=2.0, isotropy=1.0)
    surface = _grid()
    results = baking.bake_tiles(surface, layers, size=32, filtered=False)
    assert sorted(results) == [1001, 1002, 1003]
    assert udim.coverage(surface, results) == pytest.approx(0.25, abs=0.005)
    moved, _ = udim.wrap(surface)
    assert udim.coverage(moved, baking.bake_tiles(moved, layers, size=32, filtered=False)) > 0.999
    # a tile left out is missed by exactly its share
    partial = {t: r for t, r in results.items() if t != 1002}
    assert udim.coverage(surface, partial) == pytest.approx(0.25 - 1 / 12, abs=0.005)


def test_a_bake_with_no_face_in_range_says_how_to_fix_it():
    surface = _grid(range(-2, 0), range(-1, 0))
    with pytest.raises(ValueError, match="no face's uvs lie in the UDIM range .* --wrap-uvs"):
        nzp.bake(surface, nzp.Layers.single(frequency=2.0), size=16)


def _write_obj(surface, path):
    lines = [f"v {x} {y} {z}" for x, y, z in surface.vertices]
    lines += [f"vt {u} {v}" for u, v in surface.uvs]
    lines += [f"f {a + 1}/{ta + 1} {b + 1}/{tb + 1} {c + 1}/{tc + 1}"
              for (a, b, c), (ta, tb, tc) in zip(surface.faces, surface.uv_faces)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_the_command_line_reports_and_moves_a_layout(tmp_path, capsys):
    mesh = _write_obj(_grid(), tmp_path / "grid.obj")
    assert cli.main(["inspect", str(mesh)]) == 0
    out = capsys.readouterr().out
    assert "spanning u -2.95..2.95, v -0.95..0.95" in out and "warning: 18 of 24 faces (75.0 % of the area)" in out

    assert cli.main(["bake", str(mesh), "-q", "--size", "32", "-o", str(tmp_path / "a.exr")]) == 0
    captured = capsys.readouterr()
    covered = re.search(r"the textures cover ([0-9.]+) % of the surface", captured.out)
    assert covered and float(covered.group(1)) == pytest.approx(25.0, abs=0.5), captured.out
    assert "--wrap-uvs moves the layout by (+3, +1) tiles" in captured.err
    assert re.search(r"7[45]\.[0-9] % of the surface has no baked texel", captured.err), captured.err
    assert sorted(p.name for p in tmp_path.glob("a.*.exr")) == ["a.1001.exr", "a.1002.exr", "a.1003.exr"]

    assert cli.main(["bake", str(mesh), "-q", "--size", "32", "--wrap-uvs", "-o", str(tmp_path / "b.<UDIM>.exr")]) == 0
    captured = capsys.readouterr()
    assert "moved the uvs by (+3, +1) tiles" in captured.out and "tile 1001 holds what lay at u -3..-2, v -1..0" \
        in captured.out
    assert "the textures cover 100.0 %" in captured.out and "warning" not in captured.err
    assert len(list(tmp_path.glob("b.*.exr"))) == 12

    assert cli.main(["bake", str(mesh), "-q", "--wrap-uvs", "--atlas", "-o", str(tmp_path / "c.exr")]) == 2
    assert "give one of them" in capsys.readouterr().err
