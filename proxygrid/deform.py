"""One call from a mesh to its deformed vertices under static forces (t -> infinity)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from solver import Coefficients, static_solve

from ._errors import ProxygridError
from .model import Force, ForceState, Material
from .proxy import Projection, ProxyGrid, RegionKind, build_proxy
from .region import PreparedMesh, select_pieces
from .shapes import Shape, overlap
from .region import vertices_in_shapes

PROJECTIONS = ("conformal", "planar", "boundary-first")
REGIONS = ("sphere", "box")

#: The box region's patch is gathered from the ball around its square, this much wider.
BOX_BALL_MARGIN = 1.05


def check_options(resolution: Any, spacing: Any, projection: Any, region: Any, u_axis: Any) -> np.ndarray | None:
    """Validate the grid options; return u_axis as an array (or None)."""
    if spacing is None:
        if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 5:
            raise ProxygridError(f"resolution={resolution!r}: expected an integer >= 5 (nodes per side)")
    else:
        try:
            sp_value = float(spacing)
        except (TypeError, ValueError):
            raise ProxygridError(f"spacing={spacing!r}: expected a number > 0") from None
        if not math.isfinite(sp_value) or sp_value <= 0:
            raise ProxygridError(f"spacing={spacing!r}: expected a number > 0")
    if projection not in PROJECTIONS:
        raise ProxygridError(f"projection={projection!r}: expected one of {PROJECTIONS}")
    if region not in REGIONS:
        raise ProxygridError(f"region={region!r}: expected one of {REGIONS}")
    if u_axis is None:
        return None
    try:
        axis = np.asarray(u_axis, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ProxygridError(f"u_axis={u_axis!r}: expected a 3-vector") from None
    if axis.shape != (3,) or not np.isfinite(axis).all() or not np.any(axis):
        raise ProxygridError(f"u_axis={u_axis!r}: expected a finite, nonzero 3-vector")
    return axis


def shape_of(s: ForceState, scale: float = 1.0) -> Shape:
    """The deformation region of a force: its sphere, or for a line force its capsule."""
    a, b = s.segment
    return Shape(a, b, scale * float(s.deform_radius))


def group_forces(states: Sequence[ForceState]) -> list[list[int]]:
    """Indices of forces grouped so that forces whose deformation regions overlap share a group."""
    n = len(states)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    if n > 1 and all(s.end is None for s in states):
        c = np.array([s.center for s in states])
        r = np.array([s.deform_radius for s in states])
        close = np.linalg.norm(c[:, None] - c[None, :], axis=2) < r[:, None] + r[None, :]
        for i, j in zip(*np.nonzero(np.triu(close, 1)), strict=True):
            parent[find(int(i))] = find(int(j))
    elif n > 1:
        shapes = [shape_of(s) for s in states]
        for i in range(n):
            for j in range(i + 1, n):
                if overlap(shapes[i], shapes[j]):
                    parent[find(i)] = find(j)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def region_shapes(states: Sequence[ForceState], region: str) -> list[Shape]:
    """The shapes that gather a group's patch: the deformation spheres (capsules for line forces),
    or the box's circumball."""
    scale = math.sqrt(2.0) * BOX_BALL_MARGIN if region == "box" else 1.0
    return [shape_of(s, scale) for s in states]


@dataclass
class DeformReport:
    """What a deformation did: grids built, pieces skipped and why."""

    grids: list[ProxyGrid] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    #: welded indices of vertices inside a region that were left unmoved (closed or failed pieces)
    unmoved: list[np.ndarray] = field(default_factory=list)
    #: seconds by stage: region, projection, grid, solve, transfer
    timings: dict[str, float] = field(default_factory=dict)


def proxies_for(
    prep: PreparedMesh,
    states: Sequence[ForceState],
    *,
    resolution: int | None,
    spacing: float | None,
    projection: Projection,
    region: RegionKind,
    u_axis: np.ndarray | None,
    report: DeformReport,
    timings: dict[str, float] | None = None,
) -> list[ProxyGrid]:
    """Every proxy grid that a group of forces needs: one per piece of its region.

    With ``timings``, seconds are added under "region", "projection" and "grid".
    """
    start = time.perf_counter()
    if region == "box" and any(s.kind == "line" for s in states):
        raise ProxygridError("region='box' is the thesis's square around a point: line forces need region='sphere'")
    inside = vertices_in_shapes(prep, region_shapes(states, region))
    pieces = select_pieces(prep, inside)
    if timings is not None:
        timings["region"] = timings.get("region", 0.0) + (time.perf_counter() - start)
    grids = []
    for piece in pieces:
        if piece.enclosed and region == "sphere":
            report.skipped.append(
                f"a closed piece of {piece.vertices.size} vertices lies wholly inside the sphere: left unmoved"
            )
            report.unmoved.append(piece.vertices[piece.inside])
            continue
        try:
            grids.append(
                build_proxy(
                    prep,
                    piece,
                    list(states),
                    resolution=resolution,
                    spacing=spacing,
                    projection=projection,
                    region=region,
                    u_axis=u_axis,
                    timings=timings,
                )
            )
        except ProxygridError as err:
            report.skipped.append(f"a piece of {piece.vertices.size} vertices was not deformed: {err}")
            report.unmoved.append(piece.vertices[piece.inside])
    return grids


