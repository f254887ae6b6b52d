"""When a view may cull the faces turned away (backfaces.py): checked against rays cast through
every pixel of small views from all around open and closed meshes, and the caps' construction."""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import raycast
from noisepaint.backfaces import BackFaces, _ear_clip, hole_caps
from noisepaint.data import bundled_mesh


def _cameras(surface, count, seed):
    """Views from all around at 0.8-3 box diagonals, looking near the centre, 64 x 48 pixels."""
    rng = np.random.default_rng(seed)
    centre, diagonal = surface.centre, surface.diagonal
    out = []
    for _ in range(count):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        position = centre + d * diagonal * rng.uniform(0.8, 3.0)
        focal = centre + rng.normal(size=3) * 0.15 * diagonal
        up = np.cross(focal - position, rng.normal(size=3))
        out.append(raycast.Camera(tuple(position), tuple(focal), tuple(up), 40.0, 64, 48))
    return out


def _back_faces_seen(surface, camera) -> bool:
    """Whether some pixel's first hit is the back of a face."""
    hits = raycast.cast(surface, camera)
    return bool((np.einsum("ij,ij->i", hits.rays, hits.face_normals) > 0).any())


def _hole(surface, keep):
    return nzp.Surface(surface.vertices, surface.faces[keep], name="holed")


def _open_meshes():
    sphere = nzp.load_surface(bundled_mesh("sphere"))
    up = (sphere.vertices[sphere.faces].mean(axis=1) - sphere.centre) @ np.array([0.3, 0.2, 0.93])
    return {"vase": nzp.load_surface(bundled_mesh("vase")), "sphere with a hole": _hole(sphere, up < 0.8 * up.max())}


@pytest.mark.parametrize("name", ["vase", "sphere with a hole"])
def test_an_open_mesh_is_culled_only_where_no_pixel_sees_a_back_face(name):
    surface = _open_meshes()[name]
    backs = BackFaces(surface)
    assert backs.possible and len(backs.caps) > 0
    near = 1e-3 * surface.diagonal
    decided, seen = [], []
    for cam in _cameras(surface, 60, seed=5):
        decided.append(backs.hidden(cam, near))
        seen.append(_back_faces_seen(surface, cam))
    decided, seen = np.array(decided), np.array(seen)
    assert not (decided & seen).any(), f"{name}: culled in {int((decided & seen).sum())} views that see back faces"
    # the rule is not merely cautious: the holes show back faces from some views, and the views
    # that see none are culled in the main
    assert seen.sum() >= 5, seen.sum()
    assert decided.sum() >= 0.6 * (~seen).sum(), (decided.sum(), (~seen).sum())


def test_a_parallel_view_is_culled_only_where_no_ray_sees_a_back_face():
    # parallel rays along the view's direction from a plane beyond the box, 64 x 64 over the box
    surface = _open_meshes()["vase"]
    backs = BackFaces(surface)
    scene = surface.bvh
    rng = np.random.default_rng(8)
    decided, seen = [], []
    for _ in range(40):
        f = rng.normal(size=3)
        f /= np.linalg.norm(f)
        r = np.cross(f, rng.normal(size=3))
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        start = surface.centre - f * surface.diagonal  # the near plane, beyond the box
        grid = np.linspace(-0.5, 0.5, 64) * surface.diagonal
        origins = start + grid[:, None, None] * r + grid[None, :, None] * u
        hit = scene.run(np.ascontiguousarray((origins.reshape(-1, 3) - surface.centre).astype(np.float32)),
                        np.ascontiguousarray(np.broadcast_to(f, (64 * 64, 3)).astype(np.float32)), output=1)
        face = hit["primID"][hit["primID"] >= 0]
        seen.append(bool((surface.face_normals[face] @ f > 0).any()))
        camera = raycast.Camera(tuple(start), tuple(surface.centre), tuple(u), 30.0, 64, 64)
        decided.append(backs.hidden(camera, 1e-3 * surface.diagonal, parallel=True))
    decided, seen = np.array(decided), np.array(seen)
    assert not (decided & seen).any() and seen.sum() >= 5 and decided.sum() >= 0.5 * (~seen).sum(), \
        (decided.sum(), seen.sum())


