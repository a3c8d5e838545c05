"""Wall-time benchmarks of the closed loop's parts, and what machine they ran on.

* :func:`time_controller_steps`: one :meth:`~auvpf.controllers.PathFollowingController.step`
  (stage-1 setpoints and both MPCs), replaying a closed-loop log through a fresh controller;
* :func:`time_plant_steps`: one :func:`~auvpf.simulation.plant_step` over a control period;
  :func:`time_plant_steps_in_turn`: the same for several currents, in turn;
* :func:`time_waypoint_scaling`: :func:`~auvpf.simulation.simulate` plus
  :func:`~auvpf.metrics.summarize` on one straight line split into more and more waypoints;
* :func:`timing_summary_us`: the statistics reported for each (median, p99, max, mean);
* :func:`machine_info`: platform, CPU, package versions and the source revision.

Wall times are :func:`time.perf_counter_ns` (timed sections) or :func:`time.perf_counter`
(whole runs), on the machine the benchmark runs on.
"""

from __future__ import annotations

import contextlib
import datetime
import importlib.metadata
import os
import platform
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..controllers import Segment, make_controller
from ..currents import ConstantCurrent, CurrentField
from ..metrics import summarize
from ..missions import Mission, make_mission
from ..runlog import STATE_COLUMNS, THRUST_COLUMNS, thrust_columns
from ..simulation import SimulationResult, SimulationSettings, fly, plant_step, simulate
from ..vehicle import Vehicle

#: Waypoint counts of :func:`time_waypoint_scaling` in the full suite (1, 999, 9,999 segments).
WAYPOINT_COUNTS: tuple[int, ...] = (2, 1_000, 10_000)
#: The straight level line of :func:`time_waypoint_scaling`: start and end (m, NED).
SCALING_LINE_M: tuple[tuple[float, float, float], tuple[float, float, float]] = (
    (0.0, 0.0, 0.0), (400.0, 0.0, 0.0))


# ---------------------------------------------------------------------- statistics
def timing_summary_us(times_ns: Sequence[int] | np.ndarray) -> dict:
    """Median, 99th percentile, max and mean (us) of wall times given in ns.

    Parameters
    ----------
    times_ns : sequence of int
        Wall times (ns), e.g. from :func:`time.perf_counter_ns`.

    Returns
    -------
    dict
        ``median``, ``p99``, ``max``, ``mean`` (us) and ``n``; the statistics are None for an
        empty sequence.
    """
    t = np.asarray(times_ns, dtype=float) / 1e3
    if t.size == 0:
        return {"median": None, "p99": None, "max": None, "mean": None, "n": 0}
    return {"median": float(np.median(t)), "p99": float(np.percentile(t, 99.0)),
            "max": float(t.max()), "mean": float(t.mean()), "n": int(t.size)}


