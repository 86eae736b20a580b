"""Followers: pieces of a region that are not solved on a grid of their own take the motion of the
solved surface they sit on (DESIGN.md step 1; issue 15).

A piece is not solved alone when it cannot be (a closed piece or an open sheet wholly inside the
region, a patch that folds under every map, a piece too small for the stencil), or when it lies on
a larger solved piece (`on_solved`: a layer such as a strap on a body or one of two overlapping
sheets, or a piece that touches it and lies within reach, such as an eye in its socket), which
would otherwise dent on its own and crack away from the surface under it. Each of its vertices
inside the region then takes the displacement of its closest point on the solved pieces (the
barycentric mix of that triangle's three vertices), times a fade that goes smoothly to zero over the
outer FADE_BAND of the region, so nothing moves at or beyond the region's edge.

"Sits on" (`sits_on`): the piece's nearest vertex inside the region lies within SITS_ON of the
deformation radius plus SITS_ON_EDGES of its own median edge length from a solved piece. Farther
than that, nothing near carries it: it stays still, and the user is told.

The map is fixed while the region's grids are (`Follow`): a sparse matrix from the solved vertices'
displacements to the followers', applied to the displacement, the velocity and the plastic flow alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Sequence

import numpy as np
import scipy.sparse as sp

from .._tolerances import FADE_BAND, LAYER_GAP, LAYER_SHARE, SITS_ON, SITS_ON_EDGES
from .closest import Closest, closest_on_surface
from .shapes import Shape, distance_to_segment


@dataclass(frozen=True, eq=False)
class Follow:
    """The followers of one region.

    Attributes
    ----------
    ids : (n,) int
        Welded indices of the following vertices.
    src : (s,) int
        Welded indices of the solved vertices they follow.
    weights : (n, s) csr_matrix
        field[ids] = weights @ field[src] (barycentric weights times the fade).
    """

    ids: np.ndarray
    src: np.ndarray
    weights: sp.csr_matrix

    def apply(self, field: np.ndarray) -> None:
        """Set the followers' rows of a welded field (displacement, velocity, plastic flow)."""
        field[self.ids] = self.weights @ field[self.src]

    def within(self, ids: np.ndarray) -> Follow:
        """The same map on a field over the welded vertices ``ids`` only (sorted, holding every
        follower and source)."""
        return Follow(np.searchsorted(ids, self.ids), np.searchsorted(ids, self.src), self.weights)

    @classmethod
    def joined(cls, parts: Sequence[Follow]) -> Follow | None:
        """One map for several pieces' followers (None for none)."""
        if not parts:
            return None
        if len(parts) == 1:
            return parts[0]
        src = np.unique(np.concatenate([p.src for p in parts]))
        blocks = []
        for p in parts:
            w = p.weights.tocoo()
            blocks.append(sp.csr_matrix((w.data, (w.row, np.searchsorted(src, p.src[w.col]))),
                                        shape=(p.ids.size, src.size)))
        return cls(np.concatenate([p.ids for p in parts]), src, sp.vstack(blocks).tocsr())


class Surface(NamedTuple):
    """The solved pieces of a region: their triangles (welded indices) and, for each, its piece
    (an index into the grids); and the mask of the welded vertices the grids move."""

    faces: np.ndarray
    owner: np.ndarray
    moved: np.ndarray

    @classmethod
    def of(cls, grids: Sequence[Any], n: int) -> Surface:
        """The surface of ``grids`` on a mesh of ``n`` welded vertices."""
        moved = np.zeros(n, dtype=bool)
        for g in grids:
            moved[g.moved] = True
        faces = [g.piece.vertices[g.piece.faces] for g in grids]
        if not faces:
            return cls(np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64), moved)
        owner = np.concatenate([np.full(len(f), k) for k, f in enumerate(faces)])
        return cls(np.concatenate(faces), owner, moved)


def followers(piece: Any, moved: np.ndarray) -> np.ndarray:
    """The welded vertices of a piece that would follow: those inside, but for any a grid moves
    (``moved``: a mask over every welded vertex)."""
    ids = piece.vertices[piece.inside]
    return ids[~moved[ids]]


def median_edge(vertices: np.ndarray, piece: Any) -> float:
    """The median length of a piece's edges (its triangles' sides)."""
    p = vertices[piece.vertices[piece.faces]]
    sides = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2)
    return float(np.median(sides)) if sides.size else 0.0


def sits_on(vertices: np.ndarray, piece: Any, radius: float, edge: float | None = None) -> float:
    """How near a solved piece a piece's nearest vertex must be for it to follow (module docstring);
    ``edge``: the piece's `median_edge`, where the caller has it."""
    return SITS_ON * radius + SITS_ON_EDGES * (median_edge(vertices, piece) if edge is None else edge)


