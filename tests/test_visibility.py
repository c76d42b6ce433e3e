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
