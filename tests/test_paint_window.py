"""The paint window, driven as a user drives it.

* Injected Qt events (paint_window.py, a driver run under Xvfb): a drag paints where it went and
  nowhere else, keys choose brushes, Ctrl+Z / Ctrl+Shift+Z undo and redo exactly, panel edits
  re-evaluate, combing turns the field, Ctrl+S saves what the canvas holds, a corrupt session is
  refused, quitting with unsaved work asks. Exceptions in callbacks fail the test.
* A smoke test with real X events from xdotool on `noisepaint paint --session`: a drag, Ctrl+S,
  a screenshot of the screen, Ctrl+Q.
Skipped where Xvfb or xdotool are missing (.ci/run installs them).
"""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from xserver import HAVE_X, xvfb

pytestmark = pytest.mark.skipif(not HAVE_X, reason="needs Xvfb and xdotool (apt-get install xvfb xdotool)")
HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def display():
    with xvfb() as name:
        yield name


def test_the_window_paints_undoes_saves_and_refuses(display, tmp_path):
    env = dict(os.environ, DISPLAY=display, NOISEPAINT_CACHE=str(tmp_path / "cache"))  # autosaves land there
    run = subprocess.run([sys.executable, str(HERE / "paint_window.py"), str(tmp_path)], env=env,
                         capture_output=True, text=True, timeout=420)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "Traceback" not in run.stderr, run.stderr[-3000:]  # a Qt slot that raised outside the guards
    r = json.loads(run.stdout.strip().splitlines()[-1])
    assert r["errors"] == [], "\n".join(r["errors"])
    assert r["opened"] and r["brush_after_key"] == "erase" and "erase brush paints" in r["status"]
    # with the poll stopped, only the job's queued signal can hand its result over
    assert r["job_result"] == [7], "a job ended but its result was not taken with the poll stopped"
    # the drag painted along its path, within the radius (0.12) plus the falloff's rim, on the top
    # sheet only (the lower one, 0.1 below, is a separate part the ball reaches)
    assert r["mask_painted"] and r["painted_texels"] > 300
    assert r["painted_lowest_z"] > -1e-6
    assert r["painted_farthest"] < 0.12
    assert r["shot_change_at_stroke"] > 5 and r["shot_change_away"] < 0.5  # the screen shows it there only
    assert r["undo_exact"] and r["redo_exact"]
    assert r["frequency_set"] and r["noise_changed"] > 0.5
    assert r["layer_added"] and r["layer_removed"] and r["renamed_hidden"]
    assert r["combs"] == 1 and r["combs_elsewhere"] == 0 and r["comb_alignment"] > 0.95
    # key 5: the isotropy brush paints 1 where it passed over the aligned layer, the layer's 0
    # elsewhere, and the noise changes there only (the cache equal to a fresh evaluation)
    assert r["isotropy_brush"] == "isotropy" and "isotropy brush turns the isotropy" in r["isotropy_status"]
    assert r["isotropy_layer_aligned"]
    assert r["isotropy_painted"] and r["isotropy_near"] > 0.9 and r["isotropy_far"] == 0.0
    assert r["isotropy_noise_near"] > 0.1 and r["isotropy_noise_far"] < 1e-6
    assert r["isotropy_cache_exact"] < 1e-5
    # a layer turned to perlin noise: solid, frequency and seed alone, no frequency brush; phasor's
    # square profile: ±1 times the filter's fade
    assert r["family_set"] and r["family_controls"] and r["family_noise_changed"] > 0.5
    assert r["family_frequency_refused"]
    assert r["udim_refused"] == [True, True] and r["udim_on_a_fresh_atlas"] == [True, True, True], \
        (r["udim_refused"], r["udim_on_a_fresh_atlas"])
    assert "broken.obj" in r["broken_mesh"][0] and "line 3" in r["broken_mesh"][0] and r["broken_mesh"][1], \
        r["broken_mesh"]
    # a mesh over the window's face threshold orbits as its clustered proxy, shown only while the
    # drag lasts, over the mesh's pixels and in the texture's colours, which follow the painting
    assert 3000 < r["proxy_faces"][0] < 6000 and r["proxy_faces"][1] == 20480, r["proxy_faces"]
    assert r["seam_points"][0] > r["seam_points"][1], r["seam_points"]  # the atlas has seams
    assert r["seam_normal_spread"] < 0.5, r["seam_normal_spread"]  # degrees
    # the closed torus culls its far faces and looks the same from three sides; the flat sheets never
    # cull; the vase, open at its ends, culls from beside it (the same picture) and not looking into its
    # mouth, where culling would change the picture
    (decided, diffs), sheets_culled = r["culling"]
    assert decided == [True] * 3 and max(diffs) < 0.05 and not sheets_culled, r["culling"]
    decided, diffs = r["vase_culling"]
    assert decided == [True, False] and diffs[0] < 0.05 and diffs[1] > 1.0, r["vase_culling"]
    assert r["proxy_while_orbiting"] == [True, False] and r["mesh_after_orbit"] == [False, True]
    assert r["proxy_while_wheeling"] == [True, False, True] and r["mesh_after_wheel"] == [False, True]
    # a sideways orbit turns about the up axis (degrees turned), keeping the up and the camera's height
    rolled, height, turned = r["turntable"]
    assert rolled < 0.01 and height < 1e-6 and turned > 20, r["turntable"]
    assert r["proxy_overlap"] > 0.95 and r["proxy_mean_colour_diff"] < 8, (r["proxy_overlap"],
                                                                           r["proxy_mean_colour_diff"])
    # in 12-pixel blocks inside the mesh, brightness follows the mesh's (measured 0.82; a texture read
    # at the wrong places gives about 0)
    assert r["proxy_blocks"] > 50 and r["proxy_block_correlation"] > 0.6, (r["proxy_blocks"],
                                                                           r["proxy_block_correlation"])
    assert r["proxy_colours_follow"]
    # 10^7 from the origin the sheets show in the view (the cursor ring, parked at the
    # origin, once stretched the clipping range past them), and a click at the centre hits the top one
    assert r["far_mesh_pixels"] > 0.05, r["far_mesh_pixels"]  # measured 0.13; 0 before
    assert r["far_pick"] is not None and abs(r["far_pick"][2]) < 1e-6 and 0 < r["far_pick"][0] < 1, r["far_pick"]
    # the panel at a mesh's own scale: the frequency shown and stepped by a tenth of its order of magnitude,
    # the brush's 4 % of the diagonal painted
    for scale, got in r["scaled"].items():
        assert abs(got["frequency"] - 1) < 1e-4 and abs(got["frequency_text"] - 1) < 1e-3, (scale, got)
        assert abs(got["radius"] - 1) < 1e-4 and abs(got["brush"] - 1) < 1e-4, (scale, got)
        assert 1.01 < got["frequency_step"] < 1.2, (scale, got)
        assert got["painted"] > 20 and got["painted_reach"] < 1.05, (scale, got)
        assert abs(got["radius_keys"] - 1) < 1e-9, (scale, got)
    assert r["octaves_set"] and r["octaves_noise_changed"] > 0.05  # measured 0.2: finer octaves, filtered
    # a fractal layer's lacunarity and gain boxes (greyed out for one octave) set the sum
    assert r["fractal_controls"] and r["fractal_set"] == [3.0, 0.8]
    assert r["fractal_noise_changed"] > 0.05 and r["fractal_cache_exact"] < 1e-5
    assert r["phasor_frequency_painted"], "a frequency stroke on a phasor layer"
    assert r["phasor_controls"] and r["phasor_var_max"] > 0.1
    assert r["phasor_square_error"] < 1e-3 and r["phasor_square_signs"] == [-1.0, 1.0]
    assert r["dirty_after_stroke"] and r["saved_on_a_worker"] and r["clean_after_save"]
    assert r["save_waits_not_for_bakes"]
    assert r["saved_equals_canvas"] and r["saved_layers"]
    assert "not a noisepaint session, or truncated or corrupt" in r["corrupt_message"] and r["canvas_kept"]
    assert r["reopened_equal"]
    # on an 80-face sphere, with the mouse jumping a sixth of the view at a time, every painted face
    # faces the camera (dabs go where rays from the cursor's path hit, not on chords through it)
    assert r["coarse_painted_faces"] >= 6 and r["coarse_faces_facing_away"] == 0
    assert r["autosaved"] and r["autosaved_on_a_worker"] and r["autosave_removed_on_discard"]
    assert r["autosave_offered"] and r["autosave_restored"]
    assert r["shortcuts_listed"] and r["preview_shown"]
    assert r["compare_domains"] == ["surface", "solid", "uv", "triplanar"]
    assert r["compare_distinct"] and r["compare_linked"]
    assert r["kept_open_when_refused"] and r["closed"]


