"""Test configuration.

Hypothesis runs derandomized: the examples are a fixed function of each test, so a CI run is
reproducible and cannot fail by the luck of a seed. For a fresh random search, run
``pytest --hypothesis-profile=explore``.

With pytest-xdist on two or more workers (``make test``), two things keep both cores busy:

* the numba kernels are compiled first, in two processes side by side that share the work
  kernel by kernel (``tests/_warm_kernels.py``), so that the workers load them from the
  on-disk cache instead of each compiling the same kernels at the same time on a fresh clone;
  the workers then share what the tests still compile the same way (the same file locks);
* tests marked ``slow`` (whole missions, seconds each) run first, so that the run does not
  end with one worker busy on a long test while the other has nothing left.
"""

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hypothesis import settings

settings.register_profile("default", derandomize=True, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=500)
settings.load_profile("default")

WARM_KERNELS = Path(__file__).with_name("_warm_kernels.py")
#: The groups each warm-up process runs, in order (tests/_warm_kernels.py): DROP-Sphere's
#: controller in one while the other compiles the plant and the filter, then both the layout
#: path, one kernel at a time (measured on a cold cache: 75 s; 101 s for drop+layout against
#: layout+drop, whose shared first kernels made one process wait for the other)
WARM_UP_ORDERS = (("drop", "layout"), ("plant", "layout", "drop"))
#: The environment variable naming the session's folder of compile locks (set for the workers)
COMPILE_LOCKS = "AUVPF_TEST_COMPILE_LOCKS"


def _parallel_workers(config) -> int:
    """The number of xdist workers this session starts (0 without xdist or in a worker)."""
    if hasattr(config, "workerinput"):
        return 0
    n = getattr(config.option, "numprocesses", None)
    return n if isinstance(n, int) else 0


def pytest_sessionstart(session):
    """Compile the kernels in two processes before xdist's workers start."""
    if _parallel_workers(session.config) < 2:
        return
    start = time.perf_counter()
    env = dict(os.environ, MPLBACKEND="Agg")
    # the workers start after this hook and inherit the folder (pytest_configure below)
    locks = os.environ[COMPILE_LOCKS] = tempfile.mkdtemp(prefix="auvpf-warm-")
    procs = {order: subprocess.Popen([sys.executable, str(WARM_KERNELS), locks, *order],
                                     env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True)
             for order in WARM_UP_ORDERS}
    failed = []
    for order, proc in procs.items():
        output, _ = proc.communicate()
        if proc.returncode != 0:
            failed.append(f"{' then '.join(order)} (exit {proc.returncode}):\n{output}")
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(f"numba kernels ready in {time.perf_counter() - start:.0f} s "
                            f"(tests/_warm_kernels.py, two processes)")
        for text in failed:  # the tests that need those kernels then fail on their own
            reporter.write_line(f"warning: kernel warm-up failed: {text}")


def pytest_configure(config):
    """In an xdist worker of a session that warmed up: compile one kernel at a time with the
    other worker (two tests on a kernel the warm-up does not compile, such as the public MPC
    wrappers, would otherwise compile it twice side by side)."""
    locks = os.environ.get(COMPILE_LOCKS)
    if hasattr(config, "workerinput") and locks and Path(locks).is_dir():
        from _warm_kernels import _compile_one_at_a_time

        _compile_one_at_a_time(Path(locks))


def pytest_sessionfinish(session):
    """The session's lock folder goes with it (the controller's, after the workers ended)."""
    if not hasattr(session.config, "workerinput"):
        locks = os.environ.pop(COMPILE_LOCKS, None)
        if locks:
            shutil.rmtree(locks, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    """Tests marked ``slow`` first, each group in its collection order."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
