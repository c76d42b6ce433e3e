"""Fault visibility measures against closed forms and synthetic signals of known content."""
from __future__ import annotations

import math

import numpy as np
import pytest

from faultgen.analysis.visibility import envelope_prominence_db, fault_visibility, load_drop_fraction

FS = 20000


def _impacts(rate, amp, seed=0, n=FS):
    """Impacts at ``rate`` Hz ringing a 3 kHz resonance, in unit white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    x = np.zeros(n)
    x[(np.arange(0, n / FS, 1 / rate) * FS).astype(int)] = amp
    ring = np.exp(-800 * t[:200]) * np.sin(2 * np.pi * 3000 * t[:200])
    return np.convolve(x, ring)[:n] + rng.standard_normal(n)


def test_noise_alone_is_near_the_3_db_bias():
    for seed in range(5):
        v = envelope_prominence_db(np.random.default_rng(seed).standard_normal(FS), FS, 107.0)
        assert 0.5 < v < 5.5


def test_prominence_grows_with_impact_amplitude_and_only_at_the_right_rate():
    vs = [envelope_prominence_db(_impacts(107.0, a), FS, 107.0) for a in (0.0, 3.0, 10.0, 30.0)]
    assert vs == sorted(vs) and vs[-1] > vs[0] + 15
    assert envelope_prominence_db(_impacts(107.0, 30.0), FS, 146.6) < 6  # another line: no signature


def test_fault_visibility_uses_each_kinds_line():
    fr = {"bpfo": 107.0, "bpfi": 162.0, "bsf": 70.0, "ftf": 11.9}
    x = _impacts(140.0, 30.0)  # 2 x BSF: a ball spall's line
    assert fault_visibility(x, FS, "ball", fr) > 15
    assert fault_visibility(x, FS, "outer", fr) < 6
    assert fault_visibility(x, FS, "ball+outer", fr) == pytest.approx(fault_visibility(x, FS, "ball", fr))
    assert math.isnan(fault_visibility(x, FS, "healthy", fr))


def test_load_drop_closed_form():
    assert load_drop_fraction(5e-6, 5e-6, 1e-3) == pytest.approx(1.0)          # most loaded ball unloads fully
    assert load_drop_fraction(-1e-6, 5e-6, 1e-3) == 0.0                        # outside the load zone
    assert load_drop_fraction(4e-6, 5e-6, 1e-6) == pytest.approx((8 - 3 ** 1.5) / 5 ** 1.5)
    assert load_drop_fraction(1e-6, -1e-6, 1e-3) == 0.0                        # no load at all


def test_bad_signal_is_an_error():
    with pytest.raises(ValueError):
        envelope_prominence_db(np.array([1.0, np.nan] * 20), FS, 100.0)
    with pytest.raises(ValueError):
        envelope_prominence_db(np.zeros(1000), 1000.0, 200.0)  # lines above Nyquist


def test_static_visibility_of_simulated_spalls():
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import build_system, static_visibility

    def vis(**kw):
        return static_visibility(build_system(Scenario(duration=0.05, settle_time=0.0, **kw)))

    assert vis(fault="outer") > 0.5                               # bottom: in the gravity load zone
    assert vis(fault="outer", defect_angle=math.radians(90)) == 0.0  # top: the balls there carry nothing
    assert vis(fault="inner") == pytest.approx(1.0)               # turns through the zone; 0.2 mm drop
    assert 0 < vis(fault="inner", inner_defect_width=0.05e-3) < 1  # a tiny drop: a share of the load
    assert math.isnan(vis(fault="healthy")) and math.isnan(vis(fault="cage"))
    assert vis(fault="inner+outer", defect_angle=math.radians(90)) == pytest.approx(1.0)


def test_rotating_load_reaches_spalls_outside_the_static_zone():
    """A load rotating at the shaft rate sweeps the load zone round the race once per turn: a side
    spall that gravity alone never loads becomes visible, more so the larger the ratio; a spall in
    the static zone stays visible; without rotating forces the sweep is the static equilibrium."""
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import build_system, static_visibility

    def vis(**kw):
        sc = Scenario(duration=0.05, settle_time=0.0, fault="outer", radial_load=200.0, **kw)
        return static_visibility(build_system(sc))

    side = math.radians(330.0)  # 60 deg from the bottom: beyond the gravity load zone's edge
    assert vis(defect_angle=side, disk_eccentricity=0.0) == 0.0
    v = [vis(defect_angle=side, rotating_load_ratio=r) for r in (0.3, 0.6, 1.0)]
    assert 0.0 < v[0] < v[1] < v[2] <= 1.0
    assert vis(rotating_load_ratio=1.0) > 0.5          # bottom spall: still in the load zone
    assert vis(defect_angle=math.radians(90), rotating_load_ratio=0.5) == 0.0  # never reached upwards


def test_axial_preload_loads_spalls_all_round_the_race():
    """An axial preload (wave spring) keeps every ball loaded: spalls at 3:00 and 12:00, which the
    gravity load alone never reaches, become visible; the bottom spall stays visible; zero preload
    is the clearance bearing (its record keeps the catalog clearance)."""
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import build_system, static_visibility

    def sysa(**kw):
        return build_system(Scenario(duration=0.05, settle_time=0.0, fault="outer", radial_load=50.0,
                                     disk_eccentricity=0.0, **kw))

    for ang in (0.0, 90.0):
        assert static_visibility(sysa(defect_angle=math.radians(ang))) == 0.0
        v = [static_visibility(sysa(defect_angle=math.radians(ang), axial_preload=f)) for f in (50.0, 150.0, 400.0)]
        assert all(0.0 < x <= 1.0 for x in v), (ang, v)
        assert v == sorted(v), (ang, v)  # more preload: the top ball keeps more of its load
    assert static_visibility(sysa(axial_preload=150.0)) > 0.9
    s0, s1 = sysa(), sysa(axial_preload=150.0)
    assert s0.bearings["cr"][1] == pytest.approx(Scenario().test_bearing().clearance) and s1.bearings["cr"][1] < 0
    assert s1.bearings["cr"][0] == s1.bearings["cr"][1]  # both bearings carry the spring's force



def test_rotating_load_response_linearization_and_dynamics():
    """The rotating load at the test bearing: (1) its quasi-static response ``sysa.u_rot`` (linearized
    about the equilibrium) equals the nonlinear equilibrium with the force frozen at shaft angle 0 and
    90 deg, to 2 %, for a small load; (2) far below the first critical speed the simulated 1x motion of
    the test-bearing station has the force's phase (x ~ cos, y ~ sin of the shaft angle, within 10 deg)
    and the quasi-static amplitude within 30 % (the balls' passage varies the bearing stiffness over a
    turn, so the time-averaged compliance differs from the snapshot at t = 0: 15-18 % here)."""
    import dataclasses

    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import build_system, simulate, static_equilibrium

    rpm, fs = 120.0, 2000.0
    sc = Scenario(fault="healthy", rpm=rpm, radial_load=200.0, rotating_load_ratio=0.01, disk_eccentricity=0.0,
                  duration=1.0, settle_time=0.5, fs=fs, seed=3)
    sysa = build_system(sc)
    for k, a in enumerate((sysa.a_cos, sysa.a_sin)):
        du = static_equilibrium(dataclasses.replace(sysa, a_static=sysa.a_static + a)) - sysa.u0
        i = int(np.argmax(np.abs(sysa.u_rot[k])))
        assert du[i] == pytest.approx(sysa.u_rot[k][i], rel=0.02)
    rec = simulate(sc, channels=["x", "y"])
    t = np.arange(len(rec.channels["x"])) / fs
    e = np.exp(-2j * math.pi * rpm / 60 * t)
    for c, k, phase in (("x", 0, 0.0), ("y", 1, -90.0)):
        x = np.asarray(rec.channels[c])
        amp = 2 * np.mean((x - x.mean()) * e)  # complex 1x amplitude: A cos(wt + p) -> A e^{ip}
        quasi = sysa.u_rot[k][int(sysa.out_dofs[sysa.out_names.index(c)])]
        assert abs(np.degrees(np.angle(amp)) - phase) < 10.0, (c, amp)
        assert abs(abs(amp) - abs(quasi)) < 0.3 * abs(quasi), (c, amp, quasi)


def test_recordings_start_on_the_rotating_force_orbit():
    """simulate() starts from the static equilibrium plus the steady harmonic response to the
    rotating forces (start_state): the first shaft turn already matches a turn 0.2 s later (the
    linearized orbit; the contacts are nonlinear), where a start from the static equilibrium steps
    the force on; and a draw whose 1.4 kN rotating load stepped onto a light station diverged within
    1 ms now integrates."""
    from faultgen.errors import SimulationError
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import build_system, integrate, start_state

    sc = Scenario(fault="healthy", radial_load=200.0, rotating_load_ratio=0.8, housing_mass=1.0,
                  housing_frequency=600.0, rpm=1800.0, settle_time=0.0, duration=0.3)
    s = build_system(sc)
    fs = 40000.0
    turn = 2 * math.pi / s.omega
    i0, m = int(round(int(0.2 / turn) * turn * fs)), int(turn * fs)
    err = {}
    for name, y0 in (("orbit", start_state(s)), ("static", None)):
        d = integrate(s, sc, t_start=0.0, t_stop=0.3, fs_int=fs, y0=y0).disp
        err[name] = np.max(np.abs(d[:, :m] - d[:, i0:i0 + m]), axis=1) / np.ptp(d[:, i0:i0 + m], axis=1)
    assert np.all(err["orbit"] < 0.08), err
    assert err["static"][0] > 5 * err["orbit"][0], err
    assert np.allclose(start_state(build_system(Scenario(disk_eccentricity=0.0)))[s.n:], 0.0)  # no rotating force
    hard = Scenario(fault="outer", bearing="paper", rpm=2707.5, radial_load=1680.7, clearance=1.96e-6,
                    defect_width=2.666e-3, defect_depth=0.647e-3, defect_angle=math.radians(325.7),
                    housing_mass=0.78, housing_frequency=547.1, sensor_frequency=13173.0, rotating_load_ratio=0.848,
                    disk_eccentricity=3.58e-6, damping_ratio=0.0373, contact_damping=7.6, slip=0.0148,
                    settle_time=0.0, duration=0.01, fs=12000.0)
    h = build_system(hard)
    with pytest.raises(SimulationError, match="diverged"):
        integrate(h, hard, t_start=0.0, t_stop=0.01, fs_int=48000.0)
    d = integrate(h, hard, t_start=0.0, t_stop=0.01, fs_int=48000.0, y0=start_state(h)).disp
    assert np.all(np.isfinite(d)) and np.max(np.abs(d)) < 1e-3
