"""Previews: filtered against a converged supersampled reference, footprints against finite
differences of rays, a small regression image, and the awkward cameras."""
from pathlib import Path

import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import raycast

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def plane():
    return nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))


@pytest.fixture(scope="module")
def sphere():
    return nzp.load_surface(nzp.data.bundled_mesh("sphere"))


def grazing_camera(plane, width=128, height=96):
    """Low over the plane's near edge, looking across it: footprints stretch up to the horizon."""
    n = plane.face_normals.mean(axis=0)
    c = plane.vertices.mean(axis=0)
    e = np.cross([1.0, 0.0, 0.0], n)
    e /= np.linalg.norm(e)
    return nzp.Camera(tuple(c - 3.8 * e + 0.35 * n), tuple(c + 4.0 * e), tuple(n), 50.0, width, height)


def _errors(surface, layers, camera, domain="surface"):
    """RMS error of each mode against the converged reference, over the reference's sd. The
    converged image is estimated by two independent 256-sample references; their own Monte
    Carlo variance (a quarter of their mean squared difference, for their mean) is taken out of
    each mean squared error, so what remains is the error against the limit."""
    ref_a = nzp.preview(surface, layers, camera, mode="reference", spp=256, seed=1, domain=domain)
    ref_b = nzp.preview(surface, layers, camera, mode="reference", spp=256, seed=4, domain=domain)
    out = {"filtered": nzp.preview(surface, layers, camera, mode="filtered", domain=domain),
           "unfiltered": nzp.preview(surface, layers, camera, mode="unfiltered", domain=domain),
           "reference16": nzp.preview(surface, layers, camera, mode="reference", spp=16, seed=2, domain=domain)}
    inside = (ref_a.coverage > 0.999) & (ref_b.coverage > 0.999) & (out["filtered"].coverage > 0.999)
    assert inside.mean() > 0.2
    a, b = ref_a.noise[inside].astype(np.float64), ref_b.noise[inside].astype(np.float64)
    ref = 0.5 * (a + b)
    mc = np.mean((a - b) ** 2) / 4
    sd = ref.std()
    return {k: float(np.sqrt(max(np.mean((r.noise[inside] - ref) ** 2) - mc, 0.0)) / sd) for k, r in out.items()}


@pytest.mark.parametrize("case", ["grazing plane", "sphere"])
def test_filtered_matches_the_supersampled_reference(case, plane, sphere):
    """RMS error against the converged Gaussian-jittered reference (see _errors), over its
    standard deviation. The analytic filter treats the kernels' window as Gaussian and the
    footprint as linear over the pixel: a few percent (bound 0.08). Point samples alias (measured
    0.6-1.0); a 16-sample reference carries its Monte Carlo error (about 0.2-0.4): the filtered
    image must beat both, and by far."""
    if case == "sphere":
        surface, camera = sphere, nzp.Camera.framing(sphere, 112, 84)
        layers = nzp.Layers.single(frequency=14.0, isotropy=1.0, seed=3)
    else:
        surface, camera = plane, grazing_camera(plane)
        layers = nzp.Layers.single(frequency=6.0, isotropy=1.0, seed=3)
    err = _errors(surface, layers, camera)
    assert err["filtered"] < 0.08, err
    assert err["unfiltered"] > 5 * err["filtered"], err
    assert err["filtered"] < err["reference16"] < err["unfiltered"], err


def sunk_ball():
    """A ball half sunk into a plane: two pieces of one surface that meet along a circle with no
    depth step (eyes set in a head), the noise of each its own."""
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    n = 24
    ys, xs = np.mgrid[0:n + 1, 0:n + 1] / n * 2 - 1
    V = np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size)]
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.r_[np.c_[a, b, c], np.c_[a, c, d]]
    return nzp.Surface(np.r_[V, ball.vertices], np.r_[F, ball.faces + len(V)], name="sunk ball")


