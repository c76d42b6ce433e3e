"""Worker of bench_integrators.py: process CPU seconds (robust to other jobs on a shared machine)
and wall seconds per simulated second of ``integrate`` (the adaptive core with its output
sampling) on the tree first on PYTHONPATH, best of 3 per case; prints one JSON line.

    _core_timing.py SIM_SECONDS            paper rig, 1500 rpm, outer-race spall, fs_int 40 kHz
    _core_timing.py SIM_SECONDS sim2real N recordings 0..N-1 of datasets/sim2real.toml, their own rates
"""
import json
import math
import sys
import time
from pathlib import Path

import faultgen
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import OVERSAMPLE, build_system, integrate

T = float(sys.argv[1])
cases = []
if len(sys.argv) > 2 and sys.argv[2] == "sim2real":
    from faultgen.dataset.recipe import Recipe

    recipe = Recipe.load(Path(faultgen.__file__).resolve().parents[1] / "datasets" / "sim2real.toml")
    for i in range(int(sys.argv[3])):
        sc, _ = recipe.scenario(i, "outer" if i % 2 else "healthy")
        q = max(OVERSAMPLE, math.ceil(3.0 * sc.sensor_frequency / sc.fs)) if sc.sensor_frequency > 0 else OVERSAMPLE
        cases.append((sc, q * sc.fs))
else:
    cases.append((Scenario(fault="outer", settle_time=0.0, duration=T), 40000.0))
wall, cpu, steps = 0.0, 0.0, 0
for sc, fs_int in cases:
    sysa = build_system(sc)
    integrate(sysa, sc, t_start=0.0, t_stop=0.01, fs_int=fs_int)  # compile / load the cache
    best, best_cpu = math.inf, math.inf
    for _ in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        r = integrate(sysa, sc, t_start=0.0, t_stop=T, fs_int=fs_int)
        best, best_cpu = min(best, time.perf_counter() - t0), min(best_cpu, time.process_time() - c0)
    wall += best
    cpu += best_cpu
    steps += int(r.steps)
print(json.dumps({"wall_per_sim_s": wall / (T * len(cases)), "cpu_per_sim_s": cpu / (T * len(cases)),
                  "steps_per_sim_s": steps / (T * len(cases)), "tree": str(Path(faultgen.__file__).parents[1])}))
