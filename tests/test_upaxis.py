"""The up axis: found from the shape whichever way a mesh is turned, and the camera that frames
it turned with it."""
import numpy as np
import pytest

import noisepaint as nzp
from noisepaint import cli, upaxis
from noisepaint.data import bundled_mesh
from noisepaint.meshio import load_surface

# (rotation taking y-up to that axis, its name): exact permutations and sign flips of the axes
TURNS = {
    "+y": np.eye(3),
    "+z": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float),   # y -> z, z -> -y (front -y)
    "-z": np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float),
    "+x": np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float),
    "-y": np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], float),
}


def _turned(name, axis):
    s = load_surface(bundled_mesh(name))
    return nzp.Surface(s.vertices @ TURNS[axis].T, s.faces, name=f"{name}-{axis}")


@pytest.mark.parametrize("axis", sorted(TURNS))
@pytest.mark.parametrize("name, why", [("straw_hat", "stands on a base"), ("vase", "stands on a base"),
                                       ("torus", "flat"), ("tilted_plane", "flat")])
def test_the_up_axis_is_found_whichever_way_a_mesh_is_turned(name, why, axis):
    found, reason = upaxis.up_axis(_turned(name, axis))
    if why == "flat" and axis.startswith("-"):
        axis = "+" + axis[1]  # a flat mesh is seen from its positive side
    assert found == axis and why in reason, (name, found, reason)


def test_a_shape_with_no_base_is_y_up_and_gltf_says_so_itself(tmp_path):
    sphere = _turned("sphere", "+z")
    assert upaxis.up_axis(sphere) == ("+y", "the OBJ convention (no base, not flat)")
    stl = tmp_path / "sphere.stl"  # an STL's is z, as its CAD and printers have it
    import trimesh

    trimesh.Trimesh(sphere.vertices, sphere.faces, process=False).export(stl)
    assert upaxis.up_axis(load_surface(stl))[0] == "+z"
    glb = tmp_path / "vase.glb"

    v = _turned("vase", "+z")
    trimesh.Trimesh(v.vertices, v.faces, process=False).export(glb)
    assert upaxis.up_axis(load_surface(glb))[0] == "+y"


def test_the_framing_camera_turns_with_the_mesh():
    """The vase turned z-up is framed by the same camera turned: what the rays hit agrees."""
    cams = {axis: nzp.Camera.framing(_turned("vase", axis), 64, 48) for axis in ("+y", "+z")}
    offset = {axis: np.subtract(c.position, c.focal_point) for axis, c in cams.items()}
    assert np.allclose(cams["+z"].up, [0, 0, 1]) and np.allclose(offset["+z"], TURNS["+z"] @ offset["+y"])
    hits = {axis: nzp.raycast.cast(_turned("vase", axis), cam).hit for axis, cam in cams.items()}
    assert hits["+y"].sum() > 500 and (hits["+y"] == hits["+z"]).mean() > 0.998


def test_up_on_the_command_line(tmp_path, capsys):
    mesh = tmp_path / "hat.obj"
    s = _turned("straw_hat", "+z")
    mesh.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in s.vertices)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in s.faces))
    assert cli.main(["inspect", str(mesh)]) == 0
    assert "up: +z (it stands on a base facing -z" in capsys.readouterr().out
    assert cli.main(["preview", str(mesh), "-q", "--up", "w", "-o", str(tmp_path / "p.png")]) == 2
    assert "--up must be one of x, y, z, -x, -y, -z (or auto), got 'w'" in capsys.readouterr().err
    assert cli.main(["preview", str(mesh), "-q", "--up", "z", "--camera", "0,0,5;0,0,0;0,1,0;30",
                     "-o", str(tmp_path / "p.png")]) == 2
    assert "--camera gives its own view-up: drop --up" in capsys.readouterr().err
    assert not (tmp_path / "p.png").exists()
