"""Sim-to-real evaluation: classifiers trained on simulated rows, applied to real recordings.

* :func:`import_realdata` — every recording of a real-data folder (CWRU ``.mat`` files listed in
  its ``index.csv`` on the faulty bearing's accelerometer, MFPT files) as faultgen rows.
* :func:`evaluate_real` — every saved model of a training run (``cnn``, ``logreg``, ``forest``,
  ``gboost``, ``envelope``: whichever exist) plus the untrained classical expert baseline on those
  rows; writes ``real_metrics.json``, ``real_report.md`` and PNG plots.

Sampling rates
--------------
The CWRU healthy record 97 is sampled at 48 kHz and the fault records at 12 kHz.  Two things keep
the rate from leaking into the classes:

1. **Common band** — before any model sees them, the rows of one source are resampled to that
   source's lowest rate (``common_fs="min"``: 12 kHz for CWRU), so every CWRU record carries the
   same analog band (0–6 kHz).  Resampling 97 straight to a 20 kHz model would keep its 6–10 kHz
   content, a band the 12 kHz fault records do not have at all.
2. **Model rate** — :func:`models.windows.make_windows` then resamples every row to the model's
   rate (polyphase, :func:`models.windows.resample`).  A rate audit recomputes, per recording,
   the number of windows that rate path must produce and raises if any model received a count that
   does not match (i.e. a row that was not resampled, or resampled from a wrong rate).

Groups (healthy = CWRU recordings labelled 0, i.e. 97)
-------------------------------------------------------
* ``diagnosable``: CWRU 130–133 and 234–237 (outer race, 0.007 / 0.021 in) vs healthy;
* ``197-200``: CWRU 197–200 (0.014 in, which Smith & Randall 2015 found not diagnosable) vs healthy;
* ``all_cwru_outer``: every CWRU outer-race recording vs healthy;
* ``other``: recordings labelled -1 (e.g. the MFPT inner-race file): no score, only the defect
  probability the models give them.

Metrics per window and per recording (mean window probability), threshold 0.5:
:func:`models.metrics.classification_metrics` (balanced accuracy, ROC AUC where both classes
exist, confusion matrix [[TN, FP], [FN, TP]]).

Expert baseline (no training)
-----------------------------
``expert``: :class:`faultgen.analysis.kurtogram.EnvelopeBaseline` with the fixed
:data:`faultgen.analysis.kurtogram.PHYSICS_THRESHOLD` (kurtogram band, squared envelope spectrum, BPFO
harmonics over background > 5) on windows of ``expert_window_s`` = 1 s (the record length the
threshold was calibrated for) at the common rate, hop half a window; per recording the mean window
probability, as for the models.  The trained ``envelope`` model is the same detector with its
threshold fitted on the simulated training split, on the model's short windows.

Security: scikit-learn model folders hold joblib (pickle) files; only evaluate runs you trust.
"""
from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from faultgen.errors import FaultgenError

from .artifacts import CONFIG_FILE, MODEL_NAMES, EnvelopeModel, load_model
from .data import META_COLUMNS, RowBatch
from .metrics import THRESHOLD, classification_metrics
from .windows import WindowSpec, make_windows, rate_ratio, resample
from .train import _jsonable  # one JSON converter for metrics files

INDEX_FILE = "index.csv"
METRICS_FILE = "real_metrics.json"
REPORT_FILE = "real_report.md"
PLOTS = {
    "scores": "real_score_distributions.png",
    "spectra": "real_envelope_spectra.png",
    "table": "real_per_recording.png",
}

#: CWRU outer-race recordings found diagnosable by classical methods (Smith & Randall 2015).
DIAGNOSABLE = (130, 131, 132, 133, 234, 235, 236, 237)
#: CWRU 0.014 in outer-race recordings found *not* diagnosable (kurtosis ~3, rms ~0.1 g).
NOT_DIAGNOSABLE = (197, 198, 199, 200)
GROUPS = ("diagnosable", "197-200", "all_cwru_outer")
GROUP_TITLES = {
    "diagnosable": "CWRU 130–133, 234–237 (outer) vs healthy",
    "197-200": "CWRU 197–200 (outer, 0.014 in) vs healthy",
    "all_cwru_outer": "all CWRU outer vs healthy",
    "all_labelled": "every labelled real recording (all sources)",
}
EXPERT = "expert"
#: Window of the expert baseline [s] (PHYSICS_THRESHOLD is calibrated on 1–10 s records).
EXPERT_WINDOW_S = 1.0
IN = 0.0254


