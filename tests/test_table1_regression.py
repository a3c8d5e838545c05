"""Regression: all 20 cells of Table I against the numbers stored before the speed work.

``tests/data/reference_table1.csv`` is the ``table1.csv`` written by ``auvpf table1`` at the
commit before the compiled box-QP, the QP warm starts and the compiled controller step (the
MPCs were then solved by DAQP from a cold start). Those changes must not move any energy,
travel time or cross-track error by more than 0.5 % (measured: below 0.02 %).
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

import auvpf.experiments as ex
from auvpf.experiments import run_table1

pytestmark = pytest.mark.slow  # closed-loop runs of whole missions

REFERENCE = Path(__file__).parent / "data" / "reference_table1.csv"
RTOL = 0.005


ROOT = Path(__file__).resolve().parents[1]


def _readme_tool():
    import importlib.util

    spec = importlib.util.spec_from_file_location("readme_table1",
                                                  ROOT / "tools" / "readme_table1.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_table1_matches_the_reference_and_the_readme():
    """The paper's 20 cells against the reference (0.5 %), and the README's Table I block,
    eco's rows included, exactly as this code writes it (``tools/readme_table1.py``); then
    eco's targets on the same runs (:func:`_check_eco_targets`)."""
    ref = list(csv.DictReader(REFERENCE.open()))
    run = run_table1(jobs=2, cases=ex.table1_cases(methods=ex.TABLE1_ALL_METHODS))
    _check_eco_targets(run.rows)
    compared = ex.compare_with_paper(run.cases, run.rows, ex.load_paper_table())
    table = ex.format_comparison_markdown(compared, ex.savings_summary(run.cases, compared))
    tool = _readme_tool()
    assert tool.readme_block((ROOT / "README.md").read_text("utf-8")) == \
        tool.readme_form(table), "README's Table I is stale: python tools/readme_table1.py"
    rows = [r for r in run.rows if r["method"] in ex.TABLE1_METHODS]
    assert len(rows) == len(ref) == 20
    for r, got in zip(ref, rows, strict=True):
        assert (got["mission"], got["method"]) == (r["mission"], r["method"])
        assert got["current_x_mps"] == pytest.approx(float(r["current_x_mps"]))
        assert got["current_y_mps"] == pytest.approx(float(r["current_y_mps"]))
        assert got["completed"] is True
        for key in ("energy_J", "travel_time_s", "cross_track_m"):
            assert got[key] == pytest.approx(float(r[key]), rel=RTOL), \
                (r["mission"], r["method"], r["current_x_mps"], r["current_y_mps"], key)


def _check_eco_targets(rows):
    """Eco against proposed on the ten cases of Table I: summed energy at most 0.8x; per case
    less energy, every waypoint, 3D cross-track at most 0.5 m, travel time at most 1.25x
    (measured: 0.775, 0.404 m, 1.032). (Checked on the Table I run, which flies both methods
    on these cases; it was a test of its own that flew them again.)"""
    by_case = {(r["mission"], r["current_x_mps"], r["current_y_mps"], r["method"]): r
               for r in rows if r["method"] in ("proposed", "eco")}
    keys = {k[:3] for k in by_case}
    assert len(keys) == 10 and len(by_case) == 20
    total = {meth: sum(by_case[(*k, meth)]["energy_J"] for k in keys)
             for meth in ("proposed", "eco")}
    assert total["eco"] <= 0.8 * total["proposed"]
    for k in keys:
        eco, prop = by_case[(*k, "eco")], by_case[(*k, "proposed")]
        assert eco["completed"] and eco["missed_waypoints"] == 0, k
        assert eco["energy_J"] < prop["energy_J"], k
        assert eco["cross_track_m"] <= 0.5, k
        assert eco["travel_time_s"] <= 1.25 * prop["travel_time_s"], k
