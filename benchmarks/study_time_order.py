"""The observed order in time of each scheme through a Scene, on stepped and smooth loads (issue 28, item 4).

    python -m benchmarks.study_time_order [--quick]

The issue's sheet: a random flat sheet (``random_sheet(5000, 1.0, seed=1)``), one force at its centre
pressing along -z (pressure 1, force radius 0.3, deformation radius 0.5), density 6, no damping, a 33 x 33
grid, 24 fps, start_frame 1. The error of a run is the largest |d - d_ref| over the moved vertices and
frames 2 to 12, over the largest |d_ref|; the order between two dt is log(e1/e2)/log(dt1/dt2), "fit" the
least-squares slope over dt = 1/120 .. 1/960.

Loads (the force's magnitude keys):

- "on at start": 1 from the first frame on: a true jump in time at t = 0 (the rest state is under no load);
- "stepped": ``{1: 0, 2: 1}``, keyed 0 and then full a frame later, the issue's "stepped on at frame 1";
- "ramp": ``{1: 0, 7: 1}``, linear over six frames (kinks where it starts and ends);
- "smooth": the smoothstep 3 s^2 - 2 s^3 over six frames, keyed every quarter frame.

Two rules for the load in time:

- "substep": a Scene as it is (DESIGN.md "Time": loads at each substep's own time, keyframes interpolated);
- "held": the load read at each frame and held over its substeps, its change handed over at the frame's
  start by ``Stepper.jump_load``: what a Scene did before. It is run with the bare stepper on the Scene's own
  grid, mapped to the vertices by the grid's own W (a Scene did exactly that: the "scene vs bare stepper"
  table checks the substep rule the same way). Under it, a keyed load is a staircase of jumps at the frames.

References: Newmark at 1/24000 s under the same rule (the issue's), and the exact solution in time of the
same grid (modal: K's eigenvectors, each mode an undamped oscillator driven by the load as the rule makes
it: the keyed, piecewise-linear magnitude, or its staircase), mapped by W; ``--quick`` uses the latter only.

What it shows (the full run takes about two minutes on two cores; figures of the issue's sheet):

- The issue's figures are the held rule on "stepped", which under it is "on at start" (a jump at t = 0):
  9.1e-3 / 4.0e-3 / 1.7e-3 / 3.7e-4 of the peak for newmark (the issue: 7.8e-3 / 3.5e-3 / 1.5e-3 /
  5.5e-4; its force radius is not given, 0.3 comes closest), orders 1.2 / 1.2 / 2.2.
- Nothing outside the integrator is in them: the Scene is the bare stepper on its grid bit for bit, and
  on "on at start" it is Newmark's own closed-form modal solution (no stepper) to 3e-11 of the peak. The
  jump at t = 0 is handed over the right way (f(0+), ``jump_load``); starting from the rest state's
  f(0-) = 0 instead is first order (1.07) and five times worse.
- A jump in time excites every mode of the grid (omega up to 8,900 rad/s here, through the true-edge
  clamping's short rays); once omega^3 dt^2 t / 12 > 1 a mode's phase error has saturated at its whole
  amplitude, so until dt resolves them the error falls like the amplitude left in the unresolved modes,
  about dt^1.2 (the "saturated modes" table: they alone carry an error of the size of the whole). That is
  the integrator's own order reduction on this problem: "on at start" stays at 1.1 to 1.4 down to 1/7680
  (3e-5 of the peak), for any second-order scheme, however the Scene hands it the load.
- The floor outside the integrator was the rule: held over each frame, a keyed load is a staircase of
  jumps, which (i) has each jump's reduced order against its own fine run and (ii) is not the load the
  keys say: against the exact solution of the keyed load the held rule's error stays at 0.12 to 0.18 of
  the peak at every dt (order 0). At the substep times: "smooth" is second order from 1/120 on (2.0 for
  both schemes), "ramp" and "stepped" (whose kinks still excite the fast modes, less than a jump:
  ``1 / (omega T)``) fit 1.74 to 1.85 over 1/120 .. 1/960 with the first pair at 1.5 to 1.6 (the pairs
  after it 1.5 to 2.1), and every keyed load fits 1.97 to 2.10 over 1/960 .. 1/7680 and is under 1e-5 of
  the peak by 1/3840.
- The release test of issue 20 through a Scene, against the exact solution of its keys as a Scene now
  reads them (1 to frame 6, linear to 0 at frame 7): kept 0.989, error 0.030 on the defaults (before, as
  a step at frame 6 against the exact step: 0.987, 0.037).
"""

