"""Drives the real paint window (run under Xvfb by test_paint_window.py) with Qt's injected mouse
and key events, and prints what it found as JSON on its last line. Not a test module itself.

    python paint_window.py FOLDER     # FOLDER: where the mesh and the sessions are written
"""
import json
import sys
import threading
import time
from pathlib import Path

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets
from PySide6.QtTest import QTest

sys.path.insert(0, str(Path(__file__).parent))
from paint_meshes import coarse_sphere, two_sheets, write_obj  # noqa: E402

from noisepaint import raycast  # noqa: E402
from noisepaint.paint import session as SF  # noqa: E402
from noisepaint.paint.window import PaintWindow  # noqa: E402

folder = Path(sys.argv[1])
out = {}
app = QtWidgets.QApplication([])
mesh = write_obj(two_sheets(), folder / "sheets.obj")
w = PaintWindow(mesh, size=128, threads=2)
w.dialogs = False  # no message boxes: the driver reads last_message
w.resize(900, 700)
w.show()
w.activateWindow()
w.wait()
view = w.view
c = w.canvas
out["opened"] = c is not None
# a job's result is taken as soon as the job ends (a queued signal), not at the next poll: with
# the poll stopped it is taken all the same
w._poll.stop()
taken = []
probe = w.start_job("probe", lambda job: time.sleep(0.05) or 7, taken.append, reads_only=True)
probe.thread.join()
t0 = time.perf_counter()
while not taken and time.perf_counter() - t0 < 1.0:
    app.processEvents(QtCore.QEventLoop.AllEvents, 5)
out["job_result"] = taken
w._poll.start(30)
cam = view.camera
cam.position, cam.focal_point, cam.up = (0.5, 0.5, 2.5), (0.5, 0.5, 0.0), (0.0, 1.0, 0.0)
view.render()
app.processEvents()


def widget_point(p):
    """Where world point p shows in the view (widget pixels)."""
    camera = raycast.Camera.from_plotter(view)
    f, r, u, s = camera.basis()
    d = np.asarray(p, float) - np.array(camera.position)
    ratio = view.devicePixelRatioF()
    x = camera.width / 2 + (d @ r) / (d @ f) / s
    y = camera.height / 2 - (d @ u) / (d @ f) / s
    return QtCore.QPoint(int(round(x / ratio)), int(round(y / ratio)))


def drag(points, button=QtCore.Qt.LeftButton):
    QTest.mousePress(view, button, QtCore.Qt.NoModifier, widget_point(points[0]))
    for p in points[1:]:
        QTest.mouseMove(view, widget_point(p))
        app.processEvents()
    QTest.mouseRelease(view, button, QtCore.Qt.NoModifier, widget_point(points[-1]))
    app.processEvents()
    w.wait()


def key(text, modifiers=QtCore.Qt.NoModifier, target=None):
    QTest.keyClick(target or view, text, modifiers)
    app.processEvents()


def shot():
    return np.asarray(view.screenshot(return_img=True), np.float64)


# --- an erase stroke across the top sheet --------------------------------------------------------
key("2")
out["brush_after_key"] = w.brush["mode"]
w.brush_radius.setValue(0.12)
w.brush_strength.setValue(1.0)
out["status"] = w.statusBar().currentMessage()
before_rgb = c.rgb.copy()
before_shot = shot()
path = [(x, 0.5, 0.0) for x in np.linspace(0.3, 0.7, 9)]
drag(path)
mask = c.image(0, "mask")
out["mask_painted"] = mask is not None
changed = np.flatnonzero(mask.ravel() < 0.999) if mask is not None else np.empty(0, int)
rows = c.row_of_pixel[changed]
pos = c.texels.samples.positions[rows[rows >= 0]]
seg = np.array([0.3, 0.5, 0.0]), np.array([0.7, 0.5, 0.0])
t = np.clip((pos - seg[0]) @ (seg[1] - seg[0]) / np.sum((seg[1] - seg[0]) ** 2), 0, 1)
dist = np.linalg.norm(pos - (seg[0] + t[:, None] * (seg[1] - seg[0])), axis=1)
out["painted_texels"] = int(len(pos))
out["painted_lowest_z"] = float(pos[:, 2].min()) if len(pos) else None
out["painted_farthest"] = float(dist.max()) if len(pos) else None
after_rgb = c.rgb.copy()
after_shot = shot()
centre = widget_point((0.5, 0.5, 0.0))
box = (slice(centre.y() - 15, centre.y() + 15), slice(centre.x() - 15, centre.x() + 15))
out["shot_change_at_stroke"] = float(np.abs(after_shot[box] - before_shot[box]).mean())
far = widget_point((0.5, 0.9, 0.0))
box = (slice(far.y() - 10, far.y() + 10), slice(far.x() - 10, far.x() + 10))
out["shot_change_away"] = float(np.abs(after_shot[box] - before_shot[box]).mean())