# ---------------------------------------------------------------------- machine
def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def git_revision() -> dict | None:
    """``{"commit", "dirty"}`` of the git checkout holding this file, or None outside one."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                cwd=here, capture_output=True, text=True, timeout=10,
                                check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": bool(status.strip())}


def machine_info() -> dict:
    """Platform, CPU, Python and package versions, the auvpf source revision and the date.

    Returns
    -------
    dict
        ``date_utc`` (ISO 8601), ``platform``, ``machine``, ``cpu_model``, ``cpu_count``,
        ``cpu_affinity`` (CPUs this process may use), ``python``, ``versions`` (numpy, scipy,
        numba, daqp, casadi, do-mpc; None if not installed) and ``git``
        (:func:`git_revision`).
    """
    cpu_model = None
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu_model = line.split(":", 1)[1].strip()
                break
    affinity = None
    if hasattr(os, "sched_getaffinity"):
        affinity = len(os.sched_getaffinity(0))
    return {
        "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu_model": cpu_model or platform.processor() or None,
        "cpu_count": os.cpu_count(),
        "cpu_affinity": affinity,
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "versions": {name: _version(name) for name in
                     ("auvpf", "numpy", "scipy", "numba", "daqp", "casadi", "do-mpc")},
        "git": git_revision(),
    }


# ---------------------------------------------------------------------- control step, plant
def _log_columns(log: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """The columns ``names`` of a log as one C-contiguous ``(steps, len(names))`` array."""
    return np.ascontiguousarray(np.column_stack([log[c] for c in names]), dtype=float) \
        if len(log) else np.empty((0, len(names)))


def time_controller_steps(vehicle: Vehicle, result: SimulationResult,
                          current: CurrentField, warmup_steps: int = 50) -> dict:
    """Wall time of one control step, replaying a closed-loop log through a fresh controller.

    Parameters
    ----------
    vehicle : Vehicle
        The controller's model (the one ``result`` was run with).
    result : SimulationResult
        A run of ``result.method`` (its log gives the states, targets and times).
    current : CurrentField
        The current estimate the controller was given.
    warmup_steps : int
        Steps run first through a throw-away controller (compilation, caches).

    Returns
    -------
    dict
        :func:`timing_summary_us` of the step times (us) plus ``replay_max_thrust_diff_N``,
        the largest difference between the replayed and the logged thrusts (N): 0 means the
        replay made the same decisions as the closed loop.
    """
    log, wps = result.log, result.mission.waypoints
    states = _log_columns(log, STATE_COLUMNS)
    names = THRUST_COLUMNS if vehicle.is_legacy_layout else thrust_columns(vehicle.n_thrusters)
    logged = _log_columns(log, names)
    segments = [Segment(wps[int(k) - 1], wps[int(k)],
                        wps[int(k) + 1] if int(k) + 1 < len(wps) else None)
                for k in log["target"]]  # with the next waypoint, as simulate gives it
    currents = [np.asarray(current.velocity(s[0:3], float(t)), dtype=float)
                for s, t in zip(states, log["t"], strict=True)]
    warm = make_controller(result.method, vehicle, mission=result.mission)
    for i in range(min(warmup_steps, len(states))):
        warm.step(states[i], currents[i], segments[i])
    controller = make_controller(result.method, vehicle, mission=result.mission)
    times = np.empty(len(states), dtype=np.int64)
    thrusts = np.empty((len(states), len(names)))
    clock = time.perf_counter_ns
    for i in range(len(states)):
        start = clock()
        out = controller.step(states[i], currents[i], segments[i])
        times[i] = clock() - start
        thrusts[i] = out.thrusts
    summary = timing_summary_us(times)
    summary["replay_max_thrust_diff_N"] = float(np.max(np.abs(thrusts - logged))) \
        if len(log) else None
    return summary


def time_plant_steps(vehicle: Vehicle, result: SimulationResult,
                     current: CurrentField) -> dict:
    """Wall time of one :func:`~auvpf.simulation.plant_step` over one control period.

    Every logged state and its logged thrusts are integrated once (after one warm-up call),
    over ``result.dt`` with ``result.settings.substeps`` RK4 sub-steps.

    Returns
    -------
    dict
        :func:`timing_summary_us` (us), plus ``dt_s`` and ``substeps``.
    """
    dt, substeps = float(result.dt), int(result.settings.substeps)
    log = result.log
    states = _log_columns(log, STATE_COLUMNS)
    thrusts = _log_columns(log, THRUST_COLUMNS)
    if len(states):
        plant_step(vehicle, states[0], thrusts[0], current, 0.0, dt, substeps)
    times = np.empty(len(states), dtype=np.int64)
    clock = time.perf_counter_ns
    for i, t in enumerate(log["t"]):
        t = float(t)
        start = clock()
        plant_step(vehicle, states[i], thrusts[i], current, t, dt, substeps)
        times[i] = clock() - start
    summary = timing_summary_us(times)
    summary["dt_s"] = dt
    summary["substeps"] = substeps
    return summary


def time_plant_steps_in_turn(vehicle: Vehicle, result: SimulationResult,
                             currents: dict[str, CurrentField], rounds: int = 3) -> dict:
    """:func:`time_plant_steps` for each current, in turn, ``rounds`` times (so that machine
    noise hits each alike); for each current the round with the lowest median.

    Returns
    -------
    dict
        ``{name: time_plant_steps(...)}`` (us).
    """
    steps: dict[str, list[dict]] = {name: [] for name in currents}
    for _ in range(max(1, int(rounds))):
        for name, current in currents.items():
            steps[name].append(time_plant_steps(vehicle, result, current))
    return {name: min(rows, key=lambda row: row["median"]) for name, rows in steps.items()}


def tide_like(amplitude_mps: float = 0.05, period_s: float = 44714.0):
    """A tidal current of one M2-like constituent along north (m/s, s): the tide of the
    benchmark's sum of a grid and a tide."""
    from ..currents import TidalCurrent

    return TidalCurrent((0.0, 0.0, 0.0), [((amplitude_mps, 0.0, 0.0), period_s, 0.0)])


# ---------------------------------------------------------------------- gridded currents
def grid_like(current: CurrentField, mission: Mission, spacing_m: float = 2.0,
              margin_m: float = 20.0, depths_m: Sequence[float] = (0.0, 10.0, 20.0, 40.0),
              times_s: Sequence[float] = (0.0, 3600.0, 7200.0)):
    """``current`` sampled on a grid over the mission's box, as a gridded field.

    Axes every ``spacing_m`` (m) north and east, ``margin_m`` beyond the waypoints, at the
    given depths (m) and times (s): the layout of an ocean model's output, so that the plant
    runs the compiled trilinear-in-space, linear-in-time interpolation at every RK4 stage. A
    uniform ``current`` gives a field equal to it everywhere (the same runs, the same numbers).
    """
    from ..currents.grid import GriddedCurrent, TangentPlane, make_grid_arrays

    lo = mission.waypoints.min(axis=0) - margin_m
    hi = mission.waypoints.max(axis=0) + margin_m
    x = np.arange(lo[0], hi[0] + spacing_m, spacing_m)
    y = np.arange(lo[1], hi[1] + spacing_m, spacing_m)
    z, t = np.asarray(depths_m, dtype=float), np.asarray(times_s, dtype=float)
    vel = np.empty((len(t), len(z), len(x), len(y), 3))
    for it, tt in enumerate(t):
        for iz, zz in enumerate(z):
            for ix, xx in enumerate(x):
                for iy, yy in enumerate(y):
                    vel[it, iz, ix, iy] = current.velocity(np.array([xx, yy, zz]), tt)
    arrays = make_grid_arrays(x, y, z, t, vel, source="bench grid")
    return GriddedCurrent(arrays, TangentPlane(43.2, 7.3), source="bench grid")


