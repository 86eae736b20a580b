"""Study 7b, issue 16: the conformal map at the grid's scale (`proxygrid.pipeline.flatten.coarse`) on dense meshes.

    python -m benchmarks.study_lattice [--quick] [--out DIR]

The same world-size region (a deformation radius of 0.8 on a jittered lattice sheet of side 2 wrapped
onto a sphere of radius 1.5, a cap of about 60 degrees) at growing mesh densities, one static conformal
deform at resolution 65 (best of 3, one BLAS thread advised): the whole call and its projection stage with
the lattice map and with the full LSCM (the lattice switched off), and the largest difference of the two
deforms relative to the peak. The lattice's system has the same size at every density; the rest of the
projection stage (orienting, checking and placing the map) still reads every vertex once.
"""

from __future__ import annotations

import numpy as np

import proxygrid as pg
from proxygrid.pipeline.flatten import coarse
from proxygrid.pipeline.select import prepared

from ._common import StudyResult, best_of, plot_ms, print_table, write_csv


def cap_mesh(n: int, radius: float = 1.5, seed: int = 0) -> pg.Mesh:
    """An n x n jittered lattice on [-1, 1]^2 laid on a sphere of ``radius`` (geodesic polar)."""
    s = np.linspace(-1.0, 1.0, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel()])
    inner = (np.abs(p) < 1.0).all(axis=1)
    p[inner] += np.random.default_rng(seed).uniform(-0.15, 0.15, (inner.sum(), 2)) * (2.0 / (n - 1))
    r = np.linalg.norm(p, axis=1)
    scale = np.divide(radius * np.sin(r / radius), r, out=np.ones_like(r), where=r > 0)
    v = np.column_stack([p * scale[:, None], radius * (np.cos(r / radius) - 1.0)])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return pg.load_mesh((v, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])))


def rows(sizes, resolution: int = 65) -> list[dict]:
    force = pg.Force([0.0, 0.0, 0.0], [0, 0, -1], 1.0, 0.25, 0.8)
    out = []
    real = coarse.worth_it
    for n in sizes:
        mesh = cap_mesh(n)
        prepared(mesh)
        row: dict = {"vertices": n * n}
        disp = {}
        for label, on in (("lattice", True), ("full", False)):
            coarse.worth_it = real if on else (lambda patch, detail: False)
            try:
                def once(mesh=mesh):
                    rep = pg.DeformReport()
                    return pg.deform(mesh, [force], resolution=resolution, report=rep), rep
                once()
                t, (moved, rep) = best_of(once, 3, 30.0)
            finally:
                coarse.worth_it = real
            disp[label] = moved - mesh.vertices
            row[f"{label}_ms"] = 1e3 * t
            row[f"{label}_projection_ms"] = 1e3 * rep.timings.get("projection", 0.0)
        row["region_vertices"] = int(sum(len(g.moved) for g in rep.grids))
        peak = np.abs(disp["full"]).max()
        row["gap_of_peak"] = float(np.abs(disp["lattice"] - disp["full"]).max() / peak)
        out.append(row)
    return out


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("lattice", "Study 7b: the conformal map at the grid's scale on dense meshes")
    table = rows((121, 181) if quick else (121, 241, 361, 481))
    res.tables["lattice"] = table
    print_table(res.title + " (a 60 degree cap, R 0.8, resolution 65; ms: best of 3)", table,
                formats={"lattice_ms": ".1f", "full_ms": ".1f", "lattice_projection_ms": ".1f",
                         "full_projection_ms": ".1f", "gap_of_peak": ".2e"})
    res.key.update(lattice=table)
    if out is not None:
        res.files.append(write_csv(out / "lattice.csv", table))
        res.add_plot(lambda plt: _plot(plt, table, out / "lattice.png"))
    return res


def _plot(plt, table, path):
    series = []
    for label, style in (("lattice", "o-"), ("full", "s--")):
        series.append((f"whole call, {label} map", style, [r[f"{label}_ms"] for r in table]))
        series.append((f"projection, {label} map", style[0] + ":", [r[f"{label}_projection_ms"] for r in table]))
    return plot_ms(plt, [r["region_vertices"] for r in table], series,
                   "region vertices (the same cap, denser meshes)", path)


if __name__ == "__main__":
    from .__main__ import main_one

    raise SystemExit(main_one(run))