# --- undo and redo from the keyboard (the Edit menu's shortcuts) ----------------------------------------
key("Z", QtCore.Qt.ControlModifier, w)
out["undo_exact"] = bool(np.array_equal(c.rgb, before_rgb)) and c.image(0, "mask") is None
key("Z", QtCore.Qt.ControlModifier | QtCore.Qt.ShiftModifier, w)
out["redo_exact"] = bool(np.array_equal(c.rgb, after_rgb))

# --- panel edits ----------------------------------------------------------------------------------
noise_before = c.noise[0].copy()
w.layer_list.setCurrentRow(0)
w.controls["frequency"].setValue(round(c.layers[0].layer.frequency * 1.5, 3))
w.wait()
out["frequency_set"] = abs(c.layers[0].layer.frequency - w.controls["frequency"].value()) < 1e-9
out["noise_changed"] = float(np.abs(c.noise[0] - noise_before).max())
n_layers = len(c.layers)
w.layer_buttons["Add"].click()
out["layer_added"] = len(c.layers) == n_layers + 1 and w.layer_list.count() == n_layers + 1
w.layer_buttons["Remove"].click()
out["layer_removed"] = len(c.layers) == n_layers
item = w.layer_list.item(1)
item.setText("renamed")
item.setCheckState(QtCore.Qt.Unchecked)
app.processEvents()
out["renamed_hidden"] = c.layers[1].name == "renamed" and not c.layers[1].visible
item.setCheckState(QtCore.Qt.Checked)
app.processEvents()

# --- combing -------------------------------------------------------------------------------------
w.controls["isotropy"].setValue(0.0)
w.wait()
key("4")
drag([(x, 0.3, 0.0) for x in np.linspace(0.15, 0.85, 8)])
w.wait()
top = c.texels.samples.positions[:, 2] > -0.01
out["combs"] = len(c.combs_of(w.current))
out["combs_elsewhere"] = sum(len(c.combs_of(j)) for j in range(len(c.layers)) if j != w.current)
out["comb_alignment"] = float(np.median(np.abs(c.layer_directions(w.current)[top] @ np.array([1.0, 0.0, 0.0]))))

# --- an isotropy stroke on the now aligned layer: its kernels spread where it passed ---------------------
key("5")
out["isotropy_brush"] = w.brush["mode"]
w.brush_isotropy.setValue(1.0)
out["isotropy_status"] = w.statusBar().currentMessage()
k = w.current  # the layer combing made aligned
out["isotropy_layer_aligned"] = c.layers[k].layer.isotropy == 0.0
noise_before = c.noise[k].copy()
drag([(x, 0.7, 0.0) for x in np.linspace(0.35, 0.65, 5)])
w.wait()
iso = c.image(k, "isotropy")
out["isotropy_painted"] = iso is not None
if iso is not None:
    at = iso.ravel()[c.texels.index]
    pos = c.texels.samples.positions
    near = np.linalg.norm(pos - np.array([0.5, 0.7, 0.0]), axis=1) < 0.05
    far = (np.abs(pos[:, 1] - 0.7) > 0.12 + c._reach(k)) & top
    out["isotropy_near"] = float(at[near].min()) if near.any() else None
    out["isotropy_far"] = float(np.abs(at[far]).max()) if far.any() else None
    moved = np.abs(c.noise[k] - noise_before)
    out["isotropy_noise_near"] = float(moved[near].mean()) if near.any() else None
    out["isotropy_noise_far"] = float(moved[far].max()) if far.any() else None
    fresh, _ = c.evaluate_layer(k)
    out["isotropy_cache_exact"] = float(np.abs(fresh - c.noise[k]).max())

