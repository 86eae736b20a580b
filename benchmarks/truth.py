"""A grid-free reference for the clamped surface plate (issue 28): the truth proxygrid is judged by.

    python -m benchmarks.truth [--quick]

prints the validation table: the flat disc (two loads), the spherical cap, and two sites on the shared
bunny (its back, and the top of its head), each with its levels, observed rate, extrapolated peak and
uncertainty, and proxygrid's peak and field error against it at 33, 65 and 129 nodes.

The problem (DESIGN.md, "The PDE" and "From mesh to grid and back"), for one point force
-------------------------------------------------------------------------------------------
On the piece of the surface under the force (the patch's faces, those with a vertex strictly inside
the deformation sphere, split into pieces through manifold edges, `proxygrid.topology.manifold_pieces`;
the piece holding the patch vertex nearest the center), its part Omega inside the sphere::

    D (Delta_LB)^2 w = q,   q(x) = magnitude where |x - center| <= force_radius (3D distance), else 0,
    w = dw/dn = 0 on the border of Omega: where the surface leaves the sphere, and the mesh's own open
    borders (and the piece's other borders) inside it.

w is the displacement along the force direction: proxygrid solves the componentwise problem with the
load magnitude times direction on its nodes within the force radius (`ProxyGrid.load`), so the dot of
its displacement with the unit direction solves exactly this scalar problem; the direction plays no
other part here. D = b = d, c = 2 D: the isotropic plate (anything else is refused).

Refinement and the region at each level
---------------------------------------
Level k is the piece midpoint-subdivided k times (1 to 4, no smoothing): the same polyhedron, finer,
and the piece's own vertices are vertices of every level (the fields are compared there). At each
level the subdivided piece is cut exactly at the sphere (`cut_at_sphere`): every edge from an inside
vertex to an outside one is cut where it crosses the sphere, the same point for both of its faces, and
each face keeps its part inside. The border of the discrete region lies on the sphere's curve on the
polyhedron at the level's own spacing (a chordal error O(h^2), where a rule on vertices, "w = 0
outside", has an erratic O(h) one).

The plate: the quadratic mixed (Ciarlet-Raviart) method (the default, ``method="p2"``)
------------------------------------------------------------------------------------
Continuous piecewise quadratics (values at the vertices and the edge midpoints) on the flat faces of
the cut region, V all of them and V0 those zero at the border's vertices and edge midpoints; find
the moment m in V and w in V0 with, for all mu in V and v in V0::

    int m mu + int grad w . grad mu = 0        (m = Delta w)
    int grad m . grad v = -int q v / D          (Delta m = q / D)

that is [[M, S_f], [S_f', 0]] [m; w_f] = [0; -b_f / D] with the consistent quadratic mass M and
stiffness S (`p2_matrices`). The first equation is tested with the border's functions too, which
is what imposes the clamp's slope dw/dn = 0 (dropping them would give the simply supported plate).
Only the Laplacian of w appears, as in D (Delta_LB)^2 w = q, and everything is intrinsic to the flat
faces (gradients of barycentric coordinates in each face's plane): the polyhedron's curvature enters
through its vertex cones as it does for the cotangent Laplacian. (A C0 interior penalty form, which
penalises jumps of dw/dn across edges, was tried and rejected: it makes w nearly C1 across every
hinge, which at a cone vertex pins the gradient, so under flat subdivision it drifts slowly to a
stiffer plate than the surface's: with one cone on a flat disc its observed order fell level by level,
1.7, 1.4, 1.2, 0.7 % below the two mixed methods, and on the bunny's back it is 1.7 % stiffer.) The load
b_k = int q phi_k is exact on faces wholly inside the force ball and a 256-point rule on the faces
the force sphere crosses. The saddle-point system is factored whole (`saddle_solve`). Observed:
second order in h, from below (the flat disc 1.6 to 2.0; curved meshes 1.6 to 2.7 over levels 0 to
2), and on curved meshes a first-order tail of small size once that has gone (see below).

The issue's method, kept for comparison (``method="p1"``): the mixed cotangent bilaplacian
D (L' M^-1 L)_ff w_f = b_f, L the cotangent stiffness, M the lumped (barycentric) mass, w = 0 on the
cut border with the border's rows of L kept (the same clamp, lumped). It converges to the same
limit, but its border error is first order, erratic (it depends on how the sphere cuts each level's
triangles) and of the opposite sign to its interior error: on the levels affordable here its peaks
are often not monotone and its observed order is no guide.

Levels and extrapolation
------------------------
The peak of a level is its value of largest magnitude over the piece's own vertices inside the sphere.
The observed order from the last three levels p = log2((P1 - P2) / (P2 - P3)); the peak and the field
are Richardson-extrapolated with it, w_inf = w_L + (w_L - w_{L-1}) / (2^p - 1). The uncertainty is the
grid convergence index with Roache's safety factor 1.25, 1.25 |P_L - P_{L-1}| / (2^p' - 1), at p' =
min(p, 1): on a curved polyhedron both methods end at first order, the solution having a weak
singularity at every vertex whose angles do not sum to 2 pi (a cone), with a coefficient that grows
with the angle defects; with the quadratic method that tail shows only once the second-order part has
gone (the bunny's back: rates 2.6 then 0.9 over levels 0 to 3; the flat disc has no cones and stays at
2). With four levels or more the change of the extrapolated peak when the last level is added counts
too, whichever is larger. Where the observed order is outside [0.5, 4] (the levels are not
asymptotic) the extrapolation uses the method's nominal order (2, or 1 for "p1"), ``asymptotic`` is
False and the uncertainty is twice the larger of the last two changes. ``field_uncertainty`` is the
same rule's largest value over the vertices.

Nothing here uses a grid, a flattening or proxygrid's solver; proxygrid serves to load meshes and for
the piece's face adjacency (`proxygrid.topology`), and is called only to be compared
(`proxygrid_error`). Validation: tests/test_truth.py and `main` (the flat clamped disc q a^4 / 64 D,
the patch-loaded disc of Timoshenko and Woinowsky-Krieger section 18, the clamped spherical cap of
tests/_plate_reference.py, a mesh and its subdivision, the bunny).
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._common import along, errors_against, signed_peak, welded_displacement
from .study_cap import plate_reference

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / ".." / "shared" / "meshes"
BUNNY = MESHES / "stanford-bunny.obj"

METHODS = ("p2", "p1")
#: Barycentric points of the load's quadrature on the faces the force sphere crosses: the centroids
#: of the 16 x 16 regular split of the triangle (256 equal weights).
_LOAD_SPLIT = 16
#: The cut never places a point closer than this fraction of its edge to the edge's inside end.
_CUT_MIN = 1e-9
#: The order each method converges at, used when the observed one is outside _ORDER_BAND.
_NOMINAL_ORDER = {"p2": 2.0, "p1": 1.0}
_ORDER_BAND = (0.5, 4.0)
#: The grid convergence index's safety factor (Roache, for three levels or more).
_SAFETY = 1.25
#: Parts of at most this many unknowns end the nested dissection.
_ND_LEAF = 128


# ------------------------------------------------------------------ the result
@dataclass(eq=False)
class Truth:
    """The reference solution of one force's clamped plate, on the piece under it.

    Attributes
    ----------
    vertices : (k,) int
        Welded ids (into the input mesh) of the piece's vertices strictly inside the sphere: the
        vertices that move. Every field below is on them, in this order.
    levels : tuple of int
        The subdivision levels solved (consecutive).
    method : str
        "p2" or "p1".
    w : (len(levels), k) float
        The displacement along the force direction at those vertices on each level.
    peaks : (len(levels),) float
        Each level's value of largest magnitude over ``vertices``.
    rate : float
        The observed order in h from the last three levels (NaN with fewer than three levels, or
        where their differences change sign).
    order_used : float
        The order the extrapolation used: ``rate``, or the method's nominal order where ``rate`` is
        outside [0.5, 4].
    asymptotic : bool
        The observed order lies in [0.5, 4]: the levels behave as the extrapolation assumes.
    extrapolated : (k,) float
        The Richardson-extrapolated field.
    peak : float
        The extrapolated peak.
    uncertainty : float
        An estimate of |peak - exact peak| (see the module docstring).
    field_uncertainty : float
        The largest such estimate over the vertices (the grid convergence index of each).
    peak_vertex : int
        Welded id of the vertex where the finest level peaks.
    sizes : list of dict
        Per level: ``vertices`` and ``faces`` of the cut region and ``unknowns``.
    seconds : list of dict
        Per level: ``build`` (subdivide, cut, assemble) and ``solve`` (order, factor, solve).
    """

    vertices: np.ndarray
    levels: tuple[int, ...]
    method: str
    w: np.ndarray
    peaks: np.ndarray
    rate: float
    order_used: float
    asymptotic: bool
    extrapolated: np.ndarray
    peak: float
    uncertainty: float
    field_uncertainty: float
    peak_vertex: int
    sizes: list[dict] = field(default_factory=list)
    seconds: list[dict] = field(default_factory=list)

    @property
    def relative_uncertainty(self) -> float:
        return abs(self.uncertainty / self.peak) if self.peak else math.inf

    @property
    def total_seconds(self) -> float:
        return float(sum(s["build"] + s["solve"] for s in self.seconds))

    def at(self, welded: np.ndarray) -> np.ndarray:
        """The extrapolated field at welded vertex ids (0 at those that do not move)."""
        welded = np.asarray(welded, dtype=np.int64)
        if self.vertices.size == 0:
            return np.zeros(welded.shape)
        pos = np.minimum(np.searchsorted(self.vertices, welded), len(self.vertices) - 1)
        return np.where(self.vertices[pos] == welded, self.extrapolated[pos], 0.0)

    def displacement(self, direction: Any) -> np.ndarray:
        """(k, 3) the extrapolated displacement of ``vertices``: w times the unit direction."""
        d = np.asarray(direction, float)
        return self.extrapolated[:, None] * (d / np.linalg.norm(d))[None, :]


# ------------------------------------------------------------------ refinement and the cut
def _edge_keys(faces: np.ndarray, n: int) -> np.ndarray:
    """(3m,) one int64 per face edge (corner j to j+1, j = 0, 1, 2 in blocks), min * n + max."""
    a = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]]).astype(np.int64)
    b = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]]).astype(np.int64)
    return np.minimum(a, b) * n + np.maximum(a, b)


def subdivide(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat midpoint subdivision (every triangle into four, in its winding, no smoothing): the same
    polyhedron. The input's vertices keep their ids; the edge midpoints follow."""
    n, m = len(points), len(faces)
    uniq, inverse = np.unique(_edge_keys(faces, n), return_inverse=True)
    a, b = uniq // n, uniq % n
    m01, m12, m20 = (n + inverse.reshape(3, m)).astype(faces.dtype)
    v0, v1, v2 = faces.T
    out = np.concatenate([
        np.column_stack([v0, m01, m20]),
        np.column_stack([m01, v1, m12]),
        np.column_stack([m20, m12, v2]),
        np.column_stack([m01, m12, m20]),
    ])
    return np.vstack([points, 0.5 * (points[a] + points[b])]), out


