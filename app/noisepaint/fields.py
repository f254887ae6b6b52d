"""Direction fields on surfaces: where anisotropic surface noise points.

>>> import noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("torus"))
>>> field = nzp.fields.from_axis(surface, axis=(0, 0, 1))
>>> s = nzp.samples.random_points(surface, 1000)
>>> d = field.at(s.face, s.barycentrics)        # unit tangent vectors, (1000, 3)
>>> bool(abs((d * s.normals).sum(axis=1)).max() < 1e-9)
True

A field stores one unit tangent vector per vertex and interpolates it linearly over each face,
projected to the interpolated (shading) normal's tangent plane — so along an edge both faces see
the same two vertex vectors, and the field is continuous across edges. ``symmetry`` is 1 for
flows (a vector) and 2 for line fields (a direction up to sign, as straw or hair); line fields are
"combed" (vertex signs chosen to agree with their neighbours' along a spanning tree) so that a
smooth line field has no sign flips between neighbouring faces, except across the cuts that
half-index singularities force.

Smooth fields from sparse constraints minimise a connection-aware smoothness energy: each vertex
has a tangent frame, a vector is the complex number u = exp(i·n·θ) in its frame (n the symmetry),
and for every edge (i, j) the discrete Levi-Civita connection r_ij = exp(i·n·(φ_j − φ_i)) — φ the
angle of the edge in each endpoint's frame — compares neighbours:
E(u) = Σ_edges |u_j − r_ij u_i|² + Σ_constraints λ_c |u_c − g_c|², one sparse Hermitian solve
(scipy.sparse). Singularities are allowed (the solution's zeros); the result is normalised.
"""
from __future__ import annotations

import numpy as np

__all__ = ["DirectionField", "from_axis", "curvature_directions", "from_strokes", "from_vectors", "for_layers",
           "uv_frames", "uv_jacobians", "corner_uv_jacobians", "jacobians_at"]


class DirectionField:
    """Unit tangent vectors per vertex of `surface`, interpolated to any surface sample."""

    def __init__(self, surface, vectors, symmetry: int = 1, *, comb: bool = True):
        if symmetry not in (1, 2):
            raise ValueError(f"symmetry must be 1 (flow) or 2 (lines), got {symmetry!r}")
        vec = np.asarray(vectors, dtype=np.float64)
        if vec.shape != surface.vertices.shape:
            raise ValueError(f"vectors must have shape {surface.vertices.shape} (one per vertex), got {vec.shape}")
        if not np.isfinite(vec).all():
            raise ValueError("vectors must be finite (NaN or infinite values received)")
        self.surface = surface
        self.symmetry = symmetry
        self.vectors = _tangent_unit(vec, surface.vertex_normals, surface.vertex_frames())
        if symmetry == 2 and comb:
            self.vectors = _comb(surface, self.vectors)

    def at(self, face, barycentrics) -> np.ndarray:
        """(k, 3) unit vectors tangent to the shading normal at (face, barycentrics)."""
        s = self.surface
        face = np.asarray(face, dtype=np.int64)
        bary = np.asarray(barycentrics, dtype=np.float64)
        if face.ndim != 1 or bary.shape != (len(face), 3):
            raise ValueError(f"face must be (k,) and barycentrics (k, 3); got {face.shape} and {bary.shape}")
        if len(face) and (face.min() < 0 or face.max() >= len(s.faces)):
            raise ValueError(f"face indices must be in [0, {len(s.faces) - 1}]")
        corners = self.vectors[s.faces[face]]  # (k, 3, 3)
        n = s.shading_normals(face, bary)
        d = np.einsum("kc,kcd->kd", bary, corners)
        d -= np.einsum("kd,kd->k", d, n)[:, None] * n
        if self.symmetry == 2:
            # lines: blend the corners' line tensors (sign-free, so continuous as lines even
            # across comb cuts and near singularities), in double angles in a tangent frame,
            # then take the sign of the combed vector blend
            from .surface import reference_tangents, tangent_frames

            fr = tangent_frames(reference_tangents(n), n)
            ang = np.arctan2(np.einsum("kcd,kd->kc", corners, fr[:, 1]), np.einsum("kcd,kd->kc", corners, fr[:, 0]))
            z = np.einsum("kc,kc->k", bary, np.exp(2j * ang))
            half = 0.5 * np.angle(z)
            line = np.cos(half)[:, None] * fr[:, 0] + np.sin(half)[:, None] * fr[:, 1]
            sign = np.where(np.einsum("kd,kd->k", line, d) < 0, -1.0, 1.0)
            ok = np.abs(z) > 1e-9
            d[ok] = (sign[:, None] * line)[ok]
        length = np.linalg.norm(d, axis=1)
        weak = ~(length > 1e-9)
        if weak.any():  # at a singularity the blend vanishes: take the nearest corner's vector
            nearest = corners[np.flatnonzero(weak), np.argmax(bary[weak], axis=1)]
            nn = n[weak]
            nearest -= np.einsum("kd,kd->k", nearest, nn)[:, None] * nn
            d[weak] = nearest
            length[weak] = np.linalg.norm(nearest, axis=1)
        still = ~(length > 1e-12)
        if still.any():
            from .surface import reference_tangents

            t = reference_tangents(n[still])
            t -= np.einsum("kd,kd->k", t, n[still])[:, None] * n[still]
            d[still] = t
            length[still] = np.linalg.norm(t, axis=1)
        return d / length[:, None]

    def at_faces(self) -> np.ndarray:
        """(m, 3) vectors at the face centroids."""
        m = len(self.surface.faces)
        return self.at(np.arange(m), np.full((m, 3), 1.0 / 3.0))


