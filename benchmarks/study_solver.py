"""Study 1, the solver: error against wall time on three problems with known answers, every backend.

    python -m benchmarks.study_solver [--quick] [--out DIR]

- the clamped square plate under a uniform load, centre deflection against the series value
  0.00126532 q a^4 / D (Timoshenko and Woinowsky-Krieger print 0.00126);
- the clamped circular plate on a masked grid, against w = q (a^2 - r^2)^2 / (64 D), with the staircase
  rule (DESIGN.md) and with the curved edge (``edge=``);
- a dynamic manufactured solution q = sin^2(pi u) sin^2(pi v) T(t), T = sin(10 t) + t^2 / 2, under its
  continuous load, dt = h, backward Euler and Newmark, the error the largest over t = 1/8, ..., 1.

Grids of 9 to 257 nodes per side (the dense backend, which assembles and solves the dense system at
every step as the thesis did, only up to 65). Errors are relative maxima over the grid; times are wall
times from the coefficients to the answer (assembly, factorization, solves).
"""

from __future__ import annotations

import math
import time

import numpy as np

from solver import Coefficients, Stepper, edge_fractions_circle, static_solve

from . import solver_step
from ._common import StudyResult, best_of, fitted_order, orders, print_table, save_figure, write_csv

#: The clamped square plate's centre deflection, q a^4 / D (series solution, 6 digits).
SQUARE_COEFFICIENT = 0.00126532
#: Timoshenko's table value, 3 digits.
SQUARE_PUBLISHED = 0.00126
PLATE = Coefficients(b=1.0, c=2.0, d=1.0, density=0.0, damping=0.0)
#: The dynamic problem: anisotropic, lightly damped.
DYNAMIC = Coefficients(b=1.0, c=0.7, d=2.0, density=1.0, damping=0.5)
T_END = 1.0
#: T(t) = sin(OMEGA t) + t^2 / 2: fast enough that the time error shows at dt = h.
OMEGA = 10.0
#: The disc of radius 1 sits in a square of side 2 DISC_HALF (one node or more of margin at 9 nodes).
DISC_HALF = 1.2
EXPECTED = {"square": 2.0, "disc staircase": 1.0, "disc curved": 2.0, "dynamic euler": 1.0,
            "dynamic newmark": 2.0}


