PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: paper test bench lint clean

$(BIN)/swarmnav: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

paper: $(BIN)/swarmnav
	$(BIN)/swarmnav run paper --out results/paper

test: $(BIN)/swarmnav
	$(BIN)/python -m pytest

bench: $(BIN)/swarmnav
	$(BIN)/python benchmarks/bench_engine.py

lint: $(BIN)/swarmnav
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) results
