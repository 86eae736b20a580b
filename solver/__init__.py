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

Curved edge (optional, ``edge=``): an (M, N, 8) (or, with the knight rays, (M, N, 16)) array of the
fraction theta in (0, 1] of a step from each boundary node to where the edge crosses each stencil ray
(-u, +u, -v, +v, then the diagonals -u-v, -u+v, +u-v, +u+v). Reads beyond the edge are then polynomial
ghosts through q = 0 and zero slope at the true edge (``solver.curved_edge``), second order where the
staircase is first; K is then not symmetric. theta = 1 everywhere is the rule above, bit for bit.
``edge_fractions_ellipse`` (and ``edge_fractions_circle``) make the mask and the fractions of an ellipse
(a disc).

Surface metric (optional, ``metric=``): on a curved piece (u, v) is a flattening, and the grid carries
the surface's first fundamental form g (from the map's Jacobian). ``Metric`` holds
``inv_area = 1/sqrt g`` at the nodes, ``a_u = sqrt g g^11`` at the half-steps (i+1/2, j) and
``a_v = sqrt g g^22`` at (i, j+1/2) (and, for a map with shear, ``a_uv = sqrt g g^12`` at the
nodes), at every node of the grid (off the surface the caller
extrapolates); ``metric_from_nodes(g11, g22, det)`` averages node values to the half-steps. Then

    (A_u w)[i, j] = inv_area[i, j] (a_u[i+1/2, j] (w[i+1, j] - w[i, j]) - a_u[i-1/2, j] (w[i, j] - w[i-1, j])) / h^2,
    K = b A_u A_u + (c/2) (A_u A_v + A_v A_u) + d A_v A_v          (A_v likewise along v),

on the same 13 points: for b = d = D, c = 2 D it is D (Laplace-Beltrami)^2, for anisotropic b, c, d
the u and v directions are the grid's with lengths measured on the surface. With the cross term
``sqrt g g^12`` (``Metric.a_uv``, a map with shear) the u and v operators each take half of it and the
stencil grows to 5 x 5; its clamping at a curved edge is second order given an (M, N, 16) edge
(the knight rays ``KNIGHTS`` too: ``EDGE_RAYS``; ``edge_fractions_ellipse(..., knights=True)``), first
order with an 8-ray one. Ghosts, slopes
and the curved edge read with each row's own weights; the slopes stay per unit of grid length. The
load, density and damping are per unit surface area (mass and damping stay the identity shift); K is
not symmetric, ``diag(sqrt g) K`` is (plain rule). g = I (``Metric.identity``) gives the flat K bit
for bit.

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
from .footprint import SolverMemoryError
from .curved_edge import EDGE_RAYS, KNIGHTS, RAYS, EdgeFractions, edge_fractions_circle, edge_fractions_ellipse
from .metric import Metric, metric_from_nodes
from .operators import Operator, assemble, full_grid_operator
from .schemes import DEFAULT_RHO_INF, SCHEMES
from .stepper import Stepper, static_solve

__all__ = [
    "Coefficients",
    "DEFAULT_RHO_INF",
    "EDGE_RAYS",
    "EdgeFractions",
    "KNIGHTS",
    "Metric",
    "Operator",
    "RAYS",
    "SCHEMES",
    "SolverError",
    "SolverMemoryError",
    "Stepper",
    "assemble",
    "edge_fractions_circle",
    "edge_fractions_ellipse",
    "full_grid_operator",
    "metric_from_nodes",
    "static_solve",
]
