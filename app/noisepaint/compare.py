"""Solid, surface, uv and triplanar noise compared on one mesh: side by side, and measured on the
surface itself.

Every mode evaluates the same layers. ``solid``: 3D noise sliced by the surface. ``surface``: 2D
kernels in the tangent planes, along the direction field. ``uv``: 2D noise in the atlas with the
uv Jacobians (distortion compensated, along the field). ``uv-uncompensated``: plain 2D noise in the
atlas, its frequency per uv unit matched on average (the surface's area over the atlas's).
``triplanar``: three axis projections blended by the normal.

The measure (:func:`measure`) is taken where a viewer sees the noise: on many small tangent
patches spread over the mesh by area. A patch is a grid of `size`² points in the tangent plane of
a random surface point (spacing 1 / (3 F0): Nyquist at 1.5 F0), its first axis along the
direction field there, mapped onto the surface by closest points; patches that the surface leaves
(a point farther than an eighth of the patch from its tangent plane, or whose normal turns by more
than 45°) are dropped. Each mode's noise is point-sampled there, each patch's mean removed and a
Hann window applied; the periodograms give, per mode:

- ``radial_spectrum``: the mean periodogram averaged over rings (the power spectral density as
  a function of |f|), [[f / F0, density], ...], densities summing to 1;
- ``low_band_fraction``: the share of power below F0 / 2 (slice-projection leakage of solid
  noise: about 14 % at one octave);
- ``peak_frequency``: where that radial density peaks (a parabola through the top three rings),
  over F0;
- ``peak_frequency_spread``: over patches, the standard deviation of each patch's spectral
  centroid (power-weighted mean |f|) over their mean: how much the local frequency varies over
  the surface;
- ``lobe_angle_error_deg``: anisotropic noise only (else null): the mean angle between each
  patch's spectral lobe (the principal axis of its power's second moments) and the direction the
  kernels are meant to have (the field turned by the layer's orientation); ``lobe_angle_spread_deg``
  its standard deviation;
- ``seam_jump``: at points on uv seams, each side evaluated (same surface point, the face and uv
  of that side), the RMS difference over the noise's sd (0 for the modes that read no uvs;
  points on faces without uv area, whose Jacobian is undefined, are left out; null without
  uvs).

F0 is the frequency of the heaviest layer. The report (:data:`SCHEMA`, a JSON Schema) holds the
mesh, F0 in cycles per world unit, the number of patches kept and these measures per mode.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from . import fields, samples as S
from .noise.layers import Layers

__all__ = ["MODES", "SCHEMA", "measure", "figure", "mode_layers"]

MODES = ("solid", "surface", "uv", "uv-uncompensated", "triplanar")

_MODE = {
    "type": "object",
    "required": ["low_band_fraction", "peak_frequency", "peak_frequency_spread", "lobe_angle_error_deg",
                 "lobe_angle_spread_deg", "seam_jump", "radial_spectrum"],
    "properties": {
        "low_band_fraction": {"type": "number", "minimum": 0, "maximum": 1},
        "peak_frequency": {"type": "number", "minimum": 0},
        "peak_frequency_spread": {"type": "number", "minimum": 0},
        "lobe_angle_error_deg": {"type": ["number", "null"], "minimum": 0, "maximum": 90},
        "lobe_angle_spread_deg": {"type": ["number", "null"], "minimum": 0},
        "seam_jump": {"type": ["number", "null"], "minimum": 0},
        "radial_spectrum": {"type": "array", "items": {"type": "array", "items": {"type": "number"},
                                                       "minItems": 2, "maxItems": 2}},
    },
}
SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "noisepaint compare report",
    "type": "object",
    "required": ["mesh", "frequency", "patches", "modes"],
    "properties": {
        "mesh": {"type": "string"},
        "frequency": {"type": "number", "exclusiveMinimum": 0, "description": "F0, cycles per world unit"},
        "patches": {"type": "integer", "minimum": 1},
        "modes": {"type": "object", "additionalProperties": _MODE,
                  "propertyNames": {"enum": list(MODES)}},
    },
}


def mode_layers(surface, layers: Layers, direction=None):
    """(F0, the stack in world units, the stack uv-uncompensated takes, the direction field):
    F0 the heaviest layer's frequency per world unit; the uv stack's frequencies per uv unit, the
    world ones times sqrt(surface area / atlas area), so that they match on average (None for a
    surface without uvs)."""
    resolved = layers.resolve(surface.diagonal)
    field = fields.for_layers(surface, direction, resolved, "surface")
    F0 = max(resolved.layers, key=lambda layer: layer.weight).frequency
    per_uv = None
    if surface.has_uvs:
        k = math.sqrt(surface.area / np.abs(surface.uv_areas).sum())
        per_uv = Layers(tuple(replace(layer, frequency=layer.frequency * k) for layer in resolved.layers), "world")
    return F0, resolved.for_field(field), per_uv, field


def _values(surface, mode, s, stack, per_uv, field, J):
    """Point samples of `mode` at samples `s` (face, barycentrics, positions, normals, uvs)."""
    if mode in ("solid", "surface", "triplanar"):
        return stack.evaluate(s, mode, filtered=False)
    if mode == "uv":
        J_s = fields.jacobians_at(J, s.face, s.barycentrics)
        return stack.evaluate(replace(s, uv_jacobians=J_s), "uv", filtered=False)
    return per_uv.evaluate(s, "uv", filtered=False, compensate=False)


def patches(surface, frequency: float, *, count: int = 96, size: int = 24, seed: int = 0, field=None,
            batches: int = 8):
    """Tangent patches (see the module's text): (Samples of the kept patches x size² points, their
    frames (k, 3, 3) rows (t, b, n), their centres (k, 3), the spacing). Centres are drawn `count`
    at a time, up to `batches` times, until at least count / 2 patches lie flat (a mesh curved
    against the noise's features drops most of them), and at most `count` are kept."""
    h = 1.0 / (3.0 * frequency)
    kept_samples, kept_frames, kept_centres = [], [], []
    for batch in range(batches):
        s, frames, centres = _patch_batch(surface, h, count, size, seed * batches + batch, field)
        kept_samples.append(s)
        kept_frames.append(frames)
        kept_centres.append(centres)
        if sum(len(c) for c in kept_centres) >= count // 2:
            break
    frames, centres = np.concatenate(kept_frames)[:count], np.concatenate(kept_centres)[:count]
    samples = S.Samples(**{k: None if getattr(kept_samples[0], k) is None else
                           np.concatenate([getattr(x, k) for x in kept_samples])[:len(centres) * size * size]
                           for k in ("face", "barycentrics", "positions", "normals", "uvs", "directions")})
    return samples, frames, centres, h


def _patch_batch(surface, h, count, size, seed, field):
    """One draw of `count` patch centres: the patches that lie flat, as in :func:`patches`."""
    c = S.random_points(surface, count, seed=seed)
    n = c.normals
    if field is not None:
        t = field.at(c.face, c.barycentrics)
    else:
        from .surface import reference_tangents

        t = reference_tangents(n)
    t = t - np.einsum("ki,ki->k", t, n)[:, None] * n
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(n, t)
    g = (np.arange(size) - (size - 1) / 2) * h
    gy, gx = np.meshgrid(g, g, indexing="ij")  # rows along b, columns along t
    pts = (c.positions[:, None, :] + gx.ravel()[None, :, None] * t[:, None, :]
           + gy.ravel()[None, :, None] * b[:, None, :])
    on = S.closest_points(surface, pts.reshape(-1, 3), field=field)
    off = np.abs(np.einsum("kpi,ki->kp", on.positions.reshape(count, -1, 3) - c.positions[:, None], n))
    turn = np.einsum("kpi,ki->kp", on.normals.reshape(count, -1, 3), n)
    keep = (off.max(axis=1) < size * h / 8) & (turn.min(axis=1) > math.cos(math.radians(45)))
    rows = (np.flatnonzero(keep)[:, None] * size * size + np.arange(size * size)[None, :]).ravel()
    return on.take(rows), np.stack([t, b, n], axis=1)[keep], c.positions[keep]


def _periodograms(values, spacing):
    """Per patch: mean removed, Hann window, |FFT|² normalised to sum to 1 (k, size, size), and
    the frequency grid (fx, fy) in cycles per world unit, zero in the middle."""
    k, m, _ = values.shape
    w = np.hanning(m + 2)[1:-1]
    window = np.outer(w, w)
    v = (values - values.mean(axis=(1, 2), keepdims=True)) * window
    P = np.fft.fftshift(np.abs(np.fft.fft2(v)) ** 2, axes=(1, 2))
    P /= np.maximum(P.sum(axis=(1, 2), keepdims=True), 1e-300)
    f = np.fft.fftshift(np.fft.fftfreq(m, d=spacing))
    return P, f


def _lobe_angles(P, f):
    """Each periodogram's lobe direction (radians in [0, π)), from its power's second moments
    (symmetric spectra: the principal axis of Σ P f fᵀ)."""
    FX, FY = np.meshgrid(f, f)  # columns: along t (x), rows: along b (y)
    sxx = (P * FX ** 2).sum(axis=(1, 2))
    syy = (P * FY ** 2).sum(axis=(1, 2))
    sxy = (P * FX * FY).sum(axis=(1, 2))
    return np.mod(0.5 * np.arctan2(2 * sxy, sxx - syy), np.pi)


def _radial(P, f, F0):
    """The mean periodogram averaged over rings one frequency step wide (finer rings than the
    grid's step alternate between catching one ring of bins and two): the power spectral density
    as a function of |f|, normalised to sum 1 (a ring's sum would grow with its circumference and
    peak above F0); the ring centres and each bin's radius, over F0."""
    FX, FY = np.meshgrid(f, f)
    r = np.hypot(FX, FY) / F0
    step = (f[1] - f[0]) / F0
    which = np.floor(r.ravel() / step + 0.5).astype(int)
    profile = np.bincount(which, P.mean(axis=0).ravel()) / np.maximum(np.bincount(which), 1)
    centres = np.arange(len(profile)) * step
    return centres, profile / profile.sum(), r


def _peak(centres, profile):
    i = int(np.clip(np.argmax(profile), 1, len(profile) - 2))
    y0, y1, y2 = profile[i - 1:i + 2]
    d = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2) if (y0 - 2 * y1 + y2) != 0 else 0.0
    return float(centres[i] + np.clip(d, -1, 1) * (centres[1] - centres[0]))