# -- import -------------------------------------------------------------------------------------------
def _cwru_channel(faulty_bearing: str) -> str:
    """The faulty bearing's accelerometer: FE for fan-end faults, DE otherwise (healthy included)."""
    return "FE" if str(faulty_bearing).strip().lower() in ("fan_end", "fe") else "DE"


def _float(v):
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _finish_row(row: dict, dataset: str, path: Path, root: Path) -> dict:
    row["dataset"] = dataset
    row["path"] = str(path.relative_to(root)) if path.is_relative_to(root) else str(path)
    row.setdefault("file_number", None)
    fs_m = row.get("fault_size")
    row["fault_size"] = float(fs_m) if _float(fs_m) is not None else float("nan")
    row["fault_size_in"] = row["fault_size"] / IN if math.isfinite(row["fault_size"]) else float("nan")
    return row


def _import_cwru_file(path: Path, faulty_bearing: str = "", fs_hint=None) -> dict:
    from faultgen.realdata.importers import cwru_file_info, import_cwru

    info = cwru_file_info(path)
    table = info["table"]
    if not faulty_bearing and table is not None:
        faulty_bearing = table["faulty_bearing"]
    ch = _cwru_channel(faulty_bearing)
    if ch not in info["channels"]:
        ch = "DE" if "DE" in info["channels"] else info["channels"][0]
    fs = None if table is not None else fs_hint
    return import_cwru(path, channel=ch, fs=fs)


def _from_index(root: Path, index: Path) -> list[dict]:
    from faultgen.realdata.importers import import_mfpt

    with open(index, newline="") as f:
        entries = list(csv.DictReader(f))
    rows = []
    for e in entries:
        ds = (e.get("dataset") or "").strip().upper()
        rel = (e.get("path") or "").strip()
        if not rel:
            raise FaultgenError(f"{index}: a row has no 'path'")
        path = root / rel
        fs_index = _float(e.get("fs_hz"))
        if ds == "CWRU":
            row = _import_cwru_file(path, e.get("faulty_bearing") or "", fs_index)
        elif ds == "MFPT":
            row = import_mfpt(path)
        else:
            raise FaultgenError(f"{index}: dataset {ds!r} of {rel} is not CWRU or MFPT")
        if fs_index is not None and abs(row["fs"] - fs_index) > 1e-6 * fs_index:
            raise FaultgenError(f"{path}: imported at {row['fs']:g} Hz but {index.name} says "
                                f"{fs_index:g} Hz; refusing to mix sampling rates unknowingly")
        rows.append(_finish_row(row, ds.lower(), path, root))
    return rows


def _from_scan(root: Path) -> list[dict]:
    from faultgen.realdata.importers import import_mfpt

    rows = []
    for path in sorted(root.rglob("*.mat")):
        try:
            row, ds = _import_cwru_file(path), "cwru"
        except FaultgenError:
            try:
                row, ds = import_mfpt(path), "mfpt"
            except FaultgenError as e:
                print(f"[faultgen sim2real] skipping {path}: {e}", file=sys.stderr)
                continue
        rows.append(_finish_row(row, ds, path, root))
    return rows


def import_realdata(realdata_dir) -> list[dict]:
    """Every real recording of ``realdata_dir`` as a faultgen row (see :mod:`faultgen.realdata.importers`).

    With ``realdata_dir/index.csv`` (columns ``dataset``, ``path``, ``fs_hz``, ``faulty_bearing``,
    … as in the shared folder) its files are imported: CWRU with :func:`import_cwru` on the faulty
    bearing's accelerometer (``DE``; ``FE`` for fan-end faults; ``DE`` for healthy records), MFPT
    with :func:`import_mfpt`; the imported rate must equal the index's ``fs_hz``.  Without an index
    every ``*.mat`` below the folder is tried as CWRU, then as MFPT (unreadable files are skipped
    with a note on stderr).

    Each row keeps the importer's columns (``accel`` in m/s^2, ``fs``, ``rpm``, ``bpfo_hz``,
    ``label`` 0 healthy / 1 outer / -1 other, ``file_number``, ``fault_size`` [m] …) plus
    ``dataset`` ('cwru' / 'mfpt'), ``path`` (relative to the folder) and ``fault_size_in``.
    """
    root = Path(realdata_dir)
    if not root.is_dir():
        raise FaultgenError(f"real-data folder {root} does not exist")
    index = root / INDEX_FILE
    rows = _from_index(root, index) if index.is_file() else _from_scan(root)
    if not rows:
        raise FaultgenError(f"no real recordings found in {root} (no {INDEX_FILE} and no readable .mat)")
    ids = [r["recording_id"] for r in rows]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise FaultgenError(f"real recordings {dup} occur twice in {root}")
    return rows


