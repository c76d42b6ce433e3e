"""Classical baselines: scikit-learn pipelines on hand-made features.

Feature baselines (``logreg``, ``forest``, ``gboost``) take the scale-free feature matrix of
:func:`faultgen.analysis.features.feature_matrix` (time-domain shape factors and envelope-spectrum BPFO
harmonic ratios; needs each window's rpm and BPFO order) — plus, when the classes include ``inner``
/ ``ball``, the same envelope-spectrum ratios at the BPFI / 2×BSF harmonics — and run

* ``logreg``: median imputation -> StandardScaler -> LogisticRegression (class-balanced);
* ``forest``: median imputation -> RandomForestClassifier (class-balanced);
* ``gboost``: HistGradientBoostingClassifier (handles NaN itself).

All are multi-class (class-balanced).  **Multi-label** (``multilabel=True``; targets a 0/1
indicator over the fault kinds) wraps the classifier step in a
:class:`~sklearn.multioutput.MultiOutputClassifier`: one class-balanced binary classifier per kind,
the same grid (``clf__estimator__…``), selected on the mean per-kind validation log loss
(:func:`multilabel_neg_log_loss`); :func:`kind_probabilities` gives the [n, n_kinds] probabilities.  :data:`PARAM_GRIDS` lists the few settings tried per
model; :func:`select_and_fit` runs :class:`~sklearn.model_selection.GridSearchCV` with a
:class:`~sklearn.model_selection.PredefinedSplit` (fit on the train split, score on the validation
split: validation log loss, the first setting on ties), then fits the chosen setting on the train
split.  Without a validation split (or one lacking a class) the first setting is used.  All
estimators are seeded.  The training-free baseline is :mod:`models.diagnoser`.
"""
from __future__ import annotations

import numpy as np

from faultgen.analysis.features import LINE_FAMILIES
from faultgen.physics.faults import REGISTRY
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

#: Extra envelope-spectrum families of the feature matrix (the BPFO family is always in it): class ->
#: (order column, multiple), from :data:`faultgen.analysis.features.LINE_FAMILIES`.
EXTRA_FAMILIES = {fam: LINE_FAMILIES[fam][:2] for fam, kind in REGISTRY.items() if kind.diagnosable and fam != "outer"}


def make_pipeline(name: str, seed: int = 0, n_jobs: int | None = None, multilabel: bool = False):
    """Unfitted scikit-learn :class:`~sklearn.pipeline.Pipeline` for ``name`` in :data:`FEATURE_MODELS`
    (``multilabel``: the classifier step is a MultiOutputClassifier, one binary classifier per label)."""
    pipe = _make_pipeline(name, seed, n_jobs)
    if multilabel:
        from sklearn.multioutput import MultiOutputClassifier

        pipe.steps[-1] = ("clf", MultiOutputClassifier(pipe.steps[-1][1]))
    return pipe


def param_grid(name: str, multilabel: bool = False) -> dict:
    """:data:`PARAM_GRIDS` entry of ``name``, with keys for the multi-label pipeline when asked."""
    g = PARAM_GRIDS[name]
    return {k.replace("clf__", "clf__estimator__", 1): v for k, v in g.items()} if multilabel else dict(g)


def kind_probabilities(pipe, X) -> np.ndarray:
    """[n, n_labels] probability of each label of a fitted multi-label pipeline (label on = 1)."""
    P = pipe.predict_proba(X)
    if isinstance(P, np.ndarray):
        return np.asarray(P, dtype=float)
    ests = pipe.steps[-1][1].estimators_
    cols = []
    for Pk, est in zip(P, ests):
        cl = list(np.asarray(est.classes_).tolist())
        cols.append(Pk[:, cl.index(1)] if 1 in cl else np.zeros(len(Pk)))
    return np.column_stack(cols).astype(float)


def multilabel_neg_log_loss(estimator, X, y) -> float:
    """Scorer: minus the mean over labels of the binary log loss (GridSearchCV: greater is better)."""
    from sklearn.metrics import log_loss

    P = np.clip(kind_probabilities(estimator, X), 1e-15, 1 - 1e-15)
    Y = np.asarray(y)
    return -float(np.mean([log_loss(Y[:, j], P[:, j], labels=[0, 1]) for j in range(Y.shape[1])]))


