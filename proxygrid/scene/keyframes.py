"""Values that may be constants or keyframes ``{frame: value}``, linear between keys, held outside."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._errors import SceneError


@dataclass(frozen=True, eq=False)
class Track:
    """A scalar or vector value over frames.

    Attributes
    ----------
    frames : (K,) float
        Key frames in increasing order (one key for a constant).
    values : (K,) or (K, 3) float
        The value at each key.
    """

    frames: np.ndarray
    values: np.ndarray

    def at(self, frame: float) -> float | np.ndarray:
        """The value at ``frame``: linear between keys, the end values held outside them."""
        f, v = self.frames, self.values
        if f.size == 1 or frame <= f[0]:
            out = v[0]
        elif frame >= f[-1]:
            out = v[-1]
        else:
            k = int(np.searchsorted(f, frame, side="right")) - 1
            t = (frame - f[k]) / (f[k + 1] - f[k])
            out = (1.0 - t) * v[k] + t * v[k + 1]
        return float(out) if v.ndim == 1 else np.array(out, dtype=float)

    def at_frames(self, frames: np.ndarray) -> np.ndarray:
        """The values at many frames at once, ``(len(frames),)`` or ``(len(frames), 3)``: each exactly
        ``at(frame)`` (the same arithmetic), for a scene's substep times."""
        x = np.asarray(frames, dtype=float)
        f, v = self.frames, self.values
        if f.size == 1:
            return np.repeat(v[:1], x.size, axis=0)
        k = np.clip(np.searchsorted(f, x, side="right") - 1, 0, f.size - 2)
        t = np.clip((x - f[k]) / (f[k + 1] - f[k]), 0.0, 1.0)
        if v.ndim > 1:
            t = t[:, None]
        return (1.0 - t) * v[k] + t * v[k + 1]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Track):
            return NotImplemented
        return np.array_equal(self.frames, other.frames) and np.array_equal(self.values, other.values)

    def __hash__(self) -> int:
        return hash((self.frames.tobytes(), self.values.tobytes()))


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SceneError(f"{name}: expected a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise SceneError(f"{name}: must be finite, got {value!r}")
    return x


def _vector(name: str, value: Any) -> np.ndarray:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise SceneError(f"{name}: expected a 3-vector [x, y, z], got {value!r}")
    if len(value) != 3:
        raise SceneError(f"{name}: expected a 3-vector [x, y, z], got {len(value)} values: {value!r}")
    return np.array([_number(f"{name}[{i}]", x) for i, x in enumerate(value)])


def _frame_key(name: str, key: Any) -> float:
    if isinstance(key, str):
        try:
            key = float(key)
        except ValueError:
            raise SceneError(f"{name}: keyframe {key!r} is not a frame number") from None
    return _number(f"{name}: keyframe", key)


def track(name: str, value: Any, *, vector: bool = False) -> Track:
    """A Track from a constant or a ``{frame: value}`` mapping; SceneError names ``name`` if bad."""
    if isinstance(value, Track):
        return value
    convert = _vector if vector else _number
    if isinstance(value, dict):
        if not value:
            raise SceneError(f"{name}: keyframes are empty")
        frames = [_frame_key(name, k) for k in value]
        if any(b <= a for a, b in zip(frames, frames[1:], strict=False)):
            raise SceneError(f"{name}: keyframes must be in increasing frame order, got {frames}")
        values = [convert(f"{name} at frame {f:g}", v) for f, v in zip(frames, value.values(), strict=True)]
        return Track(np.array(frames), np.array(values))
    return Track(np.array([0.0]), np.array([convert(name, value)]))
