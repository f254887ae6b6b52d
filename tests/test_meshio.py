"""Mesh files: the readers (OBJ and PLY in C++, OFF, trimesh for STL and glTF), their errors, and
the textured-mesh writers."""
import struct

import numpy as np
import pytest
import trimesh

import noisepaint as nzp
from noisepaint.data import bundled_mesh


@pytest.mark.parametrize("suffix", [".ply", ".stl", ".off", ".glb", ".gltf", ".obj"])
def test_formats_round_trip(tmp_path, suffix):
    src = nzp.load_surface(bundled_mesh("sphere"))
    mesh = trimesh.Trimesh(src.vertices, src.faces, process=False)
    path = tmp_path / f"sphere{suffix}"
    mesh.export(path)
    s = nzp.load_surface(path)
    assert len(s.faces) == len(src.faces)
    assert s.area == pytest.approx(src.area, rel=1e-5)
    assert s.report.components == 1 and s.report.boundary_edges == 0  # STL's soup is welded back
    if suffix in (".ply", ".obj", ".off"):  # our readers keep the file's vertex and face order
        assert np.allclose(s.vertices, src.vertices, atol=1e-6) and np.array_equal(s.faces, src.faces)


def test_glb_keeps_uvs(tmp_path):
    src = nzp.load_surface(bundled_mesh("tilted_plane"))
    mesh = trimesh.Trimesh(src.vertices, src.faces, process=False,
                           visual=trimesh.visual.TextureVisuals(uv=src.uvs))
    path = tmp_path / "plane.glb"
    mesh.export(path)
    s = nzp.load_surface(path)
    assert s.has_uvs
    assert np.allclose(s.uvs[s.uv_faces], src.uvs[src.uv_faces], atol=1e-6)


QUADS = {
    ".obj": "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nv 3 0 0\nf 1 2 3 4\nf 2 5 6 3\nf 5 7 6\n",
    ".off": "OFF\n7 3 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n3 0 0\n4 0 1 2 3\n4 1 4 5 2\n3 4 6 5\n",
    ".ply": ("ply\nformat ascii 1.0\nelement vertex 7\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 3\nproperty list uchar int vertex_indices\nend_header\n"
             "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n3 0 0\n4 0 1 2 3\n4 1 4 5 2\n3 4 6 5\n"),
}


@pytest.mark.parametrize("suffix", sorted(QUADS))
def test_polygons_are_triangulated_in_file_order(tmp_path, suffix):
    path = tmp_path / f"quads{suffix}"
    path.write_text(QUADS[suffix])
    s = nzp.load_surface(path)
    assert len(s.faces) == 5
    assert s.area == pytest.approx(2.5)
    # file order: the first quad's two triangles, the second's, then the triangle
    x_max = s.vertices[s.faces][:, :, 0].max(axis=1)
    assert x_max.tolist() == [1.0, 1.0, 2.0, 2.0, 3.0]


# --- OBJ ------------------------------------------------------------------------------------

def _obj_variants(src):
    """The same textured mesh written the ways OBJ files in the wild write it."""
    V, UV, F, UF = src.vertices, src.uvs, src.faces, src.uv_faces
    v = "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in V.tolist())
    vt = "".join(f"vt {u!r} {w!r}\n" for u, w in UV.tolist())
    n = "vn 0 0 1\n"
    corners = list(zip(F.tolist(), UF.tolist()))
    out = {
        "v/vt": v + vt + "".join(f"f {a+1}/{p+1} {b+1}/{q+1} {c+1}/{r+1}\n" for (a, b, c), (p, q, r) in corners),
        "v/vt/vn": v + vt + n + "".join(f"f {a+1}/{p+1}/1 {b+1}/{q+1}/1 {c+1}/{r+1}/1\n"
                                        for (a, b, c), (p, q, r) in corners),
        # negative indices, counted from the elements defined so far: everything up front
        "negative": v + vt + "".join(
            f"f {a - len(V)}/{p - len(UV)} {b - len(V)}/{q - len(UV)} {c - len(V)}/{r - len(UV)}\n"
            for (a, b, c), (p, q, r) in corners),
        # tabs, comments, blank lines, CRLF, a '+' sign, a w coordinate, objects and groups
        "untidy": ("# exported\r\nmtllib x.mtl\r\no thing\r\n\r\n"
                   + "".join(f"v\t+{x!r}  {y!r}\t{z!r} 1.0\r\n" for x, y, z in V.tolist())
                   + "".join(f"vt {u!r} {w!r} 0\r\n" for u, w in UV.tolist())
                   + "g part\r\nusemtl m\r\ns 1\r\n"
                   + "".join(f"f {a+1}/{p+1} {b+1}/{q+1} {c+1}/{r+1}  # a face\r\n"
                             for (a, b, c), (p, q, r) in corners)),
    }
    return out


