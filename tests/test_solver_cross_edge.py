"""The curved edge under a metric with shear (``Metric.a_uv``): the cross term's farther reaches clamped
at the true edge (``solver.curved_edge.cross_edge_correction``), second order.

Manufactured solution: a constant metric g (an affine map of the plane, g12 != 0) on the disc
|(u, v) - c| < R of the grid. With Q = I / R^2 and phi = x^T Q x (x = (u, v) - c),
``w = (1 - phi)^2`` is clamped on the disc's edge and, in the isometric coordinates y of the map
(x = L y, g^-1 = L L^T, so phi = y^T P y with P = L^T Q L, eigenvalues 1/a^2, 1/b^2),
``Delta_s^2 w = 24/a^4 + 16/(a^2 b^2) + 24/b^4 = 24 tr(Q g^-1)^2 - 32 det(Q) det(g^-1)``, a constant:
the clamped ellipse under a uniform load.

The caps: a unit icosphere (trimesh, 5 subdivisions), a force at vertex 0 pushing inward, its peak
against the clamped (Laplace-Beltrami)^2 cap (tests/_plate_reference.py).
"""

import math

import numpy as np
import pytest
from _grids import operators_equal

import solver
from solver import Coefficients, SolverError, metric_from_nodes, static_solve

D = 1.7
PLATE = Coefficients(b=D, c=2 * D, d=D, density=0.0, damping=0.0)
ANISO = Coefficients(b=1.3, c=0.4, d=2.1, density=0.0, damping=0.0)
RADIUS = 1.0
OFFSET = (0.31, 0.17)  # the disc's centre off the nodes, in steps
#: (g11, g12, g22): a mild shear, and an anisotropic one (eigenvalues 1 and 4, turned by 0.5 rad)
SHEARS = ((1.0, 0.4, 1.0), (1.6895465411977906, -1.2622064772118449, 3.31045345880221))


def _disc(nodes, knights=True):
    h = 2 * RADIUS / (nodes - 1)
    m = nodes + 4
    c = ((m - 1) / 2 * h + OFFSET[0] * h, (m - 1) / 2 * h + OFFSET[1] * h)
    fr = solver.edge_fractions_ellipse((m, m), h, c, (RADIUS, RADIUS), knights=knights)
    x = np.arange(m)[:, None] * h - c[0] + np.zeros((1, m))
    y = np.arange(m)[None, :] * h - c[1] + np.zeros((m, 1))
    return h, m, fr, x, y


def _constant_metric(m, g11, g12, g22):
    one = np.ones((m, m))
    return metric_from_nodes(g11 * one, g22 * one, g12=g12 * one)


def _error(nodes, g, knights=True):
    h, m, fr, x, y = _disc(nodes, knights)
    inv = np.linalg.inv(np.array([[g[0], g[1]], [g[1], g[2]]]))
    q = np.eye(2) / RADIUS**2
    k4 = 24 * np.trace(q @ inv) ** 2 - 32 * np.linalg.det(q) * np.linalg.det(inv)
    exact = np.where(fr.active, (1 - (x * x + y * y) / RADIUS**2) ** 2 / (D * k4), 0.0)
    got = static_solve(np.ones((m, m)), h, PLATE, active=fr.active, edge=fr.edge, metric=_constant_metric(m, *g))
    return np.abs(got - exact).max() / np.abs(exact).max()


@pytest.mark.parametrize("g", SHEARS)
def test_a_sheared_clamped_disc_converges_at_second_order(g):
    nodes = (17, 33, 65)
    errors = np.array([_error(n, g) for n in nodes])
    orders = np.log2(errors[:-1] / errors[1:])
    print(f"g = {g}: errors {errors}, orders {np.round(orders, 2)}")
    assert (orders >= 1.8).all()
    # the 8-ray edge (no knight thetas) keeps the cross term's plain ghosts: first order, and larger
    eight = np.array([_error(n, g, knights=False) for n in nodes[1:]])
    assert (eight > 2 * errors[1:]).all()


def test_the_knights_change_nothing_without_a_cross_term():
    h, m, fr, x, y = _disc(33)
    eight = fr.edge[..., :8]
    diag = metric_from_nodes(1 + 0.3 * x * x, 1 + 0.2 * (y + 2))
    for metric in (None, diag):
        for c in (PLATE, ANISO):
            a = solver.assemble((m, m), h, c, fr.active, edge=fr.edge, metric=metric)
            b = solver.assemble((m, m), h, c, fr.active, edge=eight, metric=metric)
            assert operators_equal(a, b)


def test_theta_one_everywhere_is_the_plain_rule_with_shear():
    h, m, fr, x, y = _disc(33)
    ones = np.where(np.isnan(fr.edge), np.nan, 1.0)
    metric = metric_from_nodes(1 + 0.3 * x * x, 1 + 0.2 * (y + 2), g12=0.25 + 0.1 * x * y)
    for c in (PLATE, ANISO):
        plain = solver.assemble((m, m), h, c, fr.active, metric=metric)
        for edge in (ones, ones[..., :8]):
            assert operators_equal(solver.assemble((m, m), h, c, fr.active, edge=edge, metric=metric), plain)
        assert not operators_equal(solver.assemble((m, m), h, c, fr.active, edge=fr.edge, metric=metric), plain)


