"""Classification metrics per window and per recording, and breakdowns by defect width, SNR, speed.

Per-recording scores are the **mean of the window probabilities** of each ``recording_id``;
every prediction uses the threshold 0.5.  Labels: 0 healthy, 1 outer (positive class).
Undefined values (a class absent, ROC AUC with one class) are ``None`` in the JSON.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

THRESHOLD = 0.5


def jsonable(o):
    """``o`` with numpy scalars/arrays, Paths and tuples turned into JSON types; non-finite floats
    become None (one converter for every metrics file)."""
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (float, np.floating)):
        f = float(o)
        return f if math.isfinite(f) else None
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
    if isinstance(o, Path):
        return str(o)
    return o


def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def classification_metrics(y, p, threshold: float = THRESHOLD) -> dict:
    """accuracy, balanced_accuracy, f1 (outer = positive), roc_auc, recall_outer,
    specificity_healthy, confusion_matrix [[TN, FP], [FN, TP]] (rows = true healthy/outer), n."""
    from sklearn.metrics import roc_auc_score

    y = np.asarray(y).astype(int).ravel()
    p = np.asarray(p, dtype=float).ravel()
    pred = (p > threshold).astype(int)
    tp = int(np.sum((pred == 1) & (y == 1)))
    tn = int(np.sum((pred == 0) & (y == 0)))
    fp = int(np.sum((pred == 1) & (y == 0)))
    fn = int(np.sum((pred == 0) & (y == 1)))
    n = int(y.size)
    pos, neg = tp + fn, tn + fp
    tpr = tp / pos if pos else None
    tnr = tn / neg if neg else None
    rates = [r for r in (tpr, tnr) if r is not None]
    denom = 2 * tp + fp + fn
    auc = None
    if pos and neg:
        auc = float(roc_auc_score(y, p))
    return {
        "n": n, "n_outer": pos, "n_healthy": neg,
        "accuracy": (tp + tn) / n if n else None,
        "balanced_accuracy": float(np.mean(rates)) if rates else None,
        "f1": (2 * tp / denom) if denom else None,
        "roc_auc": _num(auc),
        "recall_outer": tpr,
        "specificity_healthy": tnr,
        "confusion_matrix": [[tn, fp], [fn, tp]],
    }


def per_recording(recording_id, y, p, recordings: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per recording (in first-appearance order): ``recording_id``, ``label``, ``p_defect``
    (mean window probability), ``n_windows``; merged with ``recordings`` metadata when given."""
    df = pd.DataFrame({"recording_id": np.asarray(recording_id, dtype=object),
                       "label": np.asarray(y).astype(int), "p": np.asarray(p, dtype=float)})
    g = df.groupby("recording_id", sort=False)
    out = pd.DataFrame({"label": g["label"].first(), "p_defect": g["p"].mean(),
                        "n_windows": g["p"].size()}).reset_index()
    if recordings is not None:
        extra = [c for c in recordings.columns if c not in out.columns]
        out = out.merge(recordings[["recording_id"] + extra].drop_duplicates("recording_id"),
                        on="recording_id", how="left")
    return out