def test_obj_corner_forms_all_read_the_same(tmp_path):
    src = nzp.load_surface(bundled_mesh("capsule_uv"))
    for name, text in _obj_variants(src).items():
        path = tmp_path / f"{name.replace('/', '_')}.obj"
        path.write_text(text)
        s = nzp.load_surface(path)
        assert np.array_equal(s.vertices, src.vertices), name
        assert np.array_equal(s.faces, src.faces), name
        assert np.array_equal(s.uvs[s.uv_faces], src.uvs[src.uv_faces]), name
    plain = tmp_path / "normals.obj"  # v//vn: no uvs
    plain.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n")
    assert not nzp.load_surface(plain).has_uvs


def test_obj_with_uvs_on_some_faces_only_warns_and_drops_them(tmp_path):
    path = tmp_path / "mixed.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\nf 2 4 3\n")
    with pytest.warns(nzp.SurfaceWarning, match="some faces have uvs and some do not; uvs ignored"):
        s = nzp.load_surface(path)
    assert not s.has_uvs and len(s.faces) == 2


def test_obj_lines_continue_after_a_backslash(tmp_path):
    """A line ending in '\\' continues on the next (blanks and CR after it allowed), not a
    comment's; the result is the file written on one line."""
    one = tmp_path / "one.obj"
    one.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n")
    split = tmp_path / "split.obj"
    split.write_bytes(b"v 0 0 0\nv 1 \\\n0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                      b"# a comment ending in a backslash \\\nf 1/1 2/2 \\ \r\n  3/3 \\\n 4/4\n")
    a, b = nzp.load_surface(one), nzp.load_surface(split)
    assert np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces)
    assert np.array_equal(a.uvs[a.uv_faces], b.uvs[b.uv_faces])
    bad = tmp_path / "bad.obj"  # an error names the line the statement starts on
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n 3 9\nf 1 2 3\n")
    with pytest.raises(nzp.SurfaceError, match="bad.obj: line 4: vertex index 9 is past the last of the 3"):
        nzp.load_surface(bad)
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n 3\nf 1 2 x\n")
    with pytest.raises(nzp.SurfaceError, match="bad.obj: line 6: a face corner must start"):
        nzp.load_surface(bad)


