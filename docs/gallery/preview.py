"""`noisepaint preview` modes side by side: the bundled tilted plane seen at grazing angles and
the straw hat, unfiltered, filtered (one ray per pixel), and 16- and 256-sample references, with
each one's time and RMS error against the 256-sample image. Writes docs/images/preview.png.

    python docs/gallery/preview.py
"""
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import noisepaint as nzp

HERE = Path(__file__).resolve().parent


def grazing(plane, w, h):
    n = plane.face_normals.mean(axis=0)
    c = plane.vertices.mean(axis=0)
    e = np.cross([1.0, 0.0, 0.0], n)
    e /= np.linalg.norm(e)
    return nzp.Camera(tuple(c - 3.8 * e + 0.35 * n), tuple(c + 4.0 * e), tuple(n), 50.0, w, h)


def main():
    plane = nzp.load_surface(nzp.data.bundled_mesh("tilted_plane"))
    hat = nzp.load_surface(nzp.data.bundled_mesh("straw_hat"))
    rows = [(plane, grazing(plane, 320, 200), nzp.Layers.single(frequency=6.0, isotropy=1.0, seed=3), "threshold"),
            (hat, nzp.Camera.framing(hat, 320, 200, direction=(0.3, 0.35, 1.0)), nzp.Layers.preset("granite"),
             "YlOrBr_r")]
    modes = [("unfiltered", {}), ("filtered", {}), ("reference", {"spp": 16}), ("reference", {"spp": 256})]
    fig, axes = plt.subplots(2, 4, figsize=(17, 5.6), dpi=100)
    for r, (surface, cam, layers, cmap) in enumerate(rows):
        results = []
        for mode, kw in modes:
            t = time.perf_counter()
            res = nzp.preview(surface, layers, cam, mode=mode, cmap=cmap, **kw)
            results.append((res, time.perf_counter() - t))
        ref = results[-1][0].image.astype(np.float64)
        for ax, (mode, kw), (res, took) in zip(axes[r], modes, results):
            err = np.sqrt(np.mean((res.image - ref) ** 2))
            label = f"{mode} {kw['spp']} spp" if kw else mode
            ax.imshow(res.image)
            ax.set_title(f"{label}: {took:.2f} s, rms {err:.3f}", fontsize=10)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.suptitle("noisepaint preview: one filtered ray per pixel against supersampling (rms: colour against the "
                 "256-sample image; top: a threshold colour map, filtered by the lost variance)", fontsize=11)
    fig.tight_layout()
    out = HERE.parent / "images" / "preview.png"
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
