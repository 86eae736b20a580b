"""Tests of proxygrid.io.mesh: loading the real meshes, welding, round trips, bad input, safe writes."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from proxygrid._errors import MeshError
from proxygrid.io.mesh import Mesh
from proxygrid.io.files import load_mesh, save_mesh

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / ".." / "shared" / "meshes"

# file: (loaded vertices, welded vertices, faces, has uv, has normals,
#        pieces joined by shared edges as loaded, and after welding).
# suzanne: its 4 pieces are trimesh's split (manifold adjacency); a 2-face piece shares an
# edge that 4 faces use, so by shared edges it is 3. The bunny's file lists 35,947 vertices, 1,113
# of them unused: trimesh drops those.
REAL = {
    "stanford-bunny.obj": (34834, 34834, 69451, False, False, 1, 1),
    "spot.obj": (3225, 2930, 5856, True, False, 13, 1),
    "suzanne.obj": (507, 505, 968, False, True, 3, 3),
    "teapot.obj": (3644, 3241, 6320, False, False, 19, 4),
}

_cache: dict[str, Mesh] = {}


def real(name: str) -> Mesh:
    """A real test mesh, loaded once per test run (they are read-only inputs)."""
    path = MESHES / name
    if not path.exists():
        pytest.skip(f"real test meshes not found at {MESHES}")
    if name not in _cache:
        _cache[name] = load_mesh(path)
    return _cache[name]


def edge_pieces(faces: np.ndarray) -> int:
    """Number of pieces of a triangle soup connected through shared edges."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, edge_id = np.unique(edges, axis=0, return_inverse=True)
    face_id = np.repeat(np.arange(len(faces)), 3)
    n_edges = int(edge_id.max()) + 1
    graph = coo_matrix(
        (np.ones(len(face_id)), (face_id, len(faces) + edge_id.reshape(-1))),
        shape=(len(faces) + n_edges, len(faces) + n_edges),
    )
    labels = connected_components(graph, directed=False)[1]
    return len(np.unique(labels[: len(faces)]))


def diagonal(vertices: np.ndarray) -> float:
    return float(np.linalg.norm(np.ptp(vertices, axis=0)))


def moved(mesh: Mesh, seed: int = 0) -> np.ndarray:
    """The mesh's vertices displaced smoothly-ish by a seeded welded displacement (seams closed)."""
    rng = np.random.default_rng(seed)
    step = 0.01 * diagonal(mesh.vertices)
    return mesh.unweld(mesh.welded_vertices + step * rng.standard_normal(mesh.welded_vertices.shape))


def write(path: Path, text: str | bytes) -> Path:
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ---------------------------------------------------------------------------------------------
# the real meshes


@pytest.mark.parametrize("name", list(REAL))
def test_real_mesh_counts(name):
    n, w, m, has_uv, has_normals, pieces, welded_pieces = REAL[name]
    mesh = real(name)
    assert mesh.vertices.shape == (n, 3) and mesh.vertices.dtype == np.float64
    assert mesh.faces.shape == (m, 3) and mesh.faces.dtype == np.int64
    assert mesh.name == Path(name).stem
    assert mesh.source == (MESHES / name).resolve()
    assert (mesh.uv is not None) == has_uv and (mesh.normals is not None) == has_normals
    if has_uv:
        assert mesh.uv.shape == (n, 2)
    assert mesh.weld_index.shape == (n,) and mesh.weld_index.dtype == np.int64
    assert mesh.welded_vertices.shape == (w, 3)
    # welded vertices are distinct positions and every loaded vertex sits exactly on its own
    assert len(np.unique(mesh.welded_vertices, axis=0)) == w
    np.testing.assert_array_equal(mesh.welded_vertices[mesh.weld_index], mesh.vertices)
    # no face of these meshes collapses when welded
    assert mesh.welded_faces.shape == (m, 3)
    np.testing.assert_array_equal(mesh.welded_faces, mesh.weld_index[mesh.faces])
    assert edge_pieces(mesh.faces) == pieces
    assert edge_pieces(mesh.welded_faces) == welded_pieces


