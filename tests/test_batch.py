"""Batch bakes on a LocalCluster of 2 workers: the files are `noisepaint bake`'s, failures stay
with their bake, an interrupted batch resumes with what is missing, a bad job file runs nothing."""
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from noisepaint import cli, texio
from noisepaint.batch import JobFileError, read, runner

MESHES = ["capsule_uv", "sphere", "straw_hat", "tilted_plane", "torus", "vase"]


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NOISEPAINT_CACHE", str(tmp_path / "cache"))  # atlases shared by batch and bake


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _leftovers(folder: Path) -> list:
    """Hidden files and folders a batch may leave: temporary outputs, scratch bands."""
    return sorted(p.name for p in folder.rglob(".*"))


def _run(job, **options):
    out = io.StringIO()
    status = runner.run(job, workers=2, quiet=True, out=out, **options)
    return status, out.getvalue(), json.loads(Path(job).with_name(Path(job).stem + ".summary.json").read_text())


def test_outputs_are_those_of_noisepaint_bake(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "ref").mkdir()
    job = _write(tmp_path / "jobs.toml", f"""
[defaults]
size = 96
outputs = ["out/{{mesh}}.exr", "out/{{mesh}}.png", {{path = "out/{{mesh}}-n.png", map = "normal"}}]

[[job]]
mesh = {json.dumps(MESHES)}

[[job]]
name = "bands"
mesh = "torus"
domain = "solid"
size = 128
band_texels = 4096        # 32-row bands: the tile in four parts and its mip levels in more
mipmaps = true
outputs = ["out/{{job}}-{{mesh}}.tx", {{path = "out/{{job}}-{{mesh}}.png", colormap = "viridis", bits = 16}}]
""")
    status, text, summary = _run(job)
    assert status == 0, text
    assert summary["done"] == len(MESHES) + 1 and summary["failed"] == 0 and summary["ended"] == "completed"
    for mesh in MESHES:
        assert cli.main(["bake", mesh, "--size", "96", "-q", "-o", str(tmp_path / "ref" / f"{mesh}.exr"),
                         "-o", str(tmp_path / "ref" / f"{mesh}.png"),
                         "--normal-map", str(tmp_path / "ref" / f"{mesh}-n.png")]) == 0
    assert cli.main(["bake", "torus", "--size", "128", "--domain", "solid", "--mipmaps", "-q", "--colormap", "viridis",
                     "--bits", "16", "-o", str(tmp_path / "ref" / "bands-torus.tx"),
                     "-o", str(tmp_path / "ref" / "bands-torus.png")]) == 0
    refs = sorted((tmp_path / "ref").iterdir())
    assert len(refs) == 3 * len(MESHES) + 2
    for ref in refs:
        got = tmp_path / "out" / ref.name
        levels = 8 if ref.suffix == ".tx" else 1  # 128 .. 1: every mip level
        for level in range(levels):
            a, b = texio.read_image(ref, level), texio.read_image(got, level)
            assert a.shape == b.shape and np.array_equal(a, b), f"{ref.name} level {level} differs"
    assert _leftovers(tmp_path / "out") == []


