"""Reference solutions for the surface plate (issue 14): the clamped spherical cap, and the cylinder.

The spherical cap
-----------------
On the sphere of radius R, a cap of geodesic half-angle ``alpha`` around the pole, theta the geodesic
angle from the pole. The clamped, axisymmetric surface plate::

    D (Delta_LB)^2 w = q(theta),   q(theta) = q for theta < beta, 0 beyond,
    w(alpha) = w'(alpha) = 0,      w regular at the pole,
    Delta_LB f = 1 / (R^2 sin t) d/dt (sin t df/dt).

Sign: w is the displacement along the load. A load of magnitude q > 0 pushing inward gives an inward
dent of depth w(0) > 0 (with proxygrid's componentwise operator, the component of the displacement
along a fixed load direction solves exactly this scalar problem).

Derivation (R = 1, p = q / D; then w scales as q R^4 / D, since Delta_R = Delta_1 / R^2). Write
m = Delta w, so Delta m = p chi(theta < beta).

1. (sin t m')' = p chi sin t; regular at the pole (sin t m' -> 0): sin t m'(t) = P(t) with
   P(t) = p (1 - cos t) for t < beta and p (1 - cos beta) beyond. So m' = p tan(t/2) inside and
   p (1 - cos beta) / sin t outside, and, integrating, m = m_p + C1 with m_p(0) = 0::

       t <  beta:  m_p = -2 p ln cos(t/2)
       t >= beta:  m_p = A + B ln(tan(t/2) / tan(beta/2)),  A = -2 p ln cos(beta/2),  B = p (1 - cos beta)

   (the other homogeneous solution, ln tan(t/2), is singular at the pole).
2. (sin t w')' = m sin t, again regular: sin t w'(t) = S(t) = S_p(t) + C1 (1 - cos t) with
   S_p(t) = int_0^t m_p(s) sin s ds, in closed form (c = cos(t/2); the second line by parts, using
   d/dt ln tan(t/2) = 1 / sin t)::

       t <  beta:  S_p = p (4 c^2 ln c + 2 sin^2(t/2))
       t >= beta:  S_p = S_p(beta) + A (cos beta - cos t) + B (ln(sin t / sin beta) - cos t ln(tan(t/2) / tan(beta/2)))

3. The clamped rim: w'(alpha) = 0 gives S(alpha) = 0, so C1 = -S_p(alpha) / (1 - cos alpha);
   w(alpha) = 0 gives w(t) = -int_t^alpha S(s) / sin s ds. The integrand is analytic on [0, beta] and on
   [beta, alpha] (w has three continuous derivatives at beta, the fourth jumps with the load), so
   composite Gauss-Legendre on panels that never straddle beta integrates it to round-off.

Checks (tests/test_plate_reference.py): the flat limits (alpha -> 0: q a^4 / 64 D with a = R alpha for
beta = alpha, and Timoshenko's patch-loaded disc for beta < alpha), an independent two-domain Chebyshev
collocation of the ODE in x = cos theta (`cap_reference_chebyshev`), adaptive quadrature of the peak,
and the clamped conditions.

The cylinder
------------
`cylinder_reference` (issue 14's case, `CYLINDER_CASE`): the cylinder is developable, so unrolled its
Laplace-Beltrami operator is the flat Laplacian and the surface plate is a flat clamped plate on the
unrolled region; in u = 2 R sin(phi / 2), z that region is a disc (u^2 + z^2 is the squared chord to the
force's centre), solved by Ritz-Galerkin with a clamped polynomial basis to about 1e-6 (the series'
last change is its uncertainty; the flat disc, R -> infinity, is checked against Timoshenko).
`cylinder_libigl_sequence` corroborates it by another method: libigl's cotangent bilaplacian
(`igl_clamped_plate`: K = L' M^-1 L, the region's vertices free, two rings around them held at zero) on
structured cylinders (`cylinder_mesh`) refined by halving, first order, extrapolated.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

_GAUSS_NODES = 16


# ------------------------------------------------------------------ the spherical cap
def _one_minus_u_log(u):
    """(1 - u) ln(1 - u) + u, accurate for small u (its series sum_k>=2 u^k / (k (k - 1)))."""
    u = np.asarray(u, float)
    k = np.arange(2, 40)
    small = u < 0.1
    series = (np.minimum(u, 0.1)[..., None] ** k / (k * (k - 1))).sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        direct = (1 - u) * np.log1p(-u) + u
    return np.where(small, series, direct)


def _unit_parts(alpha: float, beta: float):
    """Closed-form pieces of the unit problem (R = 1, p = 1): m_p, S_p and C1.

    Written without cancellation so that small caps keep their relative accuracy: ln cos(t/2) as
    log1p(-sin^2(t/2)) / 2, cos b - cos t as a product of sines, and
    ln(sin t / sin b) - cos t ln T = (1 - cos t) ln T + 2 ln(cos(t/2) / cos(b/2)), T = tan(t/2) / tan(b/2).
    """
    sb2 = np.sin(beta / 2) ** 2
    tb = np.tan(beta / 2)
    A = -np.log1p(-sb2)  # -2 ln cos(beta/2)
    B = 2.0 * sb2  # 1 - cos(beta)

    def m_p(t):
        t = np.asarray(t, float)
        ti, to = np.minimum(t, beta), np.maximum(t, beta)
        inner = -np.log1p(-np.sin(ti / 2) ** 2)
        outer = A + B * np.log(np.tan(to / 2) / tb)
        return np.where(t < beta, inner, outer)

    def s_inner(t):  # 4 c^2 ln c + 2 sin^2(t/2), c = cos(t/2)
        return 2.0 * _one_minus_u_log(np.sin(t / 2) ** 2)

    s_beta = s_inner(beta)

    def S_p(t):
        t = np.asarray(t, float)
        ti, to = np.minimum(t, beta), np.maximum(t, beta)
        st2 = np.sin(to / 2) ** 2
        bracket = 2.0 * st2 * np.log(np.tan(to / 2) / tb) + np.log1p(-st2) - np.log1p(-sb2)
        outer = s_beta + A * 2.0 * np.sin((to + beta) / 2) * np.sin((to - beta) / 2) + B * bracket
        return np.where(t < beta, s_inner(ti), outer)

    C1 = -float(S_p(alpha)) / (2.0 * np.sin(alpha / 2) ** 2)
    return m_p, S_p, C1


@dataclass(frozen=True)
class CapReference:
    """The clamped surface plate on a spherical cap under a centred patch load (see the module docstring).

    Attributes
    ----------
    alpha, beta : float
        The cap's and the load's geodesic half-angles, radians (0 < beta <= alpha < pi).
    q, D, R : float
        Load per unit surface area (along the displacement), bending stiffness, sphere radius.
    peak : float
        w(0), the displacement at the pole, along the load.
    """

    alpha: float
    beta: float
    q: float = 1.0
    D: float = 1.0
    R: float = 1.0
    peak: float = field(init=False)

    def __post_init__(self) -> None:
        if not (0 < self.beta <= self.alpha < np.pi):
            raise ValueError(f"cap_reference: need 0 < beta <= alpha < pi, got alpha={self.alpha!r}, "
                             f"beta={self.beta!r}")
        if self.D <= 0 or self.R <= 0:
            raise ValueError(f"cap_reference: need D > 0 and R > 0, got D={self.D!r}, R={self.R!r}")
        m_p, S_p, C1 = _unit_parts(self.alpha, self.beta)
        object.__setattr__(self, "_m_p", m_p)
        object.__setattr__(self, "_S_p", S_p)
        object.__setattr__(self, "_C1", C1)
        object.__setattr__(self, "peak", float(self(0.0)))

    @property
    def scale(self) -> float:
        """q R^4 / D: the unit problem's solution times this is the solution."""
        return self.q * self.R**4 / self.D

    def _slope_unit(self, t):
        t = np.asarray(t, float)
        S = self._S_p(t) + self._C1 * 2.0 * np.sin(t / 2) ** 2
        with np.errstate(invalid="ignore", divide="ignore"):
            g = S / np.sin(t)
        return np.where(t == 0, 0.0, g)

    def slope(self, theta):
        """dw/dtheta at ``theta`` (radians; array or scalar), along the load."""
        return self.scale * self._slope_unit(theta)

    def moment(self, theta):
        """Delta_LB w at ``theta`` (the plate's moment per D, up to sign), along the load."""
        return self.scale / self.R**2 * (self._m_p(theta) + self._C1)

    def __call__(self, theta):
        """w(theta) for theta in [0, alpha] (array or scalar; 0 beyond alpha), along the load."""
        theta = np.asarray(theta, float)
        if np.any(theta < 0):
            raise ValueError("CapReference: theta must be >= 0")
        t = np.minimum(theta, self.alpha).ravel()
        # panels: every theta asked for, beta, and a uniform set fine enough that each panel's
        # integrand is resolved by the Gauss rule whatever theta is asked for
        n_panels = int(np.clip(np.ceil(16 * self.alpha / self.beta), 32, 4096))
        breaks = np.unique(np.concatenate([t, np.linspace(0.0, self.alpha, n_panels + 1), [self.beta]]))
        x, wts = np.polynomial.legendre.leggauss(_GAUSS_NODES)
        a, b = breaks[:-1], breaks[1:]
        mid, half = (a + b) / 2, (b - a) / 2
        s = mid[:, None] + half[:, None] * x[None, :]
        panel = (self._slope_unit(s) * wts[None, :]).sum(axis=1) * half
        # w(break_k) = -sum of the panels from break_k to alpha
        tail = np.concatenate([np.cumsum(panel[::-1])[::-1], [0.0]])
        w = -tail[np.searchsorted(breaks, t)]
        return (self.scale * w).reshape(theta.shape)


