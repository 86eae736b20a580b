"""Stage 4 on an atlas: overlapping charts where one flat map cannot hold a piece (issue 29).

DESIGN.md step 2: one chart where one map serves (`one_chart_reason` says why not); otherwise the
piece, cut at the region's edge, is covered by overlapping charts, each flattened on its own with
bounded distortion and given its own proxy grid at the region's spacing, and all charts are solved
together, as the composite overlapping grids of Chesshire and Henshaw (1990).

Charts (`cover`): seeds by farthest-point sampling in surface distance (Dijkstra along the edges of
the cut piece) until every point lies within ``spacing`` of a seed; chart c is the faces whose
corners all lie within ``spacing + margin`` of seed c (the part joined to the seed), margin the larger
of ``OVERLAP_STEPS`` grid spacings (times the charts' largest scale) plus the longest edge and
``OVERLAP_SHARE`` of the spacing. A chart must be a disc (one border loop, Euler characteristic 1),
flattened by the requested map (its own fallback allowed, never the mean-value embedding), its scale
sqrt(area 3D / area uv) within ``CHART_SCALE_BOUND`` over its faces; otherwise the spacing is halved
(`build_atlas`), down to ``MIN_SPACING_STEPS`` grid steps, within ``MAX_CHARTS`` charts and
``MAX_NODES_PER_DISC`` discs' worth of unknowns. A tube gets charts around its circumference: a
geodesic disc that wraps round it is not a disc.

Coupling (`Atlas.system`): every active node of a chart discretizes the plate (its chart's own
operator, `solver.assemble`, with its metric, its true edge at the sphere and the mesh's open borders,
its load) except the fringe: the nodes of its outer band, ``FRINGE_STEPS`` grid spacings from its
artificial edge, whose rows say ``q - sum w q_donor = 0``: the bicubic (4 x 4 Lagrange) interpolation
at the same surface point (the node's face and barycentric coordinates in the cut piece, read in the
donor's (u,v)) in the chart that samples the point finest among those holding it ``DONOR_STEPS``
spacings inside their band (`_finest`), so donors are nodes their chart discretizes. One sparse system
holds the unknowns of all charts (`solve_static`). The transfer takes each vertex from the chart that
samples it finest the same way (`ProxyGrid.moved` of each chart).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph
from scipy.sparse.linalg import splu

import transfer
from solver import Coefficients, assemble
from solver.operators import slope_load

from .._errors import ProxygridError
from ..registry import LAST_RESORT, PROJECTIONS
from ..topology import border_edges, border_loops, compact, edge_keys, face_normals
from .cut import Cut
from .flatten import flatten, orient_faces
from .flatten.geometry import signed_areas
from .flatten.piece import FlatPiece
from .grid import ProxyGrid, active_nodes, chart_lift, lift_nodes
from .surface_metric import node_metric
from .true_edge import edge_fractions

#: One chart serves while its map's scale sqrt(det g) varies at most this many times over the
#: active nodes (max over min); None: however it varies (the default, measured: with a bound of 4
#: the caps round ears, horns and legs went to the atlas, and there its dent was erratic across
#: resolutions, e.g. +71 % at 129 nodes on spot's flank where one map reads +15 %, and slow).
#: An atlas's chart must keep its own scale within CHART_SCALE_BOUND over its faces.
SCALE_BOUND: float | None = None
CHART_SCALE_BOUND = 8.0
#: The share of a chart's area at either end of its scale left out of the bound (`_spread`).
SCALE_TAIL = 0.01
#: A chart's fringe: the nodes within this many grid spacings of its artificial edge (the reach of
#: the 13-point stencil), and charts overlap by OVERLAP_STEPS: a fringe node's donors (4 x 4 nodes
#: round a point the donor chart owns) then lie where the donor discretizes the plate.
FRINGE_STEPS = 2.0
#: A donor point lies at least this many grid spacings inside the band of its chart (its 4 x 4
#: nodes reach 2 h along each axis, 2.83 h on the diagonal): its donors are nodes that chart
#: discretizes, never fringe nodes, so interpolation never chains round a cycle (measured: with
#: chains the finger's tip at 129 nodes read +5.6, +69 and -22 % at three seed spacings).
DONOR_STEPS = 3.0
OVERLAP_STEPS = 5.0
#: Charts overlap by at least this share of the seeds' spacing too: the coupling of two charts
#: through their fringes is an overlapping Schwarz splitting, and with an overlap of a few grid
#: spacings only it amplifies the charts' small disagreement (each flattening is piecewise linear
#: on the mesh's own triangles) more, the finer the grid.
OVERLAP_SHARE = 0.5
#: How many times the overlap is widened at one seed spacing (`_at_spacing`).
WIDENINGS = 6
#: The smallest seed spacing tried, in grid spacings.
MIN_SPACING_STEPS = 2.0
#: The most charts an atlas may have, and the most unknowns over all its charts, in multiples of
#: the nodes of the region's disc (pi (R / h)^2): past either, no atlas (the LU of a composite of
#: 249 charts and 265,358 unknowns on a finger's root at 65 nodes took minutes).
MAX_CHARTS = 64
MAX_NODES_PER_DISC = 24.0


def one_chart_reason(proxy: ProxyGrid | None, requested: str, error: Exception | None = None) -> str | None:
    """Why one flat map cannot hold the piece (None: it can): every map folds, the requested map
    fell back to the mean-value embedding, or its scale varies more than ``SCALE_BOUND`` times over
    the active nodes."""
    if proxy is None:
        return f"every map folds ({error})" if error is not None else "every map folds"
    if proxy.method == LAST_RESORT:
        return f"the {requested} map folds (it fell back to the {LAST_RESORT} embedding)"
    if SCALE_BOUND is None or proxy.metric is None or not proxy.active.any():
        return None
    scale = 1.0 / proxy.metric.inv_area[proxy.active]
    ratio = float(scale.max() / scale.min())
    if ratio > SCALE_BOUND:
        return f"its map's scale varies {ratio:.3g} times over the region (more than {SCALE_BOUND:g})"
    return None


# ------------------------------------------------------------------ charts
def _face_edges(faces: np.ndarray, n: int) -> np.ndarray:
    """(3 f,) the key (`proxygrid.topology.edge_keys`) of each face's three sides, face by face."""
    return edge_keys(faces.ravel(), np.roll(faces, -1, axis=1).ravel(), n)


