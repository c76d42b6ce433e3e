"""Models: training, persistence, prediction at other rates, error paths, determinism, CLI.

Two tiny simulated datasets in the generator's layout (DIR/data/{split}-{i:05d}-of-{n:05d}.parquet +
manifest.json): a mixed one (SNR 8-30 dB, 0.4-2 mm spalls) and an easy one (2 mm, 30 dB).
Recordings are 0.25 s at 20 kHz; the models use 1024-sample windows (hop 512).
"""
from __future__ import annotations

import io
import json
import shutil

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from scipy import signal as ssig

from faultgen.errors import FaultgenError, ParameterError
from faultgen.io.parquet import read_rows, write_rows
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import simulate
from models.artifacts import MODEL_NAMES, load_model, new_model
from models.cnn import CNNClassifier
from models.data import read_split
from models.train import evaluate, predict, train
from models.windows import WindowSpec, make_windows, rate_ratio

FS = 20000.0
WINDOW = 1024
CH = "ay"  # default channel of simulated rows (no housing 'accel' channel)
SPLITS = {"train": 12, "validation": 6, "test": 8}


def _build(root, seed, easy=False, splits=SPLITS):
    rng = np.random.default_rng(seed)
    k = 0
    for split, n in splits.items():
        rows = []
        for i in range(n):
            fault = "outer" if i % 2 else "healthy"
            sc = Scenario(fault=fault, rpm=float(rng.uniform(1200, 2400)), duration=0.25, fs=FS,
                          settle_time=0.05, seed=seed * 1000 + k,
                          snr_db=30.0 if easy else float(rng.uniform(8, 30)),
                          defect_width=2e-3 if easy else float(rng.uniform(0.4e-3, 2e-3)))
            rows.append(simulate(sc, recording_id=f"s{seed}-{split}-{i:03d}").to_row())
            k += 1
        half = (n + 1) // 2
        for j, part in enumerate((rows[:half], rows[half:])):
            write_rows(part, root / "data" / f"{split}-{j:05d}-of-00002.parquet")
    (root / "manifest.json").write_text(json.dumps({"channels": ["x", "y", "ax", "ay"], "window": WINDOW,
                                                    "fs": FS}))
    return root


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("ds_mixed"), seed=1)


@pytest.fixture(scope="module")
def easy_dataset(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("ds_easy"), seed=2, easy=True)


