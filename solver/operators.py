"""The finite-difference operator K of ``b q_uuuu + c q_uuvv + d q_vvvv`` on a masked regular grid.

The operator is built from 1-D sparse pieces combined by Kronecker products on the full M x N grid
(the five-point fourth difference and the three-point second difference, each assembled directly),
restricted to the active nodes, then corrected where a two-step reach crosses a fixed neighbour:
there the stencil reads the ghost ``q[p] - 2 h s n`` mirrored through that neighbour, which adds the
reach's coefficient to the diagonal and ``2 coef s n / h^3`` to the right-hand side.

With a surface metric (``solver.metric``) the full-grid operator is the surface's,
``K = b A_u A_u + (c/2) (A_u A_v + A_v A_u) + d A_v A_v`` with ``A_u = diag(1/sqrt g) (d_u sqrt g g^11
d_u)`` the conservative three-point rule (``sqrt g g^11`` sampled at the half-steps (i+1/2, j)) and A_v
likewise; it is the composition of the two second differences (there is no five-point piece to
assemble directly once the coefficients vary) and reads the same 13 points. With the cross term
``sqrt g g^12`` (``solver.metric``) the stencil grows to 5 x 5, and its farther reaches mirror across a
fixed line (`_cross_ghosts`), or, at a curved edge, read ghosts from the clamp on the line to them
(``solver.curved_edge.cross_edge_correction``). The
clamping is the same rule with each row's own weights: a row reading a ghost two steps across a fixed
neighbour adds its entry there (b/h^4 or d/h^4 on the flat grid) to its diagonal, and the slope term
is that entry times ``2 h s n``. Without a metric (or with g = I) K is the flat one bit for bit.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from .coefficients import Coefficients
from .curved_edge import CROSS_REACHES, check_edge, cross_edge_correction, edge_correction
from .metric import Metric, Reach, check_metric, padded_index, padded_operator

#: The four sides in the order of the slopes (su0, su1, sv0, sv1): (axis, step).
SIDES = ((0, -1), (0, +1), (1, -1), (1, +1))


class Operator(NamedTuple):
    """The assembled operator on the active nodes.

    Attributes
    ----------
    K : (n, n) csr_matrix
        The stiffness operator over h^4, ghosts folded in: ``K q = f + g``.
    index : (n,) int
        Flat (C order, i * N + j) grid index of each unknown.
    ghosts : (n, 4) bool
        Whether the node's neighbour toward -u, +u, -v, +v is fixed (a ghost is read there).
    shape : (M, N)
    mask : (M, N) bool
    ghost_weights : (n, 4) float or None
        With a metric, the weight (times h^4) with which each row reads the ghost across each side
        toward -u, +u, -v, +v: its entry two steps on (b or d on the flat grid). None on the flat grid.
    """

    K: sp.csr_matrix
    index: np.ndarray
    ghosts: np.ndarray
    shape: tuple[int, int]
    mask: np.ndarray
    ghost_weights: np.ndarray | None = None


def fourth_difference(n: int) -> sp.csr_matrix:
    """The 1-D five-point fourth difference [1, -4, 6, -4, 1] on n nodes (no boundary rule)."""
    return sp.diags([1.0, -4.0, 6.0, -4.0, 1.0], [-2, -1, 0, 1, 2], shape=(n, n), format="csr")


def second_difference(n: int) -> sp.csr_matrix:
    """The 1-D three-point second difference [1, -2, 1] on n nodes (no boundary rule)."""
    return sp.diags([1.0, -2.0, 1.0], [-1, 0, 1], shape=(n, n), format="csr")


def full_grid_operator(
    shape: tuple[int, int], h: float, coefficients: Coefficients, *, metric: Metric | None = None
) -> sp.csr_matrix:
    """``(b D4u + c D2u D2v + d D4v) / h^4`` on every node of the M x N grid, C order.

    With a ``metric``, ``(b A_u A_u + (c/2) (A_u A_v + A_v A_u) + d A_v A_v) / h^4`` (``solver.metric``);
    the rows of the outer ring (never active) read the metric extrapolated beyond the grid.
    """
    if metric is not None:
        m, n = shape
        metric = check_metric(metric, (m, n))
        inner = padded_index(n, *np.divmod(np.arange(m * n), n))
        return (padded_operator(metric, coefficients) / h**4).tocsr()[inner][:, inner]
    m, n = shape
    im, in_ = sp.identity(m, format="csr"), sp.identity(n, format="csr")
    k = (
        coefficients.b * sp.kron(fourth_difference(m), in_)
        + coefficients.c * sp.kron(second_difference(m), second_difference(n))
        + coefficients.d * sp.kron(im, fourth_difference(n))
    )
    return (k / h**4).tocsr()


def assemble(
    shape: tuple[int, int],
    h: float,
    coefficients: Coefficients,
    mask: np.ndarray,
    *,
    edge: np.ndarray | None = None,
    metric: Metric | None = None,
) -> Operator:
    """Assemble K on the active nodes of ``mask`` with the clamping and ghost rule of DESIGN.md.

    Parameters
    ----------
    shape : (M, N)
    h : float
        Grid spacing.
    coefficients : Coefficients
    mask : (M, N) bool
        Active nodes; the outer ring must be inactive (checked by the caller).
    edge : (M, N, 8) or (M, N, 16) float, optional
        Where a curved clamped edge crosses the stencil rays (see ``solver.curved_edge``; the knight
        rays too, read by a metric's cross term): theta in (0, 1] wherever a ray's first node is
        fixed. None (or theta = 1 everywhere) is the plain rule.
    metric : Metric, optional
        The surface's metric on the grid (``solver.metric``): K is then the surface operator, the
        ghosts read with each row's own weights. None (or ``Metric.identity``) is the flat stencil.

    Returns
    -------
    Operator

    Raises
    ------
    SolverError
        When ``edge`` has the wrong shape or a theta outside (0, 1] where it is read, or ``metric``
        a field of the wrong shape or a value that is not finite and > 0.
    """
    edge = check_edge(edge, mask)
    metric = check_metric(metric, tuple(shape))
    m, n = shape
    index = np.flatnonzero(mask.ravel())
    count = index.size
    local = np.full(m * n, -1, dtype=np.int64)
    local[index] = np.arange(count)
    ii, jj = np.divmod(index, n)
    reach = Reach((m, n), coefficients, metric)
    if reach.matrix is None:
        k = full_grid_operator(shape, h, coefficients)[index][:, index]
    else:
        padded = padded_index(n, ii, jj)
        k = (reach.matrix / h**4).tocsr()[padded][:, padded]

    ghosts, weights, mirror = _mirror_ghosts(mask, ii, jj, local, reach, h)
    k = (k + mirror).tocsr()
    if metric is not None and metric.a_uv is not None:
        skip, cross = ({}, None) if edge is None else cross_edge_correction((m, n), h, mask, edge, reach)
        k = (k + _cross_ghosts(mask, ii, jj, local, reach, h, skip)).tocsr()
        if cross is not None:
            k = (k + cross).tocsr()
    if edge is not None:
        curved = edge_correction((m, n), h, coefficients, mask, edge, reach=reach)
        if curved is not None:
            k = (k + curved).tocsr()
    k.eliminate_zeros()
    k.sort_indices()
    return Operator(
        K=k, index=index, ghosts=ghosts, shape=(m, n), mask=mask, ghost_weights=None if metric is None else weights
    )


def _mirror_ghosts(
    mask: np.ndarray, ii: np.ndarray, jj: np.ndarray, local: np.ndarray, reach: Reach, h: float
) -> tuple[np.ndarray, np.ndarray, sp.csr_matrix]:
    """The plain ghost rule: which sides are fixed, the rows' ghost weights (times h^4), and what the
    mirror ghosts add to the restricted operator (to the diagonal, and minus the two-step entries)."""
    m, n = mask.shape
    count = ii.size
    ghosts = np.zeros((count, 4), dtype=bool)
    weights = np.zeros((count, 4))
    diag = np.zeros(count)
    rows, cols, vals = [], [], []
    for side, (axis, step) in enumerate(SIDES):
        di, dj = (step, 0) if axis == 0 else (0, step)
        # the row's two-step reach across the side: b/h^4 or d/h^4 on the flat grid
        weights[:, side] = reach.weight(ii, jj, 2 * di, 2 * dj)
        coef = weights[:, side] / h**4
        fixed = ~mask[ii + di, jj + dj]
        ghosts[:, side] = fixed
        diag[fixed] += coef[fixed]
        # a two-step reach across a fixed neighbour onto an active node reads the ghost instead
        i2, j2 = ii + 2 * di, jj + 2 * dj
        inside = fixed & (i2 >= 0) & (i2 < m) & (j2 >= 0) & (j2 < n)
        far = np.where(inside, np.clip(i2, 0, m - 1) * n + np.clip(j2, 0, n - 1), 0)
        far_local = np.where(inside, local[far], -1)
        hit = far_local >= 0
        rows.append(np.flatnonzero(hit))
        cols.append(far_local[hit])
        vals.append(-coef[hit])
    correction = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(count, count)
    )
    return ghosts, weights, (sp.diags(diag) + correction).tocsr()


def _cross_ghosts(
    mask: np.ndarray, ii: np.ndarray, jj: np.ndarray, local: np.ndarray, reach: Reach, h: float,
    skip: dict | None = None,
) -> sp.csr_matrix:
    """The mirror ghosts of the cross term's farther reaches (2 steps along one axis, 1 or 2 along the
    other): a reach of two steps along u onto a fixed node, across a fixed node, reads the node
    mirrored through that line, (i, j + dj) (and along v likewise), as the plain rule mirrors the
    axis reaches; otherwise a fixed node reads 0. Rows in ``skip[(di, dj)]`` (a curved edge's
    ghosts instead, `solver.curved_edge.cross_edge_correction`) are left out."""
    m, n = mask.shape
    rows, cols, vals = [], [], []
    for di, dj in CROSS_REACHES:
        wt = reach.weight(ii, jj, di, dj) / h**4
        i2, j2 = ii + di, jj + dj
        ok = (i2 >= 0) & (i2 < m) & (j2 >= 0) & (j2 < n)
        fixed = ~ok | ~mask[np.clip(i2, 0, m - 1), np.clip(j2, 0, n - 1)]  # beyond the grid: fixed
        if skip and (di, dj) in skip:
            fixed = fixed & ~skip[(di, dj)]
        su, sv = int(np.sign(di)), int(np.sign(dj))
        across_u = fixed & (abs(di) == 2) & ~mask[ii + su, np.clip(jj + dj, 0, n - 1)]
        across_v = fixed & ~across_u & (abs(dj) == 2) & ~mask[np.clip(ii + di, 0, m - 1), jj + sv]
        for sel, (mi, mj) in ((across_u, (ii, jj + dj)), (across_v, (ii + di, jj))):
            mi, mj = np.clip(mi, 0, m - 1), np.clip(mj, 0, n - 1)
            target = np.where(sel, local[mi * n + mj], -1)
            hit = target >= 0
            rows.append(np.flatnonzero(hit))
            cols.append(target[hit])
            vals.append(wt[hit])
    count = ii.size
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(count, count)).tocsr()


def slope_load(
    operator: Operator,
    h: float,
    coefficients: Coefficients,
    slopes: np.ndarray,
    normal: np.ndarray | None,
    k: int,
) -> np.ndarray:
    """The right-hand side g (n, k) that the ghosts' slope terms add: ``K q = f + g``.

    For a fixed neighbour toward side s the ghost is ``q[p] - 2 h s n``, so the node's row gains
    ``2 coef s n / h^3`` on the right, with coef = b on the u sides and d on the v sides; with a metric,
    coef is the row's own ghost weight (``operator.ghost_weights``). The slope is per unit
    of grid length (d q / d u across the u sides), as the ghost is.
    """
    g = np.zeros((operator.index.size, k))
    if normal is None or not np.any(slopes):
        return g
    if operator.ghost_weights is not None:
        weight = (operator.ghosts * (2.0 * operator.ghost_weights * slopes / h**3)).sum(axis=1)
        return weight[:, None] * normal[None, :]
    coef = np.array([coefficients.b, coefficients.b, coefficients.d, coefficients.d])
    weight = operator.ghosts.astype(float) @ (2.0 * coef * slopes / h**3)
    return weight[:, None] * normal[None, :]