def _edge_graph(points: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """The faces' edges, each once, weighted by its 3D length (a zero length made tiny: kept)."""
    n = len(points)
    lo, hi = np.divmod(np.unique(_face_edges(faces, n)), n)
    w = np.linalg.norm(points[lo] - points[hi], axis=1)
    return sp.csr_matrix((np.maximum(w, 1e-300), (lo, hi)), shape=(n, n))


@dataclass(eq=False)
class Cover:
    """Seeds and their surface distances over the cut piece's points."""

    seeds: np.ndarray       # (k,) point ids
    distance: np.ndarray    # (k, q) surface distance from each seed (inf where unreached)
    spacing: float
    radius: float           # each chart's reach: spacing + margin
    band: float             # the outer band of a chart whose nodes are fringe nodes
    deep: float             # how far inside a chart a point must lie for it to give the point's values


def cover(points: np.ndarray, faces: np.ndarray, start: int, spacing: float, margin: float, band: float,
          deep: float) -> Cover:
    """Farthest-point seeds in surface distance, ``spacing`` apart at most (see the module)."""
    graph = _edge_graph(points, faces)
    used = np.zeros(len(points), dtype=bool)
    used[faces] = True
    seeds = [int(start)]
    rows = [csgraph.dijkstra(graph, directed=False, indices=start)]
    nearest = rows[0].copy()
    while len(seeds) <= MAX_CHARTS:
        far = np.where(used, nearest, -1.0)
        nxt = int(np.argmax(far))
        if not far[nxt] > spacing:
            break
        seeds.append(nxt)
        rows.append(csgraph.dijkstra(graph, directed=False, indices=nxt))
        nearest = np.minimum(nearest, rows[-1])
    return Cover(np.array(seeds), np.array(rows), spacing, spacing + margin, band, deep)


@dataclass(eq=False)
class Chart:
    """One chart: its faces (ids into the cut piece's faces), its points and their (u,v)."""

    faces: np.ndarray       # (f,) ids into cut.faces
    points: np.ndarray      # (q_c,) sorted point ids of the cut
    uv: np.ndarray          # (q, 2) (u,v) of every cut point (NaN off the chart)
    lift_faces: np.ndarray  # (f, 3) the faces in ``points``' numbering, consistently wound (the same order)
    method: str
    normal: np.ndarray
    scale: float            # max / min of the chart's scale over its faces
    longest: float          # its largest scale: 3D length over (u,v) length
    point_scale: np.ndarray  # (q,) the scale at each cut point (inf off the chart)


def is_disc(faces: np.ndarray, n: int, points: np.ndarray) -> bool:
    """Whether triangles over n points (at ``points``) form one disc: Euler characteristic 1 and one
    border loop."""
    edges = np.unique(_face_edges(faces, n))
    if np.unique(faces).size - len(edges) + len(faces) != 1:
        return False
    border = border_edges(faces, n)
    if len(border) == 0:
        return False
    loop, _ = border_loops(points, border)
    return np.unique(loop).size == 1


def make_chart(cut: Cut, ids: np.ndarray, seed: int, projection: str, u_axis: Any, detail: float) -> Chart | str:
    """Chart of the cut's faces ``ids`` flattened by ``projection`` around ``seed``, or why not."""
    faces = cut.faces[ids]
    pts, local = compact(faces.ravel(), len(cut.points))
    local = local.reshape(-1, 3)
    if not is_disc(local, len(pts), cut.points[pts]):
        return "not a disc"
    oriented, ok = orient_faces(local)
    if not ok:
        return "not orientable"
    try:
        fl = flatten(cut.points[pts], oriented, center=cut.points[seed], method=projection, u_axis=u_axis,
                     detail=detail)
    except ProxygridError as err:
        return str(err)
    if fl.method == LAST_RESORT:
        return f"the {projection} map fell back to {fl.method}"
    a3 = 0.5 * np.linalg.norm(face_normals(cut.points[pts], fl.faces), axis=1)
    a2 = np.abs(signed_areas(fl.uv, fl.faces))
    ok = (a3 > 0) & (a2 > 0)
    uv = fl.uv
    if PROJECTIONS[fl.method].area_scaled:
        uv = uv * math.sqrt(a3[ok].sum() / a2[ok].sum())
        a2 = np.abs(signed_areas(uv, fl.faces))
    s = np.sqrt(a3[ok] / a2[ok])
    scale, largest = _spread(s, a3[ok])
    if scale > CHART_SCALE_BOUND:
        return f"its scale varies {scale:.3g} times"
    full = np.full((len(cut.points), 2), np.nan)
    full[pts] = uv
    # each point's scale: the area-weighted mean over its faces (how coarsely the chart samples it)
    corner = fl.faces[ok].ravel()
    w = np.repeat(a3[ok], 3)
    num = np.bincount(corner, weights=w * np.repeat(s, 3), minlength=len(pts))
    den = np.bincount(corner, weights=w, minlength=len(pts))
    point_scale = np.full(len(cut.points), np.inf)
    point_scale[pts] = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf)
    return Chart(ids, pts, full, fl.faces, fl.method, fl.normal, scale, largest, point_scale)


