"""A painting baked: the canvas's stack at any size, as a :class:`~noisepaint.baking.BakeResult`.

At the canvas's own size the bake is the canvas's texels (the cached noise, recombined with the
masks); at another size a canvas of that size is evaluated, its painted fields resampled
bilinearly. Either way every texel is filtered by its own footprint and padded by pull-push, as
:func:`noisepaint.bake` does, so the files written are those of ``noisepaint bake``.
"""
from __future__ import annotations

import numpy as np

from ..baking import BakeLevel, BakeResult, pad
from ..paramfields import bilinear
from .canvas import Canvas, PaintLayer

__all__ = ["bake_canvas", "resized"]


def resized(canvas: Canvas, size: int, *, threads=None, progress=None) -> Canvas:
    """The painting on a canvas of `size`² texels (same atlas, layers and combs)."""
    n = int(size)
    ys, xs = np.mgrid[0:n, 0:n]
    uv = np.c_[(xs.ravel() + 0.5) / n, 1.0 - (ys.ravel() + 0.5) / n]
    images = {}
    for k, pl in enumerate(canvas.layers):
        for (uid, name), img in canvas.images.items():
            if uid == pl.uid:
                images[(k, name)] = bilinear(img, uv).reshape(n, n).astype(np.float32)
    layers = [PaintLayer(pl.layer, pl.domain, pl.name, pl.visible) for pl in canvas.layers]
    combs = {k: canvas.combs_of(k) for k in range(len(canvas.layers))}
    return Canvas(canvas.surface, layers, n, colormap=canvas.colormap, images=images, combs=combs,
                  filtered=canvas.filtered, threads=threads, progress=progress)


def bake_canvas(canvas: Canvas, size: int | None = None, *, threads=None, progress=None) -> BakeResult:
    """The painting baked at `size`² (default the canvas's): value, surviving variance, coverage."""
    c = canvas if size is None or int(size) == canvas.size else resized(canvas, size, threads=threads,
                                                                          progress=progress)
    n = c.size
    value = np.zeros(n * n, np.float32)
    var = np.ones(n * n, np.float32)
    cover = np.zeros(n * n, np.uint8)
    v, s = c.combined()
    value[c.texels.index], var[c.texels.index] = v, s
    cover[c.texels.index] = c.texels.cover
    value, var, cover = value.reshape(n, n), var.reshape(n, n), cover.reshape(n, n)
    pad([value, var], cover > 0, "infinite")
    domains = "+".join(sorted({pl.domain for pl in c.layers if pl.visible})) or "surface"
    return BakeResult([BakeLevel(value, var, cover)], domains, c.filtered, c.layers_stack(), c.surface,
                      {"size": (n, n), "padding": "infinite", "udim": 1001, "directions": c.field})
