"""UV atlases from xatlas, computed in a worker process and cached by mesh hash.

xatlas segfaults on some meshes (an exactly symmetric ``trimesh.creation.icosphere(6)`` does), so
it never runs inside the application's process: a worker (``python -m noisepaint._atlas_worker``)
computes the atlas and writes it to a file. A worker that crashes or fails is retried on copies of
the positions perturbed by 10⁻⁵, 10⁻⁴ and 10⁻³ of the bounding-box diagonal (a perturbation breaks
the exact symmetries that trip xatlas; the uvs are then used with the unperturbed positions).
Only when every attempt fails is the error raised, naming each attempt's outcome. A timeout is
not retried: a perturbed copy takes as long.

Three modes (``MODES``): ``quality`` is xatlas's own charts, about 0.27 ms a face on a 2-core
machine (the bunny's 69k faces 18 s, 278k faces 80 s); ``fast`` is projection charts
(noisepaint.charts, seconds for a million faces) packed by xatlas's packer in the worker, or by
shelves where that fails; ``auto`` takes xatlas's charts up to 100k faces, stopping them at three
times their expected time (at least 60 s) for projection charts, and projection charts above.

The cache lives in ``$NOISEPAINT_CACHE`` (default ``$XDG_CACHE_HOME/noisepaint`` or
``~/.cache/noisepaint``); an unwritable cache is skipped with a warning.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from .io_util import atomic_path, cache_dir

ATLAS_VERSION = 4  # bump when the stored atlas changes (2: ignored faces; 3: square texel density; 4: centred)
PERTURBATIONS = (0.0, 1e-5, 1e-4, 1e-3)  # relative to the bounding-box diagonal
MODES = ("auto", "quality", "fast")
AUTO_QUALITY_FACES = 100_000   # auto: xatlas's charts up to this many faces
XATLAS_SECONDS_PER_FACE = 2.7e-4  # xatlas's charts on 2 cores: the bunny (69k) 17.8 s, 278k faces 80.5 s


_TIMED_OUT = "no atlas after"


class AtlasError(RuntimeError):
    """xatlas could not produce an atlas for this mesh."""


def _options(resolution, texels_per_unit, padding) -> dict:
    import numbers

    from . import _validate as V

    resolution = V.integer("resolution", resolution, 16, 65536, " texels")
    if padding is None:
        padding = max(2, resolution // 512)
    if isinstance(padding, bool) or not isinstance(padding, (numbers.Integral, np.integer)) \
            or not 0 <= int(padding) <= resolution // 4:
        raise ValueError(f"padding must be an integer in [0, resolution / 4] texels, got {padding!r}")
    tpu = 0.0
    if texels_per_unit is not None:
        tpu = float(texels_per_unit)
        if not (np.isfinite(tpu) and tpu > 0):
            raise ValueError(f"texels_per_unit must be a positive number, got {texels_per_unit!r}")
    return {"resolution": resolution, "padding": int(padding), "texels_per_unit": tpu}


def expected_seconds(faces: int) -> float:
    """What xatlas's charts are expected to take for a mesh of `faces` faces (this machine's kind)."""
    return XATLAS_SECONDS_PER_FACE * faces


def _key(surface, options: dict) -> str:
    import hashlib

    h = hashlib.sha256()
    h.update(surface.hash.encode())
    h.update(json.dumps({**options, "version": ATLAS_VERSION}, sort_keys=True).encode())
    return h.hexdigest()[:32]


def _run_worker(arrays: dict, options: dict, workdir: Path, timeout: float, progress_label: str | None = None):
    """One attempt in a fresh process on `arrays` (vertices and faces: charts; uvs and uv_faces:
    packing only). Returns (result dict | None, outcome text).

    With `progress_label`, a progress line shows the time spent (xatlas reports no fraction).
    Ctrl-C or any error stops the worker before it propagates."""
    src, dst = workdir / "in.npz", workdir / "out.npz"
    np.savez(src, **arrays, options=json.dumps(options))
    if dst.exists():
        dst.unlink()
    env = dict(os.environ)
    # the worker must import this same package, wherever it was imported from
    env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parent.parent)]
                                        + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    from .progress import bar as progress_bar

    bar = progress_bar(desc=progress_label, unit="s", disable=progress_label is None, leave=False,
               bar_format="{desc}: {elapsed} elapsed")
    with open(workdir / "stderr.txt", "w+") as err:
        proc = subprocess.Popen([sys.executable, "-m", "noisepaint._atlas_worker", str(src), str(dst)],
                                stdout=subprocess.DEVNULL, stderr=err, env=env)
        try:
            start = time.monotonic()
            while True:
                try:
                    proc.wait(timeout=0.25)
                    break
                except subprocess.TimeoutExpired:
                    bar.refresh()
                    if time.monotonic() - start > timeout:
                        proc.kill()
                        proc.wait()
                        return None, f"{_TIMED_OUT} {timeout:.0f} s (stopped)"
        finally:
            if proc.poll() is None:  # Ctrl-C or an error here: never leave the worker running
                proc.kill()
                proc.wait()
            bar.close()
        err.seek(0)
        stderr = err.read()
    if proc.returncode < 0:
        import signal

        try:
            name = signal.Signals(-proc.returncode).name
        except ValueError:
            name = f"signal {-proc.returncode}"
        return None, f"xatlas crashed ({name})"
    if proc.returncode != 0 or not dst.exists():
        tail = stderr.strip().splitlines()[-1:] or ["no message"]
        return None, f"worker failed (exit {proc.returncode}): {tail[0]}"
    with np.load(dst) as z:
        return {k: z[k] for k in z.files}, "ok"


def square_texels(uvs: np.ndarray, width: int, height: int) -> np.ndarray:
    """xatlas packs into a width x height rectangle and gives uvs divided by each: in a square
    texture that stretches texels (a 374 x 2130 packing of a flat strip gave 5.7 times more
    texels per unit along one axis than the other). Scaled by the rectangle's sides over its
    longer side, every chart keeps xatlas's uniform texel density in the square."""
    side = max(width, height, 1)
    return uvs * np.array([width / side, height / side])


