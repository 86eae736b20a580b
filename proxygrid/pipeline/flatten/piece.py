"""The flatten stage's hand-off: a cut piece mapped to (u,v), placed on its force and scaled (`flatten_piece`,
handing a `FlatPiece` to the grid stage).

The map itself is `proxygrid.pipeline.flatten.flatten` (the projection asked for, its fallbacks, then the
mean-value embedding); here it is applied to the stage's input: the part inside the region (or the
whole piece), centred on the forces that push, scaled so that the part inside keeps its 3D area
where the projection's map is set by area, and carried to the piece's vertices outside.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import scipy.sparse as sp

from ..._tolerances import INSIDE_SAMPLES
from ..cut import Cut, SplitPatch
from ...registry import FORCE_KINDS, PROJECTIONS, REGIONS
from ..shapes import inside_any, sample_spheres
from ...topology import face_normals
from .geometry import signed_areas
from . import flatten  # the package's map: the projection asked for, its fallbacks, the last resort


@dataclass(eq=False)
class FlatPiece:
    """A piece in (u,v).

    Attributes
    ----------
    uv : (p, 2) float
        The piece's vertices in (u,v) (those outside a cut piece carried on past their cuts).
    lift_uv : (q, 2) float
        The (u,v) of the cut's points (the piece's vertices, then the cut points).
    lift_faces : (f, 3) int
        The triangles nodes are lifted through, consistently wound: the part inside or the piece.
    lift_points : (q, 3) float
        Their rest positions.
    lift_values : (q, p) csr_matrix or None
        A field on the piece's vertices at the lift points (None: the same points).
    normal : (3,) float
        The region's normal (slopes act along it).
    method : str
        The map actually used.
    """

    uv: np.ndarray
    lift_uv: np.ndarray
    lift_faces: np.ndarray
    lift_points: np.ndarray
    lift_values: sp.csr_matrix | None
    normal: np.ndarray
    method: str


def anchor_of(states: Sequence[Any], shapes) -> np.ndarray:
    """Where (u,v) = 0 goes: the middle of the forces that push (a moving force's wake spheres have
    magnitude 0), so the grid moves with the force rather than with its wake."""
    mids = np.array([(sh.a + sh.b) / 2 for sh in shapes])
    pushing = np.array([s.magnitude != 0 for s in states])
    return mids[pushing].mean(axis=0) if pushing.any() else mids.mean(axis=0)


def _balls(states: Sequence[Any], shapes, region: str):
    """The region as balls for the boundary-first map: the spheres, or balls along each capsule."""
    if REGIONS[region].square:
        return None
    if any(FORCE_KINDS[s.kind].needs_end for s in states):
        parts = [sample_spheres(sh, sh.radius / 8) for sh in shapes]
        return np.concatenate([c for c, _ in parts]), np.concatenate([np.full(len(c), r) for c, r in parts])
    return np.array([s.center for s in states]), np.array([s.deform_radius for s in states])


def flatten_piece(
    cut: Cut, states: Sequence[Any], *, projection: str, region: str, u_axis: np.ndarray | None,
    detail: float | None = None,
) -> FlatPiece:
    """Stage 3: the cut piece in (u,v), centred on the forces, u along ``u_axis``, resolving
    ``detail`` (the grid's spacing; see `proxygrid.pipeline.flatten.flatten`)."""
    anchor = anchor_of(states, cut.shapes)
    # a piece cut at the region's edge has its border there already: a map that keeps lengths
    # (boundary-first, as a fallback) keeps them along that border, with no spheres to find it
    spheres = _balls(states, cut.shapes, region) if cut.split is None else None
    fl = flatten(cut.points, cut.faces, center=anchor, method=projection, u_axis=u_axis, spheres=spheres,
                 detail=detail)
    uv = fl.uv
    scaled = PROJECTIONS[fl.method].area_scaled
    n = cut.n_real
    if cut.split is None:
        if scaled and not REGIONS[region].square:
            uv = uv * inside_scale(cut.points, fl.faces, uv, cut.shapes)
        return FlatPiece(uv, uv, fl.faces, cut.points, None, fl.normal, fl.method)
    # the part inside flattened on its own, its border on the region's edge whatever the mesh; the
    # piece's vertices outside get (u,v) by carrying their cut edges on (not used to lift)
    if scaled:
        uv = uv * inside_scale(cut.points, fl.faces, uv)
    lift_uv = carry_past_cuts(cut.split, uv, n)
    return FlatPiece(lift_uv[:n], lift_uv, fl.faces, cut.points, cut.values(), fl.normal, fl.method)


def carry_past_cuts(split: SplitPatch, uv_inside: np.ndarray, n: int) -> np.ndarray:
    """(n + c, 2): ``uv_inside``, the map of the part inside (NaN on the n vertices outside it),
    with each outside vertex placed by carrying its cut edges on straight past their cuts (the
    mean over its edges, weighted by t, so that cuts close to the inside corner, whose
    continuation magnifies errors, count least). Only an indication of where they are: nothing
    lifts through them."""
    uv = np.array(uv_inside, dtype=float, copy=True)
    if not len(split.t):
        return uv
    a, o = split.edges[:, 0], split.edges[:, 1]
    cut = n + np.arange(len(split.t))
    guess = uv[a] + (uv[cut] - uv[a]) / split.t[:, None]
    w = split.t
    num = np.zeros((n, 2))
    den = np.zeros(n)
    np.add.at(num, o, w[:, None] * guess)
    np.add.at(den, o, w)
    far = den > 0
    uv[:n][far] = num[far] / den[far, None]
    return uv


def inside_scale(points: np.ndarray, faces: np.ndarray, uv: np.ndarray, shapes=None) -> float:
    """The factor that gives the part of the surface inside the shapes its 3D area in (u,v).

    Without shapes, every face counts whole: the faces are the part inside already (a piece cut
    at the region's edge, `proxygrid.pipeline.cut`), and the factor is exact.

    A conformal map's scale varies over the patch, and the patch's outer ring of faces (those with
    only some vertices inside) reaches farther out on a coarse mesh than on a fine one; matching the
    areas of the part inside the region, rather than of the whole patch, keeps the map's scale where
    the plate is the same whatever the mesh density. Faces with all three vertices inside count
    whole, faces with none not at all (the shapes are convex, or unions of convex ones), and faces
    across the edge by the share of barycentric samples inside.
    """
    a3 = 0.5 * np.linalg.norm(face_normals(points, faces), axis=1)
    a2 = np.abs(signed_areas(uv, faces))
    if shapes is None:
        num, den = float(a3.sum()), float(a2.sum())
        return float(np.sqrt(num / den)) if num > 0 and den > 0 else 1.0
    corner = inside_any(points, shapes)[faces]
    frac = corner.all(axis=1).astype(float)
    cross = np.flatnonzero(corner.any(axis=1) & ~corner.all(axis=1))
    if cross.size:
        k = INSIDE_SAMPLES
        ij = np.array([(i, j) for i in range(k) for j in range(k - i)], dtype=float) + 1.0 / 3.0
        bary = np.column_stack([ij[:, 0] / k, ij[:, 1] / k, 1.0 - ij.sum(axis=1) / k])
        samples = np.einsum("sk,fkd->fsd", bary, points[faces[cross]]).reshape(-1, 3)
        frac[cross] = inside_any(samples, shapes).reshape(len(cross), -1).mean(axis=1)
    num, den = float((a3 * frac).sum()), float((a2 * frac).sum())
    return float(np.sqrt(num / den)) if num > 0 and den > 0 else 1.0
