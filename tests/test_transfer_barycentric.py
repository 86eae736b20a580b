"""transfer.Grid and transfer.barycentric_matrix: grid nodes -> scattered (u, v) points."""

import subprocess
import sys

import numpy as np
import pytest
import scipy.sparse as sp

from transfer import Grid, TransferError, barycentric_matrix

GRID = Grid(origin=(-1.3, 2.7), h=0.17, shape=(7, 11))


def random_points(grid: Grid, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return grid.origin + rng.random((n, 2)) * (grid.far_corner - grid.origin)


def linear(uv: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    return a + b * uv[..., 0] + c * uv[..., 1]


# --- Grid -------------------------------------------------------------------------------------


def test_grid_node_uv_size_and_far_corner():
    uv = GRID.node_uv()
    assert uv.shape == (7, 11, 2)
    assert GRID.size == 77
    i, j = 4, 9
    assert uv[i, j, 0] == pytest.approx(-1.3 + i * 0.17, abs=1e-15)
    assert uv[i, j, 1] == pytest.approx(2.7 + j * 0.17, abs=1e-15)
    np.testing.assert_allclose(GRID.far_corner, uv[-1, -1], atol=1e-15)
    # C order: node (i, j) is row i*N + j of the flattened coordinates.
    assert np.array_equal(uv.reshape(-1, 2)[i * 11 + j], uv[i, j])


def test_grid_is_frozen_hashable_and_stores_clean_types():
    g = Grid(origin=[0, 1], h=np.float32(0.5), shape=(np.int64(3), 4))
    assert g.origin.dtype == np.float64 and g.origin.shape == (2,)
    assert not g.origin.flags.writeable
    assert type(g.h) is float and g.shape == (3, 4) and all(type(s) is int for s in g.shape)
    assert g == Grid(origin=(0.0, 1.0), h=0.5, shape=(3, 4))
    assert hash(g) == hash(Grid(origin=(0.0, 1.0), h=0.5, shape=(3, 4)))
    assert g != Grid(origin=(0.0, 1.0), h=0.5, shape=(4, 3))
    with pytest.raises(AttributeError):
        g.h = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"origin": (0, 0), "h": 0.0, "shape": (3, 3)}, "h:"),
        ({"origin": (0, 0), "h": -1.0, "shape": (3, 3)}, "h:"),
        ({"origin": (0, 0), "h": float("nan"), "shape": (3, 3)}, "h:"),
        ({"origin": (0, 0), "h": "x", "shape": (3, 3)}, "h:"),
        ({"origin": (0, 0), "h": 1.0, "shape": (1, 3)}, "shape:"),
        ({"origin": (0, 0), "h": 1.0, "shape": (3,)}, "shape:"),
        ({"origin": (0, 0), "h": 1.0, "shape": (3, 3, 3)}, "shape:"),
        ({"origin": (0, 0), "h": 1.0, "shape": (2.5, 3)}, "shape:"),
        ({"origin": (0, 0, 0), "h": 1.0, "shape": (3, 3)}, "origin:"),
        ({"origin": (0, np.inf), "h": 1.0, "shape": (3, 3)}, "origin:"),
        ({"origin": "ab", "h": 1.0, "shape": (3, 3)}, "origin:"),
    ],
)
def test_grid_validation(kwargs, name):
    with pytest.raises(TransferError, match=name) as info:
        Grid(**kwargs)
    assert "expected" in str(info.value) and "got" in str(info.value)
    assert isinstance(info.value, ValueError)


def test_grid_contains_closed_rectangle_with_tolerance():
    far = GRID.far_corner
    tol = GRID.tol
    assert 0 < tol < 1e-10
    pts = np.array(
        [
            GRID.origin,  # corner
            far,  # far corner
            [far[0] + 0.5 * tol, far[1]],  # within tolerance
            [far[0] + 10 * tol, far[1]],  # beyond it
            [GRID.origin[0], GRID.origin[1] - 10 * tol],
            [np.nan, 3.0],
            [-1.0, 3.0],
        ]
    )
    expected = [True, True, True, False, False, False, True]
    assert GRID.contains(pts).tolist() == expected
    assert GRID.contains(pts, tol=1.0).tolist() == [True] * 5 + [False, True]
    with pytest.raises(TransferError, match="tol:"):
        GRID.contains(pts, tol=-1.0)
    with pytest.raises(TransferError, match=r"points:.*\(n, 2\)"):
        GRID.contains(np.zeros(3))


# --- barycentric_matrix -----------------------------------------------------------------------


def test_rows_are_convex_weights():
    pts = random_points(GRID, 2000, seed=0)
    w = barycentric_matrix(pts, GRID)
    assert isinstance(w, sp.csr_matrix)
    assert w.shape == (2000, GRID.size)
    np.testing.assert_allclose(np.asarray(w.sum(axis=1)).ravel(), 1.0, atol=1e-14)
    assert w.data.min() >= 0.0 and w.data.max() <= 1.0
    assert w.getnnz(axis=1).max() <= 3
    assert not np.any(w.data == 0.0)  # explicit zeros dropped


def test_reproduces_linear_fields_exactly():
    pts = random_points(GRID, 3000, seed=1)
    w = barycentric_matrix(pts, GRID)
    rng = np.random.default_rng(2)
    for a, b, c in rng.normal(size=(5, 3)) * 10:
        field = linear(GRID.node_uv(), a, b, c)  # (M, N)
        np.testing.assert_allclose(w @ field.ravel(), linear(pts, a, b, c), rtol=0, atol=1e-12)