@pytest.mark.parametrize("c", [PLATE, ANISO])
def test_the_sheared_curved_operator_has_eigenvalues_with_positive_real_parts(c):
    rng = np.random.default_rng(7)
    for _ in range(3):
        m, h = 19, 0.1
        center = (0.9 + 0.1 * rng.random(), 0.9 + 0.1 * rng.random())
        fr = solver.edge_fractions_ellipse((m, m), h, center, (0.75, 0.6), knights=True)
        g12 = rng.uniform(-0.6, 0.6)
        metric = _constant_metric(m, 1.0 + rng.random(), g12, 1.0 + rng.random())
        ev = np.linalg.eigvals(solver.assemble((m, m), h, c, fr.active, edge=fr.edge, metric=metric).K.toarray())
        assert ev.real.min() > 0


def test_a_knight_theta_out_of_range_is_refused():
    h, m, fr, x, y = _disc(17)
    bad = fr.edge.copy()
    bad[..., 8:] = np.where(np.isnan(bad[..., 8:]), np.nan, 1.5)
    with pytest.raises(SolverError, match=r"edge\[.*1\.5"):
        static_solve(np.ones((m, m)), h, PLATE, active=fr.active, edge=bad)
    with pytest.raises(SolverError, match="16"):
        static_solve(np.ones((m, m)), h, PLATE, active=fr.active, edge=fr.edge[..., :12])


# ------------------------------------------------------------------ the planar map on spherical caps
#: (chord, force chord) -> (resolution -> (low, high) bounds of the peak's relative error). Measured
#: (before the knights: 0.8 -2.60 / -1.56 %, 1.2 -21.4 / -16.2 % at 33 / 65 nodes): 0.8 -0.16 / -0.04 %,
#: 1.2 -13.8 / -7.4 %. The wide cap's remaining error is the planar map's metric, which stretches
#: 1/cos^2(73.7 deg) = 12.7 times at the rim and changes by most of itself a step there at 65 nodes:
#: the exact metric on the same grids does no better.
CAPS = {
    (0.8, 0.4): {33: (-0.005, 0.0), 65: (-0.002, 0.001)},
    (1.2, 0.6): {33: (-0.16, -0.12), 65: (-0.09, -0.06)},
}


@pytest.fixture(scope="module")
def icosphere():
    import trimesh

    import proxygrid as pg

    s = trimesh.creation.icosphere(subdivisions=5)
    return pg.load_mesh((np.asarray(s.vertices, float), np.asarray(s.faces, np.int64)))


@pytest.mark.parametrize("chord, fchord", list(CAPS))
def test_the_planar_map_on_a_spherical_cap(icosphere, chord, fchord):
    from _plate_reference import cap_reference

    import proxygrid as pg

    v0 = icosphere.vertices[0]
    top = v0 / np.linalg.norm(v0)
    ref = cap_reference(2 * math.asin(chord / 2), 2 * math.asin(fchord / 2)).peak
    errors = {}
    for n, (low, high) in CAPS[(chord, fchord)].items():
        out = pg.deform(icosphere, [pg.Force(v0, -top, 1.0, fchord, chord)], resolution=n, projection="planar")
        errors[n] = float(((out - icosphere.vertices) @ -top).max() / ref - 1)
        print(f"cap chord {chord}, planar, {n} nodes: peak error {100 * errors[n]:+.3f} %")
        assert low < errors[n] < high
    if chord > 1:
        assert 1.6 < errors[33] / errors[65] < 2.6  # converging, not drifting


@pytest.mark.parametrize("projection, rays", [("conformal", 8), ("boundary-first", 8), ("planar", 16)])
def test_the_pipeline_finds_knight_rays_only_for_a_map_with_shear(icosphere, projection, rays):
    """A conformal map's operator reads no knight step: its grid keeps the 8-ray edge (and the same K, bit
    for bit); the planar map's cross term reads them, and its grid carries all 16."""
    import proxygrid as pg

    v0 = icosphere.vertices[0]
    report = pg.DeformReport()
    pg.deform(icosphere, [pg.Force(v0, -v0, 1.0, 0.4, 0.8)], resolution=33, projection=projection, report=report)
    (grid,) = report.grids
    assert grid.method == projection
    assert grid.edge.shape == (*grid.shape, rays)
    assert (grid.metric.a_uv is not None) == (rays == 16)
    knights = grid.edge[..., 8:].ravel()
    knights = knights[np.isfinite(knights)]  # where a knight step from an active node lands on a fixed one
    assert (knights.size > 0) == (rays == 16)
    assert np.all((knights > 0) & (knights <= 1))