def test_bunny_drops_unused_vertices_and_keeps_file_order():
    mesh = real("stanford-bunny.obj")
    lines = (MESHES / "stanford-bunny.obj").read_text().splitlines()
    stored = np.array([ln.split()[1:4] for ln in lines if ln.startswith("v ")], dtype=np.float64)
    raw_faces = np.array([ln.split()[1:4] for ln in lines if ln.startswith("f ")], dtype=np.int64)
    assert len(stored) == 35947  # the file lists 1113 vertices that no face uses
    used = np.zeros(len(stored), dtype=bool)
    used[raw_faces - 1] = True
    np.testing.assert_array_equal(mesh.vertices, stored[used])
    remap = np.cumsum(used) - 1
    np.testing.assert_array_equal(mesh.faces, remap[raw_faces - 1])


def test_spot_seam_copies_share_weld_indices():
    mesh = real("spot.obj")
    assert len(mesh.welded_vertices) < len(mesh.vertices)
    copies = np.bincount(mesh.weld_index)
    assert copies.min() == 1 and copies.max() == 3
    assert int((copies - 1).sum()) == len(mesh.vertices) - len(mesh.welded_vertices) == 295
    # same position <=> same weld index, and the copies differ in UV (that is why they exist)
    _, by_position = np.unique(mesh.vertices, axis=0, return_inverse=True)
    by_position = by_position.reshape(-1)
    pairs = np.column_stack([by_position, mesh.weld_index])
    assert len(np.unique(pairs, axis=0)) == len(mesh.welded_vertices)
    seam = np.flatnonzero(copies[mesh.weld_index] > 1)
    assert len(seam) > 0
    keys = np.column_stack([mesh.weld_index[seam], mesh.uv[seam]])
    assert len(np.unique(keys, axis=0)) == len(seam)


def test_kdtree_is_built_once_and_indexes_welded_vertices():
    mesh = real("spot.obj")
    tree = mesh.kdtree
    assert mesh.kdtree is tree
    assert tree.n == len(mesh.welded_vertices)
    _, nearest = tree.query(mesh.vertices)
    np.testing.assert_array_equal(nearest, mesh.weld_index)


def test_unweld():
    mesh = real("spot.obj")
    w = len(mesh.welded_vertices)
    np.testing.assert_array_equal(mesh.unweld(np.arange(w)), mesh.weld_index)
    field = np.arange(3 * w, dtype=float).reshape(w, 3)
    np.testing.assert_array_equal(mesh.unweld(field), field[mesh.weld_index])
    with pytest.raises(MeshError, match="spot.obj: unweld expects values for the 2930"):
        mesh.unweld(np.zeros(len(mesh.vertices)))


def test_arrays_are_read_only():
    mesh = real("teapot.obj")
    with pytest.raises(ValueError):
        mesh.vertices[0, 0] = 1.0
    with pytest.raises(ValueError):
        mesh.weld_index[0] = 1


# ---------------------------------------------------------------------------------------------
# welding


def test_weld_tolerance_is_relative_and_tiny():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1e-14, 0], [1, 1, 0], [1, 1e-9, 0.0]])
    mesh = load_mesh((v, np.array([[0, 1, 2], [3, 4, 2], [5, 4, 3]])))
    np.testing.assert_array_equal(mesh.weld_index, [0, 1, 2, 1, 3, 4])  # 1e-14 welds, 1e-9 not
    np.testing.assert_array_equal(mesh.welded_vertices[1], v[1])  # the first copy's position
    # the same shape scaled by 1e6 welds the same way
    big = load_mesh((v * 1e6, np.array([[0, 1, 2], [3, 4, 2], [5, 4, 3]])))
    np.testing.assert_array_equal(big.weld_index, mesh.weld_index)


def test_faces_degenerate_after_welding_are_left_out():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0.0]])
    mesh = load_mesh((v, np.array([[0, 1, 2], [1, 3, 2]])))
    np.testing.assert_array_equal(mesh.welded_faces, [[0, 1, 2]])
    np.testing.assert_array_equal(mesh.welded_face_index, [0])
    assert mesh.faces.shape == (2, 3)


