"""Trained models on windows, their folders on disk, and :func:`load_model`.

Every model folder holds ``config.json`` with ``kind`` (``cnn`` / ``sklearn`` / ``diagnoser``),
``name`` (``cnn``, ``logreg``, ``forest``, ``gboost``, ``envelope``), ``classes`` (the class list,
in the order of the ``p_<class>`` columns) and ``spec`` (channel, fs, window, hop: what the
model's windows are made of), plus

* ``cnn``: ``model.pt`` — the torch state dict, read with ``torch.load(weights_only=True)``;
* ``sklearn``: ``model.skops`` — the fitted scikit-learn Pipeline, read by ``skops.io.load``
  with the explicit :data:`SKOPS_TRUSTED` types (older folders: a pickled ``model.joblib``, read
  only with ``trust_pickle``; :data:`TRUST_NOTE`);
* ``diagnoser``: nothing else (the fitted thresholds are in ``config.json``).

``mode`` is ``multiclass`` (absent in older folders: the same) or ``multilabel``
(:mod:`models.classes`; then ``fault_kinds`` lists the labels); any other mode is refused.

All wrappers give ``predict_proba(windows) -> [n_windows, n_classes]`` (columns in ``classes``
order; multi-label: ``[n_windows, n_kinds]``, one probability per fault kind in ``fault_kinds``
order) for a :class:`models.windows.Windows`; the estimators inside are scikit-learn compatible
(:class:`models.cnn.CNNClassifier`, :class:`models.diagnoser.ClassicalDiagnoser`, the pipelines of
:mod:`models.baselines`) and are trained on class names.
"""
from __future__ import annotations

import json
import time
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np

from faultgen.errors import FaultgenError, ParameterError
from faultgen.io.parquet import read_json

from . import baselines
from .classes import DEFAULT_CLASSES, MODES, MULTICLASS, MULTILABEL, check_classes, fault_kinds, multi_hot
from .windows import WindowSpec

CONFIG_FILE = "config.json"
SKOPS_FILE = "model.skops"
#: The pickle of folders written before skops: loaded only with ``trust_pickle=True``.
JOBLIB_FILE = "model.joblib"
#: Types a skops model file may hold beyond skops' own safe defaults (numpy, scikit-learn
#: estimators): those of the logreg / forest / gboost pipelines and of the gboost regressor of
#: ``faultgen train --target`` (models/regression.py: a HistGradientBoostingRegressor needs only
#: TreePredictor).  Any other type is refused.
SKOPS_TRUSTED = ("numpy.dtype", "sklearn.tree._tree.Tree",
                 "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor")
#: 2: multi-class (``classes`` in the config, estimators trained on class names).
FORMAT_VERSION = 2

#: Every model :func:`models.train.train` knows, in training order of ``model='all'``.
MODEL_NAMES = ("envelope", "logreg", "forest", "gboost", "cnn")

#: The one trust note (CLI help, reports and configs quote it).
TRUST_NOTE = ("Security: scikit-learn models (logreg, forest, gboost) are stored with skops (model.skops), "
              "which loads only an explicit list of trusted types; CNN weights are read with "
              "torch.load(weights_only=True); the envelope diagnoser is plain JSON. Older model folders "
              "with a pickled model.joblib can execute code when loaded: they are refused unless "
              "--trust-pickle is given, for folders you trust.")


def reorder_columns(P, est_classes, classes) -> np.ndarray:
    """Probability columns of an estimator (``est_classes`` order) in ``classes`` order."""
    est = [str(c) for c in np.asarray(est_classes).tolist()]
    missing = [c for c in classes if c not in est]
    if missing or len(est) != len(classes):
        raise FaultgenError(f"the estimator's classes {est} do not match the model's classes {list(classes)}")
    return np.asarray(P, dtype=float)[:, [est.index(c) for c in classes]]


