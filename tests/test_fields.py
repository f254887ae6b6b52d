"""Direction fields: unit and tangent everywhere, continuous across edges, following what they
are built from (an axis, principal curvature, painted strokes)."""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint.data import bundled_mesh, bundled_meshes


@pytest.fixture(scope="module", params=sorted(bundled_meshes()))
def surface(request):
    return nzp.load_surface(bundled_mesh(request.param))


_FIELDS = {}


def fields_of(surface):
    if surface.name in _FIELDS:
        return _FIELDS[surface.name]
    points = nzp.samples.random_points(surface, 12, seed=5).positions
    stroke = points[np.argsort(points[:, 0])]
    fields = {
        "axis": nzp.fields.from_axis(surface, (0.0, 1.0, 0.0)),
        "curvature": nzp.fields.curvature_directions(surface),
        "strokes": nzp.fields.from_strokes(surface, [stroke], symmetry=2),
        "strokes-flow": nzp.fields.from_strokes(surface, [stroke], symmetry=1),
    }
    return _FIELDS.setdefault(surface.name, fields)


def shared_edge_midpoints(F):
    """Faces a, b sharing an edge of the index array F (faces, or uv faces: edges inside a
    chart), and barycentrics of that edge's midpoint in each."""
    e = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    fid = np.repeat(np.arange(len(F)), 3)
    order = np.lexsort((e[:, 1], e[:, 0]))
    e, fid = e[order], fid[order]
    same = (e[1:] == e[:-1]).all(axis=1)
    a, b, ends = fid[:-1][same], fid[1:][same], e[:-1][same]

    def bary(face):
        B = np.zeros((len(face), 3))
        B[F[face] == ends[:, :1]] = 0.5
        B[F[face] == ends[:, 1:]] = 0.5
        return B

    return a, bary(a), b, bary(b)


def edge_midpoint_values(surface, field):
    """The field at the midpoint of every interior edge, evaluated from each of its two faces."""
    a, ba, b, bb = shared_edge_midpoints(surface.faces)
    return field.at(a, ba), field.at(b, bb)


def test_fields_are_unit_and_tangent(surface):
    s = nzp.samples.random_points(surface, 3000, seed=2)
    for name, field in fields_of(surface).items():
        d = field.at(s.face, s.barycentrics)
        assert np.allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12), name
        assert np.abs(np.einsum("ij,ij->i", d, s.normals)).max() < 1e-9, name
        assert np.allclose(np.linalg.norm(field.vectors, axis=1), 1.0), name


def test_fields_are_continuous_across_edges(surface):
    # both faces of an edge interpolate the same two vertex vectors: equal up to rounding for
    # flows; line fields may flip only across the cuts their singularities force
    for name, field in fields_of(surface).items():
        da, db = edge_midpoint_values(surface, field)
        dots = np.einsum("ij,ij->i", da, db)
        if field.symmetry == 1:
            assert dots.min() > 1 - 1e-9, name
        else:
            assert np.abs(dots).min() > 1 - 1e-9, name


def test_smooth_line_field_is_combed_without_flips():
    # a torus's principal directions have no singularities: combing leaves no flip at all
    torus = nzp.load_surface(bundled_mesh("torus"))
    field = nzp.fields.curvature_directions(torus, "min")
    da, db = edge_midpoint_values(torus, field)
    assert np.einsum("ij,ij->i", da, db).min() > 1 - 1e-9


def test_curvature_directions_on_a_torus():
    torus = nzp.load_surface(bundled_mesh("torus"))  # axis y, tube around the ring
    s = nzp.samples.random_points(torus, 3000, seed=1)
    p = s.positions
    around_axis = np.c_[p[:, 2], np.zeros(len(p)), -p[:, 0]]
    around_axis /= np.linalg.norm(around_axis, axis=1, keepdims=True)
    d_min = nzp.fields.curvature_directions(torus, "min").at(s.face, s.barycentrics)
    d_max = nzp.fields.curvature_directions(torus, "max").at(s.face, s.barycentrics)
    # min curvature runs along the parallels, max around the tube
    assert np.percentile(np.abs(np.einsum("ij,ij->i", d_min, around_axis)), 1) > 0.999
    assert np.percentile(np.abs(np.einsum("ij,ij->i", d_max, around_axis)), 99) < 0.01