def _make_pipeline(name: str, seed: int = 0, n_jobs: int | None = None):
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


def _covers(ytr, yva) -> bool:
    """The validation targets hold every value the training targets do (per label when 2-D)."""
    ytr, yva = np.asarray(ytr), np.asarray(yva)
    if ytr.ndim == 2:
        return yva.ndim == 2 and all(set(np.unique(yva[:, j])) == set(np.unique(ytr[:, j]))
                                     for j in range(ytr.shape[1]))
    return set(np.unique(yva)) == set(np.unique(ytr))


def select_and_fit(name: str, Xtr, ytr, Xva=None, yva=None, seed: int = 0, n_jobs: int | None = None):
    """``(fitted pipeline, info)``: GridSearchCV over :data:`PARAM_GRIDS` with a PredefinedSplit
    (train rows fold -1, validation rows fold 0; scoring neg. log loss, refit=False), then the best
    setting fitted on the train rows only, so validation scores stay honest."""
    from sklearn.base import clone
    from sklearn.model_selection import GridSearchCV, PredefinedSplit

    multilabel = np.ndim(ytr) == 2
    base = make_pipeline(name, seed, n_jobs=n_jobs, multilabel=multilabel)
    grid = param_grid(name, multilabel)
    has_val = Xva is not None and len(Xva) > 0 and _covers(ytr, yva)
    if not has_val:
        best = {k: v[0] for k, v in grid.items()}
        return clone(base).set_params(**best).fit(Xtr, ytr), {
            "selected_params": _short(best), "selected_on": "default (no validation split with every class)",
            "selection": []}
    X = np.vstack([Xtr, Xva])
    y = np.concatenate([np.asarray(ytr), np.asarray(yva)])
    fold = np.r_[np.full(len(Xtr), -1), np.zeros(len(Xva), dtype=int)]
    second = ("macro_f1", "f1_macro") if multilabel else ("balanced_accuracy", "balanced_accuracy")
    scoring = {"log_loss": multilabel_neg_log_loss if multilabel else "neg_log_loss", second[0]: second[1]}
    gs = GridSearchCV(base, grid, cv=PredefinedSplit(fold), refit=False, n_jobs=1, error_score="raise",
                      scoring=scoring)
    gs.fit(X, y)
    r = gs.cv_results_
    i = int(np.argmax(r["mean_test_log_loss"]))  # first on ties
    best = dict(r["params"][i])
    selection = [{"params": _short(p), "val_log_loss": float(-r["mean_test_log_loss"][j]),
                  f"val_{second[0]}": float(r[f"mean_test_{second[0]}"][j])}
                 for j, p in enumerate(r["params"])]
    pipe = clone(base).set_params(**best).fit(Xtr, ytr)
    what = "mean per-kind validation log loss" if multilabel else "validation log loss"
    return pipe, {"selected_params": _short(best), "selected_on": f"{what} (GridSearchCV, PredefinedSplit)",
                  "selection": selection}


def _short(params: dict) -> dict:
    return {k.rsplit("__", 1)[1]: v for k, v in params.items()}


#: Envelope band of the feature models' envelope features (``faultgen train --envelope-band``).
ENVELOPE_BAND = "full"


def check_envelope_band(envelope_band: str) -> str:
    """``envelope_band`` if it is one of :data:`faultgen.analysis.features.ENVELOPE_BANDS`, else a
    ParameterError naming the field."""
    from faultgen.analysis.features import ENVELOPE_BANDS

    if envelope_band not in ENVELOPE_BANDS:
        raise ParameterError("envelope_band", envelope_band, f"must be one of {', '.join(ENVELOPE_BANDS)}")
    return envelope_band