class TrainedModel(ABC):
    """Common interface; subclasses set ``kind`` and implement fit/predict_proba/save/_load."""

    kind = None

    def __init__(self, name: str, spec: WindowSpec, classes=DEFAULT_CLASSES, mode: str = MULTICLASS):
        self.name = name
        self.spec = spec
        self.classes = check_classes(classes)
        if mode not in MODES:
            raise FaultgenError(f"mode = {mode!r} is invalid: must be one of {list(MODES)}")
        self.mode = mode
        #: multi-label: the fault kinds (labels, the columns of predict_proba); multi-class: None
        self.kinds = fault_kinds(self.classes) if mode == MULTILABEL else None
        self.info = {}  # training details for config.json / the report
        self.train_seconds = None

    @property
    def multilabel(self) -> bool:
        return self.mode == MULTILABEL

    @property
    def outputs(self) -> tuple:
        """Names of the predict_proba columns: the fault kinds (multi-label) or the classes."""
        return self.kinds if self.multilabel else self.classes

    def base_config(self) -> dict:
        # the spec also flat (channel, fs, window, hop) for readers that only want those
        cfg = {"kind": self.kind, "name": self.name, "format_version": FORMAT_VERSION, "mode": self.mode,
               "classes": list(self.classes), "spec": self.spec.to_dict(), **self.spec.to_dict(),
               "info": self.info, "train_seconds": self.train_seconds}
        if self.multilabel:
            cfg["fault_kinds"] = list(self.kinds)
        return cfg

    def targets(self, windows, keep):
        """Training targets of the windows ``keep``: class names, or the multi-hot [n, n_kinds]."""
        if self.multilabel:
            return multi_hot(windows.label[keep], self.classes, self.kinds)
        return windows.class_names()[keep].astype(str)

    def _check_windows(self, windows):
        if windows.spec.window != self.spec.window or windows.spec.fs != self.spec.fs:
            raise FaultgenError(f"windows ({windows.spec.window} samples at {windows.spec.fs:g} Hz) do not "
                                f"match model {self.name!r} ({self.spec.window} at {self.spec.fs:g} Hz)")

    def _check_train(self, train):
        if tuple(train.classes) != self.classes:
            raise FaultgenError(f"training windows have classes {list(train.classes)}, the model {list(self.classes)}")
        present = set(np.unique(train.label[train.label >= 0]).tolist())
        missing = [c for k, c in enumerate(self.classes) if k not in present]
        if missing:
            raise FaultgenError(f"the train split has no recordings of class(es) {missing} "
                                f"(classes {list(self.classes)})")
        keep = train.label >= 0
        return keep, self.targets(train, keep)

    @abstractmethod
    def predict_proba(self, windows) -> np.ndarray:
        """[n_windows, n_classes] class probabilities (``classes`` order); multi-label
        [n_windows, n_kinds] (``kinds`` order)."""

    @abstractmethod
    def fit(self, train, val=None, **kw):
        """Fit on the train windows (validation windows for model selection / early stopping)."""

    @abstractmethod
    def save(self, directory) -> Path:
        """Write the model folder (config.json + weights)."""


