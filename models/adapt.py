"""``faultgen adapt``: every model of a run adapted to a user's unlabeled recordings.

``faultgen adapt --run RUN --target ROWS.parquet|REALDATA_DIR --out RUN_ADAPTED [--target-part 0,0.5]``
reads the target recordings (a Parquet file of rows, or a real-data folder as ``predict`` reads it:
CWRU / MFPT / generic ``index.csv``, each source brought to its common rate), keeps only what a model
needs to cut windows (recording id, fs, rpm, ``rpm_source``, the characteristic frequencies, the bearing
geometry, the signal) and blanks every label and fault column, so the adaptation cannot read them.
The shaft speed is read as ``predict`` reads it (nominal rows by default, :mod:`models.data`).
Then, per model folder of RUN (:data:`ADAPTATIONS`):

* ``cnn`` — **AdaBN**: the batch-norm running means and variances of every network of the ensemble
  are set to their exact averages over the target windows (one forward pass, no gradients,
  :meth:`models.cnn.CNNClassifier._recalibrate_bn`); the weights stay.
* ``logreg`` — the imputer (median) and the StandardScaler of the pipeline are refitted on the target's
  features: the classifier sees the target standardised as it saw the training features.
* ``forest``, ``gboost`` — a per-feature affine alignment (a StandardScaler step with set ``mean_`` and
  ``scale_``) first in the pipeline maps the target's per-feature mean and standard deviation onto
  those of the training features (``info.source_features`` of ``config.json``); the trees stay.  A
  folder without those statistics is copied unadapted (its ``adaptation.method`` says ``none``).
* ``envelope`` (the classical diagnoser) — copied as it is: its thresholds are physical scores.

Every adapted folder keeps the safe format (skops with the trusted types; torch state dict read with
``weights_only``) and loads with ``faultgen predict --model RUN_ADAPTED/<model>`` unchanged.  Its
``config.json`` gains ``adaptation``: the method, ``target`` (file or folder name),
``target_sha256`` (of what was read: ids, fs, rpm, frequencies, geometry and signal bytes — labels
are not read, so they cannot enter it), ``target_part``, ``n_recordings``, ``n_windows``.
``RUN_ADAPTED/adapt.json`` holds the same per model.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

from faultgen.errors import FaultgenError, ParameterError, check_span

from .artifacts import CONFIG_FILE, CNNModel, DiagnoserModel, FeatureModel, load_model
from .data import FREQ_COLUMNS, RowBatch, apply_refine_speed, read_files, resolve_refine_speed
from .progress import bar, logger
from .windows import make_windows

ADAPT_FILE = "adapt.json"
#: The adaptation of each model kind.
ADAPTATIONS = {"cnn": "adabn", "logreg": "refit-standardisation", "forest": "feature-alignment",
               "gboost": "feature-alignment", "envelope": "none"}
#: Columns of the target a model's windows are cut from; every other column (label, fault, defect
#: size, visibility, …) is blanked before anything else is read.
KEEP_COLUMNS = ("recording_id", "source", "fs", "rpm", "rpm_source", *FREQ_COLUMNS, "n_balls", "ball_diameter",
                "pitch_diameter", "contact_angle")


# -- the target ---------------------------------------------------------------------------------------
def unlabeled(batch: RowBatch) -> RowBatch:
    """``batch`` with only :data:`KEEP_COLUMNS` (label -1, fault None, other columns gone)."""
    meta = pd.DataFrame({c: batch.meta[c] if c in batch.meta else np.nan for c in KEEP_COLUMNS})
    meta["label"], meta["fault"] = -1, None
    return RowBatch(meta.reset_index(drop=True), list(batch.signals), batch.channel, batch.references)


def read_target(path, channel: str | None = None, part=None) -> RowBatch:
    """The unlabeled target rows (:func:`unlabeled`) of a Parquet file or a real-data folder; ``part``
    = (start, stop) fractions: only that part of every record."""
    path = Path(path)
    if path.is_dir():
        from faultgen.realdata.folder import import_realdata

        from .sim2real.rates import harmonize_rates, rows_to_batch

        if channel not in (None, "accel"):
            raise ParameterError("channel", channel, f"must be accel for the real-data folder {path}")
        b = rows_to_batch(harmonize_rates(import_realdata(path, fault_elsewhere=True)))
    elif path.is_file():
        b = read_files(path, channel=channel)
    else:
        raise ParameterError("target", str(path), "must be a Parquet file of rows or a real-data folder")
    b = unlabeled(b)
    if part is not None:
        lo, hi = check_span("target_part", part)
        refs = None if b.references is None else [_part_of_reference(r, lo, hi) for r in b.references]
        b = RowBatch(b.meta, [s[int(lo * s.size):int(hi * s.size)] for s in b.signals], b.channel, refs)
    return b


def _part_of_reference(ref, lo: float, hi: float):
    """The (lo, hi) part of a recording's speed reference (its channels are sampled as the signal)."""
    if ref is None:
        return None
    return {k: (v[int(lo * v.size):int(hi * v.size)] if isinstance(v, np.ndarray) else v) for k, v in ref.items()}


