"""The planar map: orthogonal projection onto the patch's least-squares plane (lengths in the plane kept)."""

from __future__ import annotations

import numpy as np

from .geometry import PatchGeometry, orient_normal, plane_fit, prepare, scatter, sign_fix


def planar_uv(patch: PatchGeometry, center=None, spheres=None, detail=None) -> np.ndarray:
    """The registry's planar flattener: (k, 2) coordinates of the patch's points in its fitted plane
    (see `planar`); the center and the spheres do not enter."""
    centroid, vecs = plane_fit(patch)
    normal = orient_normal(vecs[:, 0], patch)
    e1 = sign_fix(vecs[:, 2])
    e2 = np.cross(normal, e1)
    return (patch.points - centroid) @ np.column_stack([e1, e2])


def planar(vertices, faces) -> np.ndarray:
    """Orthogonal projection of a patch onto its least-squares plane.

    The plane is fitted to the surface itself (area-weighted, exact over the triangles), so it
    does not depend on how densely the mesh samples the surface. (u, v) are coordinates in the
    plane's orthonormal basis (e1, e2) from its area-weighted centroid: e1 is the direction of
    largest spread, sign chosen so that its largest component is positive, and e2 = n x e1 with
    n the plane normal oriented along the faces' summed area vectors (so faces wound
    counter-clockwise about n map counter-clockwise).

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
        The patch's triangles (any number of pieces).

    Returns
    -------
    uv : (n, 2) float
        The projected vertices; NaN where no face uses one.

    Raises
    ------
    ProxygridError
        For bad vertices or faces, or a patch of zero area.
    """
    v, patch = prepare(vertices, faces)
    return scatter(patch, len(v), planar_uv(patch))