# -- scikit-learn feature models -------------------------------------------------------------------
class FeatureModel(TrainedModel):
    """Feature pipeline (``logreg`` / ``forest`` / ``gboost``) on :func:`baselines.window_features`;
    ``time_features=False`` leaves out its time-domain columns
    (:data:`faultgen.analysis.features.TIME_FEATURE_NAMES`): envelope-line ratios only;
    ``band_time_features=True`` appends the same time-domain features of each window's envelope band
    (:func:`baselines.band_time_features`, ``envelope_band='kurtogram'``); ``ball_spot_features``
    (default: on for classes with ``ball``, docs/decisions/0050; ``False``: the input before it) appends,
    for classes with ``ball``, the FTF comb, odd-BSF and cage lines of a ball spot
    (:func:`baselines.ball_spot_window_features`); ``expert_features`` (default: on for classes
    with ``ball``, docs/decisions/0051; ``False``: without) appends the untrained expert's per-family
    scores (:func:`baselines.expert_window_features`)."""

    kind = "sklearn"

    def __init__(self, name, spec, classes=DEFAULT_CLASSES, n_harmonics: int = baselines.N_HARMONICS,
                 mode: str = MULTICLASS, envelope_band: str = baselines.ENVELOPE_BAND,
                 time_features: bool = True, band_time_features: bool = False,
                 ball_spot_features: bool | None = None, expert_features: bool | None = None):
        if name not in baselines.FEATURE_MODELS:
            raise FaultgenError(f"unknown feature model {name!r}; expected one of {baselines.FEATURE_MODELS}")
        super().__init__(name, spec, classes, mode)
        self.n_harmonics = int(n_harmonics)
        self.envelope_band = baselines.check_envelope_band(envelope_band)
        # the shipped input (docs/decisions/0050, 0051): both on wherever there is a ball class (the 4-class task)
        if ball_spot_features is None:
            ball_spot_features = baselines.BALL_SPOT_FAMILY in self.classes
        if expert_features is None:
            expert_features = baselines.BALL_SPOT_FAMILY in self.classes
        for field, v in (("time_features", time_features), ("band_time_features", band_time_features),
                         ("ball_spot_features", ball_spot_features), ("expert_features", expert_features)):
            if not isinstance(v, (bool, np.bool_)):
                raise ParameterError(field, v, "must be true or false")
        baselines.check_band_time_features(band_time_features, self.envelope_band)
        self.time_features, self.band_time_features = bool(time_features), bool(band_time_features)
        self.ball_spot_features, self.expert_features = bool(ball_spot_features), bool(expert_features)
        self.pipeline = None
        self.feature_names = None

    def features(self, windows):
        X, names = baselines.window_features(windows, self.n_harmonics, self.classes, self.envelope_band)
        if self.band_time_features:
            Xb, nb = baselines.band_time_features(windows, self.n_harmonics, self.envelope_band)
            X, names = np.hstack([X, Xb]), names + nb
        if self.ball_spot_features and baselines.BALL_SPOT_FAMILY in self.classes:
            Xb, nb = baselines.ball_spot_window_features(windows, self.n_harmonics, self.envelope_band)
            X, names = np.hstack([X, Xb]), names + nb
        if self.expert_features:
            Xb, nb = baselines.expert_window_features(windows, baselines.expert_families(self.classes))
            X, names = np.hstack([X, Xb]), names + nb
        if self.time_features:
            return X, names
        from faultgen.analysis.features import TIME_FEATURE_NAMES

        keep = [i for i, n in enumerate(names) if n not in TIME_FEATURE_NAMES]
        return X[:, keep], [names[i] for i in keep]

    def fit(self, train, val=None, seed: int = 0, n_jobs: int | None = None, **_):
        keep, ytr = self._check_train(train)
        Xtr, names = self.features(train)
        Xva = yva = None
        if val is not None and len(val) > 0:
            kv = val.label >= 0
            Xva, yva = self.features(val)[0][kv], self.targets(val, kv)
        t0 = time.perf_counter()
        self.pipeline, sel = baselines.select_and_fit(self.name, Xtr[keep], ytr, Xva, yva, seed, n_jobs)
        self.train_seconds = time.perf_counter() - t0
        self.feature_names = names
        from .adapt import source_feature_stats

        self.info = {**sel, "seed": int(seed), "n_harmonics": self.n_harmonics, "envelope_band": self.envelope_band,
                     "time_features": self.time_features, "band_time_features": self.band_time_features,
                     "ball_spot_features": self.ball_spot_features, "expert_features": self.expert_features,
                     "source_features": source_feature_stats(Xtr[keep])}  # for faultgen adapt (models/adapt.py)
        return self

    def predict_proba(self, windows) -> np.ndarray:
        self._check_windows(windows)
        X, names = self.features(windows)
        if names != self.feature_names:
            raise FaultgenError(f"feature names {names} differ from the model's {self.feature_names}")
        if self.multilabel:
            return baselines.kind_probabilities(self.pipeline, X)  # trained on kinds-order targets
        return reorder_columns(self.pipeline.predict_proba(X), self.pipeline.classes_, self.classes)

    def save(self, directory) -> Path:
        import sklearn
        import skops
        import skops.io

        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        skops.io.dump(self.pipeline, d / SKOPS_FILE)
        cfg = self.base_config()
        cfg.update({"feature_names": self.feature_names, "n_harmonics": self.n_harmonics,
                    "envelope_band": self.envelope_band, "time_features": self.time_features,
                    "band_time_features": self.band_time_features,
                    "ball_spot_features": self.ball_spot_features, "expert_features": self.expert_features,
                    "sklearn_version": sklearn.__version__, "skops_version": skops.__version__,
                    "file": SKOPS_FILE, "security": TRUST_NOTE})
        (d / CONFIG_FILE).write_text(json.dumps(cfg, indent=2))
        return d

    @classmethod
    def _load(cls, d: Path, cfg: dict, trust_pickle: bool = False) -> "FeatureModel":
        """Reads ``model.skops`` (only :data:`SKOPS_TRUSTED` types); a folder with only a pickled
        ``model.joblib`` is refused unless ``trust_pickle`` (:data:`TRUST_NOTE`)."""
        from sklearn.pipeline import Pipeline

        m = cls(cfg["name"], WindowSpec.from_dict(cfg["spec"]), cfg["classes"],
                int(cfg.get("n_harmonics", baselines.N_HARMONICS)), mode=cfg["mode"],
                envelope_band=cfg.get("envelope_band", "full"),  # folders before the option: full band
                time_features=bool(cfg.get("time_features", True)),  # and every feature
                band_time_features=bool(cfg.get("band_time_features", False)),
                ball_spot_features=bool(cfg.get("ball_spot_features", False)),  # folders before the options:
                expert_features=bool(cfg.get("expert_features", False)))  # without them
        path = sklearn_model_file(d)
        pipe = _read_skops(path) if path.name == SKOPS_FILE else _read_pickle(path, trust_pickle)
        names = cfg.get("feature_names")
        if not isinstance(pipe, Pipeline) or not hasattr(pipe, "predict_proba"):
            raise FaultgenError(f"{path} does not hold a scikit-learn Pipeline")
        if not isinstance(names, list) or getattr(pipe, "n_features_in_", None) != len(names):
            raise FaultgenError(f"{path} expects {getattr(pipe, 'n_features_in_', '?')} features but "
                                f"{CONFIG_FILE} lists {names!r}")
        if m.multilabel:
            n_out = len(getattr(pipe.steps[-1][1], "estimators_", []))
            if n_out != len(m.kinds):
                raise FaultgenError(f"{path} has {n_out} per-kind classifiers, {CONFIG_FILE} lists the fault "
                                    f"kinds {list(m.kinds)}")
        elif sorted(str(c) for c in getattr(pipe, "classes_", [])) != sorted(m.classes):
            raise FaultgenError(f"{path} was trained on classes {list(getattr(pipe, 'classes_', []))}, "
                                f"{CONFIG_FILE} lists {list(m.classes)}")
        m.pipeline, m.feature_names = pipe, names
        m.info = cfg.get("info") or {}
        m.train_seconds = cfg.get("train_seconds")
        return m


