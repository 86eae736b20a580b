"""The conformal map at the grid's scale (issue 16): the LSCM over maps bilinear on a lattice.

The plate is solved on a proxy grid of spacing h, so on a smooth surface the map only has to be right
at that scale; on a mesh much finer than the grid, solving the LSCM for every vertex spends most of
the deform's time on detail the grid never sees. Here the patch gets a provisional one-to-one map
first (`provisional_map`: each point at its 3D distance from the vertex nearest the force, in the
direction of its offset across the normal there, on the tangent plane or, failing that, on the sphere
fitted to the patch: on a sphere Lambert's equal-area map, on a plane the identity), a square lattice
of spacing COARSE_LATTICE h is laid over it, and the map sought is the bilinear interpolant of
unknowns at the lattice's nodes. Its conformal energy is still the fine mesh's own, summed over every
face (a Galerkin restriction, P^T N P with P the bilinear weights), so the fine triangles' shapes and
the border enter exactly; only the freedom is the lattice's. The system has one unknown per lattice
node near the patch, whatever the mesh's density, and is a band two lattice rows wide.

It is tried only where it can work (`worth_it`: a disk, much finer than the lattice, no cone point)
and kept only where it is nearly conformal and flips nothing (`good_enough`); the caller solves the
full LSCM otherwise (`proxygrid.pipeline.flatten.lscm.lscm_uv`). The two pins of the LSCM hold the same two
vertices at the same places.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded

from ..._tolerances import COARSE_CONE, COARSE_EDGES, COARSE_ENERGY, COARSE_LATTICE
from ...topology import face_centroids
from .geometry import PatchGeometry, flipped, signed_areas


def worth_it(patch: PatchGeometry, detail: float | None) -> bool:
    """Whether the patch is a disk (one border, no hole: a hole's border is free to move on its own,
    which no lattice map can follow) and the lattice much coarser than the mesh: its spacing
    (``detail`` times COARSE_LATTICE) at least COARSE_EDGES median edge lengths."""
    if detail is None or not detail > 0:
        return False
    fc = patch.faces
    e = patch.points.take(fc[:, 1], axis=0) - patch.points.take(fc[:, 0], axis=0)
    edge = float(np.median(np.sqrt(np.einsum("ij,ij->i", e, e))))
    if COARSE_LATTICE * detail < COARSE_EDGES * edge:
        return False
    # Euler characteristic V - E + F with E = (3 F + border edges) / 2: 1 for a disk
    border = patch.border
    if 2 * len(patch.points) - len(fc) - len(border) != 2:
        return False
    return _largest_cone(patch, border) <= COARSE_CONE


def _largest_cone(patch: PatchGeometry, border: np.ndarray) -> float:
    """The largest angle defect |2 pi - the angles round it| of a vertex inside the patch: where the
    conformal map's scale goes like a power of the distance (a cone point), which a map at the grid's
    scale does not follow. A smooth dense surface has defects of its curvature times a vertex's area;
    a scan's noise or a coarse polyhedron subdivided flat has them at every original vertex."""
    pts, fc = patch.points, patch.faces
    corners = [pts.take(fc[:, i], axis=0) for i in range(3)]
    twice_area = 2.0 * patch.area
    total = np.zeros(len(pts))
    for i in range(3):
        u = corners[(i + 1) % 3] - corners[i]
        v = corners[(i + 2) % 3] - corners[i]
        # the angle at the corner from its cross and dot products (no arccos of a rounded cosine)
        angle = np.arctan2(twice_area, np.einsum("ij,ij->i", u, v))
        total += np.bincount(fc[:, i], weights=angle, minlength=len(pts))
    inside = np.ones(len(pts), dtype=bool)
    inside[border.ravel()] = False
    return float(np.abs(2 * np.pi - total[inside]).max()) if inside.any() else 0.0


