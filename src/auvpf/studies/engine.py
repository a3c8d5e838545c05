"""Engines that execute batches of runs: in this process, a process pool, or Dask.

Every engine has ``workers``, ``map(batches)`` (yields each batch's rows as it finishes, in
completion order) and ``close()``. A run's result depends on its key alone
(:mod:`auvpf.studies.uncertainty`), so every engine and any number of workers give the same
rows, bit for bit; the rows are put in product order by :mod:`auvpf.studies.store`.

* :class:`SerialEngine` -- in this process (``--jobs 1``).
* :class:`PoolEngine` -- a process pool on this machine (fork). The workers inherit the
  compiled kernels from the parent (warmed up before the fork) and die with it: each worker
  asks the kernel for ``SIGKILL`` when its parent dies (``prctl(PR_SET_PDEATHSIG)``, Linux).
* :class:`DaskEngine` -- Dask distributed (the optional extra ``cluster``): ``local`` starts
  a :class:`distributed.LocalCluster` (``n_workers = jobs``, one thread each, processes),
  ``tcp://HOST:PORT`` uses a running scheduler. The spec is scattered to the workers once;
  each task is a batch of runs.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import signal
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from ..inputs import InputError
from .runs import run_batch, warm_up
from .spec import Run, SweepSpec

#: ``prctl`` option: the signal sent to this process when its parent dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1
#: Seconds to wait for a Dask scheduler to answer.
DASK_CONNECT_TIMEOUT_S = 5


def die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent dies (no-op elsewhere).

    If the parent died before the request took effect, end now.
    """
    parent = os.getppid()
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:
        os._exit(1)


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
            yield run_batch(self.spec, batch)

    def close(self) -> None:
        """Nothing to release."""


# ---------------------------------------------------------------------- process pool
_WORKER_SPEC: SweepSpec | None = None


def _pool_init(spec: SweepSpec) -> None:
    global _WORKER_SPEC
    die_with_parent()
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
            initializer=_pool_init, initargs=(spec,))

    def map(self, batches: Sequence[Sequence[Run]]) -> Iterator[list[dict]]:
        """Each batch's rows as it finishes."""
        pending = {self._pool.submit(_pool_batch, list(b)) for b in batches}
        try:
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    yield future.result()
        finally:
            for future in pending:
                future.cancel()

    def close(self) -> None:
        """Stop the workers (pending batches are cancelled)."""
        self._pool.shutdown(wait=True, cancel_futures=True)


# ---------------------------------------------------------------------- Dask
def _dask_worker_setup(local: bool) -> int:
    """On each Dask worker: die with the parent (local cluster only), load the kernels."""
    if local:
        die_with_parent()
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
            raise InputError("--dask", "", "needs Dask distributed: pip install "
                                           "'auvpf[cluster]'") from None
        self.spec = spec
        self.address = address
        self.cluster = None
        self.local = address == "local"
        try:
            if self.local:
                self.cluster = distributed.LocalCluster(
                    n_workers=int(jobs), threads_per_worker=1, processes=True,
                    dashboard_address=None, silence_logs=logging.ERROR)
                self.client = distributed.Client(self.cluster,
                                                 timeout=DASK_CONNECT_TIMEOUT_S)
            else:
                self.client = distributed.Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
        except Exception as exc:  # OSError, TimeoutError, ValueError (a malformed address)
            self.close()
            reason = " ".join(str(exc).split())[:200] or type(exc).__name__
            raise InputError("--dask", "", f"cannot connect to the Dask scheduler at "
                                           f"{address!r}: {reason}") from None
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
                yield future.result()
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        """Disconnect; stop the local cluster."""
        for thing in (getattr(self, "client", None), self.cluster):
            if thing is not None:
                with contextlib.suppress(Exception):
                    thing.close()
        self.cluster = None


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
