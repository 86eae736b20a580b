"""The surface metric (``metric=``): the flat case kept, scaled maps, the surface bilaplacian's order, steppers, input.

Manufactured solutions, exact by polynomial algebra (coefficient arrays c[p, q] of x^p y^q):

- Sphere cap. The sphere of radius R centred at (0, 0, R), in stereographic coordinates from its north
  pole (0, 0, 2R) onto the tangent plane z = 0 at its south pole: the plane point (x, y) maps to
  ``t (x, y, 0) + (1 - t) (0, 0, 2R)`` with ``t = 4 R^2 / (4 R^2 + x^2 + y^2)``, and the Jacobian J of
  that map gives ``g = J^T J = lambda^2 I``, ``lambda = 1 / (1 + |x - x0|^2 / (4 R^2))`` (pole at x0,
  lambda = 1 there). The map is conformal: ``Delta_s = lambda^-2 Delta``, so with ``mu = lambda^-2``
  (a polynomial) ``Delta_s^2 w = mu Delta(mu Delta w)``.
- A general diagonal metric ``g = diag(E, G)`` with ``E = 1/(p q)``, ``G = p/q`` for positive polynomials
  p, q (every diagonal metric is of this form): ``sqrt g = 1/q``, ``sqrt g g^11 = p``, ``sqrt g g^22 =
  1/p``, so ``Delta_s w = q (d_x(p w_x) + d_y(w_y / p))``, a rational function with powers of p below.

Both take ``w = (a^2 - x^2 - y^2)^2 phi(x, y)`` on the disc of radius a (w = 0 and zero normal
derivative on its edge: clamped), and the load ``f = D Delta_s^2 w`` of the plate b = d = D, c = 2D.
"""

import math
from functools import partial

import numpy as np
import _grids
import pytest
from numpy.polynomial import polynomial as P
from scipy.signal import convolve2d

import solver
from solver import Coefficients, Metric, SolverError, Stepper, metric_from_nodes, static_solve

D = 1.7
PLATE = Coefficients(b=D, c=2 * D, d=D, density=0.0, damping=0.0)
ANISO = Coefficients(b=1.3, c=0.4, d=2.1, density=0.0, damping=0.0)
NODES = (17, 33, 65, 129)  # nodes across the disc
ORDER_BAND = (1.8, 2.2)
OFFSET = (0.31, 0.17)  # the disc's centre off the nodes, in steps
RADIUS = 1.0
SCALE_TOL = 1e-10  # a uniformly scaled map against the rescaled flat problem
EXACT_TOL = 1e-14  # relative, for operators equal up to rounding


# ------------------------------------------------------------ polynomial algebra
def poly(terms):
    """The coefficient array of sum c x^p y^q from {(p, q): c}."""
    c = np.zeros((max(p for p, _ in terms) + 1, max(q for _, q in terms) + 1))
    for (p, q), v in terms.items():
        c[p, q] += v
    return c


def padd(a, b):
    out = np.zeros((max(a.shape[0], b.shape[0]), max(a.shape[1], b.shape[1])))
    out[: a.shape[0], : a.shape[1]] += a
    out[: b.shape[0], : b.shape[1]] += b
    return out


def pder(c, axis):
    return P.polyder(c, 1, axis=axis) if c.shape[axis] > 1 else np.zeros_like(c)


class Rational:
    """num / p^k for a fixed polynomial p."""

    def __init__(self, num, k, p):
        self.num, self.k, self.p = num, k, p

    def deriv(self, axis):  # (num' p - k num p') / p^(k+1)
        num = padd(convolve2d(pder(self.num, axis), self.p), -self.k * convolve2d(self.num, pder(self.p, axis)))
        return Rational(num, self.k + 1, self.p)

    def times(self, c, over_p=0):  # times c / p^over_p
        return Rational(convolve2d(self.num, c), self.k + over_p, self.p)

    def __add__(self, other):
        k, a, b = max(self.k, other.k), self.num, other.num
        for _ in range(k - self.k):
            a = convolve2d(a, self.p)
        for _ in range(k - other.k):
            b = convolve2d(b, self.p)
        return Rational(padd(a, b), k, self.p)

    def __call__(self, x, y):
        return P.polyval2d(x, y, self.num) / P.polyval2d(x, y, self.p) ** self.k