from __future__ import annotations

import argparse
import time
import warnings
from typing import Any, NamedTuple

import numpy as np

import proxygrid as pg
from proxygrid.pipeline.solve import make_stepper
from proxygrid.pipeline.writeback import vertex_map
from proxygrid.registry import DEFAULT_DT

from . import study_galpha
from ._common import fitted_order, orders, print_table, random_sheet

FPS = 24.0
SCHEMES = ("newmark", "generalized-alpha", "euler")
DTS = (1 / 120, 1 / 240, 1 / 480, 1 / 960)
FINE_DTS = (1 / 1920, 1 / 3840, 1 / 7680)
REFERENCE_DT = 1 / 24000
_S = np.linspace(0.0, 1.0, 25)
LOADS: dict[str, Any] = {
    "on at start": 1.0,
    "stepped": {1: 0.0, 2: 1.0},
    "ramp": {1: 0.0, 7: 1.0},
    "smooth": {1.0 + 6.0 * s: 3.0 * s**2 - 2.0 * s**3 for s in _S},
}


class Setup(NamedTuple):
    """The sheet, the force and the grid (defaults: the issue's)."""

    n_points: int = 5000
    half: float = 1.0
    seed: int = 1
    force_radius: float = 0.3
    deform_radius: float = 0.5
    density: float = 6.0
    resolution: int = 33
    last_frame: int = 12  # frames 2 .. last_frame are measured


#: The issue's setup.
ISSUE = Setup()


