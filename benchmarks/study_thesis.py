"""Study 4, the thesis's approach on its own ground: a regular lattice solved on its own vertices with a
dense solve at every substep, against proxygrid's Scene on the same scene.

    python -m benchmarks.study_thesis [--quick] [--out DIR]

A flat regular lattice (spacing 1/32) and a force at a lattice vertex; the thesis's region (the square
bounding the deformation disc, clamped on its border, DESIGN.md region="box"), so with a planar
projection and the lattice's spacing the proxy grid's nodes are the lattice's vertices. The thesis:
``Stepper(backend="dense")`` on the lattice as the grid, which assembles and solves the dense system at
every substep. proxygrid: ``Scene(region="box", projection="planar", spacing=lattice spacing)``, which
builds its grid once and reuses one sparse factorization. Backward Euler, 10 substeps a frame (fps 24,
dt 1/240), a load held in place from frame 2. Per frame: wall times, their ratio, and the largest
difference of the displacements at the vertices over the frames, relative to the peak.
"""

from __future__ import annotations

import time

import numpy as np

import proxygrid as pg
from solver import Stepper

from ._common import StudyResult, lattice, print_table, save_figure, write_csv

SPACING = 1.0 / 32
MATERIAL = pg.Material(b=1.0, c=2.0, d=1.0, density=1.0, damping=5.0)


def compare(n: int, frames: int) -> dict:
    """Thesis against Scene on a box of n x n lattice nodes, over ``frames`` solved frames."""
    R = (n - 1) / 2 * SPACING
    V, F = lattice(SPACING, 1.25 * R + 2 * SPACING)
    center = np.zeros(3)
    force = pg.Force(center, [0, 0, -1], 10.0, R / 3, R)
    t0 = time.perf_counter()
    scene = pg.Scene((V, F), MATERIAL, [force], spacing=SPACING, projection="planar", region="box",
                     u_axis=[1, 0, 0], scheme="euler", dt=1 / 240)  # the thesis's scheme and substeps
    setup = time.perf_counter() - t0
    scene.frame(1)
    scene_walls, disp = [], []
    for k in range(2, frames + 2):
        t0 = time.perf_counter()
        fr = scene.frame(k)
        scene_walls.append(time.perf_counter() - t0)
        disp.append(np.array(fr.displacement))
    grid = fr.stats["grids"][0]
    if grid.shape != (n, n):
        raise RuntimeError(f"the box grid is {grid.shape}, expected {(n, n)}")
    # the thesis: the lattice's own vertices inside the box are the grid
    key = np.rint(V[:, :2] / SPACING).astype(int) + (n - 1) // 2
    inside = (key >= 0).all(axis=1) & (key < n).all(axis=1)
    load = np.zeros((n, n, 3))
    x = (np.arange(n) - (n - 1) // 2) * SPACING
    r = np.hypot(x[:, None], x[None, :])
    load[r <= force.at(2).force_radius * (1 + 1e-9)] = [0.0, 0.0, -10.0]
    coefficients = MATERIAL.at(2).coefficients
    thesis = Stepper((n, n, 3), SPACING, coefficients, scene.substep, backend="dense")
    thesis_walls, diff, peak = [], 0.0, 0.0
    for k in range(frames):
        t0 = time.perf_counter()
        q = thesis.step(load, scene.substeps)
        thesis_walls.append(time.perf_counter() - t0)
        mine = np.zeros_like(V)
        mine[inside] = q[key[inside, 0], key[inside, 1]]
        diff = max(diff, float(np.abs(disp[k] - mine).max()))
        peak = max(peak, float(np.abs(mine).max()))
    scene_first, scene_rest = scene_walls[0], float(np.mean(scene_walls[1:])) if frames > 1 else scene_walls[0]
    thesis_frame = float(np.mean(thesis_walls))
    return {"n": n, "unknowns": 3 * (n - 2) ** 2, "lattice_vertices": len(V), "substeps": scene.substeps,
            "thesis_ms": 1e3 * thesis_frame, "scene_first_ms": 1e3 * (scene_first + setup),
            "scene_ms": 1e3 * scene_rest, "ratio": thesis_frame / scene_rest,
            "ratio_first": thesis_frame / (scene_first + setup), "difference": diff / peak}


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("thesis", "Study 4: the thesis's dense solve on the lattice against proxygrid's Scene")
    plan = ((17, 3), (33, 3)) if quick else ((17, 4), (33, 4), (65, 2))
    rows = [compare(n, frames) for n, frames in plan]
    res.tables["thesis"] = rows
    print_table(res.title + " (ms per frame of 10 substeps; scene_first includes making the Scene; ratio: "
                "thesis / scene per frame; difference: relative max over the frames)", rows,
                formats={"thesis_ms": ".1f", "scene_first_ms": ".1f", "scene_ms": ".2f", "ratio": ".0f",
                         "ratio_first": ".1f", "difference": ".1e"})
    res.key.update(ratio={r["n"]: r["ratio"] for r in rows}, difference=max(r["difference"] for r in rows))
    if out is not None:
        res.files.append(write_csv(out / "thesis.csv", rows))
        def draw(plt):
            fig, ax = plt.subplots(figsize=(4.5, 3.4))
            x = [r["unknowns"] for r in rows]
            ax.loglog(x, [r["thesis_ms"] for r in rows], "-s", color="C3", label="thesis: dense solve per substep")
            ax.loglog(x, [r["scene_first_ms"] for r in rows], ":o", color="C0", label="proxygrid: first frame")
            ax.loglog(x, [r["scene_ms"] for r in rows], "-o", color="C0", label="proxygrid: next frames")
            for r in rows:
                ax.annotate(f"{r['ratio']:.0f}x", (r["unknowns"], r["thesis_ms"]), fontsize=7, xytext=(3, -9),
                            textcoords="offset points")
            ax.set_xlabel("unknowns (3 components)")
            ax.set_ylabel("ms per frame (10 substeps)")
            ax.legend(fontsize=7)
            return save_figure(fig, out / "thesis.png")

        res.add_plot(draw)
    return res


if __name__ == "__main__":
    from .__main__ import main_one

    main_one(run)
