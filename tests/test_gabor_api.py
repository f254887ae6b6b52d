"""The Python contract of GaborNoise: parameters, shapes, dtypes, errors, edge cases."""
import math

import numpy as np
import pytest

import noisepaint as nzp

RNG = np.random.default_rng(7)
UV = RNG.random((500, 2)) * 3
PTS = RNG.random((500, 3)) * 3
NRM = np.tile([0.0, 0.0, 1.0], (500, 1))
DIRS = np.tile([1.0, 0.0, 0.0], (500, 1))


def test_kernel_width_follows_the_bandwidth_formula():
    for f, b in [(8.0, 1.0), (3.0, 0.5), (20.0, 2.0)]:
        noise = nzp.GaborNoise(frequency=f, bandwidth=b)
        expected = f * (2**b - 1) / (2**b + 1) * math.sqrt(math.pi / math.log(2))
        assert noise.kernel_width == pytest.approx(expected, rel=1e-12)
        # the support ends where the Gaussian is at 1 % of its peak
        assert math.exp(-math.pi * noise.kernel_width**2 * noise.radius**2) == pytest.approx(0.01, rel=1e-9)


@pytest.mark.parametrize("kwargs, name", [
    ({"frequency": 0}, "frequency"), ({"frequency": -1}, "frequency"), ({"frequency": math.nan}, "frequency"),
    ({"frequency": math.inf}, "frequency"), ({"frequency": "8"}, "frequency"),
    ({"bandwidth": 0}, "bandwidth"), ({"bandwidth": -1}, "bandwidth"), ({"bandwidth": math.nan}, "bandwidth"),
    ({"bandwidth": 9}, "bandwidth"),
    ({"isotropy": -0.1}, "isotropy"), ({"isotropy": 1.1}, "isotropy"), ({"isotropy": math.nan}, "isotropy"),
    ({"impulses": 0}, "impulses"), ({"impulses": 0.5}, "impulses"), ({"impulses": 1e6}, "impulses"),
    ({"impulses": math.inf}, "impulses"),
    ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"), ({"seed": 2**64}, "seed"), ({"seed": True}, "seed"),
    ({"process": "gaussian"}, "process"),
    ({"orientation": [1.0, 2.0]}, "orientation"), ({"orientation": [0, 0, 0]}, "orientation"),
    ({"orientation": math.nan}, "orientation"), ({"orientation": [1, math.inf, 0]}, "orientation"),
    ({"filter_width": -1}, "filter_width"), ({"filter_width": math.nan}, "filter_width"),
])
def test_bad_parameters_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        nzp.GaborNoise(**kwargs)


def test_bad_shapes_and_dtypes_name_the_argument_and_shape():
    noise = nzp.GaborNoise(isotropy=1.0)
    with pytest.raises(ValueError, match=r"uv must have shape \(n, 2\), got \(500, 3\)"):
        noise.uv(PTS)
    with pytest.raises(ValueError, match="uv must have shape"):
        noise.uv(UV[:, 0])
    with pytest.raises(ValueError, match="points must have shape"):
        noise.solid(UV)
    with pytest.raises(ValueError, match="real numbers"):
        noise.uv(UV.astype(complex))
    with pytest.raises(ValueError, match="real numbers"):
        noise.uv(np.array([["a", "b"]]))
    with pytest.raises(ValueError, match=r"jacobians must have shape \(500, 2, 2\)"):
        noise.uv(UV, jacobians=np.zeros((499, 2, 2)))
    with pytest.raises(ValueError, match="footprints must have shape"):
        noise.uv(UV, footprints=np.zeros((500, 3, 2)))
    with pytest.raises(ValueError, match="footprints must have shape"):
        noise.solid(PTS, footprints=np.zeros((500, 2, 2)))
    with pytest.raises(ValueError, match="normals must have shape"):
        noise.surface(PTS, NRM[:10])
    with pytest.raises(ValueError, match="threads"):
        noise.uv(UV, threads=0)
    with pytest.raises(ValueError, match="threads"):
        noise.uv(UV, threads=1.5)


