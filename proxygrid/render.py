"""Off-screen renders of a scene's frames with pyvista: PNG sequences, and movies with imageio.

Importing this module loads pyvista and vtk; nothing else in proxygrid does. On a machine with no
display (no ``DISPLAY``), VTK's EGL render window is chosen before vtk loads, so rendering needs no X
server and prints no warning about one (set ``VTK_DEFAULT_OPENGL_WINDOW`` yourself to override).

What a sequence gets:

- one camera for the whole sequence, framed on the bounds of every frame (or given: a named view, or
  position, focal point and up), so nothing jitters;
- color by displacement magnitude with one range over the whole sequence and a labelled scalar bar;
- the force locator as overlays that can be switched off: the deformation sphere and the force sphere
  (wire or translucent) and an arrow along the force's direction; for a line force the two capsules
  around its segment and the arrow at the segment's midpoint; for a radial force the spheres and a few
  small arrows along the surface's normal around the center (out for a push, in for a suck);
  optionally the proxy grids as solved (their active nodes lifted to the surface, plus their
  displacement);
- the frame number in a corner;
- an unchanged frame (same vertices, same overlays) is not rendered again: the previous image is
  copied, and the summary counts it.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

if not os.environ.get("DISPLAY") and "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ:
    os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"

import pyvista as pv  # noqa: E402

from ._errors import ProxygridError  # noqa: E402
from .scene import Frame, Scene  # noqa: E402

pv.OFF_SCREEN = True

from .render_options import OVERLAYS, SPHERE_STYLES, VIEWS, RenderOptions  # noqa: E402

__all__ = [
    "OVERLAYS", "SPHERE_STYLES", "VIEWS", "RenderOptions", "RenderSummary", "check_options", "frame_path",
    "render_frames", "write_movie",
]

#: The auto camera: this far (degrees) off the forces' mean direction, and turned this far around it.
AUTO_TILT, AUTO_TURN = 50.0, 30.0
#: The part of the image's width the mesh is framed in (the scalar bar takes the right side).
FRAME_WIDTH = 0.78
#: Margin around the framed bounds, a fraction of the picture.
FRAME_MARGIN = 0.05
#: The camera is framed on at most this many of the mesh's vertices (a seeded sample).
FIT_POINTS = 20000
#: A radial force's arrows: one at the center and RADIAL_ARROWS on a ring RADIAL_RING force radii
#: out, each RADIAL_LENGTH deformation radii long.
RADIAL_ARROWS, RADIAL_RING, RADIAL_LENGTH = 6, 0.7, 0.6


@dataclass
class RenderSummary:
    """What a render did: images written, how many rendered and how many copied, seconds.

    ``status`` holds "rendered" or "copied" for each image, in order.
    """

    files: list[Path] = field(default_factory=list)
    rendered: int = 0
    copied: int = 0
    seconds: float = 0.0
    status: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "files": [str(f) for f in self.files],
            "rendered": self.rendered,
            "copied": self.copied,
            "seconds": self.seconds,
        }


def _auto_view(directions: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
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


def _camera(points: np.ndarray, camera: Any, size: tuple[int, int], view_angle: float = 30.0, directions=()):
    """(position, focal point, up) for a named view framed on ``points``, or the camera as given.

    A named view looks at the center of the points' bounds from the distance at which every point
    fits in the picture (FRAME_WIDTH of its width, FRAME_MARGIN around).
    """
    if not isinstance(camera, str):
        pos, focal, up = (tuple(float(c) for c in x) for x in camera)
        return [pos, focal, up]
    if camera == "auto":
        direction, up = _auto_view(list(directions))
    else:
        direction, up = (np.asarray(x, dtype=float) for x in VIEWS[camera])
        direction = direction / np.linalg.norm(direction)
    up = up - (up @ direction) * direction
    up /= np.linalg.norm(up)
    right = np.cross(direction, up)  # direction points at the camera: right = up x (-direction)
    right = -right
    lo, hi = points.min(axis=0), points.max(axis=0)
    focal = (lo + hi) / 2
    corners = points - focal
    scale = max(float(np.linalg.norm(hi - lo)), 1e-12)
    tan_v = math.tan(math.radians(view_angle) / 2) * (1 - 2 * FRAME_MARGIN)
    tan_h = math.tan(math.radians(view_angle) / 2) * size[0] / size[1] * (FRAME_WIDTH - 2 * FRAME_MARGIN)
    toward = corners @ direction
    distance = max(
        float(np.max(toward + np.abs(corners @ right) / tan_h)),
        float(np.max(toward + np.abs(corners @ up) / tan_v)),
        float(np.max(toward)) + 0.05 * scale,
    )
    return [tuple(focal + distance * direction), tuple(focal), tuple(up)]


def _normals(vertices: np.ndarray, faces: np.ndarray, incidence) -> np.ndarray:
    p = vertices[faces]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    vn = incidence @ fn
    length = np.linalg.norm(vn, axis=1, keepdims=True)
    return vn / np.where(length > 0, length, 1.0)


def _grid_lines(rest: np.ndarray, q: np.ndarray, active: np.ndarray) -> pv.PolyData | None:
    """Lines between neighbouring active nodes of a proxy grid, at their displaced rest positions."""
    m, n = active.shape
    pts = (rest + q).reshape(-1, 3)
    idx = np.arange(m * n).reshape(m, n)
    ok = active & np.isfinite(rest).all(axis=2)
    a = np.concatenate([idx[:-1, :][ok[:-1, :] & ok[1:, :]], idx[:, :-1][ok[:, :-1] & ok[:, 1:]]])
    b = np.concatenate([idx[1:, :][ok[:-1, :] & ok[1:, :]], idx[:, 1:][ok[:, :-1] & ok[:, 1:]]])
    if a.size == 0:
        return None
    lines = np.column_stack([np.full(a.size, 2), a, b]).ravel()
    return pv.PolyData(np.nan_to_num(pts), lines=lines)


def _publish(tmp: str, target: Path) -> None:
    """Give a finished temporary file the usual permissions (mkstemp makes it 0600) and rename it."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, target)


