"""``--jobs`` of ``auvpf sweep`` and ``auvpf table1``: one grammar, one default, a cap.

Property (hypothesis): for any text, ``sweep --jobs TEXT`` either reaches the engine with the
number an independent oracle reads (ASCII digits only, 1 to MAX_JOBS), or ends with exit code
2, one ``error: --jobs`` line, nothing on stdout and nothing written. The oracle is the
README's rule, written again here (not the code's regular expression).
"""

from __future__ import annotations

import collections
import contextlib
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvpf import cli, inputs, parallel
from auvpf.studies import engine as engine_module

EXAMPLES: collections.Counter[str] = collections.Counter()


class Reached(Exception):
    """Validation passed: the sweep was about to start its engine."""

    def __init__(self, jobs, runs):
        super().__init__(jobs, runs)
        self.jobs, self.runs = jobs, runs


def _oracle(text: str) -> int | None:
    """The number of workers ``text`` asks for, or None if it is not a valid ``--jobs``."""
    if not text or any(c not in "0123456789" for c in text):
        return None
    value = 0
    for c in text:
        value = 10 * value + "0123456789".index(c)
    return value if 1 <= value <= inputs.MAX_JOBS else None


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("jobs")
    (folder / "m.yaml").write_text(yaml.safe_dump(
        {"name": "m", "waypoints": [[0, 0, 0], [3, 0, 0.5]]}))
    spec = folder / "spec.yaml"
    spec.write_text(yaml.safe_dump({"missions": ["m.yaml"], "methods": ["los"],
                                    "currents": [[0, 0], [0.01, 0]], "samples": 2,
                                    "max_time_s": 20}))
    return spec


@pytest.fixture
def no_engine(monkeypatch):
    def stop(spec, jobs, dask=None, runs=None):
        raise Reached(jobs, runs)

    monkeypatch.setattr(engine_module, "make_engine", stop)


@pytest.fixture(scope="module", autouse=True)
def _report(request):
    yield
    if EXAMPLES["all"]:
        capture = request.config.pluginmanager.get_plugin("capturemanager")
        with capture.global_and_fixture_disabled() if capture else contextlib.nullcontext():
            sys.stderr.write(f"\nsweep --jobs: {EXAMPLES['all']} inputs, {EXAMPLES['valid']} "
                             f"valid\n")
        # a generator that drifts to (nearly) only valid or only invalid inputs fails here
        assert EXAMPLES["valid"] >= 20 and EXAMPLES["all"] - EXAMPLES["valid"] >= 20


JOBS_TEXT = st.one_of(
    st.text(max_size=8),
    st.integers(-3, 300).map(str),
    st.sampled_from(["1_0", "\u0662", "\uff12", "\u0968", " 2", "2 ", "+2", "2.0", "1e1",
                     "99999999999999999999", "0" * 40 + "2", "1" * 5000, "256", "257",
                     "0", "00", "", "\t1"]),
    st.from_regex(r"[0-9]{1,4}", fullmatch=True))


@settings(max_examples=200, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=JOBS_TEXT)
def test_fuzz_sweep_jobs(text, spec_file, no_engine, tmp_path_factory, capsys):
    EXAMPLES["all"] += 1
    out = tmp_path_factory.mktemp("out") / "sweep"
    capsys.readouterr()
    try:
        rc, reached = cli.main(["sweep", str(spec_file), "--out", str(out), f"--jobs={text}"]), None
    except Reached as exc:
        rc, reached = None, exc
    stdout, stderr = capsys.readouterr()
    assert not out.exists(), "something was written"
    expected = _oracle(text)
    if expected is not None:
        EXAMPLES["valid"] += 1
        assert reached is not None, (text, rc, stderr)
        assert reached.jobs == expected and reached.runs == 4
        return
    assert reached is None, f"{text!r} passed as --jobs"
    assert rc == 2 and stdout == ""
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --jobs: "), stderr
    assert "Traceback" not in stderr and len(lines[0]) < 300


def test_huge_jobs_is_one_clear_line(spec_file, tmp_path, capsys):
    assert cli.main(["sweep", str(spec_file), "--out", str(tmp_path / "o"),
                     "--jobs", "99999999999999999999"]) == 2
    err = capsys.readouterr().err
    assert err == (f"error: --jobs: at most {inputs.MAX_JOBS} worker processes, got "
                   f"99999999999999999999\n")


def test_one_parse_jobs_and_one_default():
    """table1 and sweep read --jobs with the same function and the same default."""
    from auvpf import experiments
    from auvpf.studies import command

    assert cli.parse_jobs is inputs.parse_jobs is command.parse_jobs
    assert experiments.default_jobs is inputs.default_jobs
    assert inputs.parse_jobs(None) == inputs.default_jobs()
    assert 1 <= inputs.default_jobs() <= 2
    with pytest.raises(inputs.InputError, match="ASCII digits"):
        inputs.parse_jobs("\uff12")
    parser = cli.build_parser()
    for command_name in ("table1", "sweep"):
        sub = parser._subparsers._group_actions[0].choices[command_name]
        help_text = next(a.help for a in sub._actions if "--jobs" in a.option_strings)
        assert f"1 to {inputs.MAX_JOBS}" in help_text and "min(2, CPUs)" in help_text


def test_workers_never_exceed_the_runs(spec_file, tmp_path, capsys):
    """--jobs 256 for 4 runs starts 4 workers, not 256 (a real sweep, 4 short runs)."""
    assert parallel.worker_count(1000, 24) == 24
    assert parallel.worker_count(2, 24) == 2 and parallel.worker_count(3, 0) == 1
    assert cli.main(["sweep", str(spec_file), "--out", str(tmp_path / "o"),
                     "--jobs", str(inputs.MAX_JOBS)]) == 0
    out = capsys.readouterr().out
    assert "4 to run on 4 worker processes" in out, out
