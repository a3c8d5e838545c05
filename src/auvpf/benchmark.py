"""Benchmark suite: speed of the controller, the plant and Table I, and our MPC side by side
with the nonlinear MPC tools a user would otherwise pick (issue 3).

What is measured (on the machine it runs on), and the keys of ``bench/results.json``:

1. ``controller_step_us.<method>.{median,p99,max}``: wall time (``time.perf_counter_ns``) of
   one full :meth:`~auvpf.controllers.PathFollowingController.step` (stage-1 setpoints and
   both MPCs), for each method, over every step of the lawnmower mission at the current
   [0.0417, 0.0963] m/s. The states of a closed-loop :func:`~auvpf.simulation.simulate` log
   are replayed, in order, through a fresh controller (after a warm-up on a throw-away one);
   the replayed thrusts are checked against the logged ones (``replay_max_thrust_diff_N``).
2. ``plant_step_us.{median,p99,max}``: one :func:`~auvpf.simulation.plant_step` over 0.1 s,
   replayed over the same log.
3. ``table1_wall_s``, ``table1_peak_rss_mb``: ``run_table1(jobs=2)`` in a fresh interpreter
   (``python -c``), so that start-up, imports and numba compilation or cache loading are
   counted. The peak memory is ``getrusage(RUSAGE_CHILDREN).ru_maxrss`` of this process after
   the child ended: the peak resident set of the *largest single process* of the child's tree
   (the main process or one worker), not their sum. ``table1.peak_pss_total_mb`` is the
   sampled peak of the whole tree (proportional set size: the pages the forked workers share
   with their parent counted once); ``table1.rss_mb_by_process`` gives each process's peak.
4. ``side_by_side.{horizontal,vertical}``: the MPC problems of eq. 10 and eq. 11 at states
   sampled along the same lawnmower run (measured plane state and the setpoints the
   controller used, from the log), solved by (a) our MPC (:class:`~auvpf.mpc.HorizontalMPC`,
   :class:`~auvpf.mpc.VerticalMPC`), (b) CasADi + IPOPT as a full nonlinear MPC
   (:class:`NonlinearPlaneMPC`), the reference for accuracy, and (c) do-mpc set up with the
   same model, cost and bounds (:class:`DoMPCPlaneMPC`). Times per solve, the speed-ups
   (their median time / ours), the first-move difference of ours against the reference and
   the relative difference of the optimal cost (both plans' costs evaluated by the same
   nonlinear RK4 rollout, :func:`plan_cost`). The states are evenly spaced in time, so most
   lie on straight legs near their setpoints; ``side_by_side.transients.{horizontal,vertical}``
   repeats the comparison at the states farthest from their setpoints
   (:func:`transient_problems_from_log`: the start, course transitions, saturated turns).
5. ``nmpc_loop_energy_rel_diff``, ``nmpc_loop_time_rel_diff``: one whole mission with the
   nonlinear reference MPC in the loop in place of ours (same stage 1), as fractions
   ``(ours - nmpc) / nmpc``; ``nmpc_loop.mission`` says which mission was run.

The common problem (k = 1..N is one period ahead up to the horizon; the current state,
k = 0, is not counted)::

    min_U  sum_{k=1}^{N} lambda (speed_k - speed_s)^2 + (angle_k - angle_s)^2 + rho |U|^2
    s.t.   x_{k+1} = RK4(f0(x_k) + B u_k, dt),  x_0 = measured,  |T| <= T_max,

with the plane dynamics of :func:`auvpf.mpc.horizontal_model` (``x = [u_r, v_r, r, psi]``,
pitch held at the measured ``theta``) and :func:`auvpf.mpc.vertical_model` (``x = [w_r, q,
theta]``, surge held at the measured ``u_r``). The yaw setpoint is unwrapped to lie within pi
of the measured yaw, as in our MPC. Our MPC solves the linearisation of this problem at the
measured state (see :mod:`auvpf.mpc`); the nonlinear MPCs solve it as stated.

CasADi and do-mpc are optional (``pip install auvpf[bench]``); without them their entries
are ``null`` with a note, and the rest still runs.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import importlib
import importlib.metadata
import json
import math
import os
import platform
import resource
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .controllers import PathFollowingController, Segment, make_controller
from .currents import ConstantCurrent
from .fossen import ssa
from .io import write_json_atomic
from .metrics import summarize
from .missions import get_mission
from .mpc import (
    HorizontalMPC,
    MPCSettings,
    VerticalMPC,
    horizontal_model,
    vertical_model,
)
from .qp import solve_box_qp, tracking_qp
from .simulation import SimulationResult, SimulationSettings, plant_step, simulate
from .vehicle import Vehicle, default_vehicle

#: The current of the benchmark runs ``(V_c^x, V_c^y)`` (m/s, NED): Table I's first case.
BENCH_CURRENT: tuple[float, float] = (0.0417, 0.0963)
#: The mission of the controller, plant and side-by-side benchmarks.
BENCH_MISSION = "lawnmower"
#: Methods whose control step is timed.
BENCH_METHODS: tuple[str, ...] = ("proposed", "los")
#: The planes: horizontal (eq. 10, thrusters T1, T2) and vertical (eq. 11, T3, T4).
PLANES: tuple[str, ...] = ("horizontal", "vertical")
#: Wall-time budget of the closed loop with the NMPC (s); a longer estimate runs the
#: (shorter) fallback mission instead.
NMPC_LOOP_BUDGET_S = 900.0
#: The shorter mission of the NMPC loop when the lawnmower would exceed the budget.
NMPC_FALLBACK_MISSION = "inspection"
#: IPOPT return statuses accepted as a solution.
IPOPT_SUCCESS = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})

#: ``progress(message)``: where the benchmark reports what it is doing.
ProgressCallback = Callable[[str], None]


# ---------------------------------------------------------------------- optional packages
def _optional_module(name: str):
    """Import ``name`` or return None if it is not installed (do-mpc's feature warnings off)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return importlib.import_module(name)
        except ImportError:
            return None


def _require(name: str, pip_name: str):
    module = _optional_module(name)
    if module is None:
        raise ImportError(f"{pip_name} is not installed; pip install 'auvpf[bench]'")
    return module


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def machine_info() -> dict:
    """Platform, CPU, Python and package versions, the auvpf source revision and the date.

    Returns
    -------
    dict
        ``date_utc`` (ISO 8601), ``platform``, ``machine``, ``cpu_model``, ``cpu_count``,
        ``cpu_affinity`` (CPUs this process may use), ``python``, ``versions`` (numpy, scipy,
        numba, daqp, casadi, do-mpc; None if not installed) and ``git`` (commit and whether
        the working tree had changes; None outside a git checkout).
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
        "git": _git_revision(),
    }


def _git_revision() -> dict | None:
    """``{"commit", "dirty"}`` of the checkout holding this file, or None."""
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


def relative_difference(ours: float | None, reference: float | None) -> float | None:
    """``(ours - reference) / reference`` (a fraction); None if either is missing or 0."""
    if ours is None or reference is None or reference == 0.0:
        return None
    if not (math.isfinite(ours) and math.isfinite(reference)):
        return None
    return (ours - reference) / reference


# ---------------------------------------------------------------------- 1-2: control step, plant
def _log_state(row) -> np.ndarray:
    """The 12-state ``[x, y, z, phi, theta, psi, u_r, v_r, w_r, p, q, r]`` of a log row."""
    return np.array([row[c] for c in ("x", "y", "z", "phi", "theta", "psi", "u_r", "v_r",
                                      "w_r", "p", "q", "r")], dtype=float)


def _log_thrusts(row) -> np.ndarray:
    return np.array([row["T1"], row["T2"], row["T3"], row["T4"]], dtype=float)


def time_controller_steps(vehicle: Vehicle, result: SimulationResult,
                          current: ConstantCurrent, warmup_steps: int = 50) -> dict:
    """Wall time of one control step, replaying a closed-loop log through a fresh controller.

    Parameters
    ----------
    vehicle : Vehicle
        The controller's model (the one ``result`` was run with).
    result : SimulationResult
        A run of ``result.method`` (its log gives the states, targets and times).
    current : ConstantCurrent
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
    states = [_log_state(row) for row in log]
    segments = [Segment(wps[int(row["target"]) - 1], wps[int(row["target"])]) for row in log]
    currents = [np.asarray(current.velocity(s[0:3], float(row["t"])), dtype=float)
                for s, row in zip(states, log, strict=True)]
    warm = make_controller(result.method, vehicle)
    for i in range(min(warmup_steps, len(states))):
        warm.step(states[i], currents[i], segments[i])
    controller = make_controller(result.method, vehicle)
    times = np.empty(len(states), dtype=np.int64)
    thrusts = np.empty((len(states), 4))
    clock = time.perf_counter_ns
    for i in range(len(states)):
        start = clock()
        out = controller.step(states[i], currents[i], segments[i])
        times[i] = clock() - start
        thrusts[i] = out.thrusts
    logged = np.array([_log_thrusts(row) for row in log]).reshape(-1, 4)
    summary = timing_summary_us(times)
    summary["replay_max_thrust_diff_N"] = float(np.max(np.abs(thrusts - logged))) \
        if len(log) else None
    return summary


def time_plant_steps(vehicle: Vehicle, result: SimulationResult, current: ConstantCurrent,
                     settings: SimulationSettings | None = None) -> dict:
    """Wall time of one :func:`~auvpf.simulation.plant_step` over one control period.

    Every logged state and its logged thrusts are integrated once (after one warm-up call).

    Returns
    -------
    dict
        :func:`timing_summary_us` (us), plus ``dt_s`` and ``substeps``.
    """
    settings = settings or SimulationSettings()
    log = result.log
    states = [_log_state(row) for row in log]
    thrusts = [_log_thrusts(row) for row in log]
    if states:
        plant_step(vehicle, states[0], thrusts[0], current, 0.0, settings.dt, settings.substeps)
    times = np.empty(len(states), dtype=np.int64)
    clock = time.perf_counter_ns
    for i, row in enumerate(log):
        t = float(row["t"])
        start = clock()
        plant_step(vehicle, states[i], thrusts[i], current, t, settings.dt, settings.substeps)
        times[i] = clock() - start
    summary = timing_summary_us(times)
    summary["dt_s"] = settings.dt
    summary["substeps"] = settings.substeps
    return summary


# ---------------------------------------------------------------------- 3: Table I
_TABLE1_CHILD = """\
import json, resource, time
start = time.perf_counter()
from auvpf.experiments import run_table1
run = run_table1(jobs={jobs})
print(json.dumps({{"rows": len(run.rows), "inner_wall_s": time.perf_counter() - start,
                  "self_maxrss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                  "children_maxrss": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}}))
"""


def _maxrss_mb(value: float) -> float:
    """``ru_maxrss`` in MB (KiB on Linux, bytes on macOS)."""
    return float(value) / (1024.0 * 1024.0 if sys.platform == "darwin" else 1024.0)


def _process_tree(root: int) -> list[int]:
    """``root`` and its descendants (Linux ``/proc``; just ``[root]`` elsewhere)."""
    parents: dict[int, list[int]] = {}
    with contextlib.suppress(OSError):
        for entry in os.scandir("/proc"):
            if not entry.name.isdigit():
                continue
            try:
                stat = Path(entry.path, "stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            parents.setdefault(ppid, []).append(int(entry.name))
    tree, todo = [], [root]
    while todo:
        pid = todo.pop()
        tree.append(pid)
        todo.extend(parents.get(pid, []))
    return tree


def _pss_kb(pid: int) -> int:
    """Proportional set size of ``pid`` (KiB; shared pages split between their users), 0 if
    unknown."""
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return 0


class _TreeMemorySampler:
    """Largest summed PSS of a process tree, sampled every ``interval_s`` in a thread."""

    def __init__(self, pid: int, interval_s: float = 0.25):
        self.pid, self.interval_s = pid, interval_s
        self.peak_kb = 0
        self.samples = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            total = sum(_pss_kb(pid) for pid in _process_tree(self.pid))
            self.peak_kb = max(self.peak_kb, total)
            self.samples += 1
            self._stop.wait(self.interval_s)

    def __enter__(self) -> _TreeMemorySampler:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def time_table1(jobs: int = 2, python: str | None = None, timeout_s: float = 3600.0) -> dict:
    """Wall time and peak memory of ``run_table1(jobs=jobs)`` in a fresh interpreter.

    Parameters
    ----------
    jobs : int
        Worker processes of :func:`auvpf.experiments.run_table1`.
    python : str or None
        The interpreter (None: this one, ``sys.executable``).
    timeout_s : float
        Give up after this long (s).

    Returns
    -------
    dict
        ``wall_s`` (s, start of the interpreter to its exit, measured here),
        ``peak_rss_mb`` (MB, ``RUSAGE_CHILDREN`` ``ru_maxrss`` of this process after the
        child ended: the largest single process of the child's tree; meaningful when no
        larger child ran before), ``rss_mb_by_process`` (the child's own peak, its largest
        worker's, and ``sum_upper_bound`` = own + ``jobs`` x worker, which counts pages the
        forked workers share with their parent several times), ``peak_pss_total_mb`` (the
        largest sum over the process tree of the proportional set size, each shared page
        counted once, sampled every 0.25 s; Linux only, else None), ``rows``, ``jobs``.

    Raises
    ------
    RuntimeError
        The child failed or did not run all cases.
    """
    code = _TABLE1_CHILD.format(jobs=int(jobs))
    start = time.perf_counter()
    proc = subprocess.Popen([python or sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    with _TreeMemorySampler(proc.pid) as sampler:
        try:
            stdout, stderr = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise RuntimeError(f"run_table1 did not finish in {timeout_s:.0f} s") from None
    wall = time.perf_counter() - start
    peak = _maxrss_mb(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    if proc.returncode != 0:
        raise RuntimeError(f"run_table1 failed (exit code {proc.returncode}): "
                           f"{stderr.strip()[-2000:]}")
    report = json.loads(stdout.strip().splitlines()[-1])
    own, worker = _maxrss_mb(report["self_maxrss"]), _maxrss_mb(report["children_maxrss"])
    return {"wall_s": wall, "inner_wall_s": float(report["inner_wall_s"]),
            "peak_rss_mb": peak, "rows": int(report["rows"]), "jobs": int(jobs),
            "peak_pss_total_mb": sampler.peak_kb / 1024.0 if sampler.peak_kb else None,
            "memory_samples": sampler.samples,
            "rss_mb_by_process": {"main": own, "largest_worker": worker,
                                  "sum_upper_bound": own + int(jobs) * worker}}


# ---------------------------------------------------------------------- 4: the plane problems
@dataclass(frozen=True)
class PlaneProblem:
    """One tracking-MPC problem, eq. (10) or eq. (11), at a measured state.

    Attributes
    ----------
    plane : {"horizontal", "vertical"}
    x0 : numpy.ndarray
        Measured plane state: horizontal ``[u_r, v_r, r, psi]`` (m/s, m/s, rad/s, rad),
        vertical ``[w_r, q, theta]`` (m/s, rad/s, rad).
    parameter : float
        Held constant over the horizon: horizontal the pitch ``theta`` (rad), vertical the
        relative surge ``u_r`` (m/s).
    speed_setpoint : float
        ``u_r,s`` or ``w_r,s`` (m/s).
    angle_setpoint : float
        ``psi_s`` or ``theta_s`` (rad) as stage 1 gave it (the yaw is unwrapped in
        :attr:`angle_reference`).
    log_index : int
        Row of the log the problem was taken from (-1: none).
    """

    plane: str
    x0: np.ndarray
    parameter: float
    speed_setpoint: float
    angle_setpoint: float
    log_index: int = -1

    def __post_init__(self):
        if self.plane not in PLANES:
            raise ValueError(f"plane must be one of {PLANES}, got {self.plane!r}")
        x0 = np.array(self.x0, dtype=float)
        if x0.shape != (_state_size(self.plane),):
            raise ValueError(f"{self.plane} state must have {_state_size(self.plane)} values")
        x0.setflags(write=False)
        object.__setattr__(self, "x0", x0)

    @property
    def angle_reference(self) -> float:
        """The tracked angle (rad); the yaw setpoint within pi of the measured yaw."""
        if self.plane == "horizontal":
            psi = float(self.x0[3])
            return psi + float(ssa(self.angle_setpoint - psi))
        return float(self.angle_setpoint)


def _state_size(plane: str) -> int:
    return 4 if plane == "horizontal" else 3


def _output_indices(plane: str) -> tuple[int, int]:
    """Indices of the tracked speed and angle in the plane's state."""
    return (0, 3) if plane == "horizontal" else (0, 2)


def _speed_weight(plane: str, settings: MPCSettings) -> float:
    return settings.surge_weight if plane == "horizontal" else settings.heave_weight


def problem_at(log: np.ndarray, index: int, plane: str) -> PlaneProblem:
    """The ``plane``'s MPC problem at row ``index`` of a closed-loop log.

    The measured plane state and the setpoints the controller used at that row
    (``u_r_s, psi_s`` for the horizontal plane, ``w_r_s, theta_s`` for the vertical one).
    """
    row = log[int(index)]
    if plane == "horizontal":
        return PlaneProblem("horizontal", [row["u_r"], row["v_r"], row["r"], row["psi"]],
                            float(row["theta"]), float(row["u_r_s"]), float(row["psi_s"]),
                            int(index))
    return PlaneProblem("vertical", [row["w_r"], row["q"], row["theta"]], float(row["u_r"]),
                        float(row["w_r_s"]), float(row["theta_s"]), int(index))


def problems_from_log(log: np.ndarray, count: int = 50) -> dict[str, list[PlaneProblem]]:
    """Both planes' MPC problems at ``count`` states evenly spaced in time along a log.

    Parameters
    ----------
    log : numpy structured array
        A :class:`~auvpf.simulation.SimulationResult` log (columns of
        :data:`~auvpf.simulation.LOG_COLUMNS`).
    count : int
        Number of states (fewer if the log is shorter).

    Returns
    -------
    dict
        ``{"horizontal": [...], "vertical": [...]}`` of :class:`PlaneProblem`
        (:func:`problem_at`).
    """
    n = len(log)
    indices = np.unique(np.linspace(0, n - 1, min(count, n)).round().astype(int)) if n else []
    return {plane: [problem_at(log, int(i), plane) for i in indices] for plane in PLANES}


def transient_problems_from_log(log: np.ndarray, plane: str, count: int = 50,
                                min_separation: int = 10,
                                settings: MPCSettings | None = None) -> list[PlaneProblem]:
    """The ``count`` problems of ``plane`` farthest from their setpoints along a log.

    The states are ranked by the tracking cost of the measured state, ``lambda (speed -
    speed_s)^2 + (angle - angle_s)^2`` (yaw error wrapped to +-pi), and picked greedily at
    least ``min_separation`` steps apart: course transitions, the start, saturated turns,
    where a linearisation is most likely to be off.

    Returns
    -------
    list of PlaneProblem
        In log order.
    """
    settings = settings or MPCSettings()
    if plane == "horizontal":
        speed_err = log["u_r"] - log["u_r_s"]
        angle_err = ssa(log["psi_s"] - log["psi"])
    else:
        speed_err = log["w_r"] - log["w_r_s"]
        angle_err = log["theta_s"] - log["theta"]
    score = _speed_weight(plane, settings) * speed_err ** 2 + angle_err ** 2
    chosen: list[int] = []
    for i in np.argsort(-score, kind="stable"):
        if all(abs(int(i) - j) >= min_separation for j in chosen):
            chosen.append(int(i))
            if len(chosen) >= count:
                break
    return [problem_at(log, i, plane) for i in sorted(chosen)]


# ---------------------------------------------------------------------- numeric model and cost
def plane_rhs(vehicle: Vehicle, plane: str, x: np.ndarray, u: np.ndarray,
              parameter: float) -> np.ndarray:
    """``x_dot = f0(x) + B u`` of :func:`~auvpf.mpc.horizontal_model` or
    :func:`~auvpf.mpc.vertical_model` (the models our MPC linearises)."""
    if plane == "horizontal":
        f0, _A, B = horizontal_model(vehicle, x, parameter)
    else:
        f0, _A, B = vertical_model(vehicle, x, parameter)
    return f0 + B @ u


def rk4_step(vehicle: Vehicle, plane: str, x: np.ndarray, u: np.ndarray, parameter: float,
             dt: float, substeps: int = 1) -> np.ndarray:
    """Classical RK4 of :func:`plane_rhs` over ``dt`` (s) with the input held."""
    h = dt / substeps
    for _ in range(substeps):
        k1 = plane_rhs(vehicle, plane, x, u, parameter)
        k2 = plane_rhs(vehicle, plane, x + 0.5 * h * k1, u, parameter)
        k3 = plane_rhs(vehicle, plane, x + 0.5 * h * k2, u, parameter)
        k4 = plane_rhs(vehicle, plane, x + h * k3, u, parameter)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def plan_cost(vehicle: Vehicle, problem: PlaneProblem, plan: np.ndarray,
              settings: MPCSettings | None = None, rk4_substeps: int = 1) -> float:
    """The nonlinear cost of a thrust plan (module docstring), by an RK4 rollout.

    Parameters
    ----------
    plan : numpy.ndarray
        ``(N, 2)`` thrusts (N), or the ``2N`` vector ``[T_a(0), T_b(0), T_a(1), ...]``.

    Returns
    -------
    float
        ``sum_{k=1}^{N} lambda (speed_k - speed_s)^2 + (angle_k - angle_s)^2 + rho |U|^2``.
    """
    settings = settings or MPCSettings()
    U = np.asarray(plan, dtype=float).reshape(settings.horizon, 2)
    si, ai = _output_indices(problem.plane)
    lam = _speed_weight(problem.plane, settings)
    speed_ref, angle_ref = problem.speed_setpoint, problem.angle_reference
    x = np.array(problem.x0, dtype=float)
    cost = settings.input_weight * float(np.sum(U * U))
    for k in range(settings.horizon):
        x = rk4_step(vehicle, problem.plane, x, U[k], problem.parameter, settings.dt,
                     rk4_substeps)
        cost += lam * (x[si] - speed_ref) ** 2 + (x[ai] - angle_ref) ** 2
    return float(cost)


def our_mpc(vehicle: Vehicle, plane: str, settings: MPCSettings | None = None):
    """Our tracking MPC of ``plane`` (:class:`~auvpf.mpc.HorizontalMPC` or ``VerticalMPC``)."""
    settings = settings or MPCSettings()
    return HorizontalMPC(vehicle, settings) if plane == "horizontal" \
        else VerticalMPC(vehicle, settings)


def our_first_move(mpc, problem: PlaneProblem) -> np.ndarray:
    """``mpc.solve`` on ``problem`` (the call the controller makes): ``[T_a, T_b]`` (N)."""
    x = problem.x0
    if problem.plane == "horizontal":
        return mpc.solve(x[0], x[1], x[2], x[3], problem.parameter, problem.speed_setpoint,
                         problem.angle_setpoint)
    return mpc.solve(problem.parameter, x[0], x[1], x[2], problem.speed_setpoint,
                     problem.angle_setpoint)


def _cold_start(mpc) -> None:
    """Forget ``mpc``'s warm start (previous plan), if it keeps one."""
    reset = getattr(mpc, "reset", None)
    if callable(reset):
        reset()


def our_plan(vehicle: Vehicle, problem: PlaneProblem,
             settings: MPCSettings | None = None) -> np.ndarray:
    """Our MPC's whole plan ``(N, 2)`` (N): the same linearised QP as ``solve``, all moves.

    Built from :func:`~auvpf.mpc.tracking_qp` and :func:`~auvpf.mpc.solve_box_qp` with the
    plane model linearised at the measured state (see :mod:`auvpf.mpc`).
    """
    settings = settings or MPCSettings()
    x0 = np.array(problem.x0, dtype=float)
    if problem.plane == "horizontal":
        f0, A, B = horizontal_model(vehicle, x0, problem.parameter)
    else:
        f0, A, B = vertical_model(vehicle, x0, problem.parameter)
    si, ai = _output_indices(problem.plane)
    H, f = tracking_qp(np.asarray(f0, dtype=float), np.asarray(A, dtype=float),
                       np.asarray(B, dtype=float), x0, np.array([si, ai], dtype=np.int64),
                       np.array([_speed_weight(problem.plane, settings), 1.0]),
                       np.array([problem.speed_setpoint, problem.angle_reference]),
                       settings.horizon, settings.dt, settings.input_weight)
    bound = np.full(2 * settings.horizon, vehicle.T_max)
    U, status, _iterations = solve_box_qp(H, f, -bound, bound)
    if status < 1:
        raise FloatingPointError(f"QP solver failed (status {status})")
    return np.asarray(U, dtype=float).reshape(settings.horizon, 2)


# ---------------------------------------------------------------------- CasADi models
def casadi_plane_rhs(vehicle: Vehicle, plane: str):
    """The plane dynamics as a CasADi function ``f(x, u, p) -> x_dot``.

    The equations of :func:`auvpf.mpc.horizontal_model` (``p`` = pitch) and
    :func:`auvpf.mpc.vertical_model` (``p`` = relative surge), written in CasADi symbols;
    :func:`casadi_model_mismatch` checks them against auvpf's numeric models.
    """
    ca = _require("casadi", "casadi")
    v = vehicle
    n = _state_size(plane)
    x, u, p = ca.SX.sym("x", n), ca.SX.sym("u", 2), ca.SX.sym("p")
    m11 = v.m - v.X_udot
    if plane == "horizontal":
        m22, m66 = v.m - v.Y_vdot, v.I_z - v.N_rdot
        ur, vr, r = x[0], x[1], x[2]
        rhs = ca.vertcat(
            (u[0] + u[1] - v.X_u * ur + m22 * vr * r - (v.W - v.B) * ca.sin(p)) / m11,
            (-v.Y_v * vr - m11 * ur * r) / m22,
            (v.l_2 * (u[0] - u[1]) - v.N_r * r - (m22 - m11) * ur * vr) / m66,
            r / ca.cos(p))
    else:
        m33, m55, mzg = v.m - v.Z_wdot, v.I_y - v.M_qdot, v.m * v.z_g
        bg_z, bg_x = v.z_g * v.W - v.z_b * v.B, v.x_g * v.W - v.x_b * v.B
        w, q, th = x[0], x[1], x[2]
        rhs = ca.vertcat(
            (u[0] + u[1] - v.Z_w * w + (m11 * p + mzg * q) * q + (v.W - v.B) * ca.cos(th))
            / m33,
            (v.l_1 * (u[0] - u[1]) - v.M_q * q - (m11 - m33) * p * w - mzg * q * w
             - bg_z * ca.sin(th) - bg_x * ca.cos(th)) / m55,
            q)
    return ca.Function(f"{plane}_rhs", [x, u, p], [rhs])


def casadi_rk4(rhs, dt: float, substeps: int = 1):
    """CasADi function ``F(x, u, p)``: RK4 of ``rhs`` over ``dt`` (s), input held."""
    ca = _require("casadi", "casadi")
    n = rhs.size1_in(0)
    x, u, p = ca.SX.sym("x", n), ca.SX.sym("u", 2), ca.SX.sym("p")
    h = dt / substeps
    xk = x
    for _ in range(substeps):
        k1 = rhs(xk, u, p)
        k2 = rhs(xk + 0.5 * h * k1, u, p)
        k3 = rhs(xk + 0.5 * h * k2, u, p)
        k4 = rhs(xk + h * k3, u, p)
        xk = xk + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function("rk4", [x, u, p], [xk])


def casadi_model_mismatch(vehicle: Vehicle, samples: int = 200, seed: int = 0) -> dict:
    """Largest difference between :func:`casadi_plane_rhs` and auvpf's plane models.

    Evaluated at random states, thrusts and parameters in the operating range.

    Returns
    -------
    dict
        ``{"horizontal": max |dx_dot|, "vertical": ...}`` (SI units).
    """
    rng = np.random.default_rng(seed)
    out = {}
    for plane in PLANES:
        f = casadi_plane_rhs(vehicle, plane)
        worst = 0.0
        for _ in range(samples):
            x = rng.uniform(-1.0, 1.0, _state_size(plane)) * np.array(
                [1.0, 0.5, 1.0, 3.0][:_state_size(plane)])
            u = rng.uniform(-vehicle.T_max, vehicle.T_max, 2)
            p = float(rng.uniform(-0.6, 0.6) if plane == "horizontal" else rng.uniform(-1, 1))
            diff = np.asarray(f(x, u, p)).ravel() - plane_rhs(vehicle, plane, x, u, p)
            worst = max(worst, float(np.max(np.abs(diff))))
        out[plane] = worst
    return out


# ---------------------------------------------------------------------- (b) CasADi + IPOPT
@dataclass
class NLPSolution:
    """A solution of the nonlinear MPC problem.

    Attributes
    ----------
    plan : numpy.ndarray
        ``(N, 2)`` thrusts (N), ``plan[0]`` the first move.
    states : numpy.ndarray
        ``(N, n)`` predicted states ``x(1) ... x(N)``.
    cost : float
        The optimal cost (module docstring).
    success : bool
        IPOPT's return status is in :data:`IPOPT_SUCCESS`.
    status : str
        IPOPT's return status.
    iterations : int
    solve_time_ns : int
        Wall time of the solver call (ns).
    """

    plan: np.ndarray
    states: np.ndarray
    cost: float
    success: bool
    status: str
    iterations: int
    solve_time_ns: int


class NonlinearPlaneMPC:
    """Nonlinear MPC of one plane with CasADi and IPOPT: the accuracy reference.

    Multiple shooting: the decision vector is ``[U; X]`` with ``U = [T_a(0), T_b(0), ...,
    T_b(N-1)]`` and ``X = [x(1); ...; x(N)]``; the shooting constraints are ``x(k+1) =
    RK4(x(k), u(k))`` (``rk4_substeps`` classical RK4 steps per period) with ``x(0)`` the
    measured state; bounds ``|T| <= T_max``; the cost of the module docstring, exact Hessian.

    Parameters
    ----------
    vehicle : Vehicle
    plane : {"horizontal", "vertical"}
    settings : MPCSettings or None
        Horizon, period, weights (the same as our MPC's).
    rk4_substeps : int
    warm_start : bool
        Start each :meth:`solve` from the previous solution shifted by one period (primal
        variables), as an MPC in a loop would. :meth:`solve_problem` starts cold unless given
        a guess.
    ipopt_options : dict or None
        Extra IPOPT options (``{"tol": 1e-10}``), added to ``print_level 0``, ``sb yes``.
    """

    def __init__(self, vehicle: Vehicle, plane: str, settings: MPCSettings | None = None,
                 rk4_substeps: int = 1, warm_start: bool = False,
                 ipopt_options: dict | None = None):
        ca = _require("casadi", "casadi")
        if plane not in PLANES:
            raise ValueError(f"plane must be one of {PLANES}, got {plane!r}")
        self.vehicle, self.plane = vehicle, plane
        self.settings = settings or MPCSettings()
        self.warm_start = warm_start
        s, n = self.settings, _state_size(plane)
        N = s.horizon
        self._n = n
        step = casadi_rk4(casadi_plane_rhs(vehicle, plane), s.dt, rk4_substeps)
        U = ca.SX.sym("U", 2, N)
        X = ca.SX.sym("X", n, N)
        P = ca.SX.sym("P", n + 3)  # x0, parameter, speed reference, angle reference
        x0, par, speed_ref, angle_ref = P[0:n], P[n], P[n + 1], P[n + 2]
        si, ai = _output_indices(plane)
        lam = _speed_weight(plane, s)
        cost = s.input_weight * ca.sumsqr(U)
        gaps = []
        xk = x0
        for k in range(N):
            gaps.append(X[:, k] - step(xk, U[:, k], par))
            xk = X[:, k]
            cost += lam * (xk[si] - speed_ref) ** 2 + (xk[ai] - angle_ref) ** 2
        w = ca.vertcat(ca.vec(U), ca.vec(X))
        opts = {"print_time": False,
                "ipopt": {"print_level": 0, "sb": "yes", **(ipopt_options or {})}}
        self._solver = ca.nlpsol(f"nmpc_{plane}", "ipopt",
                                 {"x": w, "f": cost, "g": ca.vertcat(*gaps), "p": P}, opts)
        self._lbx = np.concatenate([np.full(2 * N, -vehicle.T_max), np.full(n * N, -np.inf)])
        self._ubx = np.concatenate([np.full(2 * N, vehicle.T_max), np.full(n * N, np.inf)])
        self._previous: np.ndarray | None = None
        self.solve_times_ns: list[int] = []
        self.failures = 0

    def reset(self) -> None:
        """Forget the warm start, the solve times and the failure count."""
        self._previous = None
        self.solve_times_ns = []
        self.failures = 0

    def cold_guess(self, problem: PlaneProblem) -> np.ndarray:
        """Zero thrusts and the measured state held over the horizon."""
        N = self.settings.horizon
        return np.concatenate([np.zeros(2 * N), np.tile(problem.x0, N)])

    def solve_problem(self, problem: PlaneProblem,
                      initial_guess: np.ndarray | None = None) -> NLPSolution:
        """Solve the nonlinear MPC problem at ``problem`` (cold start unless a guess is given).

        Parameters
        ----------
        problem : PlaneProblem
        initial_guess : numpy.ndarray or None
            ``[U; X]`` (see the class docstring); None: :meth:`cold_guess`.
        """
        if problem.plane != self.plane:
            raise ValueError(f"a {problem.plane} problem given to the {self.plane} NMPC")
        N, n = self.settings.horizon, self._n
        guess = self.cold_guess(problem) if initial_guess is None else initial_guess
        p = np.concatenate([problem.x0, [problem.parameter, problem.speed_setpoint,
                                         problem.angle_reference]])
        start = time.perf_counter_ns()
        sol = self._solver(x0=guess, p=p, lbx=self._lbx, ubx=self._ubx, lbg=0.0, ubg=0.0)
        elapsed = time.perf_counter_ns() - start
        stats = self._solver.stats()
        w = np.asarray(sol["x"], dtype=float).ravel()
        status = str(stats.get("return_status", "unknown"))
        return NLPSolution(plan=w[:2 * N].reshape(N, 2), states=w[2 * N:].reshape(N, n),
                           cost=float(sol["f"]), success=status in IPOPT_SUCCESS and
                           bool(np.all(np.isfinite(w))), status=status,
                           iterations=int(stats.get("iter_count", -1)),
                           solve_time_ns=int(elapsed))

    def _shifted_guess(self, problem: PlaneProblem) -> np.ndarray | None:
        if not self.warm_start or self._previous is None:
            return None
        N, n = self.settings.horizon, self._n
        U = self._previous[:2 * N].reshape(N, 2)
        X = self._previous[2 * N:].reshape(N, n)
        U = np.vstack([U[1:], U[-1:]])
        X = np.vstack([X[1:], X[-1:]])
        return np.concatenate([U.ravel(), X.ravel()])

    def first_move(self, problem: PlaneProblem) -> np.ndarray:
        """The first move ``[T_a, T_b]`` (N), warm-started if enabled.

        Raises
        ------
        FloatingPointError
            IPOPT did not converge (the controller then holds its previous thrusts).
        """
        sol = self.solve_problem(problem, self._shifted_guess(problem))
        self.solve_times_ns.append(sol.solve_time_ns)
        if not sol.success:
            self.failures += 1
            self._previous = None
            raise FloatingPointError(f"IPOPT failed ({sol.status})")
        self._previous = np.concatenate([sol.plan.ravel(), sol.states.ravel()])
        return np.clip(sol.plan[0], -self.vehicle.T_max, self.vehicle.T_max)


class NonlinearHorizontalMPC(NonlinearPlaneMPC):
    """Eq. (10) as a nonlinear MPC, with :meth:`auvpf.mpc.HorizontalMPC.solve`'s signature."""

    def __init__(self, vehicle: Vehicle, settings: MPCSettings | None = None, **kwargs):
        super().__init__(vehicle, "horizontal", settings, **kwargs)

    def solve(self, u_r: float, v_r: float, r: float, psi: float, theta: float,
              u_r_setpoint: float, psi_setpoint: float) -> np.ndarray:
        """First move ``[T1, T2]`` (N); arguments as :meth:`auvpf.mpc.HorizontalMPC.solve`."""
        return self.first_move(PlaneProblem("horizontal", [u_r, v_r, r, psi], float(theta),
                                            float(u_r_setpoint), float(psi_setpoint)))


class NonlinearVerticalMPC(NonlinearPlaneMPC):
    """Eq. (11) as a nonlinear MPC, with :meth:`auvpf.mpc.VerticalMPC.solve`'s signature."""

    def __init__(self, vehicle: Vehicle, settings: MPCSettings | None = None, **kwargs):
        super().__init__(vehicle, "vertical", settings, **kwargs)

    def solve(self, u_r: float, w_r: float, q: float, theta: float, w_r_setpoint: float,
              theta_setpoint: float) -> np.ndarray:
        """First move ``[T3, T4]`` (N); arguments as :meth:`auvpf.mpc.VerticalMPC.solve`."""
        return self.first_move(PlaneProblem("vertical", [w_r, q, theta], float(u_r),
                                            float(w_r_setpoint), float(theta_setpoint)))


def nmpc_controller(method: str, vehicle: Vehicle, rk4_substeps: int = 1,
                    ipopt_options: dict | None = None) -> PathFollowingController:
    """A controller of ``method`` whose two tracking MPCs are the nonlinear reference MPCs.

    Stage 1 (setpoints) is unchanged; ``horizontal_mpc`` and ``vertical_mpc`` are replaced by
    warm-started :class:`NonlinearHorizontalMPC` and :class:`NonlinearVerticalMPC`.
    """
    controller = make_controller(method, vehicle)
    mpc_settings = controller.settings.mpc
    controller.horizontal_mpc = NonlinearHorizontalMPC(
        vehicle, mpc_settings, rk4_substeps=rk4_substeps, warm_start=True,
        ipopt_options=ipopt_options)
    controller.vertical_mpc = NonlinearVerticalMPC(
        vehicle, mpc_settings, rk4_substeps=rk4_substeps, warm_start=True,
        ipopt_options=ipopt_options)
    return controller


# ---------------------------------------------------------------------- (c) do-mpc
class DoMPCPlaneMPC:
    """The same plane problem set up in do-mpc (what a user would pick instead of auvpf).

    A discrete-time do-mpc model ``x+ = RK4(x, u)`` (the RK4 map of :class:`NonlinearPlaneMPC`)
    with the references and the held parameter as time-varying parameters; do-mpc's stage cost
    ``lterm = lambda (speed - speed_s)^2 + (angle - angle_s)^2 + rho |u|^2`` at k = 0..N-1 and
    ``mterm`` the tracking term at k = N. do-mpc also charges the k = 0 tracking term, which
    the measured state fixes: the minimiser is the same as ours. IPOPT output is suppressed;
    no move penalty (``rterm``) is set.

    Each :meth:`first_move` resets do-mpc's initial guess to zero thrusts and the measured
    state (the same cold start as the reference) and calls ``make_step``.
    """

    def __init__(self, vehicle: Vehicle, plane: str, settings: MPCSettings | None = None,
                 rk4_substeps: int = 1):
        ca = _require("casadi", "casadi")
        do_mpc = _require("do_mpc", "do-mpc")
        if plane not in PLANES:
            raise ValueError(f"plane must be one of {PLANES}, got {plane!r}")
        self.vehicle, self.plane = vehicle, plane
        self.settings = s = settings or MPCSettings()
        with _quiet():
            self._mpc, self._template = self._setup(ca, do_mpc, vehicle, plane, s,
                                                    rk4_substeps)

    @staticmethod
    def _setup(ca, do_mpc, vehicle, plane, s, rk4_substeps):
        n = _state_size(plane)
        step = casadi_rk4(casadi_plane_rhs(vehicle, plane), s.dt, rk4_substeps)
        model = do_mpc.model.Model("discrete", "SX")
        x = model.set_variable("_x", "x", (n, 1))
        u = model.set_variable("_u", "u", (2, 1))
        ref = model.set_variable("_tvp", "ref", (2, 1))
        par = model.set_variable("_tvp", "par")
        model.set_rhs("x", step(x, u, par))
        model.setup()
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = s.horizon
        mpc.settings.t_step = s.dt
        mpc.settings.n_robust = 0
        mpc.settings.store_full_solution = False
        mpc.settings.supress_ipopt_output()
        si, ai = _output_indices(plane)
        tracking = _speed_weight(plane, s) * (x[si] - ref[0]) ** 2 + (x[ai] - ref[1]) ** 2
        mpc.set_objective(mterm=tracking, lterm=tracking + s.input_weight * ca.sumsqr(u))
        mpc.bounds["lower", "_u", "u"] = -vehicle.T_max * np.ones((2, 1))
        mpc.bounds["upper", "_u", "u"] = vehicle.T_max * np.ones((2, 1))
        template = mpc.get_tvp_template()
        mpc.set_tvp_fun(lambda _t_now: template)
        mpc.setup()
        return mpc, template

    def first_move(self, problem: PlaneProblem) -> tuple[np.ndarray, int]:
        """``(first move [T_a, T_b] (N), wall time of make_step (ns))`` for ``problem``."""
        if problem.plane != self.plane:
            raise ValueError(f"a {problem.plane} problem given to the {self.plane} do-mpc MPC")
        for k in range(self.settings.horizon + 1):
            self._template["_tvp", k, "ref"] = np.array(
                [problem.speed_setpoint, problem.angle_reference])
            self._template["_tvp", k, "par"] = problem.parameter
        x0 = np.array(problem.x0, dtype=float).reshape(-1, 1)
        mpc = self._mpc
        mpc.x0 = x0
        mpc.u0 = np.zeros((2, 1))
        mpc.set_initial_guess()
        with _quiet():
            start = time.perf_counter_ns()
            u0 = mpc.make_step(x0)
            elapsed = time.perf_counter_ns() - start
        return np.asarray(u0, dtype=float).ravel(), int(elapsed)


@contextlib.contextmanager
def _quiet():
    """Silence stdout and warnings (do-mpc prints and warns about its defaults)."""
    with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


# ---------------------------------------------------------------------- side by side
def side_by_side(vehicle: Vehicle, problems: Sequence[PlaneProblem],
                 settings: MPCSettings | None = None, *, with_do_mpc: bool = True,
                 rk4_substeps: int = 1, repeats: int = 20, reference_repeats: int = 3) -> dict:
    """Our MPC, CasADi + IPOPT and do-mpc on the same problems of one plane.

    Parameters
    ----------
    vehicle : Vehicle
    problems : sequence of PlaneProblem
        All of one plane.
    settings : MPCSettings or None
        The MPC settings of all three (horizon, period, weights).
    with_do_mpc : bool
        Also solve with do-mpc (skipped with a note if do-mpc is not installed).
    rk4_substeps : int
        RK4 steps per period in the nonlinear MPCs and in the cost rollout.
    repeats : int
        Our MPC is timed this many times per problem (it takes microseconds), each from a
        cold start (its warm start, if it keeps one, is reset first): like the references,
        it solves each problem from scratch.
    reference_repeats : int
        IPOPT and do-mpc are timed this many times per problem (each from the same cold
        start, so with the same result). The median per problem is used for all three, then
        the median over the problems: one solve slowed down by another process on the
        machine does not move the figure.

    Returns
    -------
    dict
        ``ours_solve_us_median``, ``ipopt_solve_us_median``, ``do_mpc_solve_us_median`` (us),
        ``speedup_vs_ipopt`` and ``speedup_vs_do_mpc`` (their median / ours),
        ``first_move_diff_max_N`` and ``first_move_diff_median_N`` (max over the two thrusts
        of ``|ours - IPOPT|``, N), ``cost_rel_diff_median`` and ``cost_rel_diff_max``
        (``(J(ours) - J(IPOPT)) / J(IPOPT)``, both plans' nonlinear RK4 cost; ``_min`` below
        zero beyond round-off would mean IPOPT stopped short of the optimum),
        ``do_mpc_vs_ipopt_first_move_diff_max_N``, ``ours_plan_vs_solve_max_N`` (our plan
        rebuilt by :func:`our_plan` against ``solve``'s first move: 0 up to round-off),
        ``ipopt_failures``, ``saturated`` (problems whose reference first move is at a thrust
        limit), ``samples`` and the per-problem values under ``per_problem``.

    Raises
    ------
    ImportError
        CasADi is not installed.
    """
    settings = settings or MPCSettings()
    problems = list(problems)
    if not problems:
        raise ValueError("no problems given")
    plane = problems[0].plane
    if any(p.plane != plane for p in problems):
        raise ValueError("all problems must be of one plane")
    ours = our_mpc(vehicle, plane, settings)
    nlp = NonlinearPlaneMPC(vehicle, plane, settings, rk4_substeps=rk4_substeps)
    notes = []
    dompc = None
    if with_do_mpc:
        if _optional_module("do_mpc") is None:
            notes.append("do-mpc is not installed (pip install 'auvpf[bench]'): not compared")
        else:
            dompc = DoMPCPlaneMPC(vehicle, plane, settings, rk4_substeps=rk4_substeps)
    # warm-up: compilation and first-call overheads are not part of a solve
    our_first_move(ours, problems[0])
    nlp.solve_problem(problems[0])
    if dompc is not None:
        dompc.first_move(problems[0])

    clock = time.perf_counter_ns
    rows = []
    for prob in problems:
        times = []
        for _ in range(max(1, repeats)):
            _cold_start(ours)
            start = clock()
            move = our_first_move(ours, prob)
            times.append(clock() - start)
        plan = our_plan(vehicle, prob, settings)
        refs = [nlp.solve_problem(prob) for _ in range(max(1, reference_repeats))]
        ref = refs[0]
        cost_ours = plan_cost(vehicle, prob, plan, settings, rk4_substeps)
        cost_ref = plan_cost(vehicle, prob, ref.plan, settings, rk4_substeps)
        move = np.asarray(move, dtype=float)
        row = {"log_index": prob.log_index, "ours_us": float(np.median(times)) / 1e3,
               "ipopt_us": float(np.median([r.solve_time_ns for r in refs])) / 1e3,
               "ipopt_success": ref.success,
               "ipopt_iterations": ref.iterations,
               "first_move_diff_N": float(np.max(np.abs(move - ref.plan[0]))),
               "plan_consistency_N": float(np.max(np.abs(plan[0] - move))),
               "saturated": bool(np.max(np.abs(ref.plan[0])) >= vehicle.T_max - 1e-6),
               "cost_ours": cost_ours, "cost_ipopt": cost_ref,
               "cost_rel_diff": relative_difference(cost_ours, cost_ref)}
        if dompc is not None:
            solves = [dompc.first_move(prob) for _ in range(max(1, reference_repeats))]
            dmove = solves[0][0]
            row["do_mpc_us"] = float(np.median([t for _m, t in solves])) / 1e3
            row["do_mpc_vs_ipopt_N"] = float(np.max(np.abs(dmove - ref.plan[0])))
        rows.append(row)

    def med(key):
        vals = [r[key] for r in rows if r.get(key) is not None]
        return float(np.median(vals)) if vals else None

    def worst(key):
        vals = [r[key] for r in rows if r.get(key) is not None]
        return float(np.max(vals)) if vals else None

    ok = [r for r in rows if r["ipopt_success"]]
    diffs = [r["first_move_diff_N"] for r in ok]
    cost_diffs = [r["cost_rel_diff"] for r in ok if r["cost_rel_diff"] is not None]
    ours_us, ipopt_us, dompc_us = med("ours_us"), med("ipopt_us"), med("do_mpc_us")
    return {
        "samples": len(rows),
        "ours_solve_us_median": ours_us,
        "ipopt_solve_us_median": ipopt_us,
        "do_mpc_solve_us_median": dompc_us,
        "speedup_vs_ipopt": ipopt_us / ours_us if ipopt_us and ours_us else None,
        "speedup_vs_do_mpc": dompc_us / ours_us if dompc_us and ours_us else None,
        "first_move_diff_max_N": float(np.max(diffs)) if diffs else None,
        "first_move_diff_median_N": float(np.median(diffs)) if diffs else None,
        "cost_rel_diff_median": float(np.median(cost_diffs)) if cost_diffs else None,
        "cost_rel_diff_max": float(np.max(cost_diffs)) if cost_diffs else None,
        "cost_rel_diff_min": float(np.min(cost_diffs)) if cost_diffs else None,
        "do_mpc_vs_ipopt_first_move_diff_max_N": worst("do_mpc_vs_ipopt_N"),
        "ours_plan_vs_solve_max_N": worst("plan_consistency_N"),
        "ipopt_failures": len(rows) - len(ok),
        "saturated": sum(1 for r in rows if r["saturated"]),
        "ipopt_iterations_median": med("ipopt_iterations"),
        "rk4_substeps": rk4_substeps,
        "repeats": {"ours": max(1, repeats), "ipopt": max(1, reference_repeats),
                    "do_mpc": max(1, reference_repeats) if dompc is not None else 0},
        "notes": notes,
        "per_problem": rows,
    }


# ---------------------------------------------------------------------- 5: NMPC in the loop
def nmpc_loop(vehicle: Vehicle, mission_name: str, current: ConstantCurrent,
              method: str = "proposed", ours: SimulationResult | None = None,
              rk4_substeps: int = 1) -> dict:
    """One mission with the nonlinear reference MPCs in the loop, against ours.

    Parameters
    ----------
    vehicle : Vehicle
    mission_name : str
        Built-in mission name or mission file.
    current : ConstantCurrent
    method : str
        Stage 1 of this method is used by both loops.
    ours : SimulationResult or None
        Our run of the same mission, method and current (None: run it here).
    rk4_substeps : int

    Returns
    -------
    dict
        ``energy_rel_diff`` and ``time_rel_diff`` (``(ours - nmpc) / nmpc``, fractions),
        ``cross_track_rel_diff``, both runs' summaries (``ours``, ``nmpc``: energy J, travel
        time s, cross-track m, completed, steps, solver fallbacks), the NMPC's per-solve time
        (us) per plane and the loop's wall time (s).
    """
    mission = get_mission(mission_name)
    if ours is None:
        ours = simulate(vehicle, mission, make_controller(method, vehicle), current)
    controller = nmpc_controller(method, vehicle, rk4_substeps=rk4_substeps)
    start = time.perf_counter()
    nmpc = simulate(vehicle, mission, controller, current)
    wall = time.perf_counter() - start
    keys = ("energy_J", "travel_time_s", "cross_track_m", "completed", "termination", "steps",
            "solver_fallbacks")
    s_ours, s_nmpc = summarize(ours), summarize(nmpc)
    return {
        "mission": mission.name,
        "method": method,
        "energy_rel_diff": relative_difference(s_ours["energy_J"], s_nmpc["energy_J"]),
        "time_rel_diff": relative_difference(s_ours["travel_time_s"], s_nmpc["travel_time_s"]),
        "cross_track_rel_diff": relative_difference(s_ours["cross_track_m"],
                                                    s_nmpc["cross_track_m"]),
        "ours": {k: s_ours[k] for k in keys},
        "nmpc": {k: s_nmpc[k] for k in keys},
        "nmpc_solve_us": {
            "horizontal": timing_summary_us(controller.horizontal_mpc.solve_times_ns),
            "vertical": timing_summary_us(controller.vertical_mpc.solve_times_ns)},
        "nmpc_ipopt_failures": {"horizontal": controller.horizontal_mpc.failures,
                                "vertical": controller.vertical_mpc.failures},
        "wall_s": wall,
        "rk4_substeps": rk4_substeps,
    }


# ---------------------------------------------------------------------- the suite
@dataclass
class _Results:
    """The results being collected, written after every section (``complete`` at the end)."""

    path: Path
    data: dict = field(default_factory=dict)

    def checkpoint(self) -> None:
        write_json_atomic(self.path, self.data)


def run_benchmarks(out_path: Path | str = "bench/results.json", quick: bool = False,
                   progress: ProgressCallback | None = print, samples: int = 50,
                   vehicle: Vehicle | None = None) -> dict:
    """Run the benchmark suite and write its results as JSON (atomically).

    Parameters
    ----------
    out_path : path-like
        The JSON file (its folder is created). It is rewritten after every section with
        ``"complete": false``, and a last time with ``"complete": true``.
    quick : bool
        Skip Table I and the NMPC loop (their entries are None) and compare only 6 states
        of each kind side by side; for a first look, not for the quoted figures.
    progress : callable or None
        ``progress(message)`` before each section (None: silent).
    samples : int
        States sampled along the lawnmower run for the side-by-side comparison.
    vehicle : Vehicle or None
        None: DROP-Sphere (:func:`auvpf.vehicle.default_vehicle`).

    Returns
    -------
    dict
        What was written (see the module docstring for the keys).
    """
    say = progress or (lambda _msg: None)
    vehicle = default_vehicle() if vehicle is None else vehicle
    path = Path(out_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    current = ConstantCurrent(*BENCH_CURRENT)
    have_casadi = _optional_module("casadi") is not None
    have_do_mpc = _optional_module("do_mpc") is not None
    mpc_settings = MPCSettings()
    res = _Results(path, {
        "complete": False, "quick": bool(quick), "machine": machine_info(),
        "setup": {"mission": BENCH_MISSION, "current_mps": list(BENCH_CURRENT),
                  "mpc": {"horizon": mpc_settings.horizon, "dt_s": mpc_settings.dt,
                          "surge_weight": mpc_settings.surge_weight,
                          "heave_weight": mpc_settings.heave_weight,
                          "input_weight": mpc_settings.input_weight}},
        "notes": []})
    data, notes = res.data, res.data["notes"]

    # 3. Table I first: RUSAGE_CHILDREN is a maximum over every child this process has had
    if quick:
        data["table1_wall_s"] = data["table1_peak_rss_mb"] = data["table1"] = None
        notes.append("quick: Table I not timed")
    else:
        say("[bench] Table I: run_table1(jobs=2) in a fresh interpreter ...")
        t1 = time_table1(jobs=2)
        data["table1_wall_s"], data["table1_peak_rss_mb"], data["table1"] = \
            t1["wall_s"], t1["peak_rss_mb"], t1
        res.checkpoint()

    # 1. controller step, 2. plant step
    mission = get_mission(BENCH_MISSION)
    runs: dict[str, SimulationResult] = {}
    data["controller_step_us"] = {}
    for method in BENCH_METHODS:
        say(f"[bench] closed loop: {BENCH_MISSION} / {method} ...")
        runs[method] = simulate(vehicle, mission, make_controller(method, vehicle), current)
        say(f"[bench] controller step: replaying {runs[method].steps} steps of {method} ...")
        data["controller_step_us"][method] = time_controller_steps(vehicle, runs[method],
                                                                   current)
    say("[bench] plant step ...")
    data["plant_step_us"] = time_plant_steps(vehicle, runs["proposed"], current)
    data["lawnmower_runs"] = {m: {k: v for k, v in summarize(r).items()
                                  if k in ("energy_J", "travel_time_s", "cross_track_m",
                                           "completed", "steps", "solver_fallbacks")}
                              for m, r in runs.items()}
    res.checkpoint()

    # 4. side by side: evenly spaced states, then the states farthest from their setpoints
    count = 6 if quick else samples
    log = runs["proposed"].log
    uniform = problems_from_log(log, count)
    transients = {plane: transient_problems_from_log(log, plane, count, settings=mpc_settings)
                  for plane in PLANES}
    if not have_casadi:
        data["side_by_side"] = None
        notes.append("casadi is not installed (pip install 'auvpf[bench]'): no side-by-side "
                     "comparison and no NMPC loop")
    else:
        data["casadi_model_mismatch"] = casadi_model_mismatch(vehicle)
        sbs: dict = {"method": "proposed", "mission": BENCH_MISSION,
                     "sampling": "horizontal, vertical: states evenly spaced in time along "
                                 "the run; transients: the states with the largest tracking "
                                 "cost, >= 10 steps apart",
                     "transients": {}}
        data["side_by_side"] = sbs
        if not have_do_mpc:
            notes.append("do-mpc is not installed (pip install 'auvpf[bench]'): not compared")
        for label, sets in (("evenly spaced", uniform), ("transients", transients)):
            for plane in PLANES:
                say(f"[bench] side by side, {plane}, {label}: {len(sets[plane])} problems, "
                    f"ours / IPOPT{' / do-mpc' if have_do_mpc else ''} ...")
                out = side_by_side(vehicle, sets[plane], mpc_settings, with_do_mpc=have_do_mpc)
                if label == "transients":
                    sbs["transients"][plane] = out
                else:
                    sbs[plane] = out
        res.checkpoint()

    # 5. NMPC in the loop
    data["nmpc_loop_energy_rel_diff"] = data["nmpc_loop_time_rel_diff"] = None
    data["nmpc_loop"] = None
    if quick:
        notes.append("quick: no NMPC loop")
    elif have_casadi:
        per_step_s = sum(data["side_by_side"][p]["ipopt_solve_us_median"] for p in PLANES) / 1e6
        estimate = per_step_s * runs["proposed"].steps
        mission_name, ours = BENCH_MISSION, runs["proposed"]
        if estimate > NMPC_LOOP_BUDGET_S:
            mission_name, ours = NMPC_FALLBACK_MISSION, None
            notes.append(f"NMPC loop on {NMPC_FALLBACK_MISSION}: the lawnmower was estimated "
                         f"at {estimate:.0f} s > {NMPC_LOOP_BUDGET_S:.0f} s")
        say(f"[bench] NMPC in the loop: {mission_name}, proposed (the lawnmower estimated at "
            f"{estimate:.0f} s from the cold IPOPT solve times) ...")
        loop = nmpc_loop(vehicle, mission_name, current, "proposed", ours)
        loop["estimated_lawnmower_s"] = estimate
        data["nmpc_loop"] = loop
        data["nmpc_loop_energy_rel_diff"] = loop["energy_rel_diff"]
        data["nmpc_loop_time_rel_diff"] = loop["time_rel_diff"]

    data["complete"] = True
    res.checkpoint()
    return data


# ---------------------------------------------------------------------- the table
def _fmt(value, spec: str = ".1f", none: str = "n/a") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return none
    return format(value, spec)


def format_results_table(results: dict) -> str:
    """The benchmark results as a plain-text table (for the terminal and the README).

    Parameters
    ----------
    results : dict
        What :func:`run_benchmarks` returned or wrote; missing entries show as ``n/a``.

    Returns
    -------
    str
        Several lines, ending with a newline.
    """
    m = results.get("machine") or {}
    v = m.get("versions") or {}
    lines = [f"auvpf benchmark, {m.get('date_utc', 'n/a')}"
             f"{' (quick)' if results.get('quick') else ''}",
             f"machine: {m.get('platform', 'n/a')}, {m.get('cpu_model') or 'CPU n/a'}, "
             f"{m.get('cpu_count', 'n/a')} CPUs; {m.get('python', 'n/a')}",
             "versions: " + ", ".join(f"{k} {v[k] or 'n/a'}" for k in sorted(v)), ""]
    setup = results.get("setup") or {}
    cur = setup.get("current_mps") or BENCH_CURRENT
    lines.append(f"control step, {setup.get('mission', BENCH_MISSION)} at "
                 f"[{cur[0]:g}, {cur[1]:g}] m/s   median us    p99 us    max us   steps")
    steps = results.get("controller_step_us") or {}
    for method in sorted(steps, key=lambda k: (BENCH_METHODS + (k,)).index(k)):
        st = steps[method]
        lines.append(f"  {method:<36}{_fmt(st.get('median')):>10}{_fmt(st.get('p99')):>10}"
                     f"{_fmt(st.get('max')):>10}{st.get('n', 0):>8}")
    ps = results.get("plant_step_us") or {}
    lines.append(f"  {'plant, one 0.1 s period':<36}{_fmt(ps.get('median')):>10}"
                 f"{_fmt(ps.get('p99')):>10}{_fmt(ps.get('max')):>10}{ps.get('n', 0):>8}")
    lines.append("")
    if results.get("table1_wall_s") is None:
        lines.append("Table I, 20 runs, 2 processes: n/a")
    else:
        pss = (results.get("table1") or {}).get("peak_pss_total_mb")
        lines.append(f"Table I, 20 runs, 2 processes: {_fmt(results['table1_wall_s'])} s wall, "
                     f"peak RSS {_fmt(results.get('table1_peak_rss_mb'), '.0f')} MB "
                     f"(largest process), all processes {_fmt(pss, '.0f')} MB (PSS)")
    lines.append("")
    sbs = results.get("side_by_side")
    if sbs:
        lines.append("side by side, per solve    ours us  IPOPT us  do-mpc us   x IPOPT  "
                     "x do-mpc  |dT| max N  |dT| med N  cost rel med")
        sets = [(plane, sbs.get(plane)) for plane in PLANES]
        short = {"horizontal": "horiz.", "vertical": "vert."}
        sets += [(f"{short[plane]} transients", (sbs.get("transients") or {}).get(plane))
                 for plane in PLANES]
        for label, p in sets:
            if not p:
                continue
            lines.append(
                f"  {label + ' (' + str(p.get('samples')) + ')':<24}"
                f"{_fmt(p.get('ours_solve_us_median')):>9}"
                f"{_fmt(p.get('ipopt_solve_us_median'), '.0f'):>10}"
                f"{_fmt(p.get('do_mpc_solve_us_median'), '.0f'):>11}"
                f"{_fmt(p.get('speedup_vs_ipopt'), '.0f'):>10}"
                f"{_fmt(p.get('speedup_vs_do_mpc'), '.0f'):>10}"
                f"{_fmt(p.get('first_move_diff_max_N'), '.3g'):>12}"
                f"{_fmt(p.get('first_move_diff_median_N'), '.2g'):>12}"
                f"{_fmt(p.get('cost_rel_diff_median'), '.2e'):>14}")
    else:
        lines.append("side by side: n/a (casadi not installed)")
    loop = results.get("nmpc_loop")
    if loop:
        lines.append("")
        lines.append(f"NMPC in the loop ({loop['mission']}, {loop['method']}): energy "
                     f"{_fmt(loop['nmpc']['energy_J'])} J vs ours {_fmt(loop['ours']['energy_J'])}"
                     f" J ({_fmt(_pct(loop.get('energy_rel_diff')), '+.2g')} %), time "
                     f"{_fmt(loop['nmpc']['travel_time_s'])} s vs ours "
                     f"{_fmt(loop['ours']['travel_time_s'])} s "
                     f"({_fmt(_pct(loop.get('time_rel_diff')), '+.2g')} %)")
    else:
        lines.append("")
        lines.append("NMPC in the loop: n/a")
    for note in results.get("notes") or []:
        lines.append(f"note: {note}")
    return "\n".join(lines) + "\n"


def _pct(fraction: float | None) -> float | None:
    return None if fraction is None else 100.0 * fraction


# ---------------------------------------------------------------------- command line
def main(argv: Sequence[str] | None = None) -> int:
    """``auvpf bench``: run the suite, print the table, write the JSON.

    Parameters
    ----------
    argv : sequence of str or None
        ``[--out FILE] [--quick]``; None reads ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success, 2 on a usage error.
    """
    parser = argparse.ArgumentParser(
        prog="auvpf bench",
        description="Benchmark suite: control and plant step times, Table I wall time and "
                    "memory, our MPC side by side with CasADi + IPOPT and do-mpc, and the "
                    "nonlinear MPC in the loop. Prints a table and writes JSON.")
    parser.add_argument("--out", default=os.path.join("bench", "results.json"), metavar="FILE",
                        help="results file (default: bench/results.json)")
    parser.add_argument("--quick", action="store_true",
                        help="skip Table I and the NMPC loop, 6 states side by side")
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else 2

    def progress(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    results = run_benchmarks(args.out, quick=args.quick, progress=progress)
    sys.stdout.write(format_results_table(results))
    sys.stdout.write(f"\nwritten to {args.out}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
