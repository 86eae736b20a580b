"""The camera of a rendered sequence: one for the whole sequence, framed on every frame's bounds.

Plain numpy and scipy (no pyvista): a camera is (position, focal point, up), three 3-tuples of floats.

- The model stands upright: its up axis is the one given (``up="z"``, ``"-y"``, ...) or, by default,
  `model_up`: +y, the de-facto convention of OBJ and PLY files (neither format records one), unless
  the bounding box is clearly taller along z (then +z, the convention of CAD and z-up tools).
- "auto" looks at it in a three-quarter view from the side the forces push on, from a little above;
  the named views (`VIEWS`, written for +y up) are turned with the up axis.
- `frame` places the camera so the points to show fill the picture: their projection is centred,
  not their bounding box's centre, so an off-centre model is not pushed to one side.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .._tolerances import FRAME_SCALE_FLOOR
from ..registry import FORCE_KINDS
from .options import UP_AXES, VIEWS

__all__ = ["AUTO_ELEVATION", "AUTO_TURN", "FRAME_MARGIN", "FRAME_WIDTH", "UP_Z_RATIO", "auto_view",
           "camera_position", "first_on", "force_offset", "force_targets", "frame", "model_up", "occluded",
           "push_directions", "up_rotation", "view_candidates"]

#: The auto camera: turned this far (degrees) around the up axis from the side the forces push on (a
#: three-quarter view), and raised between these elevations (degrees above the horizon).
AUTO_TURN = 35.0
AUTO_ELEVATION = (20.0, 45.0)
#: With no force, or a force along the up axis, the auto camera looks from this elevation.
AUTO_DEFAULT_ELEVATION = 25.0
#: A force is "along the up axis" when its horizontal part is below this fraction of its length.
VERTICAL_PUSH = 0.3
#: A force along the up axis is off the model's center (and seen from its side) when its horizontal
#: offset is above this fraction of the model's bounding-box diagonal.
OFF_CENTER = 0.05
#: The part of the image's width the mesh is framed in when the scalar bar takes the right side.
FRAME_WIDTH = 0.78
#: Margin around the framed points, a fraction of the picture on each side.
FRAME_MARGIN = 0.05
#: The camera stands at least this fraction of the bounds' diagonal beyond the nearest point.
NEAR_MARGIN = 0.05
#: VTK's default vertical view angle, degrees.
VIEW_ANGLE = 30.0
#: The highest elevation (degrees) the auto camera tries when the forces are hidden from the others.
CANDIDATE_TOP = 70.0
#: Triangles per chunk of the occlusion test.
OCCLUSION_CHUNK = 200_000
#: A ray from a force's center starts this fraction of the model's diagonal off the surface.
RAY_START = 1e-3
#: `model_up` takes +z only when the bounding box is this many times taller along z than along y.
UP_Z_RATIO = 1.5
#: A model is flat (and lies flat: its thin axis up) when its bounding box's smallest side is below
#: this fraction of its largest.
FLAT_RATIO = 0.15
#: Bisection steps of `frame` (each halves an interval: 36 leave a part in 1e11).
FRAME_STEPS = 36


def model_up(vertices: np.ndarray, up: str | None = None) -> np.ndarray:
    """The model's up axis, a unit world axis: ``up`` ("x", "-z", ...), or by default the thin axis
    of a flat model (its bounding box thinner than FLAT_RATIO of its largest side there: a sheet
    lies flat), else +y unless the box's z extent exceeds its y extent UP_Z_RATIO times (then +z)."""
    if up is not None:
        sign = -1.0 if up.startswith("-") else 1.0
        return sign * np.eye(3)[UP_AXES.index(up.lstrip("+-"))]
    extent = np.ptp(np.asarray(vertices, dtype=float), axis=0) if len(vertices) else np.ones(3)
    if extent.min() < FLAT_RATIO * extent.max():
        return np.eye(3)[int(np.argmin(extent))]
    return np.eye(3)[2] if extent[2] > UP_Z_RATIO * extent[1] else np.eye(3)[1]


