"""Tests of proxygrid.io.obj: the OBJ reader gives exactly what trimesh gave, reads what the format
allows (negative indices, comments, continuations, polygons), names the line of bad input, and the
writer is exact."""

import io
from pathlib import Path

import numpy as np
import pytest
from _trimesh_reference import assert_same_as_trimesh

from proxygrid._errors import MeshError
from proxygrid.io.mesh import Mesh
from proxygrid.io.obj import read_obj, write_obj

MESHES = Path(__file__).resolve().parents[1] / ".." / "shared" / "meshes"

GRID = "".join(f"v {x} {y} {0.1 * x * y}\n" for y in range(4) for x in range(4))
UVS = "".join(f"vt {x / 3} {y / 3}\n" for y in range(4) for x in range(4))
NORMALS = "vn 0 0 1\n" * 16
QUADS = [[1 + x + 4 * y, 2 + x + 4 * y, 6 + x + 4 * y, 5 + x + 4 * y] for y in range(3) for x in range(3)]


def faces(form, quads=QUADS):
    """'f' lines with each corner written as form.format(i)."""
    return "".join("f " + " ".join(form.format(i) for i in q) + "\n" for q in quads)


def read(text):
    return read_obj("m.obj", text.encode() if isinstance(text, str) else text)


# the files trimesh must agree on: every corner form, seams, groups, polygons, unused vertices
SAME_AS_TRIMESH = {
    "quads.obj": GRID + faces("{}"),
    "quads_and_triangles.obj": GRID + faces("{}", QUADS[:5]) + "f 1 2 6\nf 6 5 1\n" + faces("{}", QUADS[5:]),
    "uv.obj": GRID + UVS + faces("{0}/{0}"),
    "uv_seam.obj": GRID + UVS + "vt 0.5 0.5\n" + faces("{0}/{0}", QUADS[:4]) + "f 6/17 7/7 11/11 10/10\n"
                   + faces("{0}/{0}", QUADS[5:]),
    "uv_normals.obj": GRID + UVS + NORMALS + faces("{0}/{0}/{0}"),
    "normals.obj": GRID + NORMALS + faces("{0}//{0}"),
    "mixed_forms.obj": GRID + UVS + faces("{0}/{0}", QUADS[:4]) + faces("{}", QUADS[4:]),
    "pentagons.obj": "v 0 0 0\nv 1 0 0\nv 1.5 1 0\nv 0.5 1.5 0\nv -0.5 1 0\nv 2 0 0\nv 2 1 0\n"
                     "f 1 2 3 4 5\nf 2 6 7 3 4\n",
    "unused.obj": "v 9 9 9\n" + GRID + "v 8 8 8\n" + faces("{}", [[i + 1 for i in q] for q in QUADS]),
    "colours.obj": GRID.replace(" 0.0\n", " 0.0 0.5 0.5 0.5\n") + faces("{}"),
    "uvw.obj": GRID + UVS.replace("\n", " 0\n") + faces("{0}/{0}"),
    "statements.obj": "# c\nmtllib x.mtl\no thing\n" + GRID + "g a\ns 1\n" + faces("{}") + "# end\n",
    "groups.obj": GRID + UVS + "f 1/1 2/2 6/6\nusemtl a\n" + faces("{0}/{0}", QUADS[:4]) + "usemtl b\n"
                  + faces("{0}/{0}", QUADS[4:7]) + "usemtl a\n" + faces("{0}/{0}", QUADS[7:]),
    "negative.obj": GRID + UVS + faces("{0}/{0}", [[i - 17 for i in q] for q in QUADS]),
    "crlf.obj": (GRID + faces("{}")).replace("\n", "\r\n"),
    "no_final_newline.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3",
}


@pytest.mark.parametrize("name", list(SAME_AS_TRIMESH))
def test_same_arrays_as_trimesh(tmp_path, name):
    path = tmp_path / name
    path.write_text(SAME_AS_TRIMESH[name], newline="")
    assert_same_as_trimesh(path, read_obj(name, path.read_bytes()))


@pytest.mark.parametrize("name", ["spot.obj", "suzanne.obj", "teapot.obj", "stanford-bunny.obj"])
def test_real_meshes_same_arrays_as_trimesh(name):
    path = MESHES / name
    if not path.exists():
        pytest.skip(f"real test meshes not found at {MESHES}")
    assert_same_as_trimesh(path, read_obj(name, path.read_bytes()))


def test_negative_indices_count_back_from_their_own_line():
    mesh = read("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\n")
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [1, 3, 2]])  # -3 -1 -2 of 4: 2, 4, 3
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])


def test_comments_continuations_and_other_statements():
    text = ("# a comment\nmtllib m.mtl\no obj\ng grp\ns off\nv 0 0 0 # trailing words are ignored\n"
            "v 1 0 0\nv \\\n 0 1 0\nl 1 2\nf 1 2 \\\n3\n")
    mesh = read(text)
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])
    assert mesh.uv is None and mesh.normals is None


def test_polygons_are_fanned_face_by_face():
    text = ("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 0 1 0\n"
            "f 1 2 5 6\nf 2 3 4\nf 1 2 3 4 5 6\n")
    np.testing.assert_array_equal(read(text).faces, [
        [0, 1, 4], [4, 5, 0],  # the quad: (a, b, c), (c, d, a)
        [1, 2, 3],
        [0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5],  # the hexagon: a fan from its first corner
    ])


