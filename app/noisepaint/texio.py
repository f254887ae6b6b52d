"""Texture files through OpenImageIO, every one written atomically.

* :func:`write_data` — raw noise (and optionally the surviving variance) as EXR, half or float,
  channels named ``noise`` (and ``variance``); with ``mipmaps`` a tiled, mip-mapped texture whose
  levels are the procedurally baked ones (EXR, or TIFF ``.tx``). Data: linear, no colour space.
* :func:`write_color` — noise through a colour map, filtered by the lost variance, as PNG or TIFF,
  8 or 16 bit, sRGB-encoded (tagged sRGB).
* :func:`write_normal_map` — a tangent-space normal map (OpenGL convention), PNG or TIFF, linear
  data (Blender: set the image node to *Non-Color*).

Every file is written to a temporary file beside the target; each OpenImageIO call is checked
(its return value and its error state), the file is closed, re-opened to verify it, synced to the
disk and only then renamed over the target (:mod:`noisepaint.io_util`): a failed or interrupted
write leaves nothing behind, never damages an existing file and raises a WriteError that says why.
"""
from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from .io_util import WriteError, atomic_path, explain

__all__ = ["write_data", "write_color", "write_normal_map", "write_rgb", "write_channels", "read_image", "DATA_EXTS",
           "COLOR_EXTS"]

DATA_EXTS = (".exr", ".tx")
COLOR_EXTS = (".png", ".tif", ".tiff")


def _oiio():
    import OpenImageIO as oiio

    return oiio


def _suffix(path: Path, allowed, what: str) -> str:
    ext = path.suffix.lower()
    if ext not in allowed:
        raise ValueError(f"{path}: {what} must be one of {', '.join(allowed)} (got {ext or 'no extension'!r})")
    return ext


class _Image:
    """One image being written to its temporary file `tmp` (for `final`): OpenImageIO reports
    errors through return values and ``geterror()``, not exceptions — a PNG writer that ran out
    of disk returns True from every call — so every call is checked both ways."""

    def __init__(self, oiio, tmp: Path, final: Path, spec):
        self.tmp, self.final = tmp, final
        self.out = oiio.ImageOutput.create(str(tmp))
        if self.out is None:
            raise WriteError(f"cannot write {final}: OpenImageIO has no writer for {final.suffix or 'it'}")
        self.check(self.out.open(str(tmp), spec, "create"))

    def check(self, ok: bool, what: str = "") -> None:
        if not ok or self.out.has_error:
            raise self._error(self.out, what)

    def _error(self, out, what: str = "") -> WriteError:
        # the first line only: a PNG writer short of disk gives one line per unwritten block
        lines = (out.geterror() or "").strip().splitlines()
        message = explain(None, self.final, self.tmp, lines[0] if lines else "the writer failed")
        return WriteError(f"{message} ({what})" if what else message)

    def append(self, spec, mode: str, what: str) -> None:
        self.check(self.out.open(str(self.tmp), spec, mode), what)

    def close(self) -> None:
        """Close, checked: the last of the file (a PNG's compressed tail, an EXR's offsets) is
        written here."""
        out, self.out = self.out, None
        if not out.close() or out.has_error:
            raise self._error(out)

    def abandon(self) -> None:
        if self.out is not None:
            self.out.close()
            self.out = None


@contextlib.contextmanager
def _image(path: Path, spec, levels: int = 1):
    """Yield an :class:`_Image` writing `path` atomically; when the block completes the file is
    closed, verified (re-opened: its size, channels and mip levels are the ones written) and
    only then renamed over `path`."""
    oiio = _oiio()
    with atomic_path(path) as tmp:
        image = _Image(oiio, tmp, path, spec)
        try:
            yield image
            image.close()
        finally:
            image.abandon()
        _verify(oiio, tmp, path, spec, levels)


