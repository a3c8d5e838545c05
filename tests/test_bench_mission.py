"""The benchmarks build their controllers for the mission they fly (its LOS lookahead)."""

from __future__ import annotations

import numpy as np

from auvpf.bench.navigation import time_control_with_filter
from auvpf.bench.timing import time_controller_steps
from auvpf.controllers import make_controller
from auvpf.currents import ConstantCurrent
from auvpf.missions import make_mission
from auvpf.simulation import SimulationSettings, simulate
from auvpf.vehicle import default_vehicle


def _run():
    vehicle = default_vehicle()
    mission = make_mission([[0, 0, 0], [25, 0, 2], [25, 20, 2]], lookahead_m=6.0)
    current = ConstantCurrent(0.1, 0.05)
    result = simulate(vehicle, mission, make_controller("proposed", vehicle, mission=mission),
                      current, settings=SimulationSettings(max_time_s=40.0))
    return vehicle, result, current


def test_the_replay_uses_the_missions_lookahead():
    vehicle, result, current = _run()
    timing = time_controller_steps(vehicle, result, current)
    # a controller with the default 2 m lookahead would not make the closed loop's decisions
    assert timing["replay_max_thrust_diff_N"] == 0.0
    assert timing["n"] == len(result.log)


def test_the_filter_bench_runs_on_a_mission_with_its_own_lookahead():
    vehicle, result, _current = _run()
    out = time_control_with_filter(vehicle, result, warmup_steps=5)
    assert out["n"] == len(result.log) and np.isfinite(out["median"])
