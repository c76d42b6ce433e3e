"""Generation throughput (1 vs 2 jobs), end to end against the baseline commit, and DataLoader
throughput (0 vs 2 workers).

    .venv/bin/python benchmarks/bench_generate.py [--recordings 64] [--e2e 200] [--scaling 200] [--baseline 77a5289]
        [--repeat 3] [--jobs 1,2]

End to end: ``generate`` of the first ``--e2e`` recordings of the baseline commit's sim2real recipe
(the same work for both; this tree's recipe adds background components, timed on its own after),
this tree and the baseline commit in alternating subprocesses (process start-up, numba cache load, equilibrium,
integration, measurement chain, decimation, Parquet), simulated seconds per wall second with each
``--jobs`` count (goal: >= 2x the baseline), best of ``--repeat``, with the CPU seconds of the main
process (all of the work with one job), and whether 1 and 2 jobs give the same shard bytes.  Scaling:
this tree, ``--scaling`` sim2real recordings, 1 vs 2 jobs (goal: >= 1.8x).
"""
from __future__ import annotations

import argparse
import resource
import shutil
import tempfile
import time
from pathlib import Path

from faultgen.dataset.generate import generate
from faultgen.dataset.recipe import Recipe


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--recordings", type=int, default=64)
    p.add_argument("--e2e", type=int, default=200, help="sim2real recordings for the baseline comparison (0: skip)")
    p.add_argument("--scaling", type=int, default=200, help="sim2real recordings for 1 vs 2 jobs (0: skip)")
    p.add_argument("--baseline", default=None, help="commit to compare with (default: baseline.DEFAULT_BASELINE)")
    p.add_argument("--repeat", type=int, default=3, help="alternating runs of each tree per job count (best kept)")
    p.add_argument("--jobs", default="1,2", help="job counts of the end-to-end comparison, comma-separated")
    a = p.parse_args(argv)
    job_counts = [int(j) for j in a.jobs.split(",")]
    import baseline as bl

    if a.e2e:
        commit = a.baseline or bl.DEFAULT_BASELINE
        trees = {"baseline": bl.checkout(commit), "this tree": bl.ROOT}
        # the same work on both trees: the baseline's sim2real recipe (this tree's recipe adds
        # background components that the baseline cannot simulate)
        same_recipe = str(trees["baseline"] / "datasets" / "sim2real.toml")
        for name, path in trees.items():  # build / load each tree's numba cache outside the timings
            bl.run(path, "_gen_timing.py", same_recipe, 2, 1)
        res = {jobs: bl.best_of(trees, "_gen_timing.py", (same_recipe, a.e2e, jobs), a.repeat, "wall_s")
               for jobs in job_counts}
        for jobs in job_counts:
            b, c = res[jobs]["baseline"], res[jobs]["this tree"]
            print(f"sim2real recipe of {commit}, {a.e2e} recordings, jobs={jobs}: baseline {b['sim_s_per_wall_s']:.2f} "
                  f"simulated s per wall s ({b['wall_s']:.2f} wall s, {b['cpu_s']:.2f} CPU s of the main process), "
                  f"this tree {c['sim_s_per_wall_s']:.2f} ({c['wall_s']:.2f} wall s, {c['cpu_s']:.2f} CPU s): "
                  f"{c['sim_s_per_wall_s'] / b['sim_s_per_wall_s']:.2f}x wall, {b['cpu_s'] / c['cpu_s']:.2f}x CPU "
                  f"(alternating subprocesses, best of {a.repeat})")
        top = job_counts[-1]
        print(f"GOAL end-to-end sim2real >= 2x baseline: "
              f"{res[top]['this tree']['sim_s_per_wall_s'] / res[top]['baseline']['sim_s_per_wall_s']:.2f}x with {top} job(s)")
        if 1 in res and 2 in res:
            print(f"same shard bytes with 1 and 2 jobs: {res[1]['this tree']['sha256'] == res[2]['this tree']['sha256']}")
        now = bl.run(bl.ROOT, "_gen_timing.py", "sim2real", a.e2e, top)
        print(f"this tree's own sim2real recipe (fault elsewhere, comb jitter), {a.e2e} recordings, jobs={top}: "
              f"{now['sim_s_per_wall_s']:.2f} simulated s per wall s")
    if a.scaling:
        r1, r2 = {}, {}
        for _ in range(2):  # alternating, best of 2: the machine's load drifts between runs
            for jobs, best in ((1, r1), (2, r2)):
                r = bl.run(bl.ROOT, "_gen_timing.py", "sim2real", a.scaling, jobs)
                if not best or r["wall_s"] < best["wall_s"]:
                    best.update(r)
        print(f"GOAL scaling, sim2real {a.scaling} recordings: 1 job {r1['wall_s']:.1f} s, 2 jobs {r2['wall_s']:.1f} s: "
              f"{r1['wall_s'] / r2['wall_s']:.2f}x (goal 1.8x; alternating, best of 2); "
              f"same bytes: {r1['sha256'] == r2['sha256']}")
    if not a.recordings:
        return
    recipe = Recipe.load(Path(__file__).resolve().parents[1] / "datasets" / "default.toml").with_overrides(
        recordings=a.recordings)
    tmp = Path(tempfile.mkdtemp())
    try:
        res = {}
        for jobs in (1, 2):
            t0 = time.perf_counter()
            m = generate(recipe, tmp / f"j{jobs}", jobs=jobs, progress=False, make_card=False)
            wall = time.perf_counter() - t0
            g = m["generation"]
            res[jobs] = wall
            print(f"jobs={jobs}: {a.recordings / wall:.2f} recordings/s, {g['simulated_s'] / wall:.2f} simulated s "
                  f"per wall s, fraction of worker time outside the simulator {g['fraction_outside_simulation']:.1%}")
        print(f"scaling 1 -> 2 jobs: {res[1] / res[2]:.2f}x")
        import torch
        from torch.utils.data import DataLoader

        from faultgen.dataset.loader import ShardDataset

        ds = ShardDataset(tmp / "j1", "train", window=2048, hop=1024)
        for workers in (0, 2):
            t0 = time.perf_counter()
            n = 0
            for xb, _ in DataLoader(ds, batch_size=64, num_workers=workers, shuffle=True):
                n += xb.shape[0]
            wall = time.perf_counter() - t0
            mb = n * xb.shape[1] * xb.shape[2] * 4 / 1e6
            print(f"DataLoader num_workers={workers}: {n / wall:.0f} windows/s, {mb / wall:.1f} MB/s (shuffled, "
                  f"{n} windows of {xb.shape[1]}x{xb.shape[2]})")
        print(f"peak resident memory of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB"
              f" (torch {torch.__version__})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
