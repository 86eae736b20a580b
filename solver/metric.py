"""The surface's metric on the grid, and the operator that measures lengths on the surface with it.

On a curved piece (u, v) is a flattening; the first fundamental form g of the surface in (u, v) (from
the map's Jacobian J, g = J^T J) makes the grid operator the surface's. The surface Laplacian
(Laplace-Beltrami) is ``Delta_s w = (1/sqrt g) d_i (sqrt g g^ij d_j w)``; its diagonal part splits
into a u and a v operator,

    A_u w = (1/sqrt g) d_u (sqrt g g^11 d_u w),    A_v w = (1/sqrt g) d_v (sqrt g g^22 d_v w),

discretized by the conservative three-point rule with the coefficient at the half-steps:

    (A_u w)[i, j] = inv_area[i, j] (a_u[i+1/2, j] (w[i+1, j] - w[i, j]) - a_u[i-1/2, j] (w[i, j] - w[i-1, j])) / h^2

and A_v likewise, with ``inv_area = 1/sqrt g`` at the nodes, ``a_u = sqrt g g^11`` at (i+1/2, j) and
``a_v = sqrt g g^22`` at (i, j+1/2). The plate operator is

    K = b A_u A_u + (c/2) (A_u A_v + A_v A_u) + d A_v A_v,

so that for b = d = D, c = 2 D it is ``D (A_u + A_v)^2 = D Delta_s^2`` (the surface bilaplacian), and
for anisotropic b, c, d the u and v directions are the grid's with lengths measured on the surface.
With g the identity, A_u and A_v are the second differences and K is the flat 13-point stencil.

The cross term ``X w = (1/sqrt g) (d_u (a_uv d_v w) + d_v (a_uv d_u w))``, ``a_uv = sqrt g g^12`` at
the nodes (``Metric.a_uv``, optional: None is a diagonal g), is taken by central differences (it reads
the four diagonals) and shared half and half: ``S_u = A_u + X/2``, ``S_v = A_v + X/2`` replace A_u and
A_v below, so b = d = D, c = 2 D is still ``D Delta_s^2``. Its products read up to two steps along both
axes (a 5 x 5 stencil); a reach of two steps along one axis onto a fixed node across a fixed line
mirrors through it, as the axis reaches do. At a curved edge the farther reaches read ghosts along
the line to the node from the clamp on it (``solver.curved_edge.cross_edge_correction``): the far
diagonals from the diagonal rays' thetas, the knight reaches from a 16-ray edge's knight thetas, so the
clamping stays second order with a real shear. (An 8-ray edge has no knight thetas: those reaches keep
the mirror rule, first order.)

``diag(sqrt g) K`` is symmetric with the plain clamping rule (K itself is not); the sparse LU solves K
as it is. The load, the density and the damping are per unit surface area (the PDE holds pointwise),
so mass and damping stay the identity shift of the flat grid.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

from . import _validate as check
from ._errors import SolverError


class Metric(NamedTuple):
    """The diagonal part of the surface's metric, sampled where the stencil needs it.

    Attributes
    ----------
    inv_area : (M, N) float
        ``1 / sqrt(det g)`` at the nodes.
    a_u : (M-1, N) float
        ``sqrt(det g) g^11`` at the half-steps (i+1/2, j) along u.
    a_v : (M, N-1) float
        ``sqrt(det g) g^22`` at the half-steps (i, j+1/2) along v.
    a_uv : (M, N) float or None
        ``sqrt(det g) g^12`` at the nodes: the cross term of a map with shear (None: 0, a diagonal g).

    All but ``a_uv`` are finite and > 0 everywhere, fixed nodes included (off the surface the caller
    extrapolates); ``a_uv`` is finite.
    """

    inv_area: np.ndarray
    a_u: np.ndarray
    a_v: np.ndarray
    a_uv: np.ndarray | None = None

    @classmethod
    def identity(cls, shape: Any) -> Metric:
        """The flat metric g = I on an (M, N) grid: the operator is then today's stencil exactly."""
        m, n = check.grid_shape(shape)
        return cls(np.ones((m, n)), np.ones((m - 1, n)), np.ones((m, n - 1)))

    @classmethod
    def constant(cls, shape: Any, scale: float) -> Metric:
        """The metric ``scale^2 I`` of a uniformly scaled map (lengths on the surface are scale times h)."""
        m, n = check.grid_shape(shape)
        s = check.positive("scale", scale)
        return cls(np.full((m, n), 1.0 / s**2), np.ones((m - 1, n)), np.ones((m, n - 1)))


