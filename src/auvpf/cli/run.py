"""``auvpf run``: one mission with one method; summary.json, the trajectory and the figures."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import TextIO

from ..inputs import InputError, check_path_text, printable
from ..methods import METHODS
from .common import (
    COMPILING_MESSAGE,
    EXIT_INCOMPLETE,
    _import_plots,
    _load_mission,
    _note,
    _note_replaced,
    _origin_argument,
    check_current_speed,
    check_time_limit,
    parse_max_time,
    previous_outputs,
)

#: The files ``auvpf run`` writes into ``--out``.
RUN_OUTPUTS = ("summary.json", "trajectory.csv", "trajectory.png", "trajectory_views.png",
               "time_series.png")
#: Its figures (:data:`auvpf.plots.RUN_FIGURES`, named here without importing matplotlib),
#: which ``--no-figures`` leaves out.
RUN_FIGURE_NAMES = RUN_OUTPUTS[2:]


def add_parser(sub) -> None:
    """The ``run`` subcommand's arguments."""
    run = sub.add_parser(
        "run", help="run one mission with one method",
        description="Run one mission with one method under a constant current or a current "
                    "field and write summary.json, trajectory.csv (units in the header) and "
                    "three figures: trajectory.png (3D), trajectory_views.png (plan view and "
                    "depth) and time_series.png.")
    run.add_argument("--mission", required=True, metavar="lawnmower|inspection|FILE",
                     help="built-in mission name, or a YAML/CSV waypoint file")
    run.add_argument("--method", required=True, choices=METHODS,
                     help="proposed (the paper's energy-optimal method), los (its 3D LOS "
                          "benchmark), eco (proposed with energy-aware turns), ilos or alos "
                          "(the benchmark steered by integral or adaptive LOS, no current "
                          "knowledge in the steering)")
    run.add_argument("--current", default=None, metavar="VX,VY",
                     help="constant current, north and east components in m/s (default 0,0)")
    run.add_argument("--current-field", default=None, metavar="FILE", dest="current_field",
                     help="a current field instead: a YAML spec (kind: tidal, cylinder, shear, "
                          "gauss_markov, constant, sum, netcdf) or a NetCDF file (CMEMS, "
                          "HYCOM, ROMS z-levels)")
    run.add_argument("--origin", default=None, metavar="LAT,LON",
                     help="where the mission frame's origin is on the globe (deg), for a "
                          "NetCDF field (default: the mission file's origin key)")
    run.add_argument("--start-time", default=None, metavar="ISO8601|S", dest="start_time",
                     help="the mission's start in the field's time: ISO 8601 (NetCDF), or "
                          "seconds of the field's clock (any field; default: its t = 0, a "
                          "NetCDF file's first time)")
    run.add_argument("--schedule", default=None, metavar="DIR/schedule.csv",
                     help="fly the plan of 'auvpf plan' (its departure and relative-speed "
                          "schedule; --method proposed)")
    run.add_argument("--current-knowledge", default="local",
                     choices=("local", "segment", "filter", "forecast+filter"),
                     dest="current_knowledge",
                     help="what the controller is told: the current at the vehicle (local, the "
                          "paper's), its mean over the rest of the active segment (segment), "
                          "the navigation filter's estimate from the sensors (filter), or the "
                          "filter's with the --current-field as its prior (forecast+filter)")
    run.add_argument("--sensors", default=None, metavar="perfect|typical|FILE",
                     help="the vehicle's sensors (a built-in suite or a YAML file): the "
                          "controller then runs on the navigation filter's estimates (default: "
                          "perfect, the true state)")
    run.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                     help="a shipped vehicle (drop_sphere, bluerov2_heavy) or a vehicle YAML "
                          "(default: drop_sphere)")
    run.add_argument("--allow-infeasible", action="store_true", dest="allow_infeasible",
                     help="fly a mission with a leg the vehicle cannot make headway along "
                          "(refused before the dive by default)")
    run.add_argument("--controller-vehicle", default=None, metavar="FILE",
                     dest="controller_vehicle",
                     help="the vehicle the controller believes in (default: --vehicle)")
    run.add_argument("--out", default=os.path.join("results", "run"), metavar="DIR",
                     help="output folder (default: results/run)")
    run.add_argument("--max-time", default=None, metavar="S", dest="max_time",
                     help="stop the run after S seconds of simulated time "
                          "(default: from the path length)")
    run.add_argument("--no-figures", action="store_true", dest="no_figures",
                     help="do not draw the three figures (a batch of runs: about half of a "
                          "run's time); an earlier run's figures in --out are removed")
    run.add_argument("--formats", default=None, metavar="LIST",
                     help="trajectory files, comma-separated: csv (trajectory.csv), mcap "
                          "(trajectory.mcap, Foxglove; needs the extra 'logs'), netcdf "
                          "(trajectory.nc, CF-1.8 trajectory) (default: csv)")


