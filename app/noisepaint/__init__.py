"""noisepaint — mesh texturing with procedural noise.

The heart is Gabor noise evaluated on surfaces with exact analytic anisotropic filtering:

>>> import noisepaint as nzp
>>> noise = nzp.GaborNoise(frequency=8.0, bandwidth=1.0, orientation=0.0, isotropy=0.0)
"""
from .noise import GaborNoise
from .surface import Surface, SurfaceError, SurfaceWarning, load_surface
from . import analysis, data, fields

__version__ = "0.1.0"
__all__ = ["GaborNoise", "Surface", "SurfaceError", "SurfaceWarning", "load_surface", "analysis", "data",
           "fields", "__version__"]