def cap_reference(alpha: float, beta: float, q: float = 1.0, D: float = 1.0, R: float = 1.0) -> CapReference:
    """The clamped surface plate on the spherical cap of half-angle ``alpha`` (radians), loaded by
    ``q`` per unit area within the half-angle ``beta``.

    Parameters
    ----------
    alpha, beta : float
        Geodesic half-angles of the cap and of the load, radians, 0 < beta <= alpha < pi.
    q, D, R : float
        Load per unit surface area, bending stiffness, sphere radius.

    Returns
    -------
    CapReference
        ``.peak`` is w(0); calling it with theta (radians, geodesic angle from the pole) gives w(theta)
        (vectorized); ``.slope`` and ``.moment`` give dw/dtheta and Delta_LB w. w is along the load.
    """
    return CapReference(float(alpha), float(beta), float(q), float(D), float(R))


def _cheb(n: int):
    """Chebyshev points x_k = cos(pi k / n) on [-1, 1] and the differentiation matrix (Trefethen)."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.ones(n + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :]
    Dm = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    Dm -= np.diag(Dm.sum(axis=1))
    return x, Dm


def cap_reference_chebyshev(alpha: float, beta: float, q: float = 1.0, D: float = 1.0, R: float = 1.0,
                            n: int = 48):
    """An independent solve of the same cap problem: Chebyshev collocation in x = cos(theta).

    In x the Laplace-Beltrami operator is L f = d/dx((1 - x^2) df/dx) / R^2, regular solutions are the
    bounded ones (a polynomial is), and the rim's clamping is w = dw/dx = 0. The problem is solved as
    the system L w = m, D L m = q on two domains, [cos alpha, cos beta] (no load) and [cos beta, 1]
    (the load), with w, w', m, m' continuous at cos beta; at x = 1 the collocated equations are the
    regularity conditions. Spectrally accurate: n = 48 points per domain give about 1e-13.

    Returns
    -------
    (peak, profile) : float, callable theta -> w(theta) (by polynomial interpolation on each domain)
    """
    xs, Dm = _cheb(n)
    N1 = n + 1
    if beta < alpha:
        domains = [(np.cos(alpha), np.cos(beta), 0.0), (np.cos(beta), 1.0, q / D)]
    else:
        domains = [(np.cos(alpha), 1.0, q / D)]
    size = 2 * N1 * len(domains)  # unknowns: w then m on each domain, in order
    rows, rhs = [], []

    def row(entries, value=0.0):
        r = np.zeros(size)
        for start, coefficients in entries:
            r[start:start + np.size(coefficients)] += coefficients
        rows.append(r)
        rhs.append(value)

    blocks = []
    for k, (a, b, load) in enumerate(domains):
        x = a + (xs + 1) * (b - a) / 2  # x[0] = b, x[n] = a
        D1 = Dm * 2 / (b - a)
        L = (np.diag(1 - x * x) @ D1 @ D1 - np.diag(2 * x) @ D1) / R**2
        blocks.append((x, D1))
        w_at, m_at = 2 * k * N1, (2 * k + 1) * N1
        last = k == len(domains) - 1  # the pole's domain: collocated at x = 1 too (regularity)
        for i in range(0 if last else 1, n):
            row([(w_at, L[i]), (m_at + i, -1.0)])
            row([(m_at, L[i])], load)
    row([(n, 1.0)])  # the rim, x = cos(alpha): w = 0
    row([(0, blocks[0][1][n])])  # and dw/dx = 0
    for k in range(len(domains) - 1):  # x = cos(beta): w, w', m, m' continuous
        lo, hi = 2 * k * N1, 2 * (k + 1) * N1
        for off in (0, N1):
            row([(lo + off, 1.0), (hi + off + n, -1.0)])
            row([(lo + off, blocks[k][1][0]), (hi + off, -blocks[k + 1][1][n])])
    sol = np.linalg.solve(np.array(rows), np.array(rhs))
    ws = [sol[2 * k * N1:(2 * k + 1) * N1] for k in range(len(domains))]

    def profile(theta):
        x = np.cos(np.asarray(theta, float))
        out = np.zeros_like(x)
        for k, ((xn, _), w) in enumerate(zip(blocks, ws, strict=True)):
            sel = (x >= np.cos(beta)) if k == len(domains) - 1 else (x < np.cos(beta))
            out[sel] = _bary(xn, w, x[sel])
        return out

    return float(ws[-1][0]), profile


def _bary(xn: np.ndarray, f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Barycentric interpolation at Chebyshev points of the second kind."""
    n = len(xn) - 1
    wts = (-1.0) ** np.arange(n + 1)
    wts[0] *= 0.5
    wts[-1] *= 0.5
    d = x[:, None] - xn[None, :]
    exact = np.isclose(d, 0.0, atol=1e-15, rtol=0)
    d[exact] = 1.0
    c = wts[None, :] / d
    out = (c @ f) / c.sum(axis=1)
    hit = exact.any(axis=1)
    out[hit] = f[exact[hit].argmax(axis=1)]
    return out


