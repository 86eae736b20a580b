"""The force locator drawn over a rendered mesh: spheres or capsules, arrows, proxy grids.

How a force is drawn follows its kind's entry in `proxygrid.registry.FORCE_KINDS`: its shape
(``module.shape``) gives the segment its spheres sit on (capsules for a kind that ``needs_end``);
a kind ``along_normal`` gets a few small arrows along the surface's normal around the center (out
for a push, in for a suck), any other one arrow along its direction at the segment's midpoint.
pyvista is imported by the functions that draw.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .._tolerances import CAPSULE_LENGTH_TOL, PLACEHOLDER_RADIUS
from ..registry import FORCE_KINDS
from ..topology import vertex_normals

__all__ = ["Overlays", "Surface", "overlay_reach", "radial_spots", "segment", "sphere_points"]

#: The force arrow: its length in deformation radii, and shaft radius, tip radius and tip length in
#: arrow lengths.
ARROW = {"length": 1.0, "shaft_radius": 0.03, "tip_radius": 0.1, "tip_length": 0.28}
#: The arrows of a force along the normal: one at the center and RADIAL_ARROWS on a ring
#: RADIAL_RING force radii out, each RADIAL_LENGTH deformation radii long.
RADIAL_ARROWS, RADIAL_RING, RADIAL_LENGTH = 6, 0.7, 0.6
#: Their shape, in arrow lengths.
RADIAL_ARROW = {"shaft_radius": 0.06, "tip_radius": 0.18, "tip_length": 0.4, "shaft_resolution": 8,
                "tip_resolution": 12}
#: The deformation and force spheres: (label, radius attribute, color, resolution, wire opacity,
#: translucent opacity).
SPHERES = (("deform", "deform_radius", "dimgray", 24, 0.45, 0.12),
           ("force", "force_radius", "red", 16, 0.7, 0.3))


#: Points on the unit sphere (a Fibonacci spiral) whose scaled copies stand for a sphere overlay when
#: the camera is framed: its silhouette from any side stays within a few per cent of their hull.
SPHERE_SAMPLES = 96


def sphere_points(n: int = SPHERE_SAMPLES) -> np.ndarray:
    """(n, 3) points spread evenly over the unit sphere."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = np.pi * (1 + 5**0.5) * k
    r = np.sqrt(1 - z**2)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


class Surface:
    """The mesh the overlays sit on: its vertices near a point, its normals in a frame.

    Parameters
    ----------
    rest : (n, 3) float
        The welded rest vertices.
    faces : (m, 3) int
    incidence : (n, m) sparse float
        Vertex-to-face incidence (for `proxygrid.topology.vertex_normals`).
    tree : scipy.spatial.cKDTree
        Of ``rest``.
    """

    def __init__(self, rest: np.ndarray, faces: np.ndarray, incidence: Any, tree: Any) -> None:
        self.rest, self.faces, self.incidence, self.tree = rest, faces, incidence, tree
        self._rest_normals: np.ndarray | None = None  # made when first asked: the rest mesh does not change

    def near(self, center: np.ndarray, radius: float) -> np.ndarray:
        """The rest vertices within ``radius`` of ``center``, or the nearest one if none is."""
        idx = np.asarray(self.tree.query_ball_point(np.asarray(center, dtype=float), radius), dtype=np.int64)
        return idx if idx.size else np.atleast_1d(np.asarray(self.tree.query(center)[1], dtype=np.int64))

    def normals(self, vertices: np.ndarray | None = None) -> np.ndarray:
        """(n, 3) unit vertex normals of the rest mesh (computed once), or of the same faces on ``vertices``."""
        if vertices is not None:
            return vertex_normals(vertices, self.faces, incidence=self.incidence)
        if self._rest_normals is None:
            self._rest_normals = vertex_normals(self.rest, self.faces, incidence=self.incidence)
        return self._rest_normals

    def mean_normal(self, center: np.ndarray, radius: float, normals: np.ndarray | None = None) -> np.ndarray:
        """The outward normal of the surface around ``center`` (the mean of the vertex normals there)."""
        n = (self.normals() if normals is None else normals)[self.near(center, radius)].sum(axis=0)
        length = np.linalg.norm(n)
        return n / length if length > 0 else np.array([0.0, 0.0, 1.0])


def segment(s: Any) -> tuple[np.ndarray, np.ndarray]:
    """(a, b): the segment force state ``s`` acts along, from its kind's shape (a == b for a point)."""
    shape = FORCE_KINDS[s.kind].module.shape(s)
    return shape.a, shape.b


