"""A fill-reducing ordering for the flattening's sparse systems on large patches (issue 16): geometric
nested dissection.

The unknowns sit at the patch's points; each part is halved at the median of its widest axis, the
points of one half with a neighbour in the other (through the matrix) are the separator, numbered
after both halves, and the halves are split again, down to parts of ND_LEAF points. All parts of a
level are split at once (sorts over the whole patch, no loop over parts), and the order is the
post-order of the complete binary tree of parts. On the twice-subdivided bunny's head top (17,133
complex unknowns) SuperLU factorizes in this order in 89 ms against 162 with COLAMD, with the same
solution to 3e-11.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..._tolerances import ND_LEAF


def nested_dissection(points: np.ndarray, matrix: sp.spmatrix) -> np.ndarray:
    """(k,) a permutation of the k unknowns at ``points`` (k, 3) for ``matrix`` (k, k), whose
    pattern gives the neighbours: unknowns numbered part by part, each separator after its parts."""
    k = len(points)
    levels = max(0, int(np.ceil(np.log2(max(k, 1) / ND_LEAF))))
    coo = sp.coo_matrix(matrix)
    upper = coo.row < coo.col
    rows, cols = coo.row[upper].astype(np.int64), coo.col[upper].astype(np.int64)
    node = np.zeros(k, dtype=np.int64)  # the part each unknown is in, at the current depth
    done = np.full(k, -1, dtype=np.int64)  # the depth at which an unknown became a separator
    for depth in range(levels):
        live = np.flatnonzero(done < 0)
        if live.size == 0:
            break
        part = node[live]
        # each part is halved across its widest axis: its extents from the points sorted by part
        by_part = np.argsort(part, kind="stable")
        p3 = points[live[by_part]]
        first = np.flatnonzero(np.r_[True, part[by_part][1:] != part[by_part][:-1]])
        extent = np.maximum.reduceat(p3, first) - np.minimum.reduceat(p3, first)
        wide = np.repeat(np.argmax(extent, axis=1), np.diff(np.r_[first, live.size]))
        coord = np.empty(live.size)
        coord[by_part] = p3[np.arange(live.size), wide]
        order = np.lexsort((coord, part))
        sorted_part = part[order]
        start = np.searchsorted(sorted_part, sorted_part, side="left")
        count = np.searchsorted(sorted_part, sorted_part, side="right") - start
        upper_half = (np.arange(live.size) - start) >= count // 2
        new = node.copy()
        new[live[order]] = 2 * sorted_part + upper_half
        # separator: of each edge across the cut, its end in the lower half; edges between parts
        # never cross a later cut and are dropped
        same = node[rows] == node[cols]
        rows, cols = rows[same], cols[same]
        cross = new[rows] != new[cols]
        a, b = rows[cross], cols[cross]
        sep = np.where(new[a] % 2 == 0, a, b)
        done[sep] = depth
        keep = (done[rows] < 0) & (done[cols] < 0)
        rows, cols = rows[keep], cols[keep]
        node = np.where(done == depth, node, new)
    done = np.where(done < 0, levels, done)
    # post-order of the complete binary tree of depth `levels`: a node comes right after the last
    # leaf of its subtree and after the deeper nodes that share that leaf
    last_leaf = ((node + 1) << (levels - done)) - 1
    key = last_leaf * (levels + 1) + (levels - done)
    return np.argsort(key, kind="stable")
