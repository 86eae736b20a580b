"""The off-screen plotter of a rendered sequence: the mesh colored by displacement, its scalar bar,
a fixed camera and the overlays, drawn frame by frame.

The plotter is made off-screen. On a machine with no display (no ``DISPLAY``), VTK's EGL render
window is chosen while the plotter is made, so rendering needs no X server and prints no warning
about one (set ``VTK_DEFAULT_OPENGL_WINDOW`` yourself to override); the environment is left as it
was. pyvista is imported when a `Stage` is made.

Set up once: the plotter of a finished sequence is cleared and kept (`SPARE`), and the next
sequence of the same process draws in it, so only a process's first sequence pays for the render
window, its OpenGL context and the shaders (`warm_up` pays it ahead, off the critical path).

Lighting that shows shape: one key light above and to the left of the camera, a weak fill light from
the lower right, a little ambient light and a specular highlight (`LIGHTS`, `MATERIAL`), with smooth
shading from the deformed mesh's own normals: a dent shades as a dent even with no color map
(``color="none"``: the plain `PLAIN_COLOR`).
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Any, Iterator, Sequence

import numpy as np

from .camera import FRAME_WIDTH
from .options import RenderOptions
from .overlays import Overlays, Surface

__all__ = ["LIGHTS", "MATERIAL", "PLAIN_COLOR", "MeshView", "Stage", "frame_width", "headless", "warm_up"]

#: The environment variable VTK reads, when it makes a render window, to pick its kind.
WINDOW_VARIABLE = "VTK_DEFAULT_OPENGL_WINDOW"
#: The scalar bar's place and look, fractions of the picture.
SCALAR_BAR = {"vertical": True, "position_x": 0.86, "position_y": 0.18, "height": 0.64, "width": 0.035,
              "fmt": "%.3g", "n_labels": 5}
#: The lights, in the camera's frame (the camera at +z looking at the origin, y up): (position,
#: intensity). A key light from the upper left, raking (about 67 degrees off the line of sight, so
#: a dent's slopes shade apart), and a fill from near the camera, so that what faces it stays bright.
LIGHTS = (((-1.5, 0.8, 0.6), 0.9), ((0.5, -0.1, 1.0), 0.5))
#: The surface's reflectance: ambient, diffuse, specular, specular power (a broad highlight that a
#: dent bends).
MATERIAL = {"ambient": 0.1, "diffuse": 0.85, "specular": 0.45, "specular_power": 20.0}
#: The surface color with ``color="none"``: a light warm gray, like modelling clay.
PLAIN_COLOR = "#e4ded4"
#: Plotters kept for the next sequence (at most one).
SPARE: list[Any] = []


def frame_width(options: RenderOptions) -> float:
    """The fraction of the picture's width the model is framed in: FRAME_WIDTH beside the scalar bar."""
    return FRAME_WIDTH if options.scalar_bar and options.color == "displacement" else 1.0


def _new_plotter(size: Sequence[int]) -> Any:
    """An off-screen plotter, the kept one if there is one."""
    import pyvista as pv

    if SPARE:
        plotter = SPARE.pop()
        plotter.window_size = tuple(size)
        return plotter
    with headless():
        plotter = pv.Plotter(off_screen=True, window_size=tuple(size), lighting="none")
    # software GL (EGL with no GPU) pays dearly for multisampling: off unless asked for
    plotter.ren_win.SetMultiSamples(0)
    return plotter


def warm_up() -> None:
    """Make the render window, its OpenGL context and the shaders of a lit, colored mesh now, and
    keep the plotter for the next `Stage` (so its first frame costs about what a later one does)."""
    import pyvista as pv

    if SPARE:
        return
    plotter = _new_plotter((64, 64))
    sphere = pv.Sphere()
    sphere.point_data["s"] = sphere.points[:, 2]
    plotter.add_mesh(sphere, scalars="s", show_scalar_bar=False, **MATERIAL)
    plotter.render()
    plotter.screenshot(None, return_img=True)
    plotter.clear()
    SPARE.append(plotter)


class MeshView:
    """A scene's mesh as drawn: welded by position (seams closed), with its `Surface`.

    Parameters
    ----------
    mesh : proxygrid.Mesh
    """

    def __init__(self, mesh: Any) -> None:
        from ..pipeline.select import prepared

        prep = prepared(mesh)
        self.weld = mesh.weld_index
        self.surface = Surface(mesh.welded_vertices, mesh.welded_faces, prep.incidence.astype(float), prep.tree)

    def welded(self, v: np.ndarray) -> np.ndarray:
        """(n, 3) per-vertex values of the file's vertices, ``v``, on the welded vertices."""
        out = np.empty_like(self.surface.rest)
        out[self.weld] = v
        return out


@contextmanager
def headless() -> Iterator[None]:
    """While a render window is made: VTK's EGL window when there is no display and no choice."""
    if os.environ.get("DISPLAY") or WINDOW_VARIABLE in os.environ:
        yield
        return
    os.environ[WINDOW_VARIABLE] = "vtkEGLRenderWindow"
    try:
        yield
    finally:
        os.environ.pop(WINDOW_VARIABLE, None)


