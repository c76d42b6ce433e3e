# faultgen — every target sets up .venv on first use (pinned by requirements.lock).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
FG     := $(VENV)/bin/faultgen
STAMP  := $(VENV)/.installed-stamp
REALDATA ?= ../shared/realdata
export REALDATA

# The venv's modules write their bytecode on first import (an environment that sets
# PYTHONDONTWRITEBYTECODE would otherwise recompile scipy, torch... in every process: the install
# below does not precompile, which took most of its time).
unexport PYTHONDONTWRITEBYTECODE

.PHONY: venv test test-all bench figures dataset train sim2real clean

venv: $(STAMP)

# Installed by uv (pinned, into $(VENV)/.uv with pip), which unpacks the wheels in parallel: ~15 s
# instead of ~150 s with pip.  uv reads no pip configuration, so pip's sources (find-links, indexes,
# constraints: the disk's CPU torch wheel) are handed to it, every index searched as pip does, the
# extra indexes last-configured first: uv takes a version's files from the first index that lists
# it where pip takes the best file of all (here the last index holds soundfile's manylinux wheel
# with libsndfile, the first only its pure-Python one; the installed wheels are pip's, checked wheel
# by wheel).  Where uv cannot be had or fails, pip installs the same pins.  torch==2.13.0 is named: a
# bare 'torch' would pull the CUDA build.
UV_VERSION := 0.13.15
UV := $(VENV)/.uv/bin/uv
# pip's setting $(1) from every configuration file and PIP_* variable ('pip config list' lines
# such as global.find-links='/opt/wheels' or :env:.find-links='...')
PIP_GET = $$(echo "$$cfg" | sed -n "s/^[^.]*\.$(1)='\(.*\)'$$/\1/p")
$(STAMP): pyproject.toml requirements.lock
	$(PYTHON) -m venv --without-pip $(VENV)
	cfg="$$($(PYTHON) -m pip config list 2>/dev/null)"; src=""; \
	for l in $(call PIP_GET,find-links); do src="$$src --find-links $$l"; done; \
	for u in $(call PIP_GET,index-url); do src="$$src --index-url $$u"; done; \
	for u in $(call PIP_GET,extra-index-url); do src="--extra-index-url $$u $$src"; done; \
	for c in $(call PIP_GET,constraint); do [ -f "$$c" ] && src="$$src -c $$c"; done; \
	if PIP_ROOT_USER_ACTION=ignore $(PYTHON) -m pip install -q --target $(VENV)/.uv uv==$(UV_VERSION) \
	   && $(UV) pip install -q --python $(PY) --index-strategy unsafe-best-match $$src \
	        -c requirements.lock pip torch==2.13.0 -e '.[dev]'; then :; else \
	  echo "make venv: uv unavailable or failed, installing with pip"; \
	  $(PYTHON) -m venv $(VENV) \
	  && $(PY) -m pip install -q torch==2.13.0 \
	  && $(PY) -m pip install -q -c requirements.lock -e '.[dev]'; fi
	touch $(STAMP)

# tiers (markers in pyproject.toml, set in tests/conftest.py): test = every module without the slow
# tests (a few minutes on 2 cores); test-all = the whole suite, scikit-learn's estimator checks included.
# Both run on 2 pytest-xdist workers, one OpenMP/BLAS thread per worker and the numba core compiled
# once before the tests when its cache is empty (tests/conftest.py; docs/decisions/0047);
# TEST_WORKERS=0 runs in one process.
TEST_WORKERS ?= 2
test: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) -m "not slow" tests

test-all: $(STAMP)
	$(PY) -m pytest -q -n $(TEST_WORKERS) tests

# prints the goal ratios: core vs solve_ivp RK45, this tree vs the baseline commit (core and
# end-to-end sim2real generation; one job against f28fa24 on its own recipe: issue 32), 1 vs 2
# jobs, the output change vs the baseline, and the analysis hot spots of training and real-data
# evaluation (kurtogram, bootstrap, time features) vs the commit before their speed-ups
bench: $(STAMP)
	$(PY) benchmarks/bench_integrators.py
	$(PY) benchmarks/bench_compile.py
	$(PY) benchmarks/bench_generate.py
	$(PY) benchmarks/bench_generate.py --baseline f28fa24 --e2e 40 --scaling 0 --recordings 0 --jobs 1
	$(PY) benchmarks/output_change.py
	$(PY) benchmarks/bench_analysis.py
	$(PY) benchmarks/bench_diagnoser.py
	$(PY) benchmarks/cwru_counterpart.py
	$(PY) benchmarks/cwru_housing_modes.py
	$(PY) benchmarks/bench_ramp.py
	$(PY) benchmarks/pit_timing.py 0.2 groove,pit
	$(PY) benchmarks/contact_damping_timing.py 0.2 default,kramer,hertz,housing3k,housing3k_pit

figures: $(STAMP)
	$(PY) -m faultgen.physics.figures --out figures

datasets/default/manifest.json: $(STAMP) datasets/default.toml
	$(FG) generate datasets/default.toml --out datasets/default

dataset: datasets/default/manifest.json

train: dataset
	$(FG) train --data datasets/default --model all --out runs/default

clean:
	rm -rf $(VENV) runs figures datasets/default

# sim-to-real, two tracks (models/sim2real/tracks.py): zero-shot (faultgen data only) and
# healthy-calibrated (faultgen calibrate on the healthy CWRU 97 only), per task: binary
# (datasets/sim2real.toml) and 4-class (datasets/multiclass.toml, skipped while it does not exist);
# report runs/sim2real/report.md + sim2real_metrics.json. Never trains, selects, thresholds or stops
# early on a real fault recording.
sim2real: $(STAMP)
	$(PY) -m models.sim2real.tracks --realdata $(REALDATA) --out runs/sim2real --jobs 2 --faultgen $(FG)
