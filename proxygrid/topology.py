"""Mesh topology and per-vertex geometry: the one home of edges, border loops, face adjacency,
orientation and vertex normals (as gpytoolbox keeps ``boundary_loops``, ``adjacency_matrix`` and
``per_vertex_normals`` apart).

Conventions: points (n, 3) float64, faces (m, 3) int indices into points. Half-edge ``3 f + j`` of
face f runs ``faces[f, j] -> faces[f, j + 1]``. Everything is vectorized over faces and edges.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

__all__ = [
    "Adjacency",
    "Orientation",
    "border_edges",
    "border_halfedges",
    "border_loops",
    "compact",
    "cross_rows",
    "cycle_order",
    "distinct",
    "edge_keys",
    "face_adjacency",
    "face_normals",
    "faces_around",
    "faces_touching",
    "half_edge_ends",
    "manifold_pieces",
    "n_pieces",
    "orient",
    "positions_in",
    "vertex_normals",
]


def distinct(values: np.ndarray, n: int) -> np.ndarray:
    """np.unique(values) for ints in [0, n): the sorted distinct values, found through a scratch
    array of n slots touched only where the values point (no sort of all the values, no pass over
    n), so a region's ids cost what the region holds, not what the mesh does."""
    values = np.asarray(values, dtype=np.int64).ravel()
    slot = np.empty(n, dtype=np.int64)  # never read where not written: no need to clear it
    pos = np.arange(values.size, dtype=np.int64)
    slot[values] = pos
    out = values[slot[values] == pos]  # one position per distinct value holds its slot
    out.sort()
    return out


def compact(values: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(values, return_inverse=True) for ints in [0, n), as `distinct`: the sorted
    distinct values and, in ``values``' shape, each value's index among them (a compact
    renumbering, e.g. of a patch's faces onto its own vertices)."""
    values = np.asarray(values, dtype=np.int64)
    out = distinct(values, n)
    slot = np.empty(n, dtype=np.int64)  # read only where ``out`` writes it
    slot[out] = np.arange(out.size, dtype=np.int64)
    return out, slot.take(values)


def edge_keys(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """One int64 per undirected edge a-b of a mesh with n vertices: min * n + max."""
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    return np.minimum(a, b) * n + np.maximum(a, b)


def border_edges(faces: np.ndarray, n_points: int) -> np.ndarray:
    """(e, 2) the edges used by one face only (the triangulation's border), each once as
    (smaller, larger) vertex, ordered by that pair."""
    a = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]])
    b = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    keys = np.sort(edge_keys(a, b, n_points))
    single = np.ones(len(keys), dtype=bool)
    same = keys[1:] == keys[:-1]
    single[1:] &= ~same
    single[:-1] &= ~same
    k = keys[single]
    return np.column_stack([k // n_points, k % n_points])


def border_halfedges(faces: np.ndarray) -> np.ndarray:
    """(e, 2) the border's half-edges in their faces' winding: the edges (faces[:, [0, 1]], then
    [1, 2], then [2, 0]) that no other face shares."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    if len(e) == 0:
        return e
    keys = edge_keys(e[:, 0], e[:, 1], int(faces.max()) + 1)
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    return e[counts[inverse.ravel()] == 1]


def border_loops(points: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For border edges (e, 2) of a patch: the loop each belongs to (connected through shared
    vertices, so a label per edge, not necessarily consecutive) and each label's 3D length."""
    k = len(points)
    g = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(k, k))
    _, comp = csgraph.connected_components(g, directed=False)
    loop = comp[edges[:, 0]]
    lengths = np.bincount(loop, weights=np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1))
    return loop, lengths


def cycle_order(edges: np.ndarray, n: int) -> np.ndarray:
    """The vertices of a directed cycle (e, 2) in order, starting after its smallest vertex's
    predecessor: list ranking by pointer jumping (no loop over the vertices)."""
    verts = edges[:, 0]
    succ = np.full(n, -1)
    succ[edges[:, 0]] = edges[:, 1]
    start = verts.min()
    last = edges[edges[:, 1] == start, 0][0]
    nxt = succ.copy()
    nxt[last] = last
    dist = np.zeros(n, dtype=np.int64)
    dist[verts] = (nxt[verts] != verts).astype(np.int64)
    for _ in range(64):
        far = nxt[verts]
        if np.all(nxt[far] == far):
            dist[verts] = dist[verts] + np.where(far != verts, dist[far], 0)
            break
        dist[verts] = dist[verts] + dist[far] * (far != verts)
        nxt[verts] = nxt[far]
    return verts[np.argsort(-dist[verts], kind="stable")]


