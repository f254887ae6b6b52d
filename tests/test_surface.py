"""Surfaces: loading, validation, normals and frames, locate and sample, UV Jacobians.

Every property is checked on every bundled mesh (the project's own meshes/ only)."""
import warnings

import numpy as np
import pytest

import noisepaint as nzp
from noisepaint.data import bundled_mesh, bundled_meshes

MESHES = sorted(bundled_meshes())


@pytest.fixture(scope="module", params=MESHES)
def surface(request):
    return nzp.load_surface(bundled_mesh(request.param))


def test_every_bundled_mesh_is_small_and_clean(surface):
    r = surface.report
    assert 0 < r.faces < 50_000
    assert r.dropped_faces == 0 and r.non_manifold_edges == 0 and r.components == 1
    assert r.unreferenced_vertices == 0
    assert len(surface.source_faces) == len(surface.faces)


def test_normals_are_unit_and_consistent(surface):
    vn, fn = surface.vertex_normals, surface.face_normals
    assert np.allclose(np.linalg.norm(vn, axis=1), 1.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(fn, axis=1), 1.0, atol=1e-12)
    # every face agrees with its corners' normals (consistent winding, no flipped face)
    corner_dots = np.einsum("kcd,kd->kc", vn[surface.faces], fn)
    assert corner_dots.min() > 0.2, corner_dots.min()
    # adjacent faces wind consistently: each interior edge is used once in each direction
    F = surface.faces
    directed = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, counts = np.unique(directed, axis=0, return_counts=True)
    assert counts.max() == 1
    # closed meshes: normals point outwards (positive signed volume)
    if surface.report.boundary_edges == 0:
        V = surface.vertices
        vol = np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6
        assert vol > 0


def test_frames_are_orthonormal_right_handed(surface):
    for frames, normals in ((surface.vertex_frames(), surface.vertex_normals),
                            (surface.face_frames(), surface.face_normals)):
        gram = np.einsum("kij,klj->kil", frames, frames)
        assert np.allclose(gram, np.eye(3), atol=1e-10)
        assert np.allclose(np.linalg.det(frames), 1.0, atol=1e-10)
        assert np.allclose(frames[:, 2], normals)


def test_locate_returns_points_on_the_surface(surface):
    s = nzp.samples.random_points(surface, 500, seed=3)
    # points on the surface locate to themselves
    loc = surface.locate(s.positions)
    assert np.abs(loc.distance).max() < 1e-9 * surface.report.faces ** 0
    assert np.allclose(loc.points, s.positions, atol=1e-9)
    # points pushed off along the normal come back (within the pushed distance)
    h = 1e-3 * np.sqrt(surface.area)
    off = s.positions + h * s.normals
    loc = surface.locate(off)
    assert np.all(loc.distance <= h * (1 + 1e-9))
    back = np.einsum("kc,kcd->kd", loc.barycentrics, surface.vertices[surface.faces[loc.face]])
    assert np.allclose(back, loc.points, atol=1e-9)
    assert np.all(loc.barycentrics >= 0) and np.allclose(loc.barycentrics.sum(axis=1), 1.0)


def test_sample_is_area_uniform(surface):
    n = 40_000
    s = nzp.samples.random_points(surface, n, seed=0)
    assert np.array_equal(s.face, nzp.samples.random_points(surface, n, seed=0).face)  # deterministic
    # the fraction of samples on the larger half of the area matches its area share
    # (binomial std ~ 0.0025 for 40k samples: a 4-sigma bound)
    split = np.median(surface.face_areas)
    big = surface.face_areas > split
    share = surface.face_areas[big].sum() / surface.area
    assert abs(np.mean(big[s.face]) - share) < 0.01
    assert np.allclose(np.linalg.norm(s.normals, axis=1), 1.0)
    if surface.has_uvs:
        assert s.uvs.shape == (n, 2) and np.isfinite(s.uvs).all()