@pytest.fixture(scope="module")
def run(dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "all"
    metrics = train(dataset, model="all", out_dir=out, seed=0, epochs=2, progress=False)
    return out, metrics


def _strip_timing(o):
    if isinstance(o, dict):
        return {k: _strip_timing(v) for k, v in o.items()
                if k not in ("timing", "feature_extraction_seconds", "seconds", "fit_seconds", "train_seconds")}
    if isinstance(o, list):
        return [_strip_timing(v) for v in o]
    return o


def _test_windows(dataset, spec):
    return make_windows(read_split(dataset, "test", spec.channel), spec, require_labels=True)


# -- dataset fixture ---------------------------------------------------------------------------------
def test_no_recording_in_two_splits(dataset):
    ids = {s: set(pq.read_table(list((dataset / "data").glob(f"{s}-*.parquet")), columns=["recording_id"])
                  .column("recording_id").to_pylist()) for s in SPLITS}
    assert sum(len(v) for v in ids.values()) == sum(SPLITS.values())
    assert not (ids["train"] & ids["validation"]) and not (ids["train"] & ids["test"]) \
        and not (ids["validation"] & ids["test"])


def test_leaky_split_is_rejected(dataset, tmp_path):
    d = tmp_path / "leaky"
    shutil.copytree(dataset, d)
    shutil.copy(d / "data" / "train-00000-of-00002.parquet", d / "data" / "test-00001-of-00002.parquet")
    with pytest.raises(FaultgenError, match="both"):
        train(d, model="logreg", out_dir=tmp_path / "out", progress=False)


# -- training run --------------------------------------------------------------------------------------
def test_train_all_writes_models_metrics_report(run):
    out, metrics = run
    on_disk = json.loads((out / "metrics.json").read_text())
    assert set(on_disk["models"]) == set(MODEL_NAMES)
    assert on_disk["spec"] == {"channel": CH, "fs": FS, "window": WINDOW, "hop": WINDOW // 2}
    assert on_disk["dataset"]["splits"]["test"]["recordings"] == SPLITS["test"]
    n_test_windows = on_disk["dataset"]["splits"]["test"]["windows"]
    for name, m in on_disk["models"].items():
        for level, n in (("window", n_test_windows), ("recording", SPLITS["test"])):
            r = m["test"][level]
            assert np.sum(r["confusion_matrix"]) == r["n"] == n
            for key in ("accuracy", "balanced_accuracy", "f1", "roc_auc"):
                assert 0.0 <= r[key] <= 1.0, (name, level, key)
        br = m["test"]["breakdowns"]
        assert {"snr_db", "rpm", "defect_width"} <= set(br)
        assert sum(b["n"] for b in br["defect_width"]["bins"]) == SPLITS["test"] // 2  # outer rows only
        assert sum(b["n"] for b in br["snr_db"]["bins"]) == SPLITS["test"]
        assert m["timing"]["train_seconds"] > 0 and m["timing"]["inference_windows_per_s"] > 0
        assert (out / name / "config.json").is_file()
        preds = pd.read_csv(out / name / "test_predictions.csv")
        assert len(preds) == SPLITS["test"] and set(preds["prediction"]) <= {"healthy", "outer"}
    assert (out / "cnn" / "model.pt").is_file()
    assert all((out / n / "model.skops").is_file() for n in ("logreg", "forest", "gboost"))
    hist = on_disk["models"]["cnn"]["history"]
    assert [h["epoch"] for h in hist] == [1, 2] and all("val_loss" in h for h in hist)
    report = (out / "report.md").read_text()
    for png in ("confusion_matrices.png", "roc_curves.png", "accuracy_vs_snr.png",
                "recall_vs_defect_width.png", "cnn_training_curves.png"):
        assert (out / png).stat().st_size > 1000
        assert f"]({png})" in report
    assert all(f"| {n} |" in report for n in MODEL_NAMES)
    assert metrics["models"]["logreg"]["test"] == on_disk["models"]["logreg"]["test"]
    # two epochs on 12 recordings already beat chance clearly (deterministic for seed 0)
    assert metrics["models"]["cnn"]["test"]["window"]["balanced_accuracy"] > 0.6


def test_evaluate_saved_model_reproduces_training_metrics(run, dataset):
    out, metrics = run
    for name in ("cnn", "gboost", "envelope"):
        ev = evaluate(out / name, dataset, split="test")
        assert ev["window"] == metrics["models"][name]["test"]["window"]
        assert ev["recording"] == metrics["models"][name]["test"]["recording"]


def test_same_seed_same_metrics(run, dataset, tmp_path):
    _, first = run
    again = train(dataset, model="all", out_dir=tmp_path / "again", seed=0, epochs=2, progress=False)
    assert _strip_timing(again["models"]) == _strip_timing(first["models"])


def test_feature_baselines_separate_easy_dataset(easy_dataset, tmp_path):
    m = train(easy_dataset, model=["logreg", "forest", "gboost"], out_dir=tmp_path / "easy", seed=0,
              progress=False)
    for name in ("logreg", "forest", "gboost"):
        assert m["models"][name]["test"]["window"]["balanced_accuracy"] > 0.9, name
        assert m["models"][name]["test"]["recording"]["balanced_accuracy"] > 0.9, name


# -- persistence -----------------------------------------------------------------------------------------
def test_save_load_round_trip_identical_predictions(dataset, tmp_path):
    spec = WindowSpec(CH, FS, WINDOW, WINDOW // 2)
    tr = make_windows(read_split(dataset, "train", CH), spec, require_labels=True)
    te = _test_windows(dataset, spec)
    for name in MODEL_NAMES:
        kw = {"epochs": 1} if name == "cnn" else {}
        m = new_model(name, spec, **kw).fit(tr, None, seed=3)
        p = m.predict_proba(te)
        m.save(tmp_path / name)
        te.cache.clear()
        q = load_model(tmp_path / name).predict_proba(te)
        np.testing.assert_array_equal(p, q, err_msg=name)
        assert p.shape == (len(te), 2) and np.all((p >= 0) & (p <= 1))
        np.testing.assert_allclose(p.sum(axis=1), 1.0, err_msg=name)


def test_cnn_estimator_api_and_validation(tmp_path):
    rng = np.random.default_rng(0)
    X = rng.standard_normal((40, 256)).astype(np.float32)
    X[20:, ::32] += 8.0  # impulses in class 1
    y = np.r_[np.zeros(20), np.ones(20)].astype(int)
    clf = CNNClassifier(window=256, epochs=3, batch_size=8, patience=1, seed=0).fit(X, y, X[::3], y[::3])
    assert 1 <= len(clf.history_) <= 3 and {"train_loss", "val_loss", "train_acc", "val_acc"} <= set(clf.history_[0])
    assert clf.predict_proba(X).shape == (40, 2) and set(clf.predict(X)) <= {0, 1}
    assert list(clf.classes_) == [0, 1]
    clf.save(tmp_path / "c")
    np.testing.assert_array_equal(CNNClassifier.load(tmp_path / "c").predict_proba(X), clf.predict_proba(X))
    # the constructor stores parameters only; fit validates them and names the field
    for kw, field in (({"epochs": 0}, "epochs"), ({"lr": -1.0}, "lr"), ({"window": 0}, "window"),
                      ({"batch_size": 2.5}, "batch_size"), ({"patience": 0}, "patience"),
                      ({"dropout": 1.5}, "dropout"), ({"seed": -1}, "seed"),
                      ({"window": 128, "first_kernel": 256}, "first_kernel")):
        est = CNNClassifier(**kw)
        assert est.get_params()[next(iter(kw))] == kw[next(iter(kw))]
        with pytest.raises(ParameterError) as e:
            est.fit(X, y)
        assert e.value.field == field
    with pytest.raises(ValueError):
        clf.predict_proba(np.zeros((3, 128), np.float32))


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
@pytest.mark.parametrize("name,victim", [("logreg", "model.skops"), ("cnn", "model.pt"),
                                         ("gboost", "config.json"), ("envelope", "config.json")])
def test_corrupt_model_file_is_faultgen_error(run, tmp_path, name, victim):
    out, _ = run
    d = tmp_path / name
    shutil.copytree(out / name, d)
    (d / victim).write_bytes(b"\x80\x04this is not a model\x00" * 7)
    with pytest.raises(FaultgenError):
        load_model(d)


def test_mismatched_model_files_are_faultgen_error(run, tmp_path):
    out, _ = run
    d = tmp_path / "cnn"
    shutil.copytree(out / "cnn", d)
    cfg = json.loads((d / "config.json").read_text())
    cfg["params"]["width"] = 8  # weights were trained with 16 filters
    (d / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(FaultgenError, match="does not match"):
        load_model(d)
    d = tmp_path / "forest"
    shutil.copytree(out / "forest", d)
    cfg = json.loads((d / "config.json").read_text())
    cfg["feature_names"] = cfg["feature_names"][:-1]
    (d / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(FaultgenError, match="features"):
        load_model(d)
    with pytest.raises(FaultgenError, match="not a saved model"):
        load_model(tmp_path)
    shutil.copytree(out / "logreg", tmp_path / "logreg")
    (tmp_path / "logreg" / "model.skops").unlink()
    with pytest.raises(FaultgenError, match="missing"):
        load_model(tmp_path / "logreg")


# -- prediction on new rows ----------------------------------------------------------------------------
def _test_rows(dataset):
    rows = []
    for p in sorted((dataset / "data").glob("test-*.parquet")):
        rows += read_rows(p)
    return rows


def test_predict_resamples_other_rate(run, dataset, tmp_path):
    out, _ = run
    rows = _test_rows(dataset)
    for r in rows:
        for c in ("x", "y", "ax", "ay"):
            r[c] = ssig.resample_poly(r[c].astype(np.float64), 2, 1).astype(np.float32)
        r["fs"] = 2 * FS
    f40 = write_rows(rows, tmp_path / "rows40k.parquet")
    f20 = sorted((dataset / "data").glob("test-*.parquet"))
    assert rate_ratio(48000, 20000) == (5, 12) and rate_ratio(2 * FS, FS) == (1, 2)
    for name in ("logreg", "cnn", "envelope"):
        at40 = predict(out / name, f40)
        at20 = pd.concat([predict(out / name, f) for f in f20], ignore_index=True)
        assert list(at40.columns) == ["recording_id", "p_healthy", "p_outer", "prediction"]
        assert list(at40["recording_id"]) == [r["recording_id"] for r in rows] == list(at20["recording_id"])
        assert at40["p_outer"].between(0, 1).all()
        np.testing.assert_allclose(at40["p_healthy"] + at40["p_outer"], 1.0)
        assert (at40["prediction"] == np.where(at40["p_outer"] > 0.5, "outer", "healthy")).all()
        # 20 kHz -> 40 kHz -> back to 20 kHz inside predict: nearly the same signal, same decisions
        assert np.max(np.abs(at40["p_outer"] - at20["p_outer"])) < 0.2, name
        assert (at40["prediction"] == at20["prediction"]).mean() >= 0.75, name


def test_too_short_and_missing_rpm_are_faultgen_errors(run, dataset, tmp_path):
    out, _ = run
    rows = _test_rows(dataset)[:2]
    short = [dict(r, **{CH: r[CH][:WINDOW - 1]}) for r in rows]
    with pytest.raises(FaultgenError, match="too short"):
        predict(out / "logreg", write_rows(short, tmp_path / "short.parquet"))
    no_rpm = [dict(r, rpm=None) for r in rows]
    with pytest.raises(FaultgenError, match="rpm"):
        predict(out / "cnn", write_rows(no_rpm, tmp_path / "norpm.parquet"))
    dropped = [{k: v for k, v in r.items() if k != "rpm"} for r in rows]
    with pytest.raises(FaultgenError, match="rpm"):
        predict(out / "gboost", write_rows(dropped, tmp_path / "norpm2.parquet"))
    no_ch = write_rows([{k: v for k, v in r.items() if k != CH} for r in rows], tmp_path / "noch.parquet")
    with pytest.raises(FaultgenError, match="channel"):
        predict(out / "logreg", no_ch)
    assert len(predict(out / "logreg", no_ch, channel="y")) == 2  # explicit channel override
    dup = write_rows([rows[0], rows[0]], tmp_path / "dup.parquet")
    with pytest.raises(FaultgenError, match="unique"):
        predict(out / "logreg", dup)


# -- command line ----------------------------------------------------------------------------------------
def test_cli_predict_evaluate_and_errors(run, dataset, tmp_path, capsys):
    from faultgen.cli import build_parser, main

    out, _ = run
    f = sorted((dataset / "data").glob("test-*.parquet"))[0]
    assert main(["predict", "--model", str(out / "forest"), "--input", str(f)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "recording_id,p_healthy,p_outer,prediction" and len(lines) == 1 + SPLITS["test"] // 2
    csv = tmp_path / "pred.csv"
    assert main(["predict", "--model", str(out / "envelope"), "--input", str(f), "--out", str(csv)]) == 0
    assert len(pd.read_csv(csv)) == SPLITS["test"] // 2
    # --refine-speed: the given and the used speed per recording (unchanged where no shaft lines are read)
    assert main(["predict", "--model", str(out / "logreg"), "--input", str(f), "--refine-speed"]) == 0
    ref = pd.read_csv(io.StringIO(capsys.readouterr().out))
    assert list(ref.columns[-3:]) == ["rpm_given", "rpm", "speed_refined"] and len(ref) == SPLITS["test"] // 2
    moved = (ref["rpm"] / ref["rpm_given"] - 1).abs()
    assert (moved[~ref["speed_refined"]] == 0).all() and (moved <= 0.05 + 1e-12).all()
    assert main(["evaluate", "--model", str(out / "logreg"), "--data", str(dataset), "--split", "validation"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["split"] == "validation" and ev["recording"]["n"] == SPLITS["validation"]
    assert main(["predict", "--model", str(tmp_path / "nope"), "--input", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("faultgen predict: error:") and len(err.splitlines()) == 1
    assert main(["train", "--data", str(tmp_path / "nodata"), "--out", str(tmp_path / "r")]) == 2
    for cmd in ("train", "evaluate", "predict"):
        with pytest.raises(SystemExit):
            build_parser().parse_args([cmd, "--help"])
        assert "trust" in capsys.readouterr().out


def test_model_rate_of_mixed_rate_rows_is_the_recipes_never_an_upsampling(tmp_path):
    """resolve_spec: one row rate -> that rate; mixed rates -> the manifest's fs (the recipe's
    resample target), else the lowest row rate; never the most common one (which could upsample
    every lower-rate real recording)."""
    import json
    from types import SimpleNamespace

    import pandas as pd

    from models.train import resolve_spec
    from tests import fabricated as fab

    root = fab.build(tmp_path / "d", per_class=(("train", 1),))
    batch = lambda *fs: SimpleNamespace(meta=pd.DataFrame({"fs": list(fs)}))  # noqa: E731
    assert resolve_spec(root, "accel", train_batch=batch(25600.0, 25600.0)).fs == 25600.0
    man = json.loads((root / "manifest.json").read_text())
    man["fs"] = 12000.0
    (root / "manifest.json").write_text(json.dumps(man))
    assert resolve_spec(root, "accel", train_batch=batch(12000.0, 25600.0, 25600.0, 48000.0)).fs == 12000.0
    del man["fs"]
    (root / "manifest.json").write_text(json.dumps(man))
    assert resolve_spec(root, "accel", train_batch=batch(48000.0, 25600.0, 25600.0)).fs == 25600.0


def test_feature_model_envelope_band_is_saved_and_used(dataset, tmp_path):
    """``envelope_band='kurtogram'`` changes the envelope features (not the time features), is saved
    in config.json and restored on load (same predictions); a folder without it reads as 'full';
    an unknown band names the field."""
    import json

    from models.artifacts import CONFIG_FILE
    from models.baselines import window_features

    spec = WindowSpec(CH, FS, WINDOW, WINDOW // 2)
    tr = make_windows(read_split(dataset, "train", CH), spec, require_labels=True)
    te = _test_windows(dataset, spec)
    Xf, names = window_features(te, envelope_band="full")
    Xk, names_k = window_features(te, envelope_band="kurtogram")
    assert names == names_k
    assert np.array_equal(Xf[:, names.index("log10_kurtosis")], Xk[:, names.index("log10_kurtosis")])
    assert not np.allclose(Xf[:, names.index("log10_bpfo_mean")], Xk[:, names.index("log10_bpfo_mean")])
    m = new_model("logreg", spec, envelope_band="kurtogram").fit(tr, None, seed=0)
    p = m.predict_proba(te)
    m.save(tmp_path / "lr")
    cfg = json.loads((tmp_path / "lr" / CONFIG_FILE).read_text())
    assert cfg["envelope_band"] == "kurtogram"
    te.cache.clear()
    np.testing.assert_array_equal(load_model(tmp_path / "lr").predict_proba(te), p)
    del cfg["envelope_band"]
    (tmp_path / "lr" / CONFIG_FILE).write_text(json.dumps(cfg))
    assert load_model(tmp_path / "lr").envelope_band == "full"
    with pytest.raises(ParameterError, match="envelope_band"):
        new_model("logreg", spec, envelope_band="narrow")


@pytest.mark.parametrize("bad", [{"lr": 50.0}, {"cnn_networks": 65}])
def test_bad_cnn_setting_is_refused_before_anything_is_written(dataset, tmp_path, bad):
    """`--model all` with a CNN setting fit would refuse: one ParameterError naming the field,
    before the other models train, and no run folder left behind."""
    out = tmp_path / "run"
    field = "n_networks" if "cnn_networks" in bad else "lr"
    with pytest.raises(ParameterError, match=field):
        train(dataset, model="all", out_dir=out, epochs=1, progress=False, **bad)
    assert not out.exists()


def test_train_progress_bar_counts_the_models_and_changes_nothing(dataset, run, tmp_path, capsys, monkeypatch):
    """progress=True: a bar on stderr over the models trained (count, ETA) with the log lines above
    it, nothing on stdout; every test metric equals the quiet run's."""
    monkeypatch.setattr("models.progress.BAR_DELAY_S", 0.0)  # shown at once, however fast the run
    _, quiet = run
    loud = train(dataset, model=["envelope", "logreg"], out_dir=tmp_path / "loud", seed=0, epochs=2, progress=True)
    cap = capsys.readouterr()
    assert cap.out == ""
    assert "faultgen train: 100%" in cap.err and "2/2" in cap.err, cap.err[-500:]
    assert "[faultgen train] logreg: training" in cap.err
    for name in ("envelope", "logreg"):
        assert _strip_timing(loud["models"][name]["test"]) == _strip_timing(quiet["models"][name]["test"])
