"""Scenes in time: a mesh, a material and forces over frames, solved frame by frame (DESIGN.md "Time").

A frame interval 1/fps is n = ceil((1/fps) / dt) substeps of exactly (1/fps) / n. Loads are evaluated
at each substep's own time, keyframes interpolated (`proxygrid.scene.timeline`), so every scheme keeps
its order in time; the coefficients and slopes are read at the frame being computed and held over its
substeps. A load already on at ``start_frame`` steps on there (the rest state is under no load), and
the scheme's acceleration takes the jump (`Stepper.jump_load`). Frame ``start_frame`` shows the rest
mesh; frame k shows the state after k - start_frame frame intervals.

The grids come from the pipeline (`proxygrid.pipeline.run.build_region`, the same stages as `deform`);
a scene owns only what time adds: a stepper per grid that holds its state, the wake of a moving force
(`proxygrid.pipeline.wake`: the region keeps every earlier sphere that still holds a moving or displaced
vertex, and the state is carried onto new grids through the mesh), the skipping, and plasticity.

Skipped work (DESIGN.md "Skip what a scene doesn't need"): no solve at or before start_frame; none
for a grid with no load, no slope and no motion over the frame; no further substeps once a load held
over whole frames has settled (the state is then the static solution, checked against a static solve;
``proxygrid._tolerances.SETTLE_TOL``, relative to that solution); one factorization per (grid,
coefficients, dt); one grid and W per unchanged region. Every frame's ``stats`` and the run's
``summary()`` say what was done and what was skipped, and why.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Iterator, Sequence

import numpy as np

from solver import Coefficients, SolverError, Stepper
from solver.schemes import checked_rho_inf

from .. import budget
from ..pipeline import writeback
from .._errors import ProxygridError, SceneError
from .._tolerances import REST_TOL, SETTLE_TOL, SUBSTEP_ROUNDOFF, WAKE_TOL
from .._validate import frame_number, positive_number
from .frames import Frame, FrameArrays
from .timeline import FrameLoad, Timeline
from ..pipeline.grid import ProxyGrid
from ..io.mesh import Mesh
from ..io.files import load_mesh
from ..model import Force, ForceState, Material, force_list
from ..pipeline.follow import Follow
from ..pipeline.run import GridOptions, build_region, check_forces_fit, static_path
from .plastic import plastic_flow
from ..registry import DEFAULT_DT, DEFAULT_PROJECTION, DEFAULT_REGION, DEFAULT_SCHEME, REGIONS, SCHEME_NAMES
from ..pipeline.select import group_forces, prepared
from ..pipeline.solve import make_stepper, needs_solve, stiffness_only
from ..stats import DeformReport, FrameStats, RunSummary, zero_times
from ..pipeline.padded import PaddedMaps
from ..pipeline.wake import sphere_key, wake, without_contained
from .._warn import emit, note, peak, radii, subject

SKIP_START = "at or before start_frame: the rest mesh"
SKIP_REST = "no load, no slope and at rest"
SKIP_SETTLED = "held load settled"


@dataclass(eq=False)
class _Patch:
    """One piece's grid and the stepper that holds its state."""

    proxy: ProxyGrid
    stepper: Stepper
    settled: tuple | None = None  # (load bytes, coefficients, slopes) under which it settled
    static: Stepper | None = None  # K q = f on this grid, for the settle check (made when first needed)


@dataclass(eq=False)
class _Group:
    key: tuple
    spheres: list[ForceState]
    patches: list[_Patch] = field(default_factory=list)
    unmoved: list[str] = field(default_factory=list)  # pieces of the region left unmoved, and why
    warnings: list[str] = field(default_factory=list)  # what building its grids had to say
    labels: list[int | None] = field(default_factory=list)  # the spheres' indices in Scene.forces
    follow: Follow | None = None  # the pieces not solved alone that follow the grids' (`proxygrid.pipeline.follow`)
    followed: list[str] = field(default_factory=list)  # those pieces, and why

    def members(self) -> list[int]:
        """The forces (indices into the scene's) that load its grids: its pushing spheres'."""
        return [i for i in self.labels if i is not None]


