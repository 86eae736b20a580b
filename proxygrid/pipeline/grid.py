"""Stage 4, grid: a flattened piece's proxy grid (DESIGN.md steps 3 to 5), handing a `ProxyGrid` to
the solve stage.

The grid is a square centred on the forces, `resolution` nodes per side or of `spacing` h, covering
the region plus one node on every side (`layout`); every node is lifted to its rest position on the
surface through the flattened piece (`lift_nodes`); a node is active when that rest position lies
inside the region (`active_nodes`), and the true edge is where the surface leaves it along each
stencil ray (`proxygrid.pipeline.true_edge`); the load is read off the nodes' rest positions (`ProxyGrid.load`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import scipy.sparse as sp

import transfer
from solver import Metric

from .. import budget
from .flatten.piece import FlatPiece
from .._tolerances import BOX_EDGE_TOL, SPHERE_EDGE_TOL
from .cut import Cut, SplitPatch
from ..model import ForceState
from ..registry import FORCE_KINDS, PROJECTIONS, REGIONS
from .select import Piece
from .shapes import distance_to_segment
from .spacing import box_grid_size, grid_size
from ..topology import border_edges, border_loops, faces_around, faces_touching, vertex_normals
from .surface_metric import node_metric
from .true_edge import Lift, edge_fractions


@dataclass(eq=False)
class ProxyGrid:
    """One piece's virtual regular grid, and how it meets the mesh.

    Attributes
    ----------
    grid : transfer.Grid
        Origin, spacing h and shape (M, N) in the piece's (u,v).
    active : (M, N) bool
        The unknown nodes.
    node_rest : (M, N, 3) float
        Rest position on the surface of each node (NaN where a node lies off the patch).
    moved : (r,) int
        Welded indices of the vertices that move.
    W : (r, M*N) csr_matrix or None
        Barycentric map from grid nodes to the moved vertices, d = W Q: made by the transfer stage
        (`proxygrid.pipeline.writeback`), None until then.
    normal : (3,) float
        The region's normal (slopes act along it).
    method : str
        The flattening actually used.
    uv : (p, 2) float
        The piece's vertices in (u,v).
    piece : Piece
    edge : (M, N, 8) or (M, N, 16) float or None
        Where the region's edge really is (sphere regions): for an active node and each stencil ray
        of ``solver.RAYS`` (and, where the metric has a cross term, the knight steps of
        ``solver.EDGE_RAYS``) whose first node is fixed, the
        fraction of the step at which the surface leaves the sphere (NaN elsewhere); None for the box.
        ``solver`` clamps at that true edge.
    node_normal : (M, N, 3) float
        Each node's outward unit normal (the mesh's area-weighted vertex normals, in its winding,
        interpolated at the node; NaN off the patch): the direction of a "radial" force's load.
    """

    grid: transfer.Grid
    active: np.ndarray
    node_rest: np.ndarray
    moved: np.ndarray
    W: sp.csr_matrix | None
    normal: np.ndarray
    method: str
    uv: np.ndarray
    piece: Piece
    edge: np.ndarray | None = None
    node_normal: np.ndarray | None = None
    #: The triangulation the nodes are lifted through, in (u,v): the piece's own faces, or (sphere
    #: regions) the piece cut at the region's edge, its vertices then followed by the cut points.
    lift_uv: np.ndarray | None = None
    lift_faces: np.ndarray | None = None
    #: (q, p) sparse: a field on the piece's vertices at those of ``lift_uv`` (None: the same).
    lift_values: sp.csr_matrix | None = None
    #: The surface's metric on the grid (`proxygrid.pipeline.surface_metric`); None on a flat piece.
    metric: Metric | None = None
    #: Where every node lies in ``lift_faces`` (`transfer.locate_nodes`, in the nodes' flat order),
    #: kept from lifting them so a moving force's state is carried onto the grid without locating
    #: them again (`proxygrid.pipeline.writeback.onto_nodes`); None: locate them when asked.
    node_location: transfer.Location | None = None
    #: How the edge of a force's ball meets the nodes (`ProxyGrid.load`): "cell", the part of each
    #: node's cell within the force radius (sphere regions: the load's total is right to O(h^2)), or
    #: "node", a node within it carries the whole pressure (the thesis's box, DESIGN.md step 5).
    load_edge: str = "cell"

    @property
    def h(self) -> float:
        return self.grid.h

    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    def edge_for(self, slopes) -> np.ndarray | None:
        """The true-edge description to give the solver: none with nonzero slopes (the solver's
        curved edge clamps with zero slope only; with slopes the plain rule of DESIGN.md holds)."""
        return None if any(slopes) else self.edge

    def load(self, forces: list[ForceState]) -> np.ndarray:
        """The (M, N, 3) pressure on the active nodes each force loads: magnitude times its kind's
        weight (the part of the node's cell within the force radius, `proxygrid.forces.point.coverage`,
        or with ``load_edge`` "node" 1 within it; for a force along a segment the length of the
        segment within the force radius over 2 force radius) along its kind's direction
        (``direction``, or each node's own outward normal)."""
        m, n = self.grid.shape
        f = np.zeros((m, n, 3))
        for s in forces:
            if s.magnitude == 0:
                continue
            kind = FORCE_KINDS[s.kind].module
            weight = kind.weight(s, self.node_rest, cells=self.load_edge == "cell")
            hit = self.active & (weight > 0)
            direction = kind.direction(s, self.node_normal)
            along = direction[hit] if np.ndim(direction) == 3 else direction
            f[hit] += s.magnitude * weight[hit][:, None] * along
        return f

def _surface_at(x: np.ndarray | transfer.Grid, uv: np.ndarray, faces: np.ndarray, points: np.ndarray):
    """(Location, (len(x), 3) rest positions): (u,v) points (or a grid's nodes, in flat order)
    lifted to the surface through the faces, by barycentric interpolation (NaN where no face holds
    a point)."""
    if isinstance(x, transfer.Grid):
        loc = transfer.locate_nodes(x, uv, faces)
    else:
        loc = transfer.locate_points(x, uv, faces)
    rest = np.full((len(loc.face), 3), np.nan)
    rest[loc.inside] = np.einsum("pk,pkd->pd", loc.bary[loc.inside], points[faces[loc.face[loc.inside]]])
    return loc, rest


def _hold_small_loops(active: np.ndarray, split: SplitPatch, border: np.ndarray, uv: np.ndarray, grid) -> np.ndarray:
    """Fix the nearest node wherever an inner edge of the region passes between active nodes only.

    A part inside that is not a disk has, besides its outer border, inner loops; those made of
    cut points are edges of the region too (the tip of a tube poking out of the sphere, whose
    hole the map may shrink to less than a grid cell). Where the grid triangle around such a cut
    point has all three corners active, nothing would hold the surface there, and the vertices
    around it would move while their neighbours outside stay: the corner nearest that cut point
    is fixed (the plain rule of DESIGN.md at a loop the grid cannot resolve). The outer border is
    left to the true-edge clamping.
    """
    n_real = len(split.points) - len(split.t)
    loop, length = border_loops(split.points, border)
    if np.unique(loop).size < 2:
        return active
    inner = np.unique(border[(loop != np.argmax(length)) & (border >= n_real).all(axis=1)])
    if inner.size == 0:
        return active
    w = transfer.barycentric_matrix(uv[inner], grid).tocsr()
    w.eliminate_zeros()
    rows = np.flatnonzero(np.diff(w.indptr))
    if rows.size == 0:
        return active
    flat = active.ravel().copy()
    starts = w.indptr[rows]
    row_of = np.repeat(np.arange(rows.size), np.diff(w.indptr)[rows])
    held = np.minimum.reduceat(flat[w.indices].astype(np.int8), starts).astype(bool)
    # the corner of largest weight in each row: the last entry of the row sorted by weight
    order = np.lexsort((w.data, row_of))
    last = np.r_[starts[1:], w.nnz] - 1
    flat[w.indices[order[last]][held]] = False
    return flat.reshape(active.shape)




def _reach(points: np.ndarray, uv: np.ndarray, states, shapes) -> np.ndarray:
    """How far each force's region reaches from (u,v) = 0: its radius plus the (u,v) offset of the
    piece vertex nearest its center (of both ends for a force along a segment)."""
    radii = np.array([s.deform_radius for s in states])
    if any(FORCE_KINDS[s.kind].needs_end for s in states):
        ends = np.concatenate([np.array([sh.a for sh in shapes]), np.array([sh.b for sh in shapes])])
        near_ends = np.argmin(np.linalg.norm(points[None, :, :] - ends[:, None, :], axis=2), axis=1)
        return radii + np.linalg.norm(uv[near_ends], axis=1).reshape(2, -1).max(axis=0)
    if len(states) > 1:
        centers = np.array([s.center for s in states])
        nearest = np.argmin(np.linalg.norm(points[None, :, :] - centers[:, None, :], axis=2), axis=1)
        return radii + np.linalg.norm(uv[nearest], axis=1)
    return radii


def layout(cut: Cut, flat: FlatPiece, states, *, region: str, resolution, spacing) -> tuple[transfer.Grid, float]:
    """The grid (a square centred on (u,v) = 0) and its half-width (DESIGN.md step 3)."""
    if REGIONS[region].square:
        # the thesis's rectangle: the square bounding the disc is the grid, clamped on its border,
        # so the plate is the same whatever the resolution
        radius = max(float(s.deform_radius) for s in states)
        h, n = box_grid_size(radius, resolution, spacing)
        half = (n - 1) / 2 * h
    else:
        reach = _reach(cut.points[: cut.n_real], flat.uv, states, cut.shapes)
        # the part inside reaches the region's edge (its cut points), not only its vertices
        if cut.split is None:
            inside_uv = flat.uv[cut.piece.inside]
        else:
            used = np.zeros(len(flat.lift_uv), dtype=bool)
            used[flat.lift_faces] = True
            inside_uv = flat.lift_uv[used]
        farthest = float(np.linalg.norm(inside_uv, axis=1).max()) if inside_uv.size else 0.0
        half = max(float(reach.max()), farthest)
        h, n = grid_size(half, resolution, spacing)
    return transfer.Grid(origin=np.full(2, -(n - 1) / 2 * h), h=h, shape=(n, n)), half


def lift_nodes(grid: transfer.Grid, cut: Cut, flat: FlatPiece) -> tuple[np.ndarray, np.ndarray, Any]:
    """(M, N, 3) each node's rest position on the surface and (M, N, 3) its outward unit normal
    (the area-weighted vertex normals in the mesh's own winding, interpolated at the node, so the
    field is smooth across faces), NaN off the patch; and where the nodes were found (a
    `transfer.Location` in the lift triangles)."""
    n, m = grid.shape
    loc, rest = _surface_at(grid, flat.lift_uv, flat.lift_faces, flat.lift_points)
    points = cut.points[: cut.n_real]
    held = flat.lift_faces[loc.face[loc.inside]]  # the corners of the triangles that hold nodes
    # the normals are read at those corners only: summed over the faces around them alone
    # (a cut point's normal is from the two ends of its edge)
    corners = held.ravel() if flat.lift_values is None else flat.lift_values[np.unique(held)].indices
    vn = vertex_normals(points, faces_around(cut.piece.faces, corners, len(points)), unit=False)
    if flat.lift_values is not None:
        vn = flat.lift_values @ vn
    corners = vn[held]
    nn = np.einsum("pk,pkd->pd", loc.bary[loc.inside], corners)
    node_normal = np.full((n * m, 3), np.nan)
    node_normal[loc.inside] = nn / np.maximum(np.linalg.norm(nn, axis=1, keepdims=True), np.finfo(float).tiny)
    return rest.reshape(n, m, 3), node_normal.reshape(n, m, 3), loc


def active_nodes(rest: np.ndarray, states, shapes) -> np.ndarray:
    """Inner nodes whose rest position lies inside a force's region (DESIGN.md step 4)."""
    ring = np.zeros(rest.shape[:2], dtype=bool)
    ring[1:-1, 1:-1] = True
    radii = np.array([s.deform_radius for s in states])
    if any(FORCE_KINDS[s.kind].needs_end for s in states):
        dist = np.stack([distance_to_segment(rest, sh.a, sh.b) for sh in shapes], axis=2)
    else:
        centers = np.array([s.center for s in states])
        dist = np.linalg.norm(rest[:, :, None, :] - centers[None, None, :, :], axis=3)
    return ring & np.any(dist < radii * (1 - SPHERE_EDGE_TOL), axis=2)


def chart_lift(grid: transfer.Grid, flat: FlatPiece, border: np.ndarray, n_real: int) -> Lift:
    """The patch as the edge search needs it (``n_real``: how many of its points, numbered first, are
    the piece's own vertices; the rest are cut points). The points it lifts lie just inside the border: it
    looks in the faces that touch the border first (a few percent of the patch), then in all."""
    on_border = np.zeros(len(flat.lift_uv), dtype=bool)
    on_border[border] = True
    border_faces = flat.lift_faces[faces_touching(flat.lift_faces, on_border)]

    def to_rest(x: np.ndarray) -> np.ndarray:
        at, out = _surface_at(x, flat.lift_uv, border_faces, flat.lift_points)
        miss = np.flatnonzero(~at.inside)
        if miss.size:
            out[miss] = _surface_at(x[miss], flat.lift_uv, flat.lift_faces, flat.lift_points)[1]
        return out

    return Lift(grid.node_uv(), flat.lift_uv, border, to_rest, n_real)


def build_grid(
    cut: Cut, flat: FlatPiece, states: Sequence[Any], *, region: str, resolution: int | None, spacing: float | None
) -> ProxyGrid:
    """Stage 4: lay the proxy grid over a flattened piece, lift its nodes, mark the active ones and
    find the true edge (DESIGN.md steps 3 and 4; the load, step 5, is `ProxyGrid.load`)."""
    grid, half = layout(cut, flat, states, region=region, resolution=resolution, spacing=spacing)
    budget.check_grid(grid.shape, region=region, resolution=resolution, spacing=spacing, across=2 * half)
    rest, node_normal, loc = lift_nodes(grid, cut, flat)
    metric = node_metric(grid.shape, loc, flat.lift_points, flat.lift_uv, flat.lift_faces,
                         shear=not PROJECTIONS[flat.method].conformal)
    piece, edge = cut.piece, None
    if REGIONS[region].square:
        active = np.zeros(grid.shape, dtype=bool)
        active[1:-1, 1:-1] = True
        moved_local = np.flatnonzero(np.abs(flat.uv).max(axis=1) < half - BOX_EDGE_TOL * grid.h)
    else:
        active = active_nodes(rest, states, cut.shapes)
        border = border_edges(flat.lift_faces, len(flat.lift_uv))
        if cut.split is not None:
            active = _hold_small_loops(active, cut.split, border, flat.lift_uv, grid)
        moved_local = np.flatnonzero(piece.inside)
        edge = edge_fractions(rest, active, chart_lift(grid, flat, border, cut.n_real), cut.shapes,
                              knights=metric is not None and metric.a_uv is not None)
    return ProxyGrid(
        grid=grid, active=active, node_rest=rest, moved=piece.vertices[moved_local], W=None,
        normal=flat.normal, method=flat.method, uv=flat.uv, piece=piece, edge=edge,
        node_normal=node_normal, lift_uv=flat.lift_uv, lift_faces=flat.lift_faces,
        lift_values=flat.lift_values, metric=metric, node_location=loc,
        load_edge="node" if REGIONS[region].square else "cell",
    )
