"""The regression images of tests/test_preview.py: `python tests/make_reference_images.py`
rewrites tests/data/preview_capsule.png (after an intended change of the noise or the shading)."""
from pathlib import Path

import numpy as np

import noisepaint as nzp

DATA = Path(__file__).resolve().parent / "data"


def render_capsule(seed: int = 0) -> np.ndarray:
    """A 160 x 120 filtered preview of the bundled capsule, 8-bit quantised, as floats in [0, 1]."""
    surface = nzp.load_surface(nzp.data.bundled_mesh("capsule_uv"))
    layers = nzp.Layers.single(frequency=5.0, isotropy=1.0, seed=seed)
    camera = nzp.Camera((2.2, 1.9, 3.0), (0.0, 0.6, 0.0), (0.0, 1.0, 0.0), 32.0, 160, 120)
    image = nzp.preview(surface, layers, camera, threads=1).image
    return np.round(image.astype(np.float64) * 255) / 255


if __name__ == "__main__":
    from PIL import Image

    DATA.mkdir(exist_ok=True)
    out = DATA / "preview_capsule.png"
    Image.fromarray((render_capsule() * 255).round().astype(np.uint8)).save(out)
    print(f"wrote {out}")
