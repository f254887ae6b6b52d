"""The work of a batch, as functions a Dask worker runs.

A bake is split into independent units: ``prepare`` (load a mesh, make its atlas: once per mesh
and atlas size, its result shared by every task that needs it), ``band`` (rows y0..y1 of one mip
level of one UDIM tile, written into scratch arrays on disk) and ``finish`` (pad the tile's
levels, write its files atomically). ``session`` bakes a paint session whole. Each worker keeps
the surfaces, bake plans and texel samples it made (:data:`_CACHE`), so a mesh is loaded once
per worker, not once per unit, and several maps of one mesh share their texel samples.

Every step is :mod:`noisepaint.baking`'s own (``plan_bake``, ``BakePlan.rows``, ``finish``), and
the files are written by the writers ``noisepaint bake`` uses: a batch's files are that command's.
"""
from __future__ import annotations

import os
import shutil
import threading
import time
import warnings
from collections import OrderedDict
from pathlib import Path

import numpy as np

__all__ = ["prepare", "band", "finish", "session", "scratch_arrays", "layers_of", "tile_path", "mip_sizes"]


class _LRU:
    """A small cache bounded by entry count and by bytes (a worker's memory is shared by its
    tasks); thread-safe, since a worker may run several tasks at once."""

    def __init__(self, entries: int, nbytes: float = float("inf")):
        self.entries, self.nbytes = entries, nbytes
        self._items: OrderedDict = OrderedDict()
        self._sizes: dict = {}
        self._lock = threading.Lock()

    def get(self, key, make, size=lambda value: 0):
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return self._items[key]
        value = make()  # outside the lock: two tasks may make one entry twice, never wait on each other
        with self._lock:
            self._items[key] = value
            self._sizes[key] = size(value)
            while len(self._items) > self.entries or (len(self._items) > 1 and
                                                      sum(self._sizes.values()) > self.nbytes):
                old, _ = self._items.popitem(last=False)
                self._sizes.pop(old)
        return value

    def clear(self):
        with self._lock:
            self._items.clear()
            self._sizes.clear()


def _texel_bytes(tex) -> int:
    """What a Texels record holds in arrays."""
    total = 0
    for obj in (tex, tex.samples):
        for value in vars(obj).values():
            if isinstance(value, np.ndarray):
                total += value.nbytes
    return total


_TEXEL_CACHE_BYTES = float(os.environ.get("NOISEPAINT_BATCH_TEXEL_CACHE", 1 << 30))
_CACHE = {"surfaces": _LRU(4), "plans": _LRU(8), "texels": _LRU(64, _TEXEL_CACHE_BYTES)}


# --- what a bake is made of (the same as `noisepaint bake` reads from its options) -------------

def layers_of(source):
    """The layer stack of a job's source: ("preset", name), ("layers", path) or ("layer", table);
    a table without a frequency gets the command's default (24 cycles per diagonal)."""
    from ..noise.layers import Layers

    kind, value = source
    if kind == "preset":
        return Layers.preset(value)
    if kind == "layers":
        return Layers.load(value)
    if kind == "layer":
        table = dict(value)
        if "frequency" not in table:
            table.update(frequency=24.0, units="diagonal")
        return Layers.single(**table)
    raise ValueError(f"no layers in a {kind} source")


def _directions(direction, surface):
    if direction == "curvature":
        from ..fields import curvature_directions

        return curvature_directions(surface)
    return direction


def tile_path(path, tile: int, tiles) -> Path:
    """The file of one UDIM tile: <UDIM> in the name replaced, or .NNNN before the extension
    when the uvs span several tiles (as `noisepaint bake` names them)."""
    path = Path(path)
    if len(tiles) == 1 and "<UDIM>" not in path.name:
        return path
    name = path.name.replace("<UDIM>", str(tile)) if "<UDIM>" in path.name else f"{path.stem}.{tile}{path.suffix}"
    return path.with_name(name)


