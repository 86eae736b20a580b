"""The grid solver: published plate solutions, energy, backends, masks and bad input."""

import subprocess
import sys

import numpy as np
import pytest
from _grids import masked_case
import scipy.sparse as sp

import solver
from solver import Coefficients, SolverError, Stepper, static_solve

STATIC = Coefficients(b=1.0, c=2.0, d=1.0, density=0.0, damping=0.0)

# Timoshenko & Woinowsky-Krieger, "Theory of Plates and Shells" (2nd ed., 1959), section 44,
# table 35: a clamped square plate of side a under uniform load q has its center deflection
# w = 0.00126 q a^4 / D. The more digits, 0.0012653 q a^4 / D, are from R. L. Taylor and
# S. Govindjee, "Solution of clamped rectangular plate problems", Commun. Numer. Meth. Engng 20
# (2004) 757-765, table I.
CLAMPED_SQUARE_CENTER = 0.0012653


def test_operator_on_rectangle_is_the_kronecker_of_clamped_1d_pieces():
    """With no mask, K = (b D4 x I + c D2 x D2 + d I x D4) / h^4 with the clamped 1-D D4 (7 at ends)."""
    m, n, h = 7, 9, 0.3
    c = Coefficients(b=1.3, c=0.4, d=2.1)

    def d4(k):
        a = sp.diags([1.0, -4.0, 6.0, -4.0, 1.0], [-2, -1, 0, 1, 2], shape=(k, k)).toarray()
        a[0, 0] = a[-1, -1] = 7
        return a

    def d2(k):
        return sp.diags([1.0, -2.0, 1.0], [-1, 0, 1], shape=(k, k)).toarray()

    mi, ni = m - 2, n - 2
    expected = (
        c.b * np.kron(d4(mi), np.eye(ni)) + c.c * np.kron(d2(mi), d2(ni)) + c.d * np.kron(np.eye(mi), d4(ni))
    ) / h**4
    mask = np.zeros((m, n), bool)
    mask[1:-1, 1:-1] = True
    op = solver.assemble((m, n), h, c, mask)
    assert np.abs(op.K.toarray() - expected).max() <= 1e-12 * np.abs(expected).max()
    assert abs(op.K - op.K.T).max() == 0