def test_a_closed_mesh_is_culled_from_outside_its_box_only():
    torus = nzp.load_surface(bundled_mesh("torus"))
    backs = BackFaces(torus)
    assert backs.possible and len(backs.caps) == 0
    near = 1e-3 * torus.diagonal
    outside = [c for c in _cameras(torus, 30, seed=2)
               if np.any(np.abs(np.array(c.position) - torus.centre) > 0.5 * (torus.bounds[1] - torus.bounds[0]))]
    assert outside and all(backs.hidden(c, near) for c in outside)
    # inside the tube, looking along it
    radial = np.linalg.norm(torus.vertices[:, :2] - torus.centre[:2], axis=1)
    tube = torus.centre + [0.5 * (radial.min() + radial.max()), 0.0, 0.0]
    inside = raycast.Camera(tuple(tube), tuple(tube + [0.0, 1.0, 0.0]), (0, 0, 1), 60.0, 64, 48)
    assert not backs.hidden(inside, near) and _back_faces_seen(torus, inside)
    # a near plane that cuts the box: the cut could show the inside
    far_cam = _cameras(torus, 1, seed=3)[0]
    depth = np.linalg.norm(np.array(far_cam.position) - torus.centre)
    assert backs.hidden(far_cam, near) and not backs.hidden(far_cam, depth)


def test_surfaces_that_cannot_be_capped_are_never_culled():
    sphere = nzp.load_surface(bundled_mesh("sphere"))
    cam = _cameras(sphere, 1, seed=1)[0]
    inverted = nzp.Surface(sphere.vertices, sphere.faces[:, [0, 2, 1]])
    flat = nzp.load_surface(bundled_mesh("tilted_plane"))  # a sheet: its lid bounds no volume
    hat = nzp.load_surface(bundled_mesh("straw_hat"))  # the brim rises to its rim: a lid there cuts the hat
    for surface in (inverted, flat, hat):
        assert not BackFaces(surface).possible and not BackFaces(surface).hidden(cam, 1e-3)
    # a boundary that touches itself at a vertex (two triangles meeting at a corner)
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0.1], [0, -1, 0.1]], float)
    F = np.array([[0, 1, 2], [0, 3, 4]])
    assert hole_caps(V, F, np.zeros(2, np.int64)) is None


def test_caps_close_each_hole_with_the_winding_of_its_faces():
    surface = _open_meshes()["sphere with a hole"]
    caps = hole_caps(surface.vertices, surface.faces, surface.face_components)
    # the capped surface runs every edge once each way: closed, wound alike
    V = np.r_[surface.vertices[surface.faces].reshape(-1, 3), caps.reshape(-1, 3)]
    _, index = np.unique(np.round(V, 12), axis=0, return_inverse=True)
    T = index.reshape(-1, 3)
    runs = np.r_[T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]
    assert len(np.unique(runs, axis=0)) == len(runs)
    assert len(np.unique(np.r_[runs, runs[:, ::-1]], axis=0)) == len(runs)
    # seen along the loop's vector area, every triangle turns the same way: none folds over another
    normals = np.cross(caps[:, 1] - caps[:, 0], caps[:, 2] - caps[:, 0])
    axis = normals.sum(axis=0) / np.linalg.norm(normals.sum(axis=0))
    assert (normals @ axis > 0).all()


def test_ear_clipping_covers_a_comb_once():
    # a comb: 5 teeth, counter-clockwise; its triangles cover its area once, each turned alike
    teeth = 5
    top = [(x, y) for k in range(teeth) for x, y in ((2 * k + 1, 3), (2 * k + 1, 1), (2 * k + 2, 1), (2 * k + 2, 3))]
    P = np.array([(0.0, 0.0), (2 * teeth + 1.0, 0.0), (2 * teeth + 1.0, 3.0)] + top[::-1] + [(0.0, 3.0)])
    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    P = P[::-1] if cross(P, np.roll(P, -1, axis=0)).sum() < 0 else P
    T = _ear_clip(P)
    assert T is not None and len(T) == len(P) - 2
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    areas = 0.5 * cross(b - a, c - a)
    polygon = 0.5 * cross(P, np.roll(P, -1, axis=0)).sum()
    assert (areas >= -1e-12).all() and areas.sum() == pytest.approx(polygon, rel=1e-12)
    # a long wavy loop, half its corners bent: covered once too
    t = np.linspace(0.0, 2 * np.pi, 2000, endpoint=False)
    wavy = np.stack([np.cos(t), np.sin(t)], axis=1) * (1 + 0.3 * np.sin(7 * t))[:, None]
    T = _ear_clip(wavy)
    a, b, c = wavy[T[:, 0]], wavy[T[:, 1]], wavy[T[:, 2]]
    areas = 0.5 * cross(b - a, c - a)
    assert len(T) == 1998 and (areas >= -1e-15).all()
    assert areas.sum() == pytest.approx(0.5 * cross(wavy, np.roll(wavy, -1, axis=0)).sum(), rel=1e-12)
    # an outline that crosses itself has no ears to the end
    assert _ear_clip(np.array([(0.0, 0.0), (2.0, 2.0), (2.0, 0.0), (0.0, 2.0)])) is None
