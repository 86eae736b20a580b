"""Study 6, transfer: its error against proxy-grid resolution on curved meshes, and resolution independence.

    python -m benchmarks.study_transfer [--quick] [--out DIR]

- Transfer alone: a smooth field g(u, v) = cos(pi u / R) cos(pi v / 2R) sampled at the proxy grid's
  nodes and carried to the region's vertices by W (barycentric, two triangles per cell), against g at
  the vertices' own (u, v): the largest error relative to max |g|, on an icosphere, the bunny's back and
  the bunny's ear tip (conformal flattening). Expected order 2.
- The whole deformation against a fine grid (257, 129 in the quick run) on the same curved regions:
  the largest difference of the displacements relative to the peak (the staircase edge: order about 1).
- Resolution independence: the bunny at 0, 1 and 2 midpoint subdivisions (the same surface), at the
  back site and four seeded forces, resolution 129 (65 in the quick run): peak ratio and field
  difference at the original vertices against the finest level.
"""

from __future__ import annotations

import numpy as np

import proxygrid as pg

from ._common import (StudyResult, bunny, bunny_flat_site, bunny_force_site, fitted_order, have_bunny, orders,
                      print_table, save_figure, sphere, write_csv)


def _field(uv: np.ndarray, R: float) -> np.ndarray:
    return np.cos(np.pi * uv[..., 0] / R) * np.cos(np.pi * uv[..., 1] / (2 * R))


def transfer_error(mesh, force: pg.Force, resolution: int) -> tuple[float, np.ndarray]:
    """(relative max transfer error of the smooth field, welded displacements) at one resolution."""
    report = pg.DeformReport()
    out = pg.deform(mesh, [force], resolution=resolution, report=report)
    g = report.grids[0]
    R = force.at(1.0).deform_radius
    nodes = g.grid.node_uv()
    Q = _field(nodes, R).reshape(-1)
    local = np.searchsorted(g.piece.vertices, g.moved)
    exact = _field(g.uv[local], R)
    got = g.W @ Q
    w = np.zeros((len(mesh.welded_vertices), 3))
    w[mesh.weld_index] = out - mesh.vertices
    return float(np.abs(got - exact).max() / np.abs(exact).max()), w


