"""The sparse map from a regular grid's nodes to scattered (u, v) points inside it.

Each grid cell [i, i+1] x [j, j+1] is split into two triangles along its diagonal from node (i, j)
to node (i+1, j+1): the lower one (i, j), (i+1, j), (i+1, j+1) holds the points with fi >= fj and
the upper one (i, j), (i, j+1), (i+1, j+1) those with fj > fi, where (fi, fj) in [0, 1]^2 is the
point's offset in the cell in units of h. A point takes the linear (barycentric) mix of its
triangle's three nodes, so W reproduces any field a + b*u + c*v exactly.
"""

import numpy as np
import scipy.sparse as sp

from ._errors import TransferError
from ._tolerances import NODE_SNAP_RTOL
from ._validate import as_uv, describe_flagged
from .grid import Grid


def barycentric_matrix(points, grid: Grid) -> sp.csr_matrix:
    """Build W, the barycentric interpolation from grid nodes to points: values = W @ field.

    Parameters
    ----------
    points : (n, 2) float
        (u, v) points, each inside the grid's closed rectangle (up to `Grid.tol`; points that
        far outside are clamped onto it).
    grid : Grid
        The grid whose nodes are the columns.

    Returns
    -------
    (n, M*N) scipy.sparse.csr_matrix
        Row p holds the barycentric weights of point p in its cell triangle (each in [0, 1],
        summing to 1) on the columns i*N + j of the triangle's nodes. Explicit zeros are dropped,
        so a row has 1 to 3 entries; a point on a node has weight 1 on that node. For a grid
        field F of shape (M, N) or (M, N, k), ``W @ F.reshape(M*N, -1)`` is its value at the
        points.

    Raises
    ------
    TransferError
        If grid is not a Grid, points is not (n, 2), a point is not finite, or a point lies
        outside the grid (the message gives how many, and the first one's index and (u, v)).
    """
    if not isinstance(grid, Grid):
        raise TransferError(f"grid: expected a transfer.Grid, got {type(grid).__name__}")
    pts = as_uv(points, "points")
    m, n = grid.shape
    outside = ~grid.contains(pts)
    if outside.any():
        lo, hi = grid.origin, grid.far_corner
        raise TransferError(
            f"points: expected points inside the grid [{lo[0]:.9g}, {hi[0]:.9g}] x "
            f"[{lo[1]:.9g}, {hi[1]:.9g}] (tolerance {grid.tol:.3g}), got points outside: "
            f"{describe_flagged(outside, pts)}"
        )

    # Cell coordinates, snapped onto node lines within a few ulps so nodes map exactly.
    snap = NODE_SNAP_RTOL * grid.scale / grid.h
    s = _snap((pts[:, 0] - grid.origin[0]) / grid.h, snap)
    t = _snap((pts[:, 1] - grid.origin[1]) / grid.h, snap)
    # The last row/column of nodes belongs to the last cell; points within tol of the
    # rectangle are clamped onto it by clipping the in-cell offsets.
    i = np.clip(np.floor(s), 0, m - 2).astype(np.int64)
    j = np.clip(np.floor(t), 0, n - 2).astype(np.int64)
    fi = np.clip(s - i, 0.0, 1.0)
    fj = np.clip(t - j, 0.0, 1.0)

    n00 = i * n + j
    n_mid = np.where(fi >= fj, n00 + n, n00 + 1)  # (i+1, j) below the diagonal, (i, j+1) above
    n11 = n00 + n + 1
    indices = np.stack([n00, n_mid, n11], axis=1)  # ascending in every row
    data = np.stack([1.0 - np.maximum(fi, fj), np.abs(fi - fj), np.minimum(fi, fj)], axis=1)

    count = pts.shape[0]
    indptr = np.arange(0, 3 * count + 1, 3, dtype=np.int64)
    w = sp.csr_matrix((data.ravel(), indices.ravel(), indptr), shape=(count, grid.size))
    w.has_sorted_indices = True
    w.eliminate_zeros()
    return w


def _snap(s: np.ndarray, tol: float) -> np.ndarray:
    """Round the entries of `s` that lie within `tol` of an integer to that integer."""
    r = np.rint(s)
    return np.where(np.abs(s - r) <= tol, r, s)
