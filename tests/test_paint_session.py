"""Session files: save and load give the same painting; bad files are refused saying why; a
session bakes headlessly to what the canvas shows."""
import io
import json
import zipfile

import numpy as np
import pytest

from noisepaint import cli, texio
from noisepaint.noise.layers import Layer
from noisepaint.paint import session as SF
from noisepaint.paint.bake import bake_canvas
from noisepaint.paint.canvas import Canvas, PaintLayer

from paint_meshes import two_sheets, write_obj

DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture(scope="module")
def painted(tmp_path_factory):
    """A painted canvas of the two sheets, its mesh file and its saved session."""
    folder = tmp_path_factory.mktemp("session")
    mesh = write_obj(two_sheets(), folder / "sheets.obj")
    from noisepaint.meshio import load_surface

    surface = load_surface(mesh)
    layers = [PaintLayer(Layer(12.0, isotropy=1.0), "surface", "coarse"),
              PaintLayer(Layer(30.0, isotropy=0.0, seed=3), "surface", "fine lines"),
              PaintLayer(Layer(20.0, isotropy=1.0, seed=5), "solid", "solid", visible=False)]
    c = Canvas(surface, layers, 96, threads=2, colormap="viridis")
    for k, (x, brush) in enumerate(((0.3, "erase"), (0.6, "mask"))):
        rec = c.stroke(brush)
        for y in np.linspace(0.2, 0.8, 7):
            centre = np.array([x, y, 0.0])
            face = int(c.surface.locate(centre[None]).face[0])
            c.dab(k, brush, centre, face, DOWN, 0.12, 0.9, recorder=rec)
        c.end_stroke(rec)
    c.comb(np.array([[0.1, 0.1, 0.0], [0.9, 0.9, 0.0]]), 1)
    camera = {"position": [0.5, 0.5, 3.0], "focal_point": [0.5, 0.5, 0.0], "up": [0, 1, 0], "fov": 30.0}
    path = SF.save(SF.of_canvas(c, mesh, camera), folder / "painting.noisepaint")
    return c, mesh, path


def test_save_then_load_gives_the_same_painting(painted):
    c, mesh, path = painted
    sess = SF.load(path)
    assert sess.mesh_path.resolve() == mesh.resolve()
    assert [(pl.layer, pl.domain, pl.name, pl.visible) for pl in sess.layers] == \
        [(pl.layer, pl.domain, pl.name, pl.visible) for pl in c.layers]
    assert sess.camera["position"] == [0.5, 0.5, 3.0] and sess.colormap == "viridis" and sess.size == 96
    assert sess.combs.keys() == {1} and len(sess.combs[1]) == 1 and np.array_equal(sess.combs[1][0], c.combs_of(1)[0])
    assert np.array_equal(sess.uvs, c.uv_corners)
    mine = {(k, name): c.image(k, name) for k in range(3) for name in ("mask", "frequency")
            if c.image(k, name) is not None}
    assert mine.keys() == sess.images.keys()
    assert all(np.array_equal(mine[key], sess.images[key]) for key in mine)
    # the reopened canvas is the same picture, texel for texel
    again = SF.canvas_for(sess, SF.surface_for(sess), threads=2)
    assert np.array_equal(again.rgb, c.rgb)
    assert np.abs(again.value_image() - c.value_image()).max() < 1e-6
    # and saving it again gives the same manifest and arrays
    second = SF.save(SF.of_canvas(again, mesh, sess.camera), path.with_name("again.noisepaint"))
    with zipfile.ZipFile(path) as a, zipfile.ZipFile(second) as b:
        assert json.loads(a.read("session.json")) == json.loads(b.read("session.json"))