def test_welding_is_deterministic_and_numbers_by_first_copy():
    mesh = real("teapot.obj")
    again = load_mesh((mesh.vertices, mesh.faces))
    np.testing.assert_array_equal(again.weld_index, mesh.weld_index)
    first_seen = np.maximum.accumulate(mesh.weld_index)
    assert np.all(np.diff(first_seen) <= 1) and mesh.weld_index[0] == 0


# ---------------------------------------------------------------------------------------------
# round trips

FORMATS = [(".obj", None), (".ply", "ascii"), (".ply", None)]


def same_in_file_order(back, mesh, new, exact):
    """`back` (a written file, loaded) holds `new` in `mesh`'s own numbering: its positions, its faces
    as written (corner counts and position indices) and its UVs per corner."""
    compare = np.testing.assert_array_equal if exact else (
        lambda a, b: np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * diagonal(b)))
    assert back.layout.positions.shape == mesh.layout.positions.shape
    compare(back.file_vertices(), mesh.file_vertices(new))
    np.testing.assert_array_equal(back.layout.sizes, mesh.layout.sizes)
    np.testing.assert_array_equal(back.layout.corner_position, mesh.layout.corner_position)
    if mesh.uv is None:
        assert back.uv is None
    else:
        np.testing.assert_allclose(back.uv[back.layout.corner_vertex], mesh.uv[mesh.layout.corner_vertex],
                                   rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["spot.obj", "suzanne.obj", "teapot.obj"])
@pytest.mark.parametrize(("suffix", "encoding"), FORMATS)
def test_round_trip(tmp_path, name, suffix, encoding):
    mesh = real(name)
    new = moved(mesh)
    out = save_mesh(tmp_path / f"out{suffix}", mesh, new, encoding=encoding)
    assert out == tmp_path / f"out{suffix}"
    back = load_mesh(out)
    same_in_file_order(back, mesh, new, exact=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"out{suffix}"]
    if suffix == ".ply":
        # one normal per position: the new shape's, unit length
        np.testing.assert_allclose(back.layout.normal_values,
                                   mesh.layout.position_normals(mesh.compute_normals(new)), atol=1e-12)
        return
    # an OBJ written over its own text reloads in the same loaded order
    np.testing.assert_array_equal(back.vertices, new)
    np.testing.assert_array_equal(back.faces, mesh.faces)
    np.testing.assert_array_equal(back.weld_index, mesh.weld_index)
    if mesh.normals is None:  # its faces as written: without vn indices, no normals
        assert back.normals is None
    else:
        np.testing.assert_allclose(np.linalg.norm(back.normals, axis=1), 1.0, atol=1e-12)


def test_round_trip_bunny_binary_ply(tmp_path):
    mesh = real("stanford-bunny.obj")
    new = moved(mesh, seed=3)
    back = load_mesh(save_mesh(tmp_path / "bunny.ply", mesh, new))
    assert b"binary_little_endian" in (tmp_path / "bunny.ply").read_bytes()[:100]
    same_in_file_order(back, mesh, new, exact=True)


def test_ascii_writes_are_exact_too(tmp_path):
    """ASCII output uses the shortest decimal that reads back to the same float64."""
    mesh = real("spot.obj")
    new = moved(mesh, seed=5)
    for suffix, encoding in FORMATS[:2]:
        back = load_mesh(save_mesh(tmp_path / f"a{suffix}", mesh, new, encoding=encoding))
        same_in_file_order(back, mesh, new, exact=True)


def test_save_without_vertices_writes_the_mesh_as_loaded(tmp_path):
    mesh = real("suzanne.obj")
    back = load_mesh(save_mesh(tmp_path / "same.ply", mesh))
    np.testing.assert_array_equal(back.vertices, mesh.vertices)