ONE = np.ones((1, 1))


def laplace_beltrami(w, p, q):
    """q (d_x (p w_x) + d_y (w_y / p)) for the diagonal metric E = 1/(p q), G = p/q."""
    return (w.deriv(0).times(p).deriv(0) + w.deriv(1).times(ONE, over_p=1).deriv(1)).times(q)


BUMP = poly({(0, 0): RADIUS**2, (2, 0): -1.0, (0, 2): -1.0})
W = convolve2d(convolve2d(BUMP, BUMP), poly({(0, 0): 1.0, (1, 0): 0.4, (0, 1): -0.3, (1, 1): 0.2}))


def sphere_mu(r, x0):
    """mu = 1/lambda^2 = (1 + |x - x0|^2 / (4 R^2))^2 of the sphere cap (see the module docstring)."""
    k = 1 / (4 * r * r)
    s = poly({(0, 0): 1 + k * (x0[0] ** 2 + x0[1] ** 2), (1, 0): -2 * k * x0[0], (0, 1): -2 * k * x0[1],
              (2, 0): k, (0, 2): k})
    return convolve2d(s, s)


# ------------------------------------------------------------------ grids
def disc_grid(nodes, offset=OFFSET):
    """(shape, h, centre, x, y): ``nodes`` across the disc, x, y measured from its centre."""
    h = 2 * RADIUS / (nodes - 1)
    m = int(np.ceil(2 * RADIUS / h)) + 5
    center = np.array([(m - 1) / 2 + offset[0], (m - 1) / 2 + offset[1]]) * h
    x = np.arange(m)[:, None] * h - center[0] + np.zeros((1, m))
    y = np.arange(m)[None, :] * h - center[1] + np.zeros((m, 1))
    return (m, m), h, center, x, y


def half_step_metric(x, y, h, p, q):
    """The general diagonal metric sampled exactly: 1/sqrt g = q at the nodes, p and 1/p at the half-steps."""
    return Metric(
        inv_area=P.polyval2d(x, y, q),
        a_u=P.polyval2d(x[:-1] + h / 2, y[:-1], p),
        a_v=1.0 / P.polyval2d(x[:, :-1], y[:, :-1] + h / 2, p),
    )


def fitted_order(errors, hs):
    return np.polyfit(np.log(hs), np.log(errors), 1)[0]


def check_order(name, errors, hs):
    errors, hs = np.asarray(errors), np.asarray(hs)
    orders = np.log(errors[:-1] / errors[1:]) / np.log(hs[:-1] / hs[1:])
    fit = fitted_order(errors, hs)
    print(f"\n{name}: max nodal errors / max w {np.array2string(errors, precision=6)}, "
          f"orders {np.round(orders, 3)}, fitted {fit:.3f}")
    assert ORDER_BAND[0] < fit < ORDER_BAND[1], (errors, orders, fit)


def disc_errors(metric_for, p, q):
    """Max nodal error / max |w| of the curved-edge disc solve with the metric, on each of NODES."""
    f = laplace_beltrami(laplace_beltrami(Rational(W, 0, p), p, q), p, q)
    errors = []
    for nodes in NODES:
        shape, h, center, x, y = disc_grid(nodes)
        fr = solver.edge_fractions_circle(shape, h, center, RADIUS)
        q_h = static_solve(D * f(x, y), h, PLATE, active=fr.active, edge=fr.edge, metric=metric_for(x, y, h))
        exact = np.where(fr.active, P.polyval2d(x, y, W), 0.0)
        errors.append(np.abs(q_h - exact).max() / np.abs(exact).max())
    return errors, 2 * RADIUS / (np.array(NODES) - 1)


def random_disc_case(seed=0):
    rng = np.random.default_rng(seed)
    shape, h, center, x, y = disc_grid(21)
    fr = solver.edge_fractions_circle(shape, h, center, RADIUS)
    metric = metric_from_nodes(np.exp(0.4 * np.sin(2 * x + y)), np.exp(0.3 * np.cos(x - 2 * y)))
    return rng, shape, h, fr, metric


