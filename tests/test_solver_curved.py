"""The curved clamped edge (``edge=``): plates with analytic solutions, the plain rule kept, steppers, input.

Analytic solutions used (isotropic plate b = d = D, c = 2 D, clamped edge, load q per unit area):

- disc of radius a, uniform load: ``w(r) = q (a^2 - r^2)^2 / (64 D)``, ``w(0) = q a^4 / (64 D)``
  (Timoshenko & Woinowsky-Krieger, "Theory of Plates and Shells", 2nd ed., section 15, eq. 62).
- disc of radius a, uniform load p on the concentric disc r <= r0 (section 18; derived again here
  from D (1/r d/dr r d/dr)^2 w = p or 0, w and its first three derivatives continuous at r0, w bounded
  at 0, w = w' = 0 at a)::

      r <= r0:  w = p r^4 / (64 D) + p r0^2 (4 a^2 - 3 r0^2 + 4 r0^2 ln(r0/a)) / (64 D)
                    + p r0^2 (4 a^2 ln(r0/a) - r0^2) r^2 / (32 D a^2)
      r >= r0:  w = p r0^2 ((2 a^2 + r0^2)(1 - r^2/a^2) + (2 r0^2 + 4 r^2) ln(r/a)) / (32 D)

  so ``w(0) = p r0^2 (4 a^2 - 3 r0^2 + 4 r0^2 ln(r0/a)) / (64 D)`` (r0 = a gives q a^4 / (64 D)).
- ellipse of semi-axes a, b, uniform load: ``w = w0 (1 - x^2/a^2 - y^2/b^2)^2`` with
  ``w0 = q / (D (24/a^4 + 16/(a^2 b^2) + 24/b^4))`` (ibid., section 71, eq. 160).
"""

import numpy as np
import pytest
from _grids import operators_equal

import solver
from solver import Coefficients, SolverError, Stepper, static_solve

D = 1.7
PLATE = Coefficients(b=D, c=2 * D, d=D, density=0.0, damping=0.0)
NODES = (17, 33, 65, 129)  # nodes across the region's width (along u)
ORDER_MIN = 1.8
ERROR_AT_33 = 0.01
OFFSET = (0.31, 0.17)  # the region's centre off the nodes, in steps


def orders(errors, nodes=NODES):
    """Observed orders between successive grids."""
    e, hs = np.asarray(errors), 1.0 / (np.asarray(nodes) - 1)
    return np.log(e[:-1] / e[1:]) / np.log(hs[:-1] / hs[1:])


def fitted_order(errors, nodes=NODES):
    """The least-squares slope of log(error) against log(h) over all grids."""
    return np.polyfit(np.log(1.0 / (np.asarray(nodes) - 1)), np.log(errors), 1)[0]


def check_convergence(name, center_err, max_err):
    print(f"\n{name}: centre errors {np.round(center_err, 6)}, orders {np.round(orders(center_err), 3)}, "
          f"fitted {fitted_order(center_err):.3f}")
    print(f"  off-centre, max nodal errors / w0 {np.round(max_err, 6)}, orders {np.round(orders(max_err), 3)}, "
          f"fitted {fitted_order(max_err):.3f}")
    for e in (center_err, max_err):
        assert fitted_order(e) > ORDER_MIN, (orders(e), fitted_order(e))
        assert e[1] < ERROR_AT_33, e


def grid(nodes, width, radii, offset):
    """(shape, h, centre, x, y) of a grid with ``nodes`` across ``width`` and room around the region."""
    h = width / (nodes - 1)
    m = int(np.ceil(2 * radii[0] / h)) + 5
    n = int(np.ceil(2 * radii[1] / h)) + 5
    center = np.array([(m - 1) / 2 + offset[0], (n - 1) / 2 + offset[1]]) * h
    x = np.arange(m)[:, None] * h - center[0] + np.zeros((1, n))
    y = np.arange(n)[None, :] * h - center[1] + np.zeros((m, 1))
    return (m, n), h, center, x, y


