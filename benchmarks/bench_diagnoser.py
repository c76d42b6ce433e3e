"""The untrained expert's family scores as a real-data evaluation takes them (the feature models'
expert features, a trained envelope diagnoser, the untrained expert, on one window stack), this
tree against a baseline commit in alternating subprocesses, best of ``--repeat``; and whether both
trees give the same outputs (a digest of the features and both diagnosers' probabilities).

    .venv/bin/python benchmarks/bench_diagnoser.py [--windows 300] [--repeat 2] [--baseline 3c044db]

The default baseline is the commit before ``peak_near`` sliced each row's bins and the family
scores were remembered per window and settings (decision 0060).
"""
from __future__ import annotations

import argparse

import baseline as bl

#: The commit before the family-score speed-ups (docs/results.md).
DIAGNOSER_BASELINE = "3c044db"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--windows", type=int, default=300, help="8192-sample windows")
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--baseline", default=DIAGNOSER_BASELINE)
    a = p.parse_args(argv)
    trees = {"baseline": bl.checkout(a.baseline), "this tree": bl.ROOT}
    res = bl.best_of(trees, "_diagnoser_timing.py", (a.windows,), a.repeat, "diagnoser_s")
    b, c = res["baseline"]["diagnoser_s"], res["this tree"]["diagnoser_s"]
    print(f"expert features + envelope diagnoser + expert of {a.windows} windows of 8192 samples: baseline "
          f"{a.baseline} {b:.2f} s, this tree {c:.2f} s: {b / c:.2f}x (alternating subprocesses, best of {a.repeat})")
    print(f"same outputs as the baseline: {res['baseline']['sha256'] == res['this tree']['sha256']}")


if __name__ == "__main__":
    main()
