"""The paint window: a 3D view of the mesh with its noise texture, a panel of layers and brushes.

Drag on the mesh to paint with the current brush; drag beside it (or Alt+drag anywhere) to
orbit (a turntable about the mesh's up axis), right-drag or the wheel to zoom, middle-drag to pan.
Every key goes to the window, none to VTK (whose own bindings — w, s, e, p, v… — would change the
view under the artist's hands). Long work (the first evaluation, re-evaluating a layer, combing,
previews, bakes) runs on worker threads; the window stays live and the status bar says what is
running.

The texture is the canvas's (:mod:`noisepaint.paint.canvas`): a dab changes its texels in place
and the view re-renders. F1 or ? lists the shortcuts.
"""
from __future__ import annotations

import math
import sys
import threading
import time
import traceback
import warnings
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from .. import colormaps
from .. import raycast
from .. import resources
from ..resources import NotEnoughMemory
from ..noise.layers import DOMAINS, FAMILIES, IMPULSE_FAMILIES, Layer, Layers, PRESETS
from ..noise.phasor import PROFILES
from . import culling
from . import proxy
from . import session as SF
from .brush import Spacing
from .canvas import BRUSHES, FIELD_DOMAINS, IMPULSE_DOMAINS, Canvas, NeedsAtlas, PaintLayer

__all__ = ["PaintWindow", "run", "SHORTCUTS"]

SHORTCUTS = [
    ("Left-drag on the mesh", "paint with the current brush"),
    ("Left-drag beside the mesh, Alt+left-drag", "orbit (about the mesh's up axis)"),
    ("Right-drag / wheel", "zoom"),
    ("Middle-drag, Shift+left-drag", "pan"),
    ("1 2 3 4 5", "brush: mask, erase, frequency, comb, isotropy"),
    ("[ and ]", "brush radius smaller / larger"),
    ("- and =", "brush strength lower / higher"),
    ("P", "filtered preview of this view"),
    ("C", "compare the layers in every domain side by side (solid, surface, uv, triplanar)"),
    ("R", "reset the camera"),
    ("Ctrl+Z, Ctrl+Shift+Z (Ctrl+Y)", "undo, redo a stroke"),
    ("Ctrl+S, Ctrl+Shift+S", "save, save as"),
    ("Ctrl+O, Ctrl+Shift+O", "open a mesh, open a session"),
    ("Ctrl+B", "bake textures"),
    ("Ctrl+Q", "quit"),
    ("F1, ?", "this list"),
]


_GIVE_BACK_AFTER = 96 << 20  # bytes of growth in resident memory before freed memory is given back
# A job the status bar names once it has run this long (s): a change of the status bar repaints the
# window, which Qt composites whole through the view's OpenGL (10-20 ms of CPU under software
# OpenGL), and a frequency dab's evaluation, shorter than this, would share the cores with it.
_STATUS_AFTER = 0.25


class Job:
    """Work on a worker thread; `done(result)` or `failed(message)` runs on the UI thread.
    `ended` is called on the worker thread when the work is over (the window's wake-up). `label`
    is what the status bar says; `kind` what the window asks of running jobs ("evaluate",
    "prepare", "save", "autosave": one of each at a time)."""

    def __init__(self, label, work, done, failed, reads_only=False, ended=None, writes=False, kind=None):
        self.label, self.work, self.done, self.failed, self.kind = label, work, done, failed, kind
        self.reads_only = reads_only  # a preview, a comparison, a bake: painting may go on meanwhile
        self.writes = writes  # writes a file: closing the window waits for it (no temporary file left)
        self.result = self.error = None
        self.ended = ended
        self.over = False  # set before `ended`: the thread may still be finishing when it is read
        self.started = None  # time.monotonic() when its thread started
        self.cancelled = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        try:
            self.result = self.work(self)
        except Exception as exc:  # reported on the UI thread
            self.error = (exc, traceback.format_exc())
        finally:
            self.over = True
            if self.ended is not None:
                self.ended()
            # what the work freed, given back while the UI takes the result: each job runs on a
            # thread of its own, whose allocator arena would keep its temporaries resident
            resources.give_back(grown=_GIVE_BACK_AFTER)


class _Wake(QtCore.QObject):
    """Takes a job's result on the UI thread as soon as it ends: a signal emitted on the worker
    thread is queued to this object's (the UI) thread, instead of waiting up to a poll interval
    (30 ms: half of it on average, added to every re-evaluated dab)."""

    ended = QtCore.Signal()

    def __init__(self, parent, slot):
        super().__init__(parent)
        self._slot = slot
        self.ended.connect(self._take, QtCore.Qt.QueuedConnection)

    @QtCore.Slot()
    def _take(self):
        self._slot()

    def emit(self):
        try:
            self.ended.emit()
        except RuntimeError:  # the window is gone: nothing to tell
            pass


def _texture_array(texture):
    """The numpy view of a pyvista Texture's pixels (rows bottom-up, as VTK stores them)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    return vtk_to_numpy(texture.GetInput().GetPointData().GetScalars())


def _display_mesh(canvas):
    """The canvas's surface as pyvista shows it: one point per distinct (vertex, uv) corner — the
    vertices split only along uv seams, so software OpenGL shades each shared corner once — with
    the shading normals and the atlas's uvs."""
    import pyvista as pv

    from ..meshio import split_corners
    from .draw_order import local_order

    positions, normals, uvs, tri = split_corners(canvas.surface)
    keep, tri = local_order(positions, tri)  # nearby triangles drawn together: fewer vertices shaded
    positions, normals, uvs = positions[keep], normals[keep], uvs[keep]
    mesh = pv.PolyData(positions, np.c_[np.full(len(tri), 3), tri].ravel())
    # active, so smooth shading keeps them: normals pyvista computed on the split mesh would
    # average each side of a seam alone, and show the seam as a crease
    mesh.point_data.active_normals = normals
    mesh.active_texture_coordinates = uvs.astype(np.float32)
    canvas.surface.back_faces  # found (and kept) here on the worker: the view reads it to cull
    return mesh


def _load(path):
    """The surface at `path` and what loading it warned of (the mesh's report, for the status
    bar). Python's warning filters are the process's: on a worker, what another thread warns of
    meanwhile (a preview running beside) is caught here too."""
    from ..meshio import load_surface

    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        surface = load_surface(path)
    return surface, [str(w.message) for w in said]


class _Scaled(QtWidgets.QDoubleSpinBox):
    """A spin box for a length or a frequency, whose scale is the mesh's: shown to 4 significant
    digits, held to 10 decimals, stepped by a tenth of its order of magnitude (a fixed number of
    decimals and a fixed step would round a frequency of 0.00045 cycles a metre to 0.0005 and
    step it to 0.5005). Its range follows the mesh (set_scale)."""

    def __init__(self, lo, hi, value):
        super().__init__()
        self.setDecimals(10)
        self.setRange(lo, hi)
        self.setStepType(QtWidgets.QAbstractSpinBox.AdaptiveDecimalStepType)
        self.setValue(value)
        self.setKeyboardTracking(False)

    def textFromValue(self, value):
        return np.format_float_positional(value, precision=4, unique=False, fractional=False, trim="-")

    def set_scale(self, lo, hi):
        self.blockSignals(True)
        self.setRange(lo, hi)
        self.blockSignals(False)