def test_all_quads_are_split_by_kind_as_trimesh_does():
    text = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\nf 1 2 5 4\nf 2 3 6 5\n"
    np.testing.assert_array_equal(read(text).faces, [[0, 1, 4], [1, 2, 5], [4, 3, 0], [5, 4, 1]])


def test_uv_seam_splits_a_position_into_one_vertex_per_uv():
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 0.5 0.5\nf 1/1 2/2 3/3\nf 2/4 4/2 3/3\n"
    mesh = read(text)
    # vertex 2 (1-based) carries two UVs: it becomes two vertices, numbered in position order
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    np.testing.assert_array_equal(mesh.uv, [[0, 0], [1, 0], [0.5, 0.5], [0, 1], [1, 0]])
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 3], [2, 4, 3]])


def test_uv_and_normals_only_when_every_corner_has_them():
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
    assert read(text + "f 1/1/1 2/1/1 3/1\n").normals is None
    assert read(text + "f 1/1/1 2/1/1 3/1\n").uv is not None
    assert read(text + "f 1//1 2//1 3//1\n").uv is None
    assert read(text.replace("vt 0 0", "vt 0") + "f 1/1 2/1 3/1\n").uv is None  # 'vt' with one number


def test_usemtl_groups_are_split_on_their_own_the_last_first():
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 2 4 3\n"
    mesh = read(text)
    # group b (vertices 2, 4, 3) comes first, then group a; the shared vertices appear in both
    np.testing.assert_array_equal(mesh.vertices, [[1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(mesh.faces, [[0, 2, 1], [3, 4, 5]])


BAD = {
    "v 0 0 0\nv 1 0\nf 1 2 3\n": "line 2: 'v' needs 3 numbers, got 'v 1 0'",
    "v 0 0 0\nv 1 0 0\nvn 0 1\nv 0 1 0\nf 1 2 3\n": "line 3: 'vn' needs 3 numbers, got 'vn 0 1'",
    "v 0 0 0\nv 1 zz 0\nv 0 1\nf 1 2 3\n": "line 2: 'zz' is not a number ('v 1 zz 0')",
    "v 0 0 0\nv 1 zz inf\nv 0 1 0\nf 1 2 3\n": "line 2: 'zz' is not a number",
    "v 0 0 0\nv 1 inf zz\nv 0 1 0\nf 1 2 3\n": "line 2: v has a non-finite value 'inf'",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 nan\nf 1 2 3\n": "line 4: vt has a non-finite value 'nan'",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\nf 1 x 3\n": "face 1 (line 4) has 2 corners; a face needs 3",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\nf 1 2\n": "face 1 (line 4) refers to vertex 0; OBJ counts from 1",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 x 0\n": "face 1 (line 4): 'x' is not an index (in 'x')",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n": "face 1 (line 4): bad corner '1/1/1/1'",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf /1 2 3\n": "face 1 (line 4): bad corner '/1'",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3.0\n": "face 1 (line 4): '3.0' is not an index (in '3.0')",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//1\n": "refers to normal 2, but the file has 1 normals",
    "v 0 0 0\nv 1 0 0\nf 1 2 -3\nv 0 1 0\n": "face 1 (line 3) refers to vertex -3, but the file has 2 vertices",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n": "refers to vertex 99999999999999999999, but",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf\n": "face 2 (line 5) has 0 corners; a face needs 3",
    "v 0 0 0\nf\n/1 2 3\n": "face 1 (line 2) has 0 corners; a face needs 3",
    "# only\n# comments\n": "not an OBJ mesh: no vertex ('v') or face ('f') lines",
    "v 0 0 0\n": "the file has 1 vertices but no faces",
}


@pytest.mark.parametrize("text", list(BAD))
def test_bad_input_names_the_first_problem_in_the_file(text):
    with pytest.raises(MeshError) as info:
        read(text)
    assert str(info.value).startswith("m.obj: ") and BAD[text] in str(info.value), str(info.value)


def test_write_obj_is_exact_and_keeps_the_order():
    v = np.array([[0.1, 1 / 3, 2.0], [1e-300, -0.0, 7.0], [np.pi, 1e22, -5e-324]])
    mesh = Mesh(v, [[0, 1, 2]], name="tri", uv=[[0, 0], [1, 0], [0.25, 1]])
    fh = io.BytesIO()
    write_obj(fh, mesh, v, mesh.compute_normals())
    text = fh.getvalue().decode()
    assert text.splitlines()[:5] == ["# proxygrid: 3 vertices, 1 faces", "o tri", "v 0.1 0.3333333333333333 2.0",
                                     "v 1e-300 -0.0 7.0", "v 3.141592653589793 1e+22 -5e-324"]
    assert text.endswith("f 1/1/1 2/2/2 3/3/3\n")
    back = read(fh.getvalue())
    np.testing.assert_array_equal(back.vertices, v)
    np.testing.assert_array_equal(back.uv, mesh.uv)
    np.testing.assert_array_equal(back.faces, mesh.faces)
