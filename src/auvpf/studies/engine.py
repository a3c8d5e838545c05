"""Engines that execute batches of runs: in this process, a process pool, or Dask.

Every engine has ``workers``, ``map(batches)`` (yields each batch's rows as it finishes, in
completion order) and ``close()``. A run's result depends on its key alone
(:mod:`auvpf.studies.uncertainty`), so every engine and any number of workers give the same
rows, bit for bit; the rows are put in product order by :mod:`auvpf.studies.store`.

* :class:`SerialEngine` -- in this process (``--jobs 1``).
* :class:`PoolEngine` -- a process pool on this machine (fork). The workers inherit the
  compiled kernels from the parent (warmed up before the fork), die with it, ignore SIGINT
  and are killed when the sweep is interrupted: :mod:`auvpf.workers`, the mechanism of
  ``table1``'s pool too. A worker killed from outside is :class:`WorkerLost` (exit code 1).
* :class:`DaskEngine` -- Dask distributed (the optional extra ``cluster``): ``local`` starts
  a :class:`distributed.LocalCluster` (``n_workers = jobs``, one thread each, processes),
  ``tcp://HOST:PORT`` uses a running scheduler. The spec is scattered to the workers once;
  each task is a batch of runs.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..inputs import InputError
from ..io import OutputError
from ..workers import (
    broken_pool_signal,
    die_with_parent,
    init_worker,
    raise_if_signalled,
    signals_blocked,
    stop_pool,
    worker_failure,
)
from .runs import run_batch, warm_up
from .spec import Run, SweepSpec

#: Seconds to wait for a Dask scheduler to answer.
DASK_CONNECT_TIMEOUT_S = 5
#: How often (s) the parent looks for a stop signal while it waits for the workers.
POLL_S = 0.2


class WorkerLost(OutputError):
    """A worker process (or the only Dask worker) ended before its batch was done."""


def batches_of(runs: Sequence[Run], workers: int, batch_size: int | None = None
               ) -> list[list[Run]]:
    """Split ``runs`` (in order) into batches.

    The default size aims at >= 8 batches per worker (load balance and little work lost on a
    kill) and at most 8 runs per batch (overhead per task is then negligible).
    """
    if batch_size is None:
        batch_size = max(1, min(8, -(-len(runs) // (8 * max(workers, 1)))))
    return [list(runs[i:i + batch_size]) for i in range(0, len(runs), batch_size)]


class SerialEngine:
    """Runs the batches in this process, in order."""

    name = "serial"

    def __init__(self, spec: SweepSpec):
        self.spec = spec
        self.workers = 1

    def map(self, batches: Sequence[Sequence[Run]]) -> Iterator[list[dict]]:
        """Each batch's rows, in order."""
        for batch in batches:
            rows = run_batch(self.spec, batch)
            raise_if_signalled()
            yield rows

    def close(self, kill: bool = False) -> None:
        """Nothing to release."""


# ---------------------------------------------------------------------- process pool
_WORKER_SPEC: SweepSpec | None = None


def _pool_init(parent_pid: int, spec: SweepSpec) -> None:
    global _WORKER_SPEC
    init_worker(parent_pid)
    _WORKER_SPEC = spec


def _pool_batch(runs: Sequence[Run]) -> list[dict]:
    return run_batch(_WORKER_SPEC, runs)


class PoolEngine:
    """A pool of ``jobs`` forked worker processes on this machine."""

    name = "pool"

    def __init__(self, spec: SweepSpec, jobs: int):
        import multiprocessing

        self.spec = spec
        self.workers = int(jobs)
        warm_up()  # compiled once here; the forks inherit it
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("fork"),
            initializer=_pool_init, initargs=(os.getpid(), spec))

    def map(self, batches: Sequence[Sequence[Run]]) -> Iterator[list[dict]]:
        """Each batch's rows as it finishes.

        Raises
        ------
        WorkerLost
            A worker was killed from outside (not by a stop signal of the sweep).
        """
        with signals_blocked():  # the first submit forks the workers
            pending = {self._pool.submit(_pool_batch, list(b)) for b in batches}
        try:
            while pending:
                finished, pending = wait(pending, timeout=POLL_S,
                                         return_when=FIRST_COMPLETED)
                raise_if_signalled()
                for future in finished:
                    try:
                        rows = future.result()
                    except BrokenProcessPool:
                        raise_if_signalled(broken_pool_signal(self._pool))
                        raise WorkerLost(f"a worker process ended unexpectedly "
                                         f"({worker_failure(self._pool)})") from None
                    yield rows
        finally:
            for future in pending:
                future.cancel()

    def close(self, kill: bool = False) -> None:
        """Stop the workers (pending batches are cancelled); ``kill``: at once (SIGKILL)."""
        stop_pool(self._pool, kill)


# ---------------------------------------------------------------------- Dask
def _dask_worker_setup(local: bool) -> int:
    """On each Dask worker: die with the parent (local cluster only), load the kernels."""
    if local:
        die_with_parent(os.getppid())
    warm_up()
    return os.getpid()


def _dask_batch(spec: SweepSpec, runs: Sequence[Run]) -> list[dict]:
    return run_batch(spec, runs)


