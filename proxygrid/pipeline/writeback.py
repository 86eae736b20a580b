"""Stage 6, transfer: grid displacements back to the mesh's vertices, d = W Q (DESIGN.md step 6),
and a mesh field onto a new grid's nodes (a moving force's state carried over).

Each grid cell is split in two triangles; a vertex inside the region takes the barycentric mix of
its triangle's three node values (package ``transfer``); vertices outside do not move.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

import transfer

from .grid import ProxyGrid


def vertex_map(proxy: ProxyGrid) -> sp.csr_matrix:
    """The grid's W (moved vertices x nodes), made on first use and kept on the grid."""
    if proxy.W is None:
        local = np.searchsorted(proxy.piece.vertices, proxy.moved)
        proxy.W = transfer.barycentric_matrix(proxy.uv[local], proxy.grid)
    return proxy.W


def add_displacement(field: np.ndarray, proxy: ProxyGrid, q: np.ndarray, rows: np.ndarray | None = None) -> None:
    """Add the grid's node values q (M, N, 3) to the welded field (w, 3) at the vertices it moves,
    or to a field over some of the welded vertices at ``rows``, where those vertices are."""
    field[proxy.moved if rows is None else rows] += vertex_map(proxy) @ q.reshape(-1, 3)


def onto_nodes(proxy: ProxyGrid, *fields: np.ndarray) -> list[np.ndarray]:
    """Welded fields (w, 3) sampled at the grid's active nodes through the piece's own triangles:
    (M, N, 3) each, zero on fixed nodes."""
    m, n = proxy.shape
    act = proxy.active.ravel()
    loc = proxy.node_location
    if loc is None:
        loc = transfer.locate_nodes(proxy.grid, proxy.lift_uv, proxy.lift_faces)
    at = transfer.Location(loc.face[act], loc.bary[act], loc.inside[act])
    sample = transfer.location_matrix(at, proxy.lift_faces, len(proxy.lift_uv))
    if proxy.lift_values is not None:
        sample = sample @ proxy.lift_values
    ids = proxy.piece.vertices
    out = []
    for f in fields:
        q = np.zeros((m * n, 3))
        q[act] = sample @ f[ids]
        out.append(q.reshape(m, n, 3))
    return out
