"""A moving force's flattening, reused (issue 16): a patch padded around the force is flattened
once, and while the force's region (its own sphere and its wake) stays inside that patch, each
frame's cut region takes its (u,v) from the padded map instead of being flattened again.

The padded patch is the piece of the surface inside a ball about the pushing forces, wider than
their region (and its wake) by PAD_MARGIN deformation radii, cut there and flattened as the
projection asks (`proxygrid.pipeline.flatten.piece.flatten_piece`). A frame's region is cut at its own
edge as always (`proxygrid.pipeline.cut`); its vertices read their (u,v) off the padded map, its cut points
by interpolation along their edges (exact for the piecewise-linear map); it is centred on the
forces, made to keep the 3D area of the part inside (as `flatten_piece` does) and handed to the
grid stage as a `FlatPiece`. The restriction of a one-to-one map is one-to-one, so no fold check
is needed; a region that leaves the padded patch (a vertex or cut point without (u,v)) gets a new
padded patch about the forces where they are. Only the padded map's rotation is kept from when it
was made (u follows the u axis at the force's place then): the grid carries the surface's metric,
so the dent does not depend on it.

A scene uses this only for a group with a wake (a force that moved); a force held in place, and
`proxygrid.deform`, flatten their own region exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .._errors import ProxygridError
from .._tolerances import PAD_KEEP, PAD_MARGIN, PAD_SCALE_SPREAD
from .cut import Cut, cut_piece
from .flatten.geometry import mean_normal, patch_geometry, scatter, signed_areas
from .flatten.piece import FlatPiece, anchor_of, carry_past_cuts, flatten_piece, inside_scale
from .flatten.place import place
from ..registry import DEFAULT_FORCE_KIND, PROJECTIONS, REGIONS
from .select import PreparedMesh, select
from ..topology import face_normals, positions_in


@dataclass(eq=False)
class _Padded:
    """One padded map: the welded vertices it gives (u,v) to (sorted), their (u,v), its method."""

    ids: np.ndarray
    uv: np.ndarray
    method: str
    used: int = 0


class PaddedMaps:
    """The padded maps a scene keeps (at most PAD_KEEP, the least recently used dropped), and how
    many were made and reused (``made``, ``reused``)."""

    def __init__(self, prep: PreparedMesh, *, projection: str, region: str, u_axis: np.ndarray | None):
        self.prep, self.projection, self.region, self.u_axis = prep, projection, region, u_axis
        self.maps: list[_Padded] = []
        self.made = self.reused = 0
        self._clock = 0

    def applies(self) -> bool:
        """Whether the region kind and projection are ones this reuses (a sphere region, a map
        computed on the part inside)."""
        return not REGIONS[self.region].square and PROJECTIONS[self.projection].cut

    def flat_for(self, cut: Cut, states: Sequence[Any], detail: float | None = None) -> FlatPiece | None:
        """The cut region's `FlatPiece` read off a padded map (made first when none holds the
        region, resolving ``detail``, the grid's spacing); None where this does not apply (the
        caller flattens the region itself)."""
        if not self.applies() or cut.split is None:
            return None
        self._clock += 1
        for entry in sorted(self.maps, key=lambda e: -e.used):
            flat = _restricted(entry, cut, states, self.u_axis)
            if isinstance(flat, FlatPiece):
                entry.used = self._clock
                self.reused += 1
                return flat
            if flat == DISTORTED:  # a map that holds the region but spreads it unevenly: flatten it itself
                entry.used = self._clock
                return None
        entry = self._make(cut, states, detail)
        if entry is None:
            return None
        entry.used = self._clock
        self.maps = sorted(self.maps + [entry], key=lambda e: -e.used)[:PAD_KEEP]
        flat = _restricted(entry, cut, states, self.u_axis)
        return flat if isinstance(flat, FlatPiece) else None

    def _make(self, cut: Cut, states: Sequence[Any], detail: float | None) -> _Padded | None:
        """A padded map about the forces, wide enough for the region's every shape."""
        center = anchor_of(states, cut.shapes)
        radius = max(s.deform_radius for s in states)
        reach = max(max(np.linalg.norm(sh.a - center), np.linalg.norm(sh.b - center)) + sh.radius
                    for sh in cut.shapes)
        pusher = next((s for s in states if s.on), states[0])
        ball = pusher._replace(center=center, deform_radius=float(reach + PAD_MARGIN * radius), end=None,
                               kind=DEFAULT_FORCE_KIND)
        selection = select(self.prep, [ball], self.region)
        inside = cut.piece.vertices[cut.piece.inside]
        best, best_count = None, 0
        for piece in selection.pieces:
            count = int(np.isin(inside, piece.vertices, assume_unique=True).sum())
            if count > best_count:
                best, best_count = piece, count
        if best is None or best_count < inside.size:
            return None
        try:
            padded = cut_piece(self.prep, best, selection.shapes, projection=self.projection, region=self.region)
            flat = flatten_piece(padded, [ball], projection=self.projection, region=self.region,
                                 u_axis=self.u_axis, detail=detail)
        except ProxygridError:  # the padded patch folds or is singular: the region is flattened itself
            return None
        uv = flat.lift_uv[: padded.n_real].copy()
        uv[~best.inside] = np.nan  # outside the padded ball: carried past the cut, not a map
        self.made += 1
        return _Padded(best.vertices, uv, flat.method)