class PaintWindow(QtWidgets.QMainWindow):
    """The window. `mesh_path`: the mesh to paint; `session_path`: a session to open instead (at
    `session_size` texels, its painted fields resampled, or at its own size)."""

    def __init__(self, mesh_path=None, session_path=None, size: int = 1024, threads=None, autosave_seconds=60.0,
                 atlas: bool = False, session_size: int | None = None):
        super().__init__()
        from pyvistaqt import QtInteractor

        self.setWindowTitle("noisepaint")
        self.resize(1400, 860)
        # message boxes and questions; off where nobody can answer them (tests set `answer`)
        self.dialogs = QtWidgets.QApplication.platformName() != "offscreen"
        self.answer = True
        self.last_message = ""
        self.threads = threads
        self.size = int(size)
        self.canvas: Canvas | None = None
        self.mesh_path: Path | None = None
        self._display = None  # the canvas's display mesh (_display_mesh)
        self.session_path: Path | None = None
        self.dirty = False
        self._autosaved_at = None
        self.jobs: list[Job] = []
        self.errors: list[str] = []  # every exception a callback raised (tests read it)
        self._stroke = None
        self._last_render = 0.0
        # meshes of more than lod_faces faces orbit as a proxy of about lod_target (paint/proxy.py)
        self.lod_faces, self.lod_target = 150_000, 60_000
        self._proxy = None
        self._proxy_shown = False
        self._cull_tag = None  # the observer that decides the mesh's culling before each render
        self._tex_version = 0  # counts the texture's changes: the proxy's colours follow it
        self._previewed = None  # the camera and size of the last preview
        self.dirty_since_preview = True
        self.brush = {"mode": "mask", "radius": 0.05, "strength": 0.8, "value": 2.0, "isotropy": 1.0, "spacing": 0.25}
        split = QtWidgets.QSplitter(self)
        # no multisampling: 4 samples cost 4x the frame under software GL (298 against 81 ms)
        self.view = QtInteractor(split, multi_samples=0, auto_update=False)  # it renders when something changes
        # a turntable, as in modelling tools: a sideways drag turns the mesh about its up axis and
        # never rolls it (VTK's trackball swings the camera under the mesh); the wheel is ours (_zoom)
        self.view.enable_terrain_style(mouse_wheel_zooms=False, shift_pans=True)
        self.view.set_background("#3a3a3a")
        split.addWidget(self.view)
        self.panel = self._build_panel()
        split.addWidget(self.panel)
        split.setStretchFactor(0, 1)
        split.setSizes([1050, 350])
        self.setCentralWidget(split)
        self._build_menus()
        self.preview_label = QtWidgets.QLabel(self.view)
        self.preview_label.hide()
        self.view.installEventFilter(self)
        self.statusBar().showMessage("open a mesh (Ctrl+O) or a session (Ctrl+Shift+O)")
        self._wake = _Wake(self, self._guard(self._poll_jobs))
        self._poll = QtCore.QTimer(self)  # the wake-up's safety net
        self._poll.timeout.connect(self._guard(self._poll_jobs))
        self._poll.start(30)
        self._autosave = QtCore.QTimer(self)
        self._autosave.timeout.connect(self._guard(self.autosave))
        self._autosave.start(int(autosave_seconds * 1000))
        self._status_timer = QtCore.QTimer(self)
        self._status_timer.setSingleShot(True)
        self._status_timer.timeout.connect(self._guard(self._show_status))
        self._rest = QtCore.QTimer(self)
        self._rest.setSingleShot(True)
        self._rest.timeout.connect(self._guard(self._view_rests))
        # wheel zooms show the proxy too, until the wheel has rested this long
        self._wheel_rest = QtCore.QTimer(self)
        self._wheel_rest.setSingleShot(True)
        self._wheel_rest.setInterval(250)
        self._wheel_rest.timeout.connect(self._guard(self._wheel_rested))
        # a mesh or session the command names is loaded now: a bad one ends the command with its
        # message; one opened from the menu loads on a worker
        if session_path:
            self.open_session(session_path, mesh_path=mesh_path, size=session_size, now=True)
        elif mesh_path:
            self.open_mesh(mesh_path, atlas=atlas, loaded=_load(mesh_path))

    # --- building ------------------------------------------------------------------------------

    def _spin(self, lo, hi, value, step, decimals=3, integer=False):
        box = QtWidgets.QSpinBox() if integer else QtWidgets.QDoubleSpinBox()
        box.setRange(lo, hi)
        if not integer:
            box.setDecimals(decimals)
        box.setSingleStep(step)
        box.setValue(value)
        box.setKeyboardTracking(False)
        return box

    def _build_panel(self):
        panel = QtWidgets.QWidget()
        out = QtWidgets.QVBoxLayout(panel)
        # layers
        group = QtWidgets.QGroupBox("Layers")
        lay = QtWidgets.QVBoxLayout(group)
        self.layer_list = QtWidgets.QListWidget()
        self.layer_list.setObjectName("layers")
        self.layer_list.currentRowChanged.connect(lambda k: self._call(self._layer_selected, k))
        self.layer_list.itemChanged.connect(lambda item: self._call(self._layer_item_changed, item))
        lay.addWidget(self.layer_list)
        row = QtWidgets.QHBoxLayout()
        self.layer_buttons = {}
        for label, slot in (("Add", self.add_layer), ("Duplicate", self.duplicate_layer), ("Remove", self.remove_layer),
                            ("Up", lambda: self.move_layer(-1)), ("Down", lambda: self.move_layer(1))):
            b = QtWidgets.QPushButton(label)
            b.clicked.connect(self._guard(slot))
            row.addWidget(b)
            self.layer_buttons[label] = b
        lay.addLayout(row)
        out.addWidget(group)
        # the current layer's noise
        group = QtWidgets.QGroupBox("Noise")
        form = QtWidgets.QFormLayout(group)
        self.controls = {
            "family": QtWidgets.QComboBox(),
            "profile": QtWidgets.QComboBox(),
            "domain": QtWidgets.QComboBox(),
            "frequency": _Scaled(1e-4, 1e5, 8.0),  # cycles per world unit: ranged by the mesh
            "bandwidth": self._spin(0.1, 4.0, 1.0, 0.1, 2),
            "isotropy": self._spin(0.0, 1.0, 0.0, 0.1, 2),
            "orientation": self._spin(-math.pi, math.pi, 0.0, 0.1, 3),
            "impulses": self._spin(0, 256, 0, 1, integer=True),
            "seed": self._spin(0, 2 ** 31 - 1, 0, 1, integer=True),
            "octaves": self._spin(1, 16, 1, 1, integer=True),
            "lacunarity": self._spin(1.01, 16.0, 2.0, 0.1, 3),
            "gain": self._spin(0.01, 4.0, 0.5, 0.05, 3),
            "weight": self._spin(0.01, 100.0, 1.0, 0.1, 2),
        }
        self.controls["family"].addItems(FAMILIES)
        self.controls["profile"].addItems(PROFILES)
        self.controls["domain"].addItems(DOMAINS)
        self.controls["impulses"].setSpecialValueText("default")
        for name, w in self.controls.items():
            w.setObjectName(name)
            form.addRow({"impulses": "impulses / cell", "family": "noise"}.get(name, name), w)
            signal = w.currentTextChanged if isinstance(w, QtWidgets.QComboBox) else w.valueChanged
            signal.connect(lambda *_, n=name: self._call(self._control_changed, n))
        self.preset = QtWidgets.QComboBox()
        self.preset.addItem("add a preset's layers…")
        self.preset.addItems(sorted(PRESETS))
        self.preset.activated.connect(lambda i: self._call(self._preset_chosen, i))
        form.addRow("preset", self.preset)
        out.addWidget(group)
        # brush
        group = QtWidgets.QGroupBox("Brush")
        form = QtWidgets.QFormLayout(group)
        self.brush_mode = QtWidgets.QComboBox()
        self.brush_mode.addItems(list(BRUSHES))
        self.brush_mode.currentTextChanged.connect(lambda t: self._call(lambda: self.set_brush(mode=t)))
        self.brush_radius = _Scaled(1e-4, 1e4, 0.05)  # world units: ranged by the mesh
        self.brush_radius.valueChanged.connect(lambda v: self._call(lambda: self.set_brush(radius=v)))
        self.brush_strength = self._spin(0.0, 1.0, 0.8, 0.05, 2)
        self.brush_strength.valueChanged.connect(lambda v: self._call(lambda: self.set_brush(strength=v)))
        self.brush_value = self._spin(1 / 16, 16.0, 2.0, 0.25, 3)
        self.brush_value.valueChanged.connect(lambda v: self._call(lambda: self.set_brush(value=v)))
        self.brush_isotropy = self._spin(0.0, 1.0, 1.0, 0.1, 2)
        self.brush_isotropy.valueChanged.connect(lambda v: self._call(lambda: self.set_brush(isotropy=v)))
        for label, w in (("brush", self.brush_mode), ("radius (world units)", self.brush_radius),
                         ("strength", self.brush_strength), ("frequency scale", self.brush_value),
                         ("isotropy", self.brush_isotropy)):
            form.addRow(label, w)
        self.colormap = QtWidgets.QComboBox()
        self.colormap.addItems(colormaps.names())
        self.colormap.textActivated.connect(lambda t: self._call(self._colormap_chosen, t))
        form.addRow("colour map", self.colormap)
        out.addWidget(group)
        out.addStretch(1)
        return panel

    def _build_menus(self):
        bar = self.menuBar()
        self.actions = {}

        def add(menu, name, slot, keys=None, checkable=False):
            act = QtGui.QAction(name, self)
            if keys:
                act.setShortcuts([QtGui.QKeySequence(k) for k in (keys if isinstance(keys, list) else [keys])])
            act.setCheckable(checkable)
            act.triggered.connect(self._guard(slot))
            menu.addAction(act)
            self.actions[name] = act
            return act

        m = bar.addMenu("&File")
        add(m, "Open mesh…", self.ask_open_mesh, "Ctrl+O")
        add(m, "Open mesh on a fresh atlas…", lambda: self.ask_open_mesh(atlas=True))
        add(m, "Open session…", self.ask_open_session, "Ctrl+Shift+O")
        add(m, "Save session", self.save, "Ctrl+S")
        add(m, "Save session as…", self.save_as, "Ctrl+Shift+S")
        m.addSeparator()
        add(m, "Bake…", self.ask_bake, "Ctrl+B")
        m.addSeparator()
        add(m, "Quit", self.close, "Ctrl+Q")
        m = bar.addMenu("&Edit")
        add(m, "Undo", self.undo, "Ctrl+Z")
        add(m, "Redo", self.redo, ["Ctrl+Shift+Z", "Ctrl+Y"])
        m = bar.addMenu("&View")
        add(m, "Preview", self.preview, "P")
        act = add(m, "Preview when the view rests", lambda: None, checkable=True)
        act.setChecked(True)
        add(m, "Compare the domains", self.compare, "C")
        add(m, "Reset camera", self.reset_camera, "R")
        m = bar.addMenu("&Help")
        add(m, "Shortcuts", self.show_shortcuts, ["F1", "?"])

    def _guard(self, slot):
        """`slot` (called with no arguments) whose exceptions become a message in the status bar
        (bugs are also kept in `errors`, which the tests read), never a lost traceback."""
        def run(*_):
            self._call(slot)
        return run

    def _call(self, slot, *args):
        try:
            return slot(*args)
        except _EXPECTED as exc:
            self._report(str(exc))
        except Exception as exc:  # a bug: keep it loud
            self.errors.append(traceback.format_exc())
            self._report(f"internal error: {exc}")

    def _report(self, message: str) -> None:
        """Tell the user: the status bar, and a message box unless dialogs are off (tests)."""
        self.last_message = message
        self.statusBar().showMessage(message)
        if self.dialogs:
            QtWidgets.QMessageBox.warning(self, "noisepaint", message)

    # --- jobs ----------------------------------------------------------------------------------

    def start_job(self, label, work, done, failed=None, reads_only=False, writes=False, kind=None):
        job = Job(label, work, done, failed, reads_only, ended=self._wake.emit, writes=writes, kind=kind)
        self.jobs.append(job)
        job.started = time.monotonic()
        job.thread.start()
        self._status_timer.start(int(_STATUS_AFTER * 1000) + 5)  # named if it still runs then
        return job

    def _poll_jobs(self):
        for job in [j for j in self.jobs if j.over]:
            self.jobs.remove(job)
            try:
                if job.error is not None:
                    exc, trace = job.error
                    if not isinstance(exc, _EXPECTED + (_Cancelled,)):
                        self.errors.append(trace)
                    (job.failed or self._report)(f"{job.label}: {exc}" if not isinstance(exc, _Cancelled)
                                                 else f"{job.label}: cancelled")
                else:
                    job.done(job.result)
            except Exception:
                self.errors.append(traceback.format_exc())
            self._show_status()

    def busy(self) -> bool:
        """Whether work that changes the painting runs (strokes that re-evaluate, undo and redo
        wait for it); previews, comparisons and bakes only read it."""
        return any(not j.reads_only for j in self.jobs)

    def wait(self, timeout: float = 120.0) -> None:
        """Process events until no job runs (tests and scripts)."""
        end = time.monotonic() + timeout
        app = QtWidgets.QApplication.instance()
        while self.jobs and time.monotonic() < end:
            app.processEvents(QtCore.QEventLoop.AllEvents, 20)
            time.sleep(0.005)
        app.processEvents()

    # --- opening -------------------------------------------------------------------------------

    def ask_open_mesh(self, atlas: bool = False):
        """The Open mesh dialog; with `atlas`, the mesh painted on a fresh xatlas atlas (uvs that
        overlap, mirror or span UDIM tiles cannot hold a painting apart)."""
        if not self._may_discard():
            return
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Open mesh on a fresh atlas" if atlas else "Open mesh",
                                                        "", "Meshes (*.obj *.ply *.stl *.glb *.gltf *.off)")
        if path:
            self.open_mesh(path, atlas=atlas)

    def ask_open_session(self):
        if not self._may_discard():
            return
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "Open session", "", f"Sessions (*{SF.SUFFIX})")
        if path:
            self.open_session(path)

    def open_mesh(self, path, layers: Layers | None = None, atlas: bool = False, loaded=None):
        """Load a mesh and start painting it (the granite preset's layers, a fresh canvas); with
        `atlas`, on a fresh xatlas atlas instead of the file's uvs. `loaded`: what _load(path)
        gave, where the caller has loaded it already; else the mesh is loaded on the worker."""
        path = Path(path)
        auto = SF.newer_autosave(None, path)
        if auto is not None and self._ask(f"An unsaved painting of {path.name} was autosaved "
                                          f"{time.strftime('%Y-%m-%d %H:%M', time.localtime(auto.stat().st_mtime))}. "
                                          "Open it?"):
            return self._open_autosave(auto, path)
        size, threads = self.size, self.threads

        def work(job):
            surface, said = loaded or _load(path)
            if atlas:
                surface = surface.with_atlas(resolution=size)
            stack = (layers or Layers.preset("granite")).resolve(surface.diagonal)
            paint_layers = [PaintLayer(l, "surface", f"layer {k + 1}") for k, l in enumerate(stack.layers)]
            try:
                return Canvas(surface, paint_layers, size, colormap="YlOrBr_r", threads=threads), said, None
            except NeedsAtlas as exc:  # asked on the UI thread
                return None, said, (surface, exc)

        def done(result):
            (canvas, said, refused), display = result
            if canvas is None:
                surface, exc = refused
                if self._ask(f"{exc.reason}. Paint it on a fresh atlas instead?"):
                    self.open_mesh(path, layers, atlas=True, loaded=(surface, said))
                else:
                    self.statusBar().showMessage(f"not opened: {exc}")
                return
            self._set_canvas(canvas, display, path, None, None)
            if said:
                self.statusBar().showMessage("; ".join(said))

        self.start_job(f"opening {path.name} at {size} x {size} texels", self._with_display(work), done)

    @staticmethod
    def _with_display(work):
        """`work`, which makes a canvas (or a canvas and more), followed on its worker by the
        canvas's display mesh (seconds on a million faces): the window does not freeze for it.
        Gives (what work gave, the display mesh)."""
        def run(job):
            result = work(job)
            canvas = result[0] if isinstance(result, tuple) else result
            return result, None if canvas is None else _display_mesh(canvas)
        return run

    def open_session(self, path, offer_autosave: bool = True, mesh_path=None, size: int | None = None,
                     now: bool = False):
        """Open a session file (offering a newer autosave), at `size` texels (its painted fields
        resampled) or its own size; its mesh loaded on the worker, or `now` (the window's
        constructor: a missing or changed mesh ends the command with its message)."""
        path = Path(path)
        source = path
        if offer_autosave:
            auto = SF.newer_autosave(path, path)
            if auto is not None and self._ask(f"An autosave of {path.name} is newer than the file. Open the autosave?"):
                source = auto
        sess = SF.load(source)
        surface = SF.surface_for(sess, mesh_path) if now else None
        threads = self.threads

        def work(job):
            return SF.canvas_for(sess, surface if now else SF.surface_for(sess, mesh_path), size=size, threads=threads)

        self.start_job(f"opening {path.name}", self._with_display(work),
                       lambda r: self._set_canvas(*r, sess.mesh_path, path, sess.camera, dirty=source != path))

    def _open_autosave(self, auto, mesh_path):
        """Open an unsaved painting's autosave: it stays unsaved (Ctrl+S asks for a name)."""
        sess = SF.load(auto)
        threads = self.threads
        self.start_job(f"opening the autosave of {Path(mesh_path).name}",
                       self._with_display(lambda job: SF.canvas_for(sess, SF.surface_for(sess, mesh_path),
                                                                    threads=threads)),
                       lambda r: self._set_canvas(*r, mesh_path, None, sess.camera, dirty=True))

    def _ask(self, question: str) -> bool:
        if not self.dialogs:
            self.last_message = question
            return bool(self.answer)
        return QtWidgets.QMessageBox.question(self, "noisepaint", question) == QtWidgets.QMessageBox.Yes

    def _set_canvas(self, canvas: Canvas, mesh, mesh_path, session_path, camera, dirty=False):
        """Show `canvas` (its display mesh `mesh`, made on the worker that made the canvas)."""
        import pyvista as pv

        self.canvas = canvas
        canvas.deferred = True  # re-evaluations run on worker threads (_run_pending)
        self.mesh_path = Path(mesh_path)
        self.session_path = Path(session_path) if session_path else None
        self.dirty = dirty
        s = canvas.surface
        self._display = mesh  # the compare dialog's too
        n = canvas.size
        image = pv.ImageData(dimensions=(n, n, 1))
        image.point_data["rgb"] = canvas.rgb[::-1].reshape(-1, 3)  # VTK's rows run up (v = 0 first)
        self.texture = pv.Texture(image)
        self.texture.interpolate = True
        self._tex = _texture_array(self.texture)
        self.view.clear()
        # render=False: one render at the end, not one per step (each a second on a million faces)
        actor = self.view.add_mesh(mesh, texture=self.texture, smooth_shading=True, name="mesh",
                                   show_scalar_bar=False, render=False)
        # where only faces towards the viewer can show (a closed surface from outside, an open one
        # from above its holes), the others are culled: they would double the triangles software
        # OpenGL sets up, where its render spends its time
        if self._cull_tag is not None:  # the last mesh's
            self.view.renderer.RemoveObserver(self._cull_tag)
        self._cull_tag = culling.cull_when_hidden(self.view.renderer, actor, s.back_faces)
        self._proxy, self._proxy_shown = None, False
        if len(s.faces) > self.lod_faces:
            self._start_proxy(canvas)
        self.ring = pv.PolyData(np.zeros((64, 3)), lines=np.r_[65, np.arange(64), 0])
        ring = self.view.add_mesh(self.ring, color="#ffcc33", line_width=2, name="ring", lighting=False,
                                  pickable=False, reset_camera=False, render=False)
        # out of the bounds the clipping range is fitted to: parked at the origin, the ring would
        # stretch them to a mesh 10^7 away and put the near plane beyond the mesh
        ring.SetUseBounds(False)
        canvas.take_changed()
        self._frame = raycast.Camera.framing(s, *self.view.window_size)  # the previews' framing, up axis found
        self.reset_camera(draw=False)  # drawn once, below
        if camera:
            cam = self.view.camera
            cam.position, cam.focal_point, cam.up = camera["position"], camera["focal_point"], camera["up"]
            cam.view_angle = camera.get("fov", cam.view_angle)
        # lengths and frequencies from 10^-4 to 2 diagonals, 10^-2 to 10^6 cycles a diagonal
        self.brush_radius.set_scale(1e-4 * s.diagonal, 2.0 * s.diagonal)
        self.controls["frequency"].set_scale(1e-2 / s.diagonal, 1e6 / s.diagonal)
        self.set_brush(radius=0.04 * s.diagonal)
        self.colormap.setCurrentText(canvas.colormap)
        self._refresh_layers(0)
        self.draw()
        self.setWindowTitle(f"noisepaint — {self.mesh_path.name}" + (f" ({self.session_path.name})"
                                                                      if self.session_path else ""))
        self._show_status()
        if canvas.texels.overlaps > 1e-3 * len(canvas.texels):
            self._report(f"{self.mesh_path.name}: {canvas.texels.overlaps} texels lie in two uv triangles (mirrored or "
                         "stacked charts): painting one side paints the other too; open it on a fresh atlas "
                         "(File ▸ Open mesh on a fresh atlas, or noisepaint paint --atlas) to paint them apart")

    # --- layers panel ----------------------------------------------------------------------------

    @property
    def current(self) -> int:
        return max(0, self.layer_list.currentRow())

    def _refresh_layers(self, select=None):
        c = self.canvas
        self.layer_list.blockSignals(True)
        self.layer_list.clear()
        for pl in c.layers:
            item = QtWidgets.QListWidgetItem(pl.name)
            item.setFlags(item.flags() | QtCore.Qt.ItemIsEditable | QtCore.Qt.ItemIsUserCheckable)
            item.setCheckState(QtCore.Qt.Checked if pl.visible else QtCore.Qt.Unchecked)
            self.layer_list.addItem(item)
        self.layer_list.blockSignals(False)
        self.layer_list.setCurrentRow(min(len(c.layers) - 1, self.current if select is None else select))
        self._layer_selected(self.current)

    def _layer_selected(self, k):
        if self.canvas is None or k < 0:
            return
        pl = self.canvas.layers[k]
        # what the family takes: phasor its profile; the lattice noises, sparse convolution and
        # wavelet noise frequency and seed alone (sparse convolution its impulses per cell too);
        # anisotropic noise Gabor's parameters but impulses (it has sub-band tiles)
        family = pl.layer.family
        takes = {"profile": family == "phasor", "impulses": family in ("gabor", "phasor", "sparse_convolution"),
                 "lacunarity": pl.layer.octaves > 1, "gain": pl.layer.octaves > 1}  # a fractal sum's
        if family not in ("gabor", "phasor", "anisotropic"):
            takes.update(bandwidth=False, isotropy=False, orientation=False)
        for name, w in self.controls.items():
            w.blockSignals(True)
            w.setEnabled(takes.get(name, True))
            if name == "domain":
                w.setCurrentText(pl.domain)
            elif name == "family":
                w.setCurrentText(pl.layer.family)
            elif name == "profile":
                w.setCurrentText(pl.layer.profile if isinstance(pl.layer.profile, str) else "sine")
            elif name == "impulses":
                w.setValue(int(pl.layer.impulses or 0))
            elif name == "orientation":
                w.setValue(float(pl.layer.orientation) if np.isscalar(pl.layer.orientation) else 0.0)
            else:
                w.setValue(getattr(pl.layer, name))
            w.blockSignals(False)
        self._prepare_fields()
        self._show_status()

    def _prepare_fields(self):
        """With a frequency or isotropy brush, make the current layer's voxel map on a worker
        before its first dab needs it (seconds on a large mesh; then cached)."""
        c, k = self.canvas, self.current
        if c is None or self.brush["mode"] not in ("frequency", "isotropy") or c.fields_prepared(k) or \
                self._running("prepare"):
            return
        self.start_job(f"preparing the fields of {c.layers[k].name}", lambda job: c.prepare_fields(k),
                       lambda _: self._prepare_fields(), reads_only=True, kind="prepare")

    def _layer_item_changed(self, item):
        if self.canvas is None:
            return
        k = self.layer_list.row(item)
        visible = item.checkState() == QtCore.Qt.Checked
        pl = self.canvas.layers[k]
        if item.text() != pl.name or visible != pl.visible:
            self.canvas.set_layer(k, name=item.text(), visible=visible)
            self._changed()

    def _control_changed(self, name):
        if self.canvas is None:
            return
        k, w = self.current, self.controls[name]
        if name == "domain":
            changes = {"domain": w.currentText()}
        elif name == "profile":
            changes = {"profile": w.currentText()}
        elif name == "family":
            changes = {"family": w.currentText()}
            # the lattice noises have no surface domain nor a compensated uv one: they move to solid;
            # anisotropic noise is 2D: it moves to uv
            domain = self.canvas.layers[k].domain
            if changes["family"] == "anisotropic" and domain in ("surface", "solid"):
                changes["domain"] = "uv"
            elif changes["family"] in ("wavelet", "better_gradient"):  # projected onto surfaces
                if domain == "uv":
                    changes["domain"] = "solid"
            elif changes["family"] not in ("gabor", "phasor", "anisotropic") and domain in ("surface", "uv"):
                changes["domain"] = "solid"
        elif name == "impulses":
            changes = {"impulses": None if w.value() == 0 else float(w.value())}
        else:
            changes = {name: int(w.value()) if name in ("seed", "octaves") else float(w.value())}
        self._reevaluate(k, changes)
        if name in ("family", "octaves"):
            self._layer_selected(k)  # the controls the family (a fractal sum) takes, and the domain it moved to

    def _reevaluate(self, k, changes):
        """Apply `changes` to layer k; its noise is re-evaluated on a worker thread."""
        c = self.canvas
        domain = changes.get("domain", c.layers[k].domain)
        c.set_layer(k, domain=domain, **{key: v for key, v in changes.items() if key != "domain"})
        self._run_pending()
        self._changed()

    def _run_pending(self):
        """Run the canvas's pending re-evaluations on a worker thread, one batch at a time (a
        batch asked for meanwhile starts when this one is stored); whether a batch started."""
        c = self.canvas
        if c is None or not c.pending or self._running("evaluate"):
            return False
        work = c.take_pending()
        names = ", ".join(pl.name for pl in c.layers if pl.uid in work)

        def done(results):
            c.store_results(results)
            self._changed()
            self._run_pending()

        self.start_job(f"re-evaluating {names}", lambda job: c.evaluate_rows(work), done, kind="evaluate")
        return True

    def add_layer(self):
        c = self.canvas
        base = c.layers[self.current].layer
        k = c.add_layer(Layer(base.frequency * 2.0, seed=len(c.layers) + base.seed + 1), "surface")
        self._refresh_layers(k)
        self._run_pending()
        self._changed()

    def duplicate_layer(self):
        k = self.canvas.duplicate_layer(self.current)
        self._refresh_layers(k)
        self._changed()

    def remove_layer(self):
        self.canvas.remove_layer(self.current)
        self._refresh_layers(max(0, self.current - 1))
        self._changed()

    def move_layer(self, step):
        k = self.current
        to = k + step
        if 0 <= to < len(self.canvas.layers):
            self.canvas.move_layer(k, to)
            self._refresh_layers(to)
            self._changed()

    def _preset_chosen(self, index):
        if index <= 0 or self.canvas is None:
            return
        name = self.preset.itemText(index)
        self.preset.setCurrentIndex(0)
        stack = Layers.preset(name).resolve(self.canvas.surface.diagonal)
        for layer in stack.layers:
            k = self.canvas.add_layer(layer, "surface", f"{name} {layer.frequency:.3g}")
        self._refresh_layers(k)
        self._run_pending()
        self._changed()

    def _colormap_chosen(self, name):
        self.canvas.set_colormap(name)
        self._changed()

    # --- brushes -------------------------------------------------------------------------------

    def set_brush(self, **changes):
        self.brush.update(changes)
        for key, box in (("mode", self.brush_mode), ("radius", self.brush_radius), ("strength", self.brush_strength),
                         ("value", self.brush_value), ("isotropy", self.brush_isotropy)):
            if key in changes:
                box.blockSignals(True)
                box.setCurrentText(changes[key]) if key == "mode" else box.setValue(changes[key])
                box.blockSignals(False)
        self._prepare_fields()
        self._show_status()

    def _show_status(self):
        if self.canvas is None:
            text = "open a mesh (Ctrl+O) or a session (Ctrl+Shift+O)"
        else:
            b, pl = self.brush, self.canvas.layers[self.current]
            what = {"mask": f"paints “{pl.name}” in", "erase": f"paints “{pl.name}” out",
                    "frequency": f"scales the frequency of “{pl.name}” toward ×{b['value']:g}",
                    "isotropy": f"turns the isotropy of “{pl.name}” toward {b['isotropy']:g} (1: every "
                                "orientation, 0: along the combed direction)",
                    "comb": f"combs the direction “{pl.name}” follows (when aligned)"}[b["mode"]]
            text = (f"{b['mode']} brush {what}: radius {b['radius']:g}, strength {b['strength']:g} — "
                    "drag on the mesh to paint, beside it to orbit; F1: shortcuts")
        now = time.monotonic()
        named = [j for j in self.jobs if j.started is not None and now - j.started >= _STATUS_AFTER]
        if named:
            text = f"{named[0].label}…  |  {text}"
        if self.statusBar().currentMessage() != text:  # an unchanged bar is not repainted
            self.statusBar().showMessage(text)

    def pick(self, x: float, y: float):
        """The surface point under widget position (x, y): (position, face, normal, ray direction,
        (x, y)) or None."""
        return self.pick_many(np.array([x]), np.array([y]))[0]

    def pick_many(self, xs, ys) -> list:
        """:meth:`pick` for many widget positions at once: embree rays through the view's camera
        (VTK's cell picker is slow on large meshes)."""
        if self.canvas is None:
            return [None] * len(xs)
        ratio = self.view.devicePixelRatioF()
        cam = raycast.Camera.from_plotter(self.view)
        xs, ys = np.asarray(xs, np.float64), np.asarray(ys, np.float64)
        hits = raycast.cast(self.canvas.surface, cam, (xs + 0.5) * ratio, (ys + 0.5) * ratio)
        out = [None] * len(xs)
        s = hits.samples
        for j, i in enumerate(hits.index.tolist()):
            ray = hits.rays[j] / np.linalg.norm(hits.rays[j])
            out[i] = (s.positions[j], int(s.face[j]), s.normals[j], ray, (float(xs[i]), float(ys[i])))
        return out

    def _move_ring(self, hit):
        if hit is None:
            self.ring.points = np.zeros((64, 3))
        else:
            p, _, n = hit[:3]
            a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
            a /= np.linalg.norm(a)
            b = np.cross(n, a)
            t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
            r = self.brush["radius"]
            self.ring.points = p + 1e-3 * r * n + r * (np.cos(t)[:, None] * a + np.sin(t)[:, None] * b)

    def begin_stroke(self, hit):
        c = self.canvas
        mode = self.brush["mode"]
        if mode in ("frequency", "isotropy", "comb") and self.busy():
            self._report(f"wait for the evaluation to finish before a {mode} stroke")
            return False
        if mode in ("frequency", "isotropy") and c.layers[self.current].domain not in IMPULSE_DOMAINS:
            self._report(f"a {mode} field needs a surface or solid layer; this one is {c.layers[self.current].domain}")
            return False
        if mode in ("frequency", "isotropy") and c.layers[self.current].layer.family not in IMPULSE_FAMILIES:
            self._report(f"a {mode} field acts on Gabor kernels; “{c.layers[self.current].name}” is "
                         f"{c.layers[self.current].layer.family} noise")
            return False
        self._stroke = {"points": [hit[0]], "screen": hit[4], "recorder": c.stroke(mode), "mode": mode, "dabs": 0,
                        "spacing": Spacing(self.brush["spacing"] * self.brush["radius"])}
        if mode != "comb":
            self._stroke["spacing"].take(hit[0])
            self._dab(hit)
        return True

    def _dab(self, hit):
        p, face, _, ray, _ = hit
        b = self.brush
        value = b["isotropy"] if b["mode"] == "isotropy" else b["value"]
        self.canvas.dab(self.current, b["mode"], p, face, ray, b["radius"], b["strength"], value,
                        recorder=self._stroke["recorder"], eye=self.view.camera.position)
        self._stroke["dabs"] += 1

    def continue_stroke(self, hit):
        """The mouse moved to `hit`: rays every 2 pixels along the way find the surface it passed
        over, and a dab goes wherever the distance along it reaches the spacing."""
        st = self._stroke
        (x0, y0), (x1, y1) = st["screen"], hit[4]
        st["screen"] = hit[4]
        st["points"].append(hit[0])
        if st["mode"] == "comb":
            return
        steps = max(1, int(math.ceil(math.hypot(x1 - x0, y1 - y0) / 2.0)))
        t = np.arange(1, steps + 1) / steps
        for h in self.pick_many(x0 + t * (x1 - x0), y0 + t * (y1 - y0)):
            if h is None:
                st["spacing"].lift()
            elif st["spacing"].take(h[0]):
                self._dab(h)

    def end_stroke(self):
        st, self._stroke = self._stroke, None
        if st is None:
            return
        c = self.canvas
        if st["mode"] == "comb":
            pts = np.array(st["points"])
            if len(pts) >= 2 and np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() > 0:
                self._combing(pts)
            return
        c.end_stroke(st["recorder"])
        # a frequency stroke's re-evaluation: until it is stored the view shows what it showed
        evaluating = self._run_pending()
        self._changed(render=not evaluating or bool(c.changed))

    def _combing(self, pts):
        c, k = self.canvas, self.current

        def done(_):
            self._run_pending()
            self._changed()

        self.start_job(f"combing the direction of {c.layers[k].name}", lambda job: c.comb(pts, k), done)

    def undo(self):
        self._step(self.canvas.undo if self.canvas else None, "undo")

    def redo(self):
        self._step(self.canvas.redo if self.canvas else None, "redo")

    def _step(self, step, what):
        if step is None:
            return
        if self.busy():
            self.statusBar().showMessage(f"wait for the evaluation to finish to {what}")
            return
        if step() is None:
            self.statusBar().showMessage(f"nothing to {what}")
        self._run_pending()
        self._changed()

    def _start_proxy(self, canvas):
        """Make the coarse mesh drawn while the view moves (paint/proxy.py) on a worker (a second
        on a million faces); until it is there, the view moves with the mesh itself."""
        s, target, size, corners = canvas.surface, self.lod_target, canvas.size, canvas.uv_corners

        def work(job):
            points, tri, cluster = proxy.clustered(s.vertices, s.faces, target)
            return points, tri, proxy.Colours(cluster, s.faces, corners, size)

        def done(result):
            if self.canvas is canvas:  # not another mesh opened meanwhile
                self._add_proxy(*result)

        self.start_job(f"preparing the orbit view of {self.mesh_path.name}", work, done, reads_only=True)

    def _add_proxy(self, points, tri, colours):
        """The proxy's actor, hidden until a drag moves the view."""
        import pyvista as pv

        self._proxy_colours = colours
        mesh = pv.PolyData(points, np.c_[np.full(len(tri), 3), tri].ravel())
        mesh.point_data["rgb"] = colours.of(self.canvas.rgb)
        self._proxy = self.view.add_mesh(mesh, scalars="rgb", rgb=True, smooth_shading=True, name="proxy",
                                         show_scalar_bar=False, reset_camera=False, pickable=False, render=False)
        self._proxy.SetVisibility(False)
        self._proxy_version = self._tex_version

    def _orbit_proxy(self, on: bool):
        """Draw the proxy instead of the mesh (on) while a drag moves the view, its colours brought
        up to the texture first; off: the mesh again, rendered."""
        if self._proxy is None or on == self._proxy_shown:
            return
        if on and self._proxy_version != self._tex_version:
            shown = self._proxy.mapper.dataset  # the mapper's copy (with its normals)
            shown.point_data["rgb"][:] = self._proxy_colours.of(self.canvas.rgb)
            shown.GetPointData().GetArray("rgb").Modified()
            self._proxy_version = self._tex_version
        self.view.actors["mesh"].SetVisibility(not on)
        self._proxy.SetVisibility(on)
        self._proxy_shown = on
        if not on:
            self.draw()

    def _zoom(self, notches: float):
        """Move the camera towards its focal point (away for negative `notches`), 1.21 times closer
        a notch of the wheel (as VTK's trackball does), and render once."""
        cam = self.view.camera
        factor = 1.21 ** notches
        if cam.GetParallelProjection():
            cam.Zoom(factor)
        else:
            cam.Dolly(factor)
        self.view.renderer.ResetCameraClippingRange()
        self.draw()

    def _wheel_rested(self):
        if QtWidgets.QApplication.mouseButtons() == QtCore.Qt.NoButton:  # else a drag's release ends it
            self._orbit_proxy(False)

    def _changed(self, render=True):
        """Push the canvas's changed texels into the texture and re-render."""
        self.dirty = True
        self.dirty_since_preview = True
        pix = self.canvas.take_changed()
        if len(pix):
            self._tex_version += 1
            n = self.canvas.size
            y, x = np.divmod(pix, n)
            self._tex[(n - 1 - y) * n + x] = self.canvas.rgb.reshape(-1, 3)[pix]
            self.texture.GetInput().GetPointData().GetScalars().Modified()
            self.texture.GetInput().Modified()
        if render:
            self.draw()
        self._show_status()

    def draw(self):
        """Render the view now, once. (pyvistaqt's render() also schedules a Qt repaint, which
        renders a second time: twice the cost of a dab under software OpenGL.)"""
        self.view.ren_win.Render()
        self._last_render = time.perf_counter()

    # --- events --------------------------------------------------------------------------------

    def eventFilter(self, obj, event):
        try:
            return self._event(obj, event)
        except Exception:
            self.errors.append(traceback.format_exc())
            return False

    def _event(self, obj, event):
        kind = event.type()
        E = QtCore.QEvent
        if kind in (E.MouseButtonPress, E.MouseMove, E.MouseButtonRelease, E.Wheel, E.KeyPress):
            self.preview_label.hide()
            self._rest.start(1500)
        if kind == E.KeyPress:
            return self._key(event)
        if kind == E.Wheel:
            if self._proxy is not None:  # the proxy while the wheel turns
                self._orbit_proxy(True)
                self._wheel_rest.start()
            if event.angleDelta().y():
                self._zoom(event.angleDelta().y() / 120.0)
            return True
        if self.canvas is None or kind not in (E.MouseButtonPress, E.MouseMove, E.MouseButtonRelease):
            return False
        pos = event.position()
        if kind == E.MouseButtonRelease and self._proxy_shown:
            QtCore.QTimer.singleShot(0, self._guard(lambda: self._orbit_proxy(False)))  # after VTK's release
        if kind == E.MouseButtonPress:
            mods = event.modifiers() & (QtCore.Qt.AltModifier | QtCore.Qt.ShiftModifier | QtCore.Qt.ControlModifier)
            if event.button() == QtCore.Qt.LeftButton and not mods:
                hit = self.pick(pos.x(), pos.y())
                if hit is not None:
                    return self.begin_stroke(hit)
            # beside the mesh, with a modifier or another button: VTK orbits, pans or zooms
            self._orbit_proxy(True)
            return False
        if kind == E.MouseMove:
            if self._stroke is None and event.buttons() != QtCore.Qt.NoButton:
                return False  # VTK orbits, pans or zooms and renders once; no ring to move
            hit = self.pick(pos.x(), pos.y())
            self._move_ring(hit)
            if self._stroke is not None:
                if hit is not None:
                    self.continue_stroke(hit)
                    self._changed(render=False)
                self.draw()
                return True
            if time.perf_counter() - self._last_render > 0.03:  # the ring follows, at most 30 times a second
                self.draw()
            return False
        if kind == E.MouseButtonRelease and event.button() == QtCore.Qt.LeftButton and self._stroke is not None:
            self.end_stroke()
            return True
        return False

    def _key(self, event):
        key, text = event.key(), event.text()
        K = QtCore.Qt
        if event.modifiers() & (K.ControlModifier | K.AltModifier):
            return False  # menu shortcuts
        modes = {"1": "mask", "2": "erase", "3": "frequency", "4": "comb", "5": "isotropy"}
        if text in modes:
            self.set_brush(mode=modes[text])
        elif text in ("[", "]"):  # unrounded (a mesh may be 10^-4 units across), within the box's range
            box = self.brush_radius
            r = self.brush["radius"] * (1.25 if text == "]" else 1 / 1.25)
            self.set_brush(radius=min(max(r, box.minimum()), box.maximum()))
        elif text == "-":
            self.set_brush(strength=max(0.05, round(self.brush["strength"] - 0.1, 2)))
        elif text in ("=", "+"):
            self.set_brush(strength=min(1.0, round(self.brush["strength"] + 0.1, 2)))
        elif text in ("p", "P"):
            self.preview()
        elif text in ("c", "C"):
            self.compare()
        elif text in ("r", "R"):
            self.reset_camera()
        elif text == "?" or key == K.Key_F1:
            self.show_shortcuts()
        return True  # no key reaches VTK

    def _view_rests(self):
        """The view has not moved for a while: its preview, unless this camera has one already."""
        if not (self.actions["Preview when the view rests"].isChecked() and self.canvas is not None and
                self._stroke is None and not self.jobs):
            return
        if self._previewed == (self.camera_dict(), tuple(self.view.window_size)) and not self.dirty_since_preview:
            self.preview_label.show()
            return
        self.preview()

    # --- preview, compare, bake ---------------------------------------------------------------------

    def preview(self):
        """The filtered preview of the current camera, shown over the view until it moves."""
        if self.canvas is None:
            return
        from ..previews import preview

        ratio = self.view.devicePixelRatioF()
        w, h = self.view.width(), self.view.height()
        cam = raycast.Camera.from_plotter(self.view, int(w * ratio), int(h * ratio))
        c = self.canvas
        stack = c.layers_stack().for_field(c.field)
        domain = c.layers[self.current].domain if c.layers[self.current].domain != "uv" else "surface"
        threads = self.threads

        def work(job):
            return preview(c.surface, stack, cam, domain=domain, directions=c.field, cmap=c.colormap,
                           background=(0.227, 0.227, 0.227), threads=threads).image

        self._previewed = (self.camera_dict(), tuple(self.view.window_size))
        self.dirty_since_preview = False

        def done(image):
            rgb = np.ascontiguousarray((np.clip(image, 0, 1) * 255).astype(np.uint8))
            qimg = QtGui.QImage(rgb.data, rgb.shape[1], rgb.shape[0], 3 * rgb.shape[1], QtGui.QImage.Format_RGB888)
            pix = QtGui.QPixmap.fromImage(qimg.copy())
            pix.setDevicePixelRatio(ratio)
            self.preview_label.setPixmap(pix)
            self.preview_label.setGeometry(0, 0, w, h)
            self.preview_label.show()
            self.last_preview = rgb

        self.start_job("rendering the filtered preview", work, done, reads_only=True)

    def compare(self):
        """The visible layers in every domain (solid, surface, uv, triplanar) side by side, cameras
        linked: what `noisepaint compare` measures, on the painted stack."""
        if self.canvas is None:
            return
        c = self.canvas
        threads = self.threads

        def work(job):
            from .canvas import colours8

            out, labels = {}, {}
            for domain in DOMAINS:
                stack = c.layers_stack()
                stack = stack.for_field(c.field) if domain in FIELD_DOMAINS else stack
                labels[domain] = domain
                if domain not in IMPULSE_DOMAINS:  # painted frequency, isotropy: only at impulses in 3D
                    kept = tuple({k: f for k, f in own.items() if k not in ("frequency", "isotropy", "bandwidth")}
                                 for own in stack.fields)
                    if kept != stack.fields:
                        stack = Layers(stack.layers, stack.units, kept, stack.direction_field)
                        labels[domain] = f"{domain} (painted fields at impulses not taken)"
                v, s = stack.evaluate(c._samples(None), domain, return_variance=True, threads=threads)
                rgb = np.zeros((c.size * c.size, 3), np.uint8)
                rgb[c.texels.index] = colours8(v, s, c.colormap)
                dst, src = c._pad_from
                rgb[dst] = rgb[src]
                out[domain] = rgb.reshape(c.size, c.size, 3)
            return out, labels

        self.start_job("evaluating the layers in every domain", work, self._show_compare, reads_only=True)

    def _show_compare(self, result):
        import pyvista as pv
        from pyvistaqt import QtInteractor

        images, labels = result
        dialog = QtWidgets.QDialog(self)
        dialog.setWindowTitle(" | ".join(images))
        dialog.resize(1600, 520)
        box = QtWidgets.QVBoxLayout(dialog)
        view = QtInteractor(dialog, shape=(1, len(images)), auto_update=False)
        view.enable_terrain_style(mouse_wheel_zooms=True, shift_pans=True)  # the paint view's turntable
        box.addWidget(view)
        for col, (domain, image) in enumerate(images.items()):
            mesh = self._display
            view.subplot(0, col)
            view.add_text(labels[domain], font_size=10)
            actor = view.add_mesh(mesh, texture=pv.Texture(np.ascontiguousarray(image[::-1])), smooth_shading=True)
            culling.cull_when_hidden(view.renderer, actor, self.canvas.surface.back_faces)
            view.camera_position = self.view.camera_position
        view.link_views()
        self.compare_dialog, self.compare_view, self.compare_images = dialog, view, images
        dialog.show()

    def reset_camera(self, draw: bool = True):
        """Frame the mesh as previews do: from the front, above and to the right, its up axis up."""
        frame = getattr(self, "_frame", None)
        if frame is None:
            return
        self.view.camera_set = True  # else reading the camera resets it first, with a render
        cam = self.view.camera
        cam.position, cam.focal_point, cam.up = frame.position, frame.focal_point, frame.up
        cam.view_angle = frame.fov
        self.view.renderer.ResetCameraClippingRange()
        if draw:
            self.draw()

    def ask_bake(self):
        if self.canvas is None:
            return
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Bake textures", str(self.mesh_path.with_suffix(".exr")),
            "Noise data (*.exr);;Colour images (*.png *.tif *.tiff);;Textured mesh, with a PNG beside it (*.glb *.obj)")
        if not path:
            return
        size, ok = QtWidgets.QInputDialog.getInt(self, "Bake size", "texels per side", self.canvas.size, 16, 16384)
        if ok:
            self.bake(path, size)

    def bake(self, path, size: int | None = None):
        """Bake the painting to `path` on a worker — an EXR of the noise, a colour-mapped PNG or
        TIFF, or a GLB / OBJ wearing a colour PNG written beside it (NAME-color.png) — with a
        progress dialog and Cancel. Each file is written atomically."""
        from .. import meshio, texio
        from .bake import bake_canvas

        c = self.canvas
        size = size or c.size
        path = Path(path)
        ext = path.suffix.lower()
        if ext not in texio.DATA_EXTS + texio.COLOR_EXTS + meshio.MESH_EXTS or ext == ".tx":
            raise ValueError(f"{path.name}: bake to .exr (noise), .png / .tif (colour) or .glb / .obj (a mesh)")
        progress = QtWidgets.QProgressDialog(f"baking {path.name}", "Cancel", 0, len(c.layers) + 1, self)
        progress.setMinimumDuration(0)
        threads = self.threads

        # at the canvas's size the bake is its texels, taken now (painting may go on meanwhile)
        taken = bake_canvas(c) if size == c.size else None

        def work(job):
            def step(k, total):
                if job.cancelled.is_set():
                    raise _Cancelled()
                job.step = k
            result = taken or bake_canvas(c, size, threads=threads, progress=step)
            if job.cancelled.is_set():
                raise _Cancelled()
            if ext in texio.DATA_EXTS:
                texio.write_data(path, result, half=True)
            elif ext in texio.COLOR_EXTS:
                texio.write_color(path, result, c.colormap)
            else:
                colour = path.with_name(path.stem + "-color.png")
                texio.write_color(colour, result, c.colormap)
                meshio.write_mesh(path, c.surface, colour, None)
            return path

        def done(p):
            progress.close()
            self.statusBar().showMessage(f"baked {p}")
            self.last_bake = Path(p)

        def failed(message):
            progress.close()
            self._report(message)

        job = self.start_job(f"baking {Path(path).name}", work, done, failed, reads_only=True, writes=True)
        job.step = 0
        progress.canceled.connect(job.cancelled.set)
        timer = QtCore.QTimer(progress)
        timer.timeout.connect(lambda: progress.setValue(getattr(job, "step", 0)))
        timer.start(100)
        return job

    # --- saving --------------------------------------------------------------------------------

    def camera_dict(self):
        cam = self.view.camera
        return {"position": list(cam.position), "focal_point": list(cam.focal_point), "up": list(cam.up),
                "fov": float(cam.view_angle)}

    def save(self):
        """Ctrl+S: the session, written on a worker (see save_to)."""
        if self.canvas is None:
            return False
        if self.session_path is None:
            return self.save_as()
        return self.save_to(self.session_path, background=True)

    def save_as(self):
        if self.canvas is None:
            return False
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save session",
                                                        str(self.mesh_path.with_suffix(SF.SUFFIX)),
                                                        f"Sessions (*{SF.SUFFIX})")
        return self.save_to(path, background=True) if path else False

    def save_to(self, path, background: bool = False) -> bool:
        """Save the session to `path`: now, or with `background` a snapshot written on a worker
        (a large mesh's session takes seconds to compress) while painting goes on; the painting
        counts as saved if nothing changed meanwhile."""
        path = Path(path)
        if path.suffix != SF.SUFFIX:
            path = path.with_name(path.name + SF.SUFFIX)
        if self._running("save"):
            self.statusBar().showMessage("a save is under way")
            return False
        snapshot, count, canvas = SF.of_canvas(self.canvas, self.mesh_path, self.camera_dict()), \
            self._dirty_count(), self.canvas

        def done(_):
            if self.canvas is not canvas:  # another painting opened meanwhile: its state is its own
                return
            self.session_path = path
            self.dirty = self._dirty_count() != count
            self._finish_writes("autosave")  # one under way would land after the clean-up below
            for auto in (SF.autosave_path(path, self.mesh_path), SF.autosave_path(None, self.mesh_path)):
                auto.unlink(missing_ok=True)  # saved: neither the session's autosave nor an unsaved one is newer
            self.statusBar().showMessage(f"saved {path}")
            self.setWindowTitle(f"noisepaint — {self.mesh_path.name} ({path.name})")

        if not background:
            done(SF.save(snapshot, path))
            return True
        self.start_job(f"saving {path.name}", lambda job: SF.save(snapshot, path), done, reads_only=True,
                       writes=True, kind="save")
        return True

    def _finish_writes(self, kind: str | None = None, timeout: float = 120.0):
        """Wait for the jobs writing files (saves, autosaves, bakes) to end; those of `kind`
        alone (a save waits for an autosave, not for a bake's evaluation)."""
        for job in list(self.jobs):
            if job.writes and kind in (None, job.kind):
                job.thread.join(timeout=timeout)

    def _running(self, kind: str) -> bool:
        """Whether a job of `kind` runs."""
        return any(j.kind == kind for j in self.jobs)

    def autosave(self):
        """Save a copy beside the session (or in the cache folder) when something changed: a
        snapshot taken here, written on a worker (compressing a large mesh's session takes
        seconds, which would freeze the window every minute while it paints)."""
        if self.canvas is None or not self.dirty or self._stroke is not None or \
                self._running("autosave"):
            return
        count = self._dirty_count()
        if self._autosaved_at is not None and self._autosaved_at >= count:
            return
        snapshot = SF.of_canvas(self.canvas, self.mesh_path, self.camera_dict())  # copies: ms
        target, canvas = SF.autosave_path(self.session_path, self.mesh_path), self.canvas

        def done(_):
            if self.canvas is canvas:  # not another painting opened meanwhile
                self._autosaved_at = count

        self.start_job(f"autosaving {target.name}", lambda job: SF.save(snapshot, target), done,
                       failed=lambda message: self.statusBar().showMessage(f"autosave failed: {message}"),
                       reads_only=True, writes=True, kind="autosave")

    def _dirty_count(self):
        return len(self.canvas.history.undo_steps) + 1000 * len(self.canvas.history.redo_steps) + \
            hash(tuple((pl.layer, pl.domain, pl.visible, pl.name) for pl in self.canvas.layers)) % 997

    def _may_discard(self) -> bool:
        if self.canvas is None or not self.dirty:
            return True
        return self._ask("The painting has unsaved changes. Discard them?")

    def closeEvent(self, event):
        if not self._may_discard():
            event.ignore()
            return
        for job in self.jobs:
            job.cancelled.set()
        self._finish_writes()  # cancelled bakes stop before they write; a write under way ends
        if self.canvas is not None and self.dirty:  # discarded on purpose: no autosave offered next time
            SF.autosave_path(self.session_path, self.mesh_path).unlink(missing_ok=True)
        self._poll.stop()
        self._autosave.stop()
        self._rest.stop()
        self._wheel_rest.stop()
        self.view.close()
        event.accept()

    def show_shortcuts(self):
        text = "\n".join(f"{keys}:  {what}" for keys, what in SHORTCUTS)
        self.last_message = text
        if self.dialogs:
            QtWidgets.QMessageBox.information(self, "noisepaint shortcuts", text)
        else:
            self.statusBar().showMessage(text.splitlines()[0])


class _Cancelled(Exception):
    pass


# what a user's input or machine can cause: a message, not a bug report
_EXPECTED = (ValueError, OSError, NotEnoughMemory)


def run(mesh_path=None, session_path=None, size: int = 1024, threads=None, atlas: bool = False,
        session_size: int | None = None) -> int:
    """Open the window and run until it closes (``noisepaint paint``); `session_size`: open the
    session at that size (its painted fields resampled) instead of its own."""
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    window = PaintWindow(mesh_path, session_path, size, threads, atlas=atlas, session_size=session_size)
    window.show()
    return app.exec()
