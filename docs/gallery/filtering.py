"""Exact analytic filtering on a plane seen at grazing angles: unfiltered, filtered and a
256-sample supersampled reference, side by side. Writes docs/images/filtering.png.

    python docs/gallery/filtering.py
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import noisepaint as nzp

W, H = 360, 200
HERE = Path(__file__).resolve().parent


def camera():
    """Pinhole at height 1 over z = 0, looking along +y, pitched down 0.36 rad; 50 deg fov."""
    c, s = np.cos(0.36), np.sin(0.36)
    forward, right = np.array([0.0, c, -s]), np.array([1.0, 0.0, 0.0])
    up = np.cross(right, forward)
    scale = np.tan(np.radians(25.0)) / (H / 2)

    def hit(px, py):
        d = forward + ((px - W / 2) * scale)[:, None] * right + ((H / 2 - py) * scale)[:, None] * up
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(d[:, 2] < 0, -1.0 / d[:, 2], np.nan)
        return np.array([0.0, 0.0, 1.0]) + t[:, None] * d

    return hit


def main():
    hit = camera()
    ys, xs = np.mgrid[0:H, 0:W]
    px, py = xs.ravel() + 0.5, ys.ravel() + 0.5
    P = hit(px, py)
    eps = 1e-3
    F = np.stack([(hit(px + eps, py) - hit(px - eps, py)) / (2 * eps),
                  (hit(px, py + eps) - hit(px, py - eps)) / (2 * eps)], axis=2)
    sky = ~np.isfinite(P[:, 0])
    P, F = np.nan_to_num(P), np.nan_to_num(F)
    noise = nzp.GaborNoise(frequency=10.0, orientation=0.6, isotropy=0.3)
    unfiltered = noise.uv(P[:, :2])
    filtered = noise.uv(P[:, :2], footprints=F[:, :2])
    rng = np.random.default_rng(0)
    ref = np.zeros(len(px))
    spp = 256
    for _ in range(spp):
        ox, oy = rng.normal(0, 0.5, (2, len(px)))
        ref += noise.uv(np.nan_to_num(hit(px + ox, py + oy))[:, :2])
    ref /= spp
    images = []
    for v in (unfiltered, filtered, ref):
        v = v.astype(float).copy()
        v[sky] = np.nan
        images.append(v.reshape(H, W))
    err = lambda a: np.sqrt(np.nanmean((a - images[2]) ** 2)) / np.nanstd(images[2])
    fig, axes = plt.subplots(1, 3, figsize=(13, 2.9), dpi=100)
    titles = [f"unfiltered, 1 sample/pixel (error {err(images[0]):.2f})",
              f"analytically filtered, 1 sample (error {err(images[1]):.2f})",
              f"reference: {spp} Gaussian-jittered samples"]
    cmap = plt.get_cmap("gray").copy()
    cmap.set_bad("#9cc3e6")
    for ax, img, title in zip(axes, images, titles):
        ax.imshow(img, cmap=cmap, vmin=-2.5, vmax=2.5)
        ax.set_title(title, fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Gabor noise on a plane at grazing angles: error = RMS difference to the reference / its std",
                 fontsize=11)
    fig.tight_layout()
    out = HERE.parent / "images" / "filtering.png"
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
