"""Command line: ``auvpf table1`` (the paper's Table I and figures) and ``auvpf run`` (one run).

Every input is validated before anything is simulated or written. A bad input ends with one
line on stderr, ``error: <file or argument>: <field>: <what is wrong>``, and exit code 2; no
output file is written. Outputs are staged and published together (:class:`auvpf.io.OutputSet`),
so a run that fails later writes nothing either (exit code 1).

SIGINT (Ctrl-C) and SIGTERM end a run cleanly: the staged outputs are deleted, one ``error:``
line is printed and the exit code is 130 or 143 (128 + the signal number, as a shell reports
a process killed by it). Worker processes of ``table1`` are stopped too.

Exit codes: 0 success, 1 the run failed (simulation or output error), 2 bad input or usage,
130 interrupted (SIGINT), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TextIO

from . import __version__
from .inputs import InputError, check_path_text

#: Longest simulated time (s) of one run, given by ``--max-time`` or derived from the path
#: length; the simulation log is allocated for it (about 170 bytes per 0.1 s step).
MAX_SIMULATED_TIME_S = 1e5
#: Exit code of a run that ended without completing its mission (outputs written).
EXIT_INCOMPLETE = 3
#: Exit codes of a run ended by SIGINT and by SIGTERM.
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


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
                    "reproduce the paper's Table I or run one mission.")
    parser.add_argument("--version", action="version", version=f"auvpf {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_ArgumentParser)
    sub.required = True

    t1 = sub.add_parser(
        "table1", help="run the 20 cases of the paper's Table I and compare with the paper",
        description="Run the 20 cases of Table I (5 currents x 2 missions x 2 methods) and "
                    "write table1.csv, table1.md and the figures of the [0.0417, 0.0963] case.")
    t1.add_argument("--out", default="results", metavar="DIR",
                    help="output folder (default: results/)")
    t1.add_argument("--jobs", default=None, metavar="N",
                    help="worker processes (default: min(2, CPU count))")

    run = sub.add_parser(
        "run", help="run one mission with one method",
        description="Run one mission with one method under a constant current and write "
                    "summary.json, trajectory.csv and trajectory.png.")
    run.add_argument("--mission", required=True, metavar="lawnmower|inspection|FILE",
                     help="built-in mission name, or a YAML/CSV waypoint file")
    from .controllers import METHODS

    run.add_argument("--method", required=True, choices=METHODS,
                     help="proposed (energy-optimal) or los (3D LOS benchmark)")
    run.add_argument("--current", default="0,0", metavar="VX,VY",
                     help="constant current, north and east components in m/s (default 0,0)")
    run.add_argument("--vehicle", default=None, metavar="FILE",
                     help="vehicle parameter YAML (default: DROP-Sphere)")
    run.add_argument("--out", default=os.path.join("results", "run"), metavar="DIR",
                     help="output folder (default: results/run)")
    run.add_argument("--max-time", default=None, metavar="S", dest="max_time",
                     help="stop the run after S seconds of simulated time "
                          "(default: from the path length)")

    bench = sub.add_parser(
        "bench", help="run the benchmark suite, write bench/results.json",
        description="Time the controller step, the plant and Table I, and compare our MPC "
                    "with CasADi + IPOPT and do-mpc on the same problems (those two need the "
                    "optional extra: pip install 'auvpf[bench]').")
    bench.add_argument("--out", default=os.path.join("bench", "results.json"), metavar="FILE")
    bench.add_argument("--quick", action="store_true", help="skip Table I and the NMPC loop")

    from .studies.command import add_parser as add_sweep_parser

    add_sweep_parser(sub)
    return parser


# ---------------------------------------------------------------------- validation
def parse_jobs(text: str | None, source: str = "--jobs") -> int:
    """``--jobs``: a whole number >= 1; None gives :func:`auvpf.experiments.default_jobs`."""
    from .experiments import default_jobs

    if text is None:
        return default_jobs()
    try:
        jobs = int(str(text).strip())
    except ValueError:
        raise InputError(source, "", f"expected a whole number >= 1, got {text!r}") from None
    if jobs < 1:
        raise InputError(source, "", f"expected a whole number >= 1, got {text!r}")
    return jobs


def parse_max_time(text: str | None, source: str = "--max-time") -> float | None:
    """``--max-time``: seconds of simulated time, 0 < S <= :data:`MAX_SIMULATED_TIME_S`; or None."""
    if text is None:
        return None
    try:
        value = float(str(text).strip())
    except ValueError:
        raise InputError(source, "", f"expected a number of seconds, got {text!r}") from None
    if not (math.isfinite(value) and 0.0 < value <= MAX_SIMULATED_TIME_S):
        raise InputError(source, "", f"expected a number of seconds > 0 and <= "
                                     f"{MAX_SIMULATED_TIME_S:g}, got {text!r}")
    return value


def check_time_limit(mission, max_time: float | None, source: str = "--mission") -> None:
    """Reject a run whose time limit (``--max-time`` or the default) is too long to log.

    The default limit is :func:`auvpf.simulation.default_max_time` (the path at 0.05 m/s plus
    600 s); above :data:`MAX_SIMULATED_TIME_S` the user has to pass ``--max-time``.
    """
    if max_time is not None:
        return
    from .simulation import default_max_time

    limit = default_max_time(mission)
    if not limit <= MAX_SIMULATED_TIME_S:
        raise InputError(source, "", f"the path is {mission.path_length:.6g} m long; its default "
                                     f"time limit {limit:.6g} s exceeds "
                                     f"{MAX_SIMULATED_TIME_S:g} s; pass --max-time "
                                     f"S <= {MAX_SIMULATED_TIME_S:g}")


def check_output_dir(path: str, source: str = "--out") -> Path:
    """``--out``: a folder that exists or can be created; nothing is created here.

    Raises
    ------
    InputError
        ``path`` is empty or has a NUL byte, exists as a file, its nearest existing ancestor
        is not a writable folder, or the operating system rejects the name (too long ...).
    """
    from .io import nearest_existing_ancestor

    path = check_path_text(path, source)
    out = Path(path)
    try:
        if out.exists() and not out.is_dir():
            raise InputError(source, "", f"{path} exists and is not a folder")
        base = nearest_existing_ancestor(out)
        if not base.is_dir():
            raise InputError(source, "", f"cannot create {path}: {base} is not a folder")
        if not os.access(base, os.W_OK | os.X_OK):
            raise InputError(source, "", f"cannot write to {base}")
        for part in out.parts:
            if len(os.fsencode(part)) > 255:
                raise InputError(source, "", f"a folder name in {path!r} is longer than 255 "
                                             f"bytes")
    except (OSError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(source, "", f"cannot use {path!r}: "
                                     f"{getattr(exc, 'strerror', None) or exc}") from None
    return out


def check_current_speed(current, vehicle, source: str = "--current",
                        vehicle_source: str | None = None) -> None:
    """Reject a current at least as fast as the vehicle's top steady relative speed.

    The top speed is ``2 T_max / X_u`` (m/s, both horizontal thrusters at ``T_max``); the
    vehicle cannot make headway against a current at least that fast.
    """
    top_speed = vehicle.max_surge_speed
    if current.speed >= top_speed:
        of = f" of {vehicle_source}" if vehicle_source else ""
        raise InputError(source, "speed",
                         f"current speed {current.speed:.4g} m/s is not below the vehicle's "
                         f"maximum steady relative speed 2 T_max / X_u = {top_speed:.4g} m/s"
                         f"{of}")


def _load_mission(text: str):
    from .missions import BUILTIN_MISSIONS, get_mission

    if text in BUILTIN_MISSIONS:
        return get_mission(text)
    check_path_text(text, "--mission")
    if not os.path.exists(text):
        raise InputError("--mission", "", f"{text!r} is neither a built-in mission "
                                          f"({', '.join(BUILTIN_MISSIONS)}) nor an existing file")
    return get_mission(text)


def _import_plots():
    """The plotting functions of :mod:`auvpf.plots`, imported lazily (before any run).

    They draw on :class:`matplotlib.figure.Figure` objects, so no display is needed.
    """
    from .io import OutputError

    try:
        from .plots import plot_energy_by_dof, plot_trajectory
    except ImportError as exc:
        raise OutputError(f"cannot make figures: {exc}; nothing written") from None
    return plot_trajectory, plot_energy_by_dof


# ---------------------------------------------------------------------- progress
class Progress:
    """Progress of the Table I cases on a stream: a bar on a TTY, plain lines otherwise.

    Parameters
    ----------
    stream : text stream
        Usually ``sys.stderr``.
    tty : bool or None
        Force the bar (True) or the plain lines (False); None asks ``stream.isatty()``.
    """

    def __init__(self, stream: TextIO, tty: bool | None = None, width: int = 30):
        self.stream = stream
        self.tty = bool(stream.isatty()) if tty is None else tty
        self.width = width
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int, case, wall_time_s: float) -> None:
        """Report that ``case`` finished (``done`` of ``total``) after ``wall_time_s`` s."""
        if not self.tty:
            self.stream.write(f"[{done}/{total}] {case.label}: done in {wall_time_s:.1f} s\n")
        else:
            filled = int(round(self.width * done / max(total, 1)))
            bar = "#" * filled + "." * (self.width - filled)
            elapsed = time.perf_counter() - self.start
            self.stream.write(f"\r[{bar}] {done}/{total}  {elapsed:6.0f} s  last: "
                              f"{case.label} ({wall_time_s:.1f} s)\x1b[K")
            if done == total:
                self.stream.write("\n")
        self.stream.flush()


# ---------------------------------------------------------------------- commands
def cmd_run(args: argparse.Namespace, stdout: TextIO) -> int:
    """``auvpf run``: one mission, one method; summary.json, trajectory.csv, trajectory.png."""
    from .controllers import ControllerSettings, make_controller
    from .currents import parse_current
    from .io import OutputSet
    from .metrics import summarize
    from .simulation import LOG_CSV_NAMES, SimulationSettings, log_with_units, simulate
    from .vehicle import default_vehicle, load_vehicle

    # validate everything first; nothing is created before this block is through
    vehicle = default_vehicle() if args.vehicle is None else \
        load_vehicle(check_path_text(args.vehicle, "--vehicle"))
    mission = _load_mission(args.mission)
    current = parse_current(args.current, source="--current")
    check_current_speed(current, vehicle, vehicle_source=args.vehicle)
    max_time = parse_max_time(args.max_time)
    check_time_limit(mission, max_time)
    out_dir = check_output_dir(args.out)
    plot_trajectory, _ = _import_plots()

    controller = make_controller(args.method, vehicle, ControllerSettings().for_mission(mission))
    result = simulate(vehicle, mission, controller, current,
                      settings=SimulationSettings(max_time_s=max_time))
    summary = summarize(result)

    with OutputSet(out_dir) as out:
        out.write_json("summary.json", summary)
        out.write_csv("trajectory.csv", log_with_units(result.log), LOG_CSV_NAMES.values())
        plot_trajectory({args.method: result}, mission, out.path("trajectory.png"))
    stdout.write(format_run_summary(summary, out_dir))
    if not result.completed:
        sys.stderr.write(f"error: {incomplete_reason(result)}; the outputs are in {out_dir}\n")
        return EXIT_INCOMPLETE
    return 0


def incomplete_reason(result) -> str:
    """Why a run did not complete, in one line (for stderr)."""
    t_end = float(result.log["t"][-1]) + result.dt if result.steps else 0.0
    total = result.waypoints_total
    if result.termination == "diverged":
        return (f"the run did not complete: the plant diverged at t = {t_end:.1f} s "
                f"(non-finite state or a speed above 50 m/s)")
    if result.termination == "missed_waypoints":
        return (f"the run did not complete: {result.missed_waypoints} of {total} waypoints "
                f"were passed without coming within {result.mission.acceptance_radius_m:g} m")
    if result.termination == "timeout":
        return (f"the run did not complete: the time limit of {result.max_time_s:g} s ran out "
                f"with {result.waypoints_reached} of {total} waypoints reached")
    return f"the run did not complete: {result.termination}"


def format_run_summary(summary: dict, out_dir: Path | str) -> str:
    """A few lines describing a run's summary (units in the labels)."""
    def num(value, fmt):
        return "n/a" if value is None or (isinstance(value, float) and math.isnan(value)) \
            else format(value, fmt)

    dof = summary.get("energy_by_dof_J", {})
    dof_text = ", ".join(f"{k} {v:.1f}" for k, v in dof.items())
    status = "completed" if summary["completed"] else f"NOT completed ({summary['termination']})"
    missed = summary.get("missed_waypoints", 0)
    missed_text = f", {missed} missed" if missed else ""
    return (f"{summary['mission']} / {summary['method']} under current "
            f"[{summary['current_x_mps']:g}, {summary['current_y_mps']:g}] m/s: {status}, "
            f"{summary['waypoints_reached']} of {summary['waypoints_total']} waypoints reached"
            f"{missed_text} (WP_1..WP_{summary['waypoints_total']}; WP_0 is the start)\n"
            f"  energy        {num(summary['energy_J'], '.1f')} J  ({dof_text})\n"
            f"  travel time   {num(summary['travel_time_s'], '.1f')} s\n"
            f"  cross-track   {num(summary['cross_track_m'], '.4f')} m (3D, mean)\n"
            f"  steps         {summary['steps']}, solver fallbacks "
            f"{summary['solver_fallbacks']}, infeasible setpoints "
            f"{summary['infeasible_setpoints']}\n"
            f"  written to    {out_dir}\n")


