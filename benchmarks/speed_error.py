"""Report: how the trained models degrade when the given shaft speed is wrong.

Every model and input of faultgen reads the bearing's lines at (characteristic order) x (the
recording's ``rpm``), so a speed error of e moves every expected line by e relative to the real
one: a tachometer-less user who types the nominal speed (an induction motor slips 1–4 % below
synchronous speed) feeds exactly that.  This script scores the saved models of a run on the
synthetic test split of their dataset with the ``rpm`` of every window multiplied by each factor
(the signals unchanged), per recording, on the healthy recordings and the statically visible
spalls (``fault_visibility`` >= 0.05; the ones a model can be asked to find).

Run: ``.venv/bin/python benchmarks/speed_error.py runs/sim2real/zero_shot/binary datasets/sim2real``
(``--factors 0.97,0.98,0.99,1,1.01,1.02,1.03``, ``--models logreg,forest,gboost,cnn,envelope``,
``--refine-speed [MAX_ERROR]``, ``--plot PNG``).  Prints one Markdown table: balanced accuracy per recording for
each model and factor.  With ``--refine-speed`` a second table: the same with the shaft speed read
from each recording's spectrum first (:func:`models.data.refine_speed`; the given rpm and the
characteristic frequencies both x factor, as a user's would be), and how close the read speed came to
the simulated one.  ``--plot`` draws the same numbers: balanced accuracy against the speed factor,
one line per model, given (solid) and read (dashed) speed.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from models.artifacts import load_model
from models.data import FREQ_COLUMNS, RowBatch, read_split, refine_speed
from models.metrics import evaluate_probabilities
from models.sim2real.crosscheck import balanced_accuracy
from models.sim2real.tracks import MIN_VISIBILITY
from models.windows import make_windows


def balanced_accuracy_visible(rec) -> float:
    """Per-recording balanced accuracy over healthy recordings and visible spalls."""
    keep = (rec["fault"] == "healthy") | (rec["fault_visibility"] >= MIN_VISIBILITY)
    return balanced_accuracy(rec["fault"][keep], rec["prediction"][keep])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path, help="training run folder (runs/NAME with one folder per model)")
    p.add_argument("data", type=Path, help="the dataset the run was trained on (its test split is scored)")
    p.add_argument("--factors", default="0.97,0.98,0.99,1,1.01,1.02,1.03",
                   help="multipliers of the given rpm (comma-separated)")
    p.add_argument("--models", default="logreg,forest,gboost,cnn,envelope")
    p.add_argument("--refine-speed", nargs="?", type=float, const=0.05, default=None, metavar="MAX_ERROR",
                   help="also score with the shaft speed read from each recording (search +-MAX_ERROR)")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG", help="write the tables as a figure")
    a = p.parse_args(argv)
    factors = [float(f) for f in a.factors.split(",")]
    names = [n for n in a.models.split(",") if (a.run / n / "config.json").is_file()]
    if not names:
        print(f"speed_error: no saved model of {a.models} under {a.run}", file=sys.stderr)
        return 2
    models = {n: load_model(a.run / n) for n in names}
    spec = models[names[0]].spec
    batch = read_split(a.data, "test", spec.channel)
    base = make_windows(batch, spec, require_labels=True, classes=models[names[0]].classes)
    if "fault_visibility" not in base.recordings:
        print("speed_error: the test split has no fault_visibility column", file=sys.stderr)
        return 2
    vis = base.recordings.set_index("recording_id")["fault_visibility"]
    scores = {n: [] for n in names}
    for f in factors:
        _score(models, dataclasses.replace(base, rpm=base.rpm * f, cache={}), vis, scores)
    print(f"run `{a.run}`, test split of `{a.data}` ({base.recordings.shape[0]} recordings; healthy + "
          f"visible spalls), per-recording balanced accuracy with the given rpm x factor:\n")
    _table(names, factors, scores)
    given = scores
    if a.refine_speed is None:
        if a.plot:
            _plot(a.plot, names, factors, given, None, a.run)
        return 0
    scores = {n: [] for n in names}
    errors = []
    for f in factors:
        b = refine_speed(_given(batch, f), a.refine_speed)
        off = np.abs(b.meta["rpm"] / batch.meta["rpm"] - 1)
        errors.append((float(np.median(off)), float(b.meta["speed_refined"].mean()), float(np.mean(off > 0.01))))
        _score(models, make_windows(b, spec, require_labels=True, classes=models[names[0]].classes), vis, scores)
    print(f"\nthe same with the shaft speed read from each recording first (--refine-speed {a.refine_speed:g}):\n")
    _table(names, factors, scores)
    print("| read speed: median abs. error | " + " | ".join(f"{100 * e[0]:.2f} %" for e in errors) + " |")
    print("| share of recordings refined | " + " | ".join(f"{e[1]:.2f}" for e in errors) + " |")
    print("| share more than 1 % off | " + " | ".join(f"{e[2]:.3f}" for e in errors) + " |")
    if a.plot:
        _plot(a.plot, names, factors, given, scores, a.run)
    return 0


def _score(models, windows, vis, scores):
    """Append each model's :func:`balanced_accuracy_visible` on ``windows`` to ``scores[name]``."""
    for n, m in models.items():
        _, rec, _ = evaluate_probabilities(windows, m.predict_proba(windows), None, m.kinds)
        rec = rec.copy()
        rec["fault_visibility"] = rec["recording_id"].map(vis).fillna(0.0)
        scores[n].append(balanced_accuracy_visible(rec))


def _plot(path, names, factors, given, read, run):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for k, n in enumerate(names):
        c = f"C{k}"
        ax.plot(factors, given[n], "-o", color=c, label=f"{n}, given rpm")
        if read is not None:
            ax.plot(factors, read[n], "--s", color=c, label=f"{n}, speed read from the record")
    ax.set_xlabel("given rpm / simulated rpm")
    ax.set_ylabel("balanced accuracy per recording\n(healthy + visible spalls)")
    ax.set_title(f"{run}: synthetic test split", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"\nwrote {path}")


def _table(names, factors, scores):
    print("| model | " + " | ".join(f"x {f:g}" for f in factors) + " |")
    print("|---|" + "---|" * len(factors))
    for n in names:
        print(f"| {n} | " + " | ".join(f"{v:.2f}" for v in scores[n]) + " |")


def _given(batch, factor) -> RowBatch:
    """``batch`` as a user with the speed wrong by ``factor`` would give it: rpm and every
    characteristic frequency x factor."""
    meta = batch.meta.copy()
    for c in ("rpm", *FREQ_COLUMNS):
        if c in meta:
            meta[c] = meta[c] * factor
    return RowBatch(meta, batch.signals, batch.channel)


if __name__ == "__main__":
    raise SystemExit(main())