# ------------------------------------------------------------------ the cylinder
@dataclass(frozen=True)
class CylinderCase:
    """Issue 14's cylinder: radius 1, axis z, length 6 (z in [-3, 3]), the force at the side (1, 0, 0)
    pushing along -x (inward), deformation radius 1, force radius 0.5, b = d = 1, c = 2, magnitude 1.
    The region (the ball of radius 1 around (1, 0, 0)) ends well inside the cylinder's length."""

    radius: float = 1.0
    length: float = 6.0
    center: tuple = (1.0, 0.0, 0.0)
    direction: tuple = (-1.0, 0.0, 0.0)
    magnitude: float = 1.0
    force_radius: float = 0.5
    deform_radius: float = 1.0
    D: float = 1.0


CYLINDER_CASE = CylinderCase()


def cylinder_mesh(n_around: int, radius: float = 1.0, length: float = 6.0):
    """A structured open cylinder (axis z, z in [-length/2, length/2]): ``n_around`` vertices per ring,
    rings spaced like the ring's edges (nearly equilateral, alternating diagonals), a vertex at
    (radius, 0, 0) (the force's centre) on the ring z = 0.

    Returns
    -------
    (V, F) : (n, 3) float, (m, 3) int, outward winding
    """
    h = 2 * np.pi * radius / n_around
    n_half = int(np.ceil(length / 2 / (h * np.sqrt(3) / 2)))
    z = np.linspace(-length / 2, length / 2, 2 * n_half + 1)
    k = np.arange(2 * n_half + 1)
    phi = 2 * np.pi * (np.arange(n_around)[None, :] + 0.5 * ((k[:, None] - n_half) % 2)) / n_around
    V = np.column_stack([radius * np.cos(phi).ravel(), radius * np.sin(phi).ravel(),
                         np.repeat(z, n_around)])
    idx = np.arange(len(V)).reshape(len(z), n_around)
    faces = []
    for r in range(len(z) - 1):
        a, b = idx[r], idx[r + 1]
        a1, b1 = np.roll(a, -1), np.roll(b, -1)
        if (r - n_half) % 2 == 0:  # the upper ring is shifted by +half a step
            faces += [np.column_stack([a, a1, b]), np.column_stack([a1, b1, b])]
        else:  # the lower ring is shifted
            faces += [np.column_stack([a, b1, b]), np.column_stack([a, a1, b1])]
    return V, np.concatenate(faces)


