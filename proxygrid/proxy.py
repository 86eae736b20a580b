"""Steps 2 to 6 of the pipeline: a piece flattened to (u,v), its proxy grid, active nodes, load and W."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp

import transfer

from .flatten import flatten
from .model import ForceState
from .region import Piece, PreparedMesh
from .shapes import Shape, distance_to_segment, sample_spheres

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


def edge_fractions(
    rest: np.ndarray, active: np.ndarray, centers: np.ndarray, radii: np.ndarray, shapes=None
) -> np.ndarray:
    """Where the surface leaves the spheres along each stencil ray from an active node (issue 8).

    For an active node A and a ray of ``solver.RAYS`` whose first node B is fixed, theta in (0, 1] is
    the fraction of the way from A's rest position to B's at which the chord leaves the spheres that
    hold A (the largest exit among them, so the union's edge). Where B lies off the patch, the chord
    is continued from the node behind A; where that fails too (or the chord never leaves), theta is
    1: the plain rule, clamped at B. NaN elsewhere (never read).
    """
    from solver import RAYS

    m, n = active.shape
    edge = np.full((m, n, len(RAYS)), np.nan)
    ii, jj = np.nonzero(active)
    for r, (di, dj) in enumerate(RAYS):
        fixed = ~active[ii + di, jj + dj]
        p, q = ii[fixed], jj[fixed]
        a = rest[p, q]
        b = rest[p + di, q + dj].copy()
        # B off the patch (its outer ring ends just past the sphere): continue the chord from the
        # node behind A, so the edge found does not depend on how far the mesh's faces reach
        off = ~np.isfinite(b).all(axis=1)
        if off.any():
            bi, bj = np.clip(p[off] - di, 0, m - 1), np.clip(q[off] - dj, 0, n - 1)
            b[off] = 2 * a[off] - rest[bi, bj]
        d = b - a
        theta = _sphere_exits(a, d, centers, radii) if shapes is None else _capsule_exits(a, d, shapes)
        off = ~np.isfinite(b).all(axis=1)
        theta = np.where(off | ~np.isfinite(theta), 1.0, theta)
        edge[p, q, r] = np.clip(theta, 1e-12, 1.0)
    return edge


def inside_scale(points: np.ndarray, faces: np.ndarray, uv: np.ndarray, shapes) -> float:
    """The factor that gives the part of the surface inside the shapes its 3D area in (u,v).

    A conformal map's scale varies over the patch, and the patch's outer ring of faces (those with
    only some vertices inside) reaches farther out on a coarse mesh than on a fine one; matching the
    areas of the part inside the region, rather than of the whole patch, keeps the map's scale where
    the plate is the same whatever the mesh density. Faces with all three vertices inside count
    whole, faces with none not at all (the shapes are convex, or unions of convex ones), and faces
    across the edge by the share of barycentric samples inside.
    """
    from .shapes import inside_any

    tri = points[faces]
    a3 = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    q = uv[faces]
    d1, d2 = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    a2 = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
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


def _sphere_exits(a: np.ndarray, d: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """For chords a + t d starting inside some spheres, the largest among those spheres of the t
    where the chord leaves it (exact: the larger root of the quadratic), 0 where none holds a."""
    theta = np.zeros(len(a))
    A = np.einsum("ij,ij->i", d, d)
    for c, rad in zip(centers, radii, strict=True):
        f = a - c
        B = 2 * np.einsum("ij,ij->i", f, d)
        C = np.einsum("ij,ij->i", f, f) - rad * rad
        disc = B * B - 4 * A * C
        ok = (C < 0) & (A > 0) & (disc >= 0)  # a inside this sphere, the chord's end finite
        t = np.zeros(len(a))
        t[ok] = (-B[ok] + np.sqrt(disc[ok])) / (2 * A[ok])
        theta = np.maximum(theta, t)
    return theta


def _capsule_exits(a: np.ndarray, d: np.ndarray, shapes, iterations: int = 40) -> np.ndarray:
    """For chords a + t d (t in [0, 1]) starting inside some capsules, the largest among those
    capsules of the first t where the chord leaves it (1 if it does not), by bisection."""
    best = np.zeros(len(a))
    for sh in shapes:
        inside = distance_to_segment(a, sh.a, sh.b) < sh.radius
        if not inside.any():
            continue
        a_in, d_in = a[inside], d[inside]
        lo, hi = np.zeros(len(a_in)), np.ones(len(a_in))
        out_at_end = distance_to_segment(a_in + d_in, sh.a, sh.b) >= sh.radius
        for _ in range(iterations):
            mid = (lo + hi) / 2
            out = distance_to_segment(a_in + mid[:, None] * d_in, sh.a, sh.b) >= sh.radius
            hi = np.where(out, mid, hi)
            lo = np.where(out, lo, mid)
        t = np.where(out_at_end, (lo + hi) / 2, 1.0)
        best[inside] = np.maximum(best[inside], t)
    return best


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
    fl = flatten(points, piece.faces, center=anchor, method=projection, u_axis=u_axis, spheres=balls)
    uv = fl.uv
    if region == "sphere" and fl.method in AREA_SCALED:
        uv = uv * inside_scale(points, fl.faces, uv, shapes)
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
        inside_uv = uv[piece.inside]
        farthest = float(np.linalg.norm(inside_uv, axis=1).max()) if inside_uv.size else 0.0
        half = max(float(reach.max()), farthest)
        h, n = grid_size(half, resolution, spacing)
    origin = np.full(2, -(n - 1) / 2 * h)
    grid = transfer.Grid(origin=origin, h=h, shape=(n, n))

    # lift every node to the surface through the piece's own triangles
    nodes = grid.node_uv().reshape(-1, 2)
    loc = transfer.locate_points(nodes, uv, fl.faces)
    rest = np.full((n * n, 3), np.nan)
    tri = points[fl.faces[loc.face[loc.inside]]]
    rest[loc.inside] = np.einsum("pk,pkd->pd", loc.bary[loc.inside], tri)
    rest = rest.reshape(n, n, 3)
    # each node's outward normal: the area-weighted vertex normals (in the mesh's own winding)
    # interpolated at the node, so the field is smooth across faces
    pf = piece.faces
    fn = np.cross(points[pf[:, 1]] - points[pf[:, 0]], points[pf[:, 2]] - points[pf[:, 0]])
    vn = np.zeros_like(points)
    for k in range(3):
        np.add.at(vn, pf[:, k], fn)
    corners = vn[piece.faces[loc.face[loc.inside]]]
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
        moved_local = np.flatnonzero(piece.inside)
        edge = edge_fractions(rest, active, centers, radii, shapes=shapes if lines else None)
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
    )
