"""One call from a mesh to its deformed vertices under static forces (t -> infinity)."""

from __future__ import annotations

import time
from typing import Any, Sequence

import numpy as np

from . import budget
from ._errors import ProxygridError
from ._warn import emit
from .io.files import load_mesh
from .model import Force, Material, force_list
from .pipeline.run import GridOptions, check_forces_fit, static_path
from .registry import DEFAULT_PROJECTION, DEFAULT_REGION, ProjectionName, RegionName
from .pipeline.select import prepared
from .stats import DeformReport

__all__ = ["DeformReport", "deform"]


def _moved_copy(m: Any, result: Any) -> np.ndarray:
    """The loaded vertices plus the displacement, written only where the grids (or the pieces that
    follow them) moved something (no whole-mesh temporaries besides the copy returned)."""
    out = m.vertices.copy()
    if not result.grids:
        return out
    moved = result.moved(len(m.welded_vertices))
    rows = np.flatnonzero(moved if m.welds_to_itself else moved[m.weld_index])
    out[rows] += result.displacement_at(m.welded_rows(rows))
    return out


def deform(
    mesh: Any,
    forces: Sequence[Force],
    material: Material | None = None,
    resolution: int = 33,
    spacing: float | None = None,
    projection: ProjectionName = DEFAULT_PROJECTION,
    region: RegionName = DEFAULT_REGION,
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
        Filled with the grids built, the pieces skipped, seconds by stage and the warnings.

    Returns
    -------
    (n, 3) float
        The deformed vertices, in the input's vertex order.

    Warns
    -----
    ProxygridWarning
        For each thing the user must be told (also in ``report.warnings``): a force's region that
        catches no vertex, a piece not solved alone (a closed piece or an open sheet wholly inside
        the sphere, a piece no map can flatten, one too small for the grid, a layer on a larger
        piece) that was made to follow the solved surface it sits on or, with none near, left
        unmoved, a force radius beyond the deformation radius, a peak displacement beyond it.
    """
    options = GridOptions.checked(resolution, spacing, projection, region, u_axis)
    forces = force_list(forces, ProxygridError)
    budget.check_options(options, forces)  # before the mesh is read
    m = load_mesh(mesh)
    material = Material() if material is None else material
    if not isinstance(material, Material):
        raise ProxygridError(f"material: expected a proxygrid.Material, got {type(material).__name__}")
    check_forces_fit([f.kind for f in forces], region)
    mat = material.at(frame)
    report = DeformReport() if report is None else report
    before = len(report.warnings)
    with budget.memory_errors("deform"):
        result = static_path(prepared(m), [f.at(frame) for f in forces], mat.coefficients, mat.slopes, options,
                             report)
        t = time.perf_counter()
        out = _moved_copy(m, result)
    report.add_time("transfer", time.perf_counter() - t)
    emit(report.warnings[before:])
    return out
