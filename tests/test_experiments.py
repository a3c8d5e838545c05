"""Table I experiment (auvpf.experiments): cases, the paper's table, the join, comparison math,
rendering, running cases (order, incomplete cases, exit code 3), progress, compiling once."""

from __future__ import annotations

import io
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from auvpf import cli, simulation
from auvpf import experiments as ex
from auvpf.currents import ConstantCurrent
from auvpf.inputs import InputError
from auvpf.io import json_text
from auvpf.missions import Mission, get_mission
from auvpf.simulation import SimulationResult, SimulationSettings

TINY_YAML = "name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n"


def _mission(name: str) -> Mission:
    return Mission(np.array([(0.0, 0.0, 0.0), (10.0, 0.0, 1.0)]), name=name)


def _row(energy, time_s=100.0, xte=0.1, completed=True):
    return {"energy_J": energy, "travel_time_s": time_s, "cross_track_m": xte,
            "completed": completed}


def _paper(cx, cy, mission, method, energy, time_s=100.0, xte=0.1):
    return {"current_x_mps": cx, "current_y_mps": cy, "mission": mission, "method": method,
            "energy_J": energy, "travel_time_s": time_s, "cross_track_m": xte}


# ---------------------------------------------------------------------- cases
def test_table1_cases_order_objects_and_figure_flags():
    cases = ex.table1_cases()
    assert len(cases) == 20
    assert [c.current for c in cases[::4]] == list(ex.TABLE1_CURRENTS)
    assert all(isinstance(c.current, ConstantCurrent) and isinstance(c.mission, Mission)
               for c in cases)
    assert [(c.mission.name, c.method) for c in cases[:4]] == [
        ("lawnmower", "proposed"), ("lawnmower", "los"),
        ("inspection", "proposed"), ("inspection", "los")]
    # one Mission object per mission, shared by its cases
    assert cases[0].mission is cases[1].mission is cases[16].mission
    assert [m.name for m in ex.distinct_missions(cases)] == ["lawnmower", "inspection"]
    kept = [c for c in cases if c.keep_result]
    assert len(kept) == 4 and all(c.current == ex.FIGURE_CURRENT for c in kept)
    assert cases[0].label == "lawnmower proposed [0.0417, 0.0963]"
    assert cases[-1].label == "inspection los [0, 0]"
    assert cases[0].current_xy == (0.0417, 0.0963)


def test_table1_cases_accept_pairs_names_and_files(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_YAML)
    cases = ex.table1_cases(currents=[(0.02, 0.0), ConstantCurrent(0.0, -0.03)],
                            missions=[str(path)], methods=["los"],
                            figure_current=(0.0, -0.03))
    assert [c.current for c in cases] == [ConstantCurrent(0.02, 0.0),
                                          ConstantCurrent(0.0, -0.03)]
    assert [c.keep_result for c in cases] == [False, True]
    assert cases[0].mission.name == "tiny" and cases[0].mission is cases[1].mission
    assert not any(c.keep_result for c in ex.table1_cases(figure_current=None))


@pytest.mark.parametrize("kwargs, field", [
    ({"mission": "lawnmower"}, "mission"),
    ({"current": (0.1, 0.0)}, "current"),
    ({"method": "pid"}, "method"),
])
def test_case_holds_objects_not_names(kwargs, field):
    args = {"mission": get_mission("lawnmower"), "method": "los",
            "current": ConstantCurrent(0.1, 0.0), **kwargs}
    with pytest.raises(InputError) as info:
        ex.Case(**args)
    assert info.value.source == "Case" and info.value.field == field


def test_table1_cases_match_the_papers_rows():
    keys = [ex.paper_key(r) for r in ex.load_paper_table()]
    assert keys == [c.key for c in ex.table1_cases()]


# ---------------------------------------------------------------------- the paper's table
def test_load_paper_table_shipped_copy():
    rows = ex.load_paper_table()
    assert len(rows) == 20
    assert rows[0] == {"current_x_mps": 0.0417, "current_y_mps": 0.0963, "mission": "lawnmower",
                       "method": "proposed", "energy_J": 2483.1, "travel_time_s": 1029.5,
                       "cross_track_m": 0.1468}
    assert rows[-1]["energy_J"] == 2488.8


