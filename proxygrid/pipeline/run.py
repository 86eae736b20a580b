"""The pipeline of DESIGN.md ("From mesh to grid and back"), stage by stage:

    select (`.select`) -> cut (`.cut`) -> flatten (`.flatten`) -> grid (`.grid`) -> solve (`.solve`)
    -> transfer (`.writeback`), each a module of `proxygrid.pipeline`

Each stage takes and returns dataclasses. `build_region` runs the first four for a group of forces
whose regions overlap; `static_path` runs all six for the static solution, the one path that
`proxygrid.deform` and `proxygrid.Scene.static` share. A scene adds only what time needs
(`proxygrid.scene.scene`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple, Sequence

import numpy as np

from solver import Coefficients

from . import writeback
from .._errors import FoldError, ProxygridError, ProxygridMemoryError, SceneError
from .._tolerances import MIN_ACTIVE_NODES
from .._warn import charted, followed, left_still, missed, note, one_map, peak, radii, subject
from .atlas import Atlas, build_atlas, is_disc, one_chart_reason
from .atlas import solve_static as solve_atlas
from .flatten.piece import anchor_of, flatten_piece
from .follow import Follow, Surface, attach_all, on_solved, sits_on
from .._validate import choice, direction_vector, first_unfit_force, resolution_or_spacing
from .cut import cut_piece
from .grid import ProxyGrid, build_grid
from .spacing import box_grid_size, grid_size
from ..registry import DEFAULT_PROJECTION, DEFAULT_REGION, REGIONS, projection_names
from .select import Piece, PreparedMesh, group_forces, select, split_at_folds
from .solve import needs_solve, solve_static, stiffness_only
from ..stats import DeformReport
from ..topology import border_edges, face_normals, positions_in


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

    def detail(self, states: Sequence[Any]) -> float:
        """The grid spacing to expect for the forces' region, before it is flattened: the spacing,
        or the deformation radius's share of ``resolution`` (`grid_size`, `box_grid_size`; a capsule's
        grid is wider, so coarser: this is the finer bound). The length the map must resolve."""
        if self.spacing is not None:
            return float(self.spacing)
        radius = max(s.deform_radius for s in states)
        if REGIONS[self.region].square:
            return box_grid_size(radius, self.resolution, None)[0]
        return grid_size(radius, self.resolution, None)[0]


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


@dataclass(eq=False)
class Region:
    """A group's region made ready: the grids of its pieces solved alone, and the map of the pieces
    that follow them (`proxygrid.pipeline.follow`; None when every piece is solved or stays still)."""

    grids: list[ProxyGrid]
    follow: Follow | None = None
    #: The pieces covered by an atlas of charts (`proxygrid.pipeline.atlas`); their charts are in
    #: ``grids`` too.
    atlases: list[Atlas] = field(default_factory=list)

    def alone(self) -> list[ProxyGrid]:
        """The grids solved on their own (not charts of an atlas)."""
        charts = {id(p) for a in self.atlases for p in a.charts}
        return [g for g in self.grids if id(g) not in charts]


class _Aside(NamedTuple):
    """A piece not solved alone: what it is and why (words for the warning)."""

    piece: Piece
    what: str
    why: str


def build_region(
    prep: PreparedMesh,
    states: Sequence[Any],
    options: GridOptions,
    report: DeformReport,
    timings: dict[str, float] | None = None,
    labels: Sequence[int | None] | None = None,
    maps: Any = None,
    atlas: bool = False,
) -> Region:
    """Stages 1 to 4 for one group of forces: every proxy grid its region needs, one per piece
    solved alone, and the followers of the others.

    ``labels`` are the forces' indices in the user's forces list (None: a wake sphere), default
    0, 1, ...; the warnings name them. A region that catches no vertex, a piece made to follow and a
    piece left unmoved are noted in ``report.warnings`` (and in ``report.followed`` or
    ``report.skipped``). With ``timings``, seconds are added under "region", "projection" (cut and
    flatten), "grid" and "transfer" (the followers' map). With ``maps`` (a
    `proxygrid.pipeline.padded.PaddedMaps`: a moving force's), each piece cut at the region takes its (u,v)
    from a padded map where one holds it. With ``atlas``, a piece that one map cannot hold
    (`proxygrid.pipeline.atlas.one_chart_reason`) is covered by overlapping charts.
    """
    labels = list(range(len(states))) if labels is None else list(labels)
    t = time.perf_counter()
    selection = select(prep, states, options.region)
    t = _add(timings, "region", t)
    if not selection.pieces:
        for label, state in zip(labels, states, strict=True):
            if label is not None:
                note(report.warnings, missed(label, state))
    radius = max(s.deform_radius for s in states)
    grids: list[ProxyGrid] = []
    atlases: list[Atlas] = []
    aside: list[_Aside] = []
    queue = [(piece, True) for piece in _by_area(prep, selection.pieces)]
    landing = _landing(prep, selection, states)
    while queue:
        piece, may_split = queue.pop(0)
        hit = bool(np.isin(landing, piece.vertices[piece.inside]).any())
        out = _solve_alone(prep, piece, selection, states, options, grids, (radius, hit, may_split), timings, maps,
                           (report, subject(labels)) if atlas else None)
        if isinstance(out, ProxyGrid):
            grids.append(out)
        elif isinstance(out, Atlas):
            atlases.append(out)
            grids.extend(out.charts)
        elif isinstance(out, _Aside):
            aside.append(out)
        else:
            queue[:0] = [(part, False) for part in out]
    t = time.perf_counter()
    follow = _followers(report, prep, aside, grids, selection.shapes, subject(labels), radius)
    _add(timings, "transfer", t)  # the followers' map, a transfer from the solved pieces
    return Region(grids, follow, atlases)


def _by_area(prep: PreparedMesh, pieces: Sequence[Piece]) -> list[Piece]:
    """The pieces by their area in the patch, largest first (ties in the selection's order), so a
    layer is judged against the surface under it: a fine strap follows the coarser body it lies on."""
    if len(pieces) < 2:
        return list(pieces)
    area = [float(np.linalg.norm(face_normals(prep.vertices[p.vertices], p.faces), axis=1).sum()) for p in pieces]
    return [pieces[k] for k in sorted(range(len(pieces)), key=lambda k: -area[k])]


def _solve_alone(prep: PreparedMesh, piece: Piece, selection: Any, states: Sequence[Any], options: GridOptions,
                 grids: list[ProxyGrid], how: tuple[float, bool, bool],
                 timings: dict[str, float] | None, maps: Any = None,
                 atlas: tuple[DeformReport, str] | None = None) -> ProxyGrid | Atlas | _Aside | list[Piece]:
    """One piece through cut, flatten and grid: its grid; or why it is not solved alone; or, for a
    patch that folds under every map, its parts split where it turns over (`split_at_folds`).
    ``how``: the region's deformation radius, whether the force lands on the piece, whether it may
    be split."""
    radius, hit, may_split = how
    square = REGIONS[options.region].square
    if piece.enclosed and not square:
        return _Aside(piece, *_enclosed_words(piece))
    if grids and not square:
        why = on_solved(prep.vertices, piece, Surface.of(grids, len(prep.vertices)), radius, hit)
        if why is not None:
            return _Aside(piece, "a piece", why)
    t = time.perf_counter()
    cut = None
    try:
        cut = cut_piece(prep, piece, selection.shapes, projection=options.projection, region=options.region)
        detail = options.detail(states)
        flat = None if maps is None else maps.flat_for(cut, states, detail)
        if flat is None:
            flat = flatten_piece(cut, states, projection=options.projection, region=options.region,
                                 u_axis=options.u_axis, detail=detail)
        t = _add(timings, "projection", t)
        proxy = build_grid(cut, flat, states, region=options.region, resolution=options.resolution,
                           spacing=options.spacing)
        _add(timings, "grid", t)
    except ProxygridMemoryError:
        raise  # the run, not the piece, cannot go on (proxygrid.budget)
    except ProxygridError as err:
        _add(timings, "projection", t)
        # a disc that folds under every map is split where it turns over (a flap folded onto the
        # surface under it follows it); a piece that is no disc (a tube) gets an atlas
        parts = split_at_folds(prep, piece, anchor_of(states, selection.shapes)) if may_split else []
        if isinstance(err, FoldError) and parts and cut is not None and is_disc(cut.faces, len(cut.points),
                                                                                cut.points):
            return parts
        charts = _atlas_for(prep, cut, None, err, states, options, timings, atlas) if atlas and not square else None
        if charts is not None:
            return charts
        if isinstance(err, FoldError) and parts:
            return parts
        return _Aside(piece, "a piece", f"cannot be solved alone ({err})")
    charts = _atlas_for(prep, cut, proxy, None, states, options, timings, atlas) if atlas and not square else None
    if charts is not None:
        return charts
    active = int(proxy.active.sum())
    if not square and _too_small(active, proxy.h, radius):
        return _Aside(piece, "a piece", f"is too small to solve alone: {active} active grid nodes, fewer than "
                      f"the {MIN_ACTIVE_NODES} of the 13-point stencil")
    return proxy


def _atlas_for(prep: PreparedMesh, cut: Any, proxy: ProxyGrid | None, err: Exception | None, states: Sequence[Any],
               options: GridOptions, timings: dict[str, float] | None, said: tuple[DeformReport, str]) -> Atlas | None:
    """The atlas of a piece one map cannot hold (None: one chart serves, or no atlas could be made,
    which is said in the report ``said[0]`` of the forces ``said[1]``; an atlas made is listed there)."""
    if cut is None or (cut.split is None and proxy is None):
        return None
    why = one_chart_reason(proxy, options.projection, err)
    if why is None:
        return None
    t = time.perf_counter()
    h = proxy.h if proxy is not None else options.detail(states)
    used = np.unique(cut.faces)
    anchor = anchor_of(states, cut.shapes)
    start = int(used[np.argmin(np.linalg.norm(cut.points[used] - anchor, axis=1))])
    out = build_atlas(cut, states, projection=options.projection, u_axis=options.u_axis, h=h, why=why, start=start)
    _add(timings, "grid", t)
    report, who = said
    if isinstance(out, Atlas):
        report.atlases.append(charted(who, prep.vertices, cut.piece, len(out.charts), why))
        return out
    if proxy is not None:
        note(report.warnings, one_map(who, prep.vertices, cut.piece, why, out))
    return None


def _landing(prep: PreparedMesh, selection: Any, states: Sequence[Any]) -> np.ndarray:
    """The welded vertex inside the region nearest each pushing force's center (where it lands)."""
    inside = np.concatenate([p.vertices[p.inside] for p in selection.pieces] + [np.zeros(0, dtype=np.int64)])
    if inside.size == 0:
        return inside
    centers = np.array([s.center for s in states if s.magnitude != 0] or [states[0].center])
    d = np.linalg.norm(prep.vertices[inside][None, :, :] - centers[:, None, :], axis=2)
    return inside[np.argmin(d, axis=1)]


def _enclosed_words(piece: Any) -> tuple[str, str]:
    """What a piece wholly inside the region is: closed (no border edge), or an open sheet."""
    if len(border_edges(piece.faces, piece.vertices.size)) == 0:
        return "a closed piece", "lies wholly inside the sphere"
    return "an open sheet", "lies wholly inside the sphere with no part outside to hold it"


def _too_small(active: int, h: float, radius: float) -> bool:
    """Fewer active nodes than MIN_ACTIVE_NODES on a grid where the force's whole disc holds more."""
    return active < MIN_ACTIVE_NODES <= math.pi * radius**2 / h**2


def _followers(report: DeformReport, prep: PreparedMesh, aside: Sequence[_Aside], grids: Sequence[ProxyGrid],
               shapes: Sequence[Any], who: str, radius: float) -> Follow | None:
    """The pieces not solved alone: each follows the solved surface it sits on (`proxygrid.pipeline.follow`),
    or, with none near, stays still; either way it is said in ``report``."""
    attached = attach_all(prep.vertices, [a.piece for a in aside], Surface.of(grids, len(prep.vertices)), shapes,
                          radius)
    parts = []
    for a, att in zip(aside, attached, strict=True):
        if grids and att.count == 0:
            continue  # every vertex of it inside is a vertex of a solved piece, and moves with it
        if att.follow is None:
            near = "" if not grids else f" (no solved piece within {sits_on(prep.vertices, a.piece, radius):.3g})"
            _left_still(report, prep, a.piece, who, a.what, f"{a.why}: left unmoved{near}")
            continue
        parts.append(att.follow)
        message = followed(who, prep.vertices, a.piece, a.what, a.why, grids[att.onto].piece, att.gap / radius)
        report.followed.append(str(message))
        note(report.warnings, message)
    return Follow.joined(parts)


def _left_still(report: DeformReport, prep: PreparedMesh, piece: Any, who: str, what: str, why: str) -> None:
    """A piece that cannot be solved alone and has no solved surface near to follow: it stays
    still, and is said in ``report`` (skipped, unmoved, warnings)."""
    message = left_still(who, prep.vertices, piece, what, why)
    report.skipped.append(str(message))
    report.unmoved.append(piece.vertices[piece.inside])
    note(report.warnings, message)


@dataclass(eq=False)
class StaticResult:
    """The static solution of a set of forces on a prepared mesh.

    Attributes
    ----------
    blocks : list of (ids, values)
        The displacement, a block a group of forces: of the welded vertices ``ids`` ((k,) sorted,
        those of its grids and followers) ``values`` (k, 3); the other vertices do not move. Nothing
        the size of the mesh (`displacement_at` reads it).
    grids : list of ProxyGrid
    grid_displacement : list of (M, N, 3) float
        Each grid's node displacement (zero for a grid with no load and no slope).
    solves : int
    followers : list of (k,) int
        Welded indices of the vertices of pieces made to follow the grids (`proxygrid.pipeline.follow`).
    """

    blocks: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    grids: list[ProxyGrid] = field(default_factory=list)
    grid_displacement: list[np.ndarray] = field(default_factory=list)
    solves: int = 0
    followers: list[np.ndarray] = field(default_factory=list)

    def displacement_at(self, rows: np.ndarray) -> np.ndarray:
        """(len(rows), 3) the displacement of the welded vertices ``rows`` (zero where none moved)."""
        out = np.zeros((len(rows), 3))
        for ids, values in self.blocks:
            at, hit = positions_in(ids, rows)
            out[hit] += values[at[hit]]
        return out

    def moved(self, n: int) -> np.ndarray:
        """(n,) bool: the welded vertices the grids or the followers moved."""
        out = np.zeros(n, dtype=bool)
        for ids in [g.moved for g in self.grids] + self.followers:
            out[ids] = True
        return out


def static_path(
    prep: PreparedMesh,
    states: Sequence[Any],
    coefficients: Coefficients,
    slopes: Sequence[float],
    options: GridOptions,
    report: DeformReport,
) -> StaticResult:
    """All six stages for the static solution (t -> infinity) under the forces that are on:
    select, cut, flatten and grid per group (`build_region`), then solve and transfer per grid.
    ``states`` are the user's forces in order (their indices name them in warnings). Seconds by
    stage are added to ``report.timings``; what the user must be told, to ``report.warnings``."""
    result = StaticResult()
    for i, s in enumerate(states):
        note(report.warnings, radii(i, s))
    labels = [i for i, s in enumerate(states) if s.on]
    states = [states[i] for i in labels]
    for group in group_forces(states):
        group_states = [states[i] for i in group]
        group_labels = [labels[i] for i in group]
        region = build_region(prep, group_states, options, report, report.timings, group_labels, atlas=True)
        ids = _block_ids(region)
        values = np.zeros((len(ids), 3))
        for atlas in region.atlases:
            _static_atlas(prep, atlas, group_states, group_labels, coefficients, slopes, ids, values, report, result)
        for proxy in region.alone():
            report.grids.append(proxy)
            result.grids.append(proxy)
            load = proxy.load(group_states)
            if not needs_solve(load, slopes):
                result.grid_displacement.append(np.zeros(proxy.shape + (3,)))
                continue
            t0 = time.perf_counter()
            q = solve_static(proxy, load, coefficients, slopes)
            t1 = _add(report.timings, "solve", t0)
            writeback.add_displacement(values, proxy, q, np.searchsorted(ids, proxy.moved))
            _add(report.timings, "transfer", t1)
            result.grid_displacement.append(q)
            result.solves += 1
            radius = max(s.deform_radius for s in group_states)
            note(report.warnings, peak(subject(group_labels), prep.vertices, proxy, q, radius))
        if region.follow is not None:
            region.follow.within(ids).apply(values)
            result.followers.append(region.follow.ids)
        result.blocks.append((ids, values))
    return result


def _static_atlas(prep: PreparedMesh, atlas: Atlas, states: Sequence[Any], labels: Sequence[int],
                  coefficients: Coefficients, slopes: Sequence[float], ids: np.ndarray, values: np.ndarray,
                  report: DeformReport, result: StaticResult) -> None:
    """The static solution on an atlas's charts, all at once, each vertex from the chart that holds it
    (`proxygrid.pipeline.atlas`)."""
    loads = [p.load(states) for p in atlas.charts]
    report.grids.extend(atlas.charts)
    result.grids.extend(atlas.charts)
    if not any(needs_solve(f, slopes) for f in loads):
        result.grid_displacement.extend(np.zeros(p.shape + (3,)) for p in atlas.charts)
        return
    t0 = time.perf_counter()
    qs = solve_atlas(atlas, loads, stiffness_only(coefficients), slopes)
    t1 = _add(report.timings, "solve", t0)
    for proxy, q in zip(atlas.charts, qs, strict=True):
        writeback.add_displacement(values, proxy, q, np.searchsorted(ids, proxy.moved))
        result.grid_displacement.append(q)
    _add(report.timings, "transfer", t1)
    result.solves += 1
    radius = max(s.deform_radius for s in states)
    for proxy, q in zip(atlas.charts, qs, strict=True):
        note(report.warnings, peak(subject(labels), prep.vertices, proxy, q, radius))


def _block_ids(region: Region) -> np.ndarray:
    """Sorted welded ids of what a region's displacement touches: its grids' moved vertices, its
    followers and the solved vertices they follow."""
    parts = [g.moved for g in region.grids]
    if region.follow is not None:
        parts += [region.follow.ids, region.follow.src]
    return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)
