"""A moving force's wake: the earlier regions a scene keeps while the surface there still moves.

Elastic means everything that was moved comes back (DESIGN.md): the region of a frame is the union
of the regions of the forces that push and of every earlier one that still holds a vertex displaced
or moving by more than WAKE_TOL of the run's peak, newest first, the fewest that do.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .model import ForceState
from .registry import FORCE_KINDS
from .select import shape_of
from .shapes import inside_any


def sphere_key(s: ForceState) -> tuple:
    end = None if s.end is None else tuple(float(x) for x in s.end)
    return (tuple(float(x) for x in s.center), float(s.deform_radius), end)


def without_contained(spheres: list[ForceState]) -> list[ForceState]:
    """Drop exact repeats, and wake spheres (magnitude 0) lying inside another sphere."""
    seen: dict[tuple, ForceState] = {}
    for s in spheres:
        k = sphere_key(s)
        if k not in seen or (s.on and not seen[k].on):
            seen[k] = s
    unique = list(seen.values())
    capsules = [s for s in unique if FORCE_KINDS[s.kind].needs_end]  # along segments: exact repeats only
    unique = [s for s in unique if not FORCE_KINDS[s.kind].needs_end]
    if len(unique) < 2:
        return unique + capsules
    c = np.array([s.center for s in unique])
    r = np.array([s.deform_radius for s in unique])
    gap = np.linalg.norm(c[:, None] - c[None, :], axis=2) + r[:, None] - r[None, :]  # <= 0: i inside j
    inside = (gap <= 0) & ~np.eye(len(unique), dtype=bool)
    # of two equal spheres keep the first; a force's own sphere is always kept
    keep = []
    for i, s in enumerate(unique):
        owners = np.flatnonzero(inside[i])
        dropped = (not s.on) and any(not (inside[j, i] and j > i) for j in owners)
        if not dropped:
            keep.append(s)
    return keep + capsules


def wake(previous: Sequence[ForceState], points: np.ndarray, current: Sequence[ForceState]) -> list[ForceState]:
    """The previous frame's regions still needed to hold ``points`` (the vertices still displaced
    or moving), as wake spheres (magnitude 0).

    Newest first, a region is kept only if it holds such a point that neither the forces' regions
    of this frame nor the regions kept before it hold, so the wake of a moving force is as small as
    the motion it leaves behind (every vertex still moving stays in the region).
    """
    held = inside_any(points, [shape_of(s) for s in current])
    keep = []
    for s in previous:  # the previous frame's forces first, then older wake, newest first
        if held.all():
            break
        inside = inside_any(points, [shape_of(s)])
        if (inside & ~held).any():
            keep.append(s._replace(magnitude=0.0))
            held |= inside
    return keep
