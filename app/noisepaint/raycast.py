"""Camera rays through embree, and per-pixel footprints from ray differentials.

The camera is pyvista's model: a position, a focal point, a view-up vector and a vertical field
of view in degrees; pixel (i, j) of a W x H image (row 0 at the top) has its centre at
(i + 1/2, j + 1/2). The ray through image point (x, y) has the unnormalised direction

    D(x, y) = f + (x - W/2) s r - (y - H/2) s u,    s = tan(fov / 2) / (H / 2)

with f the unit view direction, r the unit right vector and u the orthonormalised view-up. So
dD/dx = s r and dD/dy = -s u. A hit at P = O + t D on a triangle with normal n moves, for a change
of the pixel position, as the plane's intersection does (Igehy 1999, ray differentials):

    dP/dx = t (dD/dx - (dD/dx . n) / (D . n) D)      and likewise for y,

the footprint (3 x 2) of the pixel on the surface, exact for a plane. uv footprints follow from
the face's uv map: du/dx = (dP/d(u, v))^+ dP/dx (:func:`pixels`).

>>> import noisepaint as nzp
>>> surface = nzp.load_surface(nzp.data.bundled_mesh("sphere"))
>>> cam = Camera.framing(surface, 64, 48)
>>> hits = cast(surface, cam)
>>> hits.hit.shape, bool(hits.hit.any()), hits.image("footprints").shape[2:]
((48, 64), True, (3, 2))
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numpy as np

from . import _validate as V
from . import fields
from .samples import Samples

__all__ = ["Camera", "Hits", "cast", "pixels"]


def _numbers(v) -> str:
    """3 numbers as a user typed them: "1, 0, -2.5" (not numpy's np.float64(...) reprs)."""
    return ", ".join(f"{float(x):g}" for x in v)


def _vec3(name, value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"camera {name} must be 3 numbers, got {value!r}") from None
    if arr.shape != (3,):
        raise ValueError(f"camera {name} must be 3 numbers, got {value!r}")
    if not np.isfinite(arr).all():
        raise ValueError(f"camera {name} must be finite, got {value!r}")
    return arr


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: position, focal point, view-up, vertical field of view (degrees) and
    the image size in pixels."""

    position: tuple
    focal_point: tuple
    up: tuple = (0.0, 1.0, 0.0)
    fov: float = 30.0
    width: int = 640
    height: int = 480

    def __post_init__(self):
        pos = _vec3("position", self.position)
        foc = _vec3("focal point", self.focal_point)
        up = _vec3("view-up", self.up)
        object.__setattr__(self, "position", tuple(float(x) for x in pos))
        object.__setattr__(self, "focal_point", tuple(float(x) for x in foc))
        object.__setattr__(self, "up", tuple(float(x) for x in up))
        if not np.linalg.norm(foc - pos) > 0:
            raise ValueError(f"camera position and focal point must differ (both are {_numbers(pos)})")
        if not np.linalg.norm(up) > 0:
            raise ValueError("camera view-up must not be zero (0, 0, 0): give the direction that is up in the image")
        f = (foc - pos) / np.linalg.norm(foc - pos)
        if not np.linalg.norm(np.cross(f, up)) > 1e-9 * np.linalg.norm(up):
            raise ValueError(f"camera view-up ({_numbers(up)}) must not be parallel to the view direction "
                             f"({_numbers(f)})")
        fov = self.fov
        if isinstance(fov, bool) or not isinstance(fov, (numbers.Real, np.floating, np.integer)) or \
                not math.isfinite(float(fov)) or not 0.0 < float(fov) < 180.0:
            raise ValueError(f"camera field of view must be in (0, 180) degrees, got {fov!r}")
        object.__setattr__(self, "fov", float(fov))
        for name in ("width", "height"):
            object.__setattr__(self, name, V.integer(f"image {name}", getattr(self, name), 1, 16384))

    @classmethod
    def parse(cls, text: str, width: int, height: int) -> "Camera":
        """From "px,py,pz;fx,fy,fz;ux,uy,uz;fov" (the command line's --camera)."""
        parts = [p.strip() for p in str(text).split(";")]
        if len(parts) != 4:
            raise ValueError(f'--camera must be "px,py,pz;fx,fy,fz;ux,uy,uz;fov", got {text!r}')
        try:
            vecs = [tuple(float(x) for x in p.split(",")) for p in parts[:3]]
            fov = float(parts[3])
        except ValueError:
            raise ValueError(f'--camera must be "px,py,pz;fx,fy,fz;ux,uy,uz;fov" (numbers), got {text!r}') from None
        return cls(vecs[0], vecs[1], vecs[2], fov, width, height)

    @classmethod
    def framing(cls, surface, width: int = 640, height: int = 480, direction=(0.45, 0.55, 1.0),
                up="auto", fov: float = 30.0) -> "Camera":
        """A camera looking at the centre of the mesh's bounding box from `direction`, far
        enough that the sphere around that centre through the farthest vertex fits the narrower
        field of view.

        up : "auto" (:func:`noisepaint.upaxis.up_axis`: the file's convention, else the mesh's
            shape), an axis "+z", "-y", ..., or a view-up vector
        direction : in the mesh's own frame — x right, y up, z its front — so the default looks
            from the front, above and to the right whichever axis is up (with a view-up vector,
            in world axes)
        """
        from . import upaxis

        cls((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), fov, width, height)  # size and fov checks first
        centre = surface.centre
        radius = float(np.linalg.norm(surface.used_vertices - centre, axis=1).max())
        d = _vec3("direction", direction)
        d /= np.linalg.norm(d)
        if isinstance(up, str):
            axis = upaxis.up_axis(surface)[0] if up == "auto" else upaxis.parse_up(up)
            u, front = np.array(upaxis.AXES[axis]), np.array(upaxis.AXES[upaxis.front_of(axis)])
            d = d[0] * np.cross(u, front) + d[1] * u + d[2] * front
            up = tuple(u)
        half = math.radians(fov) / 2
        half_narrow = min(half, math.atan(math.tan(half) * width / height))
        dist = radius / math.sin(half_narrow) * 1.05
        return cls(tuple(centre + dist * d), tuple(centre), tuple(up), fov, width, height)

    @classmethod
    def from_plotter(cls, plotter, width: int | None = None, height: int | None = None) -> "Camera":
        """The camera of a pyvista Plotter (its window size unless given)."""
        cam = plotter.camera
        w, h = plotter.window_size
        return cls(tuple(cam.position), tuple(cam.focal_point), tuple(cam.up), float(cam.view_angle),
                   int(width or w), int(height or h))

    def basis(self):
        """(unit forward f, unit right r, unit up u, s = tan(fov/2) / (H/2))."""
        pos, foc = np.array(self.position), np.array(self.focal_point)
        f = (foc - pos) / np.linalg.norm(foc - pos)
        r = np.cross(f, np.array(self.up))
        r /= np.linalg.norm(r)
        u = np.cross(r, f)
        return f, r, u, math.tan(math.radians(self.fov) / 2) / (self.height / 2)

    def directions(self, x, y) -> np.ndarray:
        """Unnormalised ray directions through image points (x, y) (pixel units, centres at +1/2)."""
        f, r, u, s = self.basis()
        x = np.asarray(x, np.float64)
        y = np.asarray(y, np.float64)
        return (f[None, :] + ((x - self.width / 2) * s)[:, None] * r[None, :]
                - ((y - self.height / 2) * s)[:, None] * u[None, :])


@dataclass(frozen=True)
class Hits:
    """What rays found: ``face`` (the rays' shape, the image's when cast for a whole image; -1
    where nothing was hit) and, one row per hit in ``index`` order (flat ray indices), the hits as
    :class:`~noisepaint.samples.Samples` (face, barycentrics, positions, shading normals,
    footprints dP/d(x, y)) and what only rays have: ``t`` (distance along the unnormalised ray
    direction), ``rays`` (those directions) and the hit faces' ``face_normals``."""

    face: np.ndarray
    index: np.ndarray
    samples: Samples
    t: np.ndarray
    rays: np.ndarray
    face_normals: np.ndarray

    @property
    def shape(self) -> tuple:
        return self.face.shape

    @property
    def hit(self) -> np.ndarray:
        return self.face >= 0

    def image(self, name: str, fill=np.nan) -> np.ndarray:
        """A per-hit quantity (a Samples field, or t, rays, face_normals) ray-shaped, `fill`
        where nothing was hit."""
        rows = getattr(self, name) if name in ("t", "rays", "face_normals") else getattr(self.samples, name)
        if rows is None:
            raise ValueError(f"the hits have no {name}")
        full = np.full((self.face.size,) + rows.shape[1:], fill, dtype=np.result_type(rows, fill))
        full[self.index] = rows
        return full.reshape(self.shape + rows.shape[1:])


def cast(surface, camera: Camera, x=None, y=None, batch: int = 1 << 20) -> Hits:
    """Cast rays through image points (x, y) — by default every pixel centre, image-shaped."""
    shape = None
    if x is None:
        ys, xs = np.mgrid[0:camera.height, 0:camera.width]
        x, y = xs.ravel() + 0.5, ys.ravel() + 0.5
        shape = (camera.height, camera.width)
    x = np.asarray(x, np.float64).ravel()
    y = np.asarray(y, np.float64).ravel()
    n = len(x)
    if shape is None:
        shape = (n,)
    f, r, u, s = camera.basis()
    origin = np.array(camera.position)
    D32 = np.empty((n, 3), np.float32)
    for a in range(0, n, batch):  # directions in float32 for embree, in bands
        b = min(n, a + batch)
        D32[a:b] = camera.directions(x[a:b], y[a:b])
    scene = surface.bvh
    face = np.full(n, -1, np.int64)
    uu = np.zeros(n, np.float32)
    vv = np.zeros(n, np.float32)
    o32 = np.ascontiguousarray(np.broadcast_to((origin - surface.centre).astype(np.float32), (min(n, batch), 3)))
    for a in range(0, n, batch):
        b = min(n, a + batch)
        res = scene.run(o32[: b - a], D32[a:b], output=1)
        face[a:b] = res["primID"]
        uu[a:b] = res["u"]
        vv[a:b] = res["v"]
    index = np.flatnonzero(face >= 0)
    fh = face[index]
    V, F = surface.vertices, surface.faces
    Dh = camera.directions(x[index], y[index])            # double precision at the hits
    ng = surface.face_normals[fh]
    dn = np.einsum("kd,kd->k", Dh, ng)
    # embree works in float32: intersect the hit face's plane again in double precision
    with np.errstate(divide="ignore", invalid="ignore"):
        th = np.einsum("kd,kd->k", V[F[fh, 0]] - origin, ng) / dn
    P = origin + th[:, None] * Dh
    bad = ~np.isfinite(P).all(axis=1)  # a ray in the face's plane: keep embree's point
    if bad.any():
        bu, bv = uu[index][bad].astype(np.float64), vv[index][bad].astype(np.float64)
        bb = np.stack([1.0 - bu - bv, bu, bv], axis=1)
        P[bad] = np.einsum("kc,kcd->kd", bb, V[F[fh[bad]]])
        th[bad] = np.linalg.norm(P[bad] - origin, axis=1) / np.linalg.norm(Dh[bad], axis=1)
    bary = surface.barycentrics(fh, P)
    dDx, dDy = s * r, -s * u
    with np.errstate(divide="ignore", invalid="ignore"):
        dPdx = th[:, None] * (dDx[None, :] - (ng @ dDx / dn)[:, None] * Dh)
        dPdy = th[:, None] * (dDy[None, :] - (ng @ dDy / dn)[:, None] * Dh)
    samples = Samples(face=fh, barycentrics=bary, positions=P, normals=surface.shading_normals(fh, bary),
                      footprints=np.stack([dPdx, dPdy], axis=2))
    return Hits(face.reshape(shape), index, samples, th, Dh, ng)


def pixels(surface, camera, x=None, y=None, *, field=None, face_jacobians=None, uv: bool = False):
    """The pixel sampler: camera rays through image points (x, y) — by default every pixel centre —
    as :class:`Hits` whose ``samples`` are the hits: positions, normals and
    footprints from ray differentials; with ``uv`` also uvs and their footprints; with `field`
    the direction field's vectors; with `face_jacobians` (per face, ``fields.uv_jacobians``, or per
    corner, ``fields.corner_uv_jacobians``) the uv Jacobians at the hits."""
    hits = cast(surface, camera, x, y)
    s = hits.samples
    changes = {}
    if field is not None:
        changes["directions"] = field.at(s.face, s.barycentrics)
    if uv:
        surface.require_uvs("a uv-domain sample")
        changes["uvs"] = np.einsum("kc,kcd->kd", s.barycentrics, surface.uvs[surface.uv_faces[s.face]])
        # du/d(x, y) = (dP/d(u, v))^+ dP/d(x, y): the face's uv gradients applied to the footprint
        changes["uv_footprints"] = np.einsum("kia,kaj->kij", surface.uv_gradients[s.face], s.footprints)
    if face_jacobians is not None:
        changes["uv_jacobians"] = fields.jacobians_at(face_jacobians, s.face, s.barycentrics)
    if changes:
        hits = dataclasses.replace(hits, samples=dataclasses.replace(s, **changes))
    return hits
