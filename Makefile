PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: paper test bench lint clean chromium mutate

$(BIN)/swarmnav: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e .
	touch $@

# The test extras, and the flight extra (crazyflow: JAX and MuJoCo, about 270 MB) that the
# flight tests need.
$(VENV)/.extras: $(BIN)/swarmnav
	$(BIN)/pip install --quiet -e '.[test,flight]'
	touch $@

paper: $(BIN)/swarmnav
	$(BIN)/swarmnav run paper --out results/paper

test: $(VENV)/.extras chromium
	$(BIN)/python -m pytest

# The viewer's browser test needs Debian's chromium: installed here when missing and we are
# root with apt-get; otherwise (or if the install fails) the test is skipped with a message.
chromium:
	@if ! command -v chromium >/dev/null 2>&1 && [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Debian's chromium for the browser test"; \
	    export DEBIAN_FRONTEND=noninteractive; \
	    { apt-get install -y -q chromium >/dev/null 2>&1 || \
	      { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q chromium >/dev/null 2>&1; }; } || \
	    echo "could not install chromium: the browser test will be skipped"; \
	  else \
	    echo "chromium not found (and not root with apt-get): the browser test will be skipped"; \
	  fi; \
	fi

bench: $(BIN)/swarmnav
	$(BIN)/python benchmarks/bench_engine.py

# Mutation testing (slow, not part of make test): cosmic-ray mutates a scratch copy of the
# method and engine modules listed in mutation/cosmic-ray.toml, runs each mutant's tests with
# Numba's JIT off and prints the score per module; docs/mutation.md has the survivors.
MUTATE_JOBS ?= 2
mutate: $(VENV)/.extras
	$(BIN)/pip install --quiet -e '.[mutate]'
	bash mutation/run.sh $(BIN) build/mutate $(MUTATE_JOBS)

lint: $(VENV)/.extras
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) results build