def _seed_part(faces: np.ndarray, ids: np.ndarray, seed: int, n: int) -> np.ndarray:
    """Of the faces ``ids``, those joined through shared edges to a face at ``seed``: a geodesic
    ball's faces may hold, besides its own disc, bits of its margin that wrap round a thin part
    (every point nearer to the seed than the spacing lies in the seed's own part)."""
    f = faces[ids]
    _, edge = np.unique(_face_edges(f, n), return_inverse=True)
    face = np.repeat(np.arange(len(f)), 3)
    inc = sp.csr_matrix((np.ones(len(face)), (face, edge)))
    _, label = csgraph.connected_components(inc @ inc.T, directed=False)
    at = np.flatnonzero((f == seed).any(axis=1))
    return ids[label == label[at[0]]] if at.size else ids[:0]


def _spread(s: np.ndarray, weight: np.ndarray) -> tuple[float, float]:
    """How many times a map's scale varies over a chart, and its largest scale: from its
    area-weighted ``SCALE_TAIL`` and 1 - ``SCALE_TAIL`` quantiles (a few squeezed faces, which the
    grid never resolves, do not count)."""
    if s.size == 0:
        return math.inf, math.inf
    order = np.argsort(s)
    cum = np.cumsum(weight[order]) / weight.sum()
    lo = s[order][min(np.searchsorted(cum, SCALE_TAIL), s.size - 1)]
    hi = s[order][min(np.searchsorted(cum, 1 - SCALE_TAIL), s.size - 1)]
    return float(hi / lo), float(hi)


