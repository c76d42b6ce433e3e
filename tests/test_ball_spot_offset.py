"""A ball spot at a random offset across the track (``ball_spot_offset = 'isotropic'``, decision
0303): the wandering spin axis puts the spot's pit e = r (2u - 1) from the contact centre in each
spin revolution (u = SplitMix64(k, track_seed + 1)); the core's contact force against the share of
the Hertz pressure in the band |y - e| < c (written apart here), the share of revolutions in which
the spot touches the contact ellipse, and the numba core against scipy's DOP853 on the
independent numpy model; with the ball's rotation axis by raceway control (``ball_raceway_control =
'jones'``, decision 0304) the two contacts at heights +-s along it, s against the ball kinematics
solved here from the rolling and no-pivot conditions."""
import math

import numpy as np
import pytest

from conftest import rel_err  # tests/ is on sys.path (pytest rootdir conftest)
from faultgen import core
from faultgen.physics.bearing import get_bearing
from faultgen.physics.reference import reference_events, solve_reference, splitmix_unit
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import (ball_defect_record, build_system, integrate, pit_semi_axis,
                                       single_bearing_system, with_pit)

W = 0.533e-3  # CWRU's 0.021 in EDM pit
H = 0.28e-3


def _band_share(e, c, a):
    """Share of the Hertz load (density ~ 1 - y^2 / a^2 across the track) in |y - e| < c."""
    lo, hi = np.clip([e - c, e + c], -a, a)
    return 0.75 * ((hi - lo) - (hi ** 3 - lo ** 3) / (3 * a * a)) / a


def test_scenario_sets_the_spot_wander_to_the_ball_radius():
    b = get_bearing("6205-2RS")
    sc = Scenario(bearing="6205-2RS", fault="ball+outer", ball_defect_width=W, defect_width=W, defect_shape="pit")
    assert sc.ball_spot_offset == "centre"
    assert np.all(build_system(sc).defects["spot_wander"] == 0)
    de = build_system(sc.replace(ball_spot_offset="isotropic")).defects
    by_kind = {int(k): v for k, v in zip(de["kind"], de["spot_wander"])}
    assert by_kind[core.DEFECT_BALL] == b.ball_diameter / 2 and by_kind[core.DEFECT_OUTER] == 0
    assert np.all(de["spot_tilt"] == 0)
    jones = build_system(sc.replace(ball_spot_offset="isotropic", ball_raceway_control="jones",
                                    axial_preload=125.0)).defects
    tilt = {int(k): v for k, v in zip(jones["kind"], jones["spot_tilt"])}
    assert tilt[core.DEFECT_BALL] == b.raceway_control(125.0)["tilt"] != 0 and tilt[core.DEFECT_OUTER] == 0
    # no axial load: alpha = beta = 0, both contacts on the equator
    assert np.all(build_system(sc.replace(ball_spot_offset="isotropic", ball_raceway_control="jones")).defects[
        "spot_tilt"] == 0)
    # a groove spans the track: no offset
    assert np.all(build_system(sc.replace(ball_spot_offset="isotropic", defect_shape="groove")).defects["spot_wander"] == 0)


