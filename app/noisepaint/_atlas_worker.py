"""xatlas in a process of its own: ``python -m noisepaint._atlas_worker IN.npz OUT.npz``.

Reads positions, faces and options, writes the atlas. A crash here (xatlas can segfault) ends
only this process; noisepaint.atlas sees the exit status and retries.
"""
from __future__ import annotations

import json
import os
import sys

import numpy as np


def main(src: str, dst: str) -> int:
    import xatlas

    with np.load(src) as z:
        vertices = np.ascontiguousarray(z["vertices"], np.float32)
        faces = np.ascontiguousarray(z["faces"], np.uint32)
        options = json.loads(str(z["options"]))
    # test hook for the crash handling: "always", or "exact" (only unperturbed positions)
    crash = os.environ.get("NOISEPAINT_ATLAS_TEST_CRASH")
    if crash == "always" or (crash == "exact" and _is_unperturbed(vertices)):
        import signal

        os.kill(os.getpid(), signal.SIGSEGV)
    atlas = xatlas.Atlas()
    atlas.add_mesh(vertices, faces)
    chart = xatlas.ChartOptions()
    pack = xatlas.PackOptions()
    pack.resolution = int(options["resolution"])
    pack.padding = int(options["padding"])
    pack.bilinear = True
    if options["texels_per_unit"] > 0:
        pack.texels_per_unit = float(options["texels_per_unit"])
    atlas.generate(chart, pack)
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
