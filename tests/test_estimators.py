"""scikit-learn conventions of every model.

* Feature pipelines (logreg, forest, gboost) and the CNN: the full ``parametrize_with_checks``
  suite; a Pipeline is expected to fail three checks by design (:data:`PIPELINE_EXPECTED_FAILURES`).  The CNN runs it in a small configuration (first_kernel 1, width 2, 2 epochs), because the
  checks feed a handful of features (2–10 "samples") and the default wide first kernel (64) needs
  windows of at least 64 samples.  Its window length is then inferred from ``X`` in ``fit``.
* The classical diagnoser: its input rows are ``rpm``, four characteristic frequencies [Hz] and the
  window's samples (:func:`models.diagnoser.pack`), so the data checks of ``check_estimator``
  (random blobs, 2–10 features, NaN/inf, sparse, 1-sample) cannot form valid rows; the API checks
  that need no data run here, plus clone / Pipeline / GridSearchCV with a PredefinedSplit /
  cross_val_score on fabricated windows.
"""
from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, PredefinedSplit, cross_val_score
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import FunctionTransformer
from sklearn.utils import estimator_checks as ec
from sklearn.utils.estimator_checks import parametrize_with_checks

import fabricated as fab
from faultgen.errors import ParameterError
from models.baselines import make_pipeline
from models.cnn import CNNClassifier
from models.diagnoser import ClassicalDiagnoser, pack


def _small_forest():
    return make_pipeline("forest").set_params(clf__n_estimators=10)


def _small_gboost():
    return make_pipeline("gboost").set_params(clf__max_iter=20)


#: Checks a scikit-learn Pipeline does not pass by design, with the reason.
PIPELINE_EXPECTED_FAILURES = {
    "check_estimators_overwrite_params": "Pipeline fits its step objects in place (sklearn.pipeline design)",
    "check_dont_overwrite_parameters": "Pipeline fits its step objects in place (sklearn.pipeline design)",
    "check_estimators_nan_inf": "NaN is a valid feature value (undefined envelope ratios): imputed or native in HGB",
}


def _expected_failures(est):
    return PIPELINE_EXPECTED_FAILURES if isinstance(est, Pipeline) else {}


@parametrize_with_checks([make_pipeline("logreg"), _small_forest(), _small_gboost(),
                          CNNClassifier(epochs=2, width=2, first_kernel=1, first_stride=1, batch_size=16,
                                        num_threads=1),
                          CNNClassifier(epochs=2, width=2, first_kernel=1, first_stride=1, batch_size=16,
                                        num_threads=1, n_networks=2)], expected_failed_checks=_expected_failures)
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)


# -- classical diagnoser --------------------------------------------------------------------------------
@pytest.mark.parametrize("check", [ec.check_no_attributes_set_in_init, ec.check_parameters_default_constructible,
                                   ec.check_get_params_invariance, ec.check_set_params,
                                   ec.check_estimator_cloneable, ec.check_estimator_repr,
                                   ec.check_do_not_raise_errors_in_init_or_set_params,
                                   ec.check_estimators_unfitted])
def test_diagnoser_api_checks(check):
    check("ClassicalDiagnoser", ClassicalDiagnoser(fs=fab.FS))


def _windows(per_class=6, classes=("healthy", "outer", "inner", "ball"), seed=0, n=4096, ring_hz=None, amp=3.0):
    rng = np.random.default_rng(seed)
    X, y, rpm = [], [], []
    for _ in range(per_class):
        for c in classes:
            r = float(rng.uniform(1500, 2100))
            X.append(fab.signal(c, r, n / fab.FS, rng, amp=amp, ring_hz=ring_hz))
            y.append(c)
            rpm.append(r)
    o = fab.orders()
    rpm = np.array(rpm)
    freqs = np.column_stack([o[k] * rpm / 60.0 for k in ("bpfo", "bpfi", "bsf", "ftf")])
    return pack(np.array(X), rpm, freqs), np.array(y)


@pytest.fixture(scope="module")
def packed():
    return _windows(6), _windows(3, seed=1)


def test_diagnoser_classifies_fabricated_families(packed):
    (X, y), (Xt, yt) = packed
    est = ClassicalDiagnoser(fs=fab.FS).fit(X, y)
    assert list(est.classes_) == ["ball", "healthy", "inner", "outer"]
    assert set(est.thresholds_) == {"ball", "inner", "outer"}
    P = est.predict_proba(Xt)
    np.testing.assert_allclose(P.sum(axis=1), 1.0)
    assert est.score(Xt, yt) >= 0.75
    assert list(est.predict(Xt)) == list(est.classes_[P.argmax(axis=1)])
    # fixed thresholds are used as given; the binary task keeps p_outer = logistic(ln(s/t)/T)
    fixed = ClassicalDiagnoser(fs=fab.FS, thresholds={"outer": 5.0}).fit(X[np.isin(y, ["healthy", "outer"])],
                                                                        y[np.isin(y, ["healthy", "outer"])])
    assert fixed.thresholds_ == {"outer": 5.0}