class Adjacency(NamedTuple):
    """Faces across each edge of a triangulation."""

    nbr: np.ndarray  # (m, 3) face across edge j (faces[f, j] -> faces[f, j+1]), -1 unless manifold
    same: np.ndarray  # (m, 3) bool: that face traverses the edge in the same direction
    f1: np.ndarray  # (p,) every pair of faces sharing an edge, manifold or not (for pieces)
    f2: np.ndarray
    n_nonmanifold: int  # edges with three faces or more
    pair_edge: np.ndarray | None = None  # (p,) the half-edge (3 f1 + j) of f1 on the edge it shares with f2


def _sorted_keys(key: np.ndarray, bound: int) -> tuple[np.ndarray, np.ndarray]:
    """(order, key[order]): the keys (in [0, bound)) sorted, ties by position. One sort of
    key * len + position (all distinct, several times faster than an argsort) when that fits in
    an int64, an argsort otherwise."""
    k = len(key)
    if k and bound <= np.iinfo(np.int64).max // k - 1:
        comp = key * k + np.arange(k, dtype=np.int64)
        comp.sort()
        order = comp % k
        return order, key.take(order)
    order = np.argsort(key, kind="stable")
    return order, key.take(order)


def face_adjacency(faces: np.ndarray) -> Adjacency:
    """Faces across each edge, from the sorted undirected edge keys."""
    m = len(faces)
    f = np.asarray(faces, dtype=np.int64)
    a = f.ravel()
    nxt_corner = np.empty_like(f)
    nxt_corner[:, :2] = f[:, 1:]
    nxt_corner[:, 2] = f[:, 0]
    b = nxt_corner.ravel()
    n = int(f.max()) + 1
    key = edge_keys(a, b, n)
    order, ks = _sorted_keys(key, n * n)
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
    return Adjacency(
        nbr=nbr.reshape(m, 3),
        same=same.reshape(m, 3),
        f1=order[idx] // 3,
        f2=order[idx + 1] // 3,
        n_nonmanifold=int(np.count_nonzero(eq[:-2] & ~prev & nxt)),
        pair_edge=order[idx],
    )


def n_pieces(adj: Adjacency, m: int, keep: np.ndarray | None = None) -> int:
    """Pieces of the m faces connected through shared edges (manifold or not); with ``keep``
    (p,) bool, through the pairs of faces it keeps only."""
    if adj.pair_edge is None:
        f1, f2 = (adj.f1, adj.f2) if keep is None else (adj.f1[keep], adj.f2[keep])
        graph = sp.csr_matrix((np.ones(len(f1)), (f1, f2)), shape=(m, m))
    else:
        # a row per face, an entry per half-edge: the face across it where a pair starts there
        # (each sorted half-edge starts one pair at most), else the face itself; no sorting
        edge, f2 = (adj.pair_edge, adj.f2) if keep is None else (adj.pair_edge[keep], adj.f2[keep])
        indices = np.repeat(np.arange(m, dtype=np.int64), 3)
        indices[edge] = f2
        graph = sp.csr_matrix((np.ones(3 * m), indices, np.arange(0, 3 * m + 1, 3)), shape=(m, m))
    return int(csgraph.connected_components(graph, directed=True, connection="weak")[0])


class Orientation(NamedTuple):
    faces: np.ndarray
    consistent: bool
    n_pieces: int
    n_nonmanifold: int
    adjacency: Adjacency | None = None  # of ``faces`` as returned, when no face was re-wound


def _manifold_rows(adj: Adjacency, m: int) -> np.ndarray:
    """(3 m,) each face's three neighbours across manifold edges (itself across an edge without
    one): the column indices of the face graph's CSR rows, three a face, no sorting."""
    return np.where(adj.nbr >= 0, adj.nbr, np.arange(m)[:, None]).ravel()


def manifold_pieces(adj: Adjacency, m: int) -> tuple[int, np.ndarray]:
    """The pieces of the m faces connected through manifold edges: their count and each face's label."""
    graph = sp.csr_matrix((np.ones(3 * m), _manifold_rows(adj, m), np.arange(0, 3 * m + 1, 3)), shape=(m, m))
    count, labels = csgraph.connected_components(graph, directed=True, connection="weak")
    return int(count), labels


