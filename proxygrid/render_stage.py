"""The off-screen plotter of a rendered sequence: the mesh colored by displacement, its scalar bar,
a fixed camera and the overlays, drawn frame by frame.

The plotter is made off-screen. On a machine with no display (no ``DISPLAY``), VTK's EGL render
window is chosen while the plotter is made, so rendering needs no X server and prints no warning
about one (set ``VTK_DEFAULT_OPENGL_WINDOW`` yourself to override); the environment is left as it
was. pyvista is imported when a `Stage` is made.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Any, Iterator, Sequence

import numpy as np

from .render_camera import FRAME_WIDTH
from .render_options import RenderOptions
from .render_overlays import Overlays, Surface

__all__ = ["MeshView", "Stage"]

#: The environment variable VTK reads, when it makes a render window, to pick its kind.
WINDOW_VARIABLE = "VTK_DEFAULT_OPENGL_WINDOW"
#: The scalar bar's place and look, fractions of the picture.
SCALAR_BAR = {"vertical": True, "position_x": 0.86, "position_y": 0.18, "height": 0.64, "width": 0.035,
              "fmt": "%.3g", "n_labels": 5}


class MeshView:
    """A scene's mesh as drawn: welded by position (seams closed), with its `Surface`.

    Parameters
    ----------
    mesh : proxygrid.Mesh
    """

    def __init__(self, mesh: Any) -> None:
        from .select import prepared

        prep = prepared(mesh)
        self.weld = mesh.weld_index
        self.surface = Surface(mesh.welded_vertices, mesh.welded_faces, prep.incidence.astype(float), prep.tree)

    def welded(self, v: np.ndarray) -> np.ndarray:
        """(n, 3) per-vertex values of the file's vertices, ``v``, on the welded vertices."""
        out = np.empty_like(self.surface.rest)
        out[self.weld] = v
        return out


@contextmanager
def _headless() -> Iterator[None]:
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
        The camera (from `proxygrid.render_camera.camera_position`).
    text_color : str
        The scalar bar's text color.
    """

    def __init__(self, options: RenderOptions, view: MeshView, colors: Sequence[float], camera: Any,
                 text_color: str) -> None:
        import pyvista as pv

        self.options, self.view = options, view
        with _headless():
            self.plotter = pv.Plotter(off_screen=True, window_size=options.size)
        # software GL (EGL with no GPU) pays dearly for multisampling: off unless asked for
        self.plotter.ren_win.SetMultiSamples(0)
        if options.anti_aliasing:
            self.plotter.enable_anti_aliasing("ssaa")
        self.plotter.set_background(options.background)
        self.poly = self._add_mesh(colors, text_color)
        self.plotter.camera_position = camera
        if options.scalar_bar and isinstance(options.camera, str):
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
        actor = self.plotter.add_mesh(
            poly, scalars="displacement", clim=colors, cmap=o.cmap, show_edges=o.show_edges,
            show_scalar_bar=o.scalar_bar, scalar_bar_args=_bar_arguments(o.size[1], text_color),
            smooth_shading=False, reset_camera=False,
        )
        if o.scalar_bar:
            bar = self.plotter.scalar_bars["displacement"]
            bar.SetVerticalTitleSeparation(max(4, o.size[1] // 60))
            bar.UnconstrainedFontSizeOn()
        if o.smooth_shading:
            actor.prop.interpolation = "gouraud"
        return poly

    def draw(self, fr: Any, states: Sequence[Any]) -> np.ndarray:
        """The (h, w, 3) uint8 picture of frame ``fr`` with the force states ``states``."""
        v = self.view.welded(np.asarray(fr.vertices))
        self.poly.points[:] = v
        self.poly.point_data["displacement"][:] = np.linalg.norm(self.view.welded(np.asarray(fr.displacement)), axis=1)
        if self.options.smooth_shading:
            self.poly.point_data.active_normals[:] = self.view.surface.normals(v)
        self.poly.Modified()
        self.overlays.update(states, fr, v)
        self.plotter.render()
        return self.plotter.screenshot(None, return_img=True)

    def close(self) -> None:
        """Free the plotter."""
        self.plotter.close()