@dataclass(eq=False)
class _Work:
    """What one frame is doing: seconds by stage, counts, reasons for skipping, the grids' state."""

    timings: dict[str, float] = field(default_factory=zero_times)
    counts: Counter = field(default_factory=Counter)
    reasons: set[str] = field(default_factory=set)
    touched: list[np.ndarray] = field(default_factory=list)
    grid_disp: list[np.ndarray] = field(default_factory=list)
    plastic_changed: bool = False
    notes: list[str] = field(default_factory=list)  # this frame's warnings (`proxygrid._warn`)

    def lap(self, stage: str, since: float) -> float:
        now = time.perf_counter()
        self.timings[stage] += now - since
        return now


def _count_substeps(fps: float, dt: float) -> int:
    """ceil((1/fps) / dt), with a ratio that is a whole number up to round-off counted as whole."""
    ratio = (1.0 / fps) / dt
    return max(1, int(math.ceil(ratio * (1.0 - SUBSTEP_ROUNDOFF))))


def _same_slopes(a: Sequence[float], b: Sequence[float]) -> bool:
    return tuple(float(x) for x in a) == tuple(float(x) for x in b)


class Scene:
    """A mesh, a material and forces over frames.

    Parameters
    ----------
    mesh : path, Mesh, trimesh.Trimesh, pyvista.PolyData or (vertices, faces)
    material : Material, optional
        Default ``Material()``.
    forces : sequence of Force
    fps : float
        Frames per second (default 24).
    dt : float
        The longest substep, seconds (default ``registry.DEFAULT_DT``, 1/144: 6 substeps a frame at 24
        fps); a frame is ceil((1/fps)/dt) equal substeps.
    start_frame : int
        The frame that shows the rest mesh (default 1); frames at or before it cost no solve.
    scheme : {"generalized-alpha", "euler", "newmark"}
        Generalized-alpha (the default: second order, damps only the grid's stiffest modes), backward
        Euler (first order, damps every mode) or Newmark average acceleration (second order, no damping).
    max_substeps : int, optional
        Refuse (SceneError) a dt that needs more substeps a frame than this (None: no limit; above
        ``proxygrid.budget.MANY_SUBSTEPS`` a frame the scene warns when made).
    resolution, spacing, projection, region, u_axis
        The proxy grid, as in ``proxygrid.deform``. While a moving force leaves a wake, the grid of
        its region keeps the spacing of the deformation sphere's own grid (2 R / (resolution - 3)),
        so the accuracy does not change as the region grows.
    rho_inf : float in [0, 1], optional
        generalized-alpha's damping of the grid's stiffest modes: what of them a substep keeps (1 is
        newmark, 0 removes them in a substep); None is ``solver.DEFAULT_RHO_INF`` (0.6). The other
        schemes take none.

    Notes
    -----
    ``frames(first, last)`` continues the run when ``first`` comes after the last frame computed;
    asking for an earlier frame recomputes from ``start_frame`` (the run is causal: frame k depends
    on every frame before it).
    """

    def __init__(
        self,
        mesh: Any,
        material: Material | None = None,
        forces: Sequence[Force] = (),
        fps: float = 24,
        dt: float = DEFAULT_DT,
        start_frame: int = 1,
        scheme: str = DEFAULT_SCHEME,
        resolution: int = 33,
        spacing: float | None = None,
        projection: str = DEFAULT_PROJECTION,
        region: str = DEFAULT_REGION,
        u_axis: Any = None,
        rho_inf: float | None = None,
        *,
        max_substeps: int | None = None,
    ) -> None:
        try:
            self.options = GridOptions.checked(resolution, spacing, projection, region, u_axis)
        except ProxygridError as err:
            raise SceneError(str(err)) from None
        self.u_axis = self.options.u_axis
        self.resolution, self.spacing = int(resolution), (None if spacing is None else float(spacing))
        self.projection, self.region = projection, region
        self.fps = positive_number("fps", fps)
        self.dt = positive_number("dt", dt)
        self.start_frame = frame_number("start_frame", start_frame)
        if scheme not in SCHEME_NAMES:
            raise SceneError(f"scheme={scheme!r}: expected one of {SCHEME_NAMES}")
        self.scheme = scheme
        try:
            #: generalized-alpha's high-frequency spectral radius (None for euler and newmark).
            self.rho_inf = checked_rho_inf(scheme, rho_inf)
        except SolverError as err:
            raise SceneError(str(err)) from None
        self._accelerates = scheme != "euler"  # the scheme carries an acceleration (and a last load)
        self.material = Material() if material is None else material
        if not isinstance(self.material, Material):
            raise SceneError(f"material: expected a proxygrid.Material, got {type(self.material).__name__}")
        self.forces = force_list(forces)
        check_forces_fit([f.kind for f in self.forces], region)
        self.substeps = _count_substeps(self.fps, self.dt)
        self.max_substeps = budget.check_max_substeps(max_substeps, self.substeps, self.fps, self.dt)
        budget.check_options(self.options, self.forces, factorizations=2)  # before the mesh is read
        self.mesh: Mesh = load_mesh(mesh)
        self._prep = prepared(self.mesh)
        self._rest = self.mesh.vertices.copy()
        self._rest.flags.writeable = False
        self._weld_order: np.ndarray | None = None
        self._weld_starts: np.ndarray | None = None
        self._summary = RunSummary(time=zero_times())
        self._warned: set[str] = set()  # the conditions warned about: each once per scene
        # said when the scene is made, before any substep, and listed in every frame's stats
        self._run_notes = [w for w in [budget.substep_note(self.substeps, self.fps, self.dt, self.options,
                                                           self.forces)] if w is not None]
        emit(self._run_notes, self._warned)
        for i, f in enumerate(self.forces):
            if all(f.tracks[name].frames.size == 1 for name in ("force_radius", "deform_radius")):
                emit([w for w in [radii(i, f.at(0.0))] if w is not None], self._warned)
        self._restart()

    # ------------------------------------------------------------------ public
    @property
    def substep(self) -> float:
        """The substep actually taken, seconds: (1/fps) / substeps."""
        return (1.0 / self.fps) / self.substeps

    def frames(self, first: int, last: int) -> Iterator[Frame]:
        """Frames ``first`` to ``last``, both included, in order.

        Continues the run when ``first`` comes after the last frame computed; an earlier ``first``
        recomputes from the start. Frames at or before ``start_frame`` are the rest mesh.
        """
        first = frame_number("first", first)
        last = frame_number("last", last)
        if last < first:
            raise SceneError(f"frames: last ({last}) comes before first ({first})")
        for k in range(first, last + 1):
            yield self.frame(k)

    def frame(self, number: int) -> Frame:
        """One frame (see ``frames``)."""
        k = frame_number("frame", number)
        if k <= self.start_frame:
            self._restart()
            return self._record(Frame(k, stats=FrameStats(skipped=SKIP_START), arrays=self._arrays))
        if self._last is not None and self._last.number == k:
            return self._last
        if self._current > k:
            self._restart()
        while self._current < k - 1:
            self._record(self._advance(self._current + 1))
        return self._record(self._advance(k))

    def static(self, frame: int) -> Frame:
        """The equilibrium (t -> infinity) under the loads and stiffness at ``frame``."""
        k = float(frame)
        mat = self.material.at(k)
        report = DeformReport(timings=zero_times())
        result = static_path(self._prep, [f.at(k) for f in self.forces], mat.coefficients, mat.slopes,
                             self.options, report)
        stats = FrameStats(
            solves=result.solves, factorizations=result.solves, skipped=None if result.solves else SKIP_REST,
            time=report.timings, grids=result.grids, grid_displacement=result.grid_displacement,
            unmoved=list(report.skipped), followed=list(report.followed), warnings=list(report.warnings),
            atlases=list(report.atlases))
        emit(stats.warnings, self._warned)
        # the arrays made when first read, from the rows that moved (as a frame's)
        loaded = self._copies(np.flatnonzero(result.moved(len(self._prep.vertices))))
        rows = result.displacement_at(self.mesh.welded_rows(loaded))
        return Frame(int(frame), stats=stats, arrays=FrameArrays(self._rest, loaded, rows))

    def summary(self) -> RunSummary:
        """What the run did so far: frames, solves, factorizations, substeps, skipped frames by
        reason and seconds by stage (a `proxygrid.stats.RunSummary`, also readable as a dict)."""
        return RunSummary(**self._summary.as_dict())

    # ----------------------------------------------------------------- running
    def _restart(self) -> None:
        w = len(self._prep.vertices)
        self._current = self.start_frame
        self._groups: dict[tuple, _Group] = {}
        self._spheres: list[ForceState] = []
        self._disp = np.zeros((w, 3))
        self._vel = np.zeros((w, 3))
        self._acc = np.zeros((w, 3))  # the scheme's acceleration, carried onto new grids (not euler)
        self._ids = np.zeros(0, dtype=np.int64)  # welded vertices that may be nonzero in _disp, _vel
        self._plastic: np.ndarray | None = None  # permanent displacement of the rest shape (welded)
        self._plastic_ids = np.zeros(0, dtype=np.int64)
        self._peak = 0.0
        self._last: Frame | None = None
        self._arrays = FrameArrays(self._rest)  # the last frame's arrays, shared while unchanged
        # a moving force's padded flattenings (`proxygrid.pipeline.padded`), reused while its region stays inside
        self._maps = PaddedMaps(self._prep, projection=self.options.projection, region=self.options.region,
                                u_axis=self.options.u_axis)

    def _record(self, frame: Frame) -> Frame:
        for w in self._run_notes:
            note(frame.stats.warnings, w)
        self._summary.add(frame.stats)
        emit(frame.stats.warnings, self._warned)
        self._last = frame
        return frame

    def _options_for(self, spheres: list[ForceState]) -> GridOptions:
        """The grid options of a group: while a moving force leaves a wake, its region's grid keeps
        the spacing of the force's own grid."""
        wake_present = any(not s.on for s in spheres)
        if self.spacing is None and wake_present and not REGIONS[self.region].square:
            radii = [s.deform_radius for s in spheres if s.on] or [s.deform_radius for s in spheres]
            return self.options.with_spacing(2.0 * max(radii) / (self.resolution - 3))
        return self.options

    def _wake(self, tol: float, current: list[ForceState]) -> list[ForceState]:
        """The previous frame's spheres still needed to hold every displaced or moving vertex."""
        if not self._spheres or self._peak == 0:
            return []
        ids = self._ids
        moving = np.maximum(
            np.linalg.norm(self._disp[ids], axis=1), np.linalg.norm(self._vel[ids], axis=1) / self.fps
        ) > tol
        if not moving.any():
            return []
        return wake(self._spheres, self._prep.vertices[ids[moving]], current, merge=REGIONS[self.region].segments)

    def _build_group(self, key: tuple, spheres: list[ForceState], labels: list[int | None], mat,
                     work: _Work, timeline: Timeline) -> _Group:
        """A new region's grids (the pipeline's stages 1 to 4), their steppers, and the motion
        carried onto them through the mesh."""
        group = _Group(key, spheres, labels=labels)
        report = DeformReport()
        maps = self._maps if any(not s.on for s in spheres) else None  # only where a force moved
        region = build_region(self._prep, spheres, self._options_for(spheres), report, work.timings, labels, maps)
        group.unmoved, group.warnings = list(report.skipped), list(report.warnings)
        group.follow, group.followed = region.follow, list(report.followed)
        for proxy in region.grids:
            t0 = time.perf_counter()
            stepper = make_stepper(proxy, mat.coefficients, mat.slopes, self.substep, self.scheme, self.rho_inf)
            t1 = work.lap("factorization", t0)
            work.counts["factorizations"] += stepper.factorizations
            writeback.vertex_map(proxy)
            ids = proxy.piece.vertices
            if np.any(self._disp[ids]) or np.any(self._vel[ids]):
                # under the load at the frame interval's start (t_0) as this grid sees it, from which
                # its substeps go on
                q, v, a = writeback.onto_nodes(proxy, self._disp, self._vel, self._acc)
                under = proxy.load([timeline.state(i, 0) for i in group.members()])
                stepper.set_state(q, v, under, acceleration=a if self._accelerates else None)
            elif any(mat.slopes):  # at rest, the slopes pull: the acceleration they give, as the scheme expects
                stepper.set_state(np.zeros(proxy.shape + (3,)))
            work.lap("transfer", t1)
            group.patches.append(_Patch(proxy, stepper))
        return group

    def _groups_of(
        self, spheres: list[ForceState], label_of: dict[tuple, int], mat, work: _Work, timeline: Timeline
    ) -> dict[tuple, _Group]:
        """This frame's groups: kept where their places did not change, built where they did.
        ``label_of``: the index in ``forces`` of each pushing force, by its `sphere_key`."""
        groups: dict[tuple, _Group] = {}
        for members in group_forces(spheres):
            g_spheres = [spheres[i] for i in members]
            labels = [label_of.get(sphere_key(s)) if s.on else None for s in g_spheres]
            key = tuple(sorted(sphere_key(s) for s in g_spheres))
            group = self._groups.get(key)
            if group is None:
                group = self._build_group(key, g_spheres, labels, mat, work, timeline)
            else:
                group.spheres, group.labels = g_spheres, labels  # same places; this frame's values
            groups[key] = group
        return groups

    def _advance(self, k: int) -> Frame:
        """Compute frame k from the state of frame k - 1."""
        work = _Work()
        mat = self.material.at(k)
        t0 = time.perf_counter()
        timeline = Timeline(self.forces, k, self.substeps)
        label_of, pushing = {}, []
        for i in range(len(self.forces)):
            s = timeline.pushing(i)
            if s.on:
                label_of.setdefault(sphere_key(s), i)
                pushing.append(s)
                note(work.notes, radii(i, s))
        spheres = without_contained(pushing + self._wake(WAKE_TOL * self._peak, pushing))
        work.lap("region", t0)
        groups = self._groups_of(spheres, label_of, mat, work, timeline)
        # the previous frame's field is read by the carry above; from here on it is this frame's
        self._disp[self._ids] = 0.0
        self._vel[self._ids] = 0.0
        self._acc[self._ids] = 0.0
        for group in groups.values():
            for patch in group.patches:
                self._step_patch(patch, group, mat, work, timeline)
            self._follow(group, work)
        self._groups, self._spheres = groups, spheres
        return self._finish(k, groups, work)

    def _step_patch(self, patch: _Patch, group: _Group, mat, work: _Work, timeline: Timeline) -> None:
        """One grid over one frame interval: skipped, stepped, or found settled; then plastic flow
        and the transfer of its state to the mesh."""
        coefficients, slopes = mat.coefficients, mat.slopes
        st, proxy = patch.stepper, patch.proxy
        load = FrameLoad(proxy, group.members(), timeline)
        t1 = time.perf_counter()
        if not _same_slopes(st.slopes, slopes):
            patch.stepper = st = self._restep(st, proxy, coefficients, slopes)
            work.counts["factorizations"] += st.factorizations
        before = st.factorizations
        st.update(coefficients, self.substep)
        work.lap("factorization", t1)
        signature = (load.first.tobytes(), coefficients, tuple(slopes)) if load.held else None
        if not (load.any() or any(slopes)) and st.at_rest:
            work.reasons.add(SKIP_REST)
        elif signature is not None and patch.settled == signature:
            work.reasons.add(SKIP_SETTLED)
        else:
            patch.settled = None
            t2 = time.perf_counter()
            self._substeps(patch, load, signature, mat, work)
            work.lap("solve", t2)
        work.counts["factorizations"] += st.factorizations - before
        if mat.creep > 0 and not st.at_rest:
            flowed = self._plastic_flow(patch, group, mat)
            work.plastic_changed = work.plastic_changed or flowed
        t3 = time.perf_counter()
        q_now = st.displacement
        work.grid_disp.append(q_now)
        if not st.at_rest:
            writeback.add_displacement(self._disp, proxy, q_now)
            writeback.add_displacement(self._vel, proxy, st.velocity)
            if self._accelerates:
                writeback.add_displacement(self._acc, proxy, st.acceleration)
            work.touched.append(proxy.moved)
            radius = max(s.deform_radius for s in group.spheres)
            note(work.notes, peak(subject(group.labels), self._prep.vertices, proxy, q_now, radius))
        work.lap("transfer", t3)

    def _follow(self, group: _Group, work: _Work) -> None:
        """The group's followers take the motion of the surface they sit on: displacement, velocity
        and (when it flowed) the plastic part."""
        f = group.follow
        if f is None or all(p.stepper.at_rest for p in group.patches):
            return
        f.apply(self._disp)
        f.apply(self._vel)
        work.touched.append(f.ids)
        if work.plastic_changed and self._plastic is not None:
            f.apply(self._plastic)
            self._plastic_ids = np.union1d(self._plastic_ids, f.ids)

    def _substeps(self, patch: _Patch, frame_load: FrameLoad, signature: tuple | None, mat, work: _Work) -> None:
        """The frame's substeps on one grid, each under the load at its own end time; then back exactly
        at rest, or settled on its static solution, where that is so."""
        st = patch.stepper
        n_sub = self.substeps
        if self._accelerates and not np.array_equal(st.last_load, frame_load.first):
            # the load the state is under is not the load at the interval's start: the load steps on
            # there (a force already on at start_frame, from the rest state): the acceleration takes
            # the jump (`Stepper.jump_load`), so the scheme starts from the consistent acceleration
            st.jump_load(frame_load.first)
        if frame_load.held:
            st.step(frame_load.first, n_sub)
        else:
            st.march(frame_load.ends())
        work.counts["solves"] += n_sub
        work.counts["substeps"] = n_sub
        load = frame_load.last
        q, v = st.displacement, st.velocity
        peak_q = float(np.abs(q).max())
        moves = float(np.abs(v).max()) * (1.0 / self.fps)
        if not needs_solve(load, mat.slopes):
            if max(peak_q, moves) <= REST_TOL * max(self._peak, peak_q):
                st.reset()
        elif signature is not None and moves <= SETTLE_TOL * peak_q:
            # refined from the state with the stepper's own factorization where that converges
            # (issue 16: a grid just built is not factorized twice); else the static stepper
            solves = st.solves
            qs = st.static_refined(load, tol=SETTLE_TOL * 1e-3)
            work.counts["solves"] += st.solves - solves
            if qs is None:
                static, made = self._static_stepper(patch, mat.coefficients, mat.slopes)
                qs = static.step(load, 1)
                work.counts["solves"] += 1
                work.counts["factorizations"] += made
            if np.abs(q - qs).max() <= SETTLE_TOL * np.abs(qs).max():
                st.set_state(qs, None, load)
                patch.settled = signature

    def _finish(self, k: int, groups: dict[tuple, _Group], work: _Work) -> Frame:
        """The bookkeeping after a frame's grids: the vertices in motion, the run's peak, the
        frame's arrays (made when first read) and its stats."""
        ids = np.unique(np.concatenate(work.touched)) if work.touched else np.zeros(0, dtype=np.int64)
        changed = (
            bool(work.counts["solves"])
            or work.plastic_changed
            or ids.size != self._ids.size
            or not np.array_equal(ids, self._ids)
        )
        self._ids = ids
        if ids.size:
            self._peak = max(self._peak, float(np.linalg.norm(self._disp[ids], axis=1).max()))
        self._current = k
        if changed:
            t4 = time.perf_counter()
            self._arrays = self._output(ids)
            work.lap("transfer", t4)
        if work.counts["solves"]:
            skipped = None
        elif not groups:
            skipped = SKIP_REST
        else:
            skipped = "; ".join(sorted(work.reasons)) or SKIP_REST
        stats = FrameStats(
            solves=int(work.counts["solves"]),
            factorizations=int(work.counts["factorizations"]),
            substeps=int(work.counts["substeps"]),
            skipped=skipped,
            time=work.timings,
            grids=[p.proxy for g in groups.values() for p in g.patches],
            grid_displacement=work.grid_disp,
            unmoved=[why for g in groups.values() for why in g.unmoved],
            followed=[why for g in groups.values() for why in g.followed],
            warnings=list(dict.fromkeys([w for g in groups.values() for w in g.warnings] + work.notes)),
        )
        return Frame(k, stats=stats, arrays=self._arrays)

    def _output(self, ids: np.ndarray) -> FrameArrays:
        """This frame's arrays, to be made when first read: the loaded vertices that are copies of
        the welded ones in ``ids`` (and of those the plastic flow moved), and their displacement."""
        if self._plastic is not None:
            ids = np.union1d(ids, self._plastic_ids)
        loaded = self._copies(ids)
        weld = self.mesh.welded_rows(loaded)
        rows = self._disp[weld]
        if self._plastic is not None:
            rows = rows + self._plastic[weld]
        return FrameArrays(self._rest, loaded, rows)

    def _copies(self, ids: np.ndarray) -> np.ndarray:
        """The loaded vertices that are copies of the welded vertices ``ids`` (sorted input)."""
        if self.mesh.welds_to_itself:
            return ids
        if self._weld_order is None:
            weld = self.mesh.weld_index
            self._weld_order = np.argsort(weld, kind="stable")
            self._weld_starts = np.searchsorted(weld[self._weld_order], np.arange(len(self._disp) + 1))
        starts = self._weld_starts
        count = starts[ids + 1] - starts[ids]
        first = np.repeat(starts[ids], count)
        offset = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
        return np.sort(self._weld_order[first + offset])

    def _static_stepper(self, patch: _Patch, coefficients: Coefficients, slopes) -> tuple[Stepper, int]:
        """The patch's static solver K q = f (density and damping 0), factorized once per stiffness
        and kept, for the check that a held load has settled; and how many factorizations that took."""
        static = stiffness_only(coefficients)
        st = patch.static
        if st is None or not _same_slopes(st.slopes, slopes):
            st = patch.static = make_stepper(patch.proxy, static, slopes, self.substep, "euler")
            made = st.factorizations
        else:
            before = st.factorizations
            st.update(static)
            made = st.factorizations - before
        st.reset()
        return st, made

    def _plastic_flow(self, patch: _Patch, group: _Group, mat) -> bool:
        """Creep over one frame interval (`proxygrid.scene.plastic`): the rest shape moves by the
        permanent part and the elastic state gives it up. True if anything flowed."""
        st, proxy = patch.stepper, patch.proxy
        radius = max(s.deform_radius for s in group.spheres)
        q = st.displacement
        dp = plastic_flow(q, mat.yield_limit * radius, mat.creep, 1.0 / self.fps)
        if dp is None:
            return False
        _move_state(st, st, q - dp)
        patch.settled = None
        if self._plastic is None:
            self._plastic = np.zeros_like(self._disp)
        writeback.add_displacement(self._plastic, proxy, dp)
        self._plastic_ids = np.union1d(self._plastic_ids, proxy.moved)
        return True

    def _restep(self, old: Stepper, proxy: ProxyGrid, coefficients: Coefficients, slopes) -> Stepper:
        """A stepper with new slopes, carrying the state of the old one (its last load too)."""
        new = make_stepper(proxy, coefficients, slopes, self.substep, self.scheme, self.rho_inf)
        _move_state(old, new, old.displacement)
        return new


def _move_state(src: Stepper, dst: Stepper, q: np.ndarray) -> None:
    """``dst`` takes the state of ``src`` (which may be itself) with the displacement ``q``: the velocity
    and the last load kept, the acceleration moved by the change of ``(f + g - eta v - K q) / rho`` from
    src to dst (the plastic flow's new q, new slopes), so the part of it that is the scheme's own
    (generalized-alpha's damping of the stiff modes) is kept; for newmark, whose acceleration solves the
    equation, that is a consistent restart."""
    v, f, a = src.velocity, src.last_load, src.acceleration
    src.set_state(src.displacement, v, f)
    moved = -src.acceleration
    dst.set_state(q, v, f)
    moved += dst.acceleration
    dst.set_state(q, v, f, acceleration=a + moved)
