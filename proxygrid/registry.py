"""The choices users name, each in one place: projections, force kinds, regions and time schemes.

The command line, scene files, validation and error messages read their names, defaults and
properties from here (as trimesh's exchange loaders or pyvista's readers by extension). To add a
projection: write its flattener in a module of ``proxygrid.pipeline.flatten`` (a function
``(patch, center, spheres, detail) -> (k, 2) uv``, or None where it does not apply; ``detail``
(the grid spacing, or None) may be ignored) and add one
`Projection` entry below. To add a force kind: write a module in ``proxygrid.forces`` with the
kind's shape and load (see ``proxygrid.forces.point``) and add one `ForceKind` entry.

Every name below appears as a string literal in this module only (tests/test_architecture.py).
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any, Callable, Literal

from solver import DEFAULT_RHO_INF as DEFAULT_RHO_INF  # a scene's rho_inf when none is given
from solver import SCHEMES

from ._tolerances import BOX_BALL_MARGIN
from .forces import point, radial, segment

ProjectionName = Literal["conformal", "planar", "boundary-first"]
ForceKindName = Literal["sphere", "line", "radial"]
RegionName = Literal["sphere", "box"]


# --------------------------------------------------------------------------- projections


@dataclass(frozen=True)
class Projection:
    """A (u,v) flattening of a piece (DESIGN.md step 2), as the pipeline and the CLI see it."""

    name: str
    #: "module:function" of the map, resolved when first used: ``(patch, center, spheres, detail) ->
    #: (k, 2) uv``, or None where the map does not apply (the next one is tried).
    flattener: str
    #: A sphere region's map is scaled so that the part of the surface inside keeps its area (the
    #: planar projection keeps lengths in its plane; the boundary-first map keeps them where the
    #: surface leaves the sphere).
    area_scaled: bool
    #: The piece is cut exactly at the region's edge first (`proxygrid.pipeline.cut`) and only the part
    #: inside is flattened (the boundary-first map handles the sphere itself).
    cut: bool
    #: A user may ask for it (the mean-value embedding is the last resort only).
    selectable: bool
    #: Where it comes among the maps tried, after the requested one, when that one folds (None: not
    #: a fallback).
    fallback: int | None
    #: One line for help texts.
    summary: str
    #: The map is conformal (angle-preserving in the limit of refinement): the metric it leaves has no
    #: shear (g_12 -> 0), and what a mesh leaves of it is the map's own discretization error, so the
    #: grid operator drops the cross term and keeps its 13-point stencil.
    conformal: bool = False

    def flatten_function(self) -> Callable[..., Any]:
        module, _, function = self.flattener.partition(":")
        return getattr(importlib.import_module(module), function)


def _by_name(*entries):
    """A registry: its entries by name, in the order given (the first is listed first)."""
    return {e.name: e for e in entries}


PROJECTIONS: dict[str, Projection] = _by_name(
    Projection("conformal", "proxygrid.pipeline.flatten.lscm:conformal_uv", area_scaled=True, cut=True,
               selectable=True, fallback=0, summary="least-squares conformal map (the default)", conformal=True),
    Projection("planar", "proxygrid.pipeline.flatten.planar:planar_uv", area_scaled=False, cut=True,
               selectable=True, fallback=2, summary="projection on the fitted plane (fast, flat regions)"),
    Projection("boundary-first", "proxygrid.pipeline.flatten.boundary_first:boundary_first_uv", area_scaled=False,
               cut=False, selectable=True, fallback=1,
               summary="boundary-first conformal map (lengths kept where the surface leaves the sphere)",
               conformal=True),
    Projection("mean-value", "proxygrid.pipeline.flatten.mean_value:mean_value_uv", area_scaled=True, cut=True,
               selectable=False, fallback=None, summary="mean-value embedding (the last resort: cannot fold)"),
)
DEFAULT_PROJECTION: ProjectionName = "conformal"
#: The map that cannot fold, tried after every other.
LAST_RESORT = "mean-value"


def projection_names() -> tuple[str, ...]:
    """The projections a user may choose, default first."""
    rest = [n for n, p in PROJECTIONS.items() if p.selectable and n != DEFAULT_PROJECTION]
    return (DEFAULT_PROJECTION, *rest)


def flatten_order(requested: str) -> list[Projection]:
    """The maps to try for a requested projection: it, the fallbacks, then the last resort."""
    rest = sorted((p for n, p in PROJECTIONS.items() if p.fallback is not None and n != requested),
                  key=lambda p: p.fallback)
    return [PROJECTIONS[requested], *rest, PROJECTIONS[LAST_RESORT]]


# --------------------------------------------------------------------------- force kinds


@dataclass(frozen=True)
class ForceKind:
    """A kind of force: the region it deforms, the load it puts on the grid, how it is drawn."""

    name: str
    #: The kind's implementation (`proxygrid.forces`): ``shape(state, scale) -> Shape`` (its
    #: deformation region), ``weight(state, node_rest) -> (M, N)`` (the share of the pressure each
    #: node gets, 0 where none) and ``direction(state, node_normal)`` ((3,) or an (M, N, 3) field).
    module: Any
    #: The force acts along a segment from ``center`` to ``end`` (drawn as capsules).
    needs_end: bool
    #: ``direction`` is read (not by a force along the surface's own normal).
    uses_direction: bool
    #: The load follows the surface's normal (drawn as arrows along it).
    along_normal: bool
    summary: str


FORCE_KINDS: dict[str, ForceKind] = _by_name(
    ForceKind("sphere", point, needs_end=False, uses_direction=True, along_normal=False,
              summary="a pressure along direction within force_radius of center"),
    ForceKind("line", segment, needs_end=True, uses_direction=True, along_normal=False,
              summary="a pressure spread along the segment center-end (needs end)"),
    ForceKind("radial", radial, needs_end=False, uses_direction=False, along_normal=True,
              summary="a pressure along the surface's own outward normal (negative sucks in)"),
)
DEFAULT_FORCE_KIND: ForceKindName = "sphere"


def kinds_with(**properties: bool) -> tuple[str, ...]:
    """The names of the force kinds with the given properties, e.g. ``kinds_with(needs_end=True)``."""
    return tuple(n for n, k in FORCE_KINDS.items() if all(getattr(k, p) == v for p, v in properties.items()))


# --------------------------------------------------------------------------- regions


@dataclass(frozen=True)
class Region:
    """What moves around a force."""

    name: str
    #: The thesis's region: the square bounding the deformation disc on the projection is the
    #: grid, every inner node active, and every vertex whose (u,v) falls inside it moves.
    square: bool
    #: The patch is gathered from the ball of this many deformation radii.
    ball_scale: float
    #: Forces along a segment may use it.
    segments: bool
    summary: str


REGIONS: dict[str, Region] = _by_name(
    Region("sphere", square=False, ball_scale=1.0, segments=True,
           summary="the surface inside the deformation sphere (the default)"),
    Region("box", square=True, ball_scale=math.sqrt(2.0) * BOX_BALL_MARGIN, segments=False,
           summary="the thesis's square around the force on the projection"),
)
DEFAULT_REGION: RegionName = "sphere"


# --------------------------------------------------------------------------- output formats


@dataclass(frozen=True)
class OutputFormat:
    """A file format frames are written in (``--format``, ``[output] format``, `write_frames`)."""

    name: str
    #: The suffix of its files (of the cache file for a cache).
    suffix: str
    #: One file per frame (DIR/<mesh>.0001<suffix>, ...); otherwise one cache file DIR/<mesh><suffix>.
    sequence: bool
    #: "module:class" of its `proxygrid.io.frame_writers.FrameWriter`, resolved when first used.
    writer: str
    #: The module it needs that is not a dependency, the extra that installs it and the package on
    #: PyPI that provides it (None: none).
    needs: tuple[str, str, str] | None
    summary: str
    #: A cache file may also end in this suffix, for its text form (USD's .usda).
    text_suffix: str | None = None
    #: A rest mesh DIR/<mesh>.obj is written next to the cache (the mesh a point cache applies to).
    rest_mesh: bool = False

    def writer_class(self) -> Any:
        module, _, name = self.writer.partition(":")
        return getattr(importlib.import_module(module), name)


OUTPUT_FORMATS: dict[str, OutputFormat] = _by_name(
    OutputFormat("obj", ".obj", sequence=True, writer="proxygrid.io.frame_writers:MeshSequence", needs=None,
                 summary="one OBJ file per frame, in the input's own numbering (the default)"),
    OutputFormat("ply", ".ply", sequence=True, writer="proxygrid.io.frame_writers:MeshSequence", needs=None,
                 summary="one PLY file per frame, in the input's own numbering"),
    OutputFormat("usd", ".usd", sequence=False, writer="proxygrid.io.usd:UsdCache", needs=("pxr", "usd", "usd-core"),
                 summary="one USD file (DIR/<mesh>.usd): the rest topology, UVs and time-sampled points",
                 text_suffix=".usda"),
    OutputFormat("pc2", ".pc2", sequence=False, writer="proxygrid.io.pc2:Pc2Cache", needs=None,
                 summary="a POINTCACHE2 point cache DIR/<mesh>.pc2 plus the rest mesh DIR/<mesh>.obj",
                 rest_mesh=True),
)
DEFAULT_OUTPUT_FORMAT = "obj"
#: The rest mesh a point cache applies to is written in this format.
REST_MESH_FORMAT = "obj"


# --------------------------------------------------------------------------- time schemes

#: The schemes a scene may step with (``solver.SCHEMES``: "euler", "newmark", "generalized-alpha").
SCHEME_NAMES = SCHEMES
#: A scene's scheme when none is given: second order, unconditionally stable, and it damps the grid's
#: stiffest modes by DEFAULT_RHO_INF per step while keeping the animation's (docs/solver.md, "Time schemes").
DEFAULT_SCHEME = "generalized-alpha"
#: A scene's longest substep when none is given, seconds: 6 substeps per frame at 24 fps, the fewest at
#: which the default scheme keeps >= 0.98 of the release test's amplitude with a worst frame error under
#: 5 % (benchmarks/study_galpha.py; docs/solver.md, "Time schemes").
DEFAULT_DT = 1.0 / 144.0
