"""The integration alone of the first N recordings of a recipe, as ``simulate`` calls it (the
generator's class draw, the sensor-resolving internal rate, the ``yh`` output, the start state),
on the tree first on PYTHONPATH: process CPU seconds, best of R; prints one line.  Run it on this
tree and a baseline (``benchmarks/results/baseline-<commit>``) alternately.

    PYTHONPATH=TREE _recipe_integration_timing.py RECIPE.toml N R
"""
import math
import sys
import time
from pathlib import Path

import faultgen.physics.simulate as simmod
from faultgen.dataset.recipe import Recipe
from faultgen.physics import sensors

recipe = Recipe.load(Path(sys.argv[1])).with_overrides(recordings=int(sys.argv[2]))
classes = recipe.classes_and_splits()[0]
items = []
for i in range(int(sys.argv[2])):
    sc = recipe.scenario(i, classes[i])[0]
    sysa = simmod.build_system(sc)
    f_top = max([sc.sensor_frequency] + [m[0] for m in sensors.path_modes(sc)])
    q = max(simmod.OVERSAMPLE, math.ceil(3.0 * f_top / sc.fs)) if f_top > 0 else simmod.OVERSAMPLE
    items.append((sysa, sc, q * sc.fs, [nm for nm in sysa.out_names if nm == "yh"], simmod.start_state(sysa)))
simmod.integrate(items[0][0], items[0][1], t_start=0.0, t_stop=0.002)  # numba cache load
best = math.inf
for _ in range(int(sys.argv[3]) if len(sys.argv) > 3 else 1):
    c = time.process_time()
    for sysa, sc, fs, outputs, y0 in items:
        simmod.integrate(sysa, sc, fs_int=fs, outputs=outputs, y0=y0)
    best = min(best, time.process_time() - c)
print(f"integration CPU s {best:.3f}")
