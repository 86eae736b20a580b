"""Study 7b, issue 16: the conformal map at the grid's scale (`proxygrid.pipeline.flatten.coarse`) on dense meshes.

    python -m benchmarks.study_lattice [--quick] [--out DIR]

The same world-size region (a deformation radius of 0.8 on a jittered lattice sheet of side 2 wrapped
onto a sphere of radius 1.5, a cap of about 60 degrees) at growing mesh densities, one static conformal
deform at resolution 65 (best of 3, one BLAS thread advised): the whole call and its projection stage with
the lattice map and with the full LSCM (the lattice switched off). The lattice's system has the same size
at every density; the rest of the projection stage (orienting, checking and placing the map) still reads
every vertex once.

What is judged against what (issue 28, item 5)
----------------------------------------------
Each map's dent is judged by its error against an answer that uses no grid, with the other map's error
beside it, not by the distance between the two. The sheet's vertices lie on the sphere of radius 1.5, and
on the smooth sphere the region (3D distance from the pole < 0.8) is the clamped spherical cap of chord
0.8 (half-angle alpha = 2 asin(0.8 / 3), 30.9 degrees), the load (magnitude 1 within 0.25 of the pole, 3D)
its cap of chord 0.25 (beta = 2 asin(0.25 / 3)), D = 1: the exact answer is
``plate_reference().cap_reference(alpha, beta, q=1, D=1, R=1.5)`` (tests/_plate_reference.py) at each
vertex's geodesic angle. w is the displacement along the force's direction (0, 0, -1), as in
`benchmarks.truth.proxygrid_field`. ``*_peak_error``: the largest w over the region's vertices over the
exact answer's largest on the same vertices, minus 1; ``*_field_error``: the largest |w - w_exact| over the
region's vertices over that same exact peak (the exact w(0) to 2e-5: no vertex sits on the pole).
``difference`` is the old figure, kept and so labelled: the largest |d_lattice - d_full| over the full
map's peak, the distance of the two maps' dents (it judges neither).

The mesh is a polyhedron inscribed in the sphere, so its own plate differs from the smooth one by
O(h^2) in the mesh's spacing h = 2 / (n - 1): ``polyhedron_gap`` is the largest distance from the sphere
of a region face's centroid (about 2 h^2 / 9 R). On the smallest size the full mode also solves the
grid-free surface plate of `benchmarks.truth` on the mesh itself (levels (0, 1), 13 to 18 s; quick mode skips
it) and gives both maps' errors against it beside their errors against the exact cap, to show the two
references agree.

Measured (full mode, 34 s; main after each node took the part of its cell inside the force's ball,
one BLAS thread, a shared two-core machine: the times are noisy, the errors not):

    mesh vertices  region   lattice ms (proj.)  full ms (proj.)  peak (field) error: lattice  full               gap
     14,641          7,415    110 (58) not used    108 (57)         1.46e-3 (1.57e-3)   1.46e-3 (1.57e-3)   6.2e-5
     58,081         29,678    170 (82)             348 (260)        1.04e-3 (1.08e-3)   1.70e-3 (1.70e-3)   1.6e-5
    130,321         66,736    328 (181)            820 (673)        4.95e-4 (1.10e-3)   1.71e-3 (1.71e-3)   7.1e-6
    231,361        118,662    595 (354)           1617 (1380)       2.66e-4 (1.24e-3)   1.74e-3 (1.74e-3)   4.0e-6

(the two maps' ``difference``: 0, 6.6e-4, 1.2e-3, 1.5e-3 of the peak.)

Judged by that error, the lattice map is as accurate as the full LSCM or more at every density (0.64
to 1.00 times its field error), and the whole call 2.0 to 2.7 times faster where it is used: the old
``difference`` (up to 0.15 % of the peak) is the lattice map being the closer to the exact answer, not
its error. The two references agree on the 121 x 121 sheet: `benchmarks.truth` (levels (0, 1), 10 to 18 s) is
-1.9e-5 (peak) and 1.9e-5 (field) from the exact cap, within its own uncertainty (7.9e-5), and each
map's error against it is 1.48e-3 (1.59e-3) against 1.46e-3 (1.57e-3) against the exact cap; with levels
(0, 1, 2) (116 s, 6.7 GB, run once) -2.0e-5 and 2.0e-5. The polyhedron's gap falls as h^2 (15.5 times
from 121 to 481). Before the load's edge took each node's part of its cell (8566def) both maps were at
5.3e-3 to 7.3e-3: that was the load's O(h) area error, not the map's.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

import proxygrid as pg
from proxygrid.pipeline.flatten import coarse
from proxygrid.pipeline.select import prepared

from ._common import StudyResult, along, best_of, errors_against, plot_ms, print_table, welded_displacement, write_csv

#: The sphere the sheet is wrapped on, and the force (on its pole, the origin, pushing inward).
SPHERE_RADIUS = 1.5
FORCE = dict(center=(0.0, 0.0, 0.0), direction=(0.0, 0.0, -1.0), magnitude=1.0, force_radius=0.25, deform_radius=0.8)
#: The levels of `benchmarks.truth.truth` on the smallest size (full mode only).
TRUTH_LEVELS = (0, 1)
MAPS = ("lattice", "full")


def cap_mesh(n: int, radius: float = SPHERE_RADIUS, seed: int = 0) -> pg.Mesh:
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


def exact_cap():
    """The clamped plate on the smooth sphere's cap under `FORCE` (chords to geodesic half-angles)."""
    from .study_cap import plate_reference

    alpha = 2 * math.asin(FORCE["deform_radius"] / (2 * SPHERE_RADIUS))
    beta = 2 * math.asin(FORCE["force_radius"] / (2 * SPHERE_RADIUS))
    return plate_reference().cap_reference(alpha, beta, q=FORCE["magnitude"], D=1.0, R=SPHERE_RADIUS)