operators_equal = partial(_grids.operators_equal, ghosts=True)


# ------------------------------------------------------- the flat case is kept
@pytest.mark.parametrize("bcd", [(1.0, 2.0, 1.0), (1.3, 0.4, 2.1), (2.0, -1.5, 0.7), (1.0, 9.0, 1.0)])
def test_identity_metric_is_the_flat_operator_bit_for_bit(bcd):
    c = Coefficients(b=bcd[0], c=bcd[1], d=bcd[2])
    rng = np.random.default_rng(1)
    m, n, h = 13, 16, 0.23
    rect = np.zeros((m, n), bool)
    rect[1:-1, 1:-1] = True
    blob = rect & (rng.random((m, n)) < 0.8)
    fr = solver.edge_fractions_ellipse((m, n), h, (1.41, 1.77), (1.05, 1.3))
    identity = Metric.identity((m, n))
    for mask, edge in ((rect, None), (blob, None), (fr.active, None), (fr.active, fr.edge)):
        flat = solver.assemble((m, n), h, c, mask, edge=edge)
        ident = solver.assemble((m, n), h, c, mask, edge=edge, metric=identity)
        assert operators_equal(flat, ident)
        assert flat.ghost_weights is None
        assert np.array_equal(ident.ghost_weights, np.where([True, True, False, False], c.b, c.d) + 0 * ident.ghosts)
        if edge is None:
            slopes, normal = rng.normal(size=4), rng.normal(size=3)
            g_flat = solver.operators.slope_load(flat, h, c, slopes, normal, 3)
            g_ident = solver.operators.slope_load(ident, h, c, slopes, normal, 3)
            assert np.abs(g_ident - g_flat).max() <= EXACT_TOL * np.abs(g_flat).max()
            load = rng.normal(size=(m, n, 3))
            q = static_solve(load, h, c, slopes=slopes, normal=normal, active=mask)
            q_ident = static_solve(load, h, c, slopes=slopes, normal=normal, active=mask, metric=identity)
            assert np.abs(q_ident - q).max() <= 1e-12 * np.abs(q).max()
    # the full-grid operator: every row off the outer ring (the rows that can be active) is the same
    full = solver.full_grid_operator((m, n), h, c)
    full_ident = solver.full_grid_operator((m, n), h, c, metric=identity)
    rows = np.flatnonzero(rect.ravel())
    assert (full[rows] != full_ident[rows]).nnz == 0


def test_metric_from_nodes_of_a_conformal_map():
    rng = np.random.default_rng(2)
    lam2 = np.exp(rng.normal(size=(7, 9)))
    met = metric_from_nodes(lam2, lam2)
    assert np.array_equal(met.a_u, np.ones((6, 9))) and np.array_equal(met.a_v, np.ones((7, 8)))
    assert np.allclose(met.inv_area, 1 / lam2, rtol=1e-15, atol=0)
    ident = metric_from_nodes(np.ones((7, 9)), np.ones((7, 9)))
    assert all(np.array_equal(a, b) for a, b in zip(ident, Metric.identity((7, 9)), strict=True))
    # with a cross term: sqrt g = sqrt(det), sqrt g g^11 = g22 / sqrt(det), averaged over each half-step
    g11, g22 = 1 + rng.random((7, 9)), 1 + rng.random((7, 9))
    det = g11 * g22 * (1 - 0.1 * rng.random((7, 9)))
    met = metric_from_nodes(g11, g22, det)
    au = g22 / np.sqrt(det)
    assert np.allclose(met.a_u, (au[:-1] + au[1:]) / 2, rtol=1e-15)
    assert np.allclose(met.inv_area, 1 / np.sqrt(det), rtol=1e-15)