def test_uv_jacobians_map_uv_to_the_surface(surface):
    if not surface.has_uvs:
        pytest.skip("no uvs of its own (atlases: test_atlas.py)")
    J, sign = surface.uv_jacobians()
    assert np.isfinite(J).all() and np.all(sign != 0)
    # J maps uv edges to the triangle's edges expressed in the (t, b) frame
    fr = surface.uv_frames()
    F, UF = surface.faces, surface.uv_faces
    e3 = surface.vertices[F[:, 1]] - surface.vertices[F[:, 0]]
    euv = surface.uvs[UF[:, 1]] - surface.uvs[UF[:, 0]]
    e_tangent = np.einsum("kai,ki->ka", fr[:, :2], e3)
    assert np.allclose(np.einsum("kab,kb->ka", J, euv), e_tangent, atol=1e-9)
    # |det J| is the area ratio
    euv2 = surface.uvs[UF[:, 2]] - surface.uvs[UF[:, 0]]
    uv_area = 0.5 * np.abs(euv[:, 0] * euv2[:, 1] - euv[:, 1] * euv2[:, 0])
    assert np.allclose(np.abs(np.linalg.det(J)) * uv_area, surface.face_areas, rtol=1e-8)


def test_uv_seams_are_kept_and_positions_welded():
    s = nzp.load_surface(bundled_mesh("capsule_uv"))
    # the seam: faces on both sides share positions (welded) but not uvs
    assert s.report.welded_vertices > 0
    assert len(s.uvs) > len(s.vertices)
    seam_vertices = np.flatnonzero(np.bincount(s.faces.ravel()) > 0)
    uv_of_vertex = {}
    split = 0
    for f, uf in zip(s.faces.ravel(), s.uv_faces.ravel()):
        if uv_of_vertex.setdefault(f, uf) != uf:
            split += 1
    assert split > 0 and len(seam_vertices) == len(s.vertices)


def test_mirrored_charts_give_negative_handedness():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    F = np.array([[0, 1, 2], [1, 3, 2]])
    uv = V[:, :2].copy()
    uv_mirror = uv * [-1, 1] + [1, 0]  # the second face's uvs mirrored
    s = nzp.Surface(V, F, uvs=np.vstack([uv, uv_mirror]), uv_faces=np.array([[0, 1, 2], [5, 7, 6]]))
    J, sign = s.uv_jacobians()
    assert sign.tolist() == [1, -1]
    assert np.allclose(np.abs(np.linalg.det(J)), 1.0)
    assert s.uv_distortion()["mirrored"].tolist() == [False, True]


# --- bad input ----------------------------------------------------------------------------

def test_array_validation_messages():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    with pytest.raises(nzp.SurfaceError, match=r"vertices must be a real array of shape \(n, 3\); vertices has shape \(3, 2\)"):
        nzp.Surface(V[:, :2], [[0, 1, 2]])
    with pytest.raises(nzp.SurfaceError, match="faces is empty"):
        nzp.Surface(V, np.zeros((0, 3), int))
    with pytest.raises(nzp.SurfaceError, match=r"faces index 3 is out of range: vertices has 3 rows \(valid 0..2\)"):
        nzp.Surface(V, [[0, 1, 3]])
    with pytest.raises(nzp.SurfaceError, match="faces index -1 is out of range"):
        nzp.Surface(V, [[0, 1, -1]])
    bad = V.copy()
    bad[1, 2] = np.inf
    with pytest.raises(nzp.SurfaceError, match=r"NaN or infinite values in 1 rows \(first: row 1"):
        nzp.Surface(bad, [[0, 1, 2]])
    with pytest.raises(nzp.SurfaceError, match="all 1 faces have zero area"):
        nzp.Surface(V, [[0, 1, 1]])
    with pytest.raises(nzp.SurfaceError, match="integer indices"):
        nzp.Surface(V, [[0, 1, 2.5]])
    with pytest.raises(nzp.SurfaceError, match="one row per vertex"):
        nzp.Surface(V, [[0, 1, 2]], uvs=np.zeros((4, 2)))
    with pytest.raises(nzp.SurfaceError, match="has no uvs: uv_to_surface needs them"):
        nzp.Surface(V, [[0, 1, 2]]).uv_jacobians()
    with pytest.raises(ValueError, match="points must have shape"):
        nzp.Surface(V, [[0, 1, 2]]).locate(np.zeros((2, 2)))


