"""Fractal sums of any noise family as one layer: octave k at frequency F·Lᵏ with weight gᵏ.

>>> from noisepaint.noise.layers import Layer
>>> fbm = Layer(2.0, family="perlin", octaves=5).noise()   # a Fractal of five LatticeLayers
>>> import numpy as np
>>> v = fbm.solid(np.random.default_rng(0).random((1000, 3)))
>>> bool(0.8 < v.std() < 1.2)
True

Each octave is the layer's noise at its own frequency and seed, with that family's own filter:
Gabor and phasor octaves are filtered analytically, the lattice noises fade out by frequency
clamping, so the octaves a footprint cannot hold are dropped rather than aliased. With every
octave at unit variance, the sum Σ gᵏ nₖ / √Σ g²ᵏ has unit variance too, and the variance that
survives filtering is Σ g²ᵏ sₖ / Σ g²ᵏ (sₖ each octave's), as the stack combines its layers.
"""
from __future__ import annotations

import numpy as np

__all__ = ["Fractal", "octave_seed"]


def octave_seed(seed: int, k: int) -> int:
    """Octave k's seed: the octaves are independent noises, not one noise rescaled."""
    return (int(seed) + 7919 * k) % 2 ** 64


class Fractal:
    """The octaves' noises (objects with the domain methods of GaborNoise: uv, solid, surface,
    varying) summed with weights gainᵏ, normalised to unit variance."""

    def __init__(self, octaves, gain: float):
        self.octaves = list(octaves)
        w = gain ** np.arange(len(self.octaves), dtype=np.float64)
        self.weights = w / np.sqrt(np.sum(w * w))

    @property
    def frequency(self) -> float:
        """The first (lowest) octave's frequency."""
        return self.octaves[0].frequency

    @property
    def bandwidth(self) -> float:
        return self.octaves[0].bandwidth

    @property
    def radius(self) -> float:
        return max(getattr(o, "radius", 0.0) for o in self.octaves)

    def field_reach(self, lowest_scale: float = 1.0) -> float:
        return max(o.field_reach(lowest_scale) for o in self.octaves)

    def unsupported(self, domain: str, compensate: bool = True) -> str | None:
        why = getattr(self.octaves[0], "unsupported", None)
        return why(domain, compensate) if why else None

    def _sum(self, method: str, args, kwargs):
        rv = kwargs.get("return_variance", False)
        value = var = None
        for w, octave in zip(self.weights, self.octaves):
            out = getattr(octave, method)(*args, **kwargs)
            v, s = out if rv else (out, None)
            v = w * np.asarray(v, np.float64)
            value = v if value is None else value + v
            if rv:
                s = (w * w) * np.asarray(s, np.float64)
                var = s if var is None else var + s
        value = value.astype(np.float32)
        return (value, var.astype(np.float32)) if rv else value

    def uv(self, *args, **kwargs):
        return self._sum("uv", args, kwargs)

    def solid(self, *args, **kwargs):
        return self._sum("solid", args, kwargs)

    def surface(self, *args, **kwargs):
        return self._sum("surface", args, kwargs)

    def varying(self, *args, **kwargs):
        """Painted fields scale every octave alike (a frequency field multiplies each octave's)."""
        return self._sum("varying", args, kwargs)

    def __repr__(self) -> str:
        return f"Fractal({len(self.octaves)} octaves of {self.octaves[0]!r})"