def test_surface_rejects_zero_normals_and_normal_directions():
    noise = nzp.GaborNoise()
    normals = NRM.copy()
    normals[17] = 0.0
    with pytest.raises(ValueError, match="zero-length normal.*index 17"):
        noise.surface(PTS, normals, DIRS)
    dirs = DIRS.copy()
    dirs[3] = [0.0, 0.0, 2.0]
    with pytest.raises(ValueError, match="parallel to the normal, first at index 3"):
        noise.surface(PTS, NRM, dirs)
    with pytest.raises(ValueError, match="needs directions"):
        noise.surface(PTS, NRM)


def test_empty_input_gives_empty_output():
    noise = nzp.GaborNoise(isotropy=1.0)
    for values in (noise.uv(np.zeros((0, 2))), noise.solid(np.zeros((0, 3))),
                   noise.surface(np.zeros((0, 3)), np.zeros((0, 3)))):
        assert values.shape == (0,) and values.dtype == np.float32
    v, var = noise.uv(np.zeros((0, 2)), footprints=np.zeros((0, 2, 2)), return_variance=True)
    assert v.shape == var.shape == (0,)


def test_nan_sample_gives_nan_for_that_sample_only():
    noise = nzp.GaborNoise(isotropy=0.5)
    uv = UV.copy()
    uv[5, 1] = np.nan
    pts = PTS.copy()
    pts[9, 0] = np.inf
    clean_uv, clean_pts = noise.uv(UV), noise.solid(PTS)
    got_uv, got_pts = noise.uv(uv), noise.solid(pts)
    assert np.isnan(got_uv[5]) and np.isnan(got_pts[9])
    keep = np.arange(500) != 5
    np.testing.assert_array_equal(got_uv[keep], clean_uv[keep])
    keep = np.arange(500) != 9
    np.testing.assert_array_equal(got_pts[keep], clean_pts[keep])
    nrm = NRM.copy()
    nrm[2] = np.nan
    got = noise.surface(PTS, nrm, DIRS)
    assert np.isnan(got[2]) and np.isfinite(np.delete(got, 2)).all()
    # Jacobians: a non-finite one and an area factor beyond any impulse density (here 1e320,
    # which overflows) give NaN; a singular one maps no surface and gives 0; the rest are untouched
    jac = np.tile([[1.3, 0.2], [-0.4, 0.8]], (500, 1, 1))
    clean = noise.uv(UV, jacobians=jac)
    jac[7, 0, 1] = np.nan
    jac[11] = [[1e160, 0.0], [0.0, 1e160]]
    jac[13] = [[1.0, 2.0], [0.5, 1.0]]
    jac[17] = [[1e11, 0.0], [0.0, 1e11]]  # |det J| 1e22: the sample lies beyond 1e12 periods
    jac[19] = [[1e5, 0.0], [0.0, 1e5]]  # 1e6 periods out: evaluated
    assert abs(UV[17]).max() * noise.frequency * 1e11 > 1e12
    got = noise.uv(UV, jacobians=jac)
    assert np.isnan(got[7]) and np.isnan(got[11]) and got[13] == 0.0 and np.isnan(got[17])
    assert np.isfinite(got[19])
    keep = ~np.isin(np.arange(500), [7, 11, 13, 17, 19])
    np.testing.assert_array_equal(got[keep], clean[keep])


def test_float32_and_lists_are_accepted_and_inputs_untouched():
    noise = nzp.GaborNoise(frequency=3.0)
    uv32 = UV.astype(np.float32)
    copy = uv32.copy()
    np.testing.assert_array_equal(noise.uv(uv32), noise.uv(uv32.astype(np.float64)))
    np.testing.assert_array_equal(uv32, copy)
    np.testing.assert_array_equal(noise.uv(UV[:4].tolist()), noise.uv(UV[:4]))
    np.testing.assert_array_equal(noise.uv(np.asfortranarray(UV)), noise.uv(UV))


