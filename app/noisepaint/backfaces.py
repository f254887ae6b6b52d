"""When a view of a surface may skip the faces turned away from it.

Software OpenGL spends a render setting up triangles; skipping those turned away from the camera
(back-face culling) removes about half of them. It is exact when no ray from the camera meets the
back of a face before anything else.

The argument, by winding numbers. Close each hole of the surface with a cap (its boundary loop
triangulated within its outline). If the capped surface is closed, wound alike and turned outward,
its winding number w is 0 outside and never negative, and crossing a face along its normal lowers
w by one. A ray from a camera outside (w = 0) that meets the back of a face first, crossing it along
its normal, must have w ≥ 1 just before that face: it has crossed a cap against the cap's normal on
the way, before any face. Hence culling is exact while the whole box lies beyond the near plane
(the camera outside it, nothing clipped) and, at every pixel, the ray meets a face before any cap:
a cap whose plane the camera is behind cannot be crossed against its normal, and for those turned
towards the camera one ray per pixel over them settles it. A closed surface has no caps; a scan
open at its base (the Stanford bunny) is culled wherever its holes are out of sight.

The assumption is the one any outward-turned surface makes: it does not pass through itself (nor
through its caps, which is checked), which would leave regions of negative winding.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np


def hole_caps(vertices, faces, components) -> np.ndarray | None:
    """(k, 3, 3) triangles closing each hole of the surface, wound against the faces along its
    boundary loop so that the capped surface is wound alike (each loop triangulated within its
    outline as seen along its vector area, `_ear_clip`), or None when the capped surface would not
    enclose its volume: an edge run twice in one direction or shared by three faces, a boundary
    that touches itself at a vertex, a loop whose outline crosses itself (or of more than
    `_LONGEST_LOOP` edges), a cap that passes through a face (`_caps_clear`), or a piece whose
    capped volume is not positive (turned inward). `components`: each face's piece (m,), or a
    function giving them, called only once the other checks have passed."""
    from .surface import _no_edge_twice

    V = np.asarray(vertices, np.float64)
    F = np.asarray(faces, np.int64)
    n = len(V)
    if not _no_edge_twice(F, n):  # two faces run an edge alike: wound apart, or three on it
        return None
    a, b = F.ravel(), F[:, [1, 2, 0]].ravel()
    # then an edge no face runs back is one whose key (either way round) occurs once
    key = np.minimum(a, b) * n + np.maximum(a, b)
    keys = np.sort(key)
    once = np.ones(len(keys), bool)
    once[1:] &= keys[1:] != keys[:-1]
    once[:-1] &= keys[:-1] != keys[1:]
    single = keys[once]
    boundary = np.zeros(len(key), bool)
    if len(single):
        boundary = single[np.minimum(np.searchsorted(single, key), len(single) - 1)] == key
    ba, bb = a[boundary], b[boundary]  # along each boundary edge, its face's way round
    pieces_of = components if callable(components) else (lambda: components)
    edge_face = np.repeat(np.arange(len(F)), 3)[boundary]
    if len(ba) == 0:
        return np.zeros((0, 3, 3)) if _volumes_positive(V, F, np.asarray(pieces_of()), None, None) else None
    by_start = np.argsort(ba)
    if (np.diff(ba[by_start]) == 0).any():  # a vertex where the boundary touches itself: no one loop
        return None
    # each boundary edge's successor starts where it ends: the edges fall into cycles (the loops)
    at = np.searchsorted(ba[by_start], bb)
    if (at >= len(ba)).any() or (ba[by_start][np.minimum(at, len(ba) - 1)] != bb).any():
        return None
    successor = by_start[at].tolist()
    seen = np.zeros(len(ba), bool)
    caps, pieces = [], []
    for start in range(len(ba)):
        if seen[start]:
            continue
        loop, k = [], start
        while not seen[k]:
            seen[k] = True
            loop.append(k)
            k = successor[k]
        if len(loop) > _LONGEST_LOOP:
            return None
        ring = ba[loop][::-1]  # the cap runs the loop backwards
        triangles = _ear_clip(_outline(V[ring]))
        if triangles is None:
            return None
        caps.append(ring[triangles])
        pieces.append(np.full(len(triangles), edge_face[start]))  # a face along the loop, for its piece
    caps = np.concatenate(caps)
    inner = keys[~once][::2]  # the edges two faces share, once each
    if not _caps_clear(V, F, caps, inner // n, inner % n, single):
        return None
    caps = V[caps]
    components = np.asarray(pieces_of())
    return caps if _volumes_positive(V, F, components, caps, components[np.concatenate(pieces)]) else None


def _caps_clear(V, F, caps, a, b, loops, margin: float = 1e-4) -> bool:
    """Whether no cap triangle (caps: (k, 3) vertex indices) passes through a face: no edge a-b of
    the surface (those two faces share) crosses a cap, and no edge a cap adds inside its loop
    (the loops' edges: keys min * n + max in `loops`) crosses a face, away from their ends (two
    triangles that cross meet along a segment that starts on an edge of one of them). Embree
    rays along the edges, as segments (far distance 1 along the edge's vector); only edges and
    faces that reach the caps' box can cross them."""
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    n = len(V)
    lo, hi = V[caps].reshape(-1, 3).min(axis=0), V[caps].reshape(-1, 3).max(axis=0)
    pad = 1e-9 * float(np.abs(V).max() + 1.0)
    lo, hi = lo - pad, hi + pad
    centre = 0.5 * (lo + hi)

    # each vertex's side of the caps' box, a bit per face of the box (Cohen-Sutherland): an edge or
    # a face whose vertices all lie beyond one face of the box cannot reach the caps
    side = np.zeros(n, np.uint8)
    for axis in range(3):
        side |= (V[:, axis] < lo[axis]).astype(np.uint8) << (2 * axis)
        side |= (V[:, axis] > hi[axis]).astype(np.uint8) << (2 * axis + 1)

    def reach(*corners):
        common = side[corners[0]]
        for c in corners[1:]:
            common = common & side[c]
        return common == 0

    def crossed(triangles, a, b) -> bool:
        if len(triangles) == 0 or len(a) == 0:
            return False
        scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene, np.ascontiguousarray(V[triangles] - centre, dtype=np.float32))
        origin = np.ascontiguousarray(V[a] - centre, dtype=np.float32)
        direction = np.ascontiguousarray(V[b] - V[a], dtype=np.float32)
        t = scene.run(origin, direction, dists=np.ones(len(a), np.float32), output=1)["tfar"]
        return bool(((t > margin) & (t < 1.0 - margin)).any())

    near = reach(a, b)
    if crossed(caps, a[near], b[near]):
        return False
    ca = np.r_[caps[:, 0], caps[:, 1], caps[:, 2]]
    cb = np.r_[caps[:, 1], caps[:, 2], caps[:, 0]]
    key = np.unique(np.minimum(ca, cb) * n + np.maximum(ca, cb))
    key = key[~np.isin(key, loops)]  # a cap's edges inside its loop
    return not crossed(F[reach(F[:, 0], F[:, 1], F[:, 2])], key // n, key % n)


_LONGEST_LOOP = 10_000  # a loop this long takes ear clipping about a second
_MISSED = 1e30  # embree's far distance for a ray that met nothing is 1e37


def _outline(P: np.ndarray) -> np.ndarray:
    """(m, 2) the loop P (m, 3) seen along its vector area (½ Σ p_i × p_i+1, the same for every
    surface the loop bounds), so that it runs counter-clockwise."""
    Q = P - P.mean(axis=0)
    area = 0.5 * np.cross(Q, np.roll(Q, -1, axis=0)).sum(axis=0)
    length = np.linalg.norm(area)
    normal = area / length if length > 0 else np.array([0.0, 0.0, 1.0])
    e1 = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    return np.stack([Q @ e1, Q @ e2], axis=1)


def _ear_clip(P: np.ndarray) -> np.ndarray | None:
    """(m - 2, 3) triangles of the counter-clockwise polygon P (m, 2), by clipping ears (a convex
    corner with no other corner in its triangle), or None when it has none left (its outline
    crosses itself, or its triangles fold over each other). Corners on a straight run are clipped
    last, as triangles of no area.

    Only corners that are not convex can lie in an ear (if any corner does, one of those does), and
    clipping an ear only makes its two neighbours more convex: so the test runs against the
    shrinking set of such corners, and after a clip only the neighbours are looked at again (a
    full pass over the convex corners when nothing else is left to look at)."""
    m = len(P)
    scale = float(np.abs(P).max()) or 1.0
    flat = 1e-12 * scale * scale
    before = list(range(-1, m - 1))
    before[0] = m - 1
    after = list(range(1, m + 1))
    after[-1] = 0
    turn = _cross(P - np.roll(P, 1, axis=0), np.roll(P, -1, axis=0) - P)
    bent = turn <= flat  # not convex: the corners that can lie in an ear
    gone = np.zeros(m, bool)
    # the bent corners binned on a grid of about one a cell: an ear's box looks at its cells only
    lo = P.min(axis=0)
    cells = max(1, int(np.sqrt(bent.sum())))
    size = float((P.max(axis=0) - lo).max()) / cells or 1.0
    where = np.flatnonzero(bent)
    cell = np.minimum((P[where] - lo) // size, cells - 1).astype(np.int64)
    order = np.argsort(cell[:, 1] * cells + cell[:, 0], kind="stable")
    where, key = where[order], (cell[:, 1] * cells + cell[:, 0])[order]
    starts = np.searchsorted(key, np.arange(cells * cells + 1))

    def bent_near(x0, y0, x1, y1):
        i0, j0 = (max(0, min(cells - 1, int((v - o) // size))) for v, o in ((x0, lo[0]), (y0, lo[1])))
        i1, j1 = (max(0, min(cells - 1, int((v - o) // size))) for v, o in ((x1, lo[0]), (y1, lo[1])))
        rows = [where[starts[j * cells + i0]:starts[j * cells + i1 + 1]] for j in range(j0, j1 + 1)]
        found = np.concatenate(rows) if len(rows) > 1 else rows[0]
        return found[bent[found] & ~gone[found]]

    out = []
    left = m
    todo = [int(i) for i in np.flatnonzero(~bent)][::-1]
    full_pass = True  # whether the corners to look at are all the convex ones
    while left > 3:
        if not todo:
            if full_pass:  # a whole pass found no ear: a straight corner, else none at all
                straight = [i for i in range(m) if not gone[i] and abs(turn[i]) <= flat]
                if not straight:
                    return None
                todo = [straight[0]]
                ear_forced = True
            else:
                todo = [i for i in range(m) if not gone[i] and not bent[i]][::-1]
                full_pass = True
                continue
        else:
            ear_forced = False
        i = todo.pop()
        if gone[i]:
            continue
        a, c = before[i], after[i]
        if not ear_forced:
            if bent[i]:
                continue
            pa, pb, pc = P[a], P[i], P[c]
            box_lo, box_hi = np.minimum(np.minimum(pa, pb), pc), np.maximum(np.maximum(pa, pb), pc)
            R = bent_near(box_lo[0], box_lo[1], box_hi[0], box_hi[1])
            R = R[(R != a) & (R != c)]
            if len(R):
                Q = P[R]
                inside = ((_cross(pb - pa, Q - pa) >= -flat) & (_cross(pc - pb, Q - pb) >= -flat) &
                          (_cross(pa - pc, Q - pc) >= -flat))
                if inside.any():
                    continue
        out.append((a, i, c))
        gone[i] = True
        left -= 1
        after[a], before[c] = c, a
        for j in (a, c):  # the neighbours' corners changed
            turn[j] = _cross(P[j] - P[before[j]], P[after[j]] - P[j])
            if bent[j] and turn[j] > flat:
                bent[j] = False
            todo.append(j)
        full_pass = False
    rest = [i for i in range(m) if not gone[i]]
    if len(rest) == 3:
        i = rest[0]
        out.append((before[i], i, after[i]))
    T = np.array(out, np.int64)
    # an outline that crosses itself can still lose all its corners, folding triangles over others
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    areas = _cross(b - a, c - a)
    if not areas.sum() > 0 or np.abs(areas).sum() > areas.sum() * (1 + 1e-9) + flat:
        return None
    return T


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _volumes_positive(V, F, components, caps, piece) -> bool:
    """Whether each piece, with its caps, bounds a volume (`surface.six_volumes`, about the box
    centre) that is positive beyond rounding: a flat sheet and its lid bound none."""
    from .surface import six_volumes

    centre = 0.5 * (V[F].reshape(-1, 3).min(axis=0) + V[F].reshape(-1, 3).max(axis=0))
    pieces = int(np.max(components)) + 1
    volume = np.bincount(components, six_volumes(V[F] - centre), minlength=pieces)
    area = np.bincount(components, np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1),
                       minlength=pieces)
    if caps is not None and len(caps):
        volume += np.bincount(piece, six_volumes(caps - centre), minlength=pieces)
    return bool((volume > 1e-9 * area ** 1.5).all())


class BackFaces:
    """What decides, for a camera, whether the faces turned away from it can show (see the module
    docstring). Made once per surface; :meth:`hidden` costs a few dot products, and a few rays
    where a cap faces the camera."""

    # the pixels (summed over the caps' boxes on the screen) :meth:`hidden` looks at before it gives up
    most_pixels = 250_000

    def __init__(self, surface):
        self.surface = surface
        self.lo, self.hi = (np.asarray(c, np.float64) for c in surface.bounds)
        self.diagonal = float(surface.diagonal)
        self.corners = np.array(np.meshgrid(*zip(self.lo, self.hi), indexing="ij")).reshape(3, -1).T  # the box's 8
        caps = hole_caps(surface.vertices, surface.faces, lambda: surface.face_components)
        self.possible = caps is not None
        self.caps = np.zeros((0, 3, 3)) if caps is None else caps
        self.cap_normals = np.cross(self.caps[:, 1] - self.caps[:, 0], self.caps[:, 2] - self.caps[:, 0])

    def hidden(self, camera, near: float, parallel: bool = False) -> bool:
        """Whether no face turned away from `camera` (a raycast.Camera: position, focal point, view
        up, field of view, pixels) can show at a pixel: the whole box beyond the near plane (at
        depth `near`), and every cap either turned away or, at each pixel over it, behind the
        surface. A parallel view (rays along the view's direction from its near plane) is decided
        by the caps' planes alone."""
        if not self.possible:
            return False
        p = np.asarray(camera.position, np.float64)
        f, r, u, s = camera.basis()
        # the whole box beyond the near plane: the camera outside it, and the near plane cuts nothing
        if not ((self.corners - p) @ f > near).all():
            return False
        if parallel:
            return bool((self.cap_normals @ f >= 0).all())
        facing = np.einsum("ij,ij->i", p - self.caps[:, 0], self.cap_normals) > 0
        return not facing.any() or self._covered(self.caps[facing], p, (f, r, u, s), camera.width, camera.height)

    @cached_property
    def _cap_scene(self):
        """The caps alone as an embree scene (vertices less the surface's centre, as its bvh)."""
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene, np.ascontiguousarray(self.caps - self.surface.centre, dtype=np.float32))
        return scene

    def _covered(self, caps, p, basis, width: int, height: int) -> bool:
        """Whether the surface lies in front of every cap at every pixel centre of the boxes that the
        caps turned to the camera (`caps`, (k, 3, 3)) cover on the screen: then no ray gets in
        through a cap before it meets a face."""
        f, r, u, s = basis
        d = caps - p
        depth = d @ f
        if not (depth > 0).all():  # a cap reaching behind the camera: not worth deciding
            return False
        x = 0.5 * width + (d @ r) / depth / s  # pixel coordinates, as raycast.Camera.directions
        y = 0.5 * height - (d @ u) / depth / s
        x0 = np.clip(np.floor(x.min(axis=1)) - 1, 0, width).astype(np.int64)
        x1 = np.clip(np.ceil(x.max(axis=1)) + 1, 0, width).astype(np.int64)
        y0 = np.clip(np.floor(y.min(axis=1)) - 1, 0, height).astype(np.int64)
        y1 = np.clip(np.ceil(y.max(axis=1)) + 1, 0, height).astype(np.int64)
        if ((x1 - x0) * (y1 - y0)).sum() > self.most_pixels:
            return False
        if not ((x1 > x0) & (y1 > y0)).any():  # every cap off the screen
            return True
        bx, by = int(x0.min()), int(y0.min())  # the boxes' pixels, each once, in the box around them all
        screen = np.zeros((int(y1.max()) - by, int(x1.max()) - bx), bool)
        for a, b, c, e in zip((x0 - bx).tolist(), (x1 - bx).tolist(), (y0 - by).tolist(), (y1 - by).tolist()):
            screen[c:e, a:b] = True
        iy, ix = np.nonzero(screen)
        ix, iy = ix + bx, iy + by
        rays = (f + ((ix + 0.5 - 0.5 * width) * s)[:, None] * r - ((iy + 0.5 - 0.5 * height) * s)[:, None] * u)
        rays = rays.astype(np.float32)
        origin = np.ascontiguousarray(np.broadcast_to((p - self.surface.centre).astype(np.float32), rays.shape))
        # the first cap each ray meets (any cap: one turned away, met first, would mean negative winding)
        t_cap = self._cap_scene.run(origin, rays, query="DISTANCE")
        through = t_cap < _MISSED
        if not through.any():
            return True
        # a face strictly before that cap (float32 on both sides: with a margin)
        blocked = self.surface.bvh.run(np.ascontiguousarray(origin[through]), np.ascontiguousarray(rays[through]),
                                       query="OCCLUDED", dists=(t_cap[through] * (1.0 - 1e-5)).astype(np.float32))
        return bool((blocked >= 0).all())