def igl_clamped_plate(V, F, center, direction, magnitude, force_radius, deform_radius, D=1.0, rings=2):
    """libigl's cotangent bilaplacian of the clamped plate on the region (the open ball): minimize
    1/2 z' (D L' M^-1 L) z - z' M f over the vertices inside, with ``rings`` rings of vertices around
    them held at zero (value and slope clamped at the rim). The load is ``magnitude`` along
    ``direction`` on the vertices within ``force_radius`` (times the Voronoi area, M f).

    Returns
    -------
    (n, 3) float : the displacement of every vertex (zero outside the region)
    """
    import igl
    import scipy.sparse as sp

    center = np.asarray(center, float)
    inside = np.linalg.norm(V - center, axis=1) < deform_radius
    keep = inside.copy()
    for _ in range(rings):  # the faces touching the vertices kept so far, and their vertices
        keep[F[keep[F].any(axis=1)].ravel()] = True
    faces = F[keep[F].all(axis=1)]
    verts = np.unique(faces.ravel())
    local = np.searchsorted(verts, faces)
    Vs = V[verts]
    free = inside[verts]
    L = igl.cotmatrix(Vs, local)
    M = igl.massmatrix(Vs, local, igl.MASSMATRIX_TYPE_VORONOI)
    Q = (D * (L.T @ sp.diags(1.0 / M.diagonal()) @ L)).tocsc()
    loaded = free & (np.linalg.norm(Vs - center, axis=1) <= force_radius * (1 + 1e-12))
    f = np.zeros((len(verts), 3))
    f[loaded] = magnitude * np.asarray(direction, float) / np.linalg.norm(direction)
    known = np.flatnonzero(~free)
    Z = igl.min_quad_with_fixed(Q, -(M @ f), known, np.zeros((known.size, 3)))
    out = np.zeros_like(V)
    out[verts[free]] = Z[free]
    return out