def exact_on(mesh: pg.Mesh, cap) -> tuple[np.ndarray, np.ndarray, float]:
    """(the region's welded vertex ids, the exact w there, the polyhedron's gap from the sphere)."""
    V, F = mesh.welded_vertices, mesh.welded_faces
    inside = np.linalg.norm(V - np.asarray(FORCE["center"]), axis=1) < FORCE["deform_radius"]
    ids = np.flatnonzero(inside)
    rel = V[ids] - np.array([0.0, 0.0, -SPHERE_RADIUS])
    theta = np.arctan2(np.linalg.norm(rel[:, :2], axis=1), rel[:, 2])
    centroids = V[F[inside[F].any(axis=1)]].mean(axis=1)
    gap = float(np.max(SPHERE_RADIUS - np.linalg.norm(centroids - np.array([0.0, 0.0, -SPHERE_RADIUS]), axis=1)))
    return ids, cap(theta), gap


def deform_both(mesh: pg.Mesh, resolution: int, repeat: int = 3) -> dict:
    """Per map ("lattice", "full"): the whole call's and its projection stage's best time (s), the
    welded displacement, the report and the warnings' messages (recorded: a row counts them)."""
    force = pg.Force(**FORCE)
    real = coarse.worth_it
    out = {}
    for label in MAPS:
        coarse.worth_it = real if label == "lattice" else (lambda patch, detail: False)
        try:
            def once(mesh=mesh):
                rep = pg.DeformReport()
                with warnings.catch_warnings(record=True) as said:
                    warnings.simplefilter("always", pg.ProxygridWarning)
                    moved = pg.deform(mesh, [force], resolution=resolution, report=rep)
                return moved, rep, [str(w.message) for w in said]
            if repeat > 1:
                once()
            t, (moved, rep, said) = best_of(once, repeat, 30.0)
        finally:
            coarse.worth_it = real
        out[label] = dict(seconds=t, projection=rep.timings.get("projection", 0.0),
                          disp=welded_displacement(mesh, moved), report=rep, warnings=said)
    return out


def rows(sizes, resolution: int = 65) -> list[dict]:
    cap = exact_cap()
    out = []
    for n in sizes:
        mesh = cap_mesh(n)
        prepared(mesh)
        ids, w_exact, gap = exact_on(mesh, cap)
        both = deform_both(mesh, resolution)
        row: dict = {"vertices": n * n,
                     "region_vertices": int(sum(len(g.moved) for g in both["full"]["report"].grids))}
        for label in MAPS:
            row[f"{label}_ms"] = 1e3 * both[label]["seconds"]
            row[f"{label}_projection_ms"] = 1e3 * both[label]["projection"]
        for label in MAPS:
            e = errors_against(along(both[label]["disp"], FORCE["direction"]), ids, w_exact)
            row[f"{label}_peak_error"] = e["peak_error"]
            row[f"{label}_field_error"] = e["field_error"]
        full = both["full"]["disp"]
        row["difference"] = float(np.abs(both["lattice"]["disp"] - full).max() / np.abs(full).max())
        row["polyhedron_gap"] = gap
        row["warnings"] = sum(len(both[m]["warnings"]) for m in MAPS)
        out.append(row)
    return out