# --- saving: first to a file, then Ctrl+S -----------------------------------------------------------------
session = folder / "painting.noisepaint"
w.save_to(session)
key("1")
drag([(0.5, y, 0.0) for y in np.linspace(0.3, 0.7, 5)])
out["dirty_after_stroke"] = w.dirty
started = []
start_job = w.start_job
w.start_job = lambda label, *a, **k: started.append(label) or start_job(label, *a, **k)
key("S", QtCore.Qt.ControlModifier, w)
w.wait()
w.start_job = start_job
out["saved_on_a_worker"] = any(label.startswith("saving") for label in started)
# a save waits for an autosave under way, not for a bake's evaluation (a job that writes a file too)
gate = threading.Event()
slow = w.start_job("baking slow.exr", lambda job: gate.wait(30), lambda _: None, reads_only=True, writes=True)
w.save_to(session)
out["save_waits_not_for_bakes"] = slow.thread.is_alive()
gate.set()
w.wait()
out["clean_after_save"] = not w.dirty
saved = SF.load(session)
same = saved.images.keys() == {(k, n) for k in range(len(c.layers)) for n in ("mask", "frequency", "isotropy")
                                if c.image(k, n) is not None}
same = same and all(np.array_equal(saved.images[key_], c.image(*key_)) for key_ in saved.images)
out["saved_equals_canvas"] = bool(same)
out["saved_layers"] = [pl.name for pl in saved.layers] == [pl.name for pl in c.layers]

# --- opening a corrupt session is refused; the painting stays -------------------------------------
bad = folder / "bad.noisepaint"
bad.write_bytes(session.read_bytes()[:500])
w._call(w.open_session, bad)
out["corrupt_message"] = w.last_message
out["canvas_kept"] = w.canvas is c

# --- the reopened session is the same painting ------------------------------------------------------
w2 = PaintWindow(session_path=session, size=128, threads=2)
w2.dialogs = False
w2.show()
w2.wait()
out["reopened_equal"] = w2.canvas is not None and bool(np.array_equal(w2.canvas.rgb, c.rgb))
w2.close()