def test_vector_fields_with_k_components():
    pts = random_points(GRID, 500, seed=3)
    w = barycentric_matrix(pts, GRID)
    rng = np.random.default_rng(4)
    coef = rng.normal(size=(3, 3))  # component k: coef[k, 0] + coef[k, 1] u + coef[k, 2] v
    uv = GRID.node_uv()
    field = np.stack([linear(uv, *coef[k]) for k in range(3)], axis=-1)  # (M, N, 3)
    out = w @ field.reshape(GRID.size, 3)
    assert out.shape == (500, 3)
    expected = np.stack([linear(pts, *coef[k]) for k in range(3)], axis=-1)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_points_at_nodes_give_identity_rows(seed):
    rng = np.random.default_rng(seed)
    grid = Grid(
        origin=rng.normal(size=2) * 100, h=0.01 + rng.random(), shape=tuple(rng.integers(2, 30, 2))
    )
    w = barycentric_matrix(grid.node_uv().reshape(-1, 2), grid)
    assert w.nnz == grid.size
    assert abs(w - sp.identity(grid.size, format="csr")).max() == 0.0


def test_far_edge_and_corner():
    far = GRID.far_corner
    rng = np.random.default_rng(5)
    v = GRID.origin[1] + rng.random(20) * (far[1] - GRID.origin[1])
    u = GRID.origin[0] + rng.random(20) * (far[0] - GRID.origin[0])
    pts = np.concatenate(
        [
            np.column_stack([np.full(20, far[0]), v]),  # last row of nodes (i = M-1)
            np.column_stack([u, np.full(20, far[1])]),  # last column (j = N-1)
            [far, [far[0] + 0.5 * GRID.tol, far[1] + 0.5 * GRID.tol]],  # corner, and just past
        ]
    )
    w = barycentric_matrix(pts, GRID)
    values = w @ linear(GRID.node_uv(), 1, 2, -3).ravel()
    np.testing.assert_allclose(values[:41], linear(pts[:41], 1, 2, -3), rtol=0, atol=1e-12)
    # The point within tolerance past the corner is clamped onto it.
    assert values[41] == values[40]
    last = GRID.size - 1
    for row in (40, 41):  # the far corner (and a point within tolerance of it) is node M*N-1
        assert w.indices[w.indptr[row]:w.indptr[row + 1]].tolist() == [last]
        assert w.data[w.indptr[row]:w.indptr[row + 1]].tolist() == [1.0]
    # Only nodes of the last row touched by the first 20 points.
    m, n = GRID.shape
    assert set(w[:20].indices // n) == {m - 1}
    assert set(w[20:40].indices % n) == {n - 1}


def test_cell_split_along_i_j_to_i1_j1_diagonal():
    m, n = GRID.shape
    i, j = 2, 5
    node = GRID.origin + GRID.h * np.array([i, j])
    below = node + GRID.h * np.array([0.75, 0.25])  # fi > fj: nodes (i,j), (i+1,j), (i+1,j+1)
    above = node + GRID.h * np.array([0.25, 0.75])  # fj > fi: nodes (i,j), (i,j+1), (i+1,j+1)
    w = barycentric_matrix(np.array([below, above]), GRID).toarray()
    n00, n10, n01, n11 = i * n + j, (i + 1) * n + j, i * n + j + 1, (i + 1) * n + j + 1
    np.testing.assert_allclose(w[0, [n00, n10, n11]], [0.25, 0.5, 0.25], atol=1e-13)
    np.testing.assert_allclose(w[1, [n00, n01, n11]], [0.25, 0.5, 0.25], atol=1e-13)
    assert w[0, n01] == 0.0 and w[1, n10] == 0.0


def test_outside_points_raise_with_count_and_first_index():
    pts = random_points(GRID, 10, seed=6)
    pts[[3, 7, 8]] = [[-5.0, 3.0], [0.0, 100.0], [GRID.far_corner[0] + 1e-6, 3.0]]
    with pytest.raises(TransferError) as info:
        barycentric_matrix(pts, GRID)
    msg = str(info.value)
    assert "points:" in msg and "outside" in msg
    assert "3 of 10" in msg and "index 3" in msg and "(-5, 3)" in msg


def test_just_beyond_tolerance_raises():
    pt = [[GRID.far_corner[0] + 10 * GRID.tol, GRID.origin[1]]]
    with pytest.raises(TransferError, match="1 of 1"):
        barycentric_matrix(pt, GRID)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_point_raises(bad):
    pts = random_points(GRID, 5, seed=7)
    pts[2, 1] = bad
    with pytest.raises(TransferError, match=r"points:.*finite.*1 of 5.*index 2"):
        barycentric_matrix(pts, GRID)


def test_bad_arguments():
    with pytest.raises(TransferError, match=r"points:.*\(n, 2\).*\(4, 3\)"):
        barycentric_matrix(np.zeros((4, 3)), GRID)
    with pytest.raises(TransferError, match="grid:.*Grid"):
        barycentric_matrix(np.zeros((1, 2)), (0, 0, 1, 3, 3))
    w = barycentric_matrix(np.zeros((0, 2)), GRID)
    assert w.shape == (0, GRID.size) and w.nnz == 0


def test_import_loads_only_numpy_and_scipy():
    code = (
        "import sys, transfer\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "{'proxygrid', 'solver', 'pyvista', 'vtk', 'vtkmodules', 'trimesh', 'matplotlib'}]\n"
        "print(','.join(bad))\n"
    )
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == ""
