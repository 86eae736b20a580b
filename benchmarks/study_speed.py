"""Study 7, issue 16's figures: the whole call's cost against the mesh's density, and forces in time.

    python -m benchmarks.study_speed [--quick] [--out DIR]

- Density independence: the same world-size region (the top of the bunny's head, a deformation radius
  covering about 5 % of the surface, `_common.bunny_force_site`) deformed statically (conformal) on
  the bunny at 0, 1 and 2 midpoint subdivisions (quick: 0 and 1) at one grid resolution: the whole
  call's time (best of 3) by stage, the region's vertex count, and the peak displacement (the grid is
  the same, so the peak should be too: its spread is the sanity check).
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
"""

from __future__ import annotations

import time

import numpy as np

import proxygrid as pg
from proxygrid.pipeline.select import prepared

from ._common import StudyResult, best_of, bunny, bunny_force_site, have_bunny, plot_ms, print_table, write_csv

STAGES = ("region", "projection", "grid", "factorization", "solve", "transfer")


def density(levels, resolution: int) -> list[dict]:
    """One static conformal deform of the same region at each subdivision level."""
    center, direction, radius = bunny_force_site()
    force = pg.Force(center, direction, 1.0, radius / 3, radius)
    rows = []
    for lv in levels:
        mesh = bunny(lv)
        prepared(mesh)

        def once(mesh=mesh):
            rep = pg.DeformReport()
            out = pg.deform(mesh, [force], resolution=resolution, projection="conformal", report=rep)
            return out, rep

        once()
        t, (out, rep) = best_of(once, 3, 20.0)
        disp = np.linalg.norm(out - mesh.vertices, axis=1)
        row = {"subdivisions": lv, "vertices": len(mesh.welded_vertices),
               "region_vertices": int(sum(len(g.moved) for g in rep.grids)), "resolution": resolution,
               "total_ms": 1e3 * t, "peak": float(disp.max()), "finite": bool(np.isfinite(out).all())}
        row.update({f"{k}_ms": 1e3 * rep.timings.get(k, 0.0) for k in STAGES if k in rep.timings})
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
    dens = density(levels, resolution)
    res.tables["density"] = dens
    print_table(res.title + ": the same region at each subdivision (static conformal deform, best of 3)", dens,
                formats={k: ".1f" for k in ("total_ms", *(f"{s}_ms" for s in STAGES))} | {"peak": ".4g"})
    ratio = dens[-1]["total_ms"] / dens[0]["total_ms"]
    peaks = [r["peak"] for r in dens]
    res.key.update(density_time_ratio=ratio, density_peak_spread=(max(peaks) - min(peaks)) / max(peaks),
                   density_finite=all(r["finite"] for r in dens), static_ms=dens[-1]["total_ms"])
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
