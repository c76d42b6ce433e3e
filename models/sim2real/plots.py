"""PNG plots of the real-data evaluation (matplotlib, Agg)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from faultgen.realdata.folder import cwru_number

from ..metrics import THRESHOLD

PLOTS = {
    "scores": "real_score_distributions.png",
    "spectra": "real_envelope_spectra.png",
    "table": "real_per_recording.png",
}
#: Per-model confusion matrix PNG (overall scored set, per recording, the model's classes).
CONFUSION_PNG = "real_confusion_{model}.png"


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
               ("other", "other (inner race, ball)", "tab:gray"))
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
            if cwru_number(by_id[rid]) == n:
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


def plot_confusion_matrices(metrics: dict, out_dir: Path) -> dict:
    """One PNG per model: the per-recording confusion matrix of the overall scored set in the
    model's classes (rows true, columns predicted).  Returns model -> path."""
    plt = _plt()
    out = {}
    for name, m in metrics["models"].items():
        mc = m.get("multiclass") or {}
        cm = np.asarray(mc.get("confusion_matrix") or [], dtype=int)
        classes = mc.get("classes") or []
        if cm.size == 0:
            continue
        fig, ax = plt.subplots(figsize=(1.2 * len(classes) + 2.0, 1.1 * len(classes) + 1.6))
        ax.imshow(cm, cmap="Blues", vmin=0)
        for i in range(cm.shape[0]):
            for j in range(cm.shape[1]):
                ax.text(j, i, str(cm[i, j]), ha="center", va="center",
                        color="white" if cm[i, j] > cm.max() / 2 else "black")
        ax.set_xticks(range(len(classes)), classes)
        ax.set_yticks(range(len(classes)), classes)
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
        ba = ((mc.get("groups") or {}).get("overall") or {}).get("balanced_accuracy") or {}
        t = f"{name}: per recording"
        if ba.get("value") is not None:
            t += f", BA {ba['value']:.2f} [{ba['low']:.2f}, {ba['high']:.2f}]"
        ax.set_title(t, fontsize=9)
        fig.tight_layout()
        path = Path(out_dir) / CONFUSION_PNG.format(model=name)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        out[name] = path
    return out