def _xdotool(*args, env):
    return subprocess.run(["xdotool", *map(str, args)], env=env, capture_output=True, text=True, timeout=30)


def _wait_for_window(name, env, proc, timeout=180.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        found = _xdotool("search", "--name", name, env=env).stdout.split()
        if found:
            return found[0]
        assert proc.poll() is None, proc.stderr.read()[-3000:]
        time.sleep(0.25)
    raise AssertionError(f"no window named {name!r} after {timeout} s")


def test_smoke_real_window_under_xdotool(display, tmp_path):
    """`noisepaint paint --session S --size 160` (a 128² session, opened resampled to 160²): drag
    a stroke with the X server's mouse, Ctrl+S, look at the screen, Ctrl+Q."""
    sys.path.insert(0, str(HERE))
    from paint_meshes import two_sheets, write_obj

    from noisepaint.meshio import load_surface
    from noisepaint.noise.layers import Layer
    from noisepaint.paint import session as SF
    from noisepaint.paint.canvas import Canvas, PaintLayer

    mesh = write_obj(two_sheets(), tmp_path / "sheets.obj")
    canvas = Canvas(load_surface(mesh), [PaintLayer(Layer(12.0, isotropy=1.0), "surface", "one")], 128, threads=2)
    camera = {"position": [0.5, 0.5, 2.2], "focal_point": [0.5, 0.5, 0.0], "up": [0, 1, 0], "fov": 30.0}
    session = SF.save(SF.of_canvas(canvas, mesh, camera), tmp_path / "smoke.noisepaint")
    assert SF.load(session).images == {}
    env = dict(os.environ, DISPLAY=display, NOISEPAINT_CACHE=str(tmp_path / "cache"))
    proc = subprocess.Popen([sys.executable, "-m", "noisepaint", "paint", "--session", str(session), "--size", "160",
                             "--threads", "2"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        win = _wait_for_window("smoke.noisepaint", env, proc)  # the title names the session once it is open
        geometry = _xdotool("getwindowgeometry", "--shell", win, env=env).stdout
        g = dict(line.split("=") for line in geometry.split())
        x0, y0, width, height = (int(g[k]) for k in ("X", "Y", "WIDTH", "HEIGHT"))
        _xdotool("windowfocus", "--sync", win, env=env)
        # the view fills the left of the window; its middle shows the top sheet
        cx, cy = x0 + int(0.35 * width), y0 + int(0.5 * height)
        _xdotool("mousemove", cx - 60, cy, env=env)
        _xdotool("mousedown", 1, env=env)
        for dx in range(-60, 61, 10):
            _xdotool("mousemove", cx + dx, cy, env=env)
            time.sleep(0.05)
        _xdotool("mouseup", 1, env=env)
        time.sleep(0.5)
        before = session.stat().st_mtime_ns
        _xdotool("key", "ctrl+s", env=env)
        end = time.monotonic() + 30
        while session.stat().st_mtime_ns == before and time.monotonic() < end:
            time.sleep(0.2)
        saved = SF.load(session)
        assert (0, "mask") in saved.images, "Ctrl+S did not save a painted mask"
        mask = saved.images[(0, "mask")]
        assert saved.size == 160 and mask.shape == (160, 160)  # opened at --size
        assert mask.max() > 0.5 and mask.min() == 0.0  # painted in along the stroke, hidden elsewhere
        # a screenshot of the screen: a textured mesh, not an empty window
        grab = tmp_path / "screen.png"
        subprocess.run([sys.executable, "-c", "import sys; from PySide6 import QtGui; app = QtGui.QGuiApplication([]); "
                        "app.primaryScreen().grabWindow(0).save(sys.argv[1])", str(grab)], env=env, check=True,
                       timeout=60)
        from noisepaint import texio

        screen = texio.read_image(grab)
        view = screen[y0 + 60:y0 + height - 60, x0 + 20:x0 + int(0.6 * width)]
        assert view.std() > 0.02
        _xdotool("key", "ctrl+q", env=env)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        err = proc.stderr.read()
    assert "Traceback" not in err, err[-3000:]
