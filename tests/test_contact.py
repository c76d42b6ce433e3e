"""Bearing contact (eqs. 4–10): static deflection vs a hand-written Newton solve and Stribeck."""
import math

import numpy as np
import pytest

from faultgen.physics.bearing import get_bearing
from faultgen.physics.simulate import bearing_static_deflection


def newton_by_hand(b, W):
    """Solve eqs. 4–8 for the vertical deflection under a downward load W, a ball at the bottom."""
    kb, cr, z = b.load_deflection_constant, b.clearance, b.n_balls
    theta = -math.pi / 2 + 2 * math.pi * np.arange(z) / z
    s = -np.sin(theta)  # direction cosines with the (downward) load
    d = cr + (W / kb) ** (2 / 3)  # start: clearance + one ball carrying everything
    for _ in range(100):
        delta = d * s - cr
        on = delta > 0
        F = kb * np.sum(delta[on] ** 1.5 * s[on]) - W
        dF = kb * np.sum(1.5 * delta[on] ** 0.5 * s[on] ** 2)
        step = F / dF
        d -= step
        if abs(step) < 1e-16:
            break
    return d


@pytest.mark.parametrize("name", ["paper", "6205-2RS"])
@pytest.mark.parametrize("W", [10.0, 200.0, 3000.0])
def test_static_deflection_matches_newton(name, W):
    b = get_bearing(name)
    x, y = bearing_static_deflection(b, W)
    assert x == pytest.approx(0.0, abs=1e-12)
    assert -y == pytest.approx(newton_by_hand(b, W), rel=1e-6)


def test_zero_clearance_stribeck():
    # Stribeck: Q_max = 4.37 W / Z for zero clearance -> delta_r = (Q_max / k_b)^(2/3)
    b = get_bearing("6205-2RS").with_(clearance=0.0)
    W = 1000.0
    _, y = bearing_static_deflection(b, W)
    q_max = -b.load_deflection_constant * (-y) ** 1.5
    assert -q_max * b.n_balls / W == pytest.approx(4.37, rel=0.03)


def test_clearance_shifts_deflection_and_softens_bearing():
    b0 = get_bearing("paper").with_(clearance=0.0)
    b1 = get_bearing("paper")
    W = 100.0
    d0 = -bearing_static_deflection(b0, W)[1]
    d1 = -bearing_static_deflection(b1, W)[1]
    # with clearance fewer balls carry the load: deflection beyond the clearance is larger
    assert d1 - b1.clearance > d0


def test_load_zone_switch_no_force_inside_clearance():
    from faultgen import core
    from faultgen.physics.simulate import single_bearing_system

    b = get_bearing("paper")
    system = single_bearing_system(b)
    y = np.array([0.9 * b.clearance, 0.0, 0.0, 0.0])
    assert core.bearing_force(0, 0.0, 0.0, 1.0, y, system) == (0.0, 0.0)
    x = 1.5 * b.clearance  # balls at 0 and +-40 deg now loaded (1.5 cos 40 = 1.15 > 1)
    fx, fy = core.bearing_force(0, 0.0, 0.0, 1.0, np.array([x, 0.0, 0.0, 0.0]), system)
    assert fx == pytest.approx(_expected_fx(b, x), rel=1e-12)
    assert abs(fy) < 1e-9 * abs(fx)


def _expected_fx(b, x, extra=None):
    th = 2 * math.pi * np.arange(b.n_balls) / b.n_balls
    d = x * np.cos(th) - b.clearance
    if extra is not None:
        d = d - extra
    d = np.clip(d, 0, None)
    return -b.load_deflection_constant * np.sum(d ** 1.5 * np.cos(th))


def test_defect_adds_deflection_eq10():
    from faultgen import core
    from faultgen.physics.simulate import outer_defect_record, single_bearing_system

    b = get_bearing("paper")
    W, H = 1.0e-3, 0.2e-3
    r = b.ball_diameter / 2
    # ball at the defect centre (theta = 0): C_d = min(H, r - sqrt(r^2 - (W/2)^2))
    de = outer_defect_record(b, 0.0, W, H, "rectangular")
    cd = r - math.sqrt(r * r - (W / 2) ** 2)
    assert de["kind"] == core.DEFECT_OUTER
    assert de["cd"] == pytest.approx(cd)
    assert cd < H  # the ball cannot reach the bottom of a 1 mm x 0.2 mm spall
    z = b.n_balls
    system = single_bearing_system(b, defects=[de])
    x = b.clearance + 2 * cd
    fx, _ = core.bearing_force(0, 0.0, 0.0, 1.0, np.array([x, 0, 0, 0.0]), system)
    extra = np.zeros(z)
    extra[0] = cd  # only ball 0 sits over the spall
    assert fx == pytest.approx(_expected_fx(b, x, extra), rel=1e-12)
    fx_healthy = _expected_fx(b, x)
    assert abs(fx) < abs(fx_healthy)  # the ball over the spall is unloaded


