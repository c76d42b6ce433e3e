"""Trained models on windows, their folders on disk, and :func:`load_model`.

Every model folder holds ``config.json`` with ``kind`` (``cnn`` / ``sklearn`` / ``envelope``),
``name`` (``cnn``, ``logreg``, ``forest``, ``gboost``, ``envelope``) and ``spec`` (channel, fs,
window, hop: what the model's windows are made of), plus

* ``cnn``: ``model.pt`` — the torch state dict, read with ``torch.load(weights_only=True)``;
* ``sklearn``: ``model.joblib`` — the fitted scikit-learn Pipeline.  **joblib files are pickles:
  loading one can run arbitrary code.  Load only model folders you trust.**
* ``envelope``: nothing else (the fitted threshold is in ``config.json``).

All wrappers give ``predict_proba(windows) -> p_outer`` per window of a
:class:`models.windows.Windows`.
"""
from __future__ import annotations

import json
import time
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np

from faultgen.errors import FaultgenError
from faultgen.io.parquet import read_json

from . import baselines
from .windows import WindowSpec

CONFIG_FILE = "config.json"
JOBLIB_FILE = "model.joblib"
FORMAT_VERSION = 1

#: Every model :func:`models.train.train` knows, in training order of ``model='all'``.
MODEL_NAMES = ("envelope", "logreg", "forest", "gboost", "cnn")

TRUST_NOTE = ("scikit-learn models are joblib (pickle) files: loading one can run code from it, "
              "so load only model folders you trust")


class TrainedModel(ABC):
    """Common interface; subclasses set ``kind`` and implement fit/predict_proba/save/_load."""

    kind = None

    def __init__(self, name: str, spec: WindowSpec):
        self.name = name
        self.spec = spec
        self.info = {}  # training details for config.json / the report
        self.train_seconds = None

    def base_config(self) -> dict:
        # the spec also flat (channel, fs, window, hop) for readers that only want those
        return {"kind": self.kind, "name": self.name, "format_version": FORMAT_VERSION,
                "spec": self.spec.to_dict(), **self.spec.to_dict(), "info": self.info,
                "train_seconds": self.train_seconds}

    def _check_windows(self, windows):
        if windows.spec.window != self.spec.window or windows.spec.fs != self.spec.fs:
            raise FaultgenError(f"windows ({windows.spec.window} samples at {windows.spec.fs:g} Hz) do not "
                                f"match model {self.name!r} ({self.spec.window} at {self.spec.fs:g} Hz)")

    @abstractmethod
    def predict_proba(self, windows) -> np.ndarray:
        """P(outer-race defect) per window."""

    @abstractmethod
    def fit(self, train, val=None, **kw):
        """Fit on the train windows (validation windows for model selection / early stopping)."""

    @abstractmethod
    def save(self, directory) -> Path:
        """Write the model folder (config.json + weights)."""


