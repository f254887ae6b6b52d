"""Batch bakes on Dask against the same bakes one after another in one process.

    python benchmarks/bench_batch.py [--size 2048] [--workers 2] [--empty 100]

The job: every bundled mesh at --size, three maps each (noise EXR, colour PNG, normal-map PNG),
the default preset, filtered surface noise. Prints the wall time of

  sequential, all threads   `noisepaint bake` of each mesh in turn in this process (cli.main),
                            its threads on every core: what a user runs without a batch
  sequential, 1 thread      the same with --threads 1: the work a single core does
  processes                 the meshes dealt to --workers plain processes of one thread each,
                            run at once without Dask: what process parallelism alone gives
  batch                     `noisepaint batch` of the job (runner.run) on a LocalCluster of
                            --workers worker processes, cluster start-up included

each with cold atlases (a fresh atlas cache: xatlas runs) and warm ones (the cache filled by the
cold run), and the speed-up of the batch over the sequential all-thread run. Then the
scheduler's per-task overhead: a job of --empty bakes of a 1 x 1 texture (one band task and one
finish task each, all sharing one prepare task), as tasks per second on a running cluster, beside
`noisepaint bake` of them in this process, and Dask's own rate for tasks that do nothing.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from noisepaint import cli
from noisepaint.batch import runner

MESHES = ("capsule_uv", "sphere", "straw_hat", "tilted_plane", "torus", "vase")


def sequential(out: Path, size: int, threads: int | None) -> float:
    t = time.perf_counter()
    for mesh in MESHES:
        args = ["bake", mesh, "--size", str(size), "-q", "-o", str(out / f"{mesh}.exr"),
                "-o", str(out / f"{mesh}.png"), "--normal-map", str(out / f"{mesh}-n.png")]
        if threads:
            args += ["--threads", str(threads)]
        with contextlib.redirect_stdout(io.StringIO()):
            status = cli.main(args)
        if status != 0:
            sys.exit(f"bench_batch: noisepaint bake {mesh} failed")
    return time.perf_counter() - t


HALF = """
import contextlib, io, sys
from noisepaint import cli
for mesh in sys.argv[3:]:
    with contextlib.redirect_stdout(io.StringIO()):
        cli.main(["bake", mesh, "--size", sys.argv[2], "-q", "--threads", "1", "-o", f"{sys.argv[1]}/{mesh}.exr",
                  "-o", f"{sys.argv[1]}/{mesh}.png", "--normal-map", f"{sys.argv[1]}/{mesh}-n.png"])
"""


def processes(out: Path, size: int, n: int) -> float:
    """The meshes dealt to n plain processes of one thread each, run at once (no Dask): what
    process parallelism alone gives on this machine."""
    import subprocess

    t = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-c", HALF, str(out), str(size), *MESHES[i::n]]) for i in range(n)]
    if any(p.wait() != 0 for p in procs):
        sys.exit("bench_batch: a baking process failed")
    return time.perf_counter() - t


def job_file(folder: Path, size: int) -> Path:
    job = folder / "jobs.toml"
    names = ", ".join(f'"{m}"' for m in MESHES)
    job.write_text(f"""
[defaults]
size = {size}
outputs = ["{{mesh}}.exr", "{{mesh}}.png", {{path = "{{mesh}}-n.png", map = "normal"}}]

