"""The one parallel engine (auvpf.parallel): table1 and sweep both run on it, and it is the
only place in the package that starts worker processes."""

from __future__ import annotations

import ast
import os
import signal
from pathlib import Path

import numpy as np
import pytest

import auvpf
from auvpf import parallel
from auvpf.experiments import runs as table1_runs
from auvpf.io import OutputError
from auvpf.missions import Mission

PACKAGE = Path(auvpf.__file__).resolve().parent


def _imported_names(path: Path) -> set[str]:
    """Every module and name ``path`` imports (``a.b`` and ``a.b.c`` for ``from a.b import c``)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


@pytest.mark.parametrize("what, home", [
    ("concurrent.futures.ProcessPoolExecutor", "parallel.py"),  # one pool
    ("distributed", "parallel.py"),                             # one Dask engine
    ("multiprocessing", "parallel.py"),
    ("ctypes", "workers.py"),                                   # one parent-death mechanism
])
def test_one_home_for_worker_processes(what, home):
    users = sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                   if what in _imported_names(p))
    assert users == [home]


@pytest.mark.parametrize("name", ["default_jobs", "parse_jobs", "make_engine", "batches_of",
                                  "worker_count", "die_with_parent"])
def test_one_definition_of_each_parallel_function(name):
    homes = sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                   for node in ast.walk(ast.parse(p.read_text()))
                   if isinstance(node, ast.FunctionDef) and node.name == name)
    # the sweep's make_engine binds the generic one to its task (studies/engine.py)
    expected = {"default_jobs": ["inputs.py"], "parse_jobs": ["inputs.py"],
                "make_engine": ["parallel.py", "studies/engine.py"],
                "die_with_parent": ["workers.py"]}.get(name, ["parallel.py"])
    assert homes == expected


# ---------------------------------------------------------------------- the engine itself
def _square(context, items):
    """A task: ``context * item ** 2`` and the process that computed it."""
    return [(item, context * item ** 2, os.getpid()) for item in items]


def _kill_on_three(context, items):
    """A task whose worker is killed from outside while it runs item 3."""
    if 3 in items:
        os.kill(os.getpid(), signal.SIGKILL)
    return list(items)


@pytest.mark.parametrize("jobs", [1, 2])
def test_every_engine_gives_the_same_results_in_batch_order(jobs):
    items = list(range(10))
    engine = parallel.make_engine(_square, 3, jobs, items=len(items))
    try:
        assert engine.workers == jobs and engine.name == ("serial" if jobs == 1 else "pool")
        got = [r for batch in engine.map(parallel.batches_of(items, engine.workers, 1))
               for r in batch]
    finally:
        engine.close()
    # results as computed here; rows in completion order, so sorted for the comparison
    assert sorted(r[:2] for r in got) == [(i, 3 * i * i) for i in items]
    pids = {r[2] for r in got}
    assert (pids == {os.getpid()}) if jobs == 1 else (os.getpid() not in pids)


def test_never_more_workers_than_items_and_one_item_runs_here():
    engine = parallel.make_engine(_square, 1, 256, items=1)
    assert isinstance(engine, parallel.SerialEngine)
    assert [list(b) for b in engine.map([[5]])] == [[(5, 25, os.getpid())]]
    assert parallel.worker_count(256, 3) == 3 and parallel.worker_count(2, 0) == 1


def test_a_worker_killed_from_outside_is_worker_lost():
    engine = parallel.make_engine(_kill_on_three, None, 2, items=6)
    try:
        with pytest.raises(parallel.WorkerLost, match=r"a worker process ended unexpectedly "
                                                      r"\(killed by signal 9"):
            for _ in engine.map(parallel.batches_of(list(range(6)), engine.workers, 1)):
                pass
    finally:
        engine.close(kill=True)


# ---------------------------------------------------------------------- table1 on it
def test_table1_runs_its_cases_on_the_parallel_engine(monkeypatch):
    """run_table1 goes through auvpf.parallel.make_engine: one case per batch, the cases as
    the context; a worker killed from outside is still the one-line 'nothing written'."""
    from auvpf import experiments as ex
    from auvpf.simulation import SimulationSettings

    tiny = Mission(np.array([(0.0, 0.0, 0.0), (3.0, 0.0, 0.5), (3.0, 3.0, 1.0)]), name="tiny")
    cases = ex.table1_cases(currents=[(0.02, 0.0)], missions=[tiny], figure_current=None)
    made = []
    real = parallel.make_engine

    def spy(task, context, jobs, dask=None, items=None, warm_up=None):
        made.append((task, context, jobs, items))
        return real(task, context, jobs, dask=dask, items=items, warm_up=warm_up)

    monkeypatch.setattr(table1_runs, "make_engine", spy)
    settings = SimulationSettings(max_time_s=0.5)
    run = ex.run_table1(jobs=2, cases=cases, settings=settings)
    assert [r["method"] for r in run.rows] == ["proposed", "los"]
    ((task, context, jobs, items),) = made
    assert task is table1_runs._run_cases and context[0] == cases and (jobs, items) == (2, 2)

    def killed(case, vehicle=None, settings=None):
        os.kill(os.getpid(), signal.SIGKILL)

    monkeypatch.setattr(table1_runs, "run_case", killed)  # the forked workers inherit it
    with pytest.raises(OutputError, match=r"^a worker process ended unexpectedly \(killed by "
                                          r"signal 9\); nothing written$"):
        ex.run_table1(jobs=2, cases=cases, settings=settings)
