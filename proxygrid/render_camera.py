"""The camera of a rendered sequence: one for the whole sequence, framed on every frame's bounds.

Plain numpy (no pyvista): a camera is (position, focal point, up), three 3-tuples of floats.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ._tolerances import FRAME_SCALE_FLOOR
from .registry import FORCE_KINDS
from .render_options import VIEWS

__all__ = ["AUTO_TILT", "AUTO_TURN", "FRAME_MARGIN", "FRAME_WIDTH", "auto_view", "camera_position",
           "push_directions"]

#: The auto camera: this far (degrees) off the forces' mean direction, and turned this far around it.
AUTO_TILT, AUTO_TURN = 50.0, 30.0
#: The part of the image's width the mesh is framed in (the scalar bar takes the right side).
FRAME_WIDTH = 0.78
#: Margin around the framed bounds, a fraction of the picture.
FRAME_MARGIN = 0.05
#: The camera stands at least this fraction of the bounds' diagonal beyond the nearest point.
NEAR_MARGIN = 0.05
#: VTK's default vertical view angle, degrees.
VIEW_ANGLE = 30.0


def auto_view(directions: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The direction from the focal point to the camera and the up vector of the "auto" camera.

    From the side the forces push from, AUTO_TILT degrees off their mean direction and turned
    AUTO_TURN degrees around it, with the world's y (else z, else x) as far up the picture as it goes
    (so a sheet pushed along -z is seen from its front edge, its far edge at the top).
    """
    d = np.sum(directions, axis=0) if len(directions) else np.zeros(3)
    if not np.linalg.norm(d) > 0:
        direction, up = (np.asarray(x, dtype=float) for x in VIEWS["iso"])
        return direction / np.linalg.norm(direction), up
    d = d / np.linalg.norm(d)
    for axis in (1, 2, 0):
        up = np.eye(3)[axis]
        if abs(up @ d) < 0.9:
            break
    up = up - (up @ d) * d
    up /= np.linalg.norm(up)
    side = np.cross(d, up)
    turn, tilt = math.radians(AUTO_TURN), math.radians(AUTO_TILT)
    across = math.cos(turn) * up + math.sin(turn) * side  # the horizontal direction the camera looks along
    view = -math.cos(tilt) * d - math.sin(tilt) * across
    screen_up = -math.sin(tilt) * d + math.cos(tilt) * across
    return view, screen_up / np.linalg.norm(screen_up)


def camera_position(points: np.ndarray, camera: Any, size: tuple[int, int],
                    directions: Sequence[np.ndarray] = ()) -> list[tuple[float, ...]]:
    """(position, focal point, up) for a named view framed on ``points``, or the camera as given.

    A named view looks at the center of the points' bounds from the distance at which every point
    fits in the picture (FRAME_WIDTH of its width, FRAME_MARGIN around).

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
    """
    if not isinstance(camera, str):
        return [tuple(float(c) for c in x) for x in camera]
    if camera == "auto":
        direction, up = auto_view(directions)
    else:
        direction, up = (np.asarray(x, dtype=float) for x in VIEWS[camera])
        direction = direction / np.linalg.norm(direction)
    up = up - (up @ direction) * direction
    up /= np.linalg.norm(up)
    right = -np.cross(direction, up)  # direction points at the camera: right = up x (-direction)
    lo, hi = points.min(axis=0), points.max(axis=0)
    focal = (lo + hi) / 2
    corners = points - focal
    scale = max(float(np.linalg.norm(hi - lo)), FRAME_SCALE_FLOOR)
    tan_v = math.tan(math.radians(VIEW_ANGLE) / 2) * (1 - 2 * FRAME_MARGIN)
    tan_h = math.tan(math.radians(VIEW_ANGLE) / 2) * size[0] / size[1] * (FRAME_WIDTH - 2 * FRAME_MARGIN)
    toward = corners @ direction
    distance = max(
        float(np.max(toward + np.abs(corners @ right) / tan_h)),
        float(np.max(toward + np.abs(corners @ up) / tan_v)),
        float(np.max(toward)) + NEAR_MARGIN * scale,
    )
    return [tuple(focal + distance * direction), tuple(focal), tuple(up)]


def push_directions(forces: Sequence[Any], surface: Any) -> list[np.ndarray]:
    """The direction each force pushes along, at its first frame on (else its first key frame).

    A force along the surface's normal is looked at from outside the surface, as a push from
    outside would be: its direction is minus the mean normal of ``surface`` (a `Surface`) there.
    """
    directions = []
    for f in forces:
        keys = f.key_frames
        on = [k for k in keys if f.at(k).on]
        st = f.at(on[0] if on else keys[0])
        if FORCE_KINDS[st.kind].along_normal:
            directions.append(-surface.mean_normal(st.center, st.force_radius))
        else:
            directions.append(st.direction)
    return directions
