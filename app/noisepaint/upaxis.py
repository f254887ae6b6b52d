"""Which way is up on a mesh: from its file's convention, else from its shape.

Cameras that frame a mesh (previews, the viewer, the demo) need a view-up; y-up framing shows a
z-up scan from below. In order:

1. **glTF / GLB** files are y-up by their specification.
2. **What it stands on.** An object at rest has a flat base — feet, a bottom, the ground of a
   scan — which is a large facet of its convex hull facing down. For each axis, the share of the
   hull's area facing down along it less the share facing up: a base shows as a clear difference
   (0.05–0.25 on the meshes we tried), a symmetric shape (a sphere, a cow's two flanks) as none.
3. **Flat meshes** (a terrain tile, a plate): the thin axis, seen from above.
4. Else the format's habit: z-up for **STL** (CAD and 3D printers build along z), y-up for the
   rest, the convention of OBJ exporters (Blender, Maya) and of the Stanford scans.
"""
from __future__ import annotations

import numpy as np

__all__ = ["up_axis", "AXES", "parse_up", "front_of"]

AXES = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
        "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0)}
# the front of a model for each up: +z for y-up (OBJ exports of Blender's -Y front), -y for z-up
_FRONT = {"+y": "+z", "-y": "-z", "+z": "-y", "-z": "+y", "+x": "+z", "-x": "+z"}

_FACING = np.cos(np.radians(8.0))   # a hull facet faces an axis within 8 degrees
_BASE = 0.04                        # the down-minus-up share of hull area that makes a base
_HULL_POINTS = 50_000               # the hull of a random subset of vertices: its flat base survives


def parse_up(text: str) -> str:
    """'y', '+y', '-z', ... as one of AXES' keys; ValueError naming --up otherwise."""
    t = str(text).strip().lower()
    key = t if t[:1] in "+-" else "+" + t
    if key not in AXES:
        raise ValueError(f"--up must be one of x, y, z, -x, -y, -z (or auto), got {text!r}")
    return key


def front_of(up: str) -> str:
    return _FRONT[up]


def up_axis(surface) -> tuple[str, str]:
    """(axis, reason): the axis (a key of AXES) that is up on `surface`, and why, in words."""
    source = getattr(surface, "source", None)
    if source is not None and str(source).lower().endswith((".glb", ".gltf")):
        return "+y", "glTF is y-up"
    V = surface.used_vertices
    if len(V) > _HULL_POINTS:
        V = V[np.random.default_rng(0).choice(len(V), _HULL_POINTS, replace=False)]
    base = _base(V)
    if base is not None:
        axis, margin = base
        return axis, f"it stands on a base facing {'-+'[axis[0] == '-']}{axis[1]} ({100 * margin:.0f} % of its hull)"
    extent = V.max(axis=0) - V.min(axis=0)
    order = np.argsort(extent)
    if extent[order[0]] <= 0.4 * extent[order[2]] and extent[order[1]] >= 1.5 * extent[order[0]]:
        return "+" + "xyz"[order[0]], "it is flat"
    if source is not None and str(source).lower().endswith(".stl"):
        return "+z", "the STL convention, z-up as CAD and 3D printers build (no base, not flat)"
    return "+y", "the OBJ convention (no base, not flat)"


def _base(V: np.ndarray):
    """(axis, margin) of the clearest base, or None: per axis, the share of the convex hull's
    area facing down along it minus the share facing up."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(V)
    except (QhullError, ValueError):  # flat or degenerate: no volume, no hull
        return None
    tri = V[hull.simplices]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    normals = hull.equations[:, :3]  # outward
    share = area / area.sum()
    best = None
    for k, name in enumerate("xyz"):
        down = share[normals[:, k] < -_FACING].sum()  # facing -axis: a base if the axis is up
        up = share[normals[:, k] > _FACING].sum()
        margin = abs(down - up)
        if margin >= _BASE and (best is None or margin > best[1]):
            best = (("+" if down > up else "-") + name, float(margin))
    return best
