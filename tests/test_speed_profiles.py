"""Speed profiles (ramp, steps, file): phi(t), the kernel against solve_ivp on a ramp, the
tachometer, order tracking, the constant-speed bytes, validation and dataset determinism."""
import hashlib
import math

import numpy as np
import pytest
from scipy.integrate import quad

from faultgen import core
from faultgen.analysis import orders
from faultgen.cli import main
from faultgen.dataset.generate import generate
from faultgen.dataset.recipe import Recipe
from faultgen.errors import ParameterError
from faultgen.physics import profiles
from faultgen.physics.reference import reference_events, solve_reference
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import (build_system, defect_events, integrate, inverse_rotation_time, rotation_time,
                                       simulate)

#: sha256 of the x, y, ax, ay float64 bytes of Scenario(fault="outer", duration=0.05, seed=3): the
#: constant-speed path must keep them.  Made by the code before speed tables existed (a git worktree
#: of that commit), and again once the static equilibrium became Newton's method (decision 0061: the
#: start state's last bits moved, speed tables untouched).
CONSTANT_SPEED_SHA256 = "49381d238c76b52a06de5c51cd2a028c76490afdc348e598eacd742a8250664e"


def _profile_file(tmp_path, text):
    p = tmp_path / "profile.csv"
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("kind", ["ramp", "steps", "file"])
def test_phi_is_the_integral_of_the_speed(kind, tmp_path):
    path = _profile_file(tmp_path, "time_s,rpm\n0.0,900\n0.1,2400\n0.25,2400\n0.3,1200\n")
    sc = Scenario(speed_profile=kind, rpm=900.0, rpm_end=2400.0, speed_steps=3, duration=0.3, settle_time=0.05,
                  speed_profile_file=path)
    fm = build_system(sc).fm
    times, rpm = profiles.profile_table(sc)
    t = np.linspace(0.0, 0.4, 57)
    ph = rotation_time(t, fm)
    for ti, pi in zip(t, ph):  # numerical integral of the linear interpolation of the knots
        num, _ = quad(lambda s: np.interp(s, times, rpm / sc.rpm), 0.0, ti, points=list(times), limit=200,
                      epsabs=1e-14)
        assert pi == pytest.approx(num, rel=1e-12, abs=1e-14)
        # the core's compiled phi (and phi') is the same closed form
        kp, ks = core.rotation_time(float(ti), fm)
        assert kp == pytest.approx(pi, rel=1e-14, abs=1e-16)
        assert ks == pytest.approx(np.interp(ti, times, rpm / sc.rpm), rel=1e-12)
    assert np.allclose(inverse_rotation_time(ph, fm), t, rtol=0, atol=1e-13)
    assert profiles.table_phase(0.0, fm)[0] == 0.0


def test_ramp_kernel_matches_solve_ivp_reference():
    # a steep ramp 1200 -> 3000 rpm in 20 ms with an outer and an inner spall: events in rotation
    # time, imbalance ~ speed^2; the reference integrates the speed numerically (solve_ivp)
    fs, T = 40000.0, 0.02
    sc = Scenario(fault="inner+outer", settle_time=0.0, duration=T, speed_profile="ramp", rpm=1200.0, rpm_end=3000.0,
                  seed=2)
    sysa = build_system(sc)
    te = np.arange(int(round(T * fs))) / fs
    ev = defect_events(sysa, 0.0, te[-1])
    rev = reference_events(sysa, 0.0, te[-1])
    assert ev.size == rev.size > 4 and np.max(np.abs(ev - rev)) < 1e-12
    y0 = np.concatenate([sysa.u0, np.zeros(sysa.n)])
    ref, _ = solve_reference(sysa, y0, te, events=rev)
    ref = ref[sysa.out_dofs]
    r = integrate(sysa, sc.replace(rtol=1e-9), t_start=0.0, t_stop=T, fs_int=fs)
    assert float(np.max(np.abs(r.disp - ref) / np.ptp(ref, axis=1, keepdims=True))) < 1e-5


@pytest.mark.parametrize("ppr", [1, 4])
def test_tachometer_pulses_count_the_revolutions(ppr):
    sc = Scenario(speed_profile="ramp", rpm=600.0, rpm_end=1800.0, duration=0.4, tach_pulses_per_rev=ppr,
                  fs=10000.0)
    rec = simulate(sc, channels=["y", "speed", "tach"])
    assert set(rec.channels) == {"y", "speed", "tach"}
    assert set(np.unique(rec.channels["tach"])) == {0.0, 1.0}
    assert rec.channels["speed"][0] == pytest.approx(600.0) and rec.channels["speed"][-1] == pytest.approx(
        1800.0, rel=1e-3)
    sysa = build_system(sc)
    t = sc.settle_time + np.arange(rec.n_samples) / sc.fs
    angle = sysa.omega * rotation_time(t, sysa.fm)
    expected = math.floor(angle[-1] * ppr / (2 * math.pi)) - math.floor(angle[0] * ppr / (2 * math.pi))
    edges = orders.tach_edges(rec.channels["tach"], sc.fs)
    assert edges.size == expected
    assert expected == pytest.approx(ppr * (600 + 1800) / 2 / 60 * 0.4, abs=1.01)  # revolutions of the ramp


