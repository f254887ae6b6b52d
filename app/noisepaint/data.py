"""The bundled demo meshes (see meshes/README.md)."""
from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent


def meshes_dir() -> Path:
    """Folder of the bundled meshes: inside the installed package, or the checkout's meshes/."""
    for candidate in (_HERE / "meshes", _HERE.parent.parent / "meshes"):
        if (candidate / "straw_hat.obj").is_file():
            return candidate
    raise FileNotFoundError(
        f"the bundled meshes are missing: looked in {_HERE / 'meshes'} and {_HERE.parent.parent / 'meshes'}; "
        "reinstall noisepaint or run `python meshes/make_meshes.py`")


def bundled_meshes() -> dict[str, Path]:
    """Name -> path of every bundled mesh."""
    return {p.stem: p for p in sorted(meshes_dir().glob("*.obj"))}


def bundled_mesh(name: str) -> Path:
    """Path of a bundled mesh by name (e.g. ``"straw_hat"``)."""
    meshes = bundled_meshes()
    if name not in meshes:
        raise ValueError(f"no bundled mesh {name!r}; choose one of {sorted(meshes)}")
    return meshes[name]


def mesh_path(name_or_path) -> Path:
    """A bundled mesh's path when given its name (no extension), else the path as given."""
    p = Path(name_or_path)
    return bundled_mesh(str(name_or_path)) if not p.suffix else p
