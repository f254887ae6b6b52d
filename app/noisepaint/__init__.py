"""noisepaint — mesh texturing with procedural noise.

The heart is Gabor noise evaluated on surfaces with exact analytic anisotropic filtering:

>>> import noisepaint as nzp
>>> noise = nzp.GaborNoise(frequency=8.0, bandwidth=1.0, orientation=0.0, isotropy=0.0)

Names are imported when first used, so that ``import noisepaint`` (and the command line's start)
costs nothing for the parts a program does not touch.
"""
import importlib

__version__ = "0.1.0"

# name: the module that defines it
_NAMES = {
    "GaborNoise": "noise.gabor",
    "Layer": "noise.layers",
    "Layers": "noise.layers",
    "Samples": "samples",
    "Surface": "surface",
    "SurfaceError": "surface",
    "SurfaceWarning": "surface",
    "load_surface": "meshio",
    "bake": "baking",
    "BakeResult": "baking",
    "normal_map": "baking",
    "preview": "previews",
    "PreviewResult": "previews",
    "Camera": "raycast",
}
_MODULES = ("analysis", "atlas", "baking", "colormaps", "data", "demo", "fields", "meshio", "noise", "paramfields",
            "previews", "raycast", "samples", "surface", "texio", "viewer")

__all__ = sorted(_NAMES) + list(_MODULES) + ["__version__"]


def __getattr__(name):
    if name in _NAMES:
        value = getattr(importlib.import_module(f".{_NAMES[name]}", __name__), name)
    elif name in _MODULES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module 'noisepaint' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return __all__
