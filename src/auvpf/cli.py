"""Command line: ``auvpf table1`` (the paper's Table I and figures) and ``auvpf run`` (one run).

Every input is validated before anything is simulated or written. A bad input ends with one
line on stderr, ``error: <file or argument>: <field>: <what is wrong>``, and exit code 2; no
output file is written. ``--out`` is checked for real before anything is simulated (a file is
created in it and removed; a dangling symbolic link, or a folder where an output file goes, is
refused), and it is locked for the whole command (:class:`auvpf.io.OutputLock`), so a second
run on the same folder stops at once. Outputs are staged and published together
(:class:`auvpf.io.OutputSet`), so a run that fails later writes nothing either (exit code 1).

Besides ``error:`` lines, stderr may carry ``note:`` lines: that the numba kernels are being
compiled (a first run waits about a minute; also when stderr is not a terminal), and that the
outputs of a previous run in ``--out`` were replaced.

An environment fault (a full disk, a closed or full stdout, an output folder that cannot be
written or is in use) is one ``error:`` line on stderr and exit code 1, never a traceback; text
the terminal's encoding cannot show is written with backslash escapes. When ``auvpf`` runs as a
program, an unexpected exception is one ``error: internal error: <type>: <message>`` line
(exit code 1); ``AUVPF_DEBUG=1`` adds its traceback.

SIGINT (Ctrl-C) and SIGTERM end a run cleanly: the staged outputs are deleted, one ``error:``
line is printed and the exit code is 130 or 143 (128 + the signal number, as a shell reports
a process killed by it). Worker processes of ``table1`` are stopped too.

Exit codes
----------
0
    completed.
3
    the run ended without completing (outputs written; the summary says why).
2
    bad input or usage (nothing written).
1
    an internal error or an environment fault (one ``error:`` line), e.g. a full disk, stdout
    closed (the outputs are written, the line says where), or ``--out`` in use by another run
    (nothing written: the input is fine, try again later).
130, 143
    interrupted (SIGINT), terminated (SIGTERM); nothing written.

``table1`` exits with 3 when a case did not complete (one ``incomplete:`` line per case on
stderr); its worker processes also end when the main process is killed outright (SIGKILL).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import sys
import traceback
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TextIO

from . import __version__
from .inputs import DECIMAL_NUMBER, MAX_JOBS, InputError, check_path_text, parse_jobs, printable
from .methods import METHODS
from .workers import Terminated, signal_handlers

#: Longest simulated time (s) of one run, given by ``--max-time`` or derived from the path
#: length; the simulation log is allocated for it (about 170 bytes per 0.1 s step).
MAX_SIMULATED_TIME_S = 1e5
#: Exit code of a run that ended without completing its mission (outputs written).
EXIT_INCOMPLETE = 3
#: Exit codes of a run ended by SIGINT and by SIGTERM.
EXIT_SIGINT, EXIT_SIGTERM = 130, 143
#: The exit codes, as ``auvpf --help`` lists them.
EXIT_CODES_HELP = """\
exit codes:
  0         completed
  3         the run ended without completing (outputs written; the summary says why)
  2         bad input or usage (nothing written)
  1         internal error or environment fault, one 'error:' line on stderr: e.g. a
            full disk, stdout closed (outputs written, the line says where), --out in
            use by another auvpf run (nothing written; try again later)
  130, 143  interrupted (SIGINT), terminated (SIGTERM); nothing written