def provisional_map(patch: PatchGeometry, center) -> np.ndarray | None:
    """(k, 2) a one-to-one map of the patch to lay the lattice on, or None: the first of the
    chord-azimuthal maps about the vertex nearest ``center`` (default: the patch's area centroid),
    on the tangent plane there (`_azimuthal`) and on the sphere fitted to the patch (`_on_sphere`),
    that flips no face of nonzero area."""
    pts, fc = patch.points, patch.faces
    if center is None:
        center = (patch.area / patch.area.sum()) @ face_centroids(pts, fc)
    pole = int(np.argmin(np.einsum("ij,ij->i", pts - center, pts - center)))
    for make in (_azimuthal, _on_sphere):
        u0 = make(patch, pole)
        if u0 is None:
            continue
        signed = signed_areas(u0, fc)
        if signed.sum() < 0:
            signed = -signed
        if not np.count_nonzero(flipped(signed) & ~patch.degenerate):
            return u0
    return None


def _chord_map(d: np.ndarray, axis: np.ndarray, length: float = 1.0) -> np.ndarray:
    """(k, 2) offsets ``d`` (k, 3) from the pole, each at its length times ``length``, in the
    direction of its part across the unit ``axis``."""
    e1 = np.cross(axis, np.eye(3)[np.argmin(np.abs(axis))])
    e1 /= np.linalg.norm(e1)
    t = np.column_stack([d @ e1, d @ np.cross(axis, e1)])
    tl = np.sqrt(np.einsum("ij,ij->i", t, t))
    chord = length * np.sqrt(np.einsum("ij,ij->i", d, d))
    return t * np.divide(chord, tl, out=np.ones_like(tl), where=tl > 0)[:, None]


def _azimuthal(patch: PatchGeometry, pole: int) -> np.ndarray | None:
    """Each point at its 3D distance from the pole, in the direction of its offset on the tangent
    plane of the faces near the pole (within a quarter of the patch's reach): the identity on a
    plane, Lambert's equal-area map on a sphere."""
    pts, fc = patch.points, patch.faces
    cen = face_centroids(pts, fc) - pts[pole]
    reach = np.sqrt(np.einsum("ij,ij->i", cen, cen))
    normal = patch.cross[reach <= 0.25 * reach.max()].sum(axis=0)
    size = np.linalg.norm(normal)
    return _chord_map(pts - pts[pole], normal / size) if size > 0 else None


def _on_sphere(patch: PatchGeometry, pole: int) -> np.ndarray | None:
    """Each point's direction from the center of the sphere fitted to the patch (least squares,
    weighted by area), mapped by Lambert's equal-area map about the pole's: one-to-one on a patch
    that each ray from that center crosses once (a head, a limb seen from inside it)."""
    pts, fc = patch.points, patch.faces
    w = sum(np.bincount(fc[:, c], weights=patch.area, minlength=len(pts)) for c in range(3))
    sw = np.sqrt(w)
    lhs = np.column_stack([2 * pts, np.ones(len(pts))]) * sw[:, None]
    sol = np.linalg.lstsq(lhs, np.einsum("ij,ij->i", pts, pts) * sw, rcond=None)[0]
    c = sol[:3]
    rho2 = sol[3] + c @ c
    if not (np.isfinite(rho2) and rho2 > 0):
        return None
    ray = pts - c
    ray /= np.maximum(np.sqrt(np.einsum("ij,ij->i", ray, ray)), np.finfo(float).tiny)[:, None]
    return _chord_map(ray - ray[pole], ray[pole], float(np.sqrt(rho2)))


def bilinear_weights(u0: np.ndarray, spacing: float) -> sp.csr_matrix:
    """P (k, m): the bilinear weights of each point on the lattice of ``spacing`` over the points'
    bounding box, on the m nodes any point uses."""
    lo = u0.min(axis=0)
    g = (u0 - lo) / spacing
    cells = np.maximum(np.ceil(g.max(axis=0)).astype(np.int64), 1)
    ij = np.minimum(np.floor(g).astype(np.int64), cells - 1)
    a = g - ij
    nx = cells[0] + 1
    base = ij[:, 0] + nx * ij[:, 1]
    cols = np.column_stack([base, base + 1, base + nx, base + nx + 1])
    vals = np.column_stack([(1 - a[:, 0]) * (1 - a[:, 1]), a[:, 0] * (1 - a[:, 1]),
                            (1 - a[:, 0]) * a[:, 1], a[:, 0] * a[:, 1]])
    used = np.zeros(nx * (cells[1] + 1), dtype=bool)
    used[cols.ravel()] = True
    compact = np.cumsum(used) - 1
    k = len(u0)
    return sp.csr_matrix((vals.ravel(), compact[cols].ravel(), np.arange(0, 4 * k + 1, 4)),
                         shape=(k, int(used.sum())))