class DaskEngine:
    """Batches as Dask tasks, on a local cluster (``address="local"``) or a running one.

    Raises
    ------
    InputError
        Dask is not installed (the ``cluster`` extra), or the scheduler at ``address`` does
        not answer within :data:`DASK_CONNECT_TIMEOUT_S`.
    """

    name = "dask"

    def __init__(self, spec: SweepSpec, address: str, jobs: int):
        try:
            import distributed
        except ImportError:
            raise InputError("--dask", "", "needs Dask distributed (the extra 'cluster'): "
                                           "pip install '.[cluster]' in a clone of auvpf, "
                                           "or pip install 'dask[distributed]'") from None
        self.spec = spec
        self.address = address
        self.cluster = None
        self.local = address == "local"
        try:
            if self.local:
                # the worker processes ignore SIGINT: a Ctrl-C (sent to the whole process
                # group) is this process's to handle, and it stops them
                self.cluster = distributed.LocalCluster(
                    n_workers=int(jobs), threads_per_worker=1, processes=True,
                    dashboard_address=None, silence_logs=logging.ERROR,
                    preload=[IGNORE_SIGINT_PRELOAD])
                self.client = distributed.Client(self.cluster,
                                                 timeout=DASK_CONNECT_TIMEOUT_S)
            else:
                self.client = distributed.Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
        except Exception as exc:  # OSError, TimeoutError, ValueError (a malformed address)
            self.close(kill=True)
            raise InputError("--dask", "", _connect_failure(address, exc)) from None
        except MemoryError:  # a service that is not Dask sent a huge "frame length"
            self.close(kill=True)
            raise InputError("--dask", "", _connect_failure(address, MemoryError())) from None
        self.client.run(_dask_worker_setup, self.local)
        self.workers = max(1, sum(w.get("nthreads", 1) for w in
                                  self.client.scheduler_info()["workers"].values()))
        self._spec_future = self.client.scatter(spec, broadcast=True, hash=False)

    def map(self, batches: Sequence[Sequence[Run]]) -> Iterator[list[dict]]:
        """Each batch's rows as it finishes."""
        from distributed import as_completed

        futures = [self.client.submit(_dask_batch, self._spec_future, list(b), pure=False)
                   for b in batches]
        try:
            for future in as_completed(futures):
                raise_if_signalled()
                try:
                    rows = future.result()
                except Exception as exc:
                    if type(exc).__name__ in LOST_WORKER_ERRORS:
                        raise WorkerLost(f"the Dask worker running a batch was lost "
                                         f"({type(exc).__name__}: "
                                         f"{' '.join(str(exc).split())[:120]}); are the "
                                         f"workers of {self.address} still running?") from None
                    raise
                yield rows
        finally:
            for future in futures:
                future.cancel()

    def close(self, kill: bool = False) -> None:
        """Disconnect; stop the local cluster. ``kill`` (an interruption, a failure): the
        Dask loggers are silenced first, so that the shutdown adds no lines of its own."""
        if kill:
            for name in ("distributed", "tornado", "asyncio"):
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        for thing in (getattr(self, "client", None), self.cluster):
            if thing is not None:
                with contextlib.suppress(Exception):
                    thing.close()
        self.cluster = None


#: A Dask preload (the text of a script, run in each local worker process as it starts):
#: ignore SIGINT.
IGNORE_SIGINT_PRELOAD = "import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
#: Exceptions (by name) of a Dask future whose worker went away, not of the run itself.
LOST_WORKER_ERRORS = frozenset({"KilledWorker", "FutureCancelledError", "CancelledError",
                                "CommClosedError", "FutureLostError"})


def _connect_failure(address: str, exc: BaseException) -> str:
    """Why connecting to ``address`` failed, in words."""
    if isinstance(exc, MemoryError) or type(exc).__name__ in (
            "ValueError", "TypeError", "UnpicklingError", "ExtraData", "UnpackValueError",
            "FormatError", "OverflowError"):
        return (f"the service at {address!r} does not speak the Dask protocol (is it a Dask "
                f"scheduler? start one with: dask scheduler)")
    reason = " ".join(str(exc).split())[:200] or type(exc).__name__
    return f"cannot connect to the Dask scheduler at {address!r}: {reason}"


def check_dask_address(text) -> str:
    """``--dask``: ``local`` or a scheduler address (``tcp://HOST:PORT``, ``HOST:PORT``).

    Raises
    ------
    InputError
        Not a string, empty or blank, or with a NUL byte or a blank inside.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError("--dask", "", f"expected 'local' or a scheduler address such as "
                                       f"tcp://HOST:8786, got {text!r}")
    if any(c.isspace() or c == "\x00" for c in text.strip()):
        raise InputError("--dask", "", f"expected 'local' or a scheduler address such as "
                                       f"tcp://HOST:8786 (no blanks), got {text!r}")
    return text.strip()


def worker_count(jobs: int, runs: int) -> int:
    """Workers to start for ``runs`` runs with ``--jobs jobs``: never more than the runs."""
    return max(1, min(int(jobs), int(runs)))


def make_engine(spec: SweepSpec, jobs: int, dask: str | None = None,
                runs: int | None = None):
    """The engine for ``--jobs`` and ``--dask`` (``None``: the pool, or serial for 1 job).

    ``runs``: the number of runs to do; the pool and a local Dask cluster start at most that
    many workers (:func:`worker_count`).
    """
    if runs is not None:
        jobs = worker_count(jobs, runs)
    if dask is not None:
        return DaskEngine(spec, dask, jobs)
    if jobs <= 1:
        return SerialEngine(spec)
    return PoolEngine(spec, jobs)
