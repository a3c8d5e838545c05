"""Studies at scale: Monte-Carlo sweeps with uncertainty models, on a pool or on Dask.

Data flow: a spec (:mod:`.spec`) expands to runs keyed by a hash of their full
specification; each run draws its disturbances from its key (:mod:`.uncertainty`) and is
simulated into a row (:mod:`.runs`); an engine executes batches of runs (:mod:`.engine`);
the rows are written as Parquet parts as they arrive and assembled in product order
(:mod:`.store`); the report summarises them (:mod:`.report`). :mod:`.sweep` ties it together
and measures throughput; :mod:`.command` is ``auvpf sweep``.
"""

from .engine import DaskEngine, PoolEngine, SerialEngine, make_engine
from .report import case_table, paired_savings, saving_table, write_report
from .runs import COLUMN_NAMES, run_batch, run_row, simulate_run
from .spec import Run, SweepSpec, canonical_json, digest, load_spec, spec_from_mapping
from .store import ResultStore, read_results
from .sweep import SweepOutcome, SweepProgress, run_sweep, throughput
from .uncertainty import (
    EstimatedCurrent,
    GaussMarkovSequence,
    NoisyNavigation,
    UncertaintySpec,
    perturbed_vehicle,
    run_seed_sequence,
)

__all__ = [
    "COLUMN_NAMES", "DaskEngine", "EstimatedCurrent", "GaussMarkovSequence", "NoisyNavigation",
    "PoolEngine", "ResultStore", "Run", "SerialEngine", "SweepOutcome", "SweepProgress",
    "SweepSpec", "UncertaintySpec", "canonical_json", "case_table", "digest", "load_spec",
    "make_engine", "paired_savings", "perturbed_vehicle", "read_results", "run_batch",
    "run_row", "run_seed_sequence", "run_sweep", "saving_table", "simulate_run",
    "spec_from_mapping", "throughput", "write_report",
]