def test_ply_keeps_unused_vertices_obj_drops_them(tmp_path):
    v = np.array([[0, 0, 0], [9, 9, 9], [1, 0, 0], [0, 1, 0.0]])  # vertex 1 is used by no face
    mesh = load_mesh((v, np.array([[0, 2, 3]])))
    back = load_mesh(save_mesh(tmp_path / "m.ply", mesh))
    np.testing.assert_array_equal(back.vertices, v)
    back = load_mesh(save_mesh(tmp_path / "m.obj", mesh))  # trimesh drops unused OBJ vertices
    np.testing.assert_array_equal(back.vertices, v[[0, 2, 3]])


# ---------------------------------------------------------------------------------------------
# normals


def test_seam_copies_get_one_normal():
    mesh = real("spot.obj")
    normals = mesh.compute_normals(moved(mesh))
    per_weld = np.zeros((len(mesh.welded_vertices), 3))
    per_weld[mesh.weld_index] = normals
    np.testing.assert_array_equal(normals, per_weld[mesh.weld_index])


def test_normals_of_a_sphere_point_outward():
    import trimesh

    sphere = load_mesh(trimesh.creation.icosphere(subdivisions=3))
    normals = sphere.compute_normals()
    radial = sphere.vertices / np.linalg.norm(sphere.vertices, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", normals, radial).min() > 0.999


def _flat_cube() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A cube with its own 4 vertices per side (24) and the side's normal on them."""
    vertices, faces, normals = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u, v = [a for a in range(3) if a != axis]
            quad = np.zeros((4, 3))
            quad[:, axis] = sign
            quad[:, u] = [-1, 1, 1, -1]
            quad[:, v] = [-1, -1, 1, 1]
            normal = np.zeros(3)
            normal[axis] = sign
            base = len(vertices) * 4
            tri = np.array([[0, 1, 2], [0, 2, 3]]) + base
            if np.dot(np.cross(quad[1] - quad[0], quad[2] - quad[0]), normal) < 0:
                tri = tri[:, ::-1]
            vertices.append(quad)
            faces.append(tri)
            normals.append(np.tile(normal, (4, 1)))
    return np.concatenate(vertices), np.concatenate(faces), np.concatenate(normals)


def test_hard_edges_stay_hard_smooth_input_stays_smooth(tmp_path):
    v, f, n = _flat_cube()
    flat = Mesh(v, f, uv=None, normals=n)
    assert len(flat.welded_vertices) == 8
    back = load_mesh(save_mesh(tmp_path / "flat.obj", flat, 2.0 * v))
    np.testing.assert_allclose(back.normals, n, atol=1e-12)  # one normal per side, as given
    smooth = Mesh(v, f)  # no normals given: the 3 copies of a corner share one
    normals = smooth.compute_normals()
    per_corner = np.zeros((8, 3))
    per_corner[smooth.weld_index] = normals
    np.testing.assert_array_equal(normals, per_corner[smooth.weld_index])
    # area-weighted, so a corner leans to the sides where it has both triangles, but it points out
    assert np.einsum("ij,ij->i", normals, v / np.sqrt(3.0)).min() > 0.9


# ---------------------------------------------------------------------------------------------
# polygons


def test_quad_obj_is_triangulated(tmp_path):
    grid = "".join(f"v {x} {y} 0\n" for y in range(3) for x in range(3))
    quads = "".join(
        f"f {1 + x + 3 * y} {2 + x + 3 * y} {5 + x + 3 * y} {4 + x + 3 * y}\n"
        for y in range(2) for x in range(2)
    )
    mesh = load_mesh(write(tmp_path / "quads.obj", grid + quads))
    assert mesh.faces.shape == (8, 3)  # 2 triangles per quad
    corners = mesh.vertices[mesh.faces]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                         corners[:, 2] - corners[:, 0]), axis=1)
    np.testing.assert_allclose(area, 0.5, atol=1e-15)
    np.testing.assert_allclose(area.sum(), 4.0, atol=1e-14)


