"""Closest points on triangles: of many points at once, each on its own triangle (`closest_pairs`),
and on a whole surface (`closest_on_surface`, candidates from KD-trees, then the exact distance).

Used by the followers (`proxygrid.pipeline.follow`: a piece that cannot be solved alone takes the motion of
its closest point on a solved one) and by the placement of the grid's center (`flatten.place`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .._tolerances import CLOSEST_CANDIDATES, TINY
from ..topology import face_centroids


class Closest(NamedTuple):
    """For each query point: the squared distance to its closest point, the triangle that holds it
    (an index into the faces given) and its barycentric coordinates there (3,)."""

    d2: np.ndarray
    face: np.ndarray
    bary: np.ndarray


def closest_pairs(
    p: np.ndarray, tri: np.ndarray, degenerate: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The closest point on triangle ``tri[k]`` (k, 3, 3) to point ``p[k]`` (k, 3): squared
    distances (k,) and barycentric coordinates (k, 3). A degenerate triangle (``degenerate``, by
    default one with no area up to round-off) is taken as its three edges."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    v0, v1, d = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", d, v0)
    d21 = np.einsum("ij,ij->i", d, v1)
    den = d00 * d11 - d01 * d01
    ok = den > TINY * np.maximum(d00 * d11, TINY) if degenerate is None else ~degenerate
    den = np.where(ok, den, 1.0)
    beta = (d11 * d20 - d01 * d21) / den
    gamma = (d00 * d21 - d01 * d20) / den
    inside = ok & (beta >= 0) & (gamma >= 0) & (beta + gamma <= 1)
    nrm = np.cross(v0, v1)
    n2 = np.where(ok, np.einsum("ij,ij->i", nrm, nrm), 1.0)
    dists = [np.where(inside, np.einsum("ij,ij->i", d, nrm) ** 2 / n2, np.inf)]
    ts = []
    for s, e in ((a, b), (b, c), (c, a)):
        se = e - s
        ll = np.einsum("ij,ij->i", se, se)
        t = np.clip(np.einsum("ij,ij->i", p - s, se) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
        r = p - (s + t[:, None] * se)
        ts.append(t)
        dists.append(np.einsum("ij,ij->i", r, r))
    dist = np.stack(dists)  # (4, k): the plane, then the edges (a, b), (b, c), (c, a)
    which = np.argmin(dist, axis=0)
    rows = np.arange(len(p))
    bary = np.zeros((len(p), 3))
    on_plane = which == 0
    bary[on_plane] = np.stack([1 - beta - gamma, beta, gamma], axis=1)[on_plane]
    for j in range(3):
        sel = which == j + 1
        bary[sel, j] = 1.0 - ts[j][sel]
        bary[sel, (j + 1) % 3] = ts[j][sel]
    return dist[which, rows], bary


def closest_on_surface(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> Closest:
    """For each of ``points`` (n, 3), its closest point on the triangles ``faces`` (m, 3) (indices
    into ``vertices``).

    The triangles examined for a point are the CLOSEST_CANDIDATES whose centroids are nearest and
    every triangle around its nearest vertex: the closest point lies on one of them on any surface
    whose triangles are not much longer than the distance (two KD-tree queries and one vectorized
    pass over the pairs, no loop over points).
    """
    n, m = len(points), len(faces)
    if n == 0 or m == 0:
        return Closest(np.full(n, np.inf), np.zeros(n, dtype=np.int64), np.zeros((n, 3)))
    k = min(CLOSEST_CANDIDATES, m)
    _, near_faces = cKDTree(face_centroids(vertices, faces)).query(points, k=k)
    near_faces = np.asarray(near_faces, dtype=np.int64).reshape(n, k)
    used = np.unique(faces)
    _, near = cKDTree(vertices[used]).query(points)
    incidence = sp.csr_matrix(
        (np.ones(3 * m), (np.searchsorted(used, faces.ravel()), np.repeat(np.arange(m), 3))), shape=(used.size, m)
    )
    around = incidence[np.asarray(near, dtype=np.int64)].tocoo()
    q = np.concatenate([np.repeat(np.arange(n), k), around.row.astype(np.int64)])
    f = np.concatenate([near_faces.ravel(), around.col.astype(np.int64)])
    d2, bary = closest_pairs(points[q], vertices[faces[f]])
    order = np.lexsort((d2, q))
    first = order[np.searchsorted(q[order], np.arange(n))]
    return Closest(d2[first], f[first], bary[first])