def curved_solve(load, h, center, radii, coefficients=PLATE, curved=True):
    fr = solver.edge_fractions_ellipse(load.shape, h, center, radii)
    return static_solve(load, h, coefficients, active=fr.active, edge=fr.edge if curved else None), fr.active


def disc_area(x0, x1, y0, y1, r):
    """Exact area of the disc |(x, y)| <= r inside the rectangles [x0, x1] x [y0, y1] (arrays)."""

    def s_int(x):  # integral of sqrt(r^2 - x^2) from 0 to x, for |x| <= r
        return 0.5 * (x * np.sqrt(np.maximum(r * r - x * x, 0.0)) + r * r * np.arcsin(x / r))

    def below(x, y):  # area of the disc where X <= x and Y <= y
        x = np.clip(x, -r, r)
        xy = np.sqrt(np.maximum(r * r - y * y, 0.0))  # |X| beyond which the chord is shorter than |y|
        sy = np.sign(y)
        clip_int = (
            sy * (s_int(np.minimum(x, -xy)) - s_int(-r))
            + y * (np.clip(x, -xy, xy) + xy)
            + sy * (s_int(np.maximum(x, xy)) - s_int(xy))
        )
        return clip_int + s_int(x) - s_int(-r)

    return below(x1, y1) - below(x0, y1) - below(x1, y0) + below(x0, y0)


def patch_center(p, a, r0):
    return p * r0**2 * (4 * a**2 - 3 * r0**2 + 4 * r0**2 * np.log(r0 / a)) / (64 * D)


def patch_profile(r, p, a, r0):
    inner = (
        p * r**4 / (64 * D)
        + patch_center(p, a, r0)
        + p * r0**2 * (4 * a**2 * np.log(r0 / a) - r0**2) * r**2 / (32 * D * a**2)
    )
    rr = np.maximum(r, 1e-300)
    outer = p * r0**2 * ((2 * a**2 + r0**2) * (1 - rr**2 / a**2) + (2 * r0**2 + 4 * rr**2) * np.log(rr / a)) / (32 * D)
    return np.where(r <= r0, inner, outer)


# --------------------------------------------------------------- analytic plates
def test_disc_area_is_exact():
    r = 0.7
    assert abs(disc_area(-1, 1, -1, 1, r) - np.pi * r * r) < 1e-14
    assert abs(disc_area(0, 1, 0, 1, r) - np.pi * r * r / 4) < 1e-14
    assert abs(disc_area(-1, 1, 0.2, 1, r) - (np.pi * r * r / 2 - (0.2 * np.sqrt(r * r - 0.04)
               + r * r * np.arcsin(0.2 / r)))) < 1e-14
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, size=(400_000, 2))
    inside = np.hypot(pts[:, 0], pts[:, 1]) <= r
    box = (-0.3, 0.6, -0.8, 0.1)
    sel = (pts[:, 0] >= box[0]) & (pts[:, 0] <= box[1]) & (pts[:, 1] >= box[2]) & (pts[:, 1] <= box[3])
    assert abs(disc_area(*box, r) - 4 * np.mean(inside & sel)) < 5e-3


