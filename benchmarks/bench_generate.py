"""Generation throughput (1 vs 2 jobs) and DataLoader throughput (0 vs 2 workers).

    .venv/bin/python benchmarks/bench_generate.py [--recordings 64]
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
    a = p.parse_args(argv)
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
