"""Anisotropic noise (Goldberg, Zwicker and Durand 2008): a noise whose spectrum is built, per
sample, from oriented sub-bands, so that it can take any orientation and anisotropy, be
compensated for a parameterisation's distortion and be filtered anisotropically, all through
per-sample weights.

>>> import numpy as np
>>> from noisepaint.noise.anisotropic import AnisotropicNoise
>>> v = AnisotropicNoise(frequency=8.0, orientation=0.5).uv(np.random.default_rng(0).random((20000, 2)))
>>> bool(abs(float(v.std()) - 1.0) < 0.1)
True

The sub-bands are periodic tiles of white noise filtered in the frequency domain by a window
that is one octave wide in log |f| (a raised cosine around fₛ = 2ˢ f_low) and one sector wide in
angle (a raised cosine of width π/O around θₒ, mirrored so the tile is real): the windows of
neighbouring octaves and sectors overlap so that their squares sum to 1, and each tile has unit
variance. A noise of spectrum S is then Σ wₛₒ Tₛₒ(x) / √(Σ wₛₒ²) with wₛₒ² = S(νₛₒ), νₛₒ the
sub-band's frequency vector: here S is Gabor noise's power — a Gaussian in log frequency of the
kernel's bandwidth around F0, and in angle around the orientation (isotropy spreads it).

Per sample, a uv Jacobian J = d(surface tangent frame)/d(uv) maps a sub-band's uv frequency ν
to the surface as J⁻ᵀν: its weight is taken there, so the noise has the asked-for spectrum on the
surface (distortion compensation). A footprint F (uv per pixel) sees the sub-band at Fᵀν cycles
per pixel: its weight fades out between ¼ and ½ (anisotropic filtering: a sub-band across a
long footprint goes, one along it stays). The surviving variance is the weights' squared sum
after the fade over before.
"""
from __future__ import annotations

import math

import numpy as np

from .. import _validate as V

__all__ = ["AnisotropicNoise"]


def _subband_tiles(n: int, octaves: int, sectors: int, f_band: float, seed: int) -> np.ndarray:
    """(octaves, sectors, n, n) unit-variance tiles, every octave's centred on `f_band` cycles per
    texel of its own tile (each octave is read at its own scale)."""
    rng = np.random.default_rng(seed)
    f = np.fft.fftfreq(n)
    FX, FY = np.meshgrid(f, f)
    r = np.hypot(FX, FY)
    with np.errstate(divide="ignore"):
        logr = np.log2(np.where(r > 0, r, 1e-12))
    theta = np.mod(np.arctan2(FY, FX), math.pi)  # a real tile's spectrum is symmetric: angles mod pi
    out = np.empty((octaves, sectors, n, n), np.float32)
    for s in range(octaves):
        # raised cosine in log2 |f| around log2 f_s, one octave either side: squares sum to 1
        d = logr - math.log2(f_band)
        radial = np.where(np.abs(d) < 1, np.cos(0.5 * math.pi * d), 0.0) * (r > 0)
        for o in range(sectors):
            a = np.mod(theta - o * math.pi / sectors + math.pi / 2, math.pi) - math.pi / 2
            angular = np.where(np.abs(a) < math.pi / sectors, np.cos(0.5 * math.pi * a * sectors / math.pi), 0.0)
            tile = np.fft.ifft2(np.fft.fft2(rng.standard_normal((n, n))) * radial * angular).real
            out[s, o] = tile / tile.std()
    return out