# ---------------------------------------------------------- a uniformly scaled map
@pytest.mark.parametrize("scale", [1.7, 0.6])
def test_constant_metric_is_the_flat_operator_over_scale_to_the_fourth(scale):
    m, n, h = 14, 12, 0.11
    fr = solver.edge_fractions_ellipse((m, n), h, (0.73, 0.61), (0.55, 0.42))
    rect = np.zeros((m, n), bool)
    rect[1:-1, 1:-1] = True
    metric = Metric.constant((m, n), scale)
    for mask, edge in ((rect, None), (fr.active, None), (fr.active, fr.edge)):
        flat = solver.assemble((m, n), h, ANISO, mask, edge=edge).K
        scaled = solver.assemble((m, n), h, ANISO, mask, edge=edge, metric=metric).K
        diff = abs(scaled - flat / scale**4).max()
        assert diff <= EXACT_TOL * abs(flat).max() / scale**4, diff


@pytest.mark.parametrize("coefficients", [PLATE, ANISO])
def test_constant_metric_is_the_rescaled_flat_problem(coefficients):
    """g = lambda^2 I on spacing h is the flat problem on spacing lambda h (same nodes, same edge)."""
    lam = 1.37
    shape, h, center, x, y = disc_grid(33)
    fr = solver.edge_fractions_circle(shape, h, center, RADIUS)
    load = np.cos(2 * x + y)[:, :, None] * np.array([1.0, -0.5, 2.0])
    metric = Metric.constant(shape, lam)
    for edge in (None, fr.edge):
        flat = static_solve(load, lam * h, coefficients, active=fr.active, edge=edge)
        curved = static_solve(load, h, coefficients, active=fr.active, edge=edge, metric=metric)
        assert np.abs(curved - flat).max() <= SCALE_TOL * np.abs(flat).max()


def test_slopes_with_a_constant_metric_are_the_rescaled_flat_slopes():
    """The ghost's slope term scales like the row's weights: the slope is per unit of grid length, so
    g = lambda^2 I with slopes s is the flat problem on lambda h with slopes s / lambda."""
    lam, h = 0.7, 0.05
    rng = np.random.default_rng(3)
    slopes, normal = np.array([0.3, -0.2, 0.1, 0.25]), np.array([0.0, 0.6, 0.8])
    m, n = 21, 27
    blob = np.zeros((m, n), bool)
    blob[1:-1, 1:-1] = rng.random((m - 2, n - 2)) < 0.85
    load = rng.normal(size=(m, n, 3))
    for mask in (None, blob):
        flat = static_solve(load, lam * h, ANISO, slopes=slopes / lam, normal=normal, active=mask)
        curved = static_solve(load, h, ANISO, slopes=slopes, normal=normal, active=mask,
                              metric=Metric.constant((m, n), lam))
        assert np.abs(curved - flat).max() <= SCALE_TOL * np.abs(flat).max()


# --------------------------------------------------------- the surface bilaplacian
def test_sphere_cap_clamped_plate_second_order():
    """D Delta_s^2 w = f on a spherical cap (stereographic map, exact metric from the nodes), curved edge."""
    mu = sphere_mu(1.0, (0.3, -0.2))

    def metric(x, y, h):
        lam2 = 1.0 / P.polyval2d(x, y, mu)
        return metric_from_nodes(lam2, lam2)

    errors, hs = disc_errors(metric, ONE, mu)
    check_order("sphere cap (R = 1), clamped disc, curved edge", errors, hs)
    assert errors[1] < 0.01


def test_general_diagonal_metric_clamped_plate_second_order():
    """A non-conformal diagonal metric (E = 1/(p q), G = p/q), sampled at the half-steps, curved edge."""
    p = poly({(0, 0): 1.2, (1, 0): 0.3, (0, 2): 0.2, (1, 1): -0.1})
    q = poly({(0, 0): 0.9, (2, 0): 0.2, (0, 1): -0.15, (1, 1): 0.1})
    errors, hs = disc_errors(lambda x, y, h: half_step_metric(x, y, h, p, q), p, q)
    check_order("general diagonal metric, clamped disc, curved edge", errors, hs)
    assert errors[1] < 0.01


