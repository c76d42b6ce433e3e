"""A recorded healthy signal of the target machine as the rig background (recorded_background_gain):
the segment against its closed form, the simulated chain plus the segment against the simulation
without any background, the recipe's checks (healthy only, long enough, named once), the same bytes
whatever the number of workers, the calibration fragment that carries it, and the evaluation that
scores only the part of the recording no model has seen."""
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from faultgen.cli import main
from faultgen.dataset.generate import generate
from faultgen.dataset.recipe import Recipe
from faultgen.errors import ParameterError
from faultgen.io.parquet import read_rows, write_rows
from faultgen.physics import sensors
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import simulate
from faultgen.realdata.calibrate import calibrate

FS_REC = 48000.0


def _sine(f0, seconds, fs=FS_REC, phase=0.3):
    t = np.arange(int(seconds * fs)) / fs
    return np.sin(2 * np.pi * f0 * t + phase)


@pytest.mark.parametrize("fs", [12000.0, 25600.0])
@pytest.mark.parametrize("offset", [0.0, 0.37, 1.0])
def test_segment_is_the_recorded_sine_at_the_new_rate(fs, offset):
    """A 900 Hz sine recorded at 48 kHz, resampled to fs: the segment is the same sine sampled at fs
    from the start the offset gives (start = margin + offset x free room, in recorded samples), to
    2e-3 of its amplitude (the Kaiser FIR's pass-band ripple); the mean is removed."""
    from fractions import Fraction

    x = _sine(900.0, 2.0)
    n = int(fs * 0.5)
    seg = sensors.recorded_segment(x, FS_REC, n, fs, offset)
    r = Fraction(fs / FS_REC).limit_denominator(1000)
    need = -(-n * r.denominator // r.numerator)
    margin = sensors.SEGMENT_MARGIN * r.denominator
    start = margin + int(offset * (x.size - need - 2 * margin))
    t = start / FS_REC + np.arange(n) / fs
    ref = np.sin(2 * np.pi * 900.0 * t + 0.3)
    assert seg.size == n
    assert abs(seg.mean()) < 1e-12
    assert np.max(np.abs(seg - (ref - ref.mean()))) < 2e-3
    assert np.max(np.abs(seg - (np.roll(ref, 3) - ref.mean()))) > 0.1  # a 3-sample shift would fail


def test_segment_at_the_recorded_rate_is_a_slice_and_never_wraps():
    x = np.random.default_rng(0).normal(size=1000)
    seg = sensors.recorded_segment(x, 1000.0, 400, 1000.0, 0.5)
    np.testing.assert_array_equal(seg, x[300:700] - x[300:700].mean())
    with pytest.raises(ValueError, match="holds 1.000 s"):
        sensors.recorded_segment(x, 1000.0, 1001, 1000.0, 0.0)
    with pytest.raises(ValueError, match="offset"):
        sensors.recorded_segment(x, 1000.0, 10, 1000.0, 1.5)


def _scenario(**kw):
    base = dict(bearing="6205-2RS", rpm=1796.0, fault="outer", defect_width=0.5e-3, defect_depth=0.1e-3,
                housing_mass=2.0, housing_frequency=1500.0, sensor_frequency=4000.0, sensor_damping=0.04,
                radial_load=200.0, fs=12000.0, duration=0.3, settle_time=0.05, seed=5)
    base.update(kw)
    return Scenario(**base)


def test_recorded_background_replaces_the_synthetic_one_and_adds_to_the_chain():
    """accel(gain g) = accel(no background, no sensor noise) + g x the segment, to rounding: the
    synthetic background and noise of the scenario are left out, the bearing's chain is unchanged."""
    bg = (np.random.default_rng(1).normal(0.0, 0.7, int(FS_REC * 1.5)), FS_REC)
    with_rec = _scenario(background_rms=0.5, accel_noise_rms=0.05, recorded_background_gain=1.7,
                         recorded_background_offset=0.4)
    plain = _scenario(background_rms=0.0, accel_noise_rms=0.0)
    a = simulate(with_rec, channels=["accel"], background=bg).channels["accel"]
    b = simulate(plain, channels=["accel"]).channels["accel"]
    seg = sensors.recorded_segment(bg[0], FS_REC, b.size, 12000.0, 0.4)
    np.testing.assert_allclose(a, b + 1.7 * seg, rtol=0, atol=1e-12 * np.max(np.abs(a)))
    assert np.std(a - b) == pytest.approx(1.7 * np.std(seg), rel=1e-9)


def test_no_gain_means_the_same_bytes_and_a_gain_needs_a_recording():
    sc = _scenario(background_rms=0.5, accel_noise_rms=0.05, adc_bits=16)
    bg = (np.ones(100000), FS_REC)
    a = simulate(sc, channels=["accel"]).channels["accel"]
    assert simulate(sc, channels=["accel"], background=bg).channels["accel"].tobytes() == a.tobytes()
    with pytest.raises(ParameterError, match="recorded_background_gain"):
        simulate(replace(sc, recorded_background_gain=1.0), channels=["accel"])
    with pytest.raises(ParameterError, match="^duration"):
        simulate(replace(sc, recorded_background_gain=1.0), channels=["accel"], background=(np.ones(1000), FS_REC))
    with pytest.raises(ParameterError, match="housing"):
        Scenario(recorded_background_gain=1.0)


# -- recipes --------------------------------------------------------------------------------------------
def _healthy_parquet(path, seconds=1.5, fault="healthy", seed=0, recording_id="machine-healthy", fs=FS_REC):
    x = np.random.default_rng(seed).normal(0.0, 0.7, int(fs * seconds))
    write_rows([{"recording_id": recording_id, "fault": fault, "label": 0 if fault == "healthy" else 1,
                 "fs": fs, "rpm": 1796.0, "bearing": "6205-2RS", "accel": x}], path)
    return path


RECIPE = """[dataset]
name = "rb"
recordings = 6
healthy_fraction = 0.5
duration = 0.25
settle_time = 0.05
fs = 12000.0
window = 1024
shard_size = 3
seed = 3
channels = ["accel"]
{extra}
[parameters]
fs = {{ dist = "choice", values = [12000.0, 25600.0] }}
bearing = "6205-2RS"
rpm = 1796
radial_load = 200
housing_mass = 2
sensor_frequency = 4000
background_rms = 0.4
defect_width_mm = 0.5
recorded_background_gain = {{ dist = "choice", values = [0.0, 1.0] }}
recorded_background_offset = {{ dist = "uniform", low = 0.0, high = 1.0 }}
"""


def _recipe(tmp_path, extra='background_recording = "h.parquet"'):
    p = tmp_path / "r.toml"
    p.write_text(RECIPE.format(extra=extra))
    return p


def test_recipe_resolves_the_recording_and_its_bytes_are_in_the_fingerprint(tmp_path):
    _healthy_parquet(tmp_path / "h.parquet")
    r = Recipe.load(_recipe(tmp_path))
    assert r.dataset["background_recording"] == str((tmp_path / "h.parquet").resolve())
    values, fs = r.background()
    assert fs == FS_REC and values.size == int(FS_REC * 1.5)
    fp = r.fingerprint()
    _healthy_parquet(tmp_path / "h.parquet", seed=1)  # the same path, other bytes
    assert Recipe.load(_recipe(tmp_path)).fingerprint() != fp
    half = Recipe.load(_recipe(tmp_path, 'background_recording = "h.parquet"\nbackground_span = [0.5, 1.0]'))
    assert half.background()[0].size == int(FS_REC * 1.5) // 2
    # a recipe without a recorded background keeps its keys (and so its fingerprint)
    plain = Recipe.from_dict({"dataset": {"channels": ["accel"]}, "parameters": {"housing_mass": 2.0}})
    assert not {"background_recording", "background_span"} & set(plain.to_dict()["dataset"])


@pytest.mark.parametrize("extra, field", [
    ("", "parameters.recorded_background_gain"),
    ('background_recording = "missing.parquet"', "dataset.background_recording"),
    ('background_recording = "f.parquet"', "dataset.background_recording"),
    ('background_recording = "h.parquet"\nbackground_span = [0.0, 0.1]', "dataset.background_span"),
    ('background_recording = "h.parquet"\nbackground_span = [0.6, 0.2]', "dataset.background_span"),
    ('background_span = [0.0, 0.5]', "dataset.background_span"),
    ('background_recording = "h.parquet"\nbackground_span = "all"', "dataset.background_span"),
    ('background_recording = "low.parquet"', "dataset.background_recording"),
])
def test_bad_background_is_one_line_exit_2_nothing_written(tmp_path, capsys, extra, field):
    _healthy_parquet(tmp_path / "h.parquet")
    _healthy_parquet(tmp_path / "f.parquet", fault="outer")  # a fault recording is never a background
    _healthy_parquet(tmp_path / "low.parquet", fs=20000.0)  # below the recipe's 25.6 kHz recordings
    out = tmp_path / "out"
    capsys.readouterr()
    assert main(["generate", str(_recipe(tmp_path, extra)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"faultgen generate: error: {field} "), err
    assert not out.exists()


def test_same_bytes_with_one_and_two_workers(tmp_path):
    _healthy_parquet(tmp_path / "h.parquet")
    r = Recipe.load(_recipe(tmp_path))
    m1 = generate(r, tmp_path / "d1", jobs=1, progress=False)
    m2 = generate(r, tmp_path / "d2", jobs=2, progress=False)
    files = sorted(p.name for p in (tmp_path / "d1" / "data").glob("*.parquet"))
    assert files and files == sorted(p.name for p in (tmp_path / "d2" / "data").glob("*.parquet"))
    for f in files:
        assert (tmp_path / "d1" / "data" / f).read_bytes() == (tmp_path / "d2" / "data" / f).read_bytes()
    rows = [row for f in files for row in read_rows(tmp_path / "d1" / "data" / f)]
    gains = {row["recorded_background_gain"] for row in rows}
    assert gains == {0.0, 1.0}, gains  # both kinds of background drawn (seed 3)
    assert m1["recipe_fingerprint"] == m2["recipe_fingerprint"]


def test_calibration_carries_the_recording_relative_to_itself(tmp_path):
    """`faultgen calibrate --background-share 0.5 --background-span 0,0.5` writes the recording's
    path relative to the fragment, its span and the share; a recipe elsewhere that includes the
    fragment finds the recording, and draws a recorded background in about half its recordings."""
    sc = _scenario(fault="healthy", background_rms=0.5, accel_noise_rms=0.05, duration=3.0, fs=48000.0,
                   sensor_frequency=5000.0)
    row = simulate(sc, recording_id="machine-healthy").to_row()
    (tmp_path / "rec").mkdir()
    write_rows([row], tmp_path / "rec" / "h.parquet")
    (tmp_path / "rig").mkdir()
    rig = tmp_path / "rig" / "rig.toml"
    calibrate(tmp_path / "rec" / "h.parquet", rig, fs=12000.0, background_share=0.5, background_span=(0.0, 0.5))
    frag = tomllib.loads(rig.read_text())
    assert frag["calibration"]["background_recording"] == "../rec/h.parquet"
    assert frag["calibration"]["background_span"] == [0.0, 0.5]
    assert frag["parameters"]["recorded_background_gain"]["weights"] == [0.5, 0.5]
    (tmp_path / "recipes").mkdir()
    p = tmp_path / "recipes" / "r.toml"
    p.write_text('[dataset]\ncalibration = "../rig/rig.toml"\nchannels = ["accel"]\nduration = 1.0\n'
                 'fs = 12000.0\n[parameters]\nbearing = "6205-2RS"\nhousing_mass = 2.0\n')
    r = Recipe.load(p)
    assert r.dataset["background_recording"] == str((tmp_path / "rec" / "h.parquet").resolve())
    assert r.background()[0].size == np.asarray(row["accel"]).size // 2
    drawn = [r.scenario(i, "healthy")[0].recorded_background_gain for i in range(200)]
    assert 0.4 < np.mean(drawn) < 0.6
    # the recipe and the fragment may not both name it
    p.write_text(p.read_text().replace("[dataset]\n", '[dataset]\nbackground_recording = "x.parquet"\n'))
    with pytest.raises(ParameterError, match="dataset.background_recording"):
        Recipe.load(p)
    for kw, field in ((dict(background_share=1.5), "background_share"),
                      (dict(background_share=0.5, background_span=(0.5, 0.5)), "background_span")):
        with pytest.raises(ParameterError, match=field):
            calibrate(tmp_path / "rec" / "h.parquet", tmp_path / "rig" / "bad.toml", **kw)
    assert not (tmp_path / "rig" / "bad.toml").exists()
