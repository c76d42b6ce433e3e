"""The outer ring's n = 2 ovalization pair (``outer_ring_mode = 'free_ring'``): the free-ring
constants against the ring's strain and kinetic energies, the ball loads' projection against a sum
written here, and the numba core against scipy's DOP853 on the independent numpy model (which
writes the ring's displacement in complex form)."""
import math

import numpy as np
import pytest

from conftest import reference_solution, rel_err  # tests/ is on sys.path (pytest rootdir conftest)
from faultgen import core
from faultgen.errors import ParameterError
from faultgen.physics.bearing import OUTER_RING_SECTION, STEEL_RHO, get_bearing, ovalization_mode
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import bearing_record, build_system, integrate

FS_INT = 40000.0
T = 0.02
W = 0.533e-3  # CWRU's 0.021 in
H = 0.28e-3


@pytest.mark.parametrize("name", sorted(OUTER_RING_SECTION))
def test_ovalization_mode_from_the_ring_energies(name):
    """k_2 = pi E I (n^2 - 1)^2 / R^3 (bending energy (E I / 2 R^3) int (w'' + w)^2 dtheta of
    w = q cos 2 theta) and m_2 = (ring mass / 2) (1 + 1/n^2) (kinetic energy of w and of the
    inextensional v = -(q/2) sin 2 theta); f_2 = sqrt(k_2 / m_2) / 2 pi, 6205: 2.60 kHz."""
    b = get_bearing(name)
    d_out, width = OUTER_RING_SECTION[name]
    r_o = b.outer_race_diameter / 2
    h = d_out / 2 - r_o
    radius = (d_out + 2 * r_o) / 4
    inertia = width * h ** 3 / 12
    ring_mass = 2 * math.pi * radius * width * h * STEEL_RHO
    f, m, k = ovalization_mode(b, 2)
    assert k == pytest.approx(math.pi * b.youngs_modulus * inertia * 9 / radius ** 3, rel=1e-12)
    assert m == pytest.approx(ring_mass / 2 * 1.25, rel=1e-12)
    assert f == pytest.approx(math.sqrt(k / m) / (2 * math.pi), rel=1e-12)
    if name == "6205-2RS":
        assert f == pytest.approx(2604.6, abs=0.5)


def test_ring_mode_needs_a_section():
    with pytest.raises(ParameterError, match="outer_ring_mode"):
        ovalization_mode(get_bearing("mfpt"))
    # the catalog type's section for a bearing whose clearance was changed
    sc = Scenario(bearing="6205-2RS", clearance=4e-6, housing_mass=2.0, outer_ring_mode="free_ring")
    assert sc.test_bearing().name == "custom"
    s1 = build_system(sc)
    rc = int(s1.bearings[1]["rc"])
    assert s1.M[rc, rc] == pytest.approx(ovalization_mode(sc.test_bearing(), catalog="6205-2RS")[1], rel=1e-12)
    assert s1.M[rc, rc] == pytest.approx(ovalization_mode(get_bearing("6205-2RS"))[1], rel=1e-3)


def test_rigid_ring_is_the_default():
    sc = Scenario(housing_mass=2.0)
    assert sc.outer_ring_mode == "rigid"
    s0 = build_system(sc)
    assert np.all(s0.bearings["rc"] == -1) and np.all(s0.bearings["rs"] == -1)
    s1 = build_system(sc.replace(outer_ring_mode="free_ring", bearing="6205-2RS"))
    assert s1.n == s0.n + 2
    rc, rs = int(s1.bearings[1]["rc"]), int(s1.bearings[1]["rs"])
    _, m, k = ovalization_mode(get_bearing("6205-2RS"))
    np.testing.assert_array_equal(s1.M[np.ix_([rc, rs], [rc, rs])], np.diag([m, m]))
    np.testing.assert_array_equal(s1.K[np.ix_([rc, rs], [rc, rs])], np.diag([k, k]))
    assert s1.out_names[-1] == "rc" and s1.out_dofs[-1] == rc


def _ring_system(b, lam):
    br = bearing_record(b, 0.0, 0.3, lam)[None]
    br["rc"], br["rs"] = 2, 3
    boff = (2 * math.pi * np.arange(b.n_balls) / b.n_balls)[None, :]
    return core.make_system(np.zeros((8, 4)), np.eye(4), br, boff, defects=np.zeros(0, core.DEFECT_DTYPE))