def _charts(cut: Cut, cov: Cover, projection: str, u_axis: Any, detail: float) -> list[Chart] | str:
    if len(cov.seeds) > MAX_CHARTS:
        return f"more than {MAX_CHARTS} charts would be needed"
    faces = cut.faces
    out = []
    for c, seed in enumerate(cov.seeds):
        ids = np.flatnonzero((cov.distance[c][faces] <= cov.radius).all(axis=1))
        ids = _seed_part(faces, ids, int(seed), len(cut.points)) if ids.size else ids
        chart = make_chart(cut, ids, int(seed), projection, u_axis, detail) if ids.size else "empty"
        if isinstance(chart, str):
            return f"chart {c}: {chart}"
        out.append(chart)
    return out


# ------------------------------------------------------------------ a chart's grid
def chart_grid(cut: Cut, chart: Chart, h: float, states: Sequence[Any]) -> ProxyGrid:
    """The chart's proxy grid at spacing h over its (u,v) box and two nodes more on every side
    (the outer ring stays fixed), its nodes lifted, its metric, active nodes and true edge as a
    single piece's (`proxygrid.pipeline.grid.build_grid`); ``moved`` is set by `build_atlas`."""
    pts = chart.points
    uv = chart.uv[pts]
    origin = np.floor(uv.min(axis=0) / h) * h - 2 * h
    shape = tuple(int(k) for k in np.ceil((uv.max(axis=0) - origin) / h).astype(int) + 3)
    grid = transfer.Grid(origin=origin, h=h, shape=shape)
    values = cut.values()
    if values is None:
        values = sp.identity(len(cut.points), format="csr")
    flat = FlatPiece(chart.uv[: cut.n_real], uv, chart.lift_faces, cut.points[pts], values[pts].tocsr(),
                     chart.normal, chart.method)
    rest, node_normal, loc = lift_nodes(grid, cut, flat)
    metric = node_metric(grid.shape, loc, flat.lift_points, flat.lift_uv, flat.lift_faces,
                         shear=not PROJECTIONS[chart.method].conformal)
    active = active_nodes(rest, states, cut.shapes)
    border = border_edges(flat.lift_faces, len(pts))
    n_real = int(np.count_nonzero(pts < cut.n_real))
    edge = edge_fractions(rest, active, chart_lift(grid, flat, border, n_real), cut.shapes,
                          knights=metric is not None and metric.a_uv is not None)
    return ProxyGrid(
        grid=grid, active=active, node_rest=rest, moved=np.zeros(0, dtype=np.int64), W=None,
        normal=chart.normal, method=chart.method, uv=flat.uv, piece=cut.piece, edge=edge,
        node_normal=node_normal, lift_uv=flat.lift_uv, lift_faces=flat.lift_faces, lift_values=flat.lift_values,
        metric=metric, node_location=loc, load_edge="cell",
    )


def cubic_weights(t: np.ndarray) -> np.ndarray:
    """(k, 4) the cubic Lagrange weights at t in [0, 1) of the nodes at -1, 0, 1, 2."""
    t = t[:, None]
    return np.hstack([-t * (t - 1) * (t - 2) / 6, (t + 1) * (t - 1) * (t - 2) / 2,
                      -(t + 1) * t * (t - 2) / 2, (t + 1) * t * (t - 1) / 6])


