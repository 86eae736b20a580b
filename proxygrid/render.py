"""Off-screen renders of a scene's frames with pyvista: PNG sequences, and movies with imageio.

Importing this module loads pyvista and vtk; nothing else in proxygrid does. On a machine with no
display (no ``DISPLAY``), VTK's EGL render window is chosen before vtk loads, so rendering needs no X
server and prints no warning about one (set ``VTK_DEFAULT_OPENGL_WINDOW`` yourself to override).

What a sequence gets:

- one camera for the whole sequence, framed on the bounds of every frame (or given: a named view, or
  position, focal point and up), so nothing jitters;
- color by displacement magnitude with one range over the whole sequence and a labelled scalar bar;
- the force locator as overlays that can be switched off: the deformation sphere and the force sphere
  (wire or translucent) and an arrow along the force's direction; optionally the proxy grids as
  solved (their active nodes lifted to the surface, plus their displacement);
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
from typing import Any, Iterable, Sequence

import numpy as np

if not os.environ.get("DISPLAY") and "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ:
    os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"

import pyvista as pv  # noqa: E402

from ._errors import ProxygridError  # noqa: E402
from .scene import Frame, Scene  # noqa: E402

pv.OFF_SCREEN = True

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
OVERLAYS = ("spheres", "arrow", "grid")
SPHERE_STYLES = ("wire", "translucent")


@dataclass
class RenderSummary:
    """What a render did: images written, how many rendered and how many copied, seconds."""

    files: list[Path] = field(default_factory=list)
    rendered: int = 0
    copied: int = 0
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "files": [str(f) for f in self.files],
            "rendered": self.rendered,
            "copied": self.copied,
            "seconds": self.seconds,
        }


def _auto_view(directions: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """From the side the forces push from, 35 degrees off their mean direction, y (else z, x) up."""
    d = np.sum(directions, axis=0) if directions else np.zeros(3)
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
    tilt = math.radians(35.0)
    view = -math.cos(tilt) * d + math.sin(tilt) * up
    up = up * math.cos(tilt) + d * math.sin(tilt)
    return view, up


def _camera(bounds: np.ndarray, camera: Any, size: tuple[int, int], view_angle: float = 30.0, directions=()):
    """(position, focal point, up) for a named view framed on ``bounds``, or the camera as given."""
    if not isinstance(camera, str):
        try:
            pos, focal, up = (np.asarray(x, dtype=float).reshape(3) for x in camera)
        except (TypeError, ValueError):
            raise ProxygridError(
                f"camera={camera!r}: expected a view name {sorted(VIEWS)} or (position, focal point, up)"
            ) from None
        if not (np.isfinite(pos).all() and np.isfinite(focal).all() and np.isfinite(up).all()):
            raise ProxygridError(f"camera={camera!r}: must be finite")
        return [tuple(pos), tuple(focal), tuple(up)]
    if camera == "auto":
        direction, up = _auto_view(list(directions))
    elif camera not in VIEWS:
        raise ProxygridError(
            f"camera={camera!r}: expected 'auto', one of {sorted(VIEWS)} or (position, focal point, up)"
        )
    else:
        direction, up = (np.asarray(x, dtype=float) for x in VIEWS[camera])
        direction = direction / np.linalg.norm(direction)
    lo, hi = bounds[0], bounds[1]
    focal = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-12)
    # fit the bounding sphere in the narrower of the two view angles
    aspect = size[0] / size[1]
    half = math.radians(view_angle) / 2
    narrow = min(half, math.atan(math.tan(half) * aspect))
    distance = 1.05 * radius / math.sin(narrow)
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


def _write_png(plotter: pv.Plotter, target: Path) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".png", dir=target.parent)
    os.close(fd)
    try:
        from PIL import Image  # pyvista's own dependency

        plotter.render()
        image = plotter.screenshot(None, return_img=True)
        Image.fromarray(image).save(tmp, format="PNG", compress_level=1)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _copy_png(source: Path, target: Path) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".png", dir=target.parent)
    os.close(fd)
    try:
        shutil.copyfile(source, tmp)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def frame_path(out_dir: Path, name: str, number: int) -> Path:
    """``out_dir/<name>.0001.png`` (four digits at least)."""
    return Path(out_dir) / f"{name}.{number:04d}.png"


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
    cmap: str = "viridis",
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
        "auto" (default: from the side the forces push from, 35 degrees off their mean direction,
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

    Returns
    -------
    RenderSummary
        Files written, frames rendered and frames copied (unchanged from the one before), seconds.
        Each frame's ``stats["render"]`` says "rendered" or "copied".

    Notes
    -----
    With a Scene, the sequence is computed twice (once for the bounds and the color range, once to
    render) unless both ``camera`` (explicit) and ``clim`` are given; an iterable of frames is held
    in memory for the same reason.
    """
    t_start = time.perf_counter()
    width, height = (int(x) for x in size)
    if width <= 0 or height <= 0:
        raise ProxygridError(f"size={tuple(size)!r}: expected two positive integers (width, height)")
    bad = [o for o in overlays if o not in OVERLAYS]
    if bad:
        raise ProxygridError(f"overlays: unknown {bad[0]!r}; expected some of {OVERLAYS}")
    if sphere_style not in SPHERE_STYLES:
        raise ProxygridError(f"sphere_style={sphere_style!r}: expected one of {SPHERE_STYLES}")
    if clim is not None:
        clim = tuple(float(x) for x in clim)
        if len(clim) != 2 or not clim[0] < clim[1]:
            raise ProxygridError(f"clim={clim!r}: expected (low, high) with low < high")

    if isinstance(frames, Scene):
        scene = frames
        a = scene.start_frame if first is None else int(first)
        b = a + 48 if last is None else int(last)
        if b < a:
            raise ProxygridError(f"frames: last ({b}) comes before first ({a})")
        numbers = list(range(a, b + 1))

        def sequence() -> Iterable[Frame]:
            return scene.frames(a, b)

        need_pass = isinstance(camera, str) or clim is None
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
    out.mkdir(parents=True, exist_ok=True)
    targets = [frame_path(out, name, k) for k in numbers]
    if not overwrite:
        for t in targets:
            if t.exists():
                raise ProxygridError(f"{t}: exists (pass overwrite=True, or --overwrite, to replace it)")

    mesh = scene.mesh
    weld = mesh.weld_index
    faces = mesh.welded_faces
    from .prepared import prepared

    incidence = prepared(mesh).incidence.astype(float)
    rest_w = mesh.welded_vertices

    def welded(v: np.ndarray) -> np.ndarray:
        out_w = np.empty_like(rest_w)
        out_w[weld] = v
        return out_w

    lo, hi = rest_w.min(axis=0), rest_w.max(axis=0)
    top = 0.0
    if need_pass:
        for fr in sequence():
            v = fr.vertices
            lo, hi = np.minimum(lo, v.min(axis=0)), np.maximum(hi, v.max(axis=0))
            top = max(top, float(np.linalg.norm(fr.displacement, axis=1).max()))
    colors = clim if clim is not None else (0.0, top if top > 0 else 1.0)
    directions = []
    for f in scene.forces:
        keys = f.key_frames
        on = [k for k in keys if f.at(k).on]
        directions.append(f.at(on[0] if on else keys[0]).direction)
    cam = _camera(np.array([lo, hi]), camera, (width, height), directions=directions)

    plotter = pv.Plotter(off_screen=True, window_size=(width, height))
    # software GL (EGL with no GPU) pays dearly for multisampling: off unless asked for
    plotter.ren_win.SetMultiSamples(0)
    if anti_aliasing:
        plotter.enable_anti_aliasing("ssaa")
    plotter.set_background(background)
    poly = pv.PolyData(rest_w.copy(), faces=np.column_stack([np.full(len(faces), 3), faces]).ravel())
    poly.point_data["displacement"] = np.zeros(len(rest_w))
    if smooth_shading:
        poly.point_data.active_normals = _normals(rest_w, faces, incidence)
    actor = plotter.add_mesh(
        poly,
        scalars="displacement",
        clim=colors,
        cmap=cmap,
        show_edges=show_edges,
        show_scalar_bar=scalar_bar,
        scalar_bar_args={
            "title": "displacement",
            "vertical": True,
            "position_x": 0.88,
            "position_y": 0.2,
            "height": 0.6,
            "width": 0.06,
            "fmt": "%.3g",
            "color": "black" if background == "white" else "white",
        },
        smooth_shading=False,
        reset_camera=False,
    )
    if smooth_shading:
        actor.prop.interpolation = "gouraud"
    plotter.camera_position = cam

    summary = RenderSummary()
    drawn = _Overlays(plotter, overlays, sphere_style)
    label = None
    if frame_label:
        label = plotter.add_text(" ", position="upper_left", font_size=12,
                                 color="black" if background == "white" else "white", name="frame_label")
    prev_key = None
    prev_path: Path | None = None
    for fr, target in zip(sequence(), targets, strict=True):
        states = [f.at(fr.number) for f in scene.forces]
        key = (
            id(fr.vertices),
            tuple((tuple(s.center), tuple(s.direction), s.magnitude, s.force_radius, s.deform_radius) for s in states),
            "grid" in overlays and tuple(id(g) for g in fr.stats.get("grids", [])),
        )
        if prev_key is not None and key == prev_key and prev_path is not None:
            _copy_png(prev_path, target)
            fr.stats["render"] = "copied"
            summary.copied += 1
        else:
            v = welded(np.asarray(fr.vertices))
            poly.points[:] = v
            poly.point_data["displacement"][:] = np.linalg.norm(welded(np.asarray(fr.displacement)), axis=1)
            if smooth_shading:
                poly.point_data.active_normals[:] = _normals(v, faces, incidence)
            poly.Modified()
            drawn.update(states, fr)
            if label is not None:
                label.SetText(2, f"{name}  frame {fr.number}")  # corner 2: upper left
            plotter.camera_position = cam
            _write_png(plotter, target)
            fr.stats["render"] = "rendered"
            summary.rendered += 1
        summary.files.append(target)
        prev_key, prev_path = key, target
    plotter.close()
    summary.seconds = time.perf_counter() - t_start
    return summary