# -- scikit-learn feature models -------------------------------------------------------------------
class FeatureModel(TrainedModel):
    """Feature pipeline (``logreg`` / ``forest`` / ``gboost``) on :func:`baselines.window_features`."""

    kind = "sklearn"

    def __init__(self, name, spec, n_harmonics: int = baselines.N_HARMONICS):
        if name not in baselines.FEATURE_MODELS:
            raise FaultgenError(f"unknown feature model {name!r}; expected one of {baselines.FEATURE_MODELS}")
        super().__init__(name, spec)
        self.n_harmonics = int(n_harmonics)
        self.pipeline = None
        self.feature_names = None

    def fit(self, train, val=None, seed: int = 0, n_jobs: int | None = None, **_):
        from sklearn.metrics import balanced_accuracy_score, log_loss

        Xtr, names = baselines.window_features(train, self.n_harmonics)
        t0 = time.perf_counter()
        has_val = val is not None and len(val) > 0 and len(np.unique(val.label)) == 2
        if has_val:
            Xva, _ = baselines.window_features(val, self.n_harmonics)
        best, selection = None, []
        for params in baselines.PARAM_GRIDS[self.name]:
            pipe = baselines.make_pipeline(self.name, seed, n_jobs=n_jobs).set_params(**params)
            pipe.fit(Xtr, train.label)
            entry = {"params": {k.split("__", 1)[1]: v for k, v in params.items()}}
            if has_val:
                p = pipe.predict_proba(Xva)[:, 1]
                entry["val_log_loss"] = float(log_loss(val.label, p, labels=[0, 1]))
                entry["val_balanced_accuracy"] = float(balanced_accuracy_score(val.label, p > 0.5))
                score = entry["val_log_loss"]
            else:
                score = 0.0
            selection.append(entry)
            if best is None or score < best[0] - 1e-12:
                best = (score, pipe, entry["params"])
            if not has_val:
                break
        self.train_seconds = time.perf_counter() - t0
        self.pipeline = best[1]
        self.feature_names = names
        self.info = {"selected_params": best[2], "selection": selection, "seed": int(seed),
                     "n_harmonics": self.n_harmonics, "selected_on": "validation log loss" if has_val else "default"}
        return self

    def predict_proba(self, windows) -> np.ndarray:
        self._check_windows(windows)
        X, names = baselines.window_features(windows, self.n_harmonics)
        if names != self.feature_names:
            raise FaultgenError(f"feature names {names} differ from the model's {self.feature_names}")
        return self.pipeline.predict_proba(X)[:, 1]

    def save(self, directory) -> Path:
        import joblib
        import sklearn

        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        joblib.dump(self.pipeline, d / JOBLIB_FILE)
        cfg = self.base_config()
        cfg.update({"feature_names": self.feature_names, "n_harmonics": self.n_harmonics,
                    "sklearn_version": sklearn.__version__, "file": JOBLIB_FILE, "security": TRUST_NOTE})
        (d / CONFIG_FILE).write_text(json.dumps(cfg, indent=2))
        return d

    @classmethod
    def _load(cls, d: Path, cfg: dict) -> "FeatureModel":
        """Unpickles ``model.joblib`` — only for trusted folders (see module doc)."""
        import joblib
        from sklearn.pipeline import Pipeline

        m = cls(cfg["name"], WindowSpec.from_dict(cfg["spec"]), int(cfg.get("n_harmonics", baselines.N_HARMONICS)))
        path = d / JOBLIB_FILE
        if not path.is_file():
            raise FaultgenError(f"{path} not found: the scikit-learn model file is missing")
        try:
            pipe = joblib.load(path)
        except Exception as e:  # noqa: BLE001 - whatever unpickling raises means a corrupt file
            raise FaultgenError(f"{path} is corrupt or not a joblib model: {type(e).__name__}: {e}") from None
        names = cfg.get("feature_names")
        if not isinstance(pipe, Pipeline) or not hasattr(pipe, "predict_proba"):
            raise FaultgenError(f"{path} does not hold a scikit-learn Pipeline")
        if not isinstance(names, list) or getattr(pipe, "n_features_in_", None) != len(names):
            raise FaultgenError(f"{path} expects {getattr(pipe, 'n_features_in_', '?')} features but "
                                f"{CONFIG_FILE} lists {names!r}")
        if list(getattr(pipe, "classes_", [])) != [0, 1]:
            raise FaultgenError(f"{path} was not trained on labels 0/1")
        m.pipeline, m.feature_names = pipe, names
        m.info = cfg.get("info") or {}
        m.train_seconds = cfg.get("train_seconds")
        return m


# -- envelope baseline ---------------------------------------------------------------------------------
class EnvelopeModel(TrainedModel):
    """:class:`faultgen.analysis.kurtogram.EnvelopeBaseline` on each raw window; threshold fitted on train."""

    kind = "envelope"
    PARAMS = ("n_harmonics", "tol", "nlevel", "temperature")

    def __init__(self, name, spec, **params):
        super().__init__(name, spec)
        self.est = baselines.make_envelope(**params)

    @staticmethod
    def _bpfo(windows):
        return windows.rpm / 60.0 * windows.bpfo_order

    def fit(self, train, val=None, **_):
        t0 = time.perf_counter()
        self.est.fit(train.X, train.label, fs=train.fs, bpfo=self._bpfo(train))
        self.train_seconds = time.perf_counter() - t0
        self.info = {"threshold": self.est.threshold_, "fitted_on": "train split (max balanced accuracy)"}
        return self

    def predict_proba(self, windows) -> np.ndarray:
        self._check_windows(windows)
        return self.est.predict_proba(windows.X, fs=windows.fs, bpfo=self._bpfo(windows))[:, 1]

    def save(self, directory) -> Path:
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        cfg = self.base_config()
        cfg.update({"params": {k: getattr(self.est, k) for k in self.PARAMS}, "threshold": self.est.threshold_})
        (d / CONFIG_FILE).write_text(json.dumps(cfg, indent=2))
        return d

    @classmethod
    def _load(cls, d: Path, cfg: dict) -> "EnvelopeModel":
        thr = cfg.get("threshold")
        if not isinstance(thr, (int, float)) or not np.isfinite(thr) or thr <= 0:
            raise FaultgenError(f"{d / CONFIG_FILE}: threshold {thr!r} must be a positive number")
        params = {k: v for k, v in (cfg.get("params") or {}).items() if k in cls.PARAMS}
        m = cls(cfg["name"], WindowSpec.from_dict(cfg["spec"]), **params)
        m.est.threshold_ = float(thr)
        m.info = cfg.get("info") or {}
        m.train_seconds = cfg.get("train_seconds")
        return m


