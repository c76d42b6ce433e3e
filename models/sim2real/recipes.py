"""Which of two training recipes transfers to machines never seen?  Both scored on one synthetic target.

    python -m models.sim2real.recipes DATA_A DATA_B DATA_TARGET [--models logreg,forest,gboost] [--out FILE.json]

DATA_A / DATA_B: datasets of two training recipes (A the shipped one, B the candidate), DATA_TARGET
a dataset drawn apart from both (its own recipe and seed, e.g. ``datasets/unseen_loads.toml``:
docs/decisions/0053).  The feature models are trained on each recipe's train split with the
``make sim2real`` settings (:func:`models.sim2real.shift.load`: statically invisible spalls dropped,
:data:`models.sim2real.tracks.MIN_VISIBILITY`, selection on the validation split, hop and envelope
band of the track, the shipped input) and scored per recording (mean window probability, most
probable class; balanced accuracy) on

* ``target``: every recording of DATA_TARGET (no split of it is trained on), and
* ``a_test``: A's own test split,

over the healthy recordings plus the spalls visible under each recording's own loads (``visible``)
and over all recordings (``all``).  :func:`decide` is :func:`models.sim2real.crosscheck.decide` with
the target in place of B's own split: adopt B iff, averaged over the models, B - A is at least
:data:`models.sim2real.crosscheck.GAIN_NEW` on the target and at least ``-``:data:`LOSS_OLD
<models.sim2real.crosscheck.LOSS_OLD>` on A's test split, on the ``visible`` scores; beside each
mean difference its paired 95 % bootstrap interval over the recordings
(:func:`models.sim2real.crosscheck.paired_intervals`).  Reported, not deciding: the target's groups
of :func:`target_groups` (no preload / a preload; the outer spalls by position, each with every
healthy recording).  No real recording is read.
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import pandas as pd

from models.sim2real.crosscheck import GAIN_NEW, LOSS_OLD, MODELS, paired_intervals
from models.sim2real.crosscheck import decide as _crosscheck_decide
from models.sim2real.scoring import balanced_accuracy

#: Columns of the target read for the report groups.
GROUP_COLUMNS = ("axial_preload", "defect_angle")
#: Outer-spall positions of the report groups: name -> centres [deg] (the static load points to
#: 270 deg = 6:00, 90 deg = 12:00 is the top); a spall belongs to a position within 45 deg of a centre.
POSITIONS = {"6:00": (270.0,), "12:00": (90.0,), "3:00 / 9:00": (0.0, 180.0)}
SPLITS_SCORED = ("target", "a_test")
#: crosscheck's split names: "B" is the split the gain is measured on, "A" the one B may not lose on.
_AS_CROSSCHECK = {"target": "B", "a_test": "A"}


def decide(scores: dict, models=MODELS, gain: float = GAIN_NEW, loss: float = LOSS_OLD) -> dict:
    """``scores[(model, run, split)]`` = balanced accuracy (run 'A'/'B', split 'target'/'a_test') ->
    ``{"gain_on_target": …, "change_on_a_test": …, "adopt": bool}``, means over ``models``."""
    s = {(m, r, _AS_CROSSCHECK[sp]): v for (m, r, sp), v in scores.items()}
    d = _crosscheck_decide(s, models, gain, loss)
    return {"gain_on_target": d["gain_on_new"], "change_on_a_test": d["change_on_old"], "adopt": d["adopt"]}


def target_groups(meta: pd.DataFrame) -> dict:
    """Report groups of the target's recordings: name -> boolean mask over ``meta`` (columns
    ``fault``, ``axial_preload`` [N], ``defect_angle`` [rad]).  ``preload 0`` / ``preload > 0``: every
    recording of machines without / with an axial preload; ``outer @<position>``: the outer spalls
    within 45 deg of a :data:`POSITIONS` centre, with every healthy recording."""
    healthy = (meta["fault"].astype(str) == "healthy").to_numpy()
    outer = (meta["fault"].astype(str) == "outer").to_numpy()
    pre = pd.to_numeric(meta["axial_preload"], errors="coerce").fillna(0.0).to_numpy(float)
    ang = np.degrees(pd.to_numeric(meta["defect_angle"], errors="coerce").to_numpy(float)) % 360.0
    out = {"preload 0": pre <= 0.0, "preload > 0": pre > 0.0}
    for name, centres in POSITIONS.items():
        near = np.zeros(len(meta), bool)
        for c in centres:
            near |= np.abs((ang - c + 180.0) % 360.0 - 180.0) <= 45.0
        out[f"outer @{name}"] = healthy | (outer & near)
    return out


def _fit(W, meta, spec, classes, name):
    from models.artifacts import FeatureModel
    from models.classes import resolve_mode
    from models.sim2real.shift import _windows_subset
    from models.sim2real.tracks import ENVELOPE_BAND

    sets = {s: meta.index[meta["visible"].to_numpy() & (meta["split"] == s).to_numpy()]
            for s in ("train", "validation")}
    tr, va = (_windows_subset(W[s], ids) for s, ids in sets.items())
    model = FeatureModel(name, spec, classes, mode=resolve_mode(classes, None), envelope_band=ENVELOPE_BAND)
    return model.fit(tr, va, seed=0), {s: len(ids) for s, ids in sets.items()}


def _load(data_dir, progress, spec=None):
    from models.data import invisible_mask
    from models.sim2real.shift import load
    from models.sim2real.tracks import MIN_VISIBILITY

    W, meta, classes, spec = load(data_dir, list(GROUP_COLUMNS), progress, spec=spec)
    meta["visible"] = ~invisible_mask(meta["fault"], meta["fault_visibility"], float(MIN_VISIBILITY))
    return W, meta, classes, spec


def _scores(truth, preds, models) -> dict:
    """One scoring (``all`` or ``visible``): balanced accuracy per model, run and split, :func:`decide`'s
    verdict and the paired 95 % intervals of the two mean differences."""
    sc = {(n, r, sp): balanced_accuracy(truth[sp], preds[(n, r, sp)])
          for n in models for r in ("A", "B") for sp in SPLITS_SCORED}
    ci = paired_intervals({_AS_CROSSCHECK[sp]: truth[sp] for sp in SPLITS_SCORED},
                          {(n, r, _AS_CROSSCHECK[sp]): preds[(n, r, sp)]
                           for n in models for r in ("A", "B") for sp in SPLITS_SCORED}, models)
    return {"scores": {f"{n} {r} on {sp}": round(v, 4) for (n, r, sp), v in sc.items()}, **decide(sc, models),
            "intervals_95": {"gain_on_target": ci["gain_on_new"], "change_on_a_test": ci["change_on_old"]}}


def _group_report(meta_t, pred_t, models) -> dict:
    """The target's :func:`target_groups`: per group its size, the balanced accuracy and outer recall of
    each model and run (``pred_t[(model, run)]``: one prediction per target recording) and B - A."""
    truth = meta_t["fault"].astype(str).to_numpy()
    out = {}
    for g, mask in target_groups(meta_t).items():
        sc = {f"{n} {r}": balanced_accuracy(truth[mask], pred_t[(n, r)][mask]) for n in models for r in ("A", "B")}
        outer = mask & (truth != "healthy")
        recall = {f"{n} {r}": round(float(np.mean(pred_t[(n, r)][outer] != "healthy")), 4)
                  for n in models for r in ("A", "B")} if outer.any() else {}
        out[g] = {"recordings": int(mask.sum()), "outer": int(outer.sum()),
                  "scores": {k: round(v, 4) for k, v in sc.items()}, "outer_recall": recall,
                  "b_minus_a": round(float(np.mean([sc[f"{n} B"] - sc[f"{n} A"] for n in models])), 4)}
    return out


def run(data_a, data_b, data_target, models=MODELS, progress: bool = True) -> dict:
    """Train ``models`` on each recipe's dataset, score them on the target and on A's test split:
    per model, run and split the balanced accuracies, the mean B - A with its paired intervals,
    :func:`decide`'s verdict and the report groups (``visible`` and ``all``)."""
    from faultgen.errors import FaultgenError
    from models.sim2real.shift import _concat, _predict, _windows_subset
    from faultgen.io.dataset import SPLITS

    WA, meta_a, classes, spec = _load(data_a, progress)
    WB, meta_b, classes_b, _ = _load(data_b, progress, spec=spec)
    WT, meta_t, classes_t, _ = _load(data_target, progress, spec=spec)
    if list(classes_b) != list(classes) or list(classes_t) != list(classes):
        raise FaultgenError(f"the datasets' classes differ: {list(classes)}, {list(classes_b)}, {list(classes_t)}")
    a_test = meta_a.index[(meta_a["split"] == "test").to_numpy()]
    ev = {"target": _concat([WT[s] for s in SPLITS]), "a_test": _windows_subset(WA["test"], a_test)}
    scored = {"target": meta_t.loc[meta_t.index], "a_test": meta_a.loc[a_test]}
    keep = {(kind, sp): np.ones(len(m), bool) if kind == "all" else m["visible"].to_numpy()
            for sp, m in scored.items() for kind in ("all", "visible")}
    preds = {}  # (model, run, split) -> one prediction per scored recording
    trained = {}
    for name in models:
        for run_name, (W, meta) in (("A", (WA, meta_a)), ("B", (WB, meta_b))):
            if progress:
                print(f"[recipes] {name} {run_name}: fit", flush=True)
            model, trained[run_name] = _fit(W, meta, spec, classes, name)
            for sp, m in scored.items():
                preds[(name, run_name, sp)] = _predict(model, ev[sp], classes).loc[m.index].astype(str).to_numpy()
    out = {"data": {"A": str(data_a), "B": str(data_b), "target": str(data_target)}, "classes": list(classes),
           "models": list(models), "trained_recordings": trained,
           "scored_recordings": {f"{kind} {sp}": int(m.sum()) for (kind, sp), m in keep.items()}}
    for kind in ("all", "visible"):
        truth = {sp: m["fault"].astype(str).to_numpy()[keep[(kind, sp)]] for sp, m in scored.items()}
        out[kind] = _scores(truth, {k: p[keep[(kind, k[2])]] for k, p in preds.items()}, models)
    out["target_groups"] = _group_report(scored["target"], {(n, r): preds[(n, r, "target")]
                                                            for n in models for r in ("A", "B")}, models)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name in ("data_a", "data_b", "data_target"):
        p.add_argument(name)
    p.add_argument("--models", default=",".join(MODELS))
    p.add_argument("--out", default=None, help="write the result as JSON here")
    a = p.parse_args(argv)
    result = run(a.data_a, a.data_b, a.data_target, tuple(a.models.split(",")))
    for kind in ("all", "visible"):
        r, ci = result[kind], result[kind]["intervals_95"]
        print(f"{kind}: B - A on the target {r['gain_on_target']:+.3f} [{ci['gain_on_target'][0]:+.3f}, "
              f"{ci['gain_on_target'][1]:+.3f}] (>= +{GAIN_NEW}), on A's test {r['change_on_a_test']:+.3f} "
              f"[{ci['change_on_a_test'][0]:+.3f}, {ci['change_on_a_test'][1]:+.3f}] (>= -{LOSS_OLD}) -> "
              f"{'adopt' if r['adopt'] else 'reject'}")
    for g, r in result["target_groups"].items():
        print(f"target {g} ({r['recordings']} recordings, {r['outer']} outer): B - A {r['b_minus_a']:+.3f}")
    print("decision (visible):", "adopt" if result["visible"]["adopt"] else "reject")
    if a.out:
        from faultgen.io.parquet import write_json_atomic

        write_json_atomic(a.out, result)
    else:
        print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
