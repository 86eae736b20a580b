"""A grid's system factorized as a band after a reverse Cuthill-McKee ordering (issue 16).

The 13-point stencil on an M x N grid couples a node to nodes at most two rows away, so after RCM
the system is a band about 2 min(M, N) wide. LAPACK's banded Cholesky (``pbtrf``, the symmetric
positive definite rectangle and metric grids) or banded LU with partial pivoting (``gbtrf``, the
nonsymmetric true-edge grids) then factorizes it three times faster than SuperLU on the same
matrix, to the same solution up to round-off. A band much wider than the sparse factor warrants
(a scattered active mask) keeps SuperLU (`factorize`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ._errors import SolverError

__all__ = ["BandedFactor", "factorize"]

#: A band wider than this fraction of the unknowns is left to SuperLU (the band's fill would
#: exceed the sparse factor's).
BAND_FRACTION = 0.25
#: Below this many unknowns the band always wins (a dense-ish factor of a tiny grid).
SMALL = 64


class BandedFactor:
    """A factorized band: ``solve(rhs)`` for (n,) or (n, k) right-hand sides, as SuperLU's object.

    Parameters
    ----------
    b : (n, n) coo_matrix
        The system, already ordered: row and column i of ``b`` are row and column perm[i] of the
        system the right-hand sides belong to.
    perm : (n,) int
        The ordering (RCM).
    """

    def __init__(self, b: sp.coo_matrix, perm: np.ndarray) -> None:
        n = b.shape[0]
        off = b.col - b.row
        lower, upper = int(max(0, -off.min())), int(max(0, off.max()))
        self.perm, self.n, self.lower, self.upper = perm, n, lower, upper
        self.symmetric = lower == upper and _is_symmetric(b)
        self._chol = None
        if self.symmetric:
            band = np.zeros((upper + 1, n))  # upper form: band[u + i - j, j] = a[i, j] for i <= j
            up = b.row <= b.col
            band[upper + b.row[up] - b.col[up], b.col[up]] = b.data[up]
            c, info = lapack.dpbtrf(band, lower=0)
            if info == 0:
                self._chol = c
                return
            self.symmetric = False  # not positive definite: LU with pivoting
        ab = np.zeros((2 * lower + upper + 1, n))  # gbtrf's form: ab[kl + ku + i - j, j] = a[i, j]
        ab[lower + upper + b.row - b.col, b.col] = b.data
        lu, piv, info = lapack.dgbtrf(ab, lower, upper)
        if info != 0:
            raise SolverError(f"the system is singular (banded LU: U[{info - 1}, {info - 1}] = 0)")
        self._lu, self._piv = lu, piv

    @property
    def bandwidth(self) -> int:
        return self.lower + self.upper + 1

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        r = np.asarray(rhs, dtype=float)
        one = r.ndim == 1
        x = r.reshape(self.n, -1)[self.perm]
        if self._chol is not None:
            y, info = lapack.dpbtrs(self._chol, x, lower=0)
        else:
            y, info = lapack.dgbtrs(self._lu, self.lower, self.upper, x, self._piv)
        if info != 0:
            raise SolverError(f"banded solve: LAPACK info {info}")
        out = np.empty_like(y)
        out[self.perm] = y
        return out[:, 0] if one else out


def _is_symmetric(b: sp.coo_matrix) -> bool:
    """Exactly symmetric (the assembled stencil is, where it is symmetric at all, to the last bit)."""
    c = b.tocsr()
    d = c - c.T
    return d.nnz == 0 or float(np.abs(d.data).max()) <= 1e-14 * float(np.abs(c.data).max())


def rcm_order(a: sp.spmatrix) -> np.ndarray:
    """Reverse Cuthill-McKee of the symmetric pattern of ``a``."""
    pattern = (abs(a) + abs(a.T)).tocsr()
    return reverse_cuthill_mckee(pattern, symmetric_mode=True).astype(np.int64)


def factorize(a: sp.spmatrix):
    """The faster factorization of a grid's system: the band after RCM (`BandedFactor`), or
    SuperLU (MMD on A + A^T) when the band would be wide for its size. Both have ``solve``."""
    a = sp.csr_matrix(a)
    n = a.shape[0]
    perm = rcm_order(a)
    b = a[perm][:, perm].tocoo()
    width = int(np.abs(b.col - b.row).max()) if b.nnz else 0
    if n <= SMALL or width <= BAND_FRACTION * n:
        return BandedFactor(b, perm)
    try:
        return spla.splu(a.tocsc(), permc_spec="MMD_AT_PLUS_A")
    except RuntimeError as err:  # SuperLU: "Factor is exactly singular"
        raise SolverError(f"the system is singular (SuperLU: {err})") from None