def test_mixed_polygons_obj_and_ply(tmp_path):
    v = "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 0.5 2 0\nv 0 1 0\n"
    obj = load_mesh(write(tmp_path / "mixed.obj", v + "f 1 2 5 7\nf 2 3 4\nf 2 4 5\n"))
    assert obj.faces.shape == (4, 3)
    ply_text = (
        "ply\nformat ascii 1.0\nelement vertex 7\nproperty float x\nproperty float y\n"
        "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
        + v.replace("v ", "") + "5 0 1 4 5 6\n3 1 2 3\n"
    )
    ply = load_mesh(write(tmp_path / "mixed.ply", ply_text))
    assert ply.faces.shape == (4, 3)  # a pentagon makes 3 triangles, a triangle 1


def test_ply_with_per_corner_texcoords_is_split_along_the_seam(tmp_path):
    header = PLY_ASCII.replace("vertex 3", "vertex 4").replace("face 1", "face 2").replace(
        "end_header", "property list uchar float texcoord\nend_header")
    body = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2 6 0 0 1 0 1 1\n3 0 2 3 6 0.5 0 1 1 0 1\n"
    mesh = load_mesh(write(tmp_path / "wedge.ply", header + body))
    assert mesh.vertices.shape == (5, 3) and mesh.welded_vertices.shape == (4, 3)
    corner_uv = mesh.uv[mesh.faces]
    np.testing.assert_array_equal(corner_uv[0], [[0, 0], [1, 0], [1, 1]])
    np.testing.assert_array_equal(corner_uv[1], [[0.5, 0], [1, 1], [0, 1]])
    np.testing.assert_array_equal(mesh.welded_faces, [[0, 1, 2], [0, 2, 3]])


def test_mesh_from_quad_array_is_fanned():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    mesh = load_mesh((v, np.array([[0, 1, 2, 3]])))
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])


# ---------------------------------------------------------------------------------------------
# other inputs


def test_mesh_is_returned_as_is():
    mesh = real("suzanne.obj")
    assert load_mesh(mesh) is mesh


def test_trimesh_input_matches_file():
    import trimesh

    tm = trimesh.load(MESHES / "spot.obj", process=False)
    mesh = load_mesh(tm)
    np.testing.assert_array_equal(mesh.vertices, real("spot.obj").vertices)
    np.testing.assert_array_equal(mesh.uv, real("spot.obj").uv)
    assert mesh.name == "spot"


def test_pyvista_input_is_triangulated():
    pv = pytest.importorskip("pyvista")
    plane = pv.Plane(i_resolution=3, j_resolution=2)
    mesh = load_mesh(plane)
    assert mesh.faces.shape == (12, 3)
    np.testing.assert_array_equal(mesh.vertices, np.asarray(plane.points, dtype=np.float64))
    assert mesh.uv is not None and mesh.uv.shape == (12, 2)
    assert mesh.name == "mesh" and mesh.source is None


