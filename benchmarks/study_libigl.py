"""Study 5, a peer a user would pick instead: libigl's bilaplacian on the mesh region, against proxygrid.

    python -m benchmarks.study_libigl [--quick] [--out DIR]

libigl (optional, the ``bench`` extra) solves the static thin plate directly on the mesh: minimize
``1/2 z' L' M^-1 L z - z' M f`` (``igl.cotmatrix``, ``igl.massmatrix`` Voronoi) over the vertices inside
the deformation sphere, with two rings of vertices around them held at zero (the region's edge
clamped: value and slope), by ``igl.min_quad_with_fixed``. proxygrid: ``deform`` (the whole pipeline:
region, flattening, proxy grid, sparse solve, transfer). Both from an already loaded mesh with its
KD-tree, the same region (the open ball), the same load (a pressure on the vertices / nodes within the
force radius), D = 1. Each is judged by its error against an answer that uses no grid (issue 28, item 5),
never by its distance to the other:

- Flat, randomly triangulated sheets (a jittered lattice, Delaunay) under a uniform load over the whole
  deformation disc, proxygrid with its default projection (conformal; on the denser sheets the map at
  the grid's scale, `proxygrid.pipeline.flatten.coarse`): against the exact clamped circular plate,
  w = q (a^2 - r^2)^2 / (64 D); error = the largest error at the region's vertices relative to w(0);
  several mesh densities and grid resolutions.
- The bunny (0 to 2 subdivisions), conformal flattening, at two sites: its back (`_common.bunny_flat_site`,
  the flattest of 300 seeded vertices, pushed along its fitted plane's inward normal) and the tip of its
  taller ear (`_common.bunny_force_site`, its highest point along +y, pushed along -y: the site of
  benchmarks.scene_fps and study 7, a strongly curved cap), force radius a third of the deformation
  radius. The reference is `benchmarks.truth.truth` (the grid-free surface plate, levels (0, 1, 2);
  quick mode (0, 1), without an observed order) on the bunny itself, at the same vertices, centers and
  radii as `benchmarks.truth.bunny_sites`'s "back" and "head top" and along each site's own direction
  (which only names the component w: the load is magnitude times direction, so w = d . direction
  solves the scalar plate for both methods). The subdivided meshes are the same polyhedron and
  trimesh's midpoint subdivision keeps the bunny's vertices first and in order (checked), so the same
  reference serves there, at those vertices. Per row: each one's ``peak_error`` (its largest w there
  over the reference's peak, minus 1) and ``field_error`` (the largest |w - w_ref| there over the
  reference's peak), the reference's own uncertainty, and, kept and so labelled, the old figures of
  their agreement: ``difference`` (the largest |d_pg - d_igl| over libigl's peak) and ``peak_ratio``.

Times are the best of a few runs, in ms: ``total`` from the mesh to the displacements, ``solve`` the
linear solve alone (proxygrid: factorization and solve of the grid system; libigl: min_quad_with_fixed).

Measured (full mode, 145 s; main after each node took the part of its cell inside the force's ball, one
BLAS thread, a shared two-core machine: the times are noisy, the errors not). The bunny against the
reference (peak error / field error; the reference's uncertainty 0.003 % on the back, 0.03 % on the ear tip):

    mesh  site     libigl          proxygrid 33     proxygrid 65     proxygrid 129    difference 33/65/129
    sub0  back     +7.70 / 7.75 %  +1.16 / 1.16 %   +0.25 / 0.25 %   +0.12 / 0.18 %   0.067 0.071 0.071
    sub1  back     +4.09 / 4.09 %  +1.23 / 1.23 %   +0.22 / 0.22 %   +0.09 / 0.09 %   0.034 0.039 0.039
    sub2  back     +1.87 / 1.87 %  +1.27 / 1.27 %   +0.22 / 0.22 %   +0.08 / 0.08 %   0.013 0.018 0.018
    sub0  ear tip  +9.09 / 9.19 %  +17.21 / 22.77 % +6.83 / 7.95 %   +3.45 / 4.72 %   0.141 0.092 0.073
    sub1  ear tip  +4.22 / 4.26 %  +16.67 / 22.23 % +5.23 / 6.22 %   -0.01 / 1.34 %   0.175 0.037 0.054
    sub2  ear tip  +2.15 / 2.17 %  +18.84 / 24.41 % +6.46 / 7.40 %   -0.65 / 1.39 %   0.219 0.059 0.035

Judged by that error: on the back proxygrid is within 1.3 % of the reference at every grid and density
(0.25 % from 65 nodes on) and closer than libigl in all 9 rows (libigl's error is first order in the
mesh: 7.7, 4.1, 1.9 %). On the ear tip, whose conformal map's scale varies 20 times between its 5th and
95th percentiles (issue 28's study_truth: a case for an atlas of charts), proxygrid's dent is 17 to 19 %
too deep at 33 nodes, 5 to 7 % at 65 and within 1.4 % (field) at 129 on the subdivided bunnies; libigl is
the closer in 5 of 9 rows. (Before the load's edge took each node's part of its cell, 8566def, the ear
tip read +9 / +19.5 / +3.3 % at 33 / 65 / 129: the load's area error, of changing sign, hid part of the
map's.) The old ``difference`` says nothing of which is wrong. On the flat sheets (against the exact
disc) proxygrid at 33 nodes is at 0.8 % at every density and libigl at 9.9 to 1.2 %, 1.0 to 22 times
slower for its whole call at 3.4k to 209k region vertices.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import scipy.sparse as sp

import proxygrid as pg
from proxygrid.registry import DEFAULT_PROJECTION
from proxygrid.pipeline.select import prepared
from solver import Coefficients, static_solve

from ._common import (StudyResult, along, best_of, bunny, bunny_flat_site, bunny_force_site, bunny_truth,
                      errors_against, have_bunny, print_table, random_sheet, save_figure, truth_levels,
                      welded_displacement, write_csv)

STATIC = Coefficients(1.0, 2.0, 1.0, density=0.0, damping=0.0)


def igl_available() -> bool:
    try:
        import igl  # noqa: F401
    except ImportError:
        return False
    return True


def igl_bilaplacian(mesh, center, direction, magnitude, force_radius, radius) -> tuple[np.ndarray, dict]:
    """Welded displacements (w, 3) of the clamped static plate on the region, and its timings (s)."""
    import igl

    t0 = time.perf_counter()
    prep = prepared(mesh)
    V, F = prep.vertices, prep.faces
    idx = np.asarray(prep.tree.query_ball_point(center, radius), dtype=np.int64)
    inside = idx[np.linalg.norm(V[idx] - center, axis=1) < radius]
    # two rings of faces around the region: ring-1 vertices then get a complete Laplacian
    faces1 = np.unique(prep.incidence[inside].indices)
    ring = np.unique(F[faces1].ravel())
    faces2 = np.unique(prep.incidence[ring].indices)
    sub_faces = F[faces2]
    verts = np.unique(sub_faces.ravel())
    local = np.searchsorted(verts, sub_faces)
    Vs = V[verts]
    free = np.isin(verts, inside, assume_unique=True)
    known = np.flatnonzero(~free)
    t1 = time.perf_counter()
    L = igl.cotmatrix(Vs, local)
    M = igl.massmatrix(Vs, local, igl.MASSMATRIX_TYPE_VORONOI)
    Minv = sp.diags(1.0 / M.diagonal())
    Q = (L.T @ Minv @ L).tocsc()
    f = np.zeros((len(verts), 3))
    loaded = free & (np.linalg.norm(Vs - center, axis=1) <= force_radius * (1 + 1e-9))
    f[loaded] = magnitude * np.asarray(direction, float) / np.linalg.norm(direction)
    B = -(M @ f)
    t2 = time.perf_counter()
    Z = igl.min_quad_with_fixed(Q, B, known, np.zeros((known.size, 3)))
    t3 = time.perf_counter()
    out = np.zeros_like(V)
    out[verts[free]] = Z[free]
    return out, {"total": t3 - t0, "solve": t3 - t2, "assembly": t2 - t1, "region_vertices": int(free.sum())}


def pg_static(mesh, center, direction, magnitude, force_radius, radius, resolution, projection):
    """Welded displacements (w, 3) from proxygrid.deform, its wall time ("total") and the solve-only
    time of its grid system (timed apart, after the call)."""
    force = pg.Force(center, direction, magnitude, force_radius, radius)
    report = pg.DeformReport()
    with warnings.catch_warnings():
        # the flat sheet's load covers the whole disc (force radius 2a, deformation radius a), as libigl's
        # does: the warning that says so is the point, not news (it stays in report.warnings)
        warnings.filterwarnings("ignore", r"forces\[0\]: its force radius .* exceeds its deformation radius",
                                pg.ProxygridWarning)
        t0 = time.perf_counter()
        verts = pg.deform(mesh, [force], resolution=resolution, projection=projection, report=report)
        total = time.perf_counter() - t0
    w = welded_displacement(mesh, verts)
    g = report.grids[0]
    load = g.load([force.at(1.0)])
    edge = g.edge_for((0, 0, 0, 0)) if hasattr(g, "edge_for") else None  # the true edge, where the grid has one
    solve, _ = best_of(lambda: static_solve(load, g.h, STATIC, normal=g.normal, active=g.active, edge=edge), 3, 1.0)
    return w, {"total": total, "solve": solve, "region_vertices": int(len(g.moved)),
               "active_nodes": int(g.active.sum())}


def _deform_seconds(result) -> float:
    """`pg_static`'s own timing of its deform (not of the solve-only timing after it)."""
    return result[1]["total"]


