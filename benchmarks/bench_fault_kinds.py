"""Cost of each fault kind per simulated second (numba adaptive Dormand–Prince, rtol 1e-6).

    .venv/bin/python benchmarks/bench_fault_kinds.py [--sim 0.5] [--repeat 3]

Times ``integrate`` (process CPU time, best of --repeat) for healthy, each single kind and the
combined fault, on the `paper` bearing at 1500 rpm and the CWRU 6205-2RS at 1797 rpm, default
spall sizes (1 mm x 0.2 mm); prints wall-s per sim-s, accepted/rejected steps and the number
of defect events the steps are clipped at.  Writes benchmarks/results/fault_kinds.json.
"""
from __future__ import annotations

import argparse
import json
import os
import time

from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import build_system, defect_events, integrate

FAULTS = ("healthy", "outer", "inner", "ball", "cage", "ball+inner+outer", "ball+cage+inner+outer")
RIGS = (("paper", 1500.0), ("6205-2RS", 1797.0))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sim", type=float, default=0.5, help="simulated seconds per timing")
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args(argv)
    T, fs = a.sim, 40000.0
    rows = []
    print(f"{'bearing':9s} {'fault':18s} {'wall-s/sim-s':>12s} {'steps':>7s} {'rejected':>8s} {'events':>7s}")
    for bearing, rpm in RIGS:
        for fault in FAULTS:
            sc = Scenario(fault=fault, bearing=bearing, rpm=rpm, settle_time=0.0, duration=T)
            sysa = build_system(sc)
            integrate(sysa, sc, t_start=0.0, t_stop=0.01, fs_int=fs)  # compile / load the cache
            best = float("inf")
            for _ in range(a.repeat):
                t0 = time.process_time()
                r = integrate(sysa, sc, t_start=0.0, t_stop=T, fs_int=fs)
                best = min(best, time.process_time() - t0)
            n_ev = int(defect_events(sysa, 0.0, T).size)
            rows.append({"bearing": bearing, "rpm": rpm, "fault": fault, "wall_per_sim_s": best / T,
                         "steps": int(r.steps), "rejected": int(r.rejected), "events": n_ev})
            print(f"{bearing:9s} {fault:18s} {best / T:12.4f} {r.steps:7d} {r.rejected:8d} {n_ev:7d}", flush=True)
    os.makedirs("benchmarks/results", exist_ok=True)
    with open("benchmarks/results/fault_kinds.json", "w") as f:
        json.dump({"sim_seconds": T, "rows": rows}, f, indent=2)


if __name__ == "__main__":
    main()
