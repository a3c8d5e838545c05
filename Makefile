# Every target creates (or reuses) the local virtual environment .venv first.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.auvpf-installed
OUT    ?= results
JOBS   ?= 2
# Test worker processes (pytest-xdist); TEST_JOBS=0 runs the suite in this one process.
TEST_JOBS ?= 2

.PHONY: reproduce test bench study lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile -e '.[dev,cluster,logs]'
	$(BIN)/python -m compileall -q -j 0 $(VENV)/lib  # the bytecode pip writes, on every core
	touch $(STAMP)

## The paper's Table I and figures, written to $(OUT)/
reproduce: $(STAMP)
	$(BIN)/auvpf table1 --out $(OUT) --jobs $(JOBS)

## Lint, the import layers (pyproject.toml) and the whole test suite. The suite starts many
## Python processes; where the environment sets PYTHONDONTWRITEBYTECODE, each would compile
## auvpf's modules from source again, so the test run writes their bytecode (into the checkout's
## __pycache__ folders, as with the variable unset)
test: $(STAMP)
	$(BIN)/ruff check src tests examples tools
	$(BIN)/lint-imports
	PYTHONDONTWRITEBYTECODE= $(BIN)/python -m pytest -q -n $(TEST_JOBS) --dist worksteal

BENCH_STAMP := $(VENV)/.auvpf-bench-installed

$(BENCH_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	touch $(BENCH_STAMP)

## Benchmark suite (installs the optional `bench` extra: CasADi, do-mpc): bench/results.json
bench: $(BENCH_STAMP)
	$(BIN)/auvpf bench --out bench/results.json

## How much of the proposed method's saving survives uncertainty (studies/*.yaml, 4 x 1,000 runs)
study: $(STAMP)
	for s in current navigation model; do \
		$(BIN)/auvpf sweep studies/paper_uncertainty_$$s.yaml --out $(OUT)/study_$$s --jobs $(JOBS) || exit $$?; \
	done
	$(BIN)/auvpf sweep studies/paper_uncertainty.yaml --out $(OUT)/study_combined --jobs $(JOBS)

lint: $(STAMP)
	$(BIN)/ruff check src tests

## Remove the environment, build files and numba's kernel cache (which does not notice when
## only a kernel's callees in another file changed: clear it after editing compiled code)
clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info .pytest_cache
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