def metric_from_nodes(g11: Any, g22: Any, det: Any = None, g12: Any = None) -> Metric:
    """The ``Metric`` from the first fundamental form at the nodes, averaged to the half-steps.

    Parameters
    ----------
    g11, g22 : (M, N) float
        ``J_u . J_u`` and ``J_v . J_v`` at every node (fixed nodes too: extrapolate off the surface).
    det : (M, N) float, optional
        ``det g = g11 g22 - g12^2`` (default ``g11 g22``, a diagonal g). Given, the operator keeps the
        exact area element and the exact diagonal of the inverse metric.
    g12 : (M, N) float, optional
        ``J_u . J_v``: with it the cross term ``sqrt g g^12 = -g12 / sqrt(det)`` is kept too (and
        ``det`` defaults to ``g11 g22 - g12^2``); without it the cross term is dropped.

    Returns
    -------
    Metric
        ``inv_area = 1/sqrt(det)``; ``a_u``, ``a_v`` the arithmetic means over the two nodes of each
        half-step of ``g22 / sqrt(det)`` and ``g11 / sqrt(det)`` (= ``sqrt g g^11``, ``sqrt g g^22``).

    Raises
    ------
    SolverError
        When a field has the wrong shape or a value that is not finite and > 0.
    """
    e = _node_field("g11", g11, None)
    shape = e.shape
    check.grid_shape(shape)
    g = _node_field("g22", g22, shape)
    cross = None if g12 is None else _node_field("g12", g12, shape, positive=False)
    if det is not None:
        dg = _node_field("det", det, shape)
    else:
        dg = e * g if cross is None else _node_field("det", e * g - cross * cross, shape)
    root = np.sqrt(dg)
    au, av = g / root, e / root
    return Metric(inv_area=1.0 / root, a_u=0.5 * (au[:-1] + au[1:]), a_v=0.5 * (av[:, :-1] + av[:, 1:]),
                  a_uv=None if cross is None else -cross / root)


def _node_field(name: str, value: Any, shape: tuple[int, int] | None, *, positive: bool = True) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SolverError(f"{name}: expected an (M, N) array of numbers") from None
    if a.ndim != 2 or (shape is not None and a.shape != shape):
        want = "(M, N)" if shape is None else str(shape)
        raise SolverError(f"{name}: expected shape {want}, got {a.shape}")
    _finite_positive(name, a, positive)
    return a


def _finite_positive(name: str, a: np.ndarray, positive: bool = True) -> None:
    bad = ~(np.isfinite(a) & (a > 0)) if positive else ~np.isfinite(a)
    if bad.any():
        first = tuple(int(x) for x in np.argwhere(bad)[0])
        rule = "finite and > 0" if positive else "finite"
        raise SolverError(
            f"{name}: must be {rule} everywhere (shape {a.shape}), {int(bad.sum())} value(s) are not; "
            f"first {name}[{', '.join(map(str, first))}] = {float(a[first])!r}"
        )


def check_metric(metric: Any, shape: tuple[int, int]) -> Metric | None:
    """The metric as float arrays, checked against the (M, N) grid: shapes, finite and > 0."""
    if metric is None:
        return None
    if not isinstance(metric, Metric):
        raise SolverError(f"metric: expected solver.Metric (or None), got {type(metric).__name__}")
    m, n = shape
    want = {"inv_area": (m, n), "a_u": (m - 1, n), "a_v": (m, n - 1)}
    out = {}
    for name, expected in want.items():
        try:
            a = np.asarray(getattr(metric, name), dtype=float)
        except (TypeError, ValueError):
            raise SolverError(f"metric.{name}: expected an array of numbers of shape {expected}") from None
        if a.shape != expected:
            raise SolverError(f"metric.{name}: expected shape {expected} on the {m} x {n} grid, got {a.shape}")
        _finite_positive(f"metric.{name}", a)
        out[name] = a
    if metric.a_uv is not None:
        try:
            cross = np.asarray(metric.a_uv, dtype=float)
        except (TypeError, ValueError):
            raise SolverError(f"metric.a_uv: expected an array of numbers of shape {(m, n)}") from None
        if cross.shape != (m, n):
            raise SolverError(f"metric.a_uv: expected shape {(m, n)} on the {m} x {n} grid, got {cross.shape}")
        _finite_positive("metric.a_uv", cross, positive=False)
        out["a_uv"] = cross
    return Metric(**out)


# ------------------------------------------------------------------ the operator
def _extend(a: np.ndarray, axis: int) -> np.ndarray:
    """a with one more half-step beyond each end along axis, extrapolated log-linearly (stays > 0)."""
    a = np.moveaxis(a, axis, 0)
    first, last = a[0] * (a[0] / a[1]), a[-1] * (a[-1] / a[-2])
    return np.moveaxis(np.concatenate([first[None], a, last[None]]), 0, axis)