def test_return_variance_is_one_unfiltered_and_below_one_filtered():
    noise = nzp.GaborNoise(frequency=4.0)
    v, var = noise.uv(UV, return_variance=True)
    assert v.shape == var.shape == (500,)
    np.testing.assert_array_equal(var, 1.0)
    fp = np.tile(np.eye(2) * 0.05, (500, 1, 1))
    v, var = noise.uv(UV, footprints=fp, return_variance=True)
    assert np.all((var > 0) & (var < 1))


def test_orientation_vector_sets_the_solid_axis_and_the_angle():
    noise = nzp.GaborNoise(orientation=[0.0, 2.0, 0.0])
    assert noise.orientation == pytest.approx(math.pi / 2)
    assert noise.axis == pytest.approx((0.0, 1.0, 0.0))
    # the angle form gives the same solid noise as the matching vector
    a = nzp.GaborNoise(orientation=0.7).solid(PTS)
    b = nzp.GaborNoise(orientation=[math.cos(0.7), math.sin(0.7), 0.0]).solid(PTS)
    np.testing.assert_allclose(a, b, atol=1e-5)


def test_long_calls_release_the_gil_and_stop_on_ctrl_c():
    """A long evaluation runs with the GIL released (another Python thread keeps running) and
    a SIGINT stops it within a fraction of a second with KeyboardInterrupt."""
    import signal
    import subprocess
    import sys
    import time

    script = (
        "import signal, sys, threading, time, numpy as np, noisepaint as nzp\n"
        # a process started in the background by a shell inherits SIGINT ignored, and Python
        # then installs no handler: put the usual one back (this is what failed, exit 0, no output)
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "ticks = []\n"
        "def tick():\n"
        "    while True:\n"
        "        ticks.append(time.time()); time.sleep(0.01)\n"
        "threading.Thread(target=tick, daemon=True).start()\n"
        "pts = np.random.default_rng(0).random((10_000_000, 3)) * 100\n"
        "n0 = len(ticks)\n"
        "print('start', flush=True)\n"
        "try:\n"
        "    nzp.GaborNoise(isotropy=1.0).solid(pts, threads=1)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', len(ticks) - n0, flush=True)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "start"
    time.sleep(1.0)
    sent = time.time()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    elapsed = time.time() - sent
    words = out.split()
    assert words and words[0] == "interrupted", f"exit {proc.returncode}, stdout {out!r}, stderr {err[-2000:]!r}"
    assert int(words[1]) > 30  # the other thread ticked while the kernel ran: the GIL was free
    assert elapsed < 2.0


def test_coordinates_beyond_double_precision_are_rejected():
    noise = nzp.GaborNoise(frequency=8.0)
    with pytest.raises(ValueError, match="beyond what double precision resolves"):
        noise.solid(np.array([[1e12, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="uv reach"):
        noise.uv(np.array([[0.0, -5e11]]))
    assert np.isfinite(noise.solid(np.array([[1e9, 0.0, 0.0]]))).all()  # 8e9 periods: fine
    # NaN samples neither hide a huge coordinate nor count as one
    with pytest.raises(ValueError, match="uv reach"):
        noise.uv(np.array([[np.nan, 0.0], [0.0, -5e11]]))
    assert np.isnan(noise.uv(np.array([[np.nan, np.nan], [np.nan, 0.0]]))).all()
    # the workers check chunk by chunk: a huge coordinate far into a long call, behind an
    # infinite one (which gives NaN and hides nothing), on any threads; the message names the
    # largest of all
    pts = np.zeros((5000, 3))
    pts[10, 1], pts[3000, 2], pts[4500, 0] = np.inf, 3e10, -2e12
    for threads in (1, 2, 3):
        with pytest.raises(ValueError, match=r"points reach 2e\+12: at frequency 8 that is 1\.6e\+13 periods"):
            noise.solid(pts, threads=threads)
    with pytest.raises(ValueError, match=r"points reach 2e\+12"):
        noise.surface(pts, np.tile([0.0, 0.0, 1.0], (5000, 1)), np.tile([1.0, 0.0, 0.0], (5000, 1)))
    pts[4500, 0] = 0.0
    got = noise.solid(pts, threads=2)
    assert np.isnan(got[10]) and np.isfinite(np.delete(got, 10)).all()