# -- groups -------------------------------------------------------------------------------------------
def _cwru_number(row) -> int | None:
    if row.get("dataset", row.get("source")) != "cwru":
        return None
    n = row.get("file_number")
    return None if n is None or (isinstance(n, float) and not math.isfinite(n)) else int(n)


def group_members(rows) -> dict[str, dict[str, list[str]]]:
    """Group -> {"outer": [recording ids], "healthy": [recording ids]} (see module doc); plus
    ``all_labelled`` when non-CWRU rows are labelled 0/1, and ``other`` (label -1, no healthy)."""
    cwru = [r for r in rows if r.get("dataset", r.get("source")) == "cwru"]
    healthy = [r["recording_id"] for r in cwru if int(r["label"]) == 0]
    outer = [r for r in cwru if int(r["label"]) == 1]
    g = {
        "diagnosable": {"outer": [r["recording_id"] for r in outer if _cwru_number(r) in DIAGNOSABLE],
                        "healthy": list(healthy)},
        "197-200": {"outer": [r["recording_id"] for r in outer if _cwru_number(r) in NOT_DIAGNOSABLE],
                    "healthy": list(healthy)},
        "all_cwru_outer": {"outer": [r["recording_id"] for r in outer], "healthy": list(healthy)},
    }
    if any(r.get("dataset", r.get("source")) != "cwru" and int(r["label"]) in (0, 1) for r in rows):
        g["all_labelled"] = {"outer": [r["recording_id"] for r in rows if int(r["label"]) == 1],
                             "healthy": [r["recording_id"] for r in rows if int(r["label"]) == 0]}
    g["other"] = {"outer": [], "healthy": [],
                  "members": [r["recording_id"] for r in rows if int(r["label"]) not in (0, 1)]}
    return g


def _role(rid: str, groups: dict) -> str:
    for name in ("diagnosable", "197-200"):
        if rid in groups[name]["outer"]:
            return name
    if rid in groups["all_cwru_outer"]["outer"]:
        return "cwru_outer_other"
    if rid in groups["all_cwru_outer"]["healthy"]:
        return "healthy"
    if rid in groups["other"]["members"]:
        return "other"
    return "labelled_other_source"


# -- rates ----------------------------------------------------------------------------------------------
def harmonize_rates(rows, common_fs="min") -> list[dict]:
    """Rows resampled to one rate per source (``common_fs='min'``: the source's lowest rate;
    a number: that rate for every row; None: unchanged).  Each returned row (a shallow copy) has
    ``fs`` = the new rate and ``fs_file`` = the file's rate."""
    out = []
    lowest = {}
    for r in rows:
        src = r.get("dataset", r.get("source"))
        lowest[src] = min(lowest.get(src, math.inf), float(r["fs"]))
    for r in rows:
        src = r.get("dataset", r.get("source"))
        fs_file = float(r.get("fs_file", r["fs"]))
        if common_fs is None:
            target = float(r["fs"])
        elif common_fs == "min":
            target = lowest[src]
        else:
            target = float(common_fs)
        new = dict(r)
        new["fs_file"] = fs_file
        if target != float(r["fs"]):
            new["accel"] = resample(r["accel"], float(r["fs"]), target)
            new["fs"] = target
            new["duration"] = new["accel"].size / target
        out.append(new)
    return out


def _batch(rows) -> RowBatch:
    """A :class:`models.data.RowBatch` of the ``accel`` channel of row dicts (as read_files makes)."""
    meta = pd.DataFrame([{c: r.get(c) for c in META_COLUMNS} for r in rows])
    meta["recording_id"] = meta["recording_id"].astype(str)
    meta["label"] = pd.to_numeric(meta["label"], errors="coerce").fillna(-1).astype(int)
    for c in ("fs", "rpm", "bpfo_hz", "ball_diameter", "pitch_diameter", "contact_angle",
              "defect_width", "snr_db", "n_balls", "duration", "seed"):
        meta[c] = pd.to_numeric(meta[c], errors="coerce").astype(float)
    return RowBatch(meta, [np.asarray(r["accel"], dtype=np.float32) for r in rows], "accel")


