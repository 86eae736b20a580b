"""The stress sweep: the solver and scenes at the far ends of every parameter, each case and its outcome in a CSV.

    python -m benchmarks.stress_sweep --out FILE.csv [--quick]

Two kinds of case (``kind`` in the table):

- ``stepper``: a ``solver.Stepper`` on an M x N grid (3 x 3 to 257 x 257, square, long and thin), one
  component, a uniform held load ``magnitude`` on every active node and the edge slopes ``slopes``,
  from rest. Checked: no NaN or inf; the energy ``Stepper.energy(load)`` of the motion (free of any
  force but the held load) never grows for euler and holds for undamped newmark (never grows for
  damped newmark), to ``energy_tol``; the state settles to ``static_solve`` within ``settle_tol``
  after the number of steps the scheme's own amplification predicts (``settle_steps``), when that
  fits the step budget; otherwise (undamped newmark oscillates forever, a very slow decay) the
  static solution is checked to be the scheme's fixed point: started there, it stays there.
- ``scene``: a ``proxygrid.Scene`` on a flat lattice sheet, frames at 24 fps whatever dt, a held force:
  no NaN or inf, nothing moves outside the deformation sphere, the displacement scales with the
  magnitude, and once settled the frame is the static deformation.

Tolerances (see ``tolerances``): a backward-stable sparse LU solves ``A x = r`` to a relative error of
about ``eps * cond(A)``; the energy and the settled state inherit that error, so each tolerance is a
fixed floor plus a multiple of ``eps * cond`` of the matrix involved (the system matrix
``shift + K`` for the energy, K itself for the static state). cond comes from K's extreme
eigenvalues, computed once per case.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import scipy.linalg
import scipy.sparse.linalg as spla

from solver import Coefficients, Stepper, static_solve
from solver.stepper import _mass_and_damping_shift

EPS = float(np.finfo(float).eps)
#: Energy: relative growth per step allowed (euler, damped newmark) or drift (undamped newmark), as a
#: floor plus this many eps * cond(system matrix), relative to the largest energy of the run.
ENERGY_FLOOR = 1e-12
ENERGY_COND_FACTOR = 100.0
#: Settling: |q - q_static| <= tol * |q_static| (max norms), tol = floor + factor * eps * cond(K).
SETTLE_FLOOR = 1e-6
SETTLE_COND_FACTOR = 100.0
#: Steps a settle check may take (quick subset, full sweep), counted in grid-node steps / unknowns.
SETTLE_BUDGET = {"quick": 4000, "full": 40000}
#: Steps over which the energy is followed.
ENERGY_STEPS = {"quick": 40, "full": 200}
#: Frames a scene case runs at most (it stops at the frame where the held load has settled).
SCENE_FRAMES = {"quick": 48, "full": 96}
#: Substeps a scene case takes at most (dt = 1e-5 is 4167 substeps a frame).
SCENE_STEPS = {"quick": 20000, "full": 400000}
FPS = 24.0

#: The columns of the CSV, in order.
COLUMNS = (
    "kind", "name", "shape", "h", "b", "c", "d", "density", "damping", "dt", "scheme", "magnitude",
    "slopes", "substeps", "finite", "energy_check", "energy_worst", "energy_tol", "settle_check",
    "settle_steps", "settle_error", "settle_tol", "cond_K", "seconds", "ok", "note", "warned",
)


@dataclass
class Case:
    """One stress case (stepper or scene)."""

    kind: str
    name: str
    shape: tuple[int, int]
    b: float = 1.0
    c: float = 2.0
    d: float = 1.0
    density: float = 1.0
    damping: float | None = None  # None: critical for the slowest mode, 2 sqrt(density * lambda_min)
    dt: float = 1 / 240
    scheme: str = "euler"
    magnitude: float = 1.0
    slopes: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    h: float | None = None  # default 2 / (max(M, N) - 1)

    @property
    def spacing(self) -> float:
        return self.h if self.h is not None else 2.0 / (max(self.shape) - 1)

    @property
    def coefficients(self) -> Coefficients:
        return Coefficients(self.b, self.c, self.d, self.density, 0.0 if self.damping is None else self.damping)


@dataclass
class Outcome:
    """What a case did; ``ok`` is False when any check failed (``note`` says which)."""

    case: Case
    finite: bool = True
    substeps: int = 0
    energy_check: str = ""
    energy_worst: float = 0.0
    energy_tol: float = 0.0
    settle_check: str = ""
    settle_steps: int = 0
    settle_error: float = 0.0
    settle_tol: float = 0.0
    cond_K: float = 0.0
    seconds: float = 0.0
    failures: list[str] = field(default_factory=list)
    #: the warnings the case raised (a scene's ProxygridWarnings: many substeps, an unphysical dent), each once
    warned: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failures

    def fail(self, why: str) -> None:
        self.failures.append(why)

    def row(self) -> dict[str, Any]:
        c = asdict(self.case)
        c["h"] = self.case.spacing
        c["shape"] = "x".join(map(str, self.case.shape))
        c["slopes"] = " ".join(f"{s:g}" for s in self.case.slopes)
        out = {k: c[k] for k in COLUMNS if k in c}
        out.update(
            substeps=self.substeps, finite=self.finite, energy_check=self.energy_check,
            energy_worst=f"{self.energy_worst:.3g}", energy_tol=f"{self.energy_tol:.3g}",
            settle_check=self.settle_check, settle_steps=self.settle_steps,
            settle_error=f"{self.settle_error:.3g}", settle_tol=f"{self.settle_tol:.3g}",
            cond_K=f"{self.cond_K:.3g}", seconds=f"{self.seconds:.3f}", ok=self.ok,
            note="; ".join(self.failures), warned="; ".join(self.warned),
        )
        return out


# ----------------------------------------------------------------------------------------------
# the cases


def stepper_cases(full: bool) -> list[Case]:
    """Stepper cases: one factor at a time around a base, then the corners of density, damping, dt."""
    base = dict(shape=(17, 17))
    out: list[Case] = []

    def add(name: str, **kw: Any) -> None:
        for scheme in ("euler", "newmark"):
            out.append(Case("stepper", name, **{**base, **kw, "scheme": scheme}))

    dts = [1e-5, 1e-4, 1e-3, 1 / 240, 1e-2, 0.1, 1.0] if full else [1e-5, 1 / 240, 1.0]
    for dt in dts:
        add(f"dt={dt:g}", dt=dt)
    mags = [0.0, 1e-6, 1.0, 1e3, 1e6, 1e9] if full else [0.0, 1e9]
    for mag in mags:
        add(f"magnitude={mag:g}", magnitude=mag)
    values = [0.0, 1e-6, 1e-3, 1.0, 1e3, 1e6] if full else [0.0, 1e6]
    for rho in values:
        for eta in values:
            if rho == 0 and eta == 0 and not full:
                continue
            for dt in ([1e-5, 1 / 240, 1.0] if full else [1 / 240]):
                add(f"density={rho:g} damping={eta:g} dt={dt:g}", density=rho, damping=eta, dt=dt)
    stiff = [1e-6, 1e-3, 1.0, 1e3, 1e6] if full else [1e-6, 1e6]
    for b in stiff:
        for d in stiff:
            if not full and b != d and (b, d) != (1e-6, 1e6):
                continue
            limit = -2.0 * math.sqrt(b * d)
            cs = [2.0 * math.sqrt(b * d), 0.0, limit * (1 - 1e-3), limit * (1 - 1e-9)] if full else \
                [limit * (1 - 1e-6)]
            for c in cs:
                add(f"b={b:g} c={c:.9g} d={d:g}", b=b, c=c, d=d)
    slopes = [(10.0, -10.0, 10.0, -10.0), (-10.0, -10.0, -10.0, -10.0), (10.0, 0.0, 0.0, 0.0)]
    for s in slopes if full else slopes[:1]:
        add(f"slopes={s}", slopes=s)
        add(f"slopes={s} magnitude=0", slopes=s, magnitude=0.0)
    shapes = [(3, 3), (4, 4), (5, 5), (9, 9), (33, 33), (65, 65), (129, 129), (257, 257),
              (3, 257), (257, 3), (5, 65), (65, 17), (9, 33), (4, 7)] if full else \
        [(3, 3), (4, 7), (3, 65), (65, 17)]
    for shape in shapes:
        add(f"grid={shape[0]}x{shape[1]}", shape=shape)
    aniso = [(1e-6, 1e6), (1e6, 1e-6), (1.0, 1e4)]
    for b, d in aniso if full else aniso[:1]:
        for shape in ([(65, 9), (9, 65)] if full else [(9, 33)]):
            add(f"anisotropic b={b:g} d={d:g} grid={shape[0]}x{shape[1]}", shape=shape, b=b, d=d,
                c=-2.0 * math.sqrt(b * d) * (1 - 1e-3))
    if full:
        rng = np.random.default_rng(7)
        for k in range(40):
            b, d = 10.0 ** rng.uniform(-6, 6, 2)
            limit = -2.0 * math.sqrt(b * d)
            c = limit * (1 - 10.0 ** rng.uniform(-9, 0)) if rng.random() < 0.5 else \
                2.0 * math.sqrt(b * d) * rng.uniform(0, 2)
            rho, eta = (0.0 if rng.random() < 0.2 else 10.0 ** rng.uniform(-6, 6) for _ in range(2))
            shape = (int(rng.integers(3, 40)), int(rng.integers(3, 40)))
            s = tuple(float(x) for x in np.round(rng.uniform(-10, 10, 4), 3))
            add(f"random {k}", shape=shape, b=b, c=c, d=d, density=rho, damping=eta,
                dt=10.0 ** rng.uniform(-5, 0), magnitude=10.0 ** rng.uniform(-3, 9), slopes=s)
    return out


def scene_cases(full: bool) -> list[Case]:
    """Scene cases on a flat sheet: dt at 24 fps, magnitudes, material extremes, slopes, both schemes."""
    out: list[Case] = []

    def add(name: str, **kw: Any) -> None:
        for scheme in ("euler", "newmark"):
            out.append(Case("scene", name, **{"shape": (9, 9), "damping": 40.0, **kw, "scheme": scheme}))

    for dt in ([1e-5, 1e-4, 1e-3, 1 / 240, 1e-2, 0.1, 1.0] if full else [1e-5, 1.0]):
        add(f"dt={dt:g}", dt=dt)
    for mag in ([0.0, 1e-6, 1.0, 1e9] if full else [1e9]):
        add(f"magnitude={mag:g}", magnitude=mag)
    for rho, eta in ([(0.0, 1e6), (1e6, 0.0), (1e6, 1e6), (1e-6, 1e-6), (0.0, 1e-6)] if full else [(1e6, 1e6)]):
        add(f"density={rho:g} damping={eta:g}", density=rho, damping=eta)
    for b, c, d in ([(1e-6, -2e-6 * (1 - 1e-6), 1e-6), (1e6, 2e6, 1e6), (1e-6, -2.0 * (1 - 1e-3), 1e6)]
                    if full else [(1e6, 2e6, 1e6)]):
        add(f"b={b:g} c={c:.9g} d={d:g}", b=b, c=c, d=d)
    for s in ([(10.0, -10.0, 10.0, -10.0), (-10.0, -10.0, -10.0, -10.0)] if full else [(10.0, -10.0, 10.0, -10.0)]):
        add(f"slopes={s}", slopes=s)
    if full:
        for res in (5, 33, 65):
            add(f"resolution={res}", shape=(res, res))
    return out


def all_cases(full: bool) -> list[Case]:
    return stepper_cases(full) + scene_cases(full)


# ----------------------------------------------------------------------------------------------
# running a stepper case


def _extreme_eigenvalues(k) -> tuple[float, float]:
    """The smallest and largest eigenvalue of the symmetric operator K."""
    n = k.shape[0]
    if n <= 600:
        w = scipy.linalg.eigvalsh(k.toarray())
        return float(w[0]), float(w[-1])
    lo = spla.eigsh(k.tocsc(), k=1, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-6)
    hi = spla.eigsh(k, k=1, which="LA", return_eigenvectors=False, tol=1e-6)
    return float(lo[0]), float(hi[0])


def amplification(lam: float, rho: float, eta: float, dt: float, scheme: str) -> np.ndarray:
    """The 2 x 2 map (q, v) -> (q, v) of one unforced step for a mode of stiffness ``lam``."""
    cols = []
    for q0, v0 in ((1.0, 0.0), (0.0, 1.0)):
        if scheme == "euler":
            q1 = ((rho / dt**2) * (q0 + dt * v0) + (eta / dt) * q0) / (rho / dt**2 + eta / dt + lam)
            v1 = (q1 - q0) / dt
        else:
            a0 = -(eta * v0 + lam * q0) / rho if rho > 0 else 0.0
            rhs = rho * (4 * q0 / dt**2 + 4 * v0 / dt + a0) + eta * (2 * q0 / dt + v0)
            q1 = rhs / (4 * rho / dt**2 + 2 * eta / dt + lam)
            v1 = 2 * (q1 - q0) / dt - v0
        cols.append((q1, v1))
    return np.array(cols).T


def spectral_radius(lam_min: float, lam_max: float, rho: float, eta: float, dt: float, scheme: str) -> float:
    """The largest spectral radius of the step map over the modes lam_min..lam_max (sampled)."""
    if rho == 0 and eta == 0:
        return 0.0
    lams = np.unique(np.concatenate([[lam_min, lam_max], np.geomspace(lam_min, lam_max, 400)]))
    worst = 0.0
    for lam in lams:
        step = amplification(float(lam), rho, eta, dt, scheme)
        worst = max(worst, float(np.abs(np.linalg.eigvals(step)).max()))
    return worst


def _energy_scale(st: Stepper, total: float) -> float:
    """The size of the energy's terms: kinetic + potential + |work| (the total may be near zero)."""
    h2 = st.h**2
    q = st.displacement.reshape(-1, st.k)[st.operator.index]
    kinetic = 0.5 * h2 * st.coefficients.density * float(np.sum(st.velocity**2))
    potential = 0.5 * h2 * float(np.sum(q * (st.operator.K @ q)))
    return kinetic + potential + abs(kinetic + potential - total)


