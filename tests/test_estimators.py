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
                                        num_threads=1)], expected_failed_checks=_expected_failures)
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


def _windows(per_class=6, classes=("healthy", "outer", "inner", "ball"), seed=0, n=4096):
    rng = np.random.default_rng(seed)
    X, y, rpm = [], [], []
    for _ in range(per_class):
        for c in classes:
            r = float(rng.uniform(1500, 2100))
            X.append(fab.signal(c, r, n / fab.FS, rng))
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