def bicubic(grid: transfer.Grid, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((k, 16) flat node indices, (k, 16) weights) of the 4 x 4 Lagrange interpolation at (u,v)
    points on a grid (indices clipped to the grid; a clipped one is flagged -1)."""
    x = (uv - np.asarray(grid.origin)) / grid.h
    base = np.floor(x).astype(np.int64)
    wu, wv = cubic_weights(x[:, 0] - base[:, 0]), cubic_weights(x[:, 1] - base[:, 1])
    off = np.arange(-1, 3)
    i = base[:, 0:1] + off[None, :]
    j = base[:, 1:2] + off[None, :]
    m, n = grid.shape
    ii = np.repeat(i, 4, axis=1)
    jj = np.tile(j, (1, 4))
    w = (wu[:, :, None] * wv[:, None, :]).reshape(len(uv), 16)
    inside = (ii >= 0) & (ii < m) & (jj >= 0) & (jj < n)
    return np.where(inside, ii * n + jj, -1), w


# ------------------------------------------------------------------ the atlas
@dataclass(eq=False)
class Atlas:
    """A piece's charts and how they are coupled.

    Attributes
    ----------
    charts : list of ProxyGrid
        Each chart's grid; its ``moved`` the vertices it owns.
    discretized : list of (n_c,) bool
        Per chart, over its active nodes (C order): those whose row is the plate's (the others,
        its outer band, are fringe nodes).
    donor : list of (chart (f,) int, nodes (f, 16) int, weights (f, 16) float)
        Per chart, for its fringe nodes in order: the donor chart, its nodes (-1 off its grid) and
        their weights.
    why : str
        Why one chart could not serve.
    spacing : float
        The seeds' spacing (surface distance).
    """

    charts: list[ProxyGrid]
    discretized: list[np.ndarray]
    donor: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    why: str
    spacing: float
    _ops: tuple | None = field(default=None, repr=False)

    def operators(self, coefficients: Coefficients, slopes: Sequence[float]) -> list:
        """Each chart's `solver.Operator`, assembled once per (coefficients, slopes)."""
        key = (coefficients, tuple(float(s) for s in slopes))
        if self._ops is None or self._ops[0] != key:
            self._ops = (key, [assemble(p.shape, p.h, coefficients, p.active, edge=p.edge_for(slopes),
                                        metric=p.metric) for p in self.charts])
        return self._ops[1]

    def system(self, coefficients: Coefficients, slopes: Sequence[float]) -> sp.csr_matrix:
        """The composite matrix: each chart's operator on the nodes it owns, interpolation rows
        ``q - sum w q_donor = 0`` on its fringe nodes; unknowns chart after chart."""
        ops = self.operators(coefficients, slopes)
        offsets = np.cumsum([0] + [op.index.size for op in ops])
        unknown = []  # per chart: each grid node's unknown, -1 where fixed
        for op in ops:
            pos = np.full(int(np.prod(op.shape)), -1)
            pos[op.index] = np.arange(op.index.size)
            unknown.append(pos)
        rows, cols, vals = [], [], []
        for c, op in enumerate(ops):
            k = op.K.tocoo()
            keep = self.discretized[c][k.row]
            rows.append(k.row[keep] + offsets[c])
            cols.append(k.col[keep] + offsets[c])
            vals.append(k.data[keep])
            fringe = np.flatnonzero(~self.discretized[c]) + offsets[c]
            rows.append(fringe)
            cols.append(fringe)
            vals.append(np.ones(fringe.size))
            chart, nodes, weights = self.donor[c]
            for j in np.unique(chart):
                sel = chart == j
                at = np.where(nodes[sel] >= 0, unknown[j][np.maximum(nodes[sel], 0)], -1)
                r = np.repeat(fringe[sel], 16).reshape(-1, 16)
                ok = at >= 0
                rows.append(r[ok])
                cols.append(at[ok] + offsets[j])
                vals.append(-weights[sel][ok])
        n = int(offsets[-1])
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))

    def right_hand_side(self, loads: Sequence[np.ndarray], coefficients: Coefficients,
                        slopes: Sequence[float]) -> np.ndarray:
        """(n, 3) the loads (and slope terms) on the discretized nodes, zero on the fringe ones."""
        ops = self.operators(coefficients, slopes)
        parts = []
        for c, (op, proxy, load) in enumerate(zip(ops, self.charts, loads, strict=True)):
            f = load.reshape(-1, 3)[op.index] + slope_load(op, proxy.h, coefficients, np.asarray(slopes, float),
                                                           proxy.normal, 3)
            f[~self.discretized[c]] = 0.0
            parts.append(f)
        return np.concatenate(parts)

    def split(self, x: np.ndarray, coefficients: Coefficients, slopes: Sequence[float]) -> list[np.ndarray]:
        """The unknowns (n, 3) as each chart's (M, N, 3) field."""
        ops = self.operators(coefficients, slopes)
        out, at = [], 0
        for op, proxy in zip(ops, self.charts, strict=True):
            q = np.zeros((proxy.shape[0] * proxy.shape[1], 3))
            q[op.index] = x[at: at + op.index.size]
            at += op.index.size
            out.append(q.reshape(proxy.shape + (3,)))
        return out