def cmd_table1(args: argparse.Namespace, stdout: TextIO, stderr: TextIO) -> int:
    """``auvpf table1``: the 20 cases, the comparison with the paper, tables and figures."""
    from . import experiments as ex
    from .io import OutputSet

    jobs = parse_jobs(args.jobs)
    out_dir = check_output_dir(args.out)
    paper = ex.load_paper_table()
    plot_trajectory, plot_energy_by_dof = _import_plots()

    cases = ex.table1_cases()
    run = ex.run_table1(jobs=jobs, progress=Progress(stderr), cases=cases)
    compared = ex.compare_with_paper(run.rows, paper)
    summary = ex.savings_summary(compared)
    stdout.write(ex.format_comparison_text(compared, summary))

    mission_names = list(dict.fromkeys(str(row["mission"]) for row in compared))
    with OutputSet(out_dir) as out:
        out.write_csv("table1.csv", ex.table1_csv_rows(compared), ex.TABLE1_CSV_COLUMNS)
        out.write_text("table1.md", ex.format_comparison_markdown(compared, summary))
        for mission_name in mission_names:
            results = run.results_for(mission_name, ex.FIGURE_CURRENT)
            if not results:
                continue
            mission = next(iter(results.values())).mission
            stem = re.sub(r"[^\w.-]", "_", mission_name)
            plot_trajectory(results, mission, out.path(f"trajectory_{stem}.png"))
            summaries = {method: _without_result(row) for method, row in
                         _rows_for(compared, mission_name, ex.FIGURE_CURRENT).items()}
            plot_energy_by_dof(summaries, out.path(f"energy_by_dof_{stem}.png"))
    stdout.write(f"\nwritten to {out_dir}: table1.csv, table1.md, trajectory_*.png, "
                 f"energy_by_dof_*.png\n")
    return 0


