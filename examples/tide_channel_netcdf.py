"""Write the tide channel's M2 current (examples/tide_channel_m2.yaml) as a NetCDF forecast.

The file is CMEMS-like (uo/vo, CF standard names, ``seconds since`` times): the YAML field
sampled every 10 min over two M2 periods from 2024-05-01T00:00:00Z on a small grid around the
channel mission (examples/tide_channel.yaml, origin 48.38 N, 4.49 W). Plan through it with ISO
8601 times::

    python examples/tide_channel_netcdf.py results/tide_channel_m2.nc
    auvpf plan --mission examples/tide_channel.yaml --current-field results/tide_channel_m2.nc \
        --vehicle examples/tide_channel_vehicle.yaml \
        --depart-between 2024-05-01T00:00:00Z,2024-05-01T12:25:14Z --out results/plan_nc

``--convergence`` instead prints the plan's energy against the DP's resolution (the table in
``auvpf.planning`` and docs/planning.md).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from auvpf.currents import load_current_field, write_sample_netcdf
from auvpf.missions import resolve_mission
from auvpf.planning import M2_PERIOD_S, PlanGrid, plan_transit
from auvpf.vehicle import load_vehicle

HERE = os.path.dirname(os.path.abspath(__file__))
START = "2024-05-01T00:00:00"
#: Grids of the convergence table: (ds m, dt s, dV m/s).
GRIDS = ((40.0, 60.0, 0.01), (20.0, 30.0, 0.005), (10.0, 15.0, 0.0025))


def write_forecast(path: str) -> None:
    """Sample the YAML field onto the grid and write it to ``path``."""
    field = load_current_field(os.path.join(HERE, "tide_channel_m2.yaml"))
    mission = resolve_mission(os.path.join(HERE, "tide_channel.yaml"))
    write_sample_netcdf(path, field, mission.origin, x_m=np.linspace(-200.0, 2600.0, 3),
                        y_m=np.linspace(-200.0, 600.0, 3), depth_m=(0.494, 25.0),
                        times_s=np.arange(0.0, 2.0 * M2_PERIOD_S + 600.0, 600.0),
                        start_time=START)


def convergence() -> None:
    """Print the plan's departure and energy on each grid of :data:`GRIDS`."""
    field = load_current_field(os.path.join(HERE, "tide_channel_m2.yaml"))
    mission = resolve_mission(os.path.join(HERE, "tide_channel.yaml"))
    vehicle = load_vehicle(os.path.join(HERE, "tide_channel_vehicle.yaml"))
    print("| ds (m) | dt (s) | dV (m/s) | departure (s) | total energy (J) | planning (s) |")
    print("|---|---|---|---|---|---|")
    for ds, dt, dv in GRIDS:
        started = time.perf_counter()
        plan = plan_transit(vehicle, mission, field, (0.0, M2_PERIOD_S),
                            grid=PlanGrid(ds, dt, dv))
        print(f"| {ds:g} | {dt:g} | {dv:g} | {plan.departure_s:.0f} | "
              f"{plan.predicted_total_energy_J:.1f} | {time.perf_counter() - started:.1f} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", nargs="?", default=os.path.join("results",
                                                                "tide_channel_m2.nc"))
    parser.add_argument("--convergence", action="store_true")
    args = parser.parse_args(argv)
    if args.convergence:
        convergence()
        return 0
    folder = os.path.dirname(os.path.abspath(args.path))
    os.makedirs(folder, exist_ok=True)
    write_forecast(args.path)
    print(f"wrote {args.path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