def _tangent_unit(vec: np.ndarray, normals: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Project to the tangent planes and normalise; vanishing vectors take the frame's t."""
    v = vec - np.einsum("ij,ij->i", vec, normals)[:, None] * normals
    length = np.linalg.norm(v, axis=1)
    bad = ~(length > 1e-12)
    v[bad] = frames[bad, 0]
    length[bad] = 1.0
    return v / length[:, None]


def _comb(surface, vectors: np.ndarray) -> np.ndarray:
    """Flip line-field vectors so that neighbours agree along a breadth-first spanning tree
    (weighted by agreement, so the cuts fall where the field turns fastest)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree

    E = surface.edges
    nv = len(vectors)
    agree = np.abs(np.einsum("ij,ij->i", vectors[E[:, 0]], vectors[E[:, 1]]))
    # minimum spanning tree of (2 - |agreement|): the tree keeps the edges where the lines agree best
    graph = coo_matrix((2.0 - agree, (E[:, 0], E[:, 1])), shape=(nv, nv)).tocsr()
    tree = minimum_spanning_tree(graph)
    tree = tree + tree.T
    out = vectors.copy()
    seen = np.zeros(nv, bool)
    for root in range(nv):
        if seen[root]:
            continue
        order, pred = breadth_first_order(tree, root, directed=False, return_predecessors=True)
        seen[order] = True
        for v in order[1:]:  # parents come before children in BFS order
            p = pred[v]
            if out[v] @ out[p] < 0:
                out[v] = -out[v]
    return out


def _angles(frames: np.ndarray, vec: np.ndarray) -> np.ndarray:
    return np.arctan2(np.einsum("ij,ij->i", vec, frames[:, 1]), np.einsum("ij,ij->i", vec, frames[:, 0]))


def solve_rosy(surface, symmetry: int, *, fixed=None, fixed_vectors=None, soft=None, soft_vectors=None,
               soft_weights=None) -> np.ndarray:
    """Smoothest n-RoSy field (per-vertex unit vectors) under hard and soft constraints.

    ``fixed``: vertex indices whose vectors ``fixed_vectors`` are kept exactly. ``soft``: vertex
    indices (repeats allowed) pulled towards ``soft_vectors`` with ``soft_weights`` (an edge has
    weight 1). Components with no constraint get the frame's t vector.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    nv = len(surface.vertices)
    frames = surface.vertex_frames()
    n = symmetry
    E = surface.edges
    X = surface.vertices
    ev = X[E[:, 1]] - X[E[:, 0]]
    phi_i = _angles(frames[E[:, 0]], ev)
    phi_j = _angles(frames[E[:, 1]], ev)
    r = np.exp(1j * n * (phi_j - phi_i))
    w = np.ones(len(E))
    i, j = E[:, 0], E[:, 1]
    diag = np.bincount(i, w, nv) + np.bincount(j, w, nv)
    rhs = np.zeros(nv, complex)
    if soft is not None and len(soft):
        soft = np.asarray(soft, np.int64)
        sw = np.asarray(soft_weights, np.float64)
        g = np.exp(1j * n * _angles(frames[soft], np.asarray(soft_vectors, np.float64)))
        diag += np.bincount(soft, sw, nv)
        np.add.at(rhs, soft, sw * g)
    A = sp.coo_matrix((np.concatenate([-w * np.conj(r), -w * r, diag + 1e-9]),
                       (np.concatenate([i, j, np.arange(nv)]), np.concatenate([j, i, np.arange(nv)]))),
                      shape=(nv, nv)).tocsr()
    u = np.zeros(nv, complex)
    free = np.ones(nv, bool)
    if fixed is not None and len(fixed):
        fixed = np.asarray(fixed, np.int64)
        u[fixed] = np.exp(1j * n * _angles(frames[fixed], np.asarray(fixed_vectors, np.float64)))
        free[fixed] = False
    if free.any():
        Aff = A[free][:, free].tocsc()
        b = rhs[free] - A[free][:, ~free] @ u[~free]
        u[free] = spsolve(Aff, b)
    theta = np.angle(u) / n
    vec = np.cos(theta)[:, None] * frames[:, 0] + np.sin(theta)[:, None] * frames[:, 1]
    none = ~(np.abs(u) > 1e-12)
    vec[none] = frames[none, 0]
    return vec


def from_vectors(surface, vectors, symmetry: int = 1) -> DirectionField:
    """A field from given per-vertex vectors (projected to the tangent planes)."""
    return DirectionField(surface, vectors, symmetry)


def from_axis(surface, axis=(0.0, 1.0, 0.0), symmetry: int = 1) -> DirectionField:
    """A global axis projected to the tangent planes. Where the axis is within ~3° of the normal
    (poles) the projection carries no direction; there the field is filled in smoothly."""
    a = np.asarray(axis, dtype=np.float64)
    if a.shape != (3,) or not np.isfinite(a).all() or not np.linalg.norm(a) > 0:
        raise ValueError(f"axis must be a finite non-zero 3-vector, got {axis!r}")
    a = a / np.linalg.norm(a)
    n = surface.vertex_normals
    proj = a[None, :] - (n @ a)[:, None] * n
    strong = np.linalg.norm(proj, axis=1) > 0.05
    vec = proj.copy()
    if not strong.all():
        vec = solve_rosy(surface, symmetry, fixed=np.flatnonzero(strong), fixed_vectors=proj[strong])
        vec[strong] = proj[strong]
    return DirectionField(surface, vec, symmetry, comb=False)


def curvature_directions(surface, which: str = "max", radius: int = 5) -> DirectionField:
    """Principal curvature directions (libigl), a line field (symmetry 2).

    ``which``: "max" (across ridges, around a cylinder) or "min" (along them). Where the surface
    is nearly umbilic or flat the principal directions are noise; each vertex's direction is
    therefore a soft constraint weighted by its curvature anisotropy |k1 − k2| relative to the
    mesh's median, and the smoothness energy fills the weak regions in.
    """
    import igl

    if which not in ("max", "min"):
        raise ValueError(f"which must be 'max' or 'min', got {which!r}")
    if isinstance(radius, bool) or not isinstance(radius, (int, np.integer)) or not 1 <= radius <= 50:
        raise ValueError(f"radius must be an integer in [1, 50] (in average edge lengths), got {radius!r}")
    pd1, pd2, k1, k2, bad = igl.principal_curvature(surface.vertices, surface.faces, int(radius))
    d = np.asarray(pd1 if which == "max" else pd2, np.float64)
    aniso = np.abs(np.asarray(k1) - np.asarray(k2))
    ok = np.isfinite(d).all(axis=1) & np.isfinite(aniso)
    if len(bad):
        ok[np.asarray(bad, np.int64)] = False
    scale = np.median(aniso[ok]) if ok.any() else 0.0
    if not scale > 0:  # a plane: no principal directions anywhere
        return from_axis(surface, (1.0, 0.0, 0.0), symmetry=2)
    weight = 100.0 * np.clip(aniso / scale, 0.0, 1.0) ** 2
    idx = np.flatnonzero(ok & (weight > 1e-6))
    vec = solve_rosy(surface, 2, soft=idx, soft_vectors=d[idx], soft_weights=weight[idx])
    return DirectionField(surface, vec, 2)


def from_strokes(surface, strokes, symmetry: int = 2, weight: float = 100.0) -> DirectionField:
    """A smooth field following painted strokes.

    ``strokes``: a list of polylines, each a (k, 3) array of points on or near the surface
    (k ≥ 2), drawn in the direction the field should take. Each segment pulls the vertices of
    the face under its midpoint towards its direction (weight `weight` times the barycentric
    weight; an edge of the mesh has weight 1); everything else follows from the smoothness energy.
    """
    if symmetry not in (1, 2):
        raise ValueError(f"symmetry must be 1 (flow) or 2 (lines), got {symmetry!r}")
    if not (np.isfinite(weight) and weight > 0):
        raise ValueError(f"weight must be a positive number, got {weight!r}")
    if strokes is None or len(strokes) == 0:
        raise ValueError("strokes is empty: give at least one polyline of two or more points")
    mids, dirs = [], []
    for k, stroke in enumerate(strokes):
        p = np.asarray(stroke, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
            raise ValueError(f"stroke {k} must be a (k, 3) array with k >= 2 points, got shape {p.shape}")
        if not np.isfinite(p).all():
            raise ValueError(f"stroke {k} holds NaN or infinite points")
        seg = np.diff(p, axis=0)
        keep = np.linalg.norm(seg, axis=1) > 0
        mids.append(0.5 * (p[1:] + p[:-1])[keep])
        dirs.append(seg[keep])
    mids, dirs = np.concatenate(mids), np.concatenate(dirs)
    if len(mids) == 0:
        raise ValueError("every stroke has zero length")
    loc = surface.locate(mids)
    corners = surface.faces[loc.face]  # (s, 3)
    soft = corners.ravel()
    soft_vectors = np.repeat(dirs, 3, axis=0)
    soft_weights = weight * loc.barycentrics.ravel()
    keep = soft_weights > 0
    n = surface.vertex_normals[soft[keep]]
    sv = soft_vectors[keep] - np.einsum("ij,ij->i", soft_vectors[keep], n)[:, None] * n
    vec = solve_rosy(surface, symmetry, soft=soft[keep], soft_vectors=sv, soft_weights=soft_weights[keep])
    field = DirectionField(surface, vec, symmetry)
    if symmetry == 2:  # lines have no sign; still, point them the way the strokes were drawn
        agreement = np.sum(soft_weights[keep] * np.einsum("ij,ij->i", field.vectors[soft[keep]], sv))
        if agreement < 0:
            field.vectors = -field.vectors
    return field


def for_layers(surface, directions, layers, domain: str):
    """The direction field a stack of layers needs in `domain`, or None.

    `directions`: a :class:`DirectionField`, a 3-vector axis (projected to the tangent planes), or
    None — then surface noise follows the y axis and uv noise its charts' u axis. Solid and
    triplanar noise and stacks of isotropic layers need none.
    """
    if domain in ("solid", "triplanar") or not layers.anisotropic:  # triplanar keeps each plane's angle
        return None
    if directions is None:
        if domain == "uv":
            return None  # uv noise follows the charts' u axis (Surface.uv_frames)
        directions = (0.0, 1.0, 0.0)
    if isinstance(directions, DirectionField):
        return directions
    axis = np.asarray(directions, dtype=np.float64)
    if axis.shape != (3,) or not np.isfinite(axis).all() or not np.linalg.norm(axis) > 0:
        raise ValueError(f"directions must be a DirectionField or a nonzero 3-vector axis, got {directions!r}")
    return from_axis(surface, axis=tuple(axis))


def uv_frames(surface, field=None):
    """(m, 3, 3) per-face frames (t, b, n) for uv noise: t along `field` at the face centroid, or
    (no field) the surface's own uv frames, t along the image of the u axis."""
    if field is None:
        return surface.uv_frames()
    from .surface import tangent_frames

    return tangent_frames(field.at_faces(), surface.face_normals)


def uv_jacobians(surface, field=None) -> np.ndarray:
    """(m, 2, 2) per-face uv Jacobians d(tangent frame)/d(u, v) in the frames of :func:`uv_frames`:
    what uv noise's distortion compensation takes (GaborNoise.uv(jacobians=...))."""
    return surface.uv_jacobians(uv_frames(surface, field))[0]


def corner_uv_jacobians(surface, field=None) -> np.ndarray:
    """(m, 3, 2, 2) uv Jacobians per face corner: at each uv vertex the area-weighted mean of its
    faces' :func:`uv_jacobians`, so that :func:`jacobians_at` interpolates them continuously
    across the faces of a chart (per-face Jacobians step at every edge, and the kernels that
    straddle an edge change shape there). A line field's faces may carry J or -J (its two signs):
    each face enters the mean in the sign that agrees with the vertex's first face, and takes it
    back in its own. A corner whose mean has no area, or is mirrored against its face (a folded
    chart), keeps the face's own Jacobian; so, gradually, does one whose face's map differs from
    the mean by 40-80 % of its size or more.
    """
    Jf = uv_jacobians(surface, field)
    m = len(Jf)
    UF = surface.uv_faces
    ok = np.isfinite(Jf).all(axis=(1, 2))
    J0 = np.where(ok[:, None, None], Jf, 0.0)
    w = np.where(ok, surface.face_areas, 0.0)
    corner_face = np.repeat(np.arange(m), 3)
    uvv = UF.ravel()
    n_uv = len(surface.uvs)

    def agree(A, B):  # +1 or -1 per row: the sign of B that agrees with A (Frobenius product)
        return np.where(np.einsum("kij,kij->k", A, B) < 0, -1.0, 1.0)

    lines = field is not None and field.symmetry == 2
    flip = np.ones(3 * m)
    if lines:
        first = np.full(n_uv, m - 1)
        np.minimum.at(first, uvv, corner_face)  # the lowest face index at each uv vertex
        flip = agree(J0[first[uvv]], J0[corner_face])
    acc = np.zeros((n_uv, 4))
    for k in range(4):
        acc[:, k] = np.bincount(uvv, w[corner_face] * flip * J0[corner_face].reshape(-1, 4)[:, k], n_uv)
    total = np.bincount(uvv, w[corner_face], n_uv)
    with np.errstate(invalid="ignore", divide="ignore"):
        Jv = (acc / total[:, None]).reshape(n_uv, 2, 2)
    Jc = Jv[uvv]
    if lines:
        Jc = Jc * agree(J0[corner_face], Jc)[:, None, None]
    # a face whose map differs from the mean by 40-80 % of its size or more (a sliver, a patch of
    # another density) keeps its own Jacobian at that corner, blended in between: its map is
    # genuinely its own, and the mean would misstate the frequency on it. Compared as the
    # symmetric factors S of J = R S, which a direction field turning between faces (R) leaves alone
    Jfc = J0[corner_face]
    Sc, Sf = _stretch_factor(Jc), _stretch_factor(Jfc)
    with np.errstate(invalid="ignore", divide="ignore"):
        differs = np.linalg.norm(Sc - Sf, axis=(1, 2)) / np.linalg.norm(Sf, axis=(1, 2))
    own = np.clip((differs - 0.4) / 0.4, 0.0, 1.0)[:, None, None]
    Jc = (1.0 - own) * Jc + own * Jfc
    det_c = Jc[:, 0, 0] * Jc[:, 1, 1] - Jc[:, 0, 1] * Jc[:, 1, 0]
    det_f = np.repeat(J0[:, 0, 0] * J0[:, 1, 1] - J0[:, 0, 1] * J0[:, 1, 0], 3)
    good = np.isfinite(det_c) & (det_c * det_f > 0) & (np.abs(det_c) > 1e-6 * np.abs(det_f))
    Jc[~good] = Jf[corner_face[~good]]
    return Jc.reshape(m, 3, 2, 2)


def _stretch_factor(J):
    """(n, 2, 2) symmetric positive S = sqrt(J^T J) of the polar decomposition J = R S:
    S = (G + sqrt(det G) I) / sqrt(tr G + 2 sqrt(det G)) for G = J^T J (Cayley-Hamilton)."""
    G = np.einsum("kai,kaj->kij", J, J)
    r = np.sqrt(np.maximum(G[:, 0, 0] * G[:, 1, 1] - G[:, 0, 1] * G[:, 1, 0], 0.0))
    S = G + r[:, None, None] * np.eye(2)
    with np.errstate(invalid="ignore", divide="ignore"):
        return S / np.sqrt(G[:, 0, 0] + G[:, 1, 1] + 2 * r)[:, None, None]


def jacobians_at(jacobians, face, barycentrics) -> np.ndarray:
    """(n, 2, 2) uv Jacobians at surface samples from per-face (m, 2, 2) ones, taken as they are,
    or per-corner (m, 3, 2, 2) ones (:func:`corner_uv_jacobians`), interpolated linearly."""
    J = np.asarray(jacobians, dtype=np.float64)
    face = np.asarray(face)
    if J.ndim == 3:
        return J[face]
    if J.ndim != 4 or J.shape[1:] != (3, 2, 2):
        raise ValueError(f"uv Jacobians must be (m, 2, 2) per face or (m, 3, 2, 2) per corner, got {J.shape}")
    b = np.asarray(barycentrics, dtype=np.float64)
    out = b[:, 0, None, None] * J[face, 0]
    out += b[:, 1, None, None] * J[face, 1]
    out += b[:, 2, None, None] * J[face, 2]
    return out