def nearest(vertices: np.ndarray, ids: np.ndarray, surface: Surface) -> tuple[Closest, Surface]:
    """The closest point on the solved surface of each of the vertices ``ids``, and that surface:
    its triangles but those with a corner among ``ids`` (a vertex a solved piece shares with a
    follower that claimed it is not moved by the grid, so it must not be followed)."""
    keep = ~np.isin(surface.faces, ids).any(axis=1)
    kept = Surface(surface.faces[keep], surface.owner[keep], surface.moved)
    return closest_on_surface(vertices[ids], vertices, kept.faces), kept


def on_solved(vertices: np.ndarray, piece: Any, surface: Surface, radius: float, hit: bool = False) -> str | None:
    """Why a piece that could be solved alone follows the solved surface instead, or None:

    - a layer: at least LAYER_SHARE of its vertices inside the region lie within LAYER_GAP of the
      deformation radius of the solved surface (a strap on a body, one of two overlapping sheets);
    - riding on it: it touches the solved surface (its nearest vertex within SITS_ON_EDGES of its
      own median edge length) and every vertex of it inside lies within the `sits_on` reach (an
      eye in its socket, a button on a coat); not for the piece the force lands on (``hit``), which
      is solved where it can be, so the vertex under the force moves with its own dent.
    """
    ids = followers(piece, surface.moved)
    if ids.size == 0 or surface.faces.size == 0:
        return None
    dist = np.sqrt(nearest(vertices, ids, surface)[0].d2)
    if np.mean(dist <= LAYER_GAP * radius) >= LAYER_SHARE:
        return f"lies on a solved piece as a layer (within {LAYER_GAP:g} of the deformation radius)"
    edge = median_edge(vertices, piece)
    touches = dist.min() <= SITS_ON_EDGES * edge
    if not hit and touches and dist.max() <= sits_on(vertices, piece, radius, edge):
        return "touches a solved piece and lies within its reach"
    return None


def fade(points: np.ndarray, shapes: Sequence[Shape]) -> np.ndarray:
    """1 inside the region but for its outer FADE_BAND (of each shape's radius), going smoothly
    (a smoothstep) to 0 at its edge: the most of the shapes' values."""
    out = np.zeros(len(points))
    for s in shapes:
        depth = 1.0 - distance_to_segment(points, s.a, s.b) / s.radius
        t = np.clip(depth / FADE_BAND, 0.0, 1.0)
        out = np.maximum(out, t * t * (3.0 - 2.0 * t))
    return out


class Attachment(NamedTuple):
    """How a piece meets the solved surface: how many of its vertices would follow (0: every vertex
    of it inside is a solved piece's, and moves with it), its nearest vertex's distance, the solved
    piece most of its vertices are closest to (an index into the grids), and the map (None: it
    stays still)."""

    count: int
    gap: float
    onto: int
    follow: Follow | None


def attach_all(vertices: np.ndarray, pieces: Sequence[Any], surface: Surface, shapes: Sequence[Shape],
               radius: float) -> list[Attachment]:
    """The follower map of each piece onto the solved surface, where it sits on it: one closest-point
    query for every following vertex of the region at once (their own triangles not followed), then
    each piece's share of it (a loop over pieces, not vertices)."""
    ids_of = [followers(p, surface.moved) for p in pieces]
    every = np.unique(np.concatenate(ids_of + [np.zeros(0, dtype=np.int64)]))
    if every.size == 0 or surface.faces.size == 0:
        return [Attachment(ids.size, np.inf, -1, None) for ids in ids_of]
    near, kept = nearest(vertices, every, surface)
    dist, weight = np.sqrt(near.d2), fade(vertices[every], shapes)
    out = []
    for piece, ids in zip(pieces, ids_of, strict=True):
        rows = np.searchsorted(every, ids)
        if ids.size == 0 or not np.isfinite(dist[rows]).all():
            out.append(Attachment(ids.size, np.inf, -1, None))
            continue
        gap = float(dist[rows].min())
        onto = int(np.bincount(kept.owner[near.face[rows]]).argmax())
        if gap > sits_on(vertices, piece, radius):
            out.append(Attachment(ids.size, gap, onto, None))
            continue
        corners = kept.faces[near.face[rows]]  # (n, 3) welded
        src, cols = np.unique(corners.ravel(), return_inverse=True)
        w = sp.csr_matrix(((near.bary[rows] * weight[rows, None]).ravel(), (np.repeat(np.arange(ids.size), 3),
                           cols.ravel())), shape=(ids.size, src.size))
        out.append(Attachment(ids.size, gap, onto, Follow(ids, src, w)))
    return out