def time_closed_loop(vehicle: Vehicle, mission: Mission, method: str,
                     currents: dict[str, CurrentField], repeats: int = 3) -> dict:
    """Wall time (s) of ``simulate`` for one mission and method under each current, median
    of ``repeats`` runs taken in turn (so that machine noise hits each current alike)."""
    walls: dict[str, list[float]] = {name: [] for name in currents}
    energies: dict[str, float] = {}
    for _ in range(max(1, int(repeats))):
        for name, current in currents.items():
            ctrl = make_controller(method, vehicle, mission=mission)
            start = time.perf_counter()
            result = simulate(vehicle, mission, ctrl, current)
            walls[name].append(time.perf_counter() - start)
            energies[name] = summarize(result)["energy_J"]
    out = {name: {"wall_s": float(np.median(w)), "walls_s": w, "energy_J": energies[name]}
           for name, w in walls.items()}
    names = list(currents)
    if len(names) == 2:
        out["ratio"] = out[names[1]]["wall_s"] / out[names[0]]["wall_s"]
    return out


# ---------------------------------------------------------------------- waypoint scaling
def line_mission(waypoints: int,
                 line_m: Sequence[Sequence[float]] = SCALING_LINE_M) -> Mission:
    """The straight line ``line_m = (start, end)`` (m, NED) split into ``waypoints`` evenly
    spaced waypoints (``waypoints - 1`` segments)."""
    start, end = (np.asarray(p, dtype=float) for p in line_m)
    return make_mission(np.linspace(start, end, int(waypoints)), source="bench",
                        name=f"line, {int(waypoints)} waypoints")


def time_waypoint_scaling(vehicle: Vehicle, counts: Sequence[int] = WAYPOINT_COUNTS,
                          line_m: Sequence[Sequence[float]] = SCALING_LINE_M,
                          method: str = "proposed") -> dict:
    """Wall time of ``simulate`` + ``summarize`` against the number of waypoints of one path.

    The same straight line (:func:`line_mission`) is split into each of ``counts`` waypoints
    and flown by ``method`` without current, with the default settings. A short run (1 s of
    simulated time) first loads or compiles the kernels.

    Parameters
    ----------
    vehicle : Vehicle
    counts : sequence of int
        Waypoint counts (>= 2), e.g. 2, 1,000 and 10,000.
    line_m : (start, end)
        The line's end points (m, NED).
    method : str

    Returns
    -------
    dict
        ``line_m``, ``length_m``, ``method``, ``current_mps`` ([0, 0]); ``runs``, one per
        count: ``waypoints``, ``segments``, ``wall_s`` (``simulate`` + ``summarize``, s),
        ``simulate_s``, ``summarize_s``, ``steps``, ``completed``, ``termination``,
        ``waypoints_reached``, ``missed_waypoints``, ``energy_J``, ``travel_time_s``; and
        ``wall_ratio``: the wall time of the last count over the first (``wall_ratio_of``
        names the two counts).
    """
    counts = [int(c) for c in counts]
    if not counts:
        raise ValueError("no waypoint counts given")
    current = ConstantCurrent(0.0, 0.0)
    warm_up = line_mission(counts[0], line_m)
    summarize(fly(method, vehicle, warm_up, current, settings=SimulationSettings(max_time_s=1.0)))
    runs = []
    clock = time.perf_counter
    for count in counts:
        mission = line_mission(count, line_m)
        controller = make_controller(method, vehicle, mission=mission)
        start = clock()
        result = simulate(vehicle, mission, controller, current)
        middle = clock()
        summary = summarize(result)
        end = clock()
        runs.append({"waypoints": count, "segments": count - 1, "wall_s": end - start,
                     "simulate_s": middle - start, "summarize_s": end - middle,
                     **{k: summary[k] for k in ("steps", "completed", "termination",
                                                "waypoints_reached", "missed_waypoints",
                                                "energy_J", "travel_time_s")}})
    first, last = runs[0]["wall_s"], runs[-1]["wall_s"]
    return {"line_m": [list(map(float, p)) for p in line_m],
            "length_m": float(warm_up.path_length), "method": method,
            "current_mps": [0.0, 0.0], "runs": runs,
            "wall_ratio": last / first if first > 0.0 else None,
            "wall_ratio_of": [counts[-1], counts[0]]}
