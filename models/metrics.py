"""Classification metrics per window and per recording, and breakdowns by defect width, fault
visibility, SNR, speed.

Per-recording class probabilities are the **mean of the window probability vectors** of each
``recording_id``; the prediction is the most probable class (in the binary healthy-vs-outer task
the same as ``p_outer > 0.5``).  Labels are indices into the model's class list.

:func:`multiclass_metrics` gives the confusion matrix (rows = true class, columns = predicted, in
class-list order), per-class recall / precision / F1, balanced accuracy (mean recall over the
classes present), macro-F1 and accuracy; in the 2-class case also the binary keys of
:func:`classification_metrics` (outer = positive class: ROC AUC, outer recall, healthy
specificity).  Undefined values (a class absent, ROC AUC with one class) are ``None`` in the JSON.

**Multi-label** models give one probability per fault kind (``kinds``); a recording's kind
probabilities are the mean of its windows', a kind is on when its probability > 0.5
(:data:`models.classes.KIND_THRESHOLD`) and the on-kinds decode to a class name
(:func:`models.classes.decode`).  :func:`multilabel_metrics` gives per-kind recall / precision / F1
/ ROC AUC, their macro mean, subset (exact-match) accuracy and Hamming loss, and — over the decoded
class names — the confusion matrix (rows = declared classes; columns = declared classes plus
``other`` when the kinds can combine into a class the list does not declare), per-class recall,
balanced accuracy and macro-F1, with the same keys as :func:`multiclass_metrics`.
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


def _per_class(cm, classes):
    """Per-class recall / precision / F1 from a confusion matrix whose first ``len(classes)``
    columns are those classes (rows = truth); plus the recalls of the classes present in the truth
    and the F1s defined (classes in y_true or y_pred, as scikit-learn) for the macro averages."""
    recall, precision, f1, present = {}, {}, {}, []
    for k, c in enumerate(classes):
        t, pp, tp = cm[k].sum(), cm[:, k].sum(), cm[k, k]
        recall[c] = tp / t if t else None
        precision[c] = tp / pp if pp else None
        f1[c] = 2 * tp / (t + pp) if (t + pp) else None
        if t:
            present.append(c)
    return recall, precision, f1, [recall[c] for c in present], [f1[c] for c in classes if f1[c] is not None]


def multiclass_metrics(y, P, classes) -> dict:
    """Metrics of class probabilities ``P`` [n, K] (columns in ``classes`` order) against label
    indices ``y`` (see module doc).  Rows with ``y`` < 0 must be removed by the caller."""
    classes = list(classes)
    K = len(classes)
    y = np.asarray(y).astype(int).ravel()
    P = np.asarray(P, dtype=float).reshape(len(y), K)
    pred = P.argmax(axis=1) if len(y) else np.zeros(0, int)
    cm = np.zeros((K, K), dtype=int)
    np.add.at(cm, (y, pred), 1)
    n = int(y.size)
    recall, precision, f1, rec_vals, f1_vals = _per_class(cm, classes)
    out = {"n": n, "classes": classes, "n_per_class": {c: int(cm[k].sum()) for k, c in enumerate(classes)},
           "accuracy": float(np.trace(cm) / n) if n else None,
           "balanced_accuracy": float(np.mean(rec_vals)) if rec_vals else None,
           "macro_f1": float(np.mean(f1_vals)) if f1_vals else None,
           "per_class_recall": recall, "per_class_precision": precision, "per_class_f1": f1,
           "confusion_matrix": cm.tolist()}
    if K == 2:
        b = classification_metrics(y, P[:, 1])
        out.update({k: b[k] for k in ("f1", "roc_auc", "recall_outer", "specificity_healthy",
                                      "n_outer", "n_healthy")})
    else:
        out["roc_auc"] = None
        if len(rec_vals) == K:  # every class present in the truth
            from sklearn.metrics import roc_auc_score

            Q = P / np.clip(P.sum(axis=1, keepdims=True), 1e-300, None)
            out["roc_auc"] = _num(roc_auc_score(y, Q, multi_class="ovr", average="macro", labels=list(range(K))))
    return out


OTHER = "other"


def decoded_columns(classes, kinds) -> list[str]:
    """Columns of the multi-label confusion matrix: ``classes`` plus :data:`OTHER` unless every
    combination of ``kinds`` is a declared class."""
    from .classes import class_kinds

    declared = {class_kinds(c) for c in classes}
    complete = len(declared) >= 2 ** len(kinds) and all(class_kinds(c) <= set(kinds) for c in classes)
    return list(classes) + ([] if complete else [OTHER])


def multilabel_metrics(y, P, classes, kinds) -> dict:
    """Metrics of kind probabilities ``P`` [n, n_kinds] (``kinds`` order) against class indices
    ``y`` into ``classes`` (see module doc).  Rows with ``y`` < 0 must be removed by the caller."""
    from sklearn.metrics import roc_auc_score

    from .classes import KIND_THRESHOLD, decode, multi_hot

    classes, kinds = list(classes), list(kinds)
    y = np.asarray(y).astype(int).ravel()
    n, J = int(y.size), len(kinds)
    P = np.asarray(P, dtype=float).reshape(n, J)
    T = multi_hot(y, classes, kinds).astype(bool).reshape(n, J)
    H = P > KIND_THRESHOLD
    rec_k, prec_k, f1_k, auc_k, sup_k = {}, {}, {}, {}, {}
    for j, k in enumerate(kinds):
        tp, t, pp = int((T[:, j] & H[:, j]).sum()), int(T[:, j].sum()), int(H[:, j].sum())
        rec_k[k] = tp / t if t else None
        prec_k[k] = tp / pp if pp else None
        f1_k[k] = 2 * tp / (t + pp) if (t + pp) else None
        auc_k[k] = _num(roc_auc_score(T[:, j], P[:, j])) if 0 < t < n else None
        sup_k[k] = t
    cols = decoded_columns(classes, kinds)
    names = decode(H, kinds) if n else np.zeros(0, dtype=object)
    pred = np.array([cols.index(c) if c in cols else cols.index(OTHER) for c in names], dtype=int)
    K = len(classes)
    cm = np.zeros((K, len(cols)), dtype=int)
    np.add.at(cm, (y, pred), 1)
    recall, precision, f1, rec_vals, f1_vals = _per_class(cm, classes)
    kf1 = [v for v in f1_k.values() if v is not None]
    kauc = [v for v in auc_k.values() if v is not None]
    exact = (T == H).all(axis=1)
    return {"n": n, "mode": "multilabel", "classes": classes, "fault_kinds": kinds,
            "n_per_class": {c: int(cm[k].sum()) for k, c in enumerate(classes)},
            "n_per_kind": sup_k, "threshold": KIND_THRESHOLD,
            "per_kind_recall": rec_k, "per_kind_precision": prec_k, "per_kind_f1": f1_k, "per_kind_roc_auc": auc_k,
            "macro_f1_kinds": float(np.mean(kf1)) if kf1 else None,
            "subset_accuracy": float(exact.mean()) if n else None,
            "hamming_loss": float((T != H).mean()) if n else None,
            "accuracy": float(np.trace(cm[:, :K]) / n) if n else None,
            "balanced_accuracy": float(np.mean(rec_vals)) if rec_vals else None,
            "macro_f1": float(np.mean(f1_vals)) if f1_vals else None,
            "per_class_recall": recall, "per_class_precision": precision, "per_class_f1": f1,
            "confusion_columns": cols, "confusion_matrix": cm.tolist(),
            "roc_auc": float(np.mean(kauc)) if len(kauc) == J and J else None}


def prob_columns(classes) -> list[str]:
    """``p_<class>`` column names."""
    return [f"p_{c}" for c in classes]


def per_recording(recording_id, y, P, recordings: pd.DataFrame | None = None, classes=None,
                  kinds=None) -> pd.DataFrame:
    """One row per recording (in first-appearance order): ``recording_id``, ``label``, one
    ``p_<class>`` per class (mean window probability), ``p_defect`` (1 - p_healthy; NaN without a
    healthy class), ``prediction`` (most probable class name), ``n_windows``; merged with
    ``recordings`` metadata when given.  ``P`` is [n, K]; a 1-D ``P`` is P(outer) of the binary task.
    Multi-label (``kinds`` given, ``P`` [n, n_kinds]): one ``p_<kind>`` per fault kind, ``p_defect``
    = the largest of them, ``prediction`` = the decoded class name (each kind on when > 0.5)."""
    from .classes import DEFAULT_CLASSES, HEALTHY, KIND_THRESHOLD, decode

    P = np.asarray(P, dtype=float)
    if P.ndim == 1:
        P = np.column_stack([1 - P, P])
    classes = list(DEFAULT_CLASSES if classes is None else classes)
    cols = prob_columns(classes if kinds is None else kinds)
    df = pd.DataFrame(P, columns=cols)
    df.insert(0, "recording_id", np.asarray(recording_id, dtype=object))
    df.insert(1, "label", np.asarray(y).astype(int))
    g = df.groupby("recording_id", sort=False)
    out = g[cols].mean()
    out.insert(0, "label", g["label"].first())
    if kinds is not None:
        Q = out[cols].to_numpy()
        out["p_defect"] = Q.max(axis=1) if Q.shape[1] else 0.0
        out["prediction"] = decode(Q > KIND_THRESHOLD, list(kinds))
    else:
        out["p_defect"] = 1.0 - out[f"p_{HEALTHY}"] if HEALTHY in classes else np.nan
        out["prediction"] = np.asarray(classes, dtype=object)[out[cols].to_numpy().argmax(axis=1)]
    out["n_windows"] = g["label"].size()
    out = out.reset_index()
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
    "fault_visibility": (1.0, "", "static fault visibility (faulty recordings)"),
}
#: Breakdowns over the faulty recordings only (a healthy row's size or visibility is meaningless).
FAULTY_ONLY = ("defect_width", "fault_visibility")


def _bin_metrics(s: pd.DataFrame, classes, healthy: int, kinds=None) -> dict:
    """accuracy, balanced accuracy, recall of the faulty recordings (right class) and healthy
    specificity of the per-recording rows ``s``; in the binary task also the outer recall.
    Multi-label (``kinds``): the decoded class decides; plus subset accuracy and Hamming loss."""
    y = s["label"].to_numpy()
    if kinds is not None:
        m = multilabel_metrics(y, s[prob_columns(kinds)].to_numpy(), classes, kinds)
        right = s["prediction"].to_numpy() == np.asarray(classes, dtype=object)[y]
    else:
        P = s[prob_columns(classes)].to_numpy()
        m = multiclass_metrics(y, P, classes)
        right = P.argmax(axis=1) == y
    faulty = y != healthy
    out = {"n": m["n"], "accuracy": m["accuracy"], "balanced_accuracy": m["balanced_accuracy"],
           "recall_faulty": float(right[faulty].mean()) if faulty.any() else None,
           "specificity_healthy": float(right[~faulty].mean()) if (~faulty).any() else None,
           "n_faulty": int(faulty.sum()), "n_healthy": int((~faulty).sum())}
    if kinds is not None:
        out.update(subset_accuracy=m["subset_accuracy"], hamming_loss=m["hamming_loss"])
    elif len(classes) == 2:
        out["recall_outer"] = out["recall_faulty"]
        out["n_outer"] = out["n_faulty"]
    return out


def breakdowns(rec: pd.DataFrame, edges: dict | None = None, classes=None, kinds=None) -> tuple[dict, dict]:
    """Per-recording metrics per bin of SNR, speed, defect width and fault visibility.

    ``rec`` = :func:`per_recording` output with metadata.  SNR and speed bins hold accuracy,
    balanced accuracy, the recall of the faulty recordings (``recall_faulty``: right fault class;
    ``recall_outer`` too in the binary task) and healthy specificity; rows without SNR (noise-free)
    get a bin ``"none"``.  Defect-width and visibility bins use the **faulty** recordings only (a
    healthy row's width or visibility is meaningless) and report their recall; ``overall`` gives the recall over all faulty rows
    and the specificity over all healthy rows.  ``edges`` (column -> list of (lo, hi)) fixes the bins
    so that several models share them; computed from ``rec`` when missing.  Returns
    ``(breakdowns, edges)``.
    """
    from .classes import DEFAULT_CLASSES, HEALTHY

    classes = list(DEFAULT_CLASSES if classes is None else classes)
    healthy = classes.index(HEALTHY) if HEALTHY in classes else -1
    keys = ("accuracy", "balanced_accuracy", "recall_faulty", "specificity_healthy", "n_faulty", "n_healthy")
    if kinds is not None:
        keys += ("subset_accuracy", "hamming_loss")
    elif len(classes) == 2:
        keys += ("recall_outer", "n_outer")
    edges = dict(edges or {})
    out = {}
    for col, (scale, unit, title) in BREAKDOWNS.items():
        if col not in rec or rec[col].isna().all():
            continue
        sub = rec[rec["label"] != healthy] if col in FAULTY_ONLY else rec
        if col not in edges:
            edges[col] = bin_edges(sub[col])
        idx = _assign(sub[col], edges[col])
        bins = []
        for k, (lo, hi) in enumerate(edges[col]):
            s = sub[idx == k]
            if len(s) == 0:
                continue
            m = _bin_metrics(s, classes, healthy, kinds)
            entry = {"bin": _label(lo, hi, scale, unit), "lo": lo, "hi": hi, "n": m["n"]}
            if col in FAULTY_ONLY:
                entry.update({k2: m[k2] for k2 in ("recall_faulty", "recall_outer") if k2 in m})
            else:
                entry.update({k2: m[k2] for k2 in keys})
            bins.append(entry)
        none = sub[np.asarray(sub[col].isna())]
        if len(none) and col == "snr_db":
            m = _bin_metrics(none, classes, healthy, kinds)
            bins.append({"bin": "none", "lo": None, "hi": None, "n": m["n"], **{k2: m[k2] for k2 in keys}})
        entry = {"title": title, "unit": unit, "bins": bins}
        if col in FAULTY_ONLY:
            allm = _bin_metrics(rec, classes, healthy, kinds)
            entry["overall"] = {k2: allm[k2] for k2 in ("recall_faulty", "n_faulty", "specificity_healthy",
                                                         "n_healthy", "recall_outer", "n_outer") if k2 in allm}
        out[col] = entry
    return out, edges


def evaluate_probabilities(windows, P, edges: dict | None = None, kinds=None) -> tuple[dict, pd.DataFrame, dict]:
    """Metrics of window class probabilities ``P`` [n, K] (``windows.classes`` order) on
    :class:`models.windows.Windows`: ``({"window": ..., "recording": ..., "breakdowns": ...},
    per-recording table, bin edges)``.  Multi-label: ``kinds`` given and ``P`` [n, n_kinds]."""
    classes = list(windows.classes)
    rec = per_recording(windows.recording_id, windows.label, P, windows.recordings, classes, kinds)
    br, edges = breakdowns(rec, edges, classes, kinds)
    if kinds is None:
        res = {"window": multiclass_metrics(windows.label, P, classes),
               "recording": multiclass_metrics(rec["label"], rec[prob_columns(classes)].to_numpy(), classes)}
    else:
        res = {"window": multilabel_metrics(windows.label, P, classes, kinds),
               "recording": multilabel_metrics(rec["label"], rec[prob_columns(kinds)].to_numpy(), classes, kinds)}
    res["breakdowns"] = br
    return res, rec, edges