def test_import_loads_neither_pyvista_nor_vtk():
    code = (
        "import sys, proxygrid.io.mesh\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('pyvista', 'vtk', 'vtkmodules'))\n"
        "print(heavy)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                            text=True, check=True)
    assert result.stdout.strip() == "[]"


# ---------------------------------------------------------------------------------------------
# bad input

TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
PLY_ASCII = (
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
)

BAD_FILES = {
    "empty.obj": ("", "the file is empty"),
    "blank.ply": ("  \n\n", "the file is empty"),
    "words.obj": ("hello\nthis is not a mesh\n", "not an OBJ mesh"),
    "words.ply": ("hello\nthis is not a mesh\n", "not a PLY file"),
    "garbage.obj": (bytes(range(256)) * 4, "not an OBJ mesh"),
    "mesh.stl": ("solid x\nendsolid x\n", "unknown mesh file type '.stl'"),
    "points.obj": (TRIANGLE, "no faces"),
    "nan.obj": ("v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "line 2: v has a non-finite value"),
    "inf.obj": ("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", "line 3: v has a non-finite value"),
    "range.obj": (TRIANGLE + "f 1 2 3\nf 1 2 9\n",
                  "face 2 (line 5) refers to vertex 9, but the file has 3 vertices"),
    "negative.obj": (TRIANGLE + "f -4 -2 -1\n", "refers to vertex -4, but the file has 3"),
    "zero.obj": (TRIANGLE + "f 0 1 2\n", "refers to vertex 0; OBJ counts from 1"),
    "uvrange.obj": (TRIANGLE + "vt 0 0\nf 1/1 2/1 3/2\n", "refers to texture coordinate 2"),
    "text.obj": ("v 0 0 0\nv 1 abc 0\nv 0 1 0\nf 1 2 3\n", "line 2: 'abc' is not a number"),
    "textface.obj": (TRIANGLE + "f 1 two 3\n", "line 4): 'two' is not an index"),
    "short.obj": ("v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "line 1: 'v' needs 3 numbers"),
    "twocorners.obj": (TRIANGLE + "f 1 2\n", "has 2 corners; a face needs 3"),
    "range.ply": (PLY_ASCII + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
                  "face 0 refers to vertex 7, but the file has 3 vertices"),
    "nan.ply": (PLY_ASCII + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", "vertex 1 is not finite"),
    "text.ply": (PLY_ASCII + "0 0 0\n1 abc 0\n0 1 0\n3 0 1 2\n", "'abc' is not a number"),
    "truncated.ply": (PLY_ASCII + "0 0 0\n1 0 0\n0 1 0\n", "the PLY is truncated"),
    "shortface.ply": (PLY_ASCII + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "says it has 3 entries but"),
    "noheader.ply": ("ply\nformat ascii 1.0\nelement vertex 3\n", "no 'end_header'"),
}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_bad_file_raises_mesh_error_naming_it(tmp_path, name):
    content, message = BAD_FILES[name]
    path = write(tmp_path / name, content)
    with pytest.raises(MeshError) as info:
        load_mesh(path)
    text = str(info.value)
    assert name in text and message in text, text
    assert "\n" not in text


def _binary_ply(tmp_path: Path) -> tuple[Path, bytes]:
    loaded = real("suzanne.obj")
    mesh = load_mesh((loaded.vertices, loaded.faces))  # its triangles: one list length in binary
    path = save_mesh(tmp_path / "whole.ply", mesh, encoding="binary")
    return path, path.read_bytes()


@pytest.mark.parametrize("cut", [0.5, 0.999])
def test_truncated_binary_ply(tmp_path, cut):
    _, data = _binary_ply(tmp_path)
    path = write(tmp_path / "cut.ply", data[: int(len(data) * cut)])
    with pytest.raises(MeshError, match=r"cut\.ply: the binary PLY is truncated"):
        load_mesh(path)


def test_binary_ply_with_extra_bytes(tmp_path):
    _, data = _binary_ply(tmp_path)
    path = write(tmp_path / "long.ply", data + b"\0" * 7)
    with pytest.raises(MeshError, match=r"long\.ply: the binary PLY face data does not match"):
        load_mesh(path)


def test_binary_ply_index_out_of_range(tmp_path):
    _, data = _binary_ply(tmp_path)
    raw = bytearray(data)
    raw[-4:] = np.array([10**6], dtype="<i4").tobytes()  # last corner of the last face
    path = write(tmp_path / "index.ply", bytes(raw))
    with pytest.raises(MeshError, match=r"index\.ply: face 967 refers to vertex 1000000, but the "
                                        r"file has 507 vertices"):
        load_mesh(path)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(MeshError, match=r"nothere\.obj: no such file"):
        load_mesh(tmp_path / "nothere.obj")
    with pytest.raises(MeshError, match="is a directory"):
        load_mesh(tmp_path)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (42, "load_mesh expects a path"),
        ((np.zeros((3, 2)), [[0, 1, 2]]), r"vertices must have shape \(n, 3\), got \(3, 2\)"),
        (("abc", [[0, 1, 2]]), "vertices must be a"),
        ((np.eye(3), np.array([[0, 1, 2.0]])), "faces must be an .* integer"),
        ((np.eye(3), np.zeros((0, 3), dtype=int)), "the mesh has no faces"),
        ((np.eye(3), [[0, 1, 3]]), "face 0 refers to vertex 3, but the mesh has 3 vertices"),
        ((np.array([[0, 0, 0], [1, np.inf, 0], [0, 1, 0]]), [[0, 1, 2]]), "vertex 1 is not finite"),
    ],
)
def test_bad_arrays(value, message):
    with pytest.raises(MeshError, match=message):
        load_mesh(value)


def test_bad_uv_and_normals():
    with pytest.raises(MeshError, match=r"uv must have shape \(3, 2\)"):
        Mesh(np.eye(3), [[0, 1, 2]], uv=np.zeros((2, 2)))
    with pytest.raises(MeshError, match="normals row 0 is not finite"):
        Mesh(np.eye(3), [[0, 1, 2]], normals=np.full((3, 3), np.nan))


# ---------------------------------------------------------------------------------------------
# saving safely


def test_save_leaves_input_byte_identical(tmp_path):
    source = MESHES / "spot.obj"
    before = sha(source)
    mesh = real("spot.obj")
    save_mesh(tmp_path / "spot.obj", mesh, moved(mesh))
    save_mesh(tmp_path / "spot.ply", mesh, moved(mesh))
    assert sha(source) == before


def test_save_refuses_the_source_path(tmp_path):
    copy = write(tmp_path / "copy.obj", (MESHES / "suzanne.obj").read_bytes())
    before = sha(copy)
    mesh = load_mesh(copy)
    (tmp_path / "sub").mkdir()
    (tmp_path / "link.obj").symlink_to(copy)
    for same in (copy, str(copy), tmp_path / "sub" / ".." / "copy.obj", tmp_path / "link.obj"):
        with pytest.raises(MeshError, match="refusing to overwrite the mesh's source"):
            save_mesh(same, mesh, moved(mesh))
    assert sha(copy) == before
    save_mesh(copy, mesh, moved(mesh), overwrite_source=True)
    assert sha(copy) != before
    assert len(load_mesh(copy).vertices) == len(mesh.vertices)


@pytest.mark.parametrize(
    ("name", "kwargs", "message"),
    [
        ("out.stl", {}, "unknown mesh file type '.stl'"),
        ("out", {}, "unknown mesh file type"),
        ("out.obj", {"encoding": "binary"}, "OBJ is a text format"),
        ("out.ply", {"encoding": "utf8"}, "encoding must be 'ascii' or 'binary'"),
        ("missing/out.ply", {}, "does not exist"),
    ],
)
def test_save_bad_target(tmp_path, name, kwargs, message):
    mesh = real("suzanne.obj")
    with pytest.raises(MeshError, match=message) as info:
        save_mesh(tmp_path / name, mesh, mesh.vertices, **kwargs)
    assert Path(name).name in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_save_bad_vertices(tmp_path):
    mesh = real("spot.obj")
    with pytest.raises(MeshError, match=r"out\.ply: vertices must have shape \(3225, 3\).*got "
                                        r"\(3225, 2\)"):
        save_mesh(tmp_path / "out.ply", mesh, mesh.vertices[:, :2])
    with pytest.raises(MeshError, match="these look like welded vertices"):
        save_mesh(tmp_path / "out.ply", mesh, mesh.welded_vertices)
    bad = mesh.vertices.copy()
    bad[7, 1] = np.nan
    with pytest.raises(MeshError, match="vertices row 7 is not finite"):
        save_mesh(tmp_path / "out.ply", mesh, bad)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("suffix", "writer"), [(".ply", "proxygrid.io.ply.write_ply"),
                                                (".obj", "proxygrid.io.obj.write_obj")])
def test_failed_write_leaves_no_temp_file(tmp_path, monkeypatch, suffix, writer):
    mesh = real("suzanne.obj")
    target = tmp_path / f"out{suffix}"
    save_mesh(target, mesh, mesh.vertices)
    before = sha(target)

    def broken(fh, *args, **kwargs):
        fh.write(b"half a file")
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(writer, broken)
    with pytest.raises(RuntimeError, match="disk on fire"):
        save_mesh(target, mesh, moved(mesh))
    with pytest.raises(RuntimeError, match="disk on fire"):
        save_mesh(tmp_path / f"new{suffix}", mesh, moved(mesh))
    assert [p.name for p in tmp_path.iterdir()] == [target.name]
    assert sha(target) == before
