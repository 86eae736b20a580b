"""Off-screen renders of a scene's frames with pyvista: PNG sequences, and movies with imageio.

Importing this module is cheap: pyvista and vtk are loaded when something renders (or checks a
color), and no process-wide setting is changed. The pieces, one job each:

- `proxygrid.render.options`: the options, checked without pyvista;
- `proxygrid.render.camera`: one camera for the whole sequence, framed on the bounds of every frame
  (or given: a named view, or position, focal point and up), so nothing jitters;
- `proxygrid.render.stage`: the off-screen plotter (VTK's EGL window when there is no display); color
  by displacement magnitude with one range over the whole sequence and a labelled scalar bar;
- `proxygrid.render.overlays`: the force locator, drawn as its kind says (`proxygrid.registry`): the
  deformation and force spheres (wire or translucent; capsules around a segment force) and an arrow
  along the force's direction, or small arrows along the surface's normal for a force along it;
  optionally the proxy grids as solved (their active nodes lifted to the surface, plus their
  displacement);
- `proxygrid.render.pictures`: PNG files (the frame number in a corner) and movies, atomically;
- `warm_up` makes the render window, its OpenGL context and the shaders ahead of the first
  sequence; each sequence's plotter is kept for the next one of the process;
- `proxygrid.render.sequence`: the loop; an unchanged frame (same vertices, same overlays) is not
  rendered again: the previous image is copied, and the summary counts it.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable, Iterable, Sequence

from .._errors import ProxygridError
from .camera import camera_position, force_offset, force_targets, model_up, push_directions
from .options import OVERLAYS, SPHERE_STYLES, VIEWS, RenderOptions
from .pictures import FrameLabel, frame_path, image_targets, text_color, write_movie
from .sequence import RenderSummary, render_sequence, shots, survey
from .stage import MeshView, Stage, frame_width, warm_up
from ..scene.scene import Frame, Scene

__all__ = [
    "OVERLAYS", "SPHERE_STYLES", "VIEWS", "RenderOptions", "RenderSummary", "check_options", "frame_path",
    "render_frames", "sequence_look", "warm_up", "write_movie",
]


def check_options(options: RenderOptions) -> RenderOptions:
    """The options checked (sizes, camera, overlays, colors, colormap); ProxygridError names a bad one."""
    if not isinstance(options, RenderOptions):
        raise ProxygridError(f"options: expected a RenderOptions, got {type(options).__name__}")
    options = options.checked()
    import pyvista as pv

    try:
        pv.Color(options.background)
    except ValueError:
        raise ProxygridError(
            f"background={options.background!r}: not a color (a name such as 'white', or '#rrggbb')"
        ) from None
    try:
        from matplotlib import colormaps

        colormaps[options.cmap]
    except ImportError:  # pyvista falls back to its own few colormaps
        pass
    except KeyError:
        raise ProxygridError(f"cmap={options.cmap!r}: not a matplotlib colormap name") from None
    return options


def sequence_look(todo: Any, view: MeshView, options: RenderOptions) -> tuple[Any, tuple[float, float]]:
    """(camera, color range) of a whole sequence: the camera framed on every frame (on the model, or
    on the regions with ``view="region"``) unless given, and the displacement range of every frame
    (unless ``clim`` is given)."""
    explicit = not isinstance(options.camera, str)
    points, top = survey(todo, view.surface, options.overlays, full=not explicit or options.clim is None,
                         region=options.view == "region")
    colors = options.clim if options.clim is not None else (0.0, top if top > 0 else 1.0)
    auto = options.camera == "auto"
    directions = push_directions(todo.scene.forces, view.surface) if auto else ()
    offset = force_offset(todo.scene.forces, view.surface.rest) if auto else None
    surface = view.surface
    targets = force_targets(todo.scene.forces) if auto else None
    camera = camera_position(points, options.camera, options.size, directions=directions, offset=offset,
                             up=model_up(surface.rest, options.up), width=frame_width(options), targets=targets,
                             triangles=surface.rest[surface.faces] if auto else None)
    return camera, colors


def render_frames(
    frames: Scene | Iterable[Frame],
    out_dir: str | os.PathLike,
    *,
    scene: Scene | None = None,
    options: RenderOptions | None = None,
    first: int | None = None,
    last: int | None = None,
    name: str | None = None,
    paths: Sequence[str | os.PathLike] | None = None,
    overwrite: bool = False,
    copy_unchanged: bool = True,
    on_frame: Callable[[Frame, str], None] | None = None,
    look: tuple[Any, tuple[float, float]] | None = None,
) -> RenderSummary:
    """Render frames off-screen to ``out_dir/<name>.0001.png`` and so on.

    Parameters
    ----------
    frames : Scene or iterable of Frame
        A Scene (with ``first`` and ``last``, both included), or frames already computed (then
        ``scene`` gives the mesh and the forces for the overlays).
    out_dir : path
        Created if missing.
    scene : Scene, optional
        Needed with an iterable of frames.
    options : RenderOptions, optional
        How the frames look (default ``RenderOptions()``: 1280 x 720, the auto camera, spheres and
        arrow); checked before anything renders.
    first, last : int
        The frame range when ``frames`` is a Scene (default: start_frame to start_frame + 48).
    name : str
        Image file stem (default the mesh's name).
    paths : sequence of paths, optional
        The image files, one per frame, instead of ``out_dir/<name>.<frame>.png``.
    overwrite : bool
        Replace existing images (default: an existing image is an error, checked before rendering).
    copy_unchanged : bool
        Copy the image of a frame that draws the same as the one before (default True).
    on_frame : callable, optional
        Called with each frame and "rendered" or "copied" once its image is written.
    look : (camera, color range), optional
        The `sequence_look` of a whole sequence these frames are part of (``proxygrid render DIR``
        draws a sequence in parts, each as the whole would be drawn); default: these frames' own.

    Returns
    -------
    RenderSummary
        Files written, frames rendered and frames copied (unchanged from the one before), seconds.
        Each frame's ``stats["render"]`` says "rendered" or "copied".

    Raises
    ------
    ProxygridError
        A bad option (naming it), or an existing image without ``overwrite``; before anything renders.

    Notes
    -----
    With a Scene, the sequence is computed twice (once for the bounds and the color range, once to
    render) unless both ``camera`` (explicit) and ``clim`` are given; an iterable of frames is held
    in memory for the same reason.
    """
    t_start = time.perf_counter()
    options = check_options(RenderOptions() if options is None else options)
    todo = shots(frames, scene, first, last)
    name = todo.scene.mesh.name if name is None else str(name)
    targets = image_targets(out_dir, name, todo.numbers, paths, overwrite)
    view = MeshView(todo.scene.mesh)
    camera, colors = sequence_look(todo, view, options) if look is None else look
    ink = text_color(options.background)
    stage = Stage(options, view, colors, camera, ink)
    label = FrameLabel(ink, options.size[1]) if options.frame_label else None
    try:
        summary = render_sequence(todo, targets, stage, name=name, label=label, copy_unchanged=copy_unchanged,
                                  on_frame=on_frame)
    finally:
        stage.close()
    summary.camera = camera
    summary.seconds = time.perf_counter() - t_start
    return summary