def sklearn_model_file(d: Path) -> Path:
    """The scikit-learn model file of folder ``d``: ``model.skops``, else a legacy ``model.joblib``;
    FaultgenError when neither is there."""
    for name in (SKOPS_FILE, JOBLIB_FILE):
        if (d / name).is_file():
            return d / name
    raise FaultgenError(f"{d / SKOPS_FILE} not found: the scikit-learn model file is missing")


def _read_skops(path: Path):
    """``skops.io.load`` with :data:`SKOPS_TRUSTED`: a file holding any other type is refused, naming it."""
    import skops.io

    try:
        untrusted = sorted(set(skops.io.get_untrusted_types(file=path)) - set(SKOPS_TRUSTED))
        if untrusted:
            raise FaultgenError(f"{path} holds types faultgen does not trust: {', '.join(untrusted[:5])}; "
                                "refusing to load it")
        return skops.io.load(path, trusted=list(SKOPS_TRUSTED))
    except FaultgenError:
        raise
    except Exception as e:  # noqa: BLE001 - a corrupt zip / schema raises several kinds
        raise FaultgenError(f"{path} is corrupt or not a skops model: {type(e).__name__}: {e}") from None


def _read_pickle(path: Path, trust_pickle: bool):
    """Unpickle a legacy ``model.joblib`` — only with ``trust_pickle`` (it can run code)."""
    if not trust_pickle:
        raise FaultgenError(f"{path} is a pickle (a model folder written before skops): loading it can run "
                            "code from it; pass --trust-pickle if you trust this folder, or retrain")
    import joblib

    try:
        return joblib.load(path)
    except Exception as e:  # noqa: BLE001 - whatever unpickling raises means a corrupt file
        raise FaultgenError(f"{path} is corrupt or not a joblib model: {type(e).__name__}: {e}") from None


