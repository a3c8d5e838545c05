"""Table I experiment (auvpf.experiments): cases, the paper's table, comparison math, order."""

from __future__ import annotations

import math

import pytest

from auvpf import experiments as ex
from auvpf.inputs import InputError
from auvpf.io import json_text
from auvpf.simulation import SimulationResult, SimulationSettings


def _row(cx, cy, mission, method, energy, time_s=100.0, xte=0.1, completed=True):
    return {"current_x_mps": cx, "current_y_mps": cy, "mission": mission, "method": method,
            "energy_J": energy, "travel_time_s": time_s, "cross_track_m": xte,
            "completed": completed}


def _paper(cx, cy, mission, method, energy, time_s=100.0, xte=0.1):
    row = _row(cx, cy, mission, method, energy, time_s, xte)
    del row["completed"]
    return row


# ---------------------------------------------------------------------- cases
def test_table1_cases_order_and_figure_flags():
    cases = ex.table1_cases()
    assert len(cases) == 20
    assert [c.current_xy for c in cases[::4]] == ex.TABLE1_CURRENTS
    assert [(c.mission, c.method) for c in cases[:4]] == [
        ("lawnmower", "proposed"), ("lawnmower", "los"),
        ("inspection", "proposed"), ("inspection", "los")]
    kept = [c for c in cases if c.keep_result]
    assert len(kept) == 4 and all(c.current_xy == ex.FIGURE_CURRENT for c in kept)
    assert cases[0].label == "lawnmower proposed [0.0417, 0.0963]"
    assert cases[-1].label == "inspection los [0, 0]"


def test_table1_cases_match_the_papers_rows():
    paper = ex.load_paper_table()
    keys = [(r["current_x_mps"], r["current_y_mps"], r["mission"], r["method"]) for r in paper]
    cases = [(*c.current_xy, c.mission, c.method) for c in ex.table1_cases()]
    assert keys == cases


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


# ---------------------------------------------------------------------- comparison math
@pytest.fixture
def hand_made():
    ours = [
        _row(0.1, 0.0, "a", "proposed", 80.0, time_s=120.0, xte=0.2),
        _row(0.1, 0.0, "a", "los", 100.0, time_s=100.0, xte=0.1),
        _row(0.1, 0.0, "b", "proposed", 50.0),
        _row(0.1, 0.0, "b", "los", 200.0),
    ]
    paper = [
        _paper(0.1, 0.0, "a", "proposed", 90.0, time_s=150.0, xte=0.25),
        _paper(0.1, 0.0, "a", "los", 100.0, time_s=80.0, xte=0.1),
        _paper(0.1, 0.0, "b", "proposed", 100.0),
        _paper(0.1, 0.0, "b", "los", 200.0),
    ]
    return ours, paper


def test_compare_with_paper_values_and_differences(hand_made):
    ours, paper = hand_made
    rows = ex.compare_with_paper(ours, paper)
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


def test_per_case_savings_ours_and_papers(hand_made):
    rows = ex.compare_with_paper(*hand_made)
    # case a: ours (100 - 80) / 100, paper (100 - 90) / 100; same value on both rows
    assert rows[0]["energy_saving_pct"] == pytest.approx(20.0)
    assert rows[1]["energy_saving_pct"] == pytest.approx(20.0)
    assert rows[0]["paper_energy_saving_pct"] == pytest.approx(10.0)
    # case b: ours (200 - 50) / 200, paper (200 - 100) / 200
    assert rows[2]["energy_saving_pct"] == pytest.approx(75.0)
    assert rows[3]["paper_energy_saving_pct"] == pytest.approx(50.0)


def test_average_savings_two_ways(hand_made):
    summary = ex.savings_summary(ex.compare_with_paper(*hand_made))
    assert summary["mean_saving_pct"] == pytest.approx((20.0 + 75.0) / 2.0)
    assert summary["summed_saving_pct"] == pytest.approx(100.0 * (300.0 - 130.0) / 300.0)
    assert summary["paper_mean_saving_pct"] == pytest.approx((10.0 + 50.0) / 2.0)
    assert summary["paper_summed_saving_pct"] == pytest.approx(100.0 * (300.0 - 190.0) / 300.0)
    assert summary["n_cases"] == summary["paper_n_cases"] == summary["n_cases_total"] == 2
    assert [c["mission"] for c in summary["cases"]] == ["a", "b"]
    assert summary["paper_text_average_saving_pct"] == 13.81


def test_incomplete_run_has_no_saving_and_leaves_the_average(hand_made):
    ours, paper = hand_made
    ours[3]["completed"] = False
    rows = ex.compare_with_paper(ours, paper)
    assert rows[2]["energy_saving_pct"] is None and rows[3]["energy_saving_pct"] is None
    assert rows[3]["paper_energy_saving_pct"] == pytest.approx(50.0)
    summary = ex.savings_summary(rows)
    assert summary["n_cases"] == 1 and summary["paper_n_cases"] == 2
    assert summary["mean_saving_pct"] == pytest.approx(20.0)
    assert summary["summed_saving_pct"] == pytest.approx(20.0)


