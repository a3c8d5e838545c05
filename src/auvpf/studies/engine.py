"""The sweep on the package's one parallel engine (:mod:`auvpf.parallel`).

Each task is a batch of runs (:func:`auvpf.studies.runs.run_batch`), the context every worker
is given once is the spec, and the kernels are warmed up before the pool forks and on each
Dask worker (:func:`auvpf.simulation.warm_up`). A run's result depends on its key alone
(:mod:`auvpf.studies.uncertainty`), so every engine and any number of workers give the same
rows, bit for bit; the rows are put in product order by :mod:`auvpf.studies.store`.
"""

from __future__ import annotations

from .. import parallel
from ..inputs import InputError
from ..simulation import warm_up
from .runs import run_batch
from .spec import SweepSpec


def make_engine(spec: SweepSpec, jobs: int, dask: str | None = None,
                runs: int | None = None):
    """The engine for the sweep's ``--jobs`` and ``--dask`` (``None``: the pool, or serial
    for 1 job): :func:`auvpf.parallel.make_engine` running :func:`run_batch` on ``spec``.

    ``runs``: the number of runs to do; the pool and a local Dask cluster start at most that
    many workers (:func:`auvpf.parallel.worker_count`).
    """
    return parallel.make_engine(run_batch, spec, jobs, dask=dask, items=runs, warm_up=warm_up)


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