def _expected_windows(n: int, fs_in: float, spec: WindowSpec) -> int:
    if fs_in != spec.fs:
        up, down = rate_ratio(fs_in, spec.fs)
        n = -(-n * up // down)  # resample_poly output length: ceil(n * up / down)
    return 0 if n < spec.window else 1 + (n - spec.window) // spec.hop


def audit_rates(rows, windows, spec: WindowSpec) -> list[dict]:
    """Check that every recording reached the model at ``spec.fs`` through the expected resampling.

    Recomputes the window count each row must give after resampling from its own ``fs`` to
    ``spec.fs`` and compares it with ``windows.recordings['n_windows']``; raises FaultgenError on the
    first mismatch or when ``windows`` were cut at another rate.  Returns one entry per recording
    (fs_file, fs_common, fs_model, resampling ratio, n_windows)."""
    if windows.spec.fs != spec.fs or windows.spec.window != spec.window:
        raise FaultgenError(f"windows at {windows.spec.fs:g} Hz / {windows.spec.window} samples reached a "
                            f"model expecting {spec.fs:g} Hz / {spec.window}")
    got = dict(zip(windows.recordings["recording_id"], windows.recordings["n_windows"]))
    out = []
    for r in rows:
        rid = r["recording_id"]
        if rid not in got:
            continue
        fs_in = float(r["fs"])
        want = _expected_windows(int(np.asarray(r["accel"]).size), fs_in, spec)
        if int(got[rid]) != want:
            raise FaultgenError(f"rate audit: {rid} gave {got[rid]} windows at {spec.fs:g} Hz, but "
                                f"{want} are expected after resampling from {fs_in:g} Hz: the model "
                                "would see a wrongly resampled (mixed-rate) recording")
        up, down = (1, 1) if fs_in == spec.fs else rate_ratio(fs_in, spec.fs)
        out.append({"recording_id": rid, "fs_file": float(r.get("fs_file", fs_in)), "fs_common": fs_in,
                    "fs_model": float(spec.fs), "resample": f"{up}/{down}", "n_windows": int(got[rid])})
    return out


# -- evaluation -----------------------------------------------------------------------------------------
def _saved_models(run_dir: Path, names) -> list[str]:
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


def expert_model(fs: float, window_s: float = EXPERT_WINDOW_S, shortest: int | None = None) -> EnvelopeModel:
    """The untrained expert baseline: :class:`EnvelopeBaseline` with ``PHYSICS_THRESHOLD`` on windows
    of ``window_s`` (shortened to the shortest record, ``shortest`` samples at ``fs``) at ``fs``."""
    from faultgen.analysis.kurtogram import PHYSICS_THRESHOLD

    window = max(128, int(round(window_s * fs)))
    if shortest is not None:
        window = max(128, min(window, int(shortest)))
    spec = WindowSpec("accel", float(fs), window, max(1, window // 2))
    m = EnvelopeModel(EXPERT, spec)
    m.est.threshold = PHYSICS_THRESHOLD
    m.est.threshold_ = PHYSICS_THRESHOLD
    m.info = {"threshold": PHYSICS_THRESHOLD, "fitted_on": "nothing (fixed physics threshold)"}
    return m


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
        w = make_windows(_batch(rows), spec, require_labels=False)
        cache[spec] = (w, audit_rates(rows, w, spec))
    w, audit = cache[spec]
    p = np.asarray(model.predict_proba(w), dtype=float)
    if p.shape != (len(w),):
        raise FaultgenError(f"model {name!r} returned {p.shape} probabilities for {len(w)} windows")
    df = pd.DataFrame({"recording_id": w.recording_id.astype(str), "p": p})
    g = df.groupby("recording_id", sort=False)["p"]
    rec = pd.DataFrame({"p_defect": g.mean(), "n_windows": g.size(),
                        "frac_windows_outer": g.apply(lambda s: float(np.mean(s > THRESHOLD)))}).reset_index()
    labels = {r["recording_id"]: int(r["label"]) for r in rows}
    rec["label"] = rec["recording_id"].map(labels).astype(int)
    res = {"kind": model.kind if name != EXPERT else "physics (untrained)",
           "spec": spec.to_dict(), "evaluated_channel": "accel",
           "trained_channel": spec.channel if name != EXPERT else None,
           "threshold": getattr(getattr(model, "est", None), "threshold_", None),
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
    res["per_recording"] = {r.recording_id: {"p_defect": float(r.p_defect), "n_windows": int(r.n_windows),
                                             "frac_windows_outer": float(r.frac_windows_outer),
                                             "prediction": "outer" if r.p_defect > THRESHOLD else "healthy"}
                            for r in rec.itertuples()}
    windows_out = {"recording_id": w.recording_id.astype(str), "label": w.label, "p": p}
    return res, windows_out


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
                  rows: list[dict] | None = None, progress: bool = False) -> dict:
    """Evaluate the saved models of ``run_dir`` (and the untrained expert baseline) on real data.

    ``run_dir``: a training run (``run_dir/<model>/config.json``); ``models``: names to use
    (default: every saved one of cnn, logreg, forest, gboost, envelope, …).  ``realdata_dir``: see
    :func:`import_realdata` (or pass ``rows`` already imported).  The real ``accel`` channel is fed
    to each model whatever channel it was trained on; rates: see the module doc (``common_fs``:
    ``'min'`` per source, a rate, or None).  ``dataset_dir``: optional training dataset whose test
    split gives a synthetic healthy and outer recording for the envelope-spectrum plot.

    Writes ``out_dir`` (default ``run_dir/real_eval``) ``/real_metrics.json``, ``/real_report.md``
    and PNGs; returns the metrics dict: ``recordings`` (per-recording metadata, group, whole-record
    envelope score), ``groups`` (members), ``models`` -> name -> ``groups`` -> group ->
    ``window``/``recording`` metrics, ``per_recording`` p_defect, ``other`` (label -1 rows) and
    ``rate_audit``.  Only for trusted run folders (joblib = pickle).
    """
    log = (lambda msg: print(f"[faultgen sim2real] {msg}", file=sys.stderr, flush=True)) if progress else (lambda m: None)
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FaultgenError(f"run folder {run_dir} does not exist (train first: faultgen train --out {run_dir})")
    names = _saved_models(run_dir, models)
    if not names and not expert:
        raise FaultgenError(f"no saved models under {run_dir}")
    out_dir = Path(out_dir) if out_dir is not None else run_dir / "real_eval"
    if rows is None:
        rows = import_realdata(realdata_dir)
    log(f"{len(rows)} real recordings; models: {', '.join(names) or 'none'}")
    hrows = harmonize_rates(rows, common_fs)
    groups = group_members(hrows)
    recscore = _record_scores(hrows)

    results, win_tables, cache = {}, {}, {}
    for name in names:
        m = load_model(run_dir / name)
        log(f"{name}: {m.spec.window} samples at {m.spec.fs:g} Hz (trained on {m.spec.channel!r})")
        results[name], win_tables[name] = _evaluate_one(name, m, hrows, groups, cache)
    if expert:
        fs_e = min(float(r["fs"]) for r in hrows if r.get("dataset") == "cwru") \
            if any(r.get("dataset") == "cwru" for r in hrows) else min(float(r["fs"]) for r in hrows)
        shortest = min(int(np.ceil(np.asarray(r["accel"]).size * fs_e / float(r["fs"]))) - 1 for r in hrows)
        em = expert_model(fs_e, expert_window_s, shortest)
        log(f"{EXPERT}: {em.spec.window} samples at {em.spec.fs:g} Hz, threshold {em.est.threshold_:g}")
        results[EXPERT], win_tables[EXPERT] = _evaluate_one(EXPERT, em, hrows, groups, cache)

    recordings = []
    for r in hrows:
        rid = r["recording_id"]
        recordings.append({
            "recording_id": rid, "dataset": r.get("dataset"), "path": r.get("path"),
            "file_number": r.get("file_number"), "label": int(r["label"]), "fault": r.get("fault"),
            "fault_size_in": r.get("fault_size_in"), "load_hp": r.get("load_hp"), "rpm": r.get("rpm"),
            "bpfo_hz": r.get("bpfo_hz"), "fs_file": r["fs_file"], "fs_common": float(r["fs"]),
            "duration_s": float(np.asarray(r["accel"]).size / float(r["fs"])),
            "channel": r.get("channel"), "role": _role(rid, groups), **recscore[rid]})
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
        },
        "expert": {"method": "EnvelopeBaseline(threshold=PHYSICS_THRESHOLD)",
                   "window_s": expert_window_s} if expert else None,
        "groups": {k: v for k, v in groups.items()},
        "recordings": recordings,
        "models": results,
    }
    metrics = _jsonable(metrics)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / METRICS_FILE).write_text(json.dumps(metrics, indent=2))
    plots = {}
    plots["scores"] = plot_score_distributions(metrics, win_tables, out_dir / PLOTS["scores"])
    plots["table"] = plot_per_recording(metrics, out_dir / PLOTS["table"])
    synth = _synthetic_examples(dataset_dir, log) if dataset_dir is not None else []
    plots["spectra"] = plot_envelope_spectra(hrows, groups, synth, out_dir / PLOTS["spectra"])
    write_real_report(out_dir, metrics, plots)
    log(f"wrote {out_dir / METRICS_FILE} and {out_dir / REPORT_FILE}")
    return metrics