def _ritz_basis(u, z, degree, kappa):
    """The clamped basis on the unit disc and the developed Laplacian of each function, at (u, z).

    phi_{m,k} = (1 - r^2)^2 P_k^(2, 2m)(2 r^2 - 1) Re((u + i z)^(2m)), m + k <= degree (even in u and
    in z, as the problem is; Jacobi polynomials keep the Gram matrix well conditioned), and
    Delta phi = (1 - kappa u^2) phi_uu - kappa u phi_u + phi_zz.

    Returns
    -------
    (phi, lap, centre) : (p, k) values, (p, k) Laplacians, (k,) values at the origin
    """
    from scipy.special import eval_jacobi

    s = u * u + z * z
    x = 2 * s - 1
    zeta = u + 1j * z
    g = 1 - kappa * u * u
    phis, laps, centre = [], [], []
    for m in range(degree + 1):
        n = 2 * m
        H = zeta**n
        H1 = n * zeta ** max(n - 1, 0)
        H2 = n * (n - 1) * zeta ** max(n - 2, 0)
        for k in range(degree + 1 - m):
            a, b = 2.0, 2.0 * m
            P0 = eval_jacobi(k, a, b, x)
            P1 = (k + a + b + 1) * eval_jacobi(k - 1, a + 1, b + 1, x) if k >= 1 else 0 * s
            P2 = (k + a + b + 1) * (k + a + b + 2) * eval_jacobi(k - 2, a + 2, b + 2, x) if k >= 2 else 0 * s
            F = (1 - s) ** 2 * P0  # d/ds of P(2s - 1) is 2 P'(x): P1, P2 are already d/ds, d2/ds2
            F1 = -2 * (1 - s) * P0 + (1 - s) ** 2 * P1
            F2 = 2 * P0 - 4 * (1 - s) * P1 + (1 - s) ** 2 * P2
            Fu, Fz = 2 * u * F1, 2 * z * F1
            Fuu, Fzz = 4 * u * u * F2 + 2 * F1, 4 * z * z * F2 + 2 * F1
            phi = (F * H).real
            pu = (Fu * H + F * H1).real
            puu = (Fuu * H + 2 * Fu * H1 + F * H2).real
            pzz = (Fzz * H + 2j * Fz * H1 - F * H2).real
            phis.append(phi)
            laps.append(g * puu - kappa * u * pu + pzz)
            centre.append(float(eval_jacobi(k, a, b, -1.0)) if m == 0 else 0.0)
    return np.array(phis).T, np.array(laps).T, np.array(centre)


