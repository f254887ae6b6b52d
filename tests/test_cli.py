"""The `noisepaint` command: help, the demo job, and errors that leave nothing behind."""
import subprocess
import sys

import numpy as np
import pytest

from noisepaint import cli
from noisepaint.data import bundled_mesh, bundled_meshes


def test_help_explains_the_commands(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "demo" in out and "meshes" in out
    with pytest.raises(SystemExit):
        cli.main(["demo", "--help"])
    out = capsys.readouterr().out
    assert "--frequency" in out and "cycles per world unit" in out


def test_bundled_meshes_are_installed():
    meshes = bundled_meshes()
    assert {"straw_hat", "sphere", "tilted_plane", "torus", "vase", "capsule_uv"} <= set(meshes)
    with pytest.raises(ValueError, match="no bundled mesh 'teapot'"):
        bundled_mesh("teapot")


def test_demo_renders_a_picture(tmp_path):
    import matplotlib.image as mpimg

    out = tmp_path / "demo.png"
    # the console script, as a user runs it
    result = subprocess.run([sys.executable, "-m", "noisepaint.cli", "demo", "-o", str(out), "--size", "160", "-q"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    img = mpimg.imread(out)
    assert img.shape[0] > 400 and img.shape[1] > 600
    # the mesh renders are not blank: the noise shows as varied colour in the top row
    top = img[: img.shape[0] // 2, :, :3]
    assert np.std(top) > 0.1


def test_demo_errors_leave_nothing_behind(tmp_path, capsys):
    existing = tmp_path / "keep.png"
    existing.write_bytes(b"precious")
    assert cli.main(["demo", "-o", str(tmp_path / "no" / "such" / "dir.png"), "-q"]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert cli.main(["demo", "-o", str(tmp_path / "out.jpg"), "-q"]) == 2
    assert cli.main(["demo", "-o", str(existing), "--mesh", str(tmp_path / "missing.obj"), "-q"]) == 2
    assert "not found" in capsys.readouterr().err
    assert cli.main(["demo", "-o", str(existing), "--frequency", "-3", "-q"]) == 2
    assert "frequency must be > 0" in capsys.readouterr().err
    assert existing.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.png"]


def test_written_files_get_ordinary_permissions(tmp_path):
    import os

    from noisepaint.io_util import atomic_path

    umask = os.umask(0o022)
    try:
        with atomic_path(tmp_path / "new.txt") as tmp:
            tmp.write_text("x")
        assert (tmp_path / "new.txt").stat().st_mode & 0o777 == 0o644
        existing = tmp_path / "old.txt"
        existing.write_text("old")
        existing.chmod(0o640)
        with atomic_path(existing) as tmp:
            tmp.write_text("new")
        assert existing.read_text() == "new" and existing.stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(umask)


def test_inspect_reports_a_mesh_and_its_uvs(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("NOISEPAINT_CACHE", str(tmp_path / "cache"))
    assert cli.main(["inspect", "capsule_uv"]) == 0
    out = capsys.readouterr().out
    assert "12864 faces, 1 component(s), 192 boundary edges, 0 non-manifold edges" in out
    assert "UDIM tiles [1001]" in out and "uv distortion: area ratio" in out
    assert cli.main(["inspect", "sphere", "--atlas", "--resolution", "256", "-q"]) == 0
    out = capsys.readouterr().out
    assert "charts in 1 atlas(es)" in out and "attempt 1 (perturbation 0): ok" in out
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    assert cli.main(["inspect", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.obj: face index out of range" in err
