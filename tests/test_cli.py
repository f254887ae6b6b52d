"""The `noisepaint` command: help, the demo job, and errors that leave nothing behind."""
import subprocess
import sys

import numpy as np
import pytest

from noisepaint import cli
from noisepaint.data import bundled_mesh, bundled_meshes


COMMANDS = ("demo", "inspect", "bake", "preview", "view", "meshes")


def test_help_explains_the_commands_in_80_columns(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # a wide terminal: help stays readable at 80
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(f"    {c}" in out for c in COMMANDS)
    for command in COMMANDS:
        assert cli.main([command, "--help"]) == 0
        out = capsys.readouterr().out
        lines = out.splitlines()
        assert max(map(len, lines)) <= 80, (command, max(lines, key=len))
        description = out.split("\n\n")[1]  # after the usage block
        assert len(description.split()) >= 8 and not description.lstrip().startswith(("options", "positional")), \
            (command, description)
    assert cli.main(["demo", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--frequency" in out and "cycles per world unit" in out and "MESH" in out.upper()
    assert cli.main(["preview", "--help"]) == 0
    assert "(default: YlOrBr_r)" in " ".join(capsys.readouterr().out.split())


def test_bare_noisepaint_prints_help_and_fails(capsys):
    assert cli.main([]) == 2
    captured = capsys.readouterr()
    assert "COMMAND" in captured.err and captured.out == ""


def test_python_dash_m_runs_the_command():
    done = subprocess.run([sys.executable, "-m", "noisepaint", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.startswith("noisepaint "), done


def test_bad_arguments_get_one_line_naming_the_option(capsys):
    cases = [
        (["bake", "--size", "0"], "argument --size: must be from 1 to 65536 texels per side, got 0"),
        (["bake", "--size", "big"], "argument --size: must be a whole number from 1 to 65536"),
        (["bake", "--threads", "0"], "argument --threads: must be from 1 to 4096, got 0"),
        (["bake", "--frequency", "nan"], "argument --frequency: must be a number > 0, got 'nan'"),
        (["bake", "--isotropy", "2"], "argument --isotropy: must be a number >= 0 and <= 1, got '2'"),
        (["bake", "--padding", "-2"], "argument --padding: must be 'infinite' or a whole number of texels"),
        (["preview", "--width", "0"], "argument --width: must be from 1 to 16384 pixels, got 0"),
        (["bake", "--aa", "4"], "--aa 4 averages 4 x 4 point samples per texel, for comparison with the analytic "
                                "filter: add --no-filter"),
        (["bake", "--preset", "marble"], "argument --preset: invalid choice: 'marble'"),
        (["bake", "--nope"], "unrecognized arguments: --nope"),
        (["bake", "--orientation", "nan"], "argument --orientation: must be a finite number, got 'nan'"),
    ]
    for argv, message in cases:
        assert cli.main(argv + ["-q"]) == 2, argv
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and message in err, (argv, err)
        assert "Traceback" not in err and "np.float64" not in err and "filtered=False" not in err


def test_values_may_begin_with_a_dash(tmp_path, capsys):
    out = tmp_path / "p.png"
    assert cli.main(["preview", "sphere", "-q", "--width", "32", "--height", "24", "--camera", "-4,0,0;0,0,0;0,1,0;30",
                     "--direction", "-1,0,0", "-o", str(out)]) == 0
    assert out.is_file()
    assert cli.main(["preview", "sphere", "-q", "--up", "-y", "--width", "8", "--height", "6", "-o", str(out)]) == 0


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
    assert "argument --frequency: must be a number > 0" in capsys.readouterr().err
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
    assert "charts (xatlas's charts) in 1 atlas(es)" in out and "attempt 1 (perturbation 0): ok" in out
    assert cli.main(["inspect", "sphere", "--atlas", "--atlas-mode", "fast", "--resolution", "256", "-q"]) == 0
    out = capsys.readouterr().out
    assert "6 charts (projection charts packed by" in out and "0 mirrored faces" in out
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    assert cli.main(["inspect", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.obj: line 2: vertex index 2 is past the last of the 1 'v' lines" in err


def test_bake_writes_textures_and_a_mesh_that_reload(tmp_path):
    import trimesh

    from noisepaint import texio

    exr, png, normal, glb = (tmp_path / n for n in ("n.exr", "c.png", "nm.png", "m.glb"))
    result = subprocess.run(
        [sys.executable, "-m", "noisepaint.cli", "bake", "capsule_uv", "-o", str(exr), "-o", str(png), "--size", "64",
         "--mipmaps", "--normal-map", str(normal), "--mesh-out", str(glb), "--colormap", "bands", "-q"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "wrote" in result.stdout and "7 mip levels" in result.stdout
    data = texio.read_image(exr)
    assert data.shape == (64, 64, 1) and np.isfinite(data).all() and 0.5 < data.std() < 1.5
    assert texio.read_image(exr, 6).shape == (1, 1, 1)
    colour = texio.read_image(png)
    assert colour.shape == (64, 64, 3) and colour.std() > 0.05
    nm = texio.read_image(normal) * 2 - 1
    assert np.allclose(np.linalg.norm(nm, axis=2), 1.0, atol=0.02) and (nm[..., 2] > 0).all()
    mesh = trimesh.load(glb, force="mesh")
    assert mesh.visual.uv.shape[1] == 2 and mesh.visual.material.baseColorTexture.size == (64, 64)


def test_bake_help_lists_presets_and_outputs(capsys):
    assert cli.main(["bake", "--help"]) == 0
    out = capsys.readouterr().out
    for word in ("granite", "--mipmaps", "--padding", "--normal-map", "--mesh-out", ".exr", "sRGB"):
        assert word in out, word


def test_bake_errors_leave_nothing_behind(tmp_path, capsys):
    existing = tmp_path / "keep.exr"
    existing.write_bytes(b"precious")
    cases = [
        (["bake", str(tmp_path / "missing.obj"), "-o", str(existing)], "not found"),
        (["bake", "capsule_uv", "-o", str(tmp_path / "x.jpg")], "extension picks the output"),
        (["bake", "capsule_uv", "-o", str(existing), "--padding", "lots"], "padding"),
        (["bake", "capsule_uv", "-o", str(existing), "--frequency", "0"], "argument --frequency: must be a number > 0"),
        (["bake", "capsule_uv", "-o", str(existing), "--preset", "granite", "--frequency", "3"], "drop --frequency"),
        (["bake", "capsule_uv", "-o", str(existing), "--size", "0"], "argument --size: must be from 1"),
        (["bake", "capsule_uv", "-o", str(existing), "--colormap", "nope"], "unknown colour map"),
        (["bake", "capsule_uv", "-o", str(tmp_path / "t.tx")], "--mipmaps"),
        (["bake", "capsule_uv", "-o", str(existing), "--layers", str(tmp_path / "none.json")], "does not exist"),
        (["bake", "capsule_uv", "-o", str(existing), "--direction", "up"], "--direction"),
        (["bake", "capsule_uv", "-o", str(tmp_path / "no" / "dir.exr")], "does not exist"),
        (["bake", "capsule_uv", "--atlas", "-o", str(existing), "--size", "8"],
         "--size 8: an atlas (--atlas) needs at least 16 texels per side"),
        (["bake", "sphere", "-o", str(existing), "--size", "8"],
         "--size 8: an atlas (sphere.obj has no uvs) needs at least 16 texels per side"),
    ]
    for argv, message in cases:
        assert cli.main(argv + ["-q"]) == 2, argv
        err = capsys.readouterr().err
        assert message in err, (argv, err)
    assert existing.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.exr"]


def test_bake_stops_cleanly_on_ctrl_c(tmp_path):
    """SIGINT during a long bake: exit code 130, the existing output untouched, no stray files."""
    import signal
    import time

    existing = tmp_path / "out.exr"
    existing.write_bytes(b"precious")
    code = ("import signal, sys\n"
            "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
            "from noisepaint import cli\n"
            f"sys.exit(cli.main(['bake', 'capsule_uv', '-o', {str(existing)!r}, '--size', '8192', '--preset', 'granite']))\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    # wait until the progress bar shows the bake is under way
    deadline = time.time() + 120
    seen = b""
    while time.time() < deadline and b"texel" not in seen and proc.poll() is None:
        seen += proc.stderr.read1(4096)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    err = (seen + err).decode(errors="replace")
    assert proc.returncode == 130, (proc.returncode, err[-2000:])
    assert "interrupted" in err
    assert existing.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.exr"]


def test_bake_atlas_flag_replaces_the_files_uvs(tmp_path, capsys):
    out = tmp_path / "n.exr"
    assert cli.main(["bake", "tilted_plane", "--atlas", "--size", "64", "-o", str(out), "-q"]) == 0
    assert "wrote" in capsys.readouterr().out
    from noisepaint import texio

    data = texio.read_image(out)
    assert data.shape == (64, 64, 1) and np.isfinite(data).all()


def test_preview_writes_an_image_and_raw_channels(tmp_path):
    from noisepaint import texio

    png, exr = tmp_path / "p.png", tmp_path / "p.exr"
    result = subprocess.run(
        [sys.executable, "-m", "noisepaint.cli", "preview", "sphere", "-o", str(png), "--exr", str(exr),
         "--width", "80", "--height", "60", "--frequency", "5", "--isotropy", "1", "-q"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    img = texio.read_image(png)
    assert img.shape == (60, 80, 3) and img.std() > 0.05
    import OpenImageIO as oiio

    names = list(oiio.ImageBuf(str(exr)).spec().channelnames)  # EXR keeps channels sorted by name
    assert sorted(names) == ["coverage", "footprint", "noise"]
    raw = texio.read_image(exr)
    cov, size = raw[..., names.index("coverage")], raw[..., names.index("footprint")]
    assert cov.max() == 1.0 and cov.min() == 0.0 and (size[cov == 1] > 0).all()


def test_preview_errors_leave_nothing_behind(tmp_path, capsys):
    existing = tmp_path / "keep.png"
    existing.write_bytes(b"precious")
    cases = [
        (["preview", "sphere", "-o", str(tmp_path / "p.jpg")], ".png, .tif"),
        (["preview", "sphere", "-o", str(existing), "--camera", "1,2,3;0,0,0"], "--camera"),
        (["preview", "sphere", "-o", str(existing), "--camera", "nan,0,5;0,0,0;0,1,0;30"], "finite"),
        (["preview", "sphere", "-o", str(existing), "--width", "0"], "width"),
        (["preview", "sphere", "-o", str(existing), "--spp", "0", "--mode", "reference"], "spp"),
        (["preview", str(tmp_path / "none.obj"), "-o", str(existing)], "not found"),
    ]
    for argv, message in cases:
        assert cli.main(argv + ["-q"]) == 2, argv
        err = capsys.readouterr().err
        assert message in err, (argv, err)
    assert existing.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.png"]


def test_progress_in_a_log_is_plain_lines_and_warnings_are_one_line(tmp_path):
    """With stderr a file (a CI log), progress is a few whole lines, no carriage returns; a
    warning is the command's own line, not Python's file:line form."""
    mesh = tmp_path / "fin.obj"  # a fin on a square: one edge shared by three faces
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n"
                    "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\nf 1/1 3/3 5/5\n")
    log = tmp_path / "log.txt"
    with open(log, "w") as err:
        done = subprocess.run([sys.executable, "-m", "noisepaint", "bake", str(mesh), "--size", "64",
                               "-o", str(tmp_path / "t.exr")], stderr=err, stdout=subprocess.PIPE, text=True)
    text = log.read_text()
    assert done.returncode == 0, text
    assert "\r" not in text and "bake surface: started, 4.1k texels" in text and "bake surface: done in" in text
    warning = [line for line in text.splitlines() if "warning" in line]
    assert warning == [f"noisepaint bake: warning: fin.obj: 1 non-manifold edges (shared by three or more faces): "
                       "vertex normals there average all of them; the mesh is still usable"], text


def test_work_beyond_the_memory_is_refused_before_it_starts(tmp_path, capsys, monkeypatch):
    """With 2 GB available, a 16384² bake (about 4.3 GB with its colour output) and an
    8000² preview are refused in one line before any work; nothing is written."""
    import time

    import noisepaint as nzp
    from noisepaint import resources

    monkeypatch.setattr(resources, "available", lambda: 2_000_000_000)
    start = time.perf_counter()
    code = cli.main(["bake", "sphere", "--size", "16384", "-o", str(tmp_path / "big.png")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "16384 x 16384 bake needs about 4.29 GB" in err and "2.00 GB is available" in err and "--size" in err
    assert time.perf_counter() - start < 5 and not list(tmp_path.iterdir())
    surface = nzp.load_surface(bundled_mesh("sphere"))
    with pytest.raises(resources.NotEnoughMemory, match="needs about"):
        nzp.bake(surface, size=16384, variance=True)
    with pytest.raises(resources.NotEnoughMemory, match="8000 x 8000 filtered preview"):
        nzp.preview(surface, camera=nzp.Camera.framing(surface, 8000, 8000))
    assert resources.bake_bytes(1024, 1024, variance=True) < 2_000_000_000 < resources.bake_bytes(16384, 16384, variance=True)


def test_memory_a_worker_freed_goes_back_to_the_system():
    """What the paint window's jobs do when they end (resources.give_back): a thread that freed
    240 MB of arrays leaves them resident (glibc keeps them in its arena) until given back, and
    a call asking for growth since the last gives nothing back when there was none."""
    import subprocess
    import sys

    code = """
import os, threading
import numpy as np
from noisepaint import resources
def rss():
    return int(open('/proc/self/statm').read().split()[1]) * os.sysconf('SC_PAGE_SIZE')
kept = []
def work():
    big = np.ones(4_000_000)  # 32 MB, mapped and unmapped: glibc's mmap threshold rises past 800 kB
    del big
    parts = [np.ones(100_000) for _ in range(300)]  # 240 MB in 800 kB blocks, from this thread's arena
    kept.append(np.ones(1000))  # allocated after them: the arena's top stays in use
    del parts
base = rss()
thread = threading.Thread(target=work)
thread.start()
thread.join()
before = rss()
given = resources.give_back()
after = rss()
# the next job's call: nothing grew since, so nothing to give back (faults saved)
print(given, before - base, after - base, resources.give_back(grown=64 << 20))
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    given, before, after, again = run.stdout.split()
    if given != "True":
        pytest.skip("the C library has no malloc_trim")
    assert int(before) > 150e6 and int(after) < 30e6, (before, after)  # measured 240 MB, then 0
    assert again == "False"


def test_the_parsers_choices_are_the_modules_and_parsing_imports_no_numpy():
    """The parser spells its choices itself, so that building it imports nothing heavy."""
    import subprocess
    import sys

    from noisepaint import atlas, compare
    from noisepaint.noise import layers

    assert cli.ATLAS_MODES == atlas.MODES and cli.AUTO_QUALITY_FACES == atlas.AUTO_QUALITY_FACES
    assert cli.COMPARE_MODES == compare.MODES and cli.DOMAINS == layers.DOMAINS
    code = "import sys; from noisepaint import cli; cli.build_parser(); print('numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
