"""The fallback flattening that cannot fold: Floater's mean-value embedding with a circular boundary.

For a triangulated disk whose boundary is fixed on a convex polygon, placing every inner vertex at a
positive weighted mean of its neighbours is one-to-one (Tutte 1963, Floater 2003). Mean-value
weights are always positive and keep the map close to conformal on gentle patches. A patch with
holes is made a disk first: each inner boundary loop is closed by a virtual vertex joined to it.
The outer loop is the one farthest from the force center. Used only when the conformal and planar
maps both fold.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..._errors import ProxygridError
from ..._tolerances import OUTER_TIE, TINY
from ...topology import border_halfedges, border_loops, cycle_order
from .geometry import PatchGeometry


def mean_value_uv(patch: PatchGeometry, center, spheres=None, detail=None) -> np.ndarray:
    """(k, 2) the mean-value embedding of the patch (the registry's flattener, the last resort).

    Parameters
    ----------
    patch : PatchGeometry
    center : (3,) float
        The force center: it picks the outer loop (see `mean_value_embedding`).
    spheres, detail
        Unused.
    """
    return mean_value_embedding(patch.points, patch.faces, center)


def _outer_loop(points, edges, loop_of_edge, lengths, center) -> int:
    """The label of the loop that becomes the circle: farthest from center, else the longest."""
    if center is None:
        return int(np.argmax(lengths))
    dist = np.linalg.norm(points[edges[:, 0]] - center, axis=1)
    per_loop = np.bincount(loop_of_edge)
    mean = np.bincount(loop_of_edge, weights=dist) / np.maximum(per_loop, 1)
    mean = np.where(per_loop > 0, mean, -np.inf)
    # loops that end the region (cut at the sphere, proxygrid.pipeline.cut) are all as far: the longest
    far = np.flatnonzero(mean >= mean.max() * (1 - OUTER_TIE))
    return int(far[np.argmax(lengths[far])])


def _close_holes(points, faces, edges, loop_of_edge, outer) -> tuple[np.ndarray, np.ndarray]:
    """Points and faces with every loop but the outer one closed by a virtual vertex (a disk)."""
    all_faces = [faces]
    all_points = [points]
    extra = len(points)
    for loop in np.unique(loop_of_edge):
        if loop == outer:
            continue
        le = edges[loop_of_edge == loop]
        centre = points[np.unique(le)].mean(axis=0)
        all_points.append(centre[None])
        # the face (b, a, centre) traverses the hole's edge opposite to the patch's face
        all_faces.append(np.c_[le[:, 1], le[:, 0], np.full(len(le), extra)])
        extra += 1
    return np.concatenate(all_points), np.concatenate(all_faces)


def _weights(P: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """Mean-value weights: corner angle alpha at vertex i adds tan(alpha/2)/|x_j - x_i| to w_ij."""
    n = len(P)
    rows, cols, vals = [], [], []
    for c in range(3):
        i, j, l = F[:, c], F[:, (c + 1) % 3], F[:, (c + 2) % 3]
        a, b = P[j] - P[i], P[l] - P[i]
        la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        cosang = np.clip(np.einsum("ij,ij->i", a, b) / np.maximum(la * lb, TINY), -1.0, 1.0)
        t = np.tan(np.arccos(cosang) / 2)
        rows += [i, i]
        cols += [j, l]
        vals += [t / np.maximum(la, TINY), t / np.maximum(lb, TINY)]
    w = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    w.sum_duplicates()
    return w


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

    Raises
    ------
    ProxygridError
        For a closed patch or one whose boundary touches itself at a vertex.
    """
    k = len(points)
    edges = border_halfedges(faces)
    if edges.size == 0:
        raise ProxygridError("faces: the patch is closed (no boundary): it cannot be flattened")
    out_deg = np.bincount(edges[:, 0], minlength=k)
    if out_deg.max() > 1:
        raise ProxygridError("faces: the patch's boundary touches itself at a vertex")
    loop_of_edge, lengths = border_loops(points, edges)
    outer = _outer_loop(points, edges, loop_of_edge, lengths, center)
    P, F = _close_holes(points, faces, edges, loop_of_edge, outer)
    n = len(P)
    w = _weights(P, F)

    order = cycle_order(edges[loop_of_edge == outer], k)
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
