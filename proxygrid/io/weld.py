"""The welded view of a mesh (`proxygrid.io.mesh.Mesh`): vertices joined by position, and the faces it
keeps. Both linear after a KD-tree build: no sort of the whole mesh.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .._tolerances import WELD_TOLERANCE

#: Points per leaf of the mesh's KD-tree: twice cKDTree's default, a third less memory for its nodes
#: (39 against 55 MB at 2.2M vertices) at the same ball-query speed.
KDTREE_LEAF = 32
_EDGE_BLOCK = 1 << 20  # faces a block in `kept_faces`


def weld(vertices: NDArray[np.float64]) -> tuple[NDArray[np.int64] | None, NDArray[np.int64] | None, cKDTree]:
    """Weld by position: (weld_index (n,), index of each welded vertex's first copy (w,), the
    KD-tree over ``vertices``); None, None and the tree when no two vertices weld.

    Vertices within WELD_TOLERANCE * bbox diagonal are joined (transitively); welded vertices are
    numbered in order of their first copy, so a mesh without duplicates welds to itself. Linear
    after the KD-tree: no sort of the vertices.
    """
    n = len(vertices)
    diagonal = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    radius = WELD_TOLERANCE * diagonal
    tree = cKDTree(vertices, leafsize=KDTREE_LEAF)
    pairs = tree.query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        return None, None, tree
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    first = np.full(count, n, dtype=np.int64)
    np.minimum.at(first, labels, np.arange(n, dtype=np.int64))  # each group's first copy
    is_first = np.zeros(n, dtype=bool)
    is_first[first] = True
    rank_at = np.cumsum(is_first) - 1  # welded number of the group whose first copy sits there
    return rank_at[first[labels]].astype(np.int64), np.flatnonzero(is_first).astype(np.int64), tree


def kept_faces(faces: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Which faces the welded mesh keeps: not degenerate (two corners on one vertex), and the first
    copy of a face repeated on the same three corners in the same winding (copies would make every
    edge of it non-manifold and cut the surface apart there; a face and its reverse, a two-sided
    sliver, are both kept).

    Linear: a repeat also repeats its directed edge from its lowest corner, so only faces whose such
    edge occurs twice (counted in a sparse matrix, a bucket sort by row) are compared exactly. The
    edges are 32-bit and made a block of faces at a time, so the temporaries stay small beside the
    faces themselves.
    """
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])
    if not keep.any():
        return keep
    kept = None if keep.all() else np.flatnonzero(keep)
    live = faces if kept is None else faces[kept]
    w = int(live.max()) + 1
    index = np.int32 if w < np.iinfo(np.int32).max else np.int64
    a = np.empty(len(live), dtype=index)
    b = np.empty(len(live), dtype=index)
    rows = np.arange(min(len(live), _EDGE_BLOCK))
    for start in range(0, len(live), _EDGE_BLOCK):  # blocks of a million faces, not a loop over faces
        block = live[start : start + _EDGE_BLOCK]
        low = np.argmin(block, axis=1)
        a[start : start + len(block)] = block[rows[: len(block)], low]
        b[start : start + len(block)] = block[rows[: len(block)], (low + 1) % 3]
    counts = csr_matrix((np.ones(len(live), dtype=np.int32), (a, b)), shape=(w, w))
    if not counts.nnz or counts.data.max() <= 1:
        return keep  # the usual case: no directed edge twice, no repeat
    # the faces whose lowest corner starts an edge seen twice, then their own edge's count
    repeated_row = np.zeros(w, dtype=bool)
    repeated_row[np.repeat(np.arange(w), np.diff(counts.indptr))[counts.data > 1]] = True
    near = np.flatnonzero(repeated_row[a])
    twice = near[np.asarray(counts[a[near], b[near]]).ravel() > 1]
    cand = twice if kept is None else kept[twice]
    low = np.argmin(faces[cand], axis=1)
    corners = np.take_along_axis(faces[cand], (low[:, None] + np.arange(3)) % 3, axis=1)
    _, first_copy = np.unique(corners, axis=0, return_index=True)
    repeat = np.ones(len(cand), dtype=bool)
    repeat[first_copy] = False
    keep[cand[repeat]] = False
    return keep