def cmd_run(args: argparse.Namespace, stdout: TextIO) -> int:
    """``auvpf run``: one mission, one method; summary.json, trajectory.csv and the figures.

    Everything is validated first, the pre-dive headway check (:mod:`auvpf.headway`) last,
    with light imports only: no compiled kernel runs and the controllers, the simulation and
    the plots are imported after it, so a refused mission ends within about a second.
    """
    from ..vehicle import default_vehicle, resolve_vehicle

    # validate everything first; nothing is created before this block is through
    vehicle = default_vehicle() if args.vehicle is None else \
        resolve_vehicle(check_path_text(args.vehicle, "--vehicle"))
    controller_vehicle = vehicle if args.controller_vehicle is None else \
        resolve_vehicle(check_path_text(args.controller_vehicle, "--controller-vehicle"),
                        "--controller-vehicle")
    mission = _load_mission(args.mission)
    max_time = parse_max_time(args.max_time)
    check_time_limit(mission, max_time)
    from ..exports import output_names, parse_formats, write_formats

    formats = parse_formats(args.formats)
    schedule = _schedule_argument(args, mission)
    suite = _sensors_argument(args)
    current, start_s = _run_current(args, mission, vehicle, max_time, schedule)
    if not args.allow_infeasible:  # before the dive: a leg it cannot make headway along
        from ..headway import check_headway

        check_headway(vehicle, mission.waypoints, current,
                      source=args.current_field or ("--current" if args.current else "current"))
    from ..controllers import make_controller
    from ..io import OutputSet, prepare_output
    from ..metrics import current_field_record, summarize
    from ..simulation import SimulationSettings, simulate

    chosen = list(output_names(formats))  # the trajectory files, in the run's usual order
    names = [n for n in RUN_OUTPUTS if n != "trajectory.csv" or n in chosen] + \
        [n for n in chosen if n not in RUN_OUTPUTS]
    dropped = list(RUN_FIGURE_NAMES) if args.no_figures else []
    names = [n for n in names if n not in dropped]
    out_dir = prepare_output(args.out, names=names + dropped)  # checked, probed and locked
    replaced, removed = previous_outputs(out_dir, names), previous_outputs(out_dir, dropped)
    write_run_figures = None if args.no_figures else _import_plots()[2]  # no matplotlib import

    from ..simulation import warm_up

    warm_up(controller_vehicle, on_compile=lambda: _note(sys.stderr, COMPILING_MESSAGE))
    controller = make_controller(args.method, controller_vehicle, mission=mission) \
        if schedule is None \
        else _scheduled_controller(controller_vehicle, schedule, mission)
    navigation = _navigation(suite, args.current_knowledge, mission, controller.dt, current)
    from ..simulation import HEADWAY_WINDOW_S

    result = simulate(vehicle, mission, controller, current,
                      settings=SimulationSettings(max_time_s=max_time,
                                                  current_knowledge=args.current_knowledge),
                      navigation=navigation, headway_window_s=HEADWAY_WINDOW_S)
    summary = summarize(result)
    if navigation is not None:
        summary["sensors"] = navigation.describe()
    if args.current_field is not None:  # a constant field from a file has no record yet
        summary.setdefault("current_field", current_field_record(result.current))
        summary["current_field"]["file"] = args.current_field
    summary["trajectory_rows"] = len(result.trajectory)  # the control steps and the final state
    _add_plan_keys(summary, schedule, start_s)

    with OutputSet(out_dir) as out:
        out.write_json("summary.json", summary)
        write_formats(out, result, formats)
        if args.no_figures:
            for name in dropped:
                out.remove(name)
        else:
            write_run_figures(result, out.path)
    _note_replaced(sys.stderr, out_dir, replaced)
    if removed:
        _note(sys.stderr, f"removed the previous run's figures in {out_dir} "
                          f"({', '.join(removed)}): --no-figures")
    stdout.write(format_run_summary(summary, out_dir))
    if not result.completed:
        sys.stderr.write(f"error: {incomplete_reason(result)}; the outputs are in {out_dir}\n")
        return EXIT_INCOMPLETE
    return 0


def _sensors_argument(args: argparse.Namespace):
    """``--sensors`` (a :class:`auvpf.sensors.SensorSuite`, or None) checked with
    ``--current-knowledge``: ``forecast+filter`` needs ``--current-field``."""
    from ..sensors import load_sensor_suite

    suite = None if args.sensors is None else load_sensor_suite(args.sensors, "--sensors")
    if args.current_knowledge == "forecast+filter" and args.current_field is None:
        raise InputError("--current-knowledge", "", "forecast+filter needs --current-field "
                                                    "(the forecast the filter starts from)")
    if suite is not None and suite.ahrs is None:
        raise InputError(suite.source or args.sensors, "ahrs",
                         "missing; the navigation filter needs an AHRS (the attitude is its "
                         "input)")
    return suite