#: Why a padded map gives no FlatPiece for a region: the region leaves it, or its scale varies too much.
OUTSIDE, DISTORTED = "outside", "distorted"


def _restricted(entry: _Padded, cut: Cut, states: Sequence[Any], u_axis: np.ndarray | None) -> FlatPiece | str:
    """The cut region's FlatPiece from one padded map; OUTSIDE if the region leaves it, DISTORTED
    if the map's length scale varies over the region by more than PAD_SCALE_SPREAD."""
    ids = cut.piece.vertices
    pos, found = positions_in(entry.ids, ids)
    uv = np.full((len(ids), 2), np.nan)
    uv[found] = entry.uv[pos[found]]
    values = cut.values()
    lift = values @ uv  # NaN where a cut point's edge leaves the padded map
    faces = cut.faces
    if not np.isfinite(lift[faces]).all():
        return OUTSIDE
    signed = signed_areas(lift, faces)
    if signed.sum() < 0:  # as `flatten`: the map keeps the faces' own orientation
        lift[:, 1] = -lift[:, 1]
        signed = -signed
    faces = np.where((signed < 0)[:, None], faces[:, [0, 2, 1]], faces)  # a face wound against the rest
    try:
        patch = patch_geometry(cut.points, faces)
        normal = mean_normal(patch)
        at = place(patch, lift[patch.used], anchor_of(states, cut.shapes), normal, u_axis)
    except ProxygridError:
        return OUTSIDE
    if _scale_spread(cut.points, faces, lift) > PAD_SCALE_SPREAD:
        return DISTORTED
    lift = scatter(patch, len(cut.points), at.uv)
    # the part inside keeps its 3D area, whatever the map (a padded map's scale in the region's
    # middle can be far from 1: a conformal map of a wider cap shrinks its middle)
    lift = lift * inside_scale(cut.points, faces, lift)
    n = cut.n_real
    lift = carry_past_cuts(cut.split, lift, n)
    return FlatPiece(lift[:n], lift, faces, cut.points, values, normal, entry.method)


def _scale_spread(points: np.ndarray, faces: np.ndarray, uv: np.ndarray) -> float:
    """How much a map's length scale varies over faces: the 95th over the 5th percentile of the
    square root of each face's 3D area over its (u,v) area (faces of no (u,v) area left out)."""
    area3 = 0.5 * np.linalg.norm(face_normals(points, faces), axis=1)
    area2 = np.abs(signed_areas(uv, faces))
    ok = (area2 > 0) & (area3 > 0)
    if not ok.any():
        return np.inf
    scale = np.sqrt(area3[ok] / area2[ok])
    lo, hi = np.percentile(scale, [5.0, 95.0])
    return float(hi / lo) if lo > 0 else np.inf
