"""noisepaint — mesh texturing with procedural noise.

The heart is Gabor noise evaluated on surfaces with exact analytic anisotropic filtering:

>>> import noisepaint as nzp
>>> noise = nzp.GaborNoise(frequency=8.0, bandwidth=1.0, orientation=0.0, isotropy=0.0)
"""
from .noise import GaborNoise
from .noise.layers import Layer, Layers
from .surface import Surface, SurfaceError, SurfaceWarning, load_surface
from . import analysis, colormaps, data, fields
from .baking import BakeResult, bake, normal_map
from .preview import PreviewResult, preview
from .raycast import Camera

__version__ = "0.1.0"
__all__ = ["GaborNoise", "Layer", "Layers", "bake", "BakeResult", "normal_map", "preview", "PreviewResult", "Camera", "Surface", "SurfaceError", "SurfaceWarning", "load_surface", "analysis",
           "colormaps", "data", "fields", "__version__"]
