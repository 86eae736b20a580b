"""Steps 2 to 6 of the pipeline: a piece flattened to (u,v), its proxy grid, active nodes, load and W."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp

import transfer

from .clip import SplitPatch, split_patch
from .flatten import flatten
from .topology import face_adjacency as _adjacency, n_pieces as _n_pieces
from .model import ForceState
from .region import Piece, PreparedMesh
from .shapes import Shape, chord_exits, distance_to_segment, inside_any, sample_spheres
from .topology import border_loops

Projection = Literal["conformal", "planar", "boundary-first"]
RegionKind = Literal["sphere", "box"]

#: The maps whose scale is set by area (the planar projection keeps lengths in its plane; the
#: boundary-first map keeps them where the surface leaves the sphere): for a sphere region they are
#: scaled so that the part of the surface inside the region keeps its area.
AREA_SCALED = ("conformal", "mean-value")
#: Barycentric samples per side of a face that crosses the region's edge, to measure how much of it
#: lies inside.
INSIDE_SAMPLES = 8

#: Relative tolerance (of h) for a lattice vertex sitting on the box's edge to count as inside.
BOX_EDGE_TOL = 1e-9
#: A node whose rest position lies within this relative distance of a sphere's surface counts as on
#: it, so that round-off (which differs between projections) never decides whether it is active.
SPHERE_EDGE_TOL = 1e-9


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
    W : (r, M*N) csr_matrix
        Barycentric map from grid nodes to the moved vertices: d = W Q.
    normal : (3,) float
        The region's normal (slopes act along it).
    method : str
        The flattening actually used.
    uv : (p, 2) float
        The piece's vertices in (u,v).
    piece : Piece
    edge : (M, N, 8) float or None
        Where the region's edge really is (sphere regions): for an active node and each stencil ray
        of ``solver.RAYS`` whose first node is fixed, the fraction of the step at which the surface
        leaves the sphere (NaN elsewhere); None for the box. ``solver`` clamps at that true edge.
    node_normal : (M, N, 3) float
        Each node's outward unit normal (the mesh's area-weighted vertex normals, in its winding,
        interpolated at the node; NaN off the patch): the direction of a "radial" force's load.
    """

    grid: transfer.Grid
    active: np.ndarray
    node_rest: np.ndarray
    moved: np.ndarray
    W: sp.csr_matrix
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
        """The (M, N, 3) pressure on the active nodes within a force radius of the center:
        magnitude times direction, or along each node's own outward normal for a radial force. A
        line force spreads its load along the segment as the superposition of sphere forces all
        along it: magnitude times the length of the segment within the force radius of the node
        over the ball's diameter (1 on the segment's middle, falling to 0 at the capsule's edge)."""
        m, n = self.grid.shape
        f = np.zeros((m, n, 3))
        for s in forces:
            if s.magnitude == 0:
                continue
            if s.end is None:
                dist = np.linalg.norm(self.node_rest - s.center, axis=2)
                weight = 1.0
            else:
                dist = distance_to_segment(self.node_rest, *s.segment)
                weight = line_weight(self.node_rest, *s.segment, s.force_radius)
            hit = self.active & (dist <= s.force_radius * (1 + SPHERE_EDGE_TOL))  # NaN rest positions compare False
            if s.end is not None:
                hit &= weight > 0
                weight = weight[hit][:, None]
            if s.kind == "radial":
                f[hit] += s.magnitude * weight * self.node_normal[hit]
            else:
                f[hit] += s.magnitude * weight * s.direction
        return f