class Sheet:
    """A setup's mesh and material, and the grid a Scene builds on it (the same at every dt and load), with
    its W; runs of the Scene, of the bare stepper on that grid, and the exact solution, all as (frames,
    moved vertices, 3)."""

    def __init__(self, setup: Setup = ISSUE) -> None:
        self.setup = setup
        v, f = random_sheet(setup.n_points, setup.half, setup.seed)
        self.mesh = (v, f)
        self.material = pg.Material(density=setup.density, damping=0.0)
        probe = self.scene(1.0, "euler", 1 / 24)
        self.proxy = probe.frame(2).stats["grids"][0]
        self.W = vertex_map(self.proxy)
        self.frames = np.arange(2, setup.last_frame + 1)
        state = self.material.at(2)
        self.coefficients, self.slopes = state.coefficients, state.slopes
        self._modes = None

    # -------------------------------------------------------------- runs
    def force(self, magnitude: Any) -> pg.Force:
        s = self.setup
        return pg.Force([0.0, 0.0, 0.0], [0.0, 0.0, -1.0], magnitude, force_radius=s.force_radius,
                        deform_radius=s.deform_radius)

    def scene(self, magnitude: Any, scheme: str, dt: float) -> pg.Scene:
        return pg.Scene(self.mesh, self.material, [self.force(magnitude)], fps=FPS, dt=dt, scheme=scheme,
                        resolution=self.setup.resolution)

    def _vertices(self, grids: list[np.ndarray]) -> np.ndarray:
        return np.array([self.W @ q.reshape(-1, 3) for q in grids])

    def scene_run(self, magnitude: Any, scheme: str, dt: float) -> np.ndarray:
        """The Scene's displacement at the measured frames (through its own grid, which must be this one)."""
        scene = self.scene(magnitude, scheme, dt)
        grids = []
        for fr in scene.frames(1, self.setup.last_frame):
            if fr.number >= 2:
                (proxy,) = fr.stats["grids"]
                if not np.array_equal(proxy.node_rest, self.proxy.node_rest, equal_nan=True):
                    raise RuntimeError("the scene built another grid than the sheet's")
                grids.append(fr.stats["grid_displacement"][0])
        return self._vertices(grids)

    def stepper(self, scheme: str, dt: float):
        return make_stepper(self.proxy, self.coefficients, self.slopes, dt, scheme)

    def bare_run(self, magnitude: Any, scheme: str, dt: float, rule: str = "substep", jump: bool = True) -> np.ndarray:
        """The bare stepper on the grid: ``rule`` "held" (each frame's load held over its substeps, the
        change handed over by ``jump_load``: the Scene before) or "substep" (the load at each substep's
        own time, ``Stepper.march``); ``jump`` False starts the load from the rest state's zero (f(0-))
        instead of letting it jump in at t = 0 (f(0+), what a Scene does)."""
        force = self.force(magnitude)
        n = max(1, int(round((1.0 / FPS) / dt)))
        st = self.stepper(scheme, (1.0 / FPS) / n)
        load_at = {}

        def load(frame: float) -> np.ndarray:
            if frame not in load_at:
                load_at[frame] = self.proxy.load([force.at(frame)])
            return load_at[frame]

        grids = []
        for k in range(2, self.setup.last_frame + 1):
            first = load(float(k)) if rule == "held" else load(k - 1.0)
            if scheme != "euler" and (jump or k > 2) and not np.array_equal(st.last_load, first):
                st.jump_load(first)
            if rule == "held":
                st.step(first, n)
            else:
                st.march(load(k - 1.0 + j / n) for j in range(1, n + 1))
            grids.append(st.displacement)
        return self._vertices(grids)

    # ------------------------------------------------------------- exact
    def modes(self) -> tuple[np.ndarray, np.ndarray]:
        """(lam, omega): K's eigenvalues on this grid (real: checked) and the modes' frequencies."""
        if self._modes is None:
            st = self.stepper("newmark", 1.0)
            lam, vecs = np.linalg.eig(st.operator.K.toarray())
            if np.abs(lam.imag).max() > 1e-9 * np.abs(lam).max():
                raise RuntimeError("the reference assumes real modes")
            lam, vecs = lam.real, vecs.real
            unit = self.proxy.load([self.force(1.0).at(2.0)]).reshape(-1, 3)[st.operator.index]
            self._modes = (lam, vecs, np.linalg.solve(vecs, unit), st.operator.index)
        lam = self._modes[0]
        return lam, np.sqrt(lam / self.setup.density)

    def _from_modes(self, y: np.ndarray) -> np.ndarray:
        """Modal coordinates per unit load, (frames, modes), as vertex displacements under the force."""
        _, vecs, g, index = self._modes
        m, n = self.proxy.shape
        grids = np.zeros((y.shape[0], m * n, 3))
        grids[:, index] = np.einsum("ij,tj,jc->tic", vecs, y, g)
        return self._vertices(list(grids.reshape(y.shape[0], m, n, 3)))

    def exact(self, magnitude: Any, rule: str = "substep") -> np.ndarray:
        """The exact solution in time on this grid (modal), the load's magnitude as ``rule`` makes it:
        piecewise linear between the keys ("substep") or held over each frame interval ("held")."""
        lam, omega = self.modes()
        track = self.force(magnitude).tracks["magnitude"]
        t = (self.frames - 1.0) / FPS

        def step(tau: float) -> np.ndarray:  # (frames, modes): each mode's response to a unit step at tau
            s = np.maximum(t - tau, 0.0)[:, None]
            return (1.0 - np.cos(omega * s)) / lam

        def ramp(tau: float) -> np.ndarray:  # ... to a unit-slope ramp (per second) from tau
            s = np.maximum(t - tau, 0.0)[:, None]
            return (s - np.sin(omega * s) / omega) / lam

        y = np.zeros((t.size, lam.size))
        if rule == "held":
            before = 0.0
            for k in range(2, self.setup.last_frame + 1):
                m = track.at(float(k))
                y += (m - before) * step((k - 2.0) / FPS)
                before = m
        else:
            y += track.at(1.0) * step(0.0)
            keys = [1.0] + [float(f) for f in track.frames if 1.0 < f < self.setup.last_frame]
            slope_before = 0.0
            for a, b in zip(keys, keys[1:] + [None], strict=True):
                slope = 0.0 if b is None else (track.at(b) - track.at(a)) * FPS / (b - a)
                y += (slope - slope_before) * ramp((a - 1.0) / FPS)
                slope_before = slope
        return self._from_modes(y)

    def newmark_modes(self, dt: float, saturated: bool = False) -> np.ndarray:
        """Newmark's own solution, mode by mode and with no stepper, under the load "on at start" (1 from
        t = 0, the acceleration consistent with it): y_n = (1 - cos(n theta)) / lam per unit load, tan(theta
        / 2) = omega dt / 2. ``saturated``: instead, its error against the exact solution carried by the
        modes whose phase error has saturated by the last frame (omega^3 dt^2 t / 12 > 1) alone."""
        lam, omega = self.modes()
        n_sub = max(1, int(round((1.0 / FPS) / dt)))
        dt = (1.0 / FPS) / n_sub
        t = (self.frames - 1.0) / FPS
        steps = np.round(t * FPS * n_sub)[:, None]
        y = (1.0 - np.cos(steps * 2.0 * np.arctan(omega * dt / 2.0))) / lam
        if saturated:
            y -= (1.0 - np.cos(omega * t[:, None])) / lam
            y[:, omega**3 * dt**2 * t[-1] / 12.0 <= 1.0] = 0.0
        return self._from_modes(y)


