"""The geometry of a patch to flatten, computed once and shared by every map and by placement.

Conventions: vertices (n, 3) float64, faces (m, 3) int64. A `PatchGeometry` numbers only the vertices
that faces use, compactly and in ascending order; maps return (k, 2) uv in that numbering and
`scatter` puts it back into the input's (NaN for unused vertices).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._errors import ProxygridError
from ..._tolerances import DEGENERATE_TOL, FLIP_TOL, NORMAL_TOL, PAIR_MARGIN
from ..._validate import as_triangles, as_vertices
from ...topology import Adjacency, border_edges, cross_rows, half_edge_ends


class PatchGeometry(NamedTuple):
    """A patch in compact numbering, with the per-face quantities the maps use.

    Attributes
    ----------
    used : (k,) int
        Indices of the vertices that faces use, ascending.
    points : (k, 3) float
        Their positions.
    faces : (m, 3) int
        Faces in the compact numbering.
    cross : (m, 3) float
        (p1 - p0) x (p2 - p0): twice the area times the unit normal.
    area : (m,) float
        Face areas.
    degenerate : (m,) bool
        Faces of (nearly) zero area (see `DEGENERATE_TOL`).
    reach : (m,) float
        max(|p1 - p0|, |p2 - p0|): the face lies in that ball about p0.
    border : (e, 2) int
        The edges one face uses, as `proxygrid.topology.border_edges` gives them.
    """

    used: np.ndarray
    points: np.ndarray
    faces: np.ndarray
    cross: np.ndarray
    area: np.ndarray
    degenerate: np.ndarray
    reach: np.ndarray
    border: np.ndarray


def patch_geometry(vertices: np.ndarray, faces: np.ndarray, adjacency: Adjacency | None = None) -> PatchGeometry:
    """The `PatchGeometry` of checked vertices (n, 3) and faces (m, 3); with the faces' manifold
    ``adjacency`` (`proxygrid.topology.face_adjacency`, no edge of three faces), the border is read
    off it rather than found by sorting every edge.

    Raises
    ------
    ProxygridError
        If the patch has zero total area.
    """
    mark = np.zeros(len(vertices), dtype=bool)
    mark[faces] = True
    used = np.flatnonzero(mark)
    remap = np.cumsum(mark) - 1
    fc = remap[faces]
    pts = vertices[used]
    p0 = pts.take(fc[:, 0], axis=0)
    e1, e2 = pts.take(fc[:, 1], axis=0) - p0, pts.take(fc[:, 2], axis=0) - p0
    cross = cross_rows(e1, e2)
    area = 0.5 * np.sqrt(np.einsum("ij,ij->i", cross, cross))
    total = area.sum()
    if not total > 0:
        raise ProxygridError("faces: expected a patch of positive area, got total area 0")
    degenerate = area <= DEGENERATE_TOL * (total / len(area))
    reach = np.sqrt(np.maximum(np.einsum("ij,ij->i", e1, e1), np.einsum("ij,ij->i", e2, e2)))
    k = len(pts)
    if adjacency is None or adjacency.n_nonmanifold:
        border = border_edges(fc, k)
    else:
        a, b = half_edge_ends(fc, np.flatnonzero(adjacency.nbr.ravel() < 0))  # half-edges no face shares
        keys = np.sort(np.minimum(a, b) * k + np.maximum(a, b))
        border = np.column_stack([keys // k, keys % k])
    return PatchGeometry(used, pts, fc, cross, area, degenerate, reach, border)


def prepare(vertices, faces) -> tuple[np.ndarray, PatchGeometry]:
    """Checked vertices and the geometry of the patch the faces make (public maps' entry)."""
    v = as_vertices(vertices)
    f = as_triangles(faces, len(v))
    return v, patch_geometry(v, f)


def scatter(patch: PatchGeometry, n: int, uv_local: np.ndarray) -> np.ndarray:
    """(n, 2) uv in the input numbering from (k, 2) in the patch's; NaN for unused vertices."""
    uv = np.full((n, 2), np.nan)
    uv[patch.used] = uv_local
    return uv


def signed_areas(uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m,) signed uv areas, counter-clockwise positive."""
    # by coordinate: gathers of contiguous columns (the same products, the same bits)
    u, v = np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1])
    f0, f1, f2 = faces[:, 0], faces[:, 1], faces[:, 2]
    u0, v0 = u.take(f0), v.take(f0)
    return 0.5 * ((u.take(f1) - u0) * (v.take(f2) - v0) - (v.take(f1) - v0) * (u.take(f2) - u0))


def flipped(s: np.ndarray) -> np.ndarray:
    """Signed areas s (m,) that are <= FLIP_TOL times their mean absolute value, or not finite."""
    finite = np.isfinite(s)
    scale = np.abs(s[finite]).mean() if finite.any() else 0.0
    return ~finite | (s <= FLIP_TOL * scale)


def sign_fix(v: np.ndarray) -> np.ndarray:
    """v with its largest-magnitude component made positive (first one on a tie)."""
    return -v if v[np.argmax(np.abs(v))] < 0 else v


def plane_fit(patch: PatchGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted centroid and eigenvectors (ascending) of the surface's second moment."""
    ref = patch.points.mean(axis=0)
    pts = patch.points - ref
    fc = patch.faces
    s = pts.take(fc[:, 0], axis=0) + pts.take(fc[:, 1], axis=0) + pts.take(fc[:, 2], axis=0)
    w = patch.area / patch.area.sum()
    centroid = w @ s / 3.0
    # Exact integral over each triangle: int x x^T dA = A/12 (sum p_i p_i^T + s s^T); the first
    # sum gathered per vertex.
    wv = np.bincount(fc.ravel(), weights=np.repeat(w, 3), minlength=len(pts))
    moment = ((pts * wv[:, None]).T @ pts + (s * w[:, None]).T @ s) / 12
    _, vecs = np.linalg.eigh(moment - np.outer(centroid, centroid))
    return centroid + ref, vecs


def orient_normal(normal: np.ndarray, patch: PatchGeometry) -> np.ndarray:
    """normal turned along the summed area vectors (by its largest component if they vanish)."""
    s = patch.cross.sum(axis=0) @ normal
    return sign_fix(normal) if s == 0 else np.sign(s) * normal


def mean_normal(patch: PatchGeometry) -> np.ndarray:
    """Unit summed area vector; the fitted plane's normal when that sum (nearly) vanishes."""
    total = patch.cross.sum(axis=0)
    length = np.linalg.norm(total)
    if length <= NORMAL_TOL * 2 * patch.area.sum():
        return orient_normal(plane_fit(patch)[1][:, 0], patch)
    return total / length


def border_crossings(uv: np.ndarray, faces: np.ndarray, border: np.ndarray | None = None) -> int:
    """How many pairs of the triangulation's border edges cross in (u,v) (edges sharing a vertex
    do not count). A map that flips no face is one-to-one exactly when its border does not cross
    itself: a map whose border crosses overlaps itself (two sheets over one place), even with
    every face the right way up."""
    from scipy.spatial import cKDTree

    border = border_edges(faces, len(uv)) if border is None else border
    if len(border) < 4:
        return 0
    p, q = uv[border[:, 0]], uv[border[:, 1]]
    mid = (p + q) / 2
    reach = float(np.linalg.norm(q - p, axis=1).max())
    pairs = cKDTree(mid).query_pairs(reach * (1 + PAIR_MARGIN), output_type="ndarray")
    if len(pairs) == 0:
        return 0
    i, j = pairs[:, 0], pairs[:, 1]
    share = (border[i][:, :, None] == border[j][:, None, :]).any(axis=(1, 2))
    i, j = i[~share], j[~share]

    def side(a, b, c):
        return np.sign((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    first = side(p[i], q[i], p[j]) * side(p[i], q[i], q[j]) < 0
    second = side(p[j], q[j], p[i]) * side(p[j], q[j], q[i]) < 0
    cross = first & second
    return int(np.count_nonzero(cross))
