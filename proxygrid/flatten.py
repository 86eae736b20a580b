"""Flatten a surface patch to (u, v): a conformal or planar map, placed and turned.

Step 2 of "from mesh to grid and back": each connected piece of the deformed patch gets (u, v)
coordinates so that the PDE can be solved on a regular proxy grid.

Conventions: vertices (n, 3) float64, faces (m, 3) int64 vertex indices, uv (n, 2) float64.
Only the vertices that faces use are mapped; the others get NaN. (u, v) are lengths: the
conformal map is scaled so that its total area equals the 3D area, and the planar projection is
an orthogonal projection (lengths in the plane kept). A map preserves orientation when the signed
uv area of every face, wound as given, is positive (counter-clockwise in (u, v)).
"""

from typing import Literal, NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph
from scipy.sparse.linalg import splu

from ._errors import ProxygridError
from .tutte import _boundary, _ranks_to_end, mean_value_embedding

__all__ = [
    "AXIS_TOL",
    "DEGENERATE_TOL",
    "FLIP_TOL",
    "NORMAL_TOL",
    "Flattening",
    "flatten",
    "flipped_faces",
    "lscm",
    "orient_faces",
    "planar",
]

#: A face is flipped when its signed uv area is <= FLIP_TOL times the mean absolute uv area.
FLIP_TOL = 1e-10
#: A face is degenerate in 3D when its area is <= DEGENERATE_TOL times the mean face area: the
#: conformal energy only keeps its points in line, and it never counts as a fold.
DEGENERATE_TOL = 1e-12
#: u_axis is unusable when its tangent part at the center is shorter than AXIS_TOL times its length.
AXIS_TOL = 1e-6
#: The area-weighted mean normal is unusable (a closed or tube-like patch) when the length of the
#: summed area vectors is <= NORMAL_TOL times the total area; the fitted plane's normal is used.
NORMAL_TOL = 1e-6

Method = Literal["conformal", "planar", "boundary-first"]
_METHODS = ("conformal", "planar", "boundary-first")
#: The maps tried after the requested one, before the mean-value embedding.
_FALLBACKS = ("conformal", "planar")


class Flattening(NamedTuple):
    """A flattened patch, placed and turned.

    Attributes
    ----------
    uv : (n, 2) float
        (u, v) of every vertex; NaN for vertices no face uses. The center maps to (0, 0).
    faces : (m, 3) int
        The faces with consistent winding (see `orient_faces`), in the input order.
    normal : (3,) float
        Unit area-weighted mean normal of the patch, following the winding of `faces`.
    u_dir, v_dir : (3,) float
        Unit 3D directions of +u and +v at the center.
    flipped : (m,) bool
        Faces whose signed uv area is not positive (see `flipped_faces`); only faces degenerate
        in 3D can be flipped in a returned flattening.
    method : {"conformal", "planar", "boundary-first", "mean-value"}
        The map actually used: the requested one, else the other one when the requested one
        folds, else the mean-value embedding (`proxygrid.tutte`) when both fold.
    anchor : (3,) float
        The point of the patch closest to the center: the point that maps to (0, 0).
    anchor_face : int
        The face that holds `anchor`.
    """

    uv: np.ndarray
    faces: np.ndarray
    normal: np.ndarray
    u_dir: np.ndarray
    v_dir: np.ndarray
    flipped: np.ndarray
    method: Literal["conformal", "planar", "boundary-first", "mean-value"]
    anchor: np.ndarray
    anchor_face: int


# --------------------------------------------------------------------------- validation


def _as_vertices(vertices) -> np.ndarray:
    try:
        v = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ProxygridError(
            f"vertices: expected an (n, 3) float array, got {type(vertices).__name__}"
        ) from exc
    if v.ndim != 2 or v.shape[1] != 3:
        raise ProxygridError(f"vertices: expected shape (n, 3), got {v.shape}")
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise ProxygridError(
            f"vertices: expected finite coordinates, got NaN or inf in {int(bad.sum())} "
            f"vertices (first: vertex {int(np.flatnonzero(bad)[0])})"
        )
    return v


