"""The navigation filter's step, and the control step with the filter in front of it.

Both replay a closed-loop log (the true states and currents of a run) through a fresh
:class:`auvpf.navigation.FilterNavigation` with the typical sensor suite:

* ``filter_step_us``: one :meth:`~auvpf.navigation.FilterNavigation.observe` (the noise
  draws, the sensor models, the prediction, the updates and the outputs: what the closed loop
  pays per step), and ``filter_kernel_us``: the compiled
  :func:`~auvpf.navigation.navigation_step` alone;
* ``control_step_with_filter_us``: ``observe`` and the controller's
  :meth:`~auvpf.controllers.PathFollowingController.step` on the filter's state and current
  estimate, per step (the controller's decisions differ from the logged ones: it sees the
  estimates); ``controller_alone`` is the controller's part of it, and
  ``controller_on_truth`` the same step of a second controller given the true state, timed in
  the same loop (side by side: what the estimates cost the controller).
"""

from __future__ import annotations

import time

import numpy as np

from ..controllers import Segment, make_controller
from ..navigation import FilterNavigation, navigation_step
from ..runlog import CURRENT_COLUMNS, STATE_COLUMNS
from ..sensors import load_sensor_suite
from ..simulation import SimulationResult
from ..vehicle import Vehicle
from .timing import timing_summary_us

#: The suite of the benchmark.
BENCH_SUITE = "typical"


def _columns(log: np.ndarray, names) -> np.ndarray:
    return np.ascontiguousarray(np.column_stack([log[n] for n in names]))


def time_filter_steps(result: SimulationResult, warmup_steps: int = 50) -> dict:
    """Wall time of one filter step over a run's log (see the module docstring).

    Returns
    -------
    dict
        ``observe``: :func:`~auvpf.bench.timing.timing_summary_us` of
        :meth:`FilterNavigation.observe`; ``kernel``: of the compiled step alone.
    """
    log = result.log
    states, currents = _columns(log, STATE_COLUMNS), _columns(log, CURRENT_COLUMNS)
    suite = load_sensor_suite(BENCH_SUITE)
    nav = FilterNavigation(suite, result.mission.waypoints[0], result.dt, seed=0)
    for i in range(min(warmup_steps, len(states))):
        nav.observe(float(log["t"][i]), states[i], currents[i])
    nav.reset()
    clock = time.perf_counter_ns
    observe = np.empty(len(states), dtype=np.int64)
    for i in range(len(states)):
        start = clock()
        nav.observe(float(log["t"][i]), states[i], currents[i])
        observe[i] = clock() - start
    nav.reset()
    rng = np.random.default_rng(0)
    noise = rng.standard_normal((len(states), 15))
    uniform = rng.random((len(states), 1))
    zero = np.zeros(3)
    meas, valid = np.zeros(15), np.zeros(5, dtype=np.bool_)
    told, told_current = np.empty(12), np.empty(3)
    kernel = np.empty(len(states), dtype=np.int64)
    for i in range(len(states)):
        t = float(log["t"][i])
        start = clock()
        navigation_step(nav.cfg, nav.state, t, states[i], currents[i], zero, noise[i],
                        uniform[i], meas, valid, told, told_current)
        kernel[i] = clock() - start
    return {"suite": BENCH_SUITE, "observe": timing_summary_us(observe),
            "kernel": timing_summary_us(kernel)}


def time_control_with_filter(vehicle: Vehicle, result: SimulationResult,
                             warmup_steps: int = 50) -> dict:
    """Wall time of the filter step plus the control step on its estimates, per step, over a
    run's log (its true states, currents and targets)."""
    log, wps = result.log, result.mission.waypoints
    states, currents = _columns(log, STATE_COLUMNS), _columns(log, CURRENT_COLUMNS)
    segments = [Segment(wps[int(k) - 1], wps[int(k)],
                        wps[int(k) + 1] if int(k) + 1 < len(wps) else None)
                for k in log["target"]]
    suite = load_sensor_suite(BENCH_SUITE)
    nav = FilterNavigation(suite, wps[0], result.dt, seed=0)
    warm = make_controller(result.method, vehicle, mission=result.mission)
    for i in range(min(warmup_steps, len(states))):
        est, cur, _ = nav.observe(float(log["t"][i]), states[i], currents[i])
        warm.step(est, cur, segments[i])
    nav.reset()
    controller = make_controller(result.method, vehicle, mission=result.mission)
    clock = time.perf_counter_ns
    # the same step on the true state
    truth = make_controller(result.method, vehicle, mission=result.mission)
    times = np.empty(len(states), dtype=np.int64)
    control = np.empty(len(states), dtype=np.int64)
    on_truth = np.empty(len(states), dtype=np.int64)
    for i in range(len(states)):
        start = clock()
        est, cur, _ = nav.observe(float(log["t"][i]), states[i], currents[i])
        middle = clock()
        controller.step(est, cur, segments[i])
        end = clock()
        truth.step(states[i], currents[i], segments[i])
        on_truth[i] = clock() - end
        times[i] = end - start
        control[i] = end - middle
    out = timing_summary_us(times)
    out["controller_alone"] = timing_summary_us(control)
    out["controller_on_truth"] = timing_summary_us(on_truth)
    out["method"] = result.method
    out["suite"] = BENCH_SUITE
    return out
