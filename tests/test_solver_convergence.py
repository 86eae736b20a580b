"""Order of accuracy of the solver in space and in time, by manufactured solutions."""

import numpy as np
import pytest

import solver

# anisotropic, with c well away from both 2 sqrt(b d) and its limit -2 sqrt(b d)
COEF = dict(b=1.0, c=0.7, d=2.0)
LU, LV = 1.0, 1.5  # M != N
SLOPES = (0.3, -0.2, 0.1, 0.25)


def observed_orders(errors):
    e = np.asarray(errors, dtype=float)
    return np.log2(e[:-1] / e[1:])


def grid(h):
    m, n = int(round(LU / h)) + 1, int(round(LV / h)) + 1
    u = np.arange(m) * h
    v = np.arange(n) * h
    return m, n, u[:, None], v[None, :]


def phi_and_load(h, b, c, d):
    """sin^2 sin^2: zero with zero slope on all four sides; its exact b,c,d fourth derivatives."""
    m, n, u, v = grid(h)
    a, w = np.pi / LU, np.pi / LV
    # sin^2(a u) = (1 - cos(2 a u)) / 2
    su, sv = np.sin(a * u) ** 2, np.sin(w * v) ** 2
    su2 = 2 * a**2 * np.cos(2 * a * u)  # d2/du2 sin^2(a u)
    sv2 = 2 * w**2 * np.cos(2 * w * v)
    su4 = -8 * a**4 * np.cos(2 * a * u)
    sv4 = -8 * w**4 * np.cos(2 * w * v)
    phi = su * sv
    load = b * su4 * sv + c * su2 * sv2 + d * su * sv4
    return phi, load


def test_static_manufactured_second_order():
    c = solver.Coefficients(**COEF, density=0.0, damping=0.0)
    errors = []
    for h in (1 / 8, 1 / 16, 1 / 32, 1 / 64):
        phi, load = phi_and_load(h, c.b, c.c, c.d)
        q = solver.static_solve(load, h, c)
        errors.append(np.abs(q - phi).max() / np.abs(phi).max())
    orders = observed_orders(errors)
    print("static manufactured: errors", errors, "orders", orders)
    assert np.all((orders > 1.9) & (orders < 2.1)), orders


def test_static_with_slopes_second_order():
    """Nonzero slopes on every side, three refinements: observed order at interior points.

    A smooth exact solution with nonzero constant slopes cannot exist (q = 0 along the v = 0 side
    forces q_u = 0 at the corner, where the u = 0 side asks q_u = su0), so the slope response is
    measured by its own convergence (Richardson) at fixed interior points, on top of the manufactured
    load, whose exact part is subtracted.
    """
    c = solver.Coefficients(**COEF, density=0.0, damping=0.0)
    points = np.array([(0.5, 0.75), (0.25, 0.375), (0.75, 1.125), (0.25, 1.0)])
    values = []
    for h in (1 / 32, 1 / 64, 1 / 128, 1 / 256):
        phi, load = phi_and_load(h, c.b, c.c, c.d)
        q = solver.static_solve(load[:, :, None], h, c, slopes=SLOPES, normal=[1.0])[:, :, 0]
        idx = np.rint(points / h).astype(int)
        values.append(q[idx[:, 0], idx[:, 1]] - phi[idx[:, 0], idx[:, 1]])
    values = np.array(values)
    diffs = np.abs(np.diff(values, axis=0))
    orders = np.log2(diffs[:-1] / diffs[1:])
    print("slopes: observed orders per point and refinement\n", orders)
    assert np.all((orders > 1.9) & (orders < 2.1)), orders


def test_slopes_set_the_edge_slope():
    """The ghost rule: q = 0 at the fixed ring and (q[1] - q[-1]) / 2h = s n across it."""
    c = solver.Coefficients(**COEF, density=0.0, damping=0.0)
    h = 1 / 64
    m, n, _, _ = grid(h)
    normal = np.array([0.0, 0.6, 0.8])
    q = solver.static_solve(np.zeros((m, n, 3)), h, c, slopes=SLOPES, normal=normal)
    # away from the corners, the one-sided slope at u = 0 approaches su0 along the normal
    j = n // 2
    slope_u0 = (q[1, j] - 0.0) / h
    assert np.allclose(slope_u0 / np.linalg.norm(slope_u0), normal, atol=1e-12)
    assert abs(slope_u0 @ normal - SLOPES[0]) < 0.02
    slope_v1 = (q[m // 2, -2] - 0.0) / h
    assert abs(slope_v1 @ normal - SLOPES[3]) < 0.02


def _time_manufactured(scheme, dt, h=1 / 8, t_end=0.8):
    """q(t) = phi T(t) + q_s on the discrete operator: only the time error remains."""
    c = solver.Coefficients(**COEF, density=2.0, damping=0.5)
    m, n, _, _ = grid(h)
    phi, _ = phi_and_load(h, c.b, c.c, c.d)
    normal = np.array([1.0, -0.5])
    stepper = solver.Stepper((m, n, 2), h, c, dt, scheme=scheme, slopes=SLOPES, normal=normal)
    # K phi on the discrete operator (phi is zero on the ring, so the zero-slope operator applies)
    op = stepper.operator
    kphi = np.zeros(m * n)
    kphi[op.index] = op.K @ phi.ravel()[op.index]
    kphi = kphi.reshape(m, n)
    static_slope = solver.static_solve(np.zeros((m, n, 2)), h, c, slopes=SLOPES, normal=normal)
    shape_vec = np.array([1.0, 2.0])

    def T(t):
        return np.sin(3 * t) + 0.5 * t**2

    def dT(t):
        return 3 * np.cos(3 * t) + t

    def ddT(t):
        return -9 * np.sin(3 * t) + 1.0

    def load(t):
        scalar = T(t) * kphi + (c.density * ddT(t) + c.damping * dT(t)) * phi
        return scalar[:, :, None] * shape_vec

    def exact(t):
        return T(t) * phi[:, :, None] * shape_vec + static_slope

    stepper.set_state(exact(0.0), dT(0.0) * phi[:, :, None] * shape_vec, load=load(0.0))
    steps = int(round(t_end / dt))
    every = int(round(0.04 / dt))  # compare at common times t = 0.04, 0.08, ...
    error = 0.0
    for s in range(1, steps + 1):
        stepper.step(load(s * dt))
        if s % every == 0:
            ref = exact(s * dt)
            error = max(error, np.abs(stepper.displacement - ref).max() / np.abs(ref).max())
    assert abs(stepper.time - t_end) < 1e-12
    return error


@pytest.mark.parametrize("scheme,order", [("euler", 1.0), ("newmark", 2.0)])
def test_time_order(scheme, order):
    errors = [_time_manufactured(scheme, dt) for dt in (0.01, 0.005, 0.0025, 0.00125)]
    orders = observed_orders(errors)
    print(scheme, "errors", errors, "orders", orders)
    assert np.all(np.abs(orders - order) < 0.1), orders