def test_rows_without_paper_counterpart(hand_made):
    ours, paper = hand_made
    ours.append(_row(0.3, 0.0, "a", "proposed", 10.0, time_s=None, xte=math.nan))
    rows = ex.compare_with_paper(ours, paper)
    extra = rows[-1]
    for key in ("paper_energy_J", "paper_travel_time_s", "paper_cross_track_m",
                "energy_diff_pct", "travel_time_diff_pct", "cross_track_diff_pct",
                "energy_saving_pct", "paper_energy_saving_pct"):
        assert extra[key] is None, key


def test_matching_ignores_float_noise_and_negative_zero(hand_made):
    ours, paper = hand_made
    for r in ours:
        r["current_x_mps"] = 0.1 + 1e-12
        r["current_y_mps"] = -0.0
    rows = ex.compare_with_paper(ours, paper)
    assert all(r["paper_energy_J"] is not None for r in rows)


def test_papers_own_table_gives_its_averages():
    paper = ex.load_paper_table()
    ours = [{**r, "completed": True} for r in paper]
    rows = ex.compare_with_paper(ours, paper)
    assert all(r["energy_diff_pct"] == 0.0 for r in rows)
    summary = ex.savings_summary(rows)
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


def test_table1_csv_rows_columns(hand_made):
    rows = ex.table1_csv_rows(ex.compare_with_paper(*hand_made))
    assert all(tuple(r) == ex.TABLE1_CSV_COLUMNS for r in rows)
    assert ex.TABLE1_CSV_COLUMNS[:7] == ex.PAPER_COLUMNS


# ---------------------------------------------------------------------- formatting
def test_markdown_and_text_tables(hand_made):
    ours, paper = hand_made
    ours.append(_row(0.3, 0.0, "a", "proposed", 10.0, time_s=None))
    rows = ex.compare_with_paper(ours, paper)
    md = ex.format_comparison_markdown(rows)
    table = [line for line in md.splitlines() if line.startswith("| [")]
    assert len(table) == 5 + 3  # 5 result rows, 3 saving rows
    assert table[0].split(" | ")[:6] == ["| [0.1, 0]", "a", "proposed", "80.0", "90.0", "-11.1"]
    assert "n/a" in table[4]
    assert "47.50 %" in md and "56.67 %" in md and "30.00 %" in md and "36.67 %" in md
    assert "13.81 %" in md
    text = ex.format_comparison_text(rows)
    assert "47.50 %" in text and "-11.1" in text and "|" not in text


# ---------------------------------------------------------------------- running
@pytest.fixture
def tiny_mission(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    return str(path)


def test_run_case_row(tiny_mission):
    row = ex.run_case(tiny_mission, "los", (0.02, -0.01),
                      settings=SimulationSettings(max_time_s=1.0))
    assert row["mission"] == "tiny" and row["method"] == "los"
    assert (row["current_x_mps"], row["current_y_mps"]) == (0.02, -0.01)
    assert row["steps"] == 10 and row["completed"] is False and row["travel_time_s"] is None
    assert row["energy_J"] > 0.0 and "result" not in row
    kept = ex.run_case(tiny_mission, "los", (0.02, -0.01), keep_result=True,
                       settings=SimulationSettings(max_time_s=1.0))
    assert isinstance(kept["result"], SimulationResult)
    assert kept["energy_J"] == row["energy_J"]


def test_run_table1_order_independent_of_jobs(tiny_mission):
    cases = ex.table1_cases(currents=[(0.02, 0.0), (0.0, -0.03)], missions=[tiny_mission],
                            figure_current=(0.0, -0.03))
    settings = SimulationSettings(max_time_s=1.0)
    calls = []

    def progress(done, total, case, wall):
        calls.append((done, total, case))
        assert wall >= 0.0

    serial = ex.run_table1(jobs=1, cases=cases, settings=settings)
    parallel = ex.run_table1(jobs=2, cases=cases, settings=settings, progress=progress)
    key = [(r["current_x_mps"], r["current_y_mps"], r["method"]) for r in parallel.rows]
    assert key == [(0.02, 0.0, "proposed"), (0.02, 0.0, "los"),
                   (0.0, -0.03, "proposed"), (0.0, -0.03, "los")]
    # same numbers whichever process ran a case (NaN cross-track compared as null)
    assert [json_text(r) for r in parallel.rows] == [json_text(r) for r in serial.rows]
    assert [c[0] for c in calls] == [1, 2, 3, 4] and {c[1] for c in calls} == {4}
    assert {c[2] for c in calls} == set(cases)
    # full results only for the figure current, keyed by mission name
    assert [c.current_xy for c in parallel.results] == [(0.0, -0.03), (0.0, -0.03)]
    figs = parallel.results_for("tiny", (0.0, -0.03))
    assert list(figs) == ["proposed", "los"]
    assert all(isinstance(r, SimulationResult) for r in figs.values())
    assert parallel.results_for("tiny", (0.02, 0.0)) == {}
    assert len(parallel.wall_time_s) == 4


def test_run_table1_rejects_bad_jobs():
    with pytest.raises(ValueError, match="jobs"):
        ex.run_table1(jobs=0, cases=[])


def test_default_jobs():
    assert 1 <= ex.default_jobs() <= 2