def seeded_forces(mesh, count: int, seed: int = 11):
    """Forces at seeded vertices, pushing inward along a random direction, radius 0.1 of the diagonal."""
    rng = np.random.default_rng(seed)
    V = mesh.welded_vertices
    diag = np.linalg.norm(V.max(0) - V.min(0))
    for p in rng.choice(len(V), size=count, replace=False):
        R = 0.1 * diag * rng.uniform(0.7, 1.3)
        yield pg.Force(V[p], rng.normal(size=3), 1.0, R / 3, R)


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("transfer", "Study 6: transfer error and resolution independence")
    resolutions = (17, 33, 65) if quick else (17, 33, 65, 129)
    ref_res = 129 if quick else 257
    cases = [("icosphere 6", sphere(6), pg.Force([0, 0, 1.0], [0, 0, -1], 1.0, 0.1, 0.3))]
    if have_bunny():
        for site, (c, d, R) in (("bunny back", bunny_flat_site()), ("bunny ear tip", bunny_force_site())):
            cases.append((site, bunny(0 if quick else 1), pg.Force(c, d, 1.0, R / 3, R)))
    else:
        res.notes.append("no bunny: transfer on the icosphere only, no resolution independence")
    rows = []
    for label, mesh, force in cases:
        _, w_ref = transfer_error(mesh, force, ref_res)
        peak = float(np.linalg.norm(w_ref, axis=1).max())
        errs, diffs = [], []
        for r in resolutions:
            e, w = transfer_error(mesh, force, r)
            errs.append(e)
            diffs.append(float(np.linalg.norm(w - w_ref, axis=1).max() / peak))
        hs = [1.0 / (r - 3) for r in resolutions]
        for r, e, p, d, pd in zip(resolutions, errs, orders(errs, hs), diffs, orders(diffs, hs), strict=True):
            rows.append({"case": label, "vertices": len(mesh.welded_vertices), "resolution": r,
                         "transfer_error": e, "transfer_order": p, "deform_vs_fine": d, "deform_order": pd})
    res.tables["transfer"] = rows
    print_table(f"{res.title}: transfer of a smooth field, and the deformation against resolution {ref_res}", rows,
                formats={"transfer_error": ".2e", "transfer_order": ".2f", "deform_vs_fine": ".2e",
                         "deform_order": ".2f"})
    fitted = {}
    for label, _, _ in cases:
        sel = [r for r in rows if r["case"] == label]
        fitted[label] = fitted_order([r["transfer_error"] for r in sel], [1.0 / (r["resolution"] - 3) for r in sel])
    res.key.update(transfer_orders=fitted,
                   transfer_errors={c: [r["transfer_error"] for r in rows if r["case"] == c] for c in fitted},
                   deform_vs_fine={c: [r["deform_vs_fine"] for r in rows if r["case"] == c] for c in fitted})

    indep = []
    if have_bunny():
        levels = (0, 1) if quick else (0, 1, 2)
        resolution = 65 if quick else 129
        meshes = {lv: bunny(lv) for lv in levels}
        n0 = len(meshes[0].vertices)
        finest = meshes[levels[-1]]
        forces = [("back", pg.Force(*bunny_flat_site()[:2], 1.0, bunny_flat_site()[2] / 3, bunny_flat_site()[2]))]
        forces += [(f"seeded {k}", f) for k, f in enumerate(seeded_forces(meshes[0], 2 if quick else 4))]
        for label, force in forces:
            fine = (pg.deform(finest, [force], resolution=resolution) - finest.vertices)[:n0]
            pf = float(np.linalg.norm(fine, axis=1).max())
            for lv in levels[:-1]:
                m = meshes[lv]
                d = (pg.deform(m, [force], resolution=resolution) - m.vertices)[:n0]
                indep.append({"force": label, "level": lv, "against": levels[-1], "resolution": resolution,
                              "vertices": len(m.welded_vertices), "finest_vertices": len(finest.welded_vertices),
                              "peak_ratio": float(np.linalg.norm(d, axis=1).max() / pf),
                              "field_difference": float(np.linalg.norm(d - fine, axis=1).max() / pf)})
        print_table("resolution independence: the bunny against its finest subdivision, at the original vertices "
                    "(field difference relative to the finest peak)", indep,
                    formats={"peak_ratio": ".4f", "field_difference": ".4f"})
        res.key.update(independence_peak=max(abs(r["peak_ratio"] - 1) for r in indep),
                       independence_field=max(r["field_difference"] for r in indep))
    res.tables["independence"] = indep
    if out is not None:
        res.files.append(write_csv(out / "transfer.csv", rows))
        if indep:
            res.files.append(write_csv(out / "resolution_independence.csv", indep))
        def draw(plt):
            fig, ax = plt.subplots(figsize=(5, 3.6))
            for k, (label, _, _) in enumerate(cases):
                sel = [r for r in rows if r["case"] == label]
                x = [r["resolution"] for r in sel]
                ax.loglog(x, [r["transfer_error"] for r in sel], "-o", color=f"C{k}", ms=4, label=f"{label}: transfer")
                ax.loglog(x, [r["deform_vs_fine"] for r in sel], "--s", color=f"C{k}", ms=4,
                          label=f"{label}: deformation vs {ref_res}")
            ax.set_xlabel("proxy-grid resolution (nodes per side)")
            ax.set_ylabel("relative max error")
            ax.legend(fontsize=6)
            return save_figure(fig, out / "transfer.png")

        res.add_plot(draw)
    return res


if __name__ == "__main__":
    from .__main__ import main_one

    main_one(run)
