"""transfer.locate_nodes: locate_points at a regular grid's nodes, by binning the triangles over the nodes."""

import numpy as np
import pytest
from scipy.spatial import Delaunay

import transfer.locate as locate_module
from transfer import Grid, Location, TransferError, locate_nodes, locate_points, location_matrix, sample_matrix


def same_as_points(grid: Grid, verts: np.ndarray, faces: np.ndarray) -> int:
    """Assert locate_nodes equals locate_points at the nodes, bit for bit; the nodes inside."""
    ref = locate_points(grid.node_uv().reshape(-1, 2), verts, faces)
    got = locate_nodes(grid, verts, faces)
    np.testing.assert_array_equal(got.inside, ref.inside)
    np.testing.assert_array_equal(got.face, ref.face)
    np.testing.assert_array_equal(got.bary, ref.bary)
    return int(ref.inside.sum())


def lattice(nu: int, nv: int, step: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A lattice of nu x nv vertices `step` apart from (-1, -1), two triangles a cell, faces shuffled."""
    u, v = np.meshgrid(np.arange(nu) * step - 1.0, np.arange(nv) * step - 1.0, indexing="ij")
    verts = np.column_stack([u.ravel(), v.ravel()])
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
                            np.column_stack([a.ravel(), c.ravel(), d.ravel()])])
    return verts, np.random.default_rng(seed).permutation(faces)


@pytest.mark.parametrize("seed", range(6))
def test_random_triangulation_and_nodes_outside(seed):
    rng = np.random.default_rng(seed)
    verts = rng.random((400, 2)) * np.array([1.0, 0.7])
    faces = Delaunay(verts).simplices
    # the grid reaches past the mesh on every side: nodes outside, and nodes in the hull's gaps
    grid = Grid(origin=np.array([-0.11, -0.07]), h=0.013 + 0.002 * seed, shape=(97, 71))
    inside = same_as_points(grid, verts, faces)
    assert 0 < inside < grid.size


@pytest.mark.parametrize("ratio", [1, 2, 4])
def test_nodes_on_vertices_and_edges(ratio):
    # every mesh vertex is a node and (ratio > 1) nodes lie on edges: ties between faces
    step = 0.25
    verts, faces = lattice(9, 7, step, seed=ratio)
    grid = Grid(origin=np.array([-1.5, -1.25]), h=step / ratio, shape=(16 * ratio + 1, 14 * ratio + 1))
    assert same_as_points(grid, verts, faces) == (8 * ratio + 1) * (6 * ratio + 1)


def test_a_hole_and_degenerate_triangles():
    verts, faces = lattice(12, 12, 0.2, seed=7)
    centroid = verts[faces].mean(axis=1)
    faces = faces[np.linalg.norm(centroid - [0.1, 0.1], axis=1) > 0.35]  # a hole
    slivers = np.array([[0, 1, 1], [0, 12, 24], [5, 5, 5]])  # zero area: skipped
    faces = np.concatenate([slivers, faces])
    grid = Grid(origin=np.array([-1.05, -1.05]), h=0.05, shape=(47, 47))
    same_as_points(grid, verts, faces)


def test_triangles_larger_than_the_grid_fall_back(monkeypatch):
    verts = np.array([[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0], [0.3, 0.2]])
    faces = Delaunay(verts).simplices
    grid = Grid(origin=np.array([-1.0, -1.0]), h=0.05, shape=(41, 41))
    assert same_as_points(grid, verts, faces) == grid.size
    monkeypatch.setattr(locate_module, "_PAIRS_PER_CHUNK", 10)  # the bucket search instead
    assert same_as_points(grid, verts, faces) == grid.size


def test_empty_and_bad_input():
    grid = Grid(origin=np.zeros(2), h=0.1, shape=(5, 4))
    loc = locate_nodes(grid, np.zeros((3, 2)), np.zeros((0, 3), dtype=np.int64))
    assert loc.face.shape == (20,) and not loc.inside.any() and np.all(loc.face == -1)
    far = locate_nodes(grid, np.array([[5.0, 5.0], [6.0, 5.0], [5.0, 6.0]]), np.array([[0, 1, 2]]))
    assert not far.inside.any()
    with pytest.raises(TransferError, match="grid: expected a transfer.Grid"):
        locate_nodes((np.zeros(2), 0.1, (5, 4)), np.zeros((3, 2)), np.array([[0, 1, 2]]))
    with pytest.raises(TransferError, match="faces:"):
        locate_nodes(grid, np.zeros((3, 2)), np.array([[0, 1, 3]]))


def test_location_matrix_of_some_nodes_is_their_sample_matrix():
    rng = np.random.default_rng(9)
    verts = rng.random((300, 2))
    faces = Delaunay(verts).simplices
    grid = Grid(origin=np.array([-0.05, -0.05]), h=0.02, shape=(56, 56))
    some = rng.random(grid.size) < 0.4
    loc = locate_nodes(grid, verts, faces)
    s = location_matrix(Location(loc.face[some], loc.bary[some], loc.inside[some]), faces, len(verts))
    ref, inside = sample_matrix(grid.node_uv().reshape(-1, 2)[some], verts, faces)
    assert inside.any() and not inside.all()
    assert s.shape == ref.shape and (s != ref).nnz == 0
