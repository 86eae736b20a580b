"""The references of issue 14 are right: the clamped spherical cap (closed form + quadrature) and the cylinder
(Ritz), against their flat limits, independent solves and their own boundary conditions."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from _plate_reference import (CYLINDER_CASE, CylinderCase, cap_reference, cap_reference_chebyshev,
                              cylinder_libigl_sequence, cylinder_reference)

CAPS = (10, 30, 60, 90, 120)  # half-angles, degrees
LOADS = (0.5, 1.0)  # beta / alpha


def flat_patch(a, r0, r, q=1.0, D=1.0):
    """The flat clamped disc of radius a loaded within r0 (Timoshenko & Woinowsky-Krieger, section 18)."""
    r = np.asarray(r, float)
    inner = (q * r**4 / (64 * D) + q * r0**2 * (4 * a * a - 3 * r0**2 + 4 * r0**2 * math.log(r0 / a)) / (64 * D)
             + q * r0**2 * (4 * a * a * math.log(r0 / a) - r0**2) * r**2 / (32 * D * a * a))
    with np.errstate(divide="ignore"):
        outer = (q * r0**2 * ((2 * a * a + r0**2) * (1 - r**2 / a**2) + (2 * r0**2 + 4 * r**2) * np.log(r / a))
                 / (32 * D))
    return np.where(r <= r0, inner, outer)


# ------------------------------------------------------------------ the cap
def test_a_tiny_cap_is_the_flat_clamped_disc():
    for R, q, D in ((1.0, 1.0, 1.0), (2.5, 3.0, 0.7)):
        alpha = math.radians(1.0)
        a = R * alpha
        assert cap_reference(alpha, alpha, q, D, R).peak / (q * a**4 / (64 * D)) - 1 == pytest.approx(0, abs=1e-3)
        ref = cap_reference(alpha, alpha / 2, q, D, R)
        theta = np.linspace(0, alpha, 41)
        flat = flat_patch(a, a / 2, R * theta, q, D)
        assert np.abs(ref(theta) - flat).max() / flat[0] < 1e-3


def test_the_small_cap_correction_is_second_order_in_the_angle():
    # w(0) / (q a^4 / 64 D) - 1 = c alpha^2 + O(alpha^4): halving alpha quarters it
    rel = [cap_reference(a, a).peak / (a**4 / 64) - 1 for a in np.radians([8.0, 4.0, 2.0])]
    assert rel[0] > 0
    assert rel[0] / rel[1] == pytest.approx(4, rel=0.01) and rel[1] / rel[2] == pytest.approx(4, rel=0.01)


@pytest.mark.parametrize("load", LOADS)
@pytest.mark.parametrize("alpha_deg", CAPS)
def test_an_independent_chebyshev_solve_agrees(alpha_deg, load):
    alpha = math.radians(alpha_deg)
    ref = cap_reference(alpha, load * alpha)
    peak, profile = cap_reference_chebyshev(alpha, load * alpha)
    theta = np.linspace(0, alpha, 61)
    assert abs(peak / ref.peak - 1) < 1e-8
    assert np.abs(profile(theta) - ref(theta)).max() / ref.peak < 1e-8


@pytest.mark.parametrize("alpha_deg", (1, *CAPS))
def test_the_profile_integration_matches_adaptive_quadrature(alpha_deg):
    alpha = math.radians(alpha_deg)
    ref = cap_reference(alpha, alpha / 2)
    for t in (0.0, 0.3 * alpha, 0.5 * alpha, 0.8 * alpha):
        points = [alpha / 2] if t < alpha / 2 else None
        value = -quad(lambda s: float(ref.slope(s)), t, alpha, points=points, epsabs=0, epsrel=1e-12)[0]
        assert float(ref(t)) == pytest.approx(value, rel=1e-9, abs=1e-12 * ref.peak)


@pytest.mark.parametrize("alpha_deg", CAPS)
def test_the_rim_is_clamped_and_the_pole_regular(alpha_deg):
    alpha = math.radians(alpha_deg)
    ref = cap_reference(alpha, alpha / 2)
    assert abs(float(ref(alpha))) < 1e-14 * ref.peak
    assert abs(float(ref.slope(alpha))) < 1e-12 * ref.peak
    assert float(ref.slope(0.0)) == 0.0
    # the profile leaves the rim quadratically (zero value and slope there) and is flat at the pole
    d = 1e-3 * alpha
    w1, w2 = ref(alpha - d), ref(alpha - d / 2)
    assert w1 > 0 and w1 / w2 == pytest.approx(4, rel=0.01)
    assert (ref.peak - ref(d)) / (ref.peak - ref(d / 2)) == pytest.approx(4, rel=0.01)
    assert np.all(np.diff(ref(np.linspace(0, alpha, 50))) < 0)  # the dent deepens toward the pole


@pytest.mark.parametrize("alpha_deg", (30, 90))
def test_the_profile_solves_the_plate_equation(alpha_deg):
    # Delta_LB w = m and Delta_LB m = q / D, by central differences of the profile away from beta
    R, q, D = 1.3, 2.0, 0.8
    alpha = math.radians(alpha_deg)
    beta = alpha / 2
    ref = cap_reference(alpha, beta, q, D, R)

    def lap(f, t, h=1e-4):
        return ((math.sin(t + h / 2) * (f(t + h) - f(t)) - math.sin(t - h / 2) * (f(t) - f(t - h)))
                / (h * h * math.sin(t) * R * R))

    for t in (0.2 * alpha, 0.4 * alpha, 0.7 * alpha, 0.9 * alpha):
        m = float(ref.moment(t))
        assert lap(lambda s: float(ref(s)), t) == pytest.approx(m, rel=1e-5)
        load = q / D if t < beta else 0.0
        assert lap(lambda s: float(ref.moment(s)), t) == pytest.approx(load, abs=1e-5 * q / D)


def test_the_dent_is_along_the_load_and_linear_in_it():
    alpha = math.radians(30)
    w = cap_reference(alpha, alpha / 2).peak
    assert w > 0
    assert cap_reference(alpha, alpha / 2, q=-2.0).peak == pytest.approx(-2 * w, rel=1e-14)
    assert cap_reference(alpha, alpha / 2, D=4.0).peak == pytest.approx(w / 4, rel=1e-14)
    assert cap_reference(alpha, alpha / 2, R=2.0).peak == pytest.approx(16 * w, rel=1e-14)


def test_the_issue_14_values():
    """The reference peaks of issue 14's caps (q = D = R = 1, load within alpha / 2), to 10 digits."""
    expected = {10: 9.278188452e-06, 30: 7.583222345e-04, 60: 1.250739139e-02, 90: 6.659240759e-02,
                120: 2.253552013e-01}
    for deg, w0 in expected.items():
        a = math.radians(deg)
        assert cap_reference(a, a / 2).peak == pytest.approx(w0, rel=1e-9)


