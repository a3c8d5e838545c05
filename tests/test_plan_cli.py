"""``auvpf plan`` and ``auvpf run --schedule / --start-time S`` end to end (auvpf.cli).

Plans are made on a 300 m line through a small tidal field (a second or two each); the
scheduled run flies a 40 m line (marked slow).
"""

from __future__ import annotations

import csv
import json
import os

import numpy as np
import pytest

from auvpf import cli
from auvpf.currents import TidalCurrent, write_sample_netcdf
from auvpf.planning import DEPARTURE_COLUMNS, SCHEDULE_COLUMNS

TIDE = """kind: tidal
mean_mps: [0.0, 0.0, 0.0]
constituents:
  - amplitude_mps: [0.25, 0.02, 0.0]
    period_s: 44714.0
    phase_deg: 0.0
"""
VEHICLE = "name: hotel\nhotel_load_W: 10.0\n"


def _mission(path, length=300.0, name="line"):
    path.write_text(f"name: {name}\nwaypoints:\n  - [0, 0, 5]\n  - [{length}, 0, 5]\n"
                    f"origin: [48.0, -4.0]\n")
    return str(path)


@pytest.fixture()
def inputs(tmp_path):
    (tmp_path / "tide.yaml").write_text(TIDE)
    (tmp_path / "vehicle.yaml").write_text(VEHICLE)
    return {"mission": _mission(tmp_path / "line.yaml"), "field": str(tmp_path / "tide.yaml"),
            "vehicle": str(tmp_path / "vehicle.yaml"), "dir": tmp_path}


def _plan(inputs, out, *extra):
    return cli.main(["plan", "--mission", inputs["mission"], "--current-field", inputs["field"],
                     "--vehicle", inputs["vehicle"], "--out", str(out), *extra])


def _error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("planning")]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    return lines[0]