class AnisotropicNoise:
    """Anisotropic noise with Gabor noise's spectrum (frequency, bandwidth in octaves,
    orientation in radians, isotropy in [0, 1]) on the uv plane, from 5 octaves x `sectors`
    sub-band tiles of `tile`² texels (storage: 5 x sectors x tile² floats, 10 MB at the
    defaults) centred on `frequency` / 4 to 4 x `frequency`."""

    def __init__(self, frequency=8.0, bandwidth=1.0, orientation=0.0, isotropy=0.0, seed=0, tile=256,
                 sectors=8, filter_width=0.5):
        frequency = V.positive("frequency", frequency)
        if not (0 < bandwidth <= 4):
            raise ValueError(f"bandwidth must be in (0, 4] octaves, got {bandwidth!r}")
        if not (0 <= isotropy <= 1):
            raise ValueError(f"isotropy must be in [0, 1], got {isotropy!r}")
        if not (isinstance(tile, (int, np.integer)) and 32 <= tile <= 1024 and tile % 2 == 0):
            raise ValueError(f"tile must be an even integer in 32..1024, got {tile!r}")
        self.frequency, self.bandwidth, self.orientation = frequency, float(bandwidth), float(orientation)
        self.isotropy, self.seed, self.tile, self.sectors = float(isotropy), int(seed), int(tile), int(sectors)
        self.filter_width = float(filter_width)
        self.octaves = 5
        # each octave's tile is read at its own scale, its band's middle at 1/12 cycle per texel
        # (the band's upper edge at 1/6: bilinear reading keeps it); a tile of 256 repeats every
        # 21 periods of its band
        self._f_band = 1.0 / 12.0
        self._tiles = None        # (octaves, sectors, n, n): what uv_reference reads
        self._interleaved = None  # (octaves, n, n, sectors), _tiles its view: what the C++ sum reads

    @property
    def storage(self) -> int:
        return 4 * self.octaves * self.sectors * self.tile ** 2

    def _band_vectors(self, shift: int = 0):
        """(octaves, sectors, 2): each sub-band's frequency vector in cycles per uv unit, the
        octaves F0 2^(s - 2 + shift)."""
        s = np.arange(self.octaves)[:, None]
        o = np.arange(self.sectors)[None, :]
        mag = self.frequency * 2.0 ** (s - 2 + shift) * np.ones_like(o)
        ang = o * math.pi / self.sectors * np.ones_like(s)
        return np.stack([mag * np.cos(ang), mag * np.sin(ang)], axis=-1)

    def _target_power(self, nu):
        """Gabor noise's power at frequency vectors nu (..., 2), up to a constant: a Gaussian in
        log2 |nu| of standard deviation bandwidth / 2.355 (the half maximum at ± bandwidth / 2)
        around F0, and, in angle (mod pi), of spread isotropy x 90 degrees around the orientation."""
        mag = np.hypot(nu[..., 0], nu[..., 1])
        sd = self.bandwidth / 2.3548
        with np.errstate(divide="ignore"):
            radial = np.exp(-0.5 * (np.log2(np.maximum(mag, 1e-300) / self.frequency) / sd) ** 2)
        ang = np.mod(np.arctan2(nu[..., 1], nu[..., 0]) - self.orientation + math.pi / 2, math.pi) - math.pi / 2
        spread = max(self.isotropy * math.pi / 2, math.pi / (2 * self.sectors))  # at least a sector
        beyond = (np.abs(ang) - spread) / (0.5 * math.pi / self.sectors)  # in half-sectors past the spread
        angular = np.where(np.abs(ang) <= spread, 1.0, np.exp(-0.5 * beyond ** 2))
        return radial * angular

    def _read(self, uv, shift: int = 0):
        """Every sub-band at uv (k, 2), bilinearly, each octave's tile at its own scale: octave
        m = s - 2 + shift (frequency F0 2^m) reads tile m mod 5, so samples of neighbouring shifts
        share their common octaves exactly. (k, octaves, sectors)."""
        if self._tiles is None:
            tiles = _subband_tiles(self.tile, self.octaves, self.sectors, self._f_band, self.seed)
            # bilinear reading loses some of a band's variance: each tile is scaled back to 1 as read
            self._tiles = tiles
            probe = np.random.default_rng(777).random((50_000, 2)) * self.tile * self._f_band * 4.0 / self.frequency
            read = self._read(probe, shift=2)  # octaves 0..4 in tile order
            self._tiles = (tiles / read.std(axis=0)[:, :, None, None]).astype(np.float32)
        n = self.tile
        out = np.empty((len(uv), self.octaves, self.sectors))
        for s in range(self.octaves):
            m = s - 2 + shift
            f_s = self.frequency * 2.0 ** m
            t = uv * (f_s / self._f_band)  # in texels of octave m's tile
            fl = np.floor(t)
            f = t - fl
            i = fl.astype(np.int64)
            x0, y0 = i[:, 0] % n, i[:, 1] % n
            x1, y1 = (x0 + 1) % n, (y0 + 1) % n
            fx, fy = f[:, 0][:, None], f[:, 1][:, None]
            T = self._tiles[m % self.octaves]
            out[:, s] = ((1 - fx) * (1 - fy) * T[:, y0, x0].T + fx * (1 - fy) * T[:, y0, x1].T
                         + (1 - fx) * fy * T[:, y1, x0].T + fx * fy * T[:, y1, x1].T)
        return out

    def _prepare(self):
        """The sub-band tiles, made and scaled on first use, with the sectors innermost
        (octaves, n, n, sectors): one texel's sub-bands on one cache line for the C++ sum."""
        if self._tiles is None:
            self._read(np.zeros((1, 2)))
        if self._interleaved is None:
            self._interleaved = np.ascontiguousarray(self._tiles.transpose(0, 2, 3, 1))
            self._tiles = self._interleaved.transpose(0, 3, 1, 2)  # a view: one copy of the tiles
        return self._interleaved

    def uv(self, uv, jacobians=None, footprints=None, threads=None, return_variance=False):
        """The noise at uv (n, 2); `jacobians` (n, 2, 2) d(surface tangent frame)/d(uv) per
        sample, as GaborNoise.uv takes them (fields.uv_jacobians), for distortion compensation;
        `footprints` (n, 2, 2) d(uv)/d(pixel) for filtering. In C++ (noisepaint/anisotropic.h):
        the sum :meth:`uv_reference` writes in NumPy."""
        from .. import _core

        uv, J, F = self._checked(uv, jacobians, footprints)
        spread = max(self.isotropy * math.pi / 2, math.pi / (2 * self.sectors))
        value, surviving = _core.anisotropic_noise(self._prepare(), uv, J, F, self.frequency, self.bandwidth / 2.3548,
                                                   self.orientation, spread, self._f_band, self.filter_width, threads)
        return (value, surviving) if return_variance else value

    def _checked(self, uv, jacobians, footprints):
        uv = np.ascontiguousarray(uv, dtype=np.float64)
        if uv.ndim != 2 or uv.shape[1] != 2:
            raise ValueError(f"uv must be (n, 2), got shape {uv.shape}")
        n = len(uv)
        J = F = None
        if jacobians is not None:
            J = np.asarray(jacobians, dtype=np.float64)
            if J.shape != (n, 2, 2):
                raise ValueError(f"jacobians must be (n, 2, 2), got shape {J.shape}")
        if footprints is not None:
            F = np.asarray(footprints, dtype=np.float64)
            if F.shape != (n, 2, 2):
                raise ValueError(f"footprints must be (n, 2, 2), got shape {F.shape}")
        return uv, None if J is None else np.ascontiguousarray(J), None if F is None else np.ascontiguousarray(F)

    def uv_reference(self, uv, jacobians=None, footprints=None, return_variance=False):
        """:meth:`uv` the readable way, in NumPy: the reference the tests hold the C++ sum to."""
        uv, J, F = self._checked(uv, jacobians, footprints)
        n = len(uv)
        # the octaves a sample reads are centred on the uv frequency of a surface frequency F0,
        # about F0 sqrt|det J|: a shift of whole octaves, the same on a face
        shift = np.zeros(n, np.int64)
        if J is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                scale = np.log2(np.sqrt(np.abs(np.linalg.det(J))))
            shift = np.where(np.isfinite(scale), np.clip(np.rint(scale), -40, 40), 0).astype(np.int64)
        finite = np.isfinite(uv).all(axis=1)
        value, surviving = np.full(n, np.nan), np.ones(n)
        for k in np.unique(shift):
            rows = np.flatnonzero(shift == k)
            nu = self._band_vectors(int(k))  # (octaves, sectors, 2) in uv
            if J is None:
                w2 = np.tile(self._target_power(nu), (len(rows), 1, 1))
            else:  # J = d(surface)/d(uv): a surface frequency k is the uv frequency J^T k, so a uv
                # frequency nu is J^-T nu on the surface
                Jinv_T = np.linalg.inv(J[rows]).transpose(0, 2, 1)
                w2 = self._target_power(np.einsum("kij,abj->kabi", Jinv_T, nu))
            before = w2.sum(axis=(1, 2))
            if F is not None:
                per_pixel = np.hypot(*np.moveaxis(np.einsum("kji,abj->kabi", F[rows], nu), -1, 0))
                w2 = w2 * np.clip(2.0 - 4.0 * per_pixel * 2.0 * self.filter_width, 0.0, 1.0) ** 2
            surviving[rows] = w2.sum(axis=(1, 2)) / np.maximum(before, 1e-300)
            ok = rows[finite[rows]]
            if len(ok):
                bands = self._read(uv[ok], int(k))
                w = np.sqrt(w2[finite[rows]])
                value[ok] = (w * bands).sum(axis=(1, 2)) / np.sqrt(np.maximum(before[finite[rows]], 1e-300))
        value = value.astype(np.float32)
        if return_variance:
            return value, surviving.astype(np.float32)
        return value

    def plane(self, points, threads=None):
        return self.uv(points, threads=threads)

    # --- as a layer of a stack (GaborNoise's domain methods) ---------------------------------
    @property
    def radius(self) -> float:
        return 1.0 / self.frequency

    def field_reach(self, lowest_scale: float = 1.0) -> float:
        return self.radius / lowest_scale

    def unsupported(self, domain: str, compensate: bool = True) -> str | None:
        """Why the noise cannot be evaluated in `domain` (None: it can): its sub-bands are 2D."""
        if domain in ("surface", "solid"):
            return (f"anisotropic noise is 2D (oriented sub-band tiles) and has no {domain} domain: use uv (with "
                    "distortion compensation) or triplanar")
        return None

    def solid(self, *args, **kwargs):
        raise ValueError(self.unsupported("solid"))

    def surface(self, *args, **kwargs):
        raise ValueError(self.unsupported("surface"))

    def varying(self, *args, **kwargs):
        raise ValueError("anisotropic noise takes no painted frequency or isotropy: paint those on a gabor layer")
