"""The least-squares conformal map (Lévy et al. 2002): two pinned vertices, a sparse direct solve,
scaled so that its total area equals the 3D area."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..._errors import ProxygridError
from ...registry import PROJECTIONS
from ...topology import face_adjacency, face_centroids, n_pieces
from ..._tolerances import LSCM_PANEL, ND_MIN
from .ordering import nested_dissection
from . import coarse
from .geometry import PatchGeometry, prepare, scatter, sign_fix, signed_areas

#: The registry's name of this map, for its messages.
_NAME = next(p.name for p in PROJECTIONS.values() if p.flattener.partition(":")[0] == __name__)


def conformal_uv(patch: PatchGeometry, center=None, spheres=None, detail: float | None = None) -> np.ndarray:
    """The registry's conformal flattener: `lscm_uv` (k, 2) with the `default_pins`, at the scale of
    ``detail`` (the grid's spacing) where the mesh is much finer (about ``center``); the spheres do
    not enter. Raises ProxygridError as `lscm_uv` does."""
    return lscm_uv(patch, default_pins(patch), detail, center)


def default_pins(patch: PatchGeometry) -> tuple[int, int]:
    """Compact indices of the two extremes along the principal axis of the used vertices."""
    pts = patch.points
    # the axis of the surface's own area (face centroids weighted by area), not of the vertices,
    # so that it does not depend on where the mesh is dense
    cen = face_centroids(pts, patch.faces)
    w = patch.area / patch.area.sum()
    mean = w @ cen
    c = cen - mean
    _, vecs = np.linalg.eigh((c * w[:, None]).T @ c)
    t = (pts - mean) @ sign_fix(vecs[:, 2])

    def extreme(x: np.ndarray) -> int:
        # Exact ties are broken by position (least x, then y, then z), not by vertex order.
        tied = np.flatnonzero(x == x.max())
        return int(tied[np.lexsort(pts[tied].T[::-1])[0]])

    return extreme(-t), extreme(t)


def _coefficients(patch: PatchGeometry) -> np.ndarray:
    """(m, 3) complex: per face, the residual's coefficients on its three corners' U = u + i v."""
    pts, fc = patch.points, patch.faces
    p0 = pts.take(fc[:, 0], axis=0)
    e1, e2 = pts.take(fc[:, 1], axis=0) - p0, pts.take(fc[:, 2], axis=0) - p0
    ok = ~patch.degenerate
    # Each face in its own orthonormal frame, counter-clockwise: z0 = 0, z1 = x1, z2 = x2 + i y2.
    l1 = np.sqrt(np.einsum("ij,ij->i", e1, e1))
    l1 = np.where(ok, l1, 1.0)
    x1 = l1
    x2 = np.einsum("ij,ij->i", e1, e2) / l1
    y2 = 2 * patch.area / l1
    # sum_j W_j U_j = 0 with W_j = z_{j+2} - z_{j+1} for a similarity U = a z + b; weighted by
    # 1 / sqrt(area), the squared residuals sum to the conformal energy (Levy et al. 2002).
    w = 1.0 / np.sqrt(np.where(ok, patch.area, 1.0))
    coef = np.column_stack([(x2 - x1) + 1j * y2, -x2 - 1j * y2, x1 + 0j]) * w[:, None]
    if not ok.all():
        # A (nearly) collinear face: its points along its longest edge, weighted as a face of
        # mean area, so that a vertex used only by such faces still has a place on the line.
        deg = np.flatnonzero(~ok)
        a, b = e1[deg], e2[deg]
        edges = np.stack([a, b, b - a])
        lengths = np.sqrt(np.einsum("eij,eij->ei", edges, edges))
        longest = np.argmax(lengths, axis=0)
        cols = np.arange(len(deg))
        d = edges[longest, cols] / np.maximum(lengths[longest, cols], np.finfo(float).tiny)[:, None]
        t1, t2 = np.einsum("ij,ij->i", a, d), np.einsum("ij,ij->i", b, d)
        coef[deg] = np.column_stack([t2 - t1, -t2, t1]) / np.sqrt(patch.area.mean())
    return coef


def lscm_uv(patch: PatchGeometry, pins: tuple[int, int], detail: float | None = None, center=None) -> np.ndarray:
    """(k, 2) the LSCM with pins[0] at (0, 0) and pins[1] at (|p1 - p0|, 0), then scaled about the
    origin to the 3D area.

    With ``detail`` (the proxy grid's spacing) on a patch whose edges are much shorter than it
    (`proxygrid.pipeline.flatten.coarse.worth_it`), the map is sought among maps bilinear on a lattice of
    about that spacing (`proxygrid.pipeline.flatten.coarse`; its provisional map about the vertex nearest
    ``center``): the same energy, a system the grid's size; the full system is solved where that
    map cannot be made, flips a face or is far from conformal (`coarse.good_enough`).

    Raises
    ------
    ProxygridError
        For a singular system, a map that is not finite or one collapsed to zero area.
    """
    pts, fc = patch.points, patch.faces
    k, m = len(pts), len(fc)
    # The residual is complex-linear in U = u + i v: one complex unknown per vertex.
    a = sp.csc_matrix((_coefficients(patch).ravel(), (np.repeat(np.arange(m), 3), fc.ravel())), shape=(m, k))
    zz = None
    if coarse.worth_it(patch, detail):
        zz = coarse.coarse_solve(a, patch, pins, detail, center)
        if zz is not None and not coarse.good_enough(a, zz, patch):
            zz = None  # the lattice cannot follow the map: the mesh does something finer than it
    if zz is None:
        system = _normal_equations(a, patch, pins)
        del a  # not held while the factorization runs (the largest allocation of a deform)
        zz = _full_solve(system, patch, pins)
    uv = _uv(zz)
    if not np.isfinite(uv).all():
        raise ProxygridError(f"faces: the {_NAME} map is not finite (degenerate patch)")
    signed = signed_areas(uv, fc).sum()
    if not abs(signed) > 0:
        raise ProxygridError(f"faces: the {_NAME} map collapsed to zero area")
    return uv * np.sqrt(patch.area.sum() / abs(signed))


def _uv(z: np.ndarray) -> np.ndarray:
    return np.column_stack([z.real, z.imag])


def _normal_equations(a: sp.csc_matrix, patch: PatchGeometry, pins: tuple[int, int]) -> list:
    """[lhs, rhs] of the LSCM's normal equations for the free vertices (the two pinned ones
    numbered last, held at 0 and at the distance between them), in a list the solve empties."""
    k = len(patch.points)
    a = a[:, np.concatenate([np.flatnonzero(_free(k, pins)), list(pins)])]
    a_free, a_pin = a[:, : k - 2], a[:, k - 2 :]
    a_herm = a_free.conj().T.tocsc()
    rhs = -(a_herm @ (a_pin @ _pinned(patch, pins)))
    return [(a_herm @ a_free).tocsc(), rhs]


def _free(k: int, pins: tuple[int, int]) -> np.ndarray:
    """(k,) bool: the vertices the LSCM solves for (all but the two pinned)."""
    free = np.ones(k, dtype=bool)
    free[list(pins)] = False
    return free


def _pinned(patch: PatchGeometry, pins: tuple[int, int]) -> np.ndarray:
    d = float(np.linalg.norm(patch.points[pins[1]] - patch.points[pins[0]]))
    return np.array([0.0, d], dtype=np.complex128)


def _full_solve(system: list, patch: PatchGeometry, pins: tuple[int, int]) -> np.ndarray:
    """(k,) complex U at every vertex from `_normal_equations`' [lhs, rhs] (emptied here, so the
    matrix is not kept beside its factors). The normal matrix is Hermitian positive definite."""
    pts = patch.points
    k = len(pts)
    free = _free(k, pins)
    try:
        z = _solve(system, pts[free])
    except RuntimeError as exc:  # exactly singular: disconnected or degenerate patch
        raise ProxygridError(
            f"faces: the {_NAME} system is singular (is the patch one connected piece?)"
        ) from exc
    zz = np.empty(k, dtype=np.complex128)
    zz[free] = z
    zz[list(pins)] = _pinned(patch, pins)
    return zz


def _solve(system: list, points: np.ndarray) -> np.ndarray:
    """The normal equations solved by SuperLU: on a large patch in a nested-dissection order of
    the unknowns' points (`proxygrid.pipeline.flatten.ordering`: less fill), else in SuperLU's minimum
    degree order of A + A^T. RuntimeError if singular."""
    lhs, rhs = system  # [lhs, rhs], emptied: the matrix goes once its ordered copy is made
    system.clear()
    # panels of 6 columns, not SuperLU's 20: its panel workspace (some 32 bytes an unknown a panel
    # column) is 30 of the 165 MB its factorization peaks at on 67,523 unknowns, at the same speed
    options = {"diag_pivot_thresh": 0.0, "panel_size": LSCM_PANEL, "options": {"SymmetricMode": True}}
    if lhs.shape[0] >= ND_MIN:
        perm = nested_dissection(points, lhs)
        ordered = lhs[perm][:, perm].tocsc()
        del lhs  # the caller holds none: only the ordered copy is alive beside the factors
        z = np.empty(len(perm), dtype=np.complex128)
        z[perm] = splu(ordered, permc_spec="NATURAL", **options).solve(rhs[perm])
        return z
    # below ND_MIN unknowns the minimum degree order of A + A^T factorizes 25 to 35 % faster than
    # COLAMD's (156 to 4,409 unknowns: sheets, the bunny, spot); on larger curved regions it is the
    # one that degrades (1.3 s against COLAMD's 0.15 s at 16,873 unknowns), which nested dissection takes
    return splu(lhs, permc_spec="MMD_AT_PLUS_A", **options).solve(rhs)


def _compact_pins(pin, vertices: np.ndarray, patch: PatchGeometry) -> tuple[int, int]:
    p = np.asarray(pin)
    if p.shape != (2,) or not np.issubdtype(p.dtype, np.integer):
        raise ProxygridError(f"pin: expected two vertex indices, got {pin!r}")
    i, j = int(p[0]), int(p[1])
    pos = np.searchsorted(patch.used, [i, j])
    for idx, q in zip((i, j), pos, strict=True):
        if not (q < len(patch.used) and patch.used[q] == idx):
            raise ProxygridError(f"pin: vertex {idx} is not used by any face")
    if not np.linalg.norm(vertices[i] - vertices[j]) > 0:
        raise ProxygridError(f"pin: expected two distinct points, got vertices {i} and {j} at "
                             f"the same position")
    return int(pos[0]), int(pos[1])


def lscm(vertices, faces, *, pin: tuple[int, int] | None = None) -> np.ndarray:
    """Least-squares conformal map of a patch (Lévy et al. 2002, two pinned vertices).

    The conformal energy is assembled per face in the face's own frame and minimized with a
    sparse direct solve, with pin[0] held at (0, 0) and pin[1] at (|p1 - p0|, 0); the result is
    then scaled about the origin so that its total signed area equals the 3D area. Faces must be
    consistently wound (see `orient_faces`); the map then preserves their orientation. A face of
    (nearly) zero 3D area only keeps its points in line, weighted as a face of mean area.

    Parameters
    ----------
    vertices : (n, 3) float
        Vertex positions.
    faces : (m, 3) int
        Triangles of one connected piece.
    pin : (2,) int, optional
        The two pinned vertices. Default: the two extremes of the used vertices along their
        principal axis (largest variance), exact ties broken by position, so the choice does not
        depend on the vertex order.

    Returns
    -------
    uv : (n, 2) float
        (u, v) of every vertex; NaN for vertices no face uses.

    Raises
    ------
    ProxygridError
        For bad vertices, faces or pin, a patch of zero area, faces in more than one piece or a
        singular system.
    """
    v, patch = prepare(vertices, faces)
    count = n_pieces(face_adjacency(patch.faces), len(patch.faces))
    if count > 1:
        raise ProxygridError(
            f"faces: expected one piece connected through edges, got {count}; "
            "map each piece on its own"
        )
    if pin is None:
        pins = default_pins(patch)
    else:
        pins = _compact_pins(pin, v, patch)
    return scatter(patch, len(v), lscm_uv(patch, pins))