def test_synthetic_chirp_order_stays_fixed():
    # an amplitude modulation at order 3.5848 of a shaft that speeds up 20 -> 60 rev/s: its frequency
    # sweeps 72 -> 215 Hz, its order does not
    fs, T, order = 10000.0, 2.0, 3.5848
    t = np.arange(int(fs * T)) / fs
    f_shaft = 20.0 + 20.0 * t
    theta = 2 * math.pi * (20.0 * t + 10.0 * t * t)
    x = (1 + 0.5 * np.cos(order * theta)) * np.sin(2 * math.pi * 2000 * t)
    tach = profiles.tachometer(theta, 1)
    o, s = orders.envelope_order_spectrum(x, fs, tach=tach, band=(1500, 2500), pad=8)
    assert orders.peak_order(o, s, order) == pytest.approx(order, rel=0.005)
    o2, s2 = orders.envelope_order_spectrum(x, fs, speed=60 * f_shaft, band=(1500, 2500), pad=8)
    assert orders.peak_order(o2, s2, order) == pytest.approx(order, rel=0.005)
    # the same line in the plain envelope spectrum over frequency is smeared: no sharp peak
    env = np.abs(np.fft.rfft(np.abs(x) ** 2 * np.hanning(x.size)))
    fr = np.fft.rfftfreq(x.size, 1 / fs)
    band = (fr > 50) & (fr < 250)
    sel = (o2 > 1) & (o2 < 10)
    assert s2[sel].max() / np.median(s2[sel]) > 5 * env[band].max() / np.median(env[band])


def test_outer_race_line_stays_at_its_order_on_a_simulated_ramp():
    # 6205-2RS, run-up 1800 -> 3600 rpm over 0.5 s: BPFO sweeps 108 -> 215 Hz; the envelope order
    # spectrum from the tachometer (and from the speed channel) has it at BPFO / shaft
    sc = Scenario(bearing="6205-2RS", fault="outer", duration=0.5, speed_profile="ramp", rpm=1800.0, rpm_end=3600.0,
                  seed=1)
    rec = simulate(sc, channels=["ay", "speed", "tach"])
    bpfo = sc.test_bearing().frequency_factors()["bpfo"]
    assert bpfo == pytest.approx(3.5848, rel=1e-4)
    for src in ("tach", "speed"):
        o, s = orders.envelope_order_spectrum(rec.channels["ay"], rec.fs, band=(2000, 8000), pad=8,
                                              **{src: rec.channels[src]})
        assert orders.peak_order(o, s, bpfo, 0.1) == pytest.approx(bpfo, rel=0.01)
        near = (o > 0.9 * bpfo) & (o < 1.1 * bpfo)
        assert s[near].max() > 10 * np.median(s[(o > 1) & (o < 10)])


def test_constant_speed_keeps_its_bytes():
    sc = Scenario(fault="outer", duration=0.05, seed=3)
    assert build_system(sc).fm.shape == (3,)  # the closed form, not a speed table
    rec = simulate(sc)
    assert list(rec.channels) == ["x", "y", "ax", "ay"]  # no speed channels unless a profile or asked
    h = hashlib.sha256()
    for c in ("x", "y", "ax", "ay"):
        h.update(np.ascontiguousarray(rec.channels[c], dtype=np.float64).tobytes())
    assert h.hexdigest() == CONSTANT_SPEED_SHA256


@pytest.mark.parametrize("text,needle", [
    ("0,900\n", "at least two rows"),
    ("0,900\n0.1,abc\n", "line 2"),
    ("0,900\n0.0,1000\n", "times must increase"),
    ("0,900\n0.1,5\n", "rpm must be in"),
])
def test_bad_profile_files_name_the_field(tmp_path, text, needle):
    path = _profile_file(tmp_path, text)
    with pytest.raises(ParameterError, match="speed_profile_file") as e:
        Scenario(speed_profile="file", speed_profile_file=path)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_bad_profile_parameters(tmp_path, capsys):
    with pytest.raises(ParameterError, match="speed_profile_file"):
        Scenario(speed_profile="file", speed_profile_file=str(tmp_path / "missing.csv"))
    with pytest.raises(ParameterError, match="speed_fluctuation"):
        Scenario(speed_profile="ramp", speed_fluctuation=0.05)
    with pytest.raises(ParameterError, match="rpm_end"):
        Scenario(speed_profile="ramp", rpm_end=5.0)
    with pytest.raises(ParameterError, match="speed_profile"):
        Scenario(speed_profile="sweep")
    rc = main(["simulate", "--speed-profile", "file", "--speed-profile-file", str(tmp_path / "missing.csv"),
               "--out", str(tmp_path / "r.parquet")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "speed_profile_file" in err and len(err.splitlines()) == 1


def test_ramp_recipe_same_bytes_for_one_and_two_jobs(tmp_path):
    # datasets/ramp.toml, shortened (4 recordings of 0.1 s): a ramp over each recording, its speed
    # and tachometer stored; the same shards whatever the number of jobs
    d = Recipe.load("datasets/ramp.toml").to_dict()
    d["dataset"].update(recordings=4, duration=0.1, shard_size=2, window=1024)
    recipe = Recipe.from_dict(d)
    m1 = generate(recipe, tmp_path / "j1", jobs=1, progress=False, make_card=False)
    m2 = generate(recipe, tmp_path / "j2", jobs=2, progress=False, make_card=False)
    hashes = [{s["file"]: s["sha256"] for s in m["shards"]} for m in (m1, m2)]
    assert hashes[0] == hashes[1] and len(hashes[0]) == 2
    import pandas as pd

    df = pd.read_parquet(tmp_path / "j1" / "data")
    assert {"speed", "tach"} <= set(df.columns) and (df.speed_profile == "ramp").all()
    sp = np.stack(df.speed.to_numpy())
    assert np.allclose(sp[:, 0], 600.0) and np.allclose(sp[:, -1], 1800.0, rtol=1e-3)