def test_clamped_square_plate_center_deflection():
    values = []
    for m in (33, 65, 129):
        h = 1.0 / (m - 1)
        q = static_solve(np.ones((m, m)), h, STATIC)
        values.append(q[m // 2, m // 2])
    rel = np.abs(np.array(values) / CLAMPED_SQUARE_CENTER - 1)
    print("clamped square: w_center / (q a^4 / D) =", values, "relative error", rel)
    assert rel[-1] < 1e-3
    orders = np.log2(rel[:-1] / rel[1:])
    assert np.all(np.abs(orders - 2) < 0.1), orders
    richardson = (4 * values[2] - values[1]) / 3
    assert abs(richardson / CLAMPED_SQUARE_CENTER - 1) < 1e-4
    # a plate of stiffness D and side a scales as q a^4 / D
    a, stiff = 2.5, 3.0
    c = Coefficients(b=stiff, c=2 * stiff, d=stiff, density=0.0, damping=0.0)
    q = static_solve(np.full((65, 65), 2.0), a / 64, c)
    assert abs(q[32, 32] / (2.0 * a**4 / stiff) / values[1] - 1) < 1e-9


def _free_vibration(scheme, steps=1000):
    m, n, h = 17, 21, 1 / 16
    c = Coefficients(b=1.0, c=1.2, d=1.5, density=3.0, damping=0.0)
    st = Stepper((m, n, 3), h, c, dt=2e-3, scheme=scheme)
    rng = np.random.default_rng(1)
    i = np.arange(m)[:, None] * h
    j = np.arange(n)[None, :] * h
    bump = (np.sin(np.pi * i / i.max()) * np.sin(np.pi * j / j.max())) ** 2
    q0 = bump[:, :, None] * rng.normal(size=3)
    st.set_state(q0, 0.3 * q0)
    energies = [st.energy()]
    for _ in range(steps):
        st.step()
        energies.append(st.energy())
    return np.array(energies)


def test_newmark_keeps_the_energy_of_a_free_vibration():
    e = _free_vibration("newmark")
    drift = np.abs(e / e[0] - 1).max()
    print("newmark energy drift over 1000 steps:", drift)
    assert drift < 1e-6


def test_euler_energy_only_falls():
    e = _free_vibration("euler")
    assert np.all(np.diff(e) <= 1e-14 * e[0])
    assert e[-1] < 0.9 * e[0]


@pytest.mark.parametrize("scheme", ["euler", "newmark"])
def test_damped_held_load_settles_to_static(scheme):
    m, n, h = 15, 19, 0.1
    c = Coefficients(b=1.0, c=0.5, d=2.0, density=1.0, damping=40.0)
    rng = np.random.default_rng(2)
    load = rng.normal(size=(m, n, 2))
    normal = np.array([0.6, 0.8])
    slopes = (0.1, 0.0, -0.2, 0.05)
    st = Stepper((m, n, 2), h, c, dt=0.01, scheme=scheme, slopes=slopes, normal=normal)
    st.step(load, steps=3000)
    ref = static_solve(load, h, c, slopes=slopes, normal=normal)
    assert np.abs(st.displacement - ref).max() < 1e-8 * np.abs(ref).max()
    assert st.factorizations == 1
    assert st.solves == 3000


@pytest.mark.parametrize("scheme", ["euler", "newmark"])
def test_zero_density_and_damping_step_is_the_static_solve(scheme):
    m, n, h = 9, 11, 0.2
    rng = np.random.default_rng(3)
    load = rng.normal(size=(m, n, 3))
    st = Stepper((m, n, 3), h, STATIC, dt=0.5, scheme=scheme)
    q = st.step(load)
    ref = static_solve(load, h, STATIC)
    assert np.abs(q - ref).max() <= 1e-12 * np.abs(ref).max()


@pytest.mark.parametrize("scheme", ["euler", "newmark"])
def test_sparse_and_dense_agree(scheme):
    m, n = 13, 10
    rng, h, c, kw = masked_case(4)
    kw["scheme"] = scheme
    sparse = Stepper((m, n, 3), h, c, 0.02, backend="sparse", **kw)
    dense = Stepper((m, n, 3), h, c, 0.02, backend="dense", **kw)
    for _ in range(5):
        load = rng.normal(size=(m, n, 3))
        a, b = sparse.step(load, steps=2), dense.step(load, steps=2)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()
    assert np.abs(sparse.velocity - dense.velocity).max() <= 1e-10 * np.abs(dense.velocity).max()
    assert sparse.factorizations == 1 and dense.factorizations == 0


def test_full_inner_mask_is_exactly_the_rectangle():
    m, n, h = 12, 9, 0.1
    rng = np.random.default_rng(5)
    load = rng.normal(size=(m, n, 3))
    mask = np.zeros((m, n), bool)
    mask[1:-1, 1:-1] = True
    kw = dict(slopes=(0.1, 0.2, 0.3, 0.4), normal=[1.0, 0.0, 0.0])
    a = static_solve(load, h, STATIC, **kw)
    b = static_solve(load, h, STATIC, active=mask, **kw)
    assert np.array_equal(a, b)


def test_results_are_zero_on_fixed_nodes_and_ignore_their_load():
    m, n, h = 11, 11, 0.1
    mask = np.zeros((m, n), bool)
    mask[2:8, 3:9] = True
    load = np.ones((m, n))
    q = static_solve(load, h, STATIC, active=mask)
    assert np.all(q[~mask] == 0) and np.all(q[mask] > 0)
    load2 = load.copy()
    load2[~mask] = 1e6
    assert np.array_equal(static_solve(load2, h, STATIC, active=mask), q)


def test_disc_mask_approaches_the_clamped_circular_plate():
    """w(0) = p a^4 / (64 D) (Timoshenko & Woinowsky-Krieger, section 15, eq. 62)."""
    radius, errors, hs = 1.0, [], []
    for nodes in (17, 33, 65, 129):
        h = 2 * radius / (nodes - 1)
        m = nodes + 2
        x = (np.arange(m) - (m - 1) / 2) * h
        r = np.hypot(x[:, None], x[None, :])
        mask = r < radius
        q = static_solve(np.ones((m, m)), h, STATIC, active=mask)
        errors.append(abs(q[m // 2, m // 2] / (radius**4 / 64) - 1))
        hs.append(h)
    orders = np.log(np.array(errors[:-1]) / errors[1:]) / np.log(np.array(hs[:-1]) / hs[1:])
    print("clamped disc (staircase edge): relative errors", errors, "observed orders", orders)
    assert errors[-1] < 0.05
    assert errors[0] > errors[-1]
    assert np.mean(orders) > 0.7


def test_linearity_and_components_are_independent():
    m, n, h = 10, 12, 0.1
    rng = np.random.default_rng(6)
    f1, f2 = rng.normal(size=(2, m, n, 3))
    q1, q2 = static_solve(f1, h, STATIC), static_solve(f2, h, STATIC)
    q12 = static_solve(2 * f1 - 3 * f2, h, STATIC)
    assert np.abs(q12 - (2 * q1 - 3 * q2)).max() < 1e-12 * np.abs(q12).max()
    qx = static_solve(f1[:, :, 0], h, STATIC)
    assert np.abs(qx - q1[:, :, 0]).max() < 1e-13 * np.abs(qx).max()


def test_stepper_reuses_its_factorization_and_counts_it():
    st = Stepper((9, 9), 0.1, Coefficients(density=1.0, damping=1.0), 0.01)
    load = np.ones((9, 9, 3))
    st.step(load, steps=10)
    st.step(load, steps=10)
    assert st.factorizations == 1 and st.solves == 20
    assert abs(st.time - 0.2) < 1e-15
    st.update(dt=0.02)
    st.update(dt=0.01)  # back to a pair it has factorized
    assert st.factorizations == 2
    st.reset()
    assert st.time == 0 and st.at_rest


def test_import_loads_only_numpy_and_scipy():
    code = (
        "import sys, solver; bad = [m for m in ('proxygrid', 'transfer', 'trimesh', 'pyvista', 'vtk')"
        " if m in sys.modules]; print(bad)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs,words",
    [
        (dict(b=0.0), ["b=0.0", "> 0"]),
        (dict(d=-1.0), ["d=-1.0", "> 0"]),
        (dict(b=1.0, d=4.0, c=-4.0), ["c=-4.0", "-2 sqrt(b d)"]),
        (dict(density=-1.0), ["density=-1.0", ">= 0"]),
        (dict(damping=-0.1), ["damping=-0.1", ">= 0"]),
        (dict(b=float("nan")), ["b=nan", "finite"]),
        (dict(c=float("inf")), ["c=inf", "finite"]),
        (dict(b="stiff"), ["b='stiff'", "number"]),
    ],
)
def test_bad_coefficients(kwargs, words):
    with pytest.raises(SolverError) as err:
        Coefficients(**kwargs)
    assert isinstance(err.value, ValueError)
    for w in words:
        assert w in str(err.value)


def _mask(m, n):
    mask = np.zeros((m, n), bool)
    mask[1:-1, 1:-1] = True
    return mask


@pytest.mark.parametrize(
    "call,words",
    [
        (lambda: static_solve(np.ones((2, 5)), 0.1, STATIC), ["3 x 3", "2 x 5"]),
        (lambda: static_solve(np.ones(5), 0.1, STATIC), ["load", "shape"]),
        (lambda: static_solve(np.ones((5, 5)), 0.0, STATIC), ["h=0.0"]),
        (lambda: static_solve(np.ones((5, 5)), -1, STATIC), ["h=-1"]),
        (lambda: static_solve(np.full((5, 5), np.nan), 0.1, STATIC), ["load", "NaN"]),
        (lambda: static_solve(np.ones((5, 5)), 0.1, STATIC, slopes=(1, 0, 0, 0)), ["normal"]),
        (lambda: static_solve(np.ones((5, 5)), 0.1, STATIC, slopes=(1, 0)), ["slopes"]),
        (lambda: static_solve(np.ones((5, 5, 3)), 0.1, STATIC, slopes=(1, 0, 0, 0), normal=[1, 0]),
         ["normal", "3 components"]),
        (lambda: static_solve(np.ones((5, 5)), 0.1, STATIC, active=np.ones((4, 5), bool)),
         ["active", "(5, 5)"]),
        (lambda: static_solve(np.ones((5, 5)), 0.1, STATIC, active=np.zeros((5, 5), bool)),
         ["active", "no active node"]),
        (lambda: static_solve(np.ones((5, 5)), 0.1, STATIC, active=np.ones((5, 5), bool)),
         ["active", "outer ring"]),
        (lambda: static_solve(np.ones((5, 5)), 0.1, "stiff"), ["coefficients"]),
        (lambda: Stepper((5, 5), 0.1, STATIC, dt=0.0), ["dt=0.0"]),
        (lambda: Stepper((5, 5), 0.1, STATIC, dt=0.1, scheme="rk4"), ["scheme='rk4'"]),
        (lambda: Stepper((5, 5), 0.1, STATIC, dt=0.1, backend="gpu"), ["backend='gpu'"]),
        (lambda: Stepper((2, 5), 0.1, STATIC, dt=0.1), ["3 x 3"]),
        (lambda: Stepper((5, 5, 3), 0.1, STATIC, dt=0.1).step(np.ones((5, 4, 3))), ["load", "(5, 5, 3)"]),
        (lambda: Stepper((5, 5, 3), 0.1, STATIC, dt=0.1).step(np.full((5, 5, 3), np.inf)), ["load", "inf"]),
        (lambda: Stepper((5, 5, 3), 0.1, STATIC, dt=0.1).step(None, steps=-1), ["steps=-1"]),
    ],
)
def test_bad_input_is_a_clear_value_error(call, words):
    with pytest.raises(SolverError) as err:
        call()
    assert isinstance(err.value, ValueError)
    for w in words:
        assert w in str(err.value), (w, str(err.value))