def test_axis_field_is_the_projected_axis():
    vase = nzp.load_surface(bundled_mesh("vase"))
    axis = np.array([1.0, 0.0, 0.0])
    field = nzp.fields.from_axis(vase, axis)
    n = vase.vertex_normals
    proj = axis - (n @ axis)[:, None] * n
    strong = np.linalg.norm(proj, axis=1) > 0.05
    expect = proj[strong] / np.linalg.norm(proj[strong], axis=1, keepdims=True)
    assert np.allclose(field.vectors[strong], expect, atol=1e-12)


def test_stroke_on_a_plane_gives_a_uniform_field():
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    V, F = plane.vertices, plane.faces
    u = V[F[0, 1]] - V[F[0, 0]]
    u /= np.linalg.norm(u)
    c = V.mean(axis=0)
    stroke = np.array([c - 2 * u, c, c + 2 * u])
    for symmetry in (1, 2):
        d = nzp.fields.from_strokes(plane, [stroke], symmetry=symmetry).at_faces()
        assert (d @ u).min() > 0.9999, symmetry  # along the stroke, the way it was drawn


def test_strokes_steer_a_line_field_locally():
    # two crossing-free strokes in different directions on the sphere: near each stroke the field
    # follows it, and the solve interpolates in between
    sphere = nzp.load_surface(bundled_mesh("sphere"))
    t = np.linspace(-0.5, 0.5, 20)
    equator = np.c_[np.cos(t), np.sin(t), np.zeros_like(t)]       # runs along +y at x = 1
    meridian = np.c_[-np.cos(t), np.zeros_like(t), np.sin(t)]     # runs along +z at x = -1
    field = nzp.fields.from_strokes(sphere, [equator, meridian], symmetry=2)
    loc = sphere.locate(np.array([[1.0, 0, 0], [-1.0, 0, 0]]))
    d = field.at(loc.face, loc.barycentrics)
    assert abs(d[0, 1]) > 0.98 and abs(d[1, 2]) > 0.98


def test_field_input_errors():
    plane = nzp.load_surface(bundled_mesh("tilted_plane"))
    with pytest.raises(ValueError, match="strokes is empty"):
        nzp.fields.from_strokes(plane, [])
    with pytest.raises(ValueError, match=r"stroke 0 must be a \(k, 3\) array with k >= 2 points, got shape \(1, 3\)"):
        nzp.fields.from_strokes(plane, [[[0, 0, 0]]])
    with pytest.raises(ValueError, match="stroke 1 holds NaN"):
        nzp.fields.from_strokes(plane, [[[0, 0, 0], [1, 0, 0]], [[0, 0, 0], [np.nan, 0, 0]]])
    with pytest.raises(ValueError, match="symmetry must be 1"):
        nzp.fields.from_strokes(plane, [[[0, 0, 0], [1, 0, 0]]], symmetry=3)
    with pytest.raises(ValueError, match="axis must be a finite non-zero 3-vector"):
        nzp.fields.from_axis(plane, (0, 0, 0))
    with pytest.raises(ValueError, match="which must be 'max' or 'min'"):
        nzp.fields.curvature_directions(plane, "mean")
    field = nzp.fields.from_axis(plane, (1, 0, 0))
    with pytest.raises(ValueError, match="face indices must be in"):
        field.at(np.array([len(plane.faces)]), np.array([[1.0, 0, 0]]))
    with pytest.raises(ValueError, match="vectors must have shape"):
        nzp.fields.from_vectors(plane, np.zeros((3, 3)))