def edge_fractions(rest: np.ndarray, active: np.ndarray, lift, shapes) -> np.ndarray:
    """Where the surface leaves the region along each stencil ray from an active node (issue 8).

    For an active node A and a ray of ``solver.RAYS`` whose first node B is fixed, theta in (0, 1]
    is the fraction of the step from A to B at which the surface leaves the region. Where B lies on
    the patch, that is where the chord from A's rest position to B's leaves the shapes (spheres or
    capsules) that hold A (`shapes.chord_exits`: the largest exit among them, so the union's edge). Where B lies off the
    patch, the step is followed in (u,v) to where it leaves the surface or the region, whichever
    comes first (`_surface_exits`): so a hole in the mesh, or its border, inside the sphere clamps
    where the surface really ends. ``lift`` is (node_uv (M, N, 2), the patch's (u,v), its border
    edges (`border_edges`), a function from (u,v) points to their rest positions (NaN off the
    patch), and the number of the piece's own vertices: those numbered after are cut points).
    Where no exit is found theta is 1: the plain rule, clamped at B. NaN elsewhere (never read).
    """
    from solver import RAYS

    node_uv, *patch = lift

    def region_exit(a0: np.ndarray, d0: np.ndarray) -> np.ndarray:
        return chord_exits(a0, d0, shapes)

    m, n = active.shape
    edge = np.full((m, n, len(RAYS)), np.nan)
    ii, jj = np.nonzero(active)
    rays = np.array(RAYS)
    # every (active node, ray) whose first node is fixed, all rays at once
    k, r = np.nonzero(~active[ii[:, None] + rays[:, 0], jj[:, None] + rays[:, 1]])
    p, q = ii[k], jj[k]
    pb, qb = p + rays[r, 0], q + rays[r, 1]
    a, b = rest[p, q], rest[pb, qb]
    off = ~np.isfinite(b).all(axis=1)
    theta = np.ones(len(a))
    on = ~off
    theta[on] = region_exit(a[on], b[on] - a[on])
    if off.any():
        theta[off] = _surface_exits(node_uv[p[off], q[off]], node_uv[pb[off], qb[off]], a[off], patch, region_exit)
    theta = np.where(np.isfinite(theta), theta, 1.0)
    edge[p, q, r] = np.clip(theta, 1e-12, 1.0)
    return edge


def _surface_exits(a: np.ndarray, b: np.ndarray, a_rest: np.ndarray, lift, region_exit) -> np.ndarray:
    """Fraction of the (u,v) step from a (on the surface, inside the region) to b (off the patch)
    where it leaves the surface or the region, whichever comes first.

    The step leaves the patch where it first crosses one of the patch's border edges (exact, in
    (u,v)); the point just before is lifted to X. If the chord from a's rest position to X leaves
    the region before X, that exit is the edge. If the border crossed is the region's own edge (a
    piece cut at it, `proxygrid.clip`: an edge between two cut points, which lie on the sphere while
    the edge between them is a chord just inside), the edge is where that chord carried on leaves
    the region (exact on a flat piece, and not dependent on how long the mesh's edges are).
    Otherwise the surface ends first (a hole or the mesh's own border inside the region) and the
    crossing is the edge.
    """
    uv, border, to_rest, n_real = lift
    t_patch, cut_edge = _border_crossings(a, b, uv, border, n_real)
    x = to_rest(a + (t_patch * (1.0 - 1e-9))[:, None] * (b - a))
    theta = t_patch.copy()
    ok = np.flatnonzero(np.isfinite(x).all(axis=1))
    if ok.size:
        # the chord to X carried on to twice its length: where it leaves, as a fraction of A to X
        s = 2.0 * region_exit(a_rest[ok], 2.0 * (x[ok] - a_rest[ok]))
        good = np.isfinite(s) & (s > 0)
        use = good & ((s < 1) | cut_edge[ok])
        theta[ok[use]] = np.minimum(s[use] * t_patch[ok[use]], 1.0)
    return theta