def capsule(a: np.ndarray, b: np.ndarray, radius: float, resolution: int):
    """The points within ``radius`` of the segment a-b: a capsule (a sphere when a == b)."""
    import pyvista as pv

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length <= CAPSULE_LENGTH_TOL * radius:
        return pv.Sphere(radius=radius, center=a, theta_resolution=resolution, phi_resolution=resolution // 2)
    return pv.Capsule(center=(a + b) / 2, direction=axis / length, radius=radius, cylinder_length=length,
                      resolution=resolution)


def arrow(s: Any, at: np.ndarray):
    """The force's arrow along its direction: a push ends on the force region at ``at``, pointing
    into it; a pull starts there."""
    import pyvista as pv

    length = ARROW["length"] * s.deform_radius
    push = s.magnitude > 0
    direction = np.asarray(s.direction) if push else -np.asarray(s.direction)
    gap = s.force_radius
    start = np.asarray(at) - direction * (length + gap if push else -gap)
    return pv.Arrow(start=start, direction=direction, scale=length, shaft_radius=ARROW["shaft_radius"],
                    tip_radius=ARROW["tip_radius"], tip_length=ARROW["tip_length"], shaft_resolution=16,
                    tip_resolution=24)


def radial_spots(s: Any, surface: Surface, vertices: np.ndarray,
                 normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Where the arrows of a force along the normal stand: (starts (k, 3), unit directions (k, 3), length).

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


def overlay_reach(s: Any, overlays: Sequence[str], surface: Surface) -> list[np.ndarray]:
    """Points the overlays of force state ``s`` reach (for framing the camera)."""
    reach = []
    ends = segment(s)
    if "spheres" in overlays:
        reach += [np.asarray(e) + s.deform_radius * sphere_points() for e in ends]
    if "arrow" in overlays:
        if FORCE_KINDS[s.kind].along_normal:
            n = surface.mean_normal(s.center, s.force_radius)
            reach.append(np.asarray(s.center)[None, :] + RADIAL_LENGTH * s.deform_radius * n)
        else:
            at = (ends[0] + ends[1]) / 2
            length = ARROW["length"] * s.deform_radius + s.force_radius
            reach.append(at[None, :] - np.sign(s.magnitude) * length * np.asarray(s.direction))
    return reach


def grid_lines(rest: np.ndarray, q: np.ndarray, active: np.ndarray):
    """Lines between neighbouring active nodes of a proxy grid at their displaced rest positions
    (a pyvista PolyData), or None when no two are neighbours."""
    import pyvista as pv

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


class Overlays:
    """The overlay actors of a plotter, made once and updated in place (new actors every frame
    would cost a shader compile each).

    Parameters
    ----------
    plotter : pyvista.Plotter
    overlays : subset of `proxygrid.render.options.OVERLAYS`
    style : {"wire", "translucent"}
        How the spheres are drawn.
    surface : Surface
    """

    def __init__(self, plotter: Any, overlays: Sequence[str], style: str, surface: Surface) -> None:
        self.plotter, self.overlays, self.style, self.surface = plotter, overlays, style, surface
        self.slots: dict[str, tuple[Any, Any]] = {}

    def _slot(self, key: str, **kw: Any):
        """The shown dataset of actor ``key``, made on first use with the ``add_mesh`` keywords."""
        if key not in self.slots:
            import pyvista as pv

            actor = self.plotter.add_mesh(
                pv.Sphere(radius=PLACEHOLDER_RADIUS), name=key, reset_camera=False, pickable=False, render=False,
                **kw,
            )
            self.slots[key] = (actor.mapper.dataset, actor)
        poly, actor = self.slots[key]
        actor.SetVisibility(True)
        return poly

    def update(self, states: Sequence[Any], fr: Any, vertices: np.ndarray, normals: np.ndarray | None = None) -> None:
        """Show the overlays of the force states ``states`` on frame ``fr`` (``vertices``: its welded
        vertex positions; ``normals``: their vertex normals where the caller has them already)."""
        for _, actor in self.slots.values():
            actor.SetVisibility(False)
        for i, s in enumerate(states):
            if not s.on:
                continue
            a, b = segment(s)
            if "spheres" in self.overlays:
                self._spheres(i, s, a, b)
            if "arrow" not in self.overlays:
                continue
            if FORCE_KINDS[s.kind].along_normal:
                if normals is None:
                    normals = self.surface.normals(vertices)
                self._normal_arrows(i, s, vertices, normals)
            else:
                self._slot(f"force_arrow_{i}", color="red").copy_from(arrow(s, (a + b) / 2))
        if "grid" in self.overlays:
            self._grids(fr)

    def _spheres(self, i: int, s: Any, a: np.ndarray, b: np.ndarray) -> None:
        """The deformation and force spheres (capsules around a segment) of force ``i``."""
        wire = self.style == "wire"
        shape = "capsule" if FORCE_KINDS[s.kind].needs_end else "ball"
        for label, radius, color, resolution, wire_opacity, opacity in SPHERES:
            kw = {"style": "wireframe", "line_width": 1, "opacity": wire_opacity} if wire else {"opacity": opacity}
            poly = self._slot(f"{label}_{shape}_{i}", color=color, lighting=not wire, **kw)
            poly.copy_from(capsule(a, b, getattr(s, radius), resolution))

    def _normal_arrows(self, i: int, s: Any, vertices: np.ndarray, normals: np.ndarray) -> None:
        """The small arrows along the surface's normal of force ``i``."""
        import pyvista as pv

        starts, directions, length = radial_spots(s, self.surface, vertices, normals)
        arrows = [pv.Arrow(start=p, direction=d, scale=length, **RADIAL_ARROW)
                  for p, d in zip(starts, directions, strict=True)]
        poly = self._slot(f"normal_arrows_{i}", color="red")
        poly.copy_from(pv.merge(arrows) if len(arrows) > 1 else arrows[0])

    def _grids(self, fr: Any) -> None:
        """The proxy grids of frame ``fr`` as solved."""
        grids = fr.stats.get("grids", [])
        disp = fr.stats.get("grid_displacement", [])
        for j, (g, q) in enumerate(zip(grids, disp, strict=False)):
            lines = grid_lines(g.node_rest, q, g.active)
            if lines is not None:
                poly = self._slot(f"proxy_grid_{j}", color="black", line_width=1, opacity=0.5, lighting=False)
                poly.copy_from(lines)