@pytest.mark.parametrize("tilt", [0.0, -0.24e-3])
def test_ball_spot_force_follows_the_offset_of_each_revolution(tilt):
    """At the middle of the spot's outer- and inner-race contacts of spin revolution k the ball
    loses the share f(e_k -+ s) of its load k_b d^1.5, e_k = r (2 SplitMix64(k, seed + 1) - 1), the
    contacts at heights +-s (``spot_tilt``; 0: the same e against both races); over 2000 revolutions
    the spot touches each race's ellipse (f > 0) in the share (a + c) / r of them (binomial, 4 sigma);
    with the spot centred it loses f(0) in every one."""
    b = get_bearing("6205-2RS")
    r, seed, spin = b.ball_diameter / 2, 12345, 300.0
    de = with_pit(ball_defect_record(b, 0, 0.0, W, H, "rectangular", spin, track_seed=seed), b)
    de["spot_wander"] = r
    de["spot_tilt"] = tilt
    system = single_bearing_system(b, defects=[de])  # cage at rest, ball 0 on +x
    healthy = single_bearing_system(b)
    d = 10e-6
    y = np.array([b.clearance + d, 0.0, 0.0, 0.0])
    f_healthy = core.bearing_force(0, 0.0, 0.0, 1.0, y, healthy)[0]
    q = float(system.bearings[0]["kb"]) * d ** 1.5
    ks = np.arange(2000)
    e = r * (2 * np.array([splitmix_unit(int(k), seed + 1) for k in ks]) - 1)
    t_mid = (2 * math.pi * ks + 0.5 * de["span"] - de["angle0"]) / spin  # outer-race contact's middle
    touched = {}
    for face, race, a1, side in ((0.0, "outer", de["pit_a1"], -tilt), (math.pi, "inner", de["pit_a1_inner"], tilt)):
        assert a1 == pit_semi_axis(b, race)
        a = a1 * q ** (1 / 3)
        want = np.array([q * _band_share(ek + side, W / 2, a) for ek in e])
        touched[race] = want > 0
        got = np.array([core.bearing_force(0, t, t, 1.0, y, system)[0] - f_healthy for t in t_mid + face / spin])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * q)
        p = (a + W / 2) / r
        assert abs(np.mean(want > 0) - p) < 4 * math.sqrt(p * (1 - p) / ks.size)
    # revolutions that touch one race only: with the contacts at different heights many, without
    # only those the two ellipses' widths (a_i > a_o by ~4 %) tell apart
    one_only = np.mean(touched["outer"] != touched["inner"])
    assert one_only > 0.05 if tilt != 0.0 else one_only < 0.02
    de["spot_wander"] = 0.0
    de["spot_tilt"] = 0.0
    centred = single_bearing_system(b, defects=[de])
    a = de["pit_a1"] * q ** (1 / 3)
    got = [core.bearing_force(0, t, t, 1.0, y, centred)[0] - f_healthy for t in t_mid[:50]]
    np.testing.assert_allclose(got, q * _band_share(0.0, W / 2, a), rtol=1e-9)


FS_INT = 40000.0
T = 0.02


def _seed_with_partial_contacts(sysa, tilt=0.0):
    """A track seed whose spin revolutions met in [0, T] put the spot partly in the ellipse at both
    contacts (0.3 a < |e -+ s| < a + c - 0.15 mm, a at ~50 N), so the offset decides the response."""
    de = sysa.defects[0]
    r, a = de["spot_wander"], de["pit_a1"] * 50.0 ** (1 / 3)
    g0, g1 = de["angle0"], de["angle0"] + de["speed"] * T
    ks = range(math.floor(g0 / (2 * math.pi) + 0.25), math.floor(g1 / (2 * math.pi) + 0.25) + 1)
    for seed in range(1, 100000):
        e = [r * (2 * splitmix_unit(k, seed + 1) - 1) for k in ks]
        if all(0.3 * a < abs(x + side) < a + W / 2 - 0.15e-3 for x in e for side in (-tilt, tilt)):
            return seed
    raise AssertionError("no seed found")