@dataclass(frozen=True)
class CylinderReference:
    """The clamped surface plate on the cylinder's region, by a Ritz-Galerkin solve (see
    `cylinder_reference`).

    Attributes
    ----------
    peak : float
        w at the force's centre, along the load.
    uncertainty : float
        |peak - the same solve at degree - 8|: the last change, a bound on the error (the series
        converges algebraically, the load's edge limiting it, and oscillates in sign).
    degree : int
    case : CylinderCase
    """

    peak: float
    uncertainty: float
    degree: int
    case: CylinderCase
    coefficients: np.ndarray = field(repr=False)

    @property
    def kappa(self) -> float:
        return (self.case.deform_radius / (2 * self.case.radius)) ** 2

    def __call__(self, points) -> np.ndarray:
        """w (along the load) at points (k, 3) on the cylinder's surface; 0 outside the region."""
        c = self.case
        p = np.atleast_2d(np.asarray(points, float))
        phi = np.arctan2(p[:, 1], p[:, 0]) - np.arctan2(c.center[1], c.center[0])
        u = 2 * c.radius * np.sin(phi / 2) / c.deform_radius
        z = (p[:, 2] - c.center[2]) / c.deform_radius
        inside = u * u + z * z < 1
        out = np.zeros(len(p))
        if inside.any():
            basis, _, _ = _ritz_basis(u[inside], z[inside], self.degree, self.kappa)
            out[inside] = basis @ self.coefficients
        return out * c.magnitude * c.deform_radius**4 / c.D


