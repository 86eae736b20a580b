"""The regular (u, v) grid: where its nodes are and which points it covers."""

import operator
from dataclasses import dataclass

import numpy as np

from ._errors import TransferError
from ._tolerances import GRID_RTOL
from ._validate import as_uv


@dataclass(frozen=True, eq=False)
class Grid:
    """An M x N regular grid of nodes in the (u, v) plane with equal spacing h.

    Node (i, j) sits at (origin[0] + i*h, origin[1] + j*h); its flat index is i*N + j.

    Parameters
    ----------
    origin : (2,) float
        The (u, v) of node (0, 0). Stored as a read-only float64 array.
    h : float
        Node spacing along u and v, > 0.
    shape : (2,) int
        (M, N), the number of nodes along u and along v, each >= 2.

    Raises
    ------
    TransferError
        If origin is not two finite numbers, h is not a finite number > 0, or shape is not two
        integers >= 2.

    Notes
    -----
    Two grids are equal (and hash alike) when origin, h and shape are equal.
    """

    origin: np.ndarray
    h: float
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        try:
            origin = np.array(self.origin, dtype=np.float64)
        except (TypeError, ValueError):
            raise TransferError(
                f"origin: expected two finite numbers (u, v), got {self.origin!r}"
            ) from None
        if origin.shape != (2,) or not np.isfinite(origin).all():
            raise TransferError(
                f"origin: expected two finite numbers (u, v), got {self.origin!r}"
            )
        origin.flags.writeable = False
        try:
            h = float(self.h)
        except (TypeError, ValueError):
            raise TransferError(f"h: expected a finite number > 0, got {self.h!r}") from None
        if not (np.isfinite(h) and h > 0.0):
            raise TransferError(f"h: expected a finite number > 0, got {self.h!r}")
        try:
            shape = tuple(operator.index(s) for s in self.shape)
        except TypeError:
            raise TransferError(
                f"shape: expected two integers (M, N) >= 2, got {self.shape!r}"
            ) from None
        if len(shape) != 2 or min(shape) < 2:
            raise TransferError(f"shape: expected two integers (M, N) >= 2, got {self.shape!r}")
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "shape", shape)

    def _key(self) -> tuple:
        return (tuple(self.origin.tolist()), self.h, self.shape)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Grid):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def size(self) -> int:
        """M*N, the number of nodes (the number of columns of a barycentric matrix)."""
        return self.shape[0] * self.shape[1]

    @property
    def far_corner(self) -> np.ndarray:
        """(2,) float: the (u, v) of node (M-1, N-1)."""
        return self.origin + self.h * (np.asarray(self.shape, dtype=np.float64) - 1.0)

    @property
    def scale(self) -> float:
        """The grid's length scale: the larger of its extent and its largest corner coordinate."""
        extent = self.h * (max(self.shape) - 1)
        corner = max(float(np.abs(self.origin).max()), float(np.abs(self.far_corner).max()))
        return max(extent, corner)

    @property
    def tol(self) -> float:
        """The absolute distance outside the rectangle still counted as inside.

        GRID_RTOL times `scale`, so it covers round-off in points computed from node coordinates.
        """
        return GRID_RTOL * self.scale

    def node_uv(self) -> np.ndarray:
        """Return the (u, v) coordinates of every node.

        Returns
        -------
        (M, N, 2) float
            uv[i, j] = (origin[0] + i*h, origin[1] + j*h).
        """
        m, n = self.shape
        u = self.origin[0] + self.h * np.arange(m, dtype=np.float64)
        v = self.origin[1] + self.h * np.arange(n, dtype=np.float64)
        uu, vv = np.meshgrid(u, v, indexing="ij")
        return np.stack([uu, vv], axis=-1)

    def contains(self, points, *, tol: float | None = None) -> np.ndarray:
        """Tell which points lie in the grid's closed rectangle.

        Parameters
        ----------
        points : (n, 2) float
            (u, v) points. Non-finite points are not contained.
        tol : float, optional
            Absolute distance outside the rectangle still counted as inside; default `Grid.tol`.

        Returns
        -------
        (n,) bool

        Raises
        ------
        TransferError
            If points is not (n, 2) or tol is not a finite number >= 0.
        """
        pts = as_uv(points, "points", finite=False)
        tol = self._tol_or_default(tol)
        lo = self.origin - tol
        hi = self.far_corner + tol
        with np.errstate(invalid="ignore"):
            return ((pts >= lo) & (pts <= hi)).all(axis=1)

    def _tol_or_default(self, tol: float | None) -> float:
        if tol is None:
            return self.tol
        try:
            value = float(tol)
        except (TypeError, ValueError):
            raise TransferError(f"tol: expected a finite number >= 0, got {tol!r}") from None
        if not (np.isfinite(value) and value >= 0.0):
            raise TransferError(f"tol: expected a finite number >= 0, got {tol!r}")
        return value