@pytest.mark.parametrize("lam", [0.0, 10.0])
def test_ring_force_is_the_projection_of_the_ball_loads(lam):
    """Each ball's deflection loses w(theta_j) = q_c cos 2 theta_j + q_s sin 2 theta_j (and its rate
    along the moving ball), and the pair is driven by sum Q_j (cos, sin) 2 theta_j: against the sums
    written here with the cage angle theta_j = theta0 + omega_c t + 2 pi j / Z."""
    b = get_bearing("6205-2RS")
    sy = _ring_system(b, lam)
    br = sy.bearings[0]
    t = 1.7e-3
    x, y, qc, qs = 2.5 * b.clearance, 0.6 * b.clearance, 0.8 * b.clearance, -0.5 * b.clearance
    vx, vy, vc, vs = 0.02, -0.015, 0.01, 0.03
    state = np.array([x, y, qc, qs, vx, vy, vc, vs])
    th = br["theta0"] + br["omega_c"] * t + 2 * math.pi * np.arange(b.n_balls) / b.n_balls
    w = qc * np.cos(2 * th) + qs * np.sin(2 * th)
    w_dot = vc * np.cos(2 * th) + vs * np.sin(2 * th) + br["omega_c"] * 2 * (qs * np.cos(2 * th) - qc * np.sin(2 * th))
    d = x * np.cos(th) + y * np.sin(th) - b.clearance - w
    dd = vx * np.cos(th) + vy * np.sin(th) + br["omega_c"] * (-x * np.sin(th) + y * np.cos(th)) - w_dot
    q = np.where(d > 0, b.load_deflection_constant * np.clip(d, 0, None) ** 1.5 * (1 + lam * dd), 0.0)
    q = np.clip(q, 0.0, None)
    assert np.count_nonzero(q) >= 3 and np.count_nonzero(q) < b.n_balls  # some balls lose contact
    fx, fy = core.bearing_force(0, t, t, 1.0, state, sy)
    fc, fs = core.ring_force(0, t, t, 1.0, state, sy)
    assert fx == pytest.approx(-np.sum(q * np.cos(th)), rel=1e-9)
    assert fy == pytest.approx(-np.sum(q * np.sin(th)), rel=1e-9)
    assert fc == pytest.approx(np.sum(q * np.cos(2 * th)), rel=1e-9)
    assert fs == pytest.approx(np.sum(q * np.sin(2 * th)), rel=1e-9)
    # the ring's displacement matters: with q_c = q_s = 0 the net force differs
    f0 = core.bearing_force(0, t, t, 1.0, np.array([x, y, 0.0, 0.0, vx, vy, 0.0, 0.0]), sy)
    assert abs(f0[0] - fx) > 1e-3 * abs(fx)


RING_CASES = {
    "outer-0.021-at-3": dict(fault="outer", defect_width=W, defect_depth=H, defect_angle=0.0),
    "outer-0.021-at-6": dict(fault="outer", defect_width=W, defect_depth=H, defect_angle=1.5 * math.pi),
    "inner-0.021": dict(fault="inner", inner_defect_width=W, inner_defect_depth=H),
}


@pytest.fixture(scope="module", params=list(RING_CASES))
def ring_case(request):
    sc = Scenario(settle_time=0.0, duration=T, bearing="6205-2RS", radial_load=20.0, axial_preload=125.0,
                  housing_mass=2.0, housing_coupling=0.2, outer_ring_mode="free_ring", **RING_CASES[request.param])
    sysa, ref = reference_solution(sc, T, FS_INT)
    return sc, sysa, ref


def test_ring_core_matches_dop853(ring_case):
    """The core integrates the ring's pair as solve_ivp does on the numpy model; the rigid ring is far
    off on the shared channels, and the notch moves the ring (q_c) by more than its static state."""
    sc, sysa, ref = ring_case
    tight = integrate(sysa, sc.replace(rtol=1e-9), t_start=0.0, t_stop=T, fs_int=FS_INT)
    err = rel_err(tight.disp, ref)
    assert err < 1e-5
    rigid = sc.replace(outer_ring_mode="rigid", rtol=1e-9)
    r = integrate(build_system(rigid), rigid, t_start=0.0, t_stop=T, fs_int=FS_INT)
    assert rel_err(r.disp, ref[:r.disp.shape[0]]) > 100 * err
    rc = ref[list(sysa.out_names).index("rc")]
    assert np.ptp(rc[len(rc) // 4:]) > 0.1 * abs(sysa.u0[sysa.bearings[1]["rc"]])
