"""Command line (auvpf.cli): ``run`` end to end, bad inputs, ``table1`` on a tiny case list.

Closed-loop runs are kept tiny (a 3-waypoint mission a few metres long, ``--max-time``).
If :mod:`auvpf.plots` is not there yet, a stand-in with the same signatures is installed
(in-process via ``sys.modules``, in a subprocess via ``sitecustomize``), so the tests exercise
the CLI's side of the contract either way.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import re
import subprocess
import sys
import textwrap
import types

import pytest

from auvpf import cli
from auvpf import experiments as ex
from auvpf.missions import Mission
from auvpf.runlog import LOG_COLUMNS, LOG_CSV_NAMES
from auvpf.simulation import SimulationResult, SimulationSettings

PNG = b"\x89PNG\r\n\x1a\n"

STUB_SOURCE = textwrap.dedent('''
    """Stand-in for auvpf.plots (same signatures) while the real module is missing."""
    from matplotlib.figure import Figure

    CALLS = []


    def plot_trajectory(results, mission, path):
        CALLS.append(("plot_trajectory", results, mission, path))
        fig = Figure(figsize=(2, 2))
        ax = fig.add_subplot(projection="3d")
        wp = mission.waypoints
        ax.plot(wp[:, 0], wp[:, 1], wp[:, 2], "k--")
        for result in results.values():
            ax.plot(result.log["x"], result.log["y"], result.log["z"])
        fig.savefig(path, dpi=30)


    def plot_energy_by_dof(summaries, path):
        CALLS.append(("plot_energy_by_dof", summaries, None, path))
        fig = Figure(figsize=(2, 2))
        ax = fig.add_subplot()
        for name, summary in summaries.items():
            dof = summary["energy_by_dof_J"]
            ax.bar([f"{name} {k}" for k in dof], list(dof.values()))
        fig.savefig(path, dpi=30)
''')


def _real_plots_available() -> bool:
    try:
        return importlib.util.find_spec("auvpf.plots") is not None
    except (ImportError, ValueError):
        return False


@pytest.fixture
def plots(monkeypatch):
    """The plots module: the real one if present, else the stand-in (with a call log)."""
    if _real_plots_available():
        import auvpf.plots

        return auvpf.plots
    stub = types.ModuleType("auvpf.plots")
    exec(compile(STUB_SOURCE, "auvpf_plots_stub", "exec"), stub.__dict__)
    monkeypatch.setitem(sys.modules, "auvpf.plots", stub)
    return stub


@pytest.fixture
def subprocess_env(tmp_path):
    """Environment for ``python -m auvpf`` (stand-in plots via sitecustomize if needed)."""
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    if not _real_plots_available():
        site = tmp_path / "_site"
        site.mkdir()
        (site / "auvpf_plots_stub.py").write_text(STUB_SOURCE)
        (site / "sitecustomize.py").write_text(
            "import sys\nimport auvpf_plots_stub\nsys.modules['auvpf.plots'] = auvpf_plots_stub\n")
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(site), env.get("PYTHONPATH")) if p)
    return env


@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    return path


def _listing(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# ---------------------------------------------------------------------- run
SUMMARY_TYPES = {
    "mission": str, "method": str, "completed": bool, "termination": str,
    "waypoints_reached": int, "waypoints_total": int, "energy_J": float, "steps": int,
    "solver_fallbacks": int, "infeasible_setpoints": int, "energy_by_dof_J": dict,
    "current_x_mps": float, "current_y_mps": float,
}


def _check_run_outputs(out, method, max_steps=None):
    assert sorted(os.listdir(out)) == sorted(cli.RUN_OUTPUTS)  # summary, log, three figures
    summary = json.loads((out / "summary.json").read_text())
    for key, typ in SUMMARY_TYPES.items():
        assert isinstance(summary[key], typ), (key, summary[key])
    for key in ("travel_time_s", "cross_track_m"):
        assert summary[key] is None or isinstance(summary[key], float), key
    assert summary["method"] == method and summary["mission"] == "tiny"
    assert sorted(summary["energy_by_dof_J"]) == ["heave", "pitch", "surge", "yaw"]
    assert all(isinstance(v, float) and v >= 0.0 for v in summary["energy_by_dof_J"].values())
    assert sum(summary["energy_by_dof_J"].values()) == pytest.approx(summary["energy_J"])
    with open(out / "trajectory.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == tuple(LOG_CSV_NAMES[c] for c in LOG_COLUMNS)  # units in the header
    assert rows[0][:3] == ["t_s", "x_m", "y_m"] and "u_r_mps" in rows[0] and "T1_N" in rows[0]
    # one row per control step and the final state (issue 20, hostile 17)
    assert len(rows) - 1 == summary["steps"] + 1 == summary["trajectory_rows"]
    assert all(len(r) == len(LOG_COLUMNS) for r in rows)
    assert float(rows[1][0]) == 0.0 and float(rows[2][0]) == pytest.approx(0.1)
    if max_steps is not None:
        assert summary["steps"] <= max_steps
    assert (out / "trajectory.png").read_bytes()[:8] == PNG
    return summary


def test_run_end_to_end(tmp_path, mission_file, plots, capsys):
    out = tmp_path / "out" / "run"
    rc = cli.main(["run", "--mission", str(mission_file), "--method", "los",
                   "--current", "-0.02,0.01", "--out", str(out), "--max-time", "2"])
    captured = capsys.readouterr()
    assert rc == 3, captured.err  # ended by the time limit: not completed, outputs written
    summary = _check_run_outputs(out, "los", max_steps=20)
    assert summary["completed"] is False and summary["travel_time_s"] is None
    assert summary["termination"] == "timeout" and summary["steps"] == 20
    # a value starting with "-" is taken as the option's value, not as an option
    assert (summary["current_x_mps"], summary["current_y_mps"]) == (-0.02, 0.01)
    assert "tiny / los" in captured.out and "energy" in captured.out
    assert "NOT completed (timeout)" in captured.out
    assert captured.err.startswith("error: the run did not complete: the time limit of 2 s")
    assert captured.err.count("\n") == 1
    # only the output folder, no staging leftovers
    assert _listing(tmp_path) == ["out", "out/run"] + sorted(
        f"out/run/{name}" for name in cli.RUN_OUTPUTS) + ["tiny.yaml"]
    if hasattr(plots, "CALLS"):
        (name, results, mission, path), = plots.CALLS
        assert name == "plot_trajectory" and list(results) == ["los"]
        assert isinstance(results["los"], SimulationResult) and isinstance(mission, Mission)
        assert str(path).endswith("trajectory.png")


def test_run_completes_tiny_mission(tmp_path, mission_file, plots, capsys):
    out = tmp_path / "done"
    rc = cli.main(["run", "--mission", str(mission_file), "--method", "proposed",
                   "--out", str(out), "--max-time", "200"])
    assert rc == 0, capsys.readouterr().err
    summary = _check_run_outputs(out, "proposed")
    assert summary["completed"] is True and summary["waypoints_reached"] == 2
    assert summary["travel_time_s"] == pytest.approx(0.1 * summary["steps"])


def test_python_m_auvpf_run(tmp_path, mission_file, subprocess_env):
    out = tmp_path / "sub"
    proc = subprocess.run(
        [sys.executable, "-m", "auvpf", "run", "--mission", str(mission_file), "--method",
         "proposed", "--current", "0.03,0.02", "--out", str(out), "--max-time", "1.5"],
        capture_output=True, text=True, env=subprocess_env, timeout=300)
    assert proc.returncode == 3, proc.stderr  # the time limit ends it: exit 3
    summary = _check_run_outputs(out, "proposed", max_steps=15)
    assert summary["steps"] == 15
    assert "Traceback" not in proc.stderr


def test_run_replaces_previous_outputs(tmp_path, mission_file, plots, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("stale")
    (out / "keep.txt").write_text("mine")
    assert cli.main(["run", "--mission", str(mission_file), "--method", "los",
                     "--out", str(out), "--max-time", "0.5"]) == 3
    assert json.loads((out / "summary.json").read_text())["steps"] == 5
    assert (out / "keep.txt").read_text() == "mine"
    # said, not silent (issue 20, item 8)
    notes = [line for line in capsys.readouterr().err.splitlines() if line.startswith("note:")]
    assert notes == [f"note: replaced the previous outputs in {out} (summary.json)"]


def test_no_figures_writes_the_rest_and_removes_an_earlier_runs_figures(tmp_path, mission_file,
                                                                          plots, capsys):
    out = tmp_path / "out"
    args = ["run", "--mission", str(mission_file), "--method", "los", "--out", str(out),
            "--max-time", "0.5"]
    assert cli.main(args) == 3
    assert set(cli.RUN_OUTPUTS) <= {p.name for p in out.iterdir()}
    first = json.loads((out / "summary.json").read_text())
    capsys.readouterr()
    assert cli.main(args + ["--no-figures"]) == 3
    names = sorted(p.name for p in out.iterdir())
    assert names == ["summary.json", "trajectory.csv"]
    assert json.loads((out / "summary.json").read_text()) == first  # the same run
    notes = [line for line in capsys.readouterr().err.splitlines() if line.startswith("note:")]
    assert notes == [f"note: replaced the previous outputs in {out} (summary.json, "
                     f"trajectory.csv)",
                     f"note: removed the previous run's figures in {out} (trajectory.png, "
                     f"trajectory_views.png, time_series.png): --no-figures"]
    # and a first run without figures says nothing about figures
    fresh = tmp_path / "fresh"
    assert cli.main(["run", "--mission", str(mission_file), "--method", "los", "--out",
                     str(fresh), "--max-time", "0.5", "--no-figures"]) == 3
    assert sorted(p.name for p in fresh.iterdir()) == ["summary.json", "trajectory.csv"]
    assert "note:" not in capsys.readouterr().err


def test_the_cli_names_the_figures_that_plots_writes():
    from auvpf import plots
    from auvpf.cli.run import RUN_FIGURE_NAMES

    assert RUN_FIGURE_NAMES == plots.RUN_FIGURES


def test_run_failing_after_validation_writes_nothing(tmp_path, mission_file, plots,
                                                     monkeypatch):
    def broken_plot(result, path_for, **_kwargs):
        raise RuntimeError("plot failed")

    monkeypatch.setattr(plots, "write_run_figures", broken_plot)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="plot failed"):
        cli.main(["run", "--mission", str(mission_file), "--method", "los", "--out", str(out),
                  "--max-time", "0.3"])
    assert _listing(tmp_path) == ["tiny.yaml"]


# ---------------------------------------------------------------------- bad input
def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


BAD_INPUTS = {
    # id: (files to write {name: text}, extra argv, substrings the error line must contain)
    "missing mission file": ({}, ["--mission", "{tmp}/nope.yaml"], ["--mission", "nope.yaml"]),
    "malformed yaml": ({"m.yaml": "waypoints: [[0, 0, 0]\n"}, ["--mission", "{tmp}/m.yaml"],
                       ["m.yaml", "YAML"]),
    "too few waypoints": ({"m.yaml": "waypoints:\n  - [0, 0, 0]\n"},
                          ["--mission", "{tmp}/m.yaml"], ["m.yaml", "waypoints", "2"]),
    "non-numeric waypoint": ({"m.yaml": "waypoints:\n  - [0, 0, 0]\n  - [1, x, 0]\n"},
                             ["--mission", "{tmp}/m.yaml"], ["m.yaml", "waypoints[1][1]"]),
    "non-finite waypoint": ({"m.yaml": "waypoints:\n  - [0, 0, 0]\n  - [1, .inf, 0]\n"},
                            ["--mission", "{tmp}/m.yaml"], ["m.yaml", "waypoints[1][1]",
                                                             "finite"]),
    "unknown mission key": ({"m.yaml": "waypoints:\n  - [0, 0, 0]\n  - [1, 1, 0]\nspeed: 1\n"},
                            ["--mission", "{tmp}/m.yaml"], ["m.yaml", "speed", "unknown"]),
    "bad csv mission": ({"m.csv": "x,y,z\n0,0,0\n1,oops,0\n"}, ["--mission", "{tmp}/m.csv"],
                        ["m.csv", "line 3", "y"]),
    "unknown mission name": ({}, ["--mission", "lawnmowr"], ["--mission", "lawnmowr"]),
    "current not a pair": ({}, ["--current", "0.1"], ["--current", "VX,VY"]),
    "current non-numeric": ({}, ["--current", "0.1,east"], ["--current", "VY", "east"]),
    "current non-finite": ({}, ["--current", "nan,0"], ["--current", "VX", "finite"]),
    "current too fast": ({}, ["--current", "1.0,0.5"], ["--current", "speed", "1.048"]),
    "current too fast for vehicle": ({"v.yaml": "T_max: 0.8\n"},
                                     ["--vehicle", "{tmp}/v.yaml", "--current", "0.1,0.1"],
                                     ["--current", "speed", "v.yaml"]),
    "vehicle unknown key": ({"v.yaml": "X_uu: 3\n"}, ["--vehicle", "{tmp}/v.yaml"],
                            ["v.yaml", "X_uu", "unknown"]),
    "vehicle non-numeric": ({"v.yaml": "T_max: strong\n"}, ["--vehicle", "{tmp}/v.yaml"],
                            ["v.yaml", "T_max", "number"]),
    "vehicle out of range": ({"v.yaml": "X_u: -1\n"}, ["--vehicle", "{tmp}/v.yaml"],
                             ["v.yaml", "X_u", "> 0"]),
    "vehicle missing": ({}, ["--vehicle", "{tmp}/nov.yaml"], ["nov.yaml", "not found"]),
    "max-time negative": ({}, ["--max-time", "-3"], ["--max-time", "> 0"]),
    "max-time text": ({}, ["--max-time", "soon"], ["--max-time", "soon"]),
    "out is a file": ({"f.txt": "x"}, ["--out", "{tmp}/f.txt/sub"], ["--out", "f.txt"]),
    "unknown method": ({}, ["--method", "pid"], ["--method", "pid"]),
}


def _bad_argv(tmp_path, mission_file, files, extra):
    for name, text in files.items():
        _write(tmp_path, name, text)
    argv = {"--mission": str(mission_file), "--method": "los", "--out": str(tmp_path / "out"),
            "--max-time": "0.5"}
    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    for flag, value in zip(extra[::2], extra[1::2], strict=True):
        argv[flag] = value
    return ["run"] + [x for kv in argv.items() for x in kv]


def _assert_one_error_line(err, needles):
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert "Traceback" not in err


@pytest.mark.parametrize("case", list(BAD_INPUTS), ids=list(BAD_INPUTS))
def test_bad_input_is_one_error_line_exit_2_no_output(case, tmp_path, mission_file, plots,
                                                      capsys):
    files, extra, needles = BAD_INPUTS[case]
    argv = _bad_argv(tmp_path, mission_file, files, extra)
    before = _listing(tmp_path)
    rc = cli.main(argv)
    captured = capsys.readouterr()
    assert rc == 2
    _assert_one_error_line(captured.err, needles)
    assert captured.out == ""
    assert _listing(tmp_path) == before  # no --out folder, no staging leftovers
    if hasattr(plots, "CALLS"):
        assert plots.CALLS == []


def test_bad_input_in_subprocess(tmp_path, subprocess_env):
    bad = _write(tmp_path, "m.yaml", "waypoints:\n  - [0, 0, 0]\n  - [1, 1, .nan]\n")
    proc = subprocess.run(
        [sys.executable, "-m", "auvpf", "run", "--mission", bad, "--method", "los",
         "--out", str(tmp_path / "out")], capture_output=True, text=True, env=subprocess_env,
        timeout=120)
    assert proc.returncode == 2
    _assert_one_error_line(proc.stderr, ["m.yaml", "waypoints[1][2]", "finite"])
    assert proc.stdout == ""
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, needle", [
    ([], "COMMAND"),
    (["frobnicate"], "frobnicate"),
    (["run", "--method", "los"], "--mission"),
    (["run", "--mission", "lawnmower", "--method", "los", "--bogus"], "--bogus"),
    (["table1", "--jobs", "0"], "--jobs"),
    (["table1", "--jobs", "two"], "--jobs"),
])
def test_usage_errors_exit_2(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    _assert_one_error_line(capsys.readouterr().err, [needle])
    assert _listing(tmp_path) == []


def test_help_exits_0(capsys):
    assert cli.main(["run", "--help"]) == 0
    assert "--mission" in capsys.readouterr().out


# ---------------------------------------------------------------------- progress
# ---------------------------------------------------------------------- table1
@pytest.fixture
def tiny_table1(monkeypatch, mission_file):
    """table1 on 4 tiny cases (2 currents, 1 mission) with a 1 s time limit."""
    real_cases, real_run = ex.table1_cases, ex.run_table1

    def cases(**_kw):  # the CLI asks for its methods; these tests choose the cases
        return real_cases(currents=[ex.FIGURE_CURRENT, (0.0, 0.0)], missions=[str(mission_file)])

    def run_table1(**kwargs):
        return real_run(settings=SimulationSettings(max_time_s=1.0), **kwargs)

    monkeypatch.setattr(ex, "table1_cases", cases)
    monkeypatch.setattr(ex, "run_table1", run_table1)


def test_table1_tiny(tmp_path, plots, tiny_table1, capsys):
    out = tmp_path / "res"
    rc = cli.main(["table1", "--out", str(out), "--jobs", "2"])
    captured = capsys.readouterr()
    assert rc == cli.EXIT_INCOMPLETE, captured.err  # the 1 s cases cannot complete
    assert sorted(os.listdir(out)) == ["energy_by_dof_tiny.png", "table1.csv", "table1.md",
                                       "trajectory_tiny.png"]
    with open(out / "table1.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == ex.TABLE1_CSV_COLUMNS
    assert [(r["current_x_mps"], r["method"]) for r in rows] == [
        ("0.0417", "proposed"), ("0.0417", "los"), ("0.0", "proposed"), ("0.0", "los")]
    assert all(r["completed"] == "false" and r["paper_energy_J"] == "" for r in rows)
    assert all(float(r["energy_J"]) > 0.0 for r in rows)
    assert "Table I: ours vs the paper" in (out / "table1.md").read_text()
    for name in ("trajectory_tiny.png", "energy_by_dof_tiny.png"):
        assert (out / name).read_bytes()[:8] == PNG
    lines = captured.err.splitlines()
    progress = [line for line in lines if line.startswith("[")]
    assert len(progress) == 4
    assert all(re.fullmatch(r"\[[1-4]/4\] tiny (proposed|los) \[[-0-9., ]+\]: "
                            r"timeout, 1\.0 s simulated.*", line) for line in progress), progress
    assert sum(line.startswith("incomplete: tiny") for line in lines) == 4, lines
    assert "Mean of the per-case savings" in captured.out
    if hasattr(plots, "CALLS"):
        names = [c[0] for c in plots.CALLS]
        assert names == ["plot_trajectory", "plot_energy_by_dof"]
        _, results, mission, _ = plots.CALLS[0]
        assert list(results) == ["proposed", "los"] and mission.name == "tiny"
        _, summaries, _, _ = plots.CALLS[1]
        assert list(summaries) == ["proposed", "los"]
        assert all("energy_by_dof_J" in s for s in summaries.values())


def test_table1_failure_writes_nothing(tmp_path, plots, tiny_table1, monkeypatch):
    def broken(summaries, path):
        raise RuntimeError("bars failed")

    monkeypatch.setattr(plots, "plot_energy_by_dof", broken)
    out = tmp_path / "res"
    with pytest.raises(RuntimeError, match="bars failed"):
        cli.main(["table1", "--out", str(out), "--jobs", "1"])
    assert _listing(tmp_path) == ["tiny.yaml"]


# ---------------------------------------------------------------------- table1: environment
@pytest.fixture
def tiny_tmpfs(tmp_path):
    """A 64 KiB tmpfs: too small for table1's figures; unmounted after the test."""
    folder = tmp_path / "tiny_fs"
    folder.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
    yield folder
    subprocess.run(["umount", "-l", str(folder)], check=False)


