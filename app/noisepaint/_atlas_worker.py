"""xatlas in a process of its own: ``python -m noisepaint._atlas_worker IN.npz OUT.npz``.

Reads positions, faces and options and writes the atlas (xatlas's charts); or reads uvs and
uv_faces, charts made elsewhere laid apart in texel units, and writes them packed. A crash here
(xatlas can segfault) ends only this process; noisepaint.atlas sees the exit status and retries.
"""
from __future__ import annotations

import json
import os
import sys

import numpy as np


def main(src: str, dst: str) -> int:
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files if k != "options"}
        options = json.loads(str(z["options"]))
    packing = "uv_faces" in arrays
    # test hook for the crash handling: "always", or "exact" (only unperturbed positions)
    crash = os.environ.get("NOISEPAINT_ATLAS_TEST_CRASH")
    if crash == "always" or (crash == "exact" and not packing and _is_unperturbed(arrays["vertices"])):
        import signal

        os.kill(os.getpid(), signal.SIGSEGV)
    import xatlas

    pack = xatlas.PackOptions()
    pack.resolution = int(options["resolution"])
    pack.padding = int(options["padding"])
    pack.bilinear = True
    if options["texels_per_unit"] > 0:
        pack.texels_per_unit = float(options["texels_per_unit"])
    if packing:
        # the charts come turned to their principal axes; xatlas's quarter turn is a transpose,
        # which would mirror them (the bunny: 17k of 69k faces)
        pack.rotate_charts = False
        pack.rotate_charts_to_axis = False
    atlas = xatlas.Atlas()
    if packing:  # one chart per connected uv piece: the charts as laid out
        atlas.add_uv_mesh(np.ascontiguousarray(arrays["uvs"], np.float32),
                          np.ascontiguousarray(arrays["uv_faces"], np.uint32))
    else:
        atlas.add_mesh(np.ascontiguousarray(arrays["vertices"], np.float32),
                       np.ascontiguousarray(arrays["faces"], np.uint32))
    atlas.generate(xatlas.ChartOptions(), pack)
    vmapping, indices, uvs = atlas.get_mesh(0)
    atlas_index, _chart_index = atlas.get_mesh_vertex_assignment(0)
    tmp = dst + ".part.npz"
    np.savez(tmp, vmapping=vmapping, indices=indices, uvs=uvs, atlas=np.asarray(atlas_index, np.int64),
             atlas_count=atlas.atlas_count, chart_count=atlas.chart_count, width=atlas.width,
             height=atlas.height, utilization=float(np.mean(atlas.utilization)) if np.size(atlas.utilization) else 0.0,
             peak_mb=peak_mb())
    os.replace(tmp, dst)
    return 0


def peak_mb() -> float:
    """This process's peak resident memory in MB (VmHWM, which exec resets: getrusage's maxrss
    would also count the parent's pages shared before exec). NaN where /proc is missing."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def _is_unperturbed(vertices: np.ndarray) -> bool:
    """Test hook: the test mesh is on a grid of 1/64, which a perturbation leaves."""
    return bool(np.all(vertices * 64 == np.round(vertices * 64)))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
