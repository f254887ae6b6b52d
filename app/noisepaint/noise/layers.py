"""Noise layers, and the one evaluator: :meth:`Layers.evaluate` takes samples and returns noise.

A :class:`Layers` stack is a weighted sum of Gabor noises, normalised back to unit variance:
``value = Σ wᵢ nᵢ / sqrt(Σ wᵢ²)`` (layers with different seeds are independent, so the sum of
unit-variance layers has variance Σ wᵢ²). The variance that survives filtering combines the same
way, ``Σ wᵢ² sᵢ / Σ wᵢ²``, so colour maps can be filtered for a whole stack.

Frequencies are in cycles per world unit, or — for presets and files with
``"units": "diagonal"`` — in cycles per bounding-box diagonal of the mesh, so a preset looks the
same on a mesh of any size. :meth:`Layers.resolve` turns the latter into the former.

A layer may carry parameter fields (:mod:`noisepaint.paramfields`), per vertex of a surface. A
``mask`` m multiplies the layer's weight at each sample; the stack stays unit-variance where
any layer shows, ``Σ wᵢ mᵢ nᵢ / sqrt(Σ (wᵢ mᵢ)²)``, and is 0 (the mean) where none does.

>>> stack = Layers.preset("granite")
>>> [round(layer.frequency) for layer in stack.resolve(diagonal=2.0).layers]
[10, 20, 40]
"""
from __future__ import annotations

import json
import numbers
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

from .. import _validate as V
from .presets import PRESETS

__all__ = ["Layer", "Layers", "PRESETS", "DOMAINS", "FAMILIES"]

DOMAINS = ("surface", "solid", "uv", "triplanar")


# the families whose kernels take painted frequency, isotropy and bandwidth where their impulses lie
IMPULSE_FAMILIES = ("gabor", "phasor")
FAMILIES = ("gabor", "phasor", "perlin", "simplex", "value", "worley", "better_gradient", "sparse_convolution",
            "wavelet", "anisotropic")


