"""Run a job file's bakes on Dask distributed: a LocalCluster of one worker process per core, or
a running cluster (``scheduler="tcp://host:8786"``), which then needs the job's files at the
same paths (a shared file system, as a render farm has).

The client submits, per mesh and atlas size, one ``prepare`` task (the mesh loaded, its atlas
made once and shared by every task of it), and once it is done, per bake and UDIM tile, a
``band`` task per band of rows and a ``finish`` task that writes the tile's files
(:mod:`noisepaint.batch.tasks`). A failure — a broken mesh, a write error, a worker that died
more often than Dask's ``distributed.scheduler.allowed-failures`` allows (a worker lost once has
its tasks run again elsewhere) — fails its bake alone; the rest go on. At the end: a summary
table, the summary JSON and the state file ``--resume`` reads (which files each bake wrote,
under the hash of everything that made them).
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from . import jobfile, tasks

__all__ = ["run", "bake_hash", "State"]

STATE_SCHEMA = 1


# --- what a bake's files depend on ------------------------------------------------------------

def _file_digest(path, cache: dict) -> str:
    path = Path(path)
    key = (str(path.resolve()), path.stat().st_mtime_ns, path.stat().st_size)
    if key not in cache:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        cache[key] = h.hexdigest()
    return cache[key]


def _source_digest(source, cache: dict):
    kind, value = source
    if kind in ("preset", "layer"):
        return [kind, value]
    digests = [_file_digest(value, cache)]
    if kind == "layers":  # its fields may sit in an .npz beside it
        try:
            arrays = json.loads(Path(value).read_text()).get("arrays", Path(value).with_suffix(".npz").name)
        except (ValueError, AttributeError):
            arrays = Path(value).with_suffix(".npz").name
        npz = Path(value).parent / arrays
        if npz.is_file():
            digests.append(_file_digest(npz, cache))
    return [kind, digests]


def bake_hash(bake: jobfile.Bake, cache: dict | None = None) -> str:
    """The hash of everything a bake's files are made from: noisepaint's version, the mesh's
    and layer source's bytes, the size, the options and the outputs."""
    from .. import __version__

    cache = {} if cache is None else cache
    mesh = _file_digest(bake.mesh, cache) if bake.mesh is not None else None
    what = {"version": __version__, "mesh": mesh, "source": _source_digest(bake.source, cache), "size": bake.size,
            "options": bake.options, "outputs": [o.options() for o in bake.outputs]}
    return hashlib.sha256(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()


@dataclass
class State:
    """What earlier runs of a job file wrote: per bake hash, its files with their size and
    modification time (a file changed since is baked again)."""

    path: Path
    bakes: dict = field(default_factory=dict)

    @classmethod
    def load(cls, path) -> "State":
        path = Path(path)
        try:
            data = json.loads(path.read_text())
            if data.get("schema") != STATE_SCHEMA or not isinstance(data.get("bakes"), dict):
                raise ValueError
        except (OSError, ValueError, AttributeError):
            return cls(path)  # none yet, or unreadable: nothing counts as done
        return cls(path, data["bakes"])

    def done(self, key: str) -> list[str] | None:
        """The files of bake `key` when every one is as it was written, else None."""
        entry = self.bakes.get(key)
        if not entry or not entry.get("files"):
            return None
        for name, (size, mtime) in entry["files"].items():
            try:
                st = os.stat(name)
            except OSError:
                return None
            if st.st_size != size or st.st_mtime_ns != mtime:
                return None
        return list(entry["files"])

    def record(self, key: str, files: list[str]) -> None:
        stats = {name: [os.stat(name).st_size, os.stat(name).st_mtime_ns] for name in files if os.path.isfile(name)}
        self.bakes[key] = {"files": stats}

    def save(self) -> None:
        from ..io_util import atomic_path

        with atomic_path(self.path, output=False) as tmp:
            tmp.write_text(json.dumps({"schema": STATE_SCHEMA, "bakes": self.bakes}, indent=1))


# --- one bake's course ------------------------------------------------------------------------

@dataclass
class _Run:
    bake: jobfile.Bake
    key: str
    status: str = "waiting"        # waiting | done | skipped | failed | interrupted
    reason: str = ""
    files: list = field(default_factory=list)
    tiles: list = field(default_factory=list)
    pending: int = 0               # tiles not yet finished
    start: float | None = None
    seconds: float = 0.0
    warnings: list = field(default_factory=list)
    scratch: list = field(default_factory=list)

    def fail(self, reason: str) -> None:
        if self.status in ("waiting", "running"):
            self.status, self.reason = "failed", reason

    def row(self) -> dict:
        b = self.bake
        return {"job": b.where, "mesh": str(b.mesh) if b.mesh else None, "size": b.size,
                "layers": b.source[0] + (f" {b.source[1]}" if b.source[0] != "layer" else ""),
                "status": self.status, "reason": self.reason, "files": self.files,
                "seconds": round(self.seconds, 3), "warnings": self.warnings, "hash": self.key}


def _reason(exc: BaseException) -> str:
    """One line for a failed task: the error's own message (it names file and cause)."""
    name = type(exc).__name__
    if name == "KilledWorker":
        from dask import config

        tries = config.get("distributed.scheduler.allowed-failures", 3) + 1
        return f"the worker running it died {tries} times (crashed, killed or out of memory); not retried again"
    if name == "CancelledError":
        return "cancelled"
    text = str(exc).strip().splitlines()
    text = text[0] if text else ""
    if isinstance(exc, (ValueError, FileNotFoundError, OSError, RuntimeError)) and text:
        return text
    return f"{name}: {text}" if text else name


def _lost_workers(since: float, dask_scheduler=None) -> int:
    """On the scheduler: how many workers left unexpectedly with tasks in hand since `since`
    (its removal events; a task count would count each task the worker held)."""
    return sum(1 for when, event in dask_scheduler.get_events("all")
               if when >= since and isinstance(event, dict) and event.get("action") == "remove-worker"
               and not event.get("expected") and event.get("processing-tasks"))


def _temporary_files(target: Path, since: float) -> list[Path]:
    """Temporary files io_util.atomic_path made for `target` since `since` (a worker that died
    mid-write leaves one)."""
    folder = target.parent if str(target.parent) else Path(".")
    found = []
    for p in folder.glob(f".{target.stem}-*{target.suffix}"):
        tail = p.name[len(target.stem) + 2:len(p.name) - len(target.suffix)]
        try:
            if len(tail) == 8 and p.stat().st_mtime >= since - 1:
                found.append(p)
        except OSError:
            pass
    return found


# --- the batch --------------------------------------------------------------------------------

@contextmanager
def _signals_deferred():
    """A first Ctrl-C or SIGTERM noted, not raised, while the batch winds down (on the main
    thread): the cluster is closed, the scratch removed and the state and summary written
    whenever it arrives. A second one is raised as usual (a user who insists, a close that
    hangs). Yields the list of the signals noted."""
    import signal
    import threading

    came: list = []
    if threading.current_thread() is not threading.main_thread():
        yield came
        return

    def note(signum, frame):
        came.append(signum)
        for s, handler in kept.items():  # the next one is raised
            signal.signal(s, handler)

    kept = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in kept:
        signal.signal(s, note)
    try:
        yield came
    finally:
        for s, handler in kept.items():
            signal.signal(s, handler)


def run(job, *, scheduler: str | None = None, workers: int | None = None, resume: bool = False,
        summary=None, quiet: bool = False, out=None) -> int:
    """Run job file `job`. Returns the exit status: 0 every bake done or skipped, 1 some
    failed, 130 interrupted (Ctrl-C), 143 terminated. Raises JobFileError (nothing started)
    for a job file with errors."""
    from ..progress import bar as progress_bar

    out = sys.stdout if out is None else out
    job = Path(job)
    bakes = jobfile.read(job)
    started = time.time()
    digests: dict = {}
    runs = [_Run(b, bake_hash(b, digests)) for b in bakes]
    state = State.load(job.with_name(job.stem + ".state.json"))
    summary = Path(summary) if summary else job.with_name(job.stem + ".summary.json")
    for r in runs:
        files = state.done(r.key) if resume else None
        if files is not None:
            r.status, r.files = "skipped", files
    _check_targets([r for r in runs if r.status == "waiting"])
    todo = [r for r in runs if r.status == "waiting"]

    client = cluster = None
    interrupted = None
    lost = 0
    since = 0.0
    described = ""
    bar = None
    try:
        if todo:
            client, cluster, threads, described = _connect(scheduler, workers, quiet)
            print(f"batch {job.name}: {len(todo)} bake{'s' * (len(todo) != 1)} on {described}"
                  + (f", {len(runs) - len(todo)} skipped" if len(todo) < len(runs) else "")
                  + f"; dashboard {client.dashboard_link}", file=out, flush=True)
            bar = progress_bar(total=_estimated_units(todo), desc=f"batch {job.name}", unit="tile",
                               disable=quiet, smoothing=0.05)
            since = client.run_on_scheduler(time.time)  # the scheduler's clock, which dates its events
            lost = _drive(client, todo, threads, state, bar)
    except KeyboardInterrupt as exc:
        interrupted = exc
    except BaseException:  # anything else: wound down, then raised
        with _signals_deferred():
            _wind_down(client, cluster, bar, runs, state, started, since, lost, interrupted)
        raise
    from ..cli import Terminated

    # a Ctrl-C while the batch winds down comes after its last bake: the batch is complete
    with _signals_deferred() as late:
        lost = _wind_down(client, cluster, bar, runs, state, started, since, lost, interrupted)
        ended = "completed" if interrupted is None else "terminated" if isinstance(interrupted, Terminated) \
            else "interrupted"
        _report(job, runs, time.time() - started, described, lost, summary, out, ended)
    if late and interrupted is None:
        print("noisepaint batch: the interrupt came after the last bake; the batch is complete", file=sys.stderr)
    if interrupted is not None:
        return 143 if ended == "terminated" else 130
    return 1 if any(r.status == "failed" for r in runs) else 0


def _wind_down(client, cluster, bar, runs, state, started, since, lost, interrupted) -> int:
    """After the work, whatever ended it: the progress bar and the cluster closed, the scratch
    folders and temporary files removed, runs still waiting or running marked interrupted, the
    state written. Returns the workers lost (asked of the scheduler after a batch that ran to its
    end; `lost` otherwise)."""
    if bar is not None:
        bar.close()
    if client is not None:
        try:
            if interrupted is None:
                lost = client.run_on_scheduler(_lost_workers, since)
        except Exception:  # noqa: BLE001 (the count is a courtesy; the scheduler may be gone)
            pass
        _close(client, cluster)
    for r in runs:
        for folder in r.scratch:
            shutil.rmtree(folder, ignore_errors=True)
        for f in [tasks.tile_path(o.path, t, r.tiles or [1001]) for o in r.bake.outputs for t in r.tiles or [1001]]:
            for tmp in _temporary_files(Path(f), started):
                tmp.unlink(missing_ok=True)
        if interrupted is not None and r.status in ("waiting", "running"):
            r.status, r.reason = "interrupted", "the batch was interrupted before it was done"
    try:
        state.save()
    except OSError as exc:
        print(f"noisepaint batch: warning: the state file {state.path} was not written ({exc})", file=sys.stderr)
    return lost


def _check_targets(runs: list[_Run]) -> None:
    """Before any work, each bake's output folders are made where missing (a library's paths
    name folders per mesh: out/{mesh}/...) and must take new files; a bake whose do not fails
    with the reason, the others go on."""
    from ..io_util import check_outputs

    for r in runs:
        targets = [tasks.tile_path(o.path, 1001, [1001]) for o in r.bake.outputs]
        try:
            for target in targets:
                folder = Path(target).parent
                try:
                    folder.mkdir(parents=True, exist_ok=True)
                except OSError as exc:
                    if not folder.is_dir():
                        blocked = next((f for f in (folder, *folder.parents) if f.exists()), folder)
                        why = f"{blocked} is a file" if blocked.is_file() else (exc.strerror or str(exc))
                        raise OSError(f"output {target}: cannot make folder {folder}: {why}") from None
            check_outputs([(t, "output") for t in targets], inputs=[(r.bake.mesh, "mesh")] if r.bake.mesh else [])
        except (ValueError, OSError) as exc:
            r.fail(str(exc))


def _connect(scheduler, workers, quiet):
    """A Dask client: of the cluster at `scheduler`, else of a LocalCluster with `workers` worker
    processes (default one per core) of one thread each; and the threads each task's noise
    evaluation may use (None: all of its machine's cores)."""
    from distributed import Client

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise RuntimeError(f"--scheduler {scheduler}: no Dask scheduler answers there ({exc})") from None
        n = len(client.scheduler_info().get("workers", {}))
        return client, None, None, f"the cluster at {scheduler} ({n} worker{'s' * (n != 1)})"
    from distributed import LocalCluster

    cores = os.cpu_count() or 1
    n = workers or cores
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":8787",
                           silence_logs=logging.CRITICAL)
    return Client(cluster), cluster, max(1, cores // n), f"{n} local worker process{'es' * (n != 1)}"


def _close(client, cluster) -> None:
    import contextlib

    with contextlib.suppress(Exception):
        client.close(timeout=10)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)


