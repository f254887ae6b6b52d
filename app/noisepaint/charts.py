"""Projection charts: a uv atlas in seconds for meshes too large for xatlas's charts.

xatlas grows its charts by a cost that weighs normal deviation, roundness and seam length; a
1.3M-face scan takes it well past half an hour. Projection charts scale instead: every face is
projected along one of the six axis directions (±x, ±y, ±z), and faces of one direction that
share edges form a chart.

0. The faces agree in their winding (a Surface turns those wound against their neighbours): a
   flipped face would vote for the opposite axis.
1. A face votes for the axis nearest its normal averaged over two rings of edge neighbours
   (area-weighted), so that noise in a scan's normals does not shatter the charts.
2. It may take an axis only if its own normal lies within 60° of it: its projection then keeps
   its orientation (no mirrored texels) and stretches it at most 1 / cos 60° = 2×.
3. A majority filter, a few rounds: each face takes the axis that most of itself and its edge
   neighbours hold, among those it may take, dissolving one-face islands at chart borders. In a
   noisy scan some faces tilt past 60° from every axis their neighbours hold and would stay
   charts of their own, each paying a gutter: the faces of charts under 16 faces take the axis
   most of their neighbours in larger charts hold where their normal is within 84° of it (the
   projection still keeps their winding; the stretch stays on those few faces).
4. Charts are the connected pieces of one axis (through shared edges). A chart that folds over
   itself along its axis (the two layers of a curl that face the same way) would give two faces
   one texel: the packed atlas is rasterised, and a chart with two distant faces over one texel
   is cut at the depth between them; of two neighbouring faces (an overhang in a scan's noise)
   sharing two texels or more, the one tilted further leaves (see _cut_folds).
5. Each chart is turned to its principal axes (a tighter rectangle) and the rectangles are packed
   on shelves (tallest first) at the largest texel density that fits the square, with a gutter of
   `padding` texels. With a fixed `texels_per_unit`, shelves that do not fit one square go on to
   further squares, the UDIM tiles 1002, 1003, ... (noisepaint.atlas's fast mode hands this
   layout to xatlas's packer, which packs the charts by their shapes.)

>>> import noisepaint as nzp
>>> s = nzp.load_surface(nzp.data.bundled_mesh("torus"))
>>> uvs, uv_faces, info = projection_atlas(s, resolution=512)
>>> uv_faces.shape == s.faces.shape, 0.3 < info["utilization"] < 1.0
(True, True)
"""
from __future__ import annotations

import numpy as np

__all__ = ["projection_atlas", "face_axes", "charts_of"]

# the six projection directions and, for each, the uv basis (e1, e2) with e1 x e2 = the direction,
# so a face facing along it keeps its counter-clockwise winding in uv
_AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float64)
_BASES = np.array([[[0, 1, 0], [0, 0, 1]], [[0, 0, 1], [0, 1, 0]],
                   [[0, 0, 1], [1, 0, 0]], [[1, 0, 0], [0, 0, 1]],
                   [[1, 0, 0], [0, 1, 0]], [[0, 1, 0], [1, 0, 0]]], np.float64)
_MAX_TILT = 0.5          # cos 60°: the least n · axis a face may be projected with
_NOISE_TILT = 0.1        # cos 84°: the least for a face of a tiny chart joining a neighbour's
_SMOOTHING_RINGS = 2     # rings of neighbours the vote's normal is averaged over
_MAJORITY_ROUNDS = 3
_TINY_CHART = 16         # faces: a chart smaller than this is noise to be absorbed
_ABSORB_ROUNDS = 4


def _spread(pairs: np.ndarray, values: np.ndarray) -> np.ndarray:
    """values plus the sum of each face's edge neighbours' values (any trailing shape)."""
    a, b = pairs[:, 0], pairs[:, 1]
    flat = values.reshape(len(values), -1)
    out = flat.copy()
    for k in range(flat.shape[1]):
        out[:, k] += np.bincount(a, flat[b, k], len(values)) + np.bincount(b, flat[a, k], len(values))
    return out.reshape(values.shape)


