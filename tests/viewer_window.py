"""Drives the real viewer window (run under Xvfb by test_viewer_window.py): presses p through
the window's interactor, counts the window's timer ticks while the preview renders, and prints
what it measured as JSON. Not a test module itself."""
import json
import subprocess
import sys
import time
import warnings

import numpy as np
import pyvista as pv

import noisepaint as nzp
from noisepaint import viewer

measured = {}


def window() -> str:
    found = subprocess.run(["xdotool", "search", "--name", "noisepaint view"], capture_output=True, text=True)
    return found.stdout.split()[0]
real_show = pv.Plotter.show


def show_and_drive(plotter, *args, **kwargs):
    iren = plotter.iren
    state = {"tick": 0, "pressed_at": None, "ticks_while_busy": 0, "last_tick": None, "max_gap": 0.0}
    worker = None

    def drive(*_):
        nonlocal worker
        state["tick"] += 1
        if worker is None:
            worker = next(cb for cb in iren._key_press_event_callbacks["p"]).__self__
            request = worker.request

            def timed_request():
                start = time.perf_counter()
                request()
                measured["request_seconds"] = time.perf_counter() - start
            iren._key_press_event_callbacks["p"] = [timed_request]
        now = time.perf_counter()
        if state["pressed_at"] is not None and worker.busy:  # the longest the window went without a tick
            state["max_gap"] = max(state["max_gap"], now - state["last_tick"])
        state["last_tick"] = now
        if state["tick"] == 5:  # the user presses p: a real X key event, through xdotool
            subprocess.run(["xdotool", "mousemove", "--window", window(), "300", "300", "key", "--window", window(),
                            "p"], check=True)
            start = time.perf_counter()
            iren.process_events()  # the key's callback runs here, on this (the UI) thread
            measured["key_seconds"] = time.perf_counter() - start
            state["pressed_at"] = state["last_tick"] = time.perf_counter()
            measured["busy_after_key"] = worker.busy
        elif state.get("quit_at") is not None:
            pass  # q was pressed; the window should close by itself
        elif state["pressed_at"] is not None:
            if worker.busy:
                state["ticks_while_busy"] += 1
                if state["ticks_while_busy"] == 1:  # the user orbits while the preview renders
                    state["camera_before"] = plotter.renderers[0].camera.position
                    subprocess.run(["xdotool", "mousemove", "--window", window(), "300", "300", "mousedown", "1",
                                    "mousemove", "--window", window(), "360", "320", "mousemove", "--window",
                                    window(), "420", "340", "mouseup", "1"], check=True)
                elif plotter.renderers[0].camera.position != state["camera_before"]:
                    measured["orbited_while_busy"] = True
            else:
                measured["render_seconds"] = time.perf_counter() - state["pressed_at"]
                measured["ticks_while_busy"] = state["ticks_while_busy"]
                measured["max_tick_gap"] = state["max_gap"]
                image = np.asarray(plotter.screenshot(return_img=True), np.float64)
                measured["right_std"] = float(image[:, image.shape[1] // 2:].std())
                measured["shown_size"] = None if worker.last is None else list(worker.last.image.shape[:2])
                state["quit_at"] = state["tick"]
                subprocess.run(["xdotool", "key", "--window", window(), "q"], check=True)  # the user quits
        if state["tick"] > 2000:  # ~100 s: the window did not do what was asked
            measured["closed_by_driver"] = True
            plotter.close()

    iren.add_observer("TimerEvent", drive)
    return real_show(plotter, *args, **kwargs)


def record_warning(message, *_args, **_kwargs):  # pyvista turns a callback's exception into a warning
    measured.setdefault("warnings", []).append(str(message).splitlines()[-1] if str(message) else repr(message))


warnings.showwarning = record_warning
pv.Plotter.show = show_and_drive
surface = nzp.load_surface(nzp.data.bundled_mesh(sys.argv[1]))
start = time.perf_counter()  # the same preview with no window: what the worker thread should take
nzp.preview(surface, nzp.Layers.preset("granite"), nzp.Camera.framing(surface, 600, 600))
measured["alone_seconds"] = time.perf_counter() - start
viewer.show(surface, nzp.Layers.preset("granite"), window_size=(1200, 600))
print(json.dumps(measured))