@dataclass(frozen=True)
class Layer:
    """One noise and its weight in the stack: Gabor noise by default (parameters as in
    :class:`GaborNoise`); ``family`` "phasor" takes the same parameters and a ``profile``
    (:mod:`noisepaint.noise.phasor`); "perlin", "simplex", "value", "worley" and
    "better_gradient" take the frequency (one lattice cell per period) and the seed alone
    (:mod:`noisepaint.noise.lattice`);
    "sparse_convolution" the frequency (1 / the kernel radius), the seed, a ``kernel`` and
    ``impulses`` per cell (default 8; :mod:`noisepaint.noise.sparse`); "wavelet" the frequency
    (the middle of its octave) and the seed (:mod:`noisepaint.noise.wavelet`); "anisotropic"
    Gabor's frequency, bandwidth, orientation, isotropy and seed, in uv and triplanar
    (:mod:`noisepaint.noise.anisotropic`). Any family sums ``octaves`` of itself, octave k at
    frequency ``frequency · lacunarityᵏ`` with weight ``gainᵏ`` (:mod:`noisepaint.noise.fractal`)."""

    frequency: float
    bandwidth: float = 1.0
    orientation: object = 0.0  # radians (uv, surface) or a 3-vector (solid)
    isotropy: float = 0.0
    impulses: float | None = None
    seed: int = 0
    weight: float = 1.0
    phase: str = "random"  # or "zero": kernels unchanged when a line field's direction flips
    family: str = "gabor"
    profile: object = "sine"  # phasor: "sine", "square", "sawtooth" or samples over one period
    kernel: str = "lewis"     # sparse_convolution: "lewis", "quartic" or "gaussian"
    output: str = "value"     # phasor: "value", or "phase" or "intensity" (a stack of one layer)
    octaves: int = 1          # a fractal sum of this many octaves
    lacunarity: float = 2.0   # each octave's frequency over the one before
    gain: float = 0.5         # each octave's weight over the one before

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise ValueError(f"family must be one of {', '.join(FAMILIES)}, got {self.family!r}")
        if self.output != "value" and self.family != "phasor":
            raise ValueError(f"output {self.output!r} is phasor noise's: a {self.family} layer gives its value")
        if isinstance(self.octaves, bool) or not isinstance(self.octaves, numbers.Integral) \
                or not 1 <= self.octaves <= 16:
            raise ValueError(f"octaves must be an integer in 1..16, got {self.octaves!r}")
        object.__setattr__(self, "octaves", int(self.octaves))
        for name, low, high in (("lacunarity", 1.0, 16.0), ("gain", 0.0, 4.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not low < v <= high:
                raise ValueError(f"{name} must be a number in ({low:g}, {high:g}], got {v!r}")
            object.__setattr__(self, name, float(v))
        if not isinstance(self.profile, str):  # a curve: a tuple, so the layer hashes
            try:
                object.__setattr__(self, "profile", tuple(float(x) for x in self.profile))
            except (TypeError, ValueError):
                raise ValueError(f"profile must be a name or a list of numbers, got {self.profile!r}") from None
        if not isinstance(self.orientation, numbers.Real):  # a 3-vector: a tuple, so the layer hashes
            try:
                object.__setattr__(self, "orientation", tuple(float(x) for x in self.orientation))
            except (TypeError, ValueError):
                raise ValueError(f"orientation must be an angle in radians or a 3-vector, got {self.orientation!r}") \
                    from None

    def noise(self, filter_width: float = 0.5):
        """The layer's noise (built once per layer and filter width): a GaborNoise, or for the other
        families an object with its domain methods (PhasorLayer, LatticeLayer)."""
        try:
            hash(self)
        except TypeError:  # a parameter of the wrong type: GaborNoise says which
            return _noise.__wrapped__(self, filter_width)
        return _noise(self, filter_width)


@lru_cache(maxsize=256)
def _noise(layer: Layer, filter_width: float):
    from .gabor import GaborNoise

    if layer.octaves > 1:
        from .fractal import Fractal, octave_seed

        return Fractal([replace(layer, octaves=1, frequency=layer.frequency * layer.lacunarity ** k,
                                seed=octave_seed(layer.seed, k)).noise(filter_width)
                        for k in range(layer.octaves)], layer.gain)
    if layer.family in ("perlin", "simplex", "value", "worley", "better_gradient", "sparse_convolution", "wavelet"):
        from .lattice import LatticeLayer

        impulses = None if layer.impulses is None else round(layer.impulses)
        return LatticeLayer(layer.family, frequency=layer.frequency, seed=layer.seed, filter_width=filter_width,
                            kernel=layer.kernel, impulses=impulses)
    if layer.family == "anisotropic":
        from .anisotropic import AnisotropicNoise

        return AnisotropicNoise(frequency=layer.frequency, bandwidth=layer.bandwidth,
                                orientation=float(layer.orientation) if isinstance(layer.orientation, (int, float))
                                else 0.0, isotropy=layer.isotropy, seed=layer.seed % 2 ** 63,
                                filter_width=filter_width)
    if layer.family == "phasor":
        from .phasor import PhasorLayer

        return PhasorLayer(layer.profile, output=layer.output, frequency=layer.frequency, bandwidth=layer.bandwidth,
                           orientation=layer.orientation, isotropy=layer.isotropy, impulses=layer.impulses,
                           seed=layer.seed, filter_width=filter_width)
    return GaborNoise(frequency=layer.frequency, bandwidth=layer.bandwidth, orientation=layer.orientation,
                      isotropy=layer.isotropy, impulses=layer.impulses, seed=layer.seed, filter_width=filter_width,
                      phase=layer.phase)


_KEYS = {"frequency", "bandwidth", "orientation", "isotropy", "impulses", "seed", "weight", "phase", "family",
         "profile", "kernel", "output", "octaves", "lacunarity", "gain"}


@dataclass(frozen=True)
class Layers:
    """A stack of layers. ``units`` is ``"world"`` or ``"diagonal"`` (see the module doc)."""

    layers: tuple[Layer, ...]
    units: str = "world"
    # per layer, {field name: ScalarField, or per-vertex values not yet bound to a surface};
    # arrays: not compared, not hashed
    fields: tuple = field(default=(), compare=False, hash=False)
    # the direction field the stack follows (for_field): layers with a frequency field take it
    # where their impulses lie
    direction_field: object = field(default=None, compare=False, hash=False)

    def __post_init__(self):
        if self.units not in ("world", "diagonal"):
            raise ValueError(f"units must be 'world' or 'diagonal', got {self.units!r}")
        if not self.layers:
            raise ValueError("a layer stack needs at least one layer")
        if not self.fields:
            object.__setattr__(self, "fields", tuple({} for _ in self.layers))
        if len(self.fields) != len(self.layers):
            raise ValueError(f"fields must hold one mapping per layer ({len(self.layers)}), got {len(self.fields)}")
        for k, layer in enumerate(self.layers):
            w = V.real(f"layers[{k}].weight", layer.weight)
            if w <= 0.0:
                raise ValueError(f"layers[{k}].weight must be > 0, got {layer.weight!r}")
            layer.noise()  # validates every parameter, with GaborNoise's messages
            if layer.output != "value" and (len(self.layers) > 1 or layer.octaves > 1):
                raise ValueError(f"layers[{k}] outputs phasor noise's {layer.output}, a quantity to store rather "
                                 "than a noise to mix: give it as the only layer, of one octave")

    @classmethod
    def single(cls, frequency=8.0, bandwidth=1.0, orientation=0.0, isotropy=0.0, impulses=None, seed=0,
               units="world", family="gabor", profile="sine", kernel="lewis", output="value", octaves=1,
               lacunarity=2.0, gain=0.5) -> "Layers":
        return cls((Layer(frequency, bandwidth, orientation, isotropy, impulses, seed, family=family,
                          profile=profile, kernel=kernel, output=output, octaves=octaves, lacunarity=lacunarity,
                          gain=gain),), units)

    @classmethod
    def preset(cls, name: str) -> "Layers":
        if name not in PRESETS:
            raise ValueError(f"unknown preset {name!r}; presets: {', '.join(sorted(PRESETS))}")
        return cls(tuple(Layer(**kw) for kw in PRESETS[name][1]), units="diagonal")

    @classmethod
    def from_dict(cls, data, source: str = "layers", arrays=None) -> "Layers":
        """A stack from a layers file's object; a layer's ``"fields": {"mask": NAME}`` names an
        array of `arrays` (a mapping, the file's .npz)."""
        from .. import paramfields

        if not isinstance(data, dict) or "layers" not in data or not isinstance(data["layers"], list):
            raise ValueError(f'{source}: expected an object {{"units": ..., "layers": [{{...}}, ...]}}')
        layers, fields = [], []
        for k, entry in enumerate(data["layers"]):
            if not isinstance(entry, dict) or "frequency" not in entry:
                raise ValueError(f"{source}: layers[{k}] must be an object with at least a 'frequency'")
            unknown = set(entry) - _KEYS - {"fields"}
            if unknown:
                raise ValueError(f"{source}: layers[{k}] has unknown keys {sorted(unknown)}; allowed: "
                                 f"{sorted(_KEYS | {'fields'})}")
            named = entry.get("fields", {})
            if not isinstance(named, dict) or not all(isinstance(v, str) for v in named.values()):
                raise ValueError(f'{source}: layers[{k}].fields must map field names to array names, '
                                 f'e.g. {{"mask": "layer{k}_mask"}}')
            own = {}
            for name, array in named.items():
                try:
                    paramfields.check_name(name)
                except ValueError as exc:
                    raise ValueError(f"{source}: layers[{k}].fields: {exc}") from None
                if arrays is None or array not in arrays:
                    raise ValueError(f"{source}: layers[{k}].fields.{name} names array {array!r}, which the "
                                     f"arrays file {'(none given)' if arrays is None else 'does not hold'}")
                own[name] = paramfields.check_values(name, arrays[array], where=f"{source}: layers[{k}].fields.")
            fields.append(own)
            try:
                layers.append(Layer(**{key: v for key, v in entry.items() if key != "fields"}))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{source}: layers[{k}]: {exc}") from None
        try:
            return cls(tuple(layers), units=data.get("units", "world"), fields=tuple(fields))
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def load(cls, path) -> "Layers":
        """Read a JSON layers file: ``{"units": "world"|"diagonal", "layers": [{"frequency": ...,
        "bandwidth": ..., "orientation": ..., "isotropy": ..., "impulses": ..., "seed": ...,
        "weight": ..., "fields": {"mask": NAME}}, ...]}`` (every key but ``frequency`` optional).
        Fields are per-vertex arrays in the .npz of the same name beside it (``"arrays":
        "other.npz"`` names another, relative to the JSON file)."""
        import numpy as np

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"layers file {path} does not exist")
        try:
            data = json.loads(path.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path}: not valid JSON: {exc}") from None
        arrays = None
        wants = isinstance(data, dict) and any(isinstance(e, dict) and e.get("fields")
                                               for e in data.get("layers", []) or [])
        if wants:
            npz = path.parent / data.get("arrays", path.with_suffix(".npz").name)
            if not npz.is_file():
                raise FileNotFoundError(f"{path}: its fields are in {npz}, which does not exist")
            try:
                with np.load(npz, allow_pickle=False) as held:
                    arrays = {name: held[name] for name in held.files}
            except (OSError, ValueError) as exc:
                raise ValueError(f"{npz}: not a NumPy .npz file of arrays: {exc}") from None
        return cls.from_dict({k: v for k, v in data.items() if k != "arrays"} if isinstance(data, dict) else data,
                             str(path), arrays)

    def save(self, path) -> Path:
        """Write the stack as a JSON layers file, and its fields (the values per vertex) in the
        .npz of the same name beside it: both or neither, each atomically."""
        import numpy as np

        from ..io_util import atomic_path, transaction

        from ..paramfields import TexelField

        path = Path(path)
        data = self.to_dict()
        arrays = {}
        for k, own in enumerate(self.fields):
            if "direction" in own:
                raise ValueError(f"layers[{k}] has its own direction field (combed): a layers file holds scalar "
                                 "fields per vertex; save a paint session instead (noisepaint.paint.session.save)")
            painted = [name for name, f in own.items() if isinstance(f, TexelField)]
            if painted:
                raise ValueError(f"layers[{k}].fields.{painted[0]} is painted per texel: a layers file holds fields "
                                 "per vertex; save a paint session instead (noisepaint.paint.session.save)")
            if own:
                data["layers"][k]["fields"] = {name: f"layer{k}_{name}" for name in own}
                arrays.update({f"layer{k}_{name}": np.asarray(getattr(f, "values", f)) for name, f in own.items()})
        with transaction():
            if arrays:
                with atomic_path(path.with_suffix(".npz")) as tmp:
                    with open(tmp, "wb") as fh:
                        np.savez_compressed(fh, **arrays)
            with atomic_path(path) as tmp:
                Path(tmp).write_text(json.dumps(data, indent=2) + "\n")
        return path

    def to_dict(self) -> dict:
        """The layers file's object, without fields (:meth:`save` writes those)."""
        def entry(layer):
            out = {k: getattr(layer, k) for k in ("frequency", "bandwidth", "orientation", "isotropy", "impulses",
                                                  "seed", "weight")}
            if layer.phase != "random":
                out["phase"] = layer.phase
            if layer.family != "gabor":
                out["family"] = layer.family
            if layer.family == "phasor":
                out["profile"] = layer.profile if isinstance(layer.profile, str) else list(layer.profile)
                if layer.output != "value":
                    out["output"] = layer.output
            if layer.family == "sparse_convolution":
                out["kernel"] = layer.kernel
            if layer.octaves > 1:
                out.update(octaves=layer.octaves, lacunarity=layer.lacunarity, gain=layer.gain)
            return out

        return {"units": self.units, "layers": [entry(layer) for layer in self.layers]}

    def resolve(self, diagonal: float) -> "Layers":
        """The same stack with frequencies in cycles per world unit."""
        if self.units == "world":
            return self
        return Layers(tuple(replace(layer, frequency=layer.frequency / diagonal) for layer in self.layers), "world",
                      self.fields, self.direction_field)

    def for_field(self, field) -> "Layers":
        """The stack as direction field `field` needs it: along a line field (symmetry 2, whose
        combed directions flip sign along cuts) anisotropic layers take zero-phase kernels, which
        a flip leaves unchanged, so the noise has no seam there. The stack keeps the field: layers
        with a frequency field take it where their impulses lie."""
        if field is None:
            return self
        layers = self.layers
        if getattr(field, "symmetry", 1) == 2:
            layers = tuple(replace(layer, phase="zero") if layer.isotropy < 1.0 else layer for layer in layers)
        return Layers(layers, self.units, self.fields, field)

    def with_field(self, index: int, name: str, values) -> "Layers":
        """The stack with layer `index`'s field `name` set: a ScalarField or TexelField, per-vertex
        values (bound to a surface by :meth:`bind`), or None to remove it. Field ``"direction"``
        is a :class:`~noisepaint.fields.DirectionField`: the layer's own direction field, which
        it follows instead of the samples' directions (and the stack's direction field)."""
        from .. import paramfields
        from ..fields import DirectionField

        if not (isinstance(index, numbers.Integral) and 0 <= index < len(self.layers)):
            raise ValueError(f"layer index must be in [0, {len(self.layers) - 1}], got {index!r}")
        own = dict(self.fields[index])
        if name == "direction":
            if values is not None and not isinstance(values, DirectionField):
                raise ValueError(f"a layer's direction field must be a noisepaint.fields.DirectionField, "
                                 f"got {type(values).__name__}")
        else:
            paramfields.check_name(name)
        if values is None:
            own.pop(name, None)
        elif name == "direction":
            own[name] = values
        elif isinstance(values, (paramfields.ScalarField, paramfields.TexelField)):
            if values.name != name:
                raise ValueError(f"a {values.name!r} field given as {name!r}")
            own[name] = values
        else:
            own[name] = paramfields.check_values(name, values, where=f"layers[{index}].")
        fields = self.fields[:index] + (own,) + self.fields[index + 1:]
        return Layers(self.layers, self.units, fields, self.direction_field)

    def bind(self, surface) -> "Layers":
        """The stack with its per-vertex fields on `surface` (their length checked against its
        vertices), as the evaluator needs them."""
        from .. import paramfields

        if not any(self.fields):
            return self
        bound = []
        for k, own in enumerate(self.fields):
            mine = {}
            for name, f in own.items():
                if name == "direction":  # a DirectionField lives on its surface
                    if f.surface is not surface and len(f.vectors) != len(surface.vertices):
                        raise ValueError(f"layers[{k}]'s direction field is on {len(f.vectors)} vertices, the mesh "
                                         f"{surface.name} has {len(surface.vertices)}")
                    mine[name] = f
                    continue
                if isinstance(f, paramfields.TexelField):  # per face corner: the faces must be the same
                    if len(f.uvs) != len(surface.faces):
                        raise ValueError(f"layers[{k}].fields.{name} was painted on {len(f.uvs)} faces, the mesh "
                                         f"{surface.name} has {len(surface.faces)}")
                    mine[name] = f if f.surface is surface else paramfields.TexelField(surface, f.uvs, f.image, name)
                    continue
                values = f.values if isinstance(f, paramfields.ScalarField) else f
                if isinstance(f, paramfields.ScalarField) and f.surface is surface:
                    mine[name] = f
                    continue
                if len(values) != len(surface.vertices):
                    raise ValueError(f"layers[{k}].fields.{name} has {len(values)} values, the mesh "
                                     f"{surface.name} has {len(surface.vertices)} vertices (noisepaint inspect "
                                     "counts them, after welding)")
                mine[name] = paramfields.ScalarField(surface, values, name)
            bound.append(mine)
        return Layers(self.layers, self.units, tuple(bound), self.direction_field)

    def check_domain(self, domain: str, compensate: bool = True) -> None:
        """Raise ValueError, before any work, where a layer's family cannot be evaluated in
        `domain`: the lattice noises have no surface domain and cannot compensate the atlas's
        distortion."""
        if domain not in DOMAINS:
            raise ValueError(f"domain must be one of {DOMAINS}, got {domain!r}")
        for layer in self.layers:
            why = getattr(layer.noise(), "unsupported", lambda d, c: None)(domain, compensate)
            if why:
                raise ValueError(why)

    @property
    def anisotropic(self) -> bool:
        return any(layer.isotropy < 1.0 for layer in self.layers)

    @property
    def max_frequency(self) -> float:
        return max(layer.frequency for layer in self.layers)

    @property
    def finest_frequency(self) -> float:
        """The highest frequency of any layer's octaves (a fractal layer's last one)."""
        return max(layer.frequency * layer.lacunarity ** (layer.octaves - 1) for layer in self.layers)

    def evaluate(self, samples, domain: str = "surface", *, filtered: bool = True, compensate: bool = True,
                 filter_width: float = 0.5, return_variance: bool = False, threads=None, sharpness: float = 4.0):
        """The stack's noise at `samples` (a :class:`~noisepaint.samples.Samples`) in `domain`.

        ``"surface"`` reads positions, normals, directions (anisotropic layers) and footprints;
        ``"solid"`` positions and footprints; ``"uv"`` uvs, uv_footprints and (with
        ``compensate``) uv_jacobians; ``"triplanar"`` positions, normals and footprints, blending
        three projections with ``sharpness`` (:mod:`noisepaint.noise.triplanar`).
        ``filtered=False`` ignores the footprints. Frequencies must be in world units
        (:meth:`resolve`). Returns float32 values, zero mean and unit variance before filtering, or
        (values, surviving variance) with ``return_variance``.
        """
        if self.units != "world":
            raise ValueError("evaluate needs frequencies per world unit: resolve the stack first "
                             "(layers.resolve(bounding-box diagonal))")
        if domain == "triplanar":
            from .. import _validate as V

            sharpness = V.positive("sharpness", sharpness, upper=64.0)
        if any(self.fields):  # each layer checks and evaluates what it needs there
            return self._evaluate_fields(samples, domain, filtered, compensate, filter_width, return_variance,
                                         threads, sharpness)
        # per layer: aligned layers read the samples' directions, isotropic ones none
        calls = {aligned: _domain_call(samples, domain, filtered, compensate, aligned, sharpness)
                 for aligned in {layer.isotropy < 1.0 for layer in self.layers}}
        import numpy as np

        # summed in double as _evaluate_fields sums, so that a layer's values do not change in
        # the last bits where a painted field comes to exist elsewhere on it
        value = var = None
        w2 = 0.0
        for layer in self.layers:
            out = calls[layer.isotropy < 1.0](layer.noise(filter_width), threads, return_variance)
            v, s = out if return_variance else (out, None)
            w = np.float64(layer.weight)  # a float64 scalar: the products are float64, as there
            value = w * v if value is None else value + w * v
            w2 += w * w
            if return_variance:
                var = (w * w) * s if var is None else var + (w * w) * s
        value = (value / np.sqrt(w2)).astype(np.float32)
        if return_variance:
            return value, (var / w2).astype(np.float32)
        return value

    def _evaluate_fields(self, samples, domain, filtered, compensate, filter_width, return_variance, threads,
                         sharpness):
        """evaluate with parameter fields. A mask gives per-sample weights wᵢ mᵢ, and a layer is
        evaluated only where its mask is above zero; where no layer shows, the value is 0 and the
        variance 1 (nothing lost). Frequency and isotropy fields make the layer's kernels take
        them where their impulses lie (GaborNoise.varying)."""
        import numpy as np

        from .. import paramfields

        if samples.face is None or samples.barycentrics is None:
            raise ValueError("layers with parameter fields need the samples' face and barycentrics (where on "
                             "the surface they are)")
        n = len(samples)
        value, w2, var = np.zeros(n), np.zeros(n), np.zeros(n)
        for k, layer in enumerate(self.layers):
            own = self.fields[k]
            for name, f in own.items():
                if name != "direction" and not isinstance(f, (paramfields.ScalarField, paramfields.TexelField)):
                    raise ValueError(f"layers[{k}].fields.{name} is per vertex: bind the stack to its surface first "
                                     "(layers.bind(surface))")
            mask = own.get("mask")
            w = np.full(n, layer.weight) if mask is None else \
                layer.weight * paramfields.mask_weights(mask.at(samples.face, samples.barycentrics))
            rows = np.flatnonzero(w > 0.0)
            if not len(rows):
                continue
            part = samples if len(rows) == n else samples.take(rows)
            along = self.direction_field
            if "direction" in own:  # the layer's own direction field, read where its samples lie
                along = own["direction"]
                part, layer = _along(part, along, layer)
            if "frequency" in own or "isotropy" in own or "bandwidth" in own:
                if layer.family not in IMPULSE_FAMILIES:
                    raise ValueError(f"layers[{k}] is {layer.family} noise: painted frequency, isotropy and bandwidth "
                                     "act on Gabor kernels where their impulses lie; paint them on a gabor or "
                                     "phasor layer")
                out = _varying_call(part, domain, filtered, oriented(layer, own),
                                    own.get("frequency"), k, along, own.get("isotropy"), own.get("bandwidth"))(
                    layer.noise(filter_width), threads, return_variance)
            else:
                out = _domain_call(part, domain, filtered, compensate, layer.isotropy < 1.0, sharpness)(
                    layer.noise(filter_width), threads, return_variance)
            v, s = out if return_variance else (out, None)
            wr = w[rows]
            value[rows] += wr * v
            w2[rows] += wr * wr
            if return_variance:
                var[rows] += wr * wr * s
        shown = w2 > 0.0
        norm = np.sqrt(np.where(shown, w2, 1.0))
        value = (value / norm).astype(np.float32)
        if return_variance:
            return value, np.where(shown, var / np.where(shown, w2, 1.0), 1.0).astype(np.float32)
        return value


def oriented(layer, fields) -> bool:
    """Whether a layer with the fields `fields` (names) has kernels a direction field orients:
    it is anisotropic, or its isotropy is a field (taken at each impulse, below 1 somewhere)."""
    return layer.isotropy < 1.0 or "isotropy" in fields


def _along(samples, field, layer):
    """`samples` and `layer` as a layer with its own direction field `field` needs them: the
    samples' directions and uv Jacobians taken from it; along a line field (symmetry 2) an
    anisotropic layer gets zero-phase kernels (as :meth:`Layers.for_field` gives)."""
    from ..fields import corner_uv_jacobians, jacobians_at

    changes = {"directions": field.at(samples.face, samples.barycentrics)}
    if samples.uv_jacobians is not None and field.surface.has_uvs:
        jac = field.__dict__.get("_uv_jacobians")
        if jac is None:
            jac = field.__dict__["_uv_jacobians"] = corner_uv_jacobians(field.surface, field)
        changes["uv_jacobians"] = jacobians_at(jac, samples.face, samples.barycentrics)
    if field.symmetry == 2 and layer.isotropy < 1.0:
        layer = replace(layer, phase="zero")
    return replace(samples, **changes), layer


def _varying_call(samples, domain: str, filtered: bool, anisotropic: bool, field, index: int, directions=None,
                  isotropy=None, bandwidth=None):
    """As _domain_call, for a layer whose frequency follows `field`, whose isotropy follows
    `isotropy` and whose bandwidth follows `bandwidth` (any may be None; GaborNoise.varying); an
    anisotropic surface layer (one with an isotropy field is) takes `directions` (a
    DirectionField, when the stack has one) where its impulses lie, else the samples'
    directions."""
    if domain not in ("surface", "solid"):
        which = "a frequency field" if field is not None else \
            "an isotropy field" if isotropy is not None else "a bandwidth field"
        raise ValueError(f"layers[{index}] has {which}, which surface and solid noise take; "
                         f"the {domain} domain does not")

    def need(name, why):
        if getattr(samples, name) is None:
            raise ValueError(f"{domain} noise needs the samples' {name} ({why})")
        return getattr(samples, name)

    pts = need("positions", f"{domain} noise is 3D")
    nrm = need("normals", "surface kernels live in the tangent planes") if domain == "surface" else None
    dirs = None
    at_impulses = domain == "surface" and anisotropic and directions is not None
    if domain == "surface" and not at_impulses:  # as _domain_call: isotropic layers take none
        dirs = need("directions", "a direction field for anisotropic layers") if anisotropic else None
    fp = need("footprints", "filtering; or filtered=False") if filtered else None

    def call(noise, threads, rv):
        from ..paramfields import DirectionVoxels
        from .gabor import width_factor

        # voxels that reach as far as the widest kernel: at the field's lowest scale and the
        # narrowest bandwidth (a kernel's width follows gabor.width_factor)
        lowest = 1.0 if field is None else field.range[0]
        if bandwidth is not None:
            lowest *= min(1.0, float(width_factor(bandwidth.range[0]) / width_factor(noise.bandwidth)))
        reach = noise.field_reach(lowest)
        along = DirectionVoxels.of(directions, reach) if at_impulses else None
        scale = None if field is None else field.voxels(reach=reach)
        widths = None
        if bandwidth is not None:  # on the frequency field's voxels, which it multiplies
            widths = bandwidth.voxels(reach=reach, spacing=None if scale is None else scale.spacing)
        return noise.varying(pts, nrm, dirs, fp, field=scale, direction_field=along,
                             isotropy_field=None if isotropy is None else isotropy.voxels(reach=reach),
                             bandwidth_field=widths, threads=threads, return_variance=rv)

    return call


def _domain_call(samples, domain: str, filtered: bool, compensate: bool, anisotropic: bool, sharpness: float = 4.0):
    """noise, threads, return_variance -> that GaborNoise evaluation of `samples` in `domain`,
    after checking that the samples have what the domain reads (`sharpness`: triplanar's blend)."""
    def need(name, why):
        if getattr(samples, name) is None:
            raise ValueError(f"{domain} noise needs the samples' {name} ({why})")
        return getattr(samples, name)

    if domain == "uv":
        uv = need("uvs", "uv noise lives in the atlas")
        jac = need("uv_jacobians", "distortion compensation; or compensate=False") if compensate else None
        fp = need("uv_footprints", "filtering; or filtered=False") if filtered else None
        return lambda noise, threads, rv: noise.uv(uv, jacobians=jac, footprints=fp, threads=threads,
                                                   return_variance=rv)
    if domain == "solid":
        pts = need("positions", "solid noise is 3D")
        fp = need("footprints", "filtering; or filtered=False") if filtered else None
        return lambda noise, threads, rv: noise.solid(pts, footprints=fp, threads=threads, return_variance=rv)
    if domain == "triplanar":
        from . import triplanar

        pts = need("positions", "triplanar noise projects the 3D position")
        nrm = need("normals", "the blend weights follow the normal")
        fp = need("footprints", "filtering; or filtered=False") if filtered else None
        return lambda noise, threads, rv: triplanar.evaluate(noise, pts, nrm, fp, sharpness=sharpness,
                                                             threads=threads, return_variance=rv)
    if domain == "surface":
        pts = need("positions", "surface noise is 3D")
        nrm = need("normals", "surface kernels live in the tangent planes")
        dirs = need("directions", "a direction field for anisotropic layers") if anisotropic else None
        fp = need("footprints", "filtering; or filtered=False") if filtered else None
        return lambda noise, threads, rv: noise.surface(pts, nrm, dirs, footprints=fp, threads=threads,
                                                        return_variance=rv)
    raise ValueError(f"domain must be one of {DOMAINS}, got {domain!r}")
