"""The grid stage's true edge: where the surface leaves the region along each stencil ray (issue 8).

The solver clamps at that true edge (second order) instead of the nearest fixed node. Where the
ray's first fixed node lies on the patch, the chord between the two nodes' rest positions is cut
by the region's shapes; where it lies off the patch, the (u,v) step is followed to where it leaves
the surface (a hole, the mesh's own border, or the region's edge cut by `proxygrid.pipeline.cut`).
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np

from .._tolerances import BORDER_BACKOFF, EDGE_FRACTION_MIN, PAIR_MARGIN
from .shapes import chord_exits


class Lift(NamedTuple):
    """What the edge search needs of the patch a grid's nodes are lifted through.

    Attributes
    ----------
    node_uv : (M, N, 2) float
        The nodes' (u,v).
    uv : (q, 2) float
        The patch's points in (u,v).
    border : (e, 2) int
        The patch's border edges (`proxygrid.topology.border_edges`).
    to_rest : callable
        (k, 2) (u,v) points to their (k, 3) rest positions (NaN off the patch).
    n_real : int
        The number of the piece's own vertices: points numbered after are cut points.
    """

    node_uv: np.ndarray
    uv: np.ndarray
    border: np.ndarray
    to_rest: Callable[[np.ndarray], np.ndarray]
    n_real: int


def edge_fractions(rest: np.ndarray, active: np.ndarray, lift: Lift, shapes, knights: bool = True) -> np.ndarray:
    """Where the surface leaves the region along each stencil ray from an active node (issue 8).

    For an active node A and a ray of ``solver.EDGE_RAYS`` (the eight of the 13-point stencil, then
    the knight steps the cross term of a sheared map reads) whose node B is fixed, theta in (0, 1]
    is the fraction of the step from A to B at which the surface leaves the region. Where B lies on
    the patch, that is where the chord from A's rest position to B's leaves the shapes (spheres or
    capsules) that hold A (`shapes.chord_exits`: the largest exit among them, so the union's edge). Where B lies off the
    patch (or, a knight step, off the grid), the step is followed in (u,v) to where it leaves the
    surface or the region, whichever comes first (`_surface_exits`): so a hole in the mesh, or its
    border, inside the sphere clamps where the surface really ends. ``lift`` describes the patch
    (`Lift`). Where no exit is found theta is 1: the plain rule, clamped at B. NaN elsewhere (never
    read). Returns the (M, N, 16) edge; with ``knights=False`` (a map without shear, whose operator
    reads no knight step) the (M, N, 8) one, the same values on those rays.
    """
    from solver import EDGE_RAYS, RAYS

    node_uv = lift.node_uv

    def region_exit(a0: np.ndarray, d0: np.ndarray) -> np.ndarray:
        return chord_exits(a0, d0, shapes)

    m, n = active.shape
    rays = np.array(EDGE_RAYS if knights else RAYS)
    edge = np.full((m, n, len(rays)), np.nan)
    ii, jj = np.nonzero(active)
    held = np.pad(active, 2)  # off the grid: fixed
    # every (active node, ray) whose node B is fixed, all rays at once
    k, r = np.nonzero(~held[ii[:, None] + 2 + rays[:, 0], jj[:, None] + 2 + rays[:, 1]])
    p, q = ii[k], jj[k]
    pb, qb = p + rays[r, 0], q + rays[r, 1]
    on_grid = (pb >= 0) & (pb < m) & (qb >= 0) & (qb < n)
    h = node_uv[1, 0, 0] - node_uv[0, 0, 0]  # grids are at least 3 x 3
    uv_a = node_uv[p, q]
    uv_b = uv_a + h * rays[r].astype(float)  # off the grid; on it, the nodes' own (u,v)
    uv_b[on_grid] = node_uv[pb[on_grid], qb[on_grid]]
    a = rest[p, q]
    b = np.full_like(a, np.nan)
    b[on_grid] = rest[pb[on_grid], qb[on_grid]]
    if not on_grid.all():
        b[~on_grid] = lift.to_rest(uv_b[~on_grid])
    off = ~np.isfinite(b).all(axis=1)
    theta = np.ones(len(a))
    on = ~off
    theta[on] = region_exit(a[on], b[on] - a[on])
    if off.any():
        theta[off] = _surface_exits(uv_a[off], uv_b[off], a[off], lift, region_exit)
    theta = np.where(np.isfinite(theta), theta, 1.0)
    edge[p, q, r] = np.clip(theta, EDGE_FRACTION_MIN, 1.0)
    return edge


def _surface_exits(a: np.ndarray, b: np.ndarray, a_rest: np.ndarray, lift: Lift, region_exit) -> np.ndarray:
    """Fraction of the (u,v) step from a (on the surface, inside the region) to b (off the patch)
    where it leaves the surface or the region, whichever comes first.

    The step leaves the patch where it first crosses one of the patch's border edges (exact, in
    (u,v)); the point just before is lifted to X. If the chord from a's rest position to X leaves
    the region before X, that exit is the edge. If the border crossed is the region's own edge (a
    piece cut at it, `proxygrid.pipeline.cut`: an edge between two cut points, which lie on the sphere while
    the edge between them is a chord just inside), the edge is where that chord carried on leaves
    the region (exact on a flat piece, and not dependent on how long the mesh's edges are).
    Otherwise the surface ends first (a hole or the mesh's own border inside the region) and the
    crossing is the edge.
    """
    t_patch, cut_edge = _border_crossings(a, b, lift.uv, lift.border, lift.n_real)
    x = lift.to_rest(a + (t_patch * (1.0 - BORDER_BACKOFF))[:, None] * (b - a))
    theta = t_patch.copy()
    ok = np.flatnonzero(np.isfinite(x).all(axis=1))
    if ok.size:
        # the chord to X carried on to twice its length: where it leaves, as a fraction of A to X
        s = 2.0 * region_exit(a_rest[ok], 2.0 * (x[ok] - a_rest[ok]))
        good = np.isfinite(s) & (s > 0)
        use = good & ((s < 1) | cut_edge[ok])
        theta[ok[use]] = np.minimum(s[use] * t_patch[ok[use]], 1.0)
    return theta


def _border_crossings(
    a: np.ndarray, b: np.ndarray, uv: np.ndarray, border: np.ndarray, n_real: int
) -> tuple[np.ndarray, np.ndarray]:
    """For segments a-b in (u,v), the first fraction along each at which it crosses one of the
    ``border`` edges (1 where none is found), and whether that edge joins two cut points (both
    vertices numbered from ``n_real`` on). Pairs of segments and edges are gathered by a KD-tree
    on their midpoints, so the cost follows the border, not the patch."""
    from scipy.spatial import cKDTree

    out = np.ones(len(a))
    cut = np.zeros(len(a), dtype=bool)
    if border.size == 0 or len(a) == 0:
        return out, cut
    p, q = uv[border[:, 0]], uv[border[:, 1]]
    half_seg = 0.5 * np.linalg.norm(b - a, axis=1).max()
    half_edge = 0.5 * np.linalg.norm(q - p, axis=1).max()
    pairs = cKDTree((a + b) / 2).sparse_distance_matrix(
        cKDTree((p + q) / 2), (half_seg + half_edge) * (1 + PAIR_MARGIN), output_type="ndarray"
    )
    i, j = pairs["i"], pairs["j"]
    if i.size == 0:
        return out, cut
    d, f = b[i] - a[i], q[j] - p[j]
    w = p[j] - a[i]
    den = d[:, 0] * f[:, 1] - d[:, 1] * f[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[:, 0] * f[:, 1] - w[:, 1] * f[:, 0]) / den
        u = (w[:, 0] * d[:, 1] - w[:, 1] * d[:, 0]) / den
    hit = (den != 0) & (t > 0) & (t <= 1) & (u >= 0) & (u <= 1)
    i, j, t = i[hit], j[hit], t[hit]
    order = np.lexsort((t, i))
    seg, firsts = np.unique(i[order], return_index=True)
    best = order[firsts]
    out[seg] = t[best]
    cut[seg] = (border[j[best]] >= n_real).all(axis=1)
    return out, cut
