# Two commands set up and use a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install build run test test-fast bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

build: install
	$(BIN)/cosim build

run: build
	@echo "The orchestrator (all scenarios) is not built yet: running the FlexibleRobot plant alone."
	$(BIN)/cosim simulate FlexibleRobot --stop-time 10 --out results/FlexibleRobot_alone.csv

test: install
	$(BIN)/python -m pytest

test-fast: install
	$(BIN)/python -m pytest -m "not slow"

bench: install
	$(BIN)/python benchmarks/plant_step.py
	$(BIN)/python benchmarks/estimator_step.py
	$(BIN)/python benchmarks/controller_step.py

clean:
	rm -rf build results .pytest_cache