def test_pixels_where_two_pieces_meet_are_supersampled():
    """Where the ball leaves the plane the hit point moves on continuously, so neither the hit
    nor a depth step marks the pixels, but the noise changes piece within them: they are
    supersampled like silhouettes. RMS error over the 1-pixel band along the circle against the
    converged reference (Monte Carlo variance removed), over the reference's sd: measured 0.08,
    and 0.26 when the two pieces are taken as one (the test can fail)."""
    s = sunk_ball()
    assert np.unique(s.face_components).tolist() == [0, 1] and s.report.components == 2
    layers = nzp.Layers.single(frequency=6.0, isotropy=1.0, seed=2)
    camera = nzp.Camera((0.0, -1.6, 1.4), (0.0, 0.0, 0.15), (0.0, 0.0, 1.0), 40.0, 128, 96)
    ref_a = nzp.preview(s, layers, camera, mode="reference", spp=256, seed=1)
    ref_b = nzp.preview(s, layers, camera, mode="reference", spp=256, seed=4)
    ref = 0.5 * (ref_a.noise + ref_b.noise)
    face = raycast.pixels(s, camera).face.reshape(96, 128)
    piece = np.where(face >= 0, s.face_components[np.maximum(face, 0)], -1)
    band = np.zeros(face.shape, bool)
    for here, there in (((slice(1, None),), (slice(None, -1),)), ((slice(None), slice(1, None)), (slice(None), slice(None, -1)))):
        meet = (piece[here] != piece[there]) & (piece[here] >= 0) & (piece[there] >= 0)
        band[here] |= meet
        band[there] |= meet
    assert band.sum() > 200
    sd = ref[ref_a.coverage > 0.999].std()
    mc = np.mean((ref_a.noise - ref_b.noise)[band] ** 2) / 4

    def band_error(surface):
        noise = nzp.preview(surface, layers, camera, mode="filtered").noise
        return np.sqrt(max(np.mean((noise - ref)[band] ** 2) - mc, 0.0)) / sd

    assert band_error(s) < 0.13
    s.__dict__["face_components"] = np.zeros(len(s.faces), np.int64)  # as if one piece
    assert band_error(s) > 0.18


def test_uv_domain_filters_through_the_uv_map():
    """uv noise with distortion compensation, filtered by du/d(x, y) (the pixel footprint through
    the face's uv map): close to the converged reference, far closer than point samples. Looser
    than on the surface (measured 0.10): the per-face uv Jacobians step from face to face, so the
    compensated noise has small steps at face edges that the pixel filter averages across."""
    capsule = nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))
    camera = nzp.Camera((2.2, 1.9, 3.0), (0.0, 0.6, 0.0), (0.0, 1.0, 0.0), 32.0, 64, 48)
    err = _errors(capsule, nzp.Layers.single(frequency=8.0, isotropy=1.0, seed=3), camera, domain="uv")
    assert err["filtered"] < 0.15 and err["unfiltered"] > 4 * err["filtered"], err
    assert err["filtered"] < err["reference16"], err


def test_footprints_match_finite_differences_of_rays(plane, sphere):
    """dP/dx, dP/dy from ray differentials against the hit points of rays a hundredth of a pixel
    either side: exact on a plane (to rounding), to second order on the sphere."""
    for surface, camera, tol in ((plane, grazing_camera(plane), 1e-4), (sphere, nzp.Camera.framing(sphere, 64, 48), 0.03)):
        hits = raycast.cast(surface, camera)
        ys, xs = np.nonzero(hits.hit)
        pick = np.random.default_rng(0).choice(len(xs), size=min(300, len(xs)), replace=False)
        x, y = xs[pick] + 0.5, ys[pick] + 0.5
        h = 0.01
        for k, (dx, dy) in enumerate(((h, 0.0), (0.0, h))):
            a = raycast.cast(surface, camera, x - dx, y - dy)
            b = raycast.cast(surface, camera, x + dx, y + dy)
            ok = a.hit & b.hit & (a.face == b.face)
            fd = (b.image("positions")[ok] - a.image("positions")[ok]) / (2 * h)
            an = hits.image("footprints")[ys[pick], xs[pick], :, k][ok]
            rel = np.linalg.norm(fd - an, axis=1) / np.linalg.norm(an, axis=1)
            assert ok.mean() > 0.9 and np.percentile(rel, 95) < tol, (k, np.percentile(rel, 95))


