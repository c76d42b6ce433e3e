"""The adoption rule for a recipe change, decided on synthetic data only (docs/realdata.md).

    python -m models.sim2real.crosscheck RUN_A RUN_B DATA_A DATA_B [--models logreg,forest,gboost]

RUN_A / DATA_A: a ``make sim2real`` run (one task of one track, e.g.
``runs/sim2real/zero_shot/4class``) and the dataset it was trained on, without the change; RUN_B /
DATA_B: the same with it.  Every model of both runs predicts every recording of both test splits;
the score is the per-recording balanced accuracy over all recordings and over the healthy ones plus
the statically visible spalls (``fault_visibility`` >= :data:`models.sim2real.tracks.MIN_VISIBILITY`).
:func:`decide`: adopt iff, averaged over the models, B beats A by at least :data:`GAIN_NEW` on B's
split and loses at most :data:`LOSS_OLD` on A's -- on both scores.  No real recording is read.
Beside each mean difference, :func:`paired_intervals` gives its 95 % bootstrap interval over the
test recordings (the same stratified resamples for both runs and every model): a difference
inside an interval that spans zero is within the split's sampling noise.
"""
from __future__ import annotations

import argparse
import glob
import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from models.sim2real.scoring import LEVEL, N_BOOT, SEED, balanced_accuracy, bootstrap_indices, resampled_balanced_accuracy

#: B must beat A on B's own test split by this much (mean over the models).
GAIN_NEW = 0.01
#: B may lose at most this much against A on A's test split (mean over the models).
LOSS_OLD = 0.02
MODELS = ("logreg", "forest", "gboost")


def decide(scores: dict, models=MODELS, gain_new: float = GAIN_NEW, loss_old: float = LOSS_OLD) -> dict:
    """``scores[(model, run, split)]`` = balanced accuracy (run 'A'/'B', split 'A'/'B') ->
    ``{"gain_on_new": …, "change_on_old": …, "adopt": bool}``, means over ``models``."""
    gain = float(np.mean([scores[(m, "B", "B")] - scores[(m, "A", "B")] for m in models]))
    old = float(np.mean([scores[(m, "B", "A")] - scores[(m, "A", "A")] for m in models]))
    return {"gain_on_new": gain, "change_on_old": old, "adopt": bool(gain >= gain_new and old >= -loss_old)}


def _test_labels(data_dir) -> pd.DataFrame:
    files = sorted(glob.glob(f"{data_dir}/data/test-*.parquet"))
    return pd.concat([pq.read_table(f, columns=["recording_id", "fault", "fault_visibility"]).to_pandas()
                      for f in files]).set_index("recording_id"), files


def paired_intervals(truth: dict, predictions: dict, models=MODELS, n_boot: int = N_BOOT, seed: int = SEED,
                     level: float = LEVEL) -> dict:
    """95 % bootstrap intervals of :func:`decide`'s two mean differences.

    ``truth[split]``: the true classes of that test split's recordings; ``predictions[(model, run,
    split)]``: the predicted classes, aligned.  Each split's recordings are resampled (stratified by
    class, :func:`models.sim2real.scoring.bootstrap_indices`) and every run and model is scored on
    the same resamples, so the interval is that of the paired difference.  Returns
    ``{"gain_on_new": (low, high), "change_on_old": (low, high)}``."""
    a = (1.0 - level) / 2.0
    out = {}
    for name, split in (("gain_on_new", "B"), ("change_on_old", "A")):
        y = np.asarray(truth[split])
        idx = bootstrap_indices(y, n_boot, seed)
        diff = np.mean([resampled_balanced_accuracy(y, np.asarray(predictions[(m, "B", split)]), idx)
                        - resampled_balanced_accuracy(y, np.asarray(predictions[(m, "A", split)]), idx)
                        for m in models], axis=0)
        lo, hi = np.quantile(diff, [a, 1.0 - a])
        out[name] = (float(lo), float(hi))
    return out


def scores(run_a, run_b, data_a, data_b, models=MODELS) -> dict:
    """``{"all": scores, "visible": scores}`` in :func:`decide`'s form, and under ``"intervals"``
    the :func:`paired_intervals` of each."""
    from models.sim2real.tracks import MIN_VISIBILITY
    from models.train import predict

    out = {"all": {}, "visible": {}}
    truth, preds = {"all": {}, "visible": {}}, {"all": {}, "visible": {}}
    for split, data in (("A", data_a), ("B", data_b)):
        labels, files = _test_labels(data)
        keep = ((labels.fault == "healthy") | (labels.fault_visibility >= MIN_VISIBILITY)).to_numpy()
        truth["all"][split], truth["visible"][split] = labels.fault.to_numpy(), labels.fault.to_numpy()[keep]
        for m in models:
            for run, run_dir in (("A", run_a), ("B", run_b)):
                pred = pd.concat([predict(f"{run_dir}/{m}", f) for f in files]).set_index("recording_id")
                p = labels.join(pred["prediction"]).prediction.to_numpy()
                preds["all"][(m, run, split)], preds["visible"][(m, run, split)] = p, p[keep]
    for kind in out:
        for key, p in preds[kind].items():
            out[kind][key] = balanced_accuracy(truth[kind][key[2]], p)
    out["intervals"] = {kind: paired_intervals(truth[kind], preds[kind], models) for kind in preds}
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name in ("run_a", "run_b", "data_a", "data_b"):
        p.add_argument(name)
    p.add_argument("--models", default=",".join(MODELS))
    a = p.parse_args(argv)
    models = tuple(a.models.split(","))
    s = scores(a.run_a, a.run_b, a.data_a, a.data_b, models)
    intervals = s.pop("intervals")
    result = {}
    for kind, sc in s.items():
        ci = intervals[kind]
        result[kind] = {"scores": {f"{m} {r} on {t}": round(v, 3) for (m, r, t), v in sc.items()},
                        **decide(sc, models), "intervals_95": {k: [round(x, 3) for x in v] for k, v in ci.items()}}
        r = result[kind]
        print(f"{kind}: B - A on B's split {r['gain_on_new']:+.3f} [{ci['gain_on_new'][0]:+.3f}, "
              f"{ci['gain_on_new'][1]:+.3f}] (>= +{GAIN_NEW}), on A's {r['change_on_old']:+.3f} "
              f"[{ci['change_on_old'][0]:+.3f}, {ci['change_on_old'][1]:+.3f}] (>= -{LOSS_OLD}) -> "
              f"{'adopt' if r['adopt'] else 'reject'}")
    adopt = all(r["adopt"] for r in result.values())
    print("decision:", "adopt" if adopt else "reject")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