def test_zero_area_faces_dropped_with_a_count_and_alignment_kept():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [2, 0, 0]], float)
    F = np.array([[0, 1, 2], [1, 1, 3], [1, 3, 2], [0, 1, 4]])  # face 1 repeats a vertex, face 3 is collinear
    with pytest.warns(nzp.SurfaceWarning, match="dropped 2 zero-area faces of 4"):
        s = nzp.Surface(V, F)
    assert s.source_faces.tolist() == [0, 2]
    assert s.report.dropped_faces == 2 and s.report.unreferenced_vertices == 1


def test_repeated_faces_are_dropped_with_a_count():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    F = np.array([[0, 1, 2], [1, 3, 2], [1, 2, 0], [0, 1, 2]])  # faces 2 and 3: face 0 again
    with pytest.warns(nzp.SurfaceWarning, match="dropped 2 faces that repeat the corners of another"):
        s = nzp.Surface(V, F, uvs=V[:, :2], uv_faces=F)
    assert s.faces.tolist() == [[0, 1, 2], [1, 3, 2]] and s.source_faces.tolist() == [0, 1]
    assert s.uv_faces.tolist() == s.faces.tolist()
    assert s.report.repeated_faces == 2 and "2 repeated faces dropped" in str(s.report)
    assert s.report.non_manifold_edges == 0 and s.area == pytest.approx(1.0)


def test_non_manifold_and_components_are_reported_not_fatal():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [5, 5, 5], [6, 5, 5], [5, 6, 5]], float)
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [5, 6, 7]])  # edge (0, 1) in three faces
    with pytest.warns(nzp.SurfaceWarning, match="1 non-manifold edges .shared by three or more faces") as caught:
        s = nzp.Surface(V, F)
    assert len(caught) == 1 and "component" not in str(caught[0].message)  # components are no problem
    assert s.report.non_manifold_edges == 1 and s.report.components == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nzp.Surface(V[5:], F[3:] - 5)  # one triangle; and two apart: no warning
        nzp.Surface(np.r_[V[5:], V[5:] + 3], np.r_[F[3:] - 5, F[3:] - 2])


def test_a_surface_encloses_only_when_every_piece_is_closed_and_turned_out():
    """What lets the paint view cull back faces: closed pieces, wound alike, facing out."""
    sphere = nzp.load_surface(bundled_mesh("sphere"))
    V, F = sphere.vertices, sphere.faces
    assert sphere.encloses and nzp.load_surface(bundled_mesh("torus")).encloses
    assert not nzp.Surface(V, F[:, [0, 2, 1]]).encloses  # inside out: seen from outside, its far side shows
    assert not nzp.load_surface(bundled_mesh("straw_hat")).encloses  # open
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert not nzp.Surface(V, F[1:]).encloses  # a hole of one face
    # two spheres apart: both out, or one of them in
    both = nzp.Surface(np.r_[V, V + 3.0], np.r_[F, F + len(V)])
    assert both.encloses
    assert not nzp.Surface(np.r_[V, V + 3.0], np.r_[F, F[:, [0, 2, 1]] + len(V)]).encloses


def test_stray_vertices_stay_out_of_the_bounds_framing_and_up_axis():
    """A vertex no face uses (a modeller's leftover, a scan's outlier) far from the mesh: the box,
    its diagonal (presets' unit), centre, the camera's framing, the up axis and the voxels of
    painted fields are the mesh's own."""
    from noisepaint import paramfields, upaxis

    clean = nzp.load_surface(bundled_mesh("torus"))
    V = np.r_[clean.vertices, [[40.0, -30.0, 55.0]]]
    stray = nzp.Surface(V, clean.faces)
    assert stray.report.unreferenced_vertices == 1 and len(stray.used_vertices) == len(clean.vertices)
    for a, b in zip(stray.bounds, clean.bounds):
        assert np.array_equal(a, b)
    assert stray.diagonal == clean.diagonal and np.array_equal(stray.centre, clean.centre)
    cams = [nzp.Camera.framing(s, 64, 48) for s in (stray, clean)]
    assert cams[0].position == cams[1].position and cams[0].up == cams[1].up
    assert upaxis.up_axis(stray) == upaxis.up_axis(clean)
    boxes = [paramfields._box(s, 0.1, None) for s in (stray, clean)]
    assert all(np.array_equal(a, b) for a, b in zip(boxes[0], boxes[1]))