@pytest.mark.parametrize("content, message", [
    ("v 0 0 zero\nf 1 2 3\n", "line 1: a 'v' line needs three numbers"),
    ("v 0 0 0\nv 1 0\nf 1 2 3\n", "line 2: a 'v' line needs three numbers"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "line 4: a face needs 3 or more corners, got 2"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", "line 4: vertex index 7 is past the last of the 3 'v' lines"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", "line 4: vertex index -4 counts back past the first 'v' line"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "line 4: a face corner must start with a vertex index"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n", "line 5: uv index 2 is past the last of the 1 'vt' lines"),
    ("f 1 2 3\nf 1 2 4\nv 0 0 0\nv 1 0 0\nv 0 1 0\n", "line 2: vertex index 4 is past the last of the 3 'v' lines"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3x\n", "line 4: unexpected 'x' in a face corner"),
])
def test_obj_errors_name_the_line_and_the_reason(tmp_path, content, message):
    path = tmp_path / "bad.obj"
    path.write_text(content)
    with pytest.raises(nzp.SurfaceError, match=f"bad.obj: {message}"):
        nzp.load_surface(path)


# --- PLY ------------------------------------------------------------------------------------

def _ply(fmt, vertices, faces, *, vprops="float x\nproperty float y\nproperty float z", vfmt="fff", extra_face=None,
         extra_elements="", face_element="face"):
    """A PLY file of `vertices` (rows of values in vprops' order) and polygon `faces`, in `fmt`."""
    head = (f"ply\nformat {fmt} 1.0\ncomment made by test_meshio\nelement vertex {len(vertices)}\nproperty {vprops}\n"
            f"element {face_element} {len(faces)}\nproperty list uchar int vertex_indices\n"
            + ("" if extra_face is None else f"property list uchar float {extra_face}\n") + extra_elements
            + "end_header\n")
    if fmt == "ascii":
        body = "".join(" ".join(repr(x) for x in row) + "\n" for row in vertices)
        for k, f in enumerate(faces):
            poly, extra = (f, None) if extra_face is None else f
            body += f"{len(poly)} " + " ".join(str(i) for i in poly)
            body += "" if extra is None else f" {len(extra)} " + " ".join(repr(x) for x in extra)
            body += "\n"
        return head.encode() + body.encode()
    end = "<" if fmt == "binary_little_endian" else ">"
    body = b"".join(struct.pack(end + vfmt, *row) for row in vertices)
    for f in faces:
        poly, extra = (f, None) if extra_face is None else f
        body += struct.pack(f"{end}B{len(poly)}i", len(poly), *poly)
        if extra is not None:
            body += struct.pack(f"{end}B{len(extra)}f", len(extra), *extra)
    return head.encode() + body


QUAD_V = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)]
QUAD_F = [(0, 1, 2, 3), (1, 4, 5, 2)]


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_encodings_read_alike(tmp_path, fmt):
    path = tmp_path / "q.ply"
    path.write_bytes(_ply(fmt, QUAD_V, QUAD_F))
    s = nzp.load_surface(path)
    assert np.array_equal(s.vertices, np.array(QUAD_V, float))
    assert s.faces.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]]


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_ply_uvs_per_vertex_and_per_corner(tmp_path, fmt):
    # per vertex (s, t), among other properties of other types (normals, a uchar colour)
    rows = [(x, y, z, 0.0, 0.0, 1.0, 200, 0.1 + x / 3, 0.2 + y / 2) for x, y, z in QUAD_V]
    path = tmp_path / "st.ply"
    path.write_bytes(_ply(fmt, rows, QUAD_F, vfmt="ffffffBff",
                          vprops="float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n"
                                 "property float nz\nproperty uchar red\nproperty float s\nproperty float t"))
    s = nzp.load_surface(path)
    assert np.allclose(s.uvs[s.uv_faces], np.array([r[7:] for r in rows])[s.faces], atol=1e-6)
    # per corner (face texcoord): the uvs of each corner as written, fanned with the corners
    tex = [(tuple(i for i in f), tuple(c for i in f for c in (0.5 + 0.1 * i, 0.25 * k))) for k, f in enumerate(QUAD_F)]
    path = tmp_path / "tc.ply"
    path.write_bytes(_ply(fmt, QUAD_V, tex, extra_face="texcoord"))
    s = nzp.load_surface(path)
    want = np.array([[[0.5 + 0.1 * i, 0.25 * k] for i in tri] for k, tri in
                     ((0, (0, 1, 2)), (0, (0, 2, 3)), (1, (1, 4, 5)), (1, (1, 5, 2)))])
    assert np.allclose(s.uvs[s.uv_faces], want, atol=1e-6)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_ply_elements_in_any_order_and_crlf_headers(tmp_path, fmt):
    """The PLY format lets elements come in any order (some exporters write the faces first), and
    ascii files edited on Windows end their lines with CR LF: both read as the plain file does."""
    plain = _ply(fmt, QUAD_V, QUAD_F)
    head, body = plain.split(b"end_header\n")
    lines = head.decode().split("\n")
    at = lines.index(next(line for line in lines if line.startswith("element face")))
    reordered = "\n".join(lines[:3] + lines[at:at + 2] + lines[3:at]) + "\nend_header\n"
    if fmt == "ascii":
        rows = body.decode().splitlines(keepends=True)
        data = reordered.encode() + "".join(rows[len(QUAD_V):] + rows[:len(QUAD_V)]).encode()
    else:
        split = struct.calcsize("<" + "fff" * len(QUAD_V))
        data = reordered.encode() + body[split:] + body[:split]
    variants = {"faces_first.ply": data}
    if fmt == "ascii":
        variants["crlf.ply"] = plain.replace(b"\n", b"\r\n")
    for name, content in variants.items():
        path = tmp_path / name
        path.write_bytes(content)
        s = nzp.load_surface(path)
        assert np.array_equal(s.vertices, np.array(QUAD_V, float)), name
        assert s.faces.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]], name


