# hitl — set-up, demo, tests. Each target creates the local virtual environment first.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup demo test soak lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

## The main demo: robot and synthetic operator as two processes over Zenoh (real time, 20 s),
## writes out/demo.rrd. `make demo DEMO_ARGS=--lockstep` runs it as fast as the CPU allows.
demo: $(STAMP)
	$(VENV)/bin/hitl demo --out out/demo.rrd $(DEMO_ARGS)

## The test suite (what CI runs).
test: $(STAMP)
	$(PY) -m pytest -q

## Long soaks, not in CI: 100 operator kill/stop trials, then 10 min of the robot at 1 kHz in real
## time with an operator and the recorder (benchmarks/bench_soak.py; SOAK_ARGS="--minutes 1
## --variants all" for the ablation of each timekeeping aid).
soak: $(STAMP)
	$(PY) -m pytest -q -m soak -o addopts=""
	$(PY) benchmarks/bench_soak.py $(SOAK_ARGS)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy hitl robot_side/controllers robot_side/core.py

bench: $(STAMP)
	$(PY) benchmarks/bench_spine.py

clean:
	rm -rf $(VENV) out .pytest_cache
