"""``report.md`` and its PNG plots (matplotlib, Agg) from the metrics of :func:`models.train.train`."""
from __future__ import annotations

from pathlib import Path

import numpy as np

PLOTS = {
    "confusion": "confusion_matrices.png",
    "roc": "roc_curves.png",
    "snr": "accuracy_vs_snr.png",
    "width": "recall_vs_defect_width.png",
    "visibility": "recall_vs_visibility.png",
    "speed": "accuracy_vs_speed.png",
    "curves": "cnn_training_curves.png",
    "kinds": "per_kind_f1.png",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _fmt(v, digits=3):
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def plot_confusion(metrics: dict, out: Path) -> Path:
    """Confusion matrices of every model on the test split: per recording (top row) and per window."""
    plt = _plt()
    names = list(metrics["models"])
    classes = list(metrics.get("classes") or ["healthy", "outer"])
    K = len(classes)
    size = 2.2 + 0.45 * K
    fig, axes = plt.subplots(2, len(names), figsize=(size * len(names) + 0.5, 2 * size), squeeze=False)
    for row, level in enumerate(("recording", "window")):
        for ax, name in zip(axes[row], names):
            t = metrics["models"][name]["test"][level]
            cm = np.array(t["confusion_matrix"], dtype=float)
            cols = list(t.get("confusion_columns") or classes)  # multi-label: may add "other"
            rows = cm.sum(axis=1, keepdims=True)
            frac = np.divide(cm, rows, out=np.zeros_like(cm), where=rows > 0)
            ax.imshow(frac, vmin=0, vmax=1, cmap="Blues")
            for i in range(K):
                for j in range(len(cols)):
                    ax.text(j, i, f"{int(cm[i, j])}\n{frac[i, j]:.0%}", ha="center", va="center",
                            color="white" if frac[i, j] > 0.6 else "black", fontsize=8 if K <= 3 else 6)
            ax.set_xticks(range(len(cols)), cols, fontsize=7, rotation=30 if K > 3 else 0)
            ax.set_yticks(range(K), classes, fontsize=7)
            ax.set_xlabel("predicted", fontsize=8)
            ax.set_title(f"{name} (per {level})", fontsize=9)
        axes[row][0].set_ylabel("true")
    what = "decoded class" if metrics.get("mode") == "multilabel" else "true class"
    fig.suptitle(f"Test confusion matrices (rows: true class, columns: {what}; per recording, per window)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_roc(tables: dict, out: Path, healthy: int = 0, multilabel: bool = False) -> Path | None:
    """ROC of defect detection (healthy vs any fault; score p_defect = 1 - p_healthy, multi-label:
    the largest kind probability); in the binary task the outer-vs-healthy ROC."""
    from sklearn.metrics import roc_curve

    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    drawn = False
    for name, (rec, win) in tables.items():
        P = np.asarray(win[1], dtype=float)
        pw = P.max(axis=1) if multilabel else 1.0 - P[:, healthy]
        for ax, (y, p) in zip(axes, ((rec["label"], rec["p_defect"]), (win[0], pw))):
            y = (np.asarray(y) != healthy).astype(int)
            if len(np.unique(y)) < 2:
                continue
            fpr, tpr, _ = roc_curve(y, p)
            ax.plot(fpr, tpr, label=name, drawstyle="steps-post")
            drawn = True
    if not drawn:
        plt.close(fig)
        return None
    for ax, t in zip(axes, ("per recording (mean window probability)", "per window")):
        ax.plot([0, 1], [0, 1], "k:", lw=0.8)
        ax.set_xlabel("false positive rate (healthy called faulty)")
        ax.set_ylabel("true positive rate (faulty recordings detected)")
        ax.set_title(f"ROC, test, {t}", fontsize=10)
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_breakdown(metrics: dict, col: str, key: str, ylabel: str, out: Path) -> Path | None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    labels = None
    for name, m in metrics["models"].items():
        br = m["test"]["breakdowns"].get(col)
        if not br or not br["bins"]:
            continue
        labels = [b["bin"] for b in br["bins"]]
        vals = [np.nan if b.get(key) is None else b[key] for b in br["bins"]]
        ax.plot(range(len(vals)), vals, "o-", label=name)
    if labels is None:
        plt.close(fig)
        return None
    ns = [b["n"] for b in next(m["test"]["breakdowns"][col]["bins"] for m in metrics["models"].values()
                               if m["test"]["breakdowns"].get(col))]
    ax.set_xticks(range(len(labels)), [f"{lab}\n(n={n})" for lab, n in zip(labels, ns)], fontsize=8)
    ax.set_ylim(-0.03, 1.03)
    ax.set_ylabel(ylabel)
    title = next(m["test"]["breakdowns"][col]["title"] for m in metrics["models"].values()
                 if m["test"]["breakdowns"].get(col))
    ax.set_title(f"Test, per recording: {ylabel} by {title}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_curves(history: list, out: Path) -> Path | None:
    if not history:
        return None
    plt = _plt()
    ep = [h["epoch"] for h in history]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for ax, what in zip(axes, ("loss", "acc")):
        ax.plot(ep, [h[f"train_{what}"] for h in history], "o-", label="train")
        if "val_" + what in history[0]:
            ax.plot(ep, [h[f"val_{what}"] for h in history], "s-", label="validation")
        ax.set_xlabel("epoch")
        ax.set_ylabel("loss (class-balanced CE / per-kind BCE)" if what == "loss"
                      else "accuracy (per window; multi-label: exact match)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("CNN training curves", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_kinds(metrics: dict, out: Path) -> Path | None:
    """Multi-label: per-kind F1 of every model on the test split, per recording and per window."""
    kinds = list(metrics.get("fault_kinds") or [])
    names = list(metrics["models"])
    if not kinds or not names:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(4 + 1.6 * len(kinds) * max(1, len(names)) / 2.5, 3.8), sharey=True)
    width = 0.8 / len(names)
    for ax, level in zip(axes, ("recording", "window")):
        for i, name in enumerate(names):
            f1 = metrics["models"][name]["test"][level].get("per_kind_f1") or {}
            vals = [np.nan if f1.get(k) is None else f1[k] for k in kinds]
            ax.bar(np.arange(len(kinds)) + (i - (len(names) - 1) / 2) * width, vals, width, label=name)
        ax.set_xticks(range(len(kinds)), kinds)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"per {level}", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("F1 (kind on when p > 0.5)")
    axes[1].legend(fontsize=7, loc="lower right")
    fig.suptitle("Test, multi-label: F1 per fault kind", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _multilabel_tables(metrics: dict) -> list:
    kinds = list(metrics.get("fault_kinds") or [])
    L = ["### Multi-label (test; per recording / per window)", "",
         "Each fault kind is on when its probability > 0.5 (per recording: mean window probability); the "
         "on-kinds decode to the class name (none: healthy). Subset accuracy = all kinds right; Hamming "
         "loss = share of wrong (recording, kind) entries.", "",
         "| model | subset acc. | Hamming loss | per-kind macro-F1 | " + " | ".join(f"{k} P / R / F1" for k in kinds)
         + " |", "|---|---:|---:|---:|" + "---:|" * len(kinds)]
    for name, m in metrics["models"].items():
        r, w = m["test"]["recording"], m["test"]["window"]
        cells = []
        for k in kinds:
            cells.append(" / ".join(_fmt((r.get(key) or {}).get(k), 2) for key in
                                    ("per_kind_precision", "per_kind_recall", "per_kind_f1"))
                         + f" ({_fmt((w.get('per_kind_f1') or {}).get(k), 2)})")
        L.append(f"| {name} | {_fmt(r.get('subset_accuracy'))} / {_fmt(w.get('subset_accuracy'))} | "
                 f"{_fmt(r.get('hamming_loss'))} / {_fmt(w.get('hamming_loss'))} | "
                 f"{_fmt(r.get('macro_f1_kinds'))} / {_fmt(w.get('macro_f1_kinds'))} | " + " | ".join(cells) + " |")
    L += ["", "Per-kind cells: precision / recall / F1 per recording (F1 per window).", ""]
    return L


def write_report(out_dir, metrics: dict, tables: dict, cnn_history: list | None = None) -> Path:
    """Write the PNGs and ``report.md`` into ``out_dir``; returns the report path.

    ``tables``: model name -> (per-recording test DataFrame, (window labels, window probabilities)).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    from .artifacts import TRUST_NOTE

    classes = list(metrics.get("classes") or ["healthy", "outer"])
    made = {}
    if metrics["models"]:
        made["confusion"] = plot_confusion(metrics, out_dir / PLOTS["confusion"])
        multilabel = metrics.get("mode") == "multilabel"
        if multilabel:
            made["kinds"] = plot_kinds(metrics, out_dir / PLOTS["kinds"])
        if "healthy" in classes:
            made["roc"] = plot_roc(tables, out_dir / PLOTS["roc"], classes.index("healthy"), multilabel)
        made["snr"] = plot_breakdown(metrics, "snr_db", "accuracy", "accuracy", out_dir / PLOTS["snr"])
        made["width"] = plot_breakdown(metrics, "defect_width", "recall_faulty", "fault recall",
                                       out_dir / PLOTS["width"])
        made["visibility"] = plot_breakdown(metrics, "fault_visibility", "recall_faulty", "fault recall",
                                            out_dir / PLOTS["visibility"])
        made["speed"] = plot_breakdown(metrics, "rpm", "accuracy", "accuracy", out_dir / PLOTS["speed"])
    if cnn_history:
        made["curves"] = plot_curves(cnn_history, out_dir / PLOTS["curves"])

    ds, spec = metrics["dataset"], metrics["spec"]
    L = ["# faultgen model comparison", ""]
    L.append(f"Dataset `{ds['path']}`; channel `{spec['channel']}` at {spec['fs']:g} Hz, windows of "
             f"{spec['window']} samples ({spec['window'] / spec['fs'] * 1e3:.1f} ms), hop {spec['hop']}; seed {metrics['seed']}.")
    L.append("")
    L.append(f"Classes: {', '.join(classes)}.")
    L.append("")
    if metrics.get("mode") == "multilabel":
        L.append(f"Mode: multi-label over the fault kinds {', '.join(metrics.get('fault_kinds') or [])} "
                 "(one sigmoid per kind; healthy = no kind).")
        L.append("")
    L.append("| split | recordings | " + " | ".join(classes) + " | windows |")
    L.append("|---|---:|" + "---:|" * len(classes) + "---:|")
    for split, s in ds["splits"].items():
        pc = s.get("per_class", {})
        L.append(f"| {split} | {s['recordings']} | " + " | ".join(str(pc.get(c, "–")) for c in classes)
                 + f" | {s['windows']} |")
    L.append("")
    if metrics.get("mode") == "multilabel":
        L.append("Per-recording kind probabilities are the mean of the window probabilities of the recording; "
                 "prediction = the decoded class (kinds with p > 0.5). Accuracy, balanced accuracy and macro-F1 "
                 "over the declared classes; ROC AUC: mean of the per-kind ROC AUCs. Test split only.")
    else:
        L.append("Per-recording class probabilities are the mean of the window probabilities of the recording; "
                 "prediction = most probable class (binary: p_outer > 0.5). ROC AUC: binary outer-vs-healthy, "
                 "else one-vs-rest macro. Test split only.")
    L.append("")
    L.append("| model | window acc | window bal. acc | window macro-F1 | rec. acc | rec. bal. acc | rec. macro-F1 "
             "| rec. ROC AUC | train [s] | inference [windows/s] |")
    L.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, m in metrics["models"].items():
        w, r, t = m["test"]["window"], m["test"]["recording"], m["timing"]
        L.append(f"| {name} | {_fmt(w['accuracy'])} | {_fmt(w['balanced_accuracy'])} | {_fmt(w['macro_f1'])} | "
                 f"{_fmt(r['accuracy'])} | {_fmt(r['balanced_accuracy'])} | {_fmt(r['macro_f1'])} | "
                 f"{_fmt(r['roc_auc'])} | {_fmt(t['train_seconds'], 1)} | {_fmt(t['inference_windows_per_s'], 0)} |")
    L.append("")
    L.append("### Per-class recall (test; per recording / per window)")
    L.append("")
    L.append("| model | " + " | ".join(classes) + " |")
    L.append("|---|" + "---:|" * len(classes))
    for name, m in metrics["models"].items():
        w, r = m["test"]["window"]["per_class_recall"], m["test"]["recording"]["per_class_recall"]
        L.append(f"| {name} | " + " | ".join(f"{_fmt(r.get(c))} / {_fmt(w.get(c))}" for c in classes) + " |")
    L.append("")
    if metrics.get("mode") == "multilabel":
        L += _multilabel_tables(metrics)
    if metrics.get("feature_extraction_seconds") is not None:
        L.append(f"Feature extraction for the feature baselines (train + validation windows, shared): "
                 f"{metrics['feature_extraction_seconds']:.1f} s, not included in their training time. "
                 "Inference speed includes feature extraction / normalisation.")
        L.append("")
    for col, key, title in (("snr_db", "accuracy", "Accuracy by SNR"),
                            ("rpm", "accuracy", "Accuracy by speed"),
                            ("defect_width", "recall_faulty", "Fault recall (right class) by defect width"),
                            ("fault_visibility", "recall_faulty", "Fault recall (right class) by fault visibility")):
        rows = {n: m["test"]["breakdowns"].get(col) for n, m in metrics["models"].items()}
        rows = {n: b for n, b in rows.items() if b and b["bins"]}
        if not rows:
            continue
        first = next(iter(rows.values()))
        L.append(f"### {title} (per recording)")
        L.append("")
        L.append("| bin | n | " + " | ".join(rows) + " |")
        L.append("|---|---:|" + "---:|" * len(rows))
        for k, b in enumerate(first["bins"]):
            vals = []
            for n in rows:
                bb = rows[n]["bins"][k] if k < len(rows[n]["bins"]) else {}
                vals.append(_fmt(bb.get(key)))
            L.append(f"| {b['bin']} | {b['n']} | " + " | ".join(vals) + " |")
        if col in ("defect_width", "fault_visibility"):
            L.append("| all faulty | " + str(first["overall"]["n_faulty"]) + " | "
                     + " | ".join(_fmt(rows[n]["overall"]["recall_faulty"]) for n in rows) + " |")
            L.append("| healthy (specificity) | " + str(first["overall"]["n_healthy"]) + " | "
                     + " | ".join(_fmt(rows[n]["overall"]["specificity_healthy"]) for n in rows) + " |")
        L.append("")
    cnn = metrics["models"].get("cnn")
    if cnn:
        info = cnn.get("info", {})
        L.append(f"CNN: {info.get('epochs_run')} epochs run, best epoch {info.get('best_epoch')} "
                 f"(early stopping on {info.get('early_stopping')}).")
        L.append("")
    L.append("## Plots")
    L.append("")
    titles = {"confusion": "Confusion matrices", "roc": "ROC curves", "snr": "Accuracy vs SNR",
              "width": "Fault recall vs defect width", "visibility": "Fault recall vs fault visibility",
              "speed": "Accuracy vs speed",
              "curves": "CNN training curves", "kinds": "F1 per fault kind"}
    for key, path in made.items():
        if path is not None:
            L.append(f"![{titles[key]}]({Path(path).name})")
            L.append("")
    L.append(TRUST_NOTE)
    L.append("")
    p = out_dir / "report.md"
    p.write_text("\n".join(L))
    return p