def deform(
    mesh: Any,
    forces: Sequence[Force],
    material: Material | None = None,
    resolution: int = 33,
    spacing: float | None = None,
    projection: Projection = "conformal",
    region: RegionKind = "sphere",
    u_axis: Any = None,
    *,
    frame: float = 1.0,
    report: DeformReport | None = None,
) -> np.ndarray:
    """The static deformation (t -> infinity) of a mesh under forces.

    Parameters
    ----------
    mesh : path, Mesh, trimesh.Trimesh, pyvista.PolyData or (vertices, faces)
    forces : list of Force
    material : Material, optional
        Default ``Material()``; only b, c, d and the slopes matter for the static solution.
    resolution : int
        Proxy-grid nodes per side (default 33).
    spacing : float, optional
        The grid spacing h instead of a resolution.
    projection : {"conformal", "planar", "boundary-first"}
        The (u,v) flattening of each region: least-squares conformal (default), the fitted plane
        (faster, for flat regions), or the boundary-first conformal map (lengths kept where the
        surface leaves the sphere: the same map whatever the mesh density, at some extra cost).
    region : {"sphere", "box"}
        The deformation sphere (default), or the thesis's square on the projection.
    u_axis : (3,) float, optional
        The 3D direction whose projection gives the grid's u direction; default the world axis
        (x, y or z) least aligned with the region's normal.
    frame : float
        The frame at which keyframed values are read.
    report : DeformReport, optional
        Filled with the grids built and the pieces skipped.

    Returns
    -------
    (n, 3) float
        The deformed vertices, in the input's vertex order.
    """
    from .mesh import load_mesh
    from .prepared import prepared

    m = load_mesh(mesh)
    axis = check_options(resolution, spacing, projection, region, u_axis)
    if isinstance(forces, Force):
        forces = [forces]
    for i, f in enumerate(forces):
        if not isinstance(f, Force):
            raise ProxygridError(f"forces[{i}]: expected a proxygrid.Force, got {type(f).__name__}")
    material = Material() if material is None else material
    if not isinstance(material, Material):
        raise ProxygridError(f"material: expected a proxygrid.Material, got {type(material).__name__}")
    mat = material.at(frame)
    c = mat.coefficients
    static = Coefficients(c.b, c.c, c.d, density=0.0, damping=0.0)
    report = DeformReport() if report is None else report
    prep = prepared(m)
    states = [f.at(frame) for f in forces]
    states = [s for s in states if s.on]
    disp = np.zeros_like(prep.vertices)
    for group in group_forces(states):
        group_states = [states[i] for i in group]
        for proxy in proxies_for(
            prep,
            group_states,
            resolution=None if spacing is not None else resolution,
            spacing=spacing,
            projection=projection,
            region=region,
            u_axis=axis,
            report=report,
            timings=report.timings,
        ):
            report.grids.append(proxy)
            load = proxy.load(group_states)
            if not load.any() and not any(mat.slopes):
                continue
            t0 = time.perf_counter()
            q = static_solve(
                load,
                proxy.h,
                static,
                slopes=mat.slopes,
                normal=proxy.normal,
                active=proxy.active,
                edge=proxy.edge_for(mat.slopes),
            )
            t1 = time.perf_counter()
            disp[proxy.moved] += proxy.W @ q.reshape(-1, 3)
            t = report.timings
            t["solve"] = t.get("solve", 0.0) + (t1 - t0)
            t["transfer"] = t.get("transfer", 0.0) + (time.perf_counter() - t1)
    t1 = time.perf_counter()
    out = m.vertices + m.unweld(disp)
    report.timings["transfer"] = report.timings.get("transfer", 0.0) + (time.perf_counter() - t1)
    return out
