"""Stage 5, solve: the plate equation on a proxy grid (package ``solver``), the static path that
`proxygrid.deform` and `proxygrid.Scene.static` share, and the steppers a scene keeps per grid."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from solver import Coefficients, Stepper, static_solve

from ..budget import memory_errors
from .grid import ProxyGrid


def stiffness_only(coefficients: Coefficients) -> Coefficients:
    """The same stiffness with no density and no damping (the static problem K q = f)."""
    c = coefficients
    return Coefficients(c.b, c.c, c.d, density=0.0, damping=0.0)


def solve_static(proxy: ProxyGrid, load: np.ndarray, coefficients: Coefficients, slopes: Sequence[float]) -> np.ndarray:
    """Stage 5 (static): the (M, N, 3) equilibrium K q = f on the grid, clamped at its true edge."""
    with memory_errors(_what(proxy)):
        return _static(proxy, load, coefficients, slopes)


def _what(proxy: ProxyGrid) -> str:
    return f"solving on a {proxy.shape[0]} x {proxy.shape[1]} proxy grid"


def _static(proxy: ProxyGrid, load: np.ndarray, coefficients: Coefficients, slopes: Sequence[float]) -> np.ndarray:
    return static_solve(
        load,
        proxy.h,
        stiffness_only(coefficients),
        slopes=slopes,
        normal=proxy.normal,
        active=proxy.active,
        edge=proxy.edge_for(slopes),
        metric=proxy.metric,
    )


def needs_solve(load: np.ndarray, slopes: Sequence[float]) -> bool:
    """Whether a grid's static solution is not zero: it has a load or a slope."""
    return bool(load.any()) or any(slopes)


def make_stepper(
    proxy: ProxyGrid, coefficients: Coefficients, slopes: Sequence[float], dt: float, scheme: str,
    rho_inf: float | None = None,
) -> Stepper:
    """Stage 5 (in time): a stepper on a proxy grid, 3 components, clamped at the grid's true edge;
    factorized once per (coefficients, dt), its scheme and rho_inf fixed (generalized-alpha only)."""
    with memory_errors(_what(proxy)):
        return _stepper(proxy, coefficients, slopes, dt, scheme, rho_inf)


def _stepper(proxy: ProxyGrid, coefficients: Coefficients, slopes: Sequence[float], dt: float, scheme: str,
             rho_inf: float | None) -> Stepper:
    return Stepper(
        proxy.shape + (3,),
        proxy.h,
        coefficients,
        dt,
        scheme=scheme,
        slopes=slopes,
        normal=proxy.normal,
        active=proxy.active,
        edge=proxy.edge_for(slopes),
        metric=proxy.metric,
        rho_inf=rho_inf,
    )
