"""Tests of proxygrid.io.ply: the PLY reader gives exactly what trimesh gave in ASCII and in binary of
either byte order, keeps the stored vertex order and types, splits per-corner texcoords, reports data
that does not match the header, and the writer is exact."""

import io

import numpy as np
import pytest
from _trimesh_reference import assert_same_as_trimesh

from proxygrid._errors import MeshError
from proxygrid.io.mesh import Mesh
from proxygrid.io.ply import read_ply, write_ply

RNG = np.random.default_rng(7)
V = RNG.random((9, 3))
UV = RNG.random((9, 2))
N = RNG.standard_normal((9, 3))
TRIANGLES = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [3, 4, 7], [3, 7, 6], [4, 5, 8], [4, 8, 7]]
QUADS = [[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 7, 6], [4, 5, 8, 7]]
XYZ = [("float", "x"), ("float", "y"), ("float", "z")]
INDICES = "property list uchar int vertex_indices\n"
TEXCOORD = INDICES + "property list uchar float texcoord\n"


def header(fmt, props, n, face_props, m, extra=""):
    lines = [f"property {t} {name}\n" for t, name in props]
    return (f"ply\nformat {fmt} 1.0\ncomment test\nelement vertex {n}\n{''.join(lines)}"
            f"element face {m}\n{face_props}{extra}end_header\n")


def ascii_ply(faces, columns=V, props=XYZ, face_props=INDICES, rows=None, extra=""):
    body = "".join(" ".join(repr(float(c)) for c in r) + "\n" for r in columns)
    rows = "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in faces) if rows is None else rows
    return (header("ascii", props, len(columns), face_props, len(faces), extra) + body + rows).encode()


def binary_ply(faces, columns=V, props=XYZ, order="<", count="u1", index="i4"):
    names = {"u1": "uchar", "i4": "int", "u4": "uint", "i2": "short", "u2": "ushort"}
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    face_props = f"property list {names[count]} {names[index]} vertex_indices\n"
    kinds = {"float": "f4", "double": "f8", "uchar": "u1"}
    table = np.empty(len(columns), dtype=[(name, order + kinds[t]) for t, name in props])
    for (_, name), column in zip(props, np.asarray(columns).T, strict=True):
        table[name] = column
    k = len(faces[0])
    rows = np.empty(len(faces), dtype=[("n", order + count), ("i", order + index, (k,))])
    rows["n"], rows["i"] = k, faces
    return header(fmt, props, len(columns), face_props, len(faces)).encode() + table.tobytes() + rows.tobytes()


def texcoord_rows(faces, corner_uvs):
    pairs = zip(faces, corner_uvs, strict=True)
    return "".join(f"{len(f)} " + " ".join(map(str, f)) + f" {2 * len(f)} "
                   + " ".join(repr(float(x)) for x in np.ravel(uv)) + "\n" for f, uv in pairs)


SEAMED = [UV[f] + (0.25 if i == 3 else 0.0) for i, f in enumerate(TRIANGLES)]  # face 3 has its own UVs
UV_PROPS = [*XYZ, ("float", "s"), ("float", "t")]
NORMAL_PROPS = [("double", n) for n in ("x", "y", "z", "nx", "ny", "nz")]

SAME_AS_TRIMESH = {
    "triangles.ply": ascii_ply(TRIANGLES),
    "quads.ply": ascii_ply(QUADS),
    "mixed.ply": ascii_ply([QUADS[0], TRIANGLES[2], [3, 4, 8, 7, 6], TRIANGLES[3], QUADS[3]]),
    "double.ply": ascii_ply(TRIANGLES, props=[("double", n) for n in "xyz"]),
    "little.ply": binary_ply(TRIANGLES),
    "big.ply": binary_ply(TRIANGLES, order=">"),
    "big_quads_uint.ply": binary_ply(QUADS, order=">", index="u4"),
    "little_quads_short.ply": binary_ply(QUADS, count="i4", index="i2"),
    "uv_st.ply": ascii_ply(TRIANGLES, np.column_stack([V, UV]), UV_PROPS),
    "uv_big.ply": binary_ply(TRIANGLES, np.column_stack([V, UV]), UV_PROPS, order=">"),
    "normals.ply": ascii_ply(TRIANGLES, np.column_stack([V, N]), NORMAL_PROPS),
    "normals_little.ply": binary_ply(TRIANGLES, np.column_stack([V, N]), NORMAL_PROPS),
    "unused.ply": ascii_ply(TRIANGLES, np.vstack([V, [[5, 5, 5]]])),
    "texcoord.ply": ascii_ply(TRIANGLES, face_props=TEXCOORD, rows=texcoord_rows(TRIANGLES, SEAMED)),
    "texcoord_quads.ply": ascii_ply(QUADS, face_props=TEXCOORD,
                                    rows=texcoord_rows(QUADS, [UV[f] * (i + 1) / 4 for i, f in enumerate(QUADS)])),
    "flags.ply": ascii_ply(TRIANGLES, face_props=INDICES + "property int flags\n",
                           rows="".join(f"3 {a} {b} {c} 7\n" for a, b, c in TRIANGLES)),
    "edges_after.ply": ascii_ply(TRIANGLES, rows="".join(f"3 {a} {b} {c}\n" for a, b, c in TRIANGLES) + "0 1\n1 2\n",
                                 extra="element edge 2\nproperty int vertex1\nproperty int vertex2\n"),
    "crlf.ply": ascii_ply(TRIANGLES).replace(b"\n", b"\r\n"),
}


