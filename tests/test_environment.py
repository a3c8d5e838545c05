"""A hostile environment: full disk, closed or full stdout, ASCII terminals, odd ``--out``.

The rules (issue "Honest outcomes and a clean first hour"): an environment fault is ONE
``error:`` line on stderr, never a traceback, and the outputs are written whole or not at all.
A ``--out`` that cannot be used is refused before anything is simulated (exit code 2); a
``--out`` in use by another run is refused at once (exit code 1); a full disk or a stdout that
cannot be written is exit code 1.

Runs are tiny (a 3 m, 2-waypoint mission that completes in 10 s of simulated time).
Subprocess tests run
``python -m auvpf`` where the fault is in the process itself (file descriptors, encodings,
interpreter shutdown).
"""

from __future__ import annotations

import errno
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from auvpf import cli, controllers, simulation
from auvpf import io as aio
from auvpf.cli.run import RUN_FIGURE_NAMES

OUTPUTS = sorted(cli.RUN_OUTPUTS)  # summary.json, trajectory.csv and the three figures
DATA_OUTPUTS = sorted(set(cli.RUN_OUTPUTS) - set(RUN_FIGURE_NAMES))  # with --no-figures
UNICODE_NAME = "Tauchgang ü 潜水"


def _listing(folder: Path) -> list[str]:
    """Every entry below ``folder``, hidden ones included."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _error_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("error:")]


def _assert_one_error_line(err: str, *needles: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err and "Exception ignored" not in err, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("name: short\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0]\n")
    return path


def _run_argv(mission_file, out, max_time="30", figures=False):
    """``auvpf run`` of ``mission_file``; without figures (they cost half a run's time)
    unless the test is about the whole output set."""
    return ["run", "--mission", str(mission_file), "--method", "los", "--out", str(out),
            "--max-time", max_time, *(() if figures else ("--no-figures",))]


@pytest.fixture
def no_simulation(monkeypatch):
    """Record (and refuse) any attempt to build a controller or to simulate."""
    calls = []

    def refuse(*args, **kwargs):
        calls.append(args)
        raise AssertionError("simulated although --out was unusable")

    monkeypatch.setattr(controllers, "make_controller", refuse)
    monkeypatch.setattr(simulation, "simulate", refuse)
    return calls


@pytest.fixture
def env():
    return {**os.environ, "MPLBACKEND": "Agg"}


def _tmpfs(folder: Path, options: str) -> Path:
    folder.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    return folder


@pytest.fixture
def tiny_tmpfs(tmp_path):
    """A 64 KiB tmpfs (too small for a run's figure); unmounted after the test."""
    folder = _tmpfs(tmp_path / "tiny_fs", "size=64k")
    yield folder
    subprocess.run(["umount", "-l", str(folder)], check=False)


@pytest.fixture
def readonly_tmpfs(tmp_path):
    folder = _tmpfs(tmp_path / "ro_fs", "size=64k,ro")
    yield folder
    subprocess.run(["umount", "-l", str(folder)], check=False)


# ---------------------------------------------------------------------- full disk
def test_run_on_a_full_disk_is_one_error_line(tiny_tmpfs, mission_file, capsys):
    rc = cli.main(_run_argv(mission_file, tiny_tmpfs / "out", max_time="20", figures=True))
    captured = capsys.readouterr()
    assert rc == 1
    _assert_one_error_line(captured.err, "No space left on device", "nothing written",
                           str(tiny_tmpfs / "out"))
    assert captured.out == ""
    assert _listing(tiny_tmpfs) == []  # no output folder, no staging or lock leftovers


def test_run_enospc_while_publishing_is_one_error_line(tmp_path, mission_file, monkeypatch,
                                                       capsys):
    """Without a tmpfs: fsync (where a full disk shows on most file systems) fails."""
    def full(path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(aio, "_fsync_file", full)
    out = tmp_path / "out"
    rc = cli.main(_run_argv(mission_file, out))
    captured = capsys.readouterr()
    assert rc == 1
    _assert_one_error_line(captured.err, "No space left on device", str(out))
    assert _listing(tmp_path) == ["short.yaml"]


# ---------------------------------------------------------------------- stdout, stderr
def _close_stdout():
    os.close(1)


@pytest.mark.parametrize("how", ["closed", "dev-full", "broken-pipe"])
def test_stdout_that_cannot_be_written(how, tmp_path, mission_file, env):
    if how == "dev-full" and not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "auvpf"] + _run_argv(mission_file, out)
    kwargs = dict(stderr=subprocess.PIPE, env=env)
    if how == "closed":
        proc = subprocess.Popen(argv, stdout=None, preexec_fn=_close_stdout, **kwargs)
    elif how == "dev-full":
        with open("/dev/full", "wb") as full:
            proc = subprocess.Popen(argv, stdout=full, **kwargs)
    else:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, **kwargs)
        proc.stdout.close()  # the reader has gone before anything was written
    _, err = proc.communicate(timeout=300)
    err = err.decode()
    assert proc.returncode == 1, err
    line = _assert_one_error_line(err, "cannot write to stdout", f"outputs are in {out}")
    reason = {"closed": "closed", "dev-full": "No space left", "broken-pipe": "Broken pipe"}
    assert reason[how] in line
    # the outputs were written, whole (the figures: test_broken_stdout_in_process)
    assert sorted(os.listdir(out)) == DATA_OUTPUTS
    assert json.loads((out / "summary.json").read_text())["completed"] is True


class _BrokenStream(io.StringIO):
    def write(self, text):
        raise BrokenPipeError(errno.EPIPE, os.strerror(errno.EPIPE))


def test_broken_stdout_in_process(tmp_path, mission_file, monkeypatch, capsys):
    out = tmp_path / "out"
    monkeypatch.setattr(sys, "stdout", _BrokenStream())
    rc = cli.main(_run_argv(mission_file, out, figures=True))
    err = capsys.readouterr().err
    assert rc == 1
    _assert_one_error_line(err, "cannot write to stdout (Broken pipe)", str(out))
    assert sorted(os.listdir(out)) == OUTPUTS


def test_help_on_a_broken_stdout(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdout", _BrokenStream())
    assert cli.main(["--help"]) == 1
    _assert_one_error_line(capsys.readouterr().err, "cannot write to stdout")


def test_closed_stderr_does_not_raise(tmp_path, mission_file, monkeypatch):
    """Nowhere to report: the exit code says it (here: bad input, 2)."""
    monkeypatch.setattr(sys, "stderr", _BrokenStream())
    assert cli.main(_run_argv(mission_file, tmp_path / "out", max_time="soon")) == 2


# ---------------------------------------------------------------------- encodings
def test_ascii_terminal_and_unicode_mission_name(tmp_path, env):
    mission = tmp_path / "unicode.yaml"
    mission.write_text(f'name: "{UNICODE_NAME}"\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0]\n',
                       encoding="utf-8")
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "auvpf"] + _run_argv(mission, out),
                          capture_output=True, env={**env, "PYTHONIOENCODING": "ascii"},
                          timeout=300)
    err = proc.stderr.decode("ascii")
    assert proc.returncode == 0, err
    assert "Traceback" not in err and _error_lines(err) == [], err
    stdout = proc.stdout.decode("ascii")
    assert stdout.startswith("Tauchgang \\xfc \\u6f5c\\u6c34 / los"), stdout
    assert json.loads((out / "summary.json").read_text())["mission"] == UNICODE_NAME