def square_plate(n: int, backend: str) -> tuple[float, float]:
    """(relative centre error against the series value, seconds) on an n x n grid of the unit square."""
    h = 1.0 / (n - 1)
    load = np.ones((n, n))
    if backend == "sparse":
        seconds, q = best_of(lambda: static_solve(load, h, PLATE), 3)
        w = q[n // 2, n // 2]
    else:
        def dense():
            return Stepper((n, n, 1), h, PLATE, 1.0, backend="dense").step(load[:, :, None])

        seconds, q = best_of(dense, 2)
        w = q[n // 2, n // 2, 0]
    return abs(w / SQUARE_COEFFICIENT - 1.0), seconds


def disc_plate(n: int, backend: str, curved: bool) -> tuple[float, float, float]:
    """(relative max error, relative centre error, seconds) for the clamped unit disc, load 1."""
    h = 2 * DISC_HALF / (n - 1)
    fr = edge_fractions_circle((n, n), h, (DISC_HALF, DISC_HALF), 1.0)
    edge = fr.edge if curved else None
    load = np.ones((n, n))
    if backend == "sparse":
        seconds, q = best_of(lambda: static_solve(load, h, PLATE, active=fr.active, edge=edge), 3)
    else:
        def dense():
            st = Stepper((n, n, 1), h, PLATE, 1.0, active=fr.active, backend="dense", edge=edge)
            return st.step(load[:, :, None])[:, :, 0]

        seconds, q = best_of(dense, 2)
    x = np.arange(n) * h - DISC_HALF
    r2 = x[:, None] ** 2 + x[None, :] ** 2
    exact = np.where(fr.active, (1.0 - r2) ** 2 / 64.0, 0.0)
    w0 = 1.0 / 64.0
    return (float(np.abs(q - exact)[fr.active].max() / w0), abs(q[n // 2, n // 2] / w0 - 1.0), seconds)


def dynamic(n: int, backend: str, scheme: str) -> tuple[float, float, int]:
    """(relative max error over t = 1/8, 2/8, ..., T_END; seconds; steps) of the manufactured solution
    with dt = h."""
    c = DYNAMIC
    h = 1.0 / (n - 1)
    dt = h
    u = np.arange(n) * h
    a = math.pi
    s0, s2, s4 = np.sin(a * u) ** 2, 2 * a**2 * np.cos(2 * a * u), -8 * a**4 * np.cos(2 * a * u)
    phi = np.outer(s0, s0)
    lphi = c.b * np.outer(s4, s0) + c.c * np.outer(s2, s2) + c.d * np.outer(s0, s4)
    w = OMEGA

    def T(t):
        return np.sin(w * t) + 0.5 * t * t

    def dT(t):
        return w * np.cos(w * t) + t

    def ddT(t):
        return -w * w * np.sin(w * t) + 1.0

    def load(t):
        return (T(t) * lphi + (c.density * ddT(t) + c.damping * dT(t)) * phi)[:, :, None]

    steps, every = int(round(T_END / dt)), int(round(0.125 / dt))
    error = peak = 0.0
    t0 = time.perf_counter()
    st = Stepper((n, n, 1), h, c, dt, scheme=scheme, backend=backend)
    st.set_state(T(0.0) * phi[:, :, None], dT(0.0) * phi[:, :, None], load=load(0.0))
    for s in range(1, steps + 1):
        q = st.step(load(s * dt))  # the load at the end of the step (both schemes read it there)
        if s % every == 0:
            exact = T(s * dt) * phi
            error = max(error, float(np.abs(q[:, :, 0] - exact).max()))
            peak = max(peak, float(np.abs(exact).max()))
    return error / peak, time.perf_counter() - t0, steps


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("solver", "Study 1: solver error against wall time")
    sizes = (17, 33, 65) if quick else (9, 17, 33, 65, 129, 257)
    dense_max = 33 if quick else 65
    dense_dynamic_max = 17 if quick else 65  # a dense solve at every one of the n - 1 steps
    rows: list[dict] = []

    def add_series(problem, backend, scheme, ns, errs, times, extra=None):
        hs = [1.0 / (n - 1) for n in ns]
        for k, (n, e, t, p) in enumerate(zip(ns, errs, times, orders(errs, hs), strict=True)):
            row = {"problem": problem, "backend": backend, "scheme": scheme, "n": n, "unknowns": (n - 2) ** 2,
                   "error": e, "order": p, "seconds": t}
            if extra:
                row.update({key: v[k] for key, v in extra.items()})
            rows.append(row)

    for backend in ("sparse", "dense"):
        ns = [n for n in sizes if backend == "sparse" or n <= dense_max]
        out_sq = [square_plate(n, backend) for n in ns]
        add_series("square", backend, "static", ns, [e for e, _ in out_sq], [t for _, t in out_sq])
        for curved in (False, True):
            out_d = [disc_plate(n, backend, curved) for n in ns]
            add_series("disc curved" if curved else "disc staircase", backend, "static", ns,
                       [e for e, _, _ in out_d], [t for _, _, t in out_d],
                       extra={"centre_error": [c for _, c, _ in out_d]})
        for scheme in ("euler", "newmark"):
            nd = [n for n in ns if backend == "sparse" or n <= dense_dynamic_max]
            out_y = [dynamic(n, backend, scheme) for n in nd]
            add_series(f"dynamic {scheme}", backend, scheme, nd, [e for e, _, _ in out_y],
                       [t for _, t, _ in out_y], extra={"steps": [s for _, _, s in out_y]})
    res.tables["solver"] = rows
    print_table(res.title + " (error: relative max; order: observed, h halving; seconds: wall)", rows,
                ["problem", "backend", "scheme", "n", "unknowns", "error", "order", "seconds", "centre_error"],
                {"error": ".3e", "order": ".2f", "seconds": ".4f", "centre_error": ".3e"})
    fine = max(sizes)
    sq_fine = next(r for r in rows if r["problem"] == "square" and r["backend"] == "sparse" and r["n"] == fine)
    w_fine = SQUARE_COEFFICIENT * (1 + sq_fine["error"])
    print(f"  square plate centre at n = {fine}: {w_fine:.7f} q a^4 / D (series {SQUARE_COEFFICIENT}, "
          f"published {SQUARE_PUBLISHED}: {abs(w_fine / SQUARE_PUBLISHED - 1):.2%} from the published value)")

    # observed orders, fitted on the three finest sparse grids
    fitted = {}
    for problem in EXPECTED:
        sel = [r for r in rows if r["problem"] == problem and r["backend"] == "sparse"][-3:]
        fitted[problem] = fitted_order([r["error"] for r in sel], [1.0 / (r["n"] - 1) for r in sel])
    order_rows = [{"problem": p, "expected": EXPECTED[p], "observed": fitted[p]} for p in EXPECTED]
    print_table("observed orders (least squares over the three finest sparse grids)", order_rows,
                formats={"observed": ".2f", "expected": ".0f"})
    res.tables["orders"] = order_rows
    # dense and sparse give the same answers
    agree = 0.0
    for r in rows:
        if r["backend"] == "dense":
            s = next(x for x in rows if x["backend"] == "sparse" and x["problem"] == r["problem"] and x["n"] == r["n"])
            agree = max(agree, abs(r["error"] - s["error"]) / max(s["error"], 1e-300))
    # one step at 65 x 65 x 3 (benchmarks.solver_step), the thesis-style dense step against the sparse
    step = solver_step.measure(33 if quick else 65, repeat=10 if quick else 50, dense_repeat=1 if quick else 3)
    step_row = {"n": 33 if quick else 65, **step}
    print_table("one step with 3 components (benchmarks.solver_step)", [step_row],
                formats={"sparse_step_ms": ".3f", "factorization_ms": ".2f", "dense_step_ms": ".1f", "speedup": ".0f"})
    res.tables["step"] = [step_row]
    res.key.update(orders=fitted, dense_sparse_error_gap=agree, step=step_row,
                   square_centre=w_fine, errors={p: [r["error"] for r in rows if r["problem"] == p
                                                     and r["backend"] == "sparse"] for p in EXPECTED})
    if out is not None:
        res.files.append(write_csv(out / "solver.csv", rows))
        res.files.append(write_csv(out / "solver_orders.csv", order_rows))
        res.files.append(write_csv(out / "solver_step.csv", [step_row]))
        res.add_plot(lambda plt: _plot(plt, rows, out / "solver_pareto.png"))
    return res


def _plot(plt, rows, path):
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    colours = {"square": "C0", "disc staircase": "C1", "disc curved": "C2", "dynamic euler": "C3",
               "dynamic newmark": "C4"}
    for ax, kind in zip(axes, ("static", "dynamic"), strict=True):
        for problem, colour in colours.items():
            if (kind == "static") != problem.startswith(("square", "disc")):
                continue
            for backend, style in (("sparse", "-o"), ("dense", "--s")):
                sel = [r for r in rows if r["problem"] == problem and r["backend"] == backend]
                if not sel:
                    continue
                ax.loglog([r["seconds"] for r in sel], [r["error"] for r in sel], style, color=colour, ms=4,
                          label=f"{problem}, {backend}", mfc="none" if backend == "dense" else colour)
                if backend == "sparse":
                    for r in sel:
                        ax.annotate(str(r["n"]), (r["seconds"], r["error"]), fontsize=6, xytext=(2, 2),
                                    textcoords="offset points")
        ax.set_xlabel("wall time, s")
        ax.set_ylabel("relative max error")
        ax.set_title("static plates" if kind == "static" else "dynamic manufactured (dt = h)")
        ax.legend(fontsize=7)
    return save_figure(fig, path)


if __name__ == "__main__":
    from .__main__ import main_one

    main_one(run)