Set AUVPF_DEBUG=1 to get the traceback of an internal error."""


class _ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line ``error: ...`` usage errors (exit code 2)."""

    def error(self, message: str):
        """Print ``error: <message>`` on one line and exit with code 2."""
        self.exit(2, f"error: {_one_line(message)} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``auvpf`` argument parser with its ``table1`` and ``run`` subcommands."""
    parser = _ArgumentParser(
        prog="auvpf",
        description="Energy-optimal 3D path following of an AUV under ocean currents: "
                    "reproduce the paper's Table I or run one mission.",
        epilog=EXIT_CODES_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"auvpf {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_ArgumentParser)
    sub.required = True

    t1 = sub.add_parser(
        "table1", help="run the 20 cases of the paper's Table I (and eco's 10) and compare "
                       "with the paper",
        description="Run the 20 cases of Table I (5 currents x 2 missions x 2 methods), and "
                    "the same 10 with our eco method, and write table1.csv, table1.md and the "
                    "figures of the [0.0417, 0.0963] case.")
    t1.add_argument("--out", default="results", metavar="DIR",
                    help="output folder (default: results/)")
    t1.add_argument("--jobs", default=None, metavar="N",
                    help=f"worker processes, 1 to {MAX_JOBS} (default: min(2, CPUs); never "
                         f"more than the cases)")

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
    run.add_argument("--formats", default=None, metavar="LIST",
                     help="trajectory files, comma-separated: csv (trajectory.csv), mcap "
                          "(trajectory.mcap, Foxglove; needs the extra 'logs'), netcdf "
                          "(trajectory.nc, CF-1.8 trajectory) (default: csv)")

    _add_plan_parser(sub)

    bench = sub.add_parser(
        "bench", help="run the benchmark suite, write bench/results.json (--quick: "
                      "results/bench_quick.json)",
        description="Time the controller step, the plant, Table I and the waypoint-count "
                    "scaling, and compare our MPC with CasADi + IPOPT and do-mpc on the same "
                    "problems (those two need the optional extra: pip install 'auvpf[bench]').")
    from .bench.command import add_arguments as add_bench_arguments

    add_bench_arguments(bench)

    from .studies.command import add_parser as add_sweep_parser

    add_sweep_parser(sub)
    return parser


# ---------------------------------------------------------------------- validation
def parse_max_time(text: str | None, source: str = "--max-time") -> float | None:
    """``--max-time``: seconds of simulated time, 0 < S <= :data:`MAX_SIMULATED_TIME_S`; or None."""
    if text is None:
        return None
    if not isinstance(text, str) or not DECIMAL_NUMBER.fullmatch(text.strip()):
        raise InputError(source, "", f"expected a number of seconds (a plain decimal number "
                                     f"such as 600 or 1e4), got {printable(repr(text))}")
    value = float(text.strip())
    if not (math.isfinite(value) and 0.0 < value <= MAX_SIMULATED_TIME_S):
        raise InputError(source, "", f"expected a number of seconds > 0 and <= "
                                     f"{MAX_SIMULATED_TIME_S:g}, got {text!r}")
    return value


def check_time_limit(mission, max_time: float | None, source: str = "--mission") -> None:
    """Reject a run whose time limit (``--max-time`` or the default) is too long to log.

    The default limit is :func:`auvpf.missions.default_max_time` (the path at 0.05 m/s plus
    600 s); above :data:`MAX_SIMULATED_TIME_S` the user has to pass ``--max-time``.
    """
    if max_time is not None:
        return
    from .missions import default_max_time

    limit = default_max_time(mission)
    if not limit <= MAX_SIMULATED_TIME_S:
        raise InputError(source, "", f"the path is {mission.path_length:.6g} m long; its default "
                                     f"time limit {limit:.6g} s exceeds "
                                     f"{MAX_SIMULATED_TIME_S:g} s; pass --max-time "
                                     f"S <= {MAX_SIMULATED_TIME_S:g}")


#: The files ``auvpf run`` writes into ``--out``, and the fixed ones of ``auvpf table1``.
RUN_OUTPUTS = ("summary.json", "trajectory.csv", "trajectory.png", "trajectory_views.png",
               "time_series.png")
TABLE1_OUTPUTS = ("table1.csv", "table1.md")


def check_current_speed(current, vehicle, source: str = "--current",
                        vehicle_source: str | None = None) -> None:
    """Reject a current at least as fast as the vehicle's top steady relative speed.

    The top speed is ``2 T_max / X_u`` (m/s, both horizontal thrusters at ``T_max``); the
    vehicle cannot make headway against a current at least that fast. A field file is
    checked by :func:`auvpf.currents.check_speed` (every loaded node of a grid).
    """
    from .currents import check_speed

    of = f" of {vehicle_source}" if vehicle_source else ""
    check_speed(current, vehicle.max_surge_speed,
                f"2 T_max / X_u = {vehicle.max_surge_speed:.4g} m/s{of}", source)


def _load_mission(text: str):
    from .missions import resolve_mission

    return resolve_mission(text, source="--mission")


def _import_plots():
    """The plotting functions of :mod:`auvpf.plots`, imported lazily (before any run).

    They draw on :class:`matplotlib.figure.Figure` objects, so no display is needed.
    """
    from .io import OutputError

    try:
        from .plots import plot_energy_by_dof, plot_trajectory, write_run_figures
    except ImportError as exc:
        raise OutputError(f"cannot make figures: {exc}; nothing written") from None
    return plot_trajectory, plot_energy_by_dof, write_run_figures


# ---------------------------------------------------------------------- progress
class Progress:
    """Progress of the Table I cases on a stream: a bar on a TTY, plain lines otherwise.

    Each case is reported with its outcome and the time it simulated (s), never the wall
    time: ``[3/20] lawnmower proposed [0.0417, 0.0963]: completed, 981.4 s simulated``.

    Parameters
    ----------
    stream : text stream
        Usually ``sys.stderr``.
    tty : bool or None
        Force the bar (True) or the plain lines (False); None asks ``stream.isatty()``.
    width : int
        Characters of the bar.
    """

    def __init__(self, stream: TextIO, tty: bool | None = None, width: int = 30):
        self.stream = stream
        self.tty = bool(stream.isatty()) if tty is None else tty
        self.width = width

    def __call__(self, done: int, total: int, case, row: dict) -> None:
        """Report that ``case`` finished (``done`` of ``total``) with the summary ``row``."""
        from .experiments import format_simulated

        outcome = format_simulated(row)
        if not self.tty:
            self.stream.write(f"[{done}/{total}] {case.label}: {outcome}\n")
        else:
            filled = int(round(self.width * done / max(total, 1)))
            bar = "#" * filled + "." * (self.width - filled)
            self.stream.write(f"\r[{bar}] {done}/{total}  last: {case.label} ({outcome})"
                              f"\x1b[K")
            if done == total:
                self.stream.write("\n")
        self.stream.flush()


def _note(stream: TextIO, line: str) -> None:
    """One ``note:`` line on ``stream`` at once, on a terminal or not (a piped first run is not
    silent while it compiles); a stream that cannot be written is left alone (the command's
    own output and ``error:`` lines say what matters)."""
    try:
        stream.write(f"note: {line}\n")
        stream.flush()
    except (OSError, ValueError):
        pass


#: What ``run`` and ``table1`` print (a ``note:`` line on stderr) before compiling the numba
#: kernels; not when they are cached on disk or already loaded.
COMPILING_MESSAGE = "compiling the numba kernels (once; about a minute, cached afterwards)"


def previous_outputs(out_dir: Path, names: Sequence[str]) -> list[str]:
    """The files of ``names`` already in ``out_dir`` (a previous run that will be replaced)."""
    return [name for name in names if (out_dir / name).is_file()]


def _note_replaced(stream: TextIO, out_dir: Path, replaced: Sequence[str]) -> None:
    """Say that the outputs of a previous run in ``out_dir`` were replaced (if there were)."""
    if replaced:
        _note(stream, f"replaced the previous outputs in {out_dir} ({', '.join(replaced)})")


# ---------------------------------------------------------------------- commands
def cmd_run(args: argparse.Namespace, stdout: TextIO) -> int:
    """``auvpf run``: one mission, one method; summary.json, trajectory.csv and the figures.

    Everything is validated first, the pre-dive headway check (:mod:`auvpf.headway`) last,
    with light imports only: no compiled kernel runs and the controllers, the simulation and
    the plots are imported after it, so a refused mission ends within about a second.
    """
    from .vehicle import default_vehicle, resolve_vehicle

    # validate everything first; nothing is created before this block is through
    vehicle = default_vehicle() if args.vehicle is None else \
        resolve_vehicle(check_path_text(args.vehicle, "--vehicle"))
    controller_vehicle = vehicle if args.controller_vehicle is None else \
        resolve_vehicle(check_path_text(args.controller_vehicle, "--controller-vehicle"),
                        "--controller-vehicle")
    mission = _load_mission(args.mission)
    max_time = parse_max_time(args.max_time)
    check_time_limit(mission, max_time)
    from .exports import output_names, parse_formats, write_formats

    formats = parse_formats(args.formats)
    schedule = _schedule_argument(args, mission)
    suite = _sensors_argument(args)
    current, start_s = _run_current(args, mission, vehicle, max_time, schedule)
    if not args.allow_infeasible:  # before the dive: a leg it cannot make headway along
        from .headway import check_headway

        check_headway(vehicle, mission.waypoints, current,
                      source=args.current_field or ("--current" if args.current else "current"))
    from .controllers import ControllerSettings, make_controller
    from .io import OutputSet, prepare_output
    from .metrics import current_field_record, summarize
    from .simulation import SimulationSettings, simulate

    chosen = list(output_names(formats))  # the trajectory files, in the run's usual order
    names = [n for n in RUN_OUTPUTS if n != "trajectory.csv" or n in chosen] + \
        [n for n in chosen if n not in RUN_OUTPUTS]
    out_dir = prepare_output(args.out, names=names)  # checked, probed and locked
    replaced = previous_outputs(out_dir, names)
    write_run_figures = _import_plots()[2]

    from .experiments import warm_up

    warm_up(controller_vehicle, on_compile=lambda: _note(sys.stderr, COMPILING_MESSAGE))
    controller = make_controller(args.method, controller_vehicle,
                                 ControllerSettings().for_mission(mission)) if schedule is None \
        else _scheduled_controller(controller_vehicle, schedule, mission)
    navigation = _navigation(suite, args.current_knowledge, mission, controller.dt, current)
    from .simulation import HEADWAY_WINDOW_S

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
        write_run_figures(result, out.path)
    _note_replaced(sys.stderr, out_dir, replaced)
    stdout.write(format_run_summary(summary, out_dir))
    if not result.completed:
        sys.stderr.write(f"error: {incomplete_reason(result)}; the outputs are in {out_dir}\n")
        return EXIT_INCOMPLETE
    return 0


def _sensors_argument(args: argparse.Namespace):
    """``--sensors`` (a :class:`auvpf.sensors.SensorSuite`, or None) checked with
    ``--current-knowledge``: ``forecast+filter`` needs ``--current-field``."""
    from .sensors import load_sensor_suite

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
    from .navigation import FilterNavigation
    from .sensors import load_sensor_suite
    from .simulation import FILTER_KNOWLEDGE

    if knowledge not in FILTER_KNOWLEDGE and (suite is None or suite.is_perfect):
        return None
    if suite is None:
        suite = load_sensor_suite("perfect")
    forecast = current if knowledge == "forecast+filter" else None
    return FilterNavigation(suite, mission.waypoints[0], dt, seed=0, forecast=forecast)


def _current_argument(args: argparse.Namespace, mission, vehicle, max_time: float | None):
    """The run's current: ``--current`` (constant) or ``--current-field`` (checked to cover
    the mission's box and time limit), not both."""
    from .currents import ConstantCurrent, load_current_for_mission, parse_current
    from .missions import default_max_time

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
    from .headway import expected_mission_time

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


def _origin_argument(args: argparse.Namespace, mission) -> tuple[tuple | None, str]:
    """The mission frame's origin (``--origin``, else the mission file's ``origin``) checked
    for a tangent plane (``|latitude| < 89.9 deg``), and what it is called in messages.

    Raises
    ------
    InputError
        Malformed, or too near a pole; named ``--origin`` or the mission file's ``origin``.
    """
    from .currents.grid import TangentPlane
    from .missions import parse_origin

    if args.origin is not None:
        origin, source, named = parse_origin(args.origin, "--origin", "LAT,LON"), "--origin", \
            "--origin"
    else:
        origin, source, named = mission.origin, mission.source, "the mission's origin"
    if origin is not None:
        try:
            TangentPlane(*origin)
        except InputError as exc:
            field = exc.field if source == "--origin" else f"origin.{exc.field}"
            raise InputError(source, field, f"{exc.message} (the local tangent plane of the "
                                            f"mission frame degenerates at a pole)") from None
    return origin, named


# ---------------------------------------------------------------------- planning (issue 19)
#: The files ``auvpf plan`` writes into ``--out``.
PLAN_OUTPUTS = ("plan.json", "departures.csv", "schedule.csv", "departures.png", "schedule.png")


def _add_plan_parser(sub) -> None:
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
    from . import planning
    from .currents import load_current_for_mission
    from .io import OutputSet, prepare_output
    from .vehicle import default_vehicle, resolve_vehicle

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
        from .headway import forecast_span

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


def _schedule_argument(args: argparse.Namespace, mission):
    """``run --schedule``: the checked schedule (None without it)."""
    if getattr(args, "schedule", None) is None:
        return None
    from .planning import load_schedule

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
        from .planning import parse_seconds

        start_s = parse_seconds(args.start_time)
    if start_s is None:
        return _current_argument(args, mission, vehicle, max_time), None
    if args.current_field is None:
        if schedule is None:
            raise InputError("--start-time", "", "only used with --current-field")
        return _current_argument(args, mission, vehicle, max_time), start_s
    from .missions import default_max_time
    from .planning import shift_time

    duration = default_max_time(mission) if max_time is None else max_time
    unshifted = argparse.Namespace(**{**vars(args), "start_time": None})
    field = _current_argument(unshifted, mission, vehicle, max(start_s, 0.0) + duration)
    return shift_time(field, start_s), start_s


def _scheduled_controller(vehicle, schedule, mission):
    from .controllers import ControllerSettings
    from .planning import ScheduledController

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
        from .simulation import SURFACE_MARGIN_M

        return (f"the run did not complete: the vehicle surfaced (rose more than "
                f"{SURFACE_MARGIN_M:g} m above the sea) at t = {t_end:.1f} s with "
                f"{result.waypoints_reached} of {total} waypoints reached")
    if result.termination == "cannot_make_headway":
        from .simulation import HEADWAY_MIN_M
        from .simulation import HEADWAY_WINDOW_S as window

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


def cmd_table1(args: argparse.Namespace, stdout: TextIO, stderr: TextIO) -> int:
    """``auvpf table1``: the 20 cases, the comparison with the paper, tables and figures.

    Returns :data:`EXIT_INCOMPLETE` (3) when a case did not complete; the outputs are written
    all the same (the tables mark the case), and stderr has one ``incomplete:`` line per such
    case saying why.
    """
    from . import experiments as ex
    from .io import OutputSet, prepare_output

    jobs = parse_jobs(args.jobs)
    out_dir = prepare_output(args.out, names=TABLE1_OUTPUTS)  # checked, probed and locked
    replaced = previous_outputs(out_dir, TABLE1_OUTPUTS)
    paper = ex.load_paper_table()
    plot_trajectory, plot_energy_by_dof, _ = _import_plots()

    run = ex.run_table1(jobs=jobs, progress=Progress(stderr),
                        cases=ex.table1_cases(methods=ex.TABLE1_ALL_METHODS),
                        on_compile=lambda: _note(stderr, COMPILING_MESSAGE))
    compared = ex.compare_with_paper(run.cases, run.rows, paper)
    summary = ex.savings_summary(run.cases, compared)
    stdout.write(ex.format_comparison_text(compared, summary))

    with OutputSet(out_dir) as out:
        out.write_csv("table1.csv", ex.table1_csv_rows(compared), ex.TABLE1_CSV_COLUMNS)
        out.write_text("table1.md", ex.format_comparison_markdown(compared, summary))
        for mission in run.missions:
            results = run.results_for(mission, ex.FIGURE_CURRENT)
            if not results:
                continue
            stem = re.sub(r"[^\w.-]", "_", mission.name)
            plot_trajectory(results, mission, out.path(f"trajectory_{stem}.png"))
            plot_energy_by_dof(run.rows_for(mission, ex.FIGURE_CURRENT),
                               out.path(f"energy_by_dof_{stem}.png"))
    _note_replaced(stderr, out_dir, replaced)
    stdout.write(f"\nwritten to {out_dir}: table1.csv, table1.md, trajectory_*.png, "
                 f"energy_by_dof_*.png\n")
    incomplete = run.incomplete()
    for case, row in incomplete:
        stderr.write(f"incomplete: {ex.format_incomplete(case, row)}\n")
    return EXIT_INCOMPLETE if incomplete else 0


# ---------------------------------------------------------------------- entry point
def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _join_negative_values(argv: list[str], options: Sequence[str] = ("--current", "--origin")
                          ) -> list[str]:
    """Turn ``--current -0.05,0.1`` into ``--current=-0.05,0.1``.

    argparse takes a value that starts with ``-`` and is not a plain number for an option and
    stops with "expected one argument"; a current pair often starts with a minus sign.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg in options and i + 1 < len(argv) and re.match(r"-[\d.]", argv[i + 1]):
            out.append(f"{arg}={argv[i + 1]}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out


# SIGINT / SIGTERM: one mechanism for the command and its worker processes (auvpf.workers)
_signal_handlers = signal_handlers


class _SafeStream:
    """A standard stream that never raises: what cannot be written is noted, not thrown.

    Characters the stream's encoding cannot show are written as backslash escapes. An
    ``OSError`` (a closed pipe, ``/dev/full``), or a write to a missing stream (``>&-``), is
    kept in :attr:`error` and later writes are dropped; the stream's file descriptor is then
    pointed at ``os.devnull``, so that Python's final flush has nothing to complain about.
    """

    def __init__(self, stream: TextIO | None):
        self.stream = stream
        self.error: str | None = None

    def write(self, text: str) -> int:
        if self.stream is None and text and self.error is None:
            self.error = "it is closed"
        if self.error is None:
            try:
                try:
                    self.stream.write(text)
                except UnicodeEncodeError:
                    encoding = getattr(self.stream, "encoding", None) or "ascii"
                    self.stream.write(text.encode(encoding, "backslashreplace")
                                      .decode(encoding))
            except (OSError, ValueError) as exc:  # ValueError: the stream was closed
                self._failed(exc)
        return len(text)

    def flush(self) -> None:
        if self.error is None and self.stream is not None:
            try:
                self.stream.flush()
            except (OSError, ValueError) as exc:
                self._failed(exc)

    def isatty(self) -> bool:
        try:
            return self.error is None and bool(self.stream.isatty())
        except (AttributeError, OSError, ValueError):
            return False

    def __getattr__(self, name: str):
        if name == "stream":
            raise AttributeError(name)
        return getattr(self.stream, name)

    def _failed(self, exc: BaseException) -> None:
        from .io import os_error_text

        self.error = os_error_text(exc) if isinstance(exc, OSError) else str(exc)
        with contextlib.suppress(AttributeError, OSError, ValueError):
            fd = self.stream.fileno()
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, fd)
            os.close(devnull)


def _fill_closed_standard_fds() -> None:
    """Open ``os.devnull`` on file descriptors 0, 1 and 2 if they are closed (``>&-``).

    Otherwise the next file opened (a lock or an output file) would get the number and
    anything written to "stdout" would land in it.
    """
    for fd, mode in ((0, os.O_RDONLY), (1, os.O_WRONLY), (2, os.O_WRONLY)):
        try:
            os.fstat(fd)
        except OSError:
            with contextlib.suppress(OSError):
                new = os.open(os.devnull, mode)
                if new != fd:
                    os.dup2(new, fd)
                    os.close(new)


@contextlib.contextmanager
def _safe_standard_streams() -> Iterator[tuple[_SafeStream, _SafeStream]]:
    """``sys.stdout`` and ``sys.stderr`` as :class:`_SafeStream`\\ s; restored after."""
    saved = sys.stdout, sys.stderr
    stdout, stderr = _SafeStream(sys.stdout), _SafeStream(sys.stderr)
    sys.stdout, sys.stderr = stdout, stderr
    try:
        yield stdout, stderr
    finally:
        stdout.flush()
        stderr.flush()
        sys.stdout, sys.stderr = saved


def _internal_error(exc: BaseException, stderr: TextIO) -> int:
    """Report an unexpected exception on one line (its traceback first if AUVPF_DEBUG=1)."""
    if os.environ.get("AUVPF_DEBUG", "") not in ("", "0"):
        stderr.write("".join(traceback.format_exception(exc)))
    stderr.write(f"error: internal error: {type(exc).__name__}: {_one_line(exc)}\n")
    return 1


def _os_error_line(exc: OSError) -> str:
    from .io import os_error_text

    where = ": ".join(os.fsdecode(f) for f in (exc.filename, exc.filename2) if f is not None)
    return f"error: {where + ': ' if where else ''}{_one_line(os_error_text(exc))}\n"


def main(argv: Sequence[str] | None = None, *,
         report_internal_errors: bool | None = None) -> int:
    """Run the ``auvpf`` command line.

    Parameters
    ----------
    argv : sequence of str or None
        Arguments without the program name; None reads ``sys.argv[1:]``.
    report_internal_errors : bool or None
        Turn an unexpected exception into one ``error: internal error: ...`` line and exit
        code 1 (True), or let it propagate (False). None: True when ``argv`` is None (``auvpf``
        run as a program), False when called with arguments (from Python, e.g. tests).

    Returns
    -------
    int
        Exit code: 0 completed, 3 ended without completing (outputs written), 2 bad input or
        usage, 1 internal error or environment fault (a full disk, stdout closed, ``--out`` in
        use by another run ...), 130 interrupted (SIGINT), 143 terminated (SIGTERM).
    """
    from .io import RunningCommand

    if report_internal_errors is None:
        report_internal_errors = argv is None
    _fill_closed_standard_fds()
    with _safe_standard_streams() as (stdout, stderr), RunningCommand() as command:
        try:
            with command.cleanup:  # the output lock (auvpf.io.prepare_output)
                code = _main(argv, stdout, stderr, report_internal_errors)
        except OSError as exc:  # releasing the lock failed
            stderr.write(_os_error_line(exc))
            code = 1
        stdout.flush()
        if stdout.error is not None and code in _EXIT_OUTPUTS_WRITTEN:
            where = f"; outputs are in {command.out_dir}" if command.out_dir else ""
            stderr.write(f"error: cannot write to stdout ({stdout.error}){where}\n")
            code = 1
    return code


#: Exit codes after which the outputs are published (a failed stdout turns them into 1).
_EXIT_OUTPUTS_WRITTEN = (0, 3)


def _main(argv: Sequence[str] | None, stdout: TextIO, stderr: TextIO,
          report_internal_errors: bool) -> int:
    """:func:`main` once the standard streams are safe: parse, run, map exceptions to codes."""
    from .io import OutputError

    parser = build_parser()
    try:
        args = parser.parse_args(_join_negative_values(
            list(sys.argv[1:] if argv is None else argv)))
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code) if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    newline = "\n" if stderr.isatty() else ""  # end the line of the terminal's "^C"
    with _signal_handlers():
        try:
            if args.command == "run":
                return cmd_run(args, stdout)
            if args.command == "plan":
                return cmd_plan(args, stdout, stderr)
            if args.command == "sweep":
                from .studies.command import cmd_sweep
                return cmd_sweep(args, stdout, stderr)
            if args.command == "bench":
                from .bench.suite import run as bench_run

                return bench_run(args, stdout, stderr)
            return cmd_table1(args, stdout, stderr)
        except InputError as exc:
            stderr.write(f"error: {_one_line(exc)}\n")
            return 2
        except OutputError as exc:
            stderr.write(f"error: {_one_line(exc)}\n")
            return 1
        except KeyboardInterrupt:
            stderr.write(f"{newline}error: interrupted (SIGINT); no output written\n")
            return EXIT_SIGINT
        except Terminated:
            stderr.write(f"{newline}error: terminated (SIGTERM); no output written\n")
            return EXIT_SIGTERM
        except SystemError as exc:
            # A signal that lands inside a compiled (numba) call surfaces as SystemError
            # "returned a result with an exception set", with the handler's exception as cause.
            cause = exc.__cause__ or exc.__context__
            if isinstance(cause, KeyboardInterrupt):
                stderr.write(f"{newline}error: interrupted (SIGINT); no output written\n")
                return EXIT_SIGINT
            if isinstance(cause, Terminated):
                stderr.write(f"{newline}error: terminated (SIGTERM); no output written\n")
                return EXIT_SIGTERM
            if not report_internal_errors:
                raise
            return _internal_error(exc, stderr)
        except OSError as exc:  # an environment fault outside the outputs
            if os.environ.get("AUVPF_DEBUG", "") not in ("", "0"):
                stderr.write("".join(traceback.format_exception(exc)))
            stderr.write(_os_error_line(exc))
            return 1
        except Exception as exc:
            if not report_internal_errors:
                raise
            return _internal_error(exc, stderr)
