"""noisepaint — mesh texturing with procedural noise.

The heart is Gabor noise evaluated on surfaces with exact analytic anisotropic filtering:

>>> import noisepaint as nzp
>>> noise = nzp.GaborNoise(frequency=8.0, bandwidth=1.0, orientation=0.0, isotropy=0.0)
"""
from .noise import GaborNoise
from . import analysis

__version__ = "0.1.0"
__all__ = ["GaborNoise", "analysis", "__version__"]