def test_clamped_disc_uniform_load_second_order():
    a, p = 1.0, 2.5
    w0 = p * a**4 / (64 * D)
    center_err, max_err = [], []
    for nodes in NODES:
        (m, n), h, c, _, _ = grid(nodes, 2 * a, (a, a), (0, 0))
        q, _ = curved_solve(np.full((m, n), p), h, c, (a, a))
        center_err.append(abs(q[m // 2, n // 2] / w0 - 1))
        (m, n), h, c, x, y = grid(nodes, 2 * a, (a, a), OFFSET)
        q, active = curved_solve(np.full((m, n), p), h, c, (a, a))
        exact = np.where(active, p * (a * a - x * x - y * y) ** 2 / (64 * D), 0.0)
        max_err.append(np.abs(q - exact).max() / w0)
    check_convergence("clamped disc, uniform load", center_err, max_err)


def test_clamped_disc_patch_load_second_order():
    a, r0, p = 1.0, 0.45, 3.0
    w0 = patch_center(p, a, r0)
    center_err, max_err = [], []
    for offset, errs in (((0, 0), center_err), (OFFSET, max_err)):
        for nodes in NODES:
            (m, n), h, c, x, y = grid(nodes, 2 * a, (a, a), offset)
            # the load a node carries: p times the part of its cell inside the patch (exact)
            frac = disc_area(x - h / 2, x + h / 2, y - h / 2, y + h / 2, r0) / h**2
            q, active = curved_solve(p * frac, h, c, (a, a))
            if offset == (0, 0):
                errs.append(abs(q[m // 2, n // 2] / w0 - 1))
            else:
                exact = np.where(active, patch_profile(np.hypot(x, y), p, a, r0), 0.0)
                errs.append(np.abs(q - exact).max() / w0)
    check_convergence(f"clamped disc, patch load r0/a = {r0 / a}", center_err, max_err)


def test_patch_profile_is_the_plate_solution():
    """The formula itself: r0 = a is the uniform load; w, w' vanish at a; D lap^2 w = p inside, 0 outside."""
    a, r0, p = 1.0, 0.45, 3.0
    r = np.linspace(0, a, 11)
    assert np.allclose(patch_profile(r, p, a, a), p * (a * a - r * r) ** 2 / (64 * D), rtol=1e-12, atol=1e-15)
    eps = 1e-4
    assert abs(patch_profile(np.array(a), p, a, r0)) < 1e-15
    assert abs(patch_profile(np.array(a - eps), p, a, r0)) < 1e-6 * patch_center(p, a, r0)

    def bilaplacian(r0_, rr, hh=2e-3):
        w = lambda s: patch_profile(s, p, a, r0_)  # noqa: E731
        lap = lambda f: lambda s: (f(s + hh) - 2 * f(s) + f(s - hh)) / hh**2 + (f(s + hh) - f(s - hh)) / (2 * hh * s)  # noqa: E731
        return lap(lap(w))(rr)

    assert abs(D * bilaplacian(r0, 0.25) / p - 1) < 1e-3
    assert abs(D * bilaplacian(r0, 0.7) / p) < 1e-3


def test_clamped_ellipse_uniform_load_second_order():
    """Nodes counted across the minor axis (2 b), the width that sets how well the grid sees the edge."""
    a, b, p = 1.0, 0.6, 2.0
    w0 = p / (D * (24 / a**4 + 16 / (a**2 * b**2) + 24 / b**4))
    center_err, max_err = [], []
    for nodes in NODES:
        (m, n), h, c, _, _ = grid(nodes, 2 * b, (a, b), (0, 0))
        q, _ = curved_solve(np.full((m, n), p), h, c, (a, b))
        center_err.append(abs(q[m // 2, n // 2] / w0 - 1))
        (m, n), h, c, x, y = grid(nodes, 2 * b, (a, b), OFFSET)
        q, active = curved_solve(np.full((m, n), p), h, c, (a, b))
        exact = np.where(active, w0 * (1 - x * x / a**2 - y * y / b**2) ** 2, 0.0)
        max_err.append(np.abs(q - exact).max() / w0)
    check_convergence("clamped ellipse b/a = 0.6, nodes across 2b, uniform load", center_err, max_err)


def test_staircase_and_curved_side_by_side():
    """Issue 8 quotes ~13% (33 nodes across) and ~3% (129) for the plain rule; this centred disc gives ~9% and ~2%."""
    a, p = 1.0, 1.0
    w0 = p * a**4 / (64 * D)
    rows = []
    for nodes in (33, 129):
        (m, n), h, c, _, _ = grid(nodes, 2 * a, (a, a), (0, 0))
        load = np.full((m, n), p)
        stair, _ = curved_solve(load, h, c, (a, a), curved=False)
        curved, _ = curved_solve(load, h, c, (a, a))
        rows.append((nodes, stair[m // 2, n // 2] / w0 - 1, curved[m // 2, n // 2] / w0 - 1))
    print("\nclamped disc, centre deflection error: nodes across, staircase, curved edge")
    for nodes, e_stair, e_curved in rows:
        print(f"  {nodes:4d}  {e_stair:+.4%}  {e_curved:+.4%}")
    assert abs(rows[0][1]) > 0.05 and abs(rows[1][1]) > 0.015
    assert abs(rows[0][2]) < ERROR_AT_33 and abs(rows[1][2]) < abs(rows[0][2]) / 10


def test_moving_disc_changes_its_deflection_smoothly():
    """The disc slides over one grid step: the curved edge keeps the centre deflection steady."""
    a, p, nodes = 1.0, 1.0, 33
    w0 = p * a**4 / (64 * D)
    spread = {}
    for curved in (False, True):
        values = []
        for s in np.linspace(0, 1, 21):
            (m, n), h, c, x, y = grid(nodes, 2 * a, (a, a), (s, 0.4 * s))
            q, active = curved_solve(np.full((m, n), p), h, c, (a, a), curved=curved)
            # the peak, from the quadratic through the 3 x 3 nodes around the centre
            i, j = m // 2, n // 2
            values.append(q[i - 1:i + 2, j - 1:j + 2].max() / w0)
        spread[curved] = np.ptp(values)
    print("\ndisc sliding over one step, 33 nodes: spread of the peak deflection / w0: staircase",
          spread[False], "curved", spread[True])
    assert spread[True] < 0.005 < spread[False]


# ---------------------------------------------------------------- the plain rule kept



def test_rectangle_and_theta_one_are_the_plain_rule_exactly():
    rng = np.random.default_rng(7)
    m, n, h = 12, 15, 0.1
    c = Coefficients(b=1.3, c=0.4, d=2.1, density=0.0, damping=0.0)
    rect = np.zeros((m, n), bool)
    rect[1:-1, 1:-1] = True
    blob = np.zeros((m, n), bool)
    blob[1:-1, 1:-1] = rng.random((m - 2, n - 2)) < 0.8
    ones = np.ones((m, n, 8))
    for mask in (rect, blob):
        plain = solver.assemble((m, n), h, c, mask)
        assert operators_equal(solver.assemble((m, n), h, c, mask, edge=None), plain)
        assert operators_equal(solver.assemble((m, n), h, c, mask, edge=ones), plain)
        # theta = 1 where read, anything (NaN, 7) where not read: still the plain rule
        read = np.zeros((m, n, 8), bool)
        for r, (di, dj) in enumerate(solver.RAYS):
            read[:, :, r] = mask & ~np.roll(mask, (-di, -dj), axis=(0, 1))
        junk = np.where(read, 1.0, np.where(rng.random((m, n, 8)) < 0.5, np.nan, 7.0))
        assert operators_equal(solver.assemble((m, n), h, c, mask, edge=junk), plain)
        load = rng.normal(size=(m, n, 3))
        q = static_solve(load, h, c, active=mask)
        assert np.array_equal(static_solve(load, h, c, active=mask, edge=ones), q)
    # a disc whose fractions are all 1 is the staircase
    fr = solver.edge_fractions_circle((21, 21), 0.1, (1.0, 1.0), 0.83)
    plain = solver.assemble((21, 21), 0.1, c, fr.active)
    assert operators_equal(solver.assemble((21, 21), 0.1, c, fr.active, edge=np.ones((21, 21, 8))), plain)
    assert not operators_equal(solver.assemble((21, 21), 0.1, c, fr.active, edge=fr.edge), plain)


def test_only_rows_near_the_edge_change_and_k_is_nonsymmetric():
    c = Coefficients(b=1.0, c=0.7, d=2.0, density=0.0, damping=0.0)
    fr = solver.edge_fractions_ellipse((25, 21), 0.1, (1.23, 1.01), (0.9, 0.7))
    plain = solver.assemble((25, 21), 0.1, c, fr.active).K.toarray()
    curved = solver.assemble((25, 21), 0.1, c, fr.active, edge=fr.edge).K.toarray()
    changed = np.flatnonzero(np.abs(curved - plain).max(axis=1) > 0)
    ii, jj = np.divmod(np.flatnonzero(fr.active.ravel())[changed], 21)
    # each changed row is within two steps of a fixed node along u or v, or next to one diagonally
    near = np.zeros(changed.size, bool)
    for di, dj in ((-1, 0), (1, 0), (0, -1), (0, 1), (-2, 0), (2, 0), (0, -2), (0, 2),
                   (-1, -1), (-1, 1), (1, -1), (1, 1)):
        near |= ~fr.active[ii + di, jj + dj]
    assert near.all() and changed.size > 0
    assert np.abs(curved - curved.T).max() > 0


@pytest.mark.parametrize(
    "bcd", [(1.0, 2.0, 1.0), (1.0, 0.5, 2.0), (2.0, -1.0, 1.0), (1.0, -1.99, 1.0), (1.0, 10.0, 1.0)]
)
def test_curved_operator_is_stable_on_random_regions(bcd):
    """Eigenvalues of K with positive real parts on random ellipses (nonsymmetric K, seeded)."""
    c = Coefficients(b=bcd[0], c=bcd[1], d=bcd[2], density=0.0, damping=0.0)
    rng = np.random.default_rng(11)
    for _ in range(12):
        m = int(rng.integers(9, 17))
        radii = rng.uniform(1.5, (m - 3) / 2, size=2)
        center = (m - 1) / 2 + rng.uniform(-0.5, 0.5, size=2)
        fr = solver.edge_fractions_ellipse((m, m), 1.0, center, radii)
        ev = np.linalg.eigvals(solver.assemble((m, m), 1.0, c, fr.active, edge=fr.edge).K.toarray())
        assert ev.real.min() > 0, (m, radii, center, ev.real.min())


def test_edge_fractions_lie_on_the_ellipse():
    h, center, radii = 0.05, np.array([0.81, 0.74]), np.array([0.6, 0.45])
    fr = solver.edge_fractions_ellipse((34, 31), h, center, radii)
    ii, jj = np.nonzero(fr.active)
    checked = 0
    for r, (di, dj) in enumerate(solver.RAYS):
        t = fr.edge[ii, jj, r]
        out = ~fr.active[ii + di, jj + dj]
        assert np.all(np.isfinite(t) == out)
        assert np.all((t[out] > 0) & (t[out] <= 1))
        pu = (ii[out] + t[out] * di) * h - center[0]
        pv = (jj[out] + t[out] * dj) * h - center[1]
        assert np.allclose((pu / radii[0]) ** 2 + (pv / radii[1]) ** 2, 1.0, atol=1e-12)
        checked += int(out.sum())
    assert checked > 100


# ---------------------------------------------------------------- time stepping
@pytest.mark.parametrize("scheme", ["euler", "newmark"])
def test_damped_held_load_settles_to_static_with_a_curved_edge(scheme):
    c = Coefficients(b=1.0, c=0.5, d=2.0, density=1.0, damping=40.0)
    h = 0.1
    fr = solver.edge_fractions_ellipse((17, 15), h, (0.83, 0.71), (0.62, 0.51))
    load = np.random.default_rng(2).normal(size=(17, 15, 2))
    st = Stepper((17, 15, 2), h, c, dt=0.01, scheme=scheme, active=fr.active, edge=fr.edge)
    st.step(load, steps=3000)
    ref = static_solve(load, h, c, active=fr.active, edge=fr.edge)
    # Newmark does not damp the stiff mode of a node pinned by an edge 0.004 steps away (K's largest
    # eigenvalue is ~5000 times the staircase's): its transient decays slowly, so a looser bound
    tol = 1e-8 if scheme == "euler" else 1e-5
    assert np.abs(st.displacement - ref).max() < tol * np.abs(ref).max()
    assert st.factorizations == 1
    st.update(coefficients=Coefficients(b=2.0, c=1.0, d=4.0, density=1.0, damping=40.0))
    st.step(load, steps=3000)
    assert np.abs(st.displacement - ref / 2).max() < tol * np.abs(ref).max()


def test_euler_energy_of_a_free_vibration_falls_with_a_curved_edge():
    c = Coefficients(b=1.0, c=2.0, d=1.0, density=2.0, damping=0.0)
    h = 1 / 16
    fr = solver.edge_fractions_circle((21, 21), h, (0.63, 0.61), 0.55)
    st = Stepper((21, 21, 1), h, c, dt=2e-3, active=fr.active, edge=fr.edge)
    st.step(np.ones((21, 21, 1)), steps=20)
    amp = [np.abs(st.step(None, steps=50)).max() for _ in range(20)]
    assert np.all(np.isfinite(amp)) and amp[-1] < amp[0]


@pytest.mark.parametrize("scheme", ["euler", "newmark"])
def test_sparse_and_dense_agree_with_a_curved_edge(scheme):
    c = Coefficients(b=2.0, c=-1.0, d=1.0, density=1.5, damping=0.3)
    h = 0.15
    fr = solver.edge_fractions_ellipse((14, 12), h, (0.98, 0.83), (0.8, 0.6))
    kw = dict(scheme=scheme, active=fr.active, edge=fr.edge)
    sparse = Stepper((14, 12, 3), h, c, 0.02, backend="sparse", **kw)
    dense = Stepper((14, 12, 3), h, c, 0.02, backend="dense", **kw)
    rng = np.random.default_rng(4)
    for _ in range(4):
        load = rng.normal(size=(14, 12, 3))
        x, y = sparse.step(load, steps=2), dense.step(load, steps=2)
        assert np.abs(x - y).max() <= 1e-10 * np.abs(y).max()


# ---------------------------------------------------------------- bad input
def test_slopes_with_a_curved_edge_are_refused():
    fr = solver.edge_fractions_circle((15, 15), 0.1, (0.7, 0.7), 0.5)
    with pytest.raises(SolverError, match="slopes"):
        static_solve(np.ones((15, 15, 3)), 0.1, PLATE, slopes=(0.1, 0, 0, 0), normal=[0, 0, 1],
                     active=fr.active, edge=fr.edge)
    with pytest.raises(SolverError, match="zero slope"):
        Stepper((15, 15, 3), 0.1, PLATE, 0.01, slopes=(0, 0, 0, 0.2), normal=[0, 0, 1], active=fr.active,
                edge=fr.edge)
    # zero slopes with an edge are fine
    static_solve(np.ones((15, 15)), 0.1, PLATE, slopes=(0, 0, 0, 0), active=fr.active, edge=fr.edge)


@pytest.mark.parametrize(
    "edit,words",
    [
        (lambda e: e[:, :, :4], ["edge", "(15, 15, 8)", "(15, 15, 4)"]),
        (lambda e: np.where(np.isnan(e), np.nan, 0.0), ["edge[", "(0, 1]", "0.0"]),
        (lambda e: np.where(np.isnan(e), np.nan, 1.5), ["edge[", "1.5"]),
        (lambda e: np.full_like(e, np.nan), ["edge[", "nan", "fixed"]),
    ],
)
def test_bad_edge_is_a_clear_error(edit, words):
    fr = solver.edge_fractions_circle((15, 15), 0.1, (0.7, 0.7), 0.5)
    with pytest.raises(SolverError) as err:
        static_solve(np.ones((15, 15)), 0.1, PLATE, active=fr.active, edge=edit(fr.edge))
    for w in words:
        assert w in str(err.value), (w, str(err.value))


@pytest.mark.parametrize(
    "args,words",
    [
        (((15, 15), 0.1, (0.7, 0.7), 0.9), ["outer ring"]),
        (((15, 15), 0.1, (0.7, 0.7), -1.0), ["radii"]),
        (((15, 15), 0.1, (30.0, 0.7), 0.01), ["no grid node"]),
    ],
)
def test_bad_region_for_the_fractions(args, words):
    with pytest.raises(SolverError) as err:
        solver.edge_fractions_circle(*args)
    for w in words:
        assert w in str(err.value), (w, str(err.value))