@pytest.mark.parametrize("lines", [False, True])
def test_corner_uv_jacobians_are_continuous_inside_charts(lines):
    """Interpolated per-corner Jacobians agree at the midpoint of every uv edge inside a chart
    (per-face ones step there: up to 30 % on the capsule's caps; a line field also at the few
    edges beside its singularities, where it turns by 90°), keep each face's handedness and
    sign (a line field's faces may carry J or -J), and stay near each face's own Jacobian."""
    cap = nzp.load_surface(bundled_mesh("capsule_uv"))
    field = None
    if lines:
        points = nzp.samples.random_points(cap, 12, seed=5).positions
        field = nzp.fields.from_strokes(cap, [points[np.argsort(points[:, 0])]], symmetry=2)
    Jf = nzp.fields.uv_jacobians(cap, field)
    Jc = nzp.fields.corner_uv_jacobians(cap, field)
    assert Jc.shape == (len(cap.faces), 3, 2, 2) and np.isfinite(Jc).all()
    a, ba, b, bb = shared_edge_midpoints(cap.uv_faces)
    at = nzp.fields.jacobians_at
    ja, jb = at(Jc, a, ba), at(Jc, b, bb)
    scale = np.linalg.norm(Jf[a], axis=(1, 2))
    if lines:  # across a comb cut the two faces carry opposite signs
        s = np.sign(np.einsum("kij,kij->k", ja, jb))
        jb = jb * s[:, None, None]
    jump = np.linalg.norm(ja - jb, axis=(1, 2)) / scale
    # a line field's singularities turn it by 90° between neighbours: a few edges there only
    assert np.mean(jump > 1e-9) < (1e-3 if lines else 1e-12), np.sort(jump)[-5:]
    step = np.linalg.norm(Jf[a] - Jf[b] * (np.sign(np.einsum("kij,kij->k", Jf[a], Jf[b]))[:, None, None]
                                          if lines else 1), axis=(1, 2)) / scale
    assert step.max() > 0.1  # what the per-face Jacobians do at the same edges
    centre = at(Jc, np.arange(len(Jf)), np.full((len(Jf), 3), 1 / 3))
    assert (np.einsum("kij,kij->k", centre, Jf) > 0).all()
    assert np.all(np.sign(np.linalg.det(centre)) == np.sign(np.linalg.det(Jf)))
    # the caps' faces differ most near the poles; elsewhere the mean is within a few per cent
    rel = np.linalg.norm(centre - Jf, axis=(1, 2)) / np.linalg.norm(Jf, axis=(1, 2))
    mild = cap.uv_distortion()["angle"] <= 1.2
    assert np.median(rel[mild]) < 0.02 and rel.max() < 0.5, (np.median(rel[mild]), rel.max())


def test_jacobians_at_takes_faces_or_corners():
    J = np.arange(8.0).reshape(2, 2, 2)
    assert np.array_equal(nzp.fields.jacobians_at(J, [1, 0], np.full((2, 3), 1 / 3)), J[[1, 0]])
    Jc = np.stack([J, 2 * J, 3 * J], axis=1)  # corners of face k: J[k], 2 J[k], 3 J[k]
    assert np.allclose(nzp.fields.jacobians_at(Jc, [1], [[0.5, 0.5, 0.0]]), 1.5 * J[[1]])
    with pytest.raises(ValueError, match=r"\(m, 3, 2, 2\) per corner"):
        nzp.fields.jacobians_at(np.zeros((2, 2, 2, 2)), [0], [[1, 0, 0]])


def test_a_face_unlike_its_neighbours_keeps_its_own_uv_jacobian():
    """A quad whose uvs are a square but whose second triangle is a sliver in 3D: the sliver's
    map is its own (a quarter of the other's area factor), so its corners keep its Jacobian
    rather than the mean, which its large neighbour dominates."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.55, 0.55, 0]], float)
    uv = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], float)
    s = nzp.Surface(V, [[0, 1, 2], [1, 3, 2]], uvs=uv, uv_faces=[[0, 1, 2], [1, 3, 2]])
    Jf = nzp.fields.uv_jacobians(s)
    assert abs(np.linalg.det(Jf[1])) < 0.15 * abs(np.linalg.det(Jf[0]))
    Jc = nzp.fields.corner_uv_jacobians(s)
    centre = nzp.fields.jacobians_at(Jc, [0, 1], np.full((2, 3), 1 / 3))
    assert np.allclose(centre[1], Jf[1], atol=1e-12)
    assert np.linalg.norm(centre[0] - Jf[0]) < 0.1 * np.linalg.norm(Jf[0])
