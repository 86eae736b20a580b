"""A clamped edge that crosses the grid between nodes: where it is, and the ghosts that clamp it there.

The edge is described per node and per stencil arm: ``edge[i, j, r]`` (r < 8; 8 to 15 below) is the
fraction theta in (0, 1] of the arm's step from the active node (i, j) to where the edge crosses
ray r, for every ray whose first node is fixed (NaN or anything elsewhere: not read). The eight rays, in this order, are
``RAYS``: -u, +u, -v, +v (one grid step h) and the diagonals -u-v, -u+v, +u-v, +u+v (one diagonal step
h sqrt 2; theta is a fraction of that step). theta = 1 puts the edge on the fixed neighbour: the plain
rule of DESIGN.md.

Every value the 13-point stencil reads beyond the edge is a ghost extrapolated along the ray that
reaches it, from the clamping at the true edge (q = 0 and zero slope along the ray at x = theta, x in
units of the ray's step from the node A) and one active node on the ray:

- one step on (x = 1; the four-point arms and the mixed term's corners): the *back* quadratic through
  the node behind A, ``q(x) = q_B (x - theta)^2 / (1 + theta)^2``; its weight, off the diagonal, is
  below 1 whatever theta, so these reaches (the mixed term's among them) leave the diagonal alone.
  Where the node behind is fixed (the region is under two steps thick along the ray), the *front*
  quadratic through A, ``q(x) = q_A (x - theta)^2 / theta^2``, with theta at least THETA_FRONT.
- two steps on (x = 2, the axis rays only): through A. At theta = 1 the front quadratic, ``q_A (2 -
  theta)^2 / theta^2`` (the mirror q_A); for theta <= 1 - CUBIC_RAMP the front cubic through A and B,
  ``(2 - theta)^2 (3 q_A / theta^2 - 2 q_B / (1 + theta)^2)``; linearly blended in between (the
  quadratic alone with no node behind). Its large weight is on q_A times the positive stencil weight b
  or d: it only adds to the diagonal, pinning q_A near 0 when the edge is near A. (The cubic halves the
  error of the quadratic on these plates; one step on it gains little, and is left quadratic.)

All are exact for a quadratic (ghost error O(h^3)), which gives second order overall, as the mirror
ghost does on a straight edge. At theta = 1 the ghosts are 0 one step on and the mirror q_A two steps
on: the plain rule is the case theta = 1, bit for bit (only rows with a theta < 1 are touched), and
the ghosts are continuous in theta.

With a metric's cross term (``solver.metric``: a 5 x 5 stencil) a row also reaches (2, 2) and the
knight nodes (2, 1), (1, 2) (``CROSS_REACHES``); onto a fixed node beyond the edge those read a ghost
along the line to it, from the clamp on that line (``cross_edge_correction``): the far diagonal from
the diagonal ray's theta, the knights from ``edge[..., 8:]`` of a 16-ray edge (``EDGE_RAYS``: theta a
fraction of the knight step), by the back quadratic through the node behind on the line (the knights'
weights take either sign, so they stay off the diagonal). An 8-ray edge leaves the knights to the plain
rule (first order with a real shear).

Ghosts differ from row to row, so K is not symmetric where theta < 1. Its eigenvalues have positive
real parts in every case tested (discs and ellipses with random centres, -2 sqrt(bd) < c <= 30 sqrt(bd));
the sparse LU (with partial pivoting) solves it as it is.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp

from . import _validate as check
from ._errors import SolverError
from .coefficients import Coefficients
from .metric import Reach

#: The eight rays (di, dj) of ``edge[..., r]``: the four axis arms, then the four diagonals.
RAYS = ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))
RAY_NAMES = ("-u", "+u", "-v", "+v", "-u-v", "-u+v", "+u-v", "+u+v")
#: The knight steps of the cross term's reaches, ``edge[..., 8 + k]`` of a 16-ray edge: theta is a
#: fraction of the step from A to A + KNIGHTS[k], given where that node is fixed (or off the grid).
KNIGHTS = ((-2, -1), (-2, 1), (2, -1), (2, 1), (-1, -2), (-1, 2), (1, -2), (1, 2))
#: Every ray of a 16-ray edge: the eight of the 13-point stencil, then the knights.
EDGE_RAYS = RAYS + KNIGHTS
EDGE_RAY_NAMES = RAY_NAMES + tuple(f"({di:+d},{dj:+d})" for di, dj in KNIGHTS)

#: The front ghost one step on (used only with no node behind) takes theta as at least this.
THETA_FRONT = 0.5
#: theta is taken as at least this: the two-step weight on q_A, at most 3 (2 - theta)^2 / theta^2,
#: stays below 1.2e5.
THETA_MIN = 1e-2
#: The two-step ghost is the front quadratic at theta = 1 and the front cubic for theta <= 1 - this.
CUBIC_RAMP = 0.5


class EdgeFractions(NamedTuple):
    """The active nodes of a region and where its edge crosses the stencil rays.

    Attributes
    ----------
    active : (M, N) bool
        Nodes strictly inside the region.
    edge : (M, N, 8) or (M, N, 16) float
        theta along each ray of ``RAYS`` (and of ``KNIGHTS``) where the ray's first node is fixed,
        NaN elsewhere.
    """

    active: np.ndarray
    edge: np.ndarray


def edge_fractions_ellipse(
    shape: tuple[int, int], h: float, center_uv: Any, radii: Any, *, knights: bool = False
) -> EdgeFractions:
    """Active nodes and edge fractions of the axis-aligned ellipse ``((u-cu)/a)^2 + ((v-cv)/b)^2 < 1``.

    Node (i, j) sits at (u, v) = (i h, j h).

    Parameters
    ----------
    shape : (M, N)
    h : float
        Grid spacing.
    center_uv : (2,) float
        The centre (cu, cv).
    radii : float or (2,) float
        The semi-axes (a, b) along u and v (one number: a disc).
    knights : bool
        Also the eight knight rays (``EDGE_RAYS``: an (M, N, 16) edge), which the cross term of a
        metric with shear reads (``solver.metric``).

    Returns
    -------
    EdgeFractions

    Raises
    ------
    SolverError
        When the region reaches the outer ring of the grid or has no node inside.
    """
    m, n = check.grid_shape(shape)
    h = check.positive("h", h)
    center = np.asarray(center_uv, dtype=float).reshape(-1)
    ab = np.broadcast_to(np.asarray(radii, dtype=float), (2,))
    if center.shape != (2,) or not np.isfinite(center).all():
        raise SolverError(f"center_uv={center_uv!r}: expected two finite numbers")
    if not (np.isfinite(ab).all() and (ab > 0).all()):
        raise SolverError(f"radii={radii!r}: expected one or two finite numbers > 0")
    x = (np.arange(m)[:, None] * h - center[0]) / ab[0] + np.zeros((1, n))
    y = (np.arange(n)[None, :] * h - center[1]) / ab[1] + np.zeros((m, 1))
    level = x * x + y * y - 1.0
    active = level < 0
    if not active.any():
        raise SolverError(f"center_uv={tuple(center)}, radii={tuple(ab)}: no grid node lies inside")
    if active[0].any() or active[-1].any() or active[:, 0].any() or active[:, -1].any():
        raise SolverError(
            f"center_uv={tuple(center)}, radii={tuple(ab)}: the region reaches the outer ring of the "
            f"{m} x {n} grid (h={h}); it must lie inside it"
        )
    rays = EDGE_RAYS if knights else RAYS
    edge = np.full((m, n, len(rays)), np.nan)
    ii, jj = np.nonzero(active)
    held = np.pad(active, 2)  # off the grid: fixed
    for r, (di, dj) in enumerate(rays):
        crossing = ~held[ii + 2 + di, jj + 2 + dj]
        p, q = ii[crossing], jj[crossing]
        ex, ey = di * h / ab[0], dj * h / ab[1]
        # (x + t ex)^2 + (y + t ey)^2 = 1 for t in (0, 1]; c < 0 inside, so one positive root
        a2 = ex * ex + ey * ey
        b1 = x[p, q] * ex + y[p, q] * ey
        c0 = level[p, q]
        disc = np.sqrt(b1 * b1 - a2 * c0)
        safe = np.where(b1 >= 0, b1 + disc, 1.0)
        t = np.where(b1 >= 0, -c0 / safe, (disc - b1) / a2)
        edge[p, q, r] = np.clip(t, np.finfo(float).tiny, 1.0)
    return EdgeFractions(active=active, edge=edge)


def edge_fractions_circle(shape: tuple[int, int], h: float, center_uv: Any, radius: float) -> EdgeFractions:
    """Active nodes and edge fractions of the disc ``|(u, v) - center_uv| < radius`` (see the ellipse)."""
    return edge_fractions_ellipse(shape, h, center_uv, (radius, radius))


def check_edge(edge: Any, mask: np.ndarray) -> np.ndarray | None:
    """The (M, N, 8) or (M, N, 16) float edge, checked where it is read (active node, fixed node at
    the ray's first step; off the grid counts as fixed)."""
    if edge is None:
        return None
    m, n = mask.shape
    try:
        e = np.asarray(edge, dtype=float)
    except (TypeError, ValueError):
        raise SolverError("edge: expected an (M, N, 8) or (M, N, 16) array of numbers") from None
    if e.shape not in ((m, n, len(RAYS)), (m, n, len(EDGE_RAYS))):
        raise SolverError(
            f"edge: expected shape {(m, n, len(RAYS))} (theta along the rays {', '.join(RAY_NAMES)}) or "
            f"{(m, n, len(EDGE_RAYS))} (and the knight rays {', '.join(EDGE_RAY_NAMES[8:])}), got {e.shape}"
        )
    ii, jj = np.nonzero(mask)
    held = np.pad(mask, 2)
    for r, (di, dj) in enumerate(EDGE_RAYS[: e.shape[2]]):
        read = ~held[ii + 2 + di, jj + 2 + dj]
        theta = e[ii[read], jj[read], r]
        bad = ~((theta > 0) & (theta <= 1))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            i, j = int(ii[read][k]), int(jj[read][k])
            raise SolverError(
                f"edge[{i}, {j}, {r}]={theta[k]!r}: the node's neighbour toward {EDGE_RAY_NAMES[r]} is fixed, "
                f"so theta must be in (0, 1] ({int(bad.sum())} such value(s))"
            )
    return e


def edge_with_slopes(edge: Any, mask: np.ndarray, slopes: np.ndarray) -> np.ndarray | None:
    """The checked (M, N, 8) edge fractions, refused together with a nonzero slope."""
    if edge is not None and np.any(slopes != 0):
        raise SolverError(
            f"edge given with slopes={tuple(float(x) for x in slopes)}: a curved edge is clamped flat "
            "(zero slope); slopes su0, su1, sv0, sv1 need the plain rule (edge=None)"
        )
    return check_edge(edge, mask)


def edge_correction(
    shape: tuple[int, int],
    h: float,
    coefficients: Coefficients,
    mask: np.ndarray,
    edge: np.ndarray,
    *,
    reach: Reach | None = None,
) -> sp.csr_matrix | None:
    """What the curved-edge ghosts add to the plain-rule K (None when every read theta is 1).

    For each active node A and ray e with a fixed first node and theta < 1, the ghosts at A + e and
    (axis rays) A + 2 e replace the plain rule's 0 and mirror ``q_A``; the rows that read them are A
    (reaches of one and two steps) and, for axis rays, the node A - e (a two-step reach onto A + e).
    Each read is weighted by the reading row's own entry at that offset (``reach``: the flat stencil's
    constants by default, a metric operator's rows otherwise).
    """
    m, n = shape
    if reach is None:
        reach = Reach(shape, coefficients)
    local = np.full((m, n), -1, dtype=np.int64)
    local[mask] = np.arange(int(mask.sum()))
    ii, jj = np.nonzero(mask)
    rows, cols, vals = [], [], []

    def add(r, cidx, v):
        keep = (r >= 0) & (cidx >= 0) & (v != 0)
        rows.append(r[keep])
        cols.append(cidx[keep])
        vals.append(v[keep])

    for r, (di, dj) in enumerate(RAYS):
        theta = edge[ii, jj, r]
        pick = ~mask[ii + di, jj + dj] & (theta < 1)
        if not pick.any():
            continue
        pi, pj = ii[pick], jj[pick]
        a = local[pi, pj]
        behind = local[pi - di, pj - dj]  # -1 when the node behind is fixed
        has = behind >= 0
        t = np.maximum(theta[pick], THETA_MIN)
        # one step on: the back ghost; with no node behind, the front one, its edge no nearer than THETA_FRONT
        tf = np.maximum(t, THETA_FRONT)
        alpha1 = np.where(has, 0.0, (1 - tf) ** 2 / tf**2)
        beta1 = np.where(has, (1 - t) ** 2 / (1 + t) ** 2, 0.0)
        # the rows' weights (times h^4) one step on, and (axis rays) two steps on
        w1 = reach.weight(pi, pj, di, dj)
        add(a, a, w1 * alpha1)
        add(a, behind, w1 * beta1)
        if r < 4:
            w2 = reach.weight(pi, pj, 2 * di, 2 * dj)
            w2_behind = reach.weight(pi - di, pj - dj, 2 * di, 2 * dj)
            # two steps on: the front ghost, the mirror q_A at theta = 1, which the plain rule put in
            # (the front quadratic through A blended, away from theta = 1, into the cubic through A and B)
            kappa = np.where(has, np.clip((1 - t) / CUBIC_RAMP, 0.0, 1.0), 0.0)
            add(a, a, w2 * ((2 - t) ** 2 / t**2 * (1 + 2 * kappa) - 1.0))
            add(a, behind, w2 * (-2 * kappa) * (2 - t) ** 2 / (1 + t) ** 2)
            # the node behind reaches A + e in two steps: it reads the one-step ghost there
            add(behind, a, w2_behind * alpha1)
            add(behind, behind, w2_behind * beta1)
    if not rows:
        return None
    count = int(mask.sum())
    corr = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(count, count)
    )
    return (corr / h**4).tocsr()