def test_ball_spot_off_track_in_the_revolutions_the_hash_names():
    """Spin-axis wander (``ball_off_track``): at the middle of the spot's outer-race contact of
    each spin revolution k the contact force is the spalled ball's (C_d removed) when
    SplitMix64(k, seed) >= off_track -- written apart from the kernel in
    :func:`faultgen.physics.reference.splitmix_unit` -- and the healthy ball's otherwise; over 600
    revolutions the share off the track matches ``off_track`` (binomial, 4 sigma); SplitMix64 itself
    against its published first output for seed 0 (0xE220A8397B1DCDAF)."""
    from faultgen import core
    from faultgen.physics.reference import splitmix_unit
    from faultgen.physics.simulate import ball_defect_record, ball_track_seed, single_bearing_system

    assert core.unit_hash(0, 1) == (0xE220A8397B1DCDAF >> 11) / 2.0 ** 53 == splitmix_unit(0, 1)
    b = get_bearing("paper")
    off, seed, spin = 0.4, ball_track_seed(7), 300.0
    de = ball_defect_record(b, 0, 0.0, 1.0e-3, 0.2e-3, "rectangular", spin, off_track=off, track_seed=seed)
    system = single_bearing_system(b, defects=[de])  # cage at rest, ball 0 on +x
    healthy = single_bearing_system(b)
    y = np.array([b.clearance + 10e-6, 0.0, 0.0, 0.0])
    f_healthy = core.bearing_force(0, 0.0, 0.0, 1.0, y, healthy)[0]
    ks = np.arange(600)
    # raw spot angle angle0 + spin t = 2 pi k + span / 2 at the contact's middle
    t_mid = (2 * math.pi * ks + 0.5 * de["span"] - de["angle0"]) / spin
    on = np.array([core.bearing_force(0, t, t, 1.0, y, system)[0] != f_healthy for t in t_mid])
    assert np.array_equal(on, [splitmix_unit(int(k), seed) >= off for k in ks])
    assert abs((~on).mean() - off) < 4 * math.sqrt(off * (1 - off) / ks.size)
    de0 = ball_defect_record(b, 0, 0.0, 1.0e-3, 0.2e-3, "rectangular", spin)  # off_track 0: every revolution
    s0 = single_bearing_system(b, defects=[de0])
    assert all(core.bearing_force(0, t, t, 1.0, y, s0)[0] != f_healthy for t in t_mid[:50])


def test_preloaded_bearing_radial_stiffness_closed_form():
    """Axial preload as a radial interference delta_0 (C_r = -delta_0): at the centred position every
    ball carries k_b delta_0^1.5 and the forces cancel; a small radial shift e of the inner ring gives
    the restoring force (3/2) k_b delta_0^0.5 e sum(cos^2 psi_j) = (3/4) Z k_b delta_0^0.5 e (every
    ball stays loaded, Z >= 3), whatever the direction, unlike the clearance bearing (no force)."""
    from faultgen import core
    from faultgen.physics.simulate import single_bearing_system

    b = get_bearing("6205-2RS")
    d0 = b.axial_preload(150.0)["radial_interference"]
    sysm = single_bearing_system(b)
    sysm.bearings[0]["cr"] = -d0
    fx, fy = core.bearing_force(0, 0.0, 0.0, 1.0, np.zeros(4), sysm)
    q = b.load_deflection_constant * d0 ** 1.5
    assert abs(fx) < 1e-9 * q and abs(fy) < 1e-9 * q
    k_closed = 0.75 * b.n_balls * b.load_deflection_constant * d0 ** 0.5
    for ang in (0.0, 0.3, 1.0):
        e = 1e-4 * d0
        y = np.array([e * math.cos(ang), e * math.sin(ang), 0.0, 0.0])
        fx, fy = core.bearing_force(0, 0.0, 0.0, 1.0, y, sysm)
        assert -(fx * math.cos(ang) + fy * math.sin(ang)) / e == pytest.approx(k_closed, rel=1e-3)
        assert abs(-fx * math.sin(ang) + fy * math.cos(ang)) < 1e-3 * k_closed * e  # no sideways force
    fx, fy = core.bearing_force(0, 0.0, 0.0, 1.0, np.array([1e-4 * d0, 0.0, 0.0, 0.0]), single_bearing_system(b))
    assert fx == 0.0 and fy == 0.0  # the same shift inside the clearance: no contact
