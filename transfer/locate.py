"""Point location in a triangle mesh laid out in (u, v), and interpolation of vertex fields.

Used to lift grid nodes onto the surface (the flattened patch's 3-D positions interpolated at the
nodes) and to sample any field given at mesh vertices at scattered points.

The search is vectorized: the triangles' bounding boxes are binned into a uniform grid of buckets
(about one triangle per bucket) laid over the points' bounding box, every point is paired with
the triangles of its bucket, and all pairs are tested at once; points are processed in a few
chunks to bound memory. The work is about (points) x (triangles per bucket) when the points are
spread over their bounding box, as grid nodes are, however uneven the triangles; it grows when
points and much smaller than average triangles crowd together in one small part of that box.

A point is inside a triangle when its smallest barycentric coordinate is >= -BARY_TOL; of the
triangles that hold a point (several for a point on a shared edge or vertex) the one with the
largest smallest coordinate wins, exact ties to the lowest face index. Degenerate (zero-area)
triangles are skipped. A point in no triangle is reported through ``inside``, never clamped to a
nearby triangle.
"""

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ._errors import TransferError
from ._tolerances import BARY_TOL, DEGENERATE_RTOL
from ._validate import as_faces, as_uv
from .grid import Grid

#: Candidate (point, triangle) pairs tested at once; bounds the search's memory (~100 MB).
_PAIRS_PER_CHUNK = 1 << 21
#: Bucket entries per triangle beyond which the buckets are coarsened (a few huge triangles).
_ENTRIES_PER_TRIANGLE = 8
#: locate_nodes pads each triangle's box by this many BARY_TOL times its extent (2 covers the
#: tolerance exactly, the rest round-off).
_NODE_BOX_PAD = 4.0
#: locate_nodes widens each box's node range by this many ulps (relative) of round-off.
_NODE_INDEX_SLACK = 1e-12


class Location(NamedTuple):
    """Where each point lies in a triangle mesh.

    Attributes
    ----------
    face : (p,) int64
        Index of the triangle holding the point, -1 where not inside.
    bary : (p, 3) float64
        Barycentric coordinates on the face's three vertices (in faces' order), summing to 1,
        each >= -BARY_TOL (up to round-off); zeros where not inside. They are not clipped, so
        they reproduce the point and linear fields exactly.
    inside : (p,) bool
        Whether the point lies in a (non-degenerate) triangle.
    """

    face: np.ndarray
    bary: np.ndarray
    inside: np.ndarray