[[job]]
mesh = [{names}]
""")
    return job


def batch(job: Path, workers: int, scheduler: str | None = None) -> float:
    t = time.perf_counter()
    status = runner.run(job, scheduler=scheduler, workers=workers, quiet=True, out=io.StringIO())
    if status != 0:
        sys.exit(f"bench_batch: the batch ended with status {status}: see {job.with_suffix('.summary.json')}")
    return time.perf_counter() - t


def empty_job(folder: Path, n: int) -> Path:
    job = folder / "empty.toml"
    parts = ['[defaults]\nsize = 1\nmesh = "tilted_plane"\noutputs = ["{job}.exr"]\n']
    parts += [f'[[job]]\nname = "e{i}"\n' for i in range(n)]
    job.write_text("\n".join(parts))
    return job


def empty_in_process(folder: Path, n: int) -> float:
    """The same 1 x 1 units as the empty job, called directly: what the scheduler adds is the rest."""
    from noisepaint.batch import read

    bakes = read(empty_job(folder, n))
    t = time.perf_counter()
    for i, bake in enumerate(bakes):
        with contextlib.redirect_stdout(io.StringIO()):
            cli.main(["bake", str(bake.mesh), "--size", "1", "-q", "-o", str(folder / f"direct-{i}.exr")])
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    ap.add_argument("--empty", type=int, default=100, help="1 x 1 bakes for the overhead figure (default 100)")
    args = ap.parse_args()
    print(f"# noisepaint bench_batch  {len(MESHES)} bundled meshes x 3 maps at {args.size}^2  "
          f"({platform.machine()}, {os.cpu_count()} cores, {args.workers} workers)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        rows = {}
        for state in ("cold", "warm"):
            for name in ("seq", "batch"):
                cache = tmp / f"cache-{name}"  # each its own cache: both pay for xatlas when cold
                os.environ["NOISEPAINT_CACHE"] = str(cache)
                out = tmp / f"{name}-{state}"
                out.mkdir()
                if name == "seq":
                    rows[("seq", state)] = sequential(out, args.size, None)
                    if state == "warm":
                        rows[("seq1", state)] = sequential(out, args.size, 1)
                        rows[("procs", state)] = processes(out, args.size, args.workers)
                else:
                    rows[("batch", state)] = batch(job_file(out, args.size), args.workers)
                print(f"  {name:5s} {state}: {rows[(name, state)]:.2f} s", file=sys.stderr, flush=True)
        print(f"{'atlases':8s} {'seq all threads':>16s} {'seq 1 thread':>13s} {'processes':>10s} {'batch':>8s} "
              f"{'speed-up':>9s} {'vs 1 thread':>12s} {'vs processes':>13s}")
        for state in ("cold", "warm"):
            seq, par = rows[("seq", state)], rows[("batch", state)]
            seq1, procs = rows.get(("seq1", state)), rows.get(("procs", state))
            cell = lambda v, unit: f"{v:.2f} {unit}" if v else "-"  # noqa: E731
            print(f"{state:8s} {cell(seq, 's'):>16s} {cell(seq1, 's'):>13s} {cell(procs, 's'):>10s} "
                  f"{cell(par, 's'):>8s} {cell(seq / par, 'x'):>9s} {cell(seq1 and seq1 / par, 'x'):>12s} "
                  f"{cell(procs and procs / par, 'x'):>13s}")

        # per-task overhead: a running cluster, so its start-up is not counted
        from distributed import LocalCluster

        os.environ["NOISEPAINT_CACHE"] = str(tmp / "cache-empty")
        folder = tmp / "empty"
        folder.mkdir()
        job = empty_job(folder, args.empty)
        direct = empty_in_process(folder, args.empty)
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None, silence_logs=50) as cluster:
            batch(job, args.workers, cluster.scheduler_address)  # warm: workers import noisepaint
            job.with_name("empty.state.json").unlink(missing_ok=True)
            t = batch(job, args.workers, cluster.scheduler_address)
            noop = _noop_rate(cluster.scheduler_address, 1000)
        tasks = 2 * args.empty + 1
        print(f"empty 1x1 bakes: {args.empty} bakes, {tasks} tasks in {t:.2f} s on a running cluster: "
              f"{tasks / t:.0f} tasks/s, {t / args.empty * 1e3:.1f} ms per bake; "
              f"the same bakes in this process: {direct / args.empty * 1e3:.1f} ms per bake")
        print(f"the scheduler alone: {noop:.0f} no-op tasks/s ({1e3 / noop:.2f} ms per task)")


def _noop_rate(address: str, n: int) -> float:
    """Tasks per second of a function that does nothing: Dask's own cost per task here."""
    from distributed import Client, wait

    with Client(address) as client:
        wait(client.map(abs, range(-100, 0), pure=False))  # warm
        t = time.perf_counter()
        wait(client.map(abs, range(-n, 0), pure=False))
        return n / (time.perf_counter() - t)


if __name__ == "__main__":
    main()
