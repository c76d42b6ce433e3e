"""DataLoader throughput and peak memory over an existing dataset (2 shuffled epochs, 2 workers).

    .venv/bin/python benchmarks/bench_dataloader.py datasets/sim2real accel

Memory stays bounded by design: each process keeps at most ShardDataset.CACHE_GROUPS decoded
recordings, whatever the dataset size.
"""
import resource
import sys
import time

from torch.utils.data import DataLoader

from faultgen.dataset.loader import ShardDataset


def main(root="datasets/default", channel="ay"):
    ds = ShardDataset(root, "train", window=2048, hop=2048, channels=[channel])
    t0, n, nbytes = time.perf_counter(), 0, 0
    for _ in range(2):
        for xb, _ in DataLoader(ds, batch_size=128, shuffle=True, num_workers=2):
            n += xb.shape[0]
            nbytes += xb.numel() * 4
    wall = time.perf_counter() - t0
    print(f"{root}: {len(ds)} windows per epoch; {n / wall:.0f} windows/s, {nbytes / wall / 1e6:.1f} MB/s over "
          f"2 shuffled epochs; peak RSS main {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024} MiB, "
          f"largest worker {resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss // 1024} MiB")


if __name__ == "__main__":
    main(*sys.argv[1:])