def error(series: np.ndarray, ref: np.ndarray) -> float:
    """max |series - ref| over frames, vertices and components, over max |ref|."""
    return float(np.abs(series - ref).max() / np.abs(ref).max())


def order_rows(sheet: Sheet, loads, schemes=SCHEMES, dts=DTS, rules=("substep",), reference: str = "exact",
               run=None) -> list[dict]:
    """For each load, rule and scheme: the errors at ``dts``, the orders between them and the fit, against
    ``reference`` ("exact": the modal solution of the same rule; "newmark": Newmark at REFERENCE_DT, same rule).
    ``run(sheet, magnitude, scheme, dt, rule)`` makes a run (default: the Scene for "substep", the bare
    stepper for "held")."""
    run = run or _run
    out = []
    for name in loads:
        mag = LOADS[name]
        for rule in rules:
            ref = sheet.exact(mag, rule) if reference == "exact" else run(sheet, mag, "newmark", REFERENCE_DT, rule)
            for scheme in schemes:
                errs = [error(run(sheet, mag, scheme, dt, rule), ref) for dt in dts]
                p = orders(errs, dts)[1:]
                out.append({"load": name, "rule": rule, "scheme": scheme, "errors": errs, "orders": p,
                            "min_order": min(p), "fit": fitted_order(errs, dts)})
    return out


def _run(sheet: Sheet, magnitude, scheme: str, dt: float, rule: str) -> np.ndarray:
    if rule == "substep":
        return sheet.scene_run(magnitude, scheme, dt)
    return sheet.bare_run(magnitude, scheme, dt, rule="held")


def _print_orders(title: str, rows: list[dict], dts) -> None:
    cols = ["load", "rule", "scheme"] + [f"1/{round(1 / d)}" for d in dts] + [
        f"p{i + 1}" for i in range(len(dts) - 1)] + ["fit"]
    table = []
    for r in rows:
        row = {"load": r["load"], "rule": r["rule"], "scheme": r["scheme"], "fit": r["fit"]}
        row.update({f"1/{round(1 / d)}": e for d, e in zip(dts, r["errors"], strict=True)})
        row.update({f"p{i + 1}": p for i, p in enumerate(r["orders"])})
        table.append(row)
    formats = {c: ".2e" for c in cols if c.startswith("1/")}
    formats.update({c: ".2f" for c in cols if c.startswith("p")}, fit=".2f")
    print_table(title, table, cols, formats)