def tolerances(cond_k: float, cond_a: float) -> tuple[float, float]:
    """(energy_tol, settle_tol) for a case whose K has condition cond_k and system matrix cond_a."""
    return ENERGY_FLOOR + ENERGY_COND_FACTOR * EPS * cond_a, SETTLE_FLOOR + SETTLE_COND_FACTOR * EPS * cond_k


def run_stepper_case(case: Case, mode: str = "quick") -> Outcome:
    out = Outcome(case)
    t0 = time.perf_counter()
    m, n = case.shape
    h = case.spacing
    coef = case.coefficients
    normal = (1.0,)
    load = np.full((m, n), float(case.magnitude))
    st = Stepper((m, n, 1), h, coef, case.dt, scheme=case.scheme, slopes=case.slopes, normal=normal)
    out.substeps = 1
    qs = static_solve(load, h, coef, case.slopes, normal)
    qs3 = qs[:, :, None]
    if not np.isfinite(qs).all():
        out.finite = False
        out.fail("static solution not finite")
    lam_min, lam_max = _extreme_eigenvalues(st.operator.K)
    if case.damping is None:
        case.damping = 2.0 * math.sqrt(case.density * lam_min)
        coef = case.coefficients
        st.update(coef)
    if not lam_min > 0:
        out.fail(f"K not positive definite: smallest eigenvalue {lam_min:.3g}")
    shift = _mass_and_damping_shift(coef, case.dt, case.scheme)
    out.cond_K = lam_max / lam_min
    cond_a = (shift + lam_max) / (shift + lam_min)
    out.energy_tol, out.settle_tol = tolerances(out.cond_K, cond_a)
    peak = float(np.abs(qs).max())

    # the motion from rest under the held load: energy, finiteness
    st.set_state(np.zeros((m, n, 1)), None, load)
    energies, scale = [st.energy(load)], 0.0
    for _ in range(ENERGY_STEPS[mode]):
        q = st.step(load)
        if not (np.isfinite(q).all() and np.isfinite(st.velocity).all()):
            out.finite = False
            out.fail(f"NaN or inf after {st.steps_taken} steps")
            break
        energies.append(st.energy(load))
        scale = max(scale, _energy_scale(st, energies[-1]))
    e = np.array(energies)
    if peak == 0:
        out.energy_check = "at rest"
        if np.any(st.displacement) or np.any(st.velocity):
            out.fail("no load and no slope, yet it moved")
    elif not np.isfinite(e).all():
        out.energy_check = "not finite"
        out.fail("energy not finite")
    elif case.scheme == "newmark" and case.damping == 0 and case.density > 0:
        out.energy_check = "holds"
        out.energy_worst = float(np.abs(e - e[0]).max() / scale)
        if out.energy_worst > out.energy_tol * len(e):
            out.fail(f"newmark energy drifts {out.energy_worst:.3g} > {out.energy_tol * len(e):.3g}")
        out.energy_tol *= len(e)
    else:
        out.energy_check = "never grows"
        out.energy_worst = float(max(0.0, np.diff(e).max() / scale)) if len(e) > 1 else 0.0
        if out.energy_worst > out.energy_tol:
            out.fail(f"energy grows by {out.energy_worst:.3g} of its scale in one step > {out.energy_tol:.3g}")

    # settling onto the static solution
    radius = spectral_radius(lam_min, lam_max, case.density, case.damping, case.dt, case.scheme)
    budget = SETTLE_BUDGET[mode] * (289 // max(1, st.unknowns) + 1)
    budget = min(budget, SETTLE_BUDGET[mode] * 4)
    need = 1 if radius == 0 else (math.inf if radius >= 1 else
                                  math.ceil(math.log(out.settle_tol / 100.0) / math.log(radius)) + 10)
    if peak == 0:
        out.settle_check = "at rest"
    elif need <= budget:
        out.settle_check = "settles"
        st.set_state(np.zeros((m, n, 1)), None, load)
        st.step(load, int(need))
        out.settle_steps = int(need)
        out.settle_error = float(np.abs(st.displacement - qs3).max() / peak)
        if not np.isfinite(out.settle_error) or out.settle_error > out.settle_tol:
            out.fail(f"after {need} steps |q - q_static| = {out.settle_error:.3g} of the peak > {out.settle_tol:.3g}")
    else:
        why = "no decay (undamped newmark)" if radius >= 1 else f"decay {radius:.12g} per step"
        out.settle_check = f"fixed point ({why})"
        st.set_state(qs3, None, load)
        st.step(load, 10)
        out.settle_steps = 10
        out.settle_error = float(np.abs(st.displacement - qs3).max() / peak)
        if not np.isfinite(out.settle_error) or out.settle_error > out.settle_tol:
            out.fail(f"the static solution is not a fixed point: moved {out.settle_error:.3g} of the peak")
    out.seconds = time.perf_counter() - t0
    return out


# ----------------------------------------------------------------------------------------------
# running a scene case


def sheet(n: int = 21, half: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A flat n x n lattice in z = 0 on [-half, half]^2 (vertices, faces)."""
    s = np.linspace(-half, half, n)
    x, y = np.meshgrid(s, s, indexing="ij")
    v = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return v, np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


SHEET = sheet()
DEFORM_RADIUS = 0.7


def run_scene_case(case: Case, mode: str = "quick") -> Outcome:
    import proxygrid as pg

    out = Outcome(case)
    t0 = time.perf_counter()
    material = pg.Material(b=case.b, c=case.c, d=case.d, density=case.density, damping=case.damping,
                           su0=case.slopes[0], su1=case.slopes[1], sv0=case.slopes[2], sv1=case.slopes[3])

    def scene(magnitude: float) -> pg.Scene:
        force = pg.Force(center=[0.0, 0.0, 0.0], direction=[0.0, 0.0, -1.0], magnitude=magnitude,
                         force_radius=0.3, deform_radius=DEFORM_RADIUS)
        return pg.Scene(SHEET, material=material, forces=[force], fps=FPS, dt=case.dt, scheme=case.scheme,
                        resolution=case.shape[0])

    sc = scene(case.magnitude)
    cap = max(3, min(SCENE_FRAMES[mode], SCENE_STEPS[mode] // sc.substeps))
    out.substeps = sc.substeps
    outside = np.linalg.norm(SHEET[0], axis=1) >= DEFORM_RADIUS
    shown = []
    for fr in sc.frames(1, cap):  # until the held load has settled, or cap frames
        shown.append(fr)
        if not np.isfinite(fr.vertices).all():
            out.finite = False
            out.fail(f"NaN or inf at frame {fr.number}")
            break
        if np.any(fr.displacement[outside]):
            out.fail(f"frame {fr.number} moves vertices outside the deformation sphere")
            break
        if fr.stats["skipped"] and "settled" in fr.stats["skipped"]:
            break
    frames = shown[-1].number
    static = sc.static(frames).displacement
    peak = float(np.abs(static).max())
    last = shown[-1]
    out.energy_check = "n/a (curved edge)"
    if peak == 0:
        out.settle_check = "at rest"
        if any(np.any(fr.displacement) for fr in shown):
            out.fail("no load and no slope, yet it moved")
    elif last.stats["skipped"] and "settled" in last.stats["skipped"]:
        out.settle_check = "settles"
        out.settle_steps = (frames - 1) * sc.substeps
        out.settle_error = float(np.abs(last.displacement - static).max() / peak)
        out.settle_tol = SETTLE_FLOOR
        if out.settle_error > out.settle_tol:
            out.fail(f"settled, but {out.settle_error:.3g} of the peak off the static deformation")
    else:
        out.settle_check = f"moving after {frames} frames"
        out.settle_error = float(np.abs(last.displacement - static).max() / peak)
    if out.finite and case.magnitude not in (0.0, 1.0) and not any(case.slopes):
        ref = scene(1.0)
        ratio_err = max(
            float(np.abs(fr.displacement - case.magnitude * g.displacement).max())
            for fr, g in zip(shown, ref.frames(1, frames), strict=True)
        ) / (abs(case.magnitude) * max(float(np.abs(static).max()) / abs(case.magnitude), 1e-300))
        if ratio_err > 1e-6:
            out.fail(f"displacement not linear in the magnitude: off by {ratio_err:.3g} of the peak")
    out.seconds = time.perf_counter() - t0
    return out


def run_case(case: Case, mode: str = "quick") -> Outcome:
    """Run one case; any exception is an outcome too (``ok`` False, the exception in the note)."""
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:  # a warning is part of the outcome, in its row
        warnings.simplefilter("always")
        try:
            out = run_stepper_case(case, mode) if case.kind == "stepper" else run_scene_case(case, mode)
        except Exception as exc:  # the sweep records every failure, whatever it is
            out = Outcome(case, finite=False)
            out.fail(f"{type(exc).__name__}: {exc}")
            out.seconds = time.perf_counter() - t0
    out.warned = list(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught))
    return out


def write_csv(path: Path | str, outcomes: Iterable[Outcome]) -> Path:
    """The table of every case and its outcome."""
    path = Path(path)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for o in outcomes:
            writer.writerow(o.row())
    return path


def sweep(full: bool = True, progress: bool = False) -> list[Outcome]:
    mode = "full" if full else "quick"
    outcomes = []
    cases = all_cases(full)
    for i, case in enumerate(cases):
        o = run_case(case, mode)
        outcomes.append(o)
        if progress:
            flag = "ok  " if o.ok else "FAIL"
            print(f"[{i + 1}/{len(cases)}] {flag} {case.kind} {case.scheme} {case.name} ({o.seconds:.2f} s)"
                  + ("" if o.ok else f": {'; '.join(o.failures)}"), flush=True)
    return outcomes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.stress_sweep", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, metavar="FILE.csv", help="where the table goes")
    parser.add_argument("--quick", action="store_true", help="the quick subset the CI runs")
    parser.add_argument("-q", "--quiet", action="store_true", help="no line per case")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    outcomes = sweep(full=not args.quick, progress=not args.quiet)
    write_csv(args.out, outcomes)
    bad = [o for o in outcomes if not o.ok]
    print(f"{len(outcomes)} cases, {len(bad)} failed, {time.perf_counter() - t0:.1f} s; table in {args.out}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
