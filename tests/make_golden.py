"""Remake tests/data/golden_gabor.npz: Gabor noise at fixed parameters and samples, every domain and mode.

    python tests/make_golden.py            # writes the file, prints the SHA-256 to put in test_golden.py

The file holds each case's inputs (samples, footprints, jacobians, normals, directions) beside its
outputs, so the test reads exactly what was evaluated. Only remake it when a change of the noise is
intended (a new hash, a new impulse order); the commit says why, and test_golden.py's pinned hash
changes with it.
"""
from __future__ import annotations

import hashlib
import io
import json
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "data" / "golden_gabor.npz"

# name: (GaborNoise keyword arguments, domain); domain is uv, uv+J, solid, surface (with a
# direction field) or projected (isotropic surface noise, no direction field)
CASES = {
    "uv_aligned": (dict(frequency=6.0, orientation=0.4), "uv"),
    "uv_isotropic": (dict(frequency=6.0, isotropy=1.0), "uv"),
    "uv_spread": (dict(frequency=6.0, orientation=0.7, isotropy=0.5), "uv"),
    "uvJ_aligned": (dict(frequency=6.0, orientation=0.4), "uv+J"),
    "uvJ_spread": (dict(frequency=6.0, orientation=0.3, isotropy=0.5), "uv+J"),
    "solid_aligned": (dict(frequency=5.0, orientation=(1.0, 2.0, 3.0)), "solid"),
    "solid_cap": (dict(frequency=5.0, orientation=(0.0, 1.0, 1.0), isotropy=0.4), "solid"),
    "solid_isotropic": (dict(frequency=5.0, isotropy=1.0), "solid"),
    "surface_aligned": (dict(frequency=5.0, orientation=0.2), "surface"),
    "surface_spread": (dict(frequency=5.0, orientation=0.2, isotropy=0.5), "surface"),
    "surface_projected": (dict(frequency=5.0, isotropy=1.0), "projected"),
    "uv_poisson": (dict(frequency=6.0, isotropy=1.0, process="poisson", impulses=32.0, seed=7), "uv"),
    "solid_poisson": (dict(frequency=5.0, orientation=0.5, process="poisson", impulses=24.0, seed=9), "solid"),
}


def inputs(dim: int, rng) -> dict:
    """300 coherent samples (a 20 x 15 patch, neighbours a twentieth of a period apart, footprints
    varying smoothly), 200 random ones (footprints from 1e-4 to 3 periods, stretched and turned),
    and five special footprints at the end: zero, NaN, huge, rank 1, infinite."""
    ys, xs = np.mgrid[0:15, 0:20] / 100.0
    patch = np.c_[xs.ravel(), ys.ravel()] + 0.37
    n_c, n_r = len(patch), 200
    if dim == 3:
        patch = np.c_[patch, 0.2 * np.sin(3.0 * patch[:, 0]) + 0.61]
    pts = np.concatenate([patch, rng.random((n_r, dim)) * 4.0 - 1.0])
    n = len(pts)
    size = np.concatenate([0.01 * (1.0 + np.linspace(0.0, 1.0, n_c)),
                           np.exp(rng.uniform(np.log(1e-4), np.log(3.0), n_r))])
    ang = np.concatenate([np.linspace(0.0, 1.5, n_c), rng.uniform(0.0, np.pi, n_r)])
    stretch = np.concatenate([np.linspace(1.0, 3.0, n_c), rng.uniform(1.0, 4.0, n_r)])
    fp = np.zeros((n, dim, 2))
    fp[:, 0, 0], fp[:, 1, 0] = size * stretch * np.cos(ang), size * stretch * np.sin(ang)
    fp[:, 0, 1], fp[:, 1, 1] = -size * np.sin(ang), size * np.cos(ang)
    if dim == 3:
        tilt = rng.normal(0.0, 0.3, (n, 2)) * size[:, None]
        fp[:, 2, :] = tilt
    fp[-5] = 0.0
    fp[-4] = np.nan
    fp[-3] = 0.0
    fp[-3, 0, 0] = fp[-3, 1, 1] = 60.0
    fp[-2] = 0.0
    fp[-2, 0, 0] = 0.05
    fp[-1] = np.inf
    out = {"points": pts, "footprints": fp}
    if dim == 2:
        # uv Jacobians: sheared, stretched, turning; area factors 0.1 to 5, a few mirrored
        s = np.exp(rng.uniform(-1.2, 0.8, n))
        r = rng.uniform(1.0, 3.0, n)
        t = rng.uniform(0.0, np.pi, n)
        J = np.empty((n, 2, 2))
        J[:, 0, 0], J[:, 0, 1] = s * r * np.cos(t), -s * np.sin(t)
        J[:, 1, 0], J[:, 1, 1] = s * r * np.sin(t), s * np.cos(t)
        J[: n_c] = J[0]  # the patch: one triangle's map
        J[rng.random(n) < 0.1, :, 0] *= -1.0
        out["jacobians"] = J
    else:
        normals = np.concatenate([np.tile([0.1, -0.2, 1.0], (n_c, 1)) + 0.3 * np.c_[np.cos(3.0 * patch[:, 0]),
                                                                                   np.zeros(n_c), np.zeros(n_c)],
                                  rng.normal(size=(n_r, 3))])
        out["normals"] = normals
        out["directions"] = np.cross(normals, np.concatenate([np.tile([0.0, 0.0, 1.0], (n_c, 1)) + [0.3, 1.0, 0.0],
                                                              rng.normal(size=(n_r, 3))]))
    return out


def evaluate(kwargs: dict, domain: str, data: dict, filtered: bool):
    import noisepaint as nzp

    noise = nzp.GaborNoise(**kwargs)
    fp = data["footprints"] if filtered else None
    if domain == "uv":
        return noise.uv(data["points"], footprints=fp, return_variance=True)
    if domain == "uv+J":
        return noise.uv(data["points"], jacobians=data["jacobians"], footprints=fp, return_variance=True)
    if domain == "solid":
        return noise.solid(data["points"], footprints=fp, return_variance=True)
    dirs = None if domain == "projected" else data["directions"]
    return noise.surface(data["points"], data["normals"], dirs, footprints=fp, return_variance=True)


def build() -> dict:
    arrays = {}
    rng = np.random.default_rng(2024)
    data = {2: inputs(2, rng), 3: inputs(3, rng)}
    for name, (kwargs, domain) in CASES.items():
        d = data[2 if domain.startswith("uv") else 3]
        for filtered in (False, True):
            v, var = evaluate(kwargs, domain, d, filtered)
            tag = f"{name}_{'filtered' if filtered else 'unfiltered'}"
            arrays[f"{tag}_value"] = v
            arrays[f"{tag}_variance"] = var
    for dim in (2, 3):
        for key, arr in data[dim].items():
            arrays[f"input{dim}_{key}"] = arr
    arrays["cases"] = np.array(json.dumps({k: [v[0], v[1]] for k, v in CASES.items()}))
    return arrays


def digest(path: Path) -> str:
    """SHA-256 of the arrays' names, shapes, dtypes and bytes (not of the zip container)."""
    h = hashlib.sha256()
    with np.load(path) as z:
        for key in sorted(z.files):
            a = z[key]
            h.update(key.encode())
            h.update(str(a.shape).encode() + a.dtype.str.encode())
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def main() -> int:
    arrays = build()
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    OUT.write_bytes(buf.getvalue())
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")
    print(f"sha256 of its arrays: {digest(OUT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
