"""The interactive view: ``proxygrid view MESH [scene.toml]``, a pyvista window that plays a scene
and places forces where the user clicks on the surface.

- space plays or pauses the scene at its fps, the left and right arrow keys step a frame;
- a click (a left press and release without a drag; a drag turns the camera) on the surface moves
  the current force there (the last one placed or moved, at first the scene's first), pushing
  into the surface along its normal; with shift held, or when there is no force yet, it places a
  new one (deformation radius NEW_DEFORM_RADIUS of the model's size, a static peak of NEW_PEAK of
  that radius, ramped up, held and released). Each pick prints the point, the normal and the
  force's ``[[force]]`` block, and the scene starts again from its first frame;
- `Viewer.save` writes the whole scene (the scene file's other settings kept) to a scene file that
  ``proxygrid run`` runs.

The picking is `pick_surface` (and `Viewer.pick`): screen coordinates in, the surface point and
its normal out, so it runs without a mouse. The drawing is the off-screen renderer's own
(`proxygrid.render.stage.Stage`): the same lights, colors and overlays. pyvista is imported when a
`Viewer` is made; `display_problem` says, without it, why no window can open.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import sys
import tomllib
from pathlib import Path
from typing import Any, NamedTuple, TextIO

import numpy as np

from .._errors import ProxygridError
from ..registry import FORCE_KINDS
from ..scene.scenefile_write import force_table, relative_path, save_scene_document, value_text

__all__ = ["DEFAULT_FRAMES", "Pick", "Viewer", "display_problem", "pick_surface"]

#: A new force: its deformation radius as a fraction of the model's bounding-box diagonal, its force
#: radius as a fraction of that, and its static peak displacement as a fraction of the deformation radius.
NEW_DEFORM_RADIUS, NEW_FORCE_RADIUS, NEW_PEAK = 0.12, 1 / 3, 0.15
#: A new force's magnitude keyframes, in frames after the first: off, on, held, released.
NEW_RAMP = (0, 6, 30, 36)
#: The frames of a mesh viewed without a scene file (or of a scene file that sets none).
DEFAULT_FRAMES = (1, 48)
#: A new scene's material: a plate that wobbles a little and settles.
NEW_MATERIAL = {"density": 1.0, "damping": 6.0}
#: A press and a release at most this many pixels apart are a click (more is a drag).
CLICK_SLOP = 3
#: Significant digits of a picked center and direction (far finer than a pixel).
PICK_DIGITS = 6
#: The help line at the bottom of the window.
HELP = "space: play/pause   left/right: step   click: move the force   shift+click: add a force"


class Pick(NamedTuple):
    """A point picked on the surface as shown."""

    point: np.ndarray  #: (3,) the surface point under the screen position
    normal: np.ndarray  #: (3,) the unit outward normal there (the mesh's interpolated vertex normals)
    face: int  #: the triangle of the welded mesh
    weights: np.ndarray  #: (3,) the point's barycentric weights in it


def pick_surface(renderer: Any, actor: Any, faces: np.ndarray, normals: np.ndarray, x: float,
                 y: float) -> Pick | None:
    """The surface point of ``actor`` under display position (x, y), or None when it misses.

    Parameters
    ----------
    renderer : vtkRenderer
    actor : vtkActor
        The mesh's actor; only it is picked (not the overlays).
    faces : (m, 3) int
        The triangles the actor shows, in its cell order.
    normals : (n, 3) float
        Unit vertex normals of the points the actor shows.
    x, y : float
        Display coordinates: pixels from the window's lower left corner.
    """
    from vtkmodules.vtkRenderingCore import vtkCellPicker

    picker = vtkCellPicker()
    picker.SetTolerance(1e-6)
    picker.PickFromListOn()
    picker.AddPickList(actor)
    if not picker.Pick(float(x), float(y), 0.0, renderer) or picker.GetCellId() < 0:
        return None
    face = int(picker.GetCellId())
    r, s, _ = picker.GetPCoords()
    weights = np.array([1.0 - r - s, r, s])
    n = weights @ normals[faces[face]]
    length = np.linalg.norm(n)
    return Pick(np.array(picker.GetPickPosition()), n / length if length > 0 else n, face, weights)


def display_problem() -> str | None:
    """Why no window can open here (one line), or None: no ``DISPLAY`` on an X11 system, or one
    that cannot be opened (checked with libX11 when it is there)."""
    if sys.platform in ("darwin", "win32"):
        return None
    display = os.environ.get("DISPLAY")
    if not display:
        return ("no display: DISPLAY is not set, and the interactive view needs a screen (run it in a desktop "
                "session or under Xvfb; proxygrid run --render writes images without one)")
    try:
        x11 = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
    except OSError:
        return None  # cannot check: let VTK try
    x11.XOpenDisplay.restype, x11.XOpenDisplay.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
    handle = x11.XOpenDisplay(display.encode())
    if not handle:
        return f"no display: cannot open DISPLAY={display} (is the X server running?)"
    x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
    x11.XCloseDisplay(handle)
    return None


def _digits(v: Any) -> list[float]:
    return [float(f"{float(c):.{PICK_DIGITS}g}") + 0.0 for c in np.asarray(v, dtype=float)]


def _shifted(value: Any, offset: np.ndarray) -> Any:
    """A (keyframed) point moved by ``offset``."""
    if isinstance(value, dict):
        return {k: _digits(np.asarray(v, dtype=float) + offset) for k, v in value.items()}
    return _digits(np.asarray(value, dtype=float) + offset)


class Viewer:
    """An interactive window on a mesh, or on a scene file's scene with ``mesh`` as its mesh.

    Parameters
    ----------
    mesh : path
        The mesh file.
    scene_file : path, optional
        A scene file: its material, forces, frames, grid and [render] settings.
    size : (width, height)
        The window, pixels.
    up : str, optional
        The model's up axis (`proxygrid.render.options.UP_CHOICES`).
    save : path, optional
        Written (`save`) after every pick and when the window closes.
    off_screen : bool
        No window (for scripts; the picking works the same).
    out : text stream
        Where picks are printed (default stdout).
    """

    def __init__(self, mesh: str | os.PathLike, scene_file: str | os.PathLike | None = None, *,
                 size: tuple[int, int] = (1024, 768), up: str | None = None,
                 save: str | os.PathLike | None = None, off_screen: bool = False, out: TextIO | None = None) -> None:
        from ..io.files import load_mesh
        from ..model import Material
        from ..scene.scenefile import read_scene_file

        self.spec = read_scene_file(scene_file) if scene_file is not None else None
        self.doc: dict[str, Any] = tomllib.loads(self.spec.path.read_text("utf-8")) if self.spec else {}
        self.mesh_path = Path(mesh)
        self.mesh = load_mesh(self.mesh_path)
        self.material = self.spec.material if self.spec else Material(**NEW_MATERIAL)
        self.scene_options = dict(self.spec.options) if self.spec else {}
        self.first, self.last = (self.spec.frames if self.spec and self.spec.frames else DEFAULT_FRAMES)
        self.forces = list(self.spec.forces) if self.spec else []
        self.current = 0 if self.forces else None
        self.save_path = None if save is None else Path(save)
        self.out = sys.stdout if out is None else out
        self.number, self.playing, self._timer, self._down = self.first, False, None, None
        render = {**(self.spec.render if self.spec else {}), "size": tuple(size), "frame_label": False}
        if up is not None:
            render["up"] = up
        self._open(render, off_screen)

    # ------------------------------------------------------------------------------------------
    # the window

    def _open(self, render: dict[str, Any], off_screen: bool) -> None:
        import pyvista as pv

        from .frames import check_options
        from .camera import camera_position, first_on, force_offset, model_up, push_directions
        from .options import RenderOptions
        from .overlays import overlay_reach
        from .pictures import text_color
        from .stage import MeshView, Stage, frame_width, headless

        options = check_options(RenderOptions(**render))
        self.view = MeshView(self.mesh)
        rest = self.view.surface.rest
        self._build_scene()
        states = [f.at(first_on(f)) for f in self.forces]
        points = np.concatenate([rest, *(p for s in states for p in overlay_reach(s, options.overlays,
                                                                                 self.view.surface))])
        camera = camera_position(points, options.camera, options.size,
                                 directions=push_directions(self.forces, self.view.surface),
                                 offset=force_offset(self.forces, rest),
                                 up=model_up(rest, options.up), width=frame_width(options))
        with headless() if off_screen else contextlib.nullcontext():
            self.plotter = pv.Plotter(off_screen=off_screen, window_size=options.size, lighting="none",
                                      title=f"proxygrid view {self.mesh_path.name}")
        self.stage = Stage(options, self.view, (0.0, 1.0), camera, text_color(options.background),
                           plotter=self.plotter)
        self.ink = text_color(options.background)
        self.top = 0.0
        self.plotter.add_text(HELP, position="lower_left", font_size=9, color=self.ink, name="help")
        self.plotter.add_key_event("space", self.toggle_play)
        self.plotter.add_key_event("Right", lambda: self.step(1))
        self.plotter.add_key_event("Left", lambda: self.step(-1))
        self.plotter.iren.add_observer("LeftButtonPressEvent", self._press)
        self.plotter.iren.add_observer("LeftButtonReleaseEvent", self._release)
        self.plotter.iren.add_observer("TimerEvent", self._tick)
        self.go(self.first)

    def show(self) -> None:
        """Open the window and run it until it is closed (then save, when asked)."""
        self.plotter.show(auto_close=False)
        self.close()

    def open(self) -> None:
        """Open the window and draw it without waiting (for scripts and tests)."""
        self.plotter.show(interactive=False, auto_close=False)
        self.plotter.render()

    def screenshot(self) -> np.ndarray:
        """The window's (h, w, 3) uint8 picture."""
        self.plotter.render()
        return self.plotter.screenshot(None, return_img=True)

    def close(self) -> None:
        """Save (when asked) and close the window."""
        if self.save_path is not None:
            self.save(self.save_path)
        self.plotter.close()

    def display_position(self, point: Any) -> tuple[float, float]:
        """The display coordinates (pixels from the lower left) of a 3D point."""
        renderer = self.plotter.renderer
        renderer.SetWorldPoint(*map(float, point), 1.0)
        renderer.WorldToDisplay()
        x, y, _ = renderer.GetDisplayPoint()
        return x, y

    # ------------------------------------------------------------------------------------------
    # frames

    def _build_scene(self) -> None:
        from ..scene.scene import Scene

        self.scene = Scene(self.mesh, material=self.material, forces=self.forces, **self.scene_options)
        self._frames = self.scene.frames(self.first, self.last)
        self.cache: list[Any] = []

    def frame(self, number: int) -> Any:
        """Frame ``number`` of the scene (computed once, then kept)."""
        k = number - self.first
        while len(self.cache) <= k:
            self.cache.append(next(self._frames))
        return self.cache[k]

    def go(self, number: int) -> None:
        """Show frame ``number`` (held within the scene's frames)."""
        self.number = min(max(int(number), self.first), self.last)
        fr = self.frame(self.number)
        peak = float(np.linalg.norm(fr.displacement, axis=1).max()) if len(fr.displacement) else 0.0
        if peak > self.top and self.stage.options.color == "displacement":
            self.top = peak
            self.stage.actor.mapper.scalar_range = (0.0, peak)
        self.stage.show(fr, [f.at(self.number) for f in self.forces])
        self.plotter.add_text(f"{self.mesh_path.name}   frame {self.number}", position="upper_left", font_size=12,
                              color=self.ink, name="frame", render=False)
        self.plotter.render()

    def step(self, k: int = 1) -> None:
        """Step ``k`` frames (past the last one while playing: back to the first)."""
        n = self.number + k
        if self.playing and n > self.last:
            n = self.first
        self.go(n)

    def toggle_play(self) -> None:
        """Play the scene at its fps, or pause it."""
        self.playing = not self.playing
        iren = self.plotter.iren
        if self.playing and self._timer is None and iren is not None:
            self._timer = iren.create_timer(max(1, round(1000 / self.scene.fps)))
        elif not self.playing and self._timer is not None:
            iren.interactor.DestroyTimer(self._timer)
            self._timer = None

    def _tick(self, *_: Any) -> None:
        if self.playing:
            self.step(1)

    # ------------------------------------------------------------------------------------------
    # picking and placing

    def pick(self, x: float, y: float) -> Pick | None:
        """The surface point and normal under display position (x, y) (pixels from the lower left)."""
        points = np.asarray(self.stage.poly.points)
        return pick_surface(self.plotter.renderer, self.stage.actor, self.view.surface.faces,
                            self.view.surface.normals(points), x, y)

    def _press(self, *_: Any) -> None:
        self._down = self.plotter.iren.interactor.GetEventPosition()

    def _release(self, *_: Any) -> None:
        # pyvista observes a release on the interactor style (the interactor swallows it): read the
        # position from the interactor itself
        iren = self.plotter.iren.interactor
        down, self._down = self._down, None
        x, y = iren.GetEventPosition()
        if down is not None and max(abs(x - down[0]), abs(y - down[1])) <= CLICK_SLOP:
            self.click(x, y, add=bool(iren.GetShiftKey()))

    def click(self, x: float, y: float, add: bool = False) -> Pick | None:
        """A click at (x, y): move the current force there (``add``: place a new one); the pick."""
        hit = self.pick(x, y)
        if hit is None:
            print("proxygrid view: the click missed the surface", file=self.out, flush=True)
            return None
        self.place(hit, add=add)
        return hit

    def place(self, hit: Pick, add: bool = False) -> Any:
        """Move the current force to the rest-surface point of ``hit`` (or place a new force there),
        pushing into the surface; print it, restart the scene, save when asked. The force."""
        surface = self.view.surface
        corners = surface.faces[hit.face]
        center = np.asarray(_digits(hit.weights @ surface.rest[corners]))
        n = hit.weights @ surface.normals()[corners]
        normal = np.asarray(_digits(n / np.linalg.norm(n)))
        force = self._new_force(center, normal) if add or self.current is None else self._moved(center, normal)
        if add or self.current is None:
            self.forces.append(force)
            self.current = len(self.forces) - 1
        else:
            self.forces[self.current] = force
        lines = ["[[force]]", *(f"{k} = {value_text(v)}" for k, v in force_table(force).items())]
        print(f"proxygrid view: picked center {value_text(list(center))}, normal {value_text(list(normal))}",
              *lines, sep="\n", file=self.out, flush=True)
        self._build_scene()
        self.go(self.first)
        if self.save_path is not None:
            self.save(self.save_path)
        return force

    def _moved(self, center: np.ndarray, normal: np.ndarray) -> Any:
        from ..model import Force

        f = self.forces[self.current]
        offset = center - np.asarray(f.at(self.number).center, dtype=float)
        uses = FORCE_KINDS[f.kind].uses_direction
        return Force(center=list(center), direction=list(-normal) if uses else None, magnitude=f.magnitude,
                     force_radius=f.force_radius, deform_radius=f.deform_radius, kind=f.kind,
                     end=None if f.end is None else _shifted(f.end, offset))

    def _new_force(self, center: np.ndarray, normal: np.ndarray) -> Any:
        """A force at ``center`` pushing along -``normal``, its magnitude set so its static peak is
        NEW_PEAK of its deformation radius (a static solve; the deformation is linear in it)."""
        from ..deform import deform
        from ..model import Force

        rest = self.view.surface.rest
        radius = float(f"{NEW_DEFORM_RADIUS * np.linalg.norm(np.ptp(rest, axis=0)):.3g}")
        shape = {"center": list(center), "direction": list(-normal),
                 "force_radius": float(f"{radius * NEW_FORCE_RADIUS:.3g}"), "deform_radius": radius}
        keys = {k: v for k, v in self.scene_options.items() if k in ("resolution", "spacing", "projection", "u_axis")}
        moved = deform(self.mesh, [Force(magnitude=1.0, **shape)], self.material, **keys) - self.mesh.vertices
        peak = float(np.abs(moved).max())
        magnitude = float(f"{NEW_PEAK * radius / peak:.3g}") if peak > 0 else 1.0
        ramp = {self.first + k: (0.0 if i in (0, 3) else magnitude) for i, k in enumerate(NEW_RAMP)}
        return Force(magnitude=ramp, **shape)

    # ------------------------------------------------------------------------------------------
    # saving

    def document(self, path: Path) -> dict[str, Any]:
        """The scene file's TOML document for ``path``: the scene file's own (if any), with this
        mesh, these forces and paths relative to ``path``'s folder."""
        doc = dict(self.doc)
        folder = Path(path).parent
        doc["mesh"] = relative_path(self.mesh_path, folder)
        doc.setdefault("frames", [self.first, self.last])
        if self.spec is None:
            doc["material"] = dict(NEW_MATERIAL)
        output = dict(doc.get("output", {}))
        if self.spec is not None and self.spec.output.dir is not None:
            output["dir"] = relative_path(self.spec.output.dir, folder)
        else:
            output.setdefault("dir", f"{self.mesh_path.stem}-frames")
        doc["output"] = output
        doc["force"] = [force_table(f) for f in self.forces]
        return doc

    def save(self, path: str | os.PathLike) -> Path:
        """Write the scene, as it now is, to the scene file ``path`` (atomically)."""
        path = Path(path)
        if self.spec is not None and path.resolve() == self.spec.path.resolve():
            raise ProxygridError(f"{path}: is the scene file read; save to another file")
        return save_scene_document(path, self.document(path))
