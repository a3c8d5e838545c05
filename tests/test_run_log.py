"""The final state is in the log (issue 20, hostile 17).

``trajectory.csv`` had one row per control step: the state at the start of each step. The
state at which completion was decided was never written, so in every completed run the final
waypoint was 2.004-2.04 m away in the log, outside the 2 m acceptance radius. Now the last
row is that state; the metrics, computed from the control steps, are unchanged.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from auvpf import cli
from auvpf.controllers import ControllerSettings, make_controller
from auvpf.currents import ConstantCurrent
from auvpf.metrics import propulsion_energy, summarize
from auvpf.missions import make_mission
from auvpf.runlog import LOG_CSV_NAMES
from auvpf.simulation import SimulationSettings, simulate
from auvpf.vehicle import default_vehicle

V = default_vehicle()
WAYPOINTS = [[0, 0, 0], [3, 0, 0.5], [3, 3, 1]]


def _simulate(method="los", max_time_s=None, current=(0.02, -0.01)):
    mission = make_mission(WAYPOINTS, name="tiny", source="test")
    controller = make_controller(method, V, ControllerSettings().for_mission(mission))
    return simulate(V, mission, controller, ConstantCurrent(*current),
                    settings=SimulationSettings(max_time_s=max_time_s))


def test_the_final_state_of_a_completed_run_is_within_the_acceptance_radius():
    result = _simulate()
    assert result.completed
    traj, log = result.trajectory, result.log
    assert len(traj) == len(log) + 1 == result.steps + 1
    assert np.array_equal(traj[:-1], log)
    last = traj[-1]
    end = result.mission.waypoints[-1]
    gap_log = np.linalg.norm([log["x"][-1] - end[0], log["y"][-1] - end[1],
                              log["z"][-1] - end[2]])
    gap = np.linalg.norm([last["x"] - end[0], last["y"] - end[1], last["z"] - end[2]])
    radius = result.mission.acceptance_radius_m
    assert gap_log > radius >= gap  # the control steps alone never show the arrival
    assert last["t"] == result.travel_time_s == pytest.approx(result.steps * result.dt)
    assert (last["T1"], last["T2"], last["T3"], last["T4"]) == (0.0, 0.0, 0.0, 0.0)
    assert last["target"] == len(result.mission.waypoints) - 1
    assert (last["V_c_x"], last["V_c_y"]) == (0.02, -0.01)


def test_the_final_row_changes_no_metric():
    result = _simulate()
    summary = summarize(result)
    assert summary["steps"] == len(result.log)
    assert summary["energy_J"] == propulsion_energy(result.log, V.alpha, result.dt)
    # the zero thrusts of the final row add nothing: the CSV gives the same energy
    assert propulsion_energy(result.trajectory, V.alpha, result.dt) == \
        pytest.approx(summary["energy_J"], rel=1e-12)
    assert len(result.to_pandas()) == len(result.trajectory)


def test_a_timed_out_run_logs_the_state_at_the_time_limit():
    result = _simulate(max_time_s=1.0)
    assert result.termination == "timeout" and result.steps == 10
    assert len(result.trajectory) == 11 and result.trajectory["t"][-1] == pytest.approx(1.0)


def test_trajectory_csv_ends_with_the_final_state(tmp_path, capsys):
    mission = tmp_path / "tiny.yaml"
    mission.write_text("name: tiny\nwaypoints:\n" + "".join(f"  - {w}\n" for w in WAYPOINTS))
    out = tmp_path / "out"
    rc = cli.main(["run", "--mission", str(mission), "--method", "proposed", "--out", str(out),
                   "--max-time", "200", "--no-figures"])
    assert rc == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    with open(out / "trajectory.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == summary["steps"] + 1 == summary["trajectory_rows"]
    last = rows[-1]
    assert float(last[LOG_CSV_NAMES["t"]]) == summary["travel_time_s"]
    gap = np.linalg.norm([float(last[LOG_CSV_NAMES[c]]) - e
                          for c, e in zip(("x", "y", "z"), WAYPOINTS[-1], strict=True)])
    assert gap <= 2.0  # completion can be checked from the CSV
