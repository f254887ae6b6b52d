"""Mesh files: reading them into a Surface, and writing a surface with its textures.

* :func:`load_surface` — OBJ, PLY, STL, OFF, GLB/glTF; polygons fanned in file order, uvs kept
  with their seams, positions that repeat bit for bit welded
* :func:`write_mesh` — GLB (textures embedded) or OBJ + MTL, with the uvs and the textures wired

Every file is written atomically (io_util.atomic_path).
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .io_util import atomic_path, staged
from . import _validate
from .surface import Surface, SurfaceError, SurfaceWarning

__all__ = ["load_surface", "write_mesh", "SUPPORTED_SUFFIXES", "MESH_EXTS"]

SUPPORTED_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
MESH_EXTS = (".glb", ".obj")


def load_surface(path, *, normal_weighting: str = "angle") -> Surface:
    """Load a triangle mesh (OBJ, PLY, STL, OFF, GLB/glTF) as a :class:`~noisepaint.Surface`.

    OBJ and PLY are read by noisepaint's own readers (C++), OFF by a small one here, STL and
    glTF through trimesh. UVs are kept when the file has them (with their seams); positions
    repeated exactly are welded so the surface is connected; polygons are fanned from their first
    corner in file order, so per-face data of the file lines up. Raises FileNotFoundError for a
    missing file and SurfaceError naming the file and the reason for an unsupported, corrupt or
    unusable one.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"mesh file not found: {path}")
    if path.is_dir():
        raise SurfaceError(f"{path} is a folder, not a mesh file")
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise SurfaceError(f"{path}: unsupported mesh format {suffix or '(no extension)'!r}; "
                           f"supported: {', '.join(SUPPORTED_SUFFIXES)}")
    reader = {".obj": _read_obj, ".ply": _read_ply, ".off": _read_off}.get(suffix, _read_with_trimesh)
    V, F, UV, UVF = reader(path)
    if len(F) == 0:
        raise SurfaceError(f"{path}: the file holds no faces")
    try:
        V = _validate.real_rows("vertices", V, 3, SurfaceError)
    except SurfaceError as exc:
        raise SurfaceError(f"{path}: {exc}") from None
    bad = np.flatnonzero(((F < 0) | (F >= len(V))).any(axis=1))
    if len(bad):  # a file format of 0-based indices (OFF; STL and glTF through trimesh)
        index = int(F[bad[0]][(F[bad[0]] < 0) | (F[bad[0]] >= len(V))][0])
        more = ""
        if len(bad) > 1:
            more = f"; {len(bad) - 1} more triangle{' is' if len(bad) == 2 else 's are'} out of range"
        raise SurfaceError(f"{path}: triangle {bad[0] + 1} uses vertex index {index}, but the file has {len(V)} "
                           f"vertices (0-based: 0..{len(V) - 1}){more}")
    V, F, welded = _weld_exact(V, F)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            surface = Surface(V, F, UV, UVF, name=path.name, normal_weighting=normal_weighting, source=path,
                              _welded=welded)
    except SurfaceError as exc:
        text = str(exc)  # the Surface's own messages begin with its name, the file's name
        raise SurfaceError(f"{path}: {text[len(path.name) + 2:] if text.startswith(path.name + ': ') else text}") \
            from None
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=2)
    return surface


def _bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise SurfaceError(f"{path}: cannot read the file: {exc}") from None


def _read_obj(path: Path):
    """Positions, triangles, uvs and uv triangles of an OBJ (the C++ reader: noisepaint/obj.h).
    Faces that give uvs mixed with faces that do not: the uvs are ignored, with a warning."""
    from . import _core

    try:
        m = _core.read_obj(_bytes(path))
    except ValueError as exc:
        raise SurfaceError(f"{path}: {exc}") from None
    UV = UVF = None
    if len(m["uvs"]) and m["uv_complete"]:
        UV, UVF = m["uvs"], m["uv_faces"]
    elif len(m["uvs"]):
        warnings.warn(f"{path.name}: some faces have uvs and some do not; uvs ignored", SurfaceWarning, stacklevel=3)
    return m["positions"], m["faces"], UV, UVF


def _read_ply(path: Path):
    """Positions, triangles and uvs of a PLY, ascii or binary (the C++ reader: noisepaint/ply.h).
    uvs per vertex index as the faces do; uvs per face corner get uv triangles of their own."""
    from . import _core

    try:
        m = _core.read_ply(_bytes(path))
    except ValueError as exc:
        raise SurfaceError(f"{path}: cannot read the file as PLY: {exc}") from None
    F = m["faces"]
    if not len(m["uvs"]):
        return m["positions"], F, None, None
    if m["uv_per_corner"]:
        return m["positions"], F, m["uvs"], np.arange(3 * len(F), dtype=np.int64).reshape(-1, 3)
    return m["positions"], F, m["uvs"], F


