"""Outputs are all or nothing, and what the command says about them is true.

Full disks come in two forms: a real one (a small tmpfs, where this process may mount one) and
an injected one (a file-size limit, RLIMIT_FSIZE: every write past it fails with EFBIG, on any
machine). Either way a failed command must exit 1 with one line naming the file, leave every
existing output byte for byte as it was and leave no temporary file behind. Signals (SIGTERM
and SIGINT) are sent at each stage of a real command: the atlas, the evaluation, the writing.
"""
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from noisepaint import cli, io_util, texio


@pytest.fixture(autouse=True)
def ctrl_c_raises():
    """A test run started in the background (`cmd &` in a script) inherits SIGINT ignored, and
    Python then installs no handler; these tests need Ctrl-C's, as a terminal's process has."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _snapshot(folder: Path) -> dict:
    """Every file in `folder` (hidden ones too) with its bytes."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.fixture
def small_disk(tmp_path):
    """A 4 MiB tmpfs (a real full disk: ENOSPC), or a skip where mounting is not allowed."""
    mount = tmp_path / "disk"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mount)],
                                           capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root); the file-size-limit tests cover the same paths")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], capture_output=True)


@pytest.fixture
def size_limit():
    """Limit the size of every file this process writes (RLIMIT_FSIZE), SIGXFSZ ignored so a
    write past it fails with EFBIG: a full disk anywhere, without root."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    def limit(nbytes):
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, hard))

    yield limit
    resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    signal.signal(signal.SIGXFSZ, old)


def _fill(folder: Path, leave: int) -> None:
    """Fill the file system of `folder` until `leave` bytes are free."""
    free = os.statvfs(folder).f_bavail * os.statvfs(folder).f_frsize
    if free > leave:
        (folder / "filler").write_bytes(b"\0" * (free - leave))


# each: the command, {d} standing for the output folder, and the output that must fail (the
# largest of its files at the large size, so a file-size limit can stop it alone)
CASES = {
    "png": (["bake", "capsule_uv", "-o", "{d}/t.png"], "t.png"),
    "tif": (["bake", "capsule_uv", "-o", "{d}/t.tif"], "t.tif"),
    "exr": (["bake", "capsule_uv", "-o", "{d}/t.exr"], "t.exr"),
    "tx": (["bake", "capsule_uv", "--mipmaps", "-o", "{d}/t.tx"], "t.tx"),
    "exr-mipmaps": (["bake", "capsule_uv", "--mipmaps", "-o", "{d}/t.exr"], "t.exr"),
    "normal-map": (["bake", "capsule_uv", "-o", "{d}/t.exr", "--normal-map", "{d}/n.png"], "n.png"),
    "glb": (["bake", "capsule_uv", "-o", "{d}/t.png", "--mesh-out", "{d}/m.glb"], "m.glb"),
    "obj": (["bake", "capsule_uv", "-o", "{d}/t.png", "--mesh-out", "{d}/m.obj"], "m.obj"),
    "preview": (["preview", "sphere", "-o", "{d}/p.png"], "p.png"),
    "preview-exr": (["preview", "sphere", "-o", "{d}/p.png", "--exr", "{d}/p.exr"], "p.exr"),
}


def _run(case, folder, big: bool, capsys):
    command, _ = CASES[case]
    size = ["--size", "512"] if big else ["--size", "16"]
    if command[0] == "preview":
        size = ["--width", "400", "--height", "300"] if big else ["--width", "8", "--height", "6"]
    code = cli.main([a.format(d=folder) for a in command] + size + ["-q"])
    return code, capsys.readouterr()


def _expect_refusal(case, folder, before, code, captured, reason):
    err = captured.err.strip()
    assert code == 1, (case, code, err)
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert err.count("cannot write") == 1, err
    assert f"cannot write {folder}/{CASES[case][1]}: {reason}" in err and "no file was written" in err, err
    assert "wrote" not in captured.out, captured.out
    assert _snapshot(folder) == before, f"{case}: the outputs changed or a temporary file remains"


def _measure(case, tmp_path, capsys):
    """The size of the output that is to fail, and those of the others, at the large size."""
    measure = tmp_path / "measure"
    measure.mkdir()
    assert _run(case, measure, True, capsys)[0] == 0
    sizes = {p.name: p.stat().st_size for p in measure.iterdir()}
    return sizes.pop(CASES[case][1]), sizes


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_full_disk_fails_the_command_and_keeps_every_file(case, tmp_path, size_limit, capsys):
    target, sizes = _measure(case, tmp_path, capsys)
    assert target > 1.03 * max(sizes.values(), default=0), (case, target, sizes)
    folder = tmp_path / "out"
    folder.mkdir()
    assert _run(case, folder, False, capsys)[0] == 0  # outputs that exist and must survive
    before = _snapshot(folder)
    assert not any(name.startswith(".") for name in before)
    size_limit((target + max(sizes.values(), default=0)) // 2)  # the target alone does not fit
    code, captured = _run(case, folder, True, capsys)
    size_limit(resource.RLIM_INFINITY)
    _expect_refusal(case, folder, before, code, captured, "")


@pytest.mark.parametrize("case", ["png", "normal-map", "glb", "obj", "preview-exr"])
def test_a_real_full_disk_says_so(case, small_disk, tmp_path, capsys):
    target, sizes = _measure(case, tmp_path, capsys)
    assert _run(case, small_disk, False, capsys)[0] == 0
    _fill(small_disk, sum(sizes.values()) + target // 2)  # room for all but the target
    before = _snapshot(small_disk)
    code, captured = _run(case, small_disk, True, capsys)
    _expect_refusal(case, small_disk, before, code, captured, f"no space left on device ({small_disk})")


def test_outputs_on_two_disks_are_one_transaction(tmp_path, small_disk, capsys):
    """The PNG fits where it goes; the EXR does not: the PNG is not replaced either."""
    roomy = tmp_path / "roomy"
    roomy.mkdir()
    argv = ["bake", "capsule_uv", "-o", str(roomy / "old.png"), "-o", str(small_disk / "x.exr"), "-q"]
    assert cli.main(argv + ["--size", "16"]) == 0
    _fill(small_disk, 16 * 1024)
    before, before_disk = _snapshot(roomy), _snapshot(small_disk)
    capsys.readouterr()
    assert cli.main(argv + ["--size", "512"]) == 1
    err = capsys.readouterr().err
    assert "x.exr: no space left on device" in err and "no file was written" in err, err
    assert _snapshot(roomy) == before and _snapshot(small_disk) == before_disk


def test_a_failed_write_in_a_transaction_replaces_nothing(tmp_path, monkeypatch):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.write_text("old a")
    with pytest.raises(io_util.WriteError, match="b.txt"):
        with io_util.Outputs() as outputs:
            with io_util.atomic_path(a) as tmp:
                tmp.write_text("new a")
            with io_util.atomic_path(b) as tmp:
                raise OSError(28, "No space left on device")
    assert a.read_text() == "old a" and not b.exists() and outputs.written == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def _signal_on_replacing(monkeypatch, targets):
    """Send this process SIGINT right after each of `targets` replaces its file."""
    real = os.replace

    def replace_then_signal(src, dst):
        real(src, dst)
        if Path(dst) in targets:
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(io_util.os, "replace", replace_then_signal)


def test_a_signal_during_the_renames_comes_after_the_last(tmp_path, monkeypatch):
    """SIGINT while the files are renamed is held back until all are: the interruption then
    reports them as written, truthfully."""
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    _signal_on_replacing(monkeypatch, [a, b])
    with pytest.raises(KeyboardInterrupt):
        with io_util.Outputs() as outputs:
            for path in (a, b):
                with io_util.atomic_path(path) as tmp:
                    tmp.write_text(path.name)
    assert outputs.written == [a, b] and a.read_text() == "a.txt" and b.read_text() == "b.txt"


def test_an_interruption_after_writing_says_what_was_written(tmp_path, monkeypatch, capsys):
    a, b = tmp_path / "a.exr", tmp_path / "b.png"
    _signal_on_replacing(monkeypatch, [a])
    assert cli.main(["bake", "tilted_plane", "--size", "16", "-o", str(a), "-o", str(b), "-q"]) == 130
    err = capsys.readouterr().err
    assert f"interrupted; it had written {a}, {b}" in err, err
    assert texio.read_image(a).shape == (16, 16, 1) and texio.read_image(b).shape == (16, 16, 3)


@pytest.mark.parametrize("argv, message", [
    (["-o", "{d}/a.png", "--normal-map", "{d}/a.png"], "--normal-map {d}/a.png would overwrite -o {d}/a.png"),
    (["-o", "{d}/a.exr", "-o", "{d}/./a.exr"], "would overwrite -o {d}/a.exr"),
    (["-o", "{d}/a.png", "--mesh-out", "{d}/a.png"], "must end in .glb or .obj"),
    (["-o", "{d}/a.exr", "--mesh-out", "{d}/m.glb", "--normal-map", "{d}/m-color.png"],
     "--mesh-out (its texture) {d}/m-color.png would overwrite --normal-map {d}/m-color.png"),
    (["-o", "{d}/missing/a.exr"], "folder {d}/missing does not exist"),
    (["-o", "{d}/file.txt/a.exr"], "{d}/file.txt is not a folder"),
    (["-o", "{d}/folder.exr"], "{d}/folder.exr: it is a folder"),
])
def test_outputs_that_cannot_be_written_are_refused_before_the_bake(argv, message, tmp_path, capsys):
    (tmp_path / "file.txt").write_text("x")
    (tmp_path / "folder.exr").mkdir()
    before = _snapshot(tmp_path)
    start = time.perf_counter()
    assert cli.main(["bake", "straw_hat", "--size", "4096", "-q"] + [a.format(d=tmp_path) for a in argv]) == 2
    assert time.perf_counter() - start < 30  # refused before a 4096² bake, whatever the machine
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message.format(d=tmp_path) in err, err
    assert _snapshot(tmp_path) == before


def test_an_output_never_overwrites_the_mesh(tmp_path, capsys):
    from noisepaint.data import bundled_mesh

    mesh = tmp_path / "m.obj"
    mesh.write_bytes(bundled_mesh("tilted_plane").read_bytes())
    assert cli.main(["bake", str(mesh), "-o", str(tmp_path / "t.png"), "--mesh-out", str(mesh), "-q"]) == 2
    assert f"--mesh-out {mesh} would overwrite the input mesh" in capsys.readouterr().err
    assert mesh.read_bytes() == bundled_mesh("tilted_plane").read_bytes()


def test_a_read_only_folder_is_refused_before_the_bake(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() == 0:  # root writes into any folder whatever its mode: a read-only mount
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                          capture_output=True).returncode != 0:
            pytest.skip("cannot mount a read-only tmpfs here")
        reason = "the file system is read-only"
    else:
        folder.chmod(0o555)
        reason = "permission denied"
    try:
        assert cli.main(["bake", "straw_hat", "--size", "4096", "-q", "-o", str(folder / "a.exr")]) == 2
        err = capsys.readouterr().err
        assert f"-o {folder}/a.exr: folder {folder} takes no new file ({reason}" in err, err
    finally:
        if os.geteuid() == 0:
            subprocess.run(["umount", "-l", str(folder)], capture_output=True)
        else:
            folder.chmod(0o755)


# --- signals at each stage, in a real process ---------------------------------------------


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _gone(pid: int, timeout: float = 10.0) -> bool:
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        if state == "Z":  # exited; its parent (gone too) no longer reaps it here
            return True
        time.sleep(0.05)
    return False


def _start(argv, tmp_path, **env):
    environment = dict(os.environ, TMPDIR=str(tmp_path / "tmp"), NOISEPAINT_CACHE=str(tmp_path / "cache"),
                       **{k: str(v) for k, v in env.items()})
    (tmp_path / "tmp").mkdir(exist_ok=True)
    code = ("import signal, sys\n"
            "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
            "from noisepaint import cli\n"
            f"sys.exit(cli.main({argv!r}))\n")
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=environment)


def _wait_for(condition, proc, what, timeout=120.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        found = condition()
        if found:
            return found
        if proc.poll() is not None:
            raise AssertionError(f"the command ended before {what}: {proc.stderr.read().decode()[-2000:]}")
        time.sleep(0.02)
    proc.kill()
    raise AssertionError(f"no {what} after {timeout} s")


def _existing_outputs(folder: Path) -> dict:
    folder.mkdir()
    (folder / "keep.exr").write_bytes(b"an existing EXR")
    (folder / "keep.png").write_bytes(b"an existing PNG")
    return _snapshot(folder)


def _finish(proc, sig, folder, before, tmp_path):
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    err = err.decode(errors="replace")
    expected = 143 if sig == signal.SIGTERM else 130
    word = "terminated" if sig == signal.SIGTERM else "interrupted"
    assert proc.returncode == expected, (proc.returncode, err[-2000:])
    assert f"{word}; no file was written or replaced" in err, err[-2000:]
    assert "Traceback" not in err, err[-2000:]
    assert _snapshot(folder) == before, "an output changed or a temporary file remains"
    assert list((tmp_path / "tmp").iterdir()) == [], "a temporary folder remains"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_the_atlas_stops_the_worker_and_cleans_up(sig, tmp_path):
    folder = tmp_path / "out"
    before = _existing_outputs(folder)
    proc = _start(["bake", "straw_hat", "--size", "1024", "-q", "-o", str(folder / "keep.exr"),
                   "-o", str(folder / "keep.png")], tmp_path)

    def worker():
        for child in _children(proc.pid):
            try:
                if b"_atlas_worker" in Path(f"/proc/{child}/cmdline").read_bytes():
                    return child
            except OSError:
                pass
        return None

    child = _wait_for(worker, proc, "xatlas worker")
    _finish(proc, sig, folder, before, tmp_path)
    assert _gone(child), "the xatlas worker outlived the command"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_the_evaluation_cleans_up(sig, tmp_path):
    folder = tmp_path / "out"
    before = _existing_outputs(folder)
    proc = _start(["bake", "capsule_uv", "--size", "8192", "-o", str(folder / "keep.exr"),
                   "-o", str(folder / "keep.png")], tmp_path)
    seen = bytearray()

    def evaluating():
        seen.extend(proc.stderr.read1(4096))
        return b"texel" in seen

    _wait_for(evaluating, proc, "progress bar")
    _finish(proc, sig, folder, before, tmp_path)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_while_files_are_written_leaves_no_temporary(sig, tmp_path):
    folder = tmp_path / "out"
    before = _existing_outputs(folder)
    proc = _start(["bake", "capsule_uv", "--size", "64", "-q", "-o", str(folder / "keep.exr"),
                   "-o", str(folder / "keep.png")], tmp_path, NOISEPAINT_TEST_WRITE_PAUSE=30)
    _wait_for(lambda: any(p.name.startswith(".keep") for p in folder.iterdir()), proc, "temporary file")
    _finish(proc, sig, folder, before, tmp_path)


def test_the_written_file_is_verified(tmp_path, monkeypatch):
    """A writer that reports success but leaves a cut-off PNG (as OpenImageIO's PNG writer does
    when the disk fills) is caught by the verification, and the target is kept."""
    target = tmp_path / "a.png"
    texio.write_rgb(target, np.zeros((4, 4, 3)))
    before = target.read_bytes()
    real = texio._Image.close

    def close_then_cut(self):
        real(self)
        with open(self.tmp, "r+b") as f:
            f.truncate(os.path.getsize(self.tmp) // 2)

    monkeypatch.setattr(texio._Image, "close", close_then_cut)
    with pytest.raises(io_util.WriteError, match=f"cannot write {target}: the written file is incomplete"):
        texio.write_rgb(target, np.random.default_rng(0).random((64, 64, 3)))
    assert target.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["a.png"]