def _ascii_stream():
    return io.TextIOWrapper(io.BytesIO(), encoding="ascii", errors="strict")


def test_unencodable_text_is_escaped_in_process(tmp_path, monkeypatch):
    """The same on stdout (a summary) and on stderr (an error naming a file)."""
    mission = tmp_path / f"{UNICODE_NAME}.yaml"
    mission.write_text(f'name: "{UNICODE_NAME}"\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0]\n',
                       encoding="utf-8")
    stdout, stderr = _ascii_stream(), _ascii_stream()
    monkeypatch.setattr(sys, "stdout", stdout)
    monkeypatch.setattr(sys, "stderr", stderr)
    assert cli.main(_run_argv(mission, tmp_path / "out", figures=True)) == 0
    stdout.flush()
    assert stdout.buffer.getvalue().startswith(b"Tauchgang \\xfc \\u6f5c\\u6c34 / los")
    assert cli.main(_run_argv(mission, tmp_path / "out2", max_time="soon")) == 2
    assert cli.main(_run_argv(tmp_path / f"{UNICODE_NAME}-missing.yaml", tmp_path / "o3")) == 2
    stderr.flush()
    lines = stderr.buffer.getvalue().decode("ascii").splitlines()
    assert len(lines) == 2 and all(line.startswith("error: ") for line in lines), lines
    assert "Tauchgang \\xfc \\u6f5c\\u6c34-missing.yaml" in lines[1]


# ---------------------------------------------------------------------- other exceptions
def test_other_oserror_is_one_error_line(tmp_path, mission_file, monkeypatch, capsys):
    def denied(*args, **kwargs):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), "/srv/ocean/data.nc")

    monkeypatch.setattr(simulation, "simulate", denied)
    rc = cli.main(_run_argv(mission_file, tmp_path / "out"))
    assert rc == 1
    _assert_one_error_line(capsys.readouterr().err, "/srv/ocean/data.nc", "Permission denied")
    assert _listing(tmp_path) == ["short.yaml"]


