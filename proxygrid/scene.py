"""Scenes in time: a mesh, a material and forces over frames, solved frame by frame (DESIGN.md "Time").

A frame interval 1/fps is n = ceil((1/fps) / dt) substeps of exactly (1/fps) / n. Loads and
coefficients are read at the frame being computed and held over its substeps. Frame ``start_frame``
shows the rest mesh; frame k shows the state after k - start_frame frame intervals.

State lives on the proxy grids while a region stays put. The region of a frame is the union of the
deformation spheres of the forces that are on and of every earlier sphere that still holds a moving or
displaced vertex (the wake), so a moving force leaves no frozen dent: when the region changes, the
displacement and velocity are carried onto the new grids through the mesh (sampled at the new nodes in
the piece's own triangles).

Skipped work (DESIGN.md "Skip what a scene doesn't need"): no solve at or before start_frame; none
for a grid with no load, no slope and no motion; no further substeps once a held load has settled (the
state is then the static solution, checked against a static solve); one factorization per (grid,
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

import transfer
from solver import Coefficients, Stepper, static_solve
from solver.stepper import SCHEMES

from ._errors import ProxygridError, SceneError
from .deform import DeformReport, check_options, group_forces, proxies_for, shape_of
from .mesh import Mesh, load_mesh
from .model import Force, ForceState, Material
from .prepared import prepared
from .shapes import inside_any
from .proxy import ProxyGrid

#: The stages a frame's time is reported in, seconds.
STAGES = ("region", "projection", "grid", "factorization", "solve", "transfer")
#: With no load and no slope, a grid whose displacement and motion over a frame are below this
#: fraction of the run's peak displacement is put back exactly at rest.
REST_TOL = 1e-9
#: An earlier sphere stays in a moving force's region while it holds a vertex displaced (or moving
#: over a frame) by more than this fraction of the run's peak; a vertex left outside the region
#: below it is put back at rest (well under the 1e-6 of the peak that "back at rest" asks for).
WAKE_TOL = 1e-7
#: A held load has settled when the state is within this fraction of the static solution's peak of
#: that solution (and moves less than that over a frame); it is then set to the static solution.
SETTLE_TOL = 1e-6

SKIP_START = "at or before start_frame: the rest mesh"
SKIP_REST = "no load, no slope and at rest"
SKIP_SETTLED = "held load settled"


class _Arrays:
    """A frame's (vertices, displacement) in the input's vertex order, made on first use from the
    rows that differ from the rest mesh, then kept (read-only) and shared by unchanged frames."""

    __slots__ = ("_rest", "_loaded", "_rows", "_made")

    def __init__(self, rest: np.ndarray, loaded: np.ndarray | None = None, rows: np.ndarray | None = None):
        self._rest, self._loaded, self._rows = rest, loaded, rows
        self._made: tuple[np.ndarray, np.ndarray] | None = None

    def get(self) -> tuple[np.ndarray, np.ndarray]:
        if self._made is None:
            d = np.zeros(self._rest.shape)  # calloc: only the rows written are touched
            v = self._rest.copy()
            if self._loaded is not None and self._loaded.size:
                d[self._loaded] = self._rows
                v[self._loaded] += self._rows
            v.flags.writeable = False
            d.flags.writeable = False
            self._made = (v, d)
            self._loaded = self._rows = None
        return self._made


class Frame:
    """One frame of a scene.

    Attributes
    ----------
    number : int
    vertices : (n, 3) float
        Deformed vertices in the input's vertex order (read-only: frames that did not change share
        their arrays; copy before editing). Made when first read, so a run that only looks at stats
        pays nothing for the whole mesh.
    displacement : (n, 3) float
        ``vertices`` minus the rest positions (read-only).
    stats : dict
        "solves", "factorizations", "substeps" (counts for this frame), "skipped" (None, or why the
        frame needed no solve), "time" (seconds by stage: region, projection, grid, factorization,
        solve, transfer), "grids" (the proxy grids in use), "grid_displacement" (each grid's
        (M, N, 3) node displacement as solved) and "unmoved" (pieces of a region left unmoved, such
        as a closed piece wholly inside a sphere, each with why).
    """

    __slots__ = ("number", "stats", "_arrays")

    def __init__(
        self,
        number: int,
        vertices: np.ndarray | None = None,
        displacement: np.ndarray | None = None,
        stats: dict[str, Any] | None = None,
        *,
        arrays: _Arrays | None = None,
    ) -> None:
        self.number = number
        self.stats = {} if stats is None else stats
        if arrays is None:
            arrays = _Arrays(np.asarray(vertices))
            arrays._made = (np.asarray(vertices), np.asarray(displacement))
        self._arrays = arrays

    @property
    def vertices(self) -> np.ndarray:
        return self._arrays.get()[0]

    @property
    def displacement(self) -> np.ndarray:
        return self._arrays.get()[1]

    def __repr__(self) -> str:
        return f"Frame({self.number}, skipped={self.stats.get('skipped')!r}, solves={self.stats.get('solves')})"


@dataclass(eq=False)
class _Patch:
    """One piece's grid and the stepper that holds its state."""

    proxy: ProxyGrid
    stepper: Stepper
    settled: tuple | None = None  # (load bytes, coefficients, slopes) under which it settled
    last_load: bytes | None = None  # the load of the last frame stepped
    static: Stepper | None = None  # K q = f on this grid, for the settle check (made when first needed)


