"""Worker of output_change.py: generate the first N recordings of datasets/RECIPE.toml into OUT with
the tree first on PYTHONPATH (2 jobs, no card); prints one JSON line with the channels.

    _gen_signals.py RECIPE N OUT [RTOL_FACTOR]     (RTOL_FACTOR: the recipe's rtol times this)
"""
import json
import sys
from pathlib import Path

import faultgen
from faultgen.dataset.generate import generate
from faultgen.dataset.recipe import Recipe

recipe = Recipe.load(Path(faultgen.__file__).resolve().parents[1] / "datasets" / f"{sys.argv[1]}.toml")
recipe = recipe.with_overrides(recordings=int(sys.argv[2]))
if len(sys.argv) > 4:
    d = recipe.to_dict()
    d["dataset"]["rtol"] *= float(sys.argv[4])
    recipe = Recipe.from_dict(d, recipe.source)
generate(recipe, Path(sys.argv[3]), jobs=2, progress=False, make_card=False, log=lambda msg: None)
print(json.dumps({"channels": list(recipe.dataset["channels"])}))