def envelope_windows(windows, n_harmonics: int = N_HARMONICS, envelope_band: str = ENVELOPE_BAND):
    """The signals of the envelope features: ``windows.X`` (``full``) or each window band-passed to
    its fast-kurtogram band among bands wide enough for every line of the features
    (``kurtogram``: (n_harmonics + 1) x the highest characteristic order of the window's bearing,
    BPFI or 2 x BSF, :func:`faultgen.analysis.features.band_limited_windows`).  Cached."""
    from faultgen.analysis.features import band_limited_windows

    from .windows import ORDER_NAMES

    if check_envelope_band(envelope_band) == "full":
        return windows.X
    key = ("envelope_windows", int(n_harmonics), envelope_band)
    if key not in windows.cache:
        top = np.max(np.column_stack([windows.bpfo_order] + [windows.orders[:, ORDER_NAMES.index(c)] * m
                                                              for c, m in EXTRA_FAMILIES.values()]), axis=1)
        top = np.where(np.isfinite(top) & (top > 0), top, np.nanmax(windows.bpfo_order))
        windows.cache[key] = band_limited_windows(windows.X, windows.fs, windows.rpm, (int(n_harmonics) + 1) * top)
    return windows.cache[key]


#: Prefix of the time-domain features taken in the envelope band (:func:`band_time_features`).
BAND_PREFIX = "band_"


def check_band_time_features(band_time_features, envelope_band: str) -> None:
    """ParameterError unless the band time features (if on) have the kurtogram band to be taken in."""
    if band_time_features and envelope_band != "kurtogram":
        raise ParameterError("band_time_features", band_time_features,
                             "needs the kurtogram envelope band (--envelope-band kurtogram)")


def band_time_features(windows, n_harmonics: int = N_HARMONICS, envelope_band: str = "kurtogram"):
    """``(X, names)``: the time-domain features (:data:`faultgen.analysis.features.TIME_FEATURE_NAMES`)
    of each window's envelope band (:func:`envelope_windows`, ``kurtogram`` only: in the full band they
    are the ordinary time features), named ``band_<name>``.  Cached."""
    from faultgen.analysis.features import time_feature_columns, time_features

    check_band_time_features(True, check_envelope_band(envelope_band))
    key = ("band_time_features", int(n_harmonics), envelope_band)
    if key not in windows.cache:
        cols = time_feature_columns(time_features(envelope_windows(windows, n_harmonics, envelope_band)))
        X = np.column_stack(list(cols.values()))
        windows.cache[key] = (np.where(np.isfinite(X), X, np.nan), [BAND_PREFIX + k for k in cols])
    return windows.cache[key]


def features_cache_key(n_harmonics: int = N_HARMONICS, families=(), envelope_band: str = ENVELOPE_BAND) -> tuple:
    """The key of :func:`window_features`' ``(X, names)`` in a Windows object's ``cache``."""
    return ("features", int(n_harmonics), tuple(f for f in EXTRA_FAMILIES if f in families), envelope_band)


def window_features(windows, n_harmonics: int = N_HARMONICS, families=(), envelope_band: str = ENVELOPE_BAND):
    """``(X, names)`` for a :class:`models.windows.Windows`: :func:`faultgen.analysis.features.feature_matrix`
    (per-window rpm and BPFO order) plus, per family of ``families`` in :data:`EXTRA_FAMILIES`, the
    envelope-spectrum ratios at its harmonics (``<family>_h1`` …, ``<family>_mean``); non-finite
    entries become NaN.  Envelope features on :func:`envelope_windows` (``envelope_band``), time
    features on the raw windows.  Cached on the Windows object."""
    from faultgen.analysis.features import feature_matrix, order_harmonics

    from .windows import ORDER_NAMES

    fams = tuple(f for f in EXTRA_FAMILIES if f in families)
    key = features_cache_key(n_harmonics, families, envelope_band)
    if key not in windows.cache:
        env = envelope_windows(windows, n_harmonics, envelope_band)
        X, names = feature_matrix(windows.X, windows.fs, windows.rpm, windows.bpfo_order,
                                  n_harmonics=n_harmonics, envelope_windows=env)
        cols, names = [X], list(names)
        for f in fams:
            col, mult = EXTRA_FAMILIES[f]
            order = windows.orders[:, ORDER_NAMES.index(col)] * mult
            if not np.all(order > 0):
                from faultgen.errors import FaultgenError

                raise FaultgenError(f"class {f!r} needs {col}_hz (or the bearing geometry) in every row")
            h = order_harmonics(env, windows.fs, windows.rpm, order, n_harmonics=n_harmonics)
            ks = [f"bpfo_h{k}" for k in range(1, int(n_harmonics) + 1)] + ["bpfo_mean"]
            cols.append(np.column_stack([h[k] for k in ks]))
            names += [k.replace("bpfo", f) for k in ks]
        X = np.hstack(cols)
        X = np.where(np.isfinite(X), X, np.nan)
        windows.cache[key] = (X, names)
    return windows.cache[key]


