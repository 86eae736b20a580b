"""Generalized-alpha's defaults: the release test per scheme, rho_inf and substeps, and the damping of grid noise.

    python -m benchmarks.study_galpha [--quick]

The release test of the issue "A wobble that lasts as long as the material says": a clamped unit square
plate, 33 x 33 nodes, b = d = 1, c = 2, density 10, damping 0 (its slowest mode rings with a period of
0.55 s), one component. A uniform pressure of 1 on every active node is held over frames 1 to 6 (24 fps)
and then let go; the plate rings freely after. Each frame is n equal substeps, the load read at the frame
and held over its substeps (DESIGN.md "Time"). Over frames 25 to 48, at the centre node:

- kept: max |q| of the scheme / max |q| of the reference (the share of the true amplitude kept);
- error: max over the frames of |q - q_ref| / the reference's max |q| (both over frames 25 to 48).

The reference is the exact solution in time of the same space-discrete system (modal: K's eigenvectors,
each mode an oscillator driven by the piecewise-constant load), so only the time error is measured; the
issue's reference, Newmark at 1/24000 s, is printed against it. A load that steps at a frame boundary is
handed to newmark and generalized-alpha in one of three ways ("load change"):

- ramp: ``step(load, n)`` alone: the first substep sees the load interpolated between the old and the new
  (a ramp over one substep, what the stepper does by itself);
- restart: ``set_state(q, v, load)`` first, the acceleration made consistent with the new load (what a
  Scene does today for newmark);
- jump: ``jump_load(load)`` first: the acceleration takes just the jump of the load, (load - last_load)
  / rho, the rest of the scheme's own state is kept.

Recommended: rho_inf = 0.6 (``solver.DEFAULT_RHO_INF``) at 6 substeps a frame (dt = 1/144 s), the load
changes handed over by ``jump_load``: the cheapest setting that meets both targets with a margin on the
error (kept 0.987, error 3.7 %) while it still takes the stiffest grid mode down to 0.14 per frame.

Grid noise and animation modes, from the scheme's own 3 x 3 amplification matrix on a one-node grid: the
per-frame spectral radius at the stiffest grid mode (omega_max dt), with the state carried (ramp, jump)
and with a consistent restart at every frame (as a load that changes every frame would get from
"restart"); the amplitude a mode whose period is 4 frames keeps over one period; and what the slowest
mode keeps over one second.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from solver import Coefficients, Stepper

N = 33
H = 1.0 / (N - 1)
FPS = 24.0
FRAMES = 48
LOAD_FRAMES = 6
WINDOW = (25, 48)
MATERIAL = Coefficients(b=1.0, c=2.0, d=1.0, density=10.0, damping=0.0)
CENTRE = (N // 2, N // 2)
TARGET_KEPT, TARGET_ERROR = 0.98, 0.05
RHO_INFS = (0.0, 0.3, 0.5, 0.6, 0.8, 0.9, 1.0)
#: The recommended default (rho_inf, substeps per frame at 24 fps), with ``jump_load`` at load changes.
RECOMMENDED = (0.6, 6)
SUBSTEPS = (2, 4, 5, 6, 7, 8, 9, 10, 20)


def load_at(frame: int) -> np.ndarray:
    """The pressure of a frame: 1 on every node over frames 1 to LOAD_FRAMES, then none."""
    return np.full((N, N, 1), 1.0 if frame <= LOAD_FRAMES else 0.0)


def run(scheme: str, substeps: int, rho_inf: float | None = None, change: str = "jump") -> np.ndarray:
    """The centre displacement at the ends of frames 1 to FRAMES, from rest."""
    st = Stepper((N, N, 1), H, MATERIAL, (1.0 / FPS) / substeps, scheme=scheme, rho_inf=rho_inf)
    out = np.zeros(FRAMES)
    for k in range(1, FRAMES + 1):
        load = load_at(k)
        if not np.array_equal(load, st.last_load):
            if change == "restart":
                st.set_state(st.displacement, st.velocity, load)
            elif change == "jump":
                st.jump_load(load)
        out[k - 1] = st.step(load, substeps)[CENTRE][0]
    return out


def modes() -> tuple[np.ndarray, np.ndarray]:
    """The space-discrete system's modes: their angular frequencies, and the centre's share of each
    mode's static deflection under a pressure of 1 on every node."""
    st = Stepper((N, N, 1), H, MATERIAL, 1.0)
    lam, vecs = np.linalg.eigh(st.operator.K.toarray())
    g = vecs.T @ np.ones(st.unknowns)
    omega = np.sqrt(lam / MATERIAL.density)
    centre = int(np.flatnonzero(st.operator.index == CENTRE[0] * N + CENTRE[1])[0])
    return omega, vecs[centre] * g / lam