def locate_points(points, vertices_uv, faces) -> Location:
    """Find the triangle of a (u, v) mesh that holds each point, and its barycentric coordinates.

    Parameters
    ----------
    points : (p, 2) float
        (u, v) points to locate.
    vertices_uv : (n, 2) float
        (u, v) of the mesh vertices.
    faces : (m, 3) int
        Triangles as indices into vertices_uv. Either winding; degenerate ones are skipped.

    Returns
    -------
    Location
        face (p,) int64 (-1 where not inside), bary (p, 3) float64 (zeros where not inside),
        inside (p,) bool. ``bary[q] @ vertices_uv[faces[face[q]]]`` reproduces point q.

    Raises
    ------
    TransferError
        If an array has the wrong shape or dtype, a point or vertex is not finite, or a face
        index is out of range.
    """
    pts = as_uv(points, "points")
    verts = as_uv(vertices_uv, "vertices_uv")
    tris = as_faces(faces, verts.shape[0])
    count = pts.shape[0]
    face = np.full(count, -1, dtype=np.int64)
    bary = np.zeros((count, 3), dtype=np.float64)
    inside = np.zeros(count, dtype=bool)

    table = _triangle_table(verts, tris)
    if count == 0 or table is None:
        return Location(face, bary, inside)
    valid, coef, e1, e2, lo_t, hi_t = table
    # Buckets only where there are points: over the points' box clipped to the triangles'.
    lo = np.maximum(pts.min(axis=0), lo_t.min(axis=0))
    hi = np.minimum(pts.max(axis=0), hi_t.max(axis=0))
    if np.any(lo > hi):
        return Location(face, bary, inside)
    near = np.flatnonzero(((hi_t >= lo) & (lo_t <= hi)).all(axis=1))
    if near.size == 0:
        return Location(face, bary, inside)
    valid, coef, e1, e2 = valid[near], coef[near], e1[near], e2[near]
    buckets = _Buckets(lo_t[near], hi_t[near], lo, hi)

    cell = buckets.cell_of(pts)
    has_cell = cell >= 0
    cand = np.zeros(count, dtype=np.int64)
    cand[has_cell] = buckets.start[cell[has_cell] + 1] - buckets.start[cell[has_cell]]
    who = np.flatnonzero(cand)  # points with at least one candidate triangle
    if who.size == 0:
        return Location(face, bary, inside)

    # Chunks of consecutive points, each with about _PAIRS_PER_CHUNK candidate pairs.
    ends = np.cumsum(cand[who])
    cuts = np.searchsorted(ends, np.arange(1, ends[-1] // _PAIRS_PER_CHUNK + 1) * _PAIRS_PER_CHUNK)
    bounds = np.unique(np.concatenate([[0], cuts, [who.size]]))
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        chunk = who[lo:hi]
        tri, best, lam = _best_triangles(pts[chunk], cand[chunk], buckets, cell[chunk], coef)
        ok = best >= -BARY_TOL
        hit = chunk[ok]
        tri = tri[ok]
        face[hit] = valid[tri]
        bary[hit] = _refine(pts[hit], lam[ok], coef[tri], e1[tri], e2[tri])
        inside[hit] = True
    return Location(face, bary, inside)


def locate_nodes(grid, vertices_uv, faces) -> Location:
    """`locate_points` at every node of a regular grid, in the nodes' flat order (i*N + j).

    The same Location as ``locate_points(grid.node_uv().reshape(-1, 2), vertices_uv, faces)``
    (same faces, ties and barycentric coordinates, bit for bit), found without buckets: the grid is
    regular, so each triangle's nodes are those in its bounding box (padded to cover the bary
    tolerance), counted along each axis from the spacing (a node more at worst, tested and
    rejected). The work is about (triangles) +
    (nodes) x (triangles whose box holds a node); a few huge triangles covering many nodes fall
    back to the bucket search.

    Parameters
    ----------
    grid : Grid
    vertices_uv : (n, 2) float
    faces : (m, 3) int

    Returns
    -------
    Location
        Of the grid.size nodes.

    Raises
    ------
    TransferError
        As locate_points, or if grid is not a Grid.
    """
    if not isinstance(grid, Grid):
        raise TransferError(f"grid: expected a transfer.Grid, got {type(grid).__name__}")
    verts = as_uv(vertices_uv, "vertices_uv")
    tris = as_faces(faces, verts.shape[0])
    m, n = grid.shape
    count = m * n
    face = np.full(count, -1, dtype=np.int64)
    bary = np.zeros((count, 3), dtype=np.float64)
    inside = np.zeros(count, dtype=bool)
    if tris.shape[0] == 0:
        return Location(face, bary, inside)
    u = grid.origin[0] + grid.h * np.arange(m, dtype=np.float64)  # as Grid.node_uv
    v = grid.origin[1] + grid.h * np.arange(n, dtype=np.float64)
    i0, j0, su, per = _node_boxes(grid, verts, tris)
    cand = np.flatnonzero(per > 0)
    if cand.size == 0:
        return Location(face, bary, inside)
    if int(per[cand].sum()) > _PAIRS_PER_CHUNK:  # triangles much larger than the grid's cells
        return locate_points(grid.node_uv().reshape(-1, 2), verts, tris)
    table = _triangle_table(verts, tris[cand])
    if table is None:
        return Location(face, bary, inside)
    valid, coef, e1, e2 = table[:4]
    tri_face = cand[valid]  # the faces' own indices, ascending
    per_tri = per[tri_face]
    # every (node, triangle) pair, ordered by node, then by face
    owner_tri = np.repeat(np.arange(tri_face.size, dtype=np.int64), per_tri)
    k = np.arange(owner_tri.size, dtype=np.int64) - np.repeat(np.cumsum(per_tri) - per_tri, per_tri)
    span = su[tri_face][owner_tri]
    node = (i0[tri_face][owner_tri] + k % span) * n + j0[tri_face][owner_tri] + k // span
    order = np.sort(node * tri_face.size + owner_tri)
    node, tri = order // tri_face.size, order % tri_face.size
    pts = np.column_stack([u[node // n], v[node % n]])
    c = coef[tri]
    d = pts - c[:, :2]
    l1 = d[:, 0] * c[:, 2] + d[:, 1] * c[:, 3]
    l2 = d[:, 0] * c[:, 4] + d[:, 1] * c[:, 5]
    l0 = 1.0 - l1 - l2
    pick = _first_best(node, np.minimum(np.minimum(l0, l1), l2))
    hit = node[pick]
    t = tri[pick]
    lam = np.column_stack([l0[pick], l1[pick], l2[pick]])
    face[hit] = tri_face[t]
    bary[hit] = _refine(pts[pick], lam, coef[t], e1[t], e2[t])
    inside[hit] = True
    return Location(face, bary, inside)


def _first_best(node: np.ndarray, low: np.ndarray) -> np.ndarray:
    """For pairs sorted by node (then face) with their smallest barycentric coordinate ``low``:
    the pair of each node that attains its largest ``low``, the first (lowest face) of ties,
    for the nodes where that is >= -BARY_TOL."""
    first = np.flatnonzero(np.r_[True, node[1:] != node[:-1]])
    size = np.diff(np.r_[first, node.size])
    best = np.maximum.reduceat(low, first)
    is_best = np.flatnonzero(low == np.repeat(best, size))
    lead = np.ones(is_best.size, dtype=bool)
    lead[1:] = node[is_best[1:]] != node[is_best[:-1]]
    return is_best[lead][best >= -BARY_TOL]


def _node_boxes(grid: Grid, verts: np.ndarray, tris: np.ndarray):
    """For each triangle, the first node (i0, j0) of its bounding box (padded to cover the bary
    tolerance: a point within it lies at most 2 BARY_TOL times the box's extent outside), the box's
    node count along u, and its number of nodes."""
    p0, p1, p2 = (verts.take(tris[:, k], axis=0) for k in range(3))
    lo_t = np.minimum(np.minimum(p0, p1), p2)
    hi_t = np.maximum(np.maximum(p0, p1), p2)
    ext = hi_t - lo_t
    pad = _NODE_BOX_PAD * BARY_TOL * np.maximum(ext[:, 0], ext[:, 1])
    (ou, ov), h, (m, n) = grid.origin, grid.h, grid.shape
    i0 = _nodes_before(ou, h, m, lo_t[:, 0] - pad, first=True)
    i1 = _nodes_before(ou, h, m, hi_t[:, 0] + pad, first=False)
    j0 = _nodes_before(ov, h, n, lo_t[:, 1] - pad, first=True)
    j1 = _nodes_before(ov, h, n, hi_t[:, 1] + pad, first=False)
    su = i1 - i0
    return i0, j0, su, su * (j1 - j0)


def _nodes_before(origin: float, h: float, count: int, x: np.ndarray, *, first: bool) -> np.ndarray:
    """For each x, the index of the first node (``first``) or one past the last node of the
    axis origin + k h (k < count) near x, widened by a few ulps of round-off: the range between
    the two holds every node in [lo, hi], and perhaps one more (an extra candidate is tested and
    rejected; a node missed would change the result)."""
    s = (x - origin) / h
    slack = _NODE_INDEX_SLACK * (1.0 + np.abs(s) + abs(origin) / h)  # the nodes' round-off too
    k = np.ceil(s - slack) if first else np.floor(s + slack) + 1.0
    return np.clip(k, 0, count).astype(np.int64)


def _triangle_table(verts: np.ndarray, tris: np.ndarray):
    """For the non-degenerate triangles: their indices, corner a and the rows of the inverse of
    [e1 e2] (so that for a point x the coordinates on corners 1 and 2 are l1 = c1 . (x - a) and
    l2 = c2 . (x - a)), e1, e2, and their bounding boxes padded by the bary tolerance; None if
    every triangle is degenerate."""
    a = verts[tris[:, 0]]
    e1 = verts[tris[:, 1]] - a
    e2 = verts[tris[:, 2]] - a
    den = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    e3 = e2 - e1
    longest_sq = np.maximum(
        np.maximum(e1[:, 0] ** 2 + e1[:, 1] ** 2, e2[:, 0] ** 2 + e2[:, 1] ** 2),
        e3[:, 0] ** 2 + e3[:, 1] ** 2,
    )
    valid = np.flatnonzero(np.abs(den) > DEGENERATE_RTOL * longest_sq)
    if valid.size == 0:
        return None
    a, e1, e2 = a[valid], e1[valid], e2[valid]
    inv = 1.0 / den[valid]
    coef = np.column_stack(
        [a, e2[:, 1] * inv, -e2[:, 0] * inv, -e1[:, 1] * inv, e1[:, 0] * inv]
    )
    b, c = a + e1, a + e2
    lo_t = np.minimum(np.minimum(a, b), c)
    hi_t = np.maximum(np.maximum(a, b), c)
    pad = BARY_TOL * (hi_t - lo_t).max(axis=1, keepdims=True)  # covers the bary tolerance
    return valid, coef, e1, e2, lo_t - pad, hi_t + pad


def _refine(pts, lam, coef, e1, e2):
    """One step of iterative refinement of barycentric coordinates.

    On slivers the 2x2 solve loses digits along the ill-conditioned direction; correcting by the
    residual makes ``lam @ corners`` reproduce the point to round-off of the coordinates.
    """
    l1, l2 = lam[:, 1], lam[:, 2]
    r = pts - coef[:, :2] - l1[:, None] * e1 - l2[:, None] * e2
    l1 = l1 + r[:, 0] * coef[:, 2] + r[:, 1] * coef[:, 3]
    l2 = l2 + r[:, 0] * coef[:, 4] + r[:, 1] * coef[:, 5]
    return np.column_stack([1.0 - l1 - l2, l1, l2])


class _Buckets:
    """A uniform grid of buckets over the box [lo, hi], with the boxes that overlap each bucket.

    Every box must overlap [lo, hi]; boxes are clipped to it. The bucket size aims at one box per
    bucket and is doubled while boxes fall into more than _ENTRIES_PER_TRIANGLE buckets each on
    average (a few boxes much larger than the rest).
    """

    def __init__(self, lo_b: np.ndarray, hi_b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        count = lo_b.shape[0]
        self.lo = lo
        self.hi = hi
        extent = self.hi - self.lo
        size = max(float(np.sqrt(extent[0] * extent[1] / count)), float(extent.max()) / count)
        if not size > 0.0:  # [lo, hi] is a single point: one bucket
            size = 1.0
        while True:
            self.size = size
            self.shape = np.maximum(np.ceil(extent / size).astype(np.int64), 1)
            i0 = self._index(lo_b)
            i1 = self._index(hi_b)
            span = i1 - i0 + 1
            per_box = span[:, 0] * span[:, 1]
            total = int(per_box.sum())
            if total <= _ENTRIES_PER_TRIANGLE * count or self.shape.max() == 1:
                break
            size *= 2.0
        # Expand each box into the buckets it overlaps: entry k of box b is its bucket
        # (i0 + k % span_u, j0 + k // span_u).
        box = np.repeat(np.arange(count, dtype=np.int64), per_box)
        first = np.cumsum(per_box) - per_box
        k = np.arange(total, dtype=np.int64) - first[box]
        su = span[box, 0]
        iu = i0[box, 0] + k % su
        iv = i0[box, 1] + k // su
        key = iu * self.shape[1] + iv
        counts = np.bincount(key, minlength=int(self.shape[0] * self.shape[1]))
        # Sorting bucket*count + box (all distinct) orders by bucket, then by box, and is
        # several times faster than a stable argsort of the buckets.
        self.boxes = np.sort(key * count + box) % count
        self.start = np.concatenate([[0], np.cumsum(counts)])

    def _index(self, xy: np.ndarray) -> np.ndarray:
        """(n, 2) bucket indices of points in [lo, hi], clipped to the grid of buckets."""
        idx = np.floor((xy - self.lo) / self.size).astype(np.int64)
        return np.clip(idx, 0, self.shape - 1)

    def cell_of(self, pts: np.ndarray) -> np.ndarray:
        """(n,) flat bucket index of each point, -1 for points outside [lo, hi]."""
        within = ((pts >= self.lo) & (pts <= self.hi)).all(axis=1)
        idx = self._index(pts[within])
        cell = np.full(pts.shape[0], -1, dtype=np.int64)
        cell[within] = idx[:, 0] * self.shape[1] + idx[:, 1]
        return cell


def _best_triangles(pts, cand, buckets: _Buckets, cell, coef):
    """For points that each have cand > 0 candidates, the candidate with the largest smallest
    barycentric coordinate: (triangle index, that smallest coordinate, (q, 3) coordinates)."""
    total = int(cand.sum())
    first = np.cumsum(cand) - cand  # first pair of each point
    owner = np.repeat(np.arange(pts.shape[0], dtype=np.int64), cand)
    pos = np.arange(total, dtype=np.int64) + np.repeat(buckets.start[cell] - first, cand)
    tri = buckets.boxes[pos]
    c = coef[tri]
    d = pts[owner] - c[:, :2]
    l1 = d[:, 0] * c[:, 2] + d[:, 1] * c[:, 3]
    l2 = d[:, 0] * c[:, 4] + d[:, 1] * c[:, 5]
    l0 = 1.0 - l1 - l2
    low = np.minimum(np.minimum(l0, l1), l2)
    best = np.maximum.reduceat(low, first)
    # First pair of each point that attains its best (candidates are in ascending face order).
    is_best = np.flatnonzero(low == np.repeat(best, cand))
    lead = np.ones(is_best.size, dtype=bool)
    lead[1:] = owner[is_best[1:]] != owner[is_best[:-1]]
    pick = is_best[lead]
    lam = np.column_stack([l0[pick], l1[pick], l2[pick]])
    return tri[pick], best, lam


def sample_matrix(points, vertices_uv, faces) -> tuple[sp.csr_matrix, np.ndarray]:
    """Build S, the linear interpolation from mesh vertices to points: values = S @ field.

    Parameters
    ----------
    points : (p, 2) float
        (u, v) points.
    vertices_uv : (n, 2) float
        (u, v) of the mesh vertices.
    faces : (m, 3) int
        Triangles as indices into vertices_uv.

    Returns
    -------
    S : (p, n) scipy.sparse.csr_matrix
        Row q holds point q's barycentric coordinates on its triangle's vertices (explicit zeros
        dropped); rows of points outside the mesh are empty.
    inside : (p,) bool
        Whether each point lies in the mesh (rows that are not empty).

    Raises
    ------
    TransferError
        As locate_points.
    """
    verts = as_uv(vertices_uv, "vertices_uv")
    tris = as_faces(faces, verts.shape[0])
    loc = locate_points(points, verts, tris)
    return location_matrix(loc, tris, verts.shape[0]), loc.inside


def location_matrix(location: Location, faces, n_vertices: int) -> sp.csr_matrix:
    """S (p, n_vertices), the linear interpolation a Location defines: values = S @ field.

    Row q holds point q's barycentric coordinates on the vertices of its face (explicit zeros
    dropped); rows of points not inside are empty. ``sample_matrix`` is this after
    ``locate_points``; a Location kept from before (or some of its rows) gives the same matrix
    without locating again.

    Raises
    ------
    TransferError
        If faces is not (m, 3) indices into n_vertices vertices.
    """
    tris = as_faces(faces, n_vertices)
    inside = np.asarray(location.inside, dtype=bool)
    rows = np.repeat(np.flatnonzero(inside), 3)
    cols = tris[location.face[inside]].ravel()
    data = location.bary[inside].ravel()
    s = sp.csr_matrix((data, (rows, cols)), shape=(inside.shape[0], n_vertices))
    s.sum_duplicates()
    s.eliminate_zeros()
    return s


def interpolate(values, location: Location, faces) -> np.ndarray:
    """Interpolate a field given at mesh vertices at located points.

    Parameters
    ----------
    values : (n,) or (n, k) float
        The field at the mesh vertices.
    location : Location
        From locate_points on the same faces.
    faces : (m, 3) int
        The triangles the location refers to.

    Returns
    -------
    (p,) or (p, k) float64
        The field at the points, NaN where the point is not inside.

    Raises
    ------
    TransferError
        If values is not (n,) or (n, k) numbers, faces index outside values, or location is not
        a Location of consistent shapes whose faces exist.
    """
    try:
        vals = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise TransferError(
            f"values: expected an (n,) or (n, k) array of float, got {type(values).__name__}"
        ) from None
    if vals.ndim not in (1, 2):
        raise TransferError(
            f"values: expected an (n,) or (n, k) array of float, got shape {vals.shape}"
        )
    tris = as_faces(faces, vals.shape[0])
    if not isinstance(location, Location):
        raise TransferError(
            f"location: expected a transfer.Location, got {type(location).__name__}"
        )
    face = np.asarray(location.face)
    bary = np.asarray(location.bary, dtype=np.float64)
    inside = np.asarray(location.inside, dtype=bool)
    p = face.shape[0] if face.ndim == 1 else -1
    if face.ndim != 1 or bary.shape != (p, 3) or inside.shape != (p,):
        raise TransferError(
            "location: expected face (p,), bary (p, 3) and inside (p,), got shapes "
            f"{face.shape}, {bary.shape} and {inside.shape}"
        )
    hit = face[inside]
    if hit.size and (hit.min() < 0 or hit.max() >= tris.shape[0]):
        raise TransferError(
            f"location: expected face indices in [0, {tris.shape[0]}) where inside, got "
            f"[{hit.min()}, {hit.max()}] (was it located on other faces?)"
        )
    out = np.full((p,) + vals.shape[1:], np.nan)
    corner_vals = vals[tris[hit]]  # (q, 3) or (q, 3, k)
    w = bary[inside]
    if vals.ndim == 2:
        w = w[:, :, None]
    out[inside] = (w * corner_vals).sum(axis=1)
    return out