def _seam_samples(surface, field=None, per_edge: int = 3):
    """Points on uv seams, as two Samples: the same surface points seen from each side's face
    (its barycentrics, hence its uv; with `field` its directions there). A seam is an edge two
    faces share (:attr:`Surface.face_pairs`) whose ends have other uvs in each."""
    F, UF = surface.faces, surface.uv_faces
    f, g = surface.face_pairs.T
    kf, kg = surface.face_pair_starts.T
    same = F[f, kf] == F[g, kg]  # the two faces run the edge in the same direction (inconsistent winding)
    # g's corners at f's edge start and end
    ga, gb = np.where(same, kg, (kg + 1) % 3), np.where(same, (kg + 1) % 3, kg)
    seam = (UF[f, kf] != UF[g, ga]) | (UF[f, (kf + 1) % 3] != UF[g, gb])
    t = np.tile((np.arange(per_edge) + 0.5) / per_edge, int(seam.sum()))

    def side(face, start, end):
        """Points at t along the edge from corner `start` to corner `end` of each face."""
        face, start, end = (np.repeat(x[seam], per_edge) for x in (face, start, end))
        bary = np.zeros((len(face), 3))
        bary[np.arange(len(face)), start] = 1.0 - t
        bary[np.arange(len(face)), end] = t
        pos = np.einsum("kc,kcd->kd", bary, surface.vertices[F[face]])
        uv = np.einsum("kc,kcd->kd", bary, surface.uvs[UF[face]])
        return S.Samples(face=face, barycentrics=bary, positions=pos, normals=surface.shading_normals(face, bary),
                         uvs=uv, directions=None if field is None else field.at(face, bary))

    return side(f, kf, (kf + 1) % 3), side(g, ga, gb)


