"""A moving force's wake: the earlier regions a scene keeps while the surface there still moves.

Elastic means everything that was moved comes back (DESIGN.md): the region of a frame is the union
of the regions of the forces that push and of every earlier one that still holds a vertex displaced
or moving by more than WAKE_TOL of the run's peak, newest first, the fewest that do.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .._tolerances import WAKE_MERGE_TOL, WAKE_SHAPES
from ..model import ForceState
from ..registry import FORCE_KINDS, kinds_with
from .select import shape_of
from .shapes import distance_to_segment, inside_any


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


def wake(previous: Sequence[ForceState], points: np.ndarray, current: Sequence[ForceState],
         *, merge: bool = False) -> list[ForceState]:
    """The previous frame's regions still needed to hold ``points`` (the vertices still displaced
    or moving), as wake spheres (magnitude 0).

    Newest first, a region is kept only if it holds such a point that neither the forces' regions
    of this frame nor the regions kept before it hold, so the wake of a moving force is as small as
    the motion it leaves behind (every vertex still moving stays in the region). With ``merge``,
    past WAKE_SHAPES the oldest are merged into capsules that hold them (`merged`).
    """
    held = inside_any(points, [shape_of(s) for s in current])
    keep = []
    for s in previous:  # the previous frame's forces first, then older wake, newest first
        if held.all():
            break
        inside = inside_any(points, [shape_of(s)])
        needed = inside & ~held
        if needed.any():
            t = _trimmed(s, points[needed])
            keep.append(t._replace(magnitude=0.0))
            held |= inside if t is s else inside_any(points, [shape_of(t)])  # a sphere is not trimmed
    if merge and len(keep) > WAKE_SHAPES:
        keep = keep[: WAKE_SHAPES - 1] + _chains(keep[WAKE_SHAPES - 1 :])
    return keep


def _chains(older: Sequence[ForceState]) -> list[ForceState]:
    """The older wake regions (newest first) merged, oldest first, into as few capsules as hold
    them while each is at most WAKE_MERGE_TOL wider than the widest region it holds (a straight
    path: one; a curved one: one per stretch whose sagitta stays within that)."""
    out: list[ForceState] = []
    run: list[ForceState] = []
    for s in reversed(older):
        trial = run + [s]
        cap = merged(trial)
        if run and cap.deform_radius > (1 + WAKE_MERGE_TOL) * max(x.deform_radius for x in trial):
            out.append(merged(run) if len(run) > 1 else run[0])
            run = [s]
        else:
            run = trial
    out.append(merged(run) if len(run) > 1 else run[0])
    return out[::-1]


def _trimmed(s: ForceState, needed: np.ndarray) -> ForceState:
    """A region along a segment shortened to the part of it the ``needed`` points project onto
    (each keeps its distance to the segment, so it stays inside), so a wake capsule lets go of
    its tail as the motion there dies out; a sphere as it is."""
    a, b = s.segment
    d = b - a
    dd = float(d @ d)
    if dd == 0.0:
        return s
    t = np.clip((needed - a) @ d / dd, 0.0, 1.0)
    return s._replace(center=a + t.min() * d, end=a + t.max() * d)


def merged(states: Sequence[ForceState]) -> ForceState:
    """One wake capsule (magnitude 0) that holds every one of ``states``' regions: along the two
    farthest apart of their segments' ends, its radius the largest of each one's ends' distance
    from it plus that one's radius (distance to a segment is convex along another, so a capsule
    around a segment lies inside it when both its ends' balls do)."""
    ends = np.array([e for s in states for e in s.segment], dtype=float)
    radii = np.repeat([float(s.deform_radius) for s in states], 2)
    gap = np.linalg.norm(ends[:, None] - ends[None, :], axis=2)
    i, j = np.unravel_index(int(np.argmax(gap)), gap.shape)
    a, b = ends[i], ends[j]
    radius = float((distance_to_segment(ends, a, b) + radii).max())
    kind = kinds_with(needs_end=True)[0]
    return states[0]._replace(kind=kind, center=a, end=b, deform_radius=radius, magnitude=0.0)