def _read_off(path: Path):
    """Positions and triangles of an OFF file (polygons fanned in file order)."""
    try:
        tokens = [ln.split("#")[0].split() for ln in path.read_text(errors="replace").splitlines()]
    except OSError as exc:
        raise SurfaceError(f"{path}: cannot read the file: {exc}") from None
    tokens = [t for t in tokens if t]
    if not tokens or not tokens[0][0].endswith("OFF"):
        raise SurfaceError(f"{path}: not an OFF file (the first word is not OFF)")
    rest = tokens[0][1:] if len(tokens[0]) > 1 else None
    rows = tokens[1:] if rest is None else [rest] + tokens[1:]
    try:
        nv, nf = int(rows[0][0]), int(rows[0][1])
        V = np.array([[float(x) for x in r[:3]] for r in rows[1:1 + nv]], np.float64)
        polys = [[int(x) for x in r[1:1 + int(r[0])]] for r in rows[1 + nv:1 + nv + nf]]
        if len(V) != nv or len(polys) != nf:
            raise ValueError(f"the header announces {nv} vertices and {nf} faces, the file holds fewer")
        return V.reshape(-1, 3), _fan(polys), None, None
    except (ValueError, IndexError) as exc:
        raise SurfaceError(f"{path}: cannot read the file as OFF: {exc}") from None


def _fan(polygons) -> np.ndarray:
    """Triangles of polygons (lists of vertex indices), fanned from each one's first vertex,
    polygon after polygon."""
    tris = []
    for poly in polygons:
        poly = np.asarray(poly, np.int64)
        if len(poly) < 3:
            raise ValueError(f"a face needs 3 or more vertices, got {len(poly)}")
        k = np.arange(1, len(poly) - 1)
        tris.append(np.stack([np.full(len(k), poly[0]), poly[k], poly[k + 1]], axis=1))
    return np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)


def _read_with_trimesh(path: Path):
    """STL, GLB and glTF through trimesh: every mesh of the file (scene transforms applied)."""
    import trimesh

    suffix = path.suffix.lower()
    try:
        loaded = trimesh.load(str(path), process=False, maintain_order=True)
    except Exception as exc:  # trimesh raises many kinds
        raise SurfaceError(f"{path}: cannot read the file as {suffix[1:].upper()}: "
                           f"{type(exc).__name__}: {exc}") from None
    meshes = _meshes_of(loaded)
    if not meshes:
        raise SurfaceError(f"{path}: the file holds no triangle mesh (no faces)")
    verts, faces, uvs, offset = [], [], [], 0
    has_uv = [_uv_of(m) is not None for m in meshes]
    all_uv = all(has_uv)
    if any(has_uv) and not all_uv:
        warnings.warn(f"{path.name}: {sum(has_uv)} of {len(meshes)} meshes have uvs; uvs ignored "
                      "(surface.with_atlas() makes an atlas of the whole surface)", SurfaceWarning, stacklevel=3)
    for m in meshes:
        verts.append(np.asarray(m.vertices, np.float64))
        faces.append(np.asarray(m.faces, np.int64) + offset)
        if all_uv:
            uvs.append(_uv_of(m))
        offset += len(m.vertices)
    F = np.concatenate(faces)
    # trimesh splits vertices at uv seams: uvs index as faces do
    return np.concatenate(verts), F, (np.concatenate(uvs) if all_uv else None), (F if all_uv else None)


