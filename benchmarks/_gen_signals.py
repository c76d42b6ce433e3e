"""Worker of output_change.py: generate the first N recordings of datasets/RECIPE.toml into OUT with
the tree first on PYTHONPATH (2 jobs, no card); prints one JSON line with the channels.

    _gen_signals.py RECIPE N OUT [RTOL_FACTOR] [ulp]

RTOL_FACTOR: the recipe's rtol times this; ``ulp`` (decision 0061): every component of each
recording's static equilibrium moved one ulp away from zero, in one process (a patch of this
process's ``static_equilibrium`` does not reach worker processes; one job gives the same bytes).
"""
import json
import sys
from pathlib import Path

import numpy as np

import faultgen
from faultgen.dataset.generate import generate
from faultgen.dataset.recipe import Recipe

recipe = Recipe.load(Path(faultgen.__file__).resolve().parents[1] / "datasets" / f"{sys.argv[1]}.toml")
recipe = recipe.with_overrides(recordings=int(sys.argv[2]))
if len(sys.argv) > 4:
    d = recipe.to_dict()
    d["dataset"]["rtol"] *= float(sys.argv[4])
    recipe = Recipe.from_dict(d, recipe.source)
jobs = 2
if "ulp" in sys.argv[5:]:
    from faultgen.physics import simulate

    solve = simulate.static_equilibrium

    def moved_one_ulp(sysa):
        u = solve(sysa)
        return np.nextafter(u, np.where(u >= 0, np.inf, -np.inf))

    simulate.static_equilibrium = moved_one_ulp
    jobs = 1
generate(recipe, Path(sys.argv[3]), jobs=jobs, progress=False, make_card=False, log=lambda msg: None)
print(json.dumps({"channels": list(recipe.dataset["channels"])}))
