"""Time stepping and the static solve on one grid: factor once, step many times."""

from __future__ import annotations

import itertools
from collections import OrderedDict
from typing import Any, Iterable, Iterator, Literal

import numpy as np
import scipy.sparse as sp

from . import _validate as check
from . import footprint
from ._errors import SolverError
from .banded import factorize as banded_factorize
from .coefficients import Coefficients
from .curved_edge import edge_with_slopes
from .metric import Metric, check_metric
from .operators import Operator, assemble, slope_load
from .schemes import (
    DEFAULT_RHO_INF,
    SCHEMES,
    alpha_parameters,
    alpha_step,
    checked_rho_inf,
    mass_and_damping_shift,
)

Scheme = Literal["euler", "newmark", "generalized-alpha"]
Backend = Literal["sparse", "dense"]
BACKENDS = ("sparse", "dense")
__all__ = ["BACKENDS", "DEFAULT_RHO_INF", "SCHEMES", "Stepper", "static_solve"]

#: How many factorizations (per coefficients and dt) a Stepper keeps for reuse.
FACTOR_CACHE_SIZE = 8


#: The diagonal each scheme adds to K (``solver.schemes.mass_and_damping_shift``), by its old name.
_mass_and_damping_shift = mass_and_damping_shift


def _factorize(a: sp.csr_matrix):
    """The system matrix factorized (SPD, or nonsymmetric with a curved edge): as a band after RCM
    (banded Cholesky, or LU with partial pivoting), or SuperLU where the band is wide
    (`solver.banded`, issue 16: the faster, measured); refused first if it would not fit in memory
    (the banded LU's bound, the largest of the three)."""
    footprint.check_factorization(a, "banded-lu")
    return banded_factorize(a)


