"""Is a flattening one-to-one where the grid needs it? Coverage by the winding number of the boundary.

A map with no flipped face is locally injective, but a patch can still overlap itself in (u,v) (a
curved piece whose boundary winds over itself). For an orientation-preserving, locally injective
map, the number of triangles over a point is the winding number of the patch's oriented boundary
around it: the sum, over boundary edges directed as their faces traverse them, of the signed angle
they subtend, over 2 pi. No loop needs to be traced.
"""

from __future__ import annotations

import numpy as np

#: Points per chunk, to bound memory at points x boundary edges.
_CHUNK = 2048


def boundary_edges(faces: np.ndarray) -> np.ndarray:
    """(b, 2) directed edges used by exactly one face, in the direction that face traverses them."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(e, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return e[counts[inverse.ravel()] == 1]


def coverage(uv: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(p,) the winding number of the oriented boundary of (uv, faces) around each point, rounded."""
    edges = boundary_edges(faces)
    out = np.zeros(len(points), dtype=np.int64)
    if edges.size == 0 or len(points) == 0:
        return out
    a, b = uv[edges[:, 0]], uv[edges[:, 1]]
    for start in range(0, len(points), _CHUNK):
        p = points[start : start + _CHUNK, None, :]
        da, db = a[None] - p, b[None] - p
        cross = da[..., 0] * db[..., 1] - da[..., 1] * db[..., 0]
        dot = (da * db).sum(axis=2)
        out[start : start + _CHUNK] = np.rint(np.arctan2(cross, dot).sum(axis=1) / (2 * np.pi))
    return out