def _weld_exact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge vertices with equal positions, keeping first-occurrence order (noisepaint/mesh.h)."""
    from . import _core

    kept, remap = _core.weld_exact(np.ascontiguousarray(vertices, np.float64))
    if len(kept) == len(vertices):
        return vertices, faces, 0
    return vertices[kept], remap[faces], len(vertices) - len(kept)


def _meshes_of(loaded) -> list:
    import trimesh

    if isinstance(loaded, trimesh.Trimesh):
        return [loaded] if len(loaded.faces) else []
    if isinstance(loaded, trimesh.Scene):
        out = []
        for node in loaded.graph.nodes_geometry:
            transform, name = loaded.graph[node]
            geom = loaded.geometry[name]
            if isinstance(geom, trimesh.Trimesh) and len(geom.faces):
                g = geom.copy()
                g.apply_transform(transform)
                out.append(g)
        return out
    return []


def _uv_of(mesh) -> np.ndarray | None:
    visual = getattr(mesh, "visual", None)
    uv = getattr(visual, "uv", None) if visual is not None and getattr(visual, "kind", None) == "texture" else None
    if uv is None:
        return None
    uv = np.asarray(uv, np.float64)
    if uv.shape != (len(mesh.vertices), 2):
        return None
    return uv


def split_corners(surface, faces=None):
    """Vertices split where a position meets several uvs: (positions, normals, uvs, faces), of
    the listed faces (all by default)."""
    sel = slice(None) if faces is None else faces
    vertex, uv = surface.faces[sel].ravel(), surface.uv_faces[sel].ravel()
    key = vertex.astype(np.int64) * (len(surface.uvs) + 1) + uv  # one integer per (vertex, uv) pair
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    vertex, uv = vertex[first], uv[first]
    return surface.vertices[vertex], surface.vertex_normals[vertex], surface.uvs[uv], inverse.reshape(-1, 3)


def write_mesh(path, surface, color_image, normal_image=None) -> Path:
    """Write `surface` with its uvs and textures: GLB (textures embedded, a PBR material) or
    OBJ + MTL (textures referenced by relative path; they must exist beside or below the OBJ).

    `color_image` / `normal_image` are paths of written images (PNG for GLB), or dicts of them by
    UDIM tile for a surface whose uvs span several: then each tile's faces get a material of
    their own wired to that tile's images (in a GLB one primitive per tile of one mesh, in an OBJ
    one ``usemtl`` per tile), and the uvs stay where they lie — textures repeat, so each tile's
    image covers its square, and the layout is still the UDIM one for tools that read it so."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in MESH_EXTS:
        raise ValueError(f"{path}: a mesh file must be one of {', '.join(MESH_EXTS)} (got {ext or 'no extension'!r})")
    if not surface.has_uvs:
        raise ValueError(f"{surface.name} has no uvs to write")
    colors = {int(k): Path(v) for k, v in color_image.items()} if isinstance(color_image, dict) else \
        {0: Path(color_image)}
    normals = None
    if normal_image is not None:
        normals = {int(k): Path(v) for k, v in normal_image.items()} if isinstance(normal_image, dict) else \
            {0: Path(normal_image)}
        if set(normals) != set(colors):
            raise ValueError(f"normal maps for tiles {sorted(normals)} but colour images for {sorted(colors)}")
    for img in list(colors.values()) + list((normals or {}).values()):
        if not staged(img).is_file():
            raise FileNotFoundError(f"texture {img} does not exist")
    groups = _tile_groups(surface, sorted(colors))
    if ext == ".glb":
        return _write_glb(path, surface, groups, colors, normals)
    return _write_obj(path, surface, groups, colors, normals)


def _tile_groups(surface, tiles: list[int]) -> dict[int, np.ndarray]:
    """The faces each material takes: by UDIM tile, or all of them for one image (key 0). Faces
    of no listed tile (outside the baked range) go with the first."""
    if tiles == [0]:
        return {0: np.arange(len(surface.faces))}
    face_tile = np.asarray(surface.uv_tiles)
    known = np.isin(face_tile, tiles)
    groups = {t: np.flatnonzero((face_tile == t) | (~known if t == tiles[0] else False)) for t in tiles}
    return {t: f for t, f in groups.items() if len(f)}


def _material_name(tile: int) -> str:
    return "noisepaint" if tile == 0 else f"noisepaint.{tile}"


def _write_glb(path: Path, surface, groups: dict, colors: dict, normals: dict | None) -> Path:
    import trimesh
    from PIL import Image

    for img in list(colors.values()) + list((normals or {}).values()):
        if img.suffix.lower() != ".png":
            raise ValueError(f"a GLB embeds PNG textures; {img} is not a PNG")
    # glTF positions are float32, which keeps about one unit at 10^7 from the origin (map
    # coordinates): they are written about the box's centre, which the node's translation (JSON,
    # double) puts back; an importer keeps the shape, and Blender the offset as the location
    centre = _centre(surface)
    scene = trimesh.Scene()
    for tile, faces in groups.items():
        pos, nrm, uvs, tri = split_corners(surface, faces)
        pos = pos - centre
        with Image.open(staged(colors[tile])) as im:  # written in this command: still a temporary file
            base = im.convert("RGB")
        normal = None
        if normals is not None:
            with Image.open(staged(normals[tile])) as im:
                normal = im.convert("RGB")
        material = trimesh.visual.material.PBRMaterial(name=_material_name(tile), baseColorTexture=base,
                                                       normalTexture=normal, metallicFactor=0.0, roughnessFactor=0.8)
        mesh = trimesh.Trimesh(pos, tri, vertex_normals=nrm, process=False,
                               visual=trimesh.visual.TextureVisuals(uv=uvs, material=material))
        scene.add_geometry(mesh, geom_name=_material_name(tile))
    data = _one_mesh(scene.export(file_type="glb"), centre)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


