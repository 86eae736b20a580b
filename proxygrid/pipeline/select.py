"""Stage 1, select: the part of a surface inside the forces' deformation regions, split into pieces.

Works on the welded mesh (`PreparedMesh`, made once per mesh and kept on it). Forces whose regions
overlap form one group (`group_forces`); a group's region is the union of its shapes (spheres, or
capsules for forces along a segment). A KD-tree ball query finds the vertices inside; the patch is
the faces with a vertex inside, found through a vertex-to-face incidence matrix; pieces are the
connected components of the patch (`select`, handing a `Selection` to the cut stage). Nothing here
passes over the whole mesh per call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..registry import FORCE_KINDS, REGIONS
from .shapes import Shape, inside_any, overlap, sample_spheres
from .._tolerances import FOLD_PARTS_MAX
from ..io.weld import KDTREE_LEAF
from ..topology import Adjacency, compact, distinct, face_adjacency, face_centroids, face_normals, manifold_pieces


@dataclass(eq=False)
class PreparedMesh:
    """What a mesh needs once, however many deformations it sees.

    Attributes
    ----------
    vertices : (w, 3) float
        Welded vertex positions (the rest shape).
    faces : (m, 3) int
        Welded triangles.
    tree : cKDTree
        Over ``vertices``.
    incidence : (w, m) csr_matrix
        Vertex-to-face incidence.
    """

    vertices: np.ndarray
    faces: np.ndarray
    tree: cKDTree
    incidence: sp.csr_matrix

    @classmethod
    def build(cls, vertices: np.ndarray, faces: np.ndarray, tree: cKDTree | None = None) -> PreparedMesh:
        w, m = len(vertices), len(faces)
        # the face-to-vertex incidence is CSR as it stands (three entries a row); its transpose is
        # made by a bucket pass, no sort; 32-bit indices where they fit (scipy's own choice, made
        # here so it needs no 64-bit copy of the faces first)
        index = np.int32 if 3 * m < np.iinfo(np.int32).max else np.int64
        face_vertex = sp.csr_matrix(
            (np.ones(3 * m, dtype=np.int8), faces.ravel().astype(index), np.arange(0, 3 * m + 1, 3, dtype=index)),
            shape=(m, w))
        incidence = face_vertex.T.tocsr()
        del face_vertex
        # its values are all 1: one byte broadcast, not one a corner (13 MB at 2.2M vertices);
        # row selections and products read it like any array
        incidence.data = np.broadcast_to(np.int8(1), incidence.data.shape)
        return cls(vertices, faces, tree if tree is not None else cKDTree(vertices, leafsize=KDTREE_LEAF), incidence)


class Sphere(NamedTuple):
    center: np.ndarray
    radius: float


class Piece(NamedTuple):
    """One connected piece of the patch.

    Attributes
    ----------
    vertices : (p,) int
        Welded indices of the piece's vertices, ascending (those inside and the ring around them).
    faces : (f, 3) int
        Triangles in the piece's local numbering (indices into ``vertices``).
    inside : (p,) bool
        Which of the piece's vertices lie inside a sphere.
    enclosed : bool
        Every vertex inside: a closed piece, or an open sheet wholly inside, with no part outside
        the region to hold it (left unmoved).
    adjacency : Adjacency or None
        The faces' `proxygrid.topology.face_adjacency` where the selection made it already (a
        patch of one piece), so the stages after need not make it again; None otherwise.
    """

    vertices: np.ndarray
    faces: np.ndarray
    inside: np.ndarray
    enclosed: bool
    adjacency: Adjacency | None = None


def vertices_in_spheres(prep: PreparedMesh, spheres: list[Sphere]) -> np.ndarray:
    """Sorted welded indices of the vertices strictly inside any of the spheres."""
    found = []
    for s in spheres:
        idx = np.asarray(prep.tree.query_ball_point(s.center, s.radius), dtype=np.int64)
        if idx.size:
            # query_ball_point includes the surface of the ball; the region is the open ball
            d = np.linalg.norm(prep.vertices[idx] - s.center, axis=1)
            found.append(idx[d < s.radius])
    if not found:
        return np.zeros(0, dtype=np.int64)
    return np.unique(np.concatenate(found))


def select_pieces(prep: PreparedMesh, inside_ids: np.ndarray) -> list[Piece]:
    """The patch (faces with a vertex in ``inside_ids``) split into pieces connected through edges.

    Faces join a piece across edges that exactly two patch faces share, so a non-manifold edge or a
    vertex where two sheets merely touch separates pieces. A vertex on several pieces moves with the
    first of them only (its ``inside`` is False in the others), so nothing is moved twice.
    """
    if inside_ids.size == 0:
        return []
    face_ids = distinct(prep.incidence[inside_ids].indices, len(prep.faces))
    if face_ids.size == 0:
        return []
    faces = prep.faces.take(face_ids, axis=0)
    m = len(faces)
    adjacency = face_adjacency(faces)
    count, labels = manifold_pieces(adjacency, m)  # faces joined through manifold edges
    if count == 1:
        return [_claim(prep, [faces], np.array([m]), inside_ids)[0]._replace(adjacency=adjacency)]
    f_order = np.argsort(labels, kind="stable")
    f_bounds = np.searchsorted(labels[f_order], np.arange(count + 1))
    piece_faces = [faces[f_order[f_bounds[k] : f_bounds[k + 1]]] for k in range(count)]
    return _claim(prep, piece_faces, np.diff(f_bounds), inside_ids)


def _claim(prep: PreparedMesh, piece_faces: list[np.ndarray], sizes: np.ndarray, inside_ids: np.ndarray) -> list[Piece]:
    """The pieces, larger first, each claiming its vertices inside that no earlier piece claimed.

    Larger pieces first, so a vertex shared with a sliver moves with the larger piece; pieces of
    equal size in an order set by their vertices' positions, so the result does not depend on how
    the mesh numbers its vertices and faces.
    """
    count = len(piece_faces)
    order = sorted(range(count), key=lambda k: -sizes[k])
    if len(set(sizes.tolist())) < count:
        order = sorted(order, key=lambda k: (-sizes[k], _position_key(prep.vertices, piece_faces[k])))
    claimed = np.zeros(0, dtype=np.int64)
    pieces = []
    for k in order:
        pf = piece_faces[k]
        verts, local = compact(pf, len(prep.vertices))
        inside = np.isin(verts, inside_ids, assume_unique=True)
        enclosed = bool(inside.all())
        if not enclosed:
            if claimed.size:
                inside &= ~np.isin(verts, claimed, assume_unique=True)
            claimed = verts[inside] if not claimed.size else distinct(np.concatenate([claimed, verts[inside]]),
                                                                        len(prep.vertices))
        pieces.append(Piece(verts, local, inside, enclosed))
    return pieces


def _position_key(vertices: np.ndarray, piece_faces: np.ndarray) -> tuple[float, ...]:
    """The positions of a piece's vertices in lexicographic order, flattened: the same whatever the
    numbering, so pieces of equal size are ordered by where they are."""
    p = vertices[distinct(piece_faces, len(vertices))]
    return tuple(p[np.lexsort(p.T[::-1])].ravel().tolist())


def vertices_in_shapes(prep: PreparedMesh, shapes: Sequence[Shape]) -> np.ndarray:
    """Sorted welded indices of the vertices strictly inside any of the shapes (one KD-tree query of
    balls along every segment, then the exact distance)."""
    if not shapes:
        return np.zeros(0, dtype=np.int64)
    parts = [sample_spheres(s, s.radius / 2) for s in shapes]
    centers = np.concatenate([c for c, _ in parts])
    radii = np.concatenate([np.full(len(c), r) for c, r in parts])
    hits = prep.tree.query_ball_point(centers, radii, return_sorted=False)  # sorted once below
    lists = [np.asarray(h, dtype=np.int64) for h in hits]
    cand = distinct(np.concatenate(lists), len(prep.vertices)) if len(lists) > 1 else np.sort(lists[0])
    if cand.size == 0:
        return cand
    return cand[inside_any(prep.vertices[cand], shapes)]


def prepared(mesh: Any) -> PreparedMesh:
    """The PreparedMesh of a loaded Mesh, built on first use and cached on it."""
    prep = getattr(mesh, "_proxygrid_prepared", None)
    if prep is None:
        prep = PreparedMesh.build(mesh.welded_vertices, mesh.welded_faces, tree=mesh.kdtree)
        object.__setattr__(mesh, "_proxygrid_prepared", prep)
    return prep


def shape_of(state: Any, scale: float = 1.0) -> Shape:
    """The deformation region of a force at one frame (its kind's shape, radius times ``scale``)."""
    return FORCE_KINDS[state.kind].module.shape(state, scale)


def group_forces(states: Sequence[Any]) -> list[list[int]]:
    """Indices of forces grouped so that forces whose deformation regions overlap share a group."""
    n = len(states)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    shapes = [shape_of(s) for s in states]
    if n > 1 and all(sh.is_sphere for sh in shapes):
        c = np.array([sh.a for sh in shapes])
        r = np.array([sh.radius for sh in shapes])
        close = np.linalg.norm(c[:, None] - c[None, :], axis=2) < r[:, None] + r[None, :]
        for i, j in zip(*np.nonzero(np.triu(close, 1)), strict=True):
            parent[find(int(i))] = find(int(j))
    elif n > 1:
        for i in range(n):
            for j in range(i + 1, n):
                if overlap(shapes[i], shapes[j]):
                    parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


@dataclass(eq=False)
class Selection:
    """A group's region on the mesh, handed to the cut stage.

    Attributes
    ----------
    shapes : list of Shape
        The group's deformation regions (spheres, or capsules along segments).
    pieces : list of Piece
        The patch's connected pieces.
    """

    shapes: list[Shape]
    pieces: list[Piece]


def select(prep: PreparedMesh, states: Sequence[Any], region: str) -> Selection:
    """Stage 1: the pieces of the surface inside a group's deformation regions."""
    shapes = [shape_of(s) for s in states]
    gather = [shape_of(s, REGIONS[region].ball_scale) for s in states]
    # the patch is gathered from the region's shapes (the box region's circumballs are wider)
    return Selection(shapes, select_pieces(prep, vertices_in_shapes(prep, gather)))


def split_at_folds(prep: PreparedMesh, piece: Piece, anchor: np.ndarray) -> list[Piece]:
    """A piece whose patch folds under every map, split where its faces turn over: the faces facing
    the way of the face nearest ``anchor`` and those facing away, each side's connected parts a
    piece (larger first, as `select_pieces` claims them). Empty when the piece does not split in
    two to FOLD_PARTS_MAX parts (its fold is not a turn-over)."""
    points = prep.vertices[piece.vertices]
    normals = face_normals(points, piece.faces)
    centroids = face_centroids(points, piece.faces)
    ref = normals[int(np.argmin(np.linalg.norm(centroids - anchor, axis=1)))]
    side = normals @ ref >= 0
    m = len(piece.faces)
    nbr = (piece.adjacency if piece.adjacency is not None else face_adjacency(piece.faces)).nbr
    own, k = np.nonzero(nbr >= 0)
    other = nbr[own, k]
    same = side[own] == side[other]
    graph = sp.coo_matrix((np.ones(int(same.sum())), (own[same], other[same])), shape=(m, m))
    count, labels = connected_components(graph, directed=False)
    if not 2 <= count <= FOLD_PARTS_MAX:
        return []
    parts = [piece.vertices[piece.faces[labels == c]] for c in range(count)]
    return _claim(prep, parts, np.bincount(labels, minlength=count), piece.vertices[piece.inside])