def flat_sheets(quick: bool) -> list[dict]:
    rows = []
    a, q = 1.0, 1.0
    w0 = q * a**4 / 64
    points = (4_000, 16_000) if quick else (10_000, 40_000, 150_000, 600_000)
    resolutions = (33, 65) if quick else (33, 65, 129, 257)
    center = np.zeros(3)
    for n_points in points:
        V, F = random_sheet(n_points, 1.5, seed=1)
        mesh = pg.load_mesh((V, F), name=f"sheet-{n_points}")
        prepared(mesh)
        r = np.linalg.norm(V[:, :2], axis=1)
        inside = r < a
        exact = (a * a - r[inside] ** 2) ** 2 * q / 64

        def err(w, inside=inside, exact=exact):
            return float(np.abs(w[inside, 2] - exact).max() / w0)

        t_igl, (w_igl, info) = best_of(lambda mesh=mesh: igl_bilaplacian(mesh, center, [0, 0, 1], q, 2 * a, a), 3,
                                       10.0)
        rows.append({"method": "libigl", "sheet_vertices": len(V), "region_vertices": info["region_vertices"],
                     "resolution": None, "error": err(w_igl), "peak_error": abs(w_igl[:, 2].max() / w0 - 1),
                     "total_ms": 1e3 * t_igl, "solve_ms": 1e3 * info["solve"]})
        for res in resolutions:
            t_pg, (w_pg, pinfo) = best_of(
                lambda res=res, mesh=mesh: pg_static(mesh, center, [0, 0, 1], q, 2 * a, a, res, DEFAULT_PROJECTION),
                3, 5.0, seconds=_deform_seconds)
            rows.append({"method": "proxygrid", "sheet_vertices": len(V), "region_vertices": pinfo["region_vertices"],
                         "resolution": res, "error": err(w_pg), "peak_error": abs(w_pg[:, 2].max() / w0 - 1),
                         "total_ms": 1e3 * t_pg, "solve_ms": 1e3 * pinfo["solve"]})
    return rows