def _boom(*args, **kwargs):
    raise ZeroDivisionError("boom")


def test_internal_error_is_one_line_when_run_as_a_program(tmp_path, mission_file,
                                                          monkeypatch, capsys):
    monkeypatch.setattr(simulation, "simulate", _boom)
    monkeypatch.delenv("AUVPF_DEBUG", raising=False)
    rc = cli.main(_run_argv(mission_file, tmp_path / "out"), report_internal_errors=True)
    assert rc == 1
    _assert_one_error_line(capsys.readouterr().err,
                           "error: internal error: ZeroDivisionError: boom")
    assert _listing(tmp_path) == ["short.yaml"]
    # with AUVPF_DEBUG=1 the traceback comes first, the error line last
    monkeypatch.setenv("AUVPF_DEBUG", "1")
    assert cli.main(_run_argv(mission_file, tmp_path / "out"), report_internal_errors=True) == 1
    err = capsys.readouterr().err
    assert err.startswith("Traceback") and "_boom" in err
    assert err.splitlines()[-1] == "error: internal error: ZeroDivisionError: boom"
    # called from Python with arguments, the exception is the caller's
    with pytest.raises(ZeroDivisionError):
        cli.main(_run_argv(mission_file, tmp_path / "out"))
    assert _listing(tmp_path) == ["short.yaml"]