@pytest.mark.parametrize("name", list(SAME_AS_TRIMESH))
def test_same_arrays_as_trimesh(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(SAME_AS_TRIMESH[name])
    arrays = read_ply(name, path.read_bytes())
    assert_same_as_trimesh(path, arrays)
    if name.startswith("uv"):  # the stored per-vertex UVs, exactly
        np.testing.assert_array_equal(arrays.uv, UV.astype(np.float32))


def test_ascii_little_and_big_endian_read_the_same():
    columns = np.column_stack([V, N])
    ascii_, little, big = (read_ply("m.ply", data) for data in (
        ascii_ply(QUADS, columns, NORMAL_PROPS), binary_ply(QUADS, columns, NORMAL_PROPS),
        binary_ply(QUADS, columns, NORMAL_PROPS, order=">", count="u2", index="u4")))
    for other in (little, big):
        for a, b in zip(ascii_[:4], other[:4], strict=True):
            np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(big.vertices, V)  # doubles: exact
    np.testing.assert_array_equal(big.normals, N)


def test_values_keep_their_declared_type():
    mesh = read_ply("m.ply", ascii_ply(TRIANGLES))  # "property float": float32, then float64
    np.testing.assert_array_equal(mesh.vertices, V.astype(np.float32).astype(np.float64))
    assert mesh.vertices.dtype == np.float64 and mesh.faces.dtype == np.int64


def test_faces_triangles_first_then_quad_halves_then_fans():
    faces = [QUADS[0], TRIANGLES[2], [3, 4, 8, 7, 6], QUADS[3]]
    np.testing.assert_array_equal(read_ply("m.ply", ascii_ply(faces)).faces, [
        [1, 2, 5],  # the triangle
        [0, 1, 4], [4, 5, 8],  # each quad's (a, b, c)
        [4, 3, 0], [8, 7, 4],  # each quad's (c, d, a)
        [3, 4, 8], [3, 8, 7], [3, 7, 6],  # the pentagon's fan
    ])


def test_per_corner_texcoords_split_the_seam():
    uv = [[0, 0], [1, 0], [1, 1], [0.5, 0], [1, 1], [0, 1]]
    rows = texcoord_rows([[0, 1, 2], [0, 2, 3]], np.reshape(uv, (2, 3, 2)))
    mesh = read_ply("m.ply", ascii_ply([[0, 1, 2], [0, 2, 3]], V[:4], face_props=TEXCOORD, rows=rows))
    # vertex 0 has UV (0, 0) in one face and (0.5, 0) in the other: two vertices; the others one each
    np.testing.assert_array_equal(mesh.vertices, V[[0, 0, 1, 2, 3]].astype(np.float32))
    np.testing.assert_array_equal(mesh.uv, [[0, 0], [0.5, 0], [1, 0], [1, 1], [0, 1]])
    np.testing.assert_array_equal(mesh.faces, [[0, 2, 3], [1, 3, 4]])


def test_mixed_polygon_sizes_in_binary_are_reported():
    data = binary_ply(QUADS)
    data = data.replace(b"element face 4", b"element face 5") + np.array([3], "u1").tobytes() + np.array(
        [0, 1, 2], "<i4").tobytes()
    with pytest.raises(MeshError, match="m.ply: the binary PLY face data does not match its header"):
        read_ply("m.ply", data)


BAD = {
    b"ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\nend_header\n": "bad PLY header line 'property flot x'",
    b"ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar x\nend_header\n": "bad PLY header line",
    b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n":
        "declares the vertex property 'x' twice",
    b"ply\nformat ascii 1.0\nelement vertex 1\nelement vertex 1\nend_header\n": "declares the element 'vertex' twice",
    b"ply\nformat binary_middle_endian 1.0\nelement vertex 1\nend_header\n": "unknown PLY format 'binary_middle",
    ascii_ply([[0, 1, 2]], V[:3], face_props=TEXCOORD, rows="3 0 1 2 4 0 0 1 0\n"):
        "face 0 has 3 corners but 4 texcoord values (two per corner)",
    ascii_ply(TRIANGLES, face_props=INDICES + "property int flags\n",
              rows="".join(f"3 {a} {b} {c}\n" for a, b, c in TRIANGLES)):
        "face 0 (data line 10) has 4 values, which do not match its properties (vertex_indices, flags)",
    ascii_ply([[0, 1, 2]], rows="three 0 1 2\n"): "face 0 (data line 10): 'three' is not a number",
    ascii_ply([[0, 1, 2], [1, 2]]): "face 1 has 2 corners; a face needs 3",
    ascii_ply([[0, 1, 2]], rows="3 0 nan 2\n"): "face 0 (data line 10): vertex_indices holds nan, not an integer",
    ascii_ply([[0, 1, 2]], V[:3], face_props=TEXCOORD, rows="3 0 1 2 6 0 0 1 0 inf 1\n"):
        "face 0 has a texcoord that is not finite",
    binary_ply([[0, 1, 2]], V[:3], count="i4")[:-16] + np.array([2**30, 0, 1, 2], "<i4").tobytes():
        "the binary PLY face data does not match its header",  # a list longer than the file
    ascii_ply([[0, 1], [1, 2]]): "the file has vertices but no faces",
}


@pytest.mark.parametrize("data", list(BAD))
def test_bad_input_names_the_problem(data):
    with pytest.raises(MeshError) as info:
        read_ply("m.ply", data)
    assert str(info.value).startswith("m.ply: ") and BAD[data] in str(info.value), str(info.value)


@pytest.mark.parametrize("binary", [True, False])
def test_write_ply_is_exact_and_keeps_the_order(binary):
    v = np.array([[0.1, 1 / 3, 2.0], [1e-300, -0.0, 7.0], [np.pi, 1e22, -5e-324], [9, 9, 9]])
    mesh = Mesh(v, [[0, 1, 2]], name="tri", uv=[[0, 0], [1, 0], [0.25, 1], [0.5, 0.5]])
    fh = io.BytesIO()
    write_ply(fh, mesh, v, mesh.compute_normals(), binary=binary)
    data = fh.getvalue()
    head = data[: data.index(b"end_header")].decode().splitlines()
    assert head[1] == ("format binary_little_endian 1.0" if binary else "format ascii 1.0")
    columns = [f"property double {p}" for p in ("x", "y", "z", "nx", "ny", "nz", "s", "t")]
    assert head[3:] == ["element vertex 4", *columns, "element face 1", "property list uchar int vertex_indices"]
    back = read_ply("m.ply", data)
    np.testing.assert_array_equal(back.vertices, v)  # the unused vertex 3 too
    np.testing.assert_array_equal(back.uv, mesh.uv)
    np.testing.assert_array_equal(back.faces, mesh.faces)
    if not binary:
        assert data.endswith(b"\n3 0 1 2\n")


# Triangle strips over a 3 x 4 grid of vertices (row r, column j is vertex 4 r + j): one strip per row of
# quads, top and bottom corners alternating, and the same triangles written as a face element.
GRID = np.column_stack([np.tile(np.arange(4.0), 3), np.repeat(np.arange(3.0), 4), RNG.random(12)])
ROW_STRIPS = [[4 * r + j + 4 * k for j in range(4) for k in (0, 1)] for r in range(2)]
GRID_TRIANGLES = [t for r in range(2) for j in range(3) for t in (
    [4 * r + j, 4 * r + j + 4, 4 * r + j + 1], [4 * r + j + 1, 4 * r + j + 4, 4 * r + j + 5])]


def strip_ply(fmt, strips, faces=(), name="tristrips", index="int", order="<"):
    """A PLY of GRID with the face element `faces` and the strips element `name` of rows `strips`."""
    head = (f"ply\nformat {fmt} 1.0\nelement vertex 12\nproperty double x\nproperty double y\n"
            f"property double z\nelement face {len(faces)}\n{INDICES}element {name} {len(strips)}\n"
            f"property list int {index} vertex_indices\nend_header\n").encode()
    if fmt == "ascii":
        rows = [" ".join(map(str, [len(r), *r])) + "\n" for r in [*faces, *strips]]
        return head + "".join(repr(float(c)) + (" " if i % 3 < 2 else "\n")
                              for i, c in enumerate(GRID.ravel())).encode() + "".join(rows).encode()
    kind = {"int": "i4", "float": "f4", "uint": "u4"}[index]
    lists = [np.array([3], order + "u1").tobytes() + np.array(f, order + "i4").tobytes() for f in faces]
    lists += [np.array([len(r)], order + "i4").tobytes() + np.array(r, order + kind).tobytes() for r in strips]
    return head + GRID.astype(order + "f8").tobytes() + b"".join(lists)


def oriented(faces):
    """The triangles as a sorted list, each turned to start at its smallest corner (winding kept)."""
    faces = np.asarray(faces)
    turn = np.argmin(faces, axis=1)[:, None]
    return sorted(map(tuple, np.take_along_axis(faces, (turn + np.arange(3)) % 3, axis=1).tolist()))


TWO_STRIPS = [ROW_STRIPS[0] + [-1] + ROW_STRIPS[1]]


@pytest.mark.parametrize("fmt, order", [("ascii", "<"), ("binary_little_endian", "<"), ("binary_big_endian", ">")])
def test_triangle_strips_load_as_the_grid_triangles(fmt, order):
    expected = read_ply("f.ply", ascii_ply(GRID_TRIANGLES, GRID, [("double", c) for c in "xyz"]))
    for strips, name in ((TWO_STRIPS, "tristrips"), (ROW_STRIPS, "triangle_strips")):  # a restart, rows
        mesh = read_ply("m.ply", strip_ply(fmt, strips, name=name, order=order))
        assert oriented(mesh.faces) == oriented(expected.faces) == oriented(GRID_TRIANGLES)
        assert len(mesh.faces) == 12
        np.testing.assert_array_equal(mesh.vertices, GRID)
    if fmt != "ascii":  # an unsigned list restarts at its largest value (-1 as written by a C cast)
        uint = [np.array(TWO_STRIPS[0]).astype(np.uint32).tolist()]
        np.testing.assert_array_equal(read_ply("m.ply", strip_ply(fmt, uint, order=order, index="uint")).faces,
                                      read_ply("m.ply", strip_ply(fmt, TWO_STRIPS, order=order)).faces)


def test_strip_triangles_alternate_and_drop_glue_and_short_strips():
    np.testing.assert_array_equal(read_ply("m.ply", strip_ply("ascii", [[0, 4, 1, 5, 2]])).faces,
                                  [[0, 4, 1], [1, 4, 5], [1, 5, 2]])
    glued = [ROW_STRIPS[0] + [ROW_STRIPS[0][-1], ROW_STRIPS[1][0]] + ROW_STRIPS[1]]  # 4 degenerate between
    short = [[0, 1, -1, 2], [5, 6], [-1, -1, *ROW_STRIPS[0], -1]]  # strips of 2, 1, 2, 0 corners make none
    for fmt in ("ascii", "binary_big_endian"):
        order = ">" if "big" in fmt else "<"
        restart = read_ply("m.ply", strip_ply(fmt, TWO_STRIPS, order=order)).faces
        np.testing.assert_array_equal(read_ply("m.ply", strip_ply(fmt, glued, order=order)).faces, restart)
        np.testing.assert_array_equal(read_ply("m.ply", strip_ply(fmt, short + [ROW_STRIPS[1]], order=order)).faces,
                                      restart)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_faces_then_strips(fmt):
    mesh = read_ply("m.ply", strip_ply(fmt, [ROW_STRIPS[1]], faces=GRID_TRIANGLES[:6]))
    np.testing.assert_array_equal(mesh.faces[:6], GRID_TRIANGLES[:6])
    assert oriented(mesh.faces[6:]) == oriented(GRID_TRIANGLES[6:])


BAD_STRIPS = {
    strip_ply("ascii", [[0, 1, 2], [3, 4, 99]]): "m.ply: tristrips 1 refers to vertex 99, but the file has 12 vertices",
    strip_ply("binary_little_endian", [[0, 1, -2]], name="triangle_strips"):
        "m.ply: triangle_strips 0 refers to vertex -2",
    strip_ply("ascii", [[0, 1, 2]], index="float"):
        "m.ply: tristrips: vertex_indices is a list of float32, not of integers",
    strip_ply("binary_little_endian", [[0, 1, 2]])[:-4]: "m.ply: tristrips 0: the binary PLY is truncated",
    strip_ply("ascii", [[0, 1, -1, 2]]): "m.ply: the file has vertices but no faces",
}


@pytest.mark.parametrize("data", list(BAD_STRIPS))
def test_bad_strips_name_the_element(data):
    with pytest.raises(MeshError) as info:
        read_ply("m.ply", data)
    assert BAD_STRIPS[data] in str(info.value), str(info.value)
