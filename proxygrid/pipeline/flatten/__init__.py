"""Flatten a surface patch to (u, v): a conformal, planar or boundary-first map, placed and turned.

Step 2 of "from mesh to grid and back": each connected piece of the deformed patch gets (u, v)
coordinates so that the PDE can be solved on a regular proxy grid. One module per map, each
registered in `proxygrid.registry.PROJECTIONS` as ``(patch, center, spheres, detail) -> (k, 2) uv``:
`lscm` (the conformal map), `planar`, `boundary_first` and `mean_value` (the last resort);
`geometry` holds the patch's shared geometry and `place` the placement.

Conventions: vertices (n, 3) float64, faces (m, 3) int64 vertex indices, uv (n, 2) float64.
Only the vertices that faces use are mapped; the others get NaN. (u, v) are lengths: the
conformal map is scaled so that its total area equals the 3D area, and the planar projection is
an orthogonal projection (lengths in the plane kept). A map preserves orientation when the signed
uv area of every face, wound as given, is positive (counter-clockwise in (u, v)).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._errors import FoldError, ProxygridError
from ..._tolerances import AXIS_TOL, DEGENERATE_TOL, FLIP_TOL, NORMAL_TOL
from ..._validate import as_point, as_triangles, as_vertices
from ...registry import DEFAULT_PROJECTION, PROJECTIONS, ProjectionName, flatten_order
from ...topology import Orientation, orient
from .boundary_first import Spheres, as_spheres
from .geometry import PatchGeometry, border_crossings, flipped, mean_normal, patch_geometry, scatter, signed_areas
from .lscm import lscm
from .place import place
from .planar import planar

__all__ = [
    "AXIS_TOL",
    "DEGENERATE_TOL",
    "FLIP_TOL",
    "NORMAL_TOL",
    "Flattening",
    "flatten",
    "flipped_faces",
    "lscm",
    "orient_faces",
    planar.__name__,  # a projection's name too: named here by the function, not as a string
]

#: The maps a user may ask for, in the registry's order.
_METHODS = tuple(name for name, entry in PROJECTIONS.items() if entry.selectable)


class Flattening(NamedTuple):
    """A flattened patch, placed and turned.

    Attributes
    ----------
    uv : (n, 2) float
        (u, v) of every vertex; NaN for vertices no face uses. The center maps to (0, 0).
    faces : (m, 3) int
        The faces with consistent winding (see `orient_faces`), in the input order.
    normal : (3,) float
        Unit area-weighted mean normal of the patch, following the winding of `faces`.
    u_dir, v_dir : (3,) float
        Unit 3D directions of +u and +v at the center.
    flipped : (m,) bool
        Faces whose signed uv area is not positive (see `flipped_faces`); only faces degenerate
        in 3D can be flipped in a returned flattening.
    method : {"conformal", "planar", "boundary-first", "mean-value"}
        The map actually used: the requested one, else the other one when the requested one
        folds, else the mean-value embedding (`proxygrid.pipeline.flatten.mean_value`) when both fold.
    anchor : (3,) float
        The point of the patch closest to the center: the point that maps to (0, 0).
    anchor_face : int
        The face that holds `anchor`.
    """

    uv: np.ndarray
    faces: np.ndarray
    normal: np.ndarray
    u_dir: np.ndarray
    v_dir: np.ndarray
    flipped: np.ndarray
    method: str
    anchor: np.ndarray
    anchor_face: int


def orient_faces(faces) -> tuple[np.ndarray, bool]:
    """Make the winding consistent over each connected piece.

    Faces sharing an edge are made to traverse it in opposite directions, by propagating the
    orientation along a breadth-first tree of the face adjacency. Each piece (faces connected
    through edges with exactly two faces) keeps the winding of the majority of its faces; on a
    tie, that of its lowest-index face. A flipped face (a, b, c) becomes (a, c, b).

    Parameters
    ----------
    faces : (m, 3) int
        Vertex indices of the triangles.

    Returns
    -------
    faces_oriented : (m, 3) int64
        The faces, re-wound where needed, in the same order.
    consistent : bool
        Whether every edge with two faces is traversed in opposite directions. False for a
        non-orientable piece (a Möbius strip), whose faces are then returned as a best effort.
        Edges with three faces or more (non-manifold) neither join pieces nor enter this check.

    Raises
    ------
    ProxygridError
        If faces is not an (m, 3) integer array with m >= 1, non-negative indices and three
        distinct vertices per face.
    """
    o = orient(as_triangles(faces, None))
    return o.faces, o.consistent


def flipped_faces(uv, faces) -> np.ndarray:
    """Faces whose signed uv area is not positive.

    Parameters
    ----------
    uv : (n, 2) float
        (u, v) of the vertices.
    faces : (m, 3) int
        Triangles; counter-clockwise in (u, v) is positive.

    Returns
    -------
    flipped : (m,) bool
        Signed area <= FLIP_TOL times the mean absolute signed area (or not finite).

    Raises
    ------
    ProxygridError
        If uv is not an (n, 2) float array or faces are bad.
    """
    try:
        q = np.asarray(uv, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ProxygridError(f"uv: expected an (n, 2) float array, got {type(uv).__name__}") from exc
    if q.shape[1:] != (2,):  # (n, 2): two dimensions, the second of 2
        raise ProxygridError(f"uv: expected shape (n, 2), got {q.shape}")
    f = as_triangles(faces, len(q))
    return flipped(signed_areas(q, f))


def _one_oriented_piece(faces: np.ndarray) -> Orientation:
    """The faces consistently wound, checked to be one manifold, orientable piece (its
    `proxygrid.topology.Orientation`)."""
    o = orient(faces)
    if o.n_nonmanifold:
        raise ProxygridError(
            f"faces: expected a manifold patch, got {o.n_nonmanifold} edges with 3+ faces"
        )
    if o.n_pieces > 1:
        raise ProxygridError(
            f"faces: expected one piece connected through edges, got {o.n_pieces}; "
            "flatten each piece on its own"
        )
    if not o.consistent:
        raise ProxygridError("faces: the patch is not orientable (a Möbius-like strip)")
    return o


def _first_unfolded(
    patch: PatchGeometry, method: str, center: np.ndarray, spheres: Spheres | None, detail: float | None = None
) -> tuple[np.ndarray, np.ndarray, str]:
    """The first map of `flatten_order` (method) that flips no face of nonzero area and whose border
    does not cross itself (so it is one-to-one): its (k, 2) uv (reflected to preserve the faces'
    orientation), flipped faces and name."""
    folds: dict[str, str] = {}
    for entry in flatten_order(method):
        uv = entry.flatten_function()(patch, center, spheres, detail)
        if uv is None:  # the map does not apply to this patch
            continue
        signed = signed_areas(uv, patch.faces)
        if signed.sum() < 0:
            uv[:, 1] = -uv[:, 1]
            signed = -signed
        flips = flipped(signed)
        n_fold = int(np.count_nonzero(flips & ~patch.degenerate))
        if n_fold:
            folds[entry.name] = f"flips {n_fold} of {len(patch.faces)} faces"
            continue
        n_cross = border_crossings(uv, patch.faces, patch.border)
        if n_cross == 0:
            return uv, flips, entry.name
        folds[entry.name] = f"overlaps itself ({n_cross} crossings of its border)"
    raise FoldError("faces: the patch folds: " + ", ".join(f"the {k} map {why}" for k, why in folds.items()))


def flatten(
    vertices,
    faces,
    *,
    center,
    method: ProjectionName = DEFAULT_PROJECTION,
    u_axis=None,
    spheres=None,
    detail: float | None = None,
) -> Flattening:
    """Flatten one connected piece of a patch, centred on a point and turned to an axis.

    The winding is made consistent first (`orient_faces`). The requested map is computed; if it
    flips a face (see `flipped_faces`; faces of zero 3D area do not count), the other map is
    tried, then the mean-value embedding (`proxygrid.pipeline.flatten.mean_value`), which cannot fold on a
    disk-like piece; if that one folds too the patch is rejected: a folded map is never returned.
    The order is the registry's (`proxygrid.registry.flatten_order`). The map is reflected if
    needed so that it preserves the orientation of the faces, then translated so that the point
    of the patch closest to `center` (exact closest point on the nearest face) maps to (0, 0), and
    rotated so that +u follows `u_axis` projected onto the tangent plane there (see `place`).

    Parameters
    ----------
    vertices : (n, 3) float
        Vertex positions.
    faces : (m, 3) int
        Triangles of one piece, connected through shared edges, manifold and orientable.
    center : (3,) float
        The force center; it may lie off the surface.
    method : {"conformal", "planar", "boundary-first"}
        The map to try first: the least-squares conformal map (`lscm`, scaled to the 3D area; the
        default, DESIGN.md's), the projection on the fitted plane (`planar`, lengths in the plane
        kept), or the boundary-first conformal map that keeps lengths where the surface leaves the
        spheres (zero log scale factor there, Sawhney and Crane 2017): well posed, so it converges
        to the surface's own map as the mesh is refined, whatever its triangulation; a patch that
        is not a disk or has faces of zero area gets the LSCM instead.
    u_axis : (3,) float, optional
        The 3D direction that +u follows. Default: the world axis x, y or z least aligned with
        the patch normal (smallest absolute component of `normal`; x before y before z on a tie;
        the next one should its tangent part at the center vanish).
    spheres : ((s, 3) float, (s,) float), optional
        Centers and radii of the region the patch was gathered for (the faces with a vertex
        inside). With them the boundary-first map keeps lengths where the surface leaves the union
        of the spheres (its log scale factor is 0 there) and is not rescaled, so the map of the part
        inside does not depend on how far the patch's outer ring of faces reaches. Without them,
        lengths are kept along the patch's border and the map is scaled to the 3D area.
    detail : float, optional
        The length the map has to resolve: the proxy grid's spacing. Where the mesh's edges are much
        shorter (COARSE_EDGES times, `proxygrid.pipeline.flatten.coarse`), the conformal map is computed at
        that scale, with a system whose size the grid sets, not the mesh. Default: every vertex.

    Returns
    -------
    Flattening
        uv, oriented faces, normal, u_dir, v_dir, flipped, method used, anchor, anchor_face.

    Raises
    ------
    ProxygridError
        For bad input; a patch that is not one piece, has non-manifold edges or is not
        orientable; a u_axis along the normal; or a patch that every map folds.
    """
    v = as_vertices(vertices)
    f = as_triangles(faces, len(v))
    c = as_point(center, "center")
    axis = None if u_axis is None else as_point(u_axis, "u_axis")
    if axis is not None and not np.linalg.norm(axis) > 0:
        raise ProxygridError("u_axis: expected a nonzero direction, got [0, 0, 0]")
    if method not in _METHODS:
        raise ProxygridError(f"method: expected one of {_METHODS}, got {method!r}")
    sph = None if spheres is None else as_spheres(spheres)
    if detail is not None and not (np.isfinite(detail) and detail > 0):
        raise ProxygridError(f"detail: expected a positive length, got {detail!r}")
    o = _one_oriented_piece(f)
    patch = patch_geometry(v, o.faces, o.adjacency)
    uv, flips, name = _first_unfolded(patch, method, c, sph, None if detail is None else float(detail))
    normal = mean_normal(patch)
    at = place(patch, uv, c, normal, axis)
    return Flattening(scatter(patch, len(v), at.uv), o.faces, normal, at.u_dir, at.v_dir, flips, name,
                      at.anchor, at.anchor_face)