class Stepper:
    """March ``b q_uuuu + c q_uuvv + d q_vvvv + rho q_tt + eta q_t = f`` in time on one grid.

    Parameters
    ----------
    shape : (M, N) or (M, N, k)
        Grid nodes along u and v, and optionally the number of components k of q (default: the
        length of ``normal``, else 3).
    h : float
        Grid spacing (a length).
    coefficients : Coefficients
    dt : float
        Time step.
    scheme : {"euler", "newmark", "generalized-alpha"}
        Backward Euler exactly as DESIGN.md writes it, Newmark average acceleration (second
        order, energy conserving without damping), or generalized-alpha (second order, damps the
        stiffest modes by ``rho_inf`` per step and keeps the slow ones).
    slopes : (su0, su1, sv0, sv1)
        Boundary slopes along ``normal`` at the clamped edges toward -u, +u, -v, +v.
    normal : (k,) float, optional
        Direction of the slopes; needed when a slope is nonzero.
    active : (M, N) bool, optional
        The unknown nodes (None: every inner node).
    backend : {"sparse", "dense"}
        "sparse" factorizes once per (coefficients, dt) and reuses the factorization for every step
        and all k components at once; "dense" rebuilds and solves the dense system at every step (the
        thesis's way, kept for comparison).
    edge : (M, N, 8) or (M, N, 16) float, optional
        Where a curved clamped edge really is: theta along each stencil ray of every active node whose
        neighbour on that ray is fixed (``solver.curved_edge``; ``edge_fractions_ellipse`` makes it).
        None is the plain rule. Not combined with nonzero slopes. K is then not symmetric; the energy
        is that of its symmetric part.
    metric : Metric, optional
        The surface's metric on the grid (``solver.metric``): K is the surface operator (for the plate,
        D times the surface bilaplacian). The load, density and damping are per unit surface area, so
        mass and damping stay the identity shift. Fixed for the life of the stepper. None: flat.
        ``energy`` stays the unweighted grid sum (the conserved one would weigh each node by sqrt g).
    rho_inf : float in [0, 1], optional
        generalized-alpha only: the spectral radius of a step as omega dt -> infinity (1 is Newmark
        average acceleration, 0 removes the stiffest modes in a step); None is ``DEFAULT_RHO_INF``.
        euler and newmark refuse a value.

    Notes
    -----
    Backward Euler: ``(rho/dt^2 + eta/dt + K) q1 = f + g + (rho/dt^2)(q0 + dt v0) + (eta/dt) q0``,
    ``v1 = (q1 - q0)/dt``. Newmark (beta = 1/4, gamma = 1/2):
    ``(4 rho/dt^2 + 2 eta/dt + K) q1 = f + g + rho (4 q0/dt^2 + 4 v0/dt + a0) + eta (2 q0/dt + v0)``,
    ``v1 = 2 (q1 - q0)/dt - v0``, ``a1 = 2 (v1 - v0)/dt - a0``. g holds the slope terms of the ghosts.
    Generalized-alpha: ``rho a_{n+1-alpha_m} + eta v_{n+1-alpha_f} + K q_{n+1-alpha_f} =
    (1 - alpha_f) f_{n+1} + alpha_f f_n + g`` with Newmark's updates of q and v (``solver.schemes``);
    f_n is the load of the step before (or of ``set_state``), so a load held over a call is exactly
    that load from its second step on. A load that jumps between calls is ramped over the first step
    (the trapezoid of newmark, which it equals at rho_inf = 1); to make the jump happen at the start of
    the call instead (a load read at a frame and held over its substeps), call ``jump_load(load)``
    first. ``march(loads)`` takes a load per step instead (a load sampled at each step's own time), which
    every scheme treats the same way, step after step. The carried state is q, v, a (``acceleration``)
    and f_n (``last_load``).
    With density = damping = 0 every step is the static solve ``K q = f + g``.
    """

    def __init__(
        self,
        shape: Any,
        h: float,
        coefficients: Coefficients,
        dt: float,
        scheme: Scheme = "euler",
        slopes: Any = (0, 0, 0, 0),
        normal: Any = None,
        active: Any = None,
        backend: Backend = "sparse",
        *,
        edge: Any = None,
        metric: Metric | None = None,
        rho_inf: float | None = None,
    ) -> None:
        self.shape = check.grid_shape(shape)
        self.h = check.positive("h", h)
        if not isinstance(coefficients, Coefficients):
            raise SolverError(f"coefficients: expected solver.Coefficients, got {type(coefficients)}")
        self.dt = check.positive("dt", dt)
        if scheme not in SCHEMES:
            raise SolverError(f"scheme={scheme!r}: expected one of {SCHEMES}")
        if backend not in BACKENDS:
            raise SolverError(f"backend={backend!r}: expected one of {BACKENDS}")
        #: generalized-alpha's high-frequency spectral radius (None for euler and newmark).
        self.rho_inf: float | None = checked_rho_inf(scheme, rho_inf)
        self._alpha = None if self.rho_inf is None else alpha_parameters(self.rho_inf)
        shape_t = tuple(shape)
        if len(shape_t) == 3:
            self.k = int(shape_t[2])
        elif normal is not None:
            self.k = int(np.asarray(normal).size)
        else:
            self.k = 3
        self.slopes, self.normal = check.slopes_and_normal(slopes, normal, self.k)
        self.mask = check.active_mask(active, self.shape)
        self.edge = edge_with_slopes(edge, self.mask, self.slopes)
        self.metric = check_metric(metric, self.shape)
        self.scheme: str = scheme
        self.backend: str = backend
        self.coefficients = coefficients
        self.factorizations = 0
        self.solves = 0
        self._factors: OrderedDict[tuple, Any] = OrderedDict()
        self.operator: Operator = assemble(
            self.shape, self.h, coefficients, self.mask, edge=self.edge, metric=self.metric
        )
        self._g = slope_load(self.operator, self.h, coefficients, self.slopes, self.normal, self.k)
        if backend == "sparse":
            self._factor()
        self.reset()

    # ------------------------------------------------------------------ state
    @property
    def unknowns(self) -> int:
        """Number of active nodes."""
        return int(self.operator.index.size)

    def reset(self) -> None:
        """Back to rest: q = v = a = 0 under no load, time 0. Factorizations are kept."""
        n = self.unknowns
        self._q = np.zeros((n, self.k))
        self._v = np.zeros((n, self.k))
        self._a = np.zeros((n, self.k))
        self._f_last = np.zeros((n, self.k))
        self._time_base = 0.0
        self._steps_at_base = 0
        self.steps_taken = 0

    @property
    def time(self) -> float:
        """Simulated time since the last reset (exact multiples of dt, no drift from summing)."""
        return self._time_base + (self.steps_taken - self._steps_at_base) * self.dt

    def _to_grid(self, x: np.ndarray) -> np.ndarray:
        m, n = self.shape
        out = np.zeros((m * n, self.k))
        out[self.operator.index] = x
        return out.reshape(m, n, self.k)

    def _from_grid(self, field: np.ndarray) -> np.ndarray:
        m, n = self.shape
        return field.reshape(m * n, self.k)[self.operator.index]

    @property
    def displacement(self) -> np.ndarray:
        """(M, N, k) displacement q, zero on fixed nodes (a copy)."""
        return self._to_grid(self._q)

    @property
    def velocity(self) -> np.ndarray:
        """(M, N, k) velocity q_t, zero on fixed nodes (a copy)."""
        return self._to_grid(self._v)

    @property
    def acceleration(self) -> np.ndarray:
        """(M, N, k) acceleration a that newmark and generalized-alpha carry (a copy; euler keeps the
        one ``set_state`` made and does not use it)."""
        return self._to_grid(self._a)

    @property
    def last_load(self) -> np.ndarray:
        """(M, N, k) load of the last step, or the one given to ``set_state`` (a copy): generalized-alpha's
        f_n, from which the next step's load at the alpha point is interpolated."""
        return self._to_grid(self._f_last)

    @property
    def at_rest(self) -> bool:
        """True when q and v are exactly zero."""
        return not (self._q.any() or self._v.any())

    def set_state(
        self, displacement: Any, velocity: Any = None, load: Any = None, *, acceleration: Any = None
    ) -> None:
        """Start from a given state under a given load (values on fixed nodes are ignored).

        Parameters
        ----------
        displacement, velocity : (M, N, k) or (M, N) float
            q and v (velocity None: zero).
        load : (M, N, k) or (M, N) float, optional
            The load the state is under (None: zero); generalized-alpha's f_n.
        acceleration : (M, N, k) or (M, N) float, optional
            The acceleration to carry (newmark, generalized-alpha), e.g. another stepper's
            ``acceleration`` on the same grid; None makes it consistent with the equation under
            ``load``: ``rho a = f + g - eta v - K q`` (zero if rho = 0).
        """
        q = self._from_grid(check.field("displacement", displacement, self.shape, self.k))
        if velocity is None:
            v = np.zeros_like(q)
        else:
            v = self._from_grid(check.field("velocity", velocity, self.shape, self.k))
        f = self._load_vector(load)
        a = None if acceleration is None else self._from_grid(
            check.field("acceleration", acceleration, self.shape, self.k)
        )
        self._q, self._v, self._f_last = q, v, f
        self._a = self._consistent_acceleration(f) if a is None else a

    def jump_load(self, load: Any = None) -> None:
        """Let the load step to ``load`` now, so that the next ``step(load)`` holds it from its first
        step (a load read at a frame and held over its substeps).

        The acceleration takes the jump of the load, ``a += (f - f_n)/rho`` (nothing if rho = 0), and
        f_n becomes ``load``; q, v and the rest of the scheme's state are kept. For newmark this is
        ``set_state(displacement, velocity, load)`` up to round-off; generalized-alpha keeps the
        damping it has done to its stiff modes, which a consistent restart would partly undo.
        """
        f = self._load_vector(load)
        rho = self.coefficients.density
        if rho > 0:
            self._a = self._a + (f - self._f_last) / rho
        self._f_last = f

    def _consistent_acceleration(self, f: np.ndarray) -> np.ndarray:
        rho = self.coefficients.density
        if rho == 0:
            return np.zeros_like(self._q)
        residual = f + self._g - self.coefficients.damping * self._v - self.operator.K @ self._q
        return residual / rho

    def energy(self, load: Any = None) -> float:
        """Total energy h^2 (rho |v|^2 / 2 + q.K q / 2 - q.(f + g)) of the current state."""
        f = self._load_vector(load)
        kinetic = 0.5 * self.coefficients.density * float(np.sum(self._v * self._v))
        potential = 0.5 * float(np.sum(self._q * (self.operator.K @ self._q)))
        work = float(np.sum(self._q * (f + self._g)))
        return self.h**2 * (kinetic + potential - work)

    # ------------------------------------------------------------ the system
    def _system(self, coefficients: Coefficients) -> sp.csr_matrix:
        shift = mass_and_damping_shift(coefficients, self.dt, self.scheme, self.rho_inf)
        k = self.operator.K
        if shift == 0:
            return k
        return (k + shift * sp.identity(k.shape[0], format="csr")).tocsr()

    def _factor(self):
        key = (self.coefficients, self.dt, self.scheme, self.rho_inf)
        factor = self._factors.get(key)
        if factor is None:
            factor = _factorize(self._system(self.coefficients))
            self.factorizations += 1
            self._factors[key] = factor
            while len(self._factors) > FACTOR_CACHE_SIZE:
                self._factors.popitem(last=False)
        else:
            self._factors.move_to_end(key)
        return factor

    def _factorize_again(self):
        """Factorize the current system afresh (for benchmarks); the cache is not touched."""
        return _factorize(self._system(self.coefficients))

    def update(self, coefficients: Coefficients | None = None, dt: float | None = None) -> None:
        """Change the coefficients or dt, keeping the state; refactorizes only on a new pair."""
        new_c = self.coefficients if coefficients is None else coefficients
        if not isinstance(new_c, Coefficients):
            raise SolverError(f"coefficients: expected solver.Coefficients, got {type(new_c)}")
        new_dt = self.dt if dt is None else check.positive("dt", dt)
        if new_c == self.coefficients and new_dt == self.dt:
            return
        old_rho = self.coefficients.density
        stiffness_changed = (new_c.b, new_c.c, new_c.d) != (
            self.coefficients.b,
            self.coefficients.c,
            self.coefficients.d,
        )
        self._time_base, self._steps_at_base = self.time, self.steps_taken
        self.coefficients, self.dt = new_c, new_dt
        if stiffness_changed:
            self.operator = assemble(self.shape, self.h, new_c, self.mask, edge=self.edge, metric=self.metric)
            self._g = slope_load(self.operator, self.h, new_c, self.slopes, self.normal, self.k)
        if old_rho == 0 and new_c.density > 0:
            under = self._f_last if self._alpha is not None else np.zeros_like(self._q)
            self._a = self._consistent_acceleration(under)
        if self.backend == "sparse":
            self._factor()

    def _load_vector(self, load: Any) -> np.ndarray:
        if load is None:
            return np.zeros((self.unknowns, self.k))
        return self._from_grid(check.field("load", load, self.shape, self.k))

    # ----------------------------------------------------------------- steps
    def step(self, load: Any = None, steps: int = 1) -> np.ndarray:
        """Advance ``steps`` time steps under a load held over them; return the displacement.

        Parameters
        ----------
        load : (M, N, k) or (M, N) float, optional
            Pressure at every node (fixed nodes ignored); None is no load.
        steps : int
            Number of steps of dt.

        Returns
        -------
        (M, N, k) float
            The displacement after the last step.
        """
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise SolverError(f"steps={steps!r}: expected an integer >= 0")
        self._march(itertools.repeat(self._load_vector(load), int(steps)))
        return self.displacement

    def march(self, loads: Iterable[Any]) -> np.ndarray:
        """Advance one step per entry of ``loads``, step j ending under ``loads[j]``; return the displacement.

        The load of a step is read at the step's own end time (a load that changes over the steps: a
        keyframed or moving force sampled at each substep); each scheme treats it as it treats a held
        load that changes between calls of ``step``: backward Euler takes the new load, newmark the
        trapezoid of the step's two loads (through the acceleration it carries), generalized-alpha the
        load at its alpha point between them. Equal consecutive loads are exactly ``step(load, n)``.

        Parameters
        ----------
        loads : iterable of (M, N, k) or (M, N) float (or None: no load)
            The load at the end of each step, in order; read one at a time.

        Returns
        -------
        (M, N, k) float
            The displacement after the last step.
        """
        self._march(self._load_vector(load) for load in loads)
        return self.displacement

    def _march(self, vectors: Iterator[np.ndarray]) -> None:
        """One step per load vector (no g) of ``vectors``; a vector repeated (the same object) is a held load."""
        if self._alpha is not None:
            self._march_alpha(vectors)
            return
        c, dt = self.coefficients, self.dt
        rho, eta = c.density, c.damping
        factor = self._factor() if self.backend == "sparse" else None
        f_load, f = None, None
        for vector in vectors:
            if vector is not f_load:
                f_load, f = vector, vector + self._g
            q0, v0 = self._q, self._v
            if self.scheme == "euler":
                rhs = f + (rho / dt**2) * (q0 + dt * v0) + (eta / dt) * q0
            else:
                rhs = (
                    f
                    + rho * (4.0 / dt**2 * q0 + 4.0 / dt * v0 + self._a)
                    + eta * (2.0 / dt * q0 + v0)
                )
            if factor is not None:
                q1 = factor.solve(rhs)
            else:
                q1 = self._dense_solve(rhs)
            self.solves += 1
            if self.scheme == "euler":
                v1 = (q1 - q0) / dt
            else:
                v1 = 2.0 * (q1 - q0) / dt - v0
                self._a = 2.0 * (v1 - v0) / dt - self._a if rho > 0 else self._a
            self._q, self._v = q1, v1
            self._f_last = f_load
            self.steps_taken += 1

    def _march_alpha(self, vectors: Iterator[np.ndarray]) -> None:
        """Generalized-alpha steps, one per load vector (no g), from f_n = the last load."""
        p, c = self._alpha, self.coefficients
        k = alpha_step(p, c, self.dt)
        solve = self._factor().solve if self.backend == "sparse" else self._dense_solve
        f_load, f_held = None, None
        for load in vectors:
            if load is not f_load:
                f_load, f_held = load, load + self._g
            q, v, a = self._q, self._v, self._a
            if c.is_static:
                q1 = solve(f_held)
                v1, a1 = (q1 - q) / self.dt, np.zeros_like(q1)
            else:
                f_alpha = f_held
                if self._f_last is not load and np.any(self._f_last != load):
                    f_alpha = (1.0 - p.alpha_f) * load + p.alpha_f * self._f_last + self._g
                dq = solve(f_alpha - self.operator.K @ q + k.cv * v + k.ca * a) * k.inv_s
                a1 = k.c0 * dq - k.c1 * v - k.c2 * a
                v1 = v + k.va * a + k.vg * a1
                q1 = q + dq
            self.solves += 1
            self._q, self._v, self._a = q1, v1, a1
            self._f_last = load
            self.steps_taken += 1

    def static_refined(self, load: Any = None, tol: float = 1e-9, max_iter: int = 8) -> np.ndarray | None:
        """The static solution ``K q = f + g`` reached from the current q by iterative refinement with
        this stepper's own factorization of ``S = K + s I`` (no second factorization), or None.

        Each round ``x += S^-1 (f + g - K x)`` contracts the error by about s / (lambda_min + s):
        fast on a stiff grid, slow where mass and damping dominate. The result is returned once the
        remaining error, estimated from two successive corrections, is below ``tol`` times |x|;
        None when that does not happen within ``max_iter`` rounds (or on the dense backend), and
        the caller solves the static problem itself. ``solves`` counts the rounds.
        """
        if self.backend != "sparse":
            return None
        f = self._load_vector(load) + self._g
        factor = self._factor()
        x = self._q.copy()
        last = np.inf
        for _ in range(int(max_iter)):
            dx = factor.solve(f - self.operator.K @ x)
            self.solves += 1
            x = x + dx
            step = float(np.abs(dx).max())
            scale = float(np.abs(x).max())
            rate = step / last if 0 < last < np.inf else 1.0  # from the second round on
            last = step
            if step == 0.0 or (rate < 0.5 and step * rate / (1.0 - rate) <= tol * scale):
                return self._to_grid(x)
        return None

    def _dense_solve(self, rhs: np.ndarray) -> np.ndarray:
        """The thesis's way: assemble the system afresh and solve it densely."""
        op = assemble(self.shape, self.h, self.coefficients, self.mask, edge=self.edge, metric=self.metric)
        n = op.K.shape[0]
        footprint.check_fits(8 * n * n, f"the dense backend's system of {n} unknowns")
        a = op.K.toarray()
        a[np.diag_indices_from(a)] += mass_and_damping_shift(self.coefficients, self.dt, self.scheme, self.rho_inf)
        return np.linalg.solve(a, rhs)