def coarse_solve(a: sp.csc_matrix, patch: PatchGeometry, pins: tuple[int, int], detail: float,
                 center=None) -> np.ndarray | None:
    """(k,) complex U = u + i v at every vertex: the minimizer of |a U|^2 (a, the LSCM's (m, k)
    complex residual matrix) over U bilinear on the lattice, with U at the two ``pins`` held at 0
    and |p1 - p0| as in the full LSCM; None where no provisional map is one-to-one, the two pins
    share a lattice node or the system is not positive definite.

    The pins hold vertices, not nodes: a node that the patch barely reaches would carry the map's
    scale at no cost in energy, and the map would shrink to nothing elsewhere."""
    u0 = provisional_map(patch, center)
    if u0 is None:
        return None
    p = bilinear_weights(u0, COARSE_LATTICE * detail)
    m = p.shape[1]
    rows = p[list(pins)].toarray()  # (2, m): each pin's four weights
    if np.count_nonzero(rows[0] * rows[1]):
        return None
    lean = np.argmax(rows, axis=1)  # each pin's heaviest node, solved for from the pin's value
    d = float(np.linalg.norm(patch.points[pins[1]] - patch.points[pins[0]]))
    keep = np.ones(m, dtype=bool)
    keep[lean] = False
    col = np.cumsum(keep) - 1
    # w = T y + c: y the other nodes; w[lean_i] = (z_i - sum_j rows[i, j] w_j) / rows[i, lean_i]
    others = [np.flatnonzero(r * keep) for r in rows]
    t_rows = np.concatenate([np.flatnonzero(keep)] + [np.full(len(o), n) for o, n in zip(others, lean, strict=True)])
    t_cols = np.concatenate([np.arange(m - 2)] + [col[o] for o in others])
    t_vals = np.concatenate([np.ones(m - 2)] + [-rows[i, o] / rows[i, lean[i]] for i, o in enumerate(others)])
    t = sp.csr_matrix((t_vals, (t_rows, t_cols)), shape=(m, m - 2))
    c = np.zeros(m, dtype=np.complex128)
    c[lean[1]] = d / rows[1, lean[1]]
    fine = (a.conj().T @ a).tocsr()
    normal = (p.T @ (fine @ p)).tocsr()
    lhs = (t.T @ normal @ t).tocsr()
    rhs = -(t.T @ (normal @ c))
    try:
        y = _banded_solve(lhs, rhs)
    except np.linalg.LinAlgError:
        return None
    return p @ (t @ y + c)


def good_enough(a: sp.csc_matrix, z: np.ndarray, patch: PatchGeometry) -> bool:
    """Whether the lattice's map ``z`` flips no face of nonzero area and is nearly conformal: its
    conformal energy |a z|^2 per unit of its own area (the mean squared departure from a
    similarity, face by face, scale-free) at most COARSE_ENERGY. A surface's conformal map exists
    and is smooth, so a lattice fine enough for it gets close to 0; more means the mesh does
    something at a finer scale than the lattice (a crease, a tight fold, a narrow neck)."""
    uv = np.column_stack([z.real, z.imag])
    signed = signed_areas(uv, patch.faces)
    if signed.sum() < 0:
        signed = -signed
    if np.count_nonzero(flipped(signed) & ~patch.degenerate):
        return False
    r = a @ z
    return float(np.vdot(r, r).real) <= COARSE_ENERGY * float(signed.sum())


def _banded_solve(lhs: sp.spmatrix, rhs: np.ndarray) -> np.ndarray:
    """lhs x = rhs for a Hermitian positive definite lhs, by banded Cholesky in its own order (the
    lattice's rows: a band about two rows of nodes wide). LinAlgError if not positive definite."""
    coo = sp.coo_matrix(lhs)
    up = coo.row <= coo.col
    r, c, v = coo.row[up], coo.col[up], coo.data[up]
    band = int((c - r).max()) if r.size else 0
    ab = np.zeros((band + 1, lhs.shape[0]), dtype=np.complex128)
    ab[band + r - c, c] = v
    factor = cholesky_banded(ab, lower=False, check_finite=False)
    return cho_solve_banded((factor, False), rhs, check_finite=False)