def content_sha256(batch: RowBatch) -> str:
    """sha256 of what the adaptation reads: per recording its kept columns and signal bytes."""
    h = hashlib.sha256()
    for i, s in enumerate(batch.signals):
        row = {c: batch.meta[c].iloc[i] for c in KEEP_COLUMNS}
        h.update(json.dumps({k: (None if v is None or (isinstance(v, float) and not np.isfinite(v)) else
                                 v if isinstance(v, str) else float(v)) for k, v in row.items()},
                            sort_keys=True).encode())
        h.update(np.ascontiguousarray(s, dtype=np.float32).tobytes())
    return h.hexdigest()


# -- per model ----------------------------------------------------------------------------------------
def _adapt_cnn(m: CNNModel, windows) -> dict:
    from .cnn import CNNClassifier, _torch_settings

    X = m.clf._as_input(m.inputs(windows), reset=False)
    with _torch_settings(m.clf._p_["num_threads"]) as torch:
        bns = [b for b in m.clf.net_.modules() if isinstance(b, torch.nn.modules.batchnorm._BatchNorm)]
        if not bns:
            raise FaultgenError(f"CNN {m.name!r} has no batch-norm layer to adapt")
        CNNClassifier._recalibrate_bn(torch, m.clf.net_, X)
    return {"method": ADAPTATIONS["cnn"], "batchnorm_layers": len(bns)}


def source_feature_stats(X) -> dict:
    """Per-feature mean and standard deviation of a feature matrix (NaN ignored; None where undefined)."""
    X = np.asarray(X, dtype=float)
    with np.errstate(all="ignore"), __import__("warnings").catch_warnings():
        __import__("warnings").simplefilter("ignore", RuntimeWarning)
        mu, sd = np.nanmean(X, axis=0), np.nanstd(X, axis=0)
    clean = lambda v: [float(a) if np.isfinite(a) else None for a in v]  # noqa: E731
    return {"mean": clean(mu), "std": clean(sd), "n_windows": int(X.shape[0])}


def alignment_scaler(source: dict, X):
    """A fitted-looking StandardScaler whose transform maps each column of ``X`` to the source's mean
    and standard deviation: x' = (x - mu_t) sd_s / sd_t + mu_s (location only where a deviation is 0,
    the identity where a statistic is undefined)."""
    from sklearn.preprocessing import StandardScaler

    t = source_feature_stats(X)
    f = lambda v: np.array([np.nan if a is None else a for a in v], dtype=float)  # noqa: E731
    mu_s, sd_s, mu_t, sd_t = f(source["mean"]), f(source["std"]), f(t["mean"]), f(t["std"])
    if mu_s.size != mu_t.size:
        raise FaultgenError(f"source feature statistics have {mu_s.size} columns, the features {mu_t.size}")
    ok = np.isfinite(mu_s) & np.isfinite(mu_t)
    scaled = ok & np.isfinite(sd_s) & np.isfinite(sd_t) & (sd_s > 1e-12) & (sd_t > 1e-12)
    scale = np.where(scaled, sd_t / np.where(scaled, sd_s, 1.0), 1.0)
    mean = np.where(ok, mu_t - mu_s * scale, 0.0)
    sc = StandardScaler()
    sc.mean_, sc.scale_, sc.var_ = mean, scale, scale ** 2
    sc.n_features_in_, sc.n_samples_seen_ = int(mean.size), int(t["n_windows"])
    return sc


def _adapt_features(m: FeatureModel, windows) -> dict:
    X, names = m.features(windows)
    if names != m.feature_names:
        raise FaultgenError(f"target feature names {names} differ from the model's {m.feature_names}")
    pipe = m.pipeline
    steps = dict(pipe.steps)
    if m.name == "logreg" and "scale" in steps:
        Xi = steps["impute"].fit(X).transform(X) if "impute" in steps else X
        steps["scale"].fit(Xi)
        return {"method": ADAPTATIONS["logreg"], "refitted": [n for n in ("impute", "scale") if n in steps]}
    source = (m.info or {}).get("source_features")
    if not source:
        return {"method": "none", "reason": "config.json has no info.source_features (the training features' "
                "statistics); retrain to adapt this model"}
    pipe.steps.insert(0, ("align", alignment_scaler(source, X)))
    return {"method": ADAPTATIONS.get(m.name, "feature-alignment")}


def adapt_model(m, windows) -> dict:
    if isinstance(m, CNNModel):
        return _adapt_cnn(m, windows)
    if isinstance(m, FeatureModel):
        return _adapt_features(m, windows)
    if isinstance(m, DiagnoserModel):
        return {"method": "none", "reason": "classical diagnoser: physical scores, kept as trained"}
    raise FaultgenError(f"model {m.name!r} of kind {m.kind!r} cannot be adapted")