def test_table1_on_a_full_disk_is_one_error_line(tiny_tmpfs, plots, tiny_table1, capsys):
    out = tiny_tmpfs / "res"
    rc = cli.main(["table1", "--out", str(out), "--jobs", "1"])
    err = capsys.readouterr().err
    assert rc == 1
    errors = [line for line in err.splitlines() if not line.startswith("[")]  # progress
    assert len(errors) == 1 and errors[0].startswith("error: "), err
    assert "No space left on device" in errors[0] and str(out) in errors[0]
    assert "Traceback" not in err
    assert _listing(tiny_tmpfs) == []


def test_table1_refuses_a_folder_named_like_an_output(tmp_path, plots, monkeypatch, capsys):
    def refuse(**kwargs):
        raise AssertionError("ran although --out was unusable")

    monkeypatch.setattr(ex, "run_table1", refuse)
    (tmp_path / "res" / "table1.csv").mkdir(parents=True)
    assert cli.main(["table1", "--out", str(tmp_path / "res"), "--jobs", "1"]) == 2
    _assert_one_error_line(capsys.readouterr().err, ["--out", "table1.csv is a folder"])
    assert _listing(tmp_path) == ["res", "res/table1.csv"]


def test_table1_refuses_an_out_in_use(tmp_path, plots, monkeypatch, capsys):
    from auvpf.io import OutputLock

    def refuse(**kwargs):
        raise AssertionError("ran although --out was in use")

    monkeypatch.setattr(ex, "run_table1", refuse)
    with OutputLock(tmp_path / "res"):
        assert cli.main(["table1", "--out", str(tmp_path / "res"), "--jobs", "1"]) == 1
    _assert_one_error_line(capsys.readouterr().err, ["in use by another auvpf run",
                                                     f"pid {os.getpid()}"])
    assert _listing(tmp_path) == []
