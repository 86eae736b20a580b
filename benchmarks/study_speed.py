"""Study 7, issue 16's figures: the whole call's cost against the mesh's density, and forces in time.

    python -m benchmarks.study_speed [--quick] [--out DIR]

- Density independence: the same world-size region (the top of the bunny's head, a deformation radius
  covering about 5 % of the surface, `_common.bunny_force_site`) deformed statically (conformal) on
  the bunny at 0, 1 and 2 midpoint subdivisions (quick: 0 and 1) at one grid resolution: the whole
  call's time (best of 3) by stage, the region's vertex count, the peak displacement (the grid is
  the same, so the peak should be too: its spread is a sanity check of the meshes' agreement, not of
  the dent), and each deform's error against an answer that uses no grid (issue 28, item 5): the
  grid-free surface plate of `benchmarks.truth` (levels (0, 1, 2); quick mode (0, 1), without an
  observed order; `_common.bunny_truth`, shared with study 5) solved once, on the bunny itself, along
  -y. The subdivided meshes are the same polyhedron, and trimesh's midpoint subdivision keeps the
  bunny's vertices first and in order (checked: the first n welded vertices of every level are the
  bunny's), so every level is compared with that one reference at the bunny's own vertices:
  ``peak_error`` (its largest w there over the reference's peak, minus 1) and ``field_error`` (the
  largest |w - w_ref| there over the reference's peak), w the displacement along the force.
- Forces in time on the most subdivided of those meshes (quick: the bunny itself): a force held in
  place and one moving one deformation radius across the head over the run (`benchmarks.scene_fps`'s
  set-up, 48 frames; quick: 6), the Scene's default scheme: frames per second (the first frame, which
  builds the grid, included; the frames' whole-mesh arrays not read), ms per frame by stage, the first
  and last frame's time (does a frame grow with the frames already run) and the wake's shape count.
- The whole call against libigl at equal error is study 5's ``match`` table (``python -m benchmarks
  --only libigl``).

Issue 16's targets (the twice-subdivided bunny at 65: a moving force at 24 frames/s or more, a static
conformal deform under 80 ms, the time at 2 subdivisions within 1.5 times the time at 0) are printed
against the figures; they are benchmarks, not tests.

Measured (full mode, 28 s; main after each node took the part of its cell inside the force's ball, one
BLAS thread, a shared two-core machine: the times are noisy, the errors not), the density table at 65
nodes against the reference (its uncertainty 0.03 %):

    subdivisions  vertices  region  total ms  peak       peak error  field error
    0              34,834    1,043      39.8  1.200e-08   +6.83 %     7.95 %
    1             139,122    4,152      71.3  1.191e-08   +5.23 %     6.22 %
    2             556,051   16,616     229.6  1.205e-08   +6.46 %     7.40 %

Judged by that error, the dent at this site (the ear tip: a conformal scale that varies 20 times over
the region, issue 28's study_truth) is 5 to 7 % too deep at every density (20 to 23 % before the load's
edge took each node's part of its cell, 8566def); the peaks' spread across subdivisions (1.1 %) says
only that the meshes agree. In time: a held force 64 frames/s, a moving one 3.2.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

import proxygrid as pg
from proxygrid.pipeline.select import prepared

from ._common import (StudyResult, along, best_of, bunny, bunny_force_site, bunny_truth, errors_against, have_bunny,
                      plot_ms, print_table, truth_levels, welded_displacement, write_csv)

STAGES = ("region", "projection", "grid", "factorization", "solve", "transfer")


def density(levels, resolution: int, truth_at: tuple[int, ...] | None = None) -> list[dict]:
    """One static conformal deform of the same region at each subdivision level; with ``truth_at``
    (levels of `benchmarks.truth.truth`), each one's error against that grid-free reference on the
    bunny, at the bunny's own vertices (trimesh's midpoint subdivision keeps them first, in order:
    checked)."""
    center, direction, radius = bunny_force_site()
    force = pg.Force(center, direction, 1.0, radius / 3, radius)
    ref = None if truth_at is None else bunny_truth("ear tip", truth_at)
    base = bunny(0).welded_vertices
    rows = []
    for lv in levels:
        mesh = bunny(lv)
        prepared(mesh)

        def once(mesh=mesh):
            rep = pg.DeformReport()
            with warnings.catch_warnings(record=True) as said:
                warnings.simplefilter("always", pg.ProxygridWarning)
                out = pg.deform(mesh, [force], resolution=resolution, projection="conformal", report=rep)
            return out, rep, len(said)

        once()
        t, (out, rep, said) = best_of(once, 3, 20.0)
        disp = np.linalg.norm(out - mesh.vertices, axis=1)
        row = {"subdivisions": lv, "vertices": len(mesh.welded_vertices),
               "region_vertices": int(sum(len(g.moved) for g in rep.grids)), "resolution": resolution,
               "total_ms": 1e3 * t, "peak": float(disp.max()), "finite": bool(np.isfinite(out).all())}
        if ref is not None:
            if not np.array_equal(mesh.welded_vertices[:len(base)], base):
                raise RuntimeError(f"study_speed: bunny sub{lv} does not keep the bunny's vertices first")
            w = along(welded_displacement(mesh, out), direction)
            row.update(errors_against(w, ref.vertices, ref.extrapolated, ref.peak))
        row.update({f"{k}_ms": 1e3 * rep.timings.get(k, 0.0) for k in STAGES if k in rep.timings})
        row["warnings"] = said
        rows.append(row)
    return rows


def in_time(level: int, resolution: int, frames: int) -> list[dict]:
    """A held and a moving force over ``frames`` frames: fps and ms per frame by stage."""
    mesh = bunny(level)
    prepared(mesh)
    V = mesh.welded_vertices
    center, direction, radius = bunny_force_site()
    top = V[np.argmin(np.linalg.norm(V - center, axis=1))]
    end = V[np.argmin(np.linalg.norm(V - (top + np.array([radius, 0.0, 0.0])), axis=1))]
    material = pg.Material(density=1.0, damping=20.0)
    forces = {"held": pg.Force(top, direction, 40.0, radius / 3, radius),
              "moving": pg.Force({1: top.tolist(), 1 + frames: end.tolist()}, direction, 40.0, radius / 3, radius)}
    rows = []
    for label, force in forces.items():
        scene = pg.Scene(mesh, material, [force], resolution=resolution, projection="conformal")
        scene.frame(scene.start_frame)
        per_frame, peaks = [], []
        t0 = time.perf_counter()
        for fr in scene.frames(scene.start_frame + 1, scene.start_frame + frames):
            per_frame.append(sum(fr.stats.time.values()))
            peaks.append(max([float(np.abs(q).max()) for q in fr.stats.grid_displacement] or [0.0]))
        wall = time.perf_counter() - t0
        d = fr.displacement  # the whole mesh's arrays only once: they are an output, not the frame's work
        finite = bool(np.isfinite(d).all()) and bool(np.isfinite(peaks).all())
        peak = float(np.linalg.norm(d, axis=1).max())
        summary = scene.summary()
        row = {"force": label, "subdivisions": level, "vertices": len(V), "resolution": resolution,
               "frames": frames, "fps": frames / wall, "ms_per_frame": 1e3 * wall / frames,
               "first_frame_ms": 1e3 * per_frame[0], "last_frame_ms": 1e3 * per_frame[-1],
               "wake_spheres": len(scene._spheres), "peak": peak, "finite": finite}
        row.update({f"{k}_ms": 1e3 * v / frames for k, v in summary["time"].items()})
        rows.append(row)
    return rows


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("speed", "Study 7: the whole call against the mesh's density, and forces in time")
    if not have_bunny():
        res.skipped = "no bunny (../shared/meshes/stanford-bunny.obj): study 7 not run"
        return res
    levels = (0, 1) if quick else (0, 1, 2)
    resolution = 33 if quick else 65
    ref_levels = truth_levels(quick)
    dens = density(levels, resolution, ref_levels)
    res.tables["density"] = dens
    print_table(res.title + ": the same region at each subdivision (static conformal deform, best of 3; "
                f"peak_error, field_error: against the grid-free reference, benchmarks.truth at levels {ref_levels} "
                "on the bunny, at its own vertices)", dens,
                formats={k: ".1f" for k in ("total_ms", *(f"{s}_ms" for s in STAGES))}
                | {"peak": ".4g", "peak_error": "+.2%", "field_error": ".2%"})
    ratio = dens[-1]["total_ms"] / dens[0]["total_ms"]
    peaks = [r["peak"] for r in dens]
    spread = (max(peaks) - min(peaks)) / max(peaks)
    judged = (f"judged by the error against the reference: at {dens[0]['subdivisions']} subdivisions peak "
              f"{dens[0]['peak_error']:+.2%}, field {dens[0]['field_error']:.2%} of the peak; at "
              f"{dens[-1]['subdivisions']}: peak {dens[-1]['peak_error']:+.2%}, field {dens[-1]['field_error']:.2%} "
              f"(the peaks' spread across subdivisions, {spread:.2%}, says only that the meshes agree)")
    print(judged)
    if quick:
        res.notes.append(f"quick: the reference at levels {ref_levels} only (no observed order)")
    res.key.update(density_time_ratio=ratio, density_peak_spread=spread,
                   density_finite=all(r["finite"] for r in dens), static_ms=dens[-1]["total_ms"],
                   density_peak_error=[r["peak_error"] for r in dens],
                   density_field_error=[r["field_error"] for r in dens], density_verdict=judged)
    timed = in_time(0 if quick else levels[-1], resolution, 6 if quick else 48)
    res.tables["in_time"] = timed
    print_table("forces in time (the Scene's default scheme; ms per frame by stage)", timed,
                formats={k: ".1f" for k in ("fps", "ms_per_frame", "first_frame_ms", "last_frame_ms",
                                              *(f"{s}_ms" for s in STAGES))} | {"peak": ".4g"})
    by = {r["force"]: r for r in timed}
    res.key.update(held_fps=by["held"]["fps"], moving_fps=by["moving"]["fps"],
                   moving_growth=by["moving"]["last_frame_ms"] / by["moving"]["first_frame_ms"],
                   in_time_finite=all(r["finite"] for r in timed), in_time_peaks=[r["peak"] for r in timed])
    targets = [("moving force, frames/s", by["moving"]["fps"], ">=", 24.0),
               ("held force, frames/s", by["held"]["fps"], ">=", 60.0),
               ("static conformal deform, ms", dens[-1]["total_ms"], "<", 80.0),
               (f"time at {levels[-1]} / time at 0 subdivisions", ratio, "<=", 1.5)]
    res.tables["targets"] = [{"target": name, "figure": fig, "goal": f"{op} {goal:g}",
                              "met": bool(fig >= goal if op == ">=" else fig <= goal if op == "<=" else fig < goal)}
                             for name, fig, op, goal in targets]
    print_table("issue 16's targets" + (" (quick sizes: not the targets' meshes)" if quick else ""),
                res.tables["targets"], formats={"figure": ".2f"})
    if out is not None:
        for name, rows in res.tables.items():
            res.files.append(write_csv(out / f"speed_{name}.csv", rows))
        res.add_plot(lambda plt: _plot(plt, dens, out / "speed.png"))
    return res


def _plot(plt, dens, path):
    series = [("whole call", "o-", [r["total_ms"] for r in dens])]
    series += [(stage, ".--", [r.get(f"{stage}_ms", np.nan) for r in dens])
               for stage in ("projection", "grid", "solve")]
    return plot_ms(plt, [r["region_vertices"] for r in dens], series,
                   "region vertices (the same region, 0 to 2 subdivisions)", path)


if __name__ == "__main__":
    from .__main__ import main_one

    raise SystemExit(main_one(run))
