"""Study 3, the pipeline per frame and per stage, against mesh size and against grid resolution.

    python -m benchmarks.study_pipeline [--quick] [--out DIR]

A Scene (density 1, damping 20, a force of 40 along -y at the top of the bunny's head, resolution 65,
fps 24, dt 1/240: 10 substeps a frame, as benchmarks.scene_fps) on the bunny midpoint-subdivided 0 to 3
times (35k to 2.2M vertices) and on icospheres (10k to 655k). Per mesh: the first solved frame (it
builds the region, the flattening, the grid and W, and factorizes), the mean of the next frames under a
force held in place whose magnitude changes every frame (the grid and factorization reused: solves and
transfer only; a constant load would settle and cost nothing), and a force moving every frame
(everything rebuilt every frame), by stage, milliseconds. Two series: the same deformation radius on every level
(the region's vertex count grows 4x per level with the mesh) and a radius halved per level (the region's
vertex count stays put while the mesh grows): the per-frame time follows the region, not the mesh.
Writing (binary PLY of the whole mesh) is timed apart; rendering too, in the full run (pyvista
off-screen, 640 x 360), when it works here.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import proxygrid as pg
from proxygrid.pipeline.select import prepared

from ._common import (StudyResult, bunny, bunny_force_site, have_bunny, print_table, save_figure, sphere,
                      write_csv)

STAGES = ("region", "projection", "grid", "factorization", "solve", "transfer")
MATERIAL = pg.Material(density=1.0, damping=20.0)
HELD_FRAMES = 5


def _stage_ms(frames) -> dict[str, float]:
    n = max(1, len(frames))
    return {s: 1e3 * sum(f.stats["time"][s] for f in frames) / n for s in STAGES}


def frame_costs(mesh, center, direction, radius, resolution: int, moving_frames: int = 4) -> dict:
    """Per-stage ms of the first solved frame, the steady held frames after it and a moving force."""
    prepared(mesh)
    # in place, its magnitude changing every frame, so every frame solves (a held load would settle)
    pulse = {k: (40.0 if k % 2 else 20.0) for k in range(2, 4 + HELD_FRAMES)}
    held = pg.Force(center, direction, pulse, radius / 3, radius)
    scene = pg.Scene(mesh, MATERIAL, [held], resolution=resolution, projection="conformal")
    scene.frame(1)
    t0 = time.perf_counter()
    first = scene.frame(2)
    first_wall = time.perf_counter() - t0
    steady, walls = [], []
    for k in range(3, 3 + HELD_FRAMES):
        t0 = time.perf_counter()
        f = scene.frame(k)
        walls.append(time.perf_counter() - t0)
        if f.stats["solves"]:
            steady.append(f)
    steady_wall = float(np.mean(walls)) if walls else float("nan")
    grid = first.stats["grids"][0]
    region_vertices = int(len(grid.moved))
    # a force moving by a tenth of its radius every frame along the grid's u direction
    V = mesh.welded_vertices
    path = {}
    for k in range(1, moving_frames + 2):
        target = center + (k - 1) * 0.1 * radius * np.array([1.0, 0.0, 0.0])
        path[k] = V[np.argmin(np.linalg.norm(V - target, axis=1))].tolist()
    moving = pg.Scene(mesh, MATERIAL, [pg.Force(path, direction, 40.0, radius / 3, radius)],
                      resolution=resolution, projection="conformal")
    moving.frame(1)
    t0 = time.perf_counter()
    mframes = [moving.frame(k) for k in range(2, moving_frames + 2)]
    moving_wall = (time.perf_counter() - t0) / moving_frames
    return {"region_vertices": region_vertices, "grid": f"{grid.shape[0]}x{grid.shape[1]}",
            "active_nodes": int(grid.active.sum()),
            "first": _stage_ms([first]), "first_wall_ms": 1e3 * first_wall,
            "steady": _stage_ms(steady), "steady_wall_ms": 1e3 * steady_wall, "steady_frames": len(steady),
            "steady_factorizations": float(np.mean([f.stats["factorizations"] for f in steady])) if steady else 0.0,
            "moving": _stage_ms(mframes), "moving_wall_ms": 1e3 * moving_wall,
            "last_vertices": mframes[-1].vertices}


def write_ms(mesh, vertices) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        pg.save_mesh(Path(tmp) / "frame.ply", mesh, vertices)
        return 1e3 * (time.perf_counter() - t0)


def render_ms(mesh, center, direction, radius) -> float | None:
    """One off-screen render of a static frame, ms (None when rendering fails here)."""
    try:
        from proxygrid.render.frames import render_frames

        scene = pg.Scene(mesh, pg.Material(), [pg.Force(center, direction, 1.0, radius / 3, radius)])
        frames = [scene.frame(1), scene.frame(2)]
        with tempfile.TemporaryDirectory() as tmp:
            render_frames(frames[:1], tmp, scene=scene, size=(640, 360))  # warm up the render window
            t0 = time.perf_counter()
            render_frames(frames[1:], tmp, scene=scene, size=(640, 360), name="b")
            return 1e3 * (time.perf_counter() - t0)
    except Exception as err:  # noqa: BLE001 - any failure of the optional renderer is reported, not fatal
        print(f"  (rendering not timed: {type(err).__name__}: {err})")
        return None


def _row(label, series, mesh, costs, **extra) -> dict:
    row = {"series": series, "mesh": label, "vertices": len(mesh.welded_vertices), **extra,
           "region_vertices": costs["region_vertices"], "grid": costs["grid"], "active_nodes": costs["active_nodes"]}
    for part in ("first", "steady", "moving"):
        row[f"{part}_ms"] = costs[f"{part}_wall_ms"]
    row["steady_factorizations"] = costs["steady_factorizations"]
    for s in STAGES:
        row[f"steady_{s}"] = costs["steady"][s]
    for s in STAGES:
        row[f"moving_{s}"] = costs["moving"][s]
    for s in STAGES:
        row[f"first_{s}"] = costs["first"][s]
    return row


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("pipeline", "Study 3: the pipeline per frame and per stage")
    rows: list[dict] = []
    levels = (0,) if quick else (0, 1, 2, 3)
    spheres = (5, 6) if quick else (5, 6, 7, 8)
    # spheres: a cap of radius 0.3 on the unit sphere (2.2 % of the surface)
    for s in spheres:
        m = sphere(s)
        c = pg.Force([0, 0, 1.0], [0, 0, -1], 1, 0.1, 0.3).center
        costs = frame_costs(m, c, np.array([0.0, 0.0, -1.0]), 0.3, 65)
        rows.append(_row(f"icosphere {s}", "sphere, fixed radius", m, costs, radius=0.3, resolution=65,
                         write_ms=write_ms(m, costs["last_vertices"]), render_ms=None))
    if have_bunny():
        center, direction, radius = bunny_force_site()
        for lv in levels:
            m = bunny(lv)
            for series, r in (("bunny, fixed radius", radius), ("bunny, fixed region size", radius / 2**lv)):
                if series.endswith("size") and lv == 0:
                    continue  # the same run as the fixed radius
                costs = frame_costs(m, center, direction, r, 65)
                rows.append(_row(f"bunny sub{lv}", series, m, costs, radius=r, resolution=65,
                                 write_ms=write_ms(m, costs["last_vertices"]) if series.endswith("radius") else None,
                                 render_ms=None if quick or series.endswith("size")
                                 else render_ms(m, center, direction, r)))
    else:
        res.notes.append(f"no bunny at {bunny.__module__}: bunny series skipped")
    res.tables["mesh_size"] = rows
    cols = ["series", "mesh", "vertices", "region_vertices", "first_ms", "steady_ms", "steady_factorizations",
            "moving_ms", "steady_solve",
            "steady_transfer", "moving_region", "moving_projection", "moving_grid", "moving_factorization",
            "write_ms", "render_ms"]
    fmt = {c: ".1f" for c in cols if c.endswith("_ms") or c.startswith(("steady_", "moving_"))}
    print_table(f"{res.title} against mesh size (resolution 65, 10 substeps; ms per frame; steady: force in place, "
                "grid reused; moving: rebuilt every frame)", rows, cols, fmt)

    # against grid resolution, on one mesh
    res_rows = []
    if have_bunny():
        lv = 0 if quick else 2
        m = bunny(lv)
        center, direction, radius = bunny_force_site()
        for resolution in ((17, 33, 65) if quick else (17, 33, 65, 129, 257)):
            costs = frame_costs(m, center, direction, radius, resolution, moving_frames=2 if resolution > 129 else 4)
            res_rows.append(_row(f"bunny sub{lv}", "bunny, resolution", m, costs, radius=radius,
                                 resolution=resolution))
        print_table(f"against grid resolution (bunny sub{lv}, ms per frame)", res_rows,
                    ["mesh", "resolution", "grid", "active_nodes", "region_vertices", "first_ms", "steady_ms",
                     "moving_ms", "steady_solve", "steady_transfer", "first_factorization", "moving_projection"],
                    {c: ".1f" for c in ("first_ms", "steady_ms", "moving_ms", "steady_solve", "steady_transfer",
                                        "first_factorization", "moving_projection")})
    res.tables["resolution"] = res_rows
    key = {}
    b2 = next((r for r in rows if r["mesh"] == "bunny sub2" and r["series"] == "bunny, fixed radius"), None)
    if b2:
        key["bunny_sub2_steady_ms"] = b2["steady_ms"]
        key["bunny_sub2_moving_ms"] = b2["moving_ms"]
        print(f"  target: a frame of the twice-subdivided bunny at 65 with 10 substeps < 50 ms: held (grid "
              f"reused) {b2['steady_ms']:.1f} ms, moving (rebuilt) {b2['moving_ms']:.1f} ms")
    fixed = [r for r in rows if r["series"] in ("bunny, fixed region size",) or
             (r["series"] == "bunny, fixed radius" and r["mesh"] == "bunny sub0")]
    if len(fixed) >= 2:
        key["fixed_region_moving_ratio"] = fixed[-1]["moving_ms"] / fixed[0]["moving_ms"]
        key["fixed_region_mesh_ratio"] = fixed[-1]["vertices"] / fixed[0]["vertices"]
    sph = [r for r in rows if r["series"].startswith("sphere")]
    key["sphere_steady_ms"] = [r["steady_ms"] for r in sph]
    key["sphere_vertices"] = [r["vertices"] for r in sph]
    key["sphere_region_vertices"] = [r["region_vertices"] for r in sph]
    res.key.update(key)
    if out is not None:
        res.files.append(write_csv(out / "pipeline_mesh_size.csv", rows))
        if res_rows:
            res.files.append(write_csv(out / "pipeline_resolution.csv", res_rows))
        res.add_plot(lambda plt: _plot(plt, rows, res_rows, out / "pipeline.png"))
    return res


def _plot(plt, rows, res_rows, path):
    fig, axes = plt.subplots(1, 3 if res_rows else 2, figsize=(12 if res_rows else 8, 3.6))
    markers = {"sphere, fixed radius": "o", "bunny, fixed radius": "s", "bunny, fixed region size": "^"}
    for series, mk in markers.items():
        sel = [r for r in rows if r["series"] == series or (series.endswith("size") and r["mesh"] == "bunny sub0"
                                                             and r["series"] == "bunny, fixed radius")]
        if not sel:
            continue
        for ax, x in zip(axes[:2], ("vertices", "region_vertices"), strict=True):
            ax.loglog([r[x] for r in sel], [r["moving_ms"] for r in sel], "-" + mk, color="C3", ms=4,
                      label=f"{series}: moving")
            ax.loglog([r[x] for r in sel], [r["steady_ms"] for r in sel], ":" + mk, color="C0", ms=4,
                      label=f"{series}: held")
    axes[0].set_xlabel("mesh vertices")
    axes[1].set_xlabel("region vertices")
    for ax in axes[:2]:
        ax.set_ylabel("ms per frame (10 substeps, 65 x 65)")
    axes[0].legend(fontsize=6)
    if res_rows:
        ax = axes[2]
        x = [r["resolution"] for r in res_rows]
        bottom = np.zeros(len(res_rows))
        for k, s in enumerate(STAGES):
            vals = np.array([r[f"moving_{s}"] for r in res_rows])
            ax.bar(range(len(x)), vals, bottom=bottom, color=f"C{k}", label=s)
            bottom += vals
        ax.set_xticks(range(len(x)), [str(v) for v in x])
        ax.set_xlabel(f"grid resolution ({res_rows[0]['mesh']})")
        ax.set_ylabel("ms per moving frame, by stage")
        ax.legend(fontsize=6)
    return save_figure(fig, path)


if __name__ == "__main__":
    from .__main__ import main_one

    main_one(run)