# --- a stroke over a coarse sphere: every dab on the surface the cursor passed over ----------------------
w3 = PaintWindow(write_obj(coarse_sphere(), folder / "coarse.obj"), size=128, threads=2)
w3.dialogs = False
w3.resize(700, 600)
w3.show()
w3.wait()
c3 = w3.canvas
W, H = w3.view.width(), w3.view.height()
w3.set_brush(mode="erase", radius=0.3, strength=1.0)
QTest.mousePress(w3.view, QtCore.Qt.LeftButton, QtCore.Qt.NoModifier, QtCore.QPoint(int(0.25 * W), H // 2))
for x in np.linspace(0.25 * W, 0.75 * W, 4)[1:]:  # big jumps: chords between them cut through the sphere
    QTest.mouseMove(w3.view, QtCore.QPoint(int(x), H // 2))
    app.processEvents()
QTest.mouseRelease(w3.view, QtCore.Qt.LeftButton, QtCore.Qt.NoModifier, QtCore.QPoint(int(0.75 * W), H // 2))
w3.wait()
m3 = c3.image(0, "mask")
rows3 = c3.row_of_pixel[np.flatnonzero(m3.ravel() < 0.999)] if m3 is not None else np.empty(0, int)
rows3 = rows3[rows3 >= 0]
faces3 = np.unique(c3.texels.samples.face[rows3])
eye = np.array(w3.view.camera.position)
centroids = c3.surface.vertices[c3.surface.faces[faces3]].mean(axis=1)
out["coarse_painted_faces"] = int(len(faces3))
out["coarse_faces_facing_away"] = int((np.einsum("ij,ij->i", centroids - eye, c3.surface.face_normals[faces3]) > 0).sum())
w3.dirty = False
w3.close()

# --- autosave: an unsaved painting saved every 0.3 s, offered again after a crash ----------------------
w4 = PaintWindow(None, size=128, threads=2, autosave_seconds=0.3)
w4.dialogs = False
w4.show()
w4.open_mesh(mesh)
w4.wait()
view = w4.view  # widget_point and drag work on this window's view now
w4.view.camera.position, w4.view.camera.focal_point, w4.view.camera.up = (0.5, 0.5, 2.5), (0.5, 0.5, 0), (0, 1, 0)
w4.draw()
w4.set_brush(mode="erase", radius=0.1)
started4 = []
start_job4 = w4.start_job
w4.start_job = lambda label, *a, **k: started4.append(label) or start_job4(label, *a, **k)
drag([(0.2, 0.2, 0.0), (0.4, 0.3, 0.0)])
end = time.monotonic() + 10
auto = SF.autosave_path(None, mesh)
while not auto.exists() and time.monotonic() < end:
    app.processEvents()
    time.sleep(0.05)
w4.wait()
out["autosaved"] = auto.exists() and (0, "mask") in SF.load(auto).images
out["autosaved_on_a_worker"] = any(label.startswith("autosaving") for label in started4)
crashed = auto.read_bytes()
w4.answer = True
w4.close()  # discarding on purpose removes the autosave
out["autosave_removed_on_discard"] = not auto.exists()
auto.write_bytes(crashed)  # as if the window had crashed instead
w5 = PaintWindow(None, size=128, threads=2)
w5.dialogs = False
w5.answer = True
w5.show()
w5.open_mesh(mesh)
w5.wait()
out["autosave_offered"] = "was autosaved" in w5.last_message
out["autosave_restored"] = w5.canvas is not None and w5.canvas.image(0, "mask") is not None and w5.dirty
# a broken mesh opened from the menu (loaded on a worker): refused with its reason, the painting kept
broken = folder / "broken.obj"
broken.write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
canvas5 = w5.canvas
w5.open_mesh(broken)
w5.wait()
out["broken_mesh"] = [w5.last_message, w5.canvas is canvas5]
# uvs over two UDIM tiles cannot hold a painting: the window offers a fresh atlas, and keeps the
# painting when refused
sheets5 = two_sheets()
tiled = sheets5.uvs + np.where(np.arange(len(sheets5.uvs)) >= len(sheets5.uvs) // 2, 1.0, 0.0)[:, None] * [1, 0]
from noisepaint.surface import Surface  # noqa: E402

udim = write_obj(Surface(sheets5.vertices, sheets5.faces, tiled, sheets5.uv_faces, name="udim"), folder / "udim.obj")
w5.answer = False
w5.open_mesh(udim)
w5.wait()
out["udim_refused"] = ["UDIM tiles [1001, 1002]" in w5.last_message and "fresh atlas instead" in w5.last_message,
                       w5.canvas is canvas5]
w5.answer = True
w5.open_mesh(udim)
w5.wait()
from noisepaint.udim import tiles as udim_tiles  # noqa: E402

out["udim_on_a_fresh_atlas"] = [w5.canvas is not canvas5, w5.canvas.surface.atlas_info is not None,
                                udim_tiles(w5.canvas.surface) == [1001]]
w5.dirty = False
w5.close()
view = w.view

# --- a large mesh orbits as a coarse proxy (the torus, its 20k faces over a lowered threshold) ----------
from noisepaint.data import bundled_mesh  # noqa: E402

w6 = PaintWindow(None, size=128, threads=2)
w6.dialogs = False
w6.lod_faces, w6.lod_target = 10_000, 4_000
w6.resize(900, 700)
w6.show()
w6.open_mesh(bundled_mesh("torus"))
w6.wait()
app.processEvents()
v6 = w6.view
proxy = w6._proxy
out["proxy_faces"] = [int(proxy.mapper.dataset.n_cells) if proxy is not None else 0, len(w6.canvas.surface.faces)]
# the view shades with the surface's normals: the copies of a vertex split along a uv seam show
# one normal (normals the renderer computed on the split mesh would give each side its own)
shown = v6.actors["mesh"].mapper.dataset
points, normals = np.asarray(shown.points), np.asarray(shown.point_data.active_normals)
_, where = np.unique(np.round(points, 9), axis=0, return_inverse=True)
where = where.ravel()
mean = np.zeros((where.max() + 1, 3))
np.add.at(mean, where, normals)
mean /= np.linalg.norm(mean, axis=1, keepdims=True)
cos = np.einsum("ij,ij->i", normals / np.linalg.norm(normals, axis=1, keepdims=True), mean[where])
out["seam_points"] = [len(points), int(where.max() + 1)]
out["seam_normal_spread"] = float(np.degrees(np.arccos(np.clip(cos.min(), -1.0, 1.0))))

# where no back face can show (the closed torus from outside) the view culls them, and the picture
# is the one drawn whole; the first window's two sheets (flat: their lids close no volume) never cull
from noisepaint.paint import culling  # noqa: E402


def culled_both_ways(window, views):
    """For each (position, up) around the mesh: whether the view decided to cull, and the mean
    pixel difference between its picture culled and drawn whole."""
    v = window.view
    mesh_prop = v.actors["mesh"].GetProperty()
    backs = window.canvas.surface.back_faces
    saved = v.camera_position
    decided, diffs = [], []
    v.renderer.RemoveObserver(window._cull_tag)  # forced both ways here
    for position, up in views:
        v.camera_position = [tuple(position), tuple(window.canvas.surface.centre), tuple(up)]
        v.renderer.ResetCameraClippingRange()
        decided.append(bool(culling.decide(v.renderer, backs)))
        frames = []
        for cull in (True, False):
            mesh_prop.SetBackfaceCulling(cull)
            window.draw()
            frames.append(np.asarray(v.screenshot(return_img=True), np.float64))
        diffs.append(float(np.abs(frames[0] - frames[1]).max(axis=2).mean()))
    window._cull_tag = culling.cull_when_hidden(v.renderer, v.actors["mesh"], backs)
    v.camera_position = saved
    return decided, diffs


t6 = w6.canvas.surface
around = [(t6.centre + 1.6 * t6.diagonal * np.asarray(d) / np.linalg.norm(d), up)
          for d, up in (((0, -1, 0.3), (0, 0, 1)), ((1, 0.6, 0.8), (0, 0, 1)), ((0.3, 0.2, -1), (0, 1, 0)))]
out["culling"] = [culled_both_ways(w6, around), bool(w.view.actors["mesh"].GetProperty().GetBackfaceCulling())]


def shot6():
    w6.draw()  # what the view shows now (a screenshot reads the last frame)
    return np.asarray(v6.screenshot(return_img=True), np.float64)


def orbit_press():
    QTest.mousePress(v6, QtCore.Qt.LeftButton, QtCore.Qt.NoModifier, QtCore.QPoint(3, 3))  # beside the mesh
    app.processEvents()


def orbit_release():
    QTest.mouseRelease(v6, QtCore.Qt.LeftButton, QtCore.Qt.NoModifier, QtCore.QPoint(3, 3))
    app.processEvents()
    app.processEvents()


full_shot = shot6()
orbit_press()
out["proxy_while_orbiting"] = [bool(proxy.GetVisibility()), bool(v6.actors["mesh"].GetVisibility())]
proxy_shot = shot6()
orbit_release()
out["mesh_after_orbit"] = [bool(proxy.GetVisibility()), bool(v6.actors["mesh"].GetVisibility())]
# a wheel zoom: the proxy while the wheel turns, the mesh once it rests
centre6 = QtCore.QPointF(v6.width() / 2, v6.height() / 2)
distance = v6.camera.distance
wheel = QtGui.QWheelEvent(centre6, v6.mapToGlobal(centre6), QtCore.QPoint(0, 0), QtCore.QPoint(0, 120),
                          QtCore.Qt.NoButton, QtCore.Qt.NoModifier, QtCore.Qt.NoScrollPhase, False)
QtWidgets.QApplication.sendEvent(v6, wheel)
app.processEvents()
out["proxy_while_wheeling"] = [bool(proxy.GetVisibility()), bool(v6.actors["mesh"].GetVisibility()),
                               v6.camera.distance < distance]
end = time.monotonic() + 5
while proxy.GetVisibility() and time.monotonic() < end:
    app.processEvents(QtCore.QEventLoop.AllEvents, 20)
out["mesh_after_wheel"] = [bool(proxy.GetVisibility()), bool(v6.actors["mesh"].GetVisibility())]
# the orbit is a turntable: a sideways drag beside the mesh turns the camera about the view's up
# (the mesh's up axis), its height over the focal point kept; the view never rolls
cam6 = v6.camera
up0 = np.array(cam6.up)
rel0 = np.array(cam6.position) - np.array(cam6.focal_point)


def drag_event(kind, x, y, buttons):
    pos = QtCore.QPointF(x, y)
    button = QtCore.Qt.NoButton if kind == QtCore.QEvent.MouseMove else QtCore.Qt.LeftButton
    QtWidgets.QApplication.sendEvent(v6, QtGui.QMouseEvent(kind, pos, v6.mapToGlobal(pos), button, buttons,
                                                          QtCore.Qt.NoModifier))
    app.processEvents()


drag_event(QtCore.QEvent.MouseButtonPress, 3, 3, QtCore.Qt.LeftButton)  # beside the mesh
for k in range(1, 21):
    drag_event(QtCore.QEvent.MouseMove, 3 + 10 * k, 3, QtCore.Qt.LeftButton)
drag_event(QtCore.QEvent.MouseButtonRelease, 203, 3, QtCore.Qt.NoButton)
rel1 = np.array(cam6.position) - np.array(cam6.focal_point)
flat0, flat1 = rel0 - (rel0 @ up0) * up0, rel1 - (rel1 @ up0) * up0
out["turntable"] = [float(np.degrees(np.arccos(np.clip(np.array(cam6.up) @ up0, -1, 1)))),
                    float(abs(rel1 @ up0 - rel0 @ up0) / np.linalg.norm(rel0)),
                    float(np.degrees(np.arccos(np.clip(flat0 @ flat1 / np.linalg.norm(flat0) / np.linalg.norm(flat1),
                                                       -1, 1))))]
# the same camera: the proxy covers the mesh's pixels, in the texture's colours on average
background = np.abs(full_shot - full_shot[0, 0]).sum(axis=2) > 0
covered = np.abs(proxy_shot - proxy_shot[0, 0]).sum(axis=2) > 0
both = background & covered
out["proxy_overlap"] = float(both.sum() / max((background | covered).sum(), 1))
out["proxy_mean_colour_diff"] = float(np.abs(full_shot[both].mean(axis=0) - proxy_shot[both].mean(axis=0)).max())
# and where: 12-pixel blocks inside the mesh, their mean brightness in both (the proxy blurs detail)
b = 12
hb, wb = full_shot.shape[0] // b, full_shot.shape[1] // b


def blocks(img):
    return img[:hb * b, :wb * b].mean(axis=2).reshape(hb, b, wb, b).mean(axis=(1, 3))


inside = both[:hb * b, :wb * b].reshape(hb, b, wb, b).all(axis=(1, 3))
out["proxy_blocks"] = int(inside.sum())
out["proxy_block_correlation"] = float(np.corrcoef(blocks(full_shot)[inside], blocks(proxy_shot)[inside])[0, 1])
# a stroke changes the texture; the next orbit shows the proxy in its new colours
w6.set_brush(mode="erase", radius=0.3 * w6.canvas.surface.diagonal, strength=1.0)
hit = w6.pick(v6.width() / 2, v6.height() / 2) or next(h for h in (w6.pick(x, v6.height() / 2)
                                                          for x in range(0, v6.width(), 8)) if h is not None)
w6.begin_stroke(hit)
w6.end_stroke()
w6.wait()
orbit_press()
shown = np.asarray(proxy.mapper.dataset.point_data["rgb"])
out["proxy_colours_follow"] = bool(np.array_equal(shown, w6._proxy_colours.of(w6.canvas.rgb)))
orbit_release()
# the vase, open at its ends: from beside it no hole shows and it is culled; looking into its mouth
# the inside (the back of its faces) shows, and it is drawn whole
w6.dirty = False
w6.open_mesh(bundled_mesh("vase"))
w6.wait()
app.processEvents()
vase = w6.canvas.surface
out["vase_culling"] = culled_both_ways(w6, [(vase.centre + [3.0, 0.2, 2.0], (0, 1, 0)),
                                            (vase.centre + [0.3, 4.0, 0.2], (0, 0, 1))])
w6.dirty = False
w6.close()
app.processEvents()

# --- the sheets 10^7 from the origin (map coordinates): the view shows them, a click picks them ----------
sheets = two_sheets()
offset = np.array([7.1e6, 9.8e6, 0.0])

w7 = PaintWindow(write_obj(Surface(sheets.vertices + offset, sheets.faces, sheets.uvs, sheets.uv_faces, name="far"),
                           folder / "far.obj"), size=128, threads=2)
w7.dialogs = False
w7.resize(900, 700)
w7.show()
w7.wait()
app.processEvents()
w7.draw()
far_shot = np.asarray(w7.view.screenshot(return_img=True), np.float64)
out["far_mesh_pixels"] = float((np.abs(far_shot - far_shot[0, 0]).sum(axis=2) > 0).mean())
hit = w7.pick(w7.view.width() / 2, w7.view.height() / 2)
out["far_pick"] = None if hit is None else (hit[0] - offset).tolist()
w7.close()
app.processEvents()

# --- the sheets in another unit, 10^-4 and 10^5 times as large: the panel shows and steps the layer's
# frequency and the brush's radius at the mesh's scale, and the default brush paints its 4 % of the diagonal
w8 = PaintWindow(None, size=128, threads=2)
w8.dialogs = False
w8.resize(900, 700)
w8.show()
view = w8.view
out["scaled"] = {}
for scale in (1e-4, 1e5):
    w8.open_mesh(write_obj(Surface(sheets.vertices * scale, sheets.faces, sheets.uvs, sheets.uv_faces, name="scaled"),
                           folder / f"scaled{scale:g}.obj"))
    w8.wait()
    c8, box, ring = w8.canvas, w8.controls["frequency"], w8.brush_radius
    w8.layer_list.setCurrentRow(0)
    got = {"frequency": box.value() / c8.layers[0].layer.frequency,
           "frequency_text": float(box.text()) / c8.layers[0].layer.frequency,
           "radius": ring.value() / (0.04 * c8.surface.diagonal), "brush": w8.brush["radius"] / ring.value()}
    before = c8.layers[0].layer.frequency
    box.stepBy(1)
    w8.wait()
    got["frequency_step"] = c8.layers[0].layer.frequency / before
    w8.set_brush(mode="erase", strength=1.0)
    drag([(0.45 * scale, 0.5 * scale, 0.0), (0.55 * scale, 0.5 * scale, 0.0)])
    m8 = c8.image(0, "mask")
    rows8 = c8.row_of_pixel[np.flatnonzero(m8.ravel() < 0.999)] if m8 is not None else np.empty(0, int)
    pos8 = c8.texels.samples.positions[rows8[rows8 >= 0]] / scale
    got["painted"] = int(len(pos8))
    got["painted_reach"] = float(np.abs(pos8[:, 1] - 0.5).max() / (0.04 * c8.surface.diagonal / scale)) \
        if len(pos8) else None
    radius8 = w8.brush["radius"]
    for text in "[[[[[]]]]]":  # five steps down, five up: back where it was, never rounded to 0
        key(text)
    got["radius_keys"] = w8.brush["radius"] / radius8
    out["scaled"][f"{scale:g}"] = got
    w8.dirty = False
w8.close()
app.processEvents()
view = w.view

# --- shortcuts, preview, quitting with unsaved work ------------------------------------------------------
key("?")
out["shortcuts_listed"] = "Ctrl+Z" in w.last_message and "F1" in w.last_message
key("p")
w.wait()
out["preview_shown"] = w.preview_label.isVisible() and getattr(w, "last_preview", None) is not None
key("c")
w.wait()
app.processEvents()
images = getattr(w, "compare_images", {})
out["compare_domains"] = list(images)
# each domain's texture differs from the others where the mesh has texels, and the cameras are
# linked: turning one view turns the rest
inside = c.texels.index
flat = {d: im.reshape(-1, 3)[inside].astype(int) for d, im in images.items()}
out["compare_distinct"] = all(np.abs(flat[a] - flat[b]).mean() > 5 for a in flat for b in flat if a < b)
if images:
    cv = w.compare_view
    before = np.array(cv.renderers[-1].camera.position)
    cv.renderers[0].camera.Azimuth(30.0)  # turn the first view
    first, last = np.array(cv.renderers[0].camera.position), np.array(cv.renderers[-1].camera.position)
    out["compare_linked"] = bool(np.allclose(first, last) and not np.allclose(before, last))
    w.compare_dialog.close()
# --- a layer's noise family: perlin moves to the solid domain, keeps only frequency and seed, and
# refuses the frequency brush; phasor takes its profile ---------------------------------------------------
w.layer_list.setCurrentRow(0)
noise_before = c.noise[0].copy()
w.controls["family"].setCurrentText("perlin")
w.wait()
out["family_set"] = (c.layers[0].layer.family == "perlin" and c.layers[0].domain == "solid"
                     and w.controls["domain"].currentText() == "solid")
out["family_controls"] = (not w.controls["bandwidth"].isEnabled() and w.controls["frequency"].isEnabled()
                          and not w.controls["profile"].isEnabled() and not w.controls["lacunarity"].isEnabled())
out["family_noise_changed"] = float(np.abs(c.noise[0] - noise_before).max())
key("3")
drag([(0.4, 0.5, 0.0), (0.6, 0.5, 0.0)])
out["family_frequency_refused"] = "acts on Gabor kernels" in w.last_message and c.image(0, "frequency") is None
w.controls["family"].setCurrentText("phasor")
w.controls["profile"].setCurrentText("square")
w.wait()
# a square wave faded by the filter: |value| is the fade, sqrt of the surviving variance
out["phasor_square_error"] = float(np.nanmax(np.abs(np.abs(c.noise[0]) - np.sqrt(c.var[0]))))
out["phasor_var_max"] = float(c.var[0].max())
out["phasor_square_signs"] = sorted(set(np.sign(c.noise[0][c.var[0] > 0.5 * c.var[0].max()]).tolist()))
out["phasor_controls"] = w.controls["profile"].isEnabled() and w.controls["bandwidth"].isEnabled()
# three octaves of it, then a frequency stroke: phasor kernels take a painted frequency
before = c.noise[0].copy()
w.controls["octaves"].setValue(3)
w.wait()
out["octaves_set"] = c.layers[0].layer.octaves == 3
out["octaves_noise_changed"] = float(np.nanmax(np.abs(c.noise[0] - before)))
out["fractal_controls"] = w.controls["lacunarity"].isEnabled() and w.controls["gain"].isEnabled()
# a coarser step between octaves and a heavier finest one: the layer takes them, re-evaluated
before = c.noise[0].copy()
w.controls["lacunarity"].setValue(3.0)
w.wait()
w.controls["gain"].setValue(0.8)
w.wait()
out["fractal_set"] = (c.layers[0].layer.lacunarity, c.layers[0].layer.gain)
out["fractal_noise_changed"] = float(np.nanmax(np.abs(c.noise[0] - before)))
fresh = c.evaluate_layer(0)[0]
out["fractal_cache_exact"] = float(np.nanmax(np.abs(c.noise[0] - fresh)))
key("3")
drag([(0.4, 0.5, 0.0), (0.6, 0.5, 0.0)])
w.wait()
out["phasor_frequency_painted"] = c.image(0, "frequency") is not None and float(c.image(0, "frequency").max()) > 1.0
key("1")
drag([(0.4, 0.6, 0.0), (0.6, 0.6, 0.0)])
w.answer = False
w.close()
app.processEvents()
out["kept_open_when_refused"] = w.isVisible()
w.answer = True
w.close()
app.processEvents()
out["closed"] = not w.isVisible()
out["errors"] = w.errors + w2.errors + w3.errors + w4.errors + w5.errors + w6.errors + w7.errors + w8.errors
print(json.dumps(out))