def solve_static(atlas: Atlas, loads: Sequence[np.ndarray], coefficients: Coefficients,
                 slopes: Sequence[float]) -> list[np.ndarray]:
    """The static solution on every chart at once: one sparse LU of the composite system, its rows
    equilibrated first (the plate's rows are of order 1/h^4, the interpolation rows of order 1: left
    as they are, the LU's pivots go astray on fine grids; measured on the bunny's back at 129 nodes,
    a peak 3.8 times too large unscaled, right to 2e-5 scaled)."""
    a = atlas.system(coefficients, slopes)
    scale = 1.0 / abs(a).max(axis=1).toarray().ravel()
    x = splu((sp.diags(scale) @ a).tocsc()).solve(scale[:, None] * atlas.right_hand_side(loads, coefficients, slopes))
    return atlas.split(x, coefficients, slopes)


def _finest(d: np.ndarray, cov: Cover, scale: np.ndarray) -> np.ndarray:
    """(n,) per point (columns): among the charts holding it at least ``cov.deep`` inside (distance
    from their seeds ``d``, (k, n)), the one of smallest scale; the nearest seed's where none does."""
    deep = d <= cov.radius - cov.deep
    best = np.argmin(np.where(deep, scale, np.inf), axis=0)
    return np.where(deep.any(axis=0), best, np.argmin(d, axis=0))


def _node_donor(c: int, proxy: ProxyGrid, cov: Cover, member: np.ndarray, charts: Sequence[Chart]):
    """For chart c's active nodes (C order): c where the node discretizes the plate, else (its outer
    band) the donor chart of its surface point (`_finest`, the distances from the seeds interpolated
    in the point's face, among the charts holding that face); and the point's (u,v) in that chart."""
    chart = charts[c]
    act = np.flatnonzero(proxy.active.ravel())
    loc = proxy.node_location
    face, bary = loc.face[act], loc.bary[act]
    gp = chart.points[chart.lift_faces[face]]              # (n, 3) cut point ids
    gface = chart.faces[face]                              # (n,) cut face ids
    d = np.einsum("nk,cnk->cn", bary, cov.distance[:, gp])
    d = np.where(member[:, gface], d, np.inf)
    # fringe only in the outer band, where the stencil may reach past the chart's edge; there the
    # point takes its value from the chart that samples it finest among those holding it deep inside
    # (the chart of its nearest seed always does, `cover`)
    outer = d[c] > cov.radius - cov.band
    d[c] = np.inf
    owner = np.where(outer, _finest(d, cov, np.stack([np.einsum("nk,nk->n", bary, ch.point_scale[gp])
                                                       for ch in charts])), c)
    uv = np.zeros((len(act), 2))
    for j in np.unique(owner):  # a pass per chart, not per node
        sel = owner == j
        uv[sel] = np.einsum("nk,nkd->nd", bary[sel], charts[j].uv[gp[sel]])
    return owner, uv


