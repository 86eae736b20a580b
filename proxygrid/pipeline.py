"""The pipeline of DESIGN.md ("From mesh to grid and back"), stage by stage:

    select (`proxygrid.select`) -> cut (`proxygrid.cut`) -> flatten (`proxygrid.flatten`)
    -> grid (`proxygrid.grid`) -> solve (`proxygrid.solve`) -> transfer (`proxygrid.writeback`)

Each stage takes and returns dataclasses. `build_grids` runs the first four for a group of forces
whose regions overlap; `static_path` runs all six for the static solution, the one path that
`proxygrid.deform` and `proxygrid.Scene.static` share. A scene adds only what time needs
(`proxygrid.scene`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np

from solver import Coefficients

from . import writeback
from ._errors import ProxygridError, ProxygridMemoryError, SceneError
from ._tolerances import MIN_ACTIVE_NODES
from ._warn import left_still, missed, note, peak, radii, subject
from .flatten.piece import flatten_piece
from ._validate import choice, direction_vector, first_unfit_force, resolution_or_spacing
from .cut import cut_piece
from .grid import ProxyGrid, build_grid
from .registry import DEFAULT_PROJECTION, DEFAULT_REGION, REGIONS, projection_names
from .select import PreparedMesh, group_forces, select
from .solve import needs_solve, solve_static
from .stats import DeformReport
from .topology import border_edges


@dataclass(frozen=True, eq=False)
class GridOptions:
    """How regions become grids: ``resolution`` nodes per side (or ``spacing`` h, which wins),
    the projection, the region kind and the 3D direction u follows (None: the default axis)."""

    resolution: int | None = 33
    spacing: float | None = None
    projection: str = DEFAULT_PROJECTION
    region: str = DEFAULT_REGION
    u_axis: np.ndarray | None = None

    @classmethod
    def checked(cls, resolution: Any, spacing: Any, projection: Any, region: Any, u_axis: Any) -> GridOptions:
        """Validated options (ProxygridError naming the option)."""
        resolution_or_spacing(resolution, spacing)
        choice("projection", projection, projection_names())
        choice("region", region, tuple(REGIONS))
        axis = direction_vector(u_axis, "u_axis")
        return cls(None if spacing is not None else int(resolution), None if spacing is None else float(spacing),
                   projection, region, axis)

    def with_spacing(self, spacing: float) -> GridOptions:
        return replace(self, resolution=None, spacing=float(spacing))


def check_forces_fit(kinds: Sequence[str], region: str) -> None:
    """SceneError when a force's kind cannot use the region (a segment on the thesis's square)."""
    i = first_unfit_force(kinds, region)
    if i is not None:
        takes = next(n for n, r in REGIONS.items() if r.segments)
        raise SceneError(
            f"forces[{i}]: a {kinds[i]} force needs region={takes!r} (region={region!r} is the thesis's square "
            "around a point)"
        )


def _add(timings: dict[str, float] | None, stage: str, since: float) -> float:
    now = time.perf_counter()
    if timings is not None:
        timings[stage] = timings.get(stage, 0.0) + (now - since)
    return now


def build_grids(
    prep: PreparedMesh,
    states: Sequence[Any],
    options: GridOptions,
    report: DeformReport,
    timings: dict[str, float] | None = None,
    labels: Sequence[int | None] | None = None,
) -> list[ProxyGrid]:
    """Stages 1 to 4 for one group of forces: every proxy grid its region needs, one per piece.

    ``labels`` are the forces' indices in the user's forces list (None: a wake sphere), default
    0, 1, ...; the warnings name them. A region that catches no vertex, and a piece left unmoved
    (`_left_still`), are noted in ``report.warnings`` (and the piece in ``report.skipped``). With
    ``timings``, seconds are added under "region", "projection" (cut and flatten) and "grid".
    """
    labels = list(range(len(states))) if labels is None else list(labels)
    who = subject(labels)
    t = time.perf_counter()
    selection = select(prep, states, options.region)
    t = _add(timings, "region", t)
    if not selection.pieces:
        for label, state in zip(labels, states, strict=True):
            if label is not None:
                note(report.warnings, missed(label, state))
    grids = []
    for piece in selection.pieces:
        if piece.enclosed and not REGIONS[options.region].square:
            _left_still(report, prep, piece, who, *_enclosed_words(piece))
            continue
        try:
            cut = cut_piece(prep, piece, selection.shapes, projection=options.projection, region=options.region)
            flat = flatten_piece(cut, states, projection=options.projection, region=options.region,
                                 u_axis=options.u_axis)
            t = _add(timings, "projection", t)
            proxy = build_grid(cut, flat, states, region=options.region, resolution=options.resolution,
                               spacing=options.spacing)
            t = _add(timings, "grid", t)
        except ProxygridMemoryError:
            raise  # the run, not the piece, cannot go on (proxygrid.budget)
        except ProxygridError as err:
            _left_still(report, prep, piece, who, "a piece", f"was not deformed: {err}: left unmoved")
            t = time.perf_counter()
            continue
        active = int(proxy.active.sum())
        if not REGIONS[options.region].square and _too_small(active, proxy.h, states):
            _left_still(report, prep, piece, who, "a piece", f"is too small to solve alone: {active} active "
                        f"grid nodes, fewer than the {MIN_ACTIVE_NODES} of the 13-point stencil: left unmoved")
            continue
        grids.append(proxy)
    return grids


def _enclosed_words(piece: Any) -> tuple[str, str]:
    """What a piece wholly inside the region is: closed (no border edge), or an open sheet."""
    if len(border_edges(piece.faces, piece.vertices.size)) == 0:
        return "a closed piece", "lies wholly inside the sphere: left unmoved"
    return "an open sheet", "lies wholly inside the sphere: left unmoved (no part of it outside holds it)"


def _too_small(active: int, h: float, states: Sequence[Any]) -> bool:
    """Fewer active nodes than MIN_ACTIVE_NODES on a grid where the force's whole disc holds more."""
    radius = max(s.deform_radius for s in states)
    return active < MIN_ACTIVE_NODES <= math.pi * radius**2 / h**2