def test_general_diagonal_metric_on_the_rectangle_second_order():
    """The clamped rectangle: the ghosts beyond the outer ring read the metric extrapolated beyond it."""
    lu, lv = 1.0, 1.5
    bu = poly({(2, 0): 1.0, (3, 0): -2.0, (4, 0): 1.0})  # x^2 (1 - x)^2
    bv = poly({(0, 2): lv**2, (0, 3): -2 * lv, (0, 4): 1.0})  # y^2 (lv - y)^2
    w = convolve2d(convolve2d(bu, bv), poly({(0, 0): 1.0, (1, 0): 0.5, (0, 1): -0.3}))
    p = poly({(0, 0): 1.0, (1, 0): 0.6, (0, 2): 0.3, (1, 1): -0.2})
    q = poly({(0, 0): 0.8, (2, 0): 0.5, (0, 1): -0.3, (1, 1): 0.2})
    f = laplace_beltrami(laplace_beltrami(Rational(w, 0, p), p, q), p, q)
    errors, hs = [], (1 / 8, 1 / 16, 1 / 32, 1 / 64)
    for h in hs:
        m, n = int(round(lu / h)) + 1, int(round(lv / h)) + 1
        x = np.arange(m)[:, None] * h + np.zeros((1, n))
        y = np.arange(n)[None, :] * h + np.zeros((m, 1))
        q_h = static_solve(D * f(x, y), h, PLATE, metric=half_step_metric(x, y, h, p, q))
        exact = P.polyval2d(x, y, w)
        errors.append(np.abs(q_h - exact).max() / np.abs(exact).max())
    check_order("general diagonal metric, clamped rectangle", errors, hs)


