"""The one parallel engine: a task mapped over batches of work items, in this process, in a
process pool, or on Dask.

``auvpf table1`` (the Table I cases, :func:`auvpf.experiments.runs.run_table1`) and ``auvpf
sweep`` (the runs of a spec, :mod:`auvpf.studies.engine`) both run on it. A *task* is a
module-level function ``task(context, items) -> list`` (one result per item); the *context*
is what every item needs (the sweep's spec; the cases, vehicle and settings of Table I) and
is given to each worker once; a *batch* is a list of items, one unit of work.

Every engine has ``workers``, ``map(batches)`` (yields each batch's results as it finishes:
in completion order, and in the order of the batches among those that finish together) and
``close(kill=False)``. A result must depend on its item alone, so that every engine and any
number of workers give the same results, bit for bit.

* :class:`SerialEngine` -- in this process (``--jobs 1``).
* :class:`PoolEngine` -- a process pool on this machine (forked where the platform can). The
  workers inherit the compiled kernels from the parent (warmed up before the fork), die with
  it, ignore SIGINT and are killed when the command is interrupted: :mod:`auvpf.workers`. A
  worker killed from outside is :class:`WorkerLost`.
* :class:`DaskEngine` -- Dask distributed (the optional extra ``cluster``): ``local`` starts
  a :class:`distributed.LocalCluster` (``n_workers = jobs``, one thread each, processes),
  ``tcp://HOST:PORT`` uses a running scheduler. The context is scattered to the workers
  once; each task is a batch.

:func:`make_engine` picks one for ``--jobs`` and ``--dask``.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from .inputs import InputError
from .io import OutputError
from .workers import (
    broken_pool_signal,
    die_with_parent,
    init_worker,
    raise_if_signalled,
    signals_blocked,
    stop_pool,
    worker_failure,
)

#: ``task(context, items) -> list``: one result per item (a module-level function, so that a
#: Dask worker or a spawned process can import it).
Task = Callable[[Any, list], list]
#: Seconds to wait for a Dask scheduler to answer.
DASK_CONNECT_TIMEOUT_S = 5
#: How often (s) the parent looks for a stop signal while it waits for the workers.
POLL_S = 0.2


class WorkerLost(OutputError):
    """A worker process (or the only Dask worker) ended before its batch was done."""


def batches_of(items: Sequence, workers: int, batch_size: int | None = None) -> list[list]:
    """Split ``items`` (in order) into batches.

    The default size aims at >= 8 batches per worker (load balance and little work lost on a
    kill) and at most 8 items per batch (overhead per task is then negligible).
    """
    if batch_size is None:
        batch_size = max(1, min(8, -(-len(items) // (8 * max(workers, 1)))))
    return [list(items[i:i + batch_size]) for i in range(0, len(items), batch_size)]


def worker_count(jobs: int, items: int) -> int:
    """Workers to start for ``items`` work items with ``--jobs jobs``: never more than the
    items."""
    return max(1, min(int(jobs), int(items)))


class SerialEngine:
    """Runs the batches in this process, in order."""

    name = "serial"

    def __init__(self, task: Task, context: Any):
        self.task, self.context = task, context
        self.workers = 1

    def map(self, batches: Sequence[Sequence]) -> Iterator[list]:
        """Each batch's results, in order."""
        for batch in batches:
            results = self.task(self.context, list(batch))
            raise_if_signalled()
            yield results

    def close(self, kill: bool = False) -> None:
        """Nothing to release."""


# ---------------------------------------------------------------------- process pool
#: ``(task, context)`` in a pool worker (set by its initializer).
_WORKER_TASK: tuple[Task, Any] | None = None


def _pool_init(parent_pid: int, task: Task, context: Any) -> None:
    global _WORKER_TASK
    init_worker(parent_pid)
    _WORKER_TASK = (task, context)


def _pool_batch(items: list) -> list:
    task, context = _WORKER_TASK
    return task(context, items)


def _pool_context() -> multiprocessing.context.BaseContext:
    """Fork where it exists (workers inherit the warmed-up kernels), else the default."""
    if "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context()


class PoolEngine:
    """A pool of ``jobs`` worker processes on this machine (forked where possible).

    ``warm_up`` (if given) runs here first, so that the forked workers inherit the compiled
    kernels; the workers start with the first :meth:`map`.
    """

    name = "pool"

    def __init__(self, task: Task, context: Any, jobs: int,
                 warm_up: Callable[[], object] | None = None):
        self.task, self.context = task, context
        self.workers = int(jobs)
        if warm_up is not None:
            warm_up()
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers, mp_context=_pool_context(),
            initializer=_pool_init, initargs=(os.getpid(), task, context))

    def map(self, batches: Sequence[Sequence]) -> Iterator[list]:
        """Each batch's results as it finishes (batches that finish together: in order).

        Raises
        ------
        WorkerLost
            A worker was killed from outside (not by a stop signal of the command).
        """
        with signals_blocked():  # the first submit forks the workers
            order = {self._pool.submit(_pool_batch, list(b)): i for i, b in enumerate(batches)}
        pending = set(order)
        try:
            while pending:
                finished, pending = wait(pending, timeout=POLL_S,
                                         return_when=FIRST_COMPLETED)
                raise_if_signalled()
                for future in sorted(finished, key=order.__getitem__):
                    try:
                        results = future.result()
                    except BrokenProcessPool:
                        raise_if_signalled(broken_pool_signal(self._pool))
                        raise WorkerLost(f"a worker process ended unexpectedly "
                                         f"({worker_failure(self._pool)})") from None
                    yield results
        finally:
            for future in pending:
                future.cancel()

    def close(self, kill: bool = False) -> None:
        """Stop the workers (pending batches are cancelled); ``kill``: at once (SIGKILL)."""
        stop_pool(self._pool, kill)