def _left_still(report: DeformReport, prep: PreparedMesh, piece: Any, who: str, what: str, why: str) -> None:
    """The one place a piece that cannot be solved alone is given up: it stays still, and is said in
    ``report`` (skipped, unmoved, warnings). Hook: the change that makes such pieces follow the
    surface they sit on (DESIGN.md step 1; issue 15) decides here instead, and notes "made to follow"."""
    message = left_still(who, prep.vertices, piece, what, why)
    report.skipped.append(str(message))
    report.unmoved.append(piece.vertices[piece.inside])
    note(report.warnings, message)


@dataclass(eq=False)
class StaticResult:
    """The static solution of a set of forces on a prepared mesh.

    Attributes
    ----------
    displacement : (w, 3) float
        Of every welded vertex.
    grids : list of ProxyGrid
    grid_displacement : list of (M, N, 3) float
        Each grid's node displacement (zero for a grid with no load and no slope).
    solves : int
    """

    displacement: np.ndarray
    grids: list[ProxyGrid] = field(default_factory=list)
    grid_displacement: list[np.ndarray] = field(default_factory=list)
    solves: int = 0


def static_path(
    prep: PreparedMesh,
    states: Sequence[Any],
    coefficients: Coefficients,
    slopes: Sequence[float],
    options: GridOptions,
    report: DeformReport,
) -> StaticResult:
    """All six stages for the static solution (t -> infinity) under the forces that are on:
    select, cut, flatten and grid per group (`build_grids`), then solve and transfer per grid.
    ``states`` are the user's forces in order (their indices name them in warnings). Seconds by
    stage are added to ``report.timings``; what the user must be told, to ``report.warnings``."""
    result = StaticResult(np.zeros(prep.vertices.shape))  # calloc: only the pages written become resident
    for i, s in enumerate(states):
        note(report.warnings, radii(i, s))
    labels = [i for i, s in enumerate(states) if s.on]
    states = [states[i] for i in labels]
    for group in group_forces(states):
        group_states = [states[i] for i in group]
        group_labels = [labels[i] for i in group]
        for proxy in build_grids(prep, group_states, options, report, report.timings, group_labels):
            report.grids.append(proxy)
            result.grids.append(proxy)
            load = proxy.load(group_states)
            if not needs_solve(load, slopes):
                result.grid_displacement.append(np.zeros(proxy.shape + (3,)))
                continue
            t0 = time.perf_counter()
            q = solve_static(proxy, load, coefficients, slopes)
            t1 = _add(report.timings, "solve", t0)
            writeback.add_displacement(result.displacement, proxy, q)
            _add(report.timings, "transfer", t1)
            result.grid_displacement.append(q)
            result.solves += 1
            radius = max(s.deform_radius for s in group_states)
            note(report.warnings, peak(subject(group_labels), prep.vertices, proxy, q, radius))
    return result