def test_plan_writes_its_outputs(inputs, tmp_path, capsys):
    out = tmp_path / "plan"
    assert _plan(inputs, out, "--depart-between", "0,20000") == 0
    assert sorted(os.listdir(out)) == sorted(cli.PLAN_OUTPUTS)
    plan = json.loads((out / "plan.json").read_text())
    for key in ("departure_s", "arrival_s", "predicted_energy_J", "predicted_hotel_energy_J",
                "predicted_total_energy_J", "grid"):
        assert key in plan
    assert plan["predicted_total_energy_J"] == pytest.approx(
        plan["predicted_energy_J"] + plan["predicted_hotel_energy_J"])
    assert plan["predicted_hotel_energy_J"] == pytest.approx(
        10.0 * (plan["arrival_s"] - plan["departure_s"]))
    with open(out / "departures.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == DEPARTURE_COLUMNS
    energies = [float(r["predicted_total_energy_J"]) for r in rows]
    best = rows[int(np.argmin(energies))]
    assert float(best["departure_s"]) == plan["departure_s"]
    assert float(rows[0]["departure_s"]) == 0.0 and float(rows[-1]["departure_s"]) <= 20000.0
    with open(out / "schedule.csv") as fh:
        schedule = list(csv.DictReader(fh))
    assert tuple(schedule[0]) == SCHEDULE_COLUMNS
    assert float(schedule[-1]["s_m"]) == pytest.approx(300.0)
    assert float(schedule[-1]["energy_J"]) == pytest.approx(plan["predicted_total_energy_J"])
    # the flood (t = 0, 44714 s) is cheaper than the ebb (t = 22357 s)
    assert plan["departure_s"] < 4000.0
    text = capsys.readouterr()
    assert "predicted" in text.out
    assert "planning: " in text.err  # plain progress lines when stderr is not a terminal


@pytest.mark.parametrize(("window", "what"), [("100,100", "empty"), ("500,100", "reversed"),
                                               ("100", "T1,T2"), ("2024-01-01T00:00,5", "seconds")])
def test_bad_windows_are_refused(inputs, tmp_path, capsys, window, what):
    out = tmp_path / "plan"
    assert _plan(inputs, out, f"--depart-between={window}") == 2
    line = _error_line(capsys)
    assert "--depart-between" in line and what in line
    assert not out.exists()


def test_window_outside_the_forecast_is_refused(inputs, tmp_path, capsys):
    nc = tmp_path / "tide.nc"
    field = TidalCurrent((0.0, 0.0, 0.0), [((0.25, 0.0, 0.0), 44714.0, 0.0)])
    write_sample_netcdf(nc, field, (48.0, -4.0), x_m=[-50.0, 350.0], y_m=[-50.0, 50.0],
                        depth_m=(0.0, 30.0), times_s=np.arange(0.0, 7201.0, 600.0),
                        start_time="2024-05-01T00:00:00")
    out = tmp_path / "plan"
    argv = ["plan", "--mission", inputs["mission"], "--current-field", str(nc), "--vehicle",
            inputs["vehicle"], "--out", str(out)]
    assert cli.main([*argv, "--depart-between",
                     "2024-05-01T01:00:00Z,2024-05-01T03:00:00Z"]) == 2
    line = _error_line(capsys)
    assert "outside the forecast" in line
    assert not out.exists()
    # inside it, ISO 8601 times are accepted and the plan says when in UTC
    assert cli.main([*argv, "--depart-between",
                     "2024-05-01T00:00:00Z,2024-05-01T00:30:00Z"]) == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["departure_time"].startswith("2024-05-01T00:")


def test_infeasible_arrival_gives_the_earliest(inputs, tmp_path, capsys):
    out = tmp_path / "plan"
    assert _plan(inputs, out, "--depart-between", "22000,22400", "--arrive-by", "22500") == 2
    line = _error_line(capsys)
    assert "--arrive-by" in line and "earliest possible arrival is" in line
    earliest = float(line.split("earliest possible arrival is ")[1].split()[0])
    assert earliest > 22500.0
    assert not out.exists()
    assert _plan(inputs, out, "--depart-between", "22000,22400", "--arrive-by",
                 f"{earliest + 120:.1f}") == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["arrival_s"] <= earliest + 120.0 + 30.0


def test_schedule_for_another_mission_is_refused(inputs, tmp_path, capsys):
    out = tmp_path / "plan"
    assert _plan(inputs, out, "--depart-between", "0,3600") == 0
    capsys.readouterr()
    other = _mission(tmp_path / "other.yaml", length=250.0, name="other")
    run_out = tmp_path / "run"
    assert cli.main(["run", "--mission", other, "--method", "proposed", "--current-field",
                     inputs["field"], "--schedule", str(out / "schedule.csv"),
                     "--out", str(run_out)]) == 2
    line = _error_line(capsys)
    assert "--schedule" in line and "mission" in line and "'line'" in line
    assert not run_out.exists()
    # eco does not fly schedules, and the departure is the plan's
    for extra in (["--method", "eco"], ["--method", "proposed", "--start-time", "10"]):
        assert cli.main(["run", "--mission", inputs["mission"], *extra, "--current-field",
                         inputs["field"], "--schedule", str(out / "schedule.csv"),
                         "--out", str(run_out)]) == 2
        _error_line(capsys)
        assert not run_out.exists()


def test_start_time_in_seconds_reads_the_field_later(inputs, tmp_path, capsys):
    out = tmp_path / "run"
    rc = cli.main(["run", "--mission", inputs["mission"], "--method", "proposed",
                   "--current-field", inputs["field"], "--start-time", "11178.5",
                   "--max-time", "0.3", "--out", str(out), "--no-figures"])
    assert rc == cli.EXIT_INCOMPLETE
    summary = json.loads((out / "summary.json").read_text())
    assert summary["start_time_s"] == 11178.5
    with open(out / "trajectory.csv") as fh:
        first = next(csv.DictReader(fh))
    expected = TidalCurrent((0.0, 0.0, 0.0), [((0.25, 0.02, 0.0), 44714.0, 0.0)]).velocity(
        np.zeros(3), 11178.5)
    assert float(first["V_c_x_mps"]) == pytest.approx(expected[0], abs=1e-12)
    assert float(first["V_c_y_mps"]) == pytest.approx(expected[1], abs=1e-12)


def test_start_time_needs_a_field(inputs, tmp_path, capsys):
    assert cli.main(["run", "--mission", inputs["mission"], "--method", "proposed",
                     "--start-time", "100", "--out", str(tmp_path / "run")]) == 2
    assert "--start-time" in _error_line(capsys)


@pytest.mark.slow
def test_scheduled_run_reports_predicted_next_to_flown(tmp_path, capsys):
    (tmp_path / "tide.yaml").write_text(TIDE)
    (tmp_path / "vehicle.yaml").write_text(VEHICLE)
    mission = _mission(tmp_path / "short.yaml", length=40.0, name="short")
    plan_dir = tmp_path / "plan"
    assert cli.main(["plan", "--mission", mission, "--current-field",
                     str(tmp_path / "tide.yaml"), "--vehicle", str(tmp_path / "vehicle.yaml"),
                     "--depart-between", "0,3000", "--out", str(plan_dir)]) == 0
    plan = json.loads((plan_dir / "plan.json").read_text())
    out = tmp_path / "run"
    assert cli.main(["run", "--mission", mission, "--method", "proposed", "--current-field",
                     str(tmp_path / "tide.yaml"), "--vehicle", str(tmp_path / "vehicle.yaml"),
                     "--schedule", str(plan_dir / "schedule.csv"), "--out", str(out),
                     "--no-figures"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"]
    assert summary["start_time_s"] == plan["departure_s"]
    assert summary["predicted_total_energy_J"] == plan["predicted_total_energy_J"]
    assert summary["plan"]["departure_s"] == plan["departure_s"]
    ratio = summary["predicted_over_flown_total_energy"]
    assert ratio == pytest.approx(plan["predicted_total_energy_J"] / summary["total_energy_J"])
    # a 40 m leg is mostly the start-up from rest: the prediction is within 25 % here
    assert 0.75 < ratio < 1.25
    with open(out / "trajectory.csv") as fh:
        rows = list(csv.DictReader(fh))
    # every step flies one of the schedule's horizontal relative speeds
    th = np.array([float(r["theta_s_rad"]) for r in rows])
    v_uw = np.cos(th) * np.array([float(r["u_r_s_mps"]) for r in rows]) \
        + np.sin(th) * np.array([float(r["w_r_s_mps"]) for r in rows])
    with open(plan_dir / "schedule.csv") as fh:
        speeds = np.array([float(r["relative_speed_mps"]) for r in csv.DictReader(fh)])
    assert np.all(np.min(np.abs(v_uw[:, None] - speeds[None, :]), axis=1) < 1e-9)


def test_malformed_schedule_is_refused(inputs, tmp_path, capsys):
    out = tmp_path / "plan"
    assert _plan(inputs, out, "--depart-between", "0,600") == 0
    capsys.readouterr()
    text = (out / "schedule.csv").read_text()
    for bad, what in ((text.replace("relative_speed_mps", "speed"), "relative_speed_mps"),
                      (text.splitlines()[0] + "\n", "at least 2 rows")):
        (out / "schedule.csv").write_text(bad)
        run_out = tmp_path / "run"
        assert cli.main(["run", "--mission", inputs["mission"], "--method", "proposed",
                         "--current-field", inputs["field"], "--schedule",
                         str(out / "schedule.csv"), "--out", str(run_out)]) == 2
        line = _error_line(capsys)
        assert "--schedule" in line and what in line
        assert not run_out.exists()
    (out / "plan.json").unlink()
    (out / "schedule.csv").write_text(text)
    assert cli.main(["run", "--mission", inputs["mission"], "--method", "proposed",
                     "--current-field", inputs["field"], "--schedule", str(out / "schedule.csv"),
                     "--out", str(tmp_path / "run")]) == 2
    assert "plan.json" in _error_line(capsys)
