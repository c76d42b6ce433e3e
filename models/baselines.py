"""Classical baselines: scikit-learn pipelines on hand-made features, and the envelope detector.

Feature baselines (``logreg``, ``forest``, ``gboost``) take the scale-free feature matrix of
:func:`faultgen.analysis.features.feature_matrix` (time-domain shape factors and envelope-spectrum BPFO
harmonic ratios; needs each window's rpm and BPFO order) and run

* ``logreg``: median imputation -> StandardScaler -> LogisticRegression (class-balanced);
* ``forest``: median imputation -> RandomForestClassifier (class-balanced);
* ``gboost``: HistGradientBoostingClassifier (handles NaN itself).

:data:`PARAM_GRIDS` lists the few settings tried per model; :mod:`models.train` keeps the one
with the lowest validation log loss (the first on ties and without a validation split).
All estimators are seeded.

``envelope`` is :class:`faultgen.analysis.kurtogram.EnvelopeBaseline` (fast kurtogram band selection +
squared envelope spectrum at the BPFO harmonics) on raw windows; only its score threshold is
fitted on the training windows.
"""
from __future__ import annotations

import numpy as np

from faultgen.errors import ParameterError

FEATURE_MODELS = ("logreg", "forest", "gboost")

#: Number of BPFO harmonics in the feature matrix.
N_HARMONICS = 5

#: Settings tried per feature model (first = default).
PARAM_GRIDS = {
    "logreg": [{"clf__C": 1.0}, {"clf__C": 0.1}, {"clf__C": 10.0}],
    "forest": [{"clf__min_samples_leaf": 2}, {"clf__min_samples_leaf": 8}],
    "gboost": [{"clf__learning_rate": 0.1}, {"clf__learning_rate": 0.03}],
}


def make_pipeline(name: str, seed: int = 0, n_jobs: int | None = None):
    """Unfitted scikit-learn :class:`~sklearn.pipeline.Pipeline` for ``name`` in :data:`FEATURE_MODELS`."""
    from sklearn.ensemble import HistGradientBoostingClassifier, RandomForestClassifier
    from sklearn.impute import SimpleImputer
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    seed = int(seed)
    if name == "logreg":
        return Pipeline([("impute", SimpleImputer(strategy="median", keep_empty_features=True)),
                         ("scale", StandardScaler()),
                         ("clf", LogisticRegression(C=1.0, max_iter=5000, class_weight="balanced",
                                                    random_state=seed))])
    if name == "forest":
        return Pipeline([("impute", SimpleImputer(strategy="median", keep_empty_features=True)),
                         ("clf", RandomForestClassifier(n_estimators=200, min_samples_leaf=2,
                                                        class_weight="balanced", n_jobs=n_jobs,
                                                        random_state=seed))])
    if name == "gboost":
        return Pipeline([("clf", HistGradientBoostingClassifier(max_iter=200, learning_rate=0.1,
                                                                max_leaf_nodes=15, l2_regularization=1e-3,
                                                                early_stopping=False,
                                                                class_weight="balanced",
                                                                random_state=seed))])
    raise ParameterError("model", name, f"must be one of {FEATURE_MODELS}")


def window_features(windows, n_harmonics: int = N_HARMONICS):
    """``(X, names)`` of :func:`faultgen.analysis.features.feature_matrix` for a :class:`models.windows.Windows`
    (per-window rpm and BPFO order); non-finite entries become NaN.  Cached on the Windows object."""
    from faultgen.analysis.features import feature_matrix

    key = ("features", int(n_harmonics))
    if key not in windows.cache:
        X, names = feature_matrix(windows.X, windows.fs, windows.rpm, windows.bpfo_order,
                                  n_harmonics=n_harmonics)
        X = np.where(np.isfinite(X), X, np.nan)
        windows.cache[key] = (X, list(names))
    return windows.cache[key]


def make_envelope(**kw):
    """Unfitted :class:`faultgen.analysis.kurtogram.EnvelopeBaseline` (threshold fitted by ``fit``)."""
    from faultgen.analysis.kurtogram import EnvelopeBaseline

    return EnvelopeBaseline(**kw)
