"""The dynamic fourth-order PDE on a regular (u,v) grid, by finite differences.

    b q_uuuu + c q_uuvv + d q_vvvv + rho q_tt + eta q_t = f(u, v, t)

Conventions: a grid field is (M, N) or (M, N, k) float64, i along u on axis 0, j along v on axis 1,
equal spacing h; unknowns are numbered in C order (i * N + j) over the active nodes.

Stencil: second-order central differences (13 points): the five-point fourth difference in u and in
v, and the nine-point product of second differences for the mixed term, each over h^4.

Boundary: fixed nodes hold q = 0 (the outer ring always, and every node outside the ``active`` mask).
A one-step reach onto a fixed node reads 0; a two-step reach across a fixed neighbour reads the
ghost ``q[p] - 2 h s n`` mirrored through it, with s = su0, su1, sv0, sv1 toward -u, +u, -v, +v and
n the normal: every edge of the active region is clamped, with the given slope across it.

Curved edge (optional, ``edge=``): an (M, N, 8) array of the fraction theta in (0, 1] of a step from
each boundary node to where the edge crosses each stencil ray (-u, +u, -v, +v, then the diagonals
-u-v, -u+v, +u-v, +u+v). Reads beyond the edge are then polynomial ghosts through q = 0 and zero slope
at the true edge (``solver.curved_edge``), second order where the staircase is first; K is then not
symmetric. theta = 1 everywhere is the rule above, bit for bit. ``edge_fractions_ellipse`` (and
``edge_fractions_circle``) make the mask and the fractions of an ellipse (a disc).

Schemes (``solver.schemes``), with M = rho I, C = eta I and the slope load g:

- backward Euler (the default): ``(rho/dt^2 + eta/dt + K) q1 = f + g + (rho/dt^2)(q0 + dt v0) + (eta/dt) q0``,
  ``v1 = (q1 - q0)/dt``; first order, damps every mode;
- Newmark average acceleration (beta = 1/4, gamma = 1/2), second order, keeps the energy;
- generalized-alpha (Chung and Hulbert 1993): ``M a_{n+1-alpha_m} + C v_{n+1-alpha_f} + K q_{n+1-alpha_f}
  = (1 - alpha_f) f_{n+1} + alpha_f f_n + g`` with Newmark's updates of q and v and the parameters of
  the high-frequency spectral radius rho_inf in [0, 1]: ``alpha_m = (2 rho_inf - 1)/(rho_inf + 1)``,
  ``alpha_f = rho_inf/(rho_inf + 1)``, ``gamma = 1/2 - alpha_m + alpha_f``,
  ``beta = (1 - alpha_m + alpha_f)^2/4``; second order, unconditionally stable, a step's amplification
  tends to rho_inf as omega dt -> infinity (rho_inf = 1 is Newmark);
- the static solve K q = f + g.

Only numpy and scipy are imported.
"""

from ._errors import SolverError
from .coefficients import Coefficients
from .curved_edge import RAYS, EdgeFractions, edge_fractions_circle, edge_fractions_ellipse
from .operators import Operator, assemble, full_grid_operator
from .schemes import DEFAULT_RHO_INF, SCHEMES
from .stepper import Stepper, static_solve

__all__ = [
    "Coefficients",
    "DEFAULT_RHO_INF",
    "EdgeFractions",
    "Operator",
    "RAYS",
    "SCHEMES",
    "SolverError",
    "Stepper",
    "assemble",
    "edge_fractions_circle",
    "edge_fractions_ellipse",
    "full_grid_operator",
    "static_solve",
]
