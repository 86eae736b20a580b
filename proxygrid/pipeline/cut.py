"""Stage 2, cut: a piece's patch cut where the surface leaves the region, so its part inside is
flattened alone (`cut_piece`, handing a `Cut` to the flatten stage).

The patch (DESIGN.md step 1) is the faces with a vertex inside, so its outer ring of faces reaches
past the sphere by up to one edge: twice as far on a mesh as on its subdivision. The least-squares
conformal map has a free boundary, and the shape it gives the part inside depends on how far that
ring reaches. Cutting every face across the region's edge at the points where its edges leave the
region gives a patch whose border lies on the region's edge whatever the mesh density; its map is
then the same on a mesh and on its subdivision up to the triangulation's own error, and nodes
lifted through it (step 4) lie inside the region exactly where the surface does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np
import scipy.sparse as sp

from .._tolerances import CUT_MIN, EXIT_ROUNDS
from ..registry import PROJECTIONS, REGIONS
from .select import Piece, PreparedMesh
from .shapes import Shape, chord_exits, inside_any
from ..topology import face_adjacency, half_edge_ends, n_pieces


class SplitPatch(NamedTuple):
    """A patch cut at the region's edge.

    Attributes
    ----------
    points : (p + c, 3) float
        The piece's vertices (same numbering), then the c cut points.
    inside_faces : (fi, 3) int
        The part inside the region (faces wholly inside, and the inside parts of the cut faces),
        each in the winding of the face it comes from.
    edges : (c, 2) int
        For each cut point, the (inside, outside) vertex of the edge it lies on.
    t : (c,) float
        Where on that edge, from the inside vertex (0) to the outside one (1).
    """

    points: np.ndarray
    inside_faces: np.ndarray
    edges: np.ndarray
    t: np.ndarray

    def values(self, n: int) -> sp.csr_matrix:
        """(n + c, n) sparse: a field on the n vertices, interpolated along the edges to the cuts."""
        c = len(self.t)
        rows = np.concatenate([np.arange(n), n + np.arange(c), n + np.arange(c)])
        cols = np.concatenate([np.arange(n), self.edges[:, 0], self.edges[:, 1]])
        vals = np.concatenate([np.ones(n), 1.0 - self.t, self.t])
        return sp.csr_matrix((vals, (rows, cols)), shape=(n + c, n))


def split_patch(points: np.ndarray, faces: np.ndarray, inside: np.ndarray, shapes: Sequence[Shape]) -> SplitPatch:
    """Cut the faces that cross the region's edge where their edges leave the shapes, and keep
    the part inside.

    A face with one corner inside keeps the triangle from that corner to its two cut points; a face
    with two keeps the quadrilateral of its two inside corners and two cut points, as two
    triangles. Each edge is cut once, at the same point for both of its faces, so the part inside
    has no gaps. A cut point is kept at least CUT_MIN of its edge from the inside corner.

    Parameters
    ----------
    points : (p, 3) float
    faces : (m, 3) int
        Every face has a vertex inside (the patch). Each piece keeps its face's winding.
    inside : (p,) bool
        Which vertices lie inside the shapes.
    shapes : list of Shape
        The region: spheres or capsules (their union).
    """
    count = _corners_inside(faces, inside)
    whole = faces[count == 3]
    cross = faces[(count == 1) | (count == 2)]
    cin = inside[cross]
    # turn each cut face so that its pattern is (in, out, out) or (in, in, out)
    one = cin.sum(axis=1) == 1
    first = np.where(one, np.argmax(cin, axis=1), (np.argmin(cin, axis=1) + 1) % 3)
    k = np.arange(3)[None, :]
    tri = np.take_along_axis(cross, (first[:, None] + k) % 3, axis=1)
    # the edges that cross, each once, from its inside vertex to its outside one
    e_one = np.concatenate([tri[one][:, [0, 1]], tri[one][:, [0, 2]]])
    e_two = np.concatenate([tri[~one][:, [1, 2]], tri[~one][:, [0, 2]]])
    both = np.concatenate([e_one, e_two]).astype(np.int64)
    n = len(points)
    keys, inverse = np.unique(both[:, 0] * n + both[:, 1], return_inverse=True)
    inverse = inverse.reshape(-1)
    edges = np.column_stack([keys // n, keys % n])
    t = np.clip(exit_fractions(points[edges[:, 0]], points[edges[:, 1]], shapes), CUT_MIN, 1.0)
    cut_id = n + inverse
    n1, n2 = int(one.sum()), int((~one).sum())
    c01, c02 = cut_id[:n1], cut_id[n1 : 2 * n1]
    c12, c02b = cut_id[2 * n1 : 2 * n1 + n2], cut_id[2 * n1 + n2 :]
    t1, t2 = tri[one], tri[~one]
    inside_faces = np.vstack(
        [
            whole,
            np.column_stack([t1[:, 0], c01, c02]),
            np.column_stack([t2[:, 0], t2[:, 1], c12]),
            np.column_stack([t2[:, 0], c12, c02b]),
        ]
    )
    cuts = points[edges[:, 0]] + t[:, None] * (points[edges[:, 1]] - points[edges[:, 0]])
    return SplitPatch(np.vstack([points, cuts]), inside_faces, edges, t)


def _corners_inside(faces: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """(m,) how many of each face's corners are inside."""
    flag = inside.view(np.int8) if inside.dtype == bool else inside.astype(np.int8)
    return flag.take(faces[:, 0]) + flag.take(faces[:, 1]) + flag.take(faces[:, 2])