def test_rays_hit_a_mesh_far_from_the_origin_as_at_the_origin(sphere):
    """Embree works in float32, which keeps about one unit at 10^7 from the origin (map
    coordinates): its scene lies about the surface's centre, so a 10-unit sphere there is hit on
    the faces and at the points (less the offset) of the same sphere, and camera, at the origin."""
    offset = np.array([7.1e6, 9.8e6, 100.0])
    near = nzp.Surface(sphere.vertices * 10.0, sphere.faces, name="near")
    far = nzp.Surface(sphere.vertices * 10.0 + offset, sphere.faces, name="far")
    cam = nzp.Camera.framing(near, 96, 72)
    moved = nzp.Camera(tuple(np.array(cam.position) + offset), tuple(np.array(cam.focal_point) + offset),
                       cam.up, cam.fov, cam.width, cam.height)
    a, b = raycast.cast(near, cam), raycast.cast(far, moved)
    assert a.hit.mean() > 0.3
    assert (a.face != b.face).mean() < 0.005
    both = (a.face == b.face) & a.hit
    assert np.abs(b.image("positions")[both] - offset - a.image("positions")[both]).max() < 1e-6


def test_regression_image(tmp_path):
    """A small filtered preview of the capsule against the committed reference image (8-bit;
    tolerance for rounding and FMA differences between CPUs: mean 1/255, 99th percentile 8/255).
    Regenerate with `python tests/make_reference_images.py` after an intended change."""
    from PIL import Image

    from make_reference_images import render_capsule

    ref = np.asarray(Image.open(DATA / "preview_capsule.png").convert("RGB"), np.float64) / 255
    img = render_capsule()
    assert img.shape == ref.shape
    diff = np.abs(img.astype(np.float64) - ref)
    assert diff.mean() < 1 / 255 and np.percentile(diff, 99) < 8 / 255, (diff.mean(), np.percentile(diff, 99))
    # and the comparison can fail: another seed differs far beyond the tolerance
    other = render_capsule(seed=9)
    assert np.abs(other - ref).mean() > 10 / 255


def test_awkward_cameras_give_valid_images_or_clear_errors(plane, sphere):
    layers = nzp.Layers.single(frequency=3.0, isotropy=1.0)
    # looking away: no hits, the background everywhere
    away = nzp.Camera((0, 0, 5), (0, 0, 10), (0, 1, 0), 40.0, 32, 24)
    r = nzp.preview(sphere, layers, away)
    assert r.coverage.max() == 0 and np.allclose(r.image, 1.0) and np.isfinite(r.noise).all()
    # inside the sphere: every pixel hits (the inside of the surface), finite
    inside = nzp.Camera((0, 0, 0), (0, 0, 1), (0, 1, 0), 60.0, 32, 24)
    r = nzp.preview(sphere, layers, inside)
    assert r.coverage.min() == 1.0 and np.isfinite(r.image).all() and r.noise.std() > 0.1
    # the plane edge-on: a thin line at most, never NaN
    n = plane.face_normals.mean(axis=0)
    e = np.cross([1.0, 0.0, 0.0], n)
    c = plane.vertices.mean(axis=0)
    edge_on = nzp.Camera(tuple(c - 12 * e), tuple(c), tuple(n), 30.0, 40, 30)
    for mode in ("filtered", "unfiltered", "reference"):
        r = nzp.preview(plane, layers, edge_on, mode=mode, spp=4)
        assert np.isfinite(r.image).all() and np.isfinite(r.noise).all() and r.coverage.mean() < 0.2
    # impossible cameras: clear errors
    with pytest.raises(ValueError, match="width"):
        nzp.Camera((0, 0, 5), (0, 0, 0), (0, 1, 0), 30.0, 0, 10)
    with pytest.raises(ValueError, match="position must be finite"):
        nzp.Camera((np.nan, 0, 5), (0, 0, 0))
    with pytest.raises(ValueError, match="differ"):
        nzp.Camera((0, 0, 0), (0, 0, 0))
    with pytest.raises(ValueError, match="parallel"):
        nzp.Camera((0, 0, 5), (0, 0, 0), (0, 0, 1))
    with pytest.raises(ValueError, match="field of view"):
        nzp.Camera((0, 0, 5), (0, 0, 0), fov=180)
    with pytest.raises(ValueError, match="--camera"):
        nzp.Camera.parse("1,2,3;4,5,6", 10, 10)
    with pytest.raises(ValueError, match="mode"):
        nzp.preview(sphere, layers, away, mode="fast")


