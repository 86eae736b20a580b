"""Generalized-alpha (Chung and Hulbert 1993): order, Newmark at rho_inf = 1, spectral properties,
unconditional stability, the issue's release test, its state and its arguments."""

import numpy as np
import pytest
from _grids import masked_case

import solver
from benchmarks import study_galpha as release
from solver import Coefficients, SolverError, Stepper, static_solve
from solver.schemes import alpha_parameters

GA = "generalized-alpha"
#: Substeps per frame at 24 fps recommended with DEFAULT_RHO_INF (benchmarks/study_galpha.py: the
#: fewest that keep >= 0.98 of the release test's amplitude with a worst frame error under 5 %, the
#: load jumps handed over by ``jump_load``).
DEFAULT_SUBSTEPS = 6

# --------------------------------------------------------------- parameters
def test_parameters_of_rho_inf():
    p1, p0 = alpha_parameters(1.0), alpha_parameters(0.0)
    assert (p1.alpha_m, p1.alpha_f, p1.gamma, p1.beta) == (0.5, 0.5, 0.5, 0.25)  # Newmark
    assert (p0.alpha_m, p0.alpha_f, p0.gamma, p0.beta) == (-1.0, 0.0, 1.5, 1.0)
    for r in np.linspace(0, 1, 11):
        p = alpha_parameters(r)
        assert p.gamma == pytest.approx(0.5 - p.alpha_m + p.alpha_f)
        assert p.beta == pytest.approx(0.25 * (0.5 + p.gamma) ** 2)
        assert p.alpha_m <= p.alpha_f <= 0.5  # Chung and Hulbert's unconditional stability conditions


# ---------------------------------------------------------- order in time
COEF = dict(b=1.0, c=0.7, d=2.0)
LU, LV = 1.0, 1.5
SLOPES = (0.3, -0.2, 0.1, 0.25)


def _manufactured_error(rho_inf, dt, h=1 / 8, t_end=0.8):
    """q(t) = phi T(t) + q_s on the discrete operator, a load varying every step: the time error only."""
    c = Coefficients(**COEF, density=2.0, damping=0.5)
    m, n = int(round(LU / h)) + 1, int(round(LV / h)) + 1
    u, v = np.arange(m)[:, None] * h, np.arange(n)[None, :] * h
    phi = np.sin(np.pi * u / LU) ** 2 * np.sin(np.pi * v / LV) ** 2
    normal, shape_vec = np.array([1.0, -0.5]), np.array([1.0, 2.0])
    st = Stepper((m, n, 2), h, c, dt, scheme=GA, slopes=SLOPES, normal=normal, rho_inf=rho_inf)
    op = st.operator
    kphi = np.zeros(m * n)
    kphi[op.index] = op.K @ phi.ravel()[op.index]
    kphi = kphi.reshape(m, n)
    q_slope = static_solve(np.zeros((m, n, 2)), h, c, slopes=SLOPES, normal=normal)

    def T(t):
        return np.sin(3 * t) + 0.5 * t**2, 3 * np.cos(3 * t) + t, -9 * np.sin(3 * t) + 1.0

    def load(t):
        x, dx, ddx = T(t)
        return (x * kphi + (c.density * ddx + c.damping * dx) * phi)[:, :, None] * shape_vec

    def exact(t):
        return T(t)[0] * phi[:, :, None] * shape_vec + q_slope

    st.set_state(exact(0.0), T(0.0)[1] * phi[:, :, None] * shape_vec, load=load(0.0))
    every, error = int(round(0.04 / dt)), 0.0
    for s in range(1, int(round(t_end / dt)) + 1):
        st.step(load(s * dt))
        if s % every == 0:
            ref = exact(s * dt)
            error = max(error, np.abs(st.displacement - ref).max() / np.abs(ref).max())
    return error


@pytest.mark.parametrize("rho_inf", [0.0, 0.5, 1.0])
def test_second_order_in_time(rho_inf):
    """The fitted order over dt = 1/200 .. 1/1600. (rho_inf = 0 comes to 2 from below: 1.75 between
    dt = 1/100 and 1/200, then 1.89, 1.95, 1.98.)"""
    dts = np.array([0.005, 0.0025, 0.00125, 0.000625])
    errors = np.array([_manufactured_error(rho_inf, dt) for dt in dts])
    order = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    pairwise = np.log2(errors[:-1] / errors[1:])
    print(f"generalized-alpha rho_inf={rho_inf}: errors {errors}, pairwise orders {pairwise}, fit {order:.3f}")
    assert 1.9 <= order <= 2.1, (order, pairwise)
    assert np.all((pairwise > 1.85) & (pairwise < 2.1)), pairwise