def needs_pickle(d: Path, cfg: dict) -> bool:
    """True when loading folder ``d`` (config ``cfg``) would unpickle a legacy ``model.joblib``."""
    return cfg.get("kind") == "sklearn" and not (d / SKOPS_FILE).is_file() and (d / JOBLIB_FILE).is_file()


# -- classical diagnoser ---------------------------------------------------------------------------
class DiagnoserModel(TrainedModel):
    """:class:`models.diagnoser.ClassicalDiagnoser` on each raw window; thresholds fitted on train."""

    kind = "diagnoser"
    PARAMS = ("n_harmonics", "tol", "nlevel", "temperature")

    def __init__(self, name, spec, classes=DEFAULT_CLASSES, mode: str = MULTICLASS, **params):
        from .diagnoser import ClassicalDiagnoser

        super().__init__(name, spec, classes, mode)
        if self.multilabel:
            params["label_names"] = list(self.kinds)
        self.est = ClassicalDiagnoser(fs=float(spec.fs), **params)

    @staticmethod
    def packed(windows):
        from .diagnoser import pack

        return pack(windows.X, windows.rpm, windows.freqs_hz())

    def fit(self, train, val=None, **_):
        keep, y = self._check_train(train)
        t0 = time.perf_counter()
        self.est.fit(self.packed(train)[keep], y)
        self.train_seconds = time.perf_counter() - t0
        self.info = {"thresholds": dict(self.est.thresholds_),
                     "fitted_on": "train split (per family: max balanced accuracy of has-kind vs not)"
                     if self.multilabel else "train split (per family: max balanced accuracy vs the other classes)"}
        return self

    def fixed(self, thresholds: dict) -> "DiagnoserModel":
        """Use fixed ``thresholds`` (no training), e.g. the physics threshold of the expert baseline."""
        self.est.set_fixed(list(self.outputs), thresholds, multilabel=self.multilabel)
        self.info = {"thresholds": dict(self.est.thresholds_), "fitted_on": "nothing (fixed thresholds)"}
        return self

    def predict_proba(self, windows) -> np.ndarray:
        self._check_windows(windows)
        return reorder_columns(self.est.predict_proba(self.packed(windows)), self.est.classes_, self.outputs)

    def save(self, directory) -> Path:
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        cfg = self.base_config()
        cfg.update({"params": {k: getattr(self.est, k) for k in self.PARAMS},
                    "thresholds": dict(self.est.thresholds_)})
        (d / CONFIG_FILE).write_text(json.dumps(cfg, indent=2))
        return d

    @classmethod
    def _load(cls, d: Path, cfg: dict, trust_pickle: bool = False) -> "DiagnoserModel":
        thr = cfg.get("thresholds")
        if not isinstance(thr, dict) or not all(isinstance(v, (int, float)) and np.isfinite(v) and v > 0
                                                for v in thr.values()):
            raise FaultgenError(f"{d / CONFIG_FILE}: thresholds {thr!r} must map families to positive numbers")
        params = {k: v for k, v in (cfg.get("params") or {}).items() if k in cls.PARAMS}
        m = cls(cfg["name"], WindowSpec.from_dict(cfg["spec"]), cfg["classes"], cfg["mode"], **params)
        try:
            m.est.set_fixed(list(m.outputs), thr, multilabel=m.multilabel)
        except ValueError as e:
            raise FaultgenError(f"{d / CONFIG_FILE}: {e}") from None
        m.info = cfg.get("info") or {}
        m.train_seconds = cfg.get("train_seconds")
        return m


# -- CNN -------------------------------------------------------------------------------------------
#: Inputs of the CNN: ``raw`` — the window's samples; ``orders`` — its squared envelope spectrum on
#: a shaft-order axis (:func:`faultgen.analysis.features.order_envelope_spectrum`, kurtogram band),
#: which needs each window's rpm and no longer depends on speed, rate, gain or resonance;
#: ``families`` — the same spectrum read in multiples of BPFO, BPFI and 2 x BSF, one
#: channel each (:func:`faultgen.analysis.features.family_envelope_spectrum`), which needs the
#: bearing's characteristic orders as well and no longer depends on the bearing either.
CNN_INPUTS = ("raw", "orders", "families")


