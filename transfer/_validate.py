"""Validation of the arrays that enter the transfer package's public functions.

Each helper names the argument, what was expected and what was given, and raises TransferError.
"""

import numpy as np

from ._errors import TransferError


def describe_flagged(bad: np.ndarray, array: np.ndarray) -> str:
    """Say how many rows of `array` are flagged in `bad`, and the first one's index and value."""
    idx = np.flatnonzero(bad)
    row = array[idx[0]]
    coords = ", ".join(f"{float(c):.17g}" for c in np.atleast_1d(row))
    return f"{idx.size} of {bad.size}; the first is index {idx[0]} at ({coords})"


def as_uv(x, name: str, *, finite: bool = True) -> np.ndarray:
    """Return `x` as a C-contiguous (n, 2) float64 array of (u, v) points.

    Parameters
    ----------
    x : array_like (n, 2)
        Points.
    name : str
        The argument's name, for the message.
    finite : bool
        Require every coordinate to be finite.

    Raises
    ------
    TransferError
        If `x` is not numeric, not (n, 2), or (with `finite`) holds NaN or inf.
    """
    try:
        arr = np.ascontiguousarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TransferError(
            f"{name}: expected an (n, 2) array of float (u, v) coordinates, "
            f"got {type(x).__name__} that does not convert to float ({exc})"
        ) from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise TransferError(
            f"{name}: expected an (n, 2) array of float (u, v) coordinates, got shape {arr.shape}"
        )
    if finite and not np.isfinite(arr).all():
        bad = ~np.isfinite(arr).all(axis=1)
        raise TransferError(
            f"{name}: expected finite (u, v) coordinates, got non-finite points: "
            f"{describe_flagged(bad, arr)}"
        )
    return arr


def as_faces(faces, n_vertices: int, *, name: str = "faces") -> np.ndarray:
    """Return `faces` as a C-contiguous (m, 3) int64 array of indices into n_vertices vertices.

    Raises
    ------
    TransferError
        If `faces` is not an integer (m, 3) array or holds an index outside [0, n_vertices).
    """
    arr = np.asarray(faces)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise TransferError(
            f"{name}: expected an (m, 3) array of int vertex indices, got shape {arr.shape}"
        )
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise TransferError(
            f"{name}: expected an (m, 3) array of int vertex indices, got dtype {arr.dtype}"
        )
    arr = np.ascontiguousarray(arr, dtype=np.int64)
    if arr.size and (arr.min() < 0 or arr.max() >= n_vertices):
        bad = ((arr < 0) | (arr >= n_vertices)).any(axis=1)
        raise TransferError(
            f"{name}: expected vertex indices in [0, {n_vertices}), got faces out of range: "
            f"{describe_flagged(bad, arr)}"
        )
    return arr