def cylinder_reference(case: CylinderCase = CYLINDER_CASE, degree: int = 24) -> CylinderReference:
    """The clamped surface plate on a cylinder's region, to about 1e-6 relative.

    The cylinder is developable: unrolled, s = R phi along the circumference and z along the axis, its
    Laplace-Beltrami operator is the flat Laplacian and the surface plate is the flat clamped plate.
    The region, the ball of radius a around the point phi = 0, z = 0 on the cylinder, is
    4 R^2 sin^2(phi/2) + z^2 < a^2 (the chord), so in u = 2 R sin(s / 2R), z it is the disc of radius a
    (and the loaded part the disc of radius force_radius): a disc in (u, z) with the metric
    ds^2 + dz^2 = du^2 / (1 - u^2 / 4R^2) + dz^2. Scaled to the unit disc (kappa = a^2 / 4 R^2), the
    Laplacian is (1 - kappa u^2) w_uu - kappa u w_u + w_zz and the area element du dz / sqrt(1 - kappa u^2).

    Along a fixed load direction the component of the displacement solves the scalar plate (the
    operator is componentwise), so w is the displacement along the load. Ritz: minimize
    1/2 D int (Delta w)^2 - int q w over w = (1 - r^2)^2 times even polynomials in u and z of degree
    2 ``degree`` (w and dw/dn vanish on the rim by construction; for a clamped plate int (Delta w)^2 is
    the bending energy), with Gauss-Legendre quadrature in r split at the load's edge and the midpoint
    rule in the angle. kappa = 0 is the flat disc (checked against Timoshenko's formula in the tests).

    Parameters
    ----------
    case : CylinderCase
        Needs deform_radius < 2 radius (the region does not wrap around) and the centre on the side.
    degree : int
        Basis size: (degree + 1)(degree + 2) / 2 functions. 24 takes about a second.

    Returns
    -------
    CylinderReference
        ``.peak`` and ``.uncertainty``; calling it at points on the cylinder gives w there.
    """
    a, R = case.deform_radius, case.radius
    if not a < 2 * R:
        raise ValueError(f"cylinder_reference: deform_radius {a} must be < 2 * radius {2 * R}")
    kappa = (a / (2 * R)) ** 2
    beta = case.force_radius / a
    n_r, n_t = 2 * degree + 24, 2 * degree + 12
    x, wx = np.polynomial.legendre.leggauss(n_r)
    pieces = ((0.0, min(beta, 1.0)), (min(beta, 1.0), 1.0))
    r = np.concatenate([lo + (x + 1) * (hi - lo) / 2 for lo, hi in pieces])
    wr = np.concatenate([wx * (hi - lo) / 2 for lo, hi in pieces])
    t = (np.arange(n_t) + 0.5) * (np.pi / 2) / n_t  # a quarter: the integrands are even in u and z
    u = np.outer(r, np.cos(t)).ravel()
    z = np.outer(r, np.sin(t)).ravel()
    w = np.outer(wr * r, np.full(n_t, 2 * np.pi / n_t)).ravel() / np.sqrt(1 - kappa * u * u)
    loaded = np.repeat(r < beta, n_t)
    phi, lap, centre = _ritz_basis(u, z, degree, kappa)
    K = lap.T @ (w[:, None] * lap)
    f = phi.T @ (w * loaded)
    coefficients = np.linalg.solve(K, f)
    coarse = [i for i, (m, k) in enumerate((m, k) for m in range(degree + 1) for k in range(degree + 1 - m))
              if m + k <= degree - 8]
    c_coarse = np.linalg.solve(K[np.ix_(coarse, coarse)], f[coarse])
    scale = case.magnitude * a**4 / case.D
    peak = scale * float(centre @ coefficients)
    uncertainty = abs(peak - scale * float(centre[coarse] @ c_coarse))
    return CylinderReference(peak, uncertainty, degree, case, coefficients)


@dataclass(frozen=True)
class LibiglSequence:
    """libigl's peaks on a sequence of cylinders with halving spacing, and their extrapolation.

    Attributes
    ----------
    n_around, free_vertices, peaks : tuple
        Vertices per ring, vertices in the region, and libigl's peak (along the load) on each mesh.
    orders : tuple of float
        The observed orders between successive triples.
    extrapolated : float
        Richardson at order one from the last pair, p_k + (p_k - p_{k-1}).
    spread : float
        |extrapolated - the same from the previous pair|: its uncertainty.
    """

    n_around: tuple
    free_vertices: tuple
    peaks: tuple
    orders: tuple
    extrapolated: float
    spread: float


def cylinder_libigl_sequence(n_around=(96, 192, 384, 768), case: CylinderCase = CYLINDER_CASE) -> LibiglSequence:
    """libigl's cotangent bilaplacian (`igl_clamped_plate`) on `cylinder_mesh` refined by halving.

    A corroboration of `cylinder_reference` by another method: it converges to it at about first order
    (the rim held by two rings of vertices sits within a ring's width of the true rim), unevenly, as
    the set of vertices inside the ball changes with the mesh. 768 takes about two seconds.
    """
    peaks, free = [], []
    c, d = np.asarray(case.center, float), np.asarray(case.direction, float)
    for n in n_around:
        V, F = cylinder_mesh(n, case.radius, case.length)
        w = igl_clamped_plate(V, F, c, d, case.magnitude, case.force_radius, case.deform_radius, case.D)
        dist = np.linalg.norm(V - c, axis=1)
        peaks.append(float(w[np.argmin(dist)] @ d / np.linalg.norm(d)))
        free.append(int((dist < case.deform_radius).sum()))
    p = np.asarray(peaks)
    diffs = np.diff(p)
    orders = tuple(float(np.log2(diffs[i] / diffs[i + 1])) for i in range(len(diffs) - 1))
    extrapolated = float(2 * p[-1] - p[-2])
    spread = abs(extrapolated - float(2 * p[-2] - p[-3])) if len(p) > 2 else float("nan")
    return LibiglSequence(tuple(n_around), tuple(free), tuple(peaks), orders, extrapolated, spread)