def bunny_agreement(quick: bool) -> list[dict]:
    """libigl and proxygrid (conformal) on the bunny's back and ear tip, each judged by its error against
    the grid-free reference (`_common.bunny_truth`, on the bunny; the subdivided meshes are the same
    polyhedron with its vertices first, so it is compared at those), beside their difference."""
    rows = []
    sites = {"back": bunny_flat_site(), "ear tip": bunny_force_site()}
    refs = {site: bunny_truth(site, truth_levels(quick)) for site in sites}
    n0 = len(bunny(0).welded_vertices)
    for lv in ((0,) if quick else (0, 1, 2)):
        mesh = bunny(lv)
        prepared(mesh)
        if not np.array_equal(mesh.welded_vertices[:n0], bunny(0).welded_vertices):
            raise RuntimeError(f"study_libigl: bunny sub{lv} does not keep the bunny's vertices first")
        for site, (center, direction, radius) in sites.items():
            ref = refs[site]
            t_igl, (w_igl, info) = best_of(
                lambda mesh=mesh, c=center, d=direction, r=radius: igl_bilaplacian(mesh, c, d, 1.0, r / 3, r), 3, 10.0)
            e_igl = errors_against(along(w_igl, direction), ref.vertices, ref.extrapolated, ref.peak)
            peak = float(np.linalg.norm(w_igl, axis=1).max())
            for res in ((33, 65) if quick else (33, 65, 129)):
                t_pg, (w_pg, pinfo) = best_of(
                    lambda mesh=mesh, res=res, c=center, d=direction, r=radius: pg_static(
                        mesh, c, d, 1.0, r / 3, r, res, "conformal"), 3, 5.0, seconds=_deform_seconds)
                e_pg = errors_against(along(w_pg, direction), ref.vertices, ref.extrapolated, ref.peak)
                rows.append({"mesh": f"bunny sub{lv}", "site": site, "vertices": len(mesh.welded_vertices),
                             "region_vertices": info["region_vertices"], "resolution": res,
                             "libigl_peak_error": e_igl["peak_error"], "libigl_field_error": e_igl["field_error"],
                             "proxygrid_peak_error": e_pg["peak_error"], "proxygrid_field_error": e_pg["field_error"],
                             "truth_uncertainty": ref.relative_uncertainty,
                             "difference": float(np.linalg.norm(w_pg - w_igl, axis=1).max() / peak),
                             "peak_ratio": float(np.linalg.norm(w_pg, axis=1).max() / peak),
                             "libigl_ms": 1e3 * t_igl, "proxygrid_ms": 1e3 * t_pg, "speedup": t_igl / t_pg,
                             "libigl_solve_ms": 1e3 * info["solve"], "proxygrid_solve_ms": 1e3 * pinfo["solve"]})
    return rows


