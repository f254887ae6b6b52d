"""Files: written all or nothing, and the truth about them; the cache folder.

* :func:`atomic_path` — a temporary file beside the target, synced to the disk and renamed over
  the target only when complete: a failure or an interruption leaves nothing half-written and
  never damages an existing file.
* :class:`Outputs` — the files of one command as one transaction: inside it, every
  :func:`atomic_path` keeps its temporary file until the end, when all are renamed together
  (with Ctrl-C and SIGTERM held back for those few renames); on an error none is.
  ``written`` says which were replaced, so a message about them can be true.
* :class:`WriteError` — a file that could not be written, the reason in the words of the
  operating system ("no space left on device"), naming the user's file, not the temporary one.
* :func:`check_outputs` — before any work: every output's folder exists, is a folder and takes
  a file; no two outputs are one file.
"""
from __future__ import annotations

import contextlib
import contextvars
import errno
import os
import secrets
import signal
import tempfile
import threading
from pathlib import Path

__all__ = ["atomic_path", "Outputs", "WriteError", "check_outputs", "staged", "cache_dir", "explain"]


class WriteError(OSError):
    """A file that could not be written (nothing of it is left, and what it would replace is intact).

    ``settled`` is True when the message already says which files were and were not replaced
    (a failure while a transaction's files are renamed)."""

    settled = False


