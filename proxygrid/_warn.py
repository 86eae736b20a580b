"""Nothing silent (DESIGN.md): the one place a deformation notes what its user must be told.

A note is a message (a `Note`, which is a str) appended to a report's or a frame's ``warnings``
list, with the condition it is about (``Note.key``: the same sentence without the numbers and places
that change from frame to frame). `emit` issues the notes as `proxygrid.ProxygridWarning`s pointing
at the user's call (the first frame of the call stack outside this package), each condition once
per ``seen`` set: `proxygrid.deform` passes a new one per call, a `proxygrid.Scene` its own, so a
condition repeated every frame warns once per scene while every frame's stats list it.

The messages are built here too. Each names the force (``forces[i]``, its index in the forces list;
``forces[i, j]`` for forces that share a region) and the piece (its vertex count and its centroid).
"""

from __future__ import annotations

import os
import sys
import warnings
from typing import Any, Iterable, Sequence

import numpy as np

from ._errors import ProxygridWarning

_PACKAGE = os.path.dirname(os.path.abspath(__file__)) + os.sep


class Note(str):
    """A warning's message, and ``key``: the condition it is about (the message where not given)."""

    key: str

    def __new__(cls, message: str, key: str | None = None) -> Note:
        out = super().__new__(cls, message)
        out.key = str(message) if key is None else key
        return out

    def __reduce__(self) -> tuple:
        return (Note, (str(self), self.key))


def key_of(message: str) -> str:
    """The condition a message is about: its `Note.key`, or the message itself."""
    return getattr(message, "key", message)


def note(notes: list, message: str | None) -> None:
    """Append ``message`` (a `Note`, or a str that is its own condition) to ``notes`` unless it is
    there already; None: nothing to say."""
    if message is not None and message not in notes:
        notes.append(message if isinstance(message, Note) else Note(message))


def emit(notes: Iterable[str], seen: set[str] | None = None) -> None:
    """Warn (`ProxygridWarning`) each note whose condition is not in ``seen`` yet, and add it there."""
    seen = set() if seen is None else seen
    for message in notes:
        key = key_of(message)
        if key not in seen:
            seen.add(key)
            warnings.warn(str(message), ProxygridWarning, stacklevel=_user_level())


def _user_level() -> int:
    """The ``stacklevel`` for a ``warnings.warn`` in this function's caller that names the first
    frame of the call stack outside this package (the user's call)."""
    level, frame = 1, sys._getframe(1)
    while frame.f_back is not None and frame.f_code.co_filename.startswith(_PACKAGE):
        frame, level = frame.f_back, level + 1
    return level


# ------------------------------------------------------------------ messages
def subject(labels: Sequence[int | None]) -> str:
    """``forces[i]`` (or ``forces[i, j]``) for the forces' indices; wake regions (None) are not named."""
    named = [str(i) for i in labels if i is not None]
    return f"forces[{', '.join(named)}]" if named else "the wake of an earlier force"


def _point(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(x) + 0.0:.3g}" for x in p) + ")"


def _piece_words(vertices: np.ndarray, piece: Any) -> tuple[str, str]:
    """("of N vertices", " around (x, y, z)"): the piece's size and the centroid of its vertices
    inside the region (of all of them where none is)."""
    ids = piece.vertices[piece.inside] if piece.inside.any() else piece.vertices
    c = vertices[ids].mean(axis=0)
    extent = float(np.ptp(vertices[piece.vertices], axis=0).max())
    c = np.where(np.abs(c) <= 1e-6 * extent, 0.0, c)  # round-off around zero reads as 0
    return f"of {piece.vertices.size} vertices", f" around {_point(c)}"


def missed(label: int, state: Any) -> Note:
    """A force whose deformation region catches no vertex."""
    what = f"forces[{label}]: its deformation region (center {_point(state.center)}, radius {state.deform_radius:.3g})"
    tail = " catches no vertex of the mesh: nothing moves"
    return Note(what + tail, f"forces[{label}]: its deformation region" + tail)


def left_still(who: str, vertices: np.ndarray, piece: Any, what: str, why: str) -> Note:
    """A piece left unmoved: ``what`` it is ("a closed piece"), ``why`` (after its size and place)."""
    count, at = _piece_words(vertices, piece)
    return Note(f"{who}: {what} {count}{at} {why}", f"{who}: {what} {count} {why}")


def followed(who: str, vertices: np.ndarray, piece: Any, what: str, why: str, onto: Any, gap: float) -> Note:
    """A piece made to follow the solved piece ``onto``, its nearest vertex ``gap`` radii from it."""
    count, at = _piece_words(vertices, piece)
    host, host_at = _piece_words(vertices, onto)
    tail = "made to follow the surface it sits on"
    return Note(f"{who}: {what} {count}{at} {why}: {tail} (the piece {host}{host_at}, {gap:.2g} R away)",
                f"{who}: {what} {count} {why}: {tail}")


def one_map(who: str, vertices: np.ndarray, piece: Any, why: str, reason: str) -> Note:
    """A piece one map cannot hold, for which no atlas of charts could be made either."""
    count, at = _piece_words(vertices, piece)
    tail = "no atlas of overlapping charts could be made, so it is solved on one map and its dent may be off"
    return Note(f"{who}: one map cannot hold the piece {count}{at} ({why}); {tail} ({reason})",
                f"{who}: one map cannot hold the piece {count}; {tail}")


def charted(who: str, vertices: np.ndarray, piece: Any, charts: int, why: str) -> str:
    """What an atlas did: the piece, its chart count and why one map could not hold it."""
    count, at = _piece_words(vertices, piece)
    return f"{who}: the piece {count}{at}: {charts} charts ({why})"


def radii(label: int, state: Any) -> Note | None:
    """A force whose force radius exceeds its deformation radius, or None."""
    if state.force_radius <= state.deform_radius:
        return None
    head = f"forces[{label}]: its force radius"
    tail = ": the load reaches no farther than the deformation radius"
    return Note(f"{head} {state.force_radius:.3g} exceeds its deformation radius {state.deform_radius:.3g}{tail}",
                f"{head} exceeds its deformation radius")


def peak(who: str, vertices: np.ndarray, proxy: Any, q: np.ndarray, radius: float) -> Note | None:
    """A grid whose peak displacement exceeds the deformation radius (an unphysical dent), or None."""
    top = float(np.linalg.norm(q, axis=-1).max()) if q.size else 0.0
    if not top > radius:
        return None
    count, at = _piece_words(vertices, proxy.piece)
    tail = ": an unphysical dent (lower the magnitude or stiffen the material)"
    return Note(f"{who}: the peak displacement {top:.3g} exceeds the deformation radius {radius:.3g} "
                f"({top / radius:.3g} times) on the grid of the piece {count}{at}" + tail,
                f"{who}: the peak displacement exceeds the deformation radius on the piece {count}" + tail)