def up_rotation(up: np.ndarray) -> np.ndarray:
    """The rotation taking +y to ``up`` (a unit world axis) and keeping a right-handed frame: the
    named views, written for +y up, turned for the model's up."""
    up = np.asarray(up, dtype=float)
    if up[1] > 0.5:
        return np.eye(3)
    if up[1] < -0.5:
        return np.diag([1.0, -1.0, -1.0])
    # a quarter turn about the axis y x up
    axis = np.cross([0.0, 1.0, 0.0], up)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + k + k @ k


def auto_view(directions: Sequence[np.ndarray], up: np.ndarray,
              offset: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The direction from the focal point to the camera, and the picture's up (``up``), of "auto".

    The camera stands on the side the forces push on (against their mean direction), turned
    AUTO_TURN degrees around the up axis for a three-quarter view, and raised by the forces' own
    elevation held within AUTO_ELEVATION. For forces along the up axis it stands on the side where
    they are (``offset``: from the model's center to the forces' mean center, in bounding-box
    diagonals), looking down at
    AUTO_ELEVATION's top for a push from above; with no force, from the "iso" side at
    AUTO_DEFAULT_ELEVATION.
    """
    up = np.asarray(up, dtype=float)
    d = np.sum(directions, axis=0) if len(directions) else np.zeros(3)
    toward = -d / np.linalg.norm(d) if np.linalg.norm(d) > 0 else np.zeros(3)
    horizontal = toward - (toward @ up) * up
    aside = np.zeros(3) if offset is None else np.asarray(offset, dtype=float) - (np.asarray(offset) @ up) * up
    side = None
    if np.linalg.norm(horizontal) > VERTICAL_PUSH:
        side = horizontal
    elif np.linalg.norm(aside) > OFF_CENTER and np.linalg.norm(toward) > 0:
        side = aside  # a push along the up axis: from the side the force is on
    if side is not None:
        base = side / np.linalg.norm(side)
        turn = math.radians(AUTO_TURN)
        base = math.cos(turn) * base + math.sin(turn) * np.cross(up, base)
        low, high = AUTO_ELEVATION
        rise = math.degrees(math.asin(float(np.clip(toward @ up, -1, 1))))
        elevation = math.radians(min(max(rise, low), high))
    else:
        iso = up_rotation(up) @ np.array([1.0, 0.0, 1.0])
        base = iso / np.linalg.norm(iso)
        # pushed down from above: look from higher up
        elevation = math.radians(AUTO_ELEVATION[1] if toward @ up > 0.5 else AUTO_DEFAULT_ELEVATION)
    view = math.cos(elevation) * base + math.sin(elevation) * up
    return view / np.linalg.norm(view), up


def view_candidates(directions: Sequence[np.ndarray], up: np.ndarray,
                    offset: np.ndarray | None = None) -> list[np.ndarray]:
    """Directions toward the camera for "auto", in order of preference: `auto_view`'s, the same from
    higher up, then turned around the up axis (both ways, farther and farther) at its elevation and
    higher."""
    up = np.asarray(up, dtype=float)
    first, _ = auto_view(directions, up, offset)
    rise = math.asin(float(np.clip(first @ up, -1, 1)))
    flat = first - (first @ up) * up
    flat /= np.linalg.norm(flat)
    across = np.cross(up, flat)
    out = []
    for turn in (0, 45, -45, 90, -90, 135, -135, 180):
        t = math.radians(turn)
        base = math.cos(t) * flat + math.sin(t) * across
        for elevation in dict.fromkeys((rise, math.radians(AUTO_ELEVATION[1]), math.radians(CANDIDATE_TOP))):
            out.append(math.cos(elevation) * base + math.sin(elevation) * up)
    return out


def occluded(origins: np.ndarray, direction: np.ndarray, triangles: np.ndarray, start: float) -> np.ndarray:
    """(k,) bool: whether the ray from each origin along ``direction`` meets a triangle (m, 3, 3)
    farther than ``start`` (Moller-Trumbore, vectorized over the triangles in chunks)."""
    d = np.asarray(direction, dtype=float)
    hit = np.zeros(len(origins), dtype=bool)
    for lo in range(0, len(triangles), OCCLUSION_CHUNK):
        tri = triangles[lo:lo + OCCLUSION_CHUNK]
        v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        p = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-300
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        for k, o in enumerate(origins):
            if hit[k]:
                continue
            sv = o - v0
            u = np.einsum("ij,ij->i", sv, p) * inv
            q = np.cross(sv, e1)
            v = (q @ d) * inv
            t = np.einsum("ij,ij->i", e2, q) * inv
            hit[k] = bool(np.any(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > start)))
    return hit


def _seeing(candidates: list[np.ndarray], targets: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """The first candidate direction from which no target is hidden, else the one hiding fewest."""
    lo, hi = triangles.reshape(-1, 3).min(axis=0), triangles.reshape(-1, 3).max(axis=0)
    start = RAY_START * float(np.linalg.norm(hi - lo))
    best, fewest = candidates[0], len(targets) + 1
    for c in candidates:
        hidden = int(occluded(targets, c, triangles, start).sum())
        if hidden == 0:
            return c
        if hidden < fewest:
            best, fewest = c, hidden
    return best


def _extreme_points(points: np.ndarray) -> np.ndarray:
    """The vertices of the points' convex hull (a projection's extremes are among them), or all."""
    from scipy.spatial import ConvexHull, QhullError

    if len(points) < 16:
        return points
    try:
        return points[ConvexHull(points).vertices]
    except (QhullError, ValueError):  # flat or degenerate: every point
        return points


def _centre(x: np.ndarray, depth: np.ndarray) -> tuple[float, float]:
    """(offset, half extent): the lateral offset o that centres the tangents (x - o) / depth, and
    their largest absolute value once centred (bisection: their max + min falls as o grows)."""
    lo, hi = float(x.min()), float(x.max())
    for _ in range(FRAME_STEPS):
        mid = (lo + hi) / 2
        t = (x - mid) / depth
        if t.max() + t.min() > 0:
            lo = mid
        else:
            hi = mid
    o = (lo + hi) / 2
    return o, float(np.max(np.abs((x - o) / depth)))


def frame(points: np.ndarray, direction: np.ndarray, up: np.ndarray, size: tuple[int, int],
          width: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(focal point, camera position) looking along -``direction`` at which ``points`` fill the
    picture: centred in it, within ``width`` of its width and FRAME_MARGIN of it on each side.

    Parameters
    ----------
    points : (k, 3) float
    direction : (3,) float
        Unit, from the focal point toward the camera.
    up : (3,) float
        Unit, across ``direction``.
    size : (width, height)
        The picture, pixels.
    width : float
        The fraction of the picture's width the points may use (the rest holds a scalar bar).
    """
    pts = _extreme_points(np.asarray(points, dtype=float))
    right = np.cross(up, direction)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c0 = (lo + hi) / 2
    rel = pts - c0
    x, y, z = rel @ right, rel @ up, rel @ direction
    scale = max(float(np.linalg.norm(hi - lo)), FRAME_SCALE_FLOOR)
    tan_v = math.tan(math.radians(VIEW_ANGLE) / 2) * (1 - 2 * FRAME_MARGIN)
    tan_h = math.tan(math.radians(VIEW_ANGLE) / 2) * size[0] / size[1] * (width - 2 * FRAME_MARGIN)
    near = float(z.max()) + NEAR_MARGIN * scale
    lo_d, hi_d = near, near + 4 * scale / min(tan_h, tan_v) + scale
    for _ in range(FRAME_STEPS):
        mid = (lo_d + hi_d) / 2
        ex, ey = _centre(x, mid - z)[1], _centre(y, mid - z)[1]
        if ex <= tan_h and ey <= tan_v:
            hi_d = mid
        else:
            lo_d = mid
    distance = hi_d
    ox, oy = _centre(x, distance - z)[0], _centre(y, distance - z)[0]
    focal = c0 + ox * right + oy * up
    return focal, focal + distance * direction


