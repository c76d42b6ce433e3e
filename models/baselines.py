"""Classical baselines: scikit-learn pipelines on hand-made features.

Feature baselines (``logreg``, ``forest``, ``gboost``) take the scale-free feature matrix of
:func:`faultgen.analysis.features.feature_matrix` (time-domain shape factors and envelope-spectrum BPFO
harmonic ratios; needs each window's rpm and BPFO order) — plus, when the classes include ``inner``
/ ``ball``, the same envelope-spectrum ratios at the BPFI / 2×BSF harmonics — and run

* ``logreg``: median imputation -> StandardScaler -> LogisticRegression (class-balanced);
* ``forest``: median imputation -> RandomForestClassifier (class-balanced);
* ``gboost``: HistGradientBoostingClassifier (handles NaN itself).

All are multi-class (class-balanced).  :data:`PARAM_GRIDS` lists the few settings tried per
model; :func:`select_and_fit` runs :class:`~sklearn.model_selection.GridSearchCV` with a
:class:`~sklearn.model_selection.PredefinedSplit` (fit on the train split, score on the validation
split: validation log loss, the first setting on ties), then fits the chosen setting on the train
split.  Without a validation split (or one lacking a class) the first setting is used.  All
estimators are seeded.  The training-free baseline is :mod:`models.diagnoser`.
"""
from __future__ import annotations

import numpy as np

from faultgen.errors import ParameterError

FEATURE_MODELS = ("logreg", "forest", "gboost")

#: Number of BPFO harmonics in the feature matrix.
N_HARMONICS = 5

#: Settings tried per feature model (GridSearchCV grids; the first value = default).
PARAM_GRIDS = {
    "logreg": {"clf__C": [1.0, 0.1, 10.0]},
    "forest": {"clf__min_samples_leaf": [2, 8]},
    "gboost": {"clf__learning_rate": [0.1, 0.03]},
}

#: Extra envelope-spectrum families of the feature matrix: class -> (order column, multiple).
EXTRA_FAMILIES = {"inner": ("bpfi", 1.0), "ball": ("bsf", 2.0)}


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


def select_and_fit(name: str, Xtr, ytr, Xva=None, yva=None, seed: int = 0, n_jobs: int | None = None):
    """``(fitted pipeline, info)``: GridSearchCV over :data:`PARAM_GRIDS` with a PredefinedSplit
    (train rows fold -1, validation rows fold 0; scoring neg. log loss, refit=False), then the best
    setting fitted on the train rows only, so validation scores stay honest."""
    from sklearn.base import clone
    from sklearn.model_selection import GridSearchCV, PredefinedSplit

    base = make_pipeline(name, seed, n_jobs=n_jobs)
    grid = PARAM_GRIDS[name]
    has_val = Xva is not None and len(Xva) > 0 and set(np.unique(yva)) == set(np.unique(ytr))
    if not has_val:
        best = {k: v[0] for k, v in grid.items()}
        return clone(base).set_params(**best).fit(Xtr, ytr), {
            "selected_params": _short(best), "selected_on": "default (no validation split with every class)",
            "selection": []}
    X = np.vstack([Xtr, Xva])
    y = np.concatenate([np.asarray(ytr), np.asarray(yva)])
    fold = np.r_[np.full(len(Xtr), -1), np.zeros(len(Xva), dtype=int)]
    gs = GridSearchCV(base, grid, cv=PredefinedSplit(fold), refit=False, n_jobs=1, error_score="raise",
                      scoring={"log_loss": "neg_log_loss", "balanced_accuracy": "balanced_accuracy"})
    gs.fit(X, y)
    r = gs.cv_results_
    i = int(np.argmax(r["mean_test_log_loss"]))  # first on ties
    best = dict(r["params"][i])
    selection = [{"params": _short(p), "val_log_loss": float(-r["mean_test_log_loss"][j]),
                  "val_balanced_accuracy": float(r["mean_test_balanced_accuracy"][j])}
                 for j, p in enumerate(r["params"])]
    pipe = clone(base).set_params(**best).fit(Xtr, ytr)
    return pipe, {"selected_params": _short(best), "selected_on": "validation log loss (GridSearchCV, PredefinedSplit)",
                  "selection": selection}


def _short(params: dict) -> dict:
    return {k.split("__", 1)[1]: v for k, v in params.items()}


def window_features(windows, n_harmonics: int = N_HARMONICS, families=()):
    """``(X, names)`` for a :class:`models.windows.Windows`: :func:`faultgen.analysis.features.feature_matrix`
    (per-window rpm and BPFO order) plus, per family of ``families`` in :data:`EXTRA_FAMILIES`, the
    envelope-spectrum ratios at its harmonics (``<family>_h1`` …, ``<family>_mean``); non-finite
    entries become NaN.  Cached on the Windows object."""
    from faultgen.analysis.features import feature_matrix, order_harmonics

    from .windows import ORDER_NAMES

    fams = tuple(f for f in EXTRA_FAMILIES if f in families)
    key = ("features", int(n_harmonics), fams)
    if key not in windows.cache:
        X, names = feature_matrix(windows.X, windows.fs, windows.rpm, windows.bpfo_order,
                                  n_harmonics=n_harmonics)
        cols, names = [X], list(names)
        for f in fams:
            col, mult = EXTRA_FAMILIES[f]
            order = windows.orders[:, ORDER_NAMES.index(col)] * mult
            if not np.all(order > 0):
                from faultgen.errors import FaultgenError

                raise FaultgenError(f"class {f!r} needs {col}_hz (or the bearing geometry) in every row")
            h = order_harmonics(windows.X, windows.fs, windows.rpm, order, n_harmonics=n_harmonics)
            ks = [f"bpfo_h{k}" for k in range(1, int(n_harmonics) + 1)] + ["bpfo_mean"]
            cols.append(np.column_stack([h[k] for k in ks]))
            names += [k.replace("bpfo", f) for k in ks]
        X = np.hstack(cols)
        X = np.where(np.isfinite(X), X, np.nan)
        windows.cache[key] = (X, names)
    return windows.cache[key]
