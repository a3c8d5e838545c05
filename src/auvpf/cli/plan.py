"""``auvpf plan``: the departure and the relative-speed schedule of least energy."""

from __future__ import annotations

import argparse
import os
from typing import TextIO

from ..inputs import check_path_text
from ..methods import METHODS
from .common import _load_mission, _origin_argument

#: The files ``auvpf plan`` writes into ``--out``.
PLAN_OUTPUTS = ("plan.json", "departures.csv", "schedule.csv", "departures.png", "schedule.png")


def add_parser(sub) -> None:
    """The ``plan`` subcommand's arguments."""
    plan = sub.add_parser(
        "plan", help="plan the departure and the speed along the path through a forecast",
        description="Find the departure time and the relative-speed schedule along the path "
                    "that minimise the total energy (propulsion and hotel) through a current "
                    "forecast, by dynamic programming over (distance along the path, time) "
                    "with the steady-state model of eqs. 7-9. Writes plan.json, "
                    "departures.csv, schedule.csv, departures.png and schedule.png.")
    plan.add_argument("--mission", required=True, metavar="lawnmower|inspection|FILE")
    plan.add_argument("--current-field", required=True, metavar="FILE", dest="current_field",
                      help="the forecast: a YAML spec (t in seconds of its clock) or a NetCDF "
                           "file (ISO 8601 times)")
    plan.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                      help="a shipped vehicle (drop_sphere, bluerov2_heavy) or a vehicle YAML "
                           "(default: drop_sphere)")
    plan.add_argument("--method", default="proposed",
                      choices=[m for m in METHODS if m in ("proposed", "eco")],
                      help="the method the plan is for (both fly eq. 9 on the legs; default "
                           "proposed)")
    plan.add_argument("--origin", default=None, metavar="LAT,LON",
                      help="the mission frame's origin (deg) for a NetCDF field")
    plan.add_argument("--depart-between", default=None, metavar="T1,T2", dest="depart_between",
                      help="departure window (default: one M2 period from the field's t = 0)")
    plan.add_argument("--arrive-by", default=None, metavar="T", dest="arrive_by",
                      help="latest arrival (default: free)")
    plan.add_argument("--out", default=os.path.join("results", "plan"), metavar="DIR",
                      help="output folder (default: results/plan)")


def cmd_plan(args: argparse.Namespace, stdout: TextIO, stderr: TextIO) -> int:
    """``auvpf plan``: the departure and the relative-speed schedule of least energy."""
    from .. import planning
    from ..currents import load_current_for_mission
    from ..io import OutputSet, prepare_output
    from ..vehicle import default_vehicle, resolve_vehicle

    vehicle = default_vehicle() if args.vehicle is None else \
        resolve_vehicle(check_path_text(args.vehicle, "--vehicle"))
    mission = _load_mission(args.mission)
    path = check_path_text(args.current_field, "--current-field")
    origin, _ = _origin_argument(args, mission)
    # the mission's box over the whole forecast: the plan chooses when to leave
    field = load_current_for_mission(path, mission.waypoints, mission.acceptance_radius_m,
                                     None, origin=origin)
    epoch = planning.field_epoch(field)
    if args.depart_between is None:
        from ..headway import forecast_span

        lo, hi = forecast_span(field)
        window = (max(0.0, lo), min(planning.M2_PERIOD_S, hi))
    else:
        window = planning.parse_window(args.depart_between, epoch)
    arrive_by = None if args.arrive_by is None else \
        planning.parse_clock_time(args.arrive_by, epoch, "--arrive-by")
    out_dir = prepare_output(args.out, names=PLAN_OUTPUTS)  # checked, probed and locked
    plan = planning.plan_transit(vehicle, mission, field, window, arrive_by=arrive_by,
                                 progress=stderr)
    epoch_iso = None if epoch is None else str(epoch.astype("datetime64[s]")) + "Z"
    record = planning.plan_record(plan, mission, vehicle, args.method, args.current_field,
                                  epoch_iso)
    with OutputSet(out_dir) as out:
        out.write_json("plan.json", record)
        out.write_csv("departures.csv", plan.departures, planning.DEPARTURE_COLUMNS)
        out.write_csv("schedule.csv", plan.schedule, planning.SCHEDULE_COLUMNS)
        planning.plot_departures(plan, out.path("departures.png"))
        planning.plot_schedule(plan, out.path("schedule.png"))
    stdout.write(planning.format_plan(record, out_dir))
    return 0
