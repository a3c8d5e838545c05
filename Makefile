# Every target creates (or reuses) the local virtual environment .venv first.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.auvpf-installed
OUT    ?= results
JOBS   ?= 2

.PHONY: reproduce test bench lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

## The paper's Table I and figures, written to $(OUT)/
reproduce: $(STAMP)
	$(BIN)/auvpf table1 --out $(OUT) --jobs $(JOBS)

## Lint and the whole test suite
test: $(STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/python -m pytest -q

BENCH_STAMP := $(VENV)/.auvpf-bench-installed

$(BENCH_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	touch $(BENCH_STAMP)

## Benchmark suite (installs the optional `bench` extra: CasADi, do-mpc): bench/results.json
bench: $(BENCH_STAMP)
	$(BIN)/auvpf bench --out bench/results.json

lint: $(STAMP)
	$(BIN)/ruff check src tests

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info .pytest_cache
