"""What a mesh keeps beside its own arrays (issue 21, Deliver 4): no identity maps for a mesh that
welds to itself, a file's layout made of views of the mesh's arrays, no copy of the file's bytes, a
vertex-to-face incidence without a value per corner; and the same results as before."""

import pickle

import numpy as np
import pytest

import proxygrid as pg
from proxygrid.io import weld
from proxygrid.pipeline.select import prepared


def _grid_sheet(n=12):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    v = np.column_stack([x.ravel(), y.ravel(), 0.1 * np.sin(3 * x.ravel())])
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    f = np.concatenate([np.column_stack([a, a + 1, a + n + 1]), np.column_stack([a, a + n + 1, a + n])])
    return v, f


def _without_comments(data: bytes) -> bytes:
    head, body = data.split(b"end_header\n", 1)
    return b"\n".join(line for line in head.split(b"\n") if not line.startswith(b"comment")) + body


def _bases(arr):
    while arr is not None:
        yield arr
        arr = getattr(arr, "base", None) if isinstance(arr, np.ndarray) else getattr(arr, "obj", None)


def test_a_mesh_that_welds_to_itself_makes_its_identity_maps_only_when_asked():
    v, f = _grid_sheet()
    mesh = pg.load_mesh((v, f))
    assert mesh.welds_to_itself
    assert "weld_index" not in vars(mesh) and "welded_face_index" not in vars(mesh)
    rows = np.array([3, 0, 7])
    np.testing.assert_array_equal(mesh.welded_rows(rows), rows)
    assert mesh.welded_vertices is mesh.vertices and mesh.welded_faces is mesh.faces
    index = mesh.weld_index
    assert index.dtype == np.int64 and not index.flags.writeable
    np.testing.assert_array_equal(index, np.arange(len(v)))
    np.testing.assert_array_equal(mesh.welded_face_index, np.arange(len(f)))
    out = mesh.unweld(mesh.welded_vertices)
    assert out.flags.writeable and not np.shares_memory(out, mesh.vertices)
    np.testing.assert_array_equal(out, v)


def test_a_mesh_with_seams_keeps_its_weld_and_says_so():
    v, f = _grid_sheet()
    n = len(v)
    # a UV seam: vertices 5 and 40 copied, and the faces of vertex 5 after the first and of 40 on the copies
    v2 = np.vstack([v, v[[5, 40]]])
    f2 = f.copy()
    for old, new in ((5, n), (40, n + 1)):
        uses = np.flatnonzero((f2 == old).any(axis=1))[1:]
        f2[uses] = np.where(f2[uses] == old, new, f2[uses])
    mesh = pg.load_mesh((v2, f2))
    assert not mesh.welds_to_itself
    assert len(mesh.welded_vertices) == n
    rows = np.array([n + 1, 3, n])
    np.testing.assert_array_equal(mesh.welded_rows(rows), [40, 3, 5])
    np.testing.assert_array_equal(mesh.welded_rows(rows), mesh.weld_index[rows])
    np.testing.assert_array_equal(mesh.welded_faces, f)
    again = pickle.loads(pickle.dumps(mesh))
    np.testing.assert_array_equal(again.weld_index, mesh.weld_index)
    assert again.welds_to_itself is False


@pytest.mark.parametrize("block", [1, 4, 1 << 20])
def test_kept_faces_by_blocks_is_the_first_copy_of_each_face(monkeypatch, block):
    rng = np.random.default_rng(3)
    faces = rng.integers(0, 30, size=(200, 3))
    faces[50] = faces[10]  # a repeat
    faces[51] = np.roll(faces[10], 1)  # the same face from another corner: a repeat too
    faces[52] = faces[10][::-1]  # its reverse: kept
    faces[60] = [4, 4, 9]  # degenerate
    monkeypatch.setattr(weld, "_EDGE_BLOCK", block)
    keep = weld.kept_faces(faces)
    # reference: a face is kept if not degenerate and no earlier kept face has its corners in the
    # same cyclic order
    seen, want = set(), []
    for row in faces.tolist():
        if len(set(row)) < 3:
            want.append(False)
            continue
        low = int(np.argmin(row))
        key = tuple(row[low:] + row[:low])
        want.append(key not in seen)
        seen.add(key)
    np.testing.assert_array_equal(keep, want)
    assert not keep[50] and not keep[51] and keep[52] and not keep[60]


def test_a_triangle_file_layout_is_views_of_the_mesh(tmp_path):
    v, f = _grid_sheet()
    path = pg.save_mesh(tmp_path / "sheet.ply", (v, f))
    mesh = pg.load_mesh(path)
    layout = mesh.layout
    assert layout.positions is mesh.vertices
    assert np.shares_memory(layout.corner_vertex, mesh.faces)
    assert layout.sizes.strides == (0,) and int(layout.sizes.sum()) == 3 * len(f)
    for arr in (mesh.vertices, mesh.faces, layout.corner_vertex):
        assert not any(isinstance(b, (bytes, memoryview)) for b in _bases(arr))
    # written back bit for bit, and a moved copy carries the new positions
    again = pg.save_mesh(tmp_path / "again.ply", mesh)
    assert _without_comments(again.read_bytes()) == _without_comments(path.read_bytes())
    moved = mesh.vertices + [0.0, 0.0, 0.25]
    out = pg.load_mesh(pg.save_mesh(tmp_path / "moved.ply", mesh, moved))
    np.testing.assert_array_equal(out.vertices, moved)
    np.testing.assert_array_equal(out.faces, f)


def test_a_file_of_quads_keeps_its_own_faces(tmp_path):
    path = tmp_path / "quads.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3 4\nf 2 5 6 3\n")
    mesh = pg.load_mesh(path)
    assert list(mesh.layout.sizes) == [4, 4] and mesh.layout.sizes.strides != (0,)
    assert len(mesh.faces) == 4
    out = tmp_path / "out.obj"
    pg.save_mesh(out, mesh)
    assert [line for line in out.read_text().splitlines() if line.startswith("f ")] == ["f 1 2 3 4", "f 2 5 6 3"]


def test_the_incidence_holds_one_value_for_all_corners():
    v, f = _grid_sheet()
    prep = prepared(pg.load_mesh((v, f)))
    assert prep.incidence.data.strides == (0,)
    np.testing.assert_array_equal(prep.incidence.sum(axis=1).A.ravel(), np.bincount(f.ravel(), minlength=len(v)))
    row = prep.incidence[[0, 13]].indices
    assert set(row.tolist()) == set(np.flatnonzero(np.isin(f, [0, 13]).any(axis=1)).tolist())


def test_the_footprint_benchmark_runs_both_ways_and_its_figures_are_sane(tmp_path):
    from benchmarks import footprint

    rows = footprint.main(["--levels", "0", "--keep", str(tmp_path)])
    assert [(r["source"], r["level"]) for r in rows] == [("file", 0), ("arrays", 0)]
    for r in rows:
        assert r["vertices"] == 34834 and abs(r["arrays MB"] - 2.50284) < 1e-3
        assert 10 < r["grid MB"] < 20  # one grid of 65 x 65 nodes
        assert 0.2 < r["peak / budget"] < 2.0 and r["first deform s"] > 0