def test_a_broken_mesh_and_a_killed_worker_fail_alone(tmp_path, monkeypatch, capfd):
    (tmp_path / "out").mkdir()
    _write(tmp_path / "blocker", "a file where an output folder would be made\n")
    _write(tmp_path / "broken.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n")  # a face with a vertex that is not there
    # three faces on one edge: usable, with a warning that belongs in the summary
    _write(tmp_path / "fin.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 2 5\n")
    job = _write(tmp_path / "jobs.json", json.dumps({
        "defaults": {"size": 64, "outputs": ["out/{mesh}.exr", "out/{mesh}.png"]},
        "job": [{"mesh": ["sphere", "broken.obj", "torus", "vase", "fin.obj"]},
                {"name": "nowhere", "mesh": "capsule_uv", "outputs": ["blocker/maps/{mesh}.exr"]},
                {"name": "made", "mesh": "sphere", "outputs": ["made/{mesh}/{size}.exr"]}]}))
    # the first unit to start kills its worker process (os._exit): Dask runs it again elsewhere
    monkeypatch.setenv("NOISEPAINT_BATCH_TEST_CRASH", str(tmp_path / "crashed"))
    status, text, summary = _run(job)
    assert (tmp_path / "crashed").exists()
    assert status == 1
    bakes = {(Path(b["mesh"]).name, b["job"].split(" (")[0]): b for b in summary["bakes"]}
    assert bakes[("broken.obj", "job 1")]["status"] == "failed"
    assert "broken.obj" in bakes[("broken.obj", "job 1")]["reason"]
    assert bakes[("capsule_uv.obj", "job 2")]["status"] == "failed"
    assert "cannot make folder" in bakes[("capsule_uv.obj", "job 2")]["reason"]
    assert "blocker is a file" in bakes[("capsule_uv.obj", "job 2")]["reason"]
    assert bakes[("sphere.obj", "job 3")]["status"] == "done" and (tmp_path / "made/sphere/64.exr").is_file()
    for name in ("sphere.obj", "torus.obj", "vase.obj", "fin.obj"):
        assert bakes[(name, "job 1")]["status"] == "done"
        assert len(bakes[(name, "job 1")]["files"]) == 2
    assert any("non-manifold" in w for w in bakes[("fin.obj", "job 1")]["warnings"])
    assert "SurfaceWarning" not in capfd.readouterr().err  # not a worker's raw warning line
    assert summary["lost_workers"] >= 1 and summary["done"] == 5 and summary["failed"] == 2
    assert "lost 1 time" in text and "failed" in text, text  # the table says what happened
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == sorted(
        f"{m}.{e}" for m in ("sphere", "torus", "vase", "fin") for e in ("exr", "png"))
    assert _leftovers(tmp_path / "out") == []