def test_diagnoser_in_pipeline_gridsearch_predefined_split_and_cv(packed):
    (X, y), (Xv, yv) = packed
    XX, yy = np.vstack([X, Xv]), np.concatenate([y, yv])
    fold = np.r_[np.full(len(X), -1), np.zeros(len(Xv), dtype=int)]
    gs = GridSearchCV(Pipeline([("id", FunctionTransformer()), ("diag", ClassicalDiagnoser(fs=fab.FS))]),
                      {"diag__n_harmonics": [2, 3]}, cv=PredefinedSplit(fold), scoring="balanced_accuracy")
    gs.fit(XX, yy)
    assert gs.best_params_["diag__n_harmonics"] in (2, 3) and gs.best_score_ >= 0.6
    s = cross_val_score(clone(ClassicalDiagnoser(fs=fab.FS)), X, y, cv=2)
    assert s.shape == (2,) and np.all(s >= 0.5)


def test_diagnoser_validates_in_fit(packed):
    (X, y), _ = packed
    est = ClassicalDiagnoser(fs=None, tol=5.0)  # stored as given ...
    assert est.get_params()["tol"] == 5.0
    with pytest.raises(ParameterError) as e:  # ... and refused by fit, naming the field
        est.fit(X, y)
    assert e.value.field == "fs"
    with pytest.raises(ParameterError) as e:
        ClassicalDiagnoser(fs=fab.FS, tol=5.0).fit(X, y)
    assert e.value.field == "tol"
    with pytest.raises(ParameterError, match="classes must be 'healthy'"):
        ClassicalDiagnoser(fs=fab.FS).fit(X, np.where(y == "ball", "cage", y))
    bad = X.copy()
    bad[0, 2] = 0.0  # no BPFI for one window, inner class present
    with pytest.raises(ParameterError) as e:
        ClassicalDiagnoser(fs=fab.FS).fit(bad, y)
    assert e.value.field == "bpfi_hz"


def test_cnn_multiclass_pipeline_gridsearch_predefined_split(packed):
    (X, y), (Xv, yv) = packed
    Xs, Xvs = X[:, 5:1029].astype(np.float32), Xv[:, 5:1029].astype(np.float32)  # 1024-sample windows
    fold = np.r_[np.full(len(Xs), -1), np.zeros(len(Xvs), dtype=int)]
    pipe = Pipeline([("id", FunctionTransformer()), ("cnn", CNNClassifier(epochs=2, batch_size=8, width=4))])
    gs = GridSearchCV(pipe, {"cnn__lr": [1e-3, 3e-3]}, cv=PredefinedSplit(fold), scoring="balanced_accuracy",
                      refit=False)
    gs.fit(np.vstack([Xs, Xvs]), np.concatenate([y, yv]))
    assert len(gs.cv_results_["params"]) == 2
    clf = clone(pipe.named_steps["cnn"]).fit(Xs, y)
    assert list(clf.classes_) == sorted(set(y)) and clf.net_[-1].out_features == 4
    assert clf.predict_proba(Xvs).shape == (len(Xvs), 4)
    assert cross_val_score(clone(clf), Xs, y, cv=2).shape == (2,)


def test_binary_diagnoser_keeps_the_envelope_score_and_physics_threshold(packed):
    """Healthy vs outer: the outer family score is :func:`envelope_bpfo_score`, so the calibrated
    PHYSICS_THRESHOLD keeps its meaning (the untrained expert baseline of sim2real)."""
    from faultgen.analysis.kurtogram import PHYSICS_THRESHOLD, EnvelopeBaseline

    (X, y), _ = packed
    keep = np.isin(y, ["healthy", "outer"])
    X, y = X[keep], y[keep]
    est = ClassicalDiagnoser(fs=fab.FS).set_fixed(["healthy", "outer"], {"outer": PHYSICS_THRESHOLD})
    old = EnvelopeBaseline(threshold=PHYSICS_THRESHOLD).fit(X[:, 5:], None, fs=fab.FS, bpfo=X[:, 1])
    np.testing.assert_allclose(est.predict_proba(X)[:, 1], old.predict_proba(X[:, 5:])[:, 1], rtol=1e-9)
    assert est.score(X, y) >= 0.75


# -- multi-label (targets: 0/1 indicator over fault kinds) -------------------------------------------
ML_CLASSES = ("healthy", "outer", "inner", "inner+outer")
ML_KINDS = ["outer", "inner"]


