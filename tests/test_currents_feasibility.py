"""Currents near the vehicle's limit (issue 17, item 6): refused before the dive, or ended
``cannot_make_headway`` after 60 s without headway instead of spinning to the time limit."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from auvpf import cli
from auvpf.controllers import ControllerSettings, make_controller
from auvpf.currents import ConstantCurrent
from auvpf.headway import MAX_CROSS_FRACTION, check_headway, headway_limit
from auvpf.inputs import InputError
from auvpf.missions import get_mission
from auvpf.setpoints import STABLE_SPEED_FRACTION
from auvpf.simulation import (
    FULL_THRUST_FRACTION,
    HEADWAY_MIN_M,
    HEADWAY_WINDOW_S,
    SimulationSettings,
    simulate,
)
from auvpf.vehicle import default_vehicle

VEHICLE = default_vehicle()
LAWNMOWER = get_mission("lawnmower")


def test_the_limit_is_the_directionally_stable_speed_or_the_thrust():
    limit, why = headway_limit(VEHICLE)
    stable = STABLE_SPEED_FRACTION * VEHICLE.directional_stability_speed
    assert limit == min(stable, VEHICLE.max_surge_speed) == stable  # DROP-Sphere: stability
    assert "directionally stable" in why


@pytest.mark.parametrize("factor, ok", [(0.99, True), (1.01, False)])
def test_a_cross_current_either_side_of_the_limit(factor, ok):
    limit = MAX_CROSS_FRACTION * headway_limit(VEHICLE)[0]
    current = ConstantCurrent(0.0, factor * limit)  # across the lawnmower's long legs
    if ok:
        check_headway(VEHICLE, LAWNMOWER.waypoints, current)
        return
    with pytest.raises(InputError) as info:
        check_headway(VEHICLE, LAWNMOWER.waypoints, current, source="--current")
    assert info.value.source == "--current" and info.value.field == "leg 1 (WP0 -> WP1)"
    assert f"{factor * limit:.3g} m/s across" in info.value.message
    assert f"at most {limit:.3g} m/s across a leg" in info.value.message


@pytest.mark.parametrize("factor, ok", [(0.99, True), (1.01, False)])
def test_a_head_current_either_side_of_the_limit(factor, ok):
    limit = headway_limit(VEHICLE)[0]
    # the lawnmower's second leg runs east: a current towards the west is a head current
    current = ConstantCurrent(0.0, -factor * limit)
    waypoints = LAWNMOWER.waypoints[1:3]
    if ok:
        check_headway(VEHICLE, waypoints, current)
    else:
        with pytest.raises(InputError, match="leg 1"):
            check_headway(VEHICLE, waypoints, current)


def test_the_paper_currents_pass():
    for vx, vy in ((0.0417, 0.0963), (0.0841, -0.1718), (-0.0342, -0.0678), (-0.0541, 0.1382)):
        for name in ("lawnmower", "inspection"):
            check_headway(VEHICLE, get_mission(name).waypoints, ConstantCurrent(vx, vy))


def test_the_cli_refuses_before_the_dive(tmp_path, capsys):
    out = tmp_path / "out"
    rc = cli.main(["run", "--mission", "lawnmower", "--method", "proposed", "--current",
                   "0,0.45", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists() and err.count("\n") == 1
    assert err.startswith("error: --current: leg 1 (WP0 -> WP1): the current 0.45 m/s"), err
    assert "--allow-infeasible" in err


#: What runs in a fresh interpreter: ``auvpf run`` refusing a mission before the dive, then
#: which of the package's modules were imported and which compiled kernels were loaded.
_REFUSE_AND_LOOK = """
import json, sys
from auvpf.cli import main
code = main(sys.argv[1:])
from numba.core.registry import CPUDispatcher
loaded = sorted(f"{name}.{attr}" for name, module in list(sys.modules.items())
                if name.startswith("auvpf") for attr, obj in vars(module).items()
                if isinstance(obj, CPUDispatcher) and obj.overloads)
