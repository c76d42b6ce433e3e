"""Shaft speed from the record (faultgen.analysis.speed) and its use by the models (--refine-speed)."""
from __future__ import annotations

import numpy as np
import pytest

from faultgen.analysis.speed import MIN_PROMINENCE, shaft_speed
from faultgen.errors import ParameterError


def _harmonics(rpm, fs=12000.0, duration=1.0, noise=1.0, seed=0, amps=(1.0, 0.6, 0.3, 0.3, 0.2, 0.2, 0.1, 0.1)):
    """Shaft harmonics of ``rpm`` (random phases) in white noise of RMS ``noise``."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(fs * duration)) / fs
    fr = rpm / 60.0
    x = sum(a * np.sin(2 * np.pi * k * fr * t + rng.uniform(0, 2 * np.pi)) for k, a in enumerate(amps, 1))
    return x + noise * rng.standard_normal(t.size)


@pytest.mark.parametrize("true_rpm, given_rpm, fs, duration", [
    (1750.0, 1800.0, 12000.0, 1.0),    # nameplate (synchronous) speed, 2.8 % slip
    (1797.0, 1797.0, 12000.0, 10.0),   # right speed given: stays
    (612.0, 600.0, 48000.0, 1.0),      # low speed, high rate
    (3500.0, 3410.0, 25600.0, 0.34),   # one short window
])
def test_finds_the_shaft_harmonics_near_the_given_speed(true_rpm, given_rpm, fs, duration):
    x = _harmonics(true_rpm, fs, duration)
    est = shaft_speed(x, fs, given_rpm)
    assert est.refined and est.prominence >= MIN_PROMINENCE
    resolution = fs / x.size / (8 * true_rpm / 60.0)  # one bin at the 8th harmonic, relative
    assert abs(est.rpm / true_rpm - 1) <= max(resolution, 2e-4)
    assert est.factor == pytest.approx(est.rpm / given_rpm)
    # unit- and gain-free
    assert shaft_speed(1e3 * x, fs, given_rpm).rpm == est.rpm


@pytest.mark.parametrize("fs, n, rpm", [(12000.0, 12000, 1800.0), (12000.0, 4096, 3600.0), (48000.0, 48000, 600.0),
                                        (12000.0, 120000, 1797.0), (48828.0, 146484, 1500.0)])
def test_gaussian_noise_is_never_refined(fs, n, rpm):
    """No shaft lines: the best score of white noise stays below the acceptance level, the given
    speed is returned unchanged (30 records per case; the module doc's bound 0.69 is over 200)."""
    rng = np.random.default_rng(int(n))
    for _ in range(30):
        est = shaft_speed(rng.standard_normal(n), fs, rpm)
        assert not est.refined and est.rpm == rpm and est.factor == 1.0
        assert est.prominence < 0.75


def test_the_search_stays_within_max_error():
    """Harmonics 8 % off with a 5 % search: not found (no score at the true speed), never outside."""
    x = _harmonics(1800.0 * 1.08, noise=0.2)
    est = shaft_speed(x, 12000.0, 1800.0, max_error=0.05)
    assert abs(est.factor - 1) <= 0.05 + 1e-12
    assert shaft_speed(x, 12000.0, 1800.0, max_error=0.1).rpm == pytest.approx(1800.0 * 1.08, rel=1e-3)


@pytest.mark.parametrize("kw, field", [({"fs": 0.0}, "fs"), ({"rpm": -5.0}, "rpm"), ({"rpm": float("nan")}, "rpm"),
                                       ({"max_error": 0.5}, "max_error"), ({"n_harmonics": 0}, "n_harmonics"),
                                       ({"rpm": 90000.0}, "rpm"), ({"x": np.zeros(10)}, "x")])
def test_bad_input_names_the_field(kw, field):
    args = {"x": _harmonics(1800.0), "fs": 12000.0, "rpm": 1800.0, **kw}
    with pytest.raises(ParameterError, match=field):
        shaft_speed(**args)


def test_a_simulated_machine_with_the_nameplate_speed():
    """The full model (bearing, housing, chain, rig background with shaft harmonics 1-5x) at 1750 rpm,
    given 1800 (2.9 % off): the refined speed is within 0.5 % of the simulated one (1 s: 1 Hz bins)."""
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import simulate

    sc = Scenario(bearing="6205-2RS", rpm=1750.0, fs=12000.0, duration=1.0, housing_mass=2.0, housing_frequency=1500.0,
                  radial_load=200.0, settle_time=0.05, background_rms=0.7, background_harmonic_share=0.3, seed=3)
    rec = simulate(sc, recording_id="h").to_row()
    est = shaft_speed(np.asarray(rec["accel"], float), 12000.0, 1800.0)
    assert est.refined
    assert est.rpm == pytest.approx(1750.0, rel=5e-3)


# -- models: a batch, predict, the real-data evaluation -----------------------------------------------------
def _batch(true_rpms, given_rpms, fs=12000.0):
    import pandas as pd

    from models.data import RowBatch

    meta = pd.DataFrame({"recording_id": [f"r{i}" for i in range(len(true_rpms))], "fs": fs, "rpm": given_rpms,
                         "bpfo_hz": [3.5848 * r / 60.0 for r in given_rpms]})
    sig = [_harmonics(r, fs, seed=i).astype(np.float32) for i, r in enumerate(true_rpms)]
    return RowBatch(meta, sig, "accel")


def test_refine_speed_of_a_batch_keeps_the_orders_and_the_given_speed():
    from models.data import refine_speed

    true = [1750.0, 1200.0, 2900.0]
    given = [1800.0, 1180.0, float("nan")]
    b = refine_speed(_batch(true, given), 0.05)
    m = b.meta
    assert m["rpm"].iloc[0] == pytest.approx(1750.0, rel=1e-3) and m["rpm"].iloc[1] == pytest.approx(1200.0, rel=1e-3)
    assert m["rpm_given"].tolist()[:2] == given[:2] and m["speed_refined"].tolist() == [True, True, False]
    np.testing.assert_allclose(m["bpfo_hz"][:2] / (m["rpm"][:2] / 60.0), 3.5848, rtol=1e-12)  # orders stay
    assert np.isnan(m["rpm"].iloc[2])  # no speed given: left for the models to refuse
    with pytest.raises(ParameterError, match="refine_speed"):
        refine_speed(_batch(true, given), 0.5)


def test_predict_and_the_real_evaluation_refuse_a_bad_refine_speed_in_one_line(tmp_path, capsys):
    from faultgen.cli import main

    assert main(["predict", "--model", str(tmp_path / "nope"), "--input", str(tmp_path / "x.parquet"),
                 "--refine-speed", "0.5"]) == 2
    err = capsys.readouterr().err.strip()
    assert "refine_speed" in err and len(err.splitlines()) == 1
    (tmp_path / "real").mkdir()
    assert main(["sim2real-eval", "--run", str(tmp_path / "run"), "--realdata", str(tmp_path / "real"),
                 "--refine-speed", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "refine_speed" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "run").exists()