def test_preview_is_deterministic_across_threads(sphere):
    layers = nzp.Layers.preset("granite")
    cam = nzp.Camera.framing(sphere, 48, 36)
    a = nzp.preview(sphere, layers, cam, threads=1)
    b = nzp.preview(sphere, layers, cam, threads=2)
    assert np.array_equal(a.image, b.image) and np.array_equal(a.noise, b.noise)


def test_camera_matches_pyvista():
    """A camera handed over from a pyvista Plotter projects points where pyvista draws them."""
    import pyvista as pv

    plotter = pv.Plotter(off_screen=True, window_size=(160, 120))
    plotter.add_mesh(pv.Sphere())
    plotter.camera.position = (3.0, 2.0, 4.0)
    plotter.camera.focal_point = (0.1, -0.2, 0.0)
    plotter.camera.up = (0.0, 1.0, 0.0)
    plotter.camera.view_angle = 35.0
    cam = nzp.Camera.from_plotter(plotter)
    pts = np.array([[0.3, 0.2, 0.1], [-0.4, 0.1, 0.3], [0.0, -0.3, -0.2]])
    # pyvista/VTK: world to display coordinates
    renderer = plotter.renderer
    ours = []
    theirs = []
    f, r, u, s = cam.basis()
    for p in pts:
        renderer.SetWorldPoint(*p, 1.0)
        renderer.WorldToDisplay()
        x, y, _ = renderer.GetDisplayPoint()
        theirs.append((x, cam.height - y))
        d = p - np.array(cam.position)
        z = d @ f
        ours.append((cam.width / 2 + (d @ r) / z / s, cam.height / 2 - (d @ u) / z / s))
    plotter.close()
    assert np.allclose(ours, theirs, atol=0.05), (ours, theirs)


def test_viewer_renders_the_preview_of_the_current_view(tmp_path):
    """The viewer's key callback renders the filtered preview of the left view's camera into
    the right viewport; after the view moves, the next refresh follows it."""
    from noisepaint import viewer

    surface = nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))
    layers = nzp.Layers.single(frequency=4.0, isotropy=1.0)
    plotter = viewer.show(surface, layers, off_screen=True, window_size=(320, 160))
    try:
        img = np.asarray(plotter.screenshot(return_img=True), np.float64)
        left, right = img[:, :160], img[:, 160:]
        assert right.std() > 20 and left.std() > 20        # both show the mesh
        refresh = viewer.attach_preview(plotter, surface, layers)
        first = refresh()
        cam = plotter.renderers[0].camera
        cam.position = tuple(np.array(cam.position) * 0.6)  # move closer
        second = refresh()
        assert second.camera.position != first.camera.position
        assert second.coverage.mean() > first.coverage.mean()
        assert first.image.shape == (160, 160, 3)
    finally:
        plotter.close()
