"""Memory of a process tree (Linux ``/proc``), and Table I timed in a fresh interpreter.

* :func:`time_table1`: wall time and peak memory of ``run_table1(jobs)`` in a new
  ``python -c`` process, so that start-up, imports and numba compilation or cache loading are
  counted;
* :class:`TreeMemorySampler`: the largest summed proportional set size (PSS) of a process and
  its descendants, sampled in a thread;
* :func:`process_tree`, :func:`pss_kb`: the ``/proc`` readers it uses.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import subprocess
import sys
import threading
import time
from pathlib import Path

_TABLE1_CHILD = """\
import json, resource, time
start = time.perf_counter()
from auvpf.experiments import run_table1
run = run_table1(jobs={jobs})
print(json.dumps({{"rows": len(run.rows), "inner_wall_s": time.perf_counter() - start,
                  "self_maxrss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                  "children_maxrss": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}}))
"""


def maxrss_mb(value: float) -> float:
    """``ru_maxrss`` in MB (it is KiB on Linux, bytes on macOS)."""
    return float(value) / (1024.0 * 1024.0 if sys.platform == "darwin" else 1024.0)


def process_tree(root: int) -> list[int]:
    """``root`` and its descendants' process ids (Linux ``/proc``; just ``[root]`` elsewhere)."""
    parents: dict[int, list[int]] = {}
    with contextlib.suppress(OSError):
        for entry in os.scandir("/proc"):
            if not entry.name.isdigit():
                continue
            try:
                stat = Path(entry.path, "stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            parents.setdefault(ppid, []).append(int(entry.name))
    tree, todo = [], [root]
    while todo:
        pid = todo.pop()
        tree.append(pid)
        todo.extend(parents.get(pid, []))
    return tree


def pss_kb(pid: int) -> int:
    """Proportional set size of ``pid`` (KiB; a shared page is split between its users); 0 if
    unknown (no ``/proc/<pid>/smaps_rollup``, or the process ended)."""
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return 0


class TreeMemorySampler:
    """Largest summed PSS (KiB) of a process tree, sampled every ``interval_s`` (s) in a thread.

    A context manager: sampling starts on entry and stops on exit; :attr:`peak_kb` and
    :attr:`samples` hold the result.
    """

    def __init__(self, pid: int, interval_s: float = 0.25):
        self.pid, self.interval_s = pid, interval_s
        self.peak_kb = 0
        self.samples = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            total = sum(pss_kb(pid) for pid in process_tree(self.pid))
            self.peak_kb = max(self.peak_kb, total)
            self.samples += 1
            self._stop.wait(self.interval_s)

    def __enter__(self) -> TreeMemorySampler:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def time_table1(jobs: int = 2, python: str | None = None, timeout_s: float = 3600.0) -> dict:
    """Wall time and peak memory of ``run_table1(jobs=jobs)`` in a fresh interpreter.

    Parameters
    ----------
    jobs : int
        Worker processes of :func:`auvpf.experiments.run_table1`.
    python : str or None
        The interpreter (None: this one, ``sys.executable``).
    timeout_s : float
        Give up after this long (s).

    Returns
    -------
    dict
        ``wall_s`` (s, start of the interpreter to its exit, measured here), ``inner_wall_s``
        (s, measured in the child from before its import of auvpf), ``peak_rss_mb`` (MB,
        ``RUSAGE_CHILDREN`` ``ru_maxrss`` of this process after the child ended: the largest
        single process of the child's tree; meaningful when no larger child ran before),
        ``rss_mb_by_process`` (the child's own peak, its largest worker's, and
        ``sum_upper_bound`` = own + ``jobs`` x worker, which counts pages the forked workers
        share with their parent several times), ``peak_pss_total_mb`` (the largest sum over
        the process tree of the proportional set size, each shared page counted once, sampled
        every 0.25 s; Linux only, else None), ``memory_samples``, ``rows``, ``jobs``.

    Raises
    ------
    RuntimeError
        The child failed or did not finish in time.
    """
    code = _TABLE1_CHILD.format(jobs=int(jobs))
    start = time.perf_counter()
    proc = subprocess.Popen([python or sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    with TreeMemorySampler(proc.pid) as sampler:
        try:
            stdout, stderr = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise RuntimeError(f"run_table1 did not finish in {timeout_s:.0f} s") from None
    wall = time.perf_counter() - start
    peak = maxrss_mb(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    if proc.returncode != 0:
        raise RuntimeError(f"run_table1 failed (exit code {proc.returncode}): "
                           f"{stderr.strip()[-2000:]}")
    report = json.loads(stdout.strip().splitlines()[-1])
    own, worker = maxrss_mb(report["self_maxrss"]), maxrss_mb(report["children_maxrss"])
    return {"wall_s": wall, "inner_wall_s": float(report["inner_wall_s"]),
            "peak_rss_mb": peak, "rows": int(report["rows"]), "jobs": int(jobs),
            "peak_pss_total_mb": sampler.peak_kb / 1024.0 if sampler.peak_kb else None,
            "memory_samples": sampler.samples,
            "rss_mb_by_process": {"main": own, "largest_worker": worker,
                                  "sum_upper_bound": own + int(jobs) * worker}}
