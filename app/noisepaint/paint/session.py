"""Session files: a painting saved whole, and its autosaves.

A session is one zip file (``.noisepaint``) of two members:

* ``session.json`` — ``{"format": "noisepaint-session", "version": 2, "mesh": {"path", "sha256",
  "vertices", "faces"}, "size", "colormap", "filtered", "layers": [{"name", "domain", "visible",
  "noise": {a layers file's layer}, "fields": {"mask": array name, ...}, "combs": [array
  names]}], "camera": {"position", "focal_point", "up", "fov"} or null, "uvs": array name}``.
  Version 1 held one list of combs, at the top, which every layer followed; it still opens so.
* ``arrays.npz`` — the painted images (size, size), the atlas's corner uvs (faces, 3, 2) and the
  comb polylines, read with ``allow_pickle=False``: nothing in a session is executed.

The mesh is referenced, not copied: its path (relative to the session's folder when it lies
beside it) and the SHA-256 of its welded positions and faces; a mesh that changed since is
reported. The atlas is stored, so a session painted on an xatlas atlas reopens on the same
charts. Saved atomically; an autosave goes beside the file (``NAME.noisepaint.autosave``) or,
for a painting not yet saved, into the cache folder.
"""
from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io_util import atomic_path, cache_dir
from ..noise.layers import DOMAINS, Layer, Layers

__all__ = ["Session", "save", "load", "autosave_path", "newer_autosave", "VERSION", "SessionError"]

FORMAT = "noisepaint-session"
VERSION = 2
SUFFIX = ".noisepaint"


class SessionError(ValueError):
    """A session file that cannot be used; the message says which file and why."""


@dataclass
class Session:
    """What a session file holds, as the canvas and window need it."""

    mesh_path: Path
    mesh_sha256: str
    layers: list          # PaintLayer
    images: dict          # (layer index, field name) -> (size, size) float32
    uvs: np.ndarray       # (faces, 3, 2) corner uvs of the atlas painted on
    size: int = 1024
    colormap: str = "gray"
    filtered: bool = True
    combs: dict = None    # layer index -> comb polylines (k, 3)
    camera: dict | None = None
    n_vertices: int = 0
    n_faces: int = 0

    def __post_init__(self):
        self.combs = dict(self.combs or {})


def of_canvas(canvas, mesh_path, camera=None) -> Session:
    """The session of a :class:`~noisepaint.paint.canvas.Canvas` painted on the mesh at `mesh_path`."""
    from .canvas import PAINTED_FIELDS

    images = {}
    for k, pl in enumerate(canvas.layers):
        for name in PAINTED_FIELDS:
            img = canvas.image(k, name)
            if img is not None:
                images[(k, name)] = img.copy()
    s = canvas.surface
    return Session(Path(mesh_path), s.hash, list(canvas.layers), images, canvas.uv_corners.copy(), canvas.size,
                   canvas.colormap, canvas.filtered,
                   {k: [c.copy() for c in canvas.combs_of(k)] for k in range(len(canvas.layers)) if canvas.combs_of(k)},
                   camera, len(s.vertices),
                   len(s.faces))


def _mesh_reference(mesh: Path, folder: Path) -> str:
    mesh = Path(mesh).resolve()
    try:
        return str(mesh.relative_to(folder.resolve()))
    except ValueError:
        return str(mesh)