def _bands(bake: jobfile.Bake) -> list[tuple[int, int, int]]:
    """(level, y0, y1) of every band of a bake's tile: rows of about band_texels texels."""
    out = []
    for level, (w, h) in enumerate(tasks.mip_sizes(bake.size, bake.options["mipmaps"])):
        rows = max(1, min(h, bake.options["band_texels"] // w))
        out += [(level, y0, min(h, y0 + rows)) for y0 in range(0, h, rows)]
    return out


def _estimated_units(runs) -> int:
    """Work units before the meshes are prepared (one UDIM tile each, until known)."""
    return sum(1 if r.bake.source[0] == "session" else len(_bands(r.bake)) + 1 for r in runs)


def _spec(r: _Run, threads) -> dict:
    b = r.bake
    return {"key": r.key, "mesh": None if b.mesh is None else str(b.mesh), "mesh_key": b.mesh_key,
            "source": (b.source[0], str(b.source[1]) if b.source[0] in ("layers", "session") else b.source[1]),
            "size": b.size, "options": b.options, "variance": b.variance, "threads": threads,
            "outputs": [o.options() for o in b.outputs]}


def _drive(client, runs: list[_Run], threads, state: State, bar) -> int:
    """Submit the work and follow it to the end; returns how often a worker was lost."""
    from distributed import as_completed

    roles: dict = {}
    stream = as_completed()
    groups: dict = {}
    for r in runs:
        if r.status != "waiting":
            continue
        if r.bake.source[0] == "session":
            r.status, r.start = "running", time.perf_counter()
            f = client.submit(tasks.session, _spec(r, threads), key=f"session-{r.key[:12]}", pure=False)
            roles[f.key] = ("session", r, None)
            stream.add(f)
            continue
        o = r.bake.options
        groups.setdefault((str(r.bake.mesh), o["atlas"], o["atlas_mode"], r.bake.size), []).append(r)
    for (mesh, atlas, mode, size), members in groups.items():
        f = client.submit(tasks.prepare, mesh, atlas, mode, size, pure=False,
                          key=f"prepare-{Path(mesh).stem}-{size}-{hashlib.sha1(mesh.encode()).hexdigest()[:6]}")
        roles[f.key] = ("prepare", members, None)
        stream.add(f)
    keep = []  # futures stay referenced until their results are read
    for future in stream:
        role, who, tile = roles.pop(future.key)
        failed = future.status == "error"
        if role == "prepare":
            if failed:
                for r in who:
                    r.fail(_reason(future.exception()))
                    bar.total -= len(_bands(r.bake)) + 1
                continue
            prep = future.result()
            for r in who:
                _submit_tiles(client, r, future, prep, threads, roles, stream, keep, bar)
        elif role == "band":
            bar.update(1)
        elif role in ("finish", "session"):
            bar.update(1)
            if who.status != "running":
                continue
            if failed:
                who.fail(_reason(future.exception()))
                continue
            done = future.result()
            who.files += done["written"]
            who.warnings += done["warnings"]
            who.pending -= 1
            if who.pending <= 0 or role == "session":
                who.status, who.seconds = "done", time.perf_counter() - who.start
                state.record(who.key, who.files)
                state.save()
        bar.refresh()
    return 0


def _submit_tiles(client, r: _Run, prep_future, prep: dict, threads, roles, stream, keep, bar) -> None:
    spec = _spec(r, threads)
    r.status, r.start, r.tiles = "running", time.perf_counter(), list(prep["tiles"])
    r.warnings += prep["warnings"]
    r.pending = len(r.tiles)
    bands = _bands(r.bake)
    bar.total += (len(bands) + 1) * (len(r.tiles) - 1)
    sizes = tasks.mip_sizes(r.bake.size, r.bake.options["mipmaps"])
    first = Path(r.bake.outputs[0].path)
    for tile in r.tiles:
        scratch = first.parent / f".noisepaint-batch-{r.key[:16]}-{tile}"
        try:
            scratch.mkdir(exist_ok=True)
            r.scratch.append(scratch)
            tasks.scratch_arrays(scratch, sizes, r.bake.variance, mode="w+")
        except OSError as exc:
            from ..io_util import explain

            r.fail(f"scratch space for the bands: {explain(exc, scratch)}")
            bar.total -= (len(bands) + 1) * r.pending
            return
        parts = []
        for level, y0, y1 in bands:
            f = client.submit(tasks.band, spec, prep_future, tile, level, y0, y1, str(scratch), pure=False,
                              key=f"band-{Path(r.bake.mesh).stem}-{r.key[:8]}-{tile}-{level}-{y0}")
            roles[f.key] = ("band", r, tile)
            stream.add(f)
            parts.append(f)
        f = client.submit(tasks.finish, spec, prep_future, tile, str(scratch), parts, pure=False,
                          key=f"finish-{Path(r.bake.mesh).stem}-{r.key[:8]}-{tile}")
        roles[f.key] = ("finish", r, tile)
        stream.add(f)
        keep += parts + [f]


# --- the summary ------------------------------------------------------------------------------

def _report(job: Path, runs: list[_Run], seconds: float, described: str, lost: int, summary: Path, out,
            ended: str) -> None:
    counts = {s: sum(r.status == s for r in runs) for s in ("done", "skipped", "failed", "interrupted")}
    said = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    losses = f"; a worker was lost {lost} time{'s' * (lost != 1)} and its work run again" if lost else ""
    print(f"batch {job.name}: {len(runs)} bake{'s' * (len(runs) != 1)}: {said} in {seconds:.1f} s{losses}",
          file=out)
    width = max(len(r.bake.mesh.name if r.bake.mesh else "(session)") for r in runs)
    for r in runs:
        b = r.bake
        name = b.mesh.name if b.mesh else "(session)"
        what = r.reason if r.status in ("failed", "interrupted") else (
            f"{len(r.files)} file{'s' * (len(r.files) != 1)}" + (f", {r.seconds:.1f} s" if r.status == "done" else ""))
        print(f"  {r.status:<11} {b.where:<16} {name:<{width}} {b.size:>6}  {what}", file=out)
    for r in runs:
        name = r.bake.mesh.name if r.bake.mesh else "session"
        for w in dict.fromkeys(r.warnings):
            said = w if w.startswith(f"{name}:") else f"{name}: {w}"  # load warnings name their file
            print(f"noisepaint batch: warning: {said}", file=sys.stderr)
    data = {"job": str(job), "seconds": round(seconds, 3), "workers": described, "lost_workers": lost,
            "ended": ended, **counts, "bakes": [r.row() for r in runs]}
    from ..io_util import atomic_path

    try:
        with atomic_path(summary, output=False) as tmp:
            tmp.write_text(json.dumps(data, indent=1))
        print(f"summary: {summary}", file=out)
    except OSError as exc:
        print(f"noisepaint batch: warning: the summary {summary} was not written ({exc})", file=sys.stderr)
