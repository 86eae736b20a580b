"""The time schemes' constants and the generalized-alpha step, for ``Stepper``.

With M = rho I, C = eta I and the stiffness K (ghosts folded in, slope load g):

Backward Euler: ``(rho/dt^2 + eta/dt + K) q1 = f + g + (rho/dt^2)(q0 + dt v0) + (eta/dt) q0``,
``v1 = (q1 - q0)/dt``.

Newmark average acceleration (beta = 1/4, gamma = 1/2):
``(4 rho/dt^2 + 2 eta/dt + K) q1 = f + g + rho (4 q0/dt^2 + 4 v0/dt + a0) + eta (2 q0/dt + v0)``,
``v1 = 2 (q1 - q0)/dt - v0``, ``a1 = 2 (v1 - v0)/dt - a0``.

Generalized-alpha (J. Chung and G. M. Hulbert, J. Appl. Mech. 60 (1993) 371-375), the equation at the
alpha points, ``x_{n+1-alpha} = (1 - alpha) x_{n+1} + alpha x_n``::

    M a_{n+1-alpha_m} + C v_{n+1-alpha_f} + K q_{n+1-alpha_f} = f_{n+1-alpha_f} + g
    q_{n+1} = q_n + dt v_n + dt^2 ((1/2 - beta) a_n + beta a_{n+1})
    v_{n+1} = v_n + dt ((1 - gamma) a_n + gamma a_{n+1})

with the parameters of the high-frequency spectral radius rho_inf in [0, 1]:
``alpha_m = (2 rho_inf - 1)/(rho_inf + 1)``, ``alpha_f = rho_inf/(rho_inf + 1)``,
``gamma = 1/2 - alpha_m + alpha_f``, ``beta = (1 - alpha_m + alpha_f)^2 / 4``. Second order, unconditionally
stable, the per-step amplification tends to rho_inf as omega dt -> infinity; rho_inf = 1 is Newmark
average acceleration (alpha_m = alpha_f = 1/2), rho_inf = 0 annihilates the stiffest modes in one step.
The load at the alpha point is ``(1 - alpha_f) f_{n+1} + alpha_f f_n``, f_n the load of the previous step
(or the one given to ``set_state``): a load held over the steps is that load. Solved for the increment
``dq = q_{n+1} - q_n``::

    (1 - alpha_f) (K + s) dq = f_alpha + g - K q_n
                               - rho (alpha_m a_n - (1 - alpha_m) (v_n/(beta dt) + (1/(2 beta) - 1) a_n))
                               - eta ((1 - gamma/beta (1 - alpha_f)) v_n + (1 - alpha_f) dt (1 - gamma/(2 beta)) a_n)
    s = (1 - alpha_m) rho / ((1 - alpha_f) beta dt^2) + gamma eta / (beta dt)

then ``a_{n+1} = dq/(beta dt^2) - v_n/(beta dt) - (1/(2 beta) - 1) a_n`` and v_{n+1} as above. With
density = damping = 0 every step is the static solve ``K q = f + g`` (v the rate over the step, a = 0).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple


from ._errors import SolverError
from .coefficients import Coefficients

#: The schemes a Stepper takes.
SCHEMES = ("euler", "newmark", "generalized-alpha")

#: The high-frequency spectral radius of generalized-alpha when none is given. Measured in
#: benchmarks/study_galpha.py: at 6 substeps a frame (24 fps) it keeps 0.987 of the issue's release test
#: amplitude with a worst frame error of 3.7 %, loses 5e-5 of a mode's amplitude per period at
#: omega dt = 0.1, and takes the stiffest grid mode of a 33 x 33 plate down to 0.14 of itself per frame.
DEFAULT_RHO_INF = 0.6


class AlphaParameters(NamedTuple):
    """Chung and Hulbert's generalized-alpha parameters of one rho_inf."""

    rho_inf: float
    alpha_m: float
    alpha_f: float
    gamma: float
    beta: float