def save(session: Session, path) -> Path:
    """Write `session` to `path` atomically (the previous file stays whole until the new one is)."""
    path = Path(path)
    arrays = {"uvs": np.asarray(session.uvs, np.float64)}
    layers = []
    for k, pl in enumerate(session.layers):
        own = {}
        for (j, name), image in session.images.items():
            if j == k:
                own[name] = f"layer{k}_{name}"
                arrays[own[name]] = np.asarray(image, np.float32)
        noise = Layers((pl.layer,)).to_dict()["layers"][0]
        combs = []
        for j, c in enumerate(session.combs.get(k, [])):
            combs.append(f"layer{k}_comb{j}")
            arrays[combs[-1]] = np.asarray(c, np.float64)
        layers.append({"name": pl.name, "domain": pl.domain, "visible": bool(pl.visible), "noise": noise,
                       "fields": own, "combs": combs})
    manifest = {"format": FORMAT, "version": VERSION,
                "mesh": {"path": _mesh_reference(session.mesh_path, path.parent), "sha256": session.mesh_sha256,
                         "vertices": int(session.n_vertices), "faces": int(session.n_faces)},
                "size": int(session.size), "colormap": session.colormap, "filtered": bool(session.filtered),
                "layers": layers, "camera": session.camera, "uvs": "uvs"}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    with atomic_path(path, output=False) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED) as z:
            z.writestr("session.json", json.dumps(manifest, indent=2) + "\n")
            z.writestr("arrays.npz", buffer.getvalue())
    return path