def _navigation(suite, knowledge: str, mission, dt: float, current):
    """The run's navigation: None (the true state) without sensors or with an exact suite,
    unless the current is to come from the filter; else the filter on ``suite`` (the perfect
    suite when none is given), with ``current`` as its prior under ``forecast+filter``."""
    from ..navigation import FilterNavigation
    from ..sensors import load_sensor_suite
    from ..simulation import FILTER_KNOWLEDGE

    if knowledge not in FILTER_KNOWLEDGE and (suite is None or suite.is_perfect):
        return None
    if suite is None:
        suite = load_sensor_suite("perfect")
    forecast = current if knowledge == "forecast+filter" else None
    return FilterNavigation(suite, mission.waypoints[0], dt, seed=0, forecast=forecast)


def _current_argument(args: argparse.Namespace, mission, vehicle, max_time: float | None):
    """The run's current: ``--current`` (constant) or ``--current-field`` (checked to cover
    the mission's box and time limit), not both."""
    from ..currents import ConstantCurrent, load_current_for_mission, parse_current
    from ..missions import default_max_time

    if args.current_field is None:
        for option, value in (("--origin", args.origin), ("--start-time", args.start_time)):
            if value is not None:
                raise InputError(option, "", "only used with --current-field")
        if args.current is None:
            return ConstantCurrent(0.0, 0.0)
        current = parse_current(args.current, source="--current")
        check_current_speed(current, vehicle, vehicle_source=args.vehicle)
        return current
    if args.current is not None:
        raise InputError("--current", "", "give either --current or --current-field, not both")
    path = check_path_text(args.current_field, "--current-field")
    origin, named = _origin_argument(args, mission)
    from ..headway import expected_mission_time

    duration = default_max_time(mission) if max_time is None else max_time
    try:  # the file must cover the mission's expected length, not the whole time limit
        field = load_current_for_mission(
            path, mission.waypoints, mission.acceptance_radius_m, duration, origin=origin,
            start_time=args.start_time,
            expected_s=lambda f: expected_mission_time(vehicle, mission.waypoints, f))
    except InputError as exc:
        if exc.field != "origin" or origin is None:  # no origin: the message says how
            raise
        # the origin is fine in itself but not on this grid: say where it came from
        raise InputError(exc.source, f"origin ({named} {origin[0]:g},{origin[1]:g})",
                         exc.message) from None
    check_current_speed(field, vehicle, source=path, vehicle_source=args.vehicle)
    return field


def _schedule_argument(args: argparse.Namespace, mission):
    """``run --schedule``: the checked schedule (None without it)."""
    if getattr(args, "schedule", None) is None:
        return None
    from ..planning import load_schedule

    if args.method != "proposed":
        raise InputError("--schedule", "", f"a schedule is flown by --method proposed, not "
                                           f"{args.method!r}")
    if args.start_time is not None:
        raise InputError("--start-time", "", "not with --schedule (the departure comes from "
                                             "the plan)")
    return load_schedule(check_path_text(args.schedule, "--schedule"), mission)


def _run_current(args: argparse.Namespace, mission, vehicle, max_time, schedule):
    """The run's current and its start in the field's clock (s, None if not given in s):
    the plan's departure, or ``--start-time`` in seconds (the field read from then on)."""
    start_s = None if schedule is None else float(schedule.plan["departure_s"])
    if start_s is None and args.start_time is not None:
        from ..planning import parse_seconds

        start_s = parse_seconds(args.start_time)
    if start_s is None:
        return _current_argument(args, mission, vehicle, max_time), None
    if args.current_field is None:
        if schedule is None:
            raise InputError("--start-time", "", "only used with --current-field")
        return _current_argument(args, mission, vehicle, max_time), start_s
    from ..missions import default_max_time
    from ..planning import shift_time

    duration = default_max_time(mission) if max_time is None else max_time
    unshifted = argparse.Namespace(**{**vars(args), "start_time": None})
    field = _current_argument(unshifted, mission, vehicle, max(start_s, 0.0) + duration)
    return shift_time(field, start_s), start_s


def _scheduled_controller(vehicle, schedule, mission):
    from ..controllers import ControllerSettings
    from ..planning import ScheduledController

    return ScheduledController(vehicle, schedule, mission.waypoints,
                               ControllerSettings().for_mission(mission))