def measure(surface, layers: Layers, modes=MODES, *, direction=None, count: int = 96, size: int = 24,
            seed: int = 0, return_patches: bool = False):
    """The comparison's numbers (see the module's text) as a dict that :data:`SCHEMA` validates;
    with `return_patches` also the patches: {"centres" (k, 3), "frames" (k, 3, 3), "width" (world
    units), "centroid": {mode: (k,) each patch's spectral centroid / F0}}. `surface` needs uvs for
    the uv modes (the caller makes an atlas)."""
    unknown = [m for m in modes if m not in MODES]
    if unknown:
        raise ValueError(f"modes must be among {', '.join(MODES)}, got {', '.join(unknown)}")
    if any(m.startswith("uv") for m in modes):
        surface.require_uvs("the uv modes of a comparison")
    F0, stack, per_uv, field = mode_layers(surface, layers, direction)
    J = fields.corner_uv_jacobians(surface, field) if "uv" in modes else None
    s, frames, _centres, h = patches(surface, F0, count=count, size=size, seed=seed, field=field)
    k = len(s) // (size * size)
    if k == 0:
        raise ValueError(f"{surface.name}: no tangent patch {size * h:.3g} wide lies flat on the surface: the "
                         "noise's features are too large for it (raise the frequency)")
    aligned = [layer for layer in stack.layers if layer.isotropy < 1.0]
    seams = _seam_samples(surface, field) if surface.has_uvs else None
    report = {"mesh": surface.name, "frequency": float(F0), "patches": int(k), "modes": {}}
    where = {"centres": _centres, "frames": frames, "width": size * h, "centroid": {}}
    for mode in modes:
        v = np.asarray(_values(surface, mode, s, stack, per_uv, field, J), np.float64).reshape(k, size, size)
        P, f = _periodograms(v, h)
        centres, profile, r = _radial(P, f, F0)
        centroid = (P * r[None]).sum(axis=(1, 2))
        where["centroid"][mode] = centroid
        out = {"low_band_fraction": float((P * (r[None] < 0.5)).sum(axis=(1, 2)).mean()),
               "peak_frequency": _peak(centres, profile),
               "peak_frequency_spread": float(centroid.std() / centroid.mean()),
               "lobe_angle_error_deg": None, "lobe_angle_spread_deg": None,
               "seam_jump": None,
               "radial_spectrum": [[float(x), float(p)] for x, p in zip(centres, profile)]}
        if aligned:
            want = np.mod(max(aligned, key=lambda layer: layer.weight).orientation, np.pi)
            err = np.degrees(np.abs(np.mod(_lobe_angles(P, f) - want + np.pi / 2, np.pi) - np.pi / 2))
            out["lobe_angle_error_deg"] = float(err.mean())
            out["lobe_angle_spread_deg"] = float(err.std())
        if seams is not None and len(seams[0]):
            va = np.asarray(_values(surface, mode, seams[0], stack, per_uv, field, J), np.float64)
            vb = np.asarray(_values(surface, mode, seams[1], stack, per_uv, field, J), np.float64)
            ok = np.isfinite(va) & np.isfinite(vb)  # a face without uv area has no uv Jacobian
            if ok.any():
                out["seam_jump"] = float(np.sqrt(np.mean((va[ok] - vb[ok]) ** 2)) / max(v.std(), 1e-12))
        report["modes"][mode] = out
    return (report, where) if return_patches else report