def camera_position(points: np.ndarray, camera: Any, size: tuple[int, int], *,
                    directions: Sequence[np.ndarray] = (), up: np.ndarray | None = None,
                    width: float = FRAME_WIDTH, offset: np.ndarray | None = None,
                    targets: np.ndarray | None = None, triangles: np.ndarray | None = None) -> list[tuple[float, ...]]:
    """(position, focal point, up) for a named view framed on ``points``, or the camera as given.

    Parameters
    ----------
    points : (k, 3) float
        What must be in the picture.
    camera : str or (position, focal point, up)
        "auto", a name in `VIEWS`, or an explicit camera (returned as floats).
    size : (width, height)
        The picture, pixels.
    directions : sequence of (3,) float
        The forces' push directions, for "auto".
    up : (3,) float, optional
        The model's up axis (default +y).
    width : float
        The fraction of the picture's width the points are framed in (FRAME_WIDTH beside a scalar bar).
    offset : (3,) float, optional
        From the model's center to the forces' mean center in its diagonals (`force_offset`), for "auto".
    targets : (k, 3) float, optional
        Points "auto" must see (the forces' centers): the first of `view_candidates` from which
        none is hidden by ``triangles`` (m, 3, 3), else the one that hides fewest.
    """
    if not isinstance(camera, str):
        return [tuple(float(c) for c in x) for x in camera]
    up = np.array([0.0, 1.0, 0.0]) if up is None else np.asarray(up, dtype=float)
    if camera == "auto":
        direction, screen_up = auto_view(directions, up, offset)
        if targets is not None and triangles is not None and len(targets):
            direction = _seeing(view_candidates(directions, up, offset), np.asarray(targets, dtype=float),
                                triangles)
    else:
        turn = up_rotation(up)
        direction, screen_up = (turn @ np.asarray(x, dtype=float) for x in VIEWS[camera])
        direction = direction / np.linalg.norm(direction)
    screen_up = screen_up - (screen_up @ direction) * direction
    screen_up /= np.linalg.norm(screen_up)
    focal, position = frame(points, direction, screen_up, size, width)
    return [tuple(map(float, position)), tuple(map(float, focal)), tuple(map(float, screen_up))]