# -- a run ----------------------------------------------------------------------------------------------
def adapt_run(run_dir, target, out_dir, target_part=None, channel: str | None = None,
              refine_speed: float | bool | None = None, progress: bool = False) -> dict:
    """Adapt every saved model of ``run_dir`` to ``target`` (see the module doc) into ``out_dir``
    (written whole, or not at all).  Returns the summary written to ``out_dir/adapt.json``."""
    from .sim2real.evaluate import saved_models

    log = logger("faultgen adapt", progress)
    run_dir, out_dir, target = Path(run_dir), Path(out_dir), Path(target)
    if not run_dir.is_dir():
        raise ParameterError("run", str(run_dir), "must be a training run folder (RUN/<model>/config.json)")
    names = saved_models(run_dir, None)
    if not names:
        raise ParameterError("run", str(run_dir), "holds no saved model (RUN/<model>/config.json)")
    part = None if target_part is None else tuple(float(v) for v in check_span("target_part", target_part))
    mode = resolve_refine_speed(refine_speed)
    if out_dir.exists() and (not out_dir.is_dir() or (any(out_dir.iterdir()) and
                                                      not (out_dir / ADAPT_FILE).is_file())):
        raise FaultgenError(f"--out {out_dir} exists and is not an adapted run (no {ADAPT_FILE}): choose "
                            "a new folder")
    models = {n: load_model(run_dir / n) for n in names}
    batches, summary = {}, {"run": run_dir.name, "target": target.name, "target_part": part, "models": {}}
    channels = {n: channel or ("accel" if target.is_dir() else m.spec.channel) for n, m in models.items()}
    for ch in dict.fromkeys(channels.values()):  # read every target first: a bad one fails before any work
        b = read_target(target, ch, part)
        batches[ch] = (apply_refine_speed(b, mode), content_sha256(b))
    for n, m in bar(models.items(), "faultgen adapt", "model", progress):  # adapt everything before writing anything
        b, sha = batches[channels[n]]
        w = make_windows(b, m.spec, require_labels=False, classes=m.classes)
        info = adapt_model(m, w)
        summary["models"][n] = {**info, "target": target.name, "target_sha256": sha, "target_part": part,
                                "n_recordings": int(len(b)), "n_windows": int(len(w)), "labels_used": False,
                                "speed_read": int(b.meta["speed_refined"].sum()) if "speed_refined" in b.meta
                                else 0}
        log(f"{n}: {info['method']} on {len(w)} windows of {len(b)} recordings")
    tmp = out_dir.with_name(out_dir.name + ".adapt-tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        tmp.mkdir(parents=True)
        for n, m in models.items():
            shutil.copytree(run_dir / n, tmp / n)
            m.save(tmp / n)
            cpath = tmp / n / CONFIG_FILE
            cfg = json.loads(cpath.read_text())
            cfg["adaptation"] = summary["models"][n]
            cpath.write_text(json.dumps(cfg, indent=2))
        (tmp / ADAPT_FILE).write_text(json.dumps(summary, indent=2))
        if out_dir.exists():
            shutil.rmtree(out_dir)
        os.replace(tmp, out_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return summary


def parse_part(text) -> tuple[float, float]:
    """``"0,0.5"`` -> (0.0, 0.5), or ParameterError naming ``target_part``."""
    try:
        lo, hi = (float(v) for v in str(text).split(","))
    except ValueError:
        raise ParameterError("target_part", text, "must be START,STOP (fractions, e.g. 0,0.5)") from None
    return tuple(float(v) for v in check_span("target_part", (lo, hi)))


def cmd_adapt(a) -> None:
    from faultgen.io.paths import check_output_folder

    check_output_folder(a.out, inputs=(a.run, a.target))
    part = parse_part(a.target_part) if a.target_part is not None else None
    s = adapt_run(a.run, a.target, a.out, part, a.channel, a.refine_speed, progress=not a.quiet)
    print(json.dumps({"out": str(a.out), "models": {n: v["method"] for n, v in s["models"].items()}}))


def register(sub):
    """Add ``faultgen adapt`` to faultgen's argparse subparsers."""
    from .cli import _refine_speed_option

    s = sub.add_parser("adapt", help="adapt every model of a run to unlabeled target recordings",
                       description=__doc__.split("\n\n")[1])
    s.add_argument("--run", required=True, metavar="RUN", help="training run folder (RUN/<model>/)")
    s.add_argument("--target", required=True, metavar="ROWS.parquet",
                   help="unlabeled target rows (labels and fault columns are ignored), or a real-data folder")
    s.add_argument("--out", required=True, metavar="RUN_ADAPTED", help="output run folder (one folder per model)")
    s.add_argument("--target-part", default=None, metavar="START,STOP",
                   help="adapt on that part of every target record only (fractions, e.g. 0,0.5)")
    s.add_argument("--channel", default=None, help="read this channel instead of each model's")
    s.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    _refine_speed_option(s)
    s.set_defaults(func=cmd_adapt)
