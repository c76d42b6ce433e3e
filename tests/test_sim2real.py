"""Sim-to-real evaluation: fake CWRU/MFPT-like files + a tiny simulator-trained run; the shared
real recordings (../shared/realdata) only for the importer check, skipped when absent.

Fake real data (written with scipy.io.savemat, signals in g, index.csv as in the shared folder):
``97.mat`` healthy noise at 48 kHz, ``130.mat`` a clear outer-race impulse train at 12 kHz,
``197.mat`` a weak one at 12 kHz, ``105.mat`` a CWRU inner-race file (label 2, "other" in the
binary task) and an MFPT-like inner-race struct file (label 2).
"""
from __future__ import annotations

import csv
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from faultgen.cli import main as faultgen_main
from faultgen.errors import FaultgenError
from faultgen.physics.scenario import Scenario
from faultgen.io.parquet import write_rows
from faultgen.physics.simulate import simulate
from faultgen.realdata.folder import DIAGNOSABLE, GROUPS, import_realdata
from models.sim2real import (METRICS_FILE, PLOTS, REPORT_FILE, audit_rates, evaluate_real, harmonize_rates,
                             rows_to_batch)
from models.windows import WindowSpec, make_windows

FS_SIM = 20000.0
WINDOW = 1024
BPFO_ORDER_6205 = 3.5848
INDEX_HEADER = ["dataset", "path", "original_name", "fs_hz", "n_samples", "duration_s",
                "shaft_rpm_in_file", "nominal_rpm", "load", "fault", "fault_size_in", "fault_location",
                "faulty_bearing", "channels", "signal_key", "de_rms", "de_kurtosis"]


# -- fake real data ----------------------------------------------------------------------------------
def _impulses(fs, seconds, rpm, amp, seed, f_res=3000.0, noise=0.05):
    """Outer-race-like signal in g: decaying resonance struck at BPFO (6205) plus white noise."""
    rng = np.random.default_rng(seed)
    n = int(fs * seconds)
    t = np.arange(n) / fs
    x = rng.normal(0.0, noise, n)
    bpfo = BPFO_ORDER_6205 * rpm / 60.0
    tk = np.arange(0.0, seconds, 1.0 / bpfo) + rng.uniform(0, 1e-3)
    ring = np.exp(-800.0 * t[: int(0.01 * fs)]) * np.sin(2 * np.pi * f_res * t[: int(0.01 * fs)])
    for t0 in tk:
        i = int(t0 * fs)
        seg = ring[: n - i]
        x[i:i + seg.size] += amp * seg * (1 + 0.1 * rng.normal())
    return x


def _write_cwru(path, number, x, rpm, channels=("DE", "FE", "BA")):
    d = {f"X{number:03d}_{ch}_time": (x if ch == "DE" else 0.5 * x)[:, None] for ch in channels}
    d[f"X{number:03d}RPM"] = np.array([[rpm]], dtype=np.uint16)
    scipy.io.savemat(str(path), d)


def _index_row(dataset, rel, fs, n, rpm, fault, size, bearing, key):
    return {"dataset": dataset, "path": rel, "original_name": rel.rsplit("/", 1)[-1], "fs_hz": fs,
            "n_samples": n, "duration_s": round(n / fs, 3), "shaft_rpm_in_file": rpm, "nominal_rpm": rpm,
            "load": "0 hp", "fault": fault, "fault_size_in": size, "fault_location": "6:00" if size else "",
            "faulty_bearing": bearing, "channels": key, "signal_key": key, "de_rms": "", "de_kurtosis": ""}