def test_bad_angles_are_refused():
    with pytest.raises(ValueError, match="beta"):
        cap_reference(0.5, 0.6)
    with pytest.raises(ValueError, match="alpha"):
        cap_reference(math.pi, 0.5)


# ------------------------------------------------------------------ the cylinder
def test_the_cylinder_solve_is_the_flat_disc_on_a_flat_cylinder():
    a, r0 = 1.0, 0.5
    flat = cylinder_reference(CylinderCase(radius=1e9))
    assert flat.peak / float(flat_patch(a, r0, 0.0)) - 1 == pytest.approx(0, abs=2e-6)


def test_the_cylinder_reference_has_converged():
    ref = cylinder_reference()
    assert ref.uncertainty < 1e-5 * ref.peak
    assert ref.peak == pytest.approx(0.0104840, rel=1e-5)
    finer = cylinder_reference(degree=32)
    assert abs(finer.peak - ref.peak) < 2 * ref.uncertainty
    c = np.asarray(CYLINDER_CASE.center)
    assert float(ref(c[None])[0]) == pytest.approx(ref.peak, rel=1e-12)
    # symmetric in the angle and in z, zero on the rim
    p = np.array([[math.cos(0.3), math.sin(0.3), 0.2], [math.cos(0.3), -math.sin(0.3), -0.2]])
    w = ref(p)
    assert w[0] == pytest.approx(w[1], rel=1e-12) and 0 < w[0] < ref.peak
    rim = np.array([[math.cos(t), math.sin(t), z] for t, z in ((math.pi / 3, 0.0), (0.0, 0.999999))])
    assert np.abs(ref(rim)).max() < 1e-6 * ref.peak


def test_libigl_converges_to_the_cylinder_reference_at_first_order():
    pytest.importorskip("igl")
    ref = cylinder_reference()
    seq = cylinder_libigl_sequence((96, 192, 384, 768))
    errors = np.asarray(seq.peaks) / ref.peak - 1
    print("\nlibigl on the cylinder: errors", np.round(errors, 4), "orders", np.round(seq.orders, 2),
          f"extrapolated {seq.extrapolated:.6g} +- {seq.spread:.1g}, Ritz {ref.peak:.8g}")
    assert np.all(errors > 0)
    ratios = errors[:-1] / errors[1:]
    assert np.all((1.6 < ratios) & (ratios < 2.6)), ratios  # first order: halving h halves the error
    # the first-order extrapolation lands on the Ritz value within its own spread (0.02 % with 1536 too)
    assert abs(seq.extrapolated - ref.peak) < min(seq.spread, 5e-3 * ref.peak)
