"""Bearing kinematics and Hertz contact against independent closed forms."""
import math

import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

from faultgen.physics.bearing import CATALOG, Bearing, get_bearing
from faultgen.errors import ParameterError


def test_kinematic_frequencies_closed_form():
    b = Bearing("t", pitch_diameter=0.04, ball_diameter=0.008, n_balls=10, contact_angle=math.radians(15))
    fr = 1800 / 60
    g = 0.008 / 0.04 * math.cos(math.radians(15))
    f = b.frequencies(1800)
    assert f["ftf"] == pytest.approx(fr / 2 * (1 - g), rel=1e-12)
    assert f["bpfo"] == pytest.approx(10 * fr / 2 * (1 - g), rel=1e-12)
    assert f["bpfi"] == pytest.approx(10 * fr / 2 * (1 + g), rel=1e-12)
    assert f["bsf"] == pytest.approx(0.04 / 0.008 * fr / 2 * (1 - g * g), rel=1e-12)


def test_cwru_6205_documented_multiples():
    f = get_bearing("6205-2RS").frequency_factors()
    assert f["bpfo"] == pytest.approx(3.5848, abs=2e-4)
    assert f["bpfi"] == pytest.approx(5.4152, abs=2e-4)
    assert f["bsf"] == pytest.approx(2.3567, abs=2e-4)
    # CWRU rounds: its FTF 0.39828 x 9 = 3.5845 is itself 3e-4 off its BPFO 3.5848
    assert f["ftf"] == pytest.approx(0.39828, abs=5e-5)
    f3 = get_bearing("6203-2RS").frequency_factors()
    assert f3["bpfo"] == pytest.approx(3.0530, abs=5e-4)
    assert f3["bpfi"] == pytest.approx(4.9469, abs=5e-4)


def test_paper_bpfo_matches_paper():
    # paper: BPFO 89.53 Hz at nominal 1500 rpm (Fig. 5)
    assert get_bearing("paper").frequencies(1500)["bpfo"] == pytest.approx(89.53, abs=0.05)


def _exact_hertz_K(rx, ry, e_prime):
    """Hertz point contact with exact elliptic integrals: Q = K delta^1.5."""
    ratio = ry / rx
    if abs(ratio - 1) < 1e-12:
        kappa, F, E = 1.0, math.pi / 2, math.pi / 2
    else:
        def g(kappa):
            m = 1 - 1 / kappa ** 2
            return (kappa ** 2 * ellipe(m) - ellipk(m)) / (ellipk(m) - ellipe(m)) - ratio
        kappa = brentq(g, 1.0 + 1e-9, 100.0)
        m = 1 - 1 / kappa ** 2
        F, E = ellipk(m), ellipe(m)
    R = 1 / (1 / rx + 1 / ry)
    # delta = F [9/(2 E R) (Q/(pi kappa E'))^2]^(1/3)
    return math.pi * kappa * e_prime * math.sqrt(2 * E * R / 9) / F ** 1.5


def test_hertz_sphere_on_flat_closed_form():
    # equal radii: the classic delta = (9 Q^2 / (16 R* E*^2))^(1/3) with R* = r, E* = E'/2
    r, e_prime, Q = 0.004, 2.2e11, 100.0
    K = _exact_hertz_K(r, r, e_prime)
    delta_closed = (9 * Q ** 2 / (16 * r * (e_prime / 2) ** 2)) ** (1 / 3)
    assert (Q / K) ** (2 / 3) == pytest.approx(delta_closed, rel=1e-9)


@pytest.mark.parametrize("name", sorted(CATALOG))
def test_hamrock_brewe_within_2pct_of_exact_elliptic_integrals(name):
    b = get_bearing(name)
    for race in ("inner", "outer"):
        rx, ry = b.contact_curvatures(race)
        exact = _exact_hertz_K(rx, ry, b.effective_modulus)
        assert b.race_stiffness(race) == pytest.approx(exact, rel=0.02)


def test_series_combination_eq3():
    b = get_bearing("paper")
    # two springs Q = K_i d_i^1.5 = K_o d_o^1.5, total deflection d_i + d_o
    Q = 50.0
    d_tot = (Q / b.k_inner) ** (2 / 3) + (Q / b.k_outer) ** (2 / 3)
    assert b.load_deflection_constant * d_tot ** 1.5 == pytest.approx(Q, rel=1e-12)
    # order of magnitude seen in the literature for 6205-size bearings: 5e9 .. 2e10 N/m^1.5
    assert 5e9 < get_bearing("6205-2RS").load_deflection_constant < 2e10