def test_internal_error_in_subprocess(tmp_path, mission_file, env):
    code = ("import auvpf.simulation as s\n"
            "def boom(*a, **k):\n    raise KeyError('no such thing')\n"
            "s.simulate = boom\n"
            "from auvpf.cli import main\nraise SystemExit(main())\n")
    proc = subprocess.run([sys.executable, "-c", code] + _run_argv(mission_file,
                                                                   tmp_path / "out"),
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 1
    _assert_one_error_line(proc.stderr, "error: internal error: KeyError: 'no such thing'")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------- --out up front
def _bad_out_cases(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    (tmp_path / "with_dir" / "trajectory.csv").mkdir(parents=True)
    (tmp_path / "with_dir2" / "summary.json").mkdir(parents=True)
    return {
        "dangling symlink": (tmp_path / "dangling", "symbolic link"),
        "through a dangling symlink": (tmp_path / "dangling" / "sub", "symbolic link"),
        "symlink loop": (tmp_path / "loop", "symbolic link"),
        "folder named trajectory.csv": (tmp_path / "with_dir", "trajectory.csv is a folder"),
        "folder named summary.json": (tmp_path / "with_dir2", "summary.json is a folder"),
    }


BAD_OUT = ["dangling symlink", "through a dangling symlink", "symlink loop",
           "folder named trajectory.csv", "folder named summary.json"]


@pytest.mark.parametrize("case", BAD_OUT)
def test_unusable_out_is_refused_before_simulating(case, tmp_path, mission_file,
                                                   no_simulation, capsys):
    out, needle = _bad_out_cases(tmp_path)[case]
    before = _listing(tmp_path)
    rc = cli.main(_run_argv(mission_file, out))
    captured = capsys.readouterr()
    assert rc == 2, captured.err
    _assert_one_error_line(captured.err, "--out", needle)
    assert captured.out == "" and no_simulation == []
    assert _listing(tmp_path) == before


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="no /proc")
def test_out_in_proc_is_refused_before_simulating(tmp_path, mission_file, no_simulation,
                                                  capsys):
    rc = cli.main(_run_argv(mission_file, "/proc/auvpf-out"))
    assert rc == 2
    _assert_one_error_line(capsys.readouterr().err, "--out", "/proc")
    assert no_simulation == [] and _listing(tmp_path) == ["short.yaml"]


def test_out_on_a_read_only_file_system(readonly_tmpfs, mission_file, no_simulation,
                                        capsys):
    rc = cli.main(_run_argv(mission_file, readonly_tmpfs / "out"))
    assert rc == 2
    _assert_one_error_line(capsys.readouterr().err, "--out", str(readonly_tmpfs))
    assert no_simulation == []


def test_check_output_dir_names_and_probe(tmp_path):
    from auvpf.inputs import InputError

    (tmp_path / "o" / "table1.md").mkdir(parents=True)
    with pytest.raises(InputError, match="table1.md is a folder"):
        aio.check_output_dir(str(tmp_path / "o"), names=cli.TABLE1_OUTPUTS)
    assert aio.check_output_dir(str(tmp_path / "o")) == tmp_path / "o"  # names not given
    assert aio.check_output_dir(str(tmp_path / "new" / "deep"),
                                names=cli.RUN_OUTPUTS) == tmp_path / "new" / "deep"
    assert _listing(tmp_path) == ["o", "o/table1.md"]  # the probe files are gone


def test_probe_writable(tmp_path):
    aio.probe_writable(tmp_path)
    assert _listing(tmp_path) == []
    with pytest.raises(OSError):
        aio.probe_writable(tmp_path / "missing")


# ---------------------------------------------------------------------- one run per --out
def test_out_in_use_is_refused_at_once(tmp_path, mission_file, no_simulation, capsys):
    out = tmp_path / "out"
    with aio.OutputLock(out):
        before = _listing(tmp_path)
        rc = cli.main(_run_argv(mission_file, out))
        assert _listing(tmp_path) == before
    assert rc == 1
    _assert_one_error_line(capsys.readouterr().err, str(out),
                           f"in use by another auvpf run (pid {os.getpid()})")
    assert no_simulation == []
    assert _listing(tmp_path) == ["short.yaml"]  # the lock file went with the lock


def test_lock_taken_before_a_parent_existed_still_counts(tmp_path, mission_file,
                                                         no_simulation, capsys):
    out = tmp_path / "a" / "b" / "out"
    with aio.OutputLock(out) as lock:
        assert lock.path == tmp_path / ".a%b%out.auvpf.lock"
        (tmp_path / "a" / "b").mkdir(parents=True)  # e.g. by a run into a/b/other
        assert cli.main(_run_argv(mission_file, out)) == 1
    _assert_one_error_line(capsys.readouterr().err, "in use by another auvpf run")
    assert no_simulation == []


def test_run_releases_the_lock_and_leaves_no_lock_file(tmp_path, mission_file, capsys):
    out = tmp_path / "out"
    # a lock file left by a run killed with SIGKILL: unlocked, so it blocks nothing
    (tmp_path / ".out.auvpf.lock").write_text("999999999\n")
    assert cli.main(_run_argv(mission_file, out)) == 0
    assert cli.main(_run_argv(mission_file, out)) == 0
    capsys.readouterr()
    assert _listing(tmp_path) == ["out"] + [f"out/{n}" for n in DATA_OUTPUTS] + ["short.yaml"]


HOLD_WRAPPER = textwrap.dedent('''
    """Run the auvpf CLI; inside the simulation, write a marker and sleep."""
    import os
    import pathlib
    import sys
    import time

    import auvpf.simulation

    def simulate(*args, **kwargs):
        pathlib.Path(os.environ["AUVPF_TEST_MARK"]).write_text(str(os.getpid()))
        time.sleep(600)

    auvpf.simulation.simulate = simulate

    from auvpf.cli import main

    raise SystemExit(main(sys.argv[1:]))
''')


@pytest.mark.skipif(os.name != "posix", reason="flock, SIGKILL")
def test_two_runs_on_the_same_out(tmp_path, mission_file, env, capsys):
    out = tmp_path / "out"
    wrapper = tmp_path / "hold.py"
    wrapper.write_text(HOLD_WRAPPER)
    marker = tmp_path / "marker"
    first = subprocess.Popen([sys.executable, str(wrapper)] + _run_argv(mission_file, out),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             env={**env, "AUVPF_TEST_MARK": str(marker)})
    try:
        deadline = time.monotonic() + 120.0
        while not marker.exists():
            assert first.poll() is None, first.communicate()
            assert time.monotonic() < deadline, "the first run did not start simulating"
            time.sleep(0.05)
        started = time.monotonic()
        second = subprocess.run([sys.executable, "-m", "auvpf"] + _run_argv(mission_file, out),
                                capture_output=True, text=True, env=env, timeout=120)
        assert second.returncode == 1, second.stderr
        _assert_one_error_line(second.stderr, str(out),
                               f"in use by another auvpf run (pid {first.pid})")
        assert second.stdout == "" and not out.exists()
        assert time.monotonic() - started < 60.0
    finally:
        first.send_signal(signal.SIGKILL)
        first.communicate()
    # the lock of a killed run is gone with it; its hidden lock file blocks nobody
    assert cli.main(_run_argv(mission_file, out)) == 0
    capsys.readouterr()
    assert sorted(os.listdir(out)) == DATA_OUTPUTS
    assert not list(tmp_path.glob(".*.auvpf.lock"))


# ---------------------------------------------------------------------- exit codes
def test_exit_codes_are_documented(capsys):
    assert cli.main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "exit codes:" in text
    for code, words in [("0", "completed"), ("3", "without completing"), ("2", "bad input"),
                        ("1", "environment fault"), ("130, 143", "interrupted")]:
        assert any(line.strip().startswith(f"{code} ") and words in line
                   for line in text.splitlines()), (code, text)
    for words in ("0\n    completed", "3\n    the run ended without completing",
                  "2\n    bad input", "1\n    an internal error or an environment fault",
                  "130, 143\n    interrupted"):
        assert words in cli.__doc__, words
