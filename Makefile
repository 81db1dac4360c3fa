# Two entry points (README, Quick start): `make demo` and `make test`.
# Both create or reuse the local virtual environment in .venv.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test lint bench-stand tune-stand tune-walk scenarios scenarios-preset clean-venv

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/styleteleop run --out runs/demo
	$(BIN)/styleteleop report runs/demo

test: $(STAMP)
	$(BIN)/python -m pytest

bench-stand: $(STAMP)
	$(BIN)/styleteleop bench stand --json runs/bench/stand.json

# Re-derives the controller deviations of the README (section 6), about 2 minutes.
tune-stand: $(STAMP)
	$(BIN)/python scripts/tune_stand.py

# CMA-ES over the paper's method's balance gains (scripts/tune_walk.py), 1-2 min per generation.
tune-walk: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,tune]'
	$(BIN)/python scripts/tune_walk.py --out runs/tune_walk

lint: $(STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/ruff format --check src tests

clean-venv:
	rm -rf $(VENV)

# The paper's experiments (section 7.4); each writes runs/scenarios/NAME/report.html.
scenarios: $(STAMP)
	$(BIN)/styleteleop scenario sync
	$(BIN)/styleteleop scenario push-step
	$(BIN)/styleteleop scenario push-wave
	$(BIN)/styleteleop scenario operators --squat ../shared/eval/dev/kinect/uiprmd_m01_deep_squat.k4a.json
	$(BIN)/styleteleop scenario styles
	$(BIN)/styleteleop scenario kick-ball
	$(BIN)/styleteleop scenario-results runs/scenarios > runs/scenarios/RESULTS.md

# The same under --preset (README "The two methods"; the default is whole-body-walker, so
# PRESET=paper gives the paper's method), into runs/scenarios-PRESET/.
PRESET ?= paper
scenarios-preset: $(STAMP)
	for name in sync push-step push-wave styles kick-ball; do \
		$(BIN)/styleteleop scenario $$name --preset $(PRESET) --out runs/scenarios-$(PRESET)/$$name || exit 1; \
	done
	$(BIN)/styleteleop scenario operators --preset $(PRESET) --out runs/scenarios-$(PRESET)/operators \
		--squat ../shared/eval/dev/kinect/uiprmd_m01_deep_squat.k4a.json
	$(BIN)/styleteleop scenario-results runs/scenarios-$(PRESET) > runs/scenarios-$(PRESET)/RESULTS.md
