"""Noise layers: what a bake or a preview evaluates.

A :class:`Layers` stack is a weighted sum of Gabor noises, normalised back to unit variance:
``value = Σ wᵢ nᵢ / sqrt(Σ wᵢ²)`` (layers with different seeds are independent, so the sum of
unit-variance layers has variance Σ wᵢ²). The variance that survives filtering combines the same
way, ``Σ wᵢ² sᵢ / Σ wᵢ²``, so colour maps can be filtered for a whole stack.

Frequencies are in cycles per world unit, or — for presets and files with
``"units": "diagonal"`` — in cycles per bounding-box diagonal of the mesh, so a preset looks the
same on a mesh of any size. :meth:`Layers.resolve` turns the latter into the former.

>>> stack = Layers.preset("granite")
>>> [round(layer.frequency) for layer in stack.resolve(diagonal=2.0).layers]
[10, 20, 40]
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

from .. import _validate as V
from .gabor import GaborNoise

__all__ = ["Layer", "Layers", "PRESETS"]


@dataclass(frozen=True)
class Layer:
    """One Gabor noise and its weight in the stack (parameters as in :class:`GaborNoise`)."""

    frequency: float
    bandwidth: float = 1.0
    orientation: object = 0.0  # radians (uv, surface) or a 3-vector (solid)
    isotropy: float = 0.0
    impulses: float | None = None
    seed: int = 0
    weight: float = 1.0

    def noise(self, filter_width: float = 0.5) -> GaborNoise:
        return GaborNoise(frequency=self.frequency, bandwidth=self.bandwidth, orientation=self.orientation,
                          isotropy=self.isotropy, impulses=self.impulses, seed=self.seed,
                          filter_width=filter_width)


# name: (description, layers with frequencies in cycles per bounding-box diagonal)
PRESETS: dict[str, tuple[str, tuple[Layer, ...]]] = {
    "granite": ("isotropic, three octaves: speckled stone",
                (Layer(20.0, 1.0, isotropy=1.0, seed=11, weight=1.0),
                 Layer(40.0, 1.0, isotropy=1.0, seed=12, weight=0.6),
                 Layer(80.0, 1.0, isotropy=1.0, seed=13, weight=0.35))),
    "sand": ("isotropic and narrow-band: a ring in the spectrum, ripples of one size",
             (Layer(60.0, 0.35, isotropy=1.0, seed=21),)),
    "brushed": ("fine stripes along the direction field with a faint isotropic undertone",
                (Layer(90.0, 0.6, orientation=math.pi / 2, isotropy=0.02, seed=31, weight=1.0),
                 Layer(15.0, 1.0, isotropy=1.0, seed=32, weight=0.3))),
    "straw": ("stripes running along the direction field, a little spread",
              (Layer(40.0, 1.0, orientation=math.pi / 2, isotropy=0.08, seed=41),)),
    "woven": ("two stripe layers at right angles",
              (Layer(35.0, 0.6, orientation=0.0, isotropy=0.0, seed=51),
               Layer(35.0, 0.6, orientation=math.pi / 2, isotropy=0.0, seed=52))),
}

_KEYS = {"frequency", "bandwidth", "orientation", "isotropy", "impulses", "seed", "weight"}


@dataclass(frozen=True)
class Layers:
    """A stack of layers. ``units`` is ``"world"`` or ``"diagonal"`` (see the module doc)."""

    layers: tuple[Layer, ...]
    units: str = "world"

    def __post_init__(self):
        if self.units not in ("world", "diagonal"):
            raise ValueError(f"units must be 'world' or 'diagonal', got {self.units!r}")
        if not self.layers:
            raise ValueError("a layer stack needs at least one layer")
        for k, layer in enumerate(self.layers):
            w = V.real(f"layers[{k}].weight", layer.weight)
            if w <= 0.0:
                raise ValueError(f"layers[{k}].weight must be > 0, got {layer.weight!r}")
            layer.noise()  # validates every parameter, with GaborNoise's messages

    @classmethod
    def single(cls, frequency=8.0, bandwidth=1.0, orientation=0.0, isotropy=0.0, impulses=None, seed=0,
               units="world") -> "Layers":
        return cls((Layer(frequency, bandwidth, orientation, isotropy, impulses, seed),), units)

    @classmethod
    def preset(cls, name: str) -> "Layers":
        if name not in PRESETS:
            raise ValueError(f"unknown preset {name!r}; presets: {', '.join(sorted(PRESETS))}")
        return cls(PRESETS[name][1], units="diagonal")

    @classmethod
    def from_dict(cls, data, source: str = "layers") -> "Layers":
        if not isinstance(data, dict) or "layers" not in data or not isinstance(data["layers"], list):
            raise ValueError(f'{source}: expected an object {{"units": ..., "layers": [{{...}}, ...]}}')
        layers = []
        for k, entry in enumerate(data["layers"]):
            if not isinstance(entry, dict) or "frequency" not in entry:
                raise ValueError(f"{source}: layers[{k}] must be an object with at least a 'frequency'")
            unknown = set(entry) - _KEYS
            if unknown:
                raise ValueError(f"{source}: layers[{k}] has unknown keys {sorted(unknown)}; allowed: {sorted(_KEYS)}")
            try:
                layers.append(Layer(**entry))
            except TypeError as exc:
                raise ValueError(f"{source}: layers[{k}]: {exc}") from None
        try:
            return cls(tuple(layers), units=data.get("units", "world"))
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def load(cls, path) -> "Layers":
        """Read a JSON layers file: ``{"units": "world"|"diagonal", "layers": [{"frequency": ...,
        "bandwidth": ..., "orientation": ..., "isotropy": ..., "impulses": ..., "seed": ...,
        "weight": ...}, ...]}`` (every key but ``frequency`` optional)."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"layers file {path} does not exist")
        try:
            data = json.loads(path.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: not valid JSON: {exc}") from None
        return cls.from_dict(data, str(path))

    def to_dict(self) -> dict:
        return {"units": self.units,
                "layers": [{k: getattr(layer, k) for k in ("frequency", "bandwidth", "orientation", "isotropy",
                                                          "impulses", "seed", "weight")}
                           for layer in self.layers]}

    def resolve(self, diagonal: float) -> "Layers":
        """The same stack with frequencies in cycles per world unit."""
        if self.units == "world":
            return self
        return Layers(tuple(replace(layer, frequency=layer.frequency / diagonal) for layer in self.layers), "world")

    @property
    def anisotropic(self) -> bool:
        return any(layer.isotropy < 1.0 for layer in self.layers)

    @property
    def max_frequency(self) -> float:
        return max(layer.frequency for layer in self.layers)

    def evaluate(self, domain: str, *, filter_width: float = 0.5, return_variance: bool = False, **samples):
        """Evaluate the stack: ``domain`` is 'uv', 'solid' or 'surface' and ``samples`` the keyword
        arguments of that method of :class:`GaborNoise`. Returns values, or (values, variance)."""
        import numpy as np

        total_w2 = sum(layer.weight ** 2 for layer in self.layers)
        value = var = None
        for layer in self.layers:
            out = getattr(layer.noise(filter_width), domain)(**samples, return_variance=return_variance)
            v, s = out if return_variance else (out, None)
            w = layer.weight
            value = w * v if value is None else value + w * v
            if return_variance:
                var = w * w * s if var is None else var + w * w * s
        value = (value / math.sqrt(total_w2)).astype(np.float32)
        if return_variance:
            return value, (var / total_w2).astype(np.float32)
        return value