def figure(surface, layers: Layers, report: dict, where: dict, *, direction=None, width: int = 300,
           height: int = 240, camera=None, threads=None):
    """A matplotlib Figure: each mode's filtered preview from one camera and from a close-up of the
    patch where the modes' local frequencies differ most (`where`, from ``measure(...,
    return_patches=True)``), the radial spectra and the measured numbers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import previews
    from .raycast import Camera

    modes = list(report["modes"])
    F0, stack, per_uv, field = mode_layers(surface, layers, direction)
    cam = camera or Camera.framing(surface, width, height)
    close = _close_up(where, width, height, cam)

    def render(mode, camera):
        if mode == "uv-uncompensated":
            return previews.preview(surface, per_uv, camera, domain="uv", compensate=False, threads=threads).image
        return previews.preview(surface, stack, camera, domain=mode, directions=field, threads=threads).image

    fig = plt.figure(figsize=(max(3.0 * len(modes), 10.0), 9.6), dpi=100)
    rows = fig.add_gridspec(3, 1, height_ratios=[1, 1, 1.25])
    for i, camera in enumerate((cam, close)):
        cells = rows[i].subgridspec(1, len(modes))
        for j, mode in enumerate(modes):
            ax = fig.add_subplot(cells[0, j])
            ax.imshow(render(mode, camera))
            ax.set_axis_off()
            ax.set_title(mode if i == 0 else f"{mode}, close-up", fontsize=10)
    bottom = rows[2].subgridspec(1, 2, width_ratios=[3, 2])
    ax = fig.add_subplot(bottom[0, 0])
    for mode in modes:
        spec = np.asarray(report["modes"][mode]["radial_spectrum"])
        ax.plot(spec[:, 0], spec[:, 1], label=mode)
    ax.axvline(1.0, color="0.5", lw=0.8, ls="--")
    ax.axvline(0.5, color="0.7", lw=0.8, ls=":")
    ax.set_xlabel("frequency on the surface / F0  (F0 = %.3g cycles per unit)" % F0)
    ax.set_ylabel("power spectral density (sums to 1)")
    ax.set_title("radial power spectrum on tangent patches", fontsize=10)
    ax.legend(fontsize=8)
    ax = fig.add_subplot(bottom[0, 1])
    ax.set_axis_off()
    rows = [[mode, f"{m['low_band_fraction']:.3f}", f"{m['peak_frequency']:.2f}", f"{m['peak_frequency_spread']:.3f}",
             "-" if m["lobe_angle_error_deg"] is None else f"{m['lobe_angle_error_deg']:.1f}",
             "-" if m["seam_jump"] is None else f"{m['seam_jump']:.3f}"]
            for mode, m in report["modes"].items()]
    table = ax.table(cellText=rows, colLabels=["mode", "below F0/2", "peak / F0", "spread", "lobe err °", "seam jump"],
                     loc="center")
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.auto_set_column_width(list(range(6)))
    table.scale(1.0, 1.4)
    ax.set_title(f"measured on {report['patches']} tangent patches", fontsize=10)
    fig.tight_layout()
    return fig


def _close_up(where, width, height, overview):
    """A camera on the patch whose spectral centroids differ most between the modes (the largest
    spread of centroid / F0 across them), along its normal, from the side the overview sees, about
    five patch widths away."""
    from .raycast import Camera

    c = np.stack(list(where["centroid"].values()))  # (modes, patches)
    pick = int(np.argmax(c.std(axis=0)))
    centre, frame = where["centres"][pick], where["frames"][pick]
    n = frame[2]
    view = np.asarray(overview.position) - np.asarray(overview.focal_point)
    if np.dot(view, n) < 0:
        n = -n
    return Camera(tuple(centre + n * 5.0 * where["width"]), tuple(centre), tuple(frame[1]), 30.0, width, height)