def _rows_for(rows, mission: str, current_xy) -> dict[str, dict]:
    """``{method: row}`` of one mission at one current, in row order."""
    from .experiments import current_key

    key = current_key(current_xy)
    return {str(r["method"]): r for r in rows if r["mission"] == mission
            and current_key((r["current_x_mps"], r["current_y_mps"])) == key}


def _without_result(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "result"}


# ---------------------------------------------------------------------- entry point
def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _join_negative_values(argv: list[str], options: Sequence[str] = ("--current",)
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


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM (like :class:`KeyboardInterrupt` on SIGINT)."""


def _on_signal(signum: int, frame) -> None:
    """SIGINT / SIGTERM: raise in the main process, so that staged outputs are discarded.

    In a worker process of ``table1`` (a fork, which inherits this handler) the signal takes
    its default action instead: the worker ends at once, without a traceback. The main
    process forwards the signal to its workers, so none keeps running on its own.
    """
    if os.getpid() != _on_signal.owner_pid:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    for child in multiprocessing.active_children():
        with contextlib.suppress(OSError):
            os.kill(child.pid, signum)
    if signum == signal.SIGTERM:
        raise Terminated(signum)
    raise KeyboardInterrupt


_on_signal.owner_pid = os.getpid()


@contextlib.contextmanager
def _signal_handlers() -> Iterator[None]:
    """Install :func:`_on_signal` for SIGINT and SIGTERM; restore the previous handlers after.

    Installed explicitly (not inherited): a process started with SIGINT ignored (a
    background job of a script) still ends cleanly on it. Only in the main thread.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    _on_signal.owner_pid = os.getpid()
    try:
        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, _on_signal)
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``auvpf`` command line.

    Parameters
    ----------
    argv : sequence of str or None
        Arguments without the program name; None reads ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit code: 0 success, 1 run or output failure, 2 bad input or usage, 130 interrupted
        (SIGINT), 143 terminated (SIGTERM).
    """
    from .io import OutputError

    parser = build_parser()
    try:
        args = parser.parse_args(_join_negative_values(
            list(sys.argv[1:] if argv is None else argv)))
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code) if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    stdout, stderr = sys.stdout, sys.stderr
    newline = "\n" if stderr.isatty() else ""  # end the line of the terminal's "^C"
    with _signal_handlers():
        try:
            if args.command == "run":
                return cmd_run(args, stdout)
            if args.command == "sweep":
                from .studies.command import cmd_sweep
                return cmd_sweep(args, stdout, stderr)
            if args.command == "bench":
                from .benchmark import main as bench_main
                return bench_main(["--out", args.out] + ["--quick"] * args.quick)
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
            raise