def cnn_input_shape(cnn_input: str, window: int) -> tuple[int, int]:
    """(channels, samples per channel) of the CNN's input ``cnn_input`` for ``window``-sample windows."""
    from faultgen.analysis.features import FAMILY_BINS, FAMILY_CHANNELS, ORDER_BINS

    return {"raw": (1, int(window)), "orders": (1, ORDER_BINS),
            "families": (len(FAMILY_CHANNELS), FAMILY_BINS)}[cnn_input]


class CNNModel(TrainedModel):
    """:class:`models.cnn.CNNClassifier` on the windows of the spec's channel (``cnn_input`` =
    ``raw``) or on their shaft-order envelope spectra (``orders``, :data:`CNN_INPUTS`)."""

    kind = "cnn"

    def __init__(self, name, spec, classes=DEFAULT_CLASSES, mode: str = MULTICLASS, cnn_input: str = "raw",
                 **params):
        from .cnn import CNNClassifier

        super().__init__(name, spec, classes, mode)
        if cnn_input not in CNN_INPUTS:
            raise ParameterError("cnn_input", cnn_input, f"must be one of {', '.join(CNN_INPUTS)}")
        self.cnn_input = cnn_input
        params = dict(params)
        if self.multilabel:
            params["label_names"] = list(self.kinds)
        channels, length = cnn_input_shape(cnn_input, spec.window)
        if cnn_input != "raw" and params.get("prewhiten"):
            raise ParameterError("prewhiten", True, f"applies to raw windows only (cnn_input {cnn_input!r} is "
                                 "already independent of the transfer path)")
        params.setdefault("window", length)
        if params["window"] != length:
            raise FaultgenError(f"CNN window {params['window']} differs from the input length {length}")
        self.clf = CNNClassifier(channels=channels, **params)

    def inputs(self, windows) -> np.ndarray:
        """The network's input rows for ``windows`` (cached on the Windows object)."""
        if self.cnn_input == "raw":
            return windows.X
        from faultgen.analysis.features import family_envelope_spectrum, order_envelope_spectrum

        key = (self.cnn_input,)
        if key not in windows.cache:
            windows.cache[key] = (order_envelope_spectrum(windows.X, windows.fs, windows.rpm)
                                  if self.cnn_input == "orders" else
                                  family_envelope_spectrum(windows.X, windows.fs, windows.rpm, windows.orders))
        return windows.cache[key]

    def fit(self, train, val=None, **_):
        keep, y = self._check_train(train)
        Xv = yv = None
        if val is not None and len(val) > 0 and np.any(val.label >= 0):
            kv = val.label >= 0
            Xv, yv = self.inputs(val)[kv], self.targets(val, kv)
        self.clf.fit(self.inputs(train)[keep], y, Xv, yv)
        self.train_seconds = self.clf.fit_seconds_
        self.info = {"params": self.clf.get_params(), "cnn_input": self.cnn_input, "best_epoch": self.clf.best_epoch_,
                     "best_epochs": self.clf.best_epochs_,
                     "epochs_run": len(self.clf.history_),
                     "early_stopping": "validation loss" if Xv is not None else "none (no validation split)"}
        return self

    @property
    def history(self):
        return self.clf.history_

    def predict_proba(self, windows) -> np.ndarray:
        self._check_windows(windows)
        return reorder_columns(self.clf.predict_proba(self.inputs(windows)), self.clf.classes_, self.outputs)

    def save(self, directory) -> Path:
        return self.clf.save(directory, extra={**self.base_config(), "cnn_input": self.cnn_input})

    @classmethod
    def _load(cls, d: Path, cfg: dict, trust_pickle: bool = False) -> "CNNModel":
        from .cnn import CNNClassifier

        clf = CNNClassifier.load(d)
        spec = WindowSpec.from_dict(cfg["spec"])
        cnn_input = cfg.get("cnn_input", "raw")  # folders written before the option: raw windows
        if cnn_input not in CNN_INPUTS:
            raise FaultgenError(f"{d / CONFIG_FILE}: cnn_input = {cnn_input!r} is unknown: must be one of "
                                f"{', '.join(CNN_INPUTS)}")
        shape = cnn_input_shape(cnn_input, spec.window)
        if (clf.channels, clf.window_) != shape:
            raise FaultgenError(f"{d / CONFIG_FILE}: CNN input (channels, length) {(clf.channels, clf.window_)} "
                                f"differs from {shape} (cnn_input {cnn_input!r}, spec window {spec.window})")
        m = cls.__new__(cls)
        TrainedModel.__init__(m, cfg["name"], spec, cfg["classes"], cfg["mode"])
        outs = [str(c) for c in clf.classes_.tolist()]
        if clf.multilabel_ != m.multilabel or (outs if m.multilabel else sorted(outs)) != \
                (list(m.outputs) if m.multilabel else sorted(m.outputs)):
            raise FaultgenError(f"{d / CONFIG_FILE}: the network's outputs {clf.classes_.tolist()} "
                                f"({'multi-label' if clf.multilabel_ else 'multi-class'}) do not match mode "
                                f"{m.mode!r} with {list(m.outputs)}")
        m.clf = clf
        m.cnn_input = cnn_input
        m.info = cfg.get("info") or {}
        m.train_seconds = cfg.get("train_seconds")
        return m