def _rewrite(path, target, manifest=None, arrays=None, drop=None):
    with zipfile.ZipFile(path) as z:
        members = {name: z.read(name) for name in z.namelist()}
    if manifest is not None:
        members["session.json"] = json.dumps(manifest(json.loads(members["session.json"]))).encode()
    if arrays is not None:
        members["arrays.npz"] = arrays
    if drop:
        members.pop(drop)
    with zipfile.ZipFile(target, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    return target


def test_bad_session_files_are_refused_saying_why(painted, tmp_path):
    _, _, path = painted
    data = path.read_bytes()
    cases = []
    (tmp_path / "random.noisepaint").write_bytes(np.random.default_rng(0).bytes(4000))
    cases.append(("random.noisepaint", "not a noisepaint session, or truncated or corrupt"))
    (tmp_path / "cut.noisepaint").write_bytes(data[: len(data) // 2])
    cases.append(("cut.noisepaint", "truncated or corrupt"))
    _rewrite(path, tmp_path / "future.noisepaint", manifest=lambda m: {**m, "version": 99})
    cases.append(("future.noisepaint", "newer noisepaint \\(session version 99; this one reads up to 2\\)"))
    _rewrite(path, tmp_path / "other.noisepaint", manifest=lambda m: {**m, "format": "something"})
    cases.append(("other.noisepaint", "names no noisepaint-session format"))
    _rewrite(path, tmp_path / "noarrays.noisepaint", drop="arrays.npz")
    cases.append(("noarrays.noisepaint", "without session.json and arrays.npz"))
    _rewrite(path, tmp_path / "badnpz.noisepaint", arrays=b"PK\x03\x04 not really")
    cases.append(("badnpz.noisepaint", "arrays are truncated or corrupt"))
    buf = io.BytesIO()
    np.savez(buf, uvs=np.zeros(3))
    _rewrite(path, tmp_path / "missing.noisepaint", arrays=buf.getvalue())
    cases.append(("missing.noisepaint", "names array 'layer0_mask', which the session does not hold"))
    _rewrite(path, tmp_path / "json.noisepaint", manifest=lambda m: {**m, "layers": [{"domain": "surface"}]})
    cases.append(("json.noisepaint", "lacks or misspells an entry"))
    # a pickled object array: np.load with allow_pickle=False refuses it (nothing is executed)
    buf = io.BytesIO()
    np.save(buf, np.array([object()], dtype=object), allow_pickle=True)
    payload = io.BytesIO()
    with zipfile.ZipFile(payload, "w") as z:
        z.writestr("uvs.npy", buf.getvalue())
    _rewrite(path, tmp_path / "pickle.noisepaint", arrays=payload.getvalue())
    cases.append(("pickle.noisepaint", "arrays are truncated or corrupt"))
    for name, message in cases:
        with pytest.raises(SF.SessionError, match=message):
            SF.load(tmp_path / name)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        SF.load(tmp_path / "absent.noisepaint")


def test_a_changed_mesh_is_reported(painted, tmp_path):
    c, mesh, path = painted
    sess = SF.load(path)
    moved = tmp_path / "moved.obj"
    text = mesh.read_text().splitlines()
    text[0] = "v 0.01 0 0"  # one vertex moved
    moved.write_text("\n".join(text) + "\n")
    with pytest.raises(SF.SessionError, match="changed since the session was painted on it"):
        SF.surface_for(sess, moved)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        SF.surface_for(sess, tmp_path / "gone.obj")


def test_saving_never_damages_the_existing_file(painted, tmp_path, monkeypatch):
    c, mesh, path = painted
    target = tmp_path / "keep.noisepaint"
    target.write_bytes(path.read_bytes())
    before = target.read_bytes()

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(zipfile.ZipFile, "writestr", broken)
    with pytest.raises(OSError, match="no space left on device"):
        SF.save(SF.of_canvas(c, mesh), target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.noisepaint"]  # no temporary left


def test_autosave_paths_and_which_is_newer(painted, tmp_path):
    c, mesh, path = painted
    target = tmp_path / "p.noisepaint"
    target.write_bytes(path.read_bytes())
    auto = SF.autosave_path(target, mesh)
    assert auto.name == "p.noisepaint.autosave" and auto.parent == tmp_path
    assert SF.newer_autosave(target, mesh) is None
    SF.save(SF.of_canvas(c, mesh), auto)
    import os

    os.utime(target, (1, 1))  # the file older than its autosave
    assert SF.newer_autosave(target, mesh) == auto
    assert SF.load(auto).size == 96


def test_bake_session_writes_what_the_canvas_shows(painted, tmp_path):
    c, mesh, path = painted
    out = tmp_path / "baked.exr"
    assert cli.main(["bake", "--session", str(path), "--size", "96", "-o", str(out), "-q"]) == 0
    baked = texio.read_image(out)[..., 0]
    covered = c.row_of_pixel.reshape(96, 96) >= 0
    want = c.value_image()
    assert np.abs(baked - want)[covered].max() < 2e-3  # half floats
    # at another size the painted fields are resampled: the same picture, finer
    out2 = tmp_path / "big.exr"
    assert cli.main(["bake", "--session", str(path), "--size", "192", "-o", str(out2), "-q"]) == 0
    big = bake_canvas(c, 192)
    assert np.abs(texio.read_image(out2)[..., 0] - big.value).max() < 2e-3
    mask = big.layers.fields[0]["mask"].image
    assert mask.shape == (192, 192) and mask.min() < 0.2


def test_bake_session_refuses_mixed_options(painted, tmp_path, capsys):
    _, _, path = painted
    assert cli.main(["bake", "--session", str(path), "--preset", "granite", "-o", str(tmp_path / "x.exr")]) == 2
    assert "--session holds the layers" in capsys.readouterr().err
    assert cli.main(["bake", "--session", str(path), "--atlas-mode", "fast", "-o", str(tmp_path / "x.exr")]) == 2
    assert "drop --atlas-mode" in capsys.readouterr().err
    assert cli.main(["bake", "--session", str(tmp_path / "none.noisepaint"), "-o", str(tmp_path / "x.exr")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "x.exr").exists()


def test_a_version_1_session_opens_with_its_combs_on_every_layer(painted, tmp_path):
    """Version 1 held one list of combs that every layer followed: such a file opens with the
    combs on each layer (the aligned ones following them), and a comb that is not a (k, 3)
    polyline is refused naming it."""
    c, mesh, path = painted

    def as_version_1(m):
        names = [n for entry in m["layers"] for n in entry.pop("combs")]
        return {**m, "version": 1, "combs": names}

    old = tmp_path / "v1.noisepaint"
    _rewrite(path, old, manifest=as_version_1)
    sess = SF.load(old)
    assert sess.combs.keys() == {0, 1, 2}
    assert all(np.array_equal(sess.combs[k][0], c.combs_of(1)[0]) for k in range(3))
    again = SF.canvas_for(sess, SF.surface_for(sess, mesh), threads=2)
    assert all(again.layer_field(k) is not again.field for k in range(3))

    def bad_comb(m):
        m["layers"][1]["combs"] = ["uvs"]  # an array of the wrong shape
        return m

    _rewrite(path, tmp_path / "badcomb.noisepaint", manifest=bad_comb)
    with pytest.raises(SF.SessionError, match=r"layers\[1\]\.combs\[0\] must be a finite \(k, 3\) polyline"):
        SF.load(tmp_path / "badcomb.noisepaint")