@pytest.mark.parametrize("text, field", [
    ("a,b\n1,2\n", "header"),
    (",".join(ex.PAPER_COLUMNS) + "\n0,0,lawnmower,los,abc,1,1\n", "line 2: energy_J"),
    (",".join(ex.PAPER_COLUMNS) + "\n0,0,lawnmower,los,1,nan,1\n", "line 2: travel_time_s"),
    (",".join(ex.PAPER_COLUMNS) + "\n0,0,lawnmower,los,1\n", "line 2"),
    (",".join(ex.PAPER_COLUMNS) + "\n", ""),
])
def test_load_paper_table_rejects_bad_files(tmp_path, text, field):
    path = tmp_path / "t.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        ex.load_paper_table(path)
    assert info.value.source == str(path)
    assert info.value.field == field


def test_load_paper_table_missing_file(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        ex.load_paper_table(tmp_path / "none.csv")


def test_one_table_of_metric_keys_gives_the_same_columns():
    assert [m.key for m in ex.METRICS] == ["energy_J", "travel_time_s", "cross_track_m"]
    assert ex.PAPER_COLUMNS == ("current_x_mps", "current_y_mps", "mission", "method",
                                "energy_J", "travel_time_s", "cross_track_m")
    # the header of table1.csv, as before the split into a package
    assert ex.TABLE1_CSV_COLUMNS == ex.PAPER_COLUMNS + (
        "completed", "paper_energy_J", "paper_travel_time_s", "paper_cross_track_m",
        "eco_saving_vs_los_pct", "eco_saving_vs_proposed_pct")


# ---------------------------------------------------------------------- comparison math
@pytest.fixture
def hand_made():
    a, b = _mission("a"), _mission("b")
    current = ConstantCurrent(0.1, 0.0)
    cases = [ex.Case(m, meth, current) for m in (a, b) for meth in ("proposed", "los")]
    ours = [_row(80.0, time_s=120.0, xte=0.2), _row(100.0, time_s=100.0, xte=0.1),
            _row(50.0), _row(200.0)]
    for case, row in zip(cases, ours, strict=True):
        row.update(mission=case.mission.name, method=case.method,
                   current_x_mps=case.current.vx, current_y_mps=case.current.vy)
    paper = [
        _paper(0.1, 0.0, "a", "proposed", 90.0, time_s=150.0, xte=0.25),
        _paper(0.1, 0.0, "a", "los", 100.0, time_s=80.0, xte=0.1),
        _paper(0.1, 0.0, "b", "proposed", 100.0),
        _paper(0.1, 0.0, "b", "los", 200.0),
    ]
    return cases, ours, paper


def test_compare_with_paper_values_and_differences(hand_made):
    cases, ours, paper = hand_made
    rows = ex.compare_with_paper(cases, ours, paper)
    assert [r["method"] for r in rows] == ["proposed", "los", "proposed", "los"]
    first = rows[0]
    assert first["paper_energy_J"] == 90.0
    assert first["paper_travel_time_s"] == 150.0
    assert first["paper_cross_track_m"] == 0.25
    assert first["energy_diff_pct"] == pytest.approx(100.0 * (80.0 - 90.0) / 90.0)
    assert first["travel_time_diff_pct"] == pytest.approx(-20.0)
    assert first["cross_track_diff_pct"] == pytest.approx(-20.0)
    assert rows[1]["travel_time_diff_pct"] == pytest.approx(25.0)
    assert rows[1]["energy_diff_pct"] == pytest.approx(0.0)
    # the input rows are not modified
    assert "paper_energy_J" not in ours[0]


def test_join_is_on_the_case_not_on_the_rows_floats(hand_made):
    cases, ours, paper = hand_made
    for r in ours:  # what the rows say about the current does not enter the join
        r["current_x_mps"] = 0.1 + 1e-12
        del r["current_y_mps"]
    rows = ex.compare_with_paper(cases, ours, paper)
    assert [r["paper_energy_J"] for r in rows] == [90.0, 100.0, 100.0, 200.0]


def test_join_compares_currents_exactly_without_rounding(hand_made):
    cases, ours, paper = hand_made
    # 1e-9 m/s off: rounding to 1e-6 would have matched it to the paper's 0.1
    near = [ex.Case(c.mission, c.method, ConstantCurrent(0.1 + 1e-9, 0.0)) for c in cases]
    assert all(r["paper_energy_J"] is None for r in ex.compare_with_paper(near, ours, paper))
    assert ex.Case(cases[0].mission, "los", ConstantCurrent(0.1, 1e-9)).key not in {
        ex.paper_key(p) for p in paper}
    # -0.0 is the same current as 0.0
    signed = [ex.Case(c.mission, c.method, ConstantCurrent(0.1, -0.0)) for c in cases]
    assert all(r["paper_energy_J"] is not None
               for r in ex.compare_with_paper(signed, ours, paper))


def test_compare_needs_one_row_per_case(hand_made):
    cases, ours, paper = hand_made
    with pytest.raises(ValueError, match="one row per case"):
        ex.compare_with_paper(cases[:3], ours, paper)


def test_per_pair_savings_ours_and_papers(hand_made):
    rows = ex.compare_with_paper(*hand_made)
    # pair a: ours (100 - 80) / 100, paper (100 - 90) / 100; same value on both rows
    assert rows[0]["energy_saving_pct"] == pytest.approx(20.0)
    assert rows[1]["energy_saving_pct"] == pytest.approx(20.0)
    assert rows[0]["paper_energy_saving_pct"] == pytest.approx(10.0)
    # pair b: ours (200 - 50) / 200, paper (200 - 100) / 200
    assert rows[2]["energy_saving_pct"] == pytest.approx(75.0)
    assert rows[3]["paper_energy_saving_pct"] == pytest.approx(50.0)


def test_average_savings_two_ways(hand_made):
    cases = hand_made[0]
    summary = ex.savings_summary(cases, ex.compare_with_paper(*hand_made))
    assert summary["mean_saving_pct"] == pytest.approx((20.0 + 75.0) / 2.0)
    assert summary["summed_saving_pct"] == pytest.approx(100.0 * (300.0 - 130.0) / 300.0)
    assert summary["paper_mean_saving_pct"] == pytest.approx((10.0 + 50.0) / 2.0)
    assert summary["paper_summed_saving_pct"] == pytest.approx(100.0 * (300.0 - 190.0) / 300.0)
    assert summary["n_cases"] == summary["paper_n_cases"] == summary["n_cases_total"] == 2
    assert [c["mission"] for c in summary["cases"]] == ["a", "b"]
    assert summary["cases"][0]["current_x_mps"] == 0.1
    assert summary["paper_text_average_saving_pct"] == 13.81


def test_incomplete_run_has_no_saving_and_leaves_the_average(hand_made):
    cases, ours, paper = hand_made
    ours[3]["completed"] = False
    rows = ex.compare_with_paper(cases, ours, paper)
    assert rows[2]["energy_saving_pct"] is None and rows[3]["energy_saving_pct"] is None
    assert rows[3]["paper_energy_saving_pct"] == pytest.approx(50.0)
    summary = ex.savings_summary(cases, rows)
    assert summary["n_cases"] == 1 and summary["paper_n_cases"] == 2
    assert summary["mean_saving_pct"] == pytest.approx(20.0)
    assert summary["summed_saving_pct"] == pytest.approx(20.0)


def test_rows_without_paper_counterpart(hand_made):
    cases, ours, paper = hand_made
    cases.append(ex.Case(cases[0].mission, "proposed", ConstantCurrent(0.3, 0.0)))
    ours.append({**_row(10.0, time_s=None, xte=math.nan), "mission": "a",
                 "method": "proposed", "current_x_mps": 0.3, "current_y_mps": 0.0})
    extra = ex.compare_with_paper(cases, ours, paper)[-1]
    for key in ("paper_energy_J", "paper_travel_time_s", "paper_cross_track_m",
                "energy_diff_pct", "travel_time_diff_pct", "cross_track_diff_pct",
                "energy_saving_pct", "paper_energy_saving_pct"):
        assert extra[key] is None, key


def test_papers_own_table_gives_its_averages():
    paper = ex.load_paper_table()
    cases = ex.table1_cases()
    ours = [{**r, "completed": True} for r in paper]
    rows = ex.compare_with_paper(cases, ours, paper)
    assert all(r["energy_diff_pct"] == 0.0 for r in rows)
    summary = ex.savings_summary(cases, rows)
    assert summary["mean_saving_pct"] == pytest.approx(19.661, abs=1e-3)
    assert summary["summed_saving_pct"] == pytest.approx(18.695, abs=1e-3)
    assert summary["paper_mean_saving_pct"] == summary["mean_saving_pct"]
    assert summary["n_cases"] == 10


def test_percent_helpers():
    assert ex.percent_difference(110.0, 100.0) == pytest.approx(10.0)
    assert ex.percent_difference(1.0, 0.0) is None
    assert ex.percent_difference(None, 1.0) is None
    assert ex.percent_difference(math.nan, 1.0) is None
    assert ex.energy_saving(75.0, 100.0) == pytest.approx(25.0)
    assert ex.energy_saving(120.0, 100.0) == pytest.approx(-20.0)


# ---------------------------------------------------------------------- rendering
def test_table1_csv_rows_columns(hand_made):
    rows = ex.table1_csv_rows(ex.compare_with_paper(*hand_made))
    assert all(tuple(r) == ex.TABLE1_CSV_COLUMNS for r in rows)
    assert rows[0]["paper_energy_J"] == 90.0 and rows[0]["completed"] is True


def test_markdown_and_text_tables(hand_made):
    cases, ours, paper = hand_made
    cases.append(ex.Case(cases[0].mission, "proposed", ConstantCurrent(0.3, 0.0)))
    ours.append({**_row(10.0, time_s=None), "mission": "a", "method": "proposed",
                 "current_x_mps": 0.3, "current_y_mps": 0.0})
    rows = ex.compare_with_paper(cases, ours, paper)
    summary = ex.savings_summary(cases, rows)
    md = ex.format_comparison_markdown(rows, summary)
    table = [line for line in md.splitlines() if line.startswith("| [")]
    assert len(table) == 5 + 3  # 5 result rows, 3 saving rows
    assert table[0].split(" | ")[:6] == ["| [0.1, 0]", "a", "proposed", "80.0", "90.0", "-11.1"]
    assert table[0].split(" | ")[-4:] == ["0.2000", "0.2500", "-20.0", "yes |"]
    assert "n/a" in table[4]
    assert "47.50 %" in md and "56.67 %" in md and "30.00 %" in md and "36.67 %" in md
    assert "13.81 %" in md
    assert "| Energy (J) | paper (J) | diff (%) | Travel time (s) |" in md
    text = ex.format_comparison_text(rows, summary)
    assert "47.50 %" in text and "-11.1" in text and "|" not in text


def _summary_row(termination="completed", steps=9814, **extra):
    return {"termination": termination, "completed": termination == "completed",
            "steps": steps, "provenance": {"control_period_s": 0.1}, **extra}


def test_incomplete_line_says_why():
    case = ex.table1_cases()[5]
    row = _summary_row("missed_waypoints", 12000, waypoints_reached=6, waypoints_total=7,
                       missed_waypoints=1)
    assert ex.format_incomplete(case, row) == (
        "lawnmower los [0.0841, -0.1718]: missed_waypoints, 1200.0 s simulated, "
        "6/7 waypoints reached, 1 missed")
    row = _summary_row("timeout", 150, waypoints_reached=1, waypoints_total=2,
                       missed_waypoints=0)
    assert ex.format_incomplete(case, row).endswith(": timeout, 15.0 s simulated, "
                                                    "1/2 waypoints reached")


# ---------------------------------------------------------------------- progress
def test_progress_reports_simulated_time_not_wall_time():
    case = ex.table1_cases()[0]
    row = _summary_row()
    plain = io.StringIO()
    cli.Progress(plain, tty=False)(3, 20, case, row)
    assert plain.getvalue() == \
        "[3/20] lawnmower proposed [0.0417, 0.0963]: completed, 981.4 s simulated\n"
    bar = io.StringIO()
    progress = cli.Progress(bar, tty=True, width=10)
    progress(1, 2, case, _summary_row("timeout", 150))
    progress(2, 2, case, row)
    text = bar.getvalue()
    assert text.startswith("\r[#####.....] 1/2  last: lawnmower proposed [0.0417, 0.0963] "
                           "(timeout, 15.0 s simulated)")
    assert "\r[##########] 2/2" in text and "981.4 s simulated" in text
    assert text.endswith("\n") and text.count("\n") == 1


# ---------------------------------------------------------------------- running
@pytest.fixture
def tiny_mission(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_YAML)
    return ex.as_mission(str(path))


def test_run_case_row_and_result(tiny_mission):
    case = ex.Case(tiny_mission, "los", ConstantCurrent(0.02, -0.01))
    row, result = ex.run_case(case, settings=SimulationSettings(max_time_s=1.0))
    assert row["mission"] == "tiny" and row["method"] == "los"
    assert (row["current_x_mps"], row["current_y_mps"]) == (0.02, -0.01)
    assert row["steps"] == 10 and row["completed"] is False and row["travel_time_s"] is None
    assert row["termination"] == "timeout" and ex.simulated_time_s(row) == 1.0
    assert row["energy_J"] > 0.0 and "result" not in row
    assert isinstance(result, SimulationResult)
    assert result.mission is tiny_mission and result.current is case.current


def test_run_table1_order_independent_of_jobs(tiny_mission):
    cases = ex.table1_cases(currents=[(0.02, 0.0), (0.0, -0.03)], missions=[tiny_mission],
                            figure_current=(0.0, -0.03))
    settings = SimulationSettings(max_time_s=1.0)
    calls = []

    def progress(done, total, case, row):
        calls.append((done, total, case, row["termination"]))

    serial = ex.run_table1(jobs=1, cases=cases, settings=settings)
    parallel = ex.run_table1(jobs=2, cases=cases, settings=settings, progress=progress)
    key = [(r["current_x_mps"], r["current_y_mps"], r["method"]) for r in parallel.rows]
    assert key == [(0.02, 0.0, "proposed"), (0.02, 0.0, "los"),
                   (0.0, -0.03, "proposed"), (0.0, -0.03, "los")]
    # same numbers whichever process ran a case (NaN cross-track compared as null)
    assert [json_text(r) for r in parallel.rows] == [json_text(r) for r in serial.rows]
    assert [c[0] for c in calls] == [1, 2, 3, 4] and {c[1] for c in calls} == {4}
    assert {id(c[2]) for c in calls} == {id(c) for c in cases}
    assert {c[3] for c in calls} == {"timeout"}
    # full results only for the figure current, found by the mission object
    assert [c.current for c in parallel.results] == [ConstantCurrent(0.0, -0.03)] * 2
    assert parallel.missions == [tiny_mission]
    figs = parallel.results_for(tiny_mission, ConstantCurrent(0.0, -0.03))
    assert list(figs) == ["proposed", "los"]
    assert all(isinstance(r, SimulationResult) for r in figs.values())
    assert parallel.results_for(tiny_mission, ConstantCurrent(0.02, 0.0)) == {}
    rows = parallel.rows_for(tiny_mission, ConstantCurrent(0.02, 0.0))
    assert list(rows) == ["proposed", "los"] and rows["los"] is parallel.rows[1]
    assert len(parallel.wall_time_s) == 4
    assert not parallel.all_completed and len(parallel.incomplete()) == 4


@pytest.fixture
def half_done(tiny_mission):
    """Two cases, 15 s each: LOS finishes the tiny mission in 13.8 s, proposed does not."""
    return (ex.table1_cases(currents=[ex.FIGURE_CURRENT], missions=[tiny_mission],
                            methods=["los", "proposed"], figure_current=None),
            SimulationSettings(max_time_s=15.0))


def test_run_table1_lists_the_cases_that_did_not_complete(half_done):
    cases, settings = half_done
    run = ex.run_table1(jobs=2, cases=cases, settings=settings)
    assert [r["termination"] for r in run.rows] == ["completed", "timeout"]
    assert [(c.method, r["termination"]) for c, r in run.incomplete()] == [
        ("proposed", "timeout")]
    assert not run.all_completed
    done = ex.run_table1(jobs=1, cases=cases[:1], settings=settings)
    assert done.all_completed and done.incomplete() == []


@pytest.fixture
def cli_cases(monkeypatch, half_done):
    """``auvpf table1`` on the given cases (default: both of ``half_done``)."""
    cases, settings = half_done
    chosen = {"cases": cases}
    real_run = ex.run_table1
    monkeypatch.setattr(ex, "table1_cases", lambda **_kw: chosen["cases"])
    monkeypatch.setattr(ex, "run_table1",
                        lambda **kwargs: real_run(settings=settings, **kwargs))
    return chosen


def test_cli_exit_code_3_when_a_case_did_not_complete(tmp_path, cli_cases, capsys):
    out = tmp_path / "res"
    rc = cli.main(["table1", "--out", str(out), "--jobs", "2"])
    err = capsys.readouterr().err.splitlines()
    assert rc == cli.EXIT_INCOMPLETE == 3
    assert sorted(os.listdir(out)) == ["table1.csv", "table1.md"]  # written all the same
    assert err[:2] == ["[1/2] tiny los [0.0417, 0.0963]: completed, 13.8 s simulated",
                       "[2/2] tiny proposed [0.0417, 0.0963]: timeout, 15.0 s simulated"] \
        or err[:2] == ["[1/2] tiny proposed [0.0417, 0.0963]: timeout, 15.0 s simulated",
                       "[2/2] tiny los [0.0417, 0.0963]: completed, 13.8 s simulated"]
    assert err[2:] == ["incomplete: tiny proposed [0.0417, 0.0963]: timeout, 15.0 s simulated, "
                       "1/2 waypoints reached"]
    assert cli.COMPILING_MESSAGE not in err  # the kernels are loaded in this process


def test_cli_exit_code_0_when_every_case_completed(tmp_path, cli_cases, capsys):
    cli_cases["cases"] = cli_cases["cases"][:1]
    rc = cli.main(["table1", "--out", str(tmp_path / "res"), "--jobs", "1"])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert err == "[1/1] tiny los [0.0417, 0.0963]: completed, 13.8 s simulated\n"


def test_run_table1_rejects_bad_jobs():
    with pytest.raises(ValueError, match="jobs"):
        ex.run_table1(jobs=0, cases=[])


def test_default_jobs():
    assert 1 <= ex.default_jobs() <= 2


# ---------------------------------------------------------------------- compiling once
COVERAGE = textwrap.dedent("""
    import sys
    from auvpf import experiments as ex
    from auvpf.simulation import SimulationSettings

    def loaded():
        from numba.core.dispatcher import Dispatcher
        return {(m, n, tuple(d.overloads)) for m, mod in list(sys.modules.items())
                if m.startswith("auvpf") for n, d in vars(mod).items()
                if isinstance(d, Dispatcher)}

    ex.warm_up()
    before = loaded()
    assert ex.warm_up(on_compile=lambda: print("announced")) == 0
    for case in ex.table1_cases()[4:8]:  # both missions, both methods, a sideways current
        ex.run_case(case, settings=SimulationSettings(max_time_s=20.0))
    new = loaded() - before
    print("kernels", sum(bool(o) for *_, o in before), "new", sorted(n for _, n, _ in new))
""")


def test_warm_up_readies_every_kernel_a_case_runs():
    proc = subprocess.run([sys.executable, "-c", COVERAGE], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    words = proc.stdout.split()
    assert words[0] == "kernels" and int(words[1]) >= 5  # those called from Python
    assert proc.stdout.strip().endswith("new []"), proc.stdout  # nothing loaded after


KERNEL = textwrap.dedent("""
    from numba import njit

    @njit(cache=True)
    def twice(x):
        return 2.0 * x
""")
PROBE = textwrap.dedent("""
    import sys
    from auvpf.simulation import _CompileListener
    from numba.core import event
    sys.path.insert(0, sys.argv[1])
    import probe_kernel
    said = []
    listener = _CompileListener(lambda: said.append("compiling"))
    with event.install_listener("numba:compile", listener):
        probe_kernel.twice(1.0)
        probe_kernel.twice(2.0)
    print(said, listener.compiled)
""")


def test_compile_announcement_only_when_numba_compiles(tmp_path):
    """The first process compiles the kernel (announced once); the next loads it from the
    cache (not announced)."""
    (tmp_path / "probe_kernel.py").write_text(KERNEL)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    outputs = [subprocess.run([sys.executable, "-c", PROBE, str(tmp_path)], env=env,
                              capture_output=True, text=True, timeout=120) for _ in range(2)]
    assert [p.returncode for p in outputs] == [0, 0], outputs[0].stderr + outputs[1].stderr
    assert outputs[0].stdout.strip() == "['compiling'] 1"
    assert outputs[1].stdout.strip() == "[] 0"


def test_warm_up_in_process_compiles_nothing_twice():
    ex.warm_up()
    said = []
    assert ex.warm_up(on_compile=lambda: said.append(1)) == 0 and said == []
    assert simulation.WARM_UP_STEPS >= 1
    assert ex.warm_up is simulation.warm_up  # one home, re-exported
