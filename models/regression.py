"""Regression targets: remaining useful life (``rul_s``) or a spall size, from degradation runs.

``faultgen train --target rul_s`` (:func:`train_regression`) fits a gradient-boosting regressor
(scikit-learn's ``HistGradientBoostingRegressor``, which takes the NaN feature entries as they are)
on the windows' features of the feature pipelines (:func:`models.baselines.window_features`: time
statistics, envelope lines of every fault family as shaft-order ratios), the vibration level and
the operating conditions (:data:`LEVEL_FEATURES`, :data:`OPERATING_FEATURES`); the operating time
``time_s`` is not an input.  A window's target is its
recording's value; a recording's prediction is the mean of its windows' (a RUL is clipped at 0).
The model is selected on nothing: its settings are fixed (:data:`GBOOST_SETTINGS`), because a
degradation dataset's validation split holds a few runs at most.

Evaluation is on held-out runs (a degradation recipe splits by ``run_id``): MAE, RMSE, R² per
recording and the PHM 2012 challenge score (Nectoux et al., "PRONOSTIA: an experimental platform
for bearings accelerated degradation tests", IEEE PHM 2012): per prediction the percent error
``Er = 100 (ActRUL - RUL^) / ActRUL`` and ``A = exp(-ln(0.5) Er / 5)`` if ``Er <= 0`` (late: a
predicted life beyond the actual one is penalised harder) else ``exp(ln(0.5) Er / 20)``; the score
is the mean of A.  The challenge scores one prediction per test bearing; here every test recording
with ``ActRUL > 0`` is one prediction (the failure recording itself, ``ActRUL = 0``, has no percent
error and is left out), and ``per_run`` gives each run's mean A as well.

A model folder: ``config.json`` (``kind`` ``regressor``, ``target``, ``format_version`` 2, the window
spec and feature names) and ``model.skops``, read with the trusted types of
:data:`models.artifacts.SKOPS_TRUSTED` only.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from faultgen.errors import FaultgenError, ParameterError

from .progress import logger

#: Row columns a regressor can be trained on (the spall widths are SI metres).
TARGETS = ("rul_s", "time_s", "defect_width", "inner_defect_width", "ball_defect_width")
#: Regression models of ``faultgen train --target``: the gradient-boosting regressor on the feature
#: pipelines' features and the CNN of :func:`models.cnn.build_network` with a one-output regression head.
REGRESSORS = ("gboost", "cnn")
#: CNN regressor defaults (as the classifier's, :data:`models.train.CNN_DEFAULTS`).
CNN_SETTINGS = {"epochs": 30, "batch_size": 64, "lr": 1e-3, "patience": 5}
CNN_FILE = "model.pt"
KIND = "regressor"
#: Fixed settings of the gradient-boosting regressor.
GBOOST_SETTINGS = {"max_iter": 300, "learning_rate": 0.05, "max_leaf_nodes": 15, "min_samples_leaf": 5,
                   "l2_regularization": 1e-3}


# -- metrics --------------------------------------------------------------------------------
def phm2012_accuracy(actual, predicted) -> np.ndarray:
    """A per prediction of the PHM 2012 challenge (``actual`` > 0): Er = 100 (actual - predicted) /
    actual; A = exp(-ln(0.5) Er / 5) for Er <= 0, exp(ln(0.5) Er / 20) for Er > 0."""
    actual, predicted = np.asarray(actual, float), np.asarray(predicted, float)
    if np.any(actual <= 0):
        raise ValueError("PHM 2012 percent errors need actual RUL > 0")
    er = 100.0 * (actual - predicted) / actual
    return np.where(er <= 0, np.exp(-math.log(0.5) * er / 5.0), np.exp(math.log(0.5) * er / 20.0))


def phm2012_score(actual, predicted) -> float:
    """Mean of :func:`phm2012_accuracy` over the predictions (1 = perfect)."""
    return float(np.mean(phm2012_accuracy(actual, predicted)))


def regression_metrics(actual, predicted) -> dict:
    """MAE, RMSE, R² (1 - SS_res / SS_tot; None for a constant target) of two vectors."""
    a, p = np.asarray(actual, float), np.asarray(predicted, float)
    err = p - a
    ss_tot = float(np.sum((a - a.mean()) ** 2))
    return {"n": int(a.size), "mae": float(np.mean(np.abs(err))), "rmse": float(np.sqrt(np.mean(err ** 2))),
            "r2": (1.0 - float(np.sum(err ** 2)) / ss_tot) if ss_tot > 0 else None}


def evaluate_table(rec: pd.DataFrame, target: str) -> dict:
    """Metrics of a per-recording table (``actual``, ``predicted``, ``run_id``): regression metrics,
    and for a RUL target the PHM 2012 score over the recordings with actual RUL > 0, overall and per run."""
    out = regression_metrics(rec["actual"], rec["predicted"])
    if target == "rul_s":
        pos = rec[rec["actual"] > 0]
        out["phm2012_score"] = phm2012_score(pos["actual"], pos["predicted"]) if len(pos) else None
        out["phm2012_predictions"] = int(len(pos))
        out["per_run"] = {str(r): {**regression_metrics(g["actual"], g["predicted"]),
                                   "phm2012_score": (phm2012_score(g.loc[g.actual > 0, "actual"],
                                                                   g.loc[g.actual > 0, "predicted"])
                                                     if (g.actual > 0).any() else None)}
                          for r, g in rec.groupby("run_id", sort=True)}
    return out


# -- training -------------------------------------------------------------------------------
def check_target(target) -> str:
    if target not in TARGETS:
        raise ParameterError("target", target, f"must be one of {', '.join(TARGETS)}")
    return target


def make_regressor(seed: int = 0):
    from sklearn.ensemble import HistGradientBoostingRegressor
    from sklearn.pipeline import Pipeline

    return Pipeline([("gboost", HistGradientBoostingRegressor(random_state=int(seed), **GBOOST_SETTINGS))])


def _windows(data_dir, split, spec, classes, target, ds):
    from .data import read_split
    from .windows import make_windows

    b = read_split(data_dir, split, spec.channel, ds=ds)
    if target not in b.meta or b.meta[target].isna().all():
        raise FaultgenError(f"{data_dir}: the rows of split {split!r} have no {target!r} column "
                            "(a degradation dataset, [degradation] in its recipe, has rul_s and time_s)")
    w = make_windows(b, spec, require_labels=False, classes=classes)
    y_rec = w.recordings.set_index("recording_id")[target].astype(float)
    return w, y_rec.reindex(w.recording_id).to_numpy()


#: Inputs the regressor adds to the feature pipelines' (scale-free) features: the vibration level
#: ``log10_rms`` (log10 of the window's rms in the input unit: the health indicator that grows with the
#: spall, which a classifier leaves out because it is not comparable across machines) and the
#: operating conditions a monitoring system knows, ``rpm`` and ``radial_load`` [N] (NaN where a row
#: has none): a run's life follows them (:mod:`faultgen.dataset.degradation`).
OPERATING_FEATURES = ("rpm", "radial_load")
LEVEL_FEATURES = ("log10_rms",)


def _features(w, classes, band):
    """``(X, names)``: :func:`models.baselines.window_features` (every family of ``classes``) and the
    :data:`LEVEL_FEATURES` and :data:`OPERATING_FEATURES` columns.  ``time_s`` is never an input."""
    from faultgen.analysis.features import time_features

    from . import baselines

    X, names = baselines.window_features(w, families=classes, envelope_band=band)
    rms = time_features(w.X)["rms"]
    meta = w.recordings.set_index("recording_id")
    load = (pd.to_numeric(meta["radial_load"], errors="coerce").reindex(w.recording_id).to_numpy(float)
            if "radial_load" in meta else np.full(len(w), np.nan))
    extra = np.column_stack([np.log10(np.maximum(rms, 1e-30)), w.rpm, load])
    return np.hstack([X, extra]), list(names) + list(LEVEL_FEATURES) + list(OPERATING_FEATURES)


def per_recording(w, pred: np.ndarray, target: str) -> pd.DataFrame:
    df = pd.DataFrame({"recording_id": w.recording_id, "predicted": pred})
    rec = df.groupby("recording_id", sort=False)["predicted"].mean().rename("predicted").reset_index()
    meta = w.recordings.set_index("recording_id")
    rec["actual"] = rec["recording_id"].map(meta[target].astype(float))
    for c in ("run_id", "time_s", "fault"):
        rec[c] = rec["recording_id"].map(meta[c]) if c in meta else None
    if target == "rul_s":
        rec["predicted"] = rec["predicted"].clip(lower=0.0)
    return rec


class CNNRegressor:
    """The classifier's network (:func:`models.cnn.build_network`) with one linear output: trained
    with the mean squared error on the target divided by its largest training value (Adam,
    ``CNN_SETTINGS``; early-stopped on the validation loss when there is a validation split,
    restoring the best epoch), predictions scaled back.  Saved as a state dict read with
    ``torch.load(weights_only=True)``."""

    def __init__(self, window: int, epochs=30, batch_size=64, lr=1e-3, patience=5, seed=0):
        self.window, self.epochs, self.batch_size, self.lr, self.patience, self.seed = \
            int(window), int(epochs), int(batch_size), float(lr), int(patience), int(seed)
        self.scale, self.net, self.history = 1.0, None, []

    def _net(self):
        import torch

        from .cnn import build_network

        torch.manual_seed(self.seed)
        return build_network(channels=1, n_classes=1)

    def fit(self, X, y, X_val=None, y_val=None):
        import copy

        import torch

        X = torch.from_numpy(np.ascontiguousarray(X, np.float32)[:, None, :])
        self.scale = float(np.max(np.abs(y))) or 1.0
        Y = torch.from_numpy((np.asarray(y, np.float32) / self.scale)[:, None])
        has_val = X_val is not None and len(X_val)
        if has_val:
            Xv = torch.from_numpy(np.ascontiguousarray(X_val, np.float32)[:, None, :])
            Yv = torch.from_numpy((np.asarray(y_val, np.float32) / self.scale)[:, None])
        self.net = net = self._net()
        opt = torch.optim.Adam(net.parameters(), lr=self.lr)
        g = torch.Generator().manual_seed(self.seed)
        best, best_state, bad = np.inf, None, 0
        for epoch in range(self.epochs):
            net.train()
            perm = torch.randperm(len(X), generator=g)
            tot = 0.0
            for k in range(0, len(X), self.batch_size):
                idx = perm[k:k + self.batch_size]
                if len(idx) < 2:  # BatchNorm needs two samples
                    continue
                opt.zero_grad()
                loss = torch.nn.functional.mse_loss(net(X[idx]), Y[idx])
                loss.backward()
                opt.step()
                tot += float(loss.detach()) * len(idx)
            entry = {"epoch": epoch + 1, "train_loss": tot / len(X)}
            if has_val:
                net.eval()
                with torch.no_grad():
                    vl = float(torch.nn.functional.mse_loss(net(Xv), Yv))
                entry["val_loss"] = vl
                if vl < best:
                    best, best_state, bad = vl, copy.deepcopy(net.state_dict()), 0
                else:
                    bad += 1
            self.history.append(entry)
            if has_val and bad >= self.patience:
                break
        if best_state is not None:
            net.load_state_dict(best_state)
        return self

    def predict(self, X, batch_size: int = 512) -> np.ndarray:
        import torch

        self.net.eval()
        out = []
        with torch.no_grad():
            for k in range(0, len(X), batch_size):
                xb = torch.from_numpy(np.ascontiguousarray(X[k:k + batch_size], np.float32)[:, None, :])
                out.append(self.net(xb)[:, 0].numpy())
        return np.concatenate(out).astype(float) * self.scale

    def save(self, path):
        import torch

        torch.save({"state_dict": self.net.state_dict(), "scale": self.scale}, path)

    @classmethod
    def load(cls, path, window: int) -> "CNNRegressor":
        import torch

        try:
            d = torch.load(path, map_location="cpu", weights_only=True)
            m = cls(window)
            m.net = m._net()
            m.net.load_state_dict(d["state_dict"])
            m.scale = float(d["scale"])
        except Exception as e:  # noqa: BLE001 - a corrupt or foreign file raises several kinds
            raise FaultgenError(f"{path} is corrupt or not a faultgen CNN regressor: {type(e).__name__}: {e}") from None
        return m


def train_regression(data_dir, target: str = "rul_s", model="gboost", out_dir="runs/rul", seed: int = 0,
                     channel: str | None = None, window: int | None = None, hop: int | None = None,
                     envelope_band: str | None = None, progress: bool = True, cnn: dict | None = None) -> dict:
    """Train a regressor of ``target`` on the train split (windows' features), evaluate it on the
    test split (held-out runs); writes ``out_dir/<model>/`` (config.json + model.skops),
    ``<model>/test_predictions.csv``, ``out_dir/metrics.json`` and ``out_dir/rul_along_runs.png``."""
    import sklearn
    import skops
    import skops.io

    from faultgen.io.parquet import check_output_dir, write_json_atomic

    from . import baselines
    from .artifacts import CONFIG_FILE, FORMAT_VERSION, SKOPS_FILE, TRUST_NOTE
    from .classes import manifest_classes
    from .data import open_dataset
    from .metrics import jsonable
    from .train import resolve_spec

    check_target(target)
    names = list(REGRESSORS) if model == "all" else [model] if isinstance(model, str) else list(model)
    for n in names:
        if n not in REGRESSORS:
            raise ParameterError("model", n, f"with --target: one of {', '.join(REGRESSORS)} (or all)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError("seed", seed, "must be a non-negative integer")
    band = baselines.check_envelope_band(envelope_band or baselines.ENVELOPE_BAND)
    log = logger("faultgen train", progress)
    data_dir, out_dir = Path(data_dir), Path(out_dir)
    ds = open_dataset(data_dir)
    classes = manifest_classes(ds.manifest)
    check_output_dir(out_dir, create=False)
    from .data import read_split

    spec = resolve_spec(data_dir, channel, window, hop, None, read_split(data_dir, "train", channel, ds=ds))
    wtr, ytr = _windows(data_dir, "train", spec, classes, target, ds)
    wte, yte = _windows(data_dir, "test", spec, classes, target, ds)
    wva, yva = (None, None)
    if ds.has_split("validation"):
        wva, yva = _windows(data_dir, "validation", spec, classes, target, ds)
    _check_runs_disjoint({"train": wtr, "test": wte, **({"validation": wva} if wva is not None else {})})
    log(f"target {target}: {len(wtr.recordings)} train recordings ({len(wtr)} windows), "
        f"{len(wte.recordings)} test recordings")
    if "gboost" in names:
        Xtr, fnames = _features(wtr, classes, band)
        Xte, _ = _features(wte, classes, band)
    out_dir.mkdir(parents=True, exist_ok=True)
    results, tables = {}, {}
    for name in names:
        t0 = time.perf_counter()
        mdir = out_dir / name
        mdir.mkdir(parents=True, exist_ok=True)
        cfg = {"kind": KIND, "name": name, "target": target, "format_version": FORMAT_VERSION,
               "classes": list(classes), "spec": spec.to_dict(), **spec.to_dict(), "seed": int(seed),
               "security": TRUST_NOTE}
        if name == "gboost":
            pipe = make_regressor(seed).fit(Xtr, ytr)
            t_train = time.perf_counter() - t0
            pred = pipe.predict(Xte)
            skops.io.dump(pipe, mdir / SKOPS_FILE)
            cfg.update({"feature_names": list(fnames), "envelope_band": band, "settings": GBOOST_SETTINGS,
                        "sklearn_version": sklearn.__version__, "skops_version": skops.__version__, "file": SKOPS_FILE})
        else:
            settings = {**CNN_SETTINGS, **(cnn or {})}
            net = CNNRegressor(spec.window, seed=seed, **settings).fit(
                wtr.X, ytr, None if wva is None else wva.X, yva)
            t_train = time.perf_counter() - t0
            pred = net.predict(wte.X)
            net.save(mdir / CNN_FILE)
            cfg.update({"settings": settings, "file": CNN_FILE, "history": net.history})
        cfg["train_seconds"] = t_train
        rec = per_recording(wte, pred, target)
        res = evaluate_table(rec, target)
        (mdir / CONFIG_FILE).write_text(json.dumps(jsonable(cfg), indent=2))
        rec.to_csv(mdir / "test_predictions.csv", index=False)
        results[name] = {"path": name, "kind": KIND, "test": res, "timing": {"train_seconds": t_train}}
        tables[name] = rec
        log(f"{name}: test MAE {res['mae']:.4g}, RMSE {res['rmse']:.4g}, R2 "
            f"{'n/a' if res['r2'] is None else format(res['r2'], '.3f')}"
            + (f", PHM 2012 score {res['phm2012_score']:.3f}" if res.get("phm2012_score") is not None else ""))
    plot = plot_along_runs(tables[names[0]], target, out_dir / "rul_along_runs.png")
    metrics = jsonable({"dataset": {"path": str(data_dir), "train_recordings": len(wtr.recordings),
                                    "test_recordings": len(wte.recordings)},
                        "target": target, "spec": spec.to_dict(), "seed": int(seed), "mode": "regression",
                        "aggregation": "per recording = mean of window predictions", "models": results,
                        "plots": [plot.name]})
    write_json_atomic(out_dir / "metrics.json", metrics)
    return metrics


def _check_runs_disjoint(W: dict):
    seen = {}
    for split, w in W.items():
        meta = w.recordings
        for col in ("run_id", "bearing_id"):
            if col not in meta:
                continue
            for g in meta[col].dropna().unique():
                if seen.setdefault((col, g), split) != split:
                    raise FaultgenError(f"{col} {g!r} is in both the '{seen[(col, g)]}' and '{split}' splits: "
                                        "a held-out run must be unseen (split_by = \"run_id\" in the recipe)")


def plot_along_runs(rec: pd.DataFrame, target: str, path) -> Path:
    """Predicted and true ``target`` against operating time, one panel per test run (at most 4)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = sorted(rec["run_id"].dropna().unique())[:4] or [None]
    fig, axs = plt.subplots(len(runs), 1, figsize=(7, 2.6 * len(runs)), squeeze=False)
    scale, unit = (3600.0, "h") if target in ("rul_s", "time_s") else (1e-3, "mm")
    for ax, run in zip(axs[:, 0], runs):
        g = rec if run is None else rec[rec["run_id"] == run]
        t = g["time_s"].to_numpy(float) / 3600.0 if g["time_s"].notna().all() else np.arange(len(g))
        o = np.argsort(t)
        ax.plot(t[o], g["actual"].to_numpy(float)[o] / scale, "k-", label=f"true {target}")
        ax.plot(t[o], g["predicted"].to_numpy(float)[o] / scale, "o--", label=f"predicted {target}")
        ax.set_ylabel(f"{target} [{unit}]", fontsize=8)
        ax.set_title(f"run {run} ({g['fault'].iloc[0] if 'fault' in g else ''})", fontsize=9)
        ax.legend(fontsize=7)
    axs[-1, 0].set_xlabel("time since the start of the run [h]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


# -- saved models -----------------------------------------------------------------------------
def is_regressor(model_path) -> bool:
    """True when ``model_path`` is a regressor folder (its config's kind), without loading anything."""
    d = Path(model_path)
    d = d.parent if d.is_file() else d
    try:
        return json.loads((d / "config.json").read_text()).get("kind") == KIND
    except (OSError, ValueError, AttributeError):
        return False


def load_regressor(model_path):
    """(config, pipeline) of a regressor folder: the skops file is read with the trusted types only."""
    from sklearn.pipeline import Pipeline

    from faultgen.io.parquet import read_json

    from .artifacts import FORMAT_VERSION, _read_skops

    d = Path(model_path)
    d = d.parent if d.is_file() else d
    if not (d / "config.json").is_file():
        raise FaultgenError(f"{d / 'config.json'} not found: {d} is not a saved model")
    cfg = read_json(d / "config.json")
    if not isinstance(cfg, dict):
        raise FaultgenError(f"{d}/config.json is not a faultgen model config")
    if cfg.get("kind") != KIND or int(cfg.get("format_version", 0) or 0) != FORMAT_VERSION:
        raise FaultgenError(f"{d}/config.json is not a faultgen regressor of format version {FORMAT_VERSION}")
    check_target(cfg.get("target"))
    if cfg.get("name") == "cnn":
        from .windows import WindowSpec

        return cfg, CNNRegressor.load(d / CNN_FILE, WindowSpec.from_dict(cfg["spec"]).window)
    pipe = _read_skops(d / cfg.get("file", "model.skops"))
    if not isinstance(pipe, Pipeline) or getattr(pipe, "n_features_in_", None) != len(cfg.get("feature_names", [])):
        raise FaultgenError(f"{d}: the model file does not match the feature names of config.json")
    return cfg, pipe


def evaluate_regressor(model_path, data_dir, split: str = "test", channel: str | None = None) -> dict:
    """Metrics of a saved regressor on ``split`` of ``data_dir`` (data checked before the model is read)."""
    from .classes import manifest_classes
    from .data import open_dataset
    from .metrics import jsonable
    from .windows import WindowSpec

    d = Path(model_path)
    cfg = json.loads(((d.parent if d.is_file() else d) / "config.json").read_text())
    spec = WindowSpec.from_dict(cfg["spec"])
    if channel:
        spec = WindowSpec(channel, spec.fs, spec.window, spec.hop)
    ds = open_dataset(data_dir)
    w, _ = _windows(data_dir, split, spec, manifest_classes(ds.manifest), cfg["target"], ds)
    cfg, pipe = load_regressor(model_path)
    if cfg["name"] == "cnn":
        pred = pipe.predict(w.X)
    else:
        X, names = _features(w, cfg["classes"], cfg["envelope_band"])
        if list(names) != list(cfg["feature_names"]):
            raise FaultgenError(f"feature names {names} differ from the model's {cfg['feature_names']}")
        pred = pipe.predict(X)
    rec = per_recording(w, pred, cfg["target"])
    return jsonable({"model": cfg["name"], "model_path": str(model_path), "data": str(data_dir), "split": split,
                     "target": cfg["target"], "mode": "regression", "recordings": int(len(rec)),
                     **evaluate_table(rec, cfg["target"])})