# -- CNN -------------------------------------------------------------------------------------------
class CNNModel(TrainedModel):
    """:class:`models.cnn.CNNClassifier` on the raw windows of the spec's channel."""

    kind = "cnn"

    def __init__(self, name, spec, **params):
        from .cnn import CNNClassifier

        super().__init__(name, spec)
        params = dict(params)
        params.setdefault("window", spec.window)
        self.clf = CNNClassifier(channels=1, **params)
        if self.clf.window != spec.window:
            raise FaultgenError(f"CNN window {self.clf.window} differs from the data window {spec.window}")

    def fit(self, train, val=None, **_):
        has_val = val is not None and len(val) > 0
        self.clf.fit(train.X, train.label, val.X if has_val else None, val.label if has_val else None)
        self.train_seconds = self.clf.fit_seconds_
        self.info = {"params": self.clf.get_params(), "best_epoch": self.clf.best_epoch_,
                     "epochs_run": len(self.clf.history_),
                     "early_stopping": "validation loss" if has_val else "none (no validation split)"}
        return self

    @property
    def history(self):
        return self.clf.history_

    def predict_proba(self, windows) -> np.ndarray:
        self._check_windows(windows)
        return self.clf.predict_proba(windows.X)[:, 1]

    def save(self, directory) -> Path:
        return self.clf.save(directory, extra=self.base_config())

    @classmethod
    def _load(cls, d: Path, cfg: dict) -> "CNNModel":
        from .cnn import CNNClassifier

        clf = CNNClassifier.load(d)
        spec = WindowSpec.from_dict(cfg["spec"])
        if clf.window != spec.window:
            raise FaultgenError(f"{d / CONFIG_FILE}: CNN window {clf.window} differs from spec window {spec.window}")
        m = cls.__new__(cls)
        TrainedModel.__init__(m, cfg["name"], spec)
        m.clf = clf
        m.info = cfg.get("info") or {}
        m.train_seconds = cfg.get("train_seconds")
        return m


KINDS = {"cnn": CNNModel, "sklearn": FeatureModel, "envelope": EnvelopeModel}


def new_model(name: str, spec: WindowSpec, **params) -> TrainedModel:
    """Unfitted model ``name`` (``cnn`` takes CNNClassifier parameters)."""
    if name == "cnn":
        return CNNModel(name, spec, **params)
    if name == "envelope":
        return EnvelopeModel(name, spec)
    if name in baselines.FEATURE_MODELS:
        return FeatureModel(name, spec)
    raise FaultgenError(f"unknown model {name!r}; expected one of {MODEL_NAMES}")


def load_model(path) -> TrainedModel:
    """Load a model folder written by :func:`models.train.train` (or a file inside it).

    FaultgenError for a missing, corrupt or inconsistent folder.  Security: a scikit-learn folder's
    ``model.joblib`` is unpickled — load only model folders you trust.
    """
    d = Path(path)
    if d.is_file():
        d = d.parent
    if not d.is_dir():
        raise FaultgenError(f"model folder {d} does not exist")
    cpath = d / CONFIG_FILE
    if not cpath.is_file():
        raise FaultgenError(f"{cpath} not found: {d} is not a saved model (expected runs/NAME/MODEL)")
    cfg = read_json(cpath)
    if not isinstance(cfg, dict) or cfg.get("kind") not in KINDS or "spec" not in cfg or "name" not in cfg:
        raise FaultgenError(f"{cpath} is not a faultgen model config (needs kind in {sorted(KINDS)}, name, spec)")
    if int(cfg.get("format_version", 0) or 0) > FORMAT_VERSION:
        raise FaultgenError(f"{cpath} has format version {cfg.get('format_version')}; this faultgen "
                            f"reads up to {FORMAT_VERSION}")
    try:
        return KINDS[cfg["kind"]]._load(d, cfg)
    except FaultgenError:
        raise
    except (KeyError, TypeError, ValueError) as e:
        raise FaultgenError(f"{cpath} is inconsistent: {type(e).__name__}: {e}") from None