def _ml_windows(per_class, seed, n=4096):
    """Fabricated windows of the combined-fault task (packed for the diagnoser), their multi-hot
    targets over ML_KINDS and class names.  Outer impacts ring at 3 kHz, inner ones at 6.5 kHz, so
    a small CNN separates the kinds from a few hundred windows as the envelope features do."""
    from models.classes import multi_hot

    Xp, y = _windows(per_class, classes=ML_CLASSES, seed=seed, n=n, ring_hz={"outer": 3000.0, "inner": 6500.0}, amp=6.0)
    labels = np.array([ML_CLASSES.index(c) for c in y])
    return Xp, multi_hot(labels, ML_CLASSES, ML_KINDS), y


@pytest.fixture(scope="module")
def ml_packed():
    return _ml_windows(40, seed=2), _ml_windows(10, seed=3), _ml_windows(10, seed=4)


def _f1_per_kind(Y, H):
    from sklearn.metrics import f1_score

    return f1_score(Y, H, average=None)


def test_cnn_learns_a_multilabel_problem(ml_packed):
    """One sigmoid per kind: predict_proba [n, 2] in (0, 1), predict = indicator of p > 0.5,
    classes_ = label_names; on the fabricated combined-fault task (impact trains at BPFO and BPFI,
    added for inner+outer) every kind's test F1 >= 0.8 and subset accuracy >= 0.7 (chance: 0.5, 0.25)."""
    (X, Y, _), (Xv, Yv, _), (Xt, Yt, _) = ml_packed
    S = lambda A: A[:, 5:2053].astype(np.float32)  # noqa: E731  (2048 raw samples)
    clf = CNNClassifier(epochs=15, batch_size=16, width=8, patience=5, label_names=ML_KINDS,
                        num_threads=1).fit(S(X), Y, S(Xv), Yv)
    assert clf.multilabel_ and list(clf.classes_) == ML_KINDS and clf.net_[-1].out_features == 2
    P = clf.predict_proba(S(Xt))
    assert P.shape == (len(Xt), 2) and np.all((P > 0) & (P < 1))
    H = clf.predict(S(Xt))
    np.testing.assert_array_equal(H, (P > 0.5).astype(int))
    assert np.all(_f1_per_kind(Yt, H) >= 0.8), _f1_per_kind(Yt, H)
    assert clf.score(S(Xt), Yt) >= 0.7  # subset (exact-match) accuracy
    # label_names must match the columns; a 1-D y with label_names is refused
    with pytest.raises(ParameterError) as e:
        clone(clf).set_params(label_names=["outer"]).fit(S(X), Y)
    assert e.value.field == "label_names"
    with pytest.raises(ParameterError, match="multi-label"):
        clone(clf).fit(S(X), np.array(["a", "b"] * (len(X) // 2)))


def test_cnn_multilabel_pipeline_gridsearch_predefined_split_clone_and_save(ml_packed, tmp_path):
    (X, Y, _), (Xv, Yv, _), _ = ml_packed
    Xs, Xvs = X[:, 5:1029].astype(np.float32), Xv[:, 5:1029].astype(np.float32)
    fold = np.r_[np.full(len(Xs), -1), np.zeros(len(Xvs), dtype=int)]
    pipe = Pipeline([("id", FunctionTransformer()),
                     ("cnn", CNNClassifier(epochs=2, batch_size=16, width=4, label_names=ML_KINDS))])
    gs = GridSearchCV(pipe, {"cnn__lr": [1e-3, 3e-3]}, cv=PredefinedSplit(fold), scoring="f1_macro", refit=True)
    gs.fit(np.vstack([Xs, Xvs]), np.vstack([Y, Yv]))
    assert len(gs.cv_results_["params"]) == 2 and gs.predict(Xvs).shape == Yv.shape
    c = clone(pipe.named_steps["cnn"])
    assert c.get_params()["label_names"] == ML_KINDS and not hasattr(c, "net_")
    assert cross_val_score(clone(c), Xs, Y, cv=2).shape == (2,)
    fitted = c.fit(Xs, Y)
    fitted.save(tmp_path / "m")
    back = CNNClassifier.load(tmp_path / "m")
    assert back.multilabel_ and list(back.classes_) == ML_KINDS
    np.testing.assert_allclose(back.predict_proba(Xvs), fitted.predict_proba(Xvs), rtol=1e-6)


@pytest.mark.parametrize("name", ["logreg", "forest", "gboost"])
def test_feature_pipelines_learn_a_multilabel_problem(ml_packed, name):
    """MultiOutputClassifier pipelines selected by GridSearchCV + PredefinedSplit on the mean
    per-kind validation log loss; every kind's test F1 >= 0.8 on the fabricated combined task."""
    from models.baselines import kind_probabilities, select_and_fit
    from models.windows import WindowSpec, Windows

    def feats(A):
        o = fab.orders()
        spec = WindowSpec("accel", fab.FS, A.shape[1] - 5, 512)
        rpm = A[:, 0]
        orders = np.column_stack([o[k] * np.ones(len(A)) for k in ("bpfo", "bpfi", "bsf", "ftf")])
        w = Windows(A[:, 5:].astype(np.float32), np.arange(len(A)).astype(str).astype(object),
                    np.zeros(len(A), int), rpm, orders[:, 0], spec, None, orders, ML_CLASSES)
        from models.baselines import window_features

        return window_features(w, families=ML_CLASSES)[0]

    (X, Y, _), (Xv, Yv, _), (Xt, Yt, _) = ml_packed
    kw = {}
    pipe, info = select_and_fit(name, feats(X), Y, feats(Xv), Yv, seed=0, **kw)
    assert info["selected_on"].startswith("mean per-kind validation log loss (GridSearchCV")
    assert len(info["selection"]) == 2 + (name == "logreg") and "val_macro_f1" in info["selection"][0]
    P = kind_probabilities(pipe, feats(Xt))
    assert P.shape == (len(Xt), 2)
    f1 = _f1_per_kind(Yt, (P > 0.5).astype(int))
    assert np.all(f1 >= 0.8), (name, f1)


def test_diagnoser_multilabel_each_family_decides_alone(ml_packed):
    (X, Y, _), _, (Xt, Yt, yt) = ml_packed
    est = ClassicalDiagnoser(fs=fab.FS, label_names=ML_KINDS).fit(X, Y)
    assert list(est.classes_) == ML_KINDS and set(est.thresholds_) == set(ML_KINDS)
    P, H = est.predict_proba(Xt), est.predict(Xt)
    assert P.shape == (len(Xt), 2) and np.all((P > 0) & (P < 1))
    np.testing.assert_array_equal(H, (P > 0.5).astype(int))  # r_c > 1 <=> logistic(ln r_c / T) > 0.5
    assert np.all(_f1_per_kind(Yt, H) >= 0.8), _f1_per_kind(Yt, H)
    assert clone(est).get_params()["label_names"] == ML_KINDS
    with pytest.raises(ParameterError) as e:
        ClassicalDiagnoser(fs=fab.FS).fit(X, Y)  # a multi-label y needs the family of every column
    assert e.value.field == "label_names"
    with pytest.raises(ParameterError) as e:
        ClassicalDiagnoser(fs=fab.FS, label_names=["outer", "cage"]).fit(X, Y)
    assert e.value.field == "label_names"


@pytest.mark.parametrize("multilabel", [False, True])
def test_cnn_seed_ensemble_is_the_mean_of_its_networks(tmp_path, multilabel):
    """n_networks = 3: the probabilities equal the mean of three one-network classifiers trained
    alone with seeds s, s+1, s+2 (each early-stopped on its own); saved and loaded unchanged."""
    rng = np.random.default_rng(0)
    X = rng.standard_normal((120, 256)).astype(np.float32)
    y = (X[:, :20].sum(axis=1) > 0).astype(int)
    X[y == 1, 100:110] += 2.0
    if multilabel:
        y = np.column_stack([y, X[:, 200] > 0]).astype(int)
    kw = dict(window=256, first_kernel=16, first_stride=4, epochs=4, batch_size=16, patience=2)
    if multilabel:
        kw["label_names"] = ["a", "b"]
    ens = CNNClassifier(n_networks=3, seed=5, **kw).fit(X[:80], y[:80], X[80:], y[80:])
    singles = [CNNClassifier(seed=5 + k, **kw).fit(X[:80], y[:80], X[80:], y[80:]) for k in range(3)]
    mean = np.mean([s.predict_proba(X) for s in singles], axis=0)
    np.testing.assert_allclose(ens.predict_proba(X), mean, atol=1e-12)
    def losses(history):
        return [(h["train_loss"], h["val_loss"]) for h in history]

    assert ens.best_epochs_ == [s.best_epoch_ for s in singles]
    assert [losses(h) for h in ens.histories_] == [losses(s.history_) for s in singles]
    assert np.abs(singles[0].predict_proba(X) - mean).max() > 1e-4  # the networks do differ
    ens.save(tmp_path / "m")
    back = CNNClassifier.load(tmp_path / "m")
    assert back.n_networks == 3 and back.best_epochs_ == ens.best_epochs_
    np.testing.assert_allclose(back.predict_proba(X), mean, atol=1e-12)
    with pytest.raises(ParameterError, match="n_networks"):
        CNNClassifier(n_networks=0, **kw).fit(X, y)
