# faultgen — every target sets up .venv on first use (pinned by requirements.lock).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
FG     := $(VENV)/bin/faultgen
STAMP  := $(VENV)/.installed-stamp
REALDATA ?= ../shared/realdata
export REALDATA

.PHONY: venv test bench figures dataset train sim2real clean

venv: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	# torch first: ==2.13.0 takes the CPU wheel on this disk (a bare 'torch' would pull CUDA).
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -c requirements.lock -e '.[dev]'
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q tests

bench: $(STAMP)
	$(PY) benchmarks/bench_integrators.py
	$(PY) benchmarks/bench_generate.py

figures: $(STAMP)
	$(PY) -m faultgen.physics.figures --out figures

datasets/default/manifest.json: $(STAMP) datasets/default.toml
	$(FG) generate datasets/default.toml --out datasets/default

dataset: datasets/default/manifest.json

train: dataset
	$(FG) train --data datasets/default --model all --out runs/default

clean:
	rm -rf $(VENV) runs figures datasets/default

# sim-to-real: train only on the sim2real recipe, evaluate on the real recordings in $(REALDATA)
datasets/sim2real/manifest.json: $(STAMP) datasets/sim2real.toml
	$(FG) generate datasets/sim2real.toml --out datasets/sim2real --jobs 2

sim2real: datasets/sim2real/manifest.json
	$(FG) train --data datasets/sim2real --model all --prewhiten --out runs/sim2real
	$(FG) sim2real-eval --run runs/sim2real --realdata $(REALDATA) --data datasets/sim2real --out runs/sim2real
