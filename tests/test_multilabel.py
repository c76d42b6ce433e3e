"""Multi-label mode (combined faults): class-list helpers, metrics, and train / evaluate / predict on
FABRICATED rows (tests/fabricated.py; a combined fault adds the impact trains of its kinds).  The
estimators' multi-label learning and scikit-learn conventions: tests/test_estimators.py."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

import fabricated as fab
from faultgen.errors import FaultgenError, ParameterError
from models.artifacts import load_model
from models.classes import decode, fault_kinds, kind_matrix, multi_hot, resolve_mode
from models.metrics import decoded_columns, multilabel_metrics
from models.train import evaluate, predict, train

CLASSES = ["healthy", "outer", "inner", "inner+outer"]
KINDS = ["outer", "inner"]
WINDOW = 4096
MODELS = ["envelope", "logreg", "cnn"]


def test_fault_kinds_mode_and_decoding():
    assert fault_kinds(CLASSES) == ("outer", "inner")  # FAULT_KINDS order, as Recipe.fault_kinds
    assert fault_kinds(["healthy", "ball+cage+inner"]) == ("inner", "ball", "cage")
    assert resolve_mode(CLASSES) == "multilabel" and resolve_mode(["healthy", "outer"]) == "multiclass"
    assert resolve_mode(CLASSES, False) == "multiclass" and resolve_mode(["healthy", "outer"], True) == "multilabel"
    with pytest.raises(ParameterError, match="multi-label classes must be"):
        resolve_mode(["healthy", "unknown"], True)
    with pytest.raises(ParameterError) as e:
        fault_kinds(["healthy", "outer+rust"])
    assert e.value.field == "classes"
    np.testing.assert_array_equal(kind_matrix(CLASSES, KINDS), [[0, 0], [1, 0], [0, 1], [1, 1]])
    np.testing.assert_array_equal(multi_hot([3, 0, 1], CLASSES, KINDS), [[1, 1], [0, 0], [1, 0]])
    # healthy = no kind on; kinds sorted and '+'-joined like the recipes' class names
    assert decode([[0, 0], [1, 0], [0, 1], [1, 1]], KINDS).tolist() == CLASSES
    assert decoded_columns(CLASSES, KINDS) == CLASSES  # every combination declared
    assert decoded_columns(["healthy", "outer", "inner"], KINDS) == ["healthy", "outer", "inner", "other"]


def test_multilabel_metrics_agree_with_sklearn():
    from sklearn.metrics import accuracy_score, f1_score, hamming_loss, precision_score, recall_score

    rng = np.random.default_rng(0)
    y = rng.integers(0, 3, 200)  # classes healthy / outer / inner: inner+outer is undeclared ("other")
    classes = CLASSES[:3]
    P = rng.uniform(0, 1, (200, 2))
    m = multilabel_metrics(y, P, classes, KINDS)
    T, H = multi_hot(y, classes, KINDS), (P > 0.5).astype(int)
    for fn, key in ((f1_score, "per_kind_f1"), (recall_score, "per_kind_recall"),
                    (precision_score, "per_kind_precision")):
        assert [m[key][k] for k in KINDS] == pytest.approx(fn(T, H, average=None).tolist())
    assert m["subset_accuracy"] == pytest.approx(accuracy_score(T, H))
    assert m["hamming_loss"] == pytest.approx(hamming_loss(T, H))
    assert m["macro_f1_kinds"] == pytest.approx(f1_score(T, H, average="macro"))
    cm = np.array(m["confusion_matrix"])
    assert m["confusion_columns"] == ["healthy", "outer", "inner", "other"] and cm.shape == (3, 4)
    assert cm[:, 3].sum() == int((H.sum(axis=1) == 2).sum()) and cm.sum() == 200
    names = decode(H, KINDS)
    truth = np.asarray(classes, dtype=object)[y]
    assert m["accuracy"] == pytest.approx(np.mean(names == truth)) == pytest.approx(m["subset_accuracy"])
    rec = [np.mean(names[truth == c] == c) for c in classes]
    assert m["balanced_accuracy"] == pytest.approx(np.mean(rec))


@pytest.fixture(scope="module")
def ml_dataset(tmp_path_factory):
    return fab.build(tmp_path_factory.mktemp("ml_ds"), classes=CLASSES, window=WINDOW,
                     per_class=(("train", 5), ("validation", 2), ("test", 3)))


@pytest.fixture(scope="module")
def ml_run(ml_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("ml_runs") / "ml"
    return out, train(ml_dataset, model=MODELS, out_dir=out, seed=0, epochs=3, progress=False)


def test_combined_classes_train_multilabel_automatically(ml_run):
    out, m = ml_run
    assert m["mode"] == "multilabel" and m["fault_kinds"] == KINDS and m["classes"] == CLASSES
    assert "> 0.5" in m["decision"]
    for name in MODELS:
        t = m["models"][name]["test"]
        for level in ("window", "recording"):
            r = t[level]
            assert set(r["per_kind_f1"]) == set(KINDS) and r["confusion_columns"] == CLASSES
            assert np.array(r["confusion_matrix"]).shape == (4, 4) and np.sum(r["confusion_matrix"]) == r["n"]
            assert 0 <= r["hamming_loss"] <= 1 and r["subset_accuracy"] == pytest.approx(r["accuracy"])
            assert r["balanced_accuracy"] is not None
        cfg = json.loads((out / name / "config.json").read_text())
        assert cfg["mode"] == "multilabel" and cfg["fault_kinds"] == KINDS and cfg["classes"] == CLASSES
        preds = pd.read_csv(out / name / "test_predictions.csv")
        assert {"recording_id", "p_outer", "p_inner", "prediction"} <= set(preds.columns)
        assert set(preds["prediction"]) <= set(CLASSES)
    # the feature pipeline reads the impact timing of both kinds: a stated score on 12 test recordings
    r = m["models"]["logreg"]["test"]["recording"]
    assert min(r["per_kind_f1"].values()) >= 0.7 and r["subset_accuracy"] >= 0.5, r
    assert m["models"]["logreg"]["info"]["selected_on"].startswith("mean per-kind validation log loss")
    cnn = json.loads((out / "cnn" / "config.json").read_text())
    assert cnn["estimator_target"] == "multilabel" and cnn["estimator_classes"] == KINDS
    report = (out / "report.md").read_text()
    assert "### Multi-label" in report and "Hamming loss" in report and "](per_kind_f1.png)" in report
    assert (out / "per_kind_f1.png").stat().st_size > 1000 and (out / "confusion_matrices.png").is_file()


def test_multilabel_predict_and_evaluate(ml_run, ml_dataset):
    out, m = ml_run
    f = ml_dataset / "data" / "test-00000-of-00001.parquet"
    for name in MODELS:
        df = predict(out / name, f)
        assert list(df.columns) == ["recording_id", "p_outer", "p_inner", "prediction"]
        P = df[["p_outer", "p_inner"]].to_numpy()
        assert np.all((P > 0) & (P < 1))
        assert df["prediction"].tolist() == decode(P > 0.5, KINDS).tolist()
        ev = evaluate(out / name, ml_dataset)
        assert ev["mode"] == "multilabel" and ev["fault_kinds"] == KINDS
        assert ev["recording"] == m["models"][name]["test"]["recording"]


def test_unknown_or_mismatched_mode_is_refused(ml_run, ml_dataset, tmp_path, capsys):
    from faultgen.cli import main

    out, _ = ml_run
    f = ml_dataset / "data" / "test-00000-of-00001.parquet"
    for name in ("cnn", "envelope"):
        d = tmp_path / f"alien-{name}"
        shutil.copytree(out / name, d)
        cfg = json.loads((d / "config.json").read_text())
        (d / "config.json").write_text(json.dumps({**cfg, "mode": "ranking"}))
        with pytest.raises(FaultgenError, match="mode 'ranking' is unknown"):
            load_model(d)
        assert main(["predict", "--model", str(d), "--input", str(f)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "ranking" in err and "Traceback" not in err
    d = tmp_path / "cnn-as-multiclass"
    shutil.copytree(out / "cnn", d)
    cfg = json.loads((d / "config.json").read_text())
    (d / "config.json").write_text(json.dumps({**cfg, "mode": "multiclass"}))
    with pytest.raises(FaultgenError, match="do not match mode 'multiclass'"):
        load_model(d)


def test_multi_label_flag_forces_or_disables(ml_dataset, tmp_path, capsys):
    from faultgen.cli import main

    # disabled: one output per class (the combined class is a class of its own)
    m = train(ml_dataset, model="logreg", out_dir=tmp_path / "mc", multi_label=False, progress=False)
    assert m["mode"] == "multiclass" and "p_inner+outer" in pd.read_csv(tmp_path / "mc/logreg/test_predictions.csv")
    # the classical diagnoser decides combined classes only multi-label: one line, exit 2
    rc = main(["train", "--data", str(ml_dataset), "--model", "envelope", "--out", str(tmp_path / "e"),
               "--no-multi-label", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "multi_label" in err
    # forced on a class list without a combined class: the undeclared combination is 'other'
    d = fab.build(tmp_path / "ds3", classes=["healthy", "outer", "inner"], window=WINDOW,
                  per_class=(("train", 3), ("test", 2)))
    m = train(d, model="logreg", out_dir=tmp_path / "forced", multi_label=True, progress=False)
    assert m["mode"] == "multilabel" and m["fault_kinds"] == KINDS
    assert m["models"]["logreg"]["test"]["recording"]["confusion_columns"][-1] == "other"


def test_breakdowns_by_visibility_use_faulty_recordings_only():
    from models.metrics import breakdowns, per_recording

    rng = np.random.default_rng(1)
    y = np.repeat([0, 1, 2, 3], 10)
    P = np.clip(multi_hot(y, CLASSES, KINDS) * 0.8 + rng.uniform(0, 0.3, (40, 2)), 0, 1)
    meta = pd.DataFrame({"recording_id": [f"r{i}" for i in range(40)],
                         "fault_visibility": np.where(y == 0, np.nan, rng.uniform(0, 1, 40)),
                         "snr_db": rng.uniform(0, 30, 40)})
    rec = per_recording(meta["recording_id"], y, P, meta, CLASSES, KINDS)
    assert rec["prediction"].tolist() == decode(P > 0.5, KINDS).tolist()
    br, edges = breakdowns(rec, None, CLASSES, KINDS)
    vis = br["fault_visibility"]
    assert sum(b["n"] for b in vis["bins"]) == 30 and vis["overall"]["n_faulty"] == 30
    assert all("recall_faulty" in b for b in vis["bins"])
    assert all("subset_accuracy" in b and "hamming_loss" in b for b in br["snr_db"]["bins"])


def test_combined_recipe_declares_a_multilabel_task_and_readme_stays_small():
    from pathlib import Path

    from faultgen.dataset.recipe import Recipe

    root = Path(__file__).resolve().parent.parent
    r = Recipe.load(root / "datasets" / "combined.toml")
    assert r.classes == CLASSES and r.fault_kinds == KINDS == list(fault_kinds(r.classes))
    assert resolve_mode(r.classes) == "multilabel"
    assert [r.multi_hot(c) for c in CLASSES] == kind_matrix(CLASSES, KINDS).tolist()
    assert r.dataset["recordings"] <= 400 and r.dataset["duration"] <= 0.5  # generation stays ~1 min
    assert (root / "README.md").stat().st_size <= 8192
