"""The navigation filter in the loop: how well it knows where it is and what the current is.

Flies the proposed method on both missions with the typical sensor suite and the filter's
current estimate (``--current-knowledge filter``, sensor-noise seed 0 as ``auvpf run`` uses),
in a constant 0.1 m/s current and in the M2 tide of ``examples/tide.yaml``, and prints the
position error and the current estimate's error (whole run, and from 120 s on). Run from the
repository's root (about a minute per case):

    python examples/navigation_filter.py
"""

import math
from pathlib import Path

import numpy as np

from auvpf.controllers import make_controller
from auvpf.currents import ConstantCurrent, load_current_field
from auvpf.missions import get_mission
from auvpf.navigation import FilterNavigation
from auvpf.sensors import load_sensor_suite
from auvpf.simulation import SimulationSettings, simulate
from auvpf.vehicle import default_vehicle

TIDE = Path(__file__).resolve().parent / "tide.yaml"
vehicle = default_vehicle()
suite = load_sensor_suite("typical")
for mission_name in ("lawnmower", "inspection"):
    for label, current in (("0.1 m/s north", ConstantCurrent(0.1, 0.0)),
                           ("M2 tide", load_current_field(str(TIDE)))):
        mission = get_mission(mission_name)
        nav = FilterNavigation(suite, mission.waypoints[0], 0.1, seed=0)
        controller = make_controller("proposed", vehicle, mission=mission)
        result = simulate(vehicle, mission, controller, current,
                          settings=SimulationSettings(current_knowledge="filter"),
                          navigation=nav)
        est, log = result.navigation, result.log
        position = np.sqrt((est["x_hat"] - log["x"]) ** 2 + (est["y_hat"] - log["y"]) ** 2
                           + (est["z_hat"] - log["z"]) ** 2)
        current_error = np.hypot(est["V_c_x_hat"] - log["V_c_x"],
                                 est["V_c_y_hat"] - log["V_c_y"])
        late = log["t"] >= 120.0
        print(f"{mission_name:<10} {label:<14} {result.termination}: position RMS "
              f"{math.sqrt(np.mean(position ** 2)):.3f} m (max {position.max():.3f} m); "
              f"current error RMS {100 * math.sqrt(np.mean(current_error ** 2)):.2f} cm/s, "
              f"after 120 s max {100 * current_error[late].max():.2f} cm/s, RMS "
              f"{100 * math.sqrt(np.mean(current_error[late] ** 2)):.2f} cm/s")