def load(path) -> Session:
    """Read a session file, or SessionError saying what is wrong with it (not a session, truncated
    or corrupt, from a newer noisepaint, inconsistent)."""
    from .canvas import PAINTED_FIELDS, PaintLayer

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"session file {path} does not exist")

    def bad(why):
        return SessionError(f"{path}: {why}")

    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if not {"session.json", "arrays.npz"} <= names:
                raise bad("not a noisepaint session (a zip without session.json and arrays.npz)")
            manifest = json.loads(z.read("session.json").decode("utf-8"))
            raw = z.read("arrays.npz")
    except zipfile.BadZipFile as exc:
        raise bad(f"not a noisepaint session, or truncated or corrupt ({exc})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise bad(f"its session.json is not valid JSON ({exc})") from None
    except (OSError, EOFError) as exc:
        raise bad(f"cannot be read: truncated or corrupt ({exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise bad("not a noisepaint session (its session.json names no noisepaint-session format)")
    version = manifest.get("version")
    if not isinstance(version, int) or version < 1:
        raise bad(f"has no valid version ({version!r})")
    if version > VERSION:
        raise bad(f"was written by a newer noisepaint (session version {version}; this one reads up to {VERSION})")
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as held:
            arrays = {name: held[name] for name in held.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise bad(f"its arrays are truncated or corrupt ({exc})") from None

    def array(name, what):
        if not isinstance(name, str) or name not in arrays:
            raise bad(f"{what} names array {name!r}, which the session does not hold")
        return arrays[name]

    try:
        mesh = manifest["mesh"]
        size = int(manifest["size"])
        layers, images, combs = [], {}, {}
        for k, entry in enumerate(manifest["layers"]):
            if entry.get("domain") not in DOMAINS:
                raise bad(f"layers[{k}].domain must be one of {DOMAINS}, got {entry.get('domain')!r}")
            try:
                layer = Layers.from_dict({"layers": [entry["noise"]]}, f"layers[{k}].noise").layers[0]
            except ValueError as exc:
                raise bad(str(exc)) from None
            layers.append(PaintLayer(layer, entry["domain"], str(entry.get("name", f"layer {k + 1}")),
                                     bool(entry.get("visible", True))))
            for name, ref in entry.get("fields", {}).items():
                if name not in PAINTED_FIELDS:
                    raise bad(f"layers[{k}].fields has an unknown field {name!r} "
                              f"(fields: {', '.join(PAINTED_FIELDS)})")
                image = array(ref, f"layers[{k}].fields.{name}")
                if image.shape != (size, size):
                    raise bad(f"layers[{k}].fields.{name} is {image.shape}, the session's size is {size} x {size}")
                images[(k, name)] = image.astype(np.float32)
            strokes = [_polyline(array(name, f"layers[{k}].combs[{j}]"), f"layers[{k}].combs[{j}]", bad)
                       for j, name in enumerate(entry.get("combs", []))]
            if strokes:
                combs[k] = strokes
        if not layers:
            raise bad("holds no layer")
        uvs = array(manifest["uvs"], "uvs")
        if version == 1:  # one list of combs every layer followed
            every = [_polyline(array(name, f"combs[{j}]"), f"combs[{j}]", bad)
                     for j, name in enumerate(manifest.get("combs", []))]
            combs = {k: every for k in range(len(layers))} if every else {}
        folder = path.parent
        mesh_path = Path(mesh["path"])
        if not mesh_path.is_absolute():
            mesh_path = folder / mesh_path
        return Session(mesh_path, str(mesh["sha256"]), layers, images, uvs, size, str(manifest.get("colormap", "gray")),
                       bool(manifest.get("filtered", True)), combs, manifest.get("camera"),
                       int(mesh.get("vertices", 0)), int(mesh.get("faces", 0)))
    except (KeyError, TypeError, AttributeError) as exc:
        raise bad(f"its session.json lacks or misspells an entry ({exc!r})") from None


def _polyline(a, what, bad):
    """A comb stroke as a session holds it (canvas.comb_polyline), or the file's error."""
    from .canvas import comb_polyline

    try:
        return comb_polyline(a)
    except ValueError as exc:
        raise bad(f"{what} {exc}") from None


def surface_for(session: Session, mesh_path=None):
    """The session's mesh, loaded and checked against what was painted (its hash), with the
    session's atlas: SessionError when the mesh changed."""
    from ..meshio import load_surface

    path = Path(mesh_path or session.mesh_path)
    if not path.is_file():
        raise FileNotFoundError(f"the session's mesh {path} does not exist (moved? open it with the session "
                                "and --mesh)")
    surface = load_surface(path)
    if surface.hash != session.mesh_sha256:
        raise SessionError(f"{path} changed since the session was painted on it ({len(surface.vertices)} vertices "
                           f"and {len(surface.faces)} faces now, {session.n_vertices} and {session.n_faces} then): "
                           "its painting would land in the wrong places")
    uvs = np.asarray(session.uvs, np.float64)
    if uvs.shape != (len(surface.faces), 3, 2):
        raise SessionError(f"the session's atlas has {len(uvs)} faces, {path} has {len(surface.faces)}")
    return surface.with_uvs(uvs.reshape(-1, 2), np.arange(3 * len(surface.faces)).reshape(-1, 3))


def canvas_for(session: Session, surface, *, size=None, threads=None, progress=None):
    """A Canvas of the session on `surface` (surface_for's): at its own size, or at `size` with the
    painted images resampled (a bake of another size)."""
    from ..paramfields import bilinear
    from .canvas import Canvas, PaintLayer

    images = dict(session.images)
    n = session.size if size is None else int(size)
    if n != session.size:  # resample: each pixel centre of the new size reads the old image
        ys, xs = np.mgrid[0:n, 0:n]
        uv = np.c_[(xs.ravel() + 0.5) / n, 1.0 - (ys.ravel() + 0.5) / n]
        images = {key: bilinear(img, uv).reshape(n, n).astype(np.float32) for key, img in images.items()}
    return Canvas(surface, [PaintLayer(pl.layer, pl.domain, pl.name, pl.visible) for pl in session.layers], n,
                  colormap=session.colormap, images=images, combs=session.combs, filtered=session.filtered,
                  threads=threads, progress=progress)


def autosave_path(path: Path | None, mesh_path: Path) -> Path:
    """Where a painting autosaves: beside its session file, else in the cache folder."""
    if path is not None:
        path = Path(path)
        return path.with_name(path.name + ".autosave")
    import hashlib

    folder = cache_dir() / "autosave"
    folder.mkdir(parents=True, exist_ok=True)
    where = hashlib.sha256(str(Path(mesh_path).resolve()).encode()).hexdigest()[:12]  # one per mesh file
    return folder / f"{Path(mesh_path).stem}-{where}{SUFFIX}.autosave"


def newer_autosave(path: Path | None, mesh_path: Path) -> Path | None:
    """The autosave of `path` (or of an unsaved painting of `mesh_path`) when it is newer than the
    file itself, else None."""
    auto = autosave_path(path, mesh_path)
    if not auto.is_file():
        return None
    if path is not None and Path(path).is_file() and os.path.getmtime(path) >= os.path.getmtime(auto):
        return None
    return auto