def test_race_diameters_consistent_with_clearance():
    b = get_bearing("paper")
    assert (b.outer_race_diameter - b.inner_race_diameter) / 2 - b.ball_diameter == pytest.approx(b.clearance)
    b2 = Bearing.from_races("r", 0.030, 0.046, 0.0079, 9)
    assert b2.clearance == pytest.approx(0.008 - 0.0079)


@pytest.mark.parametrize("kw, field", [
    (dict(clearance=-1e-6), "clearance"),
    (dict(n_balls=0), "n_balls"),
    (dict(ball_diameter=-1.0), "ball_diameter"),
    (dict(n_balls=30), "n_balls"),          # 30 balls of 7.9 mm do not fit on a 38.7 mm circle
    (dict(inner_groove_curvature=0.5), "inner_groove_curvature"),
])
def test_bad_bearing_geometry_names_the_field(kw, field):
    with pytest.raises(ParameterError, match=field):
        get_bearing("paper").with_(**kw)


def test_ball_larger_than_gap_between_races():
    # the paper's Table 1 values read as groove diameters: gap 7.675 mm < ball 7.9 mm
    with pytest.raises(ParameterError, match="ball_diameter.*gap"):
        Bearing.from_races("t1", 31e-3, 46.35e-3, 7.9e-3, 9)


def test_unknown_bearing_lists_catalog():
    with pytest.raises(ParameterError, match="6205-2RS"):
        get_bearing("nope")


def test_rpm_must_be_positive():
    with pytest.raises(ParameterError, match="rpm"):
        get_bearing("paper").frequencies(0)


def test_ehl_film_thickness_scaling_and_magnitude():
    b = get_bearing("6205-2RS")
    h = b.film_thickness(1800, 200.0)
    assert 0.05e-6 < h < 2e-6  # sub-micron films, as expected for a 6205 in ISO VG 68 oil
    # Hamrock–Dowson exponents: speed^0.68, load^-0.073, viscosity^0.68
    assert b.film_thickness(3600, 200.0) / h == pytest.approx(2 ** 0.68, rel=1e-12)
    assert b.film_thickness(1800, 400.0) / h == pytest.approx(2 ** -0.073, rel=1e-12)
    assert b.film_thickness(1800, 200.0, viscosity=0.1) / h == pytest.approx(2 ** 0.68, rel=1e-12)
    # the outer contact (conformal, larger R_x) carries a thicker film
    assert b.film_thickness(1800, 200.0, race="outer") > h


def test_axial_preload_against_the_shifted_groove_centres():
    """Pure axial load, solved a second way: shift the inner ring axially by s, so the distance
    between the groove curvature centres becomes sqrt((A cos a0)^2 + (A sin a0 + s)^2); the approach
    is that minus A, the contact angle atan2(A sin a0 + s, A cos a0); bisect s until Z K delta^1.5
    sin(alpha) = F_a.  The method (Harris' contact-angle equation) must give the same state."""
    for name in ("6205-2RS", "6203-2RS", "paper"):
        b = get_bearing(name)
        A = (b.inner_groove_curvature + b.outer_groove_curvature - 1.0) * b.ball_diameter
        a0 = math.acos(1.0 - b.clearance / A)
        K, Z = b.load_deflection_constant, b.n_balls

        def state(s):
            dist = math.hypot(A * math.cos(a0), A * math.sin(a0) + s)
            return dist - A, math.atan2(A * math.sin(a0) + s, A * math.cos(a0))

        for fa in (10.0, 150.0, 2000.0):
            s = brentq(lambda s: Z * K * max(state(s)[0], 0.0) ** 1.5 * math.sin(state(s)[1]) - fa,
                       0.0, A, xtol=1e-16, rtol=1e-14)
            delta, alpha = state(s)
            r = b.axial_preload(fa)
            assert r["contact_angle"] == pytest.approx(alpha, rel=1e-9), (name, fa)
            assert r["approach"] == pytest.approx(delta, rel=1e-8), (name, fa)
            assert r["ball_load"] == pytest.approx(K * delta ** 1.5, rel=1e-8), (name, fa)
            # equivalent radial interference: the radial contact law gives the radial share of Q
            assert K * r["radial_interference"] ** 1.5 == pytest.approx(r["ball_load"] * math.cos(alpha), rel=1e-10)
    # more preload: larger contact angle and approach; the 6205 under a motor's wave spring (~150 N)
    loads = [get_bearing("6205-2RS").axial_preload(f) for f in (20.0, 150.0, 1000.0)]
    assert loads[0]["contact_angle"] < loads[1]["contact_angle"] < loads[2]["contact_angle"]
    assert math.radians(10) < loads[1]["contact_angle"] < math.radians(20)
    with pytest.raises(ParameterError, match="axial_preload"):
        get_bearing("6205-2RS").axial_preload(0.0)