def static_solve(
    load: Any,
    h: float,
    coefficients: Coefficients,
    slopes: Any = (0, 0, 0, 0),
    normal: Any = None,
    active: Any = None,
    *,
    edge: Any = None,
    metric: Metric | None = None,
) -> np.ndarray:
    """The equilibrium ``K q = f`` (t -> infinity) on a regular grid.

    Parameters
    ----------
    load : (M, N) or (M, N, k) float
        Pressure at every node; entries on fixed nodes are ignored.
    h : float
        Grid spacing.
    coefficients : Coefficients
        Only b, c, d matter here.
    slopes : (su0, su1, sv0, sv1)
        Boundary slopes along ``normal`` (DESIGN.md's ghost rule).
    normal : (k,) float, optional
        Needed when a slope is nonzero.
    active : (M, N) bool, optional
        Unknown nodes (None: every inner node).
    edge : (M, N, 8) or (M, N, 16) float, optional
        Where a curved clamped edge really is (see ``Stepper``); None is the plain rule.
    metric : Metric, optional
        The surface's metric on the grid (see ``Stepper``); None is the flat grid.

    Returns
    -------
    ndarray
        The displacement, the same shape as ``load``, zero on fixed nodes.

    Raises
    ------
    SolverError
        For any bad argument, before any work.
    """
    arr = np.asarray(load) if not isinstance(load, np.ndarray) else load
    if arr.ndim not in (2, 3):
        raise SolverError(f"load: expected shape (M, N) or (M, N, k), got {np.shape(load)}")
    shape = check.grid_shape(arr.shape)
    k = 1 if arr.ndim == 2 else arr.shape[2]
    field = check.field("load", arr, shape, k)
    h = check.positive("h", h)
    if not isinstance(coefficients, Coefficients):
        raise SolverError(f"coefficients: expected solver.Coefficients, got {type(coefficients)}")
    s, nv = check.slopes_and_normal(slopes, normal, k)
    mask = check.active_mask(active, shape)
    e = edge_with_slopes(edge, mask, s)
    g_metric = check_metric(metric, shape)
    op = assemble(shape, h, coefficients, mask, edge=e, metric=g_metric)
    g = slope_load(op, h, coefficients, s, nv, k)
    rhs = field.reshape(-1, k)[op.index] + g
    q = _factorize(op.K).solve(rhs)
    out = np.zeros((shape[0] * shape[1], k))
    out[op.index] = q
    out = out.reshape(shape[0], shape[1], k)
    return out[:, :, 0] if arr.ndim == 2 else out