# ---------------------------------------------------------------------- Dask
def _dask_worker_setup(local: bool, warm_up: Callable[[], object] | None) -> int:
    """On each Dask worker: die with the parent and keep Dask's own log lines off the terminal
    (local cluster only: its workers share this command's stderr, where a Ctrl-C's shutdown
    made a worker log "Failed to communicate with scheduler during heartbeat" with its
    traceback; a failed batch still reaches the parent through its future), load the
    kernels."""
    if local:
        die_with_parent(os.getppid())
        for name in ("distributed", "tornado", "asyncio"):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    if warm_up is not None:
        warm_up()
    return os.getpid()


class DaskEngine:
    """Batches as Dask tasks, on a local cluster (``address="local"``) or a running one.

    ``warm_up`` (if given) runs on every worker before the first batch.

    Raises
    ------
    InputError
        Dask is not installed (the ``cluster`` extra), or the scheduler at ``address`` does
        not answer within :data:`DASK_CONNECT_TIMEOUT_S`.
    """

    name = "dask"

    def __init__(self, task: Task, context: Any, address: str, jobs: int,
                 warm_up: Callable[[], object] | None = None):
        try:
            import distributed
        except ImportError:
            raise InputError("--dask", "", "needs Dask distributed (the extra 'cluster'): "
                                           "pip install '.[cluster]' in a clone of auvpf, "
                                           "or pip install 'dask[distributed]'") from None
        self.task, self.context = task, context
        self.address = address
        self.cluster = None
        self.local = address == "local"
        try:
            if self.local:
                # the worker processes ignore SIGINT: a Ctrl-C (sent to the whole process
                # group) is this process's to handle, and it stops them
                # no dashboard; the scheduler's HTTP server (health, metrics) still starts,
                # by default on port 8787, and with that port taken (another cluster, a second
                # sweep) distributed printed a three-line "Port 8787 is already in use"
                # warning: a free port of the system's choosing instead
                self.cluster = distributed.LocalCluster(
                    n_workers=int(jobs), threads_per_worker=1, processes=True,
                    dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                    silence_logs=logging.ERROR, preload=[IGNORE_SIGINT_PRELOAD])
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
        self.client.run(_dask_worker_setup, self.local, warm_up)
        self.workers = max(1, sum(w.get("nthreads", 1) for w in
                                  self.client.scheduler_info()["workers"].values()))
        self._context_future = self.client.scatter(context, broadcast=True, hash=False)

    def map(self, batches: Sequence[Sequence]) -> Iterator[list]:
        """Each batch's results as it finishes."""
        from distributed import as_completed

        futures = [self.client.submit(self.task, self._context_future, list(b), pure=False)
                   for b in batches]
        try:
            for future in as_completed(futures):
                raise_if_signalled()
                try:
                    results = future.result()
                except Exception as exc:
                    if type(exc).__name__ in LOST_WORKER_ERRORS:
                        raise WorkerLost(f"the Dask worker running a batch was lost "
                                         f"({type(exc).__name__}: "
                                         f"{' '.join(str(exc).split())[:120]}); are the "
                                         f"workers of {self.address} still running?") from None
                    raise
                yield results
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


def make_engine(task: Task, context: Any, jobs: int, dask: str | None = None,
                items: int | None = None, warm_up: Callable[[], object] | None = None):
    """The engine for ``--jobs`` and ``--dask`` (``None``: the pool, or serial for 1 job).

    Parameters
    ----------
    task, context
        What each worker runs (:data:`Task`) and what it is given once.
    jobs : int
        Workers (``1``: this process).
    dask : str or None
        ``"local"`` or a scheduler address; ``None``: no Dask.
    items : int or None
        Work items to do: the pool and a local Dask cluster start at most that many workers
        (:func:`worker_count`); one item runs in this process.
    warm_up : callable or None
        Readies the kernels: in this process before the pool forks, on each Dask worker. The
        serial engine does not call it.
    """
    if items is not None:
        jobs = worker_count(jobs, items)
    if dask is not None:
        return DaskEngine(task, context, dask, jobs, warm_up=warm_up)
    if jobs <= 1:
        return SerialEngine(task, context)
    return PoolEngine(task, context, jobs, warm_up=warm_up)