_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def _verify(oiio, tmp: Path, final: Path, spec, levels: int) -> None:
    """Re-open the written file and compare its header with what was meant: a file cut off by a
    full disk that its writer did not report fails here. A PNG must also end in its IEND chunk
    (its header comes first, so a truncated PNG opens)."""
    def fail(why):
        raise WriteError(explain(None, final, tmp, f"the written file is incomplete ({why})"))

    size = tmp.stat().st_size
    if size == 0:
        fail("0 bytes")
    if final.suffix.lower() == ".png":
        with open(tmp, "rb") as f:
            f.seek(max(0, size - len(_PNG_END)))
            if f.read() != _PNG_END:
                fail("no end marker")
    inp = oiio.ImageInput.open(str(tmp))
    if inp is None:
        lines = oiio.geterror().strip().splitlines()
        fail(lines[0] if lines else "it does not open")
    try:
        got = inp.spec()
        if (got.width, got.height, got.nchannels) != (spec.width, spec.height, spec.nchannels):
            fail(f"{got.width}x{got.height}x{got.nchannels}, written {spec.width}x{spec.height}x{spec.nchannels}")
        if levels > 1:
            # EXR keeps mip levels of one subimage; TIFF keeps them as subimages
            count = 1
            while inp.seek_subimage(0, count) or inp.seek_subimage(count, 0):
                count += 1
            if count != levels:
                fail(f"{count} of {levels} mip levels")
    finally:
        inp.close()


def _write_rows(image: _Image, height: int, rows, band: int = 256) -> None:
    """Write an image of `height` rows in bands of scanlines, band r0:r1 being `rows(r0, r1)`
    (bounded memory when converting makes the rows larger)."""
    for r0 in range(0, height, band):
        r1 = min(height, r0 + band)
        image.check(image.out.write_scanlines(r0, r1, 0, np.ascontiguousarray(rows(r0, r1))))