def _bar_arguments(height: int, color: str) -> dict[str, Any]:
    """``scalar_bar_args`` of the displacement's bar, its fonts a 36th of the picture's height."""
    font = max(8, round(height / 36))
    return {"title": "displacement", **SCALAR_BAR, "title_font_size": font, "label_font_size": font,
            "color": color}


class Stage:
    """A pyvista plotter showing ``view``'s mesh and its overlays, from one camera.

    Parameters
    ----------
    options : RenderOptions
        Checked.
    view : MeshView
    colors : (low, high)
        The displacement's color range.
    camera : [position, focal point, up]
        The camera (from `proxygrid.render.camera.camera_position`).
    text_color : str
        The scalar bar's text color.
    plotter : pyvista.Plotter, optional
        Draw in this plotter (an interactive window) instead of the off-screen one; `close` leaves
        it to its owner.
    """

    def __init__(self, options: RenderOptions, view: MeshView, colors: Sequence[float], camera: Any,
                 text_color: str, plotter: Any = None) -> None:

        self.options, self.view = options, view
        self.own = plotter is None
        self.plotter = _new_plotter(options.size) if plotter is None else plotter
        self.plotter.suppress_rendering = True  # a kept plotter would render at every actor added
        try:
            self._set_up(options, view, colors, camera, text_color)
        finally:
            self.plotter.suppress_rendering = False

    def _set_up(self, options: RenderOptions, view: MeshView, colors: Sequence[float], camera: Any,
                text_color: str) -> None:
        import pyvista as pv

        if options.anti_aliasing:
            self.plotter.enable_anti_aliasing("ssaa")
        self.plotter.set_background(options.background)
        for position, intensity in LIGHTS:
            self.plotter.add_light(pv.Light(position=position, focal_point=(0, 0, 0), intensity=intensity,
                                            light_type="camera light"))
        self.poly = self._add_mesh(colors, text_color)
        self.plotter.camera_position = camera
        self.plotter.camera.SetWindowCenter(0.0, 0.0)
        if frame_width(options) < 1 and isinstance(options.camera, str):
            # the mesh was framed in the left FRAME_WIDTH of the picture: center it there
            self.plotter.camera.SetWindowCenter(1.0 - FRAME_WIDTH, 0.0)
        self.overlays = Overlays(self.plotter, options.overlays, options.sphere_style, view.surface)

    def _add_mesh(self, colors: Sequence[float], text_color: str):
        """The mesh at rest, colored by displacement (with its scalar bar): its PolyData."""
        import pyvista as pv

        o, surface = self.options, self.view.surface
        rest, faces = surface.rest, surface.faces
        poly = pv.PolyData(rest.copy(), faces=np.column_stack([np.full(len(faces), 3), faces]).ravel())
        poly.point_data["displacement"] = np.zeros(len(rest))
        if o.smooth_shading:
            poly.point_data.active_normals = surface.normals(rest)
        colored = o.color == "displacement"
        look = ({"scalars": "displacement", "clim": colors, "cmap": o.cmap, "show_scalar_bar": o.scalar_bar,
                 "scalar_bar_args": _bar_arguments(o.size[1], text_color)} if colored else
                {"color": PLAIN_COLOR, "show_scalar_bar": False})
        actor = self.plotter.add_mesh(poly, show_edges=o.show_edges, smooth_shading=False, reset_camera=False,
                                      **MATERIAL, **look)
        if colored and o.scalar_bar:
            bar = self.plotter.scalar_bars["displacement"]
            bar.SetVerticalTitleSeparation(max(4, o.size[1] // 60))
            bar.UnconstrainedFontSizeOn()
        if o.smooth_shading:
            actor.prop.interpolation = "gouraud"
        self.actor = actor
        return poly

    def draw(self, fr: Any, states: Sequence[Any]) -> np.ndarray:
        """The (h, w, 3) uint8 picture of frame ``fr`` with the force states ``states``."""
        self.show(fr, states)
        self.plotter.render()
        return self.plotter.screenshot(None, return_img=True)

    def show(self, fr: Any, states: Sequence[Any]) -> None:
        """Put frame ``fr`` and the overlays of the force states ``states`` on the stage (not rendered)."""
        v = self.view.welded(np.asarray(fr.vertices))
        self.poly.points[:] = v
        self.poly.point_data["displacement"][:] = np.linalg.norm(self.view.welded(np.asarray(fr.displacement)), axis=1)
        normals = None
        if self.options.smooth_shading:
            normals = self.view.surface.normals(v)
            self.poly.point_data.active_normals[:] = normals
        self.poly.Modified()
        self.overlays.update(states, fr, v, normals)

    def close(self) -> None:
        """Clear the plotter and keep it for the next sequence (or free it, when one is kept)."""
        plotter, self.plotter = self.plotter, None
        if plotter is None or not self.own:
            return
        if SPARE or self.options.anti_aliasing:
            plotter.close()
            return
        plotter.clear()
        SPARE.append(plotter)