def bunny_verdict(rows: list[dict]) -> str:
    """The judgement, by each one's field error against the reference (not by their difference)."""
    def span(sel, key):
        return f"{min(r[key] for r in sel):.1%} to {max(r[key] for r in sel):.1%}"

    parts = []
    for site in dict.fromkeys(r["site"] for r in rows):
        sel = [r for r in rows if r["site"] == site]
        better = sum(r["proxygrid_field_error"] < r["libigl_field_error"] for r in sel)
        parts.append(f"{site}: proxygrid's field error {span(sel, 'proxygrid_field_error')}, libigl's "
                     f"{span(sel, 'libigl_field_error')} (proxygrid the closer in {better} of {len(sel)} rows)")
    return "verdict, by the error against the grid-free reference: " + "; ".join(parts)


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("libigl", "Study 5: libigl's bilaplacian on the mesh against proxygrid")
    if not igl_available():
        res.skipped = "libigl is not installed (pip install -e '.[bench]'): study 5 not run"
        return res
    sheet = flat_sheets(quick)
    res.tables["sheet"] = sheet
    print_table(res.title + ": flat sheets, clamped circular plate (error: relative to w(0); ms: best of 3)", sheet,
                formats={"error": ".2e", "peak_error": ".2e", "total_ms": ".1f", "solve_ms": ".2f"})
    # at each density: the cheapest proxygrid resolution at libigl's error or better, and the speed ratio
    match = []
    for nv in sorted({r["sheet_vertices"] for r in sheet}):
        ig = next(r for r in sheet if r["method"] == "libigl" and r["sheet_vertices"] == nv)
        pgs = [r for r in sheet if r["method"] == "proxygrid" and r["sheet_vertices"] == nv]
        ok = [r for r in pgs if r["error"] <= ig["error"]]
        best = ok[0] if ok else pgs[-1]
        match.append({"region_vertices": ig["region_vertices"], "libigl_error": ig["error"],
                      "libigl_ms": ig["total_ms"], "resolution": best["resolution"], "proxygrid_error": best["error"],
                      "proxygrid_ms": best["total_ms"], "speedup": ig["total_ms"] / best["total_ms"],
                      "solve_speedup": ig["solve_ms"] / best["solve_ms"], "at_equal_error": bool(ok)})
    print_table("at libigl's error: the coarsest proxygrid grid that reaches it (or the finest tried)", match,
                formats={"libigl_error": ".2e", "proxygrid_error": ".2e", "libigl_ms": ".1f", "proxygrid_ms": ".1f",
                         "speedup": ".1f", "solve_speedup": ".1f"})
    res.tables["match"] = match
    res.key.update(match=match)
    if have_bunny():
        agree = bunny_agreement(quick)
        res.tables["bunny"] = agree
        levels = truth_levels(quick)
        print_table(f"the bunny: libigl and proxygrid (conformal) against the grid-free reference (benchmarks.truth, "
                    f"levels {levels}) on the same region and load (peak: largest w / the reference's - 1; field: "
                    "max |w - w_ref| / its peak; difference: proxygrid against libigl, max / libigl's peak)", agree,
                    columns=["mesh", "site", "region_vertices", "resolution", "libigl_peak_error",
                             "libigl_field_error", "proxygrid_peak_error", "proxygrid_field_error",
                             "truth_uncertainty", "difference", "peak_ratio"],
                    formats={k: "+.2%" for k in ("libigl_peak_error", "proxygrid_peak_error")}
                    | {k: ".2%" for k in ("libigl_field_error", "proxygrid_field_error")} | {"truth_uncertainty": ".3%"}
                    | {"difference": ".3f", "peak_ratio": ".3f"})
        print_table("the bunny: their times (ms, best of 3)", agree,
                    columns=["mesh", "site", "vertices", "resolution", "libigl_ms", "proxygrid_ms", "speedup",
                             "libigl_solve_ms", "proxygrid_solve_ms"],
                    formats={"libigl_ms": ".1f", "proxygrid_ms": ".1f", "speedup": ".1f", "libigl_solve_ms": ".1f",
                             "proxygrid_solve_ms": ".2f"})
        judged = bunny_verdict(agree)
        print(judged)
        if quick:
            res.notes.append(f"quick: the bunny's reference at levels {levels} only (no observed order)")
        back = [r for r in agree if r["site"] == "back"]
        res.key.update(bunny_back_difference=[r["difference"] for r in back],
                       bunny_back_peak_ratio=[r["peak_ratio"] for r in back], bunny_verdict=judged,
                       bunny_errors={site: {k: [r[k] for r in agree if r["site"] == site] for k in (
                           "libigl_peak_error", "libigl_field_error", "proxygrid_peak_error",
                           "proxygrid_field_error")} for site in ("back", "ear tip")})
    else:
        res.notes.append("no bunny: the agreement on the bunny not run")
    if out is not None:
        for name, rows in res.tables.items():
            res.files.append(write_csv(out / f"libigl_{name}.csv", rows))
        res.add_plot(lambda plt: _plot(plt, sheet, out / "libigl.png"))
    return res


def _plot(plt, sheet, path):
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    dens = sorted({r["sheet_vertices"] for r in sheet})
    ig = [next(r for r in sheet if r["method"] == "libigl" and r["sheet_vertices"] == d) for d in dens]
    ax.loglog([r["total_ms"] for r in ig], [r["error"] for r in ig], "-s", color="C3", label="libigl (by density)")
    for r in ig:
        ax.annotate(f"{r['region_vertices'] // 1000}k", (r["total_ms"], r["error"]), fontsize=6, xytext=(3, 3),
                    textcoords="offset points")
    for k, d in enumerate(dens):
        sel = [r for r in sheet if r["method"] == "proxygrid" and r["sheet_vertices"] == d]
        ax.loglog([r["total_ms"] for r in sel], [r["error"] for r in sel], "-o", color=f"C{k}", ms=3, alpha=0.8,
                  label=f"proxygrid, {sel[0]['region_vertices'] // 1000}k region vertices (33..)")
    ax.set_xlabel("ms per static deformation (whole call)")
    ax.set_ylabel("max error / w(0), clamped disc")
    ax.legend(fontsize=6)
    return save_figure(fig, path)


if __name__ == "__main__":
    from .__main__ import main_one

    main_one(run)