def cut_at_sphere(points: np.ndarray, faces: np.ndarray, center: np.ndarray, radius: float):
    """The part of the triangles strictly inside the sphere, cut exactly where their edges leave it.

    A face with one corner inside keeps the triangle from it to its two cut points, a face with two
    the quadrilateral of those and their two cut points (two triangles), each in the face's winding;
    each crossing edge is cut once, at the same point for both of its faces.

    Returns
    -------
    (P, F, keep) : the cut triangulation's points (the inside vertices in order, then the cut points),
        its faces, and (len(points),) int: each input vertex's id in P (-1 for those outside).
    """
    inside = np.linalg.norm(points - center, axis=1) < radius
    count = inside[faces].sum(axis=1)
    whole = faces[count == 3]
    cross = faces[(count == 1) | (count == 2)]
    cin = inside[cross]
    one = cin.sum(axis=1) == 1
    # turn each crossing face so its pattern is (in, out, out) or (in, in, out)
    first = np.where(one, np.argmax(cin, axis=1), (np.argmin(cin, axis=1) + 1) % 3)
    tri = np.take_along_axis(cross, (first[:, None] + np.arange(3)[None, :]) % 3, axis=1)
    t1, t2 = tri[one], tri[~one]
    crossing = np.concatenate([t1[:, [0, 1]], t1[:, [0, 2]], t2[:, [1, 2]], t2[:, [0, 2]]]).astype(np.int64)
    n = len(points)
    uniq, inverse = np.unique(crossing[:, 0] * n + crossing[:, 1], return_inverse=True)
    a, b = uniq // n, uniq % n
    # the larger root of |a + t (b - a) - c|^2 = r^2 (a inside, b outside: the one in (0, 1])
    d = points[b] - points[a]
    f = points[a] - center
    A = np.einsum("ij,ij->i", d, d)
    B = np.einsum("ij,ij->i", f, d)
    C = np.einsum("ij,ij->i", f, f) - radius * radius
    t = np.clip((-B + np.sqrt(np.maximum(B * B - A * C, 0.0))) / A, _CUT_MIN, 1.0)
    cuts = points[a] + t[:, None] * d
    n_in = int(inside.sum())
    keep = np.full(n, -1, dtype=np.int64)
    keep[inside] = np.arange(n_in)
    cid = n_in + inverse.reshape(-1)
    k1, k2 = len(t1), len(t2)
    c01, c02 = cid[:k1], cid[k1:2 * k1]
    c12, c02b = cid[2 * k1:2 * k1 + k2], cid[2 * k1 + k2:]
    F = np.concatenate([
        keep[whole],
        np.column_stack([keep[t1[:, 0]], c01, c02]),
        np.column_stack([keep[t2[:, 0]], keep[t2[:, 1]], c12]),
        np.column_stack([keep[t2[:, 0]], c12, c02b]),
    ])
    return np.vstack([points[inside], cuts]), F, keep