def write_data(path, result, *, half: bool = True, variance: bool = False, mipmaps: bool | None = None,
               tile: int = 64) -> Path:
    """Write the raw noise of a bake (`result`, a :class:`~noisepaint.baking.BakeResult`).

    ``mipmaps`` (default: whether the bake has them) writes every baked level into one tiled,
    mip-mapped file. ``variance`` adds the surviving-variance channel.
    """
    oiio = _oiio()
    path = Path(path)
    ext = _suffix(path, DATA_EXTS, "a data texture")
    levels = result.levels
    if mipmaps is None:
        mipmaps = len(levels) > 1
    if mipmaps and len(levels) == 1:
        raise ValueError("mipmaps=True needs a bake with mip levels (bake(..., mipmaps=True))")
    if ext == ".tx":
        mipmaps = True
        if len(levels) == 1:
            raise ValueError(f"{path}: a .tx texture is mip-mapped; bake with mipmaps (--mipmaps)")
    if variance and levels[0].variance is None:
        raise ValueError("variance=True needs a bake with variance (bake(..., variance=True))")
    names = ("noise", "variance") if variance else ("noise",)
    fmt = "half" if half and ext == ".exr" else "float"

    def spec_of(level):
        w, h = level.size
        spec = oiio.ImageSpec(w, h, len(names), fmt)
        spec.channelnames = names
        spec.attribute("oiio:ColorSpace", "Raw")
        spec.attribute("Software", "noisepaint")
        if mipmaps:
            spec.tile_width = spec.tile_height = tile
            spec.attribute("textureformat", "Plain Texture")
            spec.attribute("wrapmodes", "periodic,periodic")
        if ext == ".exr":
            spec.attribute("compression", "zip")
        else:
            spec.attribute("tiff:write_exif", 0)
            spec.attribute("compression", "zip")
        return spec

    def pixels(level, r0, r1):
        if variance:
            return np.stack([level.value[r0:r1], level.variance[r0:r1]], axis=2).astype(np.float32)
        return np.ascontiguousarray(level.value[r0:r1, :, None], dtype=np.float32)

    def write_level(image, level):
        # in bands of rows (whole tiles when tiled): no full-size copy of a large level
        w, h = level.size
        band = tile * max(1, 1024 // tile) if mipmaps else 256
        for r0 in range(0, h, band):
            r1 = min(h, r0 + band)
            block = pixels(level, r0, r1)
            image.check(image.out.write_tiles(0, w, r0, r1, 0, 1, block) if mipmaps else
                        image.out.write_scanlines(r0, r1, 0, block))

    written = levels if mipmaps else levels[:1]
    with _image(path, spec_of(levels[0]), len(written)) as image:
        for k, level in enumerate(written):
            if k > 0:
                image.append(spec_of(level), "AppendMIPLevel" if ext == ".exr" else "AppendSubimage",
                             f"mip level {k}")
            write_level(image, level)
    return path


def _colour_bits(bits: int) -> str:
    if bits not in (8, 16):
        raise ValueError(f"bits must be 8 or 16, got {bits!r}")
    return "uint8" if bits == 8 else "uint16"


def _write_rgb_rows(path: Path, what: str, width: int, height: int, colour_space: str, bits: int, rows) -> Path:
    """Write a 3-channel 8- or 16-bit PNG/TIFF whose rows r0:r1 are `rows(r0, r1)`: floats in
    [0, 1], (r1 - r0, width, 3) — converted band by band, so no full-size copy is made."""
    oiio = _oiio()
    _suffix(path, COLOR_EXTS, what)
    fmt = _colour_bits(bits)
    spec = oiio.ImageSpec(width, height, 3, fmt)
    spec.attribute("oiio:ColorSpace", colour_space)
    spec.attribute("Software", "noisepaint")
    # zlib level 3 instead of 6: noise hardly compresses; measured on a 2048² colour bake, 37 %
    # less time for 2.6 % more bytes
    spec.attribute("png:compressionLevel", 3)
    scale = 255.0 if bits == 8 else 65535.0
    dtype = np.uint8 if bits == 8 else np.uint16
    with _image(path, spec) as image:
        _write_rows(image, height, lambda r0, r1: np.clip(np.rint(rows(r0, r1) * scale), 0, scale).astype(dtype))
    return path


def write_color(path, result, cmap: str = "gray", *, bits: int = 8, level: int = 0) -> Path:
    """Write the noise through colour map `cmap`, filtered by the variance the texel filter
    removed (the bake needs ``variance=True`` for that; without it the map is applied as is).
    sRGB-encoded, PNG or TIFF, 8 or 16 bit."""
    from . import colormaps

    _colour_bits(bits)
    colormaps.apply(np.zeros(1), cmap=cmap)  # an unknown name fails before any file is made
    lv = result.levels[level]
    w, h = lv.size

    def rows(r0, r1):
        var = None if lv.variance is None else lv.variance[r0:r1]
        return colormaps.apply(lv.value[r0:r1], var, cmap=cmap)

    return _write_rgb_rows(Path(path), "a colour image", w, h, "sRGB", bits, rows)


def write_normal_map(path, normals: np.ndarray, *, bits: int = 8) -> Path:
    """Write a tangent-space normal map (h, w, 3) in [-1, 1] as (n + 1) / 2, linear data."""
    n = np.asarray(normals)
    if n.ndim != 3 or n.shape[2] != 3:
        raise ValueError(f"normals must have shape (height, width, 3), got {n.shape}")
    return _write_rgb_rows(Path(path), "a normal map", n.shape[1], n.shape[0], "Raw", bits,
                           lambda r0, r1: n[r0:r1] * 0.5 + 0.5)


def write_rgb(path, rgb: np.ndarray, *, bits: int = 8) -> Path:
    """Write an sRGB-encoded image (h, w, 3) in [0, 1] as PNG or TIFF, 8 or 16 bit."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must have shape (height, width, 3), got {rgb.shape}")
    return _write_rgb_rows(Path(path), "an image", rgb.shape[1], rgb.shape[0], "sRGB", bits,
                           lambda r0, r1: rgb[r0:r1])


def write_channels(path, channels: dict, *, half: bool = False) -> Path:
    """Write named (h, w) float channels to an EXR (linear data)."""
    oiio = _oiio()
    path = Path(path)
    _suffix(path, (".exr",), "a channel image")
    names = tuple(channels)
    arrays = [np.asarray(channels[k], np.float32) for k in names]
    shape = arrays[0].shape
    if len(shape) != 2 or any(a.shape != shape for a in arrays):
        raise ValueError(f"channels must be (height, width) arrays of one shape, got {[a.shape for a in arrays]}")
    h, w = shape
    spec = oiio.ImageSpec(w, h, len(names), "half" if half else "float")
    spec.channelnames = names
    spec.attribute("oiio:ColorSpace", "Raw")
    spec.attribute("compression", "zip")
    spec.attribute("Software", "noisepaint")
    stacked = np.stack(arrays, axis=2)
    with _image(path, spec) as image:
        _write_rows(image, h, lambda r0, r1: stacked[r0:r1])
    return path


def read_image(path, level: int = 0) -> np.ndarray:
    """An image file (or one mip level of it) as a float32 array (h, w, channels)."""
    oiio = _oiio()
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"image {path} does not exist")
    buf = oiio.ImageBuf(str(path), 0, level)
    pixels = buf.get_pixels(oiio.FLOAT)
    if buf.has_error or pixels is None:
        raise ValueError(f"cannot read {path} (level {level}): {buf.geterror()}")
    return np.asarray(pixels)
