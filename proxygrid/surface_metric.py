"""The grid stage's surface metric: the first fundamental form of the surface in the grid's (u,v).

The flattening (stage 3) maps each triangle of the part inside affinely; its Jacobian J (3 x 2, from
(u,v) to the surface) gives g = J^T J on the triangle. Averaged to the vertices (by 3D area) and
interpolated at the nodes through the triangles they are lifted through, it is a smooth field that the
solver's operator reads (`solver.Metric`: 1/sqrt g at the nodes, sqrt g g^11 and sqrt g g^22 at the
half-steps, sqrt g g^12 at the nodes), so that the plate on the grid is the plate on the surface
(DESIGN.md "The PDE"). Nodes off the surface take the value of the nearest node on it. Where the map
is an isometry up to round-off (a flat piece), there is no metric: the flat stencil, bit for bit.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from solver import Metric, metric_from_nodes

from ._tolerances import METRIC_FLAT_TOL


def face_metric(points: np.ndarray, uv: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(f, 3) the first fundamental form (g11, g12, g22) of each triangle's map, and (f,) its 3D area."""
    p = points[faces]
    q = uv[faces]
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (f, 3, 2)
    du, dv = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    det = du[:, 0] * dv[:, 1] - dv[:, 0] * du[:, 1]
    safe = np.where(det != 0, det, 1.0)
    inv = np.stack([np.stack([dv[:, 1], -dv[:, 0]], axis=1), np.stack([-du[:, 1], du[:, 0]], axis=1)], axis=1)
    jac = e @ (inv / safe[:, None, None])  # (f, 3, 2): d(point)/d(u, v)
    g = np.einsum("fki,fkj->fij", jac, jac)
    area = 0.5 * np.linalg.norm(np.cross(e[:, :, 0], e[:, :, 1]), axis=1)
    area = np.where(det != 0, area, 0.0)
    return np.column_stack([g[:, 0, 0], g[:, 0, 1], g[:, 1, 1]]), area


def vertex_metric(points: np.ndarray, uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(q, 3) the area-weighted mean of the adjacent triangles' (g11, g12, g22) at each point."""
    g, area = face_metric(points, uv, faces)
    n = len(points)
    weight = np.bincount(faces.ravel(), weights=np.repeat(area, 3), minlength=n)
    out = np.column_stack(
        [np.bincount(faces.ravel(), weights=np.repeat(area * g[:, k], 3), minlength=n) for k in range(3)]
    )
    return out / np.where(weight > 0, weight, 1.0)[:, None]


def node_metric(shape: tuple[int, int], loc, points: np.ndarray, uv: np.ndarray, faces: np.ndarray, *,
                shear: bool = True) -> Metric | None:
    """The solver's `Metric` on an (M, N) grid whose nodes were located in the lift triangles
    (``loc``: a `transfer.Location` of the flattened nodes), or None on an isometric map. Without
    ``shear`` (a conformal map) the cross term is left out: the operator keeps its 13-point stencil."""
    m, n = shape
    vg = vertex_metric(points, uv, faces)
    g = np.full((m * n, 3), np.nan)
    inside = loc.inside
    g[inside] = np.einsum("pk,pkc->pc", loc.bary[inside], vg[faces[loc.face[inside]]])
    g = g.reshape(m, n, 3)
    on = np.isfinite(g).all(axis=2) & (g[..., 0] > 0) & (g[..., 2] > 0)
    if not on.any():
        return None
    if np.abs(g[on] - np.array([1.0, 0.0, 1.0])).max() <= METRIC_FLAT_TOL:
        return None
    # nodes off the surface: the value of the nearest node on it (a linear extrapolation was tried:
    # it changed nothing measurable on the spherical caps)
    _, (ii, jj) = ndimage.distance_transform_edt(~on, return_indices=True)
    g = g[ii, jj]
    cross = g[..., 1]
    det = g[..., 0] * g[..., 2] - cross**2
    bad = ~(det > 0)  # a degenerate average: no shear there
    cross = np.where(bad, 0.0, cross)
    det = np.where(bad, g[..., 0] * g[..., 2], det)
    return metric_from_nodes(g[..., 0], g[..., 2], det, g12=cross if shear else None)

