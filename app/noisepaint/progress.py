"""Progress of long work: a live bar on a terminal, a few plain lines in a log.

tqdm redraws its bar with carriage returns, which a log file (CI, `2> bake.log`) keeps as one
endless line. When stderr is not a terminal, :func:`bar` gives a reporter with the same
methods that prints a line when the work starts, at tenths of it at least 5 s apart (every
30 s when the total is unknown) and when it ends.
"""
from __future__ import annotations

import sys
import time

__all__ = ["bar"]


def bar(total=None, desc: str = "", unit: str = "it", *, disable: bool = False, **tqdm_options):
    """A tqdm bar on a terminal; line-wise progress otherwise; nothing with ``disable``."""
    if not disable and not _terminal():
        return _Lines(total, desc, unit)
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=disable, **tqdm_options)


def _terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced or closed
        return False


def _amount(n: float) -> str:
    for scale, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if n >= scale:
            return f"{n / scale:.1f}{suffix}"
    return f"{n:g}"


class _Lines:
    """tqdm's update / refresh / close, as a few lines: "bake surface: 30 % of 16.8M texels,
    4.1 s, about 9.6 s left"."""

    _EVERY = 30.0  # seconds between lines when the total is unknown
    _APART = 5.0   # and at least this many between the lines of tenths: short work says little

    def __init__(self, total, desc, unit):
        self.total, self.desc = total, desc
        self.unit = unit + ("es" if unit.endswith("s") else "s")  # "16.8M texels", "17 passes"
        self.n = 0
        self.start = self._last = time.monotonic()
        self._tenth = 0
        self._closed = False
        self._say(f"started, {_amount(total)} {self.unit}" if total else "started")

    def _say(self, text):
        print(f"{self.desc}: {text}" if self.desc else text, file=sys.stderr, flush=True)

    def update(self, n=1):
        self.n += n
        now = time.monotonic()
        if self.total:
            tenth = int(10 * self.n / self.total)
            if tenth > self._tenth and self.n < self.total and now - self._last >= self._APART:
                self._tenth, self._last = tenth, now
                spent = now - self.start
                left = spent * (self.total - self.n) / max(self.n, 1)
                self._say(f"{100 * self.n / self.total:.0f} % of {_amount(self.total)} {self.unit}, {spent:.1f} s, "
                          f"about {left:.1f} s left")
        elif now - self._last >= self._EVERY:
            self._last = now
            self._say(f"{now - self.start:.0f} s")

    def refresh(self):
        self.update(0)

    def close(self):
        if self._closed:
            return
        self._closed = True
        spent = time.monotonic() - self.start
        if not self.total:
            self._say(f"{spent:.1f} s")
        elif self.n >= self.total:
            self._say(f"done in {spent:.1f} s")
        else:  # an error or an interruption ended it
            self._say(f"stopped at {100 * self.n / self.total:.0f} % after {spent:.1f} s")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
