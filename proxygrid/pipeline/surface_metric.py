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

from .._tolerances import METRIC_FLAT_TOL
from ..topology import faces_around


def face_metric(points: np.ndarray, uv: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(f, 3) the first fundamental form (g11, g12, g22) of each triangle's map, and (f,) its 3D area.

    Component by component on (f,) arrays (gathers by ``take``): the Jacobian's columns
    J_u = (e1 dv_v - e2 du_v) / det and J_v = (e2 du_u - e1 dv_u) / det from the edges e1, e2 in 3D
    and du, dv in (u,v)."""
    f0, f1, f2 = faces[:, 0], faces[:, 1], faces[:, 2]
    pt = np.ascontiguousarray(points.T)
    qt = np.ascontiguousarray(uv.T)
    base = [pt[k].take(f0) for k in range(3)]
    e1 = [pt[k].take(f1) - base[k] for k in range(3)]
    e2 = [pt[k].take(f2) - base[k] for k in range(3)]
    u0, v0 = qt[0].take(f0), qt[1].take(f0)
    du0, du1 = qt[0].take(f1) - u0, qt[1].take(f1) - v0
    dv0, dv1 = qt[0].take(f2) - u0, qt[1].take(f2) - v0
    det = du0 * dv1 - dv0 * du1
    safe = np.where(det != 0, det, 1.0)
    a, b, c, d = dv1 / safe, -du1 / safe, -dv0 / safe, du0 / safe
    ju = [p * a + q * b for p, q in zip(e1, e2, strict=True)]  # d(point)/du
    jv = [p * c + q * d for p, q in zip(e1, e2, strict=True)]  # d(point)/dv
    g = np.empty((len(faces), 3))
    g[:, 0] = ju[0] * ju[0] + ju[1] * ju[1] + ju[2] * ju[2]
    g[:, 1] = ju[0] * jv[0] + ju[1] * jv[1] + ju[2] * jv[2]
    g[:, 2] = jv[0] * jv[0] + jv[1] * jv[1] + jv[2] * jv[2]
    cx = e1[1] * e2[2] - e1[2] * e2[1]
    cy = e1[2] * e2[0] - e1[0] * e2[2]
    cz = e1[0] * e2[1] - e1[1] * e2[0]
    area = np.where(det != 0, 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz), 0.0)
    return g, area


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
    inside = loc.inside
    held = faces[loc.face[inside]]  # the corners of the triangles that hold nodes
    # the vertex metric is read at those corners only: averaged over the faces around them alone
    vg = vertex_metric(points, uv, faces_around(faces, held.ravel(), len(points)))
    g = np.full((m * n, 3), np.nan)
    g[inside] = np.einsum("pk,pkc->pc", loc.bary[inside], vg[held])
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