def half_edge_ends(faces: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two vertices of the half-edges ``h`` (3 f + j: face f from its corner j to the next)."""
    flat = faces.ravel()
    return flat[h], flat[h - h % 3 + (h + 1) % 3]


def positions_in(ids: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pos, found): where each of ``values`` sits in the sorted ``ids`` and whether it is there
    (``pos`` is a valid index only where ``found``)."""
    if len(ids) == 0:
        return np.zeros(len(values), dtype=np.int64), np.zeros(len(values), dtype=bool)
    pos = np.minimum(np.searchsorted(ids, values), len(ids) - 1)
    return pos, ids[pos] == values


def _flips(adj: Adjacency, m: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Each face's flip relative to the root of its piece (a breadth-first tree of the face
    graph through manifold edges, flips accumulated by pointer jumping), the pieces' labels and
    their number."""
    own = np.arange(m)
    count, labels = manifold_pieces(adj, m)
    indices = _manifold_rows(adj, m)
    indptr = np.append(np.arange(0, 3 * m + 1, 3), 0)
    roots = np.zeros(1, np.int64) if count == 1 else np.unique(labels, return_index=True)[1]
    root = m  # a virtual root joined to the lowest face of each piece
    indptr[m + 1] = indptr[m] + count
    tree = sp.csr_matrix(
        (np.ones(len(indices) + count), np.concatenate([indices, roots]), indptr),
        shape=(m + 1, m + 1),
    )
    _, pred = csgraph.breadth_first_order(tree, root, directed=True, return_predecessors=True)
    ptr = pred.astype(np.int64)
    ptr[root] = root
    acc = np.zeros(m + 1, dtype=bool)
    across = np.argmax(adj.nbr == ptr[:m, None], axis=1)  # 0 for roots, masked below
    acc[:m] = adj.same[own, across] & (ptr[:m] != root)
    while not np.all(ptr == root):
        acc ^= acc[ptr]
        ptr = ptr[ptr]
    return acc[:m], labels, int(count)


def orient(faces: np.ndarray) -> Orientation:
    """Consistent winding over each piece (faces connected through manifold edges), keeping the
    winding of the majority of its faces (ties: the lowest face's); a flipped face (a, b, c)
    becomes (a, c, b). ``consistent`` is False for a non-orientable piece (a best effort then)."""
    m = len(faces)
    adj = face_adjacency(faces)
    has = adj.nbr >= 0
    if not adj.same[has].any():
        # already wound consistently (the usual case): no breadth-first tree, only the pieces' count
        return Orientation(faces.copy(), True, manifold_pieces(adj, m)[0], adj.n_nonmanifold, adj)
    flip, labels, count = _flips(adj, m)
    if count == 1:
        if 2 * np.count_nonzero(flip) > m:
            flip = ~flip
    else:
        n_flip = np.bincount(labels, weights=flip, minlength=count)
        size = np.bincount(labels, minlength=count)
        flip ^= (2 * n_flip > size)[labels]
    bad = has & (adj.same ^ flip[:, None] ^ flip[np.where(has, adj.nbr, 0)])
    out = faces.copy()
    out[flip] = out[flip][:, [0, 2, 1]]
    return Orientation(out, not bad.any(), count, adj.n_nonmanifold, None if flip.any() else adj)


def faces_touching(faces: np.ndarray, marked: np.ndarray) -> np.ndarray:
    """(m,) bool: the faces with a corner among the ``marked`` (n,) bool vertices. The sums of
    the faces around those vertices (`vertex_normals`, an area-weighted mean) taken over these
    faces alone are the same, bit for bit, as over all."""
    return marked.take(faces[:, 0]) | marked.take(faces[:, 1]) | marked.take(faces[:, 2])


def faces_around(faces: np.ndarray, corners: np.ndarray, n: int) -> np.ndarray:
    """The faces (rows of ``faces``, over n vertices) with a corner among the vertex ids
    ``corners``: all that sums over faces round those vertices need (`faces_touching`)."""
    marked = np.zeros(n, dtype=bool)
    marked[corners] = True
    return faces[faces_touching(faces, marked)]


def face_centroids(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m, 3) the mean of each face's corners: ``points[faces].mean(axis=1)`` to the bit, by three
    gathers instead of an (m, 3, 3) copy (four times faster on large patches)."""
    points, faces = np.asarray(points), np.asarray(faces)
    total = points.take(faces[:, 0], axis=0)
    total += points.take(faces[:, 1], axis=0)
    total += points.take(faces[:, 2], axis=0)
    total /= 3.0
    return total


def face_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m, 3) (p1 - p0) x (p2 - p0) per face: twice its area times its unit normal, in its winding."""
    points, faces = np.asarray(points), np.asarray(faces)
    p0, p1, p2 = (points.take(faces[:, k], axis=0) for k in range(3))
    return cross_rows(p1 - p0, p2 - p0)


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (s, 3) arrays: np.cross's products written out (the same bits,
    without its reshaping)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def vertex_normals(points: np.ndarray, faces: np.ndarray, *, unit: bool = True, incidence=None) -> np.ndarray:
    """(n, 3) area-weighted vertex normals in the faces' winding: the sum of the adjacent faces'
    `face_normals`, made unit length (zero where they cancel) unless ``unit`` is False.

    ``incidence`` (n, m), a vertex-to-face matrix, sums through a sparse product (faster when
    the same mesh is asked many times); otherwise by bincount.
    """
    fn = face_normals(points, faces)
    if incidence is not None:
        vn = np.asarray(incidence @ fn)
    else:
        n = len(points)
        vn = np.column_stack(
            [np.bincount(faces.ravel(), weights=np.repeat(fn[:, d], 3), minlength=n) for d in range(3)]
        )
    if not unit:
        return vn
    length = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.where(length > 0, length, 1.0)
