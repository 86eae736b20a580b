"""The grid's system as a band after RCM (`solver.banded`): the same solution as SuperLU to round-off,
for the symmetric rectangle, the nonsymmetric true-edge disc and a metric grid; SuperLU kept where
the band would be wide."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver import Coefficients, edge_fractions_ellipse
from solver.banded import BandedFactor, factorize
from solver.operators import assemble

RNG = np.random.default_rng(16)


def _system(active=None, edge=None, shape=(33, 33), shift=2.0):
    if active is None:
        active = np.zeros(shape, dtype=bool)
        active[1:-1, 1:-1] = True
    op = assemble(shape, 0.05, Coefficients(1.0, 2.0, 1.0), active, edge=edge)
    return (op.K + shift * sp.identity(op.K.shape[0])).tocsr()


def _agrees(a, factor):
    rhs = RNG.standard_normal((a.shape[0], 3))
    x = factor.solve(rhs)
    ref = spla.splu(a.tocsc()).solve(rhs)
    assert np.abs(x - ref).max() <= 1e-10 * np.abs(ref).max()
    assert np.abs(factor.solve(rhs[:, 0]) - ref[:, 0]).max() <= 1e-10 * np.abs(ref).max()


def test_rectangle_is_a_banded_cholesky_with_superlus_solution():
    a = _system()
    f = factorize(a)
    assert isinstance(f, BandedFactor) and f.symmetric
    assert f.bandwidth <= 4 * 33 + 1  # two grid rows either side of the diagonal
    _agrees(a, f)


def test_true_edge_disc_is_a_banded_lu_with_superlus_solution():
    e = edge_fractions_ellipse((33, 33), 1.0, (16.0, 16.0), (13.3, 11.7))
    a = _system(e.active, e.edge)
    assert abs(a - a.T).max() > 0  # the curved edge makes K nonsymmetric
    f = factorize(a)
    assert isinstance(f, BandedFactor) and not f.symmetric
    _agrees(a, f)


def test_indefinite_symmetric_system_falls_back_to_lu():
    a = _system(shift=-2.0e4)  # symmetric, not positive definite
    f = factorize(a)
    assert isinstance(f, BandedFactor) and not f.symmetric
    _agrees(a, f)


def test_a_wide_band_keeps_superlu():
    n = 400
    a = sp.random(n, n, density=0.01, random_state=3, format="csr")
    a = (a + a.T + 10.0 * sp.identity(n)).tocsr()  # scattered: RCM cannot make it narrow
    f = factorize(a)
    assert not isinstance(f, BandedFactor)
    _agrees(a, f)


def test_static_refined_reaches_the_static_solve_with_the_steppers_own_factor():
    from solver import Stepper, static_solve

    shape, h = (33, 33), 0.002  # a small, stiff region: lambda_min >> rho / dt^2
    load = np.zeros(shape + (3,))
    load[12:20, 12:20, 2] = -1.0
    c = Coefficients(1.0, 2.0, 1.0, density=1.0, damping=20.0)
    st = Stepper(shape + (3,), h, c, 1 / 240)
    st.step(load, 10)
    made = st.factorizations
    qs = st.static_refined(load, tol=1e-9)
    ref = static_solve(load, h, Coefficients(1.0, 2.0, 1.0))
    assert st.static_refined(load, tol=1e-9, max_iter=1) is None  # one round cannot tell
    assert qs is not None and st.factorizations == made
    assert np.abs(qs - ref).max() <= 1e-8 * np.abs(ref).max()
    # where mass dominates the stiffness the refinement is too slow: refused, not wrong
    heavy = Stepper(shape + (3,), 1.0 / 32, Coefficients(1.0, 2.0, 1.0, density=1.0), 1 / 240)
    assert heavy.static_refined(load, tol=1e-9, max_iter=4) is None


def test_a_singular_system_is_a_solver_error_on_both_paths(monkeypatch):
    """A singular system says so as a SolverError (one line), on the band and on SuperLU alike."""
    import scipy.sparse as sp

    from solver import banded
    from solver._errors import SolverError

    a = sp.csr_matrix(np.diag([1.0, 0.0, 2.0]))
    with pytest.raises(SolverError, match="the system is singular"):
        banded.factorize(a)
    monkeypatch.setattr(banded, "SMALL", 0)
    monkeypatch.setattr(banded, "BAND_FRACTION", -1.0)  # every band counts as wide: SuperLU
    with pytest.raises(SolverError, match=r"the system is singular \(SuperLU"):
        banded.factorize(a)
