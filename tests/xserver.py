"""A private X server for the tests that drive real windows (Xvfb; .ci/run installs it)."""
import os
import shutil
import subprocess
from contextlib import contextmanager

HAVE_X = bool(shutil.which("Xvfb") and shutil.which("xdotool"))


@contextmanager
def xvfb(size="1600x1000x24"):
    """Yield the display name (":N") of a fresh Xvfb on a free display number, which Xvfb picks
    and writes to a pipe."""
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", size, "-nolisten", "tcp"],
                              pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    try:
        assert number, "Xvfb did not start"
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(10)