#: The farther reaches of the cross term (beyond the 13-point stencil): the knights and the far diagonals.
CROSS_REACHES = tuple(
    (di, dj) for di in range(-2, 3) for dj in range(-2, 3) if max(abs(di), abs(dj)) == 2 and di and dj
)


def cross_edge_correction(
    shape: tuple[int, int], h: float, mask: np.ndarray, edge: np.ndarray, reach: Reach
) -> tuple[dict, sp.csr_matrix | None]:
    """The curved-edge ghosts of the cross term's farther reaches (``CROSS_REACHES``).

    A row A reaching a fixed node P = A + (di, dj) reads a ghost extrapolated along the line A -> P
    from the clamp on it (q = 0 and zero slope along the line where it leaves the region):

    - far diagonals (2, 2): with A + (1, 1) fixed, the front quadratic through A from A's diagonal
      theta, ``q_A (2 - t)^2 / t^2`` (its weight, (b + c + d) a_uv^2 / 16-ish, is > 0: it adds to the
      diagonal, as the axis two-step ghost does); with A + (1, 1) = C active, C's one-step ghost there,
      the back quadratic through A, ``q_A (1 - t)^2 / (1 + t)^2`` with C's theta;
    - knights (2, 1) (16-ray edges only): the back quadratic through B = A - (di, dj),
      ``q_B (1 - s)^2 / (1 + s)^2``, s the knight theta; with B fixed, the front quadratic through A,
      ``q_A (1 - s)^2 / s^2`` with s at least THETA_FRONT.

    Only reaches whose theta is < 1 are touched (theta = 1 keeps the plain rule, `_cross_ghosts`).

    Returns
    -------
    skip : dict
        For each reach, the (n,) bool rows whose plain cross ghost this replaces.
    correction : (n, n) csr_matrix or None
        What the ghosts add to K (None when no reach is touched).
    """
    m, n = shape
    held = np.pad(mask, 2)
    local = np.full((m + 4, n + 4), -1, dtype=np.int64)
    local[2:-2, 2:-2][mask] = np.arange(int(mask.sum()))
    pad_edge = np.pad(edge, ((2, 2), (2, 2), (0, 0)), constant_values=np.nan)
    ii, jj = np.nonzero(mask)
    a = local[ii + 2, jj + 2]
    skip, rows, cols, vals = {}, [], [], []
    for di, dj in CROSS_REACHES:
        fixed = ~held[ii + 2 + di, jj + 2 + dj]
        if abs(di) == abs(dj):
            si, sj = di // 2, dj // 2
            r = RAYS.index((si, sj))
            near = ~held[ii + 2 + si, jj + 2 + sj]
            t_raw = np.where(near, pad_edge[ii + 2, jj + 2, r], pad_edge[ii + 2 + si, jj + 2 + sj, r])
            pick = fixed & (t_raw < 1)
            t = np.maximum(t_raw, THETA_MIN)
            front = (2 - t) ** 2 / t**2
            back = (1 - t) ** 2 / (1 + t) ** 2
            coef, col = np.where(near, front, back), a
        elif edge.shape[2] == len(EDGE_RAYS):
            s_raw = pad_edge[ii + 2, jj + 2, len(RAYS) + KNIGHTS.index((di, dj))]
            pick = fixed & (s_raw < 1)
            s = np.maximum(s_raw, THETA_MIN)
            behind = local[ii + 2 - di, jj + 2 - dj]
            sf = np.maximum(s, THETA_FRONT)
            coef = np.where(behind >= 0, (1 - s) ** 2 / (1 + s) ** 2, (1 - sf) ** 2 / sf**2)
            col = np.where(behind >= 0, behind, a)
        else:  # an 8-ray edge: the knights keep the plain rule
            continue
        skip[(di, dj)] = pick
        if pick.any():
            w = reach.weight(ii[pick], jj[pick], di, dj)
            rows.append(a[pick])
            cols.append(col[pick])
            vals.append(w * coef[pick])
    if not rows:
        return skip, None
    count = int(mask.sum())
    corr = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(count, count))
    return skip, (corr / h**4).tocsr()