def exit_fractions(a: np.ndarray, b: np.ndarray, shapes: Sequence[Shape]) -> np.ndarray:
    """For edges from a (inside the union of the shapes) to b (outside), the fraction of the way
    at which the edge leaves the union: the exit from the shape that holds the point longest,
    repeated from there while the point is still inside another shape."""
    t = np.zeros(len(a))
    for k in range(EXIT_ROUNDS):
        p = a + t[:, None] * (b - a)
        still = inside_any(p, shapes) if k else np.ones(len(a), dtype=bool)
        if not still.any():
            break
        step = np.minimum(chord_exits(p[still], b[still] - p[still], shapes), 1.0)
        t[still] = t[still] + step * (1.0 - t[still])
    return t


@dataclass(eq=False)
class Cut:
    """A piece ready to flatten: its own triangles, or the part inside the region cut at its edge.

    Attributes
    ----------
    piece : Piece
    shapes : list of Shape
        The region the piece was cut at.
    points : (q, 3) float
        The points the map is computed on (and nodes are lifted through): the piece's p vertices,
        then (when cut) the cut points.
    faces : (f, 3) int
        The triangles to flatten: the part inside, or the whole piece.
    split : SplitPatch or None
        The cut, or None where the piece is flattened whole.
    """

    piece: Piece
    shapes: list[Shape]
    points: np.ndarray
    faces: np.ndarray
    split: SplitPatch | None

    @property
    def n_real(self) -> int:
        """The number of the piece's own vertices (those numbered after are cut points)."""
        return len(self.piece.vertices)

    def values(self) -> sp.csr_matrix | None:
        """(q, p) sparse: a field on the piece's vertices at the cut's points (None: the same)."""
        return None if self.split is None else self.split.values(self.n_real)


def cut_piece(prep: PreparedMesh, piece: Piece, shapes: Sequence[Shape], *, projection: str, region: str) -> Cut:
    """Stage 2: the piece cut at the region's edge where the projection and region want it and it
    is possible (a face crosses the edge and the part inside is one piece through edges: two lobes
    joined only outside the region keep their common flattening); otherwise the whole piece."""
    points = prep.vertices[piece.vertices]
    split = None
    if not REGIONS[region].square and PROJECTIONS[projection].cut:
        split = _inside_part(points, piece, shapes)
    if split is None:
        return Cut(piece, list(shapes), points, piece.faces, None)
    return Cut(piece, list(shapes), split.points, split.inside_faces, split)


def _inside_part(points: np.ndarray, piece: Piece, shapes: Sequence[Shape]) -> SplitPatch | None:
    # inside by position: a vertex that another piece moves still belongs to this piece's surface
    inside = inside_any(points, shapes)
    count = _corners_inside(piece.faces, inside)
    if (count == 3).all() or not (count > 0).all():
        return None
    split = split_patch(points, piece.faces, inside, shapes)
    if _inside_pieces(piece, inside) != 1:
        return None
    return split


def _inside_pieces(piece: Piece, inside: np.ndarray) -> int:
    """The number of pieces of the part inside, connected through edges: the piece's faces joined
    across the edges with a vertex inside (whole, or as the part from that vertex to the cut
    point, which both faces share). A new edge of a cut face (between its cut points, or from a
    corner to one) is shared only by a face with the same three corners, which those edges join
    already; so the piece's own adjacency gives the count, with no adjacency of the cut faces."""
    adj = piece.adjacency if piece.adjacency is not None else face_adjacency(piece.faces)
    a, b = half_edge_ends(piece.faces, adj.pair_edge)
    ends = inside[a] | inside[b]
    return n_pieces(adj, len(piece.faces), keep=ends)