@pytest.mark.parametrize("strip", [
    (4, 0, 5, 1, 6, 2, 7, 3, -1, 8, 4, 9, 5, 10, 6, 11, 7),      # two strips, -1 restarts
    (4, 0, 5, 1, 6, 2, 7, 3, 3, 8, 8, 4, 9, 5, 10, 6, 11, 7),    # one, joined by repeated indices
], ids=["restart", "joined"])
def test_ply_tristrips_are_decoded(tmp_path, strip):
    """Scanned models of the 2000s ship triangle strips: -1 restarts a strip, every other
    triangle is turned to keep the winding, and the repeated-index triangles of joins are left
    out. Two rows of three quads on a 4 x 3 grid: 12 triangles, all facing one way."""
    grid = [(x, y, 0.0) for y in (0, 1, 2) for x in (0, 1, 2, 3)]
    path = tmp_path / "strips.ply"
    path.write_bytes(_ply("binary_little_endian", grid, [strip], face_element="tristrips"))
    s = nzp.load_surface(path)
    assert len(s.faces) == 12 and s.area == pytest.approx(6.0)
    n = s.face_normals
    assert np.allclose(n[:, 2], n[0, 2]) and abs(n[0, 2]) == pytest.approx(1.0), "windings alternate"


@pytest.mark.parametrize("data, message", [
    (b"plx\nformat ascii 1.0\nend_header\n", "line 1: not a PLY file"),
    (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", "line 4: the header does not end"),
    (b"ply\nformat zip 1.0\nend_header\n", "line 2: unknown PLY encoding 'zip'"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nend_header\n0\n",
     "the vertex element has no x, y and z"),
    (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
     b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n",
     "face index 5 is not one of the 3 vertices"),
    (_ply("binary_little_endian", QUAD_V, QUAD_F)[:-6], "the file ends before its last element"),
])
def test_ply_errors_say_what_is_wrong(tmp_path, data, message):
    path = tmp_path / "bad.ply"
    path.write_bytes(data)
    with pytest.raises(nzp.SurfaceError, match=f"bad.ply: cannot read the file as PLY: {message}"):
        nzp.load_surface(path)


# --- missing, unsupported and corrupt files ---------------------------------------------------

def test_missing_and_unsupported_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="mesh file not found: .*nothing.obj"):
        nzp.load_surface(tmp_path / "nothing.obj")
    (tmp_path / "mesh.xyz").write_text("1 2 3\n")
    with pytest.raises(nzp.SurfaceError, match=r"mesh.xyz: unsupported mesh format '.xyz'; supported: .obj"):
        nzp.load_surface(tmp_path / "mesh.xyz")
    with pytest.raises(nzp.SurfaceError, match="is a folder"):
        nzp.load_surface(tmp_path)


@pytest.mark.parametrize("name, content, message", [
    ("empty.obj", "", "holds no faces"),
    ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "holds no faces"),
    ("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "NaN or infinite"),
    ("garbage.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nend_header\n\x00\x01",
     "cannot read the file as PLY"),
    ("garbage.off", "OFF\n3 1\n0 0 0\n", "cannot read the file as OFF"),
    ("garbage.glb", "this is not a glb file at all", "cannot read the file as GLB"),
])
def test_corrupt_files_name_the_file_and_reason(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(nzp.SurfaceError, match=message) as exc:
        nzp.load_surface(path)
    assert name in str(exc.value)


def test_vertices_after_the_faces_that_use_them_are_read(tmp_path):
    path = tmp_path / "late.obj"
    path.write_text("f 1/1 2/2 3/3\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n")
    s = nzp.load_surface(path)
    assert s.faces.tolist() == [[0, 1, 2]] and s.uvs[s.uv_faces].tolist() == [[[0, 0], [1, 0], [0, 1]]]


def test_an_index_error_of_a_0_based_format_says_so(tmp_path):
    path = tmp_path / "bad.off"
    path.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n")
    with pytest.raises(nzp.SurfaceError) as caught:
        nzp.load_surface(path)
    assert str(caught.value) == f"{path}: triangle 1 uses vertex index 3, but the file has 3 vertices (0-based: 0..2)"
    path.write_text("OFF\n3 3 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 3\n3 4 1 2\n")
    with pytest.raises(nzp.SurfaceError, match=r"triangle 2 uses vertex index 3, .*; 1 more triangle is out"):
        nzp.load_surface(path)


def test_the_file_name_is_said_once(tmp_path):
    path = tmp_path / "flat.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    with pytest.raises(nzp.SurfaceError) as caught:
        nzp.load_surface(path)
    assert str(caught.value) == f"{path}: all 1 faces have zero area: nothing to texture"
