"""Run a sweep: skip what is done, run the rest in batches, write parts, assemble, report.

:func:`run_sweep` is the whole of ``auvpf sweep`` after validation; :func:`throughput`
measures runs per second with 1 and 2 pool workers and a Dask local cluster (the benchmark
suite).
"""

from __future__ import annotations

import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from ..parallel import batches_of
from .engine import make_engine
from .spec import SweepSpec
from .store import ResultStore


class SweepProgress:
    """Progress of a sweep on a stream: a bar with an ETA on a TTY, plain lines otherwise.

    Plain lines are written at most every ``interval_s`` seconds (and at the end).
    """

    def __init__(self, stream: TextIO, total: int, done_before: int = 0,
                 tty: bool | None = None, width: int = 30, interval_s: float = 10.0):
        self.stream = stream
        self.total = total
        self.done_before = done_before
        self.tty = bool(getattr(stream, "isatty", lambda: False)()) if tty is None else tty
        self.width = width
        self.interval_s = interval_s
        self.start = time.perf_counter()
        self._last_line = -math.inf

    def __call__(self, done_now: int) -> None:
        """``done_now`` runs finished in this session (of ``total - done_before`` to do)."""
        elapsed = time.perf_counter() - self.start
        done = self.done_before + done_now
        todo = self.total - self.done_before
        eta = elapsed / done_now * (todo - done_now) if done_now else math.nan
        eta_text = "--:--" if not math.isfinite(eta) else _clock(eta)
        rate = done_now / elapsed if elapsed > 0 else math.nan
        text = (f"{done}/{self.total} runs  {_clock(elapsed)} elapsed  ETA {eta_text}  "
                f"({rate:.2f} runs/s)")
        if self.tty:
            filled = int(round(self.width * done / max(self.total, 1)))
            self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {text}\x1b[K")
            if done == self.total:
                self.stream.write("\n")
        elif done == self.total or elapsed - self._last_line >= self.interval_s:
            self._last_line = elapsed
            self.stream.write(f"sweep: {text}\n")
        self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60:02d}:{rest % 60:02d}"


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did."""

    total: int
    ran: int
    skipped: int
    wall_time_s: float
    nothing_to_do: bool = False
    #: The files written into the folder: results.parquet and the report's files.
    written: list = field(default_factory=list)


def prepare(spec: SweepSpec, out_dir: str | Path, source: str = "--out", fresh: bool = False,
            locked: bool = False) -> tuple[ResultStore, list, list]:
    """Check the folder (read only) and find the runs still to do: ``(store, runs, pending)``.

    ``fresh``: what a sweep in the folder wrote is to be discarded (every run is pending).
    ``locked``: the caller holds the folder's :class:`auvpf.io.OutputLock`.

    Raises
    ------
    InputError
        The folder holds another spec's results, or something that is not a sweep.
    """
    store = ResultStore(out_dir, spec, source, fresh=fresh, locked=locked)
    store.check()
    runs = spec.runs()
    return store, runs, store.pending(runs)


def run_sweep(spec: SweepSpec, out_dir: str | Path, jobs: int = 1, dask: str | None = None,
              progress: Callable[[int], None] | None = None, batch_size: int | None = None,
              report: bool = True, engine=None, close_engine: bool = True,
              fresh: bool = False, locked: bool = False) -> SweepOutcome:
    """Run (or resume) a sweep into ``out_dir``.

    Parameters
    ----------
    spec : SweepSpec
    out_dir : path-like
    jobs : int
        Pool workers (``1``: in this process) or Dask local workers.
    dask : str or None
        ``"local"`` or a scheduler address (``tcp://HOST:8786``); ``None``: the pool.
    progress : callable or None
        ``progress(done_now)`` after each batch (see :class:`SweepProgress`).
    batch_size : int or None
        Runs per task (:func:`auvpf.parallel.batches_of`); results do not depend on it.
    report : bool
        Write ``summary.md`` and the figures.
    engine : object or None
        An engine already made (:func:`auvpf.studies.engine.make_engine`); closed here unless
        ``close_engine`` is false (the caller closes it).
    fresh : bool
        Discard what a sweep in ``out_dir`` wrote (another spec's, or of input files that
        changed since) and run everything.
    locked : bool
        The caller holds the folder's :class:`auvpf.io.OutputLock` (else it is taken here,
        for as long as the sweep writes).

    Returns
    -------
    SweepOutcome
    """
    start = time.perf_counter()
    store, runs, pending = prepare(spec, out_dir, fresh=fresh, locked=locked)
    if not pending and store.results_complete(runs) and (
            not report or (Path(out_dir) / "summary.md").is_file()):
        if engine is not None and close_engine:
            engine.close()
        return SweepOutcome(len(runs), 0, len(runs), time.perf_counter() - start, True)
    if pending and engine is None:
        engine = make_engine(spec, jobs, dask, len(pending))  # before anything is written
    failed = True  # an interruption or a failure: the engine's workers are killed
    try:
        with store:
            if pending:
                done = 0
                for rows in engine.map(batches_of(pending, engine.workers, batch_size)):
                    store.write_part(rows)
                    done += len(rows)
                    if progress is not None:
                        progress(done)
            table = store.assemble(runs)
            written = [store.results_path]
            if report:
                from .report import write_report

                written += write_report(table.to_pandas(), spec, store.directory)
        failed = False
    finally:
        if engine is not None and close_engine:
            engine.close(kill=failed)
    return SweepOutcome(len(runs), len(pending), len(runs) - len(pending),
                        time.perf_counter() - start, written=written)


def throughput(spec: SweepSpec, jobs: tuple[int, ...] = (1, 2), dask: bool = True,
               batch_size: int | None = None, stream: TextIO | None = None,
               repeats: int = 3) -> dict:
    """Sweep throughput (runs/s) of the same spec with pool workers and a Dask local cluster.

    Each measurement runs the whole spec into a fresh temporary folder (parts, assembly; no
    report) with the engine already started and warmed up, and stops the engine after the
    clock: start-up and shut-down are reported apart (``*_startup_s``, ``*_shutdown_s``).
    The engines are measured in turn, ``repeats`` times, and the median wall time of each is
    kept, so that the noise of a shared machine hits every engine alike. Results are checked
    to be identical across engines and repeats.

    Returns
    -------
    dict
        ``runs``, ``repeats``; ``pool_<n>_runs_per_s``, ``pool_<n>_startup_s`` and
        ``pool_<n>_shutdown_s`` for each ``n`` in ``jobs``; the same ``dask_local_<n>_*``
        for the largest ``n``; ``parallel_efficiency`` (largest pool over ``n`` x the
        1-worker rate) and ``dask_over_pool`` (Dask rate over the pool's with as many
        workers); ``identical_results``.
    """
    from ..simulation import warm_up
    from .store import read_results, warm_up_io

    warm_up()
    warm_up_io()
    out: dict = {"runs": spec.n_runs, "repeats": int(repeats)}
    frames = []
    configs = [("pool", n) for n in jobs] + ([("dask_local", max(jobs))] if dask else [])
    walls: dict = {c: [] for c in configs}
    starts: dict = {c: [] for c in configs}
    stops: dict = {c: [] for c in configs}
    for _ in range(max(1, int(repeats))):
        for kind, n in configs:
            t0 = time.perf_counter()
            engine = make_engine(spec, n, "local" if kind == "dask_local" else None)
            starts[(kind, n)].append(time.perf_counter() - t0)
            with tempfile.TemporaryDirectory(prefix="auvpf-throughput-") as tmp:
                t0 = time.perf_counter()
                try:
                    run_sweep(spec, Path(tmp) / "sweep", batch_size=batch_size, report=False,
                              engine=engine, close_engine=False)
                    walls[(kind, n)].append(time.perf_counter() - t0)
                finally:
                    t1 = time.perf_counter()
                    engine.close()  # shutting a cluster down is not throughput
                    stops[(kind, n)].append(time.perf_counter() - t1)
                frames.append(read_results(Path(tmp) / "sweep"))
            if stream is not None:
                stream.write(f"{kind} x{n}: {spec.n_runs / walls[(kind, n)][-1]:.3f} runs/s\n")
    for kind, n in configs:
        out[f"{kind}_{n}_runs_per_s"] = spec.n_runs / statistics.median(walls[(kind, n)])
        out[f"{kind}_{n}_startup_s"] = statistics.median(starts[(kind, n)])
        out[f"{kind}_{n}_shutdown_s"] = statistics.median(stops[(kind, n)])
    top = max(jobs)
    out["parallel_efficiency"] = out[f"pool_{top}_runs_per_s"] / (
        top * out[f"pool_{min(jobs)}_runs_per_s"] / min(jobs))
    if dask:
        out["dask_over_pool"] = out[f"dask_local_{top}_runs_per_s"] / out[
            f"pool_{top}_runs_per_s"]
    out["identical_results"] = all(f.equals(frames[0]) for f in frames[1:])
    return out


def main_throughput(argv=None) -> int:  # pragma: no cover - a benchmark entry point
    """``python -m auvpf.studies.sweep SPEC``: print :func:`throughput` as JSON."""
    import json

    from .spec import load_spec

    argv = sys.argv[1:] if argv is None else argv
    result = throughput(load_spec(argv[0]), stream=sys.stderr)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main_throughput())
