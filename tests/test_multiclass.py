"""Multi-class plumbing (classes from the manifest, p_<class> columns, confusion matrices, per-class
recall, model folders) on FABRICATED rows (tests/fabricated.py: impulse trains at BPFO / BPFI /
2×BSF with shaft / cage modulation; not the simulator, whose inner-race and ball faults land later)."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

import fabricated as fab
from faultgen.errors import FaultgenError
from models.artifacts import load_model
from models.classes import class_index, manifest_classes
from models.data import read_split
from models.train import evaluate, predict, train
from models.windows import WindowSpec, make_windows

WINDOW = 4096
MODELS = ["envelope", "logreg", "forest", "cnn"]  # gboost: same code path as forest, 4x the trees


@pytest.fixture(scope="module")
def mc_dataset(tmp_path_factory):
    return fab.build(tmp_path_factory.mktemp("mc_ds"), window=WINDOW)


@pytest.fixture(scope="module")
def mc_run(mc_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("mc_runs") / "mc"
    return out, train(mc_dataset, model=MODELS, out_dir=out, seed=0, epochs=3, progress=False)


def test_class_index_from_fault_then_label():
    assert class_index({"fault": "inner", "label": -1}, tuple(fab.CLASSES)) == 2
    assert class_index({"fault": "inner", "label": -1}, ("healthy", "outer")) == -1  # 'other' in the binary task
    assert class_index({"fault": None, "label": 1}, ("healthy", "outer")) == 1
    assert class_index({"fault": None, "label": 7}, ("healthy", "outer")) == -1
    assert manifest_classes({}) == ("healthy", "outer")
    assert manifest_classes({"classes": fab.CLASSES}) == tuple(fab.CLASSES)
    for bad in (["healthy"], ["healthy", "healthy"], "healthy,outer", [1, 2]):
        with pytest.raises(FaultgenError, match="classes"):
            manifest_classes({"classes": bad})


def test_windows_carry_classes_and_characteristic_orders(mc_dataset):
    spec = WindowSpec("accel", fab.FS, WINDOW, WINDOW // 2)
    b = read_split(mc_dataset, "test", "accel")
    w = make_windows(b, spec, require_labels=True, classes=fab.CLASSES)
    assert w.classes == tuple(fab.CLASSES) and np.bincount(w.label).tolist() == [len(w) // 4] * 4
    o = fab.orders()
    np.testing.assert_allclose(w.orders[0], [o["bpfo"], o["bpfi"], o["bsf"], o["ftf"]], rtol=1e-9)
    assert set(w.class_names()) == set(fab.CLASSES)
    binary = make_windows(b, spec, require_labels=True)  # default classes: inner and ball dropped
    assert set(binary.class_names()) == {"healthy", "outer"}
    assert binary.recordings.attrs["n_dropped_unlabelled"] == 4


def test_multiclass_run_metrics_report_and_files(mc_run, mc_dataset):
    out, m = mc_run
    assert m["classes"] == fab.CLASSES
    assert m["dataset"]["splits"]["train"]["per_class"] == {c: 4 for c in fab.CLASSES}
    for name in MODELS:
        r = m["models"][name]
        for level in ("window", "recording"):
            t = r["test"][level]
            cm = np.array(t["confusion_matrix"])
            assert cm.shape == (4, 4) and cm.sum() == t["n"]
            assert cm.sum(axis=1).tolist() == [t["n_per_class"][c] for c in fab.CLASSES]
            rec = {c: cm[k, k] / cm[k].sum() for k, c in enumerate(fab.CLASSES)}
            assert t["per_class_recall"] == pytest.approx(rec)
            assert t["balanced_accuracy"] == pytest.approx(np.mean(list(rec.values())))
            assert 0.0 <= t["macro_f1"] <= 1.0
        cfg = json.loads((out / name / "config.json").read_text())
        assert cfg["classes"] == fab.CLASSES and cfg["format_version"] == 2
        preds = pd.read_csv(out / name / "test_predictions.csv")
        assert [f"p_{c}" for c in fab.CLASSES] <= list(preds.columns)
        assert set(preds["prediction"]) <= set(fab.CLASSES)
    # the fabricated classes differ clearly in their impact timing: the classical diagnoser (thresholds
    # fitted on the train split) and a feature model must find them
    for name in ("envelope", "logreg"):
        assert m["models"][name]["test"]["recording"]["balanced_accuracy"] >= 0.75, name
    thr = json.loads((out / "envelope" / "config.json").read_text())["thresholds"]
    assert set(thr) == {"outer", "inner", "ball"} and all(v > 1 for v in thr.values())
    assert m["models"]["logreg"]["info"]["selected_on"].startswith("validation log loss (GridSearchCV")
    assert len(m["models"]["logreg"]["info"]["selection"]) == 3
    report = (out / "report.md").read_text()
    assert "Per-class recall" in report
    assert all(f" {c} " in report for c in fab.CLASSES)
    assert (out / "confusion_matrices.png").stat().st_size > 1000 and "](confusion_matrices.png)" in report


def test_multiclass_predict_and_evaluate(mc_run, mc_dataset):
    out, m = mc_run
    f = mc_dataset / "data" / "test-00000-of-00001.parquet"
    for name in ("envelope", "cnn", "logreg"):
        df = predict(out / name, f)
        assert list(df.columns) == ["recording_id"] + [f"p_{c}" for c in fab.CLASSES] + ["prediction"]
        P = df[[f"p_{c}" for c in fab.CLASSES]].to_numpy()
        np.testing.assert_allclose(P.sum(axis=1), 1.0, atol=1e-9)
        assert list(df["prediction"]) == [fab.CLASSES[k] for k in P.argmax(axis=1)]
        ev = evaluate(out / name, mc_dataset)
        assert ev["classes"] == fab.CLASSES and ev["recording"] == m["models"][name]["test"]["recording"]


def test_train_split_missing_a_class_is_an_error(tmp_path):
    d = fab.build(tmp_path / "ds", per_class=(("train", 1), ("test", 1)), classes=["healthy", "outer"],
                  manifest_classes=False, window=WINDOW)
    man = json.loads((d / "manifest.json").read_text())
    man["classes"] = ["healthy", "outer", "inner"]
    (d / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(FaultgenError, match="no recordings of class"):
        train(d, model="logreg", out_dir=tmp_path / "out", progress=False)


def test_unknown_kind_and_old_format_are_refused(mc_run, mc_dataset, tmp_path, capsys):
    from faultgen.cli import main

    out, _ = mc_run
    d = tmp_path / "alien"
    shutil.copytree(out / "logreg", d)
    cfg = json.loads((d / "config.json").read_text())
    (d / "config.json").write_text(json.dumps({**cfg, "kind": "quantum"}))
    with pytest.raises(FaultgenError, match="kind 'quantum' is unknown"):
        load_model(d)
    f = mc_dataset / "data" / "test-00000-of-00001.parquet"
    assert main(["predict", "--model", str(d), "--input", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "quantum" in err and "unknown" in err
    (d / "config.json").write_text(json.dumps({**cfg, "format_version": 1}))
    with pytest.raises(FaultgenError, match="retrain"):
        load_model(d)


def test_drop_invisible_keeps_healthy_and_unknown_visibility():
    import numpy as np
    import pandas as pd

    from models.data import RowBatch, drop_invisible

    meta = pd.DataFrame({"recording_id": list("abcde"), "fault": ["healthy", "outer", "outer", "inner", "outer"],
                         "fault_visibility": [np.nan, 0.01, 0.5, 0.04, np.nan]})
    b = RowBatch(meta, [np.zeros(4, np.float32) + i for i in range(5)], "accel")
    kept, n = drop_invisible(b, 0.05)
    assert n == 2 and kept.meta["recording_id"].tolist() == ["a", "c", "e"]
    assert [float(s[0]) for s in kept.signals] == [0.0, 2.0, 4.0]
    same, n0 = drop_invisible(b, 0.0)
    assert n0 == 0 and same is b
