"""SIGTERM and SIGINT that land while a pool's workers are being forked end the command
cleanly: exit code 143 / 130, exactly one ``error:`` line, no ``BrokenProcessPool``, no
``Exception ignored`` traceback, never swallowed (the command never runs on to exit 0), never
hangs, and no worker outlives it. One mechanism (:mod:`auvpf.workers`) for the sweeps' pool
and ``table1``'s.

Each try starts ``auvpf sweep --jobs 2`` (every run slowed down, so the sweep lasts), waits
for the first worker process to appear (the fork) or for the plan line (printed just before
the workers are forked), then sends the signal after a random delay of 0 to 30 ms or 0 to
100 ms; a bounded number of tries, each with a timeout.
"""

from __future__ import annotations

import os
import random
import select
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from auvpf import workers

pytestmark = pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="Linux /proc")

SRC = str(Path(__file__).resolve().parents[1] / "src")
WRAPPER = textwrap.dedent('''
    import sys
    import time

    import auvpf.studies.runs as runs
    from auvpf.cli import main

    real = runs.run_row


    def slow_row(spec, run):
        time.sleep(0.2)
        return real(spec, run)


    runs.run_row = slow_row
    sys.exit(main(sys.argv[1:]))
''')
TRIES = 6
BAD = ("Traceback", "Exception ignored", "BrokenProcessPool", "internal error")


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in "ZX"
    except OSError:
        return False


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    folder = tmp_path_factory.mktemp("signals")
    (folder / "m.yaml").write_text(yaml.safe_dump(
        {"name": "m", "waypoints": [[0, 0, 0], [12, 0, 1]]}))
    spec = folder / "spec.yaml"
    spec.write_text(yaml.safe_dump({"missions": ["m.yaml"], "methods": ["los"],
                                    "samples": 40, "max_time_s": 200,
                                    "uncertainty": {"current_estimate": {"bias_mps": 0.01}}}))
    wrapper = folder / "slow.py"
    wrapper.write_text(WRAPPER)
    return folder, spec, wrapper


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, word", [(signal.SIGTERM, 143, "SIGTERM"),
                                             (signal.SIGINT, 130, "SIGINT")])
def test_signal_while_workers_fork(setup, sig, code, word):
    folder, spec, wrapper = setup
    rng = random.Random(20 + code)
    for attempt in range(TRIES):
        out = folder / f"out-{word}-{attempt}"
        proc = subprocess.Popen([sys.executable, str(wrapper), "sweep", str(spec), "--out",
                                 str(out), "--jobs", "2"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True,
                                env={**os.environ, "PYTHONPATH": SRC, "MPLBACKEND": "Agg"})
        seen: list[int] = []
        try:
            deadline = time.monotonic() + 120
            if attempt % 2:  # at the plan line, just before the fork
                ready, _, _ = select.select([proc.stdout], [], [], 120)
                assert ready and proc.stdout.readline().startswith("sweep "), "no plan line"
                time.sleep(rng.uniform(0.0, 0.1))
            else:  # once the first worker exists
                while not seen:
                    assert proc.poll() is None, proc.communicate()
                    assert time.monotonic() < deadline, "no worker was started"
                    seen = _children(proc.pid)
                time.sleep(rng.uniform(0.0, 0.03))
            seen += [c for c in _children(proc.pid) if c not in seen]
            proc.send_signal(sig)
            try:
                stdout, stderr = proc.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.communicate()
                pytest.fail(f"try {attempt}: the sweep hung after {word}")
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        lines = stderr.splitlines()
        assert proc.returncode == code, (attempt, proc.returncode, stderr)
        assert len([x for x in lines if x.startswith("error: ")]) == 1, (attempt, stderr)
        assert lines[-1].startswith("error: ") and word in lines[-1], (attempt, stderr)
        assert all(x.startswith("sweep: ") for x in lines[:-1]), (attempt, stderr)
        assert not any(bad in stderr for bad in BAD), (attempt, stderr)
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in seen) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(_alive(w) for w in seen), f"try {attempt}: a worker outlived the sweep"


def test_first_signal_raises_later_ones_are_recorded():
    """The handler raises once; a second signal during the clean-up is only recorded, and
    raise_if_signalled raises the first again (a swallowed one is not lost)."""
    with workers.signal_handlers():
        with pytest.raises(workers.Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)
        os.kill(os.getpid(), signal.SIGINT)  # not raised
        time.sleep(0.05)
        assert workers.signalled() == signal.SIGTERM
        with pytest.raises(workers.Terminated):
            workers.raise_if_signalled()
    assert workers.signalled() is None


def test_a_signal_lost_in_a_finalizer_is_not_reported(monkeypatch):
    """A stop signal whose exception lands in a finalizer (Dask's gc callback, at a Ctrl-C) is
    not printed as "Exception ignored ..." (the interruption stays one error line), and it is
    raised again afterwards; any other exception lost in a finalizer is still reported."""
    reports = []
    monkeypatch.setattr(sys, "unraisablehook", reports.append)

    class Interrupted:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):  # the handler runs here, inside the finalizer
                pass

    class Failing:
        def __del__(self):
            raise ValueError("a finalizer's own error")

    with workers.signal_handlers():
        Interrupted()  # collected at once: its KeyboardInterrupt is lost in __del__
        assert workers.signalled() == signal.SIGINT
        Failing()
        with pytest.raises(KeyboardInterrupt):
            workers.raise_if_signalled()
    assert [type(r.exc_value) for r in reports] == [ValueError]
    assert sys.unraisablehook == reports.append  # restored


def test_signals_blocked_defers_the_handler():
    with workers.signal_handlers():
        with pytest.raises(KeyboardInterrupt):
            with workers.signals_blocked():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
                reached = True  # not interrupted inside the block
        assert reached


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, word", [(signal.SIGTERM, 143, "SIGTERM"),
                                             (signal.SIGINT, 130, "SIGINT")])
def test_table1_pool_shares_the_mechanism(tmp_path, sig, code, word):
    """``table1 --jobs 2``: the same signal at its first worker's fork ends it the same way."""
    proc = subprocess.Popen([sys.executable, "-m", "auvpf", "table1", "--jobs", "2", "--out",
                             str(tmp_path / "out")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env={**os.environ, "PYTHONPATH": SRC, "MPLBACKEND": "Agg"})
    seen: list[int] = []
    try:
        deadline = time.monotonic() + 180
        while not seen:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no worker was started"
            seen = _children(proc.pid)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == code, stderr
    errors = [x for x in stderr.splitlines() if x.startswith("error: ")]
    assert len(errors) == 1 and word in errors[0], stderr
    assert not any(bad in stderr for bad in BAD), stderr
    assert not (tmp_path / "out").exists()
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in seen) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(w) for w in seen), "a worker outlived table1"


def test_a_signal_taken_by_another_thread_is_still_deferred():
    """A signal sent to the process may be delivered to a thread that does not block it; the
    block still defers it to its end."""
    import threading

    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)  # unblocked: takes the signal
    other.start()
    try:
        with workers.signal_handlers():
            reached = False
            with pytest.raises(KeyboardInterrupt):
                with workers.signals_blocked():
                    os.kill(os.getpid(), signal.SIGINT)
                    time.sleep(0.05)
                    reached = True
            assert reached
    finally:
        stop.set()
        other.join()