def modal_reference(frames: int = FRAMES) -> np.ndarray:
    """The exact centre displacement of the space-discrete system at the ends of frames 1 to ``frames``."""
    omega, weight = modes()

    def step_response(t: np.ndarray) -> np.ndarray:
        t = np.maximum(t, 0.0)[:, None]
        return (1.0 - np.cos(omega * t)) @ weight

    t = np.arange(1, frames + 1) / FPS
    return step_response(t) - np.where(t > LOAD_FRAMES / FPS, step_response(t - LOAD_FRAMES / FPS), 0.0)


def metrics(series: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """(kept, error) over frames WINDOW, as the module docstring says."""
    w = slice(WINDOW[0] - 1, WINDOW[1])
    peak = float(np.abs(ref[w]).max())
    return float(np.abs(series[w]).max()) / peak, float(np.abs(series[w] - ref[w]).max()) / peak


def amplification(omega_dt: float, rho_inf: float) -> np.ndarray:
    """Generalized-alpha's 3 x 3 amplification of (q, dt v, dt^2 a) for one undamped mode, from a Stepper
    on a one-node grid (the stepper's own arithmetic, not a formula)."""
    c = Coefficients(density=1.0, damping=0.0)
    st = Stepper((3, 3, 1), 1.0, c, 1.0, scheme="generalized-alpha", rho_inf=rho_inf)
    dt = omega_dt / np.sqrt(st.operator.K[0, 0] / c.density)
    st.update(dt=dt)
    out = np.zeros((3, 3))
    for j, scale in enumerate((1.0, 1.0 / dt, 1.0 / dt**2)):
        x = [np.zeros((3, 3, 1)) for _ in range(3)]
        x[j][1, 1, 0] = scale
        st.set_state(x[0], x[1], None, acceleration=x[2])
        st.step(None, 1)
        out[:, j] = [st.displacement[1, 1, 0], dt * st.velocity[1, 1, 0], dt**2 * st.acceleration[1, 1, 0]]
    return out


def spectral_radius(omega_dt: float, rho_inf: float) -> float:
    return float(np.abs(np.linalg.eigvals(amplification(omega_dt, rho_inf))).max())


def loss_per_period(omega_dt: float, rho_inf: float) -> float:
    """1 - the amplitude kept over one period by the principal (oscillating) root."""
    ev = np.linalg.eigvals(amplification(omega_dt, rho_inf))
    root = ev[np.argmax(np.abs(ev.imag))]
    return 1.0 - abs(root) ** (2 * np.pi / abs(np.angle(root)))


def grid_omegas() -> tuple[float, float]:
    """(omega_1, omega_max) of the plate's grid."""
    st = Stepper((N, N, 1), H, MATERIAL, 1.0)
    lam = np.linalg.eigvalsh(st.operator.K.toarray())
    return float(np.sqrt(lam[0] / MATERIAL.density)), float(np.sqrt(lam[-1] / MATERIAL.density))


def seconds_per_substep(scheme: str, rho_inf: float | None = None, k: int = 3) -> float:
    """Wall time of one substep on this grid with k components (a Scene solves 3), factorization apart."""
    st = Stepper((N, N, k), H, MATERIAL, 1.0 / 240, scheme=scheme, rho_inf=rho_inf)
    load = np.ones((N, N, k))
    st.step(load, 5)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        st.step(load, 200)
        best = min(best, (time.perf_counter() - t0) / 200)
    return best


def _noise(rho_inf: float, n: int, wmax: float) -> tuple[float, float]:
    """Per-frame spectral radius at omega_max: state carried, and restarted consistently each frame."""
    w = wmax * (1.0 / FPS) / n
    an = np.linalg.matrix_power(amplification(w, rho_inf), n)
    restart = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-(w**2), 0.0, 0.0]])
    radius = [float(np.abs(np.linalg.eigvals(m)).max()) for m in (an, an @ restart)]
    return radius[0], radius[1]