def mip_sizes(size: int, mipmaps: bool) -> list[tuple[int, int]]:
    sizes = [(size, size)]
    while mipmaps and sizes[-1] != (1, 1):
        w, h = sizes[-1]
        sizes.append((max(1, w // 2), max(1, h // 2)))
    return sizes


# --- test hooks ------------------------------------------------------------------------------

def _test_hooks() -> None:
    """Tests only. NOISEPAINT_BATCH_TEST_CRASH=FILE: the first unit to start (the one that makes
    FILE) kills its worker process, as a crash or an out-of-memory kill would.
    NOISEPAINT_BATCH_TEST_PAUSE=S: every unit takes S seconds more (so a batch can be interrupted)."""
    marker = os.environ.get("NOISEPAINT_BATCH_TEST_CRASH")
    if marker:
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            pass
        else:
            os.close(fd)
            os._exit(17)
    pause = os.environ.get("NOISEPAINT_BATCH_TEST_PAUSE")
    if pause:
        time.sleep(float(pause))


# --- units -----------------------------------------------------------------------------------

def prepare(mesh: str, atlas: bool, atlas_mode: str, size: int) -> dict:
    """Load `mesh` and make its atlas where it needs one (``atlas`` or no uvs), packed for `size`
    texels as `noisepaint bake` packs it. Returns the atlas (None: the file's own uvs), the UDIM
    tiles and the layout's warnings."""
    from .. import meshio, udim

    # the mesh's own warnings (non-manifold edges, ...) go to the summary, not a worker's stderr
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        surface = meshio.load_surface(mesh)
        uv = None
        if atlas or not surface.has_uvs:
            surface = surface.with_atlas(resolution=size, mode=atlas_mode)
            uv = (surface.uvs, surface.uv_faces, surface.atlas_info)
    tiles = udim.tiles(surface)
    if not tiles:
        raise ValueError(f"{Path(mesh).name}: no face's uvs lie in the UDIM range (u 0..10, v >= 0): set atlas = "
                         "true to make a new atlas")
    return {"uv": uv, "tiles": tiles, "faces": len(surface.faces),
            "warnings": [str(w.message) for w in caught] + list(udim.layout(surface).lines())}


def _surface(mesh: str, prep: dict):
    """The worker's surface of `mesh` with the atlas `prep` made (loaded once per worker)."""
    from .. import meshio

    uv = prep["uv"]
    key = (mesh, os.stat(mesh).st_mtime_ns, None if uv is None else uv[2].get("resolution"),
           None if uv is None else uv[2].get("mode"), None if uv is None else len(uv[0]))

    def make():
        surface = meshio.load_surface(mesh)
        return surface if uv is None else surface.with_uvs(uv[0], uv[1], atlas_info=uv[2])

    return _CACHE["surfaces"].get(key, make)


def _plan(spec: dict, prep: dict, tile: int):
    """The bake plan of one UDIM tile of bake `spec` (made once per worker)."""
    from .. import baking

    def make():
        surface = _surface(spec["mesh"], prep)
        o = spec["options"]
        return baking.plan_bake(surface, layers_of(spec["source"]), size=spec["size"], domain=o["domain"],
                                filtered=o["filtered"], padding=o["padding"], mipmaps=o["mipmaps"],
                                directions=_directions(o["direction"], surface), compensate=o["compensate"],
                                variance=spec["variance"], filter_width=o["filter_width"], threads=spec["threads"],
                                udim=tile, sharpness=o["sharpness"])

    return _CACHE["plans"].get((spec["key"], tile), make)


def _texels(spec: dict, prep: dict, plan, level: int, y0: int, y1: int):
    """Texel samples of rows y0..y1, shared by the bakes of one mesh, size and tile whose noise
    needs the same frames (the direction field and Jacobians they are made with)."""
    o = spec["options"]
    w, h = plan.sizes[level]
    frames = (o["domain"] == "surface" or (o["domain"] == "uv" and o["compensate"]), o["domain"],
              str(o["direction"]), plan.layers.anisotropic, o["compensate"])
    key = (spec["mesh_key"], w, h, plan.udim, y0, y1, frames)
    return _CACHE["texels"].get(key, lambda: plan.samples(level, y0, y1), _texel_bytes)


def scratch_arrays(folder, sizes, variance: bool, mode: str = "r+", levels=None) -> list[dict]:
    """Per mip level, the scratch arrays a tile's bands are written into (.npy files in
    `folder`): value, variance (when kept) and coverage. ``mode="w+"`` makes them, their space
    reserved on the disk at once (a full disk fails here, with its reason, not later inside a
    memory map)."""
    folder = Path(folder)
    arrays = []
    for level, (w, h) in enumerate(sizes):
        if levels is not None and level not in levels:
            arrays.append({})
            continue
        names = {"value": np.float32, "cover": np.uint8, **({"variance": np.float32} if variance else {})}
        level_arrays = {}
        for name, dtype in names.items():
            path = folder / f"{level}-{name}.npy"
            if mode == "w+":
                a = np.lib.format.open_memmap(path, mode="w+", dtype=dtype, shape=(h, w))
                if name == "variance":
                    a[...] = 1.0  # texels no band covers keep the variance of unfiltered noise, as bake's do
                a.flush()
                del a
                with open(path, "r+b") as f:
                    os.posix_fallocate(f.fileno(), 0, os.fstat(f.fileno()).st_size)
                level_arrays[name] = path
            else:
                level_arrays[name] = np.load(path, mmap_mode=mode)
        arrays.append(level_arrays)
    return arrays


def band(spec: dict, prep: dict, tile: int, level: int, y0: int, y1: int, scratch: str) -> dict:
    """Rows y0..y1 of mip level `level` of `tile`: evaluated and written into the scratch
    arrays. Returns how many texels two triangles claim, and the warnings raised."""
    _test_hooks()
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plan = _plan(spec, prep, tile)
        value, var, cover, overlaps = plan.rows(level, y0, y1, texels=_texels(spec, prep, plan, level, y0, y1))
        arrays = scratch_arrays(scratch, plan.sizes, spec["variance"], levels=[level])[level]
        arrays["value"][y0:y1] = value
        arrays["cover"][y0:y1] = cover
        if var is not None:
            arrays["variance"][y0:y1] = var
        for a in arrays.values():
            a.flush()
    return {"overlaps": int(overlaps), "level": level, "texels": int(value.size),
            "seconds": time.perf_counter() - start, "warnings": [str(w.message) for w in caught]}


def finish(spec: dict, prep: dict, tile: int, scratch: str, bands: list) -> dict:
    """Pad the tile's levels (all bands done: `bands` are their results) and write its files,
    atomically and all together; the scratch arrays are removed whatever happens."""
    from .. import baking, texio, udim
    from ..io_util import Outputs

    try:
        _test_hooks()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            plan = _plan(spec, prep, tile)
            arrays = scratch_arrays(scratch, plan.sizes, spec["variance"])
            levels = []
            for level, a in enumerate(arrays):
                overlapping = sum(b["overlaps"] for b in bands if b["level"] == level)
                levels.append(plan.finish(level, a["value"], a.get("variance"), a["cover"], overlapping))
            result = plan.result(levels)
            normals = {}
            tiles = prep["tiles"]
            with Outputs() as outputs:
                for o in spec["outputs"]:
                    target = tile_path(o["path"], tile, tiles)
                    if o["map"] == "noise":
                        texio.write_data(target, result, half=not o["float"], variance=o["variance_channel"])
                    elif o["map"] == "color":
                        texio.write_color(target, result, o["colormap"], bits=o["bits"])
                    else:
                        if o["strength"] not in normals:
                            normals[o["strength"]] = baking.normal_map(result, o["strength"], threads=spec["threads"])
                        texio.write_normal_map(target, normals[o["strength"]], bits=o["bits"])
            covered = udim.coverage(plan.surface, {tile: result})
        return {"written": [str(p) for p in outputs.written], "coverage": covered,
                "warnings": [str(w.message) for w in caught]}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def session(spec: dict) -> dict:
    """A paint session baked whole at the bake's size, to its outputs (`noisepaint bake --session`)."""
    from .. import texio
    from ..data import mesh_path
    from ..io_util import Outputs
    from ..paint import session as SF
    from ..paint.bake import bake_canvas

    _test_hooks()
    s = SF.load(spec["source"][1])
    mesh = mesh_path(spec["mesh"]) if spec["mesh"] else s.mesh_path
    surface = SF.surface_for(s, mesh)
    size = spec["size"]
    canvas = SF.canvas_for(s, surface, threads=spec["threads"]) if size == s.size else None
    if canvas is None:
        canvas = SF.canvas_for(s, surface, size=size, threads=spec["threads"])
    result = bake_canvas(canvas)
    with Outputs() as outputs:
        for o in spec["outputs"]:
            if o["map"] == "noise":
                texio.write_data(o["path"], result, half=not o["float"], variance=o["variance_channel"])
            elif o["map"] == "color":
                texio.write_color(o["path"], result, o["colormap"], bits=o["bits"])
            else:
                raise ValueError(f"{o['path']}: a session bakes noise and colour maps, not normal maps")
    return {"written": [str(p) for p in outputs.written], "coverage": None, "warnings": []}


def clear_caches() -> None:
    """Forget every cached surface, plan and texel sample of this process."""
    for cache in _CACHE.values():
        cache.clear()

