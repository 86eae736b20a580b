"""Placement of a flattening: the patch's closest point to the center maps to (0, 0) and +u is turned
to follow the u axis, matched through the map's Jacobians around that point."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._errors import ProxygridError
from ..._tolerances import AXIS_TOL, CLOSEST_MARGIN
from ..closest import closest_pairs
from .geometry import PatchGeometry


class Placement(NamedTuple):
    """A map placed and turned.

    Attributes
    ----------
    uv : (k, 2) float
        The map, translated and rotated (compact numbering).
    u_dir, v_dir : (3,) float
        Unit 3D directions of +u and +v at the anchor.
    anchor : (3,) float
        The point of the patch closest to the center: it maps to (0, 0).
    anchor_face : int
        The face that holds it.
    """

    uv: np.ndarray
    u_dir: np.ndarray
    v_dir: np.ndarray
    anchor: np.ndarray
    anchor_face: int


def place(patch: PatchGeometry, uv: np.ndarray, center: np.ndarray, normal: np.ndarray, u_axis) -> Placement:
    """Translate so the closest point to center sits at 0, turn so u follows u_axis.

    Parameters
    ----------
    patch : PatchGeometry
    uv : (k, 2) float
        An orientation-preserving map of the patch (compact numbering).
    center : (3,) float
        The force center (it may lie off the surface).
    normal : (3,) float
        The patch's unit mean normal.
    u_axis : (3,) float or None
        The direction +u follows; None: the world axis least aligned with ``normal`` (the next
        one should its tangent part at the center vanish).

    Returns
    -------
    Placement

    Raises
    ------
    ProxygridError
        If u_axis lies along the normal at the center.
    """
    face, bary = closest_point(center, patch)
    fc = patch.faces
    anchor = bary @ patch.points[fc[face]]
    uv = uv - bary @ uv[fc[face]]
    j, n_c = _mean_jacobian(patch, uv, face, normal)
    t, axis = _tangent_axis(u_axis, normal, n_c)
    if not np.linalg.norm(t) > AXIS_TOL * np.linalg.norm(axis):
        raise ProxygridError(
            f"u_axis: expected a direction not normal to the patch at the center, got "
            f"{axis.tolist()} along the normal {n_c.tolist()}"
        )
    # The uv direction whose 3D image best follows t, turned onto +u.
    wdir = np.linalg.solve(j.T @ j, j.T @ t)
    wdir = wdir / np.linalg.norm(wdir)
    rot = np.array([[wdir[0], wdir[1]], [-wdir[1], wdir[0]]])
    uv = uv @ rot.T
    u_dir = j @ wdir
    v_dir = j @ np.array([-wdir[1], wdir[0]])
    return Placement(uv, u_dir / np.linalg.norm(u_dir), v_dir / np.linalg.norm(v_dir), anchor, face)


def _mean_jacobian(patch: PatchGeometry, uv: np.ndarray, face: int, normal: np.ndarray):
    """The area-weighted mean (uv -> 3D) Jacobian (3, 2) of the faces sharing a vertex with face,
    and their unit summed area vector (normal should it vanish)."""
    fc = patch.faces
    a, b, c = fc[face]
    touch = ((fc == a) | (fc == b) | (fc == c)).any(axis=1)
    near = np.flatnonzero(touch & ~patch.degenerate)
    if len(near) == 0:  # only degenerate faces around the anchor: use the whole patch
        near = np.flatnonzero(~patch.degenerate)
    jac, det = jacobians(patch, uv, near)
    w = np.where(det != 0, patch.area[near], 0.0)
    j = np.einsum("f,fij->ij", w, jac) / w.sum()
    n_c = patch.cross[near].sum(axis=0)
    n_c = n_c / np.linalg.norm(n_c) if np.linalg.norm(n_c) > 0 else normal
    return j, n_c


def _tangent_axis(u_axis, normal: np.ndarray, n_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The axis +u should follow and its part t tangent to n_c."""
    if u_axis is None:
        # The world axis least aligned with the patch normal; should its tangent part at the
        # center vanish (a strongly curved patch), the next one.
        for k in np.argsort(np.abs(normal), kind="stable"):
            axis = np.eye(3)[k]
            t = axis - (axis @ n_c) * n_c
            if np.linalg.norm(t) > AXIS_TOL:
                break
    else:
        axis = u_axis
        t = axis - (axis @ n_c) * n_c
    return t, axis


def closest_point(p: np.ndarray, patch: PatchGeometry) -> tuple[int, np.ndarray]:
    """The face nearest to p and the barycentric coordinates (3,) of the closest point on it."""
    # Only faces that may hold a point closer than the nearest vertex are examined.
    dv = np.linalg.norm(patch.points - p, axis=1)
    bound = dv[patch.faces[:, 0]] - patch.reach
    dmin = dv.min()
    cand = np.flatnonzero(bound <= dmin + CLOSEST_MARGIN * (dmin + patch.reach.max()))
    face, bary = _closest_on(p, patch.points[patch.faces[cand]], patch.degenerate[cand])
    return int(cand[face]), bary


def _closest_on(p: np.ndarray, tri: np.ndarray, degenerate: np.ndarray) -> tuple[int, np.ndarray]:
    """Closest point to p on the triangles tri (s, 3, 3): the nearest one, barycentric coords."""
    d2, bary = closest_pairs(np.broadcast_to(p, (len(tri), 3)), tri, degenerate)
    face = int(np.argmin(d2))
    return face, bary[face]


def jacobians(patch: PatchGeometry, uv: np.ndarray, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-face (uv -> 3D) Jacobians (s, 3, 2) of the faces sel, and their uv determinants (s,)."""
    fc = patch.faces[sel]
    p = patch.points[fc]
    q = uv[fc]
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (s, 3, 2)
    du, dv = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    det = du[:, 0] * dv[:, 1] - dv[:, 0] * du[:, 1]
    safe = np.where(det != 0, det, 1.0)
    inv = np.stack(
        [np.stack([dv[:, 1], -dv[:, 0]], axis=1), np.stack([-du[:, 1], du[:, 0]], axis=1)], axis=1
    ) / safe[:, None, None]
    return e @ inv, det