@pytest.mark.parametrize("geometric, tilt", [(False, 0.0), (True, 0.0), (False, -0.24e-3)])
def test_ball_spot_offset_core_matches_dop853(geometric, tilt):
    """The core with a wandering spot against the reference model (its own offset, in
    :class:`faultgen.physics.reference.NumpyModel`): ball 6 through the load zone, its spot meeting
    the inner race at 5.4 ms and the outer at 14 ms; the centred spot is far off, and so is the spot
    without its tilt where the contacts are at heights +-s."""
    sc = Scenario(settle_time=0.0, duration=T, bearing="6205-2RS", radial_load=200.0, defect_shape="pit",
                  fault="ball", defect_ball=6, ball_defect_phase=2.0 + math.pi, ball_defect_width=W,
                  ball_defect_depth=H, ball_spot_offset="isotropic",
                  defect_profile="geometric" if geometric else "rectangular", rtol=1e-9)
    sysa = build_system(sc)
    sysa.defects["spot_tilt"] = tilt
    sysa.defects["track_seed"] = _seed_with_partial_contacts(sysa, tilt)
    te = np.arange(int(round(T * FS_INT))) / FS_INT
    y0 = np.concatenate([sysa.u0, np.zeros(sysa.n)])
    ref = solve_reference(sysa, y0, te, events=reference_events(sysa, 0.0, te[-1]))[0][sysa.out_dofs]
    tight = integrate(sysa, sc, t_start=0.0, t_stop=T, fs_int=FS_INT)
    err = rel_err(tight.disp, ref)
    assert err < 1e-5
    if tilt != 0.0:
        sysa.defects["spot_tilt"] = 0.0
        untilted = integrate(sysa, sc, t_start=0.0, t_stop=T, fs_int=FS_INT)
        assert rel_err(untilted.disp, ref) > 100 * err
    sysa.defects["spot_wander"] = 0.0
    sysa.defects["spot_tilt"] = 0.0
    cen = integrate(sysa, sc, t_start=0.0, t_stop=T, fs_int=FS_INT)
    assert rel_err(cen.disp, ref) > 100 * err


@pytest.mark.parametrize("bearing", ["6205-2RS", "6203-2RS"])
@pytest.mark.parametrize("axial_load", [40.0, 125.0, 500.0])
def test_raceway_control_is_the_ball_kinematics(bearing, axial_load):
    """Jones' beta against the ball kinematics solved here: with the outer ring fixed and the inner
    ring at Omega, the cage speed w_c and the ball's angular velocity (w_r, w_z) in the plane of the
    bearing axis follow from rolling without slip at both contacts and no pivoting (the ball's
    angular velocity minus the race's has no component along the contact normal n) on the
    controlling race; the contact point's height along the ball's axis relative to the cage
    (w - w_c z) is s.  The controlling race is the one with the larger a E."""
    from faultgen.physics.bearing import hamrock_brewe

    b = get_bearing(bearing)
    rc = b.raceway_control(axial_load)
    alpha = rc["contact_angle"]
    assert alpha == b.axial_preload(axial_load)["contact_angle"]
    q = b.axial_preload(axial_load)["ball_load"]
    ae = {race: b.contact_ellipse(race, q)[0] * hamrock_brewe(*b.contact_curvatures(race))[1]
          for race in ("outer", "inner")}
    assert rc["control"] == max(ae, key=ae.get)
    r, rm, omega = b.ball_diameter / 2, b.pitch_diameter / 2, 100.0
    ca, sa = math.cos(alpha), math.sin(alpha)
    # unknowns (w_c, w_r, w_z); the surface speed of the ball at r n along the track: r (w_z ca - w_r sa)
    rows = [[rm, -r * sa, r * ca], [rm, r * sa, -r * ca]]   # outer contact: 0; inner: Omega (rm - r ca)
    rhs = [0.0, omega * (rm - r * ca)]
    if rc["control"] == "outer":
        rows.append([0.0, ca, sa]); rhs.append(0.0)              # w . n = 0 (outer ring fixed)
    else:
        rows.append([0.0, ca, sa]); rhs.append(omega * sa)       # (w - Omega z) . n = 0
    wc, wr, wz = np.linalg.solve(np.array(rows), np.array(rhs))
    rel = np.array([wr, wz - wc])                                # relative to the cage
    axis = rel / np.linalg.norm(rel) * np.sign(rel[1])           # pointing along +z
    beta = math.atan2(-axis[0], axis[1])
    assert rc["beta"] == pytest.approx(beta, rel=1e-9)
    assert rc["tilt"] == pytest.approx(r * float(np.dot([ca, sa], axis)), rel=1e-9)
    assert 0 < abs(rc["tilt"]) < r * sa
