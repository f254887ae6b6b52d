"""The viewer's real window, driven by X events: the preview key must not freeze it.

A virtual X server (Xvfb) and xdotool stand in for a display and a user; .ci/run installs both,
and the test is skipped where they are missing. The driver (viewer_window.py) presses p, orbits
while the preview renders, and quits with q; it reports what it measured as JSON.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from xserver import HAVE_X, xvfb

pytestmark = pytest.mark.skipif(not HAVE_X, reason="needs Xvfb and xdotool (apt-get install xvfb xdotool)")


@pytest.fixture(scope="module")
def display():
    with xvfb() as name:
        yield name


def test_preview_key_leaves_the_window_live(display):
    driver = Path(__file__).with_name("viewer_window.py")
    env = dict(os.environ, DISPLAY=display)
    run = subprocess.run([sys.executable, str(driver), "torus"], env=env, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-2000:]
    measured = json.loads(run.stdout.strip().splitlines()[-1])
    assert not measured.get("warnings"), measured["warnings"]  # a callback that raised
    # the key only starts the work: the window's timer kept ticking while the preview rendered
    assert measured["busy_after_key"]
    assert measured["ticks_while_busy"] >= 3
    assert measured["request_seconds"] < 0.5 * measured["render_seconds"]
    # at about the speed it has alone (VTK's own event loop holds the GIL: 7x slower)
    assert measured["render_seconds"] < 3 * measured["alone_seconds"] + 1.0
    # and the user could orbit meanwhile; the finished preview was shown at the viewport's size
    assert measured.get("orbited_while_busy")
    assert measured["shown_size"] == [600, 600]
    assert measured["right_std"] > 10  # an image, not an empty viewport
    assert not measured.get("closed_by_driver")  # q closed the window