def _add_plan_keys(summary: dict, schedule, start_s) -> None:
    """A scheduled run's summary: the plan's predicted energies next to the flown ones."""
    if start_s is not None:
        summary["start_time_s"] = start_s
    if schedule is None:
        return
    plan = schedule.summary()
    for key in ("predicted_energy_J", "predicted_hotel_energy_J", "predicted_total_energy_J"):
        summary[key] = plan.get(key)
    flown = summary.get("total_energy_J")
    predicted = plan.get("predicted_total_energy_J")
    summary["predicted_over_flown_total_energy"] = predicted / flown \
        if flown and predicted is not None else None
    summary["plan"] = plan


def incomplete_reason(result) -> str:
    """Why a run did not complete, in one line (for stderr)."""
    t_end = float(result.log["t"][-1]) + result.dt if result.steps else 0.0
    total = result.waypoints_total
    if result.termination == "diverged":
        return (f"the run did not complete: the plant diverged at t = {t_end:.1f} s "
                f"(non-finite state or a speed above 50 m/s)")
    if result.termination == "navigation_diverged":
        return (f"the run did not complete: the navigation filter diverged at t = {t_end:.1f} s "
                f"(a non-finite estimate or a covariance not positive definite)")
    if result.termination == "missed_waypoints":
        return (f"the run did not complete: {result.missed_waypoints} of {total} waypoints "
                f"were passed without coming within {result.mission.acceptance_radius_m:g} m")
    if result.termination == "uncontrollable":
        return ("the run did not complete: a thruster failed and the layout left cannot follow "
                "the path (termination: uncontrollable)")
    if result.termination == "surfaced":
        from ..simulation import SURFACE_MARGIN_M

        return (f"the run did not complete: the vehicle surfaced (rose more than "
                f"{SURFACE_MARGIN_M:g} m above the sea) at t = {t_end:.1f} s with "
                f"{result.waypoints_reached} of {total} waypoints reached")
    if result.termination == "cannot_make_headway":
        from ..simulation import HEADWAY_MIN_M
        from ..simulation import HEADWAY_WINDOW_S as window

        return (f"the run did not complete: the vehicle came no closer than {HEADWAY_MIN_M:g} "
                f"m to waypoint {result.waypoints_reached + 1} for {window:g} s "
                f"(t = {t_end:.1f} s, {result.waypoints_reached} of {total} waypoints "
                f"reached): the current is beyond what it can stem")
    if result.termination == "timeout":
        return (f"the run did not complete: the time limit of {result.max_time_s:g} s ran out "
                f"with {result.waypoints_reached} of {total} waypoints reached")
    return f"the run did not complete: {result.termination}"


def format_run_summary(summary: dict, out_dir: Path | str) -> str:
    """A few lines describing a run's summary (units in the labels)."""
    def num(value, fmt, unit="", missing="n/a"):
        """``value`` with its unit, or ``missing`` (no unit) when there is none."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return missing
        return f"{format(value, fmt)}{unit}"

    dof = summary.get("energy_by_dof_J") or summary.get("energy_by_thruster_J", {})
    dof_text = ", ".join(f"{k} {v:.1f}" for k, v in dof.items())
    status = "completed" if summary["completed"] else f"NOT completed ({summary['termination']})"
    missed = summary.get("missed_waypoints", 0)
    missed_text = f", {missed} missed" if missed else ""
    if "current_x_mps" in summary:
        current = f"current [{summary['current_x_mps']:g}, {summary['current_y_mps']:g}] m/s"
    else:
        field = summary.get("current_field") or {}
        current = f"current field {printable(str(field.get('kind', '?')))}"
        if field.get("file"):
            current += f" ({printable(str(field['file']))})"
    hotel = ""
    if summary.get("hotel_energy_J"):
        hotel = (f"\n  hotel         {num(summary['hotel_energy_J'], '.1f', ' J')}, total "
                 f"{num(summary['total_energy_J'], '.1f', ' J')}")
    travel = num(summary["travel_time_s"], ".1f", " s", "n/a (not completed)")
    cross = num(summary["cross_track_m"], ".4f", " m (3D, mean)",
                "n/a (no sample away from the waypoints)")
    return (f"{printable(str(summary['mission']))} / {summary['method']} under {current}: "
            f"{status}, "
            f"{summary['waypoints_reached']} of {summary['waypoints_total']} waypoints reached"
            f"{missed_text} (WP_1..WP_{summary['waypoints_total']}; WP_0 is the start)\n"
            f"  energy        {num(summary['energy_J'], '.1f', ' J')} propulsion ({dof_text})"
            f"{hotel}\n"
            f"  travel time   {travel}\n"
            f"  cross-track   {cross}\n"
            f"  steps         {summary['steps']}, solver fallbacks "
            f"{summary['solver_fallbacks']}, infeasible setpoints "
            f"{summary['infeasible_setpoints']}\n"
            f"  written to    {out_dir}\n")
