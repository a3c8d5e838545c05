"""Running the Table I cases on the package's parallel engine (:mod:`auvpf.parallel`).

:func:`run_table1` first runs :func:`warm_up` in this process, which compiles the numba
kernels once (or loads them from numba's on-disk cache), and only then starts the engine's
workers: forked workers inherit the compiled code instead of compiling the same kernels at the
same time, and no case is slowed by compilation. Each case is one batch of the engine (one
item: its index); the cases, the vehicle and the settings are the context each worker is given
once. Each worker ends when its parent process ends, whatever ends it (SIGKILL included), and
SIGINT and SIGTERM end the whole pool cleanly: :mod:`auvpf.workers`, the sweep's mechanism too.

The rows come back in the order of the cases, whatever the number of processes and the order
in which the cases finish; the numbers do not depend on which process ran a case.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from ..currents import ConstantCurrent
from ..inputs import default_jobs
from ..io import OutputError
from ..metrics import summarize
from ..missions import Mission
from ..parallel import WorkerLost, batches_of, make_engine
from ..simulation import SimulationResult, SimulationSettings, fly, warm_up
from ..vehicle import Vehicle, default_vehicle
from .cases import FIGURE_CURRENT, Case, distinct_missions, table1_cases

#: ``progress(done, total, case, row)``, called in the parent after each finished case with
#: the case's row (:func:`run_case`: ``termination``, ``steps`` ...).
ProgressCallback = Callable[[int, int, Case, dict], None]


# ---------------------------------------------------------------------- one case
def run_case(case: Case, vehicle: Vehicle | None = None,
             settings: SimulationSettings | None = None) -> tuple[dict, SimulationResult]:
    """Run one case: its mission with its method under its constant current.

    Parameters
    ----------
    case : Case
        The controller knows the current exactly (the paper's setting).
    vehicle : Vehicle or None
        Plant and controller model; ``None`` is DROP-Sphere (:func:`default_vehicle`).
    settings : SimulationSettings or None
        Closed-loop settings (time limit ...).

    Returns
    -------
    row : dict
        :func:`auvpf.metrics.summarize` of the run (``energy_J`` in J, ``travel_time_s`` in
        s or None if the path was not finished, ``cross_track_m`` in m, ``completed``,
        ``termination``, ``current_x_mps`` / ``current_y_mps`` in m/s, ``provenance`` ...).
    result : SimulationResult
        The run with its log.
    """
    vehicle = default_vehicle() if vehicle is None else vehicle
    result = fly(case.method, vehicle, case.mission, case.current, settings=settings)
    return summarize(result), result


def _run_cases(context: tuple[Sequence[Case], Vehicle | None, SimulationSettings | None],
               indices: list[int]) -> list[tuple[int, dict, SimulationResult | None, float]]:
    """The engine's task: for each case index, ``(index, row, result if case.keep_result
    else None, wall time s)``; ``context`` is ``(cases, vehicle, settings)``."""
    cases, vehicle, settings = context
    out = []
    for index in indices:
        start = time.perf_counter()
        row, result = run_case(cases[index], vehicle=vehicle, settings=settings)
        out.append((index, row, result if cases[index].keep_result else None,
                    time.perf_counter() - start))
    return out


# ---------------------------------------------------------------------- many cases
@dataclass
class Table1Run:
    """Outcome of :func:`run_table1`.

    Attributes
    ----------
    cases : list of Case
    rows : list of dict
        One :func:`run_case` row per case, in the order of the cases, whatever the number
        of processes.
    results : dict
        ``{Case: SimulationResult}`` for the cases with ``keep_result``, in case order.
    wall_time_s : list of float
        Wall-clock time of each case (s), in the order of the cases.
    """

    cases: list[Case]
    rows: list[dict]
    results: dict[Case, SimulationResult] = field(default_factory=dict)
    wall_time_s: list[float] = field(default_factory=list)

    @property
    def missions(self) -> list[Mission]:
        """The missions of the cases (each object once), in case order."""
        return distinct_missions(self.cases)

    def _of(self, mission: Mission, current: ConstantCurrent) -> list[int]:
        return [i for i, c in enumerate(self.cases)
                if c.mission is mission and c.current == current]

    def results_for(self, mission: Mission, current: ConstantCurrent = FIGURE_CURRENT
                    ) -> dict[str, SimulationResult]:
        """``{method: SimulationResult}`` of one mission (the case's object) at one current.

        Kept results only (``Case.keep_result``); in case order.
        """
        return {self.cases[i].method: self.results[self.cases[i]]
                for i in self._of(mission, current) if self.cases[i] in self.results}

    def rows_for(self, mission: Mission, current: ConstantCurrent = FIGURE_CURRENT
                 ) -> dict[str, dict]:
        """``{method: row}`` of one mission (the case's object) at one current, in case order."""
        return {self.cases[i].method: self.rows[i] for i in self._of(mission, current)}

    def incomplete(self) -> list[tuple[Case, dict]]:
        """``(case, row)`` of every case that did not complete (``termination`` says why)."""
        return [(c, r) for c, r in zip(self.cases, self.rows, strict=True)
                if not r["completed"]]

    @property
    def all_completed(self) -> bool:
        """Every case completed (reached every waypoint within its acceptance radius)."""
        return not self.incomplete()


def run_table1(jobs: int | None = None, progress: ProgressCallback | None = None,
               vehicle: Vehicle | None = None, cases: Sequence[Case] | None = None,
               settings: SimulationSettings | None = None,
               on_compile: Callable[[], None] | None = None) -> Table1Run:
    """Run the cases of Table I on the parallel engine (:func:`auvpf.parallel.make_engine`).

    Parameters
    ----------
    jobs : int or None
        Worker processes (``None``: :func:`auvpf.inputs.default_jobs`), never more than the
        cases; ``1`` (or a single case) runs in this process.
    progress : callable or None
        ``progress(done, total, case, row)`` after each case finishes (in completion order,
        in this process).
    vehicle : Vehicle or None
        ``None``: DROP-Sphere.
    cases : sequence of Case or None
        ``None``: :func:`~auvpf.experiments.cases.table1_cases` (the 20 cases of Table I).
    settings : SimulationSettings or None
        Closed-loop settings for every case.
    on_compile : callable or None
        Passed to :func:`warm_up`, which runs here before any case: called once before
        kernels are compiled, not at all when numba's cache is warm.

    Returns
    -------
    Table1Run
        Rows in the order of ``cases`` (independent of ``jobs`` and of completion order).
        A case that did not complete is a row like any other
        (:meth:`Table1Run.incomplete`).

    Raises
    ------
    ValueError
        ``jobs < 1``.
    auvpf.io.OutputError
        A worker process ended unexpectedly (killed from outside).
    Exception
        The first exception raised by a case; cases not started yet are cancelled.
    """
    cases = list(table1_cases() if cases is None else cases)
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    total = len(cases)
    rows: list[dict | None] = [None] * total
    walls: list[float] = [float("nan")] * total
    results: dict[Case, SimulationResult] = {}
    if total:
        warm_up(vehicle, on_compile=on_compile)
        engine = make_engine(_run_cases, (cases, vehicle, settings), jobs, items=total)
        failed = True
        try:
            done = 0
            for batch in engine.map(batches_of(range(total), engine.workers, batch_size=1)):
                for index, row, result, wall in batch:
                    if result is not None:
                        results[cases[index]] = result
                    rows[index] = row
                    walls[index] = wall
                    done += 1
                    if progress is not None:
                        progress(done, total, cases[index], row)
            failed = False
        except WorkerLost as exc:
            raise OutputError(f"{exc}; nothing written") from None
        finally:
            engine.close(kill=failed)
    ordered_results = {c: results[c] for c in cases if c in results}
    return Table1Run(cases=cases, rows=[r for r in rows if r is not None],
                     results=ordered_results, wall_time_s=walls)
