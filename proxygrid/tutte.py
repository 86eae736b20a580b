"""The fallback flattening that cannot fold: Floater's mean-value embedding with a circular boundary.

For a triangulated disk whose boundary is fixed on a convex polygon, placing every inner vertex at a
positive weighted mean of its neighbours is one-to-one (Tutte 1963, Floater 2003). Mean-value
weights are always positive and keep the map close to conformal on gentle patches. A patch with
holes is made a disk first: each inner boundary loop is closed by a virtual vertex joined to it.
The outer loop is the one farthest from the force center. Used only when the conformal and planar maps both fold.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from ._errors import ProxygridError

#: Loops whose mean distance from the center is within this relative margin of the farthest tie
#: for the outer one (the region's edge); the longest of them is taken.
OUTER_TIE = 1e-3


def border_loops(points: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For border edges (e, 2) of a patch: the loop each belongs to (connected through shared
    vertices, so a label per edge, not necessarily consecutive) and each label's 3D length."""
    k = len(points)
    g = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(k, k))
    _, comp = connected_components(g, directed=False)
    loop = comp[edges[:, 0]]
    lengths = np.bincount(loop, weights=np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1))
    return loop, lengths


def _boundary(faces: np.ndarray) -> np.ndarray:
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    _, inverse, counts = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True, return_counts=True)
    return e[counts[inverse.ravel()] == 1]


def _ranks_to_end(edges: np.ndarray, n: int) -> np.ndarray:
    """Cyclic order of a directed cycle: list ranking of the cycle cut before its smallest vertex."""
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


def mean_value_embedding(points: np.ndarray, faces: np.ndarray, center: np.ndarray | None = None) -> np.ndarray:
    """(k, 2) a one-to-one flattening of a connected, oriented, manifold patch with a boundary.

    Parameters
    ----------
    points : (k, 3) float
        The patch's vertices (all used by faces).
    faces : (m, 3) int
        Consistently wound triangles.
    center : (3,) float, optional
        The force center: the outer loop is the one farthest from it on average (where the region
        ends), so a mesh's own open border inside the region becomes a hole; of loops as far (all
        on the sphere, the region's edge cut exactly), the longest. Default: the longest.

    Returns
    -------
    (k, 2) float
        uv with the outer boundary on a circle (by 3D arc length) and the same total area as 3D.
    """
    k = len(points)
    edges = _boundary(faces)
    if edges.size == 0:
        raise ProxygridError("faces: the patch is closed (no boundary): it cannot be flattened")
    out_deg = np.bincount(edges[:, 0], minlength=k)
    if out_deg.max() > 1:
        raise ProxygridError("faces: the patch's boundary touches itself at a vertex")
    loop_of_edge, lengths = border_loops(points, edges)
    if center is None:
        outer = int(np.argmax(lengths))
    else:
        dist = np.linalg.norm(points[edges[:, 0]] - center, axis=1)
        per_loop = np.bincount(loop_of_edge)
        mean = np.bincount(loop_of_edge, weights=dist) / np.maximum(per_loop, 1)
        mean = np.where(per_loop > 0, mean, -np.inf)
        # loops that end the region (cut at the sphere, proxygrid.cut) are all as far: the longest
        far = np.flatnonzero(mean >= mean.max() * (1 - OUTER_TIE))
        outer = int(far[np.argmax(lengths[far])])
    # close every inner loop by a virtual vertex, so the patch is a disk
    all_faces = [faces]
    all_points = [points]
    extra = k
    for loop in np.unique(loop_of_edge):
        if loop == outer:
            continue
        le = edges[loop_of_edge == loop]
        centre = points[np.unique(le)].mean(axis=0)
        all_points.append(centre[None])
        # the face (b, a, centre) traverses the hole's edge opposite to the patch's face
        all_faces.append(np.c_[le[:, 1], le[:, 0], np.full(len(le), extra)])
        extra += 1
    P = np.concatenate(all_points)
    F = np.concatenate(all_faces)
    n = len(P)

    # mean-value weights: corner angle alpha at vertex i adds tan(alpha/2)/|x_j - x_i| to w_ij
    rows, cols, vals = [], [], []
    for c in range(3):
        i, j, l = F[:, c], F[:, (c + 1) % 3], F[:, (c + 2) % 3]
        a, b = P[j] - P[i], P[l] - P[i]
        la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        cosang = np.clip(np.einsum("ij,ij->i", a, b) / np.maximum(la * lb, 1e-300), -1.0, 1.0)
        t = np.tan(np.arccos(cosang) / 2)
        rows += [i, i]
        cols += [j, l]
        vals += [t / np.maximum(la, 1e-300), t / np.maximum(lb, 1e-300)]
    w = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    w.sum_duplicates()

    order = _ranks_to_end(edges[loop_of_edge == outer], k)
    seg = np.linalg.norm(points[np.roll(order, -1)] - points[order], axis=1)
    theta = 2 * np.pi * np.concatenate([[0.0], np.cumsum(seg)[:-1]]) / seg.sum()
    uv = np.zeros((n, 2))
    fixed = np.zeros(n, dtype=bool)
    fixed[order] = True
    uv[order] = np.c_[np.cos(theta), np.sin(theta)]
    free = np.flatnonzero(~fixed)
    if free.size:
        lap = sp.diags(np.asarray(w.sum(axis=1)).ravel()) - w
        a = lap[free][:, free].tocsc()
        rhs = -(lap[free][:, order] @ uv[order])
        uv[free] = spla.splu(a).solve(rhs)
    uv = uv[:k]
    cross3 = np.cross(points[faces[:, 1]] - points[faces[:, 0]], points[faces[:, 2]] - points[faces[:, 0]])
    area3 = 0.5 * np.linalg.norm(cross3, axis=1).sum()
    d1, d2 = uv[faces[:, 1]] - uv[faces[:, 0]], uv[faces[:, 2]] - uv[faces[:, 0]]
    area2 = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]).sum()
    return uv * np.sqrt(area3 / area2)