def test_coordinates_too_large_to_measure_are_refused():
    V = np.array([[0, 0, 0], [1e300, 0, 0], [0, 1, 0]], float)
    with pytest.raises(nzp.SurfaceError) as caught:
        nzp.Surface(V, [[0, 1, 2]], name="far")
    assert "far: vertex number 2 of 3 lies at (1e+300, 0, 0): coordinates must be within ±1e+15" in str(caught.value)


def test_clean_meshes_load_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nzp.load_surface(bundled_mesh("torus"))


def test_a_surface_leaves_the_arrays_it_was_given_alone():
    """The surface's arrays are read-only, but the caller's stay as they were: writable, and
    independent of the surface."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    F = np.array([[0, 1, 2]], np.int64)
    UV = V[:, :2].copy()
    s = nzp.Surface(V, F, uvs=UV)
    V[0, 0] = 5.0
    F[0, 0] = 1
    UV[0, 0] = 5.0
    assert s.vertices[0, 0] == 0.0 and s.faces[0, 0] == 0 and s.uvs[0, 0] == 0.0
    for a in (s.vertices, s.faces, s.uvs, s.uv_faces, s.edges, s.face_normals, s.vertex_normals, s.uv_to_surface):
        assert not a.flags.writeable


def test_face_components_join_faces_through_edges_only():
    # two triangles sharing one vertex (a bowtie), and a third sharing an edge with the second
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [-1, -1, 0]], float)
    F = np.array([[0, 1, 2], [0, 3, 4], [3, 5, 4]])
    s = nzp.Surface(V, F, name="bowtie")
    assert s.report.components == 1  # through shared vertices
    assert s.face_components.tolist() == [0, 1, 1]
    assert not s.face_components.flags.writeable
    assert s.with_uvs(V[:, :2]).face_components is s.face_components  # geometry, kept


@pytest.mark.parametrize("name, share", [("torus", 0.3), ("torus", 0.7), ("capsule_uv", 0.6), ("vase", 0.3)])
def test_faces_wound_against_their_neighbours_are_turned(name, share):
    """Faces of a bad export wound the other way: the Surface turns them to agree with their
    neighbours (and their uv triangles with them), so its vertex normals are the consistent
    mesh's; a closed piece keeps outward normals however many were flipped, an open one the
    winding of the larger area."""
    good = nzp.load_surface(bundled_mesh(name))
    F = good.faces.copy()
    flip = np.random.default_rng(3).random(len(F)) < share
    F[flip] = F[flip][:, ::-1]
    UVF = None if good.uv_faces is None else good.uv_faces.copy()
    if UVF is not None:
        UVF[flip] = UVF[flip][:, ::-1]
    with pytest.warns(nzp.SurfaceWarning, match=f"{flip.sum()} of {len(F)} faces were wound against their"):
        bad = nzp.Surface(good.vertices, F, good.uvs, UVF, name=name)
    assert bad.report.turned_faces == flip.sum()
    assert np.allclose(bad.vertex_normals, good.vertex_normals, atol=1e-12)
    assert np.array_equal(np.sort(bad.faces, axis=1), np.sort(good.faces, axis=1))  # the same triangles
    if UVF is not None:  # each corner keeps its uv, so the uv triangles keep the consistent mesh's sign
        assert np.array_equal(np.sign(bad.uv_areas), np.sign(good.uv_areas))
        assert np.array_equal(bad.uvs[bad.uv_faces][np.arange(len(F))[:, None], np.argsort(bad.faces, axis=1)],
                              good.uvs[good.uv_faces][np.arange(len(F))[:, None], np.argsort(good.faces, axis=1)])
    with warnings.catch_warnings():  # a consistent mesh is left as it is
        warnings.simplefilter("error")
        again = nzp.Surface(good.vertices, good.faces, good.uvs, good.uv_faces)
    assert again.report.turned_faces == 0 and np.array_equal(again.faces, good.faces)