def alpha_parameters(rho_inf: float) -> AlphaParameters:
    """The parameters (alpha_m, alpha_f, gamma, beta) of the high-frequency spectral radius rho_inf."""
    r = float(rho_inf)
    alpha_m = (2.0 * r - 1.0) / (r + 1.0)
    alpha_f = r / (r + 1.0)
    gamma = 0.5 - alpha_m + alpha_f
    beta = 0.25 * (1.0 - alpha_m + alpha_f) ** 2
    return AlphaParameters(r, alpha_m, alpha_f, gamma, beta)


def checked_rho_inf(scheme: str, rho_inf: Any) -> float | None:
    """rho_inf for the scheme: a number in [0, 1] for generalized-alpha (None: DEFAULT_RHO_INF); None
    for euler and newmark, which refuse a value (newmark is generalized-alpha with rho_inf = 1)."""
    if scheme != "generalized-alpha":
        if rho_inf is not None:
            raise SolverError(
                f"rho_inf={rho_inf!r}: only scheme='generalized-alpha' takes a rho_inf, got scheme={scheme!r} "
                "(newmark is generalized-alpha with rho_inf=1)"
            )
        return None
    if rho_inf is None:
        return DEFAULT_RHO_INF
    if isinstance(rho_inf, bool):
        raise SolverError(f"rho_inf={rho_inf!r}: must be a real number in [0, 1]")
    try:
        r = float(rho_inf)
    except (TypeError, ValueError):
        raise SolverError(f"rho_inf={rho_inf!r}: must be a real number in [0, 1]") from None
    if not (math.isfinite(r) and 0.0 <= r <= 1.0):
        raise SolverError(f"rho_inf={rho_inf!r}: must be in [0, 1] (the high-frequency spectral radius)")
    return r


def mass_and_damping_shift(
    coefficients: Coefficients, dt: float, scheme: str, rho_inf: float | None = None
) -> float:
    """The diagonal that the scheme adds to K: rho/dt^2 + eta/dt (euler), 4 rho/dt^2 + 2 eta/dt
    (newmark), (1 - alpha_m) rho/((1 - alpha_f) beta dt^2) + gamma eta/(beta dt) (generalized-alpha)."""
    rho, eta = coefficients.density, coefficients.damping
    if scheme == "euler":
        return rho / dt**2 + eta / dt
    if scheme == "newmark":
        return 4.0 * rho / dt**2 + 2.0 * eta / dt
    p = alpha_parameters(DEFAULT_RHO_INF if rho_inf is None else rho_inf)
    return (1.0 - p.alpha_m) * rho / ((1.0 - p.alpha_f) * p.beta * dt**2) + p.gamma * eta / (p.beta * dt)


class AlphaStep(NamedTuple):
    """The scalars of one generalized-alpha step at given coefficients and dt.

    The increment solves ``(K + s) dq = inv_s (f_alpha + g - K q_n + cv v_n + ca a_n)``; then
    ``a_{n+1} = c0 dq - c1 v_n - c2 a_n``, ``v_{n+1} = v_n + va a_n + vg a_{n+1}``, ``q_{n+1} = q_n + dq``.
    """

    inv_s: float
    cv: float
    ca: float
    c0: float
    c1: float
    c2: float
    va: float
    vg: float


def alpha_step(p: AlphaParameters, coefficients: Coefficients, dt: float) -> AlphaStep:
    """The step's scalars (``AlphaStep``) from the parameters, rho, eta and dt."""
    rho, eta = coefficients.density, coefficients.damping
    s = 1.0 - p.alpha_f
    c0, c1, c2 = 1.0 / (p.beta * dt**2), 1.0 / (p.beta * dt), 0.5 / p.beta - 1.0
    cv = rho * (1.0 - p.alpha_m) * c1 - eta * (1.0 - p.gamma / p.beta * s)
    ca = -rho * (p.alpha_m - (1.0 - p.alpha_m) * c2) - eta * s * dt * (1.0 - 0.5 * p.gamma / p.beta)
    return AlphaStep(1.0 / s, cv, ca, c0, c1, c2, dt * (1.0 - p.gamma), dt * p.gamma)