# -- synthetic examples ---------------------------------------------------------------------------------
def _synthetic_examples(dataset_dir, log) -> list[dict]:
    """One healthy and one outer row of the dataset's test split (channel accel if present, else ay)."""
    from .data import file_columns, read_split, split_files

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


# -- plots ----------------------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_score_distributions(metrics: dict, win_tables: dict, out: Path) -> Path | None:
    """Histogram of the window p_defect per model: healthy vs diagnosable outer vs 197–200."""
    if not win_tables:
        return None
    plt = _plt()
    role = {r["recording_id"]: r["role"] for r in metrics["recordings"]}
    classes = (("healthy", "healthy (97)", "tab:green"),
               ("diagnosable", "outer 130–133, 234–237", "tab:red"),
               ("197-200", "outer 197–200", "tab:orange"),
               ("other", "other (MFPT inner)", "tab:gray"))
    names = list(win_tables)
    ncol = min(3, len(names))
    nrow = int(math.ceil(len(names) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.0 * nrow), squeeze=False)
    bins = np.linspace(0, 1, 21)
    for ax, name in zip(axes.ravel(), names):
        t = win_tables[name]
        roles = np.array([role.get(i, "") for i in t["recording_id"]])
        for key, lab, color in classes:
            sel = roles == key
            if sel.any():
                ax.hist(t["p"][sel], bins=bins, density=True, histtype="step", lw=1.6, color=color,
                        label=f"{lab} ({int(sel.sum())} win)")
        ax.axvline(THRESHOLD, color="k", ls=":", lw=0.8)
        ax.set_title(name)
        ax.set_xlabel("p_defect per window")
        ax.set_ylabel("density")
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    axes.ravel()[0].legend(fontsize=7)
    fig.suptitle("Real recordings: window scores of simulator-trained models and the expert baseline", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_per_recording(metrics: dict, out: Path) -> Path | None:
    """Heat map of p_defect: recordings x models."""
    names = list(metrics["models"])
    if not names:
        return None
    plt = _plt()
    recs = metrics["recordings"]
    M = np.array([[metrics["models"][n]["per_recording"].get(r["recording_id"], {}).get("p_defect", np.nan)
                   for n in names] for r in recs], dtype=float)
    fig, ax = plt.subplots(figsize=(1.1 * len(names) + 3.2, 0.32 * len(recs) + 1.4))
    ax.imshow(M, vmin=0, vmax=1, cmap="coolwarm", aspect="auto")
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            if np.isfinite(M[i, j]):
                ax.text(j, i, f"{M[i, j]:.2f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(names)), names)
    ax.set_yticks(range(len(recs)), [f"{r['recording_id']} [{r['role']}]" for r in recs], fontsize=7)
    ax.set_title("p_defect per real recording (mean window probability)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _pick(rows, ids, prefer):
    by_id = {r["recording_id"]: r for r in rows}
    for n in prefer:
        for rid in ids:
            if _cwru_number(by_id[rid]) == n:
                return by_id[rid]
    return by_id[ids[0]] if ids else None


def plot_envelope_spectra(rows, groups, synthetic, out: Path, n_harmonics: int = 5) -> Path | None:
    """Squared envelope spectra (kurtogram band, normalised by the median background) of real
    recordings (130, 197, 97 where present) and, when given, synthetic healthy/outer ones."""
    from faultgen.analysis.features import envelope_spectrum
    from faultgen.analysis.kurtogram import envelope_bpfo_score

    real = []
    for ids, prefer, tag in ((groups["diagnosable"]["outer"], (130,), "outer"),
                             (groups["197-200"]["outer"], (197,), "outer 0.014 in"),
                             (groups["all_cwru_outer"]["healthy"], (97,), "healthy")):
        r = _pick(rows, ids, prefer)
        if r is not None:
            real.append({"title": f"real {tag} ({r['recording_id']}, {r['fs']:g} Hz)",
                         "x": r["accel"], "fs": float(r["fs"]), "bpfo_hz": float(r["bpfo_hz"])})
    panels = [real, list(synthetic)]
    panels = [p for p in panels if p]
    if not panels:
        return None
    plt = _plt()
    ncol = max(len(p) for p in panels)
    fig, axes = plt.subplots(len(panels), ncol, figsize=(4.3 * ncol, 3.0 * len(panels)), squeeze=False)
    for i, row in enumerate(panels):
        for j in range(ncol):
            ax = axes[i][j]
            if j >= len(row):
                ax.axis("off")
                continue
            e = row[j]
            x = np.asarray(e["x"], dtype=np.float64)
            x = x[: int(min(x.size, 2.0 * e["fs"]))]  # first 2 s
            try:
                score, det = envelope_bpfo_score(x, e["fs"], e["bpfo_hz"], return_details=True)
                band = det["band_hz"]
                f, s = envelope_spectrum(x, e["fs"], band=band)
                s = s[0] / det["background"] if det["background"] > 0 else s[0]
            except Exception as ex:  # noqa: BLE001 - a plot panel, never fatal
                ax.text(0.5, 0.5, f"no spectrum: {ex}", ha="center", va="center", fontsize=7, transform=ax.transAxes)
                continue
            keep = f <= (n_harmonics + 0.5) * e["bpfo_hz"]
            ax.plot(f[keep], s[keep], lw=0.7, color="tab:blue")
            for k in range(1, n_harmonics + 1):
                ax.axvline(k * e["bpfo_hz"], color="tab:red", ls=":", lw=0.7)
            ax.set_title(f"{e['title']}\nband {band[0]:.0f}–{band[1]:.0f} Hz, score {score:.1f}", fontsize=8)
            ax.set_xlabel("frequency [Hz] (red: k·BPFO)")
            ax.set_ylabel("SES / median background")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


# -- report ---------------------------------------------------------------------------------------------
def _fmt(v, d=3):
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{d}f}"
    return str(v)


def _cm(m):
    (tn, fp), (fn, tp) = m["confusion_matrix"]
    return f"TN {tn} FP {fp} FN {fn} TP {tp}"


def summary_rows(metrics: dict) -> list[dict]:
    """One dict per model: per-recording / per-window balanced accuracy and AUC of each group."""
    out = []
    for name, m in metrics["models"].items():
        row = {"model": name}
        for g in GROUPS:
            gm = m["groups"].get(g)
            for lvl in ("recording", "window"):
                row[f"{g}:{lvl}:bal_acc"] = gm[lvl]["balanced_accuracy"] if gm else None
                row[f"{g}:{lvl}:auc"] = gm[lvl]["roc_auc"] if gm else None
        out.append(row)
    return out


def write_real_report(out_dir, metrics: dict, plots: dict) -> Path:
    out_dir = Path(out_dir)
    L = ["# Sim-to-real evaluation", "",
         f"Run `{metrics['run_dir']}` (models trained on simulated data) applied to the real recordings of "
         f"`{metrics['realdata_dir']}`; every model reads the real `accel` channel (housing accelerometer, "
         "m/s²) whatever channel it was trained on. Threshold 0.5; per recording = mean window "
         "probability. `expert` = untrained kurtogram + envelope baseline "
         f"(`EnvelopeBaseline(threshold=PHYSICS_THRESHOLD)`, {_fmt((metrics.get('expert') or {}).get('window_s'), 1)} s windows).", "",
         "**Rates.** " + metrics["preprocessing"]["note"] + ": common rate per source "
         + ", ".join(f"{k} {v}" for k, v in metrics["preprocessing"]["fs_common_by_source"].items())
         + " Hz; model rates: " + ", ".join(sorted({f"{m['spec']['fs']:g} Hz" for m in metrics["models"].values()}))
         + ". All windows of one model are at that model's rate (rate audit in `real_metrics.json`).", ""]
    L += ["## Summary (balanced accuracy / ROC AUC)", "",
          "| model | trained on | diagnosable rec. | diagnosable win. | 197–200 rec. | 197–200 win. | all CWRU outer rec. | all CWRU outer win. |",
          "|---|---|---|---|---|---|---|---|"]
    for name, m in metrics["models"].items():
        cells = []
        for g in GROUPS:
            gm = m["groups"].get(g)
            for lvl in ("recording", "window"):
                cells.append("–" if gm is None else f"{_fmt(gm[lvl]['balanced_accuracy'])} / {_fmt(gm[lvl]['roc_auc'])}")
        trained = "no training" if name == EXPERT else f"sim `{m['trained_channel']}`"
        L.append(f"| {name} | {trained} | " + " | ".join(cells) + " |")
    L += ["", "With a single healthy recording, per-recording balanced accuracy is the mean of the healthy "
          "record's correctness (0 or 1) and the outer recall; per-recording AUC ranks the healthy record "
          "among the outer ones.", ""]
    for g in GROUPS + ("all_labelled",):
        rows = [(n, m["groups"][g]) for n, m in metrics["models"].items() if g in m["groups"]]
        if not rows:
            continue
        gm0 = rows[0][1]
        L += [f"### {GROUP_TITLES[g]}", "",
              f"outer: {', '.join(gm0['outer']) or 'none'}; healthy: {', '.join(gm0['healthy']) or 'none'}", "",
              "| model | level | n | bal. acc | AUC | outer recall | healthy spec. | confusion [[TN FP] [FN TP]] |",
              "|---|---|---|---|---|---|---|---|"]
        for n, gm in rows:
            for lvl in ("recording", "window"):
                r = gm[lvl]
                L.append(f"| {n} | {lvl} | {r['n']} | {_fmt(r['balanced_accuracy'])} | {_fmt(r['roc_auc'])} | "
                         f"{_fmt(r['recall_outer'])} | {_fmt(r['specificity_healthy'])} | {_cm(r)} |")
        L.append("")
    names = list(metrics["models"])
    L += ["## p_defect per recording", "",
          "| recording | role | label | size [in] | load [hp] | rpm | fs file → common [Hz] | kurtosis | rms [g] | env. score (whole record) | "
          + " | ".join(names) + " |",
          "|---|---|---|---|---|---|---|---|---|---|" + "---|" * len(names)]
    for r in metrics["recordings"]:
        ps = [_fmt(metrics["models"][n]["per_recording"].get(r["recording_id"], {}).get("p_defect")) for n in names]
        L.append(f"| {r['recording_id']} | {r['role']} | {r['label']} | {_fmt(r['fault_size_in'])} | "
                 f"{_fmt(r['load_hp'])} | {_fmt(r['rpm'], 0)} | {_fmt(r['fs_file'], 0)} → {_fmt(r['fs_common'], 0)} | "
                 f"{_fmt(r['kurtosis'], 2)} | {_fmt(r['rms_g'], 3)} | {_fmt(r['envelope_score'], 1)} | " + " | ".join(ps) + " |")
    other = metrics["groups"]["other"]["members"]
    if other:
        L += ["", "## Other (not in the healthy-vs-outer task)", "",
              "Recordings labelled -1 (e.g. MFPT inner race): not scored; a model calling them 'outer' "
              "flags a defect of another kind.", "",
              "| recording | model | p_defect | windows called outer |", "|---|---|---|---|"]
        for rid in other:
            for n in names:
                o = metrics["models"][n]["other"].get(rid)
                if o:
                    L.append(f"| {rid} | {n} | {_fmt(o['p_defect'])} | {_fmt(o['frac_windows_outer'])} |")
    L += ["", "## Plots", ""]
    for key, title in (("scores", "Window score distributions"), ("table", "p_defect per recording"),
                       ("spectra", "Squared envelope spectra, real vs synthetic")):
        p = plots.get(key)
        if p is not None:
            L += [f"### {title}", "", f"![{title}]({Path(p).name})", ""]
    path = out_dir / REPORT_FILE
    path.write_text("\n".join(L) + "\n")
    return path


# -- CLI ------------------------------------------------------------------------------------------------
def format_summary(metrics: dict) -> str:
    head = f"{'model':<10} {'diagn. rec BA/AUC':>18} {'diagn. win BA':>13} {'197-200 rec BA':>14} {'all outer rec BA/AUC':>21} {'all outer win BA':>16}"
    lines = [head, "-" * len(head)]
    for name, m in metrics["models"].items():
        g = m["groups"]

        def ba(gn, lvl):
            return _fmt(g[gn][lvl]["balanced_accuracy"]) if gn in g else "–"

        def auc(gn, lvl):
            return _fmt(g[gn][lvl]["roc_auc"]) if gn in g else "–"

        lines.append(f"{name:<10} {ba('diagnosable', 'recording') + '/' + auc('diagnosable', 'recording'):>18} "
                     f"{ba('diagnosable', 'window'):>13} {ba('197-200', 'recording'):>14} "
                     f"{ba('all_cwru_outer', 'recording') + '/' + auc('all_cwru_outer', 'recording'):>21} "
                     f"{ba('all_cwru_outer', 'window'):>16}")
    return "\n".join(lines)


def cmd_sim2real_eval(a) -> None:
    """``faultgen sim2real-eval``: skipped (exit 0) when the real-data folder does not exist."""
    real = Path(a.realdata)
    if not real.is_dir():
        print(f"real-data evaluation skipped: {real} does not exist (pass --realdata DIR with the real "
              "recordings)")
        return
    out = a.out if a.out else Path(a.run) / "real_eval"
    m = evaluate_real(a.run, real, out_dir=out, dataset_dir=a.data, progress=not getattr(a, "quiet", False))
    print(format_summary(m))
    print(f"wrote {Path(out) / METRICS_FILE} and {Path(out) / REPORT_FILE}")
