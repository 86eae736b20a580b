"""Checks of the solver's public arguments: each failure names the argument, the rule and the value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._errors import SolverError


def grid_shape(shape: Any) -> tuple[int, int]:
    """(M, N) from a shape (M, N) or (M, N, k); both at least 3."""
    try:
        dims = tuple(int(s) for s in shape)
    except (TypeError, ValueError):
        raise SolverError(f"shape={shape!r}: expected (M, N) or (M, N, k) integers") from None
    if len(dims) not in (2, 3):
        raise SolverError(f"shape={shape!r}: expected (M, N) or (M, N, k), got {len(dims)} dims")
    m, n = dims[:2]
    if m < 3 or n < 3:
        raise SolverError(f"shape={shape!r}: the grid needs at least 3 x 3 nodes, got {m} x {n}")
    if len(dims) == 3 and dims[2] < 1:
        raise SolverError(f"shape={shape!r}: k (components) must be >= 1, got {dims[2]}")
    return m, n


def positive(name: str, value: Any) -> float:
    """A finite float > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SolverError(f"{name}={value!r}: must be a real number > 0") from None
    if not math.isfinite(x) or x <= 0:
        raise SolverError(f"{name}={value!r}: must be finite and > 0")
    return x


def active_mask(active: Any, shape: tuple[int, int]) -> np.ndarray:
    """The (M, N) bool mask of unknown nodes; None gives every inner node (the rectangle)."""
    m, n = shape
    if active is None:
        mask = np.zeros((m, n), dtype=bool)
        mask[1:-1, 1:-1] = True
        return mask
    mask = np.asarray(active)
    if mask.shape != (m, n):
        raise SolverError(f"active: expected shape {(m, n)}, got {mask.shape}")
    if mask.dtype != bool:
        if not np.isin(mask, (0, 1)).all():
            raise SolverError("active: expected a bool mask (or 0/1 values)")
        mask = mask.astype(bool)
    if not mask.any():
        raise SolverError("active: the mask has no active node")
    ring = mask[0, :].any() or mask[-1, :].any() or mask[:, 0].any() or mask[:, -1].any()
    if ring:
        raise SolverError("active: nodes on the outer ring of the grid can never be active")
    return mask


def slopes_and_normal(slopes: Any, normal: Any, k: int | None) -> tuple[np.ndarray, np.ndarray | None]:
    """slopes (su0, su1, sv0, sv1) as floats, and the normal as a k-vector (needed if any is nonzero)."""
    try:
        s = np.asarray(slopes, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SolverError(f"slopes={slopes!r}: expected four numbers (su0, su1, sv0, sv1)") from None
    if s.shape != (4,):
        raise SolverError(f"slopes={slopes!r}: expected four numbers (su0, su1, sv0, sv1)")
    if not np.isfinite(s).all():
        raise SolverError(f"slopes={slopes!r}: must be finite")
    if normal is None:
        if np.any(s != 0):
            raise SolverError(f"slopes={tuple(s)}: a nonzero slope needs a normal (got normal=None)")
        return s, None
    try:
        nv = np.asarray(normal, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SolverError(f"normal={normal!r}: expected a vector of numbers") from None
    if k is not None and nv.shape != (k,):
        raise SolverError(f"normal: expected {k} components (one per load component), got {nv.size}")
    if not np.isfinite(nv).all():
        raise SolverError(f"normal={normal!r}: must be finite")
    return s, nv


def field(name: str, value: Any, shape: tuple[int, int], k: int | None) -> np.ndarray:
    """A finite (M, N, k) float array from (M, N) or (M, N, k) input."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SolverError(f"{name}: expected an array of numbers") from None
    m, n = shape
    if a.ndim == 2 and a.shape == (m, n):
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[:2] != (m, n) or (k is not None and a.shape[2] != k):
        want = f"({m}, {n}, {k})" if k is not None else f"({m}, {n}) or ({m}, {n}, k)"
        if k == 1:
            want = f"({m}, {n}) or ({m}, {n}, 1)"
        raise SolverError(f"{name}: expected shape {want}, got {a.shape}")
    if not np.isfinite(a).all():
        bad = int((~np.isfinite(a)).sum())
        raise SolverError(f"{name}: contains {bad} NaN or inf value(s)")
    return a