# ------------------------------------------------------- rho_inf = 1 is Newmark
@pytest.mark.parametrize("backend", ["sparse", "dense"])
def test_rho_inf_one_is_newmark(backend):
    m, n = 13, 10
    rng, h, c, kw = masked_case(11)
    kw["backend"] = backend
    nm = Stepper((m, n, 3), h, c, 0.02, scheme="newmark", **kw)
    ga = Stepper((m, n, 3), h, c, 0.02, scheme=GA, rho_inf=1.0, **kw)
    q0, v0, f0 = rng.normal(size=(3, m, n, 3))
    for st in (nm, ga):
        st.set_state(q0, v0, f0)
    worst = 0.0
    for _ in range(8):  # a new load at every call: newmark's trapezoid ramps it, and so does alpha_f = 1/2
        load = rng.normal(size=(m, n, 3))
        a, b = nm.step(load, steps=3), ga.step(load, steps=3)
        for x, y in ((a, b), (nm.velocity, ga.velocity), (nm.acceleration, ga.acceleration)):
            worst = max(worst, np.abs(x - y).max() / np.abs(x).max())
    print("generalized-alpha rho_inf=1 against newmark: largest relative difference", worst)
    assert worst < 1e-12


# ------------------------------------------------------ spectral properties
@pytest.mark.parametrize("rho_inf", [0.0, 0.3, 0.6, 1.0])
def test_spectral_radius_at_infinity_is_rho_inf(rho_inf):
    radius = release.spectral_radius(1e6, rho_inf)
    print(f"rho_inf={rho_inf}: spectral radius at omega dt = 1e6: {radius:.6f}")
    assert abs(radius - rho_inf) < 1e-3


@pytest.mark.parametrize("rho_inf", [0.3, 0.5, solver.DEFAULT_RHO_INF, 0.8, 0.9, 1.0])
def test_amplitude_loss_per_period_at_omega_dt_0_1(rho_inf):
    loss = release.loss_per_period(0.1, rho_inf)
    print(f"rho_inf={rho_inf}: amplitude lost per period at omega dt = 0.1: {loss:.2e}")
    assert 0 <= loss < 1e-3


def test_rho_inf_0_loses_more_at_omega_dt_0_1():
    """Honest limit: rho_inf = 0 loses 0.3 % per period at omega dt = 0.1 (above the 0.1 % of the
    issue), and the loss falls as rho_inf grows."""
    losses = [release.loss_per_period(0.1, r) for r in (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)]
    assert 2.5e-3 < losses[0] < 3.5e-3
    assert np.all(np.diff(losses) < 0)
    assert losses[1] < 1e-3


def test_single_mode_radius_never_exceeds_one():
    for rho_inf in np.linspace(0, 1, 6):
        radii = [release.spectral_radius(w, rho_inf) for w in np.logspace(-3, 6, 28)]
        assert max(radii) <= 1 + 1e-12, (rho_inf, max(radii))


# ------------------------------------------------- unconditional stability
def _grid_amplification(st):
    """The Stepper's own amplification matrix of (q, v, a), all modes at once (unit states)."""
    n, k = st.unknowns, 3
    out = np.zeros((k * n, k * n))
    for j in range(k * n):
        x = np.zeros(k * n)
        x[j] = 1.0
        q, v, a = (st._to_grid(x[i * n:(i + 1) * n, None]) for i in range(k))
        st.set_state(q, v, None, acceleration=a)
        st.step(None, 1)
        out[:, j] = np.concatenate([st._q[:, 0], st._v[:, 0], st._a[:, 0]])
    return out


