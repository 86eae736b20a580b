"""Study 2, time steps: a frame's error against dt for backward Euler and Newmark, and what 1e-3 and 1e-4 cost.

    python -m benchmarks.study_timestep [--quick] [--out DIR]

A clamped unit square plate (D = 1, rho = 10, damping 2: its slowest mode has a period of about 13
frames at 24 fps), three components as a Scene solves them, 33 x 33 nodes. Two cases:

- "release": a smooth dent (the plate's four slowest modes, weights 1, 1/2, 1/4, 1/8) let go at
  t = 0, no load: the wobble after a force lets go;
- "step": a uniform load switched on at t = 0 on the plate at rest, as a force that starts at a frame.
  The jump excites every mode up to the grid's stiffest, whose omega dt is far above 1 at any dt a
  scene would take, so both schemes converge below their order there (order reduction).

Frames are 1/24 s of n equal substeps (DESIGN.md "Time"). The reference is the exact solution in time
of the same space-discrete system (modal: K's eigenvectors, each mode a damped oscillator), so what is
measured is the time error alone: the largest error at the ends of frames 1 to 24, relative to the
largest displacement. The cost is the wall time per frame of the sparse stepper on this grid and, from
the time of one substep there, on the pipeline's 65 x 65 grid (the factorization, once per dt, apart).
"""

from __future__ import annotations

import math
import time

import numpy as np

from solver import Coefficients, Stepper

from ._common import StudyResult, fitted_order, orders, print_table, save_figure, write_csv

FPS = 24.0
FRAMES = 24
MATERIAL = Coefficients(b=1.0, c=2.0, d=1.0, density=10.0, damping=2.0)
TARGETS = (1e-3, 1e-4)
EXPECTED = {"euler": 1.0, "newmark": 2.0}
CASES = ("release", "step")
RELEASE_MODES = 4


def modes(stepper: Stepper) -> tuple[np.ndarray, np.ndarray]:
    """K's eigenvalues (ascending) and orthonormal eigenvectors (columns) on the active nodes."""
    K = stepper.operator.K.toarray()
    return np.linalg.eigh(0.5 * (K + K.T))


def modal_reference(lam: np.ndarray, V: np.ndarray, load: np.ndarray, q0: np.ndarray,
                    times: np.ndarray) -> np.ndarray:
    """The exact q(t) of rho q'' + eta q' + K q = f (f held; q(0) = q0, v(0) = 0) at ``times``: (T, unknowns)."""
    rho, eta = MATERIAL.density, MATERIAL.damping
    g = V.T @ load
    omega = np.sqrt(lam / rho)
    zeta = eta / (2.0 * np.sqrt(rho * lam))
    if not np.all(zeta < 1):
        raise RuntimeError("the reference assumes every mode underdamped")
    wd = omega * np.sqrt(1.0 - zeta**2)
    t = times[:, None]
    decay = np.exp(-zeta * omega * t)
    y_static = g / lam
    y0 = V.T @ q0 - y_static
    y = y_static + y0 * decay * (np.cos(wd * t) + (zeta * omega / wd) * np.sin(wd * t))
    return y @ V.T