def test_slopes_set_the_edge_slope_with_a_metric():
    """With a variable metric the ghost rule still asks q = 0 and (q[1] - q[-1]) / 2h = s n across the ring."""
    h = 1 / 64
    m, n = 65, 97
    x = np.arange(m)[:, None] * h + np.zeros((1, n))
    y = np.arange(n)[None, :] * h + np.zeros((m, 1))
    metric = metric_from_nodes(np.exp(0.5 * np.sin(2 * x + y)), np.exp(0.4 * np.cos(x - y)))
    slopes, normal = (0.3, -0.2, 0.1, 0.25), np.array([0.0, 0.6, 0.8])
    q = static_solve(np.zeros((m, n, 3)), h, ANISO, slopes=slopes, normal=normal, metric=metric)
    slope_u0 = q[1, n // 2] / h
    slope_v1 = q[m // 2, -2] / h
    assert np.allclose(slope_u0 / np.linalg.norm(slope_u0), normal, atol=1e-12)
    assert abs(slope_u0 @ normal - slopes[0]) < 0.02 and abs(slope_v1 @ normal - slopes[3]) < 0.02


# ------------------------------------------------------- structure and stability
def test_area_weighted_operator_is_symmetric_and_positive():
    """diag(sqrt g) K is symmetric with the plain rule; K's eigenvalues are real and positive there, and
    have positive real parts with the curved edge."""
    _, shape, h, fr, metric = random_disc_case()
    for c in (PLATE, ANISO, Coefficients(b=1.0, c=10.0, d=1.0), Coefficients(b=1.0, c=-1.9, d=1.0)):
        k = solver.assemble(shape, h, c, fr.active, metric=metric).K.toarray()
        area = 1.0 / metric.inv_area.ravel()[np.flatnonzero(fr.active.ravel())]
        weighted = area[:, None] * k
        assert np.abs(weighted - weighted.T).max() <= EXACT_TOL * np.abs(weighted).max()
        assert np.abs(k - k.T).max() > 1e-6 * np.abs(k).max()
        ev = np.linalg.eigvals(k)
        assert np.abs(ev.imag).max() < 1e-9 * np.abs(ev).max() and ev.real.min() > 0
        ev = np.linalg.eigvals(solver.assemble(shape, h, c, fr.active, edge=fr.edge, metric=metric).K.toarray())
        assert ev.real.min() > 0


def test_rows_read_only_the_thirteen_offsets():
    _, shape, h, _, metric = random_disc_case()
    full = solver.full_grid_operator(shape, h, ANISO, metric=metric).tocoo()
    n = shape[1]
    (ri, rj), (ci, cj) = np.divmod(full.row, n), np.divmod(full.col, n)
    offsets = set(zip((ci - ri).tolist(), (cj - rj).tolist(), strict=True))
    thirteen = {(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (2, 0), (-2, 0), (0, 2), (0, -2),
                (1, 1), (1, -1), (-1, 1), (-1, -1)}
    assert offsets == thirteen


# ----------------------------------------------------------------- steppers
@pytest.mark.parametrize("scheme,curved", [("euler", True), ("euler", False), ("newmark", False)])
def test_damped_held_load_settles_to_the_static_solve_with_a_metric(scheme, curved):
    """(Newmark does not damp the stiff modes of a curved edge: see test_solver_curved; plain rule here.)"""
    rng, shape, h, fr, metric = random_disc_case(4)
    c = Coefficients(b=1.0, c=0.5, d=2.0, density=1.0, damping=40.0)
    load = rng.normal(size=(*shape, 2))
    kw = dict(active=fr.active, edge=fr.edge) if curved else dict(active=fr.active, slopes=(0.1, 0, -0.2, 0.05),
                                                                   normal=[0.6, 0.8])
    st = Stepper((*shape, 2), h, c, dt=0.01, scheme=scheme, metric=metric, **kw)
    st.step(load, steps=3000)
    ref = static_solve(load, h, c, metric=metric, **kw)
    assert np.abs(st.displacement - ref).max() < 1e-8 * np.abs(ref).max()
    assert st.factorizations == 1 and st.solves == 3000


def test_stepper_keeps_its_metric_across_updates_and_backends():
    rng, shape, h, fr, metric = random_disc_case(5)
    c = Coefficients(b=2.0, c=-1.0, d=1.0, density=1.5, damping=0.3)
    kw = dict(slopes=(0.2, -0.1, 0.3, 0.0), normal=[0.0, 0.0, 1.0], active=fr.active, metric=metric)
    sparse = Stepper((*shape, 3), h, c, 0.02, **kw)
    dense = Stepper((*shape, 3), h, c, 0.02, backend="dense", **kw)
    for _ in range(3):
        load = rng.normal(size=(*shape, 3))
        a, b = sparse.step(load, steps=2), dense.step(load, steps=2)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()
    new = Coefficients(b=1.0, c=0.7, d=1.5, density=1.5, damping=0.3)
    sparse.update(new)
    ref = solver.assemble(shape, h, new, fr.active, metric=metric)
    assert operators_equal(sparse.operator, ref)
    assert sparse.factorizations == 2
    sparse.update(c)  # back to the first coefficients: the metric is the stepper's, so its factor is reused
    assert sparse.factorizations == 2
    assert operators_equal(sparse.operator, solver.assemble(shape, h, c, fr.active, metric=metric))
    flat = Stepper((*shape, 3), h, c, 0.02, **{**kw, "metric": None})
    assert not operators_equal(flat.operator, sparse.operator)


# ----------------------------------------------------------------- bad input
def _bad(field, value):
    good = Metric.identity((6, 7))
    return good._replace(**{field: value})


@pytest.mark.parametrize(
    "metric,words",
    [
        ("flat", ["metric", "solver.Metric", "str"]),
        ((np.ones((6, 7)), np.ones((5, 7)), np.ones((6, 6))), ["metric", "solver.Metric", "tuple"]),
        (_bad("inv_area", np.ones((7, 6))), ["metric.inv_area", "(6, 7)", "(7, 6)"]),
        (_bad("a_u", np.ones((6, 7))), ["metric.a_u", "(5, 7)", "(6, 7)"]),
        (_bad("a_v", np.ones((6, 7))), ["metric.a_v", "(6, 6)", "(6, 7)"]),
        (_bad("a_u", np.where(np.eye(5, 7) > 0, np.nan, 1.0)), ["metric.a_u", "finite and > 0", "5 value(s)",
                                                               "metric.a_u[0, 0] = nan"]),
        (_bad("inv_area", np.zeros((6, 7))), ["metric.inv_area", "> 0", "42 value(s)"]),
        (_bad("a_v", -np.ones((6, 6))), ["metric.a_v", "> 0", "(6, 6)"]),
        (_bad("a_v", [["x"] * 6] * 6), ["metric.a_v", "numbers"]),
    ],
)
def test_bad_metric_is_a_clear_error(metric, words):
    for call in (
        lambda: static_solve(np.ones((6, 7)), 0.1, PLATE, metric=metric),
        lambda: Stepper((6, 7), 0.1, PLATE, dt=0.1, metric=metric),
        lambda: solver.assemble((6, 7), 0.1, PLATE, np.pad(np.ones((4, 5), bool), 1), metric=metric),
    ):
        with pytest.raises(SolverError) as err:
            call()
        for w in words:
            assert w in str(err.value), (w, str(err.value))


@pytest.mark.parametrize(
    "args,words",
    [
        ((np.ones((6, 7)), np.ones((6, 8))), ["g22", "(6, 7)", "(6, 8)"]),
        ((np.ones(6), np.ones(6)), ["g11", "(M, N)", "(6,)"]),
        ((np.ones((6, 7)), np.ones((6, 7)), -np.ones((6, 7))), ["det", "> 0"]),
        ((np.full((6, 7), math.inf), np.ones((6, 7))), ["g11", "finite"]),
        ((np.ones((2, 7)), np.ones((2, 7))), ["3 x 3"]),
    ],
)
def test_bad_metric_fields_are_a_clear_error(args, words):
    with pytest.raises(SolverError) as err:
        metric_from_nodes(*args)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


# --------------------------------------------------------------------------- the cross term (shear)


def _sheared_square(n, g11=1.3, g12=0.45, g22=0.8):
    """A clamped unit square under the constant sheared metric g: the manufactured w = sin^2 sin^2
    (w = w' = 0 on the sides) and its error at n nodes across, relative to its peak."""
    det = g11 * g22 - g12**2
    inv = np.array([[g22, -g12], [-g12, g11]]) / det
    h = 1.0 / (n - 1)
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    a = 2 * np.pi

    def d(x, k):  # the k-th derivative of sin^2(pi x) = (1 - cos 2 pi x) / 2
        c, s = np.cos(a * x), np.sin(a * x)
        return ((1 - c) / 2, a * s / 2, a * a * c / 2, -(a**3) * s / 2, -(a**4) * c / 2)[k]

    f = np.zeros_like(u)
    for i, j, k, m in np.ndindex(2, 2, 2, 2):
        nu = (i, j, k, m).count(0)
        f += inv[i, j] * inv[k, m] * d(u, nu) * d(v, 4 - nu)
    full = np.full((n, n), 1.0)
    metric = metric_from_nodes(g11 * full, g22 * full, det * full, g12=g12 * full)
    q = static_solve(f, h, Coefficients(1.0, 2.0, 1.0, 0.0, 0.0), metric=metric)
    exact = d(u, 0) * d(v, 0)
    return np.abs(q - exact).max() / exact.max()


def test_a_sheared_metric_converges_on_a_clamped_square():
    errors = np.array([_sheared_square(n) for n in (17, 33, 65)])
    orders = np.log2(errors[:-1] / errors[1:])
    print("sheared metric, clamped square: errors", np.round(errors, 5), "orders", np.round(orders, 2))
    assert errors[-1] < 0.003 and np.all(orders > 1.7)


def test_a_zero_cross_term_is_the_diagonal_operator():
    from solver import assemble

    rng = np.random.default_rng(3)
    g11, g22 = 1 + 0.3 * rng.random((21, 21)), 1 + 0.3 * rng.random((21, 21))
    mask = np.zeros((21, 21), bool)
    mask[2:-2, 2:-2] = True
    plain = assemble((21, 21), 0.1, Coefficients(1.0, 2.0, 1.5), mask, metric=metric_from_nodes(g11, g22)).K
    zero = assemble((21, 21), 0.1, Coefficients(1.0, 2.0, 1.5), mask,
                    metric=metric_from_nodes(g11, g22, g12=np.zeros((21, 21)))).K
    assert abs(plain - zero).max() <= 1e-12 * abs(plain).max()