def cache_dir() -> Path:
    """Where atlases and colour tables are cached: ``$NOISEPAINT_CACHE``, else
    ``$XDG_CACHE_HOME/noisepaint``, else ``~/.cache/noisepaint``."""
    env = os.environ.get("NOISEPAINT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "noisepaint"


_REASONS = {errno.ENOSPC: "no space left on device", errno.EDQUOT: "disk quota exceeded",
            errno.EROFS: "the file system is read-only", errno.EACCES: "permission denied",
            errno.EPERM: "permission denied", errno.EISDIR: "it is a folder", errno.ENOENT: "no such folder",
            errno.EFBIG: "the file is larger than this process may write (ulimit -f)"}


def explain(exc: BaseException | None, path: Path, temporary: Path | None = None, detail: str = "") -> str:
    """One line for a failed write of `path`: the operating system's reason where there is one
    (an OSError's errno, or a full device found afterwards), else `detail` (a library's message,
    in which the temporary file's name is replaced by the user's)."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    code = getattr(exc, "errno", None)
    if code in _REASONS:
        return f"cannot write {path}: {_REASONS[code]} ({folder})" if code != errno.EISDIR else \
            f"cannot write {path}: it is a folder"
    with contextlib.suppress(OSError):
        if os.statvfs(folder).f_bavail == 0:  # a library that said less: the device is full
            return f"cannot write {path}: no space left on device ({folder})"
    text = detail or (getattr(exc, "strerror", None) or str(exc) if exc is not None else "")
    if temporary is not None:
        text = text.replace(str(temporary), str(path)).replace(Path(temporary).name, path.name)
    text = " ".join(text.split())
    return f"cannot write {path}: {text}" if text else f"cannot write {path}"


def _sync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)  # where the file system allocates late, a full disk shows here
    finally:
        os.close(fd)


def _sync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system syncs folders
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _mode_for(path: Path) -> int:
    """The mode a plain open() would give `path`, or the mode of the file it replaces (mkstemp
    makes temporary files private, 0600)."""
    if path.exists():
        return path.stat().st_mode & 0o7777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_CURRENT: contextvars.ContextVar = contextvars.ContextVar("noisepaint_outputs", default=None)


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None, *, output: bool = True):
    """Yield a temporary path beside `path`; when the block completes the file is synced to the
    disk and replaces `path` in one rename (inside :class:`Outputs`, at the transaction's end;
    ``output=False``, a file that is not one of the command's outputs, such as a cache entry:
    at once).

    The temporary file keeps the target's extension (writers pick the format from it). On any
    error, Ctrl-C or SIGTERM, the temporary file is removed and `path` is left as it was; an
    OSError becomes a WriteError naming `path` and the reason.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {path}: folder {directory} does not exist")
    tmp = None
    try:
        try:
            # the name is known before the file exists, so that a signal arriving at any moment
            # (a test sends one the instant the file appears) finds it to remove
            for _ in range(100):
                tmp = directory / f".{path.stem}-{secrets.token_hex(4)}{suffix or path.suffix}"
                try:
                    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
                    break
                except FileExistsError:  # another file's name: never ours to remove
                    tmp = None
            else:
                raise WriteError(f"cannot write {path}: no free temporary name beside it")
        except WriteError:
            raise
        except OSError as exc:
            raise WriteError(explain(exc, path)) from None
        try:
            yield tmp
            _sync(tmp)
            os.chmod(tmp, _mode_for(path))
        except WriteError:
            raise
        except OSError as exc:
            raise WriteError(explain(exc, path, tmp)) from None
        if output:
            _test_pause()
        outputs = _CURRENT.get() if output else None
        if outputs is None:
            os.replace(tmp, path)
            _sync_folder(directory)
        else:
            outputs._pending.append((tmp, path))
    except BaseException:
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise


def _test_pause() -> None:
    """Tests only: NOISEPAINT_TEST_WRITE_PAUSE seconds between a file's writing and its rename,
    so that a signal can be sent while a temporary file exists."""
    pause = os.environ.get("NOISEPAINT_TEST_WRITE_PAUSE")
    if pause:
        import time

        end = time.monotonic() + float(pause)
        while time.monotonic() < end:  # short sleeps: a signal another thread takes is seen soon
            time.sleep(0.05)


def transaction():
    """An :class:`Outputs` block, or, inside one already, a block that joins it: for a function
    that writes several files as one (a layers file and its arrays)."""
    return contextlib.nullcontext() if _CURRENT.get() is not None else Outputs()


class Outputs:
    """The files one command writes, all or nothing.

    >>> with Outputs() as outputs:          # doctest: +SKIP
    ...     texio.write_data("a.exr", result)
    ...     texio.write_color("a.png", result)
    >>> outputs.written                     # doctest: +SKIP
    [PosixPath('a.exr'), PosixPath('a.png')]

    Inside the block each file is written to its temporary file; when the block ends without an
    error they replace their targets one after the other with SIGINT and SIGTERM held back (a
    signal then arrives after the last rename), and ``written`` lists them in order. When the
    block raises (an error, Ctrl-C, SIGTERM), every temporary file is removed and no target is
    touched. A rename that fails (the target replaced by a folder meanwhile, say) stops there:
    ``written`` holds the ones before it, and the WriteError says which were and were not.
    """

    def __init__(self):
        self._pending: list[tuple[Path, Path]] = []
        self.written: list[Path] = []
        self._token = None

    def __enter__(self) -> "Outputs":
        if _CURRENT.get() is not None:
            raise RuntimeError("Outputs transactions do not nest")
        self._token = _CURRENT.set(self)
        return self

    def __exit__(self, kind, value, tb) -> bool:
        _CURRENT.reset(self._token)
        if kind is None:
            self._commit()
        else:
            self._discard()
        return False

    def _discard(self) -> None:
        for tmp, _ in self._pending:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        self._pending = []

    def _commit(self) -> None:
        # Ctrl-C and SIGTERM wait until every file is renamed: their handlers are swapped for
        # one that notes the signal, which is raised again once the handlers are back (blocking
        # the signals would not do: in a process with threads another thread takes them)
        held: list[int] = []
        previous = {}
        if threading.current_thread() is threading.main_thread():
            for number in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(number) is not None:  # None: a handler Python cannot restore
                    previous[number] = signal.signal(number, lambda n, frame: held.append(n))
        try:
            for k, (tmp, path) in enumerate(self._pending):
                try:
                    os.replace(tmp, path)
                except OSError as exc:
                    for rest, _ in self._pending[k:]:
                        with contextlib.suppress(FileNotFoundError):
                            os.unlink(rest)
                    before = ", ".join(str(p) for p in self.written)
                    after = ", ".join(str(p) for _, p in self._pending[k:])
                    error = WriteError(f"{explain(exc, path, tmp)}; " + (f"written: {before}; " if before else "")
                                       + f"not written (left as they were): {after}")
                    error.settled = True
                    raise error from None
                self.written.append(path)
            for folder in {p.parent if str(p.parent) else Path(".") for _, p in self._pending}:
                _sync_folder(folder)
        finally:
            self._pending = []
            for number, handler in previous.items():
                signal.signal(number, handler)
            if held:
                signal.raise_signal(held[0])  # now delivered as it would have been


def staged(path) -> Path:
    """Where the content of output `path` is now: inside an :class:`Outputs` transaction, the
    temporary file it was written to (a GLB that embeds a texture written in the same command
    reads it there); otherwise `path` itself."""
    path = Path(path)
    outputs = _CURRENT.get()
    if outputs is not None:
        for tmp, target in reversed(outputs._pending):
            if target == path:
                return tmp
    return path


def check_outputs(outputs, inputs=()) -> None:
    """Refuse, before any work, outputs that cannot be written: `outputs` is a list of
    (path or None, option) pairs, `inputs` of (path, name) pairs of files the command reads.
    Each output's folder must exist, be a folder and take a new file (a probe file is made and
    removed); a target must not be a folder; no two outputs may be one file, and no output may
    be an input. Raises ValueError or FileNotFoundError naming the option and the file."""
    seen: dict[Path, str] = {Path(os.path.realpath(p)): f"the input {name}" for p, name in inputs}
    probed: set[Path] = set()
    for target, option in outputs:
        if target is None:
            continue
        path = Path(target)
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.exists():
            raise FileNotFoundError(f"{option} {path}: folder {folder} does not exist")
        if not folder.is_dir():
            raise ValueError(f"{option} {path}: {folder} is not a folder")
        if path.is_dir():
            raise ValueError(f"{option} {path}: it is a folder; give a file name")
        key = Path(os.path.realpath(path))
        if key in seen:
            raise ValueError(f"{option} {path} would overwrite {seen[key]}; give each output its own name")
        seen[key] = f"{option} {path}"
        real_folder = key.parent
        if real_folder not in probed:
            try:
                fd, probe = tempfile.mkstemp(prefix=".noisepaint-probe-", dir=real_folder)
                os.close(fd)
                os.unlink(probe)
            except OSError as exc:
                reason = _REASONS.get(exc.errno, exc.strerror)
                raise ValueError(f"{option} {path}: folder {folder} takes no new file ({reason})") from None
            probed.add(real_folder)