def udim_offsets(uvs: np.ndarray, atlas_of_vertex: np.ndarray, atlas_count: int) -> np.ndarray:
    """Several atlases -> UDIM tiles: the uvs of atlas k move to (k % 10, k // 10). Vertices xatlas
    put in no atlas (the faces it ignores, reported as atlas -1, i.e. 0xFFFFFFFF as unsigned)
    stay in tile 1001: their uv triangles have no area, so a bake gives them no texels."""
    a = np.asarray(atlas_of_vertex, np.int64)
    if len(a) != len(uvs):
        return uvs
    k = np.where((a < 0) | (a >= max(atlas_count, 1)), 0, a)
    if not k.any():
        return uvs
    return uvs + np.stack([k % 10, k // 10], axis=1)


def compute_atlas(surface, *, resolution=2048, texels_per_unit=None, padding=None, cache=True,
                  progress=False, timeout: float | None = None, mode: str = "auto"):
    """(uvs (k, 2), uv_faces (m, 3), info dict) for `surface` (see Surface.with_atlas).

    mode : "auto", "quality" or "fast" (see the module's text); timeout : seconds for xatlas's
    charts (default: 1800 for quality, three times the expected time, at least 60 s, for auto)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    options = _options(resolution, texels_per_unit, padding)
    key = _key(surface, {**options, "mode": mode})
    cached = cache_dir() / f"atlas-{key}.npz"
    if cache and cached.is_file():
        try:
            with np.load(cached) as z:
                uvs, uv_faces = z["uvs"].astype(np.float64), z["uv_faces"].astype(np.int64)
                info = json.loads(str(z["info"]))
            if uv_faces.shape == surface.faces.shape and uv_faces.max() < len(uvs):
                info["cached"] = True
                return uvs, uv_faces, info
        except Exception:  # a damaged cache entry is recomputed (and replaced)
            pass

    faces = len(surface.faces)
    expected = expected_seconds(faces)
    t0 = time.perf_counter()
    result = None
    if mode == "quality" or (mode == "auto" and faces <= AUTO_QUALITY_FACES):
        if timeout is None:
            timeout = 1800.0 if mode == "quality" else max(60.0, 3.0 * expected)
        try:
            result = _xatlas_charts(surface, options, timeout, progress, expected)
        except AtlasError as exc:
            if mode == "quality" or _TIMED_OUT not in str(exc):
                raise
            if progress:
                print(f"atlas: xatlas's charts took over {timeout:.0f} s; projection charts instead",
                      file=sys.stderr, flush=True)
    elif mode == "auto" and progress:
        print(f"atlas: {faces} faces, projection charts (xatlas's charts would take about {expected:.0f} s: "
              "--atlas-mode quality)", file=sys.stderr, flush=True)
    if result is None:
        result = _projection_charts(surface, options, progress)
    uvs, indices, info = result
    # rounded as the cache keeps them, so that a bake gives the same texels whether its atlas
    # was made now or read back (float32 places a texel of a 16K atlas to 1e-3 of its width)
    uvs = uvs.astype(np.float32).astype(np.float64)
    info.update({"mode": mode, "seconds": time.perf_counter() - t0, "cached": False, **options})
    if cache:
        try:
            cached.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(cached, output=False) as tmp_path:
                np.savez(tmp_path, uvs=uvs.astype(np.float32), uv_faces=indices.astype(np.int32),
                         info=json.dumps(info))
        except OSError as exc:
            warnings.warn(f"atlas cache {cached.parent} is not writable ({exc}); atlas not cached",
                          RuntimeWarning, stacklevel=3)
    return uvs, indices, info


def _xatlas_charts(surface, options: dict, timeout: float, progress: bool, expected: float):
    """xatlas's charts and packing in worker processes, retried on perturbed copies after a crash
    or a failure (not after a timeout)."""
    F = surface.faces
    V = surface.vertices - surface.centre  # xatlas is float32 (Surface.centre); charts do not move
    diag = surface.diagonal or 1.0
    outcomes = []
    result = None
    with tempfile.TemporaryDirectory(prefix="noisepaint-atlas-") as tmp:
        for attempt, eps in enumerate(PERTURBATIONS):
            label = None
            if progress:
                label = (f"xatlas, {len(F)} faces (expected about {expected:.0f} s), attempt {attempt + 1}"
                         + ("" if eps == 0 else f" (positions perturbed by {eps:g} of the diagonal)"))
            Vi = V
            if eps:
                rng = np.random.default_rng(attempt)
                Vi = V + rng.uniform(-1.0, 1.0, V.shape) * (eps * diag)
            result, outcome = _run_worker({"vertices": Vi.astype(np.float32), "faces": F.astype(np.uint32)},
                                          options, Path(tmp), timeout, label)
            outcomes.append(f"attempt {attempt + 1} (perturbation {eps:g}): {outcome}")
            timed_out = outcome.startswith(_TIMED_OUT)
            if progress and result is None:
                last = attempt + 1 == len(PERTURBATIONS) or timed_out
                print(f"xatlas attempt {attempt + 1}: {outcome}" + ("" if last else "; retrying"),
                      file=sys.stderr, flush=True)
            if result is not None or timed_out:
                break
    if result is None:
        raise AtlasError(f"{surface.name}: xatlas produced no atlas; " + "; ".join(outcomes))
    vmap = result["vmapping"].astype(np.int64)
    indices = result["indices"].astype(np.int64)
    if indices.shape != F.shape or not np.array_equal(vmap[indices], F):
        raise AtlasError(f"{surface.name}: xatlas returned faces that do not match the mesh's "
                         f"({indices.shape} for {F.shape})")
    uvs, info = _packed(result)
    info["attempts"] = outcomes
    return uvs, indices, info


def _packed(result: dict):
    """uvs in a square texture and the info of a worker's result."""
    width, height = int(result["width"]), int(result["height"])
    uvs = square_texels(result["uvs"].astype(np.float64), width, height)
    uvs = udim_offsets(uvs, result["atlas"].astype(np.int64), int(result["atlas_count"]))
    return uvs, {"atlases": int(result["atlas_count"]), "charts": int(result["chart_count"]),
                 "width": width, "height": height,
                 # of the square texture the bake fills: the packed rectangle's share of it
                 "utilization": float(result["utilization"]) * width * height / max(width, height, 1) ** 2,
                 "worker_peak_mb": float(result["peak_mb"]) if "peak_mb" in result else None}


def _projection_charts(surface, options: dict, progress: bool):
    """Projection charts (noisepaint.charts), packed by xatlas's packer in a worker: it packs by
    the charts' shapes, where shelves pack their rectangles (the bunny: 63 % of the square used
    against 38 %). Its layout comes wider than the resolution; the square scales it back, which
    leaves more than the padding between charts (5.7 texels of 4 on the bunny at 2048²). The shelves' layout is xatlas's input (charts apart, in texel units: its packer
    welds equal uvs of different charts and merges uvs closer than its epsilon), and the answer
    where the worker fails or its packing is worse."""
    from . import charts
    from .progress import bar

    R, pad = options["resolution"], options["padding"]
    with bar(desc=f"projection charts, {len(surface.faces)} faces", unit="s", disable=not progress,
             leave=False, bar_format="{desc}: {elapsed} elapsed"):
        uvs, uv_faces, info = charts.projection_atlas(surface, resolution=R, padding=pad,
                                                      texels_per_unit=options["texels_per_unit"])
    info = {**info, "packer": "shelves"}
    if info["atlases"] > 1:  # a fixed texel density over several tiles: the shelves' tiles stand
        return uvs, uv_faces, info
    with tempfile.TemporaryDirectory(prefix="noisepaint-atlas-") as tmp:
        result, outcome = _run_worker({"uvs": (uvs * R).astype(np.float32), "uv_faces": uv_faces.astype(np.uint32)},
                                      options, Path(tmp), max(60.0, 5e-5 * len(uv_faces)),
                                      f"packing {info['charts']} charts" if progress else None)
    if result is None:
        if progress:
            print(f"atlas: xatlas's packer failed ({outcome}); shelf packing kept", file=sys.stderr, flush=True)
        return uvs, uv_faces, info
    vmap, indices = result["vmapping"].astype(np.int64), result["indices"].astype(np.int64)
    packed_uvs, packed = _packed(result)
    if indices.shape != uv_faces.shape or not np.array_equal(vmap[indices], uv_faces) \
            or packed["atlases"] > 1 or packed["utilization"] <= info["utilization"]:
        return uvs, uv_faces, info
    return packed_uvs, indices, {**info, **packed, "packer": "xatlas"}
