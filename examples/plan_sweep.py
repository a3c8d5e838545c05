"""When does planning pay? The planner's own model over a few channels and tides.

Each row plans a straight channel at 5 m depth (2, 4, 8 or 15 km), departures over one M2
period (0..44714 s), transits up to two M2 periods long, with the default grid, and prints the
best/worst departure ratio and the plan against the same model flown by eq. 9 alone from the
best departure (``Plan.predicted_myopic_total_energy_J``). The tides run along the channel,
``v = -0.02 + a(x) cos(2 pi (t - lag(x)) / T_M2)`` m/s:

* ``uniform``: ``a = 0.30`` m/s, in phase everywhere;
* ``narrows``: ``a = 0.40`` m/s in the middle third of the path, 0.15 m/s elsewhere;
* ``wave``: ``a = 0.30`` m/s, its phase travelling up the channel at 5 m/s.

The vehicle is DROP-Sphere with the 10 W hotel load of examples/tide_channel_vehicle.yaml,
and without it (0 W, the paper's)::

    python examples/plan_sweep.py uniform narrows wave
"""

from __future__ import annotations

import dataclasses
import os
import sys
import tempfile
import time

import numpy as np

from auvpf.currents import GriddedCurrent, TangentPlane, field_from_spec, make_grid_arrays
from auvpf.missions import resolve_mission
from auvpf.planning import M2_PERIOD_S, plan_transit
from auvpf.vehicle import load_vehicle

HERE = os.path.dirname(os.path.abspath(__file__))
ORIGIN = (48.38, -4.49)
LENGTHS_M = (2000.0, 4000.0, 8000.0, 15000.0)
WAVE_SPEED_MPS = 5.0


def channel(length_m: float, folder: str):
    """A straight mission of ``length_m`` north at 5 m depth."""
    path = os.path.join(folder, f"channel_{length_m:.0f}.yaml")
    with open(path, "w", encoding="utf-8") as f:
        f.write(f"name: channel_{length_m:.0f}\nwaypoints:\n  - [0, 0, 5]\n"
                f"  - [{length_m:g}, 0, 5]\nacceptance_radius_m: 2.0\nlookahead_m: 2.0\n"
                f"origin: [{ORIGIN[0]}, {ORIGIN[1]}]\n")
    return resolve_mission(path)


def gridded_tide(length_m: float, amplitude, lag) -> GriddedCurrent:
    """An along-channel M2 tide of amplitude ``amplitude(x)`` (m/s), lagging ``lag(x)`` (s)."""
    x = np.linspace(-200.0, length_m + 200.0, 121)
    y, z = np.array([-300.0, 300.0]), np.array([0.494, 25.0])
    t = np.arange(0.0, 3.0 * M2_PERIOD_S, 300.0)
    north = -0.02 + amplitude(x)[None, :] * np.cos(
        2.0 * np.pi * (t[:, None] - lag(x)[None, :]) / M2_PERIOD_S)
    vel = np.zeros((len(t), len(z), len(x), len(y), 3))
    vel[..., 0] = north[:, None, :, None]
    return GriddedCurrent(make_grid_arrays(x, y, z, t, vel), TangentPlane(*ORIGIN))


def tide(kind: str, length_m: float):
    """The field of one row."""
    if kind == "uniform":
        return field_from_spec({"kind": "tidal", "mean_mps": [-0.02, 0.0, 0.0],
                                "constituents": [{"amplitude_mps": [0.30, 0.0, 0.0],
                                                  "period_s": M2_PERIOD_S,
                                                  "phase_deg": 0.0}]})
    if kind == "narrows":
        return gridded_tide(length_m, lambda x: np.where(
            (x > length_m / 3.0) & (x < 2.0 * length_m / 3.0), 0.40, 0.15),
            lambda x: 0.0 * x)
    return gridded_tide(length_m, lambda x: 0.30 + 0.0 * x, lambda x: x / WAVE_SPEED_MPS)


def main(argv=None) -> int:
    kinds = sys.argv[1:] if argv is None else argv
    with_hotel = load_vehicle(os.path.join(HERE, "tide_channel_vehicle.yaml"))
    vehicles = (with_hotel, dataclasses.replace(with_hotel, hotel_load_W=0.0))
    print("| tide | L (km) | hotel (W) | best departure (s) | transit (h) | best / worst | "
          "plan (J) | myopic eq. 9 (J) | plan / myopic | planning (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for length in LENGTHS_M:
            mission = channel(length, folder)
            for vehicle in vehicles:
                for kind in kinds:
                    started = time.perf_counter()
                    plan = plan_transit(vehicle, mission, tide(kind, length),
                                        (0.0, M2_PERIOD_S), horizon_s=2.0 * M2_PERIOD_S)
                    e = plan.departures["predicted_total_energy_J"]
                    e = e[np.isfinite(e)]
                    ratio = plan.predicted_total_energy_J / plan.predicted_myopic_total_energy_J
                    print(f"| {kind} | {length / 1000:g} | {vehicle.hotel_load_W:g} | "
                          f"{plan.departure_s:.0f} | "
                          f"{(plan.arrival_s - plan.departure_s) / 3600:.2f} | "
                          f"{100 * e.min() / e.max():.1f} % | "
                          f"{plan.predicted_total_energy_J:.0f} | "
                          f"{plan.predicted_myopic_total_energy_J:.0f} | "
                          f"{ratio:.4f} | "
                          f"{time.perf_counter() - started:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
