"""Measurement chain: housing coupling, sensor resonance, background, slip, quantisation."""
import math

import numpy as np
import pytest
import scipy.signal as ssig

from faultgen.physics import sensors
from faultgen.errors import ParameterError
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import build_system, simulate


def test_sensor_resonance_closed_form():
    fs, fn, z = 100000.0, 5000.0, 0.05
    w = 2 * math.pi * fn
    b, a = sensors._prewarped_bilinear([2 * z * w, w * w], [1.0, 2 * z * w, w * w], fs, fn)
    f, h = ssig.freqz(b, a, worN=[100.0, fn, 10000.0], fs=fs)
    assert abs(h[0]) == pytest.approx(1.0, rel=1e-3)                        # rigid below resonance
    assert abs(h[1]) == pytest.approx(math.sqrt(1 + 4 * z * z) / (2 * z), rel=1e-6)  # exact at f_n
    r = 10000.0 / fn
    exact = math.sqrt((1 + (2 * z * r) ** 2) / ((1 - r * r) ** 2 + (2 * z * r) ** 2))
    assert abs(h[2]) == pytest.approx(exact, rel=0.15)                      # bilinear warps above f_n


def test_housing_carries_the_rotor_static_load():
    sc = Scenario(housing_mass=3.0, housing_frequency=1000.0, radial_load=200.0, duration=0.01)
    s = build_system(sc)
    k_h = 3.0 * (2 * math.pi * 1000.0) ** 2
    # vertical equilibrium of the housing: k_h y_h = -(m_h g + contact load from the shaft)
    total_right = -(s.M @ s.a_static)[s.n - 1]  # housing's own weight
    y_h = s.u0[s.n - 1]
    assert -k_h * y_h > total_right + 200.0  # the housing also carries the test-bearing load
    assert -k_h * y_h < total_right + 200.0 + 30.0  # ... and about half the rotor weight (26 N)


def test_accel_channel_only_with_housing_and_rings_at_sensor_resonance():
    base = Scenario(bearing="6205-2RS", rpm=1800, fs=20000.0, duration=0.5, settle_time=0.05, fault="outer",
                    defect_width=0.5e-3, defect_depth=0.2e-3)
    assert "accel" not in simulate(base).channels
    plain = simulate(base.replace(housing_mass=2.0)).channels["accel"]
    r = simulate(base.replace(housing_mass=2.0, sensor_frequency=4000.0, sensor_damping=0.03))
    a = r.channels["accel"]
    assert a.size == 10000
    f, p = ssig.welch(a, fs=r.fs, nperseg=2048)
    _, p0 = ssig.welch(plain, fs=r.fs, nperseg=2048)
    gain = p / p0
    k = np.argmin(abs(f - 4000.0))
    assert gain[k] > 0.5 * (1 / (2 * 0.03)) ** 2          # power gain ~ (1/2 zeta)^2 at f_n
    assert np.argmax(gain) in range(k - 2, k + 3)


def test_background_and_noise_levels():
    rng = np.random.default_rng(0)
    x = sensors.rig_background(200000, 20000.0, 1800.0, 3.0, rng)
    assert np.std(x) == pytest.approx(3.0, rel=0.05)
    f, p = ssig.welch(x, fs=20000.0, nperseg=8192)
    assert p[np.argmin(abs(f - 30.0))] > 10 * np.median(p[(f > 20) & (f < 200)])  # 1x shaft line


def test_quantisation_step():
    x = np.linspace(-1, 1, 1001)
    y = sensors.quantize(x, 8)
    step = 2 * 1.25 / 256
    assert np.max(np.abs(y - x)) <= step / 2 + 1e-12
    assert len(np.unique(y)) < 256


def test_slip_lowers_the_defect_rate():
    base = Scenario(bearing="6205-2RS", rpm=1800, fs=20000.0, duration=1.0, settle_time=0.05, fault="outer",
                    housing_mass=2.0, sensor_frequency=4000.0)
    bpfo = base.test_bearing().frequencies(1800)["bpfo"]
    from faultgen.analysis.features import envelope_spectrum

    for slip in (0.0, 0.03):
        r = simulate(base.replace(slip=slip))
        f, e = envelope_spectrum(r.channels["accel"][None, :], r.fs)
        sel = (f > 0.8 * bpfo) & (f < 1.2 * bpfo)
        peak = f[sel][np.argmax(e[0, sel])]
        assert peak == pytest.approx(bpfo * (1 - slip), abs=1.5)


def test_bad_chain_input():
    with pytest.raises(ParameterError, match="sensor_frequency"):
        Scenario(sensor_frequency=3000.0)  # no housing
    with pytest.raises(ParameterError, match="slip"):
        Scenario(slip=0.5)
    with pytest.raises(ParameterError, match="adc_bits"):
        Scenario(adc_bits=3.5)


def test_speed_fluctuation_modulates_the_defect_event_rate():
    from faultgen.physics.simulate import defect_events

    sc = Scenario(fault="outer", duration=1.0, speed_fluctuation=0.05, speed_fluctuation_hz=2.0, seed=1)
    s = build_system(sc)
    ev = defect_events(s, 0.0, 1.0)
    entries = ev[::2]  # entry, exit, entry, ... (spall narrower than the ball spacing)
    gaps = np.diff(entries)
    bpfo = sc.test_bearing().frequencies(sc.rpm)["bpfo"]
    assert np.mean(gaps) == pytest.approx(1 / bpfo, rel=0.01)
    assert gaps.max() / gaps.min() == pytest.approx(1.05 / 0.95, rel=0.02)
    steady = defect_events(build_system(sc.replace(speed_fluctuation=0.0)), 0.0, 1.0)[::2]
    assert np.ptp(np.diff(steady)) < 1e-9