def force_offset(forces: Sequence[Any], vertices: np.ndarray) -> np.ndarray | None:
    """From the center of the vertices' bounding box to the forces' mean center (at the frame each
    is first on), in diagonals of the box; None with no force."""
    if not len(forces):
        return None
    centers = [np.asarray(f.at(first_on(f)).center, dtype=float) for f in forces]
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    return (np.mean(centers, axis=0) - (lo + hi) / 2) / max(float(np.linalg.norm(hi - lo)), FRAME_SCALE_FLOOR)


def force_targets(forces: Sequence[Any]) -> np.ndarray:
    """(k, 3): the points the auto camera must see, each force's center at the frame it is first on
    (and a segment force's other end)."""
    points = []
    for f in forces:
        st = f.at(first_on(f))
        points.append(np.asarray(st.center, dtype=float))
        if st.end is not None:
            points.append(np.asarray(st.end, dtype=float))
    return np.array(points).reshape(-1, 3)


def first_on(force: Any) -> float:
    """The first key frame at which ``force`` is on (else its first key frame)."""
    on = [k for k in force.key_frames if force.at(k).on]
    return on[0] if on else force.key_frames[0]


def push_directions(forces: Sequence[Any], surface: Any) -> list[np.ndarray]:
    """The direction each force pushes along, at its first frame on (else its first key frame).

    A force along the surface's normal is looked at from outside the surface, as a push from
    outside would be: its direction is minus the mean normal of ``surface`` (a `Surface`) there.
    """
    directions = []
    for f in forces:
        st = f.at(first_on(f))
        if FORCE_KINDS[st.kind].along_normal:
            directions.append(-surface.mean_normal(st.center, st.force_radius))
        else:
            directions.append(st.direction)
    return directions