def test_resume_after_an_interrupted_batch_bakes_only_what_is_missing(tmp_path):
    (tmp_path / "out").mkdir()
    job = _write(tmp_path / "jobs.toml", """
[defaults]
size = 64
outputs = ["out/{mesh}.exr"]

[[job]]
mesh = ["sphere", "torus", "vase", "tilted_plane", "capsule_uv", "straw_hat"]
""")
    state = tmp_path / "jobs.state.json"
    env = dict(os.environ, NOISEPAINT_BATCH_TEST_PAUSE="1.5")  # each unit 1.5 s longer: time to interrupt
    proc = subprocess.Popen([sys.executable, "-m", "noisepaint", "batch", str(job), "--workers", "2", "-q"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # until the first bake is recorded as done
            if state.exists() and json.loads(state.read_text())["bakes"]:
                break
            time.sleep(0.1)
        else:
            pytest.fail("no bake was done in 120 s")
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    first = json.loads((tmp_path / "jobs.summary.json").read_text())
    assert first["ended"] == "interrupted" and first["interrupted"] >= 1 and 1 <= first["done"] < 6
    assert _leftovers(tmp_path / "out") == []
    done = {b["mesh"] for b in first["bakes"] if b["status"] == "done"}
    made = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out").iterdir()}
    assert {Path(m).stem + ".exr" for m in done} <= set(made)

    status, text, second = _run(job, resume=True)
    assert status == 0, text
    again = {b["mesh"]: b["status"] for b in second["bakes"]}
    assert {m for m, s in again.items() if s == "skipped"} == done
    assert {m for m, s in again.items() if s == "done"} == {b["mesh"] for b in first["bakes"]} - done
    for name in (Path(m).stem + ".exr" for m in done):  # not written again
        assert (tmp_path / "out" / name).stat().st_mtime_ns == made[name]
    assert len(list((tmp_path / "out").iterdir())) == 6

    # a file changed since it was written is baked again; so is every file of a changed job
    victim = tmp_path / "out" / "torus.exr"
    victim.write_bytes(b"not the bake")
    status, text, third = _run(job, resume=True)
    assert status == 0
    assert [Path(b["mesh"]).name for b in third["bakes"] if b["status"] == "done"] == ["torus.obj"]
    assert texio.read_image(victim).shape == (64, 64, 1)
    job.write_text(job.read_text().replace("size = 64", "size = 32"))
    status, text, fourth = _run(job, resume=True)
    assert fourth["done"] == 6 and fourth["skipped"] == 0


def test_a_ctrl_c_while_the_batch_winds_down_still_leaves_its_summary(tmp_path, monkeypatch, capsys):
    """An interrupt that lands after the last bake, while the cluster closes, must not cut the
    wind-down short (it had ended the command with "no file was written or replaced" and no
    summary, after every file was written): the batch is complete, and says so."""
    import signal

    (tmp_path / "out").mkdir()
    job = _write(tmp_path / "jobs.toml", """
[defaults]
size = 32
outputs = ["out/{mesh}.exr"]

[[job]]
mesh = ["sphere", "torus"]
""")
    close = runner._close

    def interrupted_close(client, cluster):
        os.kill(os.getpid(), signal.SIGINT)  # the user's Ctrl-C, as the cluster closes
        close(client, cluster)
        try:  # a second one is not deferred: a user who insists stops the wind-down
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)
        except KeyboardInterrupt:
            seconds.append(True)

    seconds = []

    monkeypatch.setattr(runner, "_close", interrupted_close)
    status, text, summary = _run(job)
    assert status == 0 and summary["ended"] == "completed" and summary["done"] == 2, (status, summary)
    assert "the interrupt came after the last bake" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["sphere.exr", "torus.exr"]
    assert seconds == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # Ctrl-C works again after


def test_a_job_file_with_errors_is_refused_whole_before_any_work(tmp_path, capsys):
    (tmp_path / "out").mkdir()
    job = _write(tmp_path / "jobs.toml", """
[defaults]
size = 70000
outputs = ["out/{mesh}.exr"]

[[job]]
mesh = ["sphere", "nothing-here/*.ply"]
preset = "no-such-preset"

[[job]]
mesh = "torus"
domain = "hyperbolic"
outputs = ["out/{mesh}.jpg", "out/{colour}.exr"]
sizes = 512
""")
    with pytest.raises(JobFileError) as caught:
        read(job)
    errors = caught.value.errors
    expected = [("defaults (line 3): size", "65536"),
                ("job 1 (line 8): preset", "no-such-preset"),
                ("job 1 (line 7): mesh", "nothing-here/*.ply"),
                ("job 2 (line 12): domain", "hyperbolic"),
                ("job 2 (line 13): outputs[1]", ".jpg"),
                ("job 2 (line 13): outputs[2]", "{colour}"),
                ("job 2 (line 14): sizes", "did you mean 'size'")]
    for where, what in expected:
        assert any(e.startswith(where) and what in e for e in errors), (where, what, errors)
    assert len(errors) == len(expected)
    # as a command: one message listing them all, exit 2, and nothing started or written
    assert cli.main(["batch", str(job), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"noisepaint batch: error: {job}: {len(expected)} errors, nothing was done")
    assert all(where in err for where, _ in expected)
    assert list((tmp_path / "out").iterdir()) == []
    assert not (tmp_path / "jobs.summary.json").exists() and not (tmp_path / "jobs.state.json").exists()


def test_bake_hash_follows_what_makes_the_files(tmp_path):
    layers = tmp_path / "stack.json"
    layers.write_text(json.dumps({"layers": [{"frequency": 8.0}]}))
    job = _write(tmp_path / "j.toml", 'job = [{mesh = "sphere", layers = "stack.json", outputs = ["a.exr"]}]\n')
    first = runner.bake_hash(read(job)[0])
    assert runner.bake_hash(read(job)[0]) == first
    layers.write_text(json.dumps({"layers": [{"frequency": 9.0}]}))
    assert runner.bake_hash(read(job)[0]) != first
    job.write_text(job.read_text().replace('["a.exr"]', '[{path = "a.exr", float = true}]'))
    assert runner.bake_hash(read(job)[0]) != first
