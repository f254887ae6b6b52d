"""A bake, and what it looks like on the mesh: the colour-mapped atlas of the straw hat (surface
noise, 'straw' preset along a field around the vertical axis), the hat rendered with that
texture (pyvista), and a small (160²) bake of the same noise with point samples next to the
analytically filtered one. Writes docs/images/bake.png.

    python docs/gallery/bake.py
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import noisepaint as nzp
from noisepaint import colormaps, texio

HERE = Path(__file__).resolve().parent
SIZE = 1024
CMAP = "YlOrBr_r"


def azimuthal_field(surface):
    v = surface.vertices
    return nzp.fields.from_vectors(surface, np.c_[-v[:, 2], np.zeros(len(v)), v[:, 0]] + 1e-9)


def render(surface, rgb):
    import pyvista as pv

    from noisepaint.demo import render_offscreen

    pos, nrm, uvs, faces = texio._split_corners(surface)
    poly = pv.PolyData(pos, np.c_[np.full(len(faces), 3), faces].ravel())
    poly.point_data["Normals"] = nrm
    poly.active_texture_coordinates = uvs
    return render_offscreen(poly, 640, view=(0.0, 1.4, 2.3), texture=pv.Texture(np.ascontiguousarray(rgb)),
                            smooth_shading=True, ambient=0.3, diffuse=0.75, specular=0.05)


def main():
    surface = nzp.load_surface(nzp.data.bundled_mesh("straw_hat")).with_atlas(resolution=SIZE)
    layers = nzp.Layers.preset("straw")
    result = nzp.bake(surface, layers, size=SIZE, directions=azimuthal_field(surface), variance=True)
    level0 = result.levels[0]
    rgb = (colormaps.apply(level0.value, level0.variance, cmap=CMAP) * 255).astype(np.uint8)
    view = render(surface, rgb)
    small = 160
    point = nzp.bake(surface, layers, size=small, directions=azimuthal_field(surface), filtered=False)
    filt = nzp.bake(surface, layers, size=small, directions=azimuthal_field(surface), variance=True)
    fig, axes = plt.subplots(1, 4, figsize=(17, 4.6), dpi=100, gridspec_kw={"width_ratios": [1, 1, 0.75, 0.75]})
    axes[0].imshow(rgb)
    axes[0].set_title(f"baked atlas, {SIZE}² (surface noise, 'straw')", fontsize=11)
    axes[1].imshow(view)
    axes[1].set_title("the texture on the mesh (pyvista)", fontsize=11)
    crop = (slice(30, 130), slice(10, 110))
    for ax, lv, title in ((axes[2], point.levels[0], f"{small}²: point samples (aliased)"),
                          (axes[3], filt.levels[0], f"{small}²: filtered per texel")):
        var = None if lv.variance is None else lv.variance[crop]
        ax.imshow(colormaps.apply(lv.value[crop], var, cmap=CMAP), interpolation="nearest")
        ax.set_title(title, fontsize=11)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("noisepaint bake: surface noise needs no seams handling; every texel is filtered by its own "
                 "footprint", fontsize=12)
    fig.tight_layout()
    out = HERE.parent / "images" / "bake.png"
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
