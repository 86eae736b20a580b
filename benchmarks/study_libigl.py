"""Study 5, a peer a user would pick instead: libigl's bilaplacian on the mesh region, against proxygrid.

    python -m benchmarks.study_libigl [--quick] [--out DIR]

libigl (optional, the ``bench`` extra) solves the static thin plate directly on the mesh: minimize
``1/2 z' L' M^-1 L z - z' M f`` (``igl.cotmatrix``, ``igl.massmatrix`` Voronoi) over the vertices inside
the deformation sphere, with two rings of vertices around them held at zero (the region's edge
clamped: value and slope), by ``igl.min_quad_with_fixed``. proxygrid: ``deform`` (the whole pipeline:
region, flattening, proxy grid, sparse solve, transfer). Both from an already loaded mesh with its
KD-tree, the same region (the open ball), the same load (a pressure on the vertices / nodes within the
force radius), D = 1.

- Flat, randomly triangulated sheets (a jittered lattice, Delaunay) under a uniform load over the whole
  deformation disc, proxygrid with its default projection (conformal; on the denser sheets the map at
  the grid's scale, `proxygrid.pipeline.flatten.coarse`): the clamped circular plate,
  w = q (a^2 - r^2)^2 / (64 D); error = the largest error at the region's vertices relative to w(0);
  several mesh densities and grid resolutions.
- The bunny (0 to 2 subdivisions), conformal flattening, at two sites: its back (the flattest of 300
  seeded vertices) and the tip of an ear (its highest point, the site of benchmarks.scene_fps, a
  strongly curved cap): the agreement between the two (their largest difference relative to libigl's
  peak, and the peak ratio). On the ear tip the two models part: libigl bends the curved cap
  intrinsically, proxygrid bends its conformal flattening, whose scale shrinks the cap's middle.

Times are the best of a few runs, in ms: ``total`` from the mesh to the displacements, ``solve`` the
linear solve alone (proxygrid: factorization and solve of the grid system; libigl: min_quad_with_fixed).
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

from ._common import (StudyResult, best_of, bunny, bunny_flat_site, bunny_force_site, have_bunny, print_table,
                      random_sheet, save_figure, write_csv)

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
    w = np.zeros((len(mesh.welded_vertices), 3))
    w[mesh.weld_index] = verts - mesh.vertices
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
    rows = []
    sites = {"back": bunny_flat_site(), "ear tip": bunny_force_site()}
    for lv in ((0,) if quick else (0, 1, 2)):
        mesh = bunny(lv)
        prepared(mesh)
        for site, (center, direction, radius) in sites.items():
            t_igl, (w_igl, info) = best_of(
                lambda mesh=mesh, c=center, d=direction, r=radius: igl_bilaplacian(mesh, c, d, 1.0, r / 3, r), 3, 10.0)
            peak = float(np.linalg.norm(w_igl, axis=1).max())
            for res in ((33, 65) if quick else (33, 65, 129)):
                t_pg, (w_pg, pinfo) = best_of(
                    lambda mesh=mesh, res=res, c=center, d=direction, r=radius: pg_static(
                        mesh, c, d, 1.0, r / 3, r, res, "conformal"), 3, 5.0, seconds=_deform_seconds)
                rows.append({"mesh": f"bunny sub{lv}", "site": site, "vertices": len(mesh.welded_vertices),
                             "region_vertices": info["region_vertices"], "resolution": res,
                             "difference": float(np.linalg.norm(w_pg - w_igl, axis=1).max() / peak),
                             "peak_ratio": float(np.linalg.norm(w_pg, axis=1).max() / peak),
                             "libigl_ms": 1e3 * t_igl, "proxygrid_ms": 1e3 * t_pg, "speedup": t_igl / t_pg,
                             "libigl_solve_ms": 1e3 * info["solve"], "proxygrid_solve_ms": 1e3 * pinfo["solve"]})
    return rows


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
        print_table("the bunny: proxygrid (conformal) against libigl on the same region and load", agree,
                    formats={"difference": ".3f", "peak_ratio": ".3f", "libigl_ms": ".1f", "proxygrid_ms": ".1f",
                             "speedup": ".1f", "libigl_solve_ms": ".1f", "proxygrid_solve_ms": ".2f"})
        back = [r for r in agree if r["site"] == "back"]
        res.key.update(bunny_back_difference=[r["difference"] for r in back],
                       bunny_back_peak_ratio=[r["peak_ratio"] for r in back])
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