def bin_edges(values, max_bins: int = 4):
    """Bins for a breakdown: few distinct values -> one bin per value; otherwise quantile edges.
    Returns a list of (lo, hi) with inclusive ends; empty when there is no finite value."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return []
    u = np.unique(v)
    if u.size <= max_bins:
        return [(float(x), float(x)) for x in u]
    q = np.unique(np.quantile(v, np.linspace(0, 1, max_bins + 1)))
    return [(float(q[i]), float(q[i + 1])) for i in range(len(q) - 1)]


def _assign(values, edges):
    v = np.asarray(values, dtype=float)
    idx = np.full(v.shape, -1)
    for k, (lo, hi) in enumerate(edges):
        last = k == len(edges) - 1
        sel = (v >= lo) & ((v <= hi) if last or lo == hi else (v < hi))
        idx[(idx < 0) & sel] = k
    return idx


def _label(lo, hi, scale, unit):
    def f(x):
        x = x * scale
        return f"{x:.0f}" if abs(x) >= 100 else f"{x:.3g}"

    return f"{f(lo)} {unit}".strip() if lo == hi else f"{f(lo)}–{f(hi)} {unit}".strip()


#: column -> (display scale, unit, title) for the breakdowns.
BREAKDOWNS = {
    "snr_db": (1.0, "dB", "SNR"),
    "rpm": (1.0, "rpm", "speed"),
    "defect_width": (1e3, "mm", "defect width (outer recordings)"),
}


def breakdowns(rec: pd.DataFrame, edges: dict | None = None, threshold: float = THRESHOLD) -> tuple[dict, dict]:
    """Per-recording metrics per bin of SNR, speed and defect width.

    ``rec`` = :func:`per_recording` output with metadata.  SNR and speed bins hold accuracy,
    balanced accuracy, outer recall and healthy specificity; rows without SNR (noise-free) get a bin
    ``"none"``.  Defect-width bins use the **outer** recordings only (a healthy row's width is
    meaningless) and report the outer recall; ``overall`` gives the recall over all outer rows and the
    specificity over all healthy rows.  ``edges`` (column -> list of (lo, hi)) fixes the bins so that
    several models share them; computed from ``rec`` when missing.  Returns ``(breakdowns, edges)``.
    """
    edges = dict(edges or {})
    out = {}
    for col, (scale, unit, title) in BREAKDOWNS.items():
        if col not in rec or rec[col].isna().all():
            continue
        sub = rec[rec["label"] == 1] if col == "defect_width" else rec
        if col not in edges:
            edges[col] = bin_edges(sub[col])
        idx = _assign(sub[col], edges[col])
        bins = []
        for k, (lo, hi) in enumerate(edges[col]):
            s = sub[idx == k]
            if len(s) == 0:
                continue
            m = classification_metrics(s["label"], s["p_defect"], threshold)
            entry = {"bin": _label(lo, hi, scale, unit), "lo": lo, "hi": hi, "n": m["n"]}
            if col == "defect_width":
                entry["recall_outer"] = m["recall_outer"]
            else:
                entry.update({k2: m[k2] for k2 in ("accuracy", "balanced_accuracy", "recall_outer",
                                                    "specificity_healthy", "n_outer", "n_healthy")})
            bins.append(entry)
        none = sub[np.asarray(sub[col].isna())]
        if len(none) and col == "snr_db":
            m = classification_metrics(none["label"], none["p_defect"], threshold)
            bins.append({"bin": "none", "lo": None, "hi": None, "n": m["n"],
                         **{k2: m[k2] for k2 in ("accuracy", "balanced_accuracy", "recall_outer",
                                                  "specificity_healthy", "n_outer", "n_healthy")}})
        entry = {"title": title, "unit": unit, "bins": bins}
        if col == "defect_width":
            allm = classification_metrics(rec["label"], rec["p_defect"], threshold)
            entry["overall"] = {"recall_outer": allm["recall_outer"], "n_outer": allm["n_outer"],
                                "specificity_healthy": allm["specificity_healthy"],
                                "n_healthy": allm["n_healthy"]}
        out[col] = entry
    return out, edges


def evaluate_probabilities(windows, p, edges: dict | None = None) -> tuple[dict, pd.DataFrame, dict]:
    """Metrics of window probabilities ``p`` on :class:`models.windows.Windows`:
    ``({"window": ..., "recording": ..., "breakdowns": ...}, per-recording table, bin edges)``."""
    rec = per_recording(windows.recording_id, windows.label, p, windows.recordings)
    br, edges = breakdowns(rec, edges)
    res = {"window": classification_metrics(windows.label, p),
           "recording": classification_metrics(rec["label"], rec["p_defect"]),
           "breakdowns": br}
    return res, rec, edges
