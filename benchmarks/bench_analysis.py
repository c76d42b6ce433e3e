"""Real-data evaluation hot spots (fast kurtogram, bootstrap intervals), this tree against a
baseline commit in alternating subprocesses, best of ``--repeat``; and whether both trees give the
same outputs (digests of every kurtogram map and band, and of every group's intervals).

    .venv/bin/python benchmarks/bench_analysis.py [--windows 400] [--recordings 43] [--time-windows 8000]
                                                  [--baseline e2e3d6f]

The default baseline is the commit before the kurtogram's bands of one width were transformed in one
2-D inverse FFT with a cached taper and the bootstrap scored every resample at once; its time features
are computed on the whole window stack at once (before they were computed in blocks of windows).
"""
from __future__ import annotations

import argparse

import baseline as bl

#: The commit before the analysis speed-ups (docs/results.md).
ANALYSIS_BASELINE = "e2e3d6f"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--windows", type=int, default=400, help="8192-sample windows for the kurtogram")
    p.add_argument("--recordings", type=int, default=43, help="recordings scored with bootstrap intervals")
    p.add_argument("--time-windows", type=int, default=8000, help="4096-sample windows for the time features")
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--baseline", default=ANALYSIS_BASELINE)
    a = p.parse_args(argv)
    trees = {"baseline": bl.checkout(a.baseline), "this tree": bl.ROOT}
    args = (a.windows, a.recordings, a.time_windows)
    keys = ("kurtogram_s", "bootstrap_s", "time_features_s")
    res = {k: bl.best_of(trees, "_analysis_timing.py", args, a.repeat, k) for k in keys}
    for key, what in (("kurtogram_s", f"fast kurtogram of {a.windows} windows of 8192 samples"),
                      ("bootstrap_s", f"bootstrap intervals of {a.recordings} recordings in every group"),
                      ("time_features_s", f"time features of {a.time_windows} windows of 4096 samples")):
        b, c = res[key]["baseline"][key], res[key]["this tree"][key]
        print(f"{what}: baseline {a.baseline} {b:.2f} s, this tree {c:.2f} s: {b / c:.1f}x "
              f"(alternating subprocesses, best of {a.repeat})")
    for key in ("kurtogram_sha256", "bootstrap_sha256", "time_features_sha256"):
        same = res["kurtogram_s"]["baseline"][key] == res["kurtogram_s"]["this tree"][key]
        print(f"same {key[:-len('_sha256')].replace('_', ' ')} outputs as the baseline: {same}")


if __name__ == "__main__":
    main()
