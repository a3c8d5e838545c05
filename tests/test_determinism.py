"""Determinism (issue 4, item 9): the same inputs give bit-identical outputs.

* ``auvpf run`` twice in one process and once more in a fresh process (another hash seed):
  ``summary.json`` and ``trajectory.csv`` are the same bytes.
* ``auvpf table1`` on a small case list with ``--jobs 1`` and ``--jobs 2``: the same rows, the
  same ``table1.csv`` and ``table1.md`` bytes; and each row equals the ``auvpf run`` summary
  of that case.

Runs are short (a 3-waypoint mission a few metres long, a few seconds of simulated time).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from auvpf import cli
from auvpf import experiments as ex
from auvpf.io import json_text, to_jsonable
from auvpf.simulation import SimulationSettings

MAX_TIME = "15"
CURRENT = "0.0417,0.0963"


@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    return path


def _run_argv(mission_file, method, out):
    return ["run", "--mission", str(mission_file), "--method", method, "--current", CURRENT,
            "--out", str(out), "--max-time", MAX_TIME, "--no-figures"]


def _outputs(out):
    return {name: (out / name).read_bytes() for name in ("summary.json", "trajectory.csv")}


@pytest.mark.parametrize("method", ["proposed", "los"])
def test_run_is_bit_identical_across_runs(tmp_path, mission_file, method, capsys):
    first, second = tmp_path / "a", tmp_path / "b"
    # 0 completed, 3 ended by the 15 s limit (the slow proposed method): both write outputs
    assert cli.main(_run_argv(mission_file, method, first)) in (0, 3)
    assert cli.main(_run_argv(mission_file, method, second)) in (0, 3)
    capsys.readouterr()
    a, b = _outputs(first), _outputs(second)
    assert a == b
    summary = json.loads(a["summary.json"])
    assert summary["method"] == method and summary["steps"] > 0 and summary["energy_J"] > 0.0
    if method == "proposed":  # and in a fresh process with another hash seed
        third = tmp_path / "c"
        env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONHASHSEED": "12345"}
        proc = subprocess.run([sys.executable, "-m", "auvpf", *_run_argv(mission_file, method,
                                                                         third)],
                              capture_output=True, text=True, env=env, timeout=300)
        assert proc.returncode in (0, 3), proc.stderr
        assert _outputs(third) == a


@pytest.fixture
def small_table1(monkeypatch, mission_file):
    """table1 on 4 cases (2 currents x 1 mission x 2 methods), 15 s of simulated time each."""
    real_cases, real_run = ex.table1_cases, ex.run_table1

    def cases(**_kw):  # the CLI asks for its methods; these tests choose the cases
        return real_cases(currents=[ex.FIGURE_CURRENT, (-0.05, 0.02)],
                          missions=[str(mission_file)])

    def run_table1(**kwargs):
        return real_run(settings=SimulationSettings(max_time_s=float(MAX_TIME)), **kwargs)

    monkeypatch.setattr(ex, "table1_cases", cases)
    monkeypatch.setattr(ex, "run_table1", run_table1)
    return cases


def test_table1_is_identical_across_jobs(tmp_path, small_table1, mission_file, capsys):
    outputs, codes = {}, {}
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}"
        codes[jobs] = cli.main(["table1", "--out", str(out), "--jobs", jobs])
        outputs[jobs] = {name: (out / name).read_bytes() for name in ("table1.csv", "table1.md")}
    capsys.readouterr()
    # 15 s is too short for some of the tiny cases: exit code 3, outputs written all the same
    assert codes["1"] == codes["2"] in (0, cli.EXIT_INCOMPLETE)
    assert outputs["1"] == outputs["2"]

    runs = {jobs: ex.run_table1(jobs=jobs, cases=small_table1()) for jobs in (1, 2)}
    assert json_text(runs[1].rows) == json_text(runs[2].rows)  # NaN-aware, repr exact
    assert len(runs[1].rows) == 4
    # each row is what `auvpf run` writes for that case
    for case, row in zip(runs[1].cases, runs[1].rows, strict=True):
        out = tmp_path / f"run-{case.method}-{case.current_xy[0]}"
        current = f"{case.current_xy[0]!r},{case.current_xy[1]!r}"
        assert cli.main(["run", "--mission", str(mission_file), "--method", case.method,
                         "--current", current, "--out", str(out),
                         "--max-time", MAX_TIME, "--no-figures"]) in (0, 3)
        summary = json.loads((out / "summary.json").read_text())
        for key in ("energy_J", "cross_track_m", "steps", "energy_by_dof_J", "termination"):
            assert summary[key] == to_jsonable(row[key]), (case, key)
    capsys.readouterr()