def face_axes(normals: np.ndarray, areas: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(m,) int: the projection direction (an index into the six axes) of each face (steps 1–3).

    normals : (m, 3) unit face normals; areas : (m,) face areas; pairs : (k, 2) faces sharing an
    edge."""
    allowed = normals @ _AXES.T >= _MAX_TILT  # (m, 6); every unit normal allows at least one
    smooth = normals * areas[:, None]
    for _ in range(_SMOOTHING_RINGS):
        smooth = _spread(pairs, smooth)
    score = np.where(allowed, smooth @ _AXES.T, -np.inf)
    axis = np.argmax(score, axis=1)
    for _ in range(_MAJORITY_ROUNDS):
        votes = _spread(pairs, np.eye(6)[axis])
        votes += 0.5 * np.eye(6)[axis]  # a tie keeps the face's own axis
        axis = np.argmax(np.where(allowed, votes, -1.0), axis=1)
    return _absorb_tiny(axis, normals, pairs)


def _absorb_tiny(axis, normals, pairs):
    """Faces of charts under _TINY_CHART faces take the axis most of their edge neighbours in
    larger charts hold, where their normal allows it (n · axis >= _NOISE_TILT)."""
    allowed = normals @ _AXES.T >= _NOISE_TILT
    for _ in range(_ABSORB_ROUNDS):
        chart = charts_of(axis, pairs)
        tiny = np.bincount(chart)[chart] < _TINY_CHART
        if not tiny.any():
            break
        votes = np.zeros((len(axis), 6))
        for f, g in (pairs.T, pairs[:, ::-1].T):
            keep = tiny[f] & ~tiny[g]  # a tiny chart's face, voted for by a larger chart's face
            np.add.at(votes, (f[keep], axis[g[keep]]), 1.0)
        votes[~allowed] = 0.0
        take = votes.max(axis=1) > 0
        if not take.any():
            break
        axis = np.where(take, np.argmax(votes, axis=1), axis)
    return axis


def charts_of(labels: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(m,) int: the chart of each face: connected pieces of equal label, numbered 0, 1, ..."""
    from . import _core

    same = pairs[labels[pairs[:, 0]] == labels[pairs[:, 1]]]
    return _core.connected_pieces(np.ascontiguousarray(same, np.int64), len(labels))[1]


def _unique_corners(chart: np.ndarray, faces: np.ndarray, n_vertices: int):
    """One uv vertex per (chart, mesh vertex): (its mesh vertex, its chart, uv_faces (m, 3))."""
    key = (chart[:, None].astype(np.int64) * n_vertices + faces).ravel()
    order = np.argsort(key, kind="stable")
    first = np.r_[True, key[order][1:] != key[order][:-1]]
    index = np.empty(len(key), np.int64)
    index[order] = np.cumsum(first) - 1
    keys = key[order][first]
    return keys % n_vertices, keys // n_vertices, index.reshape(faces.shape)


def _projected(vertices, vertex, vchart, chart_axis):
    """Each uv vertex projected along its chart's axis, then turned to the chart's principal
    axes (a rotation: windings are kept), with the chart's lower-left corner at the origin."""
    p = np.einsum("ij,ikj->ik", vertices[vertex], _BASES[chart_axis[vchart]])
    n = len(chart_axis)
    count = np.bincount(vchart, minlength=n).astype(np.float64)
    mean = np.stack([np.bincount(vchart, p[:, k], n) for k in range(2)], axis=1) / count[:, None]
    d = p - mean[vchart]
    sxx, syy, sxy = (np.bincount(vchart, w, n) for w in (d[:, 0] ** 2, d[:, 1] ** 2, d[:, 0] * d[:, 1]))
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    c, s = np.cos(angle)[vchart], np.sin(angle)[vchart]
    q = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
    low = np.stack([np.full(n, np.inf), np.full(n, np.inf)], axis=1)
    high = -low
    for k in range(2):
        np.minimum.at(low[:, k], vchart, q[:, k])
        np.maximum.at(high[:, k], vchart, q[:, k])
    return q - low[vchart], high - low


def _shelves(sizes: np.ndarray, side: int, padding: int, scale: float, tiles: bool):
    """Shelf packing of rectangles `sizes` (world units) at `scale` texels per unit.

    Returns (corner texel (n, 2), tile (n,)) or None when the rectangles do not fit one square of
    `side` texels (with `tiles`, shelves that do not fit go on to the next square). Rectangles go
    tallest first, left to right; a shelf is as tall as its first rectangle."""
    cells = np.ceil(sizes * scale).astype(np.int64) + padding  # each with its gutter above and right
    if cells.max(initial=0) > side - padding:
        return None
    order = np.lexsort((-cells[:, 0], -cells[:, 1]))
    w = cells[order, 0]
    ends = np.cumsum(w)
    corner = np.zeros((len(sizes), 2), np.int64)
    tile = np.zeros(len(sizes), np.int64)
    i, y, t, room = 0, padding, 0, side - padding
    while i < len(order):
        start = ends[i - 1] if i else 0
        j = int(np.searchsorted(ends, start + room, side="right"))  # rectangles i..j-1 on this shelf
        height = int(cells[order[i], 1])
        if y + height > side:
            if not tiles:
                return None
            y, t = padding, t + 1
        rows = order[i:j]
        corner[rows, 0] = padding + ends[i:j] - w[i:j] - start
        corner[rows, 1] = y
        tile[rows] = t
        y += height
        i = j
    return corner, tile


def _fit(sizes: np.ndarray, side: int, padding: int, area: float):
    """The largest texel density (to 1 %) at which the rectangles fit one square, and the packing."""
    hi = side / np.sqrt(area) if area > 0 else 1.0  # every texel used: an upper bound
    lo = hi / 8.0
    while _shelves(sizes, side, padding, lo, False) is None:
        lo /= 2.0
        if lo < 1e-12 * hi:
            raise ValueError(f"{len(sizes)} charts do not fit a {side}² atlas with a {padding}-texel gutter: "
                             "give a larger resolution or a smaller padding")
    while hi / lo > 1.01:
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if _shelves(sizes, side, padding, mid, False) is not None else (lo, mid)
    return lo, _shelves(sizes, side, padding, lo, False)


def _overlapping(faces, uv_faces, uvs, face_tile, side):
    """(f, g): pairs of faces whose uv triangles both contain a texel centre, found by rasterising
    each tile twice at the packing's own scale, once with the lowest face index winning a texel and
    once with the highest. A texel whose winner changes lies inside two triangles, or on the edge
    two neighbours share: pairs with an edge in common are taken as that tie (they lie on either
    side of it), while pairs with one vertex in common can overlap (a chart that wraps round and
    meets itself at a vertex)."""
    from . import _core

    m = len(faces)
    found = []
    texel = uvs[uv_faces] * side  # uvs within the tile: no UDIM offset yet
    texel[..., 1] = side - texel[..., 1]
    for t in range(int(face_tile.max(initial=0)) + 1):
        tri = texel.copy()
        tri[face_tile != t] = np.nan  # the rasteriser skips them
        first, _b, cover, count = _core.rasterize(np.ascontiguousarray(tri), 0, 0, side, side)
        if count == 0:
            continue
        last, _b, _c, _n = _core.rasterize(np.ascontiguousarray(tri[::-1]), 0, 0, side, side)
        both = (cover == 2) & (first != m - 1 - last)
        f, g = first[both].astype(np.int64), (m - 1 - last[both]).astype(np.int64)
        edge = (faces[f][:, :, None] == faces[g][:, None, :]).any(axis=2).sum(axis=1) >= 2
        found.append(np.stack([f[~edge], g[~edge]], axis=1))
    return np.concatenate(found) if found else np.zeros((0, 2), np.int64)


def _cut_folds(surface, chart, labels, pairs, overlapping):
    """The charts refined where they fold over themselves.

    A pair of overlapping faces within a few face widths of each other is a small overhang (noise
    in a scan): where they share two texels or more, the face tilted further from the axis leaves
    its chart, to a chart of its own. Sharing one texel, they are left: the two surface points lie
    within a few faces of each other, so either face's noise serves the texel, and a chart of its
    own would cost a gutter (and move the packing, where new one-texel overlaps would appear). A
    pair farther apart is a curl, two layers of one chart: the chart is cut at the depth along its
    axis halfway between them, which separates the layers there (the first such pair of each
    chart; further ones are found in the next round)."""
    faces, V = surface.faces, surface.vertices
    overlapping, texels = np.unique(overlapping, axis=0, return_counts=True)
    f, g = overlapping.T
    corners = V[faces]
    centroids = corners.mean(axis=1)
    width = np.linalg.norm(corners - centroids[:, None], axis=2).max(axis=1)
    near = np.linalg.norm(centroids[f] - centroids[g], axis=1) < 4.0 * (width[f] + width[g])
    if near.all() and (texels < 2).all():
        return chart, 0
    depth = np.einsum("ij,ij->i", centroids, _AXES[labels])
    tilt = np.einsum("ij,ij->i", surface.face_normals, _AXES[labels])
    key = 2 * chart
    ff, fg = f[~near], g[~near]
    if len(ff):
        _, first = np.unique(chart[ff], return_index=True)
        level = np.full(int(chart.max()) + 1, np.inf)
        level[chart[ff[first]]] = 0.5 * (depth[ff[first]] + depth[fg[first]])
        key = key + (depth > level[chart])
    leaving = np.where(tilt[f] < tilt[g], f, g)[near & (texels >= 2)]
    key[leaving] = 2 * (int(chart.max()) + 1) + leaving  # a key no neighbour shares
    refined = charts_of(key, pairs)
    return refined, int(refined.max()) - int(chart.max())


def projection_atlas(surface, *, resolution: int = 2048, padding: int = 4, texels_per_unit: float = 0.0,
                     max_splits: int = 6):
    """(uvs (k, 2), uv_faces (m, 3), info) of projection charts packed into `resolution`² texels.

    padding : gutter between charts, in texels; texels_per_unit : > 0 fixes the texel density
    (charts that do not fit one square go to further UDIM tiles), else the largest that fits.
    info holds "charts", "atlases", "utilization" (the share of the square's texels inside
    charts, the first tile's with several), "folds_cut" (charts added by cutting folds) and
    "overlapping_texels" (texels inside two faces at `resolution`: lone texels of neighbouring
    faces, see _cut_folds, or folds that `max_splits` rounds did not separate).
    """
    pairs = surface.face_pairs
    labels = face_axes(surface.face_normals, surface.face_areas, pairs)
    chart = charts_of(labels, pairs)
    splits = 0
    for attempt in range(max_splits + 1):
        vertex, vchart, uv_faces = _unique_corners(chart, surface.faces, len(surface.vertices))
        n = int(chart.max()) + 1
        chart_axis = np.zeros(n, np.int64)
        chart_axis[chart] = labels
        local, sizes = _projected(surface.vertices, vertex, vchart, chart_axis)
        if texels_per_unit > 0:
            scale = float(texels_per_unit)
            packed = _shelves(sizes, resolution, padding, scale, True)
            if packed is None:
                raise ValueError(f"a chart is wider than the {resolution}² atlas at {scale:g} texels per unit: "
                                 "give a smaller texels_per_unit")
        else:
            scale, packed = _fit(sizes, resolution, padding, float((sizes[:, 0] * sizes[:, 1]).sum()))
        corner, tile = packed
        uvs = (local * scale + corner[vchart]) / resolution
        overlapping = _overlapping(surface.faces, uv_faces, uvs, tile[chart], resolution)
        if len(overlapping) == 0 or attempt == max_splits:
            break
        chart, cut = _cut_folds(surface, chart, labels, pairs, overlapping)
        if cut == 0:
            break
        splits += cut
    uvs = uvs + np.stack([tile % 10, tile // 10], axis=1)[vchart]
    corners = uvs[uv_faces] * resolution
    d1, d2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    used = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    first = tile[chart] == 0
    return uvs, uv_faces, {"charts": n, "atlases": int(tile.max(initial=0)) + 1,
                           "utilization": float(used[first].sum()) / resolution ** 2,
                           "texels_per_unit": scale, "folds_cut": splits,
                           "overlapping_texels": len(overlapping)}
