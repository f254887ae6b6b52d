"""Memory: estimated before a large allocation, refused with a sentence rather than an
out-of-memory kill.

The estimates are per texel and per pixel, measured as peak resident memory less the process's
start (``/usr/bin/time -v``): a bake holds, per texel of every level, the noise (4 bytes), its
surviving variance (4, when a colour output or --variance-channel asks for it) and the coverage
(1), and the padding's pull-push pyramid about as much again while it runs — 14.5 bytes per texel
measured at 8192² with variance, 6.2 without. A filtered preview holds the hits, their
footprints and the image: 210 bytes per pixel at 2048 x 1536; a reference one 440.

Memory freed by long work is given back to the system (:func:`give_back`): the C allocator
otherwise keeps a worker's freed temporaries resident.
"""
from __future__ import annotations

import ctypes
import os
from pathlib import Path

__all__ = ["NotEnoughMemory", "available", "require", "bake_bytes", "preview_bytes", "paint_bytes", "gigabytes",
           "give_back"]

_BAKE_TEXEL = {False: 7, True: 16}        # bytes per texel, without and with the variance
_PREVIEW_PIXEL = {"filtered": 250, "unfiltered": 250, "reference": 500}
# a painting, per texel of its size² (an upper bound: every texel covered): the texel samples and
# their index (~230 bytes), a whole layer's evaluation at once (~100), the texture; per layer
# its cached noise and variance
_PAINT_TEXEL, _PAINT_LAYER = 340, 8
_HEADROOM = 0.9                             # of what is available: the rest for everything else


class NotEnoughMemory(RuntimeError):
    """The work would need more memory than the machine has available."""


def gigabytes(nbytes: float) -> str:
    return f"{nbytes / 1e9:.2f} GB" if nbytes < 10e9 else f"{nbytes / 1e9:.0f} GB"


def _read_int(path: str) -> int | None:
    try:
        text = Path(path).read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def available() -> int | None:
    """Bytes this process can still allocate without swapping: the kernel's MemAvailable, or
    less where a cgroup (a container, a CI job) caps the memory; None where neither is known."""
    found = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                found = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        pass
    limit, used = _read_int("/sys/fs/cgroup/memory.max"), _read_int("/sys/fs/cgroup/memory.current")
    if limit is not None and used is not None:
        found = limit - used if found is None else min(found, limit - used)
    return found


def give_back(grown: int = 0) -> bool:
    """Return the C allocator's free memory to the system where it can (glibc's malloc_trim, a
    few ms): freed blocks inside its arenas stay resident otherwise, a thread's arena keeping
    what its work peaked at. Only once the resident memory has `grown` bytes since the last
    time: memory given back is faulted in again by the next allocations, which a dab would pay
    for. Whether the allocator was asked."""
    global _trim, _resident_after
    if _trim is None:
        try:
            _trim = ctypes.CDLL(None).malloc_trim
        except (OSError, AttributeError):  # not glibc
            _trim = False
    if _trim is False:
        return False
    if grown > 0 and _resident_after is not None and resident() - _resident_after < grown:
        return False
    _trim(0)
    _resident_after = resident()
    return True


def resident() -> int:
    """This process's resident memory in bytes (0 where /proc does not say)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * _PAGE
    except (OSError, ValueError, IndexError):
        return 0


_trim = None
_resident_after = None
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def require(nbytes: float, what: str, advice: str) -> None:
    """Raise NotEnoughMemory, saying what needs how much, what is available and what to do,
    when `nbytes` exceed 90 % of what is available."""
    have = available()
    if have is not None and nbytes > _HEADROOM * have:
        raise NotEnoughMemory(f"{what} needs about {gigabytes(nbytes)} of memory and {gigabytes(have)} is "
                              f"available: {advice}")


def bake_bytes(width: int, height: int, *, mipmaps: bool = False, variance: bool = False) -> int:
    """The peak memory of a bake of width x height (every mip level with ``mipmaps``)."""
    texels = width * height * (4 / 3 if mipmaps else 1)
    return int(texels * _BAKE_TEXEL[bool(variance)])


def paint_bytes(size: int, layers: int) -> int:
    """The memory of a paint canvas of size² texels with `layers` layers."""
    return int(size * size * (_PAINT_TEXEL + _PAINT_LAYER * layers))


def preview_bytes(width: int, height: int, mode: str = "filtered") -> int:
    """The peak memory of a preview of width x height pixels."""
    return int(width * height * _PREVIEW_PIXEL.get(mode, 500))