#: The family whose spot features :func:`ball_spot_window_features` adds (a class of that name).
BALL_SPOT_FAMILY = "ball"


def ball_spot_window_features(windows, n_harmonics: int = N_HARMONICS, envelope_band: str = ENVELOPE_BAND):
    """``(X, names)``: log10 of :func:`faultgen.analysis.features.ball_spot_features` (the FTF comb
    round 2 x BSF, odd BSF multiples, cage lines) of each window's envelope signal
    (:func:`envelope_windows`), named ``log10_<name>``; lines above fs/2 count as featureless (ratio
    1).  Needs every window's BSF and FTF orders.  Cached."""
    from faultgen.analysis.features import ball_spot_features

    from .windows import ORDER_NAMES

    key = ("ball_spot_features", int(n_harmonics), check_envelope_band(envelope_band))
    if key not in windows.cache:
        o = {k: windows.orders[:, ORDER_NAMES.index(k)] for k in ("bsf", "ftf")}
        if not all(np.all(v > 0) for v in o.values()):
            from faultgen.errors import FaultgenError

            raise FaultgenError("the ball-spot features need bsf_hz and ftf_hz (or the bearing geometry) in every row")
        f = ball_spot_features(envelope_windows(windows, n_harmonics, envelope_band), windows.fs, windows.rpm, o)
        X = np.column_stack([np.log10(np.maximum(np.nan_to_num(v, nan=1.0), 1e-12)) for v in f.values()])
        windows.cache[key] = (np.where(np.isfinite(X), X, np.nan), [f"log10_{k}" for k in f])
    return windows.cache[key]


#: Prefix of the untrained expert's family scores as features (:func:`expert_window_features`).
EXPERT_PREFIX = "expert_"


def expert_families(classes) -> tuple:
    """The fault families of ``classes`` the classical diagnoser scores (:data:`models.diagnoser.FAMILIES`)."""
    from .diagnoser import FAMILIES

    return tuple(f for f in FAMILIES if f in classes)


def expert_window_features(windows, families):
    """``(X, names)``: log10 of the untrained expert's family scores
    (:func:`models.diagnoser.family_scores` with its default settings: each window's own kurtogram
    band, harmonic ratios, sideband ratios for inner and ball) for every family of ``families``
    (:func:`expert_families`), named ``expert_<family>``.  A physics-informed input: the statistic
    the training-free diagnoser decides on, before any threshold.  Cached."""
    from .diagnoser import FREQ_COLUMNS, family_scores

    fams = tuple(families)
    if not fams:
        raise ParameterError("families", list(families), "the expert features need at least one fault family")
    key = ("expert_features", fams)
    if key not in windows.cache:
        meta = np.column_stack([windows.rpm, windows.freqs_hz()])
        X = np.full((len(windows), len(fams)), np.nan)
        for i in range(len(windows)):
            fr = dict(zip(FREQ_COLUMNS, meta[i]))
            s = family_scores(windows.X[i], float(windows.fs), fr, fams)
            X[i] = [s[f] for f in fams]
        with np.errstate(divide="ignore", invalid="ignore"):
            X = np.log10(np.where(X > 0, X, np.nan))
        windows.cache[key] = (np.where(np.isfinite(X), X, np.nan), [EXPERT_PREFIX + f for f in fams])
    return windows.cache[key]