def _centre(surface) -> np.ndarray:
    """The surface's centre rounded to a whole unit, so the translation reads plainly; (0, 0, 0)
    for a mesh near the origin, which float32 holds well."""
    lower, upper = surface.bounds
    if np.abs(np.r_[lower, upper]).max() <= 1e3 * max(float(np.max(upper - lower)), 1e-300):
        return np.zeros(3)
    return np.round(surface.centre)


def _one_mesh(glb: bytes, translation) -> bytes:
    """A GLB whose meshes (one primitive each, identity transforms) become the primitives of one
    mesh on one node, moved by `translation`: one object with a material per primitive when
    imported."""
    import json
    import struct

    magic, version, _ = struct.unpack_from("<4sII", glb, 0)
    length, kind = struct.unpack_from("<I4s", glb, 12)
    if magic != b"glTF" or kind != b"JSON":
        raise ValueError("not a GLB with a JSON chunk first")
    doc = json.loads(glb[20:20 + length])
    rest = glb[20 + length:]
    primitives = [p for m in doc["meshes"] for p in m["primitives"]]
    doc["meshes"] = [{"name": "noisepaint", "primitives": primitives}]
    doc["nodes"] = [{"name": "noisepaint", "mesh": 0}]
    if np.any(translation):
        doc["nodes"][0]["translation"] = [float(t) for t in translation]
    doc["scenes"] = [{"nodes": [0]}]
    doc["scene"] = 0
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    head = struct.pack("<4sII", b"glTF", version, 12 + 8 + len(text) + len(rest))
    return head + struct.pack("<I4s", len(text), b"JSON") + text + rest


def _relative(target: Path, base: Path) -> str:
    import os

    return Path(os.path.relpath(target.resolve(), base.resolve().parent)).as_posix()


def _write_obj(path: Path, surface, groups: dict, colors: dict, normals: dict | None) -> Path:
    mtl = path.with_suffix(".mtl")
    lines = ["# noisepaint"]
    for tile in groups:
        lines += [f"newmtl {_material_name(tile)}", "Ka 0 0 0", "Kd 1 1 1", "Ks 0 0 0", "d 1", "illum 1",
                  f"map_Kd {_relative(colors[tile], mtl)}"]
        if normals is not None:
            lines.append(f"map_Bump {_relative(normals[tile], mtl)}")
            lines.append(f"norm {_relative(normals[tile], mtl)}")
    V, UV, F, UF = surface.vertices, surface.uvs, surface.faces + 1, surface.uv_faces + 1
    N = surface.vertex_normals
    body = [f"# noisepaint: {len(V)} vertices, {len(F)} faces", f"mtllib {mtl.name}", "o noisepaint"]
    chunks = ["\n".join(body), "\n"]
    # digits for a part in 10^9 of the mesh's size wherever it lies (17 at most: a double's)
    size = float(np.ptp(V, axis=0).max()) if len(V) else 0.0
    far = float(np.abs(V).max()) if len(V) else 0.0
    digits = 9 if not (size > 0 and far > size) else min(17, 9 + math.ceil(math.log10(far / size)))
    chunks.append("\n".join(f"v %.{digits}g %.{digits}g %.{digits}g" % tuple(p) for p in V))
    chunks.append("\n")
    chunks.append("\n".join("vt %.9g %.9g" % tuple(t) for t in UV))
    chunks.append("\n")
    chunks.append("\n".join("vn %.7g %.7g %.7g" % tuple(n) for n in N))
    chunks.append("\ns 1\n")
    for tile, faces in groups.items():
        chunks.append(f"usemtl {_material_name(tile)}\n")
        chunks.append("\n".join(f"f {a}/{ta}/{a} {b}/{tb}/{b} {c}/{tc}/{c}"
                                for (a, b, c), (ta, tb, tc) in zip(F[faces].tolist(), UF[faces].tolist())))
        chunks.append("\n")
    with atomic_path(mtl) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    with atomic_path(path) as tmp:
        tmp.write_text("".join(chunks))
    return path