# --------------------------------------------------------------- the release test
def keyed_release_reference() -> np.ndarray:
    """The exact centre displacement of the release test's grid (``study_galpha``) at the ends of its
    frames, under its keys as a Scene reads them now: 1 to frame 6, linear to 0 at frame 7."""
    g = study_galpha
    omega, weight = g.modes()
    t = np.arange(1, g.FRAMES + 1) / g.FPS
    off, width = g.LOAD_FRAMES / g.FPS, 1.0 / g.FPS

    def step(tau):
        s = np.maximum(t - tau, 0.0)[:, None]
        return (1.0 - np.cos(omega * s)) @ weight

    def ramp(tau):
        s = np.maximum(t - tau, 0.0)[:, None]
        return (s - np.sin(omega * s) / omega) @ weight

    return step(0.0) - (ramp(off) - ramp(off + width)) / width


def release_table() -> list[dict]:
    """The release test of issue 20 through a Scene (as tests/test_scene_galpha.py runs it: its 33 x 33
    plate as the box of a 65 x 65 lattice, the keys {6: 1, 7: 0} from start_frame 0), kept and worst error
    over frames 25 to 48 at the centre (``study_galpha.metrics``), against the exact solution in time of the
    load as the keys say now (``keyed_release_reference``) and of the staircase the held rule made of them (a
    step at frame 6: ``study_galpha.modal_reference``, the test's reference)."""
    g = study_galpha

    lattice = np.linspace(-1.0, 1.0, 65)
    x, y = np.meshgrid(lattice, lattice, indexing="ij")
    v = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    idx = np.arange(65 * 65).reshape(65, 65)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    f = np.r_[np.c_[a, b, c], np.c_[a, c, d]]
    centre = int(np.argmin(np.linalg.norm(v, axis=1)))
    keyed, staircase = keyed_release_reference(), g.modal_reference()
    out = []
    for scheme, dt in (("generalized-alpha", DEFAULT_DT), ("newmark", 1 / 240), ("euler", 1 / 240)):
        force = pg.Force([0.0, 0.0, 0.0], [0, 0, 1], {6: 1.0, 7: 0.0}, force_radius=0.75, deform_radius=0.5)
        material = pg.Material(b=1.0, c=2.0, d=1.0, density=10.0, damping=0.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", pg.ProxygridWarning)
            scene = pg.Scene((v, f), material, [force], start_frame=0, spacing=1 / 32, projection="planar",
                             region="box", u_axis=[1, 0, 0], scheme=scheme, dt=dt)
            series = np.array([fr.displacement[centre, 2] for fr in scene.frames(1, g.FRAMES)])
        for name, ref in (("keyed (ramp 6-7)", keyed), ("staircase (step at 6)", staircase)):
            kept, err = g.metrics(series, ref)
            out.append({"scheme": scheme, "dt": f"1/{round(1 / dt)}", "reference": name, "kept": kept, "error": err})
    return out


# ------------------------------------------------------------------------ main
def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="the exact solutions as references only, two loads, no finer dt, no release test")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    sheet = Sheet()
    s = sheet.setup
    print(f"sheet: random_sheet({s.n_points}, {s.half}, seed={s.seed}), force radius {s.force_radius}, deformation "
          f"radius {s.deform_radius}, density {s.density}, no damping, {sheet.proxy.shape[0]} x "
          f"{sheet.proxy.shape[1]} grid (h = {sheet.proxy.h:.4f}), {sheet.W.shape[0]} vertices moved, frames 2 to "
          f"{s.last_frame}")
    _, omega = sheet.modes()
    print(f"grid modes: omega from {omega.min():.1f} to {omega.max():.0f} rad/s; omega_max dt = "
          + ", ".join(f"{omega.max() * dt:.1f} at 1/{round(1 / dt)}" for dt in DTS))

    loads = ("stepped", "smooth") if args.quick else tuple(LOADS)
    reference = "exact" if args.quick else "newmark"
    rows = order_rows(sheet, loads, rules=("held", "substep"), reference=reference)
    what = "its exact solution" if args.quick else "Newmark at 1/24000 s"
    _print_orders(f"errors / peak against {what} of the same rule (the issue's measure), and the orders", rows, DTS)

    # against the load as keyed: the held rule has a floor
    keyed = []
    for name in loads:
        ref = sheet.exact(LOADS[name])
        for rule in ("held", "substep"):
            for scheme in ("newmark", "generalized-alpha"):
                errs = [error(_run(sheet, LOADS[name], scheme, dt, rule), ref) for dt in DTS]
                keyed.append({"load": name, "rule": rule, "scheme": scheme, "errors": errs,
                              "orders": orders(errs, DTS)[1:], "fit": fitted_order(errs, DTS)})
    _print_orders("errors / peak against the exact solution of the load as keyed (linear between keys)", keyed, DTS)

    # the scene is the bare stepper on its grid
    bare = []
    for name in loads:
        for scheme in ("newmark", "generalized-alpha"):
            a = sheet.scene_run(LOADS[name], scheme, 1 / 240)
            b = sheet.bare_run(LOADS[name], scheme, 1 / 240)
            bare.append({"load": name, "scheme": scheme, "difference": error(a, b)})
    print_table("the Scene against the bare stepper on its grid (loads at the substep times), dt = 1/240",
                bare, formats={"difference": ".1e"})

    if not args.quick:
        refs = []
        for name in loads:
            for rule in ("held", "substep"):
                fine = _run(sheet, LOADS[name], "newmark", REFERENCE_DT, rule)
                refs.append({"load": name, "rule": rule, "newmark 1/24000 vs exact":
                             error(fine, sheet.exact(LOADS[name], rule))})
        print_table("the issue's reference against the exact solution", refs,
                    formats={"newmark 1/24000 vs exact": ".1e"})

        # the jump at t = 0: f(0+) (jump_load, the scene's) or f(0-) (a ramp over the first substep)
        jump = []
        ref = sheet.exact(LOADS["on at start"])
        for scheme in ("newmark", "generalized-alpha"):
            for flag in (True, False):
                errs = [error(sheet.bare_run(LOADS["on at start"], scheme, dt, jump=flag), ref) for dt in DTS]
                jump.append({"load": "on at start", "rule": "f(0+), jump_load" if flag else "f(0-) = 0",
                             "scheme": scheme, "errors": errs, "orders": orders(errs, DTS)[1:],
                             "fit": fitted_order(errs, DTS)})
        _print_orders("the jump at t = 0, bare stepper against the exact solution", jump, DTS)

        modes = []
        ref = sheet.exact(1.0)
        for dt in DTS:
            scene = sheet.scene_run(1.0, "newmark", dt)
            own = sheet.newmark_modes(dt)
            modes.append({"dt": f"1/{round(1 / dt)}", "scene error": error(scene, ref),
                          "scene vs Newmark's modes": error(scene, own),
                          "saturated modes' error": float(np.abs(sheet.newmark_modes(dt, saturated=True)).max()
                                                          / np.abs(ref).max())})
        print_table("on at start, newmark: the Scene against Newmark's own modal solution (no stepper), and the "
                    "error of the modes with omega^3 dt^2 t / 12 > 1 alone", modes,
                    formats={"scene error": ".2e", "scene vs Newmark's modes": ".1e", "saturated modes' error": ".2e"})

        fine_rows = []
        dts = DTS + FINE_DTS
        for name in loads:
            ref = sheet.exact(LOADS[name])
            for scheme in ("newmark", "generalized-alpha"):
                errs = [error(sheet.bare_run(LOADS[name], scheme, dt), ref) for dt in dts]
                fine_rows.append({"load": name, "rule": "substep", "scheme": scheme, "errors": errs,
                                  "orders": orders(errs, dts)[1:], "fit": fitted_order(errs[-4:], dts[-4:])})
        _print_orders("down to 1e-5 of the peak: bare stepper (the Scene's arithmetic) against the exact solution, "
                      "fit over the four smallest dt", fine_rows, dts)

        print_table("the release test of issue 20 through a Scene (frames 25 to 48, centre)", release_table(),
                    formats={"kept": ".4f", "error": ".4f"})
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