def border_edges(faces: np.ndarray, n_points: int) -> np.ndarray:
    """(e, 2) the edges used by one face only (the triangulation's border), each once."""
    a = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]]).astype(np.int64)
    b = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]]).astype(np.int64)
    keys = np.sort(np.minimum(a, b) * n_points + np.maximum(a, b))
    single = np.ones(len(keys), dtype=bool)
    same = keys[1:] == keys[:-1]
    single[1:] &= ~same
    single[:-1] &= ~same
    k = keys[single]
    return np.column_stack([k // n_points, k % n_points])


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
        cKDTree((p + q) / 2), (half_seg + half_edge) * (1 + 1e-9), output_type="ndarray"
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


def inside_scale(points: np.ndarray, faces: np.ndarray, uv: np.ndarray, shapes=None) -> float:
    """The factor that gives the part of the surface inside the shapes its 3D area in (u,v).

    Without shapes, every face counts whole: the faces are the part inside already (a piece cut
    at the region's edge, `proxygrid.clip`), and the factor is exact.

    A conformal map's scale varies over the patch, and the patch's outer ring of faces (those with
    only some vertices inside) reaches farther out on a coarse mesh than on a fine one; matching the
    areas of the part inside the region, rather than of the whole patch, keeps the map's scale where
    the plate is the same whatever the mesh density. Faces with all three vertices inside count
    whole, faces with none not at all (the shapes are convex, or unions of convex ones), and faces
    across the edge by the share of barycentric samples inside.
    """

    tri = points[faces]
    a3 = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    q = uv[faces]
    d1, d2 = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    a2 = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    if shapes is None:
        num, den = float(a3.sum()), float(a2.sum())
        return float(np.sqrt(num / den)) if num > 0 and den > 0 else 1.0
    corner = inside_any(points, shapes)[faces]
    frac = corner.all(axis=1).astype(float)
    cross = np.flatnonzero(corner.any(axis=1) & ~corner.all(axis=1))
    if cross.size:
        k = INSIDE_SAMPLES
        ij = np.array([(i, j) for i in range(k) for j in range(k - i)], dtype=float) + 1.0 / 3.0
        bary = np.column_stack([ij[:, 0] / k, ij[:, 1] / k, 1.0 - ij.sum(axis=1) / k])
        samples = np.einsum("sk,fkd->fsd", bary, tri[cross]).reshape(-1, 3)
        frac[cross] = inside_any(samples, shapes).reshape(len(cross), -1).mean(axis=1)
    num, den = float((a3 * frac).sum()), float((a2 * frac).sum())
    return float(np.sqrt(num / den)) if num > 0 and den > 0 else 1.0


def _surface_at(x: np.ndarray, uv: np.ndarray, faces: np.ndarray, points: np.ndarray):
    """(Location, (len(x), 3) rest positions): (u,v) points lifted to the surface through the
    faces, by barycentric interpolation (NaN where no face holds a point)."""
    loc = transfer.locate_points(x, uv, faces)
    rest = np.full((len(x), 3), np.nan)
    rest[loc.inside] = np.einsum("pk,pkd->pd", loc.bary[loc.inside], points[faces[loc.face[loc.inside]]])
    return loc, rest


def _inside_part(points: np.ndarray, piece: Piece, shapes) -> SplitPatch | None:
    """The piece cut at the region's edge (`proxygrid.clip`), or None where that is not possible
    or not needed: no face crosses the edge, or the part inside is not one piece through edges
    (two lobes joined only outside the region keep their common flattening)."""
    # inside by position: a vertex that another piece moves still belongs to this piece's surface
    inside = inside_any(points, shapes)
    corner = inside[piece.faces]
    if corner.all() or not corner.any(axis=1).all():
        return None
    split = split_patch(points, piece.faces, inside, shapes)
    if _n_pieces(_adjacency(split.inside_faces), len(split.inside_faces)) != 1:
        return None
    return split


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


def line_weight(points: np.ndarray, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """The length of the segment a-b inside the ball of ``radius`` around each point, over 2 radius."""
    d = b - a
    length = float(np.linalg.norm(d))
    if length == 0.0:
        return (np.linalg.norm(points - a, axis=-1) < radius).astype(float)
    e = d / length
    rel = points - a
    t0 = rel @ e
    y2 = np.einsum("...i,...i->...", rel, rel) - t0 * t0
    with np.errstate(invalid="ignore"):
        half = np.sqrt(np.maximum(radius * radius - y2, 0.0))
    chord = np.clip(t0 + half, 0.0, length) - np.clip(t0 - half, 0.0, length)
    return np.where(np.isfinite(chord), chord, 0.0) / (2.0 * radius)


def grid_size(half_width: float, resolution: int | None, spacing: float | None) -> tuple[float, int]:
    """(h, nodes per side) for a square of half-width ``half_width`` plus one node on every side.

    With ``resolution`` nodes per side, h = 2 W / (resolution - 3). With ``spacing`` h, the node count
    is odd so that a node sits on the center: 2 ceil(W / h) + 3.
    """
    if spacing is not None:
        h = float(spacing)
        return h, 2 * int(math.ceil(half_width / h - 1e-9)) + 3
    return 2.0 * half_width / (resolution - 3), int(resolution)


def box_grid_size(radius: float, resolution: int | None, spacing: float | None) -> tuple[float, int]:
    """(h, nodes per side) of the box region: the square [-R, R]^2 itself, its border the fixed ring.

    With ``resolution`` n, h = 2 R / (n - 1); with ``spacing`` h, the square grows to the next whole
    number of steps, 2 ceil(R / h) + 1 nodes, so a node sits on the center.
    """
    if spacing is not None:
        h = float(spacing)
        return h, 2 * int(math.ceil(radius / h - 1e-9)) + 1
    return 2.0 * radius / (resolution - 1), int(resolution)


def build_proxy(
    prep: PreparedMesh,
    piece: Piece,
    forces: list[ForceState],
    *,
    resolution: int | None = 33,
    spacing: float | None = None,
    projection: Projection = "conformal",
    region: RegionKind = "sphere",
    u_axis: np.ndarray | None = None,
    timings: dict[str, float] | None = None,
) -> ProxyGrid:
    """Flatten a piece, lay the proxy grid over it, lift the nodes and build W (DESIGN.md steps 2-6).

    Parameters
    ----------
    prep : PreparedMesh
    piece : Piece
    forces : list of ForceState
        The forces of the group that owns this piece (their spheres overlap).
    resolution, spacing : int or None, float or None
        Nodes per side, or the grid spacing h (spacing wins when given).
    projection : {"conformal", "planar", "boundary-first"}
    region : {"sphere", "box"}
    u_axis : (3,) float, optional
    timings : dict, optional
        Seconds spent are added under "projection" (the flattening) and "grid" (the rest).

    Returns
    -------
    ProxyGrid
    """
    start = time.perf_counter()
    points = prep.vertices[piece.vertices]
    centers = np.array([s.center for s in forces])
    radii = np.array([s.deform_radius for s in forces])
    lines = any(s.end is not None for s in forces)
    shapes = [Shape(*s.segment, float(s.deform_radius)) for s in forces]
    mids = np.array([(sh.a + sh.b) / 2 for sh in shapes])
    # centred on the forces that push (a moving force's wake spheres have magnitude 0), so the grid
    # moves with the force rather than with its wake
    pushing = np.array([s.magnitude != 0 for s in forces])
    anchor = mids[pushing].mean(axis=0) if pushing.any() else mids.mean(axis=0)
    if region != "sphere":
        balls = None
    elif lines:
        parts = [sample_spheres(sh, sh.radius / 8) for sh in shapes]
        balls = (np.concatenate([c for c, _ in parts]), np.concatenate([np.full(len(c), r) for c, r in parts]))
    else:
        balls = (centers, radii)
    split = None
    if region == "sphere" and projection != "boundary-first":
        split = _inside_part(points, piece, shapes)
    if split is None:
        fl = flatten(points, piece.faces, center=anchor, method=projection, u_axis=u_axis, spheres=balls)
        uv, lift_uv, lift_faces = fl.uv, fl.uv, fl.faces
        lift_points, to_lift = points, None
        if region == "sphere" and fl.method in AREA_SCALED:
            uv = lift_uv = uv * inside_scale(points, fl.faces, uv, shapes)
    else:
        # the part inside flattened on its own, its border on the region's edge whatever the mesh
        fl = flatten(split.points, split.inside_faces, center=anchor, method=projection, u_axis=u_axis, spheres=balls)
        flat = fl.uv
        # nodes lift through the part inside only, so the patch's border is the region's edge;
        # the piece's vertices outside get (u,v) by carrying their cut edges on (not used to lift)
        lift_faces = fl.faces
        if fl.method in AREA_SCALED:
            flat = flat * inside_scale(split.points, lift_faces, flat)
        lift_uv = split.extend(flat, len(points))
        lift_points, to_lift = split.points, split.values(len(points))
        uv = lift_uv[: len(points)]
    flattened = time.perf_counter()
    # each force center's (u,v): that of its nearest piece vertex, shifted by the in-plane offset
    if lines:
        ends = np.concatenate([np.array([sh.a for sh in shapes]), np.array([sh.b for sh in shapes])])
        near_ends = np.argmin(np.linalg.norm(points[None, :, :] - ends[:, None, :], axis=2), axis=1)
        offsets = np.linalg.norm(uv[near_ends], axis=1).reshape(2, -1).max(axis=0)
        nearest = None
    else:
        nearest = np.argmin(
            np.linalg.norm(points[None, :, :] - centers[:, None, :], axis=2), axis=1
        ) if len(forces) > 1 else None
    if region == "box":
        # the thesis's rectangle: the square bounding the disc is the grid, clamped on its border,
        # so the plate is the same whatever the resolution
        h, n = box_grid_size(float(radii.max()), resolution, spacing)
        half = (n - 1) / 2 * h
    else:
        reach = radii
        if nearest is not None:
            reach = radii + np.linalg.norm(uv[nearest], axis=1)
        elif lines:
            reach = radii + offsets
        # the part inside reaches the region's edge (its cut points), not only its vertices
        inside_uv = uv[piece.inside] if split is None else lift_uv[np.unique(lift_faces)]
        farthest = float(np.linalg.norm(inside_uv, axis=1).max()) if inside_uv.size else 0.0
        half = max(float(reach.max()), farthest)
        h, n = grid_size(half, resolution, spacing)
    origin = np.full(2, -(n - 1) / 2 * h)
    grid = transfer.Grid(origin=origin, h=h, shape=(n, n))

    # lift every node to the surface through the piece's own triangles
    nodes = grid.node_uv().reshape(-1, 2)
    loc, rest = _surface_at(nodes, lift_uv, lift_faces, lift_points)
    rest = rest.reshape(n, n, 3)
    # each node's outward normal: the area-weighted vertex normals (in the mesh's own winding)
    # interpolated at the node, so the field is smooth across faces
    pf = piece.faces
    fn = np.cross(points[pf[:, 1]] - points[pf[:, 0]], points[pf[:, 2]] - points[pf[:, 0]])
    vn = np.column_stack(
        [np.bincount(pf.ravel(), weights=np.repeat(fn[:, d], 3), minlength=len(points)) for d in range(3)]
    )
    if to_lift is not None:
        vn = to_lift @ vn
    corners = vn[lift_faces[loc.face[loc.inside]]]
    nn = np.einsum("pk,pkd->pd", loc.bary[loc.inside], corners)
    node_normal = np.full((n * n, 3), np.nan)
    node_normal[loc.inside] = nn / np.maximum(np.linalg.norm(nn, axis=1, keepdims=True), np.finfo(float).tiny)
    node_normal = node_normal.reshape(n, n, 3)

    ring = np.zeros((n, n), dtype=bool)
    ring[1:-1, 1:-1] = True
    edge = None
    if region == "box":
        active = ring
        box = np.abs(uv).max(axis=1) < half - BOX_EDGE_TOL * h
        moved_local = np.flatnonzero(box)
    else:
        if lines:
            dist = np.stack([distance_to_segment(rest, sh.a, sh.b) for sh in shapes], axis=2)
        else:
            dist = np.linalg.norm(rest[:, :, None, :] - centers[None, None, :, :], axis=3)
        active = ring & np.any(dist < radii * (1 - SPHERE_EDGE_TOL), axis=2)
        border = border_edges(lift_faces, len(lift_uv))
        if split is not None:
            active = _hold_small_loops(active, split, border, lift_uv, grid)
        moved_local = np.flatnonzero(piece.inside)

        # the points the edge search lifts lie just inside the border: look in the faces that
        # touch it first (a few percent of the patch), then in all for any not found there
        on_border = np.zeros(len(lift_uv), dtype=bool)
        on_border[border] = True
        border_faces = lift_faces[on_border[lift_faces].any(axis=1)]

        def to_rest(x: np.ndarray) -> np.ndarray:
            at, out = _surface_at(x, lift_uv, border_faces, lift_points)
            miss = np.flatnonzero(~at.inside)
            if miss.size:
                out[miss] = _surface_at(x[miss], lift_uv, lift_faces, lift_points)[1]
            return out

        lift = (grid.node_uv(), lift_uv, border, to_rest, len(points))
        edge = edge_fractions(rest, active, lift, shapes)
    W = transfer.barycentric_matrix(uv[moved_local], grid)
    if timings is not None:
        timings["projection"] = timings.get("projection", 0.0) + (flattened - start)
        timings["grid"] = timings.get("grid", 0.0) + (time.perf_counter() - flattened)
    return ProxyGrid(
        grid=grid,
        active=active,
        node_rest=rest,
        moved=piece.vertices[moved_local],
        W=W,
        normal=fl.normal,
        method=fl.method,
        uv=uv,
        piece=piece,
        edge=edge,
        node_normal=node_normal,
        lift_uv=lift_uv,
        lift_faces=lift_faces,
        lift_values=to_lift,
    )
