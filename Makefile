# Two commands set up and use a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install build run sweep study tune test test-fast bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

build: install
	$(BIN)/cosim build

run: build
	$(BIN)/cosim run all --out results --force

sweep: build
	$(BIN)/cosim sweep baseline,lqg-ekf,lqg-flaekf,fls-lqg-ekf,fls-lqg-flaekf,pid --seeds 20 --out sweep

# The study's grid (see orchestrator/sweeps/study.py): 440 runs of 42 s, about 21 minutes on 2 cores.
study: build
	$(BIN)/cosim study --seeds 10 --out study

# The vibration study by optimization (see orchestrator/tuning/vibration_study.py): two FLS
# searches of 100 trials and two constant-gain searches of 25, on 3 seeds: 750 runs of 42 s,
# about 45 minutes on 2 cores.
tune: build
	$(BIN)/cosim tune-study --trials 100 --constant-trials 25 --seeds 3 --out tune

# The suite runs on TEST_WORKERS processes (pytest-xdist; an idle worker takes tests another has
# not started) and prints its 15 slowest tests: see the README's "Tests and FMI conformance".
TEST_WORKERS ?= 2

test: install
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist worksteal --durations=15

test-fast: install
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist worksteal -m "not slow"

bench: build
	$(BIN)/python benchmarks/plant_step.py
	$(BIN)/python benchmarks/estimator_step.py
	$(BIN)/python benchmarks/controller_step.py
	$(BIN)/python benchmarks/scenario.py
	$(BIN)/python benchmarks/sweep.py
	$(BIN)/python benchmarks/tune.py
	$(BIN)/python benchmarks/tune_samplers.py
	$(BIN)/python benchmarks/fmi3_twins.py
	$(BIN)/python benchmarks/cli_startup.py
	$(BIN)/python benchmarks/run_overhead.py
	$(BIN)/python benchmarks/run_all.py
	$(BIN)/python benchmarks/master_floor.py
	$(BIN)/python benchmarks/soak.py
	$(BIN)/python benchmarks/native_hosts.py
	$(BIN)/python benchmarks/windows_hosts.py
	$(BIN)/python benchmarks/check_sequences.py
	$(BIN)/python benchmarks/long_forms.py

clean:
	rm -rf build results sweep study tune .pytest_cache