def _forward(n: int) -> sp.csr_matrix:
    """The (n-1) x n forward difference w[i+1] - w[i]."""
    return sp.diags([-1.0, 1.0], [0, 1], shape=(n - 1, n), format="csr")


def padded_operator(metric: Metric, coefficients) -> sp.csr_matrix:
    """h^4 K_full on the grid padded by one node all round ((M+2) x (N+2), C order), no boundary rule.

    The pad makes every reach of an active node's row exist (two steps across a fixed node of the outer
    ring): ``a_u`` and ``a_v`` are extrapolated one half-step beyond the grid log-linearly along their
    own direction; the rest of the pad (read only by rows that are never active) is a copy of the edge.
    """
    inv = np.pad(metric.inv_area, 1, mode="edge")
    au = np.pad(_extend(metric.a_u, 0), ((0, 0), (1, 1)), mode="edge")
    av = np.pad(_extend(metric.a_v, 1), ((1, 1), (0, 0)), mode="edge")
    m, n = inv.shape
    du = sp.kron(_forward(m), sp.identity(n, format="csr"), format="csr")
    dv = sp.kron(sp.identity(m, format="csr"), _forward(n), format="csr")
    scale = sp.diags(inv.ravel())
    a_u = (scale @ -(du.T @ sp.diags(au.ravel()) @ du)).tocsr()
    a_v = (scale @ -(dv.T @ sp.diags(av.ravel()) @ dv)).tocsr()
    if metric.a_uv is not None:
        # the cross term X w = (1/sqrt g) (d_u (a_uv d_v w) + d_v (a_uv d_u w)), central differences
        # (it reads the four diagonals), shared half and half by the u and v operators
        cu = sp.kron(_central(m), sp.identity(n, format="csr"), format="csr")
        cv = sp.kron(sp.identity(m, format="csr"), _central(n), format="csr")
        auv = sp.diags(np.pad(metric.a_uv, 1, mode="edge").ravel())
        half = (0.5 * (scale @ (cu @ auv @ cv + cv @ auv @ cu))).tocsr()
        a_u, a_v = (a_u + half).tocsr(), (a_v + half).tocsr()
    b, c, d = coefficients.b, coefficients.c, coefficients.d
    # the same order of terms as the flat operator (b, c, d), so that g = I gives its bits
    k = b * (a_u @ a_u) + (c / 2) * (a_u @ a_v + a_v @ a_u) + d * (a_v @ a_v)
    return k.tocsr()


def _central(n: int) -> sp.csr_matrix:
    """The n x n central difference (w[i+1] - w[i-1]) / 2 (zero rows at the ends: never read)."""
    return sp.diags([-0.5, 0.5], [-1, 1], shape=(n, n), format="csr")


def padded_index(n: int, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
    """Flat (C order) index on the padded (M+2) x (N+2) grid of the nodes (i, j) of the M x N grid."""
    return (ii + 1) * (n + 2) + (jj + 1)


class Reach:
    """The weights (times h^4) with which a row of the operator reads a node at a given offset.

    Without a metric they are the constants of the 13-point stencil; with one, the entries of the
    full-grid operator's rows (padded, so that reaches across the outer ring exist).
    """

    def __init__(self, shape: tuple[int, int], coefficients, metric: Metric | None = None) -> None:
        b, c, d = coefficients.b, coefficients.c, coefficients.d
        self.n = shape[1]
        self.flat = {
            (-1, 0): -4 * b - 2 * c, (1, 0): -4 * b - 2 * c, (0, -1): -4 * d - 2 * c, (0, 1): -4 * d - 2 * c,
            (-2, 0): b, (2, 0): b, (0, -2): d, (0, 2): d,
            (-1, -1): c, (-1, 1): c, (1, -1): c, (1, 1): c,
        }
        self.matrix = None if metric is None else padded_operator(metric, coefficients)

    def weight(self, ii: np.ndarray, jj: np.ndarray, di: int, dj: int) -> np.ndarray:
        """(len(ii),) the weights of rows (ii, jj) at the nodes (ii + di, jj + dj), times h^4."""
        if self.matrix is None:
            return np.full(np.shape(ii), self.flat.get((di, dj), 0.0))
        rows = padded_index(self.n, ii, jj)
        cols = padded_index(self.n, ii + di, jj + dj)
        return np.asarray(self.matrix[rows, cols], dtype=float).reshape(-1)
