"""A pinhole camera over the plane z = 0, for filtering tests: exact hits and footprints."""
from __future__ import annotations

import numpy as np


class PlaneCamera:
    """Camera at height `height` looking along +y, tilted down by `pitch` radians.

    Pixel (x, y) has its centre at (x + 0.5, y + 0.5); rows grow downwards.
    """

    def __init__(self, width, height_px, fov_deg=50.0, height=1.0, pitch=0.25):
        self.w, self.h = width, height_px
        self.centre = np.array([0.0, 0.0, height])
        c, s = np.cos(pitch), np.sin(pitch)
        self.forward = np.array([0.0, c, -s])
        self.right = np.array([1.0, 0.0, 0.0])
        self.up = np.cross(self.right, self.forward)
        self.scale = np.tan(np.radians(fov_deg) / 2.0) / (height_px / 2.0)

    def hit(self, px, py):
        """World points on z = 0 for continuous pixel coordinates; NaN where the ray misses."""
        sx = (px - self.w / 2.0) * self.scale
        sy = (self.h / 2.0 - py) * self.scale
        d = self.forward[None, :] + sx[:, None] * self.right[None, :] + sy[:, None] * self.up[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -self.centre[2] / d[:, 2]
        t = np.where(d[:, 2] < 0, t, np.nan)
        return self.centre[None, :] + t[:, None] * d

    def pixels(self):
        ys, xs = np.mgrid[0:self.h, 0:self.w]
        return xs.ravel() + 0.5, ys.ravel() + 0.5

    def footprints(self, px, py, eps=1e-3):
        """d(point)/d(pixel) by central differences: (n, 3, 2)."""
        dx = (self.hit(px + eps, py) - self.hit(px - eps, py)) / (2 * eps)
        dy = (self.hit(px, py + eps) - self.hit(px, py - eps)) / (2 * eps)
        return np.stack([dx, dy], axis=2)

    def reference(self, fn, spp, sigma=0.5, seed=0):
        """Gaussian-weighted supersampling of fn(points) -> values: mean over spp jittered rays
        whose screen offsets are N(0, sigma^2) per axis (the pixel filter, sampled exactly)."""
        px, py = self.pixels()
        rng = np.random.default_rng(seed)
        acc = np.zeros(px.size)
        for _ in range(spp):
            ox, oy = rng.normal(0.0, sigma, (2, px.size))
            acc += fn(self.hit(px + ox, py + oy))
        return acc / spp
