"""A run killed mid-way leaves no file that looks complete (issue 4, item 8).

``python -m auvpf run`` is started in a subprocess through a small wrapper that holds it at a
known point (inside the closed-loop simulation, or inside the figure while the other outputs
are already staged) and announces it with a marker file; the test then sends a signal:

* SIGKILL: no clean-up is possible. The output folder must hold no new file: it does not exist
  (fresh run) or holds the previous run's files byte for byte. The only trace is a hidden
  staging folder ``.auvpf-staging-<host>-<pid>-*``, never named like an output, which the next
  run removes.
* SIGTERM / SIGINT: a clean end, exit code 143 / 130, one ``error:`` line, no traceback, and
  no trace at all (the staging folder is deleted).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from auvpf import cli

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")

OUTPUTS = set(cli.RUN_OUTPUTS)  # summary.json, trajectory.csv and the three figures

WRAPPER = textwrap.dedent('''
    """Run the auvpf CLI, holding it at AUVPF_TEST_HOLD (simulate | plot) after a marker."""
    import os
    import pathlib
    import sys
    import time

    import auvpf.plots
    import auvpf.simulation

    marker = pathlib.Path(os.environ["AUVPF_TEST_MARK"])
    hold = os.environ["AUVPF_TEST_HOLD"]
    real_simulate = auvpf.simulation.simulate
    real_figures = auvpf.plots.write_run_figures


    def simulate(*args, **kwargs):
        if hold == "simulate":
            marker.write_text("simulating")
        return real_simulate(*args, **kwargs)


    def write_run_figures(result, path_for, **kwargs):
        written = real_figures(result, path_for, **kwargs)
        if hold == "plot":  # summary.json, trajectory.csv and the figures are staged by now
            marker.write_text("staged")
            time.sleep(600)
        return written


    auvpf.simulation.simulate = simulate
    auvpf.plots.write_run_figures = write_run_figures

    from auvpf.cli import main

    raise SystemExit(main(sys.argv[1:]))
''')


@pytest.fixture(scope="module")
def mission_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("mission") / "tiny.yaml"
    path.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    return path


@pytest.fixture(scope="module")
def previous_run(mission_file, tmp_path_factory):
    """A complete earlier run of ``mission_file`` (in-process, half a second of simulated
    time), made once; :func:`_previous_outputs` copies it into a test's output folder."""
    out = tmp_path_factory.mktemp("previous") / "out"
    code = cli.main(["run", "--mission", str(mission_file), "--method", "los",
                     "--out", str(out), "--max-time", "0.5"])
    return code, out


@pytest.fixture
def long_mission(tmp_path):
    """Two kilometres in a straight line: with a 20000 s limit, minutes of simulation."""
    path = tmp_path / "long.csv"
    path.write_text("x,y,z\n0,0,0\n1000,0,2\n2000,0,2\n")
    return str(path)


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in folder.iterdir() if p.is_file()}


def _start(tmp_path: Path, out: Path, hold: str, mission: str, max_time: str):
    wrapper = tmp_path / "hold_wrapper.py"
    wrapper.write_text(WRAPPER)
    marker = tmp_path / f"marker-{hold}"
    marker.unlink(missing_ok=True)
    env = {**os.environ, "MPLBACKEND": "Agg", "AUVPF_TEST_MARK": str(marker),
           "AUVPF_TEST_HOLD": hold}
    proc = subprocess.Popen(
        [sys.executable, str(wrapper), "run", "--mission", mission, "--method", "proposed",
         "--out", str(out), "--max-time", max_time],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    deadline = time.monotonic() + 120.0
    while not marker.exists():
        if proc.poll() is not None:
            out_text, err_text = proc.communicate()
            pytest.fail(f"the run ended before the hold point: {proc.returncode}\n{err_text}")
        if time.monotonic() > deadline:
            proc.kill()
            pytest.fail("the run did not reach the hold point within 120 s")
        time.sleep(0.05)
    return proc


def _stop(proc, sig, delay: float):
    time.sleep(delay)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"the run did not end within 60 s of {sig!r}")
    return proc.returncode, out, err


def _staging_folders(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if p.name.startswith(".auvpf-staging-")]


def _previous_outputs(previous_run, out: Path) -> dict[str, str]:
    """A complete earlier run in ``out``: a copy of ``previous_run``'s folder, byte for byte."""
    code, source = previous_run
    assert code == cli.EXIT_INCOMPLETE
    shutil.copytree(source, out)
    assert {p.name for p in out.iterdir()} == OUTPUTS
    return _digest(out)


def test_sigkill_during_simulation_leaves_nothing(tmp_path, long_mission):
    out = tmp_path / "out"
    proc = _start(tmp_path, out, "simulate", long_mission, "20000")
    rc, _, _ = _stop(proc, signal.SIGKILL, delay=1.5)
    assert rc == -signal.SIGKILL
    assert not out.exists()
    assert not [p for p in tmp_path.rglob("*") if p.name in OUTPUTS]
    assert not _staging_folders(tmp_path)  # nothing is staged before the simulation ends


