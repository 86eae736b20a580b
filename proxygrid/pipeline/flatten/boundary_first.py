"""The boundary-first conformal map (Sawhney and Crane 2017), with lengths kept on the border or,
given the region's spheres, where the surface leaves them (the ghost solve of `_sphere_u`).

Where it does not apply (a patch that is not a disk with one border loop, faces of zero area) or
folds, the least-squares conformal map is used instead, still reported as the boundary-first map.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph
from scipy.sparse.linalg import splu

from ..._errors import ProxygridError
from ..._tolerances import CUT_TOL, RING_REG, TINY
from ...topology import border_halfedges, cycle_order, edge_keys
from .geometry import PatchGeometry, cross_rows, flipped, signed_areas
from .lscm import default_pins, lscm_uv


class Spheres(NamedTuple):
    """The region a patch was gathered for: the union of balls."""

    centers: np.ndarray  # (s, 3)
    radii: np.ndarray  # (s,)


def as_spheres(spheres) -> Spheres:
    """Checked (centers (s, 3), radii (s,)) with s >= 1, finite centers and positive radii.

    Raises
    ------
    ProxygridError
        Naming ``spheres``, what was expected and what came.
    """
    try:
        c, r = spheres
        c = np.asarray(c, dtype=np.float64).reshape(-1, 3)
        r = np.asarray(r, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ProxygridError(
            f"spheres: expected (centers (s, 3), radii (s,)), got {spheres!r}"
        ) from exc
    if len(c) != len(r) or len(r) == 0 or not (np.isfinite(c).all() and (r > 0).all()):
        raise ProxygridError(
            f"spheres: expected s >= 1 finite centers and as many positive radii, got "
            f"{len(c)} centers and radii {r.tolist()}"
        )
    return Spheres(c, r)


def boundary_first_uv(patch: PatchGeometry, center, spheres: Spheres | None, detail: float | None = None) -> np.ndarray:
    """(k, 2) the boundary-first map where it applies and does not fold, else the LSCM (the
    registry's flattener).

    Parameters
    ----------
    patch : PatchGeometry
    center
        For the LSCM fallback at the grid's scale only.
    spheres : Spheres or None
        With them, lengths are kept where the surface leaves the spheres and the map is not
        rescaled; without, lengths are kept on the patch's border and the map is scaled to the 3D
        area.
    detail : float, optional
        The grid's spacing, for the LSCM fallback (`proxygrid.pipeline.flatten.lscm.lscm_uv`).
    """
    uv = bff_uv(patch, spheres)
    if uv is not None:
        if not flipped(signed_areas(uv, patch.faces)).any():
            return uv
    return lscm_uv(patch, default_pins(patch), detail, center)


def _spd_lu(a: sp.spmatrix):
    return splu(
        a.tocsc(), permc_spec="COLAMD", diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )


def _disk_loop(fc: np.ndarray, k: int) -> np.ndarray | None:
    """The border vertices of a disk-like patch in the order of its half-edges, or None."""
    edges = border_halfedges(fc)
    if len(edges) < 3 or np.bincount(edges[:, 0], minlength=k).max() > 1:
        return None
    graph = sp.csr_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(k, k))
    labels = csgraph.connected_components(graph, directed=False)[1]
    if np.unique(labels[edges[:, 0]]).size != 1:
        return None
    n_edges = (3 * len(fc) + len(edges)) // 2
    if k - n_edges + len(fc) != 1:  # a disk: Euler characteristic 1
        return None
    return cycle_order(edges, k)


class _Cotan(NamedTuple):
    lap: sp.csr_matrix  # (k, k) cotan Laplacian
    ea: np.ndarray  # (e,) edge ends, ea < eb
    eb: np.ndarray
    w: np.ndarray  # (e,) cotan weight per edge
    angle_sum: np.ndarray  # (k,) sum of corner angles per vertex


def _cotan(pts: np.ndarray, fc: np.ndarray) -> _Cotan:
    """Corner angles and cotangents (corner j of a face is opposite the edge (j + 1, j + 2))."""
    k = len(pts)
    angles, cots = np.empty((len(fc), 3)), np.empty((len(fc), 3))
    for j in range(3):
        p = pts[fc[:, j]]
        a, b = pts[fc[:, (j + 1) % 3]] - p, pts[fc[:, (j + 2) % 3]] - p
        dot = np.einsum("ij,ij->i", a, b)
        s = np.sqrt(np.einsum("ij,ij->i", (c := cross_rows(a, b)), c))
        angles[:, j], cots[:, j] = np.arctan2(s, dot), dot / s
    ei, ej = fc[:, [1, 2, 0]].ravel(), fc[:, [2, 0, 1]].ravel()
    keys, inv = np.unique(edge_keys(ei, ej, k), return_inverse=True)
    w = np.bincount(inv.ravel(), weights=0.5 * cots.ravel())  # cotan weight per edge
    ea, eb = keys // k, keys % k
    off = sp.csr_matrix((np.concatenate([-w, -w]), (np.concatenate([ea, eb]),
                                                     np.concatenate([eb, ea]))), shape=(k, k))
    lap = (off + sp.diags(-np.asarray(off.sum(axis=1)).ravel())).tocsr()
    angle_sum = np.bincount(fc.ravel(), weights=angles.ravel(), minlength=k)
    return _Cotan(lap, ea, eb, w, angle_sum)


def bff_uv(patch: PatchGeometry, spheres: Spheres | None) -> np.ndarray | None:
    """Boundary-first flattening (Sawhney and Crane 2017) of a disk-like patch, or None.

    The log scale factor u solves the cotan-Laplace equation A u = -Omega (angle defects) inside,
    with u = 0 on the border: on the patch's border, or with `spheres` where the surface leaves
    them (`_sphere_u`). The border is laid out with lengths e^u l and turning angles k + (A u)_B,
    closed with the least change of lengths, and extended harmonically. None for a patch that is
    not a disk with one border loop, or has faces of zero area.
    """
    pts, fc = patch.points, patch.faces
    k = len(pts)
    if patch.degenerate.any():
        return None
    loop = _disk_loop(fc, k)
    if loop is None:
        return None
    on_border = np.zeros(k, dtype=bool)
    on_border[loop] = True
    cot = _cotan(pts, fc)
    lap = cot.lap
    defect = np.where(on_border, np.pi, 2 * np.pi) - cot.angle_sum

    inner = np.flatnonzero(~on_border)
    lap_i = lap[inner]
    a_ii, a_ib = lap_i[:, inner], lap_i[:, loop]
    lu = _spd_lu(a_ii)
    if spheres is None:
        u_b = np.zeros(len(loop))
    else:
        u_b = _sphere_u(pts, lap, cot.ea, cot.eb, cot.w, defect, on_border, spheres)[loop]
    u = np.zeros(k)
    u[loop] = u_b
    u[inner] = lu.solve(-defect[inner] - a_ib @ u_b)
    turn = defect[loop] + (lap @ u)[loop]  # the target border's turning angles, summing to 2 pi
    nxt = np.roll(loop, -1)
    length = np.exp(0.5 * (u_b + u[nxt])) * np.linalg.norm(pts[nxt] - pts[loop], axis=1)
    phi = np.concatenate([[0.0], np.cumsum(turn[1:])])  # direction of border edge loop[j] -> nxt
    t = np.vstack([np.cos(phi), np.sin(phi)])
    # close the polygon with the least change of lengths, sum (l - length)^2 / length
    lam = np.linalg.solve((t * length) @ t.T, t @ length)
    length = length - length * (t.T @ lam)
    uv = np.zeros((k, 2))
    uv[loop] = np.vstack([[0.0, 0.0], np.cumsum((length * t).T, axis=0)[:-1]])
    uv[inner] = lu.solve(-(a_ib @ uv[loop]))
    if not np.isfinite(uv).all():
        return None
    if spheres is None:
        signed = signed_areas(uv, fc).sum()
        if not signed > 0:
            return None
        uv = uv * np.sqrt(patch.area.sum() / signed)
    return uv


def _cut_fractions(p: np.ndarray, q: np.ndarray, spheres: Spheres) -> np.ndarray:
    """Fraction along each edge p -> q (inside to outside) where it leaves the union of the spheres
    (each sphere holding p), kept at least CUT_TOL."""
    c, r = spheres
    e = q - p
    ee = np.einsum("ij,ij->i", e, e)
    frac = np.zeros(len(p))
    for cs, rs in zip(c, r, strict=True):
        f = p - cs
        fe = np.einsum("ij,ij->i", f, e)
        ff = np.einsum("ij,ij->i", f, f) - rs * rs
        root = (-fe + np.sqrt(np.maximum(fe * fe - ee * ff, 0.0))) / ee
        frac = np.maximum(frac, np.where(ff < 0, root, 0.0))
    return np.clip(frac, CUT_TOL, 1.0)


def _sphere_u(pts, lap, ea, eb, w, defect, on_border, spheres: Spheres) -> np.ndarray:
    """Log scale factors (k,) with u = 0 where the surface leaves the spheres.

    On the vertices inside: A u = -Omega, each edge to an outside vertex cut where it leaves the
    spheres (at the fraction t from its inside end) and u = 0 there by a ghost value (a
    Shortley-Weller row: w (u_i - u_j) becomes w u_i / t), and u = 0 on the mesh's own border.
    On the outside vertices (the one ring of faces beyond, up to the patch's border): values that
    give the inside vertices the same fluxes through the cut (so that the Dirichlet problem on
    the whole patch with them on its border has the same solution inside), kept near the linear
    extrapolation of each cut edge.
    """
    k = len(pts)
    c, r = spheres
    d2 = np.einsum("vsk,vsk->vs", (dv := pts[:, None, :] - c[None]), dv)
    inside = (d2 < r**2).any(axis=1)
    cut = inside[ea] != inside[eb]
    i = np.where(inside[ea], ea, eb)[cut]
    j = np.where(inside[ea], eb, ea)[cut]
    wc = w[cut]
    frac = _cut_fractions(pts[i], pts[j], spheres)

    free = np.flatnonzero(inside & ~on_border)
    col = np.full(k, -1, dtype=np.int64)
    col[free] = np.arange(len(free))
    own = col[i] >= 0
    w_pos = np.maximum(wc, 0.0)  # a negative weight would make the ghost row indefinite
    ghost = np.bincount(col[i[own]], weights=(w_pos / frac - wc)[own], minlength=len(free))
    u = np.zeros(k)
    if len(free):
        u[free] = _spd_lu(lap[free][:, free] + sp.diags(ghost)).solve(-defect[free])

    out = np.flatnonzero(~inside)
    if len(out) == 0:
        return u
    # per-edge linear extrapolation through the cut, least squares per outside vertex
    num = np.bincount(j, weights=-frac * (1 - frac) * u[i], minlength=k)[out]
    den = np.bincount(j, weights=frac * frac, minlength=k)[out]
    u_lin = num / np.where(den > 0, den, 1.0)
    # flux match on each free inside vertex i: sum_j w_ij u_j = sum_j (w_ij - w+_ij / t_ij) u_i
    ocol = np.full(k, -1, dtype=np.int64)
    ocol[out] = np.arange(len(out))
    rows, rix = np.unique(col[i[own]], return_inverse=True)
    fit = sp.csr_matrix((wc[own], (rix, ocol[j[own]])), shape=(len(rows), len(out)))
    rhs = np.bincount(rix, weights=((wc - w_pos / frac) * u[i])[own], minlength=len(rows))
    normal = (fit.T @ fit).tocsc()
    reg = RING_REG * max(float(normal.diagonal().mean()), TINY)
    u[out] = _spd_lu(normal + reg * sp.identity(len(out))).solve(fit.T @ rhs + reg * u_lin)
    return u