@dataclass(eq=False)
class _Group:
    key: tuple
    spheres: list[ForceState]
    patches: list[_Patch] = field(default_factory=list)
    unmoved: list[str] = field(default_factory=list)  # pieces of the region left unmoved, and why


def _count_substeps(fps: float, dt: float) -> int:
    """ceil((1/fps) / dt), with a ratio that is a whole number up to round-off counted as whole."""
    ratio = (1.0 / fps) / dt
    return max(1, int(math.ceil(ratio * (1.0 - 1e-12))))


def _positive_number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SceneError(f"{name}={value!r}: expected a number > 0")
    x = float(value)
    if not math.isfinite(x) or x <= 0:
        raise SceneError(f"{name}={value!r}: expected a number > 0")
    return x


def _frame_number(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise SceneError(f"{name}={value!r}: expected an integer frame number")
    return int(value)


def _sphere_key(s: ForceState) -> tuple:
    end = None if s.end is None else tuple(float(x) for x in s.end)
    return (tuple(float(x) for x in s.center), float(s.deform_radius), end)


def _without_contained(spheres: list[ForceState]) -> list[ForceState]:
    """Drop exact repeats, and wake spheres (magnitude 0) lying inside another sphere."""
    seen: dict[tuple, ForceState] = {}
    for s in spheres:
        k = _sphere_key(s)
        if k not in seen or (s.on and not seen[k].on):
            seen[k] = s
    unique = list(seen.values())
    capsules = [s for s in unique if s.end is not None]  # line forces: exact repeats only
    unique = [s for s in unique if s.end is None]
    if len(unique) < 2:
        return unique + capsules
    c = np.array([s.center for s in unique])
    r = np.array([s.deform_radius for s in unique])
    gap = np.linalg.norm(c[:, None] - c[None, :], axis=2) + r[:, None] - r[None, :]  # <= 0: i inside j
    inside = (gap <= 0) & ~np.eye(len(unique), dtype=bool)
    # of two equal spheres keep the first; a force's own sphere is always kept
    keep = []
    for i, s in enumerate(unique):
        owners = np.flatnonzero(inside[i])
        dropped = (not s.on) and any(not (inside[j, i] and j > i) for j in owners)
        if not dropped:
            keep.append(s)
    return keep + capsules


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
        The longest substep, seconds (default 1/240); a frame is ceil((1/fps)/dt) equal substeps.
    start_frame : int
        The frame that shows the rest mesh (default 1); frames at or before it cost no solve.
    scheme : {"euler", "newmark"}
        Backward Euler (default, first order, damps) or Newmark average acceleration (second order).
    resolution, spacing, projection, region, u_axis
        The proxy grid, as in ``proxygrid.deform``. While a moving force leaves a wake, the grid of
        its region keeps the spacing of the deformation sphere's own grid (2 R / (resolution - 3)),
        so the accuracy does not change as the region grows.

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
        dt: float = 1 / 240,
        start_frame: int = 1,
        scheme: str = "euler",
        resolution: int = 33,
        spacing: float | None = None,
        projection: str = "conformal",
        region: str = "sphere",
        u_axis: Any = None,
    ) -> None:
        try:
            self.u_axis = check_options(resolution, spacing, projection, region, u_axis)
        except ProxygridError as err:
            raise SceneError(str(err)) from None
        self.resolution, self.spacing = int(resolution), (None if spacing is None else float(spacing))
        self.projection, self.region = projection, region
        self.fps = _positive_number("fps", fps)
        self.dt = _positive_number("dt", dt)
        self.start_frame = _frame_number("start_frame", start_frame)
        if scheme not in SCHEMES:
            raise SceneError(f"scheme={scheme!r}: expected one of {SCHEMES}")
        self.scheme = scheme
        self.material = Material() if material is None else material
        if not isinstance(self.material, Material):
            raise SceneError(f"material: expected a proxygrid.Material, got {type(self.material).__name__}")
        if isinstance(forces, Force):
            forces = [forces]
        self.forces = list(forces)
        for i, f in enumerate(self.forces):
            if not isinstance(f, Force):
                raise SceneError(f"forces[{i}]: expected a proxygrid.Force, got {type(f).__name__}")
            if region == "box" and f.kind == "line":
                raise SceneError(
                    f"forces[{i}]: a line force needs region='sphere' (region='box' is the thesis's square "
                    "around a point)"
                )
        self.mesh: Mesh = load_mesh(mesh)
        self._prep = prepared(self.mesh)
        self._rest = self.mesh.vertices.copy()
        self._rest.flags.writeable = False
        self._weld_order: np.ndarray | None = None
        self._weld_starts: np.ndarray | None = None
        self.substeps = _count_substeps(self.fps, self.dt)
        self._totals: Counter = Counter()
        self._time_totals = dict.fromkeys(STAGES, 0.0)
        self._skipped: Counter = Counter()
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
        first = _frame_number("first", first)
        last = _frame_number("last", last)
        if last < first:
            raise SceneError(f"frames: last ({last}) comes before first ({first})")
        for k in range(first, last + 1):
            yield self.frame(k)

    def frame(self, number: int) -> Frame:
        """One frame (see ``frames``)."""
        k = _frame_number("frame", number)
        if k <= self.start_frame:
            self._restart()
            return self._record(self._rest_frame(k))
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
        timings = dict.fromkeys(STAGES, 0.0)
        mat = self.material.at(k)
        c = mat.coefficients
        coefficients = Coefficients(c.b, c.c, c.d, density=0.0, damping=0.0)
        states = [s for s in (f.at(k) for f in self.forces) if s.on]
        disp = np.zeros_like(self._prep.vertices)
        solves = 0
        grids, grid_disp, unmoved = [], [], []
        for group in group_forces(states):
            g_states = [states[i] for i in group]
            report = DeformReport()
            for proxy in self._proxies(g_states, wake=False, timings=timings, report=report):
                grids.append(proxy)
                load = proxy.load(g_states)
                if not load.any() and not any(mat.slopes):
                    grid_disp.append(np.zeros(proxy.shape + (3,)))
                    continue
                t0 = time.perf_counter()
                q = static_solve(load, proxy.h, coefficients, mat.slopes, proxy.normal, proxy.active,
                                 edge=proxy.edge_for(mat.slopes))
                t1 = time.perf_counter()
                disp[proxy.moved] += proxy.W @ q.reshape(-1, 3)
                grid_disp.append(q)
                timings["solve"] += t1 - t0
                timings["transfer"] += time.perf_counter() - t1
                solves += 1
            unmoved.extend(report.skipped)
        stats = {
            "solves": solves,
            "factorizations": solves,
            "substeps": 0,
            "skipped": None if solves else SKIP_REST,
            "time": timings,
            "grids": grids,
            "grid_displacement": grid_disp,
            "unmoved": unmoved,
        }
        d = self.mesh.unweld(disp)
        return Frame(int(frame), self.mesh.vertices + d, d, stats)

    def summary(self) -> dict[str, Any]:
        """What the run did so far: frames, solves, factorizations, substeps, skipped frames by
        reason and seconds by stage."""
        return {
            "frames": int(self._totals["frames"]),
            "solves": int(self._totals["solves"]),
            "factorizations": int(self._totals["factorizations"]),
            "substeps": int(self._totals["substeps"]),
            "skipped": dict(self._skipped),
            "time": dict(self._time_totals),
        }

    # ----------------------------------------------------------------- running
    def _restart(self) -> None:
        w = len(self._prep.vertices)
        self._current = self.start_frame
        self._groups: dict[tuple, _Group] = {}
        self._spheres: list[ForceState] = []
        self._disp = np.zeros((w, 3))
        self._vel = np.zeros((w, 3))
        self._ids = np.zeros(0, dtype=np.int64)  # welded vertices that may be nonzero in _disp, _vel
        self._plastic: np.ndarray | None = None  # permanent displacement of the rest shape (welded)
        self._plastic_ids = np.zeros(0, dtype=np.int64)
        self._peak = 0.0
        self._last: Frame | None = None
        self._arrays = _Arrays(self._rest)  # the last frame's arrays, shared while unchanged

    def _record(self, frame: Frame) -> Frame:
        s = frame.stats
        self._totals.update(
            frames=1, solves=s["solves"], factorizations=s["factorizations"], substeps=s["substeps"]
        )
        if s["skipped"] is not None:
            self._skipped[s["skipped"]] += 1
        for k, v in s["time"].items():
            self._time_totals[k] = self._time_totals.get(k, 0.0) + v
        self._last = frame
        return frame

    def _rest_frame(self, k: int) -> Frame:
        stats = {
            "solves": 0,
            "factorizations": 0,
            "substeps": 0,
            "skipped": SKIP_START,
            "time": dict.fromkeys(STAGES, 0.0),
            "grids": [],
            "grid_displacement": [],
            "unmoved": [],
        }
        return Frame(k, stats=stats, arrays=self._arrays)

    def _proxies(
        self, spheres: list[ForceState], *, wake: bool, timings: dict, report: DeformReport | None = None
    ) -> list[ProxyGrid]:
        spacing = self.spacing
        if spacing is None and wake and self.region == "sphere":
            radii = [s.deform_radius for s in spheres if s.on] or [s.deform_radius for s in spheres]
            spacing = 2.0 * max(radii) / (self.resolution - 3)
        return proxies_for(
            self._prep,
            spheres,
            resolution=None if spacing is not None else self.resolution,
            spacing=spacing,
            projection=self.projection,
            region=self.region,
            u_axis=self.u_axis,
            report=DeformReport() if report is None else report,
            timings=timings,
        )

    def _wake(self, tol: float, current: list[ForceState]) -> list[ForceState]:
        """The previous frame's spheres still needed to hold every displaced or moving vertex.

        Newest first, a sphere is kept only if it holds such a vertex that neither the forces'
        spheres of this frame nor the spheres kept before it hold, so the wake of a moving force is
        as small as the motion it leaves behind (every vertex still moving stays in the region).
        """
        if not self._spheres or self._peak == 0:
            return []
        ids = self._ids
        moving = np.maximum(
            np.linalg.norm(self._disp[ids], axis=1), np.linalg.norm(self._vel[ids], axis=1) / self.fps
        ) > tol
        if not moving.any():
            return []
        points = self._prep.vertices[ids[moving]]
        held = inside_any(points, [shape_of(s) for s in current])
        keep = []
        for s in self._spheres:  # the previous frame's forces first, then older wake, newest first
            if held.all():
                break
            inside = inside_any(points, [shape_of(s)])
            if (inside & ~held).any():
                keep.append(s._replace(magnitude=0.0))
                held |= inside
        return keep

    def _build_group(
        self, key: tuple, spheres: list[ForceState], coefficients: Coefficients, slopes, timings, counts
    ) -> _Group:
        wake = any(not s.on for s in spheres)
        group = _Group(key, spheres)
        report = DeformReport()
        proxies = self._proxies(spheres, wake=wake, timings=timings, report=report)
        group.unmoved = list(report.skipped)
        for proxy in proxies:
            t0 = time.perf_counter()
            stepper = self._stepper(proxy, coefficients, slopes)
            t1 = time.perf_counter()
            timings["factorization"] += t1 - t0
            counts["factorizations"] += stepper.factorizations
            # carry the motion onto the new grid through the mesh
            ids = proxy.piece.vertices
            if np.any(self._disp[ids]) or np.any(self._vel[ids]):
                m, n = proxy.shape
                nodes = proxy.grid.node_uv().reshape(-1, 2)
                act = proxy.active.ravel()
                sample, _ = transfer.sample_matrix(nodes[act], proxy.lift_uv, proxy.lift_faces)
                if proxy.lift_values is not None:
                    sample = sample @ proxy.lift_values
                q = np.zeros((m * n, 3))
                v = np.zeros((m * n, 3))
                q[act] = sample @ self._disp[ids]
                v[act] = sample @ self._vel[ids]
                stepper.set_state(q.reshape(m, n, 3), v.reshape(m, n, 3), proxy.load(spheres))
            timings["transfer"] += time.perf_counter() - t1
            group.patches.append(_Patch(proxy, stepper))
        return group

    def _advance(self, k: int) -> Frame:
        """Compute frame k from the state of frame k - 1."""
        timings = dict.fromkeys(STAGES, 0.0)
        counts = Counter()
        reasons: set[str] = set()
        mat = self.material.at(k)
        coefficients, slopes = mat.coefficients, mat.slopes
        has_slope = any(slopes)
        interval = 1.0 / self.fps
        n_sub = self.substeps
        tol = WAKE_TOL * self._peak

        t0 = time.perf_counter()
        states = [f.at(k) for f in self.forces]
        pushing = [s for s in states if s.on]
        spheres = _without_contained(pushing + self._wake(tol, pushing))
        timings["region"] += time.perf_counter() - t0

        groups: dict[tuple, _Group] = {}
        for members in group_forces(spheres):
            g_spheres = [spheres[i] for i in members]
            key = tuple(sorted(_sphere_key(s) for s in g_spheres))
            group = self._groups.get(key)
            if group is None:
                group = self._build_group(key, g_spheres, coefficients, slopes, timings, counts)
            else:
                group.spheres = g_spheres  # same places; magnitudes and directions of this frame
            groups[key] = group

        # the previous frame's field is read by the carry above; from here on it is this frame's
        disp, vel = self._disp, self._vel
        disp[self._ids] = 0.0
        vel[self._ids] = 0.0
        touched = []
        grid_disp = []
        changed_plastic = False
        for group in groups.values():
            for patch in group.patches:
                st, proxy = patch.stepper, patch.proxy
                load = proxy.load(group.spheres)
                t1 = time.perf_counter()
                if tuple(float(x) for x in st.slopes) != tuple(float(x) for x in slopes):
                    patch.stepper = st = self._restep(st, proxy, coefficients, slopes)
                    counts["factorizations"] += st.factorizations
                before = st.factorizations
                st.update(coefficients, self.substep)
                timings["factorization"] += time.perf_counter() - t1
                signature = (load.tobytes(), coefficients, tuple(slopes))
                if not load.any() and not has_slope and st.at_rest:
                    reasons.add(SKIP_REST)
                elif patch.settled == signature:
                    reasons.add(SKIP_SETTLED)
                else:
                    patch.settled = None
                    t2 = time.perf_counter()
                    if self.scheme == "newmark" and signature[0] != patch.last_load:
                        # the load steps at the frame boundary: start the trapezoid from the
                        # acceleration of the new load, so a keyframed load keeps second order
                        st.set_state(st.displacement, st.velocity, load)
                    patch.last_load = signature[0]
                    st.step(load, n_sub)
                    counts["solves"] += n_sub
                    counts["substeps"] = n_sub
                    q, v = st.displacement, st.velocity
                    peak_q = float(np.abs(q).max())
                    moves = float(np.abs(v).max()) * interval
                    if not load.any() and not has_slope:
                        if max(peak_q, moves) <= REST_TOL * max(self._peak, peak_q):
                            st.reset()
                    elif moves <= SETTLE_TOL * peak_q:
                        static, made = self._static_stepper(patch, coefficients, slopes)
                        qs = static.step(load, 1)
                        counts["solves"] += 1
                        counts["factorizations"] += made
                        if np.abs(q - qs).max() <= SETTLE_TOL * np.abs(qs).max():
                            st.set_state(qs, None, load)
                            patch.settled = signature
                    timings["solve"] += time.perf_counter() - t2
                counts["factorizations"] += st.factorizations - before
                if mat.creep > 0 and not st.at_rest:
                    flowed = self._plastic_flow(patch, group, mat, load, interval)
                    changed_plastic = changed_plastic or flowed
                t3 = time.perf_counter()
                q_now = st.displacement
                grid_disp.append(q_now)
                if not st.at_rest:
                    ids = proxy.moved
                    disp[ids] += proxy.W @ q_now.reshape(-1, 3)
                    vel[ids] += proxy.W @ st.velocity.reshape(-1, 3)
                    touched.append(ids)
                timings["transfer"] += time.perf_counter() - t3

        self._groups = groups
        self._spheres = spheres
        ids = np.unique(np.concatenate(touched)) if touched else np.zeros(0, dtype=np.int64)
        changed = (
            bool(counts["solves"])
            or changed_plastic
            or ids.size != self._ids.size
            or not np.array_equal(ids, self._ids)
        )
        self._ids = ids
        if ids.size:
            self._peak = max(self._peak, float(np.linalg.norm(disp[ids], axis=1).max()))
        self._current = k
        if changed:
            t4 = time.perf_counter()
            self._arrays = self._output(ids)
            timings["transfer"] += time.perf_counter() - t4

        if counts["solves"]:
            skipped = None
        elif not groups:
            skipped = SKIP_REST
        else:
            skipped = "; ".join(sorted(reasons)) or SKIP_REST
        stats = {
            "solves": int(counts["solves"]),
            "factorizations": int(counts["factorizations"]),
            "substeps": int(counts["substeps"]),
            "skipped": skipped,
            "time": timings,
            "grids": [p.proxy for g in groups.values() for p in g.patches],
            "grid_displacement": grid_disp,
            "unmoved": [note for g in groups.values() for note in g.unmoved],
        }
        return Frame(k, stats=stats, arrays=self._arrays)

    def _output(self, ids: np.ndarray) -> _Arrays:
        """This frame's arrays, to be made when first read: the loaded vertices that are copies of
        the welded ones in ``ids`` (and of those the plastic flow moved), and their displacement."""
        if self._plastic is not None:
            ids = np.union1d(ids, self._plastic_ids)
        loaded = self._copies(ids)
        weld = self.mesh.weld_index[loaded]
        rows = self._disp[weld]
        if self._plastic is not None:
            rows = rows + self._plastic[weld]
        return _Arrays(self._rest, loaded, rows)

    def _copies(self, ids: np.ndarray) -> np.ndarray:
        """The loaded vertices that are copies of the welded vertices ``ids`` (sorted input)."""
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
        static = Coefficients(coefficients.b, coefficients.c, coefficients.d, 0.0, 0.0)
        st = patch.static
        if st is None or tuple(float(x) for x in st.slopes) != tuple(float(x) for x in slopes):
            st = patch.static = self._stepper(patch.proxy, static, slopes, scheme="euler")
            made = st.factorizations
        else:
            before = st.factorizations
            st.update(static)
            made = st.factorizations - before
        st.reset()
        return st, made

    def _plastic_flow(self, patch: _Patch, group: _Group, mat, load: np.ndarray, interval: float) -> bool:
        """Creep over one frame interval: the part of the elastic displacement beyond the yield
        becomes permanent at the rate ``creep`` (exactly, as exp(-creep t) over the interval); the
        rest shape moves by it and the elastic state gives it up. True if anything flowed."""
        st, proxy = patch.stepper, patch.proxy
        radius = max(s.deform_radius for s in group.spheres)
        limit = mat.yield_limit * radius
        q = st.displacement
        mag = np.linalg.norm(q, axis=2)
        excess = np.maximum(mag - limit, 0.0)
        if not excess.any():
            return False
        fraction = -math.expm1(-mat.creep * interval)
        with np.errstate(invalid="ignore", divide="ignore"):
            dp = np.where(mag[..., None] > 0, (fraction * excess / mag)[..., None] * q, 0.0)
        st.set_state(q - dp, st.velocity, load)
        patch.settled = None
        if self._plastic is None:
            self._plastic = np.zeros_like(self._disp)
        ids = proxy.moved
        self._plastic[ids] += proxy.W @ dp.reshape(-1, 3)
        self._plastic_ids = np.union1d(self._plastic_ids, ids)
        return True

    def _stepper(self, proxy: ProxyGrid, coefficients: Coefficients, slopes, scheme: str | None = None) -> Stepper:
        """A stepper on a proxy grid: 3 components, this scene's substep, the grid's true edge."""
        return Stepper(
            proxy.shape + (3,),
            proxy.h,
            coefficients,
            self.substep,
            scheme=self.scheme if scheme is None else scheme,
            slopes=slopes,
            normal=proxy.normal,
            active=proxy.active,
            edge=proxy.edge_for(slopes),
        )

    def _restep(self, old: Stepper, proxy: ProxyGrid, coefficients: Coefficients, slopes) -> Stepper:
        """A stepper with new slopes, carrying the state of the old one."""
        new = self._stepper(proxy, coefficients, slopes)
        new.set_state(old.displacement, old.velocity)
        return new
