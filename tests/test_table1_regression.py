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

from auvpf.experiments import run_table1

pytestmark = pytest.mark.slow  # closed-loop runs of whole missions

REFERENCE = Path(__file__).parent / "data" / "reference_table1.csv"
RTOL = 0.005


def test_table1_matches_the_reference_before_the_speed_work():
    ref = list(csv.DictReader(REFERENCE.open()))
    rows = run_table1(jobs=2).rows
    assert len(rows) == len(ref) == 20
    for r, got in zip(ref, rows, strict=True):
        assert (got["mission"], got["method"]) == (r["mission"], r["method"])
        assert got["current_x_mps"] == pytest.approx(float(r["current_x_mps"]))
        assert got["current_y_mps"] == pytest.approx(float(r["current_y_mps"]))
        assert got["completed"] is True
        for key in ("energy_J", "travel_time_s", "cross_track_m"):
            assert got[key] == pytest.approx(float(r[key]), rel=RTOL), \
                (r["mission"], r["method"], r["current_x_mps"], r["current_y_mps"], key)
