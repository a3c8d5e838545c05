"""Studies at scale: Monte-Carlo sweeps with uncertainty models, on a pool or on Dask.

Data flow: a spec (:mod:`.spec`) expands to runs keyed by a hash of their full
specification; each run draws its disturbances from its key (:mod:`.uncertainty`) and is
simulated into a row (:mod:`.runs`); an engine executes batches of runs (:mod:`.engine`, on
the package's one parallel engine, :mod:`auvpf.parallel`); the rows are written as Parquet
parts as they arrive and assembled in product order (:mod:`.store`); the report summarises
them (:mod:`.report`). :mod:`.sweep` ties it together and measures throughput;
:mod:`.command` is ``auvpf sweep``.

The names below are imported on first use (``auvpf.studies.run_sweep`` imports
:mod:`.sweep`), so that ``auvpf --help``, which builds the ``sweep`` parser from
:mod:`.command`, does not load SciPy and the simulation.
"""

from __future__ import annotations

import importlib

#: Where each public name lives (submodule of this package).
_HOMES = {
    "engine": ("make_engine",),
    "report": ("case_table", "paired_savings", "saving_table", "write_report"),
    "runs": ("COLUMN_NAMES", "run_batch", "run_row", "simulate_run"),
    "spec": ("Run", "SweepSpec", "canonical_json", "digest", "load_spec", "spec_from_mapping"),
    "store": ("ResultStore", "read_results"),
    "sweep": ("SweepOutcome", "SweepProgress", "run_sweep", "throughput"),
    "uncertainty": ("EstimatedCurrent", "GaussMarkovSequence", "NoisyNavigation",
                    "UncertaintySpec", "perturbed_vehicle", "run_seed_sequence"),
}
_HOME_OF = {name: module for module, names in _HOMES.items() for name in names}

__all__ = sorted(_HOME_OF)


def __getattr__(name: str):
    module = _HOME_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # imported once
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
