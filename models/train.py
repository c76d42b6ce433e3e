"""Train, evaluate and apply the models on faultgen datasets.

* :func:`train` — fit on the ``train`` split, select / early-stop on ``validation``, evaluate on
  ``test``; writes ``out_dir/<model>/`` (see :mod:`models.artifacts`), ``out_dir/metrics.json``,
  ``out_dir/report.md`` and PNG plots next to it.
* :func:`evaluate` — metrics of a saved model on one split.
* :func:`predict` — per-recording class probabilities for the rows of a Parquet file (any
  sampling rate: rows are resampled to the model's).

Classes come from the dataset manifest (``classes``; default healthy, outer: :mod:`models.classes`).
When a class is combined (``inner+outer``) every model is trained **multi-label** by default (one
probability per fault kind; ``multi_label`` forces or disables it: :func:`models.classes.resolve_mode`).
:func:`evaluate` and :func:`predict` load model folders: :data:`models.artifacts.TRUST_NOTE`.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from faultgen.errors import FaultgenError, ParameterError

from . import baselines
from .artifacts import MODEL_NAMES, CNNModel, load_model, new_model
from .classes import KIND_THRESHOLD, MULTILABEL, manifest_classes, resolve_mode
from .data import (SPLITS, default_channel, drop_invisible, file_columns, load_manifest, manifest_fs, open_dataset,
                   read_split)
from .metrics import evaluate_probabilities, jsonable, prob_columns
from .progress import bar, logger
from .windows import WindowSpec, make_windows

DEFAULT_WINDOW = 2048
#: CNN defaults used by :func:`train` (small enough for a 2-core CPU on a few hundred recordings).
CNN_DEFAULTS = {"epochs": 30, "batch_size": 64, "lr": 1e-3, "patience": 5}


def _split_summary(w) -> dict:
    rec = w.recordings
    first = {rid: lab for rid, lab in zip(w.recording_id[::-1], w.label[::-1])}
    labs = np.array([first[r] for r in rec["recording_id"]], dtype=int)
    per_class = {c: int((labs == k).sum()) for k, c in enumerate(w.classes)}
    return {"recordings": int(len(rec)), **per_class, "per_class": per_class, "windows": int(len(w)),
            "dropped_unlabelled": int(rec.attrs.get("n_dropped_unlabelled", 0))}


def _resolve_models(model) -> list[str]:
    if model == "all":
        return list(MODEL_NAMES)
    names = [model] if isinstance(model, str) else list(model)
    for n in names:
        if n not in MODEL_NAMES:
            raise ParameterError("model", n, f"must be 'all' or one of {MODEL_NAMES}")
    return names


def resolve_spec(data_dir, channel=None, window=None, hop=None, fs=None, train_batch=None) -> WindowSpec:
    """Window spec of a training run: explicit arguments, else the manifest (``window``, ``hop``,
    ``fs``, channel preference of :func:`models.data.default_channel`), else defaults
    (window 2048, hop = window // 2).  ``fs``: the rows' own rate when every training row has the
    same one; for mixed-rate rows (a recipe that draws ``fs``) the manifest's ``fs`` (the recipe's
    ``[dataset] fs``, the rate every window is resampled to), else the lowest row rate, so no window
    is ever upsampled; the manifest's is also used when the rows carry none (a manifest that
    contradicts the rows is refused when they are read)."""
    manifest = load_manifest(data_dir)
    if channel is None:
        channel = default_channel(manifest, file_columns(open_dataset(data_dir).split_files("train")[0]))
    if window is None:
        window = manifest.get("window", DEFAULT_WINDOW)
    try:
        window = int(window)
    except (TypeError, ValueError):
        raise ParameterError("window", window, "must be an integer number of samples") from None
    if hop is None:
        hop = manifest.get("hop", max(1, window // 2))
    if fs is None and train_batch is not None:
        vals = train_batch.meta["fs"].dropna().unique()
        if len(vals) == 1:
            fs = float(vals[0])
        elif len(vals) > 1:  # mixed rates: the recipe's declared model rate, else the lowest (never upsample)
            fs = manifest_fs(manifest) or float(min(vals))
    if fs is None:
        fs = manifest_fs(manifest)
    if fs is None:
        raise FaultgenError(f"no sampling rate: {data_dir}/manifest.json has no 'fs' and the rows no 'fs' column")
    return WindowSpec(channel, float(fs), int(window), int(hop))


def _check_disjoint(batches: dict):
    seen = {}
    for split, b in batches.items():
        ids = b.meta["recording_id"]
        dup = ids[ids.duplicated()].unique()
        if len(dup):
            raise FaultgenError(f"recording ids repeat within the '{split}' split, e.g. {list(dup[:3])}")
        for rid in ids:
            if rid in seen:
                raise FaultgenError(f"recording {rid!r} is in both the '{seen[rid]}' and '{split}' splits "
                                    "(splits must be per recording)")
            seen[rid] = split
    for col in ("bearing_id", "run_id"):  # a virtual bearing / run (recipe split_by) stays in one split
        where = {}
        for split, b in batches.items():
            if col not in b.meta:
                continue
            for g in pd.unique(b.meta[col].dropna()):
                if where.setdefault(g, split) != split:
                    raise FaultgenError(f"{col} {g!r} is in both the '{where[g]}' and '{split}' splits "
                                        "(generate with split_by = \"bearing_id\" or \"run_id\" in the recipe)")


def _timed_predict(model, windows) -> tuple[np.ndarray, float]:
    windows.cache.clear()  # honest timing: the features are part of inference
    from .diagnoser import clear_score_memo

    clear_score_memo()
    t0 = time.perf_counter()
    p = model.predict_proba(windows)
    dt = time.perf_counter() - t0
    return p, dt


def train(data_dir, model="all", out_dir="runs/default", seed: int = 0, epochs: int | None = None,
          batch_size: int | None = None, lr: float | None = None, patience: int | None = None,
          channel: str | None = None, window: int | None = None, hop: int | None = None,
          fs: float | None = None, progress: bool = True, prewhiten: bool | None = None,
          min_visibility: float | None = None, multi_label: bool | None = None,
          cnn_input: str | None = None, envelope_band: str | None = None,
          cnn_networks: int | None = None, time_features: bool | None = None,
          band_time_features: bool | None = None, target: str | None = None,
          ball_spot_features: bool | None = None, expert_features: bool | None = None) -> dict:
    """Train ``model`` (``'all'`` or one of :data:`models.MODEL_NAMES`) on ``data_dir``.

    ``epochs``/``batch_size``/``lr``/``patience``/``prewhiten`` are CNN settings (defaults
    :data:`CNN_DEFAULTS`; ``prewhiten`` whitens each window's spectrum before the network;
    ``cnn_input`` ``'raw'`` (default), ``'orders'`` or ``'families'``, :data:`models.artifacts.CNN_INPUTS`;
    ``cnn_networks`` networks of a seed ensemble, probabilities averaged, default 1);
    ``envelope_band`` (feature models: ``'full'``, the default, or ``'kurtogram'``,
    :func:`models.baselines.envelope_windows`) is where their envelope features are taken;
    ``time_features=False`` leaves their time-domain features out (default: with them);
    ``band_time_features=True`` appends those of each window's kurtogram band (default: not);
    ``ball_spot_features`` / ``expert_features``: with or without the ball-spot envelope lines and the
    untrained expert's family scores (:class:`models.artifacts.FeatureModel`; None: its default).
    ``channel``/``window``/``hop``/``fs`` override :func:`resolve_spec`.  ``min_visibility`` drops
    faulty train/validation recordings whose static fault visibility is below it
    (:func:`models.data.drop_invisible`; the test split is kept whole).  ``multi_label``: None
    (automatic: multi-label when a class is combined), True (force: targets multi-hot over the
    fault kinds of the classes) or False (multi-class, one output per class).  Writes
    ``out_dir/<model>/``, ``out_dir/<model>/test_predictions.csv``, ``out_dir/metrics.json``
    (replaced on every run) and ``out_dir/report.md`` + PNGs.  Returns the metrics dict.
    ``target`` (``rul_s``, a spall width, :data:`models.regression.TARGETS`) trains a regressor of that
    row column instead (:func:`models.regression.train_regression`; models ``gboost`` and ``cnn``, the
    CNN settings as above).
    """
    from .report import write_report

    if target is not None:
        from .regression import train_regression

        cnn = {k: v for k, v in (("epochs", epochs), ("batch_size", batch_size), ("lr", lr), ("patience", patience))
               if v is not None}
        return train_regression(data_dir, target, model, out_dir, seed, channel, window, hop, envelope_band,
                                progress, cnn=cnn)

    names = _resolve_models(model)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError("seed", seed, "must be a non-negative integer")
    log = logger("faultgen train", progress)
    data_dir, out_dir = Path(data_dir), Path(out_dir)
    from faultgen.io.parquet import check_output_dir

    ds = open_dataset(data_dir)  # manifest, completeness and shard checksums
    classes = manifest_classes(ds.manifest)
    mode = resolve_mode(classes, multi_label)
    if mode != MULTILABEL and "envelope" in names and any("+" in c for c in classes):
        raise ParameterError("multi_label", multi_label, "the classical diagnoser (envelope) decides combined "
                             "classes only multi-label: drop --no-multi-label or choose another --model")
    check_output_dir(out_dir, create=False)  # before any work: a read-only / file --out fails in one line
    if any(n in baselines.FEATURE_MODELS for n in names):  # before any work
        baselines.check_band_time_features(band_time_features, envelope_band or baselines.ENVELOPE_BAND)
    tr_files = ds.split_files("train")
    ch = channel or default_channel(ds.manifest, file_columns(tr_files[0]))
    batches = {"train": read_split(data_dir, "train", ch, ds=ds)}
    if ds.has_split("validation"):
        batches["validation"] = read_split(data_dir, "validation", ch, ds=ds)
    else:
        log("no validation split: CNN trains all epochs, feature models use their default settings")
    if min_visibility is not None:
        if not 0.0 <= min_visibility <= 1.0:
            raise ParameterError("min_visibility", min_visibility, "must be a fraction in [0, 1]")
        for s_ in list(batches):
            batches[s_], n_drop = drop_invisible(batches[s_], min_visibility)
            log(f"{s_}: dropped {n_drop} faulty recordings with fault_visibility < {min_visibility:g}")
    batches["test"] = read_split(data_dir, "test", ch, ds=ds)
    _check_disjoint(batches)
    spec = resolve_spec(data_dir, ch, window, hop, fs, batches["train"])
    log(f"channel {spec.channel!r} at {spec.fs:g} Hz, window {spec.window}, hop {spec.hop}; {mode}")
    W = {s: make_windows(b, spec, require_labels=True, classes=classes) for s, b in batches.items()}
    del batches
    for s, w in W.items():
        sm = _split_summary(w)
        counts = ", ".join(f"{n} {c}" for c, n in sm["per_class"].items())
        log(f"{s}: {sm['recordings']} recordings ({counts}), {sm['windows']} windows")
    missing = [c for c, n in _split_summary(W["train"])["per_class"].items() if n == 0]
    if missing:
        raise FaultgenError(f"the train split has no recordings of class(es) {missing}; classes {list(classes)} "
                            "(manifest 'classes', default healthy/outer)")
    val = W.get("validation")

    feat_seconds = None
    band = baselines.ENVELOPE_BAND if envelope_band is None else envelope_band
    feature_kw = {"envelope_band": band, **{k: v for k, v in (("time_features", time_features),
                                                               ("band_time_features", band_time_features),
                                                               ("ball_spot_features", ball_spot_features),
                                                               ("expert_features", expert_features))
                                            if v is not None}}
    if any(n in baselines.FEATURE_MODELS for n in names):
        t0 = time.perf_counter()
        baselines.window_features(W["train"], families=classes, envelope_band=band)
        if val is not None:
            baselines.window_features(val, families=classes, envelope_band=band)
        feat_seconds = time.perf_counter() - t0
        log(f"features of train+validation windows: {feat_seconds:.1f} s")

    cnn_kw = dict(CNN_DEFAULTS)
    for k, v in (("epochs", epochs), ("batch_size", batch_size), ("lr", lr), ("patience", patience),
                 ("prewhiten", prewhiten), ("cnn_input", cnn_input), ("n_networks", cnn_networks)):
        if v is not None:
            cnn_kw[k] = v
    cnn_kw.update(seed=int(seed), progress=progress)

    if "cnn" in names:  # refuse a bad CNN setting before anything is trained or written
        new_model("cnn", spec, classes, mode, **cnn_kw).clf.validate_params()
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        results, tables, edges, cnn_history = {}, {}, None, None
        for name in bar(names, "faultgen train", "model", progress):
            log(f"{name}: training")
            m = new_model(name, spec, classes, mode, **(cnn_kw if name == "cnn" else
                                                         feature_kw if name in baselines.FEATURE_MODELS else {}))
            m.fit(W["train"], val, seed=int(seed))
            mdir = m.save(out_dir / name)
            p_test, dt = _timed_predict(m, W["test"])
            res, rec, edges = evaluate_probabilities(W["test"], p_test, edges, m.kinds)
            entry = {"path": name, "kind": m.kind, "test": res, "info": m.info,
                     "timing": {"train_seconds": m.train_seconds, "inference_seconds": dt,
                                "inference_windows_per_s": len(W["test"]) / dt if dt > 0 else None}}
            if val is not None:
                p_val = m.predict_proba(val)
                vres, _, _ = evaluate_probabilities(val, p_val, None, m.kinds)
                entry["validation"] = {"window": vres["window"], "recording": vres["recording"]}
            results[name] = entry
            tables[name] = (rec, (W["test"].label, p_test))
            if isinstance(m, CNNModel):
                cnn_history = m.history
                entry["history"] = m.history
            _write_predictions(rec, mdir / "test_predictions.csv", m.outputs)
            r = res["recording"]
            extra = (f", subset acc {_f(r['subset_accuracy'])}, per-kind macro-F1 {_f(r['macro_f1_kinds'])}"
                     if m.multilabel else "")
            log(f"{name}: trained in {m.train_seconds:.1f} s; test per recording acc {_f(r['accuracy'])}, "
                f"balanced {_f(r['balanced_accuracy'])}, macro-F1 {_f(r['macro_f1'])}{extra}")
    except BaseException:  # e.g. a CNN setting refused by fit: leave no empty run folder behind
        if created and not any(out_dir.iterdir()):
            out_dir.rmdir()
        raise

    metrics = {
        "dataset": {"path": str(data_dir), "splits": {s: _split_summary(w) for s, w in W.items()}},
        "spec": spec.to_dict(), "seed": int(seed), "classes": list(classes), "mode": mode,
        "decision": (f"each fault kind on when its probability > {KIND_THRESHOLD:g}; the on-kinds decode to "
                     "the class name (none: healthy)") if mode == MULTILABEL
        else "most probable class (binary: p_outer > 0.5)",
        "aggregation": "per recording = mean of window probabilities",
        "feature_extraction_seconds": feat_seconds,
        "cnn_settings": {k: v for k, v in cnn_kw.items() if k != "progress"} if "cnn" in names else None,
        "bins": edges, "models": results,
    }
    if mode == MULTILABEL:
        from .classes import fault_kinds

        metrics["fault_kinds"] = list(fault_kinds(classes))
    metrics = jsonable(metrics)
    from faultgen.io.parquet import write_json_atomic

    write_json_atomic(out_dir / "metrics.json", metrics)
    write_report(out_dir, metrics, tables, cnn_history)
    log(f"wrote {out_dir / 'metrics.json'} and {out_dir / 'report.md'}")
    return metrics


def _f(v):
    return "n/a" if v is None else f"{v:.3f}"


def _write_predictions(rec: pd.DataFrame, path: Path, classes):
    cols = [c for c in ("recording_id", "label", *prob_columns(classes), "prediction", "n_windows", "fault",
                        "rpm", "snr_db", "defect_width") if c in rec]
    rec[cols].to_csv(path, index=False)


def _model_spec_and_kind(model_path):
    """(WindowSpec, config, pickled?) of a model folder from its config.json alone: no model file is
    opened, so inputs can be checked before any is (and before a legacy pickle is refused)."""
    from .artifacts import needs_pickle, read_config, sklearn_model_file
    from .windows import WindowSpec

    d, cfg = read_config(model_path)
    try:
        spec = WindowSpec.from_dict(cfg["spec"])
    except (KeyError, TypeError, ValueError, FaultgenError) as e:
        raise FaultgenError(f"{d} is not a faultgen model config ({type(e).__name__}: {e})") from None
    if cfg["kind"] == "sklearn":
        sklearn_model_file(d)  # a missing model file is named before the input is read
    return spec, cfg, needs_pickle(d, cfg)


def _load_trusted(model_path, pickled: bool, trust_pickle: bool = False):
    if pickled and trust_pickle:
        from .cli import TRUST

        print(f"faultgen: note: loading a pickled model from {model_path} (--trust-pickle). {TRUST}",
              file=sys.stderr)
    return load_model(model_path, trust_pickle=trust_pickle)


def check_input_rate(batch, spec, allow_resample: bool = False, what: str = "input"):
    """Refuse rows the model would have to upsample: their Nyquist ``fs/2`` is below the model's
    band (0 .. ``spec.fs/2``), so part of what the model looks at is empty and a 100 Hz recording
    would be resampled 200x.  ``allow_resample=True`` accepts them (results are then unreliable)."""
    if allow_resample:
        return
    fs = batch.meta["fs"]
    for rid, f in zip(batch.meta["recording_id"], fs):
        if f == f and float(f) < spec.fs * (1 - 1e-9):
            raise FaultgenError(
                f"{what}: recording {rid!r} has fs = {float(f):g} Hz (Nyquist {float(f) / 2:g} Hz), below the "
                f"model's band 0-{spec.fs / 2:g} Hz (it would be resampled {spec.fs / float(f):.3g}x); "
                "pass --allow-resample to predict anyway")


def evaluate(model_path, data_dir, split: str = "test", channel: str | None = None,
             trust_pickle: bool = False) -> dict:
    """Metrics of the saved model ``model_path`` on ``split`` of ``data_dir``: per window, per
    recording (confusion matrix, per-class recall, balanced accuracy, macro-F1), breakdowns and
    inference speed, for the model's classes.  ``channel`` reads another column than the one the
    model was trained on (e.g. ``accel`` of real data for a model trained on simulated ``ay``).
    Only for trusted model folders (:data:`models.artifacts.TRUST_NOTE`): the data is checked
    before the model is loaded."""
    if split not in SPLITS:
        raise ParameterError("split", split, f"must be one of {SPLITS}")
    from .regression import evaluate_regressor, is_regressor

    if is_regressor(model_path):  # faultgen train --target: MAE, RMSE, R2, PHM 2012 score
        return evaluate_regressor(model_path, data_dir, split, channel)
    spec, cfg, pickled = _model_spec_and_kind(model_path)
    b = read_split(data_dir, split, channel or spec.channel)
    w = make_windows(b, spec, require_labels=True, classes=cfg.get("classes"))  # every input check first
    m = _load_trusted(model_path, pickled, trust_pickle)
    p, dt = _timed_predict(m, w)
    res, _, _ = evaluate_probabilities(w, p, kinds=m.kinds)
    out = {"model": m.name, "model_path": str(model_path), "data": str(data_dir), "split": split,
           "spec": m.spec.to_dict(), "classes": list(m.classes), "mode": m.mode,
           **({"fault_kinds": list(m.kinds)} if m.multilabel else {}), "counts": _split_summary(w), **res,
           "timing": {"inference_seconds": dt, "inference_windows_per_s": len(w) / dt if dt > 0 else None}}
    return jsonable(out)


def read_input(path, channel: str | None = None):
    """The rows to predict: a Parquet file of faultgen rows, or a real-data folder (``index.csv``:
    the CWRU/MFPT form or the generic one, :func:`faultgen.realdata.folder.import_realdata`), whose
    signal is ``accel`` (m/s^2)."""
    from .data import read_files

    if not Path(path).is_dir():
        return read_files(path, channel=channel)
    from faultgen.realdata.folder import import_realdata

    from .sim2real.rates import rows_to_batch

    if channel not in (None, "accel"):
        raise ParameterError("channel", channel, f"must be accel for the real-data folder {path} "
                             "(pass --channel accel to feed it to a model trained on another channel)")
    return rows_to_batch(import_realdata(path))


def predict(model_path, parquet_file, channel: str | None = None, allow_resample: bool = False,
            refine_speed: float | bool | None = None, trust_pickle: bool = False, bearing=None) -> pd.DataFrame:
    """``DataFrame(recording_id, p_<class>…, prediction)`` for every row of ``parquet_file``.

    ``p_<class>`` = mean of the window probabilities of the recording, one column per class of
    the model; ``prediction`` = the most probable class.  Multi-label models: one ``p_<kind>`` per
    fault kind and ``prediction`` = the decoded class (each kind on when its probability > 0.5,
    e.g. ``inner+outer``; none on: ``healthy``).  Rows at a higher sampling rate are
    resampled to the model's; rows below it are refused unless ``allow_resample``
    (:func:`check_input_rate`).  ``channel`` overrides the model's channel (e.g. ``accel``).
    ``refine_speed``: read each recording's shaft speed from its signal within ``rpm`` x (1 ±
    refine_speed) first (:func:`models.data.refine_speed`); None (default): only the rows whose
    ``rpm_source`` is 'nominal', within :data:`models.data.NOMINAL_MAX_ERROR`; False: none
    (:func:`models.data.resolve_refine_speed`).  When a speed was read, adds ``rpm_given``, ``rpm``
    and ``speed_refined`` columns.
    ``bearing`` (a catalog name or a :class:`~faultgen.physics.bearing.Bearing`, e.g. from
    ``--geometry``): the bearing of every row, replacing the rows' own geometry and kinematic
    frequencies (:func:`models.data.with_bearing`).
    The input is read and checked before the model is loaded (:data:`models.artifacts.TRUST_NOTE`).
    """
    from .data import apply_refine_speed, resolve_refine_speed, with_bearing
    from .metrics import per_recording

    refine_speed = resolve_refine_speed(refine_speed)
    spec, cfg, pickled = _model_spec_and_kind(model_path)
    b = read_input(parquet_file, channel=channel or spec.channel)
    check_input_rate(b, spec, allow_resample, what=str(parquet_file))
    if bearing is not None:
        b = with_bearing(b, bearing)
    b = apply_refine_speed(b, refine_speed)
    w = make_windows(b, spec, require_labels=False, classes=cfg.get("classes"))  # every input check first
    m = _load_trusted(model_path, pickled, trust_pickle)
    p = m.predict_proba(w)
    rec = per_recording(w.recording_id, w.label, p, classes=m.classes, kinds=m.kinds)
    out = rec[["recording_id", *prob_columns(m.outputs), "prediction"]].copy()
    out["recording_id"] = out["recording_id"].astype(str)
    if "speed_refined" in b.meta:
        speeds = b.meta.assign(recording_id=b.meta["recording_id"].astype(str)).set_index("recording_id")
        for c in ("rpm_given", "rpm", "speed_refined"):
            out[c] = out["recording_id"].map(speeds[c]).to_numpy()
    return out