def _case(name: str, stepper: Stepper, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(load, initial displacement), (n, n, 3) each, of a case; components 0 and 1 stay zero."""
    m, n = stepper.shape
    load, q0 = np.zeros((m, n, 3)), np.zeros((m, n, 3))
    if name == "step":
        load[:, :, 2] = 1.0
    else:
        dent = np.zeros((m * n, 1))
        dent[stepper.operator.index, 0] = V[:, :RELEASE_MODES] @ (0.5 ** np.arange(RELEASE_MODES))
        q0[:, :, 2:] = 1e-3 * dent.reshape(m, n, 1)
    return load, q0


def run(quick: bool = False, out=None) -> StudyResult:
    res = StudyResult("timestep", "Study 2: a frame's error against the time step")
    n = 33
    substeps = (1, 2, 4, 8, 10, 16, 32, 64, 128) if quick else (1, 2, 4, 8, 10, 16, 32, 64, 128, 256, 512, 1024)
    h = 1.0 / (n - 1)
    probe = Stepper((n, n, 1), h, MATERIAL, 1.0)
    frame_times = np.arange(1, FRAMES + 1) / FPS
    # one substep on the pipeline's grid, for the cost there
    big = Stepper((65, 65, 3), 1.0 / 64, MATERIAL, 1.0 / 240)
    t0 = time.perf_counter()
    big.step(np.ones((65, 65, 3)), 20)
    substep_65 = (time.perf_counter() - t0) / 20
    lam, V = modes(probe)
    rows = []
    for case in CASES:
        load, q0 = _case(case, probe, V)
        ref = modal_reference(lam, V, probe._from_grid(load[:, :, 2:3])[:, 0], probe._from_grid(q0[:, :, 2:3])[:, 0],
                              frame_times)
        peak = float(np.abs(ref).max())
        for scheme in ("euler", "newmark"):
            for n_sub in substeps:
                dt = (1.0 / FPS) / n_sub
                t1 = time.perf_counter()
                st = Stepper((n, n, 3), h, MATERIAL, dt, scheme=scheme)
                factor = time.perf_counter() - t1
                st.set_state(q0, None, load)  # for newmark, the acceleration of the load (as a Scene does)
                error = 0.0
                t2 = time.perf_counter()
                for k in range(FRAMES):
                    q = st.step(load, n_sub)
                    error = max(error, float(np.abs(st._from_grid(q)[:, 2] - ref[k]).max()))
                per_frame = (time.perf_counter() - t2) / FRAMES
                rows.append({"case": case, "scheme": scheme, "substeps": n_sub, "dt": dt, "error": error / peak,
                             "ms_per_frame": 1e3 * per_frame, "ms_per_frame_65": 1e3 * n_sub * substep_65,
                             "factorization_ms": 1e3 * factor})
            sel = [r for r in rows if r["scheme"] == scheme and r["case"] == case]
            for r, p in zip(sel, orders([r["error"] for r in sel], [r["dt"] for r in sel]), strict=True):
                r["order"] = p
    res.tables["timestep"] = rows
    print_table(f"{res.title}: {n} x {n} grid, 3 components, frames of 1/{FPS:g} s, error over {FRAMES} frames",
                rows, ["case", "scheme", "substeps", "dt", "error", "order", "ms_per_frame", "ms_per_frame_65",
                       "factorization_ms"],
                {"dt": ".2e", "error": ".3e", "order": ".2f", "ms_per_frame": ".2f", "ms_per_frame_65": ".2f",
                 "factorization_ms": ".2f"})

    fitted, cost_rows, order_rows = {}, [], []
    for case in CASES:
        for scheme in ("euler", "newmark"):
            sel = [r for r in rows if r["scheme"] == scheme and r["case"] == case]
            p = fitted_order([r["error"] for r in sel[-4:]], [r["dt"] for r in sel[-4:]])
            fitted[f"{case} {scheme}"] = p
            order_rows.append({"case": case, "scheme": scheme, "expected": EXPECTED[scheme], "observed": p})
            for target in TARGETS:
                hit = next((r for r in sel if r["error"] <= target), None)
                if hit is not None:
                    need, how = hit["substeps"], "measured"
                elif p > 0:  # extrapolated along the fitted order from the smallest dt
                    need = math.ceil(sel[-1]["substeps"] * (sel[-1]["error"] / target) ** (1.0 / p))
                    how = f"extrapolated (order {p:.2f})"
                else:
                    need, how = None, "not reached"
                per_sub = float(np.median([r["ms_per_frame"] / r["substeps"] for r in sel[-4:]]))
                cost_rows.append({"case": case, "scheme": scheme, "target": target, "substeps": need,
                                  "ms_per_frame": None if need is None else need * per_sub,
                                  "ms_per_frame_65": None if need is None else need * 1e3 * substep_65, "how": how})
    print_table("observed orders (least squares over the four smallest dt)", order_rows,
                formats={"observed": ".2f", "expected": ".0f"})
    print_table("cost of a frame at a target error (fewest substeps that reach it)", cost_rows,
                formats={"target": ".0e", "ms_per_frame": ".2f", "ms_per_frame_65": ".1f"})
    res.tables["orders"] = order_rows
    res.tables["cost"] = cost_rows
    at_default = {f"{r['case']} {r['scheme']}": r["error"] for r in rows if r["substeps"] == 10}
    print("  at the Scene's default dt = 1/240 (10 substeps): "
          + ", ".join(f"{k} {v:.2e}" for k, v in at_default.items()))
    res.key.update(orders=fitted, at_default_dt=at_default, grid=n, substep_ms_65=1e3 * substep_65,
                   errors={f"{c} {s}": [r["error"] for r in rows if r["scheme"] == s and r["case"] == c]
                           for c in CASES for s in EXPECTED},
                   cost={f"{r['case']} {r['scheme']} {r['target']:.0e}": r["ms_per_frame_65"] for r in cost_rows})
    if out is not None:
        res.files.append(write_csv(out / "timestep.csv", rows))
        res.files.append(write_csv(out / "timestep_cost.csv", cost_rows))
        res.add_plot(lambda plt: _plot(plt, rows, out / "timestep.png"))
    return res


def _plot(plt, rows, path):
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for case, style in (("release", "-o"), ("step", "--^")):
        for scheme, colour in (("euler", "C3"), ("newmark", "C4")):
            sel = [r for r in rows if r["scheme"] == scheme and r["case"] == case]
            label = f"{scheme}, {case}"
            axes[0].loglog([r["dt"] for r in sel], [r["error"] for r in sel], style, color=colour, ms=4, label=label)
            axes[1].loglog([r["ms_per_frame_65"] for r in sel], [r["error"] for r in sel], style, color=colour,
                           ms=4, label=label)
    dts = np.array([rows[0]["dt"], rows[-1]["dt"]])
    for p, style in ((1, ":"), (2, "--")):
        axes[0].loglog(dts, 0.5 * (dts / dts[0]) ** p, "k" + style, lw=0.8, label=f"order {p}")
    for ax in axes:
        for target in TARGETS:
            ax.axhline(target, color="0.5", lw=0.6)
        ax.set_ylabel(f"frame error (relative max, {FRAMES} frames)")
        ax.legend(fontsize=7)
    axes[0].set_xlabel("dt, s (frame 1/24 s)")
    axes[1].set_xlabel("wall time per frame at 65 x 65 x 3, ms")
    return save_figure(fig, path)


if __name__ == "__main__":
    from .__main__ import main_one

    main_one(run)
