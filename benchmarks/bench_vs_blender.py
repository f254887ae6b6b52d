"""noisepaint's bake against Blender's: the Gabor Texture node baked by Cycles on the CPU.

    python benchmarks/bench_vs_blender.py [--blender-python PATH] [--mesh spot.obj] [--size 2048]

Blender's `bpy` package pins numpy < 2, so it lives in its own virtual environment:

    python -m venv /tmp/bpyenv && /tmp/bpyenv/bin/pip install bpy

and --blender-python (default $NOISEPAINT_BPY_PYTHON, else /tmp/bpyenv/bin/python) names its
interpreter. In one run, on the same mesh and texel count, it times

  blender 3D / 2D   an EMIT bake of the Gabor Texture node (3D and 2D, default settings, 1
                    sample per texel: unfiltered), Cycles on the CPU, all threads; the time of
                    bpy.ops.object.bake alone (scene set-up and image saving excluded)
  ours              nzp.bake of one isotropic Gabor layer in the surface domain, filtered and
                    unfiltered, all threads (no file)

and prints texels/s and the ratio ours / Blender 3D. It then imports the GLB and OBJ that
`noisepaint bake --mesh-out` writes into Blender and reports what Blender finds: the uv layer,
the image wired to Base Color, and whether the uvs match.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import noisepaint as nzp

SPOT = Path(__file__).resolve().parents[2] / "shared" / "meshes" / "spot.obj"

BLENDER_BAKE = r"""
import bpy, json, sys, time
mesh_path, size, kind = sys.argv[-3], int(sys.argv[-2]), sys.argv[-1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=mesh_path)
obj = bpy.context.selected_objects[0]
bpy.context.view_layer.objects.active = obj
scene = bpy.context.scene
scene.render.engine = 'CYCLES'
scene.cycles.device = 'CPU'
scene.cycles.samples = 1
# the default margin (16 px, extend): Blender pads as our bake does
img = bpy.data.images.new("bake", size, size, float_buffer=True)
mat = bpy.data.materials.new("gabor")
mat.use_nodes = True
nt = mat.node_tree
for node in list(nt.nodes):
    if node.type != 'OUTPUT_MATERIAL':
        nt.nodes.remove(node)
out = next(n for n in nt.nodes if n.type == 'OUTPUT_MATERIAL')
gabor = nt.nodes.new("ShaderNodeTexGabor")
gabor.gabor_type = kind
emit = nt.nodes.new("ShaderNodeEmission")
nt.links.new(gabor.outputs["Value"], emit.inputs["Color"])
nt.links.new(emit.outputs["Emission"], out.inputs["Surface"])
tex = nt.nodes.new("ShaderNodeTexImage")
tex.image = img
nt.nodes.active = tex
obj.data.materials.clear()
obj.data.materials.append(mat)
t = time.perf_counter()
bpy.ops.object.bake(type='EMIT')
took = time.perf_counter() - t
print("RESULT " + json.dumps({"seconds": took, "threads": scene.render.threads}))
"""

BLENDER_IMPORT = r"""
import bpy, json, sys
path = sys.argv[-1]
bpy.ops.wm.read_factory_settings(use_empty=True)
if path.endswith(".glb"):
    bpy.ops.import_scene.gltf(filepath=path)
else:
    bpy.ops.wm.obj_import(filepath=path)
obj = next(o for o in bpy.context.scene.objects if o.type == 'MESH')
me = obj.data
uv = me.uv_layers.active
loops = [[me.vertices[l.vertex_index].co[:], uv.data[i].uv[:]] for i, l in enumerate(me.loops)] if uv else []
images = []
base_linked = False
for slot in obj.material_slots:
    mat = slot.material
    if not mat or not mat.use_nodes:
        continue
    for node in mat.node_tree.nodes:
        if node.type == 'TEX_IMAGE' and node.image:
            images.append([node.image.name, list(node.image.size), node.image.colorspace_settings.name])
        if node.type == 'BSDF_PRINCIPLED':
            base_linked = base_linked or node.inputs['Base Color'].is_linked