def rows(quick: bool = False) -> list[dict]:
    """The release test's table (see the module docstring)."""
    ref = modal_reference()
    w1, wmax = grid_omegas()
    out = []

    def add(scheme, n, rho_inf=None, change="jump"):
        kept, err = metrics(run(scheme, n, rho_inf, change), ref)
        r = {"scheme": scheme, "rho_inf": rho_inf, "substeps": n, "change": change, "kept": kept, "error": err}
        if scheme == "generalized-alpha":
            r["noise_per_frame"], r["noise_restarted"] = _noise(rho_inf, n, wmax)
            r["loss_4_frames"] = loss_per_period(2 * np.pi / (4 * n), rho_inf)
            r["slow_per_second"] = spectral_radius(w1 * (1.0 / FPS) / n, rho_inf) ** (n * FPS)
        r["ok"] = kept >= TARGET_KEPT and err < TARGET_ERROR
        out.append(r)

    for n in (10, 40):
        add("euler", n, change="")
    for n in (7, 8, 9, 10, 40):
        for change in ("ramp", "restart"):
            add("newmark", n, None, change)
    rhos = (0.0, 0.6, 1.0) if quick else RHO_INFS
    subs = (4, 6, 10) if quick else SUBSTEPS
    for rho_inf in rhos:
        for n in subs:
            for change in ("ramp", "restart", "jump"):
                add("generalized-alpha", n, rho_inf, change)
    return out


def _print_row(r: dict) -> None:
    rho = "" if r["rho_inf"] is None else f"{r['rho_inf']:.1f}"
    extra = ""
    if "noise_per_frame" in r:
        extra = (f"{r['noise_per_frame']:11.2e} {r['noise_restarted']:9.2e} {r['loss_4_frames']:9.2e} "
                 f"{r['slow_per_second']:8.5f}")
    else:
        extra = f"{'':11s} {'':9s} {'':9s} {'':8s}"
    print(f"{r['scheme']:18s} {rho:>7s} {r['substeps']:4d} {r['change']:>8s} {r['kept']:6.3f} {r['error']:7.4f} "
          f"{extra} {'yes' if r['ok'] else ''}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few rho_inf and substeps only")
    args = parser.parse_args(argv)
    ref = modal_reference()
    t0 = time.perf_counter()
    newmark_fine = run("newmark", 1000, change="ramp")
    spent = time.perf_counter() - t0
    w = slice(WINDOW[0] - 1, WINDOW[1])
    peak = np.abs(ref[w]).max()
    print(f"reference: modal (exact in time); Newmark at 1/24000 s differs from it by "
          f"{np.abs(newmark_fine - ref).max() / peak:.2e} of the peak ({spent:.1f} s)")
    w1, wmax = grid_omegas()
    print(f"omega_1 = {w1:.3f} rad/s (period {2 * np.pi / w1:.3f} s), omega_max = {wmax:.1f} rad/s; "
          f"targets: kept >= {TARGET_KEPT}, error < {TARGET_ERROR}")
    print(f"{'scheme':18s} {'rho_inf':>7s} {'sub':>4s} {'change':>8s} {'kept':>6s} {'error':>7s} "
          f"{'noise/frame':>11s} {'restarted':>9s} {'loss/4fr':>9s} {'slow/s':>8s} ok")
    table = rows(args.quick)
    for r in table:
        _print_row(r)
    print("cheapest setting that meets both targets, per way of handing over a load change:")
    for change in ("ramp", "restart", "jump"):
        ok = [r for r in table if r["ok"] and r["change"] == change and r["scheme"] == "generalized-alpha"]
        for rho_inf in sorted({r["rho_inf"] for r in ok}):
            best = min((r for r in ok if r["rho_inf"] == rho_inf), key=lambda r: r["substeps"])
            print(f"  {change:8s} rho_inf {rho_inf:.1f}: {best['substeps']} substeps "
                  f"(kept {best['kept']:.3f}, error {best['error']:.4f})")
    rho_inf, n = RECOMMENDED
    series = run("generalized-alpha", n, rho_inf, "jump")
    kept, err = metrics(series, ref)
    print(f"recommended: rho_inf {rho_inf}, {n} substeps (dt = 1/{int(FPS * n)} s), jump_load: kept {kept:.3f}, "
          f"error {err:.4f}; against Newmark at 1/24000 s: error {metrics(series, newmark_fine)[1]:.4f}")
    print("loss of amplitude per period at omega dt = 0.1, and spectral radius at omega dt = 1e6:")
    for rho_inf in RHO_INFS:
        print(f"  rho_inf {rho_inf:.1f}: {loss_per_period(0.1, rho_inf):.2e}, {spectral_radius(1e6, rho_inf):.6f}")
    print("ms per substep, 33 x 33, 3 components:",
          {s: round(1e3 * seconds_per_substep(s, 0.6 if s == "generalized-alpha" else None), 3)
           for s in ("euler", "newmark", "generalized-alpha")})


if __name__ == "__main__":
    main()