def truth_check(n: int, resolution: int = 65, levels=TRUTH_LEVELS) -> list[dict]:
    """On the n x n sheet: `benchmarks.truth.truth` (the grid-free plate on the mesh itself) against the
    exact cap, and each map's error against both references."""
    from .truth import truth

    cap = exact_cap()
    mesh = cap_mesh(n)
    ids, w_exact, _ = exact_on(mesh, cap)
    t0 = time.perf_counter()
    ref = truth(mesh, FORCE["center"], FORCE["direction"], FORCE["magnitude"], FORCE["force_radius"],
                FORCE["deform_radius"], levels=levels)
    seconds = time.perf_counter() - t0
    if not np.array_equal(ref.vertices, ids):
        raise RuntimeError("study_lattice: truth()'s region is not the exact cap's vertices")
    vs = errors_against(ref.extrapolated, np.arange(len(ids)), w_exact)
    out = [{"vertices": n * n, "what": f"truth {levels}", "vs_exact_peak": vs["peak_error"],
            "vs_exact_field": vs["field_error"], "vs_truth_peak": 0.0, "vs_truth_field": 0.0,
            "truth_uncertainty": ref.relative_uncertainty, "seconds": seconds}]
    both = deform_both(mesh, resolution, repeat=1)
    for label in MAPS:
        w = along(both[label]["disp"], FORCE["direction"])
        e, t = errors_against(w, ids, w_exact), errors_against(w, ref.vertices, ref.extrapolated, ref.peak)
        out.append({"vertices": n * n, "what": f"{label} map", "vs_exact_peak": e["peak_error"],
                    "vs_exact_field": e["field_error"], "vs_truth_peak": t["peak_error"],
                    "vs_truth_field": t["field_error"], "truth_uncertainty": None, "seconds": None})
    return out


def verdict(table: list[dict]) -> str:
    """The judgement, by each map's error against the exact cap (not by their difference): the lattice
    map passes where its peak and field errors are at most 1.1 times the full LSCM's."""
    ratio = [r["lattice_field_error"] / r["full_field_error"] for r in table]
    worse = [r["vertices"] for r in table if r["lattice_field_error"] > 1.1 * r["full_field_error"]
             or abs(r["lattice_peak_error"]) > 1.1 * abs(r["full_peak_error"])]

    def span(key):
        values = [abs(r[key]) for r in table]
        return f"{min(values):.2e} to {max(values):.2e}"

    say = (f"against the exact cap the lattice map's peak error is {span('lattice_peak_error')}, its field error "
           f"{span('lattice_field_error')} of the peak ({min(ratio):.2f} to {max(ratio):.2f} times the full LSCM's), "
           f"the full LSCM's {span('full_peak_error')} and {span('full_field_error')}")
    if not worse:
        return f"verdict: the lattice map is as accurate as the full LSCM or more at every density: {say}"
    return (f"verdict: the lattice map is less accurate than the full LSCM (over 1.1 times its error) at "
            f"{', '.join(map(str, worse))} vertices: {say}")


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("lattice", "Study 7b: the conformal map at the grid's scale on dense meshes")
    sizes = (121, 181) if quick else (121, 241, 361, 481)
    table = rows(sizes)
    res.tables["lattice"] = table
    errs = {f"{m}_{k}_error": ".2e" for m in MAPS for k in ("peak", "field")}
    print_table(res.title + " (a 60 degree cap, R 0.8, resolution 65; ms: best of 3; errors against the exact "
                "clamped cap on the smooth sphere; difference: lattice against full, max / peak)", table,
                formats={"lattice_ms": ".1f", "full_ms": ".1f", "lattice_projection_ms": ".1f",
                         "full_projection_ms": ".1f", "difference": ".2e", "polyhedron_gap": ".1e"} | errs)
    judged = verdict(table)
    print(judged)
    res.key.update(lattice=table, verdict=judged)
    if quick:
        res.notes.append(f"quick: the grid-free reference (benchmarks.truth, levels {TRUTH_LEVELS}, about 13 s) "
                         "on the smallest sheet is skipped")
    else:
        check = truth_check(sizes[0])
        res.tables["references"] = check
        print_table(f"the two references on the {sizes[0]} x {sizes[0]} sheet: benchmarks.truth on the mesh "
                    "against the exact cap, and each map's error against both (peak, field / peak)", check,
                    formats={k: ".2e" for k in ("vs_exact_peak", "vs_exact_field", "vs_truth_peak", "vs_truth_field",
                                                "truth_uncertainty")} | {"seconds": ".1f"})
        res.key.update(references=check)
    if out is not None:
        for name, rows_ in res.tables.items():
            res.files.append(write_csv(out / ("lattice.csv" if name == "lattice" else f"lattice_{name}.csv"), rows_))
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