KINDS = {"cnn": CNNModel, "sklearn": FeatureModel, "diagnoser": DiagnoserModel}


def new_model(name: str, spec: WindowSpec, classes=DEFAULT_CLASSES, mode: str = MULTICLASS,
              **params) -> TrainedModel:
    """Unfitted model ``name`` for ``classes`` in ``mode`` (``cnn`` takes CNNClassifier parameters)."""
    if name == "cnn":
        return CNNModel(name, spec, classes, mode, **params)
    if name == "envelope":
        return DiagnoserModel(name, spec, classes, mode)
    if name in baselines.FEATURE_MODELS:
        return FeatureModel(name, spec, classes, mode=mode, **params)
    raise FaultgenError(f"unknown model {name!r}; expected one of {MODEL_NAMES}")


def read_config(path) -> tuple[Path, dict]:
    """(model folder, config) of a model folder (or a file inside it), checked without loading
    anything else: FaultgenError (one line) for a missing or corrupt folder, a config whose
    ``kind`` this faultgen does not know, or another format version."""
    d = Path(path)
    if d.is_file():
        d = d.parent
    if not d.is_dir():
        raise FaultgenError(f"model folder {d} does not exist")
    cpath = d / CONFIG_FILE
    if not cpath.is_file():
        raise FaultgenError(f"{cpath} not found: {d} is not a saved model (expected runs/NAME/MODEL)")
    cfg = read_json(cpath)
    if not isinstance(cfg, dict) or "spec" not in cfg or "name" not in cfg or "kind" not in cfg:
        raise FaultgenError(f"{cpath} is not a faultgen model config (needs kind, name, spec)")
    if cfg["kind"] not in KINDS:
        raise FaultgenError(f"{cpath}: model kind {cfg['kind']!r} is unknown; this faultgen reads the kinds "
                            f"{sorted(KINDS)} (retrain the model with this version)")
    mode = cfg.setdefault("mode", MULTICLASS)
    if mode not in MODES:
        raise FaultgenError(f"{cpath}: mode {mode!r} is unknown; this faultgen reads the modes {list(MODES)}")
    version = int(cfg.get("format_version", 0) or 0)
    if version != FORMAT_VERSION:
        raise FaultgenError(f"{cpath} has format version {cfg.get('format_version')}; this faultgen reads "
                            f"version {FORMAT_VERSION} (multi-class models): retrain the model")
    return d, cfg


def load_model(path, trust_pickle: bool = False) -> TrainedModel:
    """Load a model folder written by :func:`models.train.train` (or a file inside it), after
    :func:`read_config`.  A legacy pickled scikit-learn folder loads only with ``trust_pickle``
    (:data:`TRUST_NOTE`).
    """
    d, cfg = read_config(path)
    cpath = d / CONFIG_FILE
    try:
        cfg["classes"] = list(check_classes(cfg.get("classes")))
        return KINDS[cfg["kind"]]._load(d, cfg, trust_pickle=trust_pickle)
    except FaultgenError:
        raise
    except (KeyError, TypeError, ValueError) as e:
        raise FaultgenError(f"{cpath} is inconsistent: {type(e).__name__}: {e}") from None
