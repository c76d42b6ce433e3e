"""Evaluate the saved models of a training run (and the untrained expert baseline) on real rows.

:func:`evaluate_real` imports the real recordings (:func:`faultgen.realdata.folder.import_realdata`),
brings them to a common band per source and to each model's rate (:mod:`models.sim2real.rates`),
scores every model per window and per recording (``p_defect`` = 1 - p_healthy, mean window
probability, threshold 0.5; models with more classes than healthy/outer included) in the
groups of :func:`faultgen.realdata.folder.group_members`, and writes ``real_metrics.json``,
``real_report.md`` (:mod:`models.sim2real.report`) and PNG plots (:mod:`models.sim2real.plots`).

Expert baseline (no training)
-----------------------------
``expert``: :class:`models.diagnoser.ClassicalDiagnoser` on healthy plus the fault families of the
run's models (:func:`expert_classes`: healthy vs outer for a binary run, healthy / outer / inner / ball
for a 4-class one) with the fixed :data:`faultgen.analysis.kurtogram.PHYSICS_THRESHOLD` for every
family (kurtogram band, squared envelope spectrum, family score over background > 5: the noise
level calibrated for the BPFO score, used unchanged for the BPFI/sideband and 2xBSF/FTF scores) on windows of ``expert_window_s`` = 1 s (the record length the
threshold was calibrated for) at the common rate, hop half a window; per recording the mean window
probability, as for the models.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from faultgen.errors import FaultgenError, ParameterError, check_span
from faultgen.realdata.folder import group_members, import_realdata, recording_role

from ..artifacts import CONFIG_FILE, MODEL_NAMES, DiagnoserModel, load_model
from ..classes import HEALTHY
from ..data import FREQ_COLUMNS, nominal_mask, refined_speed, resolve_refine_speed
from ..metrics import THRESHOLD, classification_metrics, jsonable
from ..progress import bar, logger
from ..windows import WindowSpec, make_windows
from .plots import PLOTS, plot_confusion_matrices, plot_envelope_spectra, plot_per_recording, plot_score_distributions
from .rates import audit_rates, harmonize_rates, rows_to_batch
from .scoring import balanced_accuracy, confusion, macro_f1, recording_class, score_groups
from .report import REPORT_FILE, write_real_report

METRICS_FILE = "real_metrics.json"
EXPERT = "expert"
#: ``--score-part`` id of every record (``'*=0.5,1'``: each one's second half).
ALL_RECORDS = "*"
#: Window of the expert baseline [s] (PHYSICS_THRESHOLD is calibrated on 1–10 s records).
EXPERT_WINDOW_S = 1.0


# -- evaluation -----------------------------------------------------------------------------------------
def saved_models(run_dir: Path, names) -> list[str]:
    """Names of the saved models of a run (``names=None``: every folder with a config.json)."""
    if names is None:
        found = [n for n in MODEL_NAMES if (run_dir / n / CONFIG_FILE).is_file()]
        extra = sorted(p.name for p in run_dir.iterdir() if p.is_dir() and (p / CONFIG_FILE).is_file()
                       and p.name not in MODEL_NAMES) if run_dir.is_dir() else []
        return found + extra
    names = [names] if isinstance(names, str) else list(names)
    missing = [n for n in names if not (run_dir / n / CONFIG_FILE).is_file()]
    if missing:
        raise FaultgenError(f"no saved model {missing} under {run_dir} (expected {run_dir}/<model>/config.json)")
    return names


def expert_classes(model_classes) -> list[str]:
    """Classes of the expert for a run whose models have ``model_classes`` (lists): healthy plus
    every fault family the diagnoser knows (:data:`models.diagnoser.FAMILIES`) that a model has;
    healthy vs outer when none has any."""
    from ..diagnoser import FAMILIES

    have = {c for cl in model_classes for c in cl}
    fams = [f for f in FAMILIES if f in have]
    return [HEALTHY, *(fams or ["outer"])]


def expert_model(fs: float, window_s: float = EXPERT_WINDOW_S, shortest: int | None = None,
                 classes=(HEALTHY, "outer")) -> DiagnoserModel:
    """The untrained expert baseline: the classical diagnoser on ``classes`` with the fixed
    ``PHYSICS_THRESHOLD`` for every family, on windows of ``window_s`` (shortened to the shortest
    record, ``shortest`` samples at ``fs``) at ``fs``."""
    from faultgen.analysis.kurtogram import PHYSICS_THRESHOLD

    window = max(128, int(round(window_s * fs)))
    if shortest is not None:
        window = max(128, min(window, int(shortest)))
    spec = WindowSpec("accel", float(fs), window, max(1, window // 2))
    fams = [c for c in classes if c != HEALTHY]
    return DiagnoserModel(EXPERT, spec, classes=list(classes)).fixed({f: PHYSICS_THRESHOLD for f in fams})


def _group_metrics(w_ids, w_y, w_p, rec: pd.DataFrame, members: dict) -> dict | None:
    ids = set(members["outer"]) | set(members["healthy"])
    if not ids:
        return None
    wm = np.isin(w_ids, list(ids))
    rm = rec["recording_id"].isin(ids).to_numpy()
    return {"outer": list(members["outer"]), "healthy": list(members["healthy"]),
            "window": classification_metrics(w_y[wm], w_p[wm]),
            "recording": classification_metrics(rec["label"].to_numpy()[rm], rec["p_defect"].to_numpy()[rm])}


def _evaluate_one(name, model, rows, groups, cache) -> tuple[dict, dict]:
    spec = model.spec
    if spec not in cache:
        w = make_windows(rows_to_batch(rows), spec, require_labels=False)
        cache[spec] = (w, audit_rates(rows, w, spec))
    w, audit = cache[spec]
    P = np.asarray(model.predict_proba(w), dtype=float)
    if P.shape != (len(w), len(model.classes)):
        raise FaultgenError(f"model {name!r} returned {P.shape} probabilities for {len(w)} windows")
    if HEALTHY not in model.classes:
        raise FaultgenError(f"model {name!r} has no {HEALTHY!r} class {list(model.classes)}: no defect score")
    p = 1.0 - P[:, list(model.classes).index(HEALTHY)]  # p_defect: any fault
    df = pd.DataFrame({"recording_id": w.recording_id.astype(str), "p": p})
    g = df.groupby("recording_id", sort=False)["p"]
    rec = pd.DataFrame({"p_defect": g.mean(), "n_windows": g.size(),
                        "frac_windows_outer": g.apply(lambda s: float(np.mean(s > THRESHOLD)))}).reset_index()
    labels = {r["recording_id"]: int(r["label"]) for r in rows}
    rec["label"] = rec["recording_id"].map(labels).astype(int)
    res = {"kind": model.kind if name != EXPERT else "physics (untrained)",
           "spec": spec.to_dict(), "evaluated_channel": "accel",
           "trained_channel": spec.channel if name != EXPERT else None,
           "classes": list(model.classes),
           "threshold": (getattr(getattr(model, "est", None), "thresholds_", None) or {}).get("outer"),
           "groups": {}, "rate_audit": audit}
    for gname, members in groups.items():
        if gname == "other":
            continue
        gm = _group_metrics(w.recording_id.astype(str), w.label, p, rec, members)
        if gm is not None:
            res["groups"][gname] = gm
    others = set(groups["other"]["members"])
    res["other"] = {r.recording_id: {"p_defect": float(r.p_defect), "frac_windows_outer": float(r.frac_windows_outer),
                                     "n_windows": int(r.n_windows)}
                    for r in rec.itertuples() if r.recording_id in others}
    # detection (p_defect > THRESHOLD) in words: the fault class of a binary model, "fault" otherwise;
    # the kind of fault is "predicted_class", the class of the largest mean window probability
    faults = [c for c in model.classes if c != HEALTHY]
    detected = faults[0] if len(faults) == 1 else "fault"
    mean_p = _mean_probabilities(w, P)
    res["per_recording"] = {r.recording_id: {"p_defect": float(r.p_defect), "n_windows": int(r.n_windows),
                                             "frac_windows_outer": float(r.frac_windows_outer),
                                             "prediction": detected if r.p_defect > THRESHOLD else HEALTHY,
                                             "predicted_class": model.classes[int(np.argmax(mean_p[r.recording_id]))]}
                            for r in rec.itertuples()}
    res["multiclass"], res["not_scored"] = _class_scores(model.classes, w, P, rows, mean_p)
    windows_out = {"recording_id": w.recording_id.astype(str), "label": w.label, "p": p}
    return res, windows_out


def _mean_probabilities(w, P) -> dict:
    """Recording id -> its mean window probabilities (the per-recording decision of every score)."""
    rid_w = w.recording_id.astype(str)
    return {rid: P[rid_w == rid].mean(axis=0) for rid in dict.fromkeys(rid_w.tolist())}


def _class_scores(classes, w, P, rows, mean_p) -> tuple[dict, list[str]]:
    """Scores in the model's own classes (:mod:`models.sim2real.scoring`): a recording is scored iff
    its ``fault`` is one of ``classes``; per recording the class of the largest mean window
    probability; per-group balanced accuracy / macro-F1 with stratified bootstrap intervals over
    recordings; per window the same metrics (no interval: windows of one recording are not
    independent); the confusion matrix of the overall set."""
    classes = list(classes)
    meta = {r["recording_id"]: r for r in rows}
    rid_w = w.recording_id.astype(str)
    order = list(dict.fromkeys(rid_w.tolist()))
    scored = [rid for rid in order if recording_class(meta[rid].get("fault"), classes) >= 0]
    not_scored = [r["recording_id"] for r in rows if recording_class(r.get("fault"), classes) < 0]
    probs, y, yhat = {}, [], []
    for rid in scored:
        pm = mean_p[rid]
        probs[rid] = pm
        y.append(recording_class(meta[rid].get("fault"), classes))
        yhat.append(int(np.argmax(pm)))
    recs = [{"recording_id": rid, **{k: meta[rid].get(k) for k in
             ("fault", "fault_size_in", "fault_position", "load_hp", "dataset", "channel",
              "fault_elsewhere", "index_groups")}} for rid in scored]
    groups = score_groups(recs, y, yhat, classes) if scored else {}
    wm = np.isin(rid_w, scored)
    wy = np.array([recording_class(meta[r].get("fault"), classes) for r in rid_w[wm]], dtype=int)
    wp = np.argmax(P[wm], axis=1) if wm.any() else np.zeros(0, dtype=int)
    return {"classes": classes, "decision": "argmax of the mean window probabilities",
            "groups": groups,
            "confusion_matrix": confusion(y, yhat, len(classes)),
            "window": {"n": int(wm.sum()), "balanced_accuracy": balanced_accuracy(wy, wp) if wm.any() else None,
                       "macro_f1": macro_f1(wy, wp) if wm.any() else None,
                       "confusion_matrix": confusion(wy, wp, len(classes))},
            "per_recording": {rid: {"true": classes[t], "predicted": classes[ph],
                                    **{f"p_{c}": float(probs[rid][k]) for k, c in enumerate(classes)}}
                              for rid, t, ph in zip(scored, y, yhat)}}, not_scored


def _record_scores(rows) -> dict:
    """Whole-record envelope score (expert statistic on the full harmonised record) and kurtosis."""
    from faultgen.analysis.features import time_features
    from faultgen.analysis.kurtogram import envelope_bpfo_score

    out = {}
    for r in rows:
        x = np.asarray(r["accel"], dtype=np.float64)
        try:
            s = float(envelope_bpfo_score(x, float(r["fs"]), float(r["bpfo_hz"])))
        except Exception as e:  # noqa: BLE001 - a diagnostic column, never fatal
            print(f"[faultgen sim2real] envelope score of {r['recording_id']}: {e}", file=sys.stderr)
            s = None
        tf = time_features(x)
        out[r["recording_id"]] = {"envelope_score": s, "kurtosis": float(np.ravel(tf["kurtosis"])[0]),
                                  "rms_g": float(np.sqrt(np.mean(x * x))) / 9.80665}
    return out


def evaluate_real(run_dir, realdata_dir, out_dir=None, models=None, dataset_dir=None,
                  common_fs="min", expert: bool = True, expert_window_s: float = EXPERT_WINDOW_S,
                  rows: list[dict] | None = None, progress: bool = False,
                  fault_elsewhere: bool = True, refine_speed: float | bool | None = None,
                  score_part: dict | None = None) -> dict:
    """Evaluate the saved models of ``run_dir`` (and the untrained expert baseline) on real data.

    ``run_dir``: a training run (``run_dir/<model>/config.json``); ``models``: names to use
    (default: every saved one of cnn, logreg, forest, gboost, envelope, …).  ``realdata_dir``: see
    :func:`import_realdata` (or pass ``rows`` already imported).  The real ``accel`` channel is fed
    to each model whatever channel it was trained on; rates: see the module doc (``common_fs``:
    ``'min'`` per source, a rate, or None).  ``dataset_dir``: optional training dataset whose test
    split gives a synthetic healthy and outer recording for the envelope-spectrum plot.
    ``fault_elsewhere``: also score the other sensor of every CWRU record (fan end of the drive-end
    and healthy records, drive end of the fan-end ones) as healthy
    (:func:`faultgen.realdata.folder.fault_elsewhere_rows`).  ``refine_speed``: read every record's
    shaft speed from its own signal within ``rpm`` x (1 ± refine_speed) first
    (:func:`models.data.refine_speed`, :mod:`faultgen.analysis.speed`; no labels used); None (the
    default): only the records whose ``rpm_source`` is 'nominal', within
    :data:`models.data.NOMINAL_MAX_ERROR`; False: the given speeds.  ``score_part``: ``{recording_id: (start, stop)}``, fractions: score only that
    part of the record (the rest trained a model: a calibration's recorded background span).

    Writes ``out_dir`` (default ``run_dir/real_eval``) ``/real_metrics.json``, ``/real_report.md``
    and PNGs; returns the metrics dict: ``recordings`` (per-recording metadata, group, whole-record
    envelope score), ``groups`` (members), ``models`` -> name -> ``groups`` -> group ->
    ``window``/``recording`` metrics, ``per_recording`` p_defect, ``other`` (rows of neither healthy nor outer) and
    ``rate_audit``.  Only for trusted run folders (joblib = pickle).
    """
    log = logger("faultgen sim2real", progress)
    run_dir = Path(run_dir)
    speed_mode = resolve_refine_speed(refine_speed)
    if not run_dir.is_dir():
        raise FaultgenError(f"run folder {run_dir} does not exist (train first: faultgen train --out {run_dir})")
    names = saved_models(run_dir, models)
    if not names and not expert:
        raise FaultgenError(f"no saved models under {run_dir}")
    out_dir = Path(out_dir) if out_dir is not None else run_dir / "real_eval"
    if rows is None:
        rows = import_realdata(realdata_dir, fault_elsewhere=fault_elsewhere)
    if score_part:
        rows = scored_parts(rows, score_part)
    log(f"{len(rows)} real recordings; models: {', '.join(names) or 'none'}")
    hrows = harmonize_rates(rows, common_fs)
    refine_speed = None
    if speed_mode is not None and (not speed_mode[1] or nominal_mask(r.get("rpm_source") for r in hrows).any()):
        refine_speed = speed_mode[0]
        hrows = _refine_rows(hrows, *speed_mode)
        log(f"shaft speed read from {sum(r['speed_refined'] for r in hrows)} of {len(hrows)} records "
            f"(within +-{refine_speed:.0%} of the given rpm{', nominal ones only' if speed_mode[1] else ''})")
    groups = group_members(hrows)
    recscore = _record_scores(hrows)

    results, win_tables, cache = {}, {}, {}
    # one bar over every model, the untrained expert last (its classes are the models')
    for name in bar([*names, *([EXPERT] if expert else [])], "faultgen sim2real-eval", "model", progress):
        if name == EXPERT:
            fs_e = min(float(r["fs"]) for r in hrows if r.get("dataset") == "cwru") \
                if any(r.get("dataset") == "cwru" for r in hrows) else min(float(r["fs"]) for r in hrows)
            shortest = min(int(np.ceil(np.asarray(r["accel"]).size * fs_e / float(r["fs"]))) - 1 for r in hrows)
            m = expert_model(fs_e, expert_window_s, shortest,
                             classes=expert_classes([load_model(run_dir / n).classes for n in names]))
            log(f"{EXPERT}: {m.spec.window} samples at {m.spec.fs:g} Hz, thresholds {m.est.thresholds_}")
        else:
            m = load_model(run_dir / name)
            log(f"{name}: {m.spec.window} samples at {m.spec.fs:g} Hz (trained on {m.spec.channel!r})")
        results[name], win_tables[name] = _evaluate_one(name, m, hrows, groups, cache)

    recordings = []
    for r in hrows:
        rid = r["recording_id"]
        recordings.append({
            "recording_id": rid, "dataset": r.get("dataset"), "path": r.get("path"),
            "file_number": r.get("file_number"), "label": int(r["label"]), "fault": r.get("fault"),
            "fault_size_in": r.get("fault_size_in"), "fault_elsewhere": r.get("fault_elsewhere", ""),
            "fault_position": r.get("fault_position"), "load_hp": r.get("load_hp"), "rpm": r.get("rpm"),
            "bpfo_hz": r.get("bpfo_hz"), "fs_file": r["fs_file"], "fs_common": float(r["fs"]),
            "duration_s": float(np.asarray(r["accel"]).size / float(r["fs"])),
            "channel": r.get("channel"), "role": recording_role(rid, groups), **recscore[rid],
            **({k: r[k] for k in ("rpm_given", "speed_prominence", "speed_refined")} if refine_speed is not None
               else {}),
            **({"index_groups": r["index_groups"]} if r.get("index_groups") else {})})
    metrics = {
        "run_dir": str(run_dir), "realdata_dir": None if realdata_dir is None else str(realdata_dir),
        "dataset_dir": None if dataset_dir is None else str(dataset_dir),
        "threshold": THRESHOLD,
        "aggregation": "per recording = mean of window probabilities",
        "preprocessing": {
            "common_fs": common_fs,
            "fs_common_by_source": {src: sorted({float(r["fs"]) for r in hrows if r.get("dataset") == src})
                                    for src in sorted({r.get("dataset") for r in hrows})},
            "note": "rows of one source are resampled to one common rate first (common analog band), "
                    "then by models.windows to each model's rate; rate_audit lists both steps",
            "refine_speed": refine_speed,
            "refine_speed_rows": None if refine_speed is None else "nominal" if speed_mode[1] else "all",
            "score_part": {k: list(v) for k, v in (score_part or {}).items()},
        },
        "expert": {"method": "ClassicalDiagnoser(thresholds={family: PHYSICS_THRESHOLD for every family})",
                   "window_s": expert_window_s} if expert else None,
        "groups": {k: v for k, v in groups.items()},
        "recordings": recordings,
        "models": results,
    }
    metrics = jsonable(metrics)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / METRICS_FILE).write_text(json.dumps(metrics, indent=2))
    plots = {}
    plots["scores"] = plot_score_distributions(metrics, win_tables, out_dir / PLOTS["scores"])
    plots["table"] = plot_per_recording(metrics, out_dir / PLOTS["table"])
    synth = _synthetic_examples(dataset_dir, log) if dataset_dir is not None else []
    plots["spectra"] = plot_envelope_spectra(hrows, groups, synth, out_dir / PLOTS["spectra"])
    plots["confusion"] = plot_confusion_matrices(metrics, out_dir)
    write_real_report(out_dir, metrics, plots)
    log(f"wrote {out_dir / METRICS_FILE} and {out_dir / REPORT_FILE}")
    return metrics


def scored_parts(rows, score_part: dict) -> list[dict]:
    """``rows`` with the record of each ``score_part`` id cut to its ``(start, stop)`` fractions (id
    ``*``: every record not named); an id that no row has, or fractions outside 0 <= start < stop <= 1,
    is an error naming it."""
    ids = {r["recording_id"] for r in rows}
    for rid, span in score_part.items():
        if rid not in ids and rid != ALL_RECORDS:
            raise ParameterError("score_part", rid, f"must name an imported recording (e.g. {sorted(ids)[0]})")
        check_span(f"score_part.{rid}", span)
    out = []
    for r in rows:
        span = score_part.get(r["recording_id"], score_part.get(ALL_RECORDS))
        if span is not None:
            lo, hi = span
            x = np.asarray(r["accel"])
            r = {**r, "accel": x[int(lo * x.size):int(hi * x.size)], "scored_part": [lo, hi]}
        out.append(r)
    return out


def parse_score_part(items) -> dict:
    """``["cwru-97-DE=0.5,1", ...]`` -> ``{"cwru-97-DE": (0.5, 1.0)}`` (one line naming a bad item)."""
    out = {}
    for item in items or ():
        rid, sep, frac = str(item).partition("=")
        try:
            lo, hi = (float(v) for v in frac.split(","))
        except ValueError:
            raise ParameterError("score_part", item, "must be RECORDING_ID=START,STOP (fractions)") from None
        if not sep or not rid:
            raise ParameterError("score_part", item, "must be RECORDING_ID=START,STOP (fractions)")
        out[rid] = (lo, hi)
    return out


def _refine_rows(rows, max_error: float, only_nominal: bool = False) -> list[dict]:
    """Copies of ``rows`` with the speed fields of :func:`models.data.refined_speed` (``only_nominal``:
    only the rows whose ``rpm_source`` is 'nominal'; the others keep their rpm, ``speed_refined`` False)."""
    out = []
    todo = nominal_mask(r.get("rpm_source") for r in rows) if only_nominal else [True] * len(rows)
    for r, t in zip(rows, todo):
        freqs = {c: r.get(c) for c in FREQ_COLUMNS if r.get(c) is not None}
        fields = refined_speed(np.asarray(r["accel"], dtype=np.float64), r.get("fs"), r.get("rpm"), freqs,
                               max_error) if t else \
            {"rpm": r.get("rpm"), "rpm_given": r.get("rpm"), "speed_prominence": float("nan"), "speed_refined": False}
        out.append({**r, **fields})
    return out


# -- synthetic examples ---------------------------------------------------------------------------------
def _synthetic_examples(dataset_dir, log) -> list[dict]:
    """One healthy and one outer row of the dataset's test split (channel accel if present, else ay)."""
    from ..data import file_columns, read_split, split_files

    try:
        cols = file_columns(split_files(dataset_dir, "test")[0])
        ch = "accel" if "accel" in cols else "ay" if "ay" in cols else None
        if ch is None:
            log(f"{dataset_dir}: no accel/ay channel; no synthetic spectra")
            return []
        b = read_split(dataset_dir, "test", ch)
    except FaultgenError as e:
        log(f"synthetic examples skipped: {e}")
        return []
    out = []
    for label, title in ((1, "outer"), (0, "healthy")):
        idx = np.flatnonzero(b.meta["label"].to_numpy() == label)
        if len(idx):
            row = b.meta.iloc[idx[0]].to_dict()
            out.append({"title": f"synthetic {title} ({row['recording_id']}, {ch})", "x": b.signals[idx[0]],
                        "fs": float(row["fs"]), "bpfo_hz": float(row["bpfo_hz"]), "label": label})
    return out