def _save_png(image: np.ndarray, target: Path) -> None:
    """Write an (h, w, 3) uint8 image as PNG, atomically (a temporary file, then renamed)."""
    from PIL import Image  # pyvista's own dependency

    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".png", dir=target.parent)
    os.close(fd)
    try:
        Image.fromarray(image).save(tmp, format="PNG", compress_level=1)
        _publish(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class _Label:
    """The frame number in the upper left corner, drawn onto the picture (so an unchanged frame
    needs no render for its new number)."""

    def __init__(self, color: str, height: int) -> None:
        from PIL import ImageFont

        self.color = tuple(pv.Color(color).int_rgb)
        self.size = max(8, round(height / 30))
        self.font = ImageFont.load_default(size=self.size)

    def draw(self, picture: np.ndarray, text: str) -> np.ndarray:
        from PIL import Image, ImageDraw

        image = Image.fromarray(picture)
        ImageDraw.Draw(image).text((self.size // 2, self.size // 3), text, fill=self.color, font=self.font)
        return np.asarray(image)


def _copy_png(source: Path, target: Path) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".png", dir=target.parent)
    os.close(fd)
    try:
        shutil.copyfile(source, tmp)
        _publish(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def frame_path(out_dir: Path, name: str, number: int) -> Path:
    """``out_dir/<name>.0001.png`` (four digits at least)."""
    return Path(out_dir) / f"{name}.{number:04d}.png"


def check_options(options: RenderOptions) -> RenderOptions:
    """The options checked (sizes, camera, overlays, colors, colormap); ProxygridError names a bad one."""
    options = options.checked()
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


def _text_color(background: str) -> str:
    r, g, b = pv.Color(background).float_rgb
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"


def _same_picture(fr: Frame, prev: Frame, states, prev_states, grid: bool) -> bool:
    """Whether frame ``fr`` draws exactly what ``prev`` drew (then its image is a copy)."""
    if states != prev_states:
        return False
    if not (fr.vertices is prev.vertices or np.array_equal(fr.vertices, prev.vertices)):
        return False
    if not grid:
        return True
    grids, prev_grids = fr.stats.get("grids", []), prev.stats.get("grids", [])
    disp, prev_disp = fr.stats.get("grid_displacement", []), prev.stats.get("grid_displacement", [])
    if len(grids) != len(prev_grids) or len(disp) != len(prev_disp):
        return False
    same_grids = all(
        g is h or (np.array_equal(g.node_rest, h.node_rest, equal_nan=True) and np.array_equal(g.active, h.active))
        for g, h in zip(grids, prev_grids, strict=True)
    )
    return same_grids and all(np.array_equal(q, p) for q, p in zip(disp, prev_disp, strict=True))


def render_frames(
    frames: Scene | Iterable[Frame],
    out_dir: str | os.PathLike,
    *,
    scene: Scene | None = None,
    first: int | None = None,
    last: int | None = None,
    name: str | None = None,
    size: Sequence[int] = (1280, 720),
    background: str = "white",
    cmap: str = "YlGnBu",
    clim: Sequence[float] | None = None,
    camera: Any = "auto",
    overlays: Sequence[str] = ("spheres", "arrow"),
    sphere_style: str = "wire",
    smooth_shading: bool = True,
    show_edges: bool = False,
    scalar_bar: bool = True,
    frame_label: bool = True,
    anti_aliasing: bool = False,
    overwrite: bool = False,
    paths: Sequence[str | os.PathLike] | None = None,
    copy_unchanged: bool = True,
    on_frame: Callable[[Frame, str], None] | None = None,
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
    first, last : int
        The frame range when ``frames`` is a Scene (default: start_frame to start_frame + 48).
    name : str
        Image file stem (default the mesh's name).
    size : (width, height)
        Pixels (default 1280 x 720).
    background, cmap : str
        Background color and colormap (any matplotlib colormap name).
    clim : (low, high), optional
        Displacement color range (default 0 to the largest displacement of the sequence).
    camera : str or (position, focal point, up)
        "auto" (default: from the side the forces push from, 50 degrees off their mean direction,
        y up where it can be), a named view ("iso", "front", "back", "left", "right", "top",
        "bottom"), both framed on the bounds of every frame, or an explicit camera; fixed over the
        whole sequence.
    overlays : subset of ("spheres", "arrow", "grid")
        The force locator: deformation and force spheres, the force arrow; "grid" the proxy grids
        as solved. () for none.
    sphere_style : {"wire", "translucent"}
    smooth_shading, show_edges, scalar_bar, frame_label : bool
    anti_aliasing : bool
        Supersampled edge smoothing (default off: it costs several times the render on software GL).
    overwrite : bool
        Replace existing images (default: an existing image is an error, checked before rendering).
    paths : sequence of paths, optional
        The image files, one per frame, instead of ``out_dir/<name>.<frame>.png``.
    copy_unchanged : bool
        Copy the image of a frame that draws the same as the one before (default True).
    on_frame : callable, optional
        Called with each frame and "rendered" or "copied" once its image is written.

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
    try:
        options = check_options(RenderOptions(
            size=tuple(size), background=background, cmap=cmap, clim=None if clim is None else tuple(clim),
            camera=camera, overlays=tuple(overlays), sphere_style=sphere_style))
    except TypeError:
        raise ProxygridError(f"size={size!r}: expected two positive integers (width, height)") from None
    (width, height), clim, camera, overlays = options.size, options.clim, options.camera, options.overlays

    if isinstance(frames, Scene):
        scene = frames
        a = scene.start_frame if first is None else int(first)
        b = a + 48 if last is None else int(last)
        if b < a:
            raise ProxygridError(f"frames: last ({b}) comes before first ({a})")
        numbers = list(range(a, b + 1))

        def sequence() -> Iterable[Frame]:
            return scene.frames(a, b)
    else:
        if scene is None:
            raise ProxygridError("render_frames: frames given without scene= (the mesh and forces to draw)")
        held = list(frames)
        numbers = [f.number for f in held]

        def sequence() -> Iterable[Frame]:
            return iter(held)

    need_pass = isinstance(camera, str) or clim is None
    name = scene.mesh.name if name is None else str(name)
    out = Path(out_dir)
    if paths is not None:
        targets = [Path(p) for p in paths]
        if len(targets) != len(numbers):
            raise ProxygridError(f"paths: {len(targets)} given for {len(numbers)} frames")
    else:
        targets = [frame_path(out, name, k) for k in numbers]
    if not overwrite:
        for t in targets:
            if t.exists():
                raise ProxygridError(f"{t}: exists (pass overwrite=True, or --overwrite, to replace it)")
    for folder in dict.fromkeys(t.parent for t in targets):
        folder.mkdir(parents=True, exist_ok=True)

    mesh = scene.mesh
    weld = mesh.weld_index
    faces = mesh.welded_faces
    from .select import prepared

    incidence = prepared(mesh).incidence.astype(float)
    rest_w = mesh.welded_vertices
    surface = _Surface(rest_w, faces, incidence, prepared(mesh).tree)

    def welded(v: np.ndarray) -> np.ndarray:
        out_w = np.empty_like(rest_w)
        out_w[weld] = v
        return out_w

    # the camera is framed on the rest mesh and every vertex any frame moves (and the spheres drawn)
    rng = np.random.default_rng(0)
    pick = rng.choice(len(rest_w), FIT_POINTS, replace=False) if len(rest_w) > FIT_POINTS else slice(None)
    fit = [rest_w[pick]]
    top = 0.0
    if need_pass:
        for fr in sequence():
            d = np.linalg.norm(fr.displacement, axis=1)
            moved = np.flatnonzero(d)
            if moved.size:
                top = max(top, float(d[moved].max()))
                if moved.size > FIT_POINTS // 10:
                    moved = rng.choice(moved, FIT_POINTS // 10, replace=False)
                fit.append(np.asarray(fr.vertices)[moved])
            for f in scene.forces:
                st = f.at(fr.number)
                if st.on:
                    fit.extend(_overlay_reach(st, overlays, surface))
    colors = clim if clim is not None else (0.0, top if top > 0 else 1.0)
    directions = []
    for f in scene.forces:
        keys = f.key_frames
        on = [k for k in keys if f.at(k).on]
        st = f.at(on[0] if on else keys[0])
        # a radial force is looked at from outside the surface, as a push from outside would be
        directions.append(-surface.mean_normal(st.center, st.force_radius) if st.kind == "radial" else st.direction)
    cam = _camera(np.concatenate(fit), camera, (width, height), directions=directions)
    text_color = _text_color(options.background)

    plotter = pv.Plotter(off_screen=True, window_size=(width, height))
    # software GL (EGL with no GPU) pays dearly for multisampling: off unless asked for
    plotter.ren_win.SetMultiSamples(0)
    if anti_aliasing:
        plotter.enable_anti_aliasing("ssaa")
    plotter.set_background(options.background)
    poly = pv.PolyData(rest_w.copy(), faces=np.column_stack([np.full(len(faces), 3), faces]).ravel())
    poly.point_data["displacement"] = np.zeros(len(rest_w))
    if smooth_shading:
        poly.point_data.active_normals = _normals(rest_w, faces, incidence)
    font = max(8, round(height / 36))
    actor = plotter.add_mesh(
        poly,
        scalars="displacement",
        clim=colors,
        cmap=options.cmap,
        show_edges=show_edges,
        show_scalar_bar=scalar_bar,
        scalar_bar_args={
            "title": "displacement",
            "vertical": True,
            "position_x": 0.86,
            "position_y": 0.18,
            "height": 0.64,
            "width": 0.035,
            "fmt": "%.3g",
            "n_labels": 5,
            "title_font_size": font,
            "label_font_size": font,
            "color": text_color,
        },
        smooth_shading=False,
        reset_camera=False,
    )
    if scalar_bar:
        bar = plotter.scalar_bars["displacement"]
        bar.SetVerticalTitleSeparation(max(4, height // 60))
        bar.UnconstrainedFontSizeOn()
    if smooth_shading:
        actor.prop.interpolation = "gouraud"
    plotter.camera_position = cam
    if scalar_bar and isinstance(camera, str):
        # the mesh was framed in the left FRAME_WIDTH of the picture: center it there
        plotter.camera.SetWindowCenter(1.0 - FRAME_WIDTH, 0.0)

    summary = RenderSummary()
    drawn = _Overlays(plotter, overlays, options.sphere_style, surface)
    label = _Label(text_color, height) if frame_label else None
    picture: np.ndarray | None = None  # the last picture rendered, without the frame label
    prev: Frame | None = None
    prev_states: list | None = None
    prev_path: Path | None = None
    try:
        for fr, target in zip(sequence(), targets, strict=True):
            states = [f.at(fr.number) for f in scene.forces]
            plain = [(s.kind, tuple(map(float, s.center)), None if s.end is None else tuple(map(float, s.end)),
                      tuple(map(float, s.direction)), float(s.magnitude), float(s.force_radius),
                      float(s.deform_radius)) for s in states]
            if (copy_unchanged and prev is not None and prev_path is not None
                    and _same_picture(fr, prev, plain, prev_states, "grid" in overlays)):
                if label is None:
                    _copy_png(prev_path, target)
                else:  # the same picture, another frame number
                    _save_png(label.draw(picture, f"{name}   frame {fr.number}"), target)
                status = "copied"
                summary.copied += 1
            else:
                v = welded(np.asarray(fr.vertices))
                poly.points[:] = v
                poly.point_data["displacement"][:] = np.linalg.norm(welded(np.asarray(fr.displacement)), axis=1)
                if smooth_shading:
                    poly.point_data.active_normals[:] = _normals(v, faces, incidence)
                poly.Modified()
                drawn.update(states, fr, v)
                plotter.render()
                picture = plotter.screenshot(None, return_img=True)
                image = picture if label is None else label.draw(picture, f"{name}   frame {fr.number}")
                _save_png(image, target)
                status = "rendered"
                summary.rendered += 1
            fr.stats["render"] = status
            summary.status.append(status)
            summary.files.append(target)
            prev, prev_states, prev_path = fr, plain, target
            if on_frame is not None:
                on_frame(fr, status)
    finally:
        plotter.close()
    summary.seconds = time.perf_counter() - t_start
    return summary


class _Surface:
    """The mesh the overlays sit on: its vertices near a point, its normals in a frame."""

    def __init__(self, rest: np.ndarray, faces: np.ndarray, incidence, tree) -> None:
        self.rest, self.faces, self.incidence, self.tree = rest, faces, incidence, tree

    def near(self, center: np.ndarray, radius: float) -> np.ndarray:
        """The rest vertices within ``radius`` of ``center``, or the nearest one if none is."""
        idx = np.asarray(self.tree.query_ball_point(np.asarray(center, dtype=float), radius), dtype=np.int64)
        return idx if idx.size else np.atleast_1d(np.asarray(self.tree.query(center)[1], dtype=np.int64))

    def normals(self, vertices: np.ndarray | None = None) -> np.ndarray:
        return _normals(self.rest if vertices is None else vertices, self.faces, self.incidence)

    def mean_normal(self, center: np.ndarray, radius: float, normals: np.ndarray | None = None) -> np.ndarray:
        """The outward normal of the surface around ``center`` (the mean of the vertex normals there)."""
        n = (self.normals() if normals is None else normals)[self.near(center, radius)].sum(axis=0)
        length = np.linalg.norm(n)
        return n / length if length > 0 else np.array([0.0, 0.0, 1.0])


def _capsule(a: np.ndarray, b: np.ndarray, radius: float, resolution: int) -> pv.PolyData:
    """The points within ``radius`` of the segment a-b: a capsule (a sphere when a == b)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length <= 1e-12 * radius:
        return pv.Sphere(radius=radius, center=a, theta_resolution=resolution, phi_resolution=resolution // 2)
    return pv.Capsule(center=(a + b) / 2, direction=axis / length, radius=radius, cylinder_length=length,
                      resolution=resolution)


def _arrow(s, at: np.ndarray) -> pv.PolyData:
    """The force's arrow along its direction: a push ends on the force region at ``at``, pointing
    into it; a pull starts there."""
    a = _Overlays.ARROW
    length = a["length"] * s.deform_radius
    push = s.magnitude > 0
    direction = np.asarray(s.direction) if push else -np.asarray(s.direction)
    gap = s.force_radius
    start = np.asarray(at) - direction * (length + gap if push else -gap)
    return pv.Arrow(start=start, direction=direction, scale=length, shaft_radius=a["shaft_radius"],
                    tip_radius=a["tip_radius"], tip_length=a["tip_length"], shaft_resolution=16, tip_resolution=24)


def _radial_spots(s, surface: _Surface, vertices: np.ndarray, normals: np.ndarray):
    """Where a radial force's arrows stand: (starts (k, 3), unit directions (k, 3), length).

    On the surface vertices nearest the center and a ring of RADIAL_ARROWS points RADIAL_RING force
    radii around it (in the plane across the mean normal); each arrow along its vertex's normal,
    starting on the surface and pointing out for a positive magnitude, ending on it and pointing in
    for a negative one (so both stand outside the surface).
    """
    center = np.asarray(s.center, dtype=float)
    n = surface.mean_normal(center, s.force_radius, normals)
    e1 = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    angles = 2 * np.pi * np.arange(RADIAL_ARROWS) / RADIAL_ARROWS
    ring = center + RADIAL_RING * s.force_radius * (np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2)
    _, idx = surface.tree.query(np.vstack([center, ring]))
    idx = np.asarray(list(dict.fromkeys(np.atleast_1d(idx).tolist())), dtype=np.int64)
    length = RADIAL_LENGTH * s.deform_radius
    out = normals[idx]
    if s.magnitude > 0:
        return vertices[idx], out, length
    return vertices[idx] + length * out, -out, length


def _overlay_reach(s, overlays: Sequence[str], surface: _Surface) -> list[np.ndarray]:
    """Points the overlays of force state ``s`` reach (for framing the camera)."""
    reach = []
    ends = s.segment
    if "spheres" in overlays:
        reach += [np.asarray(e) + s.deform_radius * np.vstack([np.eye(3), -np.eye(3)]) for e in ends]
    if "arrow" in overlays:
        if s.kind == "radial":
            n = surface.mean_normal(s.center, s.force_radius)
            reach.append(np.asarray(s.center)[None, :] + RADIAL_LENGTH * s.deform_radius * n)
        else:
            at = (ends[0] + ends[1]) / 2
            length = _Overlays.ARROW["length"] * s.deform_radius + s.force_radius
            reach.append(at[None, :] - np.sign(s.magnitude) * length * np.asarray(s.direction))
    return reach


class _Overlays:
    """The overlay actors, made once and updated in place (new actors every frame would cost a
    shader compile each)."""

    #: The arrow: its length in deformation radii, and shaft radius, tip radius and tip length in
    #: arrow lengths.
    ARROW = {"length": 1.0, "shaft_radius": 0.03, "tip_radius": 0.1, "tip_length": 0.28}

    def __init__(self, plotter: pv.Plotter, overlays: Sequence[str], style: str, surface: _Surface) -> None:
        self.plotter, self.overlays, self.style, self.surface = plotter, overlays, style, surface
        self.slots: dict[str, tuple[pv.PolyData, Any]] = {}

    def _slot(self, key: str, **kw) -> pv.PolyData:
        if key not in self.slots:
            actor = self.plotter.add_mesh(
                pv.Sphere(radius=1e-9), name=key, reset_camera=False, pickable=False, render=False, **kw
            )
            self.slots[key] = (actor.mapper.dataset, actor)
        poly, actor = self.slots[key]
        actor.SetVisibility(True)
        return poly

    def update(self, states, fr: Frame, vertices: np.ndarray) -> None:
        """Show the overlays of the force states ``states`` on frame ``fr`` (``vertices``: its welded
        vertex positions)."""
        for _, actor in self.slots.values():
            actor.SetVisibility(False)
        wire = self.style == "wire"
        normals = None
        for i, s in enumerate(states):
            if not s.on:
                continue
            a, b = s.segment
            if "spheres" in self.overlays:
                spheres = (("deform", s.deform_radius, "dimgray", 24, 0.45, 0.12),
                           ("force", s.force_radius, "red", 16, 0.7, 0.3))
                for label, radius, color, resolution, wire_opacity, opacity in spheres:
                    kw = {"style": "wireframe", "line_width": 1, "opacity": wire_opacity} if wire else \
                        {"opacity": opacity}
                    shape = "capsule" if s.kind == "line" else "sphere"
                    poly = self._slot(f"{label}_{shape}_{i}", color=color, lighting=not wire, **kw)
                    poly.copy_from(_capsule(a, b, radius, resolution))
            if "arrow" in self.overlays:
                if s.kind == "radial":
                    if normals is None:
                        normals = self.surface.normals(vertices)
                    starts, directions, length = _radial_spots(s, self.surface, vertices, normals)
                    arrows = [pv.Arrow(start=p, direction=d, scale=length, shaft_radius=0.06, tip_radius=0.18,
                                       tip_length=0.4, shaft_resolution=8, tip_resolution=12)
                              for p, d in zip(starts, directions, strict=True)]
                    poly = self._slot(f"radial_arrows_{i}", color="red")
                    poly.copy_from(pv.merge(arrows) if len(arrows) > 1 else arrows[0])
                else:
                    poly = self._slot(f"force_arrow_{i}", color="red")
                    poly.copy_from(_arrow(s, (a + b) / 2))
        if "grid" in self.overlays:
            grids = fr.stats.get("grids", [])
            disp = fr.stats.get("grid_displacement", [])
            for j, (g, q) in enumerate(zip(grids, disp, strict=False)):
                lines = _grid_lines(g.node_rest, q, g.active)
                if lines is not None:
                    poly = self._slot(f"proxy_grid_{j}", color="black", line_width=1, opacity=0.5, lighting=False)
                    poly.copy_from(lines)


def write_movie(images: Sequence[str | os.PathLike], path: str | os.PathLike, fps: float = 24) -> Path:
    """Join PNG images into a GIF or MP4 (needs imageio; MP4 also imageio-ffmpeg).

    Install them with ``python -m pip install -e ".[movie]"``. Written atomically.
    """
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ProxygridError(f"{target}: a movie must end in .gif or .mp4")
    try:
        import imageio.v3 as iio
    except ImportError:
        raise ProxygridError(
            f"{target}: writing a movie needs imageio: python -m pip install -e \".[movie]\" (or pip install imageio"
            + (" imageio-ffmpeg)" if suffix == ".mp4" else ")")
        ) from None
    frames = [iio.imread(p) for p in images]
    if not frames:
        raise ProxygridError(f"{target}: no images to join")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix, dir=target.parent)
    os.close(fd)
    try:
        if suffix == ".gif":
            iio.imwrite(tmp, np.stack(frames), duration=1000.0 / fps, loop=0)
        else:
            try:
                iio.imwrite(tmp, np.stack(frames), fps=fps, codec="libx264", plugin="pyav")
            except Exception:
                try:
                    iio.imwrite(tmp, np.stack(frames), fps=fps, plugin="FFMPEG")
                except Exception as err:
                    raise ProxygridError(
                        f"{target}: writing MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg): {err}"
                    ) from None
        _publish(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target