@pytest.fixture(scope="module")
def fake_real(tmp_path_factory):
    root = tmp_path_factory.mktemp("realdata")
    (root / "cwru" / "normal_baseline").mkdir(parents=True)
    (root / "cwru" / "12k_drive_end" / "outer_race_at6").mkdir(parents=True)
    (root / "mfpt").mkdir()
    rows = []
    x97 = np.random.default_rng(0).normal(0.0, 0.07, int(48000 * 1.5))
    _write_cwru(root / "cwru/normal_baseline/97.mat", 97, x97, 1796, channels=("DE", "FE"))
    rows.append(_index_row("CWRU", "cwru/normal_baseline/97.mat", 48000, x97.size, 1796.0, "normal", 0.0,
                           "none", "X097_DE_time;X097_FE_time"))
    for num, amp, seed in ((130, 2.0, 1), (197, 0.05, 2)):
        x = _impulses(12000.0, 1.5, 1796.0, amp, seed)
        rel = f"cwru/12k_drive_end/outer_race_at6/{num}.mat"
        _write_cwru(root / rel, num, x, 1796)
        rows.append(_index_row("CWRU", rel, 12000, x.size, 1796.0, "outer_race",
                               0.007 if num == 130 else 0.014, "drive_end", f"X{num}_DE_time"))
    x105 = _impulses(12000.0, 1.5, 1796.0, 1.0, 4) * 0.5
    rel = "cwru/12k_drive_end/inner_race/105.mat"
    (root / rel).parent.mkdir(parents=True)
    _write_cwru(root / rel, 105, x105, 1796)
    rows.append(_index_row("CWRU", rel, 12000, x105.size, 1796.0, "inner_race", 0.007, "drive_end", "X105_DE_time"))
    gs = np.random.default_rng(3).normal(0.0, 0.5, 48828 * 2)
    scipy.io.savemat(str(root / "mfpt/InnerRaceFault_vload_1.mat"),
                     {"bearing": {"gs": gs[:, None], "sr": 48828.0, "load": 0.0, "rate": 25.0}})
    rows.append(_index_row("MFPT", "mfpt/InnerRaceFault_vload_1.mat", 48828.0, gs.size, 1500.0, "inner_race",
                           "", "test_bearing", "bearing.gs"))
    with open(root / "index.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=INDEX_HEADER)
        w.writeheader()
        w.writerows(rows)
    return root


# -- tiny simulated dataset + trained run (the approach of tests/test_models.py) ------------------------
def _build_dataset(root, seed=7, splits=(("train", 8), ("validation", 4), ("test", 4))):
    rng = np.random.default_rng(seed)
    k = 0
    for split, n in splits:
        rows = []
        for i in range(n):
            sc = Scenario(fault="outer" if i % 2 else "healthy", rpm=float(rng.uniform(1200, 2400)),
                          duration=0.25, fs=FS_SIM, settle_time=0.05, seed=seed * 1000 + k, snr_db=30.0,
                          defect_width=2e-3)
            rows.append(simulate(sc, recording_id=f"sim-{split}-{i:03d}").to_row())
            k += 1
        write_rows(rows, root / "data" / f"{split}-00000-of-00001.parquet")
    (root / "manifest.json").write_text(json.dumps({"channels": ["x", "y", "ax", "ay"], "window": WINDOW,
                                                    "fs": FS_SIM}))
    return root


@pytest.fixture(scope="module")
def sim_dataset(tmp_path_factory):
    return _build_dataset(tmp_path_factory.mktemp("sim_ds"))


@pytest.fixture(scope="module")
def sim_run(sim_dataset, tmp_path_factory):
    from models.train import train

    out = tmp_path_factory.mktemp("sim_runs") / "sim2real"
    train(sim_dataset, model="all", out_dir=out, seed=0, epochs=1, progress=False)
    return out


@pytest.fixture(scope="module")
def evaluated(sim_run, sim_dataset, fake_real, tmp_path_factory):
    out = tmp_path_factory.mktemp("real_eval")
    return out, evaluate_real(sim_run, fake_real, out_dir=out, dataset_dir=sim_dataset)


# -- tests ---------------------------------------------------------------------------------------------
def test_import_fake_realdata(fake_real):
    rows = {r["recording_id"]: r for r in import_realdata(fake_real)}
    assert set(rows) == {"cwru-97-DE", "cwru-130-DE", "cwru-197-DE", "cwru-105-DE", "mfpt-InnerRaceFault_vload_1"}
    assert rows["cwru-105-DE"]["label"] == 2 and rows["cwru-105-DE"]["fault"] == "inner"
    assert rows["cwru-97-DE"]["fs"] == 48000.0 and rows["cwru-97-DE"]["label"] == 0
    assert rows["cwru-130-DE"]["fs"] == 12000.0 and rows["cwru-130-DE"]["label"] == 1
    assert rows["cwru-130-DE"]["file_number"] == 130 and rows["cwru-130-DE"]["channel"] == "DE"
    assert rows["cwru-130-DE"]["fault_size_in"] == pytest.approx(0.007)
    assert rows["mfpt-InnerRaceFault_vload_1"]["label"] == 2
    assert rows["cwru-97-DE"]["accel"].size == 72000  # m/s^2, 1.5 s at 48 kHz
    assert np.std(rows["cwru-97-DE"]["accel"]) == pytest.approx(0.07 * 9.80665, rel=0.05)


def test_fan_end_fault_gives_the_healthy_drive_end_sensor(tmp_path):
    """A fan-end fault (CWRU 294, outer race on the 6203): the indexed row is its FE sensor, and the
    drive-end sensor above a healthy 6205 comes back as a healthy row with the fault elsewhere."""
    from faultgen.realdata.folder import fault_elsewhere_rows

    rel = "cwru/12k_fan_end/outer_race_at6/294.mat"
    (tmp_path / rel).parent.mkdir(parents=True)
    x = _impulses(12000.0, 1.0, 1796.0, 1.0, 5)
    _write_cwru(tmp_path / rel, 294, x, 1796)
    with open(tmp_path / "index.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=INDEX_HEADER)
        w.writeheader()
        w.writerow(_index_row("CWRU", rel, 12000, x.size, 1796.0, "outer_race", 0.007, "fan_end", "X294_FE_time"))
    main = import_realdata(tmp_path, fault_elsewhere=False)
    assert [r["recording_id"] for r in main] == ["cwru-294-FE"] and main[0]["fault"] == "outer"
    rows = {r["recording_id"]: r for r in import_realdata(tmp_path, fault_elsewhere=True)}
    assert set(rows) == {"cwru-294-FE", "cwru-294-DE"}
    de, fe = rows["cwru-294-DE"], rows["cwru-294-FE"]
    assert (de["fault"], de["label"], de["fault_elsewhere"], de["channel"]) == ("healthy", 0, "fan-end outer", "DE")
    assert de["bearing"] == "6205-2RS" and fe["bearing"] == "6203-2RS"
    assert de["bpfo_hz"] == pytest.approx(3.5848 * 1796 / 60, rel=1e-4)
    assert np.isnan(de["fault_size"]) and de["fault_position"] == "" and fe["fault_elsewhere"] == ""
    # the DE sensor is the file's X294_DE_time column (x, in g), not the fan-end one (0.5 x)
    assert np.std(de["accel"]) == pytest.approx(np.std(x) * 9.80665, rel=1e-6)
    assert fault_elsewhere_rows(tmp_path, [dict(main[0], faulty_bearing="unknown")]) == []


def test_index_rate_mismatch_is_refused(fake_real, tmp_path):
    import shutil

    d = tmp_path / "bad"
    shutil.copytree(fake_real, d)
    text = (d / "index.csv").read_text().replace("normal_baseline/97.mat,97.mat,48000", "normal_baseline/97.mat,97.mat,12000")
    (d / "index.csv").write_text(text)
    with pytest.raises(FaultgenError, match="mix sampling rates"):
        import_realdata(d)


def test_common_band_then_model_rate_audit(fake_real):
    rows = harmonize_rates(import_realdata(fake_real))
    by = {r["recording_id"]: r for r in rows}
    assert by["cwru-97-DE"]["fs"] == 12000.0 and by["cwru-97-DE"]["fs_file"] == 48000.0
    assert by["cwru-97-DE"]["accel"].size == 18000
    assert by["mfpt-InnerRaceFault_vload_1"]["fs"] == 48828.0  # other source: its own rate
    spec = WindowSpec("accel", FS_SIM, WINDOW, WINDOW // 2)
    w = make_windows(rows_to_batch(rows), spec)
    audit = {a["recording_id"]: a for a in audit_rates(rows, w, spec)}
    assert audit["cwru-97-DE"]["resample"] == "5/3" and audit["cwru-97-DE"]["fs_model"] == FS_SIM
    # a row whose rate is misdeclared (48 kHz samples passed off as the model's rate) is caught
    raw = import_realdata(fake_real)
    lying = [dict(r, fs=FS_SIM) if r["recording_id"] == "cwru-97-DE" else r for r in raw]
    w_bad = make_windows(rows_to_batch(lying), spec)
    with pytest.raises(FaultgenError, match="rate audit"):
        audit_rates(raw, w_bad, spec)


def test_evaluate_real_writes_report_and_groups(evaluated, sim_run):
    out, m = evaluated
    on_disk = json.loads((out / METRICS_FILE).read_text())
    assert on_disk["models"].keys() == m["models"].keys()
    assert set(m["models"]) == {"cnn", "logreg", "forest", "gboost", "envelope", "expert"}
    for name, r in m["models"].items():
        assert r["evaluated_channel"] == "accel"
        assert set(GROUPS) <= set(r["groups"]), name
        d = r["groups"]["diagnosable"]
        assert d["outer"] == ["cwru-130-DE"] and d["healthy"] == ["cwru-97-DE"]
        assert r["groups"]["197-200"]["outer"] == ["cwru-197-DE"]
        for g in GROUPS:
            for lvl in ("window", "recording"):
                cm = r["groups"][g][lvl]
                assert np.sum(cm["confusion_matrix"]) == cm["n"]
                assert cm["roc_auc"] is None or 0.0 <= cm["roc_auc"] <= 1.0
        assert r["groups"]["all_cwru_outer"]["recording"]["n"] == 3
        fe = {"cwru-97-FE", "cwru-130-FE", "cwru-197-FE", "cwru-105-FE"}  # healthy fan-end bearings
        assert set(r["per_recording"]) == {"cwru-97-DE", "cwru-130-DE", "cwru-197-DE", "cwru-105-DE",
                                           "mfpt-InnerRaceFault_vload_1"} | fe
        assert set(r["groups"]["fault_elsewhere"]["healthy"]) == fe and not r["groups"]["fault_elsewhere"]["outer"]
        assert r["groups"]["diagnosable"]["healthy"] == ["cwru-97-DE"]  # the faulty bearing's sensor only
        mg = r["multiclass"]["groups"]
        assert set(mg["fault_elsewhere=drive-end outer"]["recordings"]) == {"cwru-130-FE", "cwru-197-FE"}
        assert mg["fault_elsewhere=drive-end outer"]["n_per_class"] == {"healthy": 2}
        assert set(mg["sensor=FE"]["recordings"]) == fe
        assert "cwru-105-FE" in r["multiclass"]["per_recording"]  # healthy: scored by every model
        for rid, pr in r["per_recording"].items():  # binary model: detection word = its fault class
            assert pr["prediction"] == ("outer" if pr["p_defect"] > 0.5 else "healthy"), (name, rid)
            assert pr["predicted_class"] in r["classes"]
            if rid in r["multiclass"]["per_recording"]:
                assert pr["predicted_class"] == r["multiclass"]["per_recording"][rid]["predicted"], (name, rid)
        # inner race (CWRU and MFPT): reported, not scored in the healthy-vs-outer task
        assert set(r["other"]) == {"mfpt-InnerRaceFault_vload_1", "cwru-105-DE"}
        audit = {a["recording_id"]: a for a in r["rate_audit"]}
        assert audit["cwru-97-DE"]["fs_file"] == 48000.0 and audit["cwru-97-DE"]["fs_common"] == 12000.0
        assert {a["fs_model"] for a in r["rate_audit"]} == {r["spec"]["fs"]}
    for name in ("cnn", "logreg"):
        assert m["models"][name]["trained_channel"] == "ay" and m["models"][name]["spec"]["fs"] == FS_SIM
    # the untrained expert finds the clear impulse train and leaves the noise record healthy
    ex = m["models"]["expert"]
    assert ex["threshold"] == 5.0 and ex["spec"]["fs"] == 12000.0
    assert ex["per_recording"]["cwru-130-DE"]["p_defect"] > 0.5 > ex["per_recording"]["cwru-97-DE"]["p_defect"]
    assert ex["groups"]["diagnosable"]["recording"]["balanced_accuracy"] == 1.0
    roles = {r["recording_id"]: r["role"] for r in m["recordings"]}
    assert roles == {"cwru-97-DE": "healthy", "cwru-130-DE": "diagnosable", "cwru-197-DE": "197-200",
                     "cwru-105-DE": "other", "mfpt-InnerRaceFault_vload_1": "other",
                     **{f"cwru-{n}-FE": "healthy_fault_elsewhere" for n in (97, 130, 197, 105)}}
    rows = {r["recording_id"]: r for r in m["recordings"]}
    assert rows["cwru-130-FE"]["fault"] == "healthy" and rows["cwru-130-FE"]["fault_elsewhere"] == "drive-end outer"
    assert rows["cwru-105-FE"]["fault_elsewhere"] == "drive-end inner" and rows["cwru-97-FE"]["fault_elsewhere"] == "none"
    assert rows["cwru-130-DE"]["fault_elsewhere"] == ""
    report = (out / REPORT_FILE).read_text()
    for png in PLOTS.values():
        assert (out / png).stat().st_size > 1000
        assert f"]({png})" in report
    assert "| expert |" in report and "cwru-197-DE" in report and "Other (not in" in report
    assert 130 in DIAGNOSABLE


def test_cli_summary_and_missing_realdata_is_skipped(sim_run, fake_real, tmp_path, capsys):
    rc = faultgen_main(["sim2real-eval", "--run", str(sim_run), "--realdata", str(tmp_path / "nope")])
    assert rc == 0
    assert "skipped" in capsys.readouterr().out
    rc = faultgen_main(["sim2real-eval", "--run", str(sim_run), "--realdata", str(fake_real),
                        "--out", str(tmp_path / "cli"), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0 and "expert" in out and "logreg" in out
    assert (tmp_path / "cli" / METRICS_FILE).is_file()


def test_missing_run_is_an_error(fake_real, tmp_path):
    rc = faultgen_main(["sim2real-eval", "--run", str(tmp_path / "norun"), "--realdata", str(fake_real)])
    assert rc == 2


# -- the shared real recordings -----------------------------------------------------------------------
def test_import_shared_realdata(realdata):
    rows = import_realdata(realdata)
    cwru = [r for r in rows if r["dataset"] == "cwru"]
    mfpt = [r for r in rows if r["dataset"] == "mfpt"]
    with open(Path(realdata) / "index.csv", newline="") as f:
        index = list(csv.DictReader(f))
    expected = {int(Path(e["path"]).stem): e for e in index if e["dataset"] == "CWRU"}
    assert len(cwru) == len(expected) and len(mfpt) == sum(e["dataset"] == "MFPT" for e in index)
    by = {r["file_number"]: r for r in cwru}
    assert set(by) == set(expected)
    assert {97, 130, 105, 222} <= set(by)  # healthy, outer, inner, ball: each kind is present
    names = {"normal": "healthy", "outer_race": "outer", "inner_race": "inner", "ball": "ball"}
    for n, e in expected.items():
        assert by[n]["fault"] == names[e["fault"]], n
        # the faulty bearing's own accelerometer: FE for fan-end (6203) faults, DE otherwise
        channel = "FE" if e["faulty_bearing"] == "fan_end" else "DE"
        assert by[n]["fs"] == float(e["fs_hz"]) and by[n]["channel"] == channel, n
        assert by[n]["bearing"] == ("6203-2RS" if channel == "FE" else "6205-2RS"), n
        if e["fault_size_in"]:
            assert by[n]["fault_size_in"] == pytest.approx(float(e["fault_size_in"]))
    assert by[97]["label"] == 0 and by[97]["fs"] == 48000.0
    assert by[130]["label"] == 1 and by[130]["fault_size_in"] == pytest.approx(0.007)
    assert by[105]["fault"] == "inner" and by[105]["fault_size_in"] == pytest.approx(0.007)
    assert by[222]["fault"] == "ball" and by[222]["fault_size_in"] == pytest.approx(0.021)
    assert mfpt[0]["label"] == 2 and mfpt[0]["fs"] == 48828.0


def test_tracks_reuse_a_dataset_only_from_this_code(tmp_path):
    """make sim2real regenerates a dataset whose manifest is older than the recipe or was written by
    other code (build fingerprint); it reuses one written by this code for this recipe."""
    import json
    import os

    from faultgen.dataset.generate import build_fingerprint
    from faultgen.dataset.recipe import Recipe
    from models.sim2real.tracks import _dataset_stale

    root = Path(__file__).resolve().parents[1]
    recipe = tmp_path / "r.toml"
    recipe.write_bytes((root / "datasets" / "sim2real.toml").read_bytes())
    shutil.copytree(root / "datasets" / "base", tmp_path / "base")  # the recipe's base, beside it
    man = tmp_path / "manifest.json"
    assert _dataset_stale(man, recipe)  # none yet
    man.write_text(json.dumps({"build_fingerprint": build_fingerprint(Recipe.load(recipe))}))
    assert not _dataset_stale(man, recipe)
    man.write_text(json.dumps({"build_fingerprint": "0" * 16}))  # other code or recipe
    assert _dataset_stale(man, recipe)
    man.write_text("{not json")
    assert _dataset_stale(man, recipe)
    man.write_text(json.dumps({"build_fingerprint": build_fingerprint(Recipe.load(recipe))}))
    t = man.stat().st_mtime
    os.utime(recipe, (t + 10, t + 10))  # recipe edited after the dataset
    assert _dataset_stale(man, recipe)


FAKE_FAULTGEN = """
import json, sys
from pathlib import Path
from faultgen.dataset.generate import build_fingerprint
from faultgen.dataset.recipe import Recipe
args = sys.argv[1:]
if args[0] == "generate":
    out = Path(args[args.index("--out") + 1])
    out.mkdir(parents=True, exist_ok=True)
    mode = (out.parent / "mode").read_text()
    if mode != "crash":
        m = {"build_fingerprint": build_fingerprint(Recipe.load(args[1])) if mode == "smaller" else "0" * 16,
             "failed": [{"recording_index": 7}]}
        (out / "manifest.json").write_text(json.dumps(m))
    sys.exit(1)
"""


def test_tracks_go_on_with_a_complete_but_smaller_dataset(tmp_path):
    """make sim2real accepts `faultgen generate`'s exit status 1 only with the finished manifest of
    this code and recipe listing the draws that failed, and stops on a crash (no manifest) or a
    manifest of other code."""
    import subprocess

    from models.sim2real.tracks import Runner, _task

    root = Path(__file__).resolve().parents[1]
    recipe = tmp_path / "r.toml"
    recipe.write_bytes((root / "datasets" / "sim2real.toml").read_bytes())
    shutil.copytree(root / "datasets" / "base", tmp_path / "base")  # the recipe's base, beside it
    (tmp_path / "fake.py").write_text(FAKE_FAULTGEN)
    logs = []
    run = Runner([sys.executable, str(tmp_path / "fake.py")], log=logs.append)
    (tmp_path / "mode").write_text("smaller")
    _task(run, "zero_shot", "binary", recipe, tmp_path / "out", tmp_path / "real", 1, tmp_path)
    assert [st["step"] for st in run.steps] == ["zero_shot/binary generate", "zero_shot/binary train",
                                                  "zero_shot/binary evaluate"]
    assert any("1 draw(s) failed to simulate" in line for line in logs)
    for mode in ("crash", "other code"):
        (tmp_path / "mode").write_text(mode)
        (tmp_path / "r" / "manifest.json").unlink(missing_ok=True)
        with pytest.raises(subprocess.CalledProcessError):
            _task(run, "zero_shot", "binary", recipe, tmp_path / "out", tmp_path / "real", 1, tmp_path)

def test_recipe_change_rule_decides_on_both_splits():
    """models.sim2real.crosscheck.decide: adopt iff B gains >= 0.01 on its own split and loses
    <= 0.02 on A's (means over the models); balanced accuracy = mean per-class recall."""
    from models.sim2real.crosscheck import balanced_accuracy, decide

    assert balanced_accuracy(["h", "h", "o", "o", "o", "o"], ["h", "o", "o", "o", "o", "h"]) == pytest.approx(
        (0.5 + 0.75) / 2)

    def sc(new_gain, old_change):
        s = {}
        for i, m in enumerate(("logreg", "forest", "gboost")):
            s[(m, "A", "B")], s[(m, "A", "A")] = 0.7 + 0.01 * i, 0.8
            s[(m, "B", "B")] = s[(m, "A", "B")] + new_gain + (0.004 if i == 0 else -0.002)  # mean = new_gain
            s[(m, "B", "A")] = 0.8 + old_change
        return s
    assert decide(sc(0.02, 0.0))["adopt"]
    assert decide(sc(0.02, -0.015))["adopt"]
    assert not decide(sc(0.005, 0.0))["adopt"]  # too small a gain on the new split
    assert not decide(sc(0.05, -0.03))["adopt"]  # loses on the old split
    d = decide(sc(0.012, -0.01))
    assert d["gain_on_new"] == pytest.approx(0.012) and d["change_on_old"] == pytest.approx(-0.01)


def test_recipe_change_intervals_are_paired_over_the_recordings():
    """crosscheck.paired_intervals: the interval of the mean B - A difference over stratified
    resamples of the recordings, the same resamples for both runs (paired), equal to the loop."""
    from models.sim2real.crosscheck import balanced_accuracy, paired_intervals
    from models.sim2real.scoring import bootstrap_indices

    rng = np.random.default_rng(3)
    truth = {s: rng.choice(["healthy", "outer", "inner"], 120) for s in "AB"}
    models = ("logreg", "forest")

    def noisy(y, flip):
        p = y.copy()
        k = rng.random(len(y)) < flip
        p[k] = rng.choice(["healthy", "outer", "inner"], int(k.sum()))
        return p
    same = {(m, r, s): truth[s] if r == "A" else truth[s].copy() for m in models for r in "AB" for s in "AB"}
    ci = paired_intervals(truth, same, models, n_boot=200)
    assert ci == {"gain_on_new": (0.0, 0.0), "change_on_old": (0.0, 0.0)}  # identical runs: no spread
    preds = {(m, r, s): noisy(truth[s], 0.6 if r == "A" else 0.2) for m in models for r in "AB" for s in "AB"}
    ci = paired_intervals(truth, preds, models, n_boot=200)
    y = truth["B"]
    point = np.mean([balanced_accuracy(y, preds[(m, "B", "B")]) - balanced_accuracy(y, preds[(m, "A", "B")])
                     for m in models])
    lo, hi = ci["gain_on_new"]
    assert 0.1 < lo < point < hi  # B is far better: the interval excludes 0 and holds the point
    loop = [np.mean([balanced_accuracy(y[i], preds[(m, "B", "B")][i]) - balanced_accuracy(y[i], preds[(m, "A", "B")][i])
                     for m in models]) for i in bootstrap_indices(y, 200)]
    assert (lo, hi) == pytest.approx(tuple(np.quantile(loop, [0.025, 0.975])), abs=1e-12)

def test_tracks_train_command_parses_and_builds_its_cnn():
    """The train step of make sim2real is a valid `faultgen train` command line, and its CNN
    settings (families input, five networks, no pre-whitening) build a model."""
    from faultgen.cli import build_parser
    from models.artifacts import new_model
    from models.sim2real.tracks import CNN_INPUT, CNN_NETWORKS, train_args
    from models.windows import WindowSpec

    a = build_parser().parse_args([str(v) for v in train_args("datasets/sim2real", "runs/x")])
    assert (a.cnn_input, a.cnn_networks, a.prewhiten, a.model) == (CNN_INPUT, CNN_NETWORKS, None, "all")
    m = new_model("cnn", WindowSpec("accel", 12000.0, 4096, 1024), cnn_input=a.cnn_input, n_networks=a.cnn_networks)
    assert (m.clf.channels, m.clf.n_networks) == (3, 5)


def test_tracks_evaluate_command_parses_and_refines_the_speed_per_task():
    """The evaluate step of make sim2real is a valid `faultgen sim2real-eval` command line; the
    4-class task reads each record's shaft speed (REFINE_SPEED), the binary one takes the given rpm."""
    from faultgen.cli import build_parser
    from models.sim2real.tracks import REFINE_SPEED, evaluate_args

    p = build_parser()
    four = p.parse_args([str(v) for v in evaluate_args("4class", "runs/x/4class", "real", "datasets/multiclass")])
    two = p.parse_args([str(v) for v in evaluate_args("binary", "runs/x/binary", "real", "datasets/sim2real")])
    assert four.refine_speed == REFINE_SPEED["4class"] == 0.05 and two.refine_speed is None
    assert four.out == str(Path("runs/x/4class") / "real_eval") and four.quiet


def test_score_part_scores_only_the_held_out_part(sim_run, fake_real, evaluated, tmp_path, capsys):
    """--score-part cwru-97-DE=0.5,1: 97 is scored on its second half only (the first half was a
    calibration's recorded background), every other record whole; a bad item is one line, exit 2."""
    from models.sim2real.evaluate import parse_score_part, scored_parts

    _, full = evaluated
    m = evaluate_real(sim_run, fake_real, out_dir=tmp_path / "part", expert=False,
                      score_part={"cwru-97-DE": (0.5, 1.0)})
    dur = {r["recording_id"]: r["duration_s"] for r in m["recordings"]}
    dur_full = {r["recording_id"]: r["duration_s"] for r in full["recordings"]}
    assert dur["cwru-97-DE"] == pytest.approx(dur_full["cwru-97-DE"] / 2, abs=1e-3)
    assert all(dur[k] == dur_full[k] for k in dur if k != "cwru-97-DE")
    assert m["preprocessing"]["score_part"] == {"cwru-97-DE": [0.5, 1.0]}
    rows = import_realdata(fake_real)
    x = np.asarray(next(r for r in rows if r["recording_id"] == "cwru-97-DE")["accel"])
    part = next(r for r in scored_parts(rows, {"cwru-97-DE": (0.5, 1.0)}) if r["recording_id"] == "cwru-97-DE")
    np.testing.assert_array_equal(part["accel"], x[x.size // 2:])
    assert parse_score_part(["cwru-97-DE=0.5,1"]) == {"cwru-97-DE": (0.5, 1.0)}
    for bad in ("cwru-97-DE", "cwru-97-DE=0.5", "nope=0.5,1", "cwru-97-DE=0.7,0.2"):
        capsys.readouterr()
        rc = faultgen_main(["sim2real-eval", "--run", str(sim_run), "--realdata", str(fake_real),
                            "--out", str(tmp_path / "bad"), "--quiet", "--score-part", bad])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and len(err.splitlines()) == 1 and "score_part" in err, (bad, err)
    assert not (tmp_path / "bad").exists()


def test_tracks_calibrate_with_the_recorded_background_and_score_the_rest(tmp_path):
    """With a recorded-background share the calibrated track's calibrate step draws it from
    BACKGROUND_SPAN of 97 and its evaluate step scores 97 on the rest; a re-run that writes the same rig keeps its file
    (and time), so the datasets built on it stay current."""
    import os

    from faultgen.cli import build_parser
    from models.sim2real.tracks import BACKGROUND_SHARE, BACKGROUND_SPAN, _calibrate, calibrate_args, evaluate_args

    p = build_parser()
    c = p.parse_args([str(v) for v in calibrate_args("runs/s/97.parquet", "runs/s/rig.toml", share=0.5)])
    assert (c.background_share, c.background_span) == (0.5, BACKGROUND_SPAN)
    e = p.parse_args([str(v) for v in evaluate_args("binary", "runs/x/binary", "real", "d", held_out="cwru-97-DE",
                                                    share=0.5)])
    assert e.score_part == [f"cwru-97-DE={BACKGROUND_SPAN[1]},1"]
    assert p.parse_args([str(v) for v in evaluate_args("binary", "runs/x/binary", "real", "d")]).score_part is None
    # as shipped (BACKGROUND_SHARE): the calibrate and evaluate steps agree on whether 97 is held out
    c = p.parse_args([str(v) for v in calibrate_args("runs/s/97.parquet", "runs/s/rig.toml")])
    e = p.parse_args([str(v) for v in evaluate_args("binary", "runs/x/binary", "real", "d", held_out="cwru-97-DE")])
    assert c.background_share == BACKGROUND_SHARE and (e.score_part is not None) == (BACKGROUND_SHARE > 0)

    texts = iter(["rig A\n", "rig A\n", "rig B\n"])

    def run(label, *args):
        Path(args[-1]).write_text(next(texts))

    rig = tmp_path / "rig.toml"
    _calibrate(run, tmp_path / "97.parquet", rig)
    os.utime(rig, (1_000_000, 1_000_000))
    _calibrate(run, tmp_path / "97.parquet", rig)
    assert rig.stat().st_mtime == 1_000_000 and rig.read_text() == "rig A\n"
    _calibrate(run, tmp_path / "97.parquet", rig)
    assert rig.read_text() == "rig B\n" and not list(tmp_path.glob("*.new"))


def test_progress_bar_counts_every_model_and_changes_nothing(sim_run, fake_real, evaluated, tmp_path, capsys,
                                                              monkeypatch):
    """progress=True: one bar on stderr over the models scored and the expert (count, ETA), the log
    lines above it, nothing on stdout; the metrics equal those of the quiet run."""
    monkeypatch.setattr("models.progress.BAR_DELAY_S", 0.0)  # shown at once, however fast the run
    out, quiet = evaluated
    loud = evaluate_real(sim_run, fake_real, out_dir=tmp_path / "loud", models=["logreg"], progress=True)
    cap = capsys.readouterr()
    assert cap.out == ""
    assert "faultgen sim2real-eval: 100%" in cap.err and "2/2" in cap.err, cap.err[-500:]
    assert "[faultgen sim2real] expert:" in cap.err
    for name in ("logreg", "expert"):
        assert json.dumps(loud["models"][name], sort_keys=True, default=str) == \
            json.dumps(quiet["models"][name], sort_keys=True, default=str)
