"""How much the output of a recipe changed against a baseline commit (same seed, same recipe).

    .venv/bin/python benchmarks/output_change.py [--recipe default] [--recordings 32] [--baseline 77a5289]

Generates the first N recordings of ``datasets/RECIPE.toml`` with the baseline commit and with
this tree, and prints per channel the largest difference over all samples and recordings relative
to that recording's signal range (max |new - old| / ptp(old)), its median over recordings, and
whether the bytes are equal; as the yardstick, the same for the baseline at the recipe's rtol
against the baseline at rtol / 10 (the integration error).  Per recording (decision 0057): a
recording is settled where its yardstick is at most ``SETTLED`` of its range, else sensitive; per
channel it prints the settled recordings whose change exceeds their yardstick, the sensitive ones
whose change exceeds twice theirs, and the median over recordings of change / yardstick.

``--ulp`` (decision 0061) adds a fourth run: the baseline with every component of its static
equilibrium moved one ulp away from zero (the smallest change of the start state).  Per channel it
prints the median of change against the median of that *ulp change*, and the recordings whose
change exceeds 2 × max(integration error, ulp change).
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

import baseline as bl

#: A recording's yardstick (max |rtol/10 - rtol| / ptp) at most this: settled, else sensitive.
SETTLED = 1e-2


def load(folder: Path, channels):
    rows = {}
    for f in sorted((folder / "data").glob("*.parquet")):
        t = pq.read_table(f, columns=["recording_index", *channels]).to_pydict()
        for i, k in enumerate(t["recording_index"]):
            rows[k] = {c: np.asarray(t[c][i], dtype=np.float64) for c in channels}
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--recipe", default="default")
    p.add_argument("--recordings", type=int, default=32)
    p.add_argument("--baseline", default=bl.DEFAULT_BASELINE)
    p.add_argument("--ulp", action="store_true", help="also run the baseline with its start state moved by one ulp")
    a = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        outs = {}
        base = bl.checkout(a.baseline)
        runs = [("baseline", base, ()), ("this tree", bl.ROOT, ()), ("baseline rtol/10", base, (0.1,))]
        if a.ulp:
            runs.append(("baseline ulp", base, (1.0, "ulp")))
        for name, tree, extra in runs:
            outs[name] = Path(d) / name.replace(" ", "_").replace("/", "_")
            r = bl.run(tree, "_gen_signals.py", a.recipe, a.recordings, outs[name], *extra)
        channels = r["channels"]
        old, new, tight = (load(outs[k], channels) for k in ("baseline", "this tree", "baseline rtol/10"))
        moved = load(outs["baseline ulp"], channels) if a.ulp else None
    res = {}
    for c in channels:
        rel = [float(np.max(np.abs(new[k][c] - old[k][c])) / np.ptp(old[k][c])) for k in sorted(old)]
        ref = [float(np.max(np.abs(tight[k][c] - old[k][c])) / np.ptp(old[k][c])) for k in sorted(old)]
        same = all(np.array_equal(new[k][c], old[k][c]) for k in old)
        rel_a, ref_a = np.array(rel), np.array(ref)
        settled = ref_a <= SETTLED
        over_settled = int(np.sum(settled & (rel_a > ref_a)))
        over_sensitive = int(np.sum(~settled & (rel_a > 2.0 * ref_a)))
        ratio = float(np.median(rel_a / np.where(ref_a > 0, ref_a, np.inf))) if not same else 0.0
        res[c] = {"max": max(rel), "median": float(np.median(rel)), "identical": same,
                  "rtol_max": max(ref), "rtol_median": float(np.median(ref)),
                  "settled": int(settled.sum()), "sensitive": int((~settled).sum()),
                  "settled_above_yardstick": over_settled, "sensitive_above_twice_yardstick": over_sensitive,
                  "median_change_over_yardstick": ratio}
        if moved is not None:
            ulp = np.array([float(np.max(np.abs(moved[k][c] - old[k][c])) / np.ptp(old[k][c])) for k in sorted(old)])
            above = int(np.sum(rel_a > 2.0 * np.maximum(ref_a, ulp)))
            res[c].update({"ulp_max": float(ulp.max()), "ulp_median": float(np.median(ulp)),
                           "above_twice_max_yardstick_ulp": above})
            print(f"  {c}: one-ulp start state: median {np.median(ulp):.2e} (change's median {np.median(rel):.2e}), "
                  f"max {ulp.max():.2e}; recordings whose change exceeds 2 x max(integration error, ulp change): {above}")
        print(f"{a.recipe}, {len(old)} recordings, channel {c}: max |new - old| / ptp(old) {max(rel):.2e}, "
              f"median over recordings {np.median(rel):.2e}, bytes identical: {same}; baseline rtol vs rtol/10: "
              f"max {max(ref):.2e}, median {np.median(ref):.2e}; per recording: {int(settled.sum())} settled "
              f"({over_settled} above their yardstick), {int((~settled).sum())} sensitive ({over_sensitive} above "
              f"twice theirs), median change / yardstick {ratio:.2e}")
    print(json.dumps(res))


if __name__ == "__main__":
    main()