def build_atlas(cut: Cut, states: Sequence[Any], *, projection: str, u_axis: Any, h: float, why: str,
                start: int) -> Atlas | str:
    """The charts that cover the cut piece and their coupling (see the module), or why none could
    be made. ``start``: the cut point where the first seed goes (the force's landing)."""
    radius = max(float(s.deform_radius) for s in states)
    e = _edge_graph(cut.points, cut.faces)
    longest = float(e.data.max()) if e.nnz else 0.0
    spacing, reason = radius, "no charts"
    grow = 1.0
    while spacing >= MIN_SPACING_STEPS * h * (1 - 1e-9):
        out = _at_spacing(cut, states, projection, u_axis, (h, radius), why, start, spacing, longest, grow)
        if isinstance(out, Atlas):
            return out
        reason, grow = out
        spacing /= 2
    return reason


def _at_spacing(cut: Cut, states: Sequence[Any], projection: str, u_axis: Any, sizes: tuple[float, float], why: str,
                start: int, spacing: float, longest: float, grow: float) -> Atlas | tuple[str, float]:
    """The atlas at one seed spacing, or (why not, the scale reached); ``sizes``: the grid spacing h
    and the region's radius. The overlap is widened while a chart's (u,v) is shorter than its
    surface (scale ``grow`` > 1), at most ``WIDENINGS`` times."""
    h, radius = sizes
    for _ in range(WIDENINGS):
        margin = max(OVERLAP_STEPS * h * grow + longest, OVERLAP_SHARE * spacing)
        band = FRINGE_STEPS * h * grow + longest
        cov = cover(cut.points, cut.faces, start, spacing, margin, band, band + DONOR_STEPS * h * grow)
        charts = _charts(cut, cov, projection, u_axis, h)
        if isinstance(charts, str):
            return f"at seed spacing {spacing:.3g}: {charts}", grow
        need = max(c.longest for c in charts)
        if need <= grow * (1 + 1e-9):
            atlas = _couple(cut, cov, charts, states, h, why)
            nodes = sum(int(p.active.sum()) for p in atlas.charts)
            if nodes > MAX_NODES_PER_DISC * math.pi * (radius / h) ** 2:
                return f"at seed spacing {spacing:.3g}: {len(charts)} charts would hold {nodes} unknowns", grow
            return atlas
        grow = need
    return f"at seed spacing {spacing:.3g}: the charts' overlap kept growing (scale {grow:.3g})", grow


def _couple(cut: Cut, cov: Cover, charts: list[Chart], states: Sequence[Any], h: float, why: str) -> Atlas:
    """Grids, fringes and their donors, and the vertices' charts, for a set of charts (`build_atlas`)."""
    member = np.zeros((len(charts), len(cut.faces)), dtype=bool)
    for c, ch in enumerate(charts):
        member[c, ch.faces] = True
    proxies = [chart_grid(cut, ch, h, states) for ch in charts]
    discretized, donor = [], []
    for c, proxy in enumerate(proxies):
        owner, uv = _node_donor(c, proxy, cov, member, charts)
        fringe = owner != c
        discretized.append(~fringe)
        nodes = np.zeros((int(fringe.sum()), 16), dtype=np.int64)
        weights = np.zeros((len(nodes), 16))
        for j in np.unique(owner[fringe]):  # a pass per donor chart
            sel = owner[fringe] == j
            nodes[sel], weights[sel] = bicubic(proxies[j].grid, uv[fringe][sel])
        donor.append((owner[fringe], nodes, weights))
    _own_vertices(cut, cov, member, charts, proxies)
    return Atlas(proxies, discretized, donor, why, cov.spacing)


def _own_vertices(cut: Cut, cov: Cover, member: np.ndarray, charts: Sequence[Chart],
                  proxies: Sequence[ProxyGrid]) -> None:
    """Each moving vertex to the chart that samples it finest among those holding it deep inside
    (`_finest`; its ``ProxyGrid.moved``)."""
    n = cut.n_real
    inside = np.flatnonzero(cut.piece.inside[:n])
    held = np.zeros((len(charts), n), dtype=bool)
    for c, ch in enumerate(charts):
        held[c, ch.points[ch.points < n]] = True
    d = np.where(held[:, inside], cov.distance[:, inside], np.inf)
    owner = _finest(d, cov, np.stack([ch.point_scale[inside] for ch in charts]))
    for c, proxy in enumerate(proxies):
        proxy.moved = cut.piece.vertices[inside[owner == c]]
