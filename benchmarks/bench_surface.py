"""Surface set-up costs: load, atlas and BVH build for 10k, 100k and 1M faces, with peak memory.

    python benchmarks/bench_surface.py                     # 10k, 100k, 1M faces
    python benchmarks/bench_surface.py --sizes 10000,100000

Each size runs in a fresh process (so peak memory is its own). The meshes are tori with
slightly jittered vertices (exactly symmetric meshes can crash xatlas), written as OBJ.
Baselines measured in the same process, so the ratios are what our layer costs on top:
- load: ``trimesh.load`` of the same file (parse only) against ``nzp.load_surface`` (parse,
  validation, welding, report, angle-weighted normals);
- atlas: ``xatlas`` called in-process against ``with_atlas`` (worker process, file exchange, checks);
- BVH: libigl's AABB tree (what ``locate`` uses) beside the embree scene (what ray casting uses).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def torus_obj(path: Path, faces: int) -> None:
    import numpy as np

    n = int(round((faces / 2 / 4) ** 0.5))  # n x 4n quads, two triangles each
    m = 4 * n
    u = np.arange(m) * 2 * np.pi / m
    v = np.arange(n) * 2 * np.pi / n
    uu, vv = np.meshgrid(u, v, indexing="ij")
    X = np.stack([(1 + 0.35 * np.cos(vv)) * np.cos(uu), 0.35 * np.sin(vv), (1 + 0.35 * np.cos(vv)) * np.sin(uu)], -1)
    X = X.reshape(-1, 3) + np.random.default_rng(0).normal(0, 1e-4 / n, (m * n, 3))
    i, j = np.meshgrid(np.arange(m), np.arange(n), indexing="ij")
    a = (i * n + j).ravel()
    b = (((i + 1) % m) * n + j).ravel()
    c = (((i + 1) % m) * n + (j + 1) % n).ravel()
    d = (i * n + (j + 1) % n).ravel()
    F = np.concatenate([np.c_[a, c, b], np.c_[a, d, c]]) + 1
    with open(path, "w") as f:
        f.write("".join(f"v {x:.7f} {y:.7f} {z:.7f}\n" for x, y, z in X))
        f.write("".join(f"f {p} {q} {r}\n" for p, q, r in F))


def one(path: str, resolution: int, atlas: bool) -> dict:
    import os

    import numpy as np
    import trimesh
    import xatlas

    import noisepaint as nzp
    from noisepaint._atlas_worker import peak_mb

    os.environ["NOISEPAINT_CACHE"] = tempfile.mkdtemp(prefix="npbench-cache-")
    out = {}
    t = time.perf_counter()
    tm = trimesh.load(path, process=False, maintain_order=True)
    out["trimesh_load"] = time.perf_counter() - t
    del tm
    t = time.perf_counter()
    s = nzp.load_surface(path)
    _ = s.vertex_normals
    out["load"] = time.perf_counter() - t
    out["faces"] = len(s.faces)
    out["peak_load_mb"] = peak_mb()
    t = time.perf_counter()
    import igl

    tree = igl.AABB()
    tree.init(s.vertices, s.faces)
    out["aabb"] = time.perf_counter() - t
    t = time.perf_counter()
    _ = s.bvh
    out["bvh"] = time.perf_counter() - t
    out["peak_bvh_mb"] = peak_mb()
    if atlas:
        t = time.perf_counter()
        a = xatlas.Atlas()
        a.add_mesh(s.vertices.astype(np.float32), s.faces.astype(np.uint32))
        pack = xatlas.PackOptions()
        pack.resolution = resolution
        pack.padding = max(2, resolution // 512)
        a.generate(xatlas.ChartOptions(), pack)
        out["xatlas_inproc"] = time.perf_counter() - t
        del a
        out["peak_xatlas_inproc_mb"] = peak_mb()
        t = time.perf_counter()
        atlas = s.with_atlas(resolution=resolution, cache=False)
        out["atlas"] = time.perf_counter() - t
        # the worker's own peak (a child's ru_maxrss would include the parent's pages it
        # shared before exec)
        out["peak_atlas_worker_mb"] = atlas.atlas_info["worker_peak_mb"]
        out["charts"] = atlas.atlas_info["charts"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="10000,100000,1000000", help="face counts, comma-separated")
    ap.add_argument("--resolution", type=int, default=2048, help="atlas resolution (texels)")
    ap.add_argument("--no-atlas", action="store_true", help="skip the atlas timings (the slow part)")
    ap.add_argument("--_one", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._one:
        print(json.dumps(one(args._one[0], args.resolution, args._one[1] == "1")))
        return
    print(f"# noisepaint bench_surface  atlas resolution {args.resolution}")
    print(f"{'faces':>9s} {'load s':>8s} {'trimesh':>8s} {'ratio':>6s} {'BVH s':>7s} {'AABB s':>7s} "
          f"{'atlas s':>8s} {'in-proc':>8s} {'ratio':>6s} {'charts':>6s} {'peak MB':>8s} {'worker MB':>9s}")
    with tempfile.TemporaryDirectory() as tmp:
        for size in [int(x) for x in args.sizes.split(",")]:
            path = Path(tmp) / f"torus_{size}.obj"
            torus_obj(path, size)
            res = subprocess.run([sys.executable, __file__, "--_one", str(path), "0" if args.no_atlas else "1",
                                  "--resolution", str(args.resolution)], capture_output=True, text=True)
            if res.returncode != 0:
                print(f"{size:>9d} failed: {res.stderr.strip().splitlines()[-1:]}")
                continue
            r = json.loads(res.stdout.strip().splitlines()[-1])
            atlas = (f"{r['atlas']:8.2f} {r['xatlas_inproc']:8.2f} {r['atlas'] / r['xatlas_inproc']:6.2f} "
                     f"{r['charts']:6d}") if "atlas" in r else f"{'-':>8s} {'-':>8s} {'-':>6s} {'-':>6s}"
            peak = max(r["peak_load_mb"], r["peak_bvh_mb"], r.get("peak_xatlas_inproc_mb", 0))
            worker = f"{r['peak_atlas_worker_mb']:9.0f}" if "atlas" in r else f"{'-':>9s}"
            print(f"{r['faces']:>9d} {r['load']:8.2f} {r['trimesh_load']:8.2f} {r['load'] / r['trimesh_load']:6.2f} "
                  f"{r['bvh']:7.3f} {r['aabb']:7.3f} {atlas} {peak:8.0f} {worker}", flush=True)


if __name__ == "__main__":
    main()