print(json.dumps({"code": code, "modules": sorted(m for m in sys.modules
                                                  if m.startswith("auvpf")),
                  "loaded": loaded}))
"""


@pytest.mark.parametrize("mission, current, leg", [
    ("lawnmower", "0,0.45", "leg 1 (WP0 -> WP1)"),
    ("lawnmower", "0.45,0", "leg 2 (WP1 -> WP2)"),
    ("inspection", "0,0.45", "leg 1 (WP0 -> WP1)"),
    ("inspection", "0.45,0", "leg 2 (WP1 -> WP2)"),
])
def test_the_refusal_comes_before_the_controllers_and_any_compiled_kernel(tmp_path, mission,
                                                                          current, leg):
    # the check runs on light imports: nothing compiled is loaded, and the controllers, the
    # simulation and the plots (numba kernels by the hundred, matplotlib) are never imported
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(Path(cli.__file__).resolve().parents[1]), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run(
        [sys.executable, "-c", _REFUSE_AND_LOOK, "run", "--mission", mission, "--method",
         "proposed", "--current", current, "--out", str(out)],
        capture_output=True, text=True, env=env, timeout=120)
    report = json.loads(done.stdout.splitlines()[-1])
    assert report["code"] == 2 and not out.exists(), done.stderr
    assert done.stderr.count("\n") == 1
    assert done.stderr.startswith(f"error: --current: {leg}: the current 0.45 m/s")
    assert done.stderr.rstrip().endswith("--allow-infeasible flies it anyway")
    assert report["loaded"] == []
    heavy = {"auvpf.controllers", "auvpf.simulation", "auvpf.mpc", "auvpf.planning",
             "auvpf.plots", "auvpf.metrics"}
    assert heavy.isdisjoint(report["modules"]), report["modules"]
    assert "auvpf.headway" in report["modules"]


def test_the_program_refuses_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "auvpf", "run", "--mission", "lawnmower", "--method", "los",
         "--current", "0,0.45", "--out", str(out)],
        capture_output=True, text=True, timeout=120,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(
            [str(Path(cli.__file__).resolve().parents[1]), os.environ.get("PYTHONPATH", "")])})
    assert done.returncode == 2 and done.stdout == "" and not out.exists()
    assert done.stderr.startswith("error: --current: leg 1 (WP0 -> WP1): "), done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr


@pytest.mark.slow
def test_a_run_without_headway_ends_after_the_window():
    controller = make_controller("los", VEHICLE, ControllerSettings().for_mission(LAWNMOWER))
    result = simulate(VEHICLE, LAWNMOWER, controller, ConstantCurrent(0.0, 0.45),
                      headway_window_s=HEADWAY_WINDOW_S)
    assert result.termination == "cannot_make_headway" and not result.completed
    log = result.log
    target = log["target"][-1]
    wp = LAWNMOWER.waypoints[target]
    d = np.linalg.norm(np.column_stack([log["x"], log["y"], log["z"]]) - wp, axis=1)
    d = d[log["target"] == target]
    t = log["t"][log["target"] == target]
    # the closest approach last improved by HEADWAY_MIN_M about HEADWAY_WINDOW_S before the end
    best, best_t = math.inf, t[0]
    for di, ti in zip(d, t, strict=True):
        if di < best - HEADWAY_MIN_M:
            best, best_t = di, ti
    assert HEADWAY_WINDOW_S <= t[-1] + result.dt - best_t <= HEADWAY_WINDOW_S + 2 * result.dt
    assert t[-1] < 600.0  # not the hour of the time limit
    # with both watches off the same run goes on to the time limit
    controller.reset()
    longer = simulate(VEHICLE, LAWNMOWER, controller, ConstantCurrent(0.0, 0.45),
                      settings=SimulationSettings(max_time_s=400.0), saturated_window_s=None)
    assert longer.termination == "timeout"


def _stalled_at_full_thrust(result) -> np.ndarray:
    """Seconds at full thrust on T1 and T2 since the last headway, after each logged step,
    recomputed from the log: headway is coming HEADWAY_MIN_M closer to the target than ever
    on this leg (a new target counts as headway)."""
    log, wps = result.log, result.mission.waypoints
    full = FULL_THRUST_FRACTION * VEHICLE.T_max
    stalled = np.zeros(len(log))
    best, target, count = math.inf, -1, 0
    for k, row in enumerate(log):
        if row["target"] != target:
            best, target = math.inf, row["target"]
        d = math.dist((row["x"], row["y"], row["z"]), wps[target])
        if d < best - HEADWAY_MIN_M:
            best, count = d, 0
        if abs(row["T1"]) >= full and abs(row["T2"]) >= full:
            count += 1
        stalled[k] = count * result.dt
    return stalled


CROSS = ConstantCurrent(0.0, 0.5)  # across the lawnmower's long legs, below 2 T_max / X_u


def test_saturated_without_headway_ends_the_run_by_default():
    # the Python API's default (and so sweeps, studies and Table I): no run spends more than
    # HEADWAY_WINDOW_S at full thrust on both horizontal thrusters without making headway
    controller = make_controller("los", VEHICLE, ControllerSettings().for_mission(LAWNMOWER))
    result = simulate(VEHICLE, LAWNMOWER, controller, CROSS,
                      settings=SimulationSettings(max_time_s=400.0))
    assert result.termination == "cannot_make_headway" and not result.completed
    assert math.isnan(result.travel_time_s)
    stalled = _stalled_at_full_thrust(result)
    assert stalled.max() == pytest.approx(HEADWAY_WINDOW_S) == stalled[-1]
    assert len(result.log) * result.dt < 400.0 - 100.0  # well before the time limit
    # switched off, the same run spins on at full thrust to the time limit
    controller.reset()
    longer = simulate(VEHICLE, LAWNMOWER, controller, CROSS,
                      settings=SimulationSettings(max_time_s=400.0), saturated_window_s=None)
    assert longer.termination == "timeout"
    assert _stalled_at_full_thrust(longer).max() > 2 * HEADWAY_WINDOW_S
    # up to the end of the short run the two runs are the same: the watch only reads
    n = len(result.log)
    assert result.log.tobytes() == longer.log[:n].tobytes()


def test_the_saturation_watch_leaves_a_normal_run_alone():
    inspection = get_mission("inspection")
    current = ConstantCurrent(0.0841, -0.1718)  # the strongest of the paper's currents
    runs = []
    for window in (HEADWAY_WINDOW_S, None):
        controller = make_controller("los", VEHICLE, ControllerSettings().for_mission(inspection))
        runs.append(simulate(VEHICLE, inspection, controller, current,
                             saturated_window_s=window))
    watched, free = runs
    assert watched.completed and watched.termination == "completed"
    assert watched.log.tobytes() == free.log.tobytes()
    assert watched.travel_time_s == free.travel_time_s


def test_a_sweep_records_the_run_that_cannot_make_headway(tmp_path, capsys):
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({"missions": ["lawnmower"], "methods": ["los"],
                                    "currents": [[0.0, 0.5]], "max_time_s": 400}))
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--jobs", "1"]) == 0
    capsys.readouterr()
    row = pq.read_table(out / "results.parquet").to_pylist()[0]
    assert row["termination"] == "cannot_make_headway" and row["completed"] is False
    assert row["travel_time_s"] is None and row["waypoints_reached"] == 0
    # the same run as through the API: ended by the watch, far from the 4000 steps of 400 s
    controller = make_controller("los", VEHICLE, ControllerSettings().for_mission(LAWNMOWER))
    api = simulate(VEHICLE, LAWNMOWER, controller, CROSS,
                   settings=SimulationSettings(max_time_s=400.0))
    assert row["steps"] == len(api.log) < 3000


@pytest.mark.slow
def test_allow_infeasible_flies_and_exits_3(tmp_path, capsys):
    out = tmp_path / "out"
    rc = cli.main(["run", "--mission", "lawnmower", "--method", "los", "--current", "0,0.45",
                   "--allow-infeasible", "--out", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 3, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and summary["termination"] == "cannot_make_headway"
    assert "came no closer than 0.1 m" in err
