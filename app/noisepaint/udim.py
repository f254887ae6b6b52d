"""UDIM tiles of a surface's uvs: the range a bake covers, the faces outside it, moving a layout
into it, and the fraction of the surface a set of baked tiles covers.

UDIM numbers tile (i, j) — u in [i, i + 1), v in [j, j + 1) — as 1001 + i + 10 j, with i from 0
to 9 and j >= 0: uvs below u = 0 or v = 0, or at u >= 10, lie in no tile, and a bake gives their
faces no texels. A face belongs to the tile of its uv centroid, or to the nearest tile when it
hangs over the range's edge (``Surface.uv_tiles``, 0 for none); a face that reaches beyond its
tile's square is baked only inside it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Layout", "layout", "tiles", "face_tiles", "tile_of", "wrap", "coverage", "COLUMNS"]

COLUMNS = 10     # tiles per row: u in [0, 10)
_REACH = 1e-4    # how far (uv units) a face may reach past its tile's square before it counts


def tile_of(uv: np.ndarray) -> np.ndarray:
    """The UDIM tile of each uv point (k, 2); 0 where it lies in none."""
    i, j = np.floor(uv[:, 0]), np.floor(uv[:, 1])
    inside = (i >= 0) & (i < COLUMNS) & (j >= 0)
    return np.where(inside, 1001 + i + COLUMNS * j, 0).astype(np.int64)


def face_tiles(uvs: np.ndarray, uv_faces: np.ndarray) -> np.ndarray:
    """The UDIM tile of each face: the tile of its uv centroid; for a centroid outside the range,
    the nearest tile when the face overlaps it (a face hanging over the range's edge is baked
    where it lies inside), else 0."""
    tri = uvs[uv_faces]
    tile = tile_of(tri.mean(axis=1))
    out = np.flatnonzero(tile == 0)
    if len(out):
        c = tri[out].mean(axis=1)
        i = np.clip(np.floor(c[:, 0]), 0, COLUMNS - 1)
        j = np.maximum(np.floor(c[:, 1]), 0)
        lo, hi = tri[out].min(axis=1), tri[out].max(axis=1)
        overlaps = (lo[:, 0] < i + 1) & (hi[:, 0] > i) & (lo[:, 1] < j + 1) & (hi[:, 1] > j)
        tile[out] = np.where(overlaps, 1001 + i + COLUMNS * j, 0).astype(np.int64)
    return tile


def tiles(surface) -> list[int]:
    """The UDIM tiles some face of the surface lies in, in order (none without uvs)."""
    if not surface.has_uvs:
        return []
    found = np.unique(surface.uv_tiles)
    return [int(t) for t in found if t != 0]


@dataclass(frozen=True)
class Layout:
    """Where a surface's uvs lie, against the UDIM range. Areas are fractions of the surface's
    area (not of uv area): what a user sees on the model."""

    tiles: list[int]
    faces: int
    outside_faces: int      # in no tile: no texels
    outside_area: float
    reaching_faces: int     # beyond their tile's square: baked only inside it
    reaching_area: float
    lo: tuple[float, float]  # uv bounds
    hi: tuple[float, float]
    shift: tuple[int, int] | None  # whole tiles that move every face into the range, where some do

    def lines(self) -> list[str]:
        """What a user should know, one finding per line (empty when the layout is clean)."""
        out = []
        if self.outside_faces:
            where = []
            if self.lo[0] < 0:
                where.append("u < 0")
            if self.hi[0] >= COLUMNS:
                where.append(f"u >= {COLUMNS}")
            if self.lo[1] < 0:
                where.append("v < 0")
            line = (f"{self.outside_faces:,} of {self.faces:,} faces ({_percent(self.outside_area)} of the area) have "
                    f"uvs outside the UDIM range ({', '.join(where)}): a bake gives them no texels")
            if self.outside_area >= _SLIVER and self.shift:
                line += (f"; --wrap-uvs moves the layout by ({self.shift[0]:+d}, {self.shift[1]:+d}) tiles into the "
                         "range, or --atlas makes a new atlas")
            else:  # a few faces over an edge: moving the whole layout would split its charts
                line += "; --atlas makes a new atlas"
            out.append(line)
        if self.reaching_faces:
            out.append(f"{self.reaching_faces:,} faces ({_percent(self.reaching_area)} of the area) reach past their "
                       "UDIM tile's square: only their part inside it is baked")
        return out


_SLIVER = 0.01   # below this share of the area, faces outside are overhangs, not a layout


def _percent(fraction: float) -> str:
    value = 100.0 * fraction
    return f"{value:.1f} %" if value >= 0.1 or value == 0 else f"{value:.2g} %"


def layout(surface) -> Layout:
    """The :class:`Layout` of `surface`'s uvs (which must exist)."""
    surface.require_uvs("a UDIM layout")
    tri = surface.uvs[surface.uv_faces]
    tile = surface.uv_tiles
    share = surface.face_areas / surface.area
    outside = tile == 0
    # the square of each face's tile, and how far its corners reach beyond it
    i = np.where(outside, 0, (tile - 1001) % COLUMNS)[:, None]
    j = np.where(outside, 0, (tile - 1001) // COLUMNS)[:, None]
    beyond = ((tri[..., 0] < i - _REACH) | (tri[..., 0] > i + 1 + _REACH)
              | (tri[..., 1] < j - _REACH) | (tri[..., 1] > j + 1 + _REACH)).any(axis=1)
    reaching = beyond & ~outside
    lo, hi = surface.uvs[surface.uv_faces.ravel()].min(axis=0), surface.uvs[surface.uv_faces.ravel()].max(axis=0)
    shift = _shift(tri.mean(axis=1)) if outside.any() else None
    return Layout(tiles=tiles(surface), faces=len(tile), outside_faces=int(outside.sum()),
                  outside_area=float(share[outside].sum()), reaching_faces=int(reaching.sum()),
                  reaching_area=float(share[reaching].sum()), lo=(float(lo[0]), float(lo[1])),
                  hi=(float(hi[0]), float(hi[1])), shift=shift)


def _shift(centroids: np.ndarray) -> tuple[int, int] | None:
    """Whole tiles (du, dv) that bring every centroid into the range — the lowest tile column
    and row to 0 — or None when the layout spans more than 10 columns."""
    first = np.floor(centroids.min(axis=0)).astype(np.int64)
    last = np.floor(centroids.max(axis=0)).astype(np.int64)
    if last[0] - first[0] >= COLUMNS:
        return None
    du = -int(first[0]) if first[0] < 0 or last[0] >= COLUMNS else 0
    dv = -int(first[1]) if first[1] < 0 else 0
    return du, dv


def wrap(surface):
    """The surface with its uv layout moved by whole tiles into the UDIM range, and the move
    (du, dv). One move for every face: charts keep their places relative to each other and to
    their tile's borders, each tile's content becomes one UDIM tile. Raises ValueError when no
    move does (a layout wider than 10 tiles)."""
    lay = layout(surface)
    if lay.outside_faces == 0:
        return surface, (0, 0)
    if lay.shift is None:
        raise ValueError(f"{surface.name}: its uvs span u {lay.lo[0]:.3g}..{lay.hi[0]:.3g}, more than the UDIM "
                         f"range's {COLUMNS} columns: no move by whole tiles fits them; make an atlas (--atlas)")
    du, dv = lay.shift
    moved = surface.with_uvs(surface.uvs + np.array([du, dv], np.float64), surface.uv_faces)
    return moved, (du, dv)


def coverage(surface, results: dict, samples: int = 100_000, seed: int = 0) -> float:
    """The fraction of the surface's area whose texels were baked: `samples` points spread
    uniformly by area, each looked up as a renderer would — the tile its uv lies in, the texel
    there — and counted when that tile was baked (`results`: {tile: BakeResult}) and the texel
    is one a triangle touched (not padding). Its standard error is below 0.2 %."""
    from .samples import random_points

    points = random_points(surface, samples, seed)
    uv = points.uvs
    tile = tile_of(uv)
    covered = np.zeros(len(uv), bool)
    for t, result in results.items():
        cover = result.levels[0].cover
        h, w = cover.shape
        here = np.flatnonzero(tile == t)
        i, j = (t - 1001) % COLUMNS, (t - 1001) // COLUMNS
        x = np.clip(np.floor((uv[here, 0] - i) * w).astype(np.int64), 0, w - 1)
        y = np.clip(np.floor((1.0 - (uv[here, 1] - j)) * h).astype(np.int64), 0, h - 1)
        covered[here] = cover[y, x] > 0
    return float(covered.mean()) if len(covered) else 0.0
