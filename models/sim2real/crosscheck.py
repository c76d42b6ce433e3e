"""The adoption rule for a recipe change, decided on synthetic data only (docs/realdata.md).

    python -m models.sim2real.crosscheck RUN_A RUN_B DATA_A DATA_B [--models logreg,forest,gboost]

RUN_A / DATA_A: a ``make sim2real`` run (one task of one track, e.g.
``runs/sim2real/zero_shot/4class``) and the dataset it was trained on, without the change; RUN_B /
DATA_B: the same with it.  Every model of both runs predicts every recording of both test splits;
the score is the per-recording balanced accuracy over all recordings and over the healthy ones plus
the statically visible spalls (``fault_visibility`` >= :data:`models.sim2real.tracks.MIN_VISIBILITY`).
:func:`decide`: adopt iff, averaged over the models, B beats A by at least :data:`GAIN_NEW` on B's
split and loses at most :data:`LOSS_OLD` on A's -- on both scores.  No real recording is read.
"""
from __future__ import annotations

import argparse
import glob
import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

#: B must beat A on B's own test split by this much (mean over the models).
GAIN_NEW = 0.01
#: B may lose at most this much against A on A's test split (mean over the models).
LOSS_OLD = 0.02
MODELS = ("logreg", "forest", "gboost")


def balanced_accuracy(y, p) -> float:
    """Mean over the true classes present of the share predicted right."""
    y, p = np.asarray(y), np.asarray(p)
    return float(np.mean([np.mean(p[y == c] == c) for c in np.unique(y)]))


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


def scores(run_a, run_b, data_a, data_b, models=MODELS) -> dict:
    """``{"all": scores, "visible": scores}`` in :func:`decide`'s form."""
    from models.sim2real.tracks import MIN_VISIBILITY
    from models.train import predict

    out = {"all": {}, "visible": {}}
    for split, data in (("A", data_a), ("B", data_b)):
        labels, files = _test_labels(data)
        keep = (labels.fault == "healthy") | (labels.fault_visibility >= MIN_VISIBILITY)
        for m in models:
            for run, run_dir in (("A", run_a), ("B", run_b)):
                pred = pd.concat([predict(f"{run_dir}/{m}", f) for f in files]).set_index("recording_id")
                j = labels.join(pred["prediction"])
                out["all"][(m, run, split)] = balanced_accuracy(j.fault, j.prediction)
                out["visible"][(m, run, split)] = balanced_accuracy(j.fault[keep], j.prediction[keep])
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name in ("run_a", "run_b", "data_a", "data_b"):
        p.add_argument(name)
    p.add_argument("--models", default=",".join(MODELS))
    a = p.parse_args(argv)
    models = tuple(a.models.split(","))
    s = scores(a.run_a, a.run_b, a.data_a, a.data_b, models)
    result = {}
    for kind, sc in s.items():
        result[kind] = {"scores": {f"{m} {r} on {t}": round(v, 3) for (m, r, t), v in sc.items()},
                        **decide(sc, models)}
        print(f"{kind}: B - A on B's split {result[kind]['gain_on_new']:+.3f} (>= +{GAIN_NEW}), on A's "
              f"{result[kind]['change_on_old']:+.3f} (>= -{LOSS_OLD}) -> {'adopt' if result[kind]['adopt'] else 'reject'}")
    adopt = all(r["adopt"] for r in result.values())
    print("decision:", "adopt" if adopt else "reject")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
