"""The paper's headline result (Fig. 5): BPFO and harmonics stand out for the defective bearing."""
import numpy as np
import pytest

from faultgen.physics.plots import amplitude_spectrum
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import simulate


@pytest.fixture(scope="module")
def pair():
    base = Scenario(rpm=1500.0, duration=1.0, fs=20000.0)
    return simulate(base), simulate(base.replace(fault="outer"))


def _peak(f, a, f0, tol=1.0):
    return a[np.abs(f - f0) <= tol].max()


def test_bpfo_value(pair):
    healthy, defect = pair
    assert defect.meta["bpfo_hz"] == pytest.approx(89.5, abs=0.1)


@pytest.mark.parametrize("channel", ["y", "ay"])
def test_bpfo_harmonics_above_healthy(pair, channel):
    # vertical = load direction, where the spall at the bottom of the outer race acts
    healthy, defect = pair
    f, ah = amplitude_spectrum(healthy.channels[channel], healthy.fs)
    _, ad = amplitude_spectrum(defect.channels[channel], defect.fs)
    bpfo = defect.meta["bpfo_hz"]
    for k in range(2, 6):
        assert _peak(f, ad, k * bpfo) > 3 * _peak(f, ah, k * bpfo), f"{k} x BPFO"
    if channel != "y":
        return  # acceleration of impacts is broadband: the low harmonics do not stand out of it
    # and the harmonics are spectral peaks of the defective response, not background
    for k in range(1, 6):
        band = (np.abs(f - k * bpfo) > 5) & (np.abs(f - k * bpfo) < 40)
        assert _peak(f, ad, k * bpfo) > 10 * np.median(ad[band])


def test_horizontal_harmonics_raised_less(pair):
    # horizontally the healthy bearing already shows BPFO (varying compliance, balls passing the
    # load zone); the bottom spall still raises at least two of the 2..5 x BPFO harmonics 2x
    healthy, defect = pair
    f, ah = amplitude_spectrum(healthy.channels["x"], healthy.fs)
    _, ad = amplitude_spectrum(defect.channels["x"], defect.fs)
    bpfo = defect.meta["bpfo_hz"]
    ratios = [_peak(f, ad, k * bpfo) / _peak(f, ah, k * bpfo) for k in range(2, 6)]
    assert sum(r > 2 for r in ratios) >= 2


def test_shaft_frequency_in_both(pair):
    for rec in pair:
        f, a = amplitude_spectrum(rec.channels["x"], rec.fs)
        band = (np.abs(f - 25.0) > 3) & (np.abs(f - 25.0) < 15)
        assert _peak(f, a, 25.0) > 10 * np.median(a[band])


def test_defect_raises_overall_amplitude(pair):
    # paper: "the overall amplitudes ... for defect bearing are higher than those with healthy one"
    healthy, defect = pair
    assert np.ptp(defect.channels["y"]) > 1.5 * np.ptp(healthy.channels["y"])
    assert np.std(defect.channels["ay"]) > 1.5 * np.std(healthy.channels["ay"])


def test_output_is_after_settle_and_at_fs(pair):
    healthy, _ = pair
    assert healthy.n_samples == 20000
    assert set(healthy.channels) == {"x", "y", "ax", "ay"}
    # static sag: test bearing sits below the centre by about clearance + Hertz deflection
    assert -15e-6 < healthy.channels["y"].mean() < -10e-6