def test_sigkill_while_staging_keeps_previous_outputs(tmp_path, mission_file, previous_run,
                                                      capsys):
    out = tmp_path / "out"
    before = _previous_outputs(previous_run, out)
    proc = _start(tmp_path, out, "plot", str(mission_file), "1")
    rc, _, _ = _stop(proc, signal.SIGKILL, delay=0.2)
    assert rc == -signal.SIGKILL
    # the previous set, byte for byte; the new, staged files only in a hidden folder that is
    # not named like an output
    assert _digest(out) == before
    staging = _staging_folders(out)
    assert len(staging) == 1 and staging[0].is_dir()
    assert staging[0].name.startswith(".") and staging[0].name not in OUTPUTS
    assert {p.name for p in out.iterdir()} == OUTPUTS | {staging[0].name}
    # the next run removes the dead process's staging folder and publishes its own set
    assert cli.main(["run", "--mission", str(mission_file), "--method", "los",
                     "--out", str(out), "--max-time", "0.3"]) == cli.EXIT_INCOMPLETE
    capsys.readouterr()
    assert {p.name for p in out.iterdir()} == OUTPUTS
    assert _digest(out)["summary.json"] != before["summary.json"]


@pytest.mark.parametrize("sig, code, word", [(signal.SIGTERM, 143, "SIGTERM"),
                                             (signal.SIGINT, 130, "SIGINT")])
def test_sigterm_sigint_during_simulation_end_cleanly(tmp_path, long_mission, sig, code, word):
    out = tmp_path / "out"
    proc = _start(tmp_path, out, "simulate", long_mission, "20000")
    rc, stdout, stderr = _stop(proc, sig, delay=1.0)
    assert rc == code, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and word in lines[0], stderr
    assert "Traceback" not in stderr and stdout == ""
    assert not out.exists() and not _staging_folders(tmp_path)


def test_sigterm_while_staging_discards_the_staged_files(tmp_path, mission_file,
                                                         previous_run):
    out = tmp_path / "out"
    before = _previous_outputs(previous_run, out)
    proc = _start(tmp_path, out, "plot", str(mission_file), "1")
    rc, stdout, stderr = _stop(proc, signal.SIGTERM, delay=0.2)
    assert rc == 143, stderr
    assert stderr.startswith("error: ") and len(stderr.splitlines()) == 1, stderr
    assert _digest(out) == before and not _staging_folders(out)
    assert {p.name for p in out.iterdir()} == OUTPUTS


# ---------------------------------------------------------------------- table1 workers
def _proc_stat(pid: int) -> tuple[str, int] | None:
    """``(state, parent pid)`` of a process from ``/proc``, or None if it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()
    return fields[0], int(fields[1])


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            stat = _proc_stat(int(entry.name))
            if stat is not None and stat[1] == pid and stat[0] not in "ZX":
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    """Running (a zombie nobody has reaped yet has ended)."""
    stat = _proc_stat(pid)
    return stat is not None and stat[0] not in "ZX"


def _wait_for_workers(proc, count: int, timeout_s: float) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"table1 ended before its workers started: {proc.returncode}\n"
                        f"{proc.stderr.read()}")
        workers = _children(proc.pid)
        if len(workers) >= count:
            return workers
        time.sleep(0.05)
    proc.kill()
    pytest.fail(f"table1 did not start {count} workers within {timeout_s:.0f} s")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_sigkill_of_table1_ends_its_workers(tmp_path):
    """The main process of ``table1 --jobs 2`` is killed outright: no worker outlives it."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen([sys.executable, "-m", "auvpf", "table1", "--jobs", "2",
                             "--out", str(tmp_path / "out")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    workers: list[int] = []
    try:
        workers = _wait_for_workers(proc, 2, timeout_s=180.0)  # compiling first: < 60 s
        time.sleep(0.5)  # inside their first case
        assert all(_alive(pid) for pid in workers)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=10) == -signal.SIGKILL
        deadline = time.monotonic() + 5.0
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = [pid for pid in workers if _alive(pid)]
        assert not left, f"workers {left} outlived their parent"
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        for pid in workers:  # leave none behind if the test failed
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert not (tmp_path / "out").exists()


ORPHAN = textwrap.dedent('''
    """A process that forks a "worker" running the parent watcher, then dies at once."""
    import os
    import sys
    import threading
    import time

    from auvpf import workers

    middle = os.fork()
    if middle == 0:
        worker = os.fork()
        if worker == 0:
            devnull = os.open(os.devnull, os.O_WRONLY)  # let the test read to the end
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            threading.Thread(target=workers.watch_parent, args=(os.getppid(), 0.05),
                             daemon=True).start()
            time.sleep(60)
            os._exit(0)
        print(worker, flush=True)
        time.sleep(0.5)
        os._exit(0)
    os.waitpid(middle, 0)
''')


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_parent_watch_thread_ends_an_orphaned_worker():
    """The fallback without ``prctl``: the worker ends once its parent is gone."""
    proc = subprocess.run([sys.executable, "-c", ORPHAN], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    worker = int(proc.stdout.split()[0])
    deadline = time.monotonic() + 5.0
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = _alive(worker)
    if alive:
        os.kill(worker, signal.SIGKILL)
    assert not alive, "the orphaned worker kept running"
