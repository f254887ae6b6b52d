"""Painting speed: a dab to the updated texture on the screen, orbiting, memory over strokes.

    python benchmarks/bench_paint.py [MESH ...] [--size 1024] [--dabs 60] [--strokes 50]

For each mesh (default ../shared/meshes/spot.obj and the bunny), in the real paint window (on an
Xvfb server of its own when DISPLAY is not set), with the granite preset's three layers at
--size² texels:

* "mask": a dab of the mask brush along a stroke over the middle of the view — the texels it
  reaches, their recombination, the texture update and the render — median and 95th percentile
  over --dabs dabs, and the part of it spent outside the render ("paint");
* "preparing": choosing the frequency brush on the third layer makes its voxels' closest-point
  map on a worker, before the first dab;
* "frequency": one-dab strokes of the frequency brush on the third layer, from the press to the
  texture on the screen with the layer re-evaluated where the dab reaches (on a worker, kernels
  taking the field where their impulses lie), and the memory the painted field holds after them;
* "freeze": the longest the window's event loop did not run while the mesh opened (loading, the
  atlas and the texels are on workers; the first render of the mesh is not);
* "render": one render of the view alone, the baseline every dab pays, measured in the same run;
* "orbit": frames per second of a drag beside the mesh (mouse events through the window to VTK's
  turntable, each move one frame), and the renders each move cost;
* "memory": the process's resident memory after --strokes strokes over that after opening.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from noisepaint.resources import resident

HERE = Path(__file__).resolve().parent
SHARED = HERE.parent.parent / "shared" / "meshes"


def _own_display():
    """Start Xvfb on a free display when there is none; returns the server (or None)."""
    if os.environ.get("DISPLAY"):
        return None
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
                              pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        os.environ["DISPLAY"] = ":" + pipe.readline().strip()
    return server


def _settle(w, timeout=600.0):
    """Until no job runs, in an event loop like the window's own: idle until a job's end wakes it
    (PaintWindow.wait polls, sleeping 5 ms between polls, which a user's window does not); then
    the events the last render posted, which present its frame (Qt composites the view into the
    window), as a user's next stroke would find them done instead of sharing the cores with
    them."""
    from PySide6 import QtCore

    loop = QtCore.QEventLoop()
    timer = QtCore.QTimer()
    timer.setSingleShot(True)
    timer.timeout.connect(loop.quit)
    timer.start(int(timeout * 1000))
    # queued after the window's own slot: the job's result is stored and rendered first
    w._wake.ended.connect(loop.quit, QtCore.Qt.QueuedConnection)
    try:
        while w.jobs and timer.isActive():
            loop.exec()
    finally:
        w._wake.ended.disconnect(loop.quit)
    QtCore.QCoreApplication.processEvents()


class _Stall:
    """The longest the event loop went without running a 5 ms timer: how long the window did not
    answer (a freeze) while it ran."""

    def __init__(self):
        from PySide6 import QtCore

        self.ticks = [time.perf_counter()]
        self.timer = QtCore.QTimer()
        self.timer.timeout.connect(lambda: self.ticks.append(time.perf_counter()))
        self.timer.start(5)

    def longest(self) -> float:
        self.timer.stop()
        self.ticks.append(time.perf_counter())
        return float(np.diff(self.ticks).max())


def bench_mesh(path, args, app):
    from noisepaint.paint.window import PaintWindow

    rss0 = resident()
    rows = {}
    start = time.perf_counter()
    w = PaintWindow(None, size=args.size, threads=args.threads)
    w.dialogs = False  # no question can block the run (an autosave offered, say)
    w.answer = False
    w.resize(1200, 800)
    w.show()
    stall = _Stall()
    w.open_mesh(path)
    _settle(w)
    opened = time.perf_counter() - start
    rows["stall"] = stall.longest()
    c = w.canvas
    view = w.view
    app.processEvents()
    rss_open = resident()
    W, H = view.width(), view.height()
    # stroke positions across the middle of the view, kept where they hit the mesh
    hits = [h for h in (w.pick(x, H * 0.5) for x in np.linspace(0.3 * W, 0.7 * W, 200)) if h is not None]
    if len(hits) < 10:
        raise SystemExit(f"{path}: the view's middle row misses the mesh")
    radius = 0.04 * c.surface.diagonal

    def dabs(mode, count):
        w.set_brush(mode=mode, radius=radius, strength=0.5, value=2.0)
        times, paint = [], []
        w.begin_stroke(hits[0])
        w._changed()
        for k in range(count):
            hit = hits[(k * 7) % len(hits)]
            t0 = time.perf_counter()
            w._dab(hit)
            w._changed(render=False)
            t1 = time.perf_counter()
            w.draw()
            t2 = time.perf_counter()
            app.processEvents()
            times.append(t2 - t0)
            paint.append(t1 - t0)
        w.end_stroke()
        return np.array(times) * 1e3, np.array(paint) * 1e3

    # the render alone, in the same run
    renders = []
    for _ in range(20):
        t0 = time.perf_counter()
        w.draw()
        renders.append(time.perf_counter() - t0)
    render_ms = float(np.median(renders) * 1e3)
    total, paint = dabs("erase", args.dabs)
    rows["mask"] = (np.median(total), np.percentile(total, 95), np.median(paint), args.dabs)
    # frequency: a dab paints the field at once; its layer is re-evaluated on a worker when the
    # stroke ends. Timed: one-dab strokes from the press to the re-evaluated texture on the screen
    # Choosing the brush prepares the layer's voxel map on a worker (the seconds a user takes to
    # reach the mesh); timed apart from the dabs
    w.layer_list.setCurrentRow(2)
    t0 = time.perf_counter()
    w.set_brush(mode="frequency", radius=radius, strength=0.5, value=2.0)
    w.wait(600)
    rows["prepare"] = time.perf_counter() - t0
    rss_before_frequency = resident()
    freq, ui = [], []
    for k in range(args.frequency_strokes):
        t0 = time.perf_counter()
        w.begin_stroke(hits[(k * 13) % len(hits)])
        w.end_stroke()  # the stroke's field refreshed, what it reaches found, the job started
        ui.append(time.perf_counter() - t0)  # the UI thread's part
        _settle(w)  # until the job's result is stored and rendered (its done callback)
        assert w._last_render > t0, "the re-evaluated texture was not rendered"
        freq.append(w._last_render - t0)
    freq = np.array(freq) * 1e3
    rows["frequency"] = (np.median(freq), np.percentile(freq, 95), float(np.median(ui) * 1e3), args.frequency_strokes)
    rss_frequency = resident() - rss_before_frequency
    # orbiting: a drag beside the mesh, as a user orbits: mouse events through the window's
    # filter to VTK's turntable (terrain style), which renders; frames shown per second of dragging
    from PySide6 import QtCore, QtGui

    def mouse(kind, x, y, buttons):
        pos = QtCore.QPointF(x, y)
        button = QtCore.Qt.NoButton if kind == QtCore.QEvent.MouseMove else QtCore.Qt.LeftButton
        app.sendEvent(view, QtGui.QMouseEvent(kind, pos, view.mapToGlobal(pos), button, buttons,
                                              QtCore.Qt.NoModifier))

    shown = [0]
    tag = view.ren_win.AddObserver("EndEvent", lambda *_: shown.__setitem__(0, shown[0] + 1))
    x0, y0 = 4, H // 2
    mouse(QtCore.QEvent.MouseButtonPress, x0, y0, QtCore.Qt.LeftButton)
    app.processEvents()
    moves, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 3.0:
        moves += 1
        mouse(QtCore.QEvent.MouseMove, x0 + 2 * (moves % 300), y0, QtCore.Qt.LeftButton)
        app.processEvents()
    fps = moves / (time.perf_counter() - t0)
    per_move = shown[0] / moves
    mouse(QtCore.QEvent.MouseButtonRelease, x0, y0, QtCore.Qt.NoButton)
    view.ren_win.RemoveObserver(tag)
    app.processEvents()
    # memory over strokes
    for s in range(args.strokes):
        w.set_brush(mode="erase" if s % 2 else "mask")
        w.begin_stroke(hits[s % len(hits)])
        for k in range(5):
            w._dab(hits[(s * 5 + k * 3) % len(hits)])
        w.end_stroke()
    w.wait()
    rss_after = resident()
    name = Path(path).name
    print(f"\n{name}: {len(c.surface.faces)} faces, {len(c.texels)} texels of {args.size}², "
          f"{len(c.layers)} layers, opened in {opened:.1f} s; view {W} x {H}")
    print(f"  longest freeze while opening {rows['stall'] * 1e3:7.0f} ms (the event loop not running)")
    print(f"  render alone (baseline)      {render_ms:7.1f} ms")
    med, p95, paint, count = rows["mask"]
    print(f"  mask dab to screen           {med:7.1f} ms median, {p95:7.1f} ms p95 ({count} dabs); "
          f"{paint:.1f} ms of it outside the render")
    med, p95, on_ui, count = rows["frequency"]
    print(f"  preparing layer 3's fields   {rows['prepare']:7.2f} s (on a worker, when the brush is chosen)")
    print(f"  frequency dab to screen      {med:7.1f} ms median, {p95:7.1f} ms p95 ({count} one-dab strokes, "
          f"layer 3 re-evaluated where the dab reaches; {on_ui:.1f} ms of it the press and release on the UI thread; "
          f"{rss_frequency / 1e6:.0f} MB more memory after them)")
    print(f"  orbit (a drag beside the mesh) {fps:5.1f} frames/s ({per_move:.2f} renders a mouse move)")
    print(f"  memory after {args.strokes} strokes       {rss_after / max(rss_open, 1):7.2f} x the opened "
          f"session's ({(rss_open - rss0) / 1e6:.0f} MB -> {(rss_after - rss0) / 1e6:.0f} MB above start; "
          f"history {c.history.nbytes / 1e6:.1f} MB)")
    w.dirty = False
    w.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("meshes", nargs="*", default=[str(SHARED / "spot.obj"), str(SHARED / "stanford-bunny.obj")])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--dabs", type=int, default=60)
    ap.add_argument("--strokes", type=int, default=50)
    ap.add_argument("--frequency-strokes", type=int, default=12)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    server = _own_display()
    code = 0
    try:
        from PySide6 import QtWidgets

        app = QtWidgets.QApplication.instance() or QtWidgets.QApplication([])
        import platform

        print(f"# noisepaint bench_paint  {args.size}² texels, granite preset (3 layers), "
              f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, DISPLAY {os.environ['DISPLAY']}")
        for path in args.meshes:
            bench_mesh(path, args, app)
    except BaseException:
        import traceback

        traceback.print_exc()
        code = 1
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        if server is not None:  # Qt ends the process (exit 1) when its X server goes: leave first
            server.terminate()
            os._exit(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