class _Overlays:
    """The overlay actors, made once and updated in place (new actors every frame would cost a
    shader compile each)."""

    def __init__(self, plotter: pv.Plotter, overlays: Sequence[str], style: str) -> None:
        self.plotter, self.overlays, self.style = plotter, overlays, style
        self.slots: dict[str, tuple[pv.PolyData, Any]] = {}

    def _slot(self, key: str, **kw) -> pv.PolyData:
        if key not in self.slots:
            poly = pv.PolyData()
            actor = self.plotter.add_mesh(
                pv.Sphere(radius=1e-9), name=key, reset_camera=False, pickable=False, render=False, **kw
            )
            poly = actor.mapper.dataset
            self.slots[key] = (poly, actor)
        poly, actor = self.slots[key]
        actor.SetVisibility(True)
        return poly

    def update(self, states, fr: Frame) -> None:
        for _, actor in self.slots.values():
            actor.SetVisibility(False)
        wire = self.style == "wire"
        for i, s in enumerate(states):
            if not s.on:
                continue
            if "spheres" in self.overlays:
                spheres = (("deform", s.deform_radius, "royalblue"), ("force", s.force_radius, "red"))
                for label, radius, color in spheres:
                    kw = {"style": "wireframe", "line_width": 1, "opacity": 0.5} if wire else {"opacity": 0.15}
                    poly = self._slot(f"{label}_sphere_{i}", color=color, **kw)
                    poly.copy_from(pv.Sphere(radius=radius, center=s.center, theta_resolution=32, phi_resolution=16))
            if "arrow" in self.overlays:
                length = s.deform_radius
                push = s.magnitude > 0
                start = np.asarray(s.center) - s.direction * (length if push else 0.0)
                direction = s.direction if push else -s.direction
                poly = self._slot(f"force_arrow_{i}", color="red")
                poly.copy_from(
                    pv.Arrow(start=start, direction=direction, scale=length, shaft_radius=0.03, tip_radius=0.08)
                )
        if "grid" in self.overlays:
            grids = fr.stats.get("grids", [])
            disp = fr.stats.get("grid_displacement", [])
            for j, (g, q) in enumerate(zip(grids, disp, strict=False)):
                lines = _grid_lines(g.node_rest, q, g.active)
                if lines is not None:
                    poly = self._slot(f"proxy_grid_{j}", color="black", line_width=1, opacity=0.6)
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
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target
