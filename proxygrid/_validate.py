"""proxygrid's input checks, each naming the parameter, what was expected and what came (as
solver/_validate.py). Public entry points call these; nothing below them re-checks."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._errors import MeshError, ProxygridError, SceneError


def as_vertices(vertices: Any, name: str = "vertices") -> np.ndarray:
    """(n, 3) finite float64 points."""
    try:
        v = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ProxygridError(f"{name}: expected an (n, 3) float array, got {type(vertices).__name__}") from exc
    if v.ndim != 2 or v.shape[1] != 3:
        raise ProxygridError(f"{name}: expected shape (n, 3), got {v.shape}")
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise ProxygridError(
            f"{name}: expected finite coordinates, got NaN or inf in {int(bad.sum())} "
            f"vertices (first: vertex {int(np.flatnonzero(bad)[0])})"
        )
    return v


def as_triangles(faces: Any, n_vertices: int | None, name: str = "faces") -> np.ndarray:
    """(m, 3) int64 triangles with m >= 1, indices in [0, n_vertices), three distinct corners."""
    f = np.asarray(faces)
    if f.size == 0:
        raise ProxygridError(f"{name}: expected at least 1 face, got 0")
    if f.ndim != 2 or f.shape[1] != 3:
        raise ProxygridError(f"{name}: expected shape (m, 3), got {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise ProxygridError(f"{name}: expected integer vertex indices, got dtype {f.dtype}")
    f = f.astype(np.int64, copy=False)
    lo, hi = int(f.min()), int(f.max())
    if lo < 0 or (n_vertices is not None and hi >= n_vertices):
        bound = ">= 0" if n_vertices is None else f"in [0, {n_vertices})"
        raise ProxygridError(f"{name}: expected vertex indices {bound}, got [{lo}, {hi}]")
    rep = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if rep.any():
        k = int(np.flatnonzero(rep)[0])
        raise ProxygridError(
            f"{name}: expected three distinct vertices per face, got {int(rep.sum())} faces "
            f"repeating a vertex (first: face {k} = {f[k].tolist()}); drop them first"
        )
    return f


def as_point(x: Any, name: str) -> np.ndarray:
    """A finite (3,) float vector."""
    try:
        p = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ProxygridError(f"{name}: expected a (3,) float vector, got {x!r}") from exc
    if p.shape != (3,) or not np.isfinite(p).all():
        raise ProxygridError(f"{name}: expected a finite (3,) vector, got {np.asarray(x)!r}")
    return p


def positive_number(name: str, value: Any, error: type[ProxygridError] = SceneError) -> float:
    """A finite number > 0 (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise error(f"{name}={value!r}: expected a number > 0")
    x = float(value)
    if not math.isfinite(x) or x <= 0:
        raise error(f"{name}={value!r}: expected a number > 0")
    return x


def frame_number(name: str, value: Any) -> int:
    """An integer frame number (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise SceneError(f"{name}={value!r}: expected an integer frame number")
    return int(value)


def choice(name: str, value: Any, choices: tuple[str, ...], error: type[ProxygridError] = ProxygridError) -> str:
    """One of ``choices``: "name=value: expected one of (...)"."""
    if not isinstance(value, str) or value not in choices:
        raise error(f"{name}={value!r}: expected one of {choices}")
    return value


def resolution_or_spacing(resolution: Any, spacing: Any) -> None:
    """resolution an integer >= 5 (nodes per side) unless spacing, a number > 0, is given."""
    if spacing is None:
        if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 5:
            raise ProxygridError(f"resolution={resolution!r}: expected an integer >= 5 (nodes per side)")
        return
    try:
        sp_value = float(spacing)
    except (TypeError, ValueError):
        raise ProxygridError(f"spacing={spacing!r}: expected a number > 0") from None
    if not math.isfinite(sp_value) or sp_value <= 0:
        raise ProxygridError(f"spacing={spacing!r}: expected a number > 0")


def direction_vector(value: Any, name: str) -> np.ndarray | None:
    """None, or a finite nonzero 3-vector."""
    if value is None:
        return None
    try:
        axis = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ProxygridError(f"{name}={value!r}: expected a 3-vector") from None
    if axis.shape != (3,) or not np.isfinite(axis).all() or not np.any(axis):
        raise ProxygridError(f"{name}={value!r}: expected a finite, nonzero 3-vector")
    return axis


def first_unfit_force(kinds, region: str) -> int | None:
    """The index of the first force whose kind the region cannot take (a force along a segment on
    the thesis's square), or None: the one place of that rule; callers word it for their option."""
    from .registry import FORCE_KINDS, REGIONS

    if REGIONS[region].segments:
        return None
    for i, kind in enumerate(kinds):
        if FORCE_KINDS[kind].needs_end:
            return i
    return None


def frame_range(first: int, last: int, name: str = "frames") -> tuple[int, int]:
    """(first, last), both included: last not before first, and first >= 0 (frame numbers name the
    output files); else "name: problem"."""
    if last < first:
        raise ProxygridError(f"{name}: the last frame {last} comes before the first {first}")
    if first < 0:
        raise ProxygridError(f"{name}: frame numbers name the output files and must be >= 0, got {first}")
    return first, last


# --------------------------------------------------------------------------- mesh arrays (mesh I/O)


def mesh_array(label: str, what: str, values: Any, k: int, n: int | None = None,
               item: str | None = None, copy: bool = True) -> np.ndarray:
    """`values` as a C-contiguous (n, k) float64 copy, all finite; a MeshError naming `label` if not.

    With `n` None any number of rows but at least one; `item` names a row in the message
    ("vertex 3 is not finite"), else "<what> row 3". ``copy=False``: `values` is the caller's to
    give away (a reader's fresh array) and is used as it is where it already fits.
    """
    rows = "n" if n is None else str(n)
    try:
        arr = np.array(values, dtype=np.float64, order="C", copy=True if copy or _borrowed(values) else None)
    except (TypeError, ValueError):
        raise MeshError(
            f"{label}: {what} must be a ({rows}, {k}) array of numbers, got {type(values).__name__}"
        ) from None
    if arr.ndim != 2 or arr.shape[1] != k or (n is not None and len(arr) != n):
        raise MeshError(f"{label}: {what} must have shape ({rows}, {k}), got {arr.shape}")
    if n is None and len(arr) == 0:
        raise MeshError(f"{label}: the mesh has no vertices")
    rows_bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if len(rows_bad):
        first = arr[rows_bad[0]]
        raise MeshError(
            f"{label}: {item or what + ' row'} {rows_bad[0]} is not finite ({', '.join(map(str, first))});"
            f" {len(rows_bad)} of {len(arr)} have NaN or inf"
        )
    return arr


def _borrowed(values: Any) -> bool:
    """Not an array that owns its memory (a view keeps its base, a file's bytes, alive)."""
    return not isinstance(values, np.ndarray) or values.base is not None


def mesh_faces(label: str, values: Any, n: int, owner: str = "the mesh", copy: bool = True) -> np.ndarray:
    """`values` as (m, 3) int64 triangles into `n` vertices, m >= 1; (m, k) polygons are fanned
    (0, i, i + 1). A MeshError naming `label` and the first face out of range if not."""
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError):
        arr = np.asarray(None)
    if arr.dtype == object or not (arr.size == 0 or np.issubdtype(arr.dtype, np.integer)):
        raise MeshError(
            f"{label}: faces must be an (m, 3) array of integer vertex indices, got "
            f"{type(values).__name__} of {arr.dtype}"
        )
    if arr.size == 0:
        raise MeshError(f"{label}: the mesh has no faces")
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise MeshError(f"{label}: faces must have shape (m, 3), got {arr.shape}")
    arr = arr.astype(np.int64, copy=copy or _borrowed(values))
    bad = (arr < 0) | (arr >= n)
    if bad.any():
        face, corner = np.argwhere(bad)[0]
        raise MeshError(
            f"{label}: face {face} refers to vertex {arr[face, corner]}, but {owner} has {n} "
            f"vertices ({int(bad.any(axis=1).sum())} of {len(arr)} faces are out of range)"
        )
    if arr.shape[1] > 3:
        k = arr.shape[1]
        arr = np.stack(
            [np.column_stack([arr[:, 0], arr[:, i], arr[:, i + 1]]) for i in range(1, k - 1)],
            axis=1,
        ).reshape(-1, 3)
    return np.ascontiguousarray(arr)