def border_vertices(faces: np.ndarray, n: int) -> np.ndarray:
    """The ids (ascending) of the vertices on edges that one face only uses (the open borders)."""
    uniq, counts = np.unique(_edge_keys(faces, n), return_counts=True)
    single = uniq[counts == 1]
    return np.unique(np.concatenate([single // n, single % n]))


# ------------------------------------------------------------------ per-face geometry and the load
def _face_geometry(points: np.ndarray, faces: np.ndarray):
    """(area (m,), grad (m, 3, 3)): each face's area and the gradients of its barycentric
    coordinates (grad[f, k] of corner k, a 3D vector in the face's plane)."""
    p = points[faces]
    e = np.stack([p[:, 2] - p[:, 1], p[:, 0] - p[:, 2], p[:, 1] - p[:, 0]], axis=1)  # opposite corner k
    normal = np.cross(e[:, 2], -e[:, 1])
    double_area = np.linalg.norm(normal, axis=1)
    if np.any(double_area <= 0):
        raise ValueError("truth: the region has a degenerate (zero-area) face")
    unit = normal / double_area[:, None]
    grad = np.cross(unit[:, None, :], e) / double_area[:, None, None]
    return 0.5 * double_area, grad


def _split_points(k: int) -> np.ndarray:
    """(k^2, 3) barycentric centroids of the k x k regular split of a triangle."""
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    up = (i + j) < k
    down = (i + j) < k - 1
    st = np.vstack([np.column_stack([i[up] + 1 / 3, j[up] + 1 / 3]),
                    np.column_stack([i[down] + 2 / 3, j[down] + 2 / 3])]) / k
    return np.column_stack([1 - st.sum(axis=1), st])


def _load_faces(points, faces, center, force_radius):
    """(full, band): the faces wholly inside the force ball (a ball is convex: all three corners
    within it), and those the force sphere may cross (no corner farther in than their longest edge)."""
    p = points[faces]
    dist = np.linalg.norm(p - center, axis=2)
    longest = np.max(np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2), axis=1)
    full = (dist <= force_radius).all(axis=1)
    band = ~full & (dist.min(axis=1) - longest < force_radius)
    return full, band


def _band_integrals(points, faces, center, force_radius, basis) -> np.ndarray:
    """(f, s) int over each face of chi(|x - c| <= force_radius) times each basis function, by the
    256-point rule; ``basis(bary) -> (q, s)`` gives the functions at barycentric points."""
    bary = _split_points(_LOAD_SPLIT)
    phi = basis(bary)
    area, _ = _face_geometry(points, faces)
    out = np.empty((len(faces), phi.shape[1]))
    for chunk in np.array_split(np.arange(len(faces)), max(1, len(faces) // 4096 + 1)):
        x = np.einsum("qk,fkd->fqd", bary, points[faces[chunk]])
        hit = (np.linalg.norm(x - center, axis=2) <= force_radius).astype(float)
        out[chunk] = (hit @ phi) * (area[chunk] / len(bary))[:, None]
    return out


# ------------------------------------------------------------------ the quadratic mixed plate
def _p2_basis(bary: np.ndarray) -> np.ndarray:
    """(q, 6) the quadratic basis at barycentric points: the corners' lambda_k (2 lambda_k - 1), then
    the midpoints' 4 lambda_a lambda_b of the edges 01, 12, 20."""
    l0, l1, l2 = bary.T
    return np.column_stack([l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), 4 * l0 * l1, 4 * l1 * l2,
                            4 * l2 * l0])


#: The quadratic element's mass matrix over its area (corners, then the edges 01, 12, 20; a corner
#: couples by -4 to the edge opposite it).
_P2_MASS = np.array([[6, -1, -1, 0, -4, 0], [-1, 6, -1, 0, 0, -4], [-1, -1, 6, -4, 0, 0],
                     [0, 0, -4, 32, 16, 16], [-4, 0, 0, 16, 32, 16], [0, -4, 0, 16, 16, 32]]) / 180.0
_PAIRS = ((0, 1), (1, 2), (2, 0))


def p2_matrices(points: np.ndarray, faces: np.ndarray):
    """The quadratic (P2) stiffness S and mass M on a triangulation, intrinsic to each flat face.

    Returns
    -------
    (S, M, dofs, edges, edge_faces, area) : S, M (N, N) csr over N = n vertices + E edges (the edge
        midpoints numbered after the vertices); dofs (m, 6) each face's (corners, then its edges 01,
        12, 20); edges (E, 2) their vertex pairs; edge_faces (E,) how many faces use each; area (m,).
    """
    n, m = len(points), len(faces)
    uniq, inverse, counts = np.unique(_edge_keys(faces, n), return_inverse=True, return_counts=True)
    dofs = np.column_stack([faces, n + inverse.reshape(3, m).T]).astype(np.int64)
    N = n + len(uniq)
    area, g = _face_geometry(points, faces)
    # grad phi . grad phi is quadratic: the edge-midpoint rule (weights area / 3) is exact
    S = np.zeros((m, 6, 6))
    for lam in ((0.5, 0.5, 0.0), (0.0, 0.5, 0.5), (0.5, 0.0, 0.5)):
        grad = np.concatenate([np.stack([(4 * lam[k] - 1) * g[:, k] for k in range(3)], axis=1),
                               np.stack([4 * (lam[a] * g[:, b] + lam[b] * g[:, a]) for a, b in _PAIRS], axis=1)],
                              axis=1)
        S += np.einsum("mid,mjd->mij", grad, grad) * (area / 3.0)[:, None, None]
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    Sg = sp.coo_matrix((S.ravel(), (rows, cols)), shape=(N, N)).tocsr()
    Mg = sp.coo_matrix(((area[:, None, None] * _P2_MASS[None]).ravel(), (rows, cols)), shape=(N, N)).tocsr()
    return Sg, Mg, dofs, np.column_stack([uniq // n, uniq % n]), counts, area


def solve_p2(points, faces, center, force_radius, magnitude, D=1.0):
    """The clamped plate by the quadratic mixed (Ciarlet-Raviart) method on a triangulation whose
    border is clamped: find m in V, w in V0 (zero at the border's vertices and edge midpoints) with

        M m + S w = 0          (m = Delta w, weakly: int m mu = -int grad w . grad mu for all mu in V)
        -S' m = b / D          (int grad m . grad v = -int q v / D for v in V0)

    The first equation's test functions include the border's, which is what imposes dw/dn = 0.
    Returns (w at the vertices (n,), unknowns)."""
    n = len(points)
    S, M, dofs, edges, counts, area = p2_matrices(points, faces)
    N = S.shape[0]
    full, band = _load_faces(points, faces, center, force_radius)
    b = np.zeros(N)
    # the corner functions integrate to 0 over a face, the edge ones to a third of its area
    np.add.at(b, dofs[full, 3:].ravel(), np.repeat(area[full] / 3.0, 3))
    if band.any():
        np.add.at(b, dofs[band].ravel(), _band_integrals(points, faces[band], center, force_radius, _p2_basis).ravel())
    border = counts != 2
    free = np.ones(N, dtype=bool)
    free[edges[border].ravel()] = False
    free[n:][border] = False
    where = np.vstack([points, 0.5 * (points[edges[:, 0]] + points[edges[:, 1]])])
    u = np.zeros(N)
    if free.any():
        u[free] = saddle_solve(M, S[:, free], -magnitude * b[free] / D, free, where)
    return u[:n], int(free.sum())


# ------------------------------------------------------------------ the mixed cotangent plate (the issue's)
def cotan_and_mass(points: np.ndarray, faces: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """The cotangent stiffness L (n, n), negative semidefinite (L w = -int grad w . grad phi_i), and
    the lumped barycentric mass (n,)."""
    n = len(points)
    area, g = _face_geometry(points, faces)
    # the weight of edge (j, k) is -area grad_j . grad_k (half the cotangent of the angle opposite)
    w = -area[:, None] * np.stack([np.einsum("md,md->m", g[:, 1], g[:, 2]), np.einsum("md,md->m", g[:, 2], g[:, 0]),
                                   np.einsum("md,md->m", g[:, 0], g[:, 1])], axis=1)
    i = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    j = np.concatenate([faces[:, 2], faces[:, 0], faces[:, 1]])
    off = sp.coo_matrix((w.T.ravel(), (i, j)), shape=(n, n))
    off = (off + off.T).tocsr()
    L = off - sp.diags(np.asarray(off.sum(axis=1)).ravel())
    mass = np.bincount(faces.ravel(), weights=np.repeat(area / 3.0, 3), minlength=n)
    return L.tocsr(), mass


def solve_p1(points, faces, center, force_radius, magnitude, D=1.0):
    """The mixed clamped plate: w = 0 on the border vertices, the border rows of L kept (dw/dn = 0),
    D (L' M^-1 L)_ff w_f = b_f with b_i = int q phi_i. Returns (w (n,), unknowns)."""
    n = len(points)
    L, mass = cotan_and_mass(points, faces)
    full, band = _load_faces(points, faces, center, force_radius)
    area, _ = _face_geometry(points, faces)
    b = np.bincount(faces[full].ravel(), weights=np.repeat(area[full] / 3.0, 3), minlength=n)
    if band.any():
        linear = _band_integrals(points, faces[band], center, force_radius, lambda bary: bary)
        np.add.at(b, faces[band].ravel(), linear.ravel())
    keys = _edge_keys(faces, n)
    uniq, counts = np.unique(keys, return_counts=True)
    free = np.ones(n, dtype=bool)
    free[uniq[counts != 2] // n] = False
    free[uniq[counts != 2] % n] = False
    A = L[:, free]
    K = A.T @ sp.diags(1.0 / mass) @ A
    w = np.zeros(n)
    if free.any():
        w[free] = spd_solve(D * K, magnitude * b[free], points[free])
    return w, int(free.sum())


# ------------------------------------------------------------------ the sparse solve
def dissection_order(K: sp.spmatrix, points: np.ndarray, leaf: int = _ND_LEAF) -> np.ndarray:
    """A nested dissection ordering of K's unknowns by their positions: each part split at the median
    along its principal axis, the unknowns of one half that K couples to the other (the separator)
    numbered after both halves, down to parts of ``leaf`` unknowns (a loop over parts, not over
    unknowns). Its fill on a surface mesh is O(n log n), and SuperLU factors these matrices in about
    half the time it takes with its own best ordering (COLAMD), the gap growing with n."""
    K = sp.csr_matrix(K)
    G = sp.csr_matrix((np.ones(K.nnz, dtype=np.int8), K.indices, K.indptr), shape=K.shape)
    order: list[np.ndarray] = []
    stack: list[tuple[np.ndarray, bool]] = [(np.arange(K.shape[0]), False)]
    while stack:  # depth first: the lower half, the upper half, then the separator
        ids, final = stack.pop()
        if final or len(ids) <= leaf:
            order.append(ids)
            continue
        x = points[ids] - points[ids].mean(axis=0)
        s = x @ np.linalg.svd(x, full_matrices=False)[2][0]
        low = s < np.median(s)
        lo, hi = ids[low], ids[~low]
        if lo.size == 0 or hi.size == 0:
            order.append(ids)
            continue
        touch = np.asarray(G[lo][:, hi].sum(axis=0)).ravel() > 0
        stack.extend([(hi[touch], True), (hi[~touch], False), (lo, False)])
    return np.concatenate(order)


def spd_solve(K: sp.spmatrix, rhs: np.ndarray, points: np.ndarray) -> np.ndarray:
    """K x = rhs for a sparse symmetric positive definite K: SuperLU in symmetric mode (diagonal
    pivots, stable for SPD) on K permuted by `dissection_order`, one step of iterative refinement, and
    its backward error checked."""
    K = sp.csr_matrix(K)
    perm = dissection_order(K, points)
    Kp = K[perm][:, perm].tocsc()
    lu = spla.splu(Kp, permc_spec="NATURAL", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
    if not np.all(lu.U.diagonal() > 0):
        raise ArithmeticError("truth: the plate's matrix is not positive definite")
    x = np.zeros_like(rhs)
    for _ in range(2):  # the solve and one step of iterative refinement
        r = rhs - K @ x
        x[perm] += lu.solve(r[perm])
    backward = _backward_error(K, x, rhs)
    if not backward < 1e-12:
        raise ArithmeticError(f"truth: the sparse solve's backward error is {backward:.1e}")
    return x


def saddle_solve(M: sp.spmatrix, B: sp.spmatrix, rhs: np.ndarray, free: np.ndarray, points: np.ndarray) -> np.ndarray:
    """y of [[M, B], [B', 0]] [x; y] = [0; rhs] (M (N, N) symmetric positive definite, B (N, f) =
    the columns ``free`` of a matrix of M's pattern): the whole system factored at once, ordered by
    `dissection_order` over the N degrees of freedom at ``points`` with each one's x followed by its
    y, so every pivot is a degree of freedom's own (no pivoting; SuperLU's threshold pivoting is the
    fallback), one step of iterative refinement, and the backward error checked."""
    N, f = B.shape
    A = sp.bmat([[M, B], [B.T, None]]).tocsr()
    dof_order = dissection_order(sp.csr_matrix(M), points)
    y_of = np.full(N, -1, dtype=np.int64)
    y_of[free] = N + np.arange(f)
    pairs = np.column_stack([dof_order, y_of[dof_order]]).ravel()
    perm = pairs[pairs >= 0]
    Ap = A[perm][:, perm].tocsc()
    full_rhs = np.concatenate([np.zeros(N), rhs])
    for threshold in (0.0, 0.1):
        try:
            lu = spla.splu(Ap, permc_spec="NATURAL", diag_pivot_thresh=threshold, options=dict(SymmetricMode=True))
        except RuntimeError:  # an exactly singular pivot
            continue
        x = np.zeros(N + f)
        for _ in range(3):  # the solve and two steps of iterative refinement
            r = full_rhs - A @ x
            x[perm] += lu.solve(r[perm])
        if _backward_error(A, x, full_rhs) < 1e-12:
            return x[N:]
    raise ArithmeticError("truth: the plate's saddle-point solve failed")


def _backward_error(A: sp.spmatrix, x: np.ndarray, rhs: np.ndarray) -> float:
    """The normwise backward error (infinity norms): round-off, ~1e-16, for a sound solve."""
    scale = abs(A).sum(axis=1).max() * np.abs(x).max() + np.abs(rhs).max()
    err = np.abs(A @ x - rhs).max() / max(scale, np.finfo(float).tiny)
    return float(err) if np.isfinite(err) else math.inf


# ------------------------------------------------------------------ the piece under the force
def _mesh_arrays(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(mesh, "welded_vertices"):
        return np.asarray(mesh.welded_vertices, float), np.asarray(mesh.welded_faces, np.int64)
    if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        return np.asarray(mesh[0], float), np.asarray(mesh[1], np.int64)
    import proxygrid as pg

    m = pg.load_mesh(mesh)
    return np.asarray(m.welded_vertices, float), np.asarray(m.welded_faces, np.int64)


def piece_under(points: np.ndarray, faces: np.ndarray, center: np.ndarray, radius: float):
    """The piece under the force (DESIGN.md step 1): the faces with a vertex strictly inside the
    sphere, split into pieces through manifold edges, the piece holding the patch vertex nearest the
    center. Returns (its welded vertex ids (p,) ascending, its faces in those (f, 3))."""
    from proxygrid.topology import face_adjacency, manifold_pieces

    inside = np.linalg.norm(points - center, axis=1) < radius
    if not inside.any():
        raise ValueError("truth: no vertex lies inside the deformation sphere")
    patch = faces[inside[faces].any(axis=1)]
    _, labels = manifold_pieces(face_adjacency(patch), len(patch))
    ids = np.flatnonzero(inside)
    nearest = ids[np.argmin(np.linalg.norm(points[ids] - center, axis=1))]
    own = patch[labels == labels[np.flatnonzero((patch == nearest).any(axis=1))[0]]]
    verts, local = np.unique(own, return_inverse=True)
    return verts, local.reshape(own.shape)


# ------------------------------------------------------------------ extrapolation
def observed_order(p3: Sequence[float]) -> float:
    """log2 of the ratio of successive differences of three levels (NaN where they change sign)."""
    d1, d2 = p3[1] - p3[0], p3[2] - p3[1]
    if d1 == 0 or d2 == 0 or d1 * d2 < 0:
        return math.nan
    return math.log2(d1 / d2)


def extrapolate(peaks: np.ndarray, fields: np.ndarray, nominal: float = 2.0) -> dict:
    """Richardson extrapolation over levels that halve h: the observed order, the extrapolated peak
    and field and their uncertainties (see the module docstring)."""
    peaks = np.asarray(peaks, float)
    fields = np.asarray(fields, float)
    if len(peaks) < 2:
        return dict(rate=math.nan, order_used=math.nan, asymptotic=False, peak=float(peaks[-1]),
                    field=fields[-1].copy(), uncertainty=math.nan, field_uncertainty=math.nan)
    rate = observed_order(peaks[-3:]) if len(peaks) >= 3 else math.nan
    asymptotic = bool(np.isfinite(rate) and _ORDER_BAND[0] <= rate <= _ORDER_BAND[1])
    p = rate if asymptotic else nominal
    factor = 1.0 / (2.0**p - 1.0)
    peak = float(peaks[-1] + (peaks[-1] - peaks[-2]) * factor)
    fld = fields[-1] + (fields[-1] - fields[-2]) * factor
    change = float(np.max(np.abs(fields[-1] - fields[-2]))) if fields.size else 0.0
    if asymptotic:
        # the grid convergence index, at the observed order but never above first (the tail that a
        # curved polyhedron's vertex cones leave, see the module docstring)
        gci = _SAFETY / (2.0 ** min(p, 1.0) - 1.0)
        unc = gci * abs(peaks[-1] - peaks[-2])
        func = gci * change
        if len(peaks) >= 4:
            before = observed_order(peaks[-4:-1])
            if np.isfinite(before) and _ORDER_BAND[0] <= before <= _ORDER_BAND[1]:
                unc = max(unc, abs(peak - (peaks[-2] + (peaks[-2] - peaks[-3]) / (2.0**before - 1.0))))
    else:
        last = np.abs(np.diff(peaks[-3:]))
        unc = 2.0 * float(last.max())
        func = 2.0 * float(np.max(np.abs(np.diff(fields[-3:], axis=0))))
    return dict(rate=rate, order_used=p, asymptotic=asymptotic, peak=peak, field=fld, uncertainty=float(unc),
                field_uncertainty=float(func))


# ------------------------------------------------------------------ the reference
def truth(mesh: Any, center, direction, magnitude: float, force_radius: float, deform_radius: float,
          levels: Sequence[int] = (0, 1, 2), material: Sequence[float] = (1.0, 2.0, 1.0),
          method: str = "p2") -> Truth:
    """The grid-free reference of the clamped plate under one point force (see the module docstring).

    Parameters
    ----------
    mesh : proxygrid Mesh (its welded vertices and faces), (vertices, faces) (taken as welded), or a path
    center, direction : (3,) float
        The force; ``direction`` only names what w is measured along (w is the displacement along
        it); it must not be zero.
    magnitude, force_radius, deform_radius : float
        As `proxygrid.Force`: the pressure on the surface within force_radius of the center (3D).
    levels : consecutive ints >= 0
        The subdivision levels to solve (three or more for an observed order). Level k has 4^k times
        the piece's faces and the quadratic method about 4^(k+1) times its vertices as unknowns: a
        region of 2,000 vertices is 130,000 unknowns (12 s) at level 2 and a million (2 min, 9 GB) at 3.
    material : (b, c, d)
        The isotropic plate only: b = d = D > 0, c = 2 D.
    method : {"p2", "p1"}
        The quadratic mixed plate (default), or the issue's mixed cotangent (linear, lumped) one.

    Returns
    -------
    Truth
    """
    b, c, d = (float(x) for x in material)
    if not (b > 0 and math.isclose(b, d, rel_tol=1e-12) and math.isclose(c, 2 * b, rel_tol=1e-12)):
        raise ValueError(f"truth: only the isotropic plate (b = d > 0, c = 2 b) is supported, got b={b}, c={c}, d={d}")
    if method not in METHODS:
        raise ValueError(f"truth: method={method!r}, expected one of {METHODS}")
    if not np.all(np.isfinite(direction)) or np.linalg.norm(np.asarray(direction, float)) == 0:
        raise ValueError("truth: direction must be finite and not zero")
    if not (force_radius > 0 and deform_radius > 0):
        raise ValueError("truth: force_radius and deform_radius must be > 0")
    levels = tuple(int(k) for k in levels)
    if not levels or levels[0] < 0 or np.any(np.diff(levels) != 1):
        raise ValueError(f"truth: levels must be consecutive ints >= 0 (h halves from one to the next), got {levels}")
    solve = solve_p2 if method == "p2" else solve_p1
    center = np.asarray(center, float)
    points, faces = _mesh_arrays(mesh)
    verts, P = piece_under(points, faces, center, deform_radius)
    X = points[verts]
    n0 = len(X)
    moving = np.linalg.norm(X - center, axis=1) < deform_radius
    fields, sizes, seconds = [], [], []
    level = 0
    for k in levels:
        t0 = time.perf_counter()
        while level < k:
            X, P = subdivide(X, P)
            level += 1
        Xc, Pc, keep = cut_at_sphere(X, P, center, deform_radius)
        t1 = time.perf_counter()
        w, unknowns = solve(Xc, Pc, center, force_radius, magnitude, D=b)
        t2 = time.perf_counter()
        fields.append(w[keep[:n0][moving]])
        sizes.append(dict(level=k, vertices=len(Xc), faces=len(Pc), unknowns=unknowns))
        seconds.append(dict(level=k, build=t1 - t0, solve=t2 - t1))
    fields = np.array(fields)
    peaks = np.array([signed_peak(f) for f in fields])
    ex = extrapolate(peaks, fields, _NOMINAL_ORDER[method])
    ids = verts[moving]
    at = int(np.argmax(np.abs(fields[-1]))) if ids.size else 0
    return Truth(vertices=ids, levels=levels, method=method, w=fields, peaks=peaks, rate=ex["rate"],
                 order_used=ex["order_used"], asymptotic=ex["asymptotic"], extrapolated=ex["field"], peak=ex["peak"],
                 uncertainty=ex["uncertainty"], field_uncertainty=ex["field_uncertainty"],
                 peak_vertex=int(ids[at]) if ids.size else -1, sizes=sizes, seconds=seconds)


# ------------------------------------------------------------------ proxygrid against it
def proxygrid_field(mesh: Any, center, direction, magnitude, force_radius, deform_radius, resolution: int,
                    projection: str | None = None) -> tuple[np.ndarray, list[str]]:
    """proxygrid's static dent (`proxygrid.deform`) on the welded vertices, along the unit direction,
    and the messages of the warnings it gave."""
    import proxygrid as pg

    kwargs = {} if projection is None else dict(projection=projection)
    force = pg.Force(np.asarray(center, float), np.asarray(direction, float), magnitude, force_radius, deform_radius)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", pg.ProxygridWarning)
        moved = pg.deform(mesh, [force], resolution=resolution, **kwargs)
    said = [str(w.message) for w in caught if issubclass(w.category, pg.ProxygridWarning)]
    return along(welded_displacement(mesh, moved), direction), said


def proxygrid_error(mesh: Any, ref: Truth, center, direction, magnitude, force_radius, deform_radius,
                    resolution: int, projection: str | None = None) -> dict:
    """proxygrid's dent at ``resolution`` against the reference, on the vertices that move:
    ``peak`` its peak over the reference's peak minus 1, ``field`` its largest difference over the
    reference's peak, ``seconds`` its wall time, ``warnings`` what it said."""
    t0 = time.perf_counter()
    w, said = proxygrid_field(mesh, center, direction, magnitude, force_radius, deform_radius, resolution, projection)
    seconds = time.perf_counter() - t0
    e = errors_against(w, ref.vertices, ref.extrapolated, ref.peak)
    return dict(resolution=resolution, peak=e["peak_error"], field=e["field_error"], seconds=seconds, warnings=said)


# ------------------------------------------------------------------ the validation cases
def flat_sheet(n_points: int = 400, half: float = 1.3, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A flat, randomly triangulated square sheet in z = 0: a jittered lattice of about ``n_points``
    (an odd number per side, the origin a vertex, the border straight), Delaunay."""
    from scipy.spatial import Delaunay

    k = int(np.sqrt(n_points)) | 1
    g = np.linspace(-half, half, k)
    X, Y = np.meshgrid(g, g, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    jitter = np.random.default_rng(seed).uniform(-0.35, 0.35, pts.shape) * (g[1] - g[0])
    still = (np.abs(pts) >= half - 1e-12).any(axis=1) | (np.abs(pts) < 1e-12).all(axis=1)
    pts[~still] += jitter[~still]
    return np.column_stack([pts, np.zeros(len(pts))]), Delaunay(pts).simplices.astype(np.int64)


def clamped_disc(a: float, b: float, r, q: float = 1.0, D: float = 1.0):
    """The clamped circular plate of radius a loaded by q on r < b (b = a: the whole disc, q (a^2 -
    r^2)^2 / 64 D), Timoshenko and Woinowsky-Krieger section 18; at r = 0: q b^2 (4 a^2 - 3 b^2 + 4
    b^2 ln(b / a)) / 64 D."""
    r = np.asarray(r, float)
    if b >= a:
        return q * (a * a - r * r) ** 2 / (64 * D)
    lg = math.log(b / a)
    inner = (q * r**4 / (64 * D) + q * b**2 * (4 * a * a - 3 * b**2 + 4 * b**2 * lg) / (64 * D)
             + q * b**2 * (4 * a * a * lg - b**2) * r**2 / (32 * D * a * a))
    with np.errstate(divide="ignore", invalid="ignore"):
        outer = q * b**2 * ((2 * a * a + b**2) * (1 - r**2 / a**2) + (2 * b**2 + 4 * r**2) * np.log(r / a)) / (32 * D)
    return np.where(r <= b, inner, outer)


def icosphere(subdivisions: int, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(s.vertices, float), np.asarray(s.faces, np.int64)


def bunny_mesh():
    import proxygrid as pg

    return pg.load_mesh(BUNNY)


def surface_area(points: np.ndarray, faces: np.ndarray) -> float:
    t = points[faces]
    return float(0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum())


def outward_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals, turned outward (by the sign of the enclosed volume)."""
    from proxygrid.topology import vertex_normals

    p = points[faces]
    volume = np.einsum("ij,ij->", p[:, 0], np.cross(p[:, 1], p[:, 2])) / 6.0
    return vertex_normals(points, faces) * (1.0 if volume >= 0 else -1.0)


def bunny_sites(mesh, candidates: int = 300, seed: int = 0) -> dict[str, dict]:
    """The bunny's two sites, each pushed along minus its vertex normal, with R = sqrt(0.05 area /
    pi) (a region of about 5 % of the surface) and force radius R / 3:

    - "back": the flattest of ``candidates`` vertices drawn by ``numpy.random.default_rng(seed)``
      (the smallest spread of the vertices within R off their fitted plane), which is on the back;
    - "head top": the topmost vertex along +y (the bunny's up axis; the tip of its taller ear).
    """
    from scipy.spatial import cKDTree

    V, F = mesh.welded_vertices, mesh.welded_faces
    R = math.sqrt(0.05 * surface_area(V, F) / math.pi)
    normals = outward_normals(V, F)
    tree = cKDTree(V)
    picks = np.random.default_rng(seed).choice(len(V), size=candidates, replace=False)
    spreads = []
    for i in picks:  # a loop over the candidate sites (each a ball query and a 3 x 3 fit)
        P = V[tree.query_ball_point(V[i], R)]
        P = P - P.mean(axis=0)
        spreads.append(np.linalg.svd(P, compute_uv=False)[2] / math.sqrt(len(P)))
    back = int(picks[int(np.argmin(spreads))])
    top = int(np.argmax(V[:, 1]))
    return {name: dict(vertex=i, center=V[i].copy(), direction=-normals[i], magnitude=1.0, force_radius=R / 3,
                       deform_radius=R) for name, i in (("back", back), ("head top", top))}


# ------------------------------------------------------------------ the validation table
@dataclass
class Case:
    """One row of the validation table: a force on a mesh, and its exact peak where one is known."""

    name: str
    mesh: Any  # a proxygrid Mesh
    center: np.ndarray
    direction: np.ndarray
    magnitude: float
    force_radius: float
    deform_radius: float
    levels: tuple[int, ...]
    exact: float | None = None
    method: str = "p2"
    note: str = ""

    def solve(self) -> Truth:
        return truth(self.mesh, self.center, self.direction, self.magnitude, self.force_radius, self.deform_radius,
                     levels=self.levels, method=self.method)


def cases(quick: bool = False) -> list[Case]:
    """The validation cases: the flat clamped disc (radius 1 on a randomly triangulated sheet, the
    whole disc loaded, then the central disc of radius 1/2), the spherical cap (icosphere of 2562
    vertices, chords 0.8 and 0.4), the bunny's back and head top (`bunny_sites`), and the issue's
    method on the disc and the back for comparison."""
    import proxygrid as pg

    deep = (0, 1, 2) if quick else (0, 1, 2, 3)
    sheet = pg.load_mesh(flat_sheet(400, 1.3, 0), name="sheet")
    origin, down = np.zeros(3), np.array([0.0, 0.0, -1.0])
    out = [Case("disc, whole load", sheet, origin, down, 1.0, 2.0, 1.0, deep, float(clamped_disc(1.0, 1.0, 0.0)),
                note="force radius 2 > a = 1"),
           Case("disc, load r < a/2", sheet, origin, down, 1.0, 0.5, 1.0, deep, float(clamped_disc(1.0, 0.5, 0.0)))]
    V, F = icosphere(4)
    top = V[0] / np.linalg.norm(V[0])
    exact = plate_reference().cap_reference(2 * math.asin(0.4), 2 * math.asin(0.2)).peak
    out.append(Case("cap, icosphere(4)", pg.load_mesh((V, F), name="icosphere-4"), V[0], -top, 1.0, 0.4, 0.8, deep,
                    exact, note="exact: the smooth sphere"))
    if BUNNY.exists():
        bunny = bunny_mesh()
        for name, site in bunny_sites(bunny).items():
            out.append(Case(f"bunny {name}", bunny, site["center"], site["direction"], site["magnitude"],
                            site["force_radius"], site["deform_radius"], (0, 1, 2), note=f"vertex {site['vertex']}"))
    out.append(Case("disc, whole load (p1)", sheet, origin, down, 1.0, 2.0, 1.0, (0, 1, 2, 3) if quick else
                    (0, 1, 2, 3, 4), float(clamped_disc(1.0, 1.0, 0.0)), method="p1"))
    if BUNNY.exists():
        back = next(c for c in out if c.name == "bunny back")
        out.append(Case("bunny back (p1)", back.mesh, back.center, back.direction, back.magnitude, back.force_radius,
                        back.deform_radius, (0, 1, 2, 3), method="p1", note=back.note))
    return out


def _pct(x: float) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{100 * x:+.3f}%"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.truth", description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="three levels on the disc and the cap (not four)")
    parser.add_argument("--resolutions", type=int, nargs="*", default=[33, 65, 129],
                        help="proxygrid's grid resolutions to compare (default 33 65 129)")
    args = parser.parse_args(argv)
    rows = []
    for case in cases(args.quick):
        ref = case.solve()
        errs = []
        if case.method == "p2":
            errs = [proxygrid_error(case.mesh, ref, case.center, case.direction, case.magnitude, case.force_radius,
                                    case.deform_radius, r) for r in args.resolutions]
        rows.append((case, ref, errs))
        print(f"\n{case.name}  ({case.note})" if case.note else f"\n{case.name}")
        print(f"  method {ref.method}, levels {ref.levels}, vertices that move {len(ref.vertices)}, "
              f"peak at vertex {ref.peak_vertex}")
        for k, pk, size, sec in zip(ref.levels, ref.peaks, ref.sizes, ref.seconds, strict=True):
            vs = f"  vs exact {_pct(pk / case.exact - 1)}" if case.exact else ""
            print(f"  level {k}: peak {pk:.6e}{vs}   {size['vertices']:>7} vertices {size['unknowns']:>8} unknowns"
                  f"   {sec['build'] + sec['solve']:6.2f} s")
        vs = f"  vs exact {_pct(ref.peak / case.exact - 1)}" if case.exact else ""
        flag = "" if ref.asymptotic else f" (not asymptotic: order {ref.order_used:g} used)"
        print(f"  rate {ref.rate:.2f}{flag}; extrapolated peak {ref.peak:.6e} +- {ref.uncertainty:.1e} "
              f"({100 * ref.relative_uncertainty:.3f}%){vs}; field uncertainty "
              f"{100 * ref.field_uncertainty / abs(ref.peak):.3f}% of the peak; {ref.total_seconds:.1f} s")
        for e in errs:
            said = f"  [{len(e['warnings'])} warning(s): {e['warnings'][0][:80]}...]" if e["warnings"] else ""
            print(f"  proxygrid {e['resolution']:>4}: peak {_pct(e['peak'])}, field {_pct(e['field'])}{said}")
    print("\nsummary: the reference's extrapolated peak and uncertainty, proxygrid's peak error against it")
    head = f"{'case':<24}{'rate':>6}{'peak':>14}{'unc':>9}{'vs exact':>10}" + "".join(
        f"{'pg ' + str(r):>10}" for r in args.resolutions)
    print(head)
    for case, ref, errs in rows:
        exact = _pct(ref.peak / case.exact - 1) if case.exact else "-"
        line = (f"{case.name:<24}{ref.rate:>6.2f}{ref.peak:>14.6e}{100 * ref.relative_uncertainty:>8.3f}%"
                f"{exact:>10}" + "".join(f"{_pct(e['peak']):>10}" for e in errs))
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
