"""The options of an off-screen render, checked without loading pyvista or vtk.

The command line and the scene files check render options here before any work is done;
`proxygrid.render.frames.render_frames` draws with them. Colors are checked by
`proxygrid.render.frames.check_options` (it needs pyvista's color table).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from typing import Any, Literal

from .._errors import ProxygridError
from .._tolerances import UP_SIGHT_TOL

__all__ = ["CAMERAS", "COLORINGS", "FRAMINGS", "OVERLAYS", "SPHERE_STYLES", "UP_AXES", "UP_CHOICES", "VIEWS",
           "RenderOptions", "check_up", "parse_camera", "parse_size"]

#: Named views: the direction from the focal point to the camera, and the up vector.
VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "iso": ((1.0, 1.0, 1.0), (0.0, 1.0, 0.0)),
    "front": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "back": ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0)),
    "right": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "left": ((-1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "top": ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0)),
    "bottom": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
}
#: Every camera name: "auto" (from the side the forces push from) and the named views.
CAMERAS = ("auto", *VIEWS)
#: The overlays that can be drawn.
OVERLAYS = ("spheres", "arrow", "grid")
#: How the force and deformation spheres are drawn.
SPHERE_STYLES = ("wire", "translucent")
#: The world axes a model's up may be (``up="z"``, or ``"-z"`` for the opposite way).
UP_AXES = ("x", "y", "z")
UP_CHOICES = (*UP_AXES, *(f"-{a}" for a in UP_AXES))
#: What the camera frames: the whole model ("fit") or the deformation regions, a close-up ("region").
FRAMINGS = ("fit", "region")
#: How the surface is colored: by displacement magnitude (with a scalar bar), or one plain color.
COLORINGS = ("displacement", "none")
#: The largest picture side, pixels.
MAX_SIDE = 8192


@dataclass(frozen=True)
class RenderOptions:
    """How frames look: the ``options`` of `proxygrid.render.frames.render_frames`.

    Made as given; `checked` (or `proxygrid.render.frames.check_options`, which also checks the colors)
    checks and normalizes them.

    Attributes
    ----------
    size : (width, height)
        Pixels (default 1280 x 720).
    background, cmap : str
        Background color and colormap (any matplotlib colormap name).
    clim : (low, high), optional
        Displacement color range (default 0 to the largest displacement of the sequence).
    camera : str or (position, focal point, up)
        "auto" (default: a three-quarter view from the side the forces push on, from a little above,
        the model upright), a named view (`VIEWS`, turned with ``up``), both framed on every frame,
        or an explicit camera; fixed over the whole sequence.
    up : str, optional
        The model's up axis, one of `UP_CHOICES` ("y", "-z", ...); default: +y, or +z when the model
        is clearly taller along z (`proxygrid.render.camera.model_up`). Not used by an explicit camera.
    view : {"fit", "region"}
        Frame the whole model (default) or the deformation regions (a close-up).
    color : {"displacement", "none"}
        Color the surface by displacement magnitude (default, with the scalar bar) or one plain
        color, so that only its shading shows the shape.
    overlays : subset of OVERLAYS
        The force locator: deformation and force spheres, the force arrow; "grid" the proxy grids
        as solved. () for none.
    sphere_style : {"wire", "translucent"}
    smooth_shading, show_edges, scalar_bar, frame_label : bool
    anti_aliasing : bool
        Supersampled edge smoothing (default off: it costs several times the render on software GL).
    """

    size: tuple[int, int] = (1280, 720)
    background: str = "white"
    cmap: str = "YlGnBu"
    clim: tuple[float, float] | None = None
    camera: Any = "auto"  # a name in CAMERAS or (position, focal point, up)
    up: str | None = None
    view: Literal["fit", "region"] = "fit"
    color: Literal["displacement", "none"] = "displacement"
    overlays: tuple[str, ...] = ("spheres", "arrow")
    sphere_style: Literal["wire", "translucent"] = "wire"
    smooth_shading: bool = True
    show_edges: bool = False
    scalar_bar: bool = True
    frame_label: bool = True
    anti_aliasing: bool = False

    def checked(self) -> RenderOptions:
        """The same options with every value checked and normalized; ProxygridError names a bad one."""
        return replace(
            self,
            size=check_size(self.size),
            clim=check_clim(self.clim),
            camera=check_camera(self.camera),
            overlays=check_overlays(self.overlays),
            sphere_style=check_choice("sphere_style", self.sphere_style, SPHERE_STYLES),
            up=check_up(self.up),
            view=check_choice("view", self.view, FRAMINGS),
            color=check_choice("color", self.color, COLORINGS),
        )


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """One of ``choices``: "name=value: expected one of a, b" (the choices listed as words, as the
    command line and the scene files word them, where `proxygrid._validate.choice` shows a tuple)."""
    if value not in choices:
        raise ProxygridError(f"{name}={value!r}: expected one of {', '.join(choices)}")
    return value


def check_up(up: Any) -> str | None:
    """None, or an axis name of UP_CHOICES ("+y" is read as "y")."""
    if up is None:
        return None
    if isinstance(up, str) and up.strip().lower().lstrip("+") in UP_CHOICES:
        return up.strip().lower().lstrip("+")
    raise ProxygridError(f"up={up!r}: expected one of {', '.join(UP_CHOICES)}")


def check_size(size: Any) -> tuple[int, int]:
    """(width, height), two positive integers up to MAX_SIDE."""
    try:
        width, height = size
        ok = all(isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in (width, height))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ProxygridError(f"size={size!r}: expected two positive integers (width, height)")
    if width > MAX_SIDE or height > MAX_SIDE:
        raise ProxygridError(f"size={size!r}: at most {MAX_SIDE} pixels a side")
    return int(width), int(height)


def check_clim(clim: Any) -> tuple[float, float] | None:
    """None, or (low, high) finite floats with low < high."""
    if clim is None:
        return None
    try:
        low, high = (float(x) for x in clim)
    except (TypeError, ValueError):
        raise ProxygridError(f"clim={clim!r}: expected (low, high) with low < high") from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ProxygridError(f"clim={clim!r}: expected (low, high) with low < high")
    return low, high


def check_camera(camera: Any) -> Any:
    """A camera name, or (position, focal point, up) as three 3-tuples of finite floats."""
    if isinstance(camera, str):
        return check_choice("camera", camera, CAMERAS)
    try:
        pos, focal, up = (tuple(float(c) for c in x) for x in camera)
        ok = all(len(x) == 3 for x in (pos, focal, up))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ProxygridError(
            f"camera={camera!r}: expected one of {', '.join(CAMERAS)} or (position, focal point, up)"
        )
    if not all(math.isfinite(c) for x in (pos, focal, up) for c in x):
        raise ProxygridError(f"camera={camera!r}: must be finite")
    view = [p - f for p, f in zip(pos, focal, strict=True)]
    if not any(view):
        raise ProxygridError(f"camera={camera!r}: the position is the focal point")
    if not any(up):
        raise ProxygridError(f"camera={camera!r}: the up vector is zero")
    cross = (view[1] * up[2] - view[2] * up[1], view[2] * up[0] - view[0] * up[2], view[0] * up[1] - view[1] * up[0])
    if math.hypot(*cross) <= UP_SIGHT_TOL * math.hypot(*view) * math.hypot(*up):
        raise ProxygridError(f"camera={camera!r}: the up vector is along the line of sight")
    return pos, focal, up


def check_overlays(overlays: Any) -> tuple[str, ...]:
    """Names in OVERLAYS (one name alone too), each once, in the order given."""
    if isinstance(overlays, str):
        overlays = [overlays]
    overlays = tuple(overlays)
    for o in overlays:
        if o not in OVERLAYS:
            raise ProxygridError(f"overlays: unknown {o!r}; expected some of {', '.join(OVERLAYS)}")
    return tuple(dict.fromkeys(overlays))


def parse_size(text: str) -> tuple[int, int]:
    """'1280x720' -> (1280, 720)."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match:
        raise ProxygridError(f"expected WIDTHxHEIGHT in pixels (e.g. 1280x720), got {text!r}")
    return check_size((int(match.group(1)), int(match.group(2))))


def parse_camera(text: str) -> Any:
    """A camera name, or 'px,py,pz:fx,fy,fz:ux,uy,uz' (position, focal point, up)."""
    text = text.strip()
    if ":" not in text:
        if text in CAMERAS:
            return text
        raise ProxygridError(
            f"expected one of {', '.join(CAMERAS)} or px,py,pz:fx,fy,fz:ux,uy,uz, got {text!r}"
        )
    parts = text.split(":")
    try:
        vectors = [[float(c) for c in p.split(",")] for p in parts]
    except ValueError:
        vectors = []
    if len(parts) != 3 or any(len(v) != 3 for v in vectors) or len(vectors) != 3:
        raise ProxygridError(f"expected px,py,pz:fx,fy,fz:ux,uy,uz (position:focal point:up), got {text!r}")
    try:
        return check_camera(vectors)
    except ProxygridError as err:
        raise ProxygridError(str(err).split(": ", 1)[1]) from None
