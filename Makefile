# Every target creates (or reuses) the local virtual environment .venv first.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.auvpf-installed
UV_DIR := .uv
UV     := $(UV_DIR)/bin/uv
OUT    ?= results
JOBS   ?= 2
# Test worker processes (pytest-xdist); TEST_JOBS=0 runs the suite in this one process.
TEST_JOBS ?= 2

.PHONY: reproduce test bench study lint clean

# The environment is built by uv (from PyPI, into .uv/ beside it, with the machine's own pip):
# on the 2-core machine a fresh .venv took 14 s this way against 55-78 s with venv and pip. The
# versions resolved are the same. pip is in .venv too (--seed), for `.venv/bin/pip install ...`.
# Bytecode is written by the first import of each module (1,760 files for a test run, about
# 10 s of CPU once), not for each of the 7,337 files installed (compileall: 20-40 s); so every
# recipe runs with PYTHONDONTWRITEBYTECODE unset, where an environment sets it.
unexport PYTHONDONTWRITEBYTECODE

# uv with the machine's pip, or where that is missing or refuses (an externally managed
# Python), in a small venv of its own
$(UV):
	$(PYTHON) -m pip install --quiet --disable-pip-version-check --root-user-action=ignore \
		--upgrade --target $(UV_DIR) 'uv>=0.5' 2>/dev/null || \
		{ rm -rf $(UV_DIR) && $(PYTHON) -m venv $(UV_DIR) && \
		  $(UV_DIR)/bin/python -m pip install --quiet --disable-pip-version-check 'uv>=0.5'; }

$(STAMP): pyproject.toml $(UV)
	$(UV) venv --quiet --seed --allow-existing --python $(PYTHON) $(VENV)
	$(UV) pip install --quiet --python $(BIN)/python -e '.[dev,cluster,logs]'
	touch $(STAMP)

## The paper's Table I and figures, written to $(OUT)/
reproduce: $(STAMP)
	$(BIN)/auvpf table1 --out $(OUT) --jobs $(JOBS)

## Lint, the import layers (pyproject.toml) and the whole test suite
test: $(STAMP)
	$(BIN)/ruff check src tests examples tools
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q -n $(TEST_JOBS) --dist worksteal

BENCH_STAMP := $(VENV)/.auvpf-bench-installed

$(BENCH_STAMP): $(STAMP) pyproject.toml
	$(UV) pip install --quiet --python $(BIN)/python -e '.[dev,cluster,logs,bench]'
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
	rm -rf $(VENV) $(UV_DIR) build *.egg-info src/*.egg-info .pytest_cache
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