@pytest.mark.parametrize("dt", [1 / 240, 1 / 24, 10 / 24])
def test_grid_amplification_has_spectral_radius_at_most_one(dt):
    c = Coefficients(b=1.0, c=2.0, d=1.0, density=10.0, damping=0.0)
    for rho_inf in np.linspace(0, 1, 6):
        st = Stepper((9, 9, 1), 1 / 8, c, dt, scheme=GA, rho_inf=rho_inf)
        radius = np.abs(np.linalg.eigvals(_grid_amplification(st))).max()
        assert radius <= 1 + 1e-9, (rho_inf, radius)


@pytest.mark.parametrize("rho_inf", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("dt", [1 / 240, 10 / 24])
def test_no_growth_over_ten_thousand_steps(dt, rho_inf):
    """17 x 17 plate struck (a random velocity, grid noise included, from q = 0): the energy never
    exceeds its start by more than round-off over 10^4 steps, up to dt = 10 frames.

    The problem is linear and unloaded, so a state that has decayed below 1e-100 of its start is scaled
    up by 2^160 (exactly) and the scale kept aside: subnormal numbers would slow the run, not change it.
    """
    m = 17
    c = Coefficients(b=1.0, c=2.0, d=1.0, density=10.0, damping=0.0)
    st = Stepper((m, m, 1), 1 / (m - 1), c, dt, scheme=GA, rho_inf=rho_inf)
    v0 = np.zeros((m, m, 1))
    v0[1:-1, 1:-1, 0] = np.random.default_rng(12).normal(size=(m - 2, m - 2))
    st.set_state(np.zeros_like(v0), v0, None)
    e0, worst, log2_scale = st.energy(), 0.0, 0
    for _ in range(10_000):
        st.step(None, 1)
        e = st.energy()
        worst = max(worst, e * 2.0**log2_scale / e0)
        if e < 1e-100 * e0:
            up = 2.0**160
            st.set_state(up * st.displacement, up * st.velocity, None, acceleration=up * st.acceleration)
            log2_scale -= 320
    print(f"dt={dt:.4g} rho_inf={rho_inf}: largest energy / start {worst:.15f}, at the end "
          f"2^{log2_scale} x {st.energy() / e0:.3g}")
    assert worst <= 1 + 1e-10
    assert np.isfinite(st.displacement).all()


def test_a_released_dent_decays_at_ten_frames_a_step():
    """From a displaced start with its consistent acceleration, rho_inf < 1 may overshoot the energy in
    its first step (the velocity overshoot of the stiff modes, known for the method: 3.1 times for
    rho_inf = 0 at dt = 10 frames here, none at 0.6 and 0.9), but from there it only decays."""
    m = 17
    c = Coefficients(b=1.0, c=2.0, d=1.0, density=10.0, damping=0.0)
    dent = static_solve(np.ones((m, m, 1)), 1 / (m - 1), c)
    for rho_inf in (0.0, 0.6, 0.9):
        st = Stepper((m, m, 1), 1 / (m - 1), c, 10 / 24, scheme=GA, rho_inf=rho_inf)
        st.set_state(dent, None, None)
        e0 = st.energy()
        st.step(None, 1)
        energies = [st.energy() / e0]
        while len(energies) <= 100 and energies[-1] > 1e-200:  # (below that, subnormals only slow it)
            st.step(None, 20)
            energies.append(st.energy() / e0)
        print(f"rho_inf={rho_inf}: energy / start after 1, 21, 41 steps {energies[:3]}, "
              f"after {20 * len(energies) - 19} {energies[-1]:.2e}")
        assert energies[0] < 4 and np.all(np.diff(energies) <= 0) and energies[-1] < 1e-6, (rho_inf, energies[:3])


# ---------------------------------------------------------- the release test
@pytest.mark.parametrize("change", ["jump", "restart"])
def test_release_at_the_default_rho_inf_and_substeps(change):
    """The issue's release test (benchmarks/study_galpha.py), the load jumps handed over by ``jump_load``
    or by a consistent restart (``set_state(q, v, load)``), against the exact solution in time of the
    same grid (modal); ``test_release_reference`` (slow) finds the issue's reference, Newmark at
    1/24000 s, within 3e-4 of the peak of it."""
    assert release.RECOMMENDED == (solver.DEFAULT_RHO_INF, DEFAULT_SUBSTEPS)
    ref = release.modal_reference()
    series = release.run(GA, DEFAULT_SUBSTEPS, solver.DEFAULT_RHO_INF, change=change)
    kept, error = release.metrics(series, ref)
    print(f"release ({change}), rho_inf={solver.DEFAULT_RHO_INF}, {DEFAULT_SUBSTEPS} substeps: kept {kept:.4f}, "
          f"worst frame error {error:.4f} of the peak")
    assert kept >= 0.98 and error < 0.05


@pytest.mark.slow
def test_release_reference():
    """The modal reference against the issue's (Newmark at 1/24000 s, 48000 steps), and the default
    setting measured against the latter."""
    ref = release.modal_reference()
    fine = release.run("newmark", 1000, change="ramp")
    w = slice(release.WINDOW[0] - 1, release.WINDOW[1])
    assert np.abs(fine - ref).max() < 3e-4 * np.abs(ref[w]).max()
    kept, error = release.metrics(release.run(GA, DEFAULT_SUBSTEPS, solver.DEFAULT_RHO_INF), fine)
    assert kept >= 0.98 and error < 0.05


# ------------------------------------------------------------ state, reuse
def test_state_carries_over_exactly_to_a_new_stepper():
    """q, v, a and the last load are the whole state: a copy made from them steps bit for bit alike."""
    m, n, h = 11, 9, 0.1
    c = Coefficients(density=2.0, damping=0.4)
    rng = np.random.default_rng(13)
    one = Stepper((m, n, 3), h, c, 0.01, scheme=GA, rho_inf=0.4)
    one.step(rng.normal(size=(m, n, 3)), 5)
    two = Stepper((m, n, 3), h, c, 0.01, scheme=GA, rho_inf=0.4)
    two.set_state(one.displacement, one.velocity, one.last_load, acceleration=one.acceleration)
    load = rng.normal(size=(m, n, 3))
    assert np.array_equal(one.step(load, 4), two.step(load, 4))
    assert np.array_equal(one.velocity, two.velocity) and np.array_equal(one.acceleration, two.acceleration)


def test_a_held_load_is_the_same_in_one_call_or_many():
    m, n, h = 9, 9, 0.1
    st1 = Stepper((m, n, 1), h, Coefficients(), 0.01, scheme=GA)
    st2 = Stepper((m, n, 1), h, Coefficients(), 0.01, scheme=GA)
    load = np.ones((m, n, 1))
    st1.step(load, 6)
    for _ in range(6):
        st2.step(load, 1)
    assert np.array_equal(st1.displacement, st2.displacement)
    assert np.array_equal(st1.last_load[1:-1, 1:-1], load[1:-1, 1:-1])  # on the active nodes


def test_set_state_makes_a_consistent_acceleration_and_jump_load_adds_the_jump():
    m, n, h = 9, 11, 0.1
    c = Coefficients(density=3.0, damping=0.5)
    rng = np.random.default_rng(14)
    q, v, f, f2 = rng.normal(size=(4, m, n, 2))
    st = Stepper((m, n, 2), h, c, 0.01, scheme=GA)
    st.set_state(q, v, f)
    a = st._from_grid(st.acceleration)
    residual = c.density * a + c.damping * st._v + st.operator.K @ st._q - st._from_grid(f)
    assert np.abs(residual).max() < 1e-12 * np.abs(st.operator.K @ st._q).max()
    st.jump_load(f2)
    assert np.allclose(st.acceleration, a_grid := st._to_grid(a + st._from_grid(f2 - f) / c.density))
    assert np.array_equal(st.last_load, st._to_grid(st._from_grid(f2))) and a_grid.shape == (m, n, 2)
    # newmark: jump_load is the consistent restart, to round-off
    nm1 = Stepper((m, n, 2), h, c, 0.01, scheme="newmark")
    nm2 = Stepper((m, n, 2), h, c, 0.01, scheme="newmark")
    for st in (nm1, nm2):
        st.set_state(q, v, f)
        st.step(f, 3)
    nm1.jump_load(f2)
    nm2.set_state(nm2.displacement, nm2.velocity, f2)
    assert np.abs(nm1.step(f2, 3) - nm2.step(f2, 3)).max() < 1e-12 * np.abs(nm2.displacement).max()


@pytest.mark.parametrize("rho_inf", [0.0, 0.6])
@pytest.mark.parametrize("density", [1.0, 0.0])
def test_damped_held_load_settles_to_static(rho_inf, density):
    m, n, h = 15, 19, 0.1
    c = Coefficients(b=1.0, c=0.5, d=2.0, density=density, damping=40.0)
    rng = np.random.default_rng(2)
    load = rng.normal(size=(m, n, 2))
    normal, slopes = np.array([0.6, 0.8]), (0.1, 0.0, -0.2, 0.05)
    st = Stepper((m, n, 2), h, c, dt=0.01, scheme=GA, rho_inf=rho_inf, slopes=slopes, normal=normal)
    st.step(load, steps=3000)
    ref = static_solve(load, h, c, slopes=slopes, normal=normal)
    assert np.abs(st.displacement - ref).max() < 1e-8 * np.abs(ref).max()
    assert st.factorizations == 1 and st.solves == 3000


def test_zero_density_and_damping_step_is_the_static_solve():
    m, n, h = 9, 11, 0.2
    load = np.random.default_rng(3).normal(size=(m, n, 3))
    st = Stepper((m, n, 3), h, Coefficients(density=0.0, damping=0.0), dt=0.5, scheme=GA)
    ref = static_solve(load, h, Coefficients(density=0.0, damping=0.0))
    for _ in range(3):
        assert np.abs(st.step(load) - ref).max() <= 1e-12 * np.abs(ref).max()


def test_sparse_and_dense_agree():
    m, n, h = 13, 10, 0.15
    c = Coefficients(b=2.0, c=-1.0, d=1.0, density=1.5, damping=0.3)
    rng = np.random.default_rng(4)
    kw = dict(scheme=GA, rho_inf=0.3, slopes=(0.2, -0.1, 0.3, 0.0), normal=[0.0, 0.0, 1.0])
    sparse = Stepper((m, n, 3), h, c, 0.02, backend="sparse", **kw)
    dense = Stepper((m, n, 3), h, c, 0.02, backend="dense", **kw)
    for _ in range(4):
        load = rng.normal(size=(m, n, 3))
        a, b = sparse.step(load, steps=2), dense.step(load, steps=2)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()
    assert sparse.factorizations == 1 and dense.factorizations == 0


def test_factorized_once_per_coefficients_and_dt():
    st = Stepper((9, 9), 0.1, Coefficients(density=1.0, damping=1.0), 0.01, scheme=GA, rho_inf=0.5)
    load = np.ones((9, 9, 3))
    st.step(load, 10)
    st.step(2 * load, 10)
    assert st.factorizations == 1 and st.solves == 20
    st.update(dt=0.02)
    st.update(dt=0.01)
    assert st.factorizations == 2
    assert st.rho_inf == 0.5 and Stepper((9, 9), 0.1, Coefficients(), 0.01, scheme=GA).rho_inf == solver.DEFAULT_RHO_INF


# ------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs,words",
    [
        (dict(scheme=GA, rho_inf=1.5), ["rho_inf=1.5", "[0, 1]"]),
        (dict(scheme=GA, rho_inf=-0.1), ["rho_inf=-0.1", "[0, 1]"]),
        (dict(scheme=GA, rho_inf=float("nan")), ["rho_inf=nan"]),
        (dict(scheme=GA, rho_inf="soft"), ["rho_inf='soft'", "number"]),
        (dict(scheme=GA, rho_inf=True), ["rho_inf=True", "number"]),
        (dict(scheme="newmark", rho_inf=1.0), ["rho_inf=1.0", "generalized-alpha", "newmark"]),
        (dict(scheme="euler", rho_inf=0.5), ["rho_inf=0.5", "generalized-alpha", "euler"]),
    ],
)
def test_bad_rho_inf_is_a_clear_value_error(kwargs, words):
    with pytest.raises(SolverError) as err:
        Stepper((5, 5), 0.1, Coefficients(), dt=0.1, **kwargs)
    assert isinstance(err.value, ValueError)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_schemes_list_generalized_alpha():
    assert GA in solver.SCHEMES and {"euler", "newmark"} <= set(solver.SCHEMES)
    with pytest.raises(SolverError, match="acceleration"):
        Stepper((5, 5, 3), 0.1, Coefficients(), 0.1, scheme=GA).set_state(
            np.zeros((5, 5, 3)), None, None, acceleration=np.zeros((5, 4, 3))
        )