def _as_faces(faces, n_vertices: int | None) -> np.ndarray:
    f = np.asarray(faces)
    if f.size == 0:
        raise ProxygridError("faces: expected at least 1 face, got 0")
    if f.ndim != 2 or f.shape[1] != 3:
        raise ProxygridError(f"faces: expected shape (m, 3), got {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise ProxygridError(f"faces: expected integer vertex indices, got dtype {f.dtype}")
    f = f.astype(np.int64, copy=False)
    lo, hi = int(f.min()), int(f.max())
    if lo < 0 or (n_vertices is not None and hi >= n_vertices):
        bound = ">= 0" if n_vertices is None else f"in [0, {n_vertices})"
        raise ProxygridError(f"faces: expected vertex indices {bound}, got [{lo}, {hi}]")
    rep = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if rep.any():
        k = int(np.flatnonzero(rep)[0])
        raise ProxygridError(
            f"faces: expected three distinct vertices per face, got {int(rep.sum())} faces "
            f"repeating a vertex (first: face {k} = {f[k].tolist()}); drop them first"
        )
    return f


def _as_point(x, name: str) -> np.ndarray:
    try:
        p = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ProxygridError(f"{name}: expected a (3,) float vector, got {x!r}") from exc
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ProxygridError(f"{name}: expected a finite (3,) vector, got {np.asarray(x)!r}")
    return p


# --------------------------------------------------------------------------- topology


class _Adjacency(NamedTuple):
    nbr: np.ndarray  # (m, 3) face across edge j (faces[f, j] -> faces[f, j+1]), -1 unless manifold
    same: np.ndarray  # (m, 3) bool: that face traverses the edge in the same direction
    f1: np.ndarray  # (p,) every pair of faces sharing an edge, manifold or not (for pieces)
    f2: np.ndarray
    n_nonmanifold: int  # edges with three faces or more


def _adjacency(faces: np.ndarray) -> _Adjacency:
    """Faces across each edge, from the sorted undirected edge keys."""
    m = len(faces)
    a = faces.ravel()
    b = faces[:, [1, 2, 0]].ravel()  # half-edge 3 f + j runs faces[f, j] -> faces[f, j + 1]
    n = int(faces.max()) + 1
    key = np.minimum(a, b) * n + np.maximum(a, b)
    order = np.argsort(key)
    ks = key[order]
    eq = np.zeros(len(ks) + 1, dtype=bool)  # eq[i]: sorted half-edges i and i + 1 share an edge
    np.equal(ks[1:], ks[:-1], out=eq[:-2])
    prev = np.concatenate([[False], eq[:-3]])
    nxt = eq[1:-1]
    idx = np.flatnonzero(eq[:-2])
    pair = idx[~prev[idx] & ~nxt[idx]]  # edges with exactly two half-edges
    h1, h2 = order[pair], order[pair + 1]
    fwd = a < b
    same = np.zeros(3 * m, dtype=bool)
    same[h1] = same[h2] = fwd[h1] == fwd[h2]
    nbr = np.full(3 * m, -1, dtype=np.int64)
    nbr[h1], nbr[h2] = h2 // 3, h1 // 3
    return _Adjacency(
        nbr=nbr.reshape(m, 3),
        same=same.reshape(m, 3),
        f1=order[idx] // 3,
        f2=order[idx + 1] // 3,
        n_nonmanifold=int(np.count_nonzero(eq[:-2] & ~prev & nxt)),
    )


def _n_pieces(adj: _Adjacency, m: int) -> int:
    """Pieces of faces connected through shared edges (manifold or not)."""
    graph = sp.csr_matrix((np.ones(len(adj.f1)), (adj.f1, adj.f2)), shape=(m, m))
    return int(csgraph.connected_components(graph, directed=True, connection="weak")[0])


class _Orientation(NamedTuple):
    faces: np.ndarray
    consistent: bool
    n_pieces: int
    n_nonmanifold: int


def _orient(faces: np.ndarray) -> _Orientation:
    m = len(faces)
    adj = _adjacency(faces)
    has = adj.nbr >= 0
    # Face graph through manifold edges (symmetric; a missing neighbour is a harmless self
    # loop), plus a virtual root m joined to the lowest face of each piece.
    own = np.arange(m)
    indices = np.where(has, adj.nbr, own[:, None]).ravel()
    indptr = np.append(np.arange(0, 3 * m + 1, 3), 0)
    graph = sp.csr_matrix((np.ones(3 * m), indices, indptr[: m + 1]), shape=(m, m))
    n_pieces, labels = csgraph.connected_components(graph, directed=True, connection="weak")
    roots = np.zeros(1, np.int64) if n_pieces == 1 else np.unique(labels, return_index=True)[1]
    root = m
    indptr[m + 1] = indptr[m] + n_pieces
    tree = sp.csr_matrix(
        (np.ones(len(indices) + n_pieces), np.concatenate([indices, roots]), indptr),
        shape=(m + 1, m + 1),
    )
    _, pred = csgraph.breadth_first_order(tree, root, directed=True, return_predecessors=True)
    ptr = pred.astype(np.int64)
    ptr[root] = root

    # Flip of each face relative to its BFS parent (across the edge they share), accumulated up
    # to the root by pointer jumping: acc[i] is the XOR of the relative flips from i up to ptr[i].
    acc = np.zeros(m + 1, dtype=bool)
    across = np.argmax(adj.nbr == ptr[:m, None], axis=1)  # 0 for roots, masked below
    acc[:m] = adj.same[own, across] & (ptr[:m] != root)
    while not np.all(ptr == root):
        acc ^= acc[ptr]
        ptr = ptr[ptr]
    flip = acc[:m]

    # Keep the winding of the majority of each piece's faces (ties: the lowest face's winding).
    if n_pieces == 1:
        if 2 * np.count_nonzero(flip) > m:
            flip = ~flip
    else:
        n_flip = np.bincount(labels, weights=flip, minlength=n_pieces)
        size = np.bincount(labels, minlength=n_pieces)
        flip ^= (2 * n_flip > size)[labels]

    bad = has & (adj.same ^ flip[:, None] ^ flip[np.where(has, adj.nbr, 0)])
    out = faces.copy()
    out[flip] = out[flip][:, [0, 2, 1]]
    return _Orientation(out, not bad.any(), int(n_pieces), adj.n_nonmanifold)


def orient_faces(faces) -> tuple[np.ndarray, bool]:
    """Make the winding consistent over each connected piece.

    Faces sharing an edge are made to traverse it in opposite directions, by propagating the
    orientation along a breadth-first tree of the face adjacency. Each piece (faces connected
    through edges with exactly two faces) keeps the winding of the majority of its faces; on a
    tie, that of its lowest-index face. A flipped face (a, b, c) becomes (a, c, b).

    Parameters
    ----------
    faces : (m, 3) int
        Vertex indices of the triangles.

    Returns
    -------
    faces_oriented : (m, 3) int64
        The faces, re-wound where needed, in the same order.
    consistent : bool
        Whether every edge with two faces is traversed in opposite directions. False for a
        non-orientable piece (a Möbius strip), whose faces are then returned as a best effort.
        Edges with three faces or more (non-manifold) neither join pieces nor enter this check.

    Raises
    ------
    ProxygridError
        If faces is not an (m, 3) integer array with m >= 1, non-negative indices and three
        distinct vertices per face.
    """
    f = _as_faces(faces, None)
    o = _orient(f)
    return o.faces, o.consistent


# --------------------------------------------------------------------------- geometry


class _Patch(NamedTuple):
    used: np.ndarray  # (k,) indices of the vertices that faces use, ascending
    points: np.ndarray  # (k, 3) their positions
    faces: np.ndarray  # (m, 3) faces in the compact numbering
    cross: np.ndarray  # (m, 3) (p1 - p0) x (p2 - p0): twice the area times the unit normal
    area: np.ndarray  # (m,) face areas
    degenerate: np.ndarray  # (m,) bool, faces of (nearly) zero area
    reach: np.ndarray  # (m,) max(|p1 - p0|, |p2 - p0|): the face lies in that ball about p0


def _patch(vertices: np.ndarray, faces: np.ndarray) -> _Patch:
    mark = np.zeros(len(vertices), dtype=bool)
    mark[faces] = True
    used = np.flatnonzero(mark)
    remap = np.cumsum(mark) - 1
    fc = remap[faces]
    pts = vertices[used]
    p0 = pts[fc[:, 0]]
    e1, e2 = pts[fc[:, 1]] - p0, pts[fc[:, 2]] - p0
    cross = _cross(e1, e2)
    area = 0.5 * np.sqrt(np.einsum("ij,ij->i", cross, cross))
    total = area.sum()
    if not total > 0:
        raise ProxygridError("faces: expected a patch of positive area, got total area 0")
    degenerate = area <= DEGENERATE_TOL * (total / len(area))
    reach = np.sqrt(np.maximum(np.einsum("ij,ij->i", e1, e1), np.einsum("ij,ij->i", e2, e2)))
    return _Patch(used, pts, fc, cross, area, degenerate, reach)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _scatter(patch: _Patch, n: int, uv_local: np.ndarray) -> np.ndarray:
    uv = np.full((n, 2), np.nan)
    uv[patch.used] = uv_local
    return uv


def _signed_areas(uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    q0, q1, q2 = uv[faces[:, 0]], uv[faces[:, 1]], uv[faces[:, 2]]
    d1, d2 = q1 - q0, q2 - q0
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def _sign_fix(v: np.ndarray) -> np.ndarray:
    """v with its largest-magnitude component made positive (first one on a tie)."""
    return -v if v[np.argmax(np.abs(v))] < 0 else v


def _plane_fit(patch: _Patch) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted centroid and eigenvectors (ascending) of the surface's second moment."""
    ref = patch.points.mean(axis=0)
    pts = patch.points - ref
    fc = patch.faces
    s = pts[fc[:, 0]] + pts[fc[:, 1]] + pts[fc[:, 2]]
    w = patch.area / patch.area.sum()
    centroid = w @ s / 3.0
    # Exact integral over each triangle: int x x^T dA = A/12 (sum p_i p_i^T + s s^T); the first
    # sum gathered per vertex.
    wv = np.bincount(fc.ravel(), weights=np.repeat(w, 3), minlength=len(pts))
    moment = ((pts * wv[:, None]).T @ pts + (s * w[:, None]).T @ s) / 12
    _, vecs = np.linalg.eigh(moment - np.outer(centroid, centroid))
    return centroid + ref, vecs


def _orient_normal(normal: np.ndarray, patch: _Patch) -> np.ndarray:
    """normal turned along the summed area vectors (by its largest component if they vanish)."""
    s = patch.cross.sum(axis=0) @ normal
    return _sign_fix(normal) if s == 0 else np.sign(s) * normal


def _mean_normal(patch: _Patch) -> np.ndarray:
    """Unit summed area vector; the fitted plane's normal when that sum (nearly) vanishes."""
    total = patch.cross.sum(axis=0)
    length = np.linalg.norm(total)
    if length <= NORMAL_TOL * 2 * patch.area.sum():
        return _orient_normal(_plane_fit(patch)[1][:, 0], patch)
    return total / length


def _planar_local(patch: _Patch) -> np.ndarray:
    centroid, vecs = _plane_fit(patch)
    normal = _orient_normal(vecs[:, 0], patch)
    e1 = _sign_fix(vecs[:, 2])
    e2 = np.cross(normal, e1)
    return (patch.points - centroid) @ np.column_stack([e1, e2])


def _default_pins(patch: _Patch) -> tuple[int, int]:
    """Compact indices of the two extremes along the principal axis of the used vertices."""
    pts = patch.points
    # the axis of the surface's own area (face centroids weighted by area), not of the vertices,
    # so that it does not depend on where the mesh is dense
    cen = pts[patch.faces].mean(axis=1)
    w = patch.area / patch.area.sum()
    mean = w @ cen
    c = cen - mean
    _, vecs = np.linalg.eigh((c * w[:, None]).T @ c)
    t = (pts - mean) @ _sign_fix(vecs[:, 2])

    def extreme(x: np.ndarray) -> int:
        # Exact ties are broken by position (least x, then y, then z), not by vertex order.
        tied = np.flatnonzero(x == x.max())
        return int(tied[np.lexsort(pts[tied].T[::-1])[0]])

    return extreme(-t), extreme(t)


def _lscm_local(patch: _Patch, pins: tuple[int, int]) -> np.ndarray:
    pts, fc = patch.points, patch.faces
    k, m = len(pts), len(fc)
    p0 = pts[fc[:, 0]]
    e1, e2 = pts[fc[:, 1]] - p0, pts[fc[:, 2]] - p0
    ok = ~patch.degenerate
    # Each face in its own orthonormal frame, counter-clockwise: z0 = 0, z1 = x1, z2 = x2 + i y2.
    l1 = np.sqrt(np.einsum("ij,ij->i", e1, e1))
    l1 = np.where(ok, l1, 1.0)
    x1 = l1
    x2 = np.einsum("ij,ij->i", e1, e2) / l1
    y2 = 2 * patch.area / l1
    # sum_j W_j U_j = 0 with W_j = z_{j+2} - z_{j+1} for a similarity U = a z + b; weighted by
    # 1 / sqrt(area), the squared residuals sum to the conformal energy (Levy et al. 2002).
    w = 1.0 / np.sqrt(np.where(ok, patch.area, 1.0))
    coef = np.column_stack([(x2 - x1) + 1j * y2, -x2 - 1j * y2, x1 + 0j]) * w[:, None]
    if not ok.all():
        # A (nearly) collinear face: its points along its longest edge, weighted as a face of
        # mean area, so that a vertex used only by such faces still has a place on the line.
        deg = np.flatnonzero(~ok)
        a, b = e1[deg], e2[deg]
        edges = np.stack([a, b, b - a])
        lengths = np.sqrt(np.einsum("eij,eij->ei", edges, edges))
        longest = np.argmax(lengths, axis=0)
        cols = np.arange(len(deg))
        d = edges[longest, cols] / np.maximum(lengths[longest, cols], np.finfo(float).tiny)[:, None]
        t1, t2 = np.einsum("ij,ij->i", a, d), np.einsum("ij,ij->i", b, d)
        coef[deg] = np.column_stack([t2 - t1, -t2, t1]) / np.sqrt(patch.area.mean())

    # The residual is complex-linear in U = u + i v: one complex unknown per vertex, the two
    # pinned ones numbered last. The normal matrix is Hermitian positive definite.
    col = np.empty(k, dtype=np.int64)
    free = np.ones(k, dtype=bool)
    free[list(pins)] = False
    col[free] = np.arange(k - 2)
    col[list(pins)] = [k - 2, k - 1]
    a = sp.csc_matrix(
        (coef.ravel(), (np.repeat(np.arange(m), 3), col[fc].ravel())), shape=(m, k)
    )
    a_free, a_pin = a[:, : k - 2], a[:, k - 2 :]
    d = float(np.linalg.norm(pts[pins[1]] - pts[pins[0]]))
    z_pin = np.array([0.0, d], dtype=np.complex128)
    a_herm = a_free.conj().T.tocsc()
    lhs = (a_herm @ a_free).tocsc()
    rhs = -(a_herm @ (a_pin @ z_pin))
    try:
        # COLAMD: on curved regions of a finely subdivided mesh, SuperLU's MMD ordering of A + A^T
        # took 1.3 s where COLAMD took 0.15 s (16,873 unknowns, the twice-subdivided bunny)
        lu = splu(
            lhs,
            permc_spec="COLAMD",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        z = lu.solve(rhs)
    except RuntimeError as exc:  # exactly singular: disconnected or degenerate patch
        raise ProxygridError(
            "faces: the conformal system is singular (is the patch one connected piece?)"
        ) from exc
    zz = np.empty(k, dtype=np.complex128)
    zz[free] = z
    zz[list(pins)] = z_pin
    uv = np.column_stack([zz.real, zz.imag])
    if not np.isfinite(uv).all():
        raise ProxygridError("faces: the conformal map is not finite (degenerate patch)")
    signed = _signed_areas(uv, fc).sum()
    if not abs(signed) > 0:
        raise ProxygridError("faces: the conformal map collapsed to zero area")
    return uv * np.sqrt(patch.area.sum() / abs(signed))


# --------------------------------------------------------------------------- boundary first

#: Weight, relative to the mean diagonal, that keeps the outer ring's log scale factors near
#: their per-edge extrapolation while they are fitted to the fluxes of the cut (see `_ring_u`).
RING_REG = 1e-2
#: A cut point closer to its inside vertex than this fraction of the edge counts as this close.
CUT_TOL = 1e-6


class _Spheres(NamedTuple):
    centers: np.ndarray  # (s, 3)
    radii: np.ndarray  # (s,)


def _as_spheres(spheres) -> _Spheres:
    try:
        c, r = spheres
        c = np.asarray(c, dtype=np.float64).reshape(-1, 3)
        r = np.asarray(r, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ProxygridError(
            f"spheres: expected (centers (s, 3), radii (s,)), got {spheres!r}"
        ) from exc
    if len(c) != len(r) or len(r) == 0 or not (np.isfinite(c).all() and (r > 0).all()):
        raise ProxygridError(
            f"spheres: expected s >= 1 finite centers and as many positive radii, got "
            f"{len(c)} centers and radii {r.tolist()}"
        )
    return _Spheres(c, r)


def _spd_lu(a: sp.spmatrix):
    return splu(
        a.tocsc(), permc_spec="COLAMD", diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )


def _bff_local(patch: _Patch, spheres: _Spheres | None) -> np.ndarray | None:
    """Boundary-first flattening (Sawhney and Crane 2017) of a disk-like patch, or None.

    The log scale factor u solves the cotan-Laplace equation A u = -Omega (angle defects) inside,
    with u = 0 on the border: on the patch's border, or with `spheres` where the surface leaves
    them (`_sphere_u`). The border is laid out with lengths e^u l and turning angles k + (A u)_B,
    closed with the least change of lengths, and extended harmonically. None for a patch that is
    not a disk with one border loop, or has faces of zero area.
    """
    pts, fc = patch.points, patch.faces
    k = len(pts)
    if patch.degenerate.any():
        return None
    edges = _boundary(fc)
    if len(edges) < 3 or np.bincount(edges[:, 0], minlength=k).max() > 1:
        return None
    graph = sp.csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(k, k))
    labels = csgraph.connected_components(graph, directed=False)[1]
    if np.unique(labels[edges[:, 0]]).size != 1:
        return None
    n_edges = (3 * len(fc) + len(edges)) // 2
    if k - n_edges + len(fc) != 1:  # a disk: Euler characteristic 1
        return None
    loop = _ranks_to_end(edges, k)  # border vertices in the order of the half-edges
    on_border = np.zeros(k, dtype=bool)
    on_border[loop] = True

    # corner angles and cotangents; corner j of a face is opposite the edge (j + 1, j + 2)
    angles, cots = np.empty((len(fc), 3)), np.empty((len(fc), 3))
    for j in range(3):
        p = pts[fc[:, j]]
        a, b = pts[fc[:, (j + 1) % 3]] - p, pts[fc[:, (j + 2) % 3]] - p
        dot = np.einsum("ij,ij->i", a, b)
        s = np.sqrt(np.einsum("ij,ij->i", (c := _cross(a, b)), c))
        angles[:, j], cots[:, j] = np.arctan2(s, dot), dot / s
    ei, ej = fc[:, [1, 2, 0]].ravel(), fc[:, [2, 0, 1]].ravel()
    lo, hi = np.minimum(ei, ej), np.maximum(ei, ej)
    keys, inv = np.unique(lo * k + hi, return_inverse=True)
    w = np.bincount(inv.ravel(), weights=0.5 * cots.ravel())  # cotan weight per edge
    ea, eb = keys // k, keys % k
    off = sp.csr_matrix((np.concatenate([-w, -w]), (np.concatenate([ea, eb]),
                                                     np.concatenate([eb, ea]))), shape=(k, k))
    lap = (off + sp.diags(-np.asarray(off.sum(axis=1)).ravel())).tocsr()
    angle_sum = np.bincount(fc.ravel(), weights=angles.ravel(), minlength=k)
    defect = np.where(on_border, np.pi, 2 * np.pi) - angle_sum

    inner = np.flatnonzero(~on_border)
    lap_i = lap[inner]
    a_ii, a_ib = lap_i[:, inner], lap_i[:, loop]
    lu = _spd_lu(a_ii)
    if spheres is None:
        u_b = np.zeros(len(loop))
    else:
        u_b = _sphere_u(pts, lap, ea, eb, w, defect, on_border, spheres)[loop]
    u = np.zeros(k)
    u[loop] = u_b
    u[inner] = lu.solve(-defect[inner] - a_ib @ u_b)
    turn = defect[loop] + (lap @ u)[loop]  # the target border's turning angles, summing to 2 pi
    nxt = np.roll(loop, -1)
    length = np.exp(0.5 * (u_b + u[nxt])) * np.linalg.norm(pts[nxt] - pts[loop], axis=1)
    phi = np.concatenate([[0.0], np.cumsum(turn[1:])])  # direction of border edge loop[j] -> nxt
    t = np.vstack([np.cos(phi), np.sin(phi)])
    # close the polygon with the least change of lengths, sum (l - length)^2 / length
    lam = np.linalg.solve((t * length) @ t.T, t @ length)
    length = length - length * (t.T @ lam)
    uv = np.zeros((k, 2))
    uv[loop] = np.vstack([[0.0, 0.0], np.cumsum((length * t).T, axis=0)[:-1]])
    uv[inner] = lu.solve(-(a_ib @ uv[loop]))
    if not np.isfinite(uv).all():
        return None
    if spheres is None:
        signed = _signed_areas(uv, fc).sum()
        if not signed > 0:
            return None
        uv = uv * np.sqrt(patch.area.sum() / signed)
    return uv


def _sphere_u(pts, lap, ea, eb, w, defect, on_border, spheres: _Spheres) -> np.ndarray:
    """Log scale factors (k,) with u = 0 where the surface leaves the spheres.

    On the vertices inside: A u = -Omega, each edge to an outside vertex cut where it leaves the
    spheres (at the fraction t from its inside end) and u = 0 there by a ghost value (a
    Shortley-Weller row: w (u_i - u_j) becomes w u_i / t), and u = 0 on the mesh's own border.
    On the outside vertices (the one ring of faces beyond, up to the patch's border): values that
    give the inside vertices the same fluxes through the cut (so that the Dirichlet problem on
    the whole patch with them on its border has the same solution inside), kept near the linear
    extrapolation of each cut edge.
    """
    k = len(pts)
    c, r = spheres
    d2 = np.einsum("vsk,vsk->vs", (dv := pts[:, None, :] - c[None]), dv)
    inside = (d2 < r**2).any(axis=1)
    cut = inside[ea] != inside[eb]
    i = np.where(inside[ea], ea, eb)[cut]
    j = np.where(inside[ea], eb, ea)[cut]
    wc = w[cut]
    # fraction along i -> j where the edge leaves the union of the spheres (each sphere holding i)
    p, q = pts[i], pts[j]
    e = q - p
    ee = np.einsum("ij,ij->i", e, e)
    frac = np.zeros(len(i))
    for cs, rs in zip(c, r, strict=True):
        f = p - cs
        fe = np.einsum("ij,ij->i", f, e)
        ff = np.einsum("ij,ij->i", f, f) - rs * rs
        root = (-fe + np.sqrt(np.maximum(fe * fe - ee * ff, 0.0))) / ee
        frac = np.maximum(frac, np.where(ff < 0, root, 0.0))
    frac = np.clip(frac, CUT_TOL, 1.0)

    free = np.flatnonzero(inside & ~on_border)
    col = np.full(k, -1, dtype=np.int64)
    col[free] = np.arange(len(free))
    own = col[i] >= 0
    w_pos = np.maximum(wc, 0.0)  # a negative weight would make the ghost row indefinite
    ghost = np.bincount(col[i[own]], weights=(w_pos / frac - wc)[own], minlength=len(free))
    u = np.zeros(k)
    if len(free):
        u[free] = _spd_lu(lap[free][:, free] + sp.diags(ghost)).solve(-defect[free])

    out = np.flatnonzero(~inside)
    if len(out) == 0:
        return u
    # per-edge linear extrapolation through the cut, least squares per outside vertex
    num = np.bincount(j, weights=-frac * (1 - frac) * u[i], minlength=k)[out]
    den = np.bincount(j, weights=frac * frac, minlength=k)[out]
    u_lin = num / np.where(den > 0, den, 1.0)
    # flux match on each free inside vertex i: sum_j w_ij u_j = sum_j (w_ij - w+_ij / t_ij) u_i
    ocol = np.full(k, -1, dtype=np.int64)
    ocol[out] = np.arange(len(out))
    rows, rix = np.unique(col[i[own]], return_inverse=True)
    fit = sp.csr_matrix((wc[own], (rix, ocol[j[own]])), shape=(len(rows), len(out)))
    rhs = np.bincount(rix, weights=((wc - w_pos / frac) * u[i])[own], minlength=len(rows))
    normal = (fit.T @ fit).tocsc()
    reg = RING_REG * max(float(normal.diagonal().mean()), 1e-300)
    u[out] = _spd_lu(normal + reg * sp.identity(len(out))).solve(fit.T @ rhs + reg * u_lin)
    return u


def _boundary_first_local(patch: _Patch, spheres: _Spheres | None) -> np.ndarray:
    """Boundary-first flattening where it applies and does not fold, else the LSCM."""
    uv = _bff_local(patch, spheres)
    if uv is not None:
        flipped = _flipped(_signed_areas(uv, patch.faces))
        if not flipped.any():
            return uv
    return _lscm_local(patch, _default_pins(patch))


def _closest_point(p: np.ndarray, patch: _Patch) -> tuple[int, np.ndarray]:
    """The face nearest to p and the barycentric coordinates of the closest point on it."""
    # Only faces that may hold a point closer than the nearest vertex are examined.
    dv = np.linalg.norm(patch.points - p, axis=1)
    bound = dv[patch.faces[:, 0]] - patch.reach
    dmin = dv.min()
    cand = np.flatnonzero(bound <= dmin + 1e-9 * (dmin + patch.reach.max()))
    face, bary = _closest_on(p, patch.points[patch.faces[cand]], patch.degenerate[cand])
    return int(cand[face]), bary


def _closest_on(p: np.ndarray, tri: np.ndarray, degenerate: np.ndarray) -> tuple[int, np.ndarray]:
    """Closest point to p on the triangles tri (s, 3, 3): the nearest one, barycentric coords."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    # Projection onto each face's plane, kept where it falls inside the face.
    v0, v1, d = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", d, v0)
    d21 = np.einsum("ij,ij->i", d, v1)
    den = d00 * d11 - d01 * d01
    ok = ~degenerate
    den = np.where(ok, den, 1.0)
    beta = (d11 * d20 - d01 * d21) / den
    gamma = (d00 * d21 - d01 * d20) / den
    inside = ok & (beta >= 0) & (gamma >= 0) & (beta + gamma <= 1)
    nrm = _cross(v0, v1)
    n2 = np.where(ok, np.einsum("ij,ij->i", nrm, nrm), 1.0)
    plane = np.where(inside, np.einsum("ij,ij->i", d, nrm) ** 2 / n2, np.inf)
    # Closest points on the three edges (a, b), (b, c), (c, a).
    starts, ends = (a, b, c), (b, c, a)
    ts, dists = [], [plane]
    for s, e in zip(starts, ends, strict=True):
        se = e - s
        ll = np.einsum("ij,ij->i", se, se)
        t = np.clip(np.einsum("ij,ij->i", p - s, se) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
        r = p - (s + t[:, None] * se)
        ts.append(t)
        dists.append(np.einsum("ij,ij->i", r, r))
    dist = np.stack(dists)  # (4, m)
    which = np.argmin(dist, axis=0)
    face = int(np.argmin(dist[which, np.arange(len(which))]))
    kind = int(which[face])
    if kind == 0:
        bary = np.array([1 - beta[face] - gamma[face], beta[face], gamma[face]])
    else:
        j = kind - 1
        t = ts[j][face]
        bary = np.zeros(3)
        bary[j], bary[(j + 1) % 3] = 1 - t, t
    return face, bary


def _jacobians(patch: _Patch, uv: np.ndarray, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-face (uv -> 3D) Jacobians (s, 3, 2) of the faces sel, and their uv determinants."""
    fc = patch.faces[sel]
    p = patch.points[fc]
    q = uv[fc]
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (s, 3, 2)
    du, dv = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    det = du[:, 0] * dv[:, 1] - dv[:, 0] * du[:, 1]
    safe = np.where(det != 0, det, 1.0)
    inv = np.stack(
        [np.stack([dv[:, 1], -dv[:, 0]], axis=1), np.stack([-du[:, 1], du[:, 0]], axis=1)], axis=1
    ) / safe[:, None, None]
    return e @ inv, det


# --------------------------------------------------------------------------- public maps


def _prepare(vertices, faces) -> tuple[np.ndarray, _Patch]:
    v = _as_vertices(vertices)
    f = _as_faces(faces, len(v))
    return v, _patch(v, f)


def lscm(vertices, faces, *, pin: tuple[int, int] | None = None) -> np.ndarray:
    """Least-squares conformal map of a patch (Lévy et al. 2002, two pinned vertices).

    The conformal energy is assembled per face in the face's own frame and minimized with a
    sparse direct solve, with pin[0] held at (0, 0) and pin[1] at (|p1 - p0|, 0); the result is
    then scaled about the origin so that its total signed area equals the 3D area. Faces must be
    consistently wound (see `orient_faces`); the map then preserves their orientation. A face of
    (nearly) zero 3D area only keeps its points in line, weighted as a face of mean area.

    Parameters
    ----------
    vertices : (n, 3) float
        Vertex positions.
    faces : (m, 3) int
        Triangles of one connected piece.
    pin : (2,) int, optional
        The two pinned vertices. Default: the two extremes of the used vertices along their
        principal axis (largest variance), exact ties broken by position, so the choice does not
        depend on the vertex order.

    Returns
    -------
    uv : (n, 2) float
        (u, v) of every vertex; NaN for vertices no face uses.

    Raises
    ------
    ProxygridError
        For bad vertices, faces or pin, a patch of zero area, faces in more than one piece or a
        singular system.
    """
    v, patch = _prepare(vertices, faces)
    n_pieces = _n_pieces(_adjacency(patch.faces), len(patch.faces))
    if n_pieces > 1:
        raise ProxygridError(
            f"faces: expected one piece connected through edges, got {n_pieces}; "
            "map each piece on its own"
        )
    if pin is None:
        pins = _default_pins(patch)
    else:
        pins = _compact_pins(pin, v, patch)
    return _scatter(patch, len(v), _lscm_local(patch, pins))


def _compact_pins(pin, vertices: np.ndarray, patch: _Patch) -> tuple[int, int]:
    p = np.asarray(pin)
    if p.shape != (2,) or not np.issubdtype(p.dtype, np.integer):
        raise ProxygridError(f"pin: expected two vertex indices, got {pin!r}")
    i, j = int(p[0]), int(p[1])
    pos = np.searchsorted(patch.used, [i, j])
    for idx, q in zip((i, j), pos, strict=True):
        if not (q < len(patch.used) and patch.used[q] == idx):
            raise ProxygridError(f"pin: vertex {idx} is not used by any face")
    if not np.linalg.norm(vertices[i] - vertices[j]) > 0:
        raise ProxygridError(f"pin: expected two distinct points, got vertices {i} and {j} at "
                             f"the same position")
    return int(pos[0]), int(pos[1])


def planar(vertices, faces) -> np.ndarray:
    """Orthogonal projection of a patch onto its least-squares plane.

    The plane is fitted to the surface itself (area-weighted, exact over the triangles), so it
    does not depend on how densely the mesh samples the surface. (u, v) are coordinates in the
    plane's orthonormal basis (e1, e2) from its area-weighted centroid: e1 is the direction of
    largest spread, sign chosen so that its largest component is positive, and e2 = n x e1 with
    n the plane normal oriented along the faces' summed area vectors (so faces wound
    counter-clockwise about n map counter-clockwise).

    Parameters
    ----------
    vertices : (n, 3) float
        Vertex positions.
    faces : (m, 3) int
        Triangles of the patch.

    Returns
    -------
    uv : (n, 2) float
        (u, v) of every vertex; NaN for vertices no face uses.

    Raises
    ------
    ProxygridError
        For bad vertices or faces, or a patch of zero area.
    """
    v, patch = _prepare(vertices, faces)
    return _scatter(patch, len(v), _planar_local(patch))


def flipped_faces(uv, faces) -> np.ndarray:
    """Faces whose signed uv area is not positive.

    Parameters
    ----------
    uv : (n, 2) float
        (u, v) of the vertices.
    faces : (m, 3) int
        Triangles; counter-clockwise in (u, v) is positive.

    Returns
    -------
    flipped : (m,) bool
        Signed area <= FLIP_TOL times the mean absolute signed area (or not finite).

    Raises
    ------
    ProxygridError
        If uv is not an (n, 2) float array or faces are bad.
    """
    try:
        q = np.asarray(uv, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ProxygridError(f"uv: expected an (n, 2) float array, got {type(uv).__name__}") from exc
    if q.ndim != 2 or q.shape[1] != 2:
        raise ProxygridError(f"uv: expected shape (n, 2), got {q.shape}")
    f = _as_faces(faces, len(q))
    return _flipped(_signed_areas(q, f))


def _flipped(s: np.ndarray) -> np.ndarray:
    finite = np.isfinite(s)
    scale = np.abs(s[finite]).mean() if finite.any() else 0.0
    return ~finite | (s <= FLIP_TOL * scale)


# --------------------------------------------------------------------------- flatten


def _place(
    patch: _Patch, uv: np.ndarray, center: np.ndarray, normal: np.ndarray, u_axis
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Translate so the closest point to center sits at 0, turn so u follows u_axis."""
    face, bary = _closest_point(center, patch)
    fc = patch.faces
    anchor = bary @ patch.points[fc[face]]
    uv = uv - bary @ uv[fc[face]]
    # Faces around the anchor face: those sharing a vertex with it.
    a, b, c = fc[face]
    touch = ((fc == a) | (fc == b) | (fc == c)).any(axis=1)
    near = np.flatnonzero(touch & ~patch.degenerate)
    if len(near) == 0:  # only degenerate faces around the anchor: use the whole patch
        near = np.flatnonzero(~patch.degenerate)
    jac, det = _jacobians(patch, uv, near)
    w = np.where(det != 0, patch.area[near], 0.0)
    j = np.einsum("f,fij->ij", w, jac) / w.sum()
    n_c = patch.cross[near].sum(axis=0)
    n_c = n_c / np.linalg.norm(n_c) if np.linalg.norm(n_c) > 0 else normal
    if u_axis is None:
        # The world axis least aligned with the patch normal; should its tangent part at the
        # center vanish (a strongly curved patch), the next one.
        for k in np.argsort(np.abs(normal), kind="stable"):
            axis = np.eye(3)[k]
            t = axis - (axis @ n_c) * n_c
            if np.linalg.norm(t) > AXIS_TOL:
                break
    else:
        axis = u_axis
        t = axis - (axis @ n_c) * n_c
    if not np.linalg.norm(t) > AXIS_TOL * np.linalg.norm(axis):
        raise ProxygridError(
            f"u_axis: expected a direction not normal to the patch at the center, got "
            f"{axis.tolist()} along the normal {n_c.tolist()}"
        )
    # The uv direction whose 3D image best follows t, turned onto +u.
    wdir = np.linalg.solve(j.T @ j, j.T @ t)
    wdir = wdir / np.linalg.norm(wdir)
    rot = np.array([[wdir[0], wdir[1]], [-wdir[1], wdir[0]]])
    uv = uv @ rot.T
    u_dir = j @ wdir
    v_dir = j @ np.array([-wdir[1], wdir[0]])
    return uv, u_dir / np.linalg.norm(u_dir), v_dir / np.linalg.norm(v_dir), anchor, face


def flatten(
    vertices,
    faces,
    *,
    center,
    method: Method = "conformal",
    u_axis=None,
    spheres=None,
) -> Flattening:
    """Flatten one connected piece of a patch, centred on a point and turned to an axis.

    The winding is made consistent first (`orient_faces`). The requested map is computed; if it
    flips a face (see `flipped_faces`; faces of zero 3D area do not count), the other map is
    tried, then the mean-value embedding (`proxygrid.tutte`), which cannot fold on a disk-like
    piece; if that one folds too the patch is rejected: a folded map is never returned.
    The map is reflected if needed so that it preserves the orientation of the faces, then
    translated so that the point of the patch closest to `center` (exact closest point on the
    nearest face, by barycentric interpolation) maps to (0, 0), and rotated so that +u follows
    `u_axis` projected onto the tangent plane at that point. That direction is matched through
    the area-weighted mean Jacobian (uv -> 3D) of the faces sharing a vertex with the anchor face.

    Parameters
    ----------
    vertices : (n, 3) float
        Vertex positions.
    faces : (m, 3) int
        Triangles of one piece, connected through shared edges, manifold and orientable.
    center : (3,) float
        The force center; it may lie off the surface.
    method : {"conformal", "planar", "boundary-first"}
        The map to try first: the least-squares conformal map (`lscm`, scaled to the 3D area; the
        default, DESIGN.md's), the projection on the fitted plane (`planar`, lengths in the plane
        kept), or the boundary-first conformal map that keeps lengths where the surface leaves the
        spheres (zero log scale factor there, Sawhney and Crane 2017): well posed, so it converges
        to the surface's own map as the mesh is refined, whatever its triangulation; a patch that
        is not a disk or has faces of zero area gets the LSCM instead.
    u_axis : (3,) float, optional
        The 3D direction that +u follows. Default: the world axis x, y or z least aligned with
        the patch normal (smallest absolute component of `normal`; x before y before z on a tie;
        the next one should its tangent part at the center vanish).
    spheres : ((s, 3) float, (s,) float), optional
        Centers and radii of the region the patch was gathered for (the faces with a vertex
        inside). With them the boundary-first map keeps lengths where the surface leaves the union of
        the spheres (its log scale factor is 0 there) and is not rescaled, so the map of the part
        inside does not depend on how far the patch's outer ring of faces reaches. Without them,
        lengths are kept along the patch's border and the map is scaled to the 3D area.

    Returns
    -------
    Flattening
        uv, oriented faces, normal, u_dir, v_dir, flipped, method used, anchor, anchor_face.

    Raises
    ------
    ProxygridError
        For bad input; a patch that is not one piece, has non-manifold edges or is not
        orientable; a u_axis along the normal; or a patch that every map folds.
    """
    v = _as_vertices(vertices)
    f = _as_faces(faces, len(v))
    c = _as_point(center, "center")
    axis = None if u_axis is None else _as_point(u_axis, "u_axis")
    if axis is not None and not np.linalg.norm(axis) > 0:
        raise ProxygridError("u_axis: expected a nonzero direction, got [0, 0, 0]")
    if method not in _METHODS:
        raise ProxygridError(f"method: expected one of {_METHODS}, got {method!r}")
    sph = None if spheres is None else _as_spheres(spheres)

    o = _orient(f)
    if o.n_nonmanifold:
        raise ProxygridError(
            f"faces: expected a manifold patch, got {o.n_nonmanifold} edges with 3+ faces"
        )
    if o.n_pieces > 1:
        raise ProxygridError(
            f"faces: expected one piece connected through edges, got {o.n_pieces}; "
            "flatten each piece on its own"
        )
    if not o.consistent:
        raise ProxygridError("faces: the patch is not orientable (a Möbius-like strip)")
    patch = _patch(v, o.faces)

    makers = {
        "conformal": lambda: _lscm_local(patch, _default_pins(patch)),
        "planar": lambda: _planar_local(patch),
        "boundary-first": lambda: _boundary_first_local(patch, sph),
        "mean-value": lambda: mean_value_embedding(patch.points, patch.faces, c),
    }
    # the embedding that cannot fold is the last resort, after both maps a user can ask for
    order = [method] + [x for x in _FALLBACKS if x != method] + ["mean-value"]
    folds = {}
    for name in order:
        uv = makers[name]()
        signed = _signed_areas(uv, patch.faces)
        if signed.sum() < 0:
            uv[:, 1] = -uv[:, 1]
            signed = -signed
        flipped = _flipped(signed)
        n_fold = int(np.count_nonzero(flipped & ~patch.degenerate))
        if n_fold == 0:
            break
        folds[name] = n_fold
    else:
        raise ProxygridError(
            "faces: the patch folds: "
            + ", ".join(f"the {k} map flips {n} of {len(f)} faces" for k, n in folds.items())
        )

    normal = _mean_normal(patch)
    uv, u_dir, v_dir, anchor, face = _place(patch, uv, c, normal, axis)
    return Flattening(
        uv=_scatter(patch, len(v), uv),
        faces=o.faces,
        normal=normal,
        u_dir=u_dir,
        v_dir=v_dir,
        flipped=flipped,
        method=name,
        anchor=anchor,
        anchor_face=face,
    )