print("RESULT " + json.dumps({"uv_layer": uv.name if uv else None, "loops": loops, "images": images,
                              "base_color_linked": base_linked}))
"""


def run_blender(python, script, *args):
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as f:
        f.write(script)
    try:
        res = subprocess.run([python, f.name, *map(str, args)], capture_output=True, text=True, timeout=3600)
    finally:
        os.unlink(f.name)
    for line in res.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"blender script failed:\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--blender-python", default=os.environ.get("NOISEPAINT_BPY_PYTHON", "/tmp/bpyenv/bin/python"))
    ap.add_argument("--mesh", default=str(SPOT) if SPOT.is_file() else str(nzp.data.bundled_mesh("capsule_uv")))
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    if not Path(args.blender_python).is_file():
        print(f"no Blender python at {args.blender_python}: see the docstring to make one; nothing to compare")
        return 0
    mesh = Path(args.mesh)
    surface = nzp.load_surface(mesh)
    if not surface.has_uvs:
        raise SystemExit(f"{mesh} has no uvs: Blender bakes into the file's uvs; use a mesh with uvs")
    texels = args.size * args.size
    print(f"# bench_vs_blender: {mesh.name}, {args.size}^2 texels, {os.cpu_count()} cores")
    rates = {}
    for kind in ("3D", "2D"):
        t = min(run_blender(args.blender_python, BLENDER_BAKE, mesh, args.size, kind)["seconds"]
                for _ in range(args.repeat))
        rates[f"blender {kind}"] = texels / t
        print(f"blender Gabor {kind} (Cycles CPU, unfiltered)  {t:7.2f} s  {texels / t / 1e6:6.2f} M texels/s",
              flush=True)
    layers = nzp.Layers.single(frequency=24.0, isotropy=1.0, units="diagonal")
    for filtered in (False, True):
        nzp.bake(surface, layers, size=256, filtered=filtered)
        best = float("inf")
        for _ in range(args.repeat):
            t = time.perf_counter()
            nzp.bake(surface, layers, size=args.size, filtered=filtered)
            best = min(best, time.perf_counter() - t)
        name = "ours surface " + ("filtered" if filtered else "unfiltered")
        rates[name] = texels / best
        print(f"{name:40s}  {best:7.2f} s  {texels / best / 1e6:6.2f} M texels/s   "
              f"{rates[name] / rates['blender 3D']:5.1f}x Blender 3D", flush=True)

    # what Blender makes of our exported meshes
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for ext in (".glb", ".obj"):
            out = tmp / f"export{ext}"
            subprocess.run([sys.executable, "-m", "noisepaint.cli", "bake", str(mesh), "--size", "256", "-o",
                            str(tmp / "c.png"), "--mesh-out", str(out), "-q"], check=True, capture_output=True)
            info = run_blender(args.blender_python, BLENDER_IMPORT, out)
            loops = info.pop("loops")
            ok = _uvs_match(surface, loops)
            print(f"blender imports {ext}: uv layer {info['uv_layer']!r}, images {info['images']}, "
                  f"base colour wired: {info['base_color_linked']}, uvs match: {ok}")
    return 0


def _uvs_match(surface, loops) -> bool:
    """Every (position, uv) corner Blender has is one of ours (positions may be axis-converted:
    compare the uvs of corners matched by position up to a global axis permutation)."""
    from scipy.spatial import cKDTree

    if not loops:
        return False
    pos = np.array([p for p, _ in loops])
    uv = np.array([u for _, u in loops])
    ours_uv = surface.uvs[surface.uv_faces.ravel()]
    ours_pos = surface.vertices[surface.faces.ravel()]
    for perm, sign in (((0, 1, 2), (1, 1, 1)), ((0, 2, 1), (1, 1, -1)), ((0, 2, 1), (1, -1, 1))):
        p = pos[:, perm] * np.array(sign)
        tree = cKDTree(np.c_[ours_pos, ours_uv])
        d, _ = tree.query(np.c_[p, uv])
        if d.max() < 1e-4:
            return True
    return False


if __name__ == "__main__":
    sys.exit(main())
