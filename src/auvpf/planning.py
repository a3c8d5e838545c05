"""Ride the tide: when to leave and how fast to fly along a given path through a forecast.

Eq. 9 chooses the relative speed for the current at this instant and assumes it holds. This
module plans the whole transit instead: the departure time and a relative-speed schedule along
the path that minimise the total energy (propulsion and hotel) through a current forecast.

Method: dynamic programming over (distance along the path, time)
--------------------------------------------------------------------
* The path is cut into stations ``s_0 = 0 < s_1 < ... < s_K = L`` (m, 3D distance along the
  waypoint polyline), at most ``station_spacing_m`` apart (each leg evenly).
* Time is a grid ``t_j = t_0 + j dt`` (s of the field's clock) from the start of the departure
  window to the latest arrival (``--arrive-by``, the end of the forecast, or the window's end
  plus the mission's default time limit, whichever is first).
* On segment ``k`` (``s_k .. s_k+1``, horizontal length ``d_xy``, slope ``d_z / d_xy``) the
  vehicle flies a constant horizontal relative speed ``V`` from a grid of speeds
  ``dV, 2 dV, ...``. The current is the forecast at the segment's midpoint at the time ``t``
  the vehicle enters it. The stage cost is eq. 8b with the steady-state model of eqs. 5-7,
  ``E = (P^t + P_hotel) d_xy / U_h``, and the time over ground is ``d_xy / U_h``, both from
  :func:`auvpf.setpoints._eq9_objective` -- the very function eq. 9's search minimises, so
  the crab angle in a cross-current (eq. 8), the thrust limits, 9b and the directional
  stability bound (:data:`auvpf.setpoints.STABLE_SPEED_FRACTION`) are the controller's. The
  pitch at each ``(segment, V)`` minimises that objective in still water (on a level segment
  the optimal pitch does not depend on the current: 9b gives ``z_dot = 0``).
* Backward recursion ``J_K(t) = 0`` (``inf`` after ``--arrive-by``),
  ``J_k(t_j) = min_V [E_k(V, t_j) + J_k+1(t_j + d_xy / U_h)]`` with ``J_k+1`` linear in time
  between grid points. ``J_0(t)`` over the window is the best plan of every departure at once
  (``departures.csv``); the departure is its minimum.
* The schedule is then read forward from the chosen departure in continuous time (the
  forecast sampled at the exact entry times, the choice re-made against ``J_k+1``); its sum of
  stage costs is the predicted energy.

Resolution and convergence
--------------------------
Default grid: ``ds = 20 m``, ``dt = 30 s``, ``dV = 0.005 m/s``. The example
(``examples/tide_channel.yaml``, 2465 m, M2 tide of 0.3 m/s, 10 W hotel load, departures over
12.42 h) gives (``python examples/tide_channel_netcdf.py --convergence``):

======  ======  ========  ==================  ================
ds (m)  dt (s)  dV (m/s)  best departure (s)  total energy (J)
======  ======  ========  ==================  ================
40      60      0.01      42540               62942.1
20      30      0.005     42540               62940.1
10      15      0.0025    42540               62939.7
======  ======  ========  ==================  ================

The measured table is in ``docs/planning.md``; ``tests/test_planning.py`` checks that halving
every step changes the energy by less than 1 %.

Flying a plan
-------------
:class:`ScheduledController` is the proposed method with the schedule's horizontal relative
speed ``V_uw`` (looked up by the distance along the path) in place of eq. 9's choice of it;
eq. 9 still chooses the rest at that speed (the pitch under 9b for the current and the depth
to go, and from it ``u_r, w_r``), yaw is eq. 4 with the crab for that speed, and stage 2
(eqs. 10-11) is unchanged. It runs the compiled stage-1 pieces of :mod:`auvpf.controllers` and
the MPC objects' compiled solves from Python, so the compiled control step itself is
untouched. (Taking eq. 9's heave and pitch for its own speed with the schedule's surge broke
9b: at a turning tide the vehicle rose 4.9 m off its depth.)
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import time
from dataclasses import dataclass
from typing import TextIO

import numpy as np
from numba import njit, prange

from .controllers import (
    ControlOutput,
    EnergyOptimalController,
    Segment,
    Setpoints,
    _real_vector,
    _steady_proposed,
    _yaw_setpoint,
)
from .currents.grid import grid_current
from .fossen import I_PSI
from .headway import forecast_span
from .inputs import InputError, describe
from .setpoints import (
    MIN_HORIZONTAL_DISTANCE,
    PITCH_LIMIT,
    _eq9_objective,
    current_geometry,
    steady_state_params,
)

#: One M2 tidal period (s): the default departure window.
M2_PERIOD_S = 44714.0
#: Columns of ``schedule.csv`` (units in the names).
SCHEDULE_COLUMNS = ("s_m", "t_s", "relative_speed_mps", "u_r_mps", "theta_rad",
                    "current_along_mps", "ground_speed_mps", "energy_J")
#: Columns of ``departures.csv``.
DEPARTURE_COLUMNS = ("departure_s", "predicted_total_energy_J")


@dataclass(frozen=True)
class PlanGrid:
    """Resolution of the dynamic programme.

    Attributes
    ----------
    station_spacing_m : float
        Largest distance between stations along the path (m); each leg is cut evenly.
    time_step_s : float
        Step of the time grid (s); departures are candidates at every step of the window.
    speed_step_mps : float
        Step of the relative-speed grid (m/s), from ``dV`` up to the vehicle's limits.
    """

    station_spacing_m: float = 20.0
    time_step_s: float = 30.0
    speed_step_mps: float = 0.005

    def __post_init__(self):
        for name in ("station_spacing_m", "time_step_s", "speed_step_mps"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError("PlanGrid", name, f"expected a number > 0, got "
                                                   f"{describe(value)}")

    def describe(self) -> dict:
        """The resolution as ``plan.json`` holds it."""
        return {"station_spacing_m": self.station_spacing_m, "time_step_s": self.time_step_s,
                "speed_step_mps": self.speed_step_mps}


@dataclass
class Plan:
    """A planned transit (what ``auvpf plan`` writes).

    Attributes
    ----------
    departure_s, arrival_s : float
        Planned departure and arrival (s of the field's clock).
    predicted_energy_J, predicted_hotel_energy_J, predicted_total_energy_J : float
        Propulsion, hotel and total energy of the schedule (J), steady-state model.
    predicted_myopic_total_energy_J : float
        The same model flown myopically from the same departure (at each station eq. 9's
        speed for the current there and then); NaN if it cannot complete.
    schedule : numpy.ndarray
        Structured array, :data:`SCHEDULE_COLUMNS`: one row per station (the last one the
        arrival, with the last segment's speeds).
    departures : numpy.ndarray
        Structured array, :data:`DEPARTURE_COLUMNS`: the best plan of every candidate
        departure (``inf`` energy where none reaches the end in time).
    grid : PlanGrid
    planning_time_s, planning_cpu_s : float
        Wall time and CPU time (all threads) of :func:`plan_transit` (s).
    """

    departure_s: float
    arrival_s: float
    predicted_energy_J: float
    predicted_hotel_energy_J: float
    predicted_total_energy_J: float
    predicted_myopic_total_energy_J: float
    schedule: np.ndarray
    departures: np.ndarray
    grid: PlanGrid
    planning_time_s: float = math.nan
    planning_cpu_s: float = math.nan


class InfeasibleArrival(InputError):
    """``arrive_by`` cannot be met; :attr:`earliest_s` is the earliest possible arrival (s)."""

    def __init__(self, source: str, field: str, message: str, earliest_s: float):
        super().__init__(source, field, message)
        self.earliest_s = earliest_s


# ---------------------------------------------------------------------- path and forecast
def path_stations(waypoints: np.ndarray, spacing_m: float) -> np.ndarray:
    """Stations along the waypoint polyline, at most ``spacing_m`` apart (m, NED), ``(K+1, 3)``.

    Every waypoint is a station; each leg is cut into ``ceil(length / spacing)`` equal parts.
    Legs of zero length are skipped.
    """
    wps = np.asarray(waypoints, dtype=float)
    out = [wps[0]]
    for a, b in zip(wps[:-1], wps[1:], strict=True):
        length = float(np.linalg.norm(b - a))
        if length <= 0.0:
            continue
        n = max(1, math.ceil(length / spacing_m - 1e-9))
        for i in range(1, n + 1):
            out.append(a + (b - a) * i / n)
    return np.array(out)


@dataclass(frozen=True)
class TimeShiftedCurrent:
    """A current field read ``offset_s`` later: ``velocity(p, t) = field.velocity(p, t + S)``.

    What ``auvpf run --start-time S`` flies in (``t = 0`` of the run is ``t = S`` of the
    field's clock). A gridded field is shifted in its time axis instead
    (:func:`shift_time`), which keeps the compiled plant path.
    """

    field: object
    offset_s: float
    is_constant: bool = False
    kind: str = "time_shifted"

    def velocity(self, position, t):
        return self.field.velocity(position, t + self.offset_s)

    def gradient(self, position, t):
        return self.field.gradient(position, t + self.offset_s)

    def time_derivative(self, position, t):
        return self.field.time_derivative(position, t + self.offset_s)

    def describe(self) -> dict:
        inner = self.field.describe() if callable(getattr(self.field, "describe", None)) \
            else {}
        return {**inner, "start_time_s": self.offset_s}


def shift_time(field, offset_s: float):
    """``field`` with ``t = 0`` moved to ``t = offset_s`` of its clock (see
    :class:`TimeShiftedCurrent`); a constant field is returned as it is."""
    from .currents import GriddedCurrent, MappedGridCurrent, SumCurrent, make_grid_arrays

    offset_s = float(offset_s)
    if offset_s == 0.0 or getattr(field, "is_constant", False):
        return field
    if isinstance(field, GriddedCurrent | MappedGridCurrent):
        g = field.arrays
        t_s = g.t_s - offset_s if len(g.t_s) > 1 else g.t_s
        if isinstance(field, GriddedCurrent):
            arrays = make_grid_arrays(g.x_m, g.y_m, g.z_m, t_s, g.velocity_mps, field.source)
        else:
            arrays = g._replace(t_s=np.ascontiguousarray(t_s))
        start = field.start_time
        if start is not None:
            start = start + np.timedelta64(int(round(offset_s * 1e9)), "ns")
        return dataclasses.replace(field, arrays=arrays, start_time=start)
    if isinstance(field, SumCurrent):
        return SumCurrent(tuple(shift_time(part, offset_s) for part in field.fields))
    return TimeShiftedCurrent(field, offset_s)


def sample_forecast(field, positions: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The horizontal current ``[V_N, V_E]`` (m/s) at each position and time, ``(P, T, 2)``.

    A field uniform in space (zero gradient, tidal) is asked once per time; a field with a
    ``velocities(positions, times)`` method (``(P, T, 3)``) samples itself at once.
    """
    from .currents import GriddedCurrent, MappedGridCurrent, TidalCurrent

    positions = np.asarray(positions, dtype=float)
    times = np.asarray(times, dtype=float)
    out = np.empty((len(positions), len(times), 2))
    if isinstance(field, GriddedCurrent):
        _sample_grid(field.arrays, positions, times, out)
        return out
    if isinstance(field, MappedGridCurrent):  # a file: its own compiled loop
        return field.sample(positions, times)[..., 0:2].copy()
    if getattr(field, "is_constant", False):
        out[:] = np.asarray(field.velocity(positions[0], 0.0), dtype=float)[0:2]
        return out
    if isinstance(field, TidalCurrent) or (
            isinstance(field, TimeShiftedCurrent) and isinstance(field.field, TidalCurrent)):
        row = np.array([np.asarray(field.velocity(positions[0], t), dtype=float)[0:2]
                        for t in times])
        out[:] = row[None, :, :]
        return out
    if callable(getattr(field, "velocities", None)):  # a field that samples itself at once
        out[:] = np.asarray(field.velocities(positions, times), dtype=float)[:, :, 0:2]
        return out
    for i, p in enumerate(positions):
        for j, t in enumerate(times):
            out[i, j] = np.asarray(field.velocity(p, float(t)), dtype=float)[0:2]
    return out


@njit(cache=True)
def _sample_grid(g, positions, times, out):
    for i in range(positions.shape[0]):
        for j in range(times.shape[0]):
            v = grid_current(g, positions[i], times[j])[0]
            out[i, j, 0] = v[0]
            out[i, j, 1] = v[1]


# ---------------------------------------------------------------------- compiled kernels
@njit(cache=True)
def _golden_pitch(sp, v_uw, slope, current_speed, psi_cd, lo, hi):
    """Golden-section search of :func:`_eq9_objective` over the pitch in ``[lo, hi]`` (rad):
    ``(theta, cost)``."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    ca = _eq9_objective(sp, v_uw, a, slope, current_speed, psi_cd)[0]
    cb = _eq9_objective(sp, v_uw, b, slope, current_speed, psi_cd)[0]
    for _ in range(40):
        if ca < cb:
            hi, b, cb = b, a, ca
            a = hi - g * (hi - lo)
            ca = _eq9_objective(sp, v_uw, a, slope, current_speed, psi_cd)[0]
        else:
            lo, a, ca = a, b, cb
            b = lo + g * (hi - lo)
            cb = _eq9_objective(sp, v_uw, b, slope, current_speed, psi_cd)[0]
    return (a, ca) if ca < cb else (b, cb)


@njit(cache=True)
def _pitch_for_speed(sp, v_uw, slope, current_speed, psi_cd, pitch_limit, theta_prev):
    """Eq. 9 with ``V_uw`` given: the pitch (rad) that minimises :func:`_eq9_objective` under
    9b at this current; NaN if no pitch is feasible.

    With a previous pitch (``theta_prev`` finite) the search is local (+-0.05 rad around it),
    so that the setpoint follows one minimum, as eq. 9's warm start does; otherwise a grid of
    41 angles, then golden-section search in the best one's bracket.
    """
    if math.isfinite(theta_prev):
        lo = max(theta_prev - 0.05, -pitch_limit)
        hi = min(theta_prev + 0.05, pitch_limit)
        th, c = _golden_pitch(sp, v_uw, slope, current_speed, psi_cd, lo, hi)
        if math.isfinite(c):
            return th
    n = 41
    best_th, best_c = math.nan, math.inf
    for j in range(n):
        th = -pitch_limit + 2.0 * pitch_limit * j / (n - 1.0)
        c = _eq9_objective(sp, v_uw, th, slope, current_speed, psi_cd)[0]
        if c < best_c:
            best_th, best_c = th, c
    if not math.isfinite(best_c):
        return math.nan
    step = 2.0 * pitch_limit / (n - 1.0)
    th, c = _golden_pitch(sp, v_uw, slope, current_speed, psi_cd, max(best_th - step, -pitch_limit),
                          min(best_th + step, pitch_limit))
    return th if c < best_c else best_th


@njit(cache=True)
def _best_pitch(sp, v_uw, slope, pitch_limit):
    """:func:`_pitch_for_speed` in still water (the planner's pitch of a segment)."""
    return _pitch_for_speed(sp, v_uw, slope, 0.0, 0.0, pitch_limit, math.nan)


@njit(cache=True)
def _scheduled_setpoints(params, v_uw, d_xy, d_z, current_speed, psi_cd, pitch_limit, theta_prev):
    """``(u_r, w_r, theta, ok)``: eq. 9 with the horizontal relative speed fixed at ``V_uw``
    (m/s): the pitch by :func:`_pitch_for_speed`, ``u_r, w_r`` from ``(V_uw, theta)`` and 9b.
    As eq. 9 does, the slope of 9b is halved (up to 12 times) while no pitch is feasible;
    ``ok`` is False if none is."""
    sp = params[0]
    d = max(d_xy, MIN_HORIZONTAL_DISTANCE)
    scale = 1.0
    for _ in range(12):
        slope = scale * d_z / d
        th = _pitch_for_speed(sp, v_uw, slope, current_speed, psi_cd, pitch_limit,
                              theta_prev if scale == 1.0 else math.nan)
        if math.isfinite(th):
            c, u_r, w_r, _u_h = _eq9_objective(sp, v_uw, th, slope, current_speed, psi_cd)
            if math.isfinite(c):
                return u_r, w_r, th, True
        scale *= 0.5
    return math.nan, math.nan, math.nan, False


@njit(cache=True)
def _pitch_table(params, speeds, slopes, pitch_limit):
    """:func:`_best_pitch` for every segment slope and speed, ``(K, S)`` (rad)."""
    sp = params[0]
    out = np.empty((slopes.shape[0], speeds.shape[0]))
    for k in range(slopes.shape[0]):
        same = k > 0 and slopes[k] == slopes[k - 1]
        for i in range(speeds.shape[0]):
            out[k, i] = out[k - 1, i] if same else _best_pitch(sp, speeds[i], slopes[k],
                                                               pitch_limit)
    return out


@njit(cache=True)
def _interp_time(values, t0, dt, t, t_max, e_max):
    """``values`` (on the grid ``t0 + j dt``) linearly at ``t``; inf after ``t_max`` (the latest
    time from which the rest of the path can be flown in time, at full speed, for ``e_max``
    J). Between the last finite node and ``t_max`` the value is interpolated towards
    ``(t_max, e_max)``, so the feasible set does not shrink by a time step at every station
    and the dear last moment is priced."""
    if t > t_max + 1e-9:
        return math.inf
    x = (t - t0) / dt
    if x < 0.0:
        x = 0.0
    j = int(math.floor(x))
    n = values.shape[0]
    if j > n - 1:
        j = n - 1
    a = values[j]
    b = values[j + 1] if j + 1 < n else math.inf
    if math.isfinite(a) and math.isfinite(b):
        return a + (x - j) * (b - a)
    if not math.isfinite(a):
        return e_max
    t_a = t0 + j * dt
    if t_max - t_a <= 1e-9:
        return e_max
    w = min(max((t - t_a) / (t_max - t_a), 0.0), 1.0)
    return a + w * (e_max - a)


@njit(cache=True)
def _stage(sp, v_uw, theta, slope, vn, ve, gamma, d_xy):
    """``(energy J, duration s, u_r m/s)`` of one segment at ``V_uw``; energy inf if
    infeasible."""
    return _stage_polar(sp, v_uw, theta, slope, math.hypot(vn, ve),
                        math.atan2(ve, vn) - gamma, d_xy)


@njit(cache=True)
def _stage_polar(sp, v_uw, theta, slope, current_speed, psi_cd, d_xy):
    """:func:`_stage` with the current as ``U_c`` (m/s) and ``psi_cd`` (rad) of eq. 8."""
    c, u_r, _w_r, u_h = _eq9_objective(sp, v_uw, theta, slope, current_speed, psi_cd)
    if not math.isfinite(c):
        return math.inf, math.inf, u_r
    return c * d_xy, d_xy / u_h, u_r


@njit(cache=True, parallel=True)
def _dp_station(params, speeds, pitch, slope, gamma, d_xy, current, t0, dt, j_next, t_max,
                e_max, j_out, policy):
    """One backward step of the DP: ``J_k`` (``j_out``) and the speed index (``policy``) at
    every time node from ``J_k+1`` (``j_next``); ``current`` ``(T, 2)`` at the segment. The
    time nodes are shared between the cores (``prange``)."""
    for j in prange(j_out.shape[0]):
        sp = params[0]
        t = t0 + j * dt
        current_speed = math.hypot(current[j, 0], current[j, 1])
        psi_cd = math.atan2(current[j, 1], current[j, 0]) - gamma
        best, best_i = math.inf, -1
        for i in range(speeds.shape[0]):
            if not math.isfinite(pitch[i]):
                continue
            e, tau, _u_r = _stage_polar(sp, speeds[i], pitch[i], slope, current_speed, psi_cd, d_xy)
            if not math.isfinite(e) or e >= best:
                continue
            total = e + _interp_time(j_next, t0, dt, t + tau, t_max, e_max)
            if total < best:
                best, best_i = total, i
        j_out[j] = best
        policy[j] = best_i


@njit(cache=True)
def _choose(sp, speeds, pitch, slope, gamma, d_xy, vn, ve, t, t0, dt, j_next, t_max, e_max,
            myopic):
    """The speed index at continuous time ``t`` against ``J_k+1`` (or, ``myopic``, eq. 9's
    choice: the least energy per metre for this current alone); -1 if none."""
    best, best_i = math.inf, -1
    for i in range(speeds.shape[0]):
        if not math.isfinite(pitch[i]):
            continue
        e, tau, _u_r = _stage(sp, speeds[i], pitch[i], slope, vn, ve, gamma, d_xy)
        if not math.isfinite(e):
            continue
        total = e if myopic else e + _interp_time(j_next, t0, dt, t + tau, t_max, e_max)
        if total < best:
            best, best_i = total, i
    return best_i


@njit(cache=True)
def _fastest(sp, speeds, pitch, slope, gamma, d_xy, vn, ve):
    """The speed index with the shortest segment time (-1 if none is feasible)."""
    best, best_i = math.inf, -1
    for i in range(speeds.shape[0]):
        if not math.isfinite(pitch[i]):
            continue
        e, tau, _u_r = _stage(sp, speeds[i], pitch[i], slope, vn, ve, gamma, d_xy)
        if math.isfinite(e) and tau < best:
            best, best_i = tau, i
    return best_i


# ---------------------------------------------------------------------- the planner
class _Problem:
    """The discretised problem: stations, segments, speeds, pitches and the forecast."""

    def __init__(self, vehicle, mission, field, grid, pitch_limit, t0, t_end):
        self.params = steady_state_params(vehicle)
        self.hotel_W = float(vehicle.hotel_load_W)
        self.field = field
        self.stations = path_stations(mission.waypoints, grid.station_spacing_m)
        a, b = self.stations[:-1], self.stations[1:]
        d = b - a
        self.s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(d, axis=1))))
        self.d_xy_true = np.hypot(d[:, 0], d[:, 1])
        self.d_xy = np.maximum(self.d_xy_true, MIN_HORIZONTAL_DISTANCE)
        self.slope = d[:, 2] / self.d_xy
        self.gamma = np.arctan2(d[:, 1], d[:, 0])
        self.midpoints = 0.5 * (a + b)
        sp = self.params[0]
        top = min(float(sp["v_max"]), float(sp["u_stable"]) / math.cos(pitch_limit)
                  + grid.speed_step_mps)
        n_speeds = max(1, int(math.floor(top / grid.speed_step_mps + 1e-9)))
        self.speeds = grid.speed_step_mps * np.arange(1, n_speeds + 1)
        self.pitch = _pitch_table(self.params, self.speeds, self.slope, float(pitch_limit))
        self.dt = float(grid.time_step_s)
        self.t0 = float(t0)
        n_times = int(math.floor((t_end - t0) / self.dt + 1e-9)) + 1
        self.times = self.t0 + self.dt * np.arange(n_times)

    def latest_times(self, t_end: float) -> np.ndarray:
        """``T_k``: the latest time at each station from which the rest of the path can be
        flown by ``t_end`` at full feasible speed (s; -inf if none), by a fixed-point
        iteration on each segment's time at the current of its entry time; the energy of that
        flight goes to :attr:`e_max` (J)."""
        sp = self.params[0]
        out = np.full(self.segments + 1, -math.inf)
        out[-1] = t_end
        self.e_max = np.full(self.segments + 1, math.inf)
        self.e_max[-1] = 0.0
        for k in range(self.segments - 1, -1, -1):
            t = out[k + 1]
            for _ in range(6):
                vn, ve = self.current_at(k, t)
                i = _fastest(sp, self.speeds, self.pitch[k], self.slope[k], self.gamma[k],
                             self.d_xy[k], vn, ve)
                if i < 0:
                    return out
                e, tau, _u_r = _stage(sp, self.speeds[i], self.pitch[k, i], self.slope[k],
                                      vn, ve, self.gamma[k], self.d_xy[k])
                t_new = out[k + 1] - tau
                if abs(t_new - t) < 1e-6:
                    break
                t = t_new
            if t < self.t0 - 1e6:
                return out
            out[k] = t
            self.e_max[k] = e + self.e_max[k + 1]
        return out

    @property
    def segments(self) -> int:
        return len(self.stations) - 1

    def current_at(self, k: int, t: float) -> tuple[float, float]:
        v = np.asarray(self.field.velocity(self.midpoints[k], float(t)), dtype=float)
        return float(v[0]), float(v[1])

    def fly(self, t_start, value=None, myopic=False, fastest=False):
        """Forward pass from ``t_start``: rows of the schedule, or None if it cannot finish."""
        sp = self.params[0]
        rows = []
        t, energy = float(t_start), 0.0
        for k in range(self.segments):
            vn, ve = self.current_at(k, t)
            args = (sp, self.speeds, self.pitch[k], self.slope[k], self.gamma[k], self.d_xy[k],
                    vn, ve)
            if fastest:
                i = _fastest(*args)
            else:
                j_next = value[k + 1] if value is not None else np.zeros(1)
                t_max = self.t_max[k + 1] if value is not None else math.inf
                e_max = self.e_max[k + 1] if value is not None else 0.0
                i = _choose(*args, t, self.t0, self.dt, j_next, t_max, e_max, myopic)
            if i < 0:
                return None
            e, tau, u_r = _stage(sp, self.speeds[i], self.pitch[k, i], self.slope[k], vn, ve,
                                 self.gamma[k], self.d_xy[k])
            along = vn * math.cos(self.gamma[k]) + ve * math.sin(self.gamma[k])
            rows.append((self.s[k], t, self.speeds[i], u_r, self.pitch[k, i], along,
                         self.d_xy_true[k] / tau, energy))
            t += tau
            energy += e
        last = rows[-1]
        rows.append((self.s[-1], t, *last[2:7], energy))
        return rows


def _progress_writer(stream: TextIO | None, tty: bool | None):
    """``report(done, total)``: a bar on a terminal, a plain line every 10 % otherwise."""
    if stream is None:
        return lambda done, total: None
    is_tty = bool(getattr(stream, "isatty", lambda: False)()) if tty is None else tty
    state = {"last": -1}

    def report(done: int, total: int) -> None:
        if is_tty:
            width = 30
            filled = int(round(width * done / max(total, 1)))
            stream.write(f"\rplanning [{'#' * filled}{'.' * (width - filled)}] "
                         f"{done}/{total} stations\x1b[K")
            if done == total:
                stream.write("\n")
        else:
            tenth = (10 * done) // max(total, 1)
            if tenth == state["last"]:
                return
            state["last"] = tenth
            stream.write(f"planning: {done}/{total} stations\n")
        stream.flush()

    return report


def plan_transit(vehicle, mission, field, depart_between: tuple[float, float],
                 arrive_by: float | None = None, grid: PlanGrid | None = None,
                 pitch_limit: float = PITCH_LIMIT, horizon_s: float | None = None,
                 progress: TextIO | None = None, tty: bool | None = None) -> Plan:
    """Plan the departure and the relative-speed schedule of least total energy.

    Parameters
    ----------
    vehicle : Vehicle
        Its steady-state model (eqs. 5-7), limits and hotel load give the costs.
    mission : Mission
        The path (its waypoints, flown in order).
    field : CurrentField
        The forecast, ``t`` in seconds of the field's clock.
    depart_between : (float, float)
        The departure window ``T1 <= T2`` (s of the field's clock); ``T1 == T2`` fixes it.
    arrive_by : float or None
        Latest arrival (s); None: free.
    grid : PlanGrid or None
        The DP's resolution (default :class:`PlanGrid`).
    pitch_limit : float
        Pitch range of the steady-state model (rad), as eq. 9's.
    horizon_s : float or None
        Longest transit considered (s) when ``arrive_by`` is None; default the mission's
        default time limit (:func:`auvpf.simulation.default_max_time`).
    progress : text stream or None
        Where to report the DP's progress (a bar on a terminal, plain lines otherwise).
    tty : bool or None
        Force the bar (True) or the lines (False); None asks the stream.

    Returns
    -------
    Plan

    Raises
    ------
    InputError
        A window that is reversed, or outside the forecast; an ``arrive_by`` before the
        window. :class:`InfeasibleArrival` (an InputError) when no departure in the window
        arrives by ``arrive_by``: its message gives the earliest possible arrival.
    """
    from .simulation import default_max_time

    started, cpu_started = time.perf_counter(), time.process_time()
    grid = PlanGrid() if grid is None else grid
    t1, t2 = (float(v) for v in depart_between)
    if not (math.isfinite(t1) and math.isfinite(t2)):
        raise InputError("--depart-between", "", "expected two finite times")
    if t2 < t1:
        raise InputError("--depart-between", "", f"reversed window: {t2:g} s is before "
                                                 f"{t1:g} s")
    lo, hi = forecast_span(field)
    if t1 < lo or t2 > hi:
        raise InputError("--depart-between", "", f"the window {t1:g}..{t2:g} s is outside "
                                                 f"the forecast, which covers {lo:g}..{hi:g} s "
                                                 f"of the field's clock")
    if arrive_by is not None:
        arrive_by = float(arrive_by)
        if not arrive_by > t1:
            raise InputError("--arrive-by", "", f"{arrive_by:g} s is not after the first "
                                                f"departure {t1:g} s")
        t_end = min(arrive_by, hi)
    else:
        horizon = default_max_time(mission) if horizon_s is None else float(horizon_s)
        t_end = min(t2 + horizon, hi)
    problem = _Problem(vehicle, mission, field, grid, pitch_limit, t1, t_end)
    times = problem.times
    current = sample_forecast(field, problem.midpoints, times)
    report = _progress_writer(progress, tty)
    K = problem.segments
    value = np.empty((K + 1, len(times)))
    value[K] = 0.0
    if arrive_by is not None:
        value[K][times > arrive_by + 1e-9] = math.inf
    policy = np.empty(len(times), dtype=np.int64)
    problem.t_max = problem.latest_times(t_end)
    report(0, K)
    for k in range(K - 1, -1, -1):
        _dp_station(problem.params, problem.speeds, problem.pitch[k], problem.slope[k],
                    problem.gamma[k], problem.d_xy[k], current[k], problem.t0, problem.dt,
                    value[k + 1], problem.t_max[k + 1], problem.e_max[k + 1], value[k],
                    policy)
        report(K - k, K)
    in_window = times <= t2 + 1e-9
    departures_t = times[in_window]
    energies = value[0][in_window]
    if not np.any(np.isfinite(energies)):
        earliest = _earliest_arrival(problem, departures_t)
        if arrive_by is not None:
            raise InfeasibleArrival(
                "--arrive-by", "", f"infeasible: the earliest possible arrival is "
                f"{earliest:.1f} s of the field's clock (leaving at {t1:g} s or later)",
                earliest)
        raise InputError("--current-field", "", "no departure in the window reaches the end "
                                                "of the path within the forecast")
    best = int(np.argmin(energies))
    rows = problem.fly(departures_t[best], value)
    if rows is None or (arrive_by is not None and rows[-1][1] > arrive_by + problem.dt):
        raise InputError("plan", "", "the forward pass of the plan did not reach the end "
                                     "(the grid is too coarse for this forecast)")
    schedule = np.array(rows, dtype=[(c, "f8") for c in SCHEDULE_COLUMNS])
    myopic = problem.fly(departures_t[best], myopic=True)
    departures = np.zeros(len(departures_t), dtype=[(c, "f8") for c in DEPARTURE_COLUMNS])
    departures["departure_s"] = departures_t
    departures["predicted_total_energy_J"] = energies
    total = float(schedule["energy_J"][-1])
    duration = float(schedule["t_s"][-1] - schedule["t_s"][0])
    hotel = problem.hotel_W * duration
    return Plan(departure_s=float(departures_t[best]), arrival_s=float(schedule["t_s"][-1]),
                predicted_energy_J=total - hotel, predicted_hotel_energy_J=hotel,
                predicted_total_energy_J=total,
                predicted_myopic_total_energy_J=math.nan if myopic is None
                else float(myopic[-1][-1]),
                schedule=schedule, departures=departures, grid=grid,
                planning_time_s=time.perf_counter() - started,
                planning_cpu_s=time.process_time() - cpu_started)


def predict_myopic(vehicle, mission, field, departures, grid: PlanGrid | None = None,
                   pitch_limit: float = PITCH_LIMIT) -> np.ndarray:
    """The steady-state model flown myopically (eq. 9's speed for the current at each station
    and moment) from each departure (s): total energy (J), NaN where it cannot finish."""
    grid = PlanGrid() if grid is None else grid
    departures = np.asarray(departures, dtype=float)
    problem = _Problem(vehicle, mission, field, grid, pitch_limit, float(departures.min()),
                       float(departures.max()) + grid.time_step_s)
    out = np.full(len(departures), math.nan)
    for n, t in enumerate(departures):
        rows = problem.fly(t, myopic=True)
        if rows is not None:
            out[n] = rows[-1][-1]
    return out


def _earliest_arrival(problem: _Problem, departures: np.ndarray) -> float:
    """The earliest arrival (s) over the window's departures at full feasible speed."""
    best = math.inf
    for t in departures:
        rows = problem.fly(t, fastest=True)
        if rows is not None:
            best = min(best, rows[-1][1])
    return best


# ---------------------------------------------------------------------- files
def mission_record(mission) -> dict:
    """What identifies the planned path in ``plan.json``."""
    return {"name": mission.name, "waypoints": np.asarray(mission.waypoints).tolist(),
            "path_length_m": float(mission.path_length)}


def plan_record(plan: Plan, mission, vehicle, method: str, field_file: str,
                start_iso: str | None = None) -> dict:
    """``plan.json``: the departure, the predicted energies, the grid and what was planned.

    ``start_iso`` is the UTC time of the field's ``t = 0`` (NetCDF fields): then the
    departure and the arrival are also given in ISO 8601.
    """
    out = {"departure_s": plan.departure_s, "arrival_s": plan.arrival_s,
           "predicted_energy_J": plan.predicted_energy_J,
           "predicted_hotel_energy_J": plan.predicted_hotel_energy_J,
           "predicted_total_energy_J": plan.predicted_total_energy_J,
           "predicted_myopic_total_energy_J": plan.predicted_myopic_total_energy_J,
           "predicted_travel_time_s": plan.arrival_s - plan.departure_s,
           "grid": plan.grid.describe(), "method": method,
           "planning_time_s": plan.planning_time_s, "planning_cpu_s": plan.planning_cpu_s,
           "mission": mission_record(mission),
           "vehicle": getattr(vehicle, "name", None), "hotel_load_W": vehicle.hotel_load_W,
           "current_field": {"file": field_file}}
    if start_iso is not None:
        start = np.datetime64(start_iso.replace("Z", ""))
        for key in ("departure", "arrival"):
            moment = start + np.timedelta64(int(round(out[f"{key}_s"] * 1e3)), "ms")
            out[f"{key}_time"] = str(moment.astype("datetime64[s]")) + "Z"
        out["field_start_time"] = start_iso
    return out


@dataclass(frozen=True)
class Schedule:
    """A schedule read back for flying (``auvpf run --schedule``).

    Attributes
    ----------
    s_m, speed_mps : numpy.ndarray
        Station distances along the path (m) and the horizontal relative speed ``V_uw`` of the
        segment that begins there (m/s).
    plan : dict
        The ``plan.json`` next to it.
    """

    s_m: np.ndarray
    speed_mps: np.ndarray
    plan: dict

    def speed_at(self, s: float) -> float:
        """The scheduled relative speed ``V_uw`` (m/s) at distance ``s`` along the path (m)."""
        i = int(np.searchsorted(self.s_m, s, side="right")) - 1
        return float(self.speed_mps[min(max(i, 0), len(self.speed_mps) - 1)])

    def summary(self) -> dict:
        """What ``summary.json`` reports of the plan (the flown energy is next to it)."""
        keys = ("departure_s", "arrival_s", "predicted_energy_J", "predicted_hotel_energy_J",
                "predicted_total_energy_J", "predicted_travel_time_s", "departure_time")
        return {k: self.plan[k] for k in keys if k in self.plan}


def load_schedule(path: str, mission, source: str = "--schedule") -> Schedule:
    """Read ``DIR/schedule.csv`` and ``DIR/plan.json`` and check they are for ``mission``.

    Raises
    ------
    InputError
        A file missing or malformed, or planned for another path.
    """
    folder = os.path.dirname(os.path.abspath(path))
    plan_path = os.path.join(folder, "plan.json")
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read(2**24)
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(source, "", f"cannot read {path}: {getattr(exc, 'strerror', exc)}"
                         ) from None
    try:
        with open(plan_path, encoding="utf-8") as fh:
            plan = json.load(fh)
    except (OSError, ValueError) as exc:
        raise InputError(source, "plan.json", f"cannot read {plan_path} (written by auvpf "
                                              f"plan next to schedule.csv): "
                                              f"{getattr(exc, 'strerror', None) or exc}"
                         ) from None
    reader = csv.DictReader(io.StringIO(text))
    missing = [c for c in ("s_m", "relative_speed_mps") if c not in (reader.fieldnames or [])]
    if missing:
        raise InputError(source, missing[0], "column missing (expected a schedule.csv of "
                                             "auvpf plan)")
    try:
        rows = [(float(r["s_m"]), float(r["relative_speed_mps"])) for r in reader]
    except (TypeError, ValueError):
        raise InputError(source, "s_m", "a value is not a number") from None
    data = np.array(rows, dtype=float).reshape(-1, 2)
    if len(data) < 2 or not np.all(np.isfinite(data)) or not np.all(np.diff(data[:, 0]) > 0) \
            or not np.all(data[:, 1] > 0):
        raise InputError(source, "s_m", "expected at least 2 rows of finite values with "
                                        "increasing s_m and relative speeds > 0")
    if not isinstance(plan, dict) or not isinstance(plan.get("mission"), dict) \
            or not isinstance(plan.get("departure_s"), int | float):
        raise InputError(source, "plan.json", "not a plan of auvpf plan (no mission or "
                                              "departure_s)")
    planned = np.asarray(plan["mission"].get("waypoints"), dtype=float)
    wps = np.asarray(mission.waypoints, dtype=float)
    same = planned.shape == wps.shape and np.allclose(planned, wps, rtol=0.0, atol=1e-6) \
        and abs(data[-1, 0] - mission.path_length) <= 1e-6 * max(1.0, mission.path_length)
    if not same:
        raise InputError(source, "mission", f"planned for the mission "
                                            f"{plan['mission'].get('name')!r} "
                                            f"({len(planned)} waypoints, "
                                            f"{plan['mission'].get('path_length_m')} m), not "
                                            f"{mission.name!r} ({len(wps)} waypoints, "
                                            f"{mission.path_length:.6g} m)")
    return Schedule(data[:, 0], data[:, 1], plan)


# ---------------------------------------------------------------------- flying a plan
class ScheduledController(EnergyOptimalController):
    """The proposed method flying a planned relative speed (``auvpf run --schedule``).

    Stage 1: the horizontal relative speed ``V_uw`` is the schedule's at the vehicle's
    distance along the path (its projection onto the active segment, plus the legs before);
    eq. 9 then chooses the rest with that speed fixed: the pitch that minimises eq. 8b under
    9b for the current and the depth to go, and ``u_r, w_r`` from ``(V_uw, theta)``
    (:func:`_scheduled_setpoints`, warm-started at the previous pitch on the same leg). If
    no pitch is
    feasible at the scheduled speed, that step is the plain proposed method's eq. 9. Yaw is
    eq. 4 with the crab for the flown speed. Stage 2 is the built-in MPCs' (eqs. 10-11),
    with the same fallbacks as :meth:`PathFollowingController.step`.
    """

    name = "proposed"
    label = "Proposed (scheduled)"

    def __init__(self, vehicle, schedule: Schedule, waypoints, settings=None):
        self.schedule = schedule
        wps = np.asarray(waypoints, dtype=float)
        self._waypoints = wps
        self._leg_start = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(wps, axis=0),
                                                                        axis=1))))
        super().__init__(vehicle, settings)

    def reset(self) -> None:
        super().reset()
        self._leg = 1
        self._theta = math.nan

    def along_path(self, position: np.ndarray, segment: Segment) -> float:
        """Distance along the path (m) of ``position`` on the active segment."""
        wps = self._waypoints
        for leg in range(self._leg, len(wps)):
            if np.array_equal(wps[leg - 1], segment.start) and np.array_equal(wps[leg],
                                                                              segment.end):
                self._leg = leg
                break
        a, b = wps[self._leg - 1], wps[self._leg]
        d = b - a
        length = float(np.linalg.norm(d))
        frac = 0.0 if length == 0.0 else float(np.dot(position[0:3] - a, d)) / length
        return float(self._leg_start[self._leg - 1] + min(max(frac, 0.0), length))

    def step(self, state, current_ned, segment) -> ControlOutput:
        state = _real_vector(state, 12, "step", "state", "a state of 12 numbers")
        current_ned = _real_vector(current_ned, 3, "step", "current_ned",
                                   "a current estimate of 3 numbers")
        if not isinstance(segment, Segment):
            raise InputError("step", "segment", f"expected a Segment, got {describe(segment)}")
        start, end = segment.start, segment.end
        m = self._memory[0]
        u_s = w_s = th_s = psi_s = math.nan
        feasible = False
        if np.all(np.isfinite(state)) and np.all(np.isfinite(current_ned)):
            leg = self._leg
            v_uw = self.schedule.speed_at(self.along_path(state, segment))
            if self._leg != leg:  # a new target: search every pitch, as eq. 9 does
                self._theta = math.nan
            d_xy, d_z, current_speed, psi_cd = current_geometry(state, end, current_ned)
            u_s, w_s, th_s, feasible = _scheduled_setpoints(
                self._sp, v_uw, d_xy, d_z, current_speed, psi_cd,
                self.settings.pitch_limit, self._theta)
            if not feasible:  # this step is eq. 9's own
                st = _steady_proposed(self._sp, self._cfg, self._memory, state,
                                      current_ned, end)
                u_s, w_s, th_s, feasible, v_uw = st.u_r, st.w_r, st.theta, st.feasible, st.v_uw
            self._theta = th_s
            psi_s = _yaw_setpoint(self._cfg, self._memory, state, current_ned, start, end,
                                  v_uw)
        fallbacks = 0
        if not math.isfinite(u_s + w_s + th_s + psi_s):
            fallbacks = 1
            self._theta = math.nan
            m["has_steady"] = False
            m["has_crab"] = False
            if m["has_setpoints"]:
                u_s, w_s, th_s, psi_s = m["u_r_s"], m["w_r_s"], m["theta_s"], m["psi_s"]
                feasible = bool(m["setpoints_feasible"])
            else:
                u_s, w_s, th_s, psi_s, feasible = 0.0, 0.0, 0.0, state[I_PSI], False
        m["has_setpoints"] = True
        m["u_r_s"], m["w_r_s"], m["theta_s"], m["psi_s"] = u_s, w_s, th_s, psi_s
        m["setpoints_feasible"] = feasible
        thrusts, failed = self._track(state, u_s, w_s, th_s, psi_s)
        fallbacks += failed
        return self._output(thrusts, Setpoints(float(u_s), float(w_s), float(th_s),
                                               float(psi_s), bool(feasible)), fallbacks)


# ---------------------------------------------------------------------- times on the field's clock
def field_epoch(field) -> np.datetime64 | None:
    """The UTC time of a field's ``t = 0`` (a gridded forecast's start), or None (a YAML
    field's clock has no calendar)."""
    parts = getattr(field, "fields", None)
    if parts is not None:
        for part in parts:
            epoch = field_epoch(part)
            if epoch is not None:
                return epoch
        return None
    return getattr(field, "start_time", None)


def parse_seconds(text) -> float | None:
    """``text`` as seconds if it is a plain decimal number, else None (an ISO 8601 time)."""
    from .inputs import DECIMAL_NUMBER

    if isinstance(text, str) and DECIMAL_NUMBER.fullmatch(text.strip()):
        value = float(text.strip())
        return value if math.isfinite(value) else None
    return None


def parse_clock_time(text: str, epoch: np.datetime64 | None, source: str) -> float:
    """A time on the field's clock (s): seconds, or ISO 8601 for a field with an epoch."""
    from .currents.grid import as_datetime64

    seconds = parse_seconds(text)
    if seconds is not None:
        return seconds
    if epoch is None:
        raise InputError(source, "", f"expected seconds of the field's clock (a YAML field's "
                                     f"t), got {text!r}")
    moment = as_datetime64(text.strip(), source, "time")
    return float((moment - epoch) / np.timedelta64(1, "s"))


def parse_window(text: str, epoch: np.datetime64 | None,
                 source: str = "--depart-between") -> tuple[float, float]:
    """``T1,T2`` (s or ISO 8601): a departure window with ``T1 < T2``."""
    parts = str(text).split(",")
    if len(parts) != 2 or not all(p.strip() for p in parts):
        raise InputError(source, "", f"expected T1,T2 (two times), got {text!r}")
    t1, t2 = (parse_clock_time(p, epoch, source) for p in parts)
    if t2 == t1:
        raise InputError(source, "", f"empty window: T1 = T2 = {t1:g} s")
    if t2 < t1:
        raise InputError(source, "", f"reversed window: T2 = {t2:g} s is before T1 = {t1:g} s")
    return t1, t2


# ---------------------------------------------------------------------- figures and text
def plot_departures(plan: Plan, path) -> None:
    """Predicted total energy against departure time, the chosen departure marked."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.add_subplot()
    d = plan.departures
    energy = np.where(np.isfinite(d["predicted_total_energy_J"]),
                      d["predicted_total_energy_J"], np.nan)
    ax.plot(d["departure_s"] / 3600.0, energy / 1e3, color="C0", label="best plan")
    ax.plot([plan.departure_s / 3600.0], [plan.predicted_total_energy_J / 1e3], "o",
            color="C3", label=f"chosen: {plan.departure_s / 3600.0:.2f} h, "
                              f"{plan.predicted_total_energy_J / 1e3:.1f} kJ")
    ax.set_xlabel("departure (h of the field's clock)")
    ax.set_ylabel("predicted total energy (kJ)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    fig.savefig(path, dpi=120)


def plot_schedule(plan: Plan, path) -> None:
    """The relative-speed schedule along the path over the along-path current."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.add_subplot()
    s = plan.schedule
    ax.step(s["s_m"], s["relative_speed_mps"], where="post", color="C0",
            label="planned relative speed")
    ax.plot(s["s_m"], s["current_along_mps"], color="C2", label="along-path current")
    ax.plot(s["s_m"], s["ground_speed_mps"], color="C1", ls="--", label="ground speed")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("distance along the path (m)")
    ax.set_ylabel("speed (m/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(f"departure {plan.departure_s:.0f} s, arrival {plan.arrival_s:.0f} s")
    fig.savefig(path, dpi=120)


def format_plan(record: dict, out_dir) -> str:
    """A few lines describing a plan (units in the labels)."""
    when = f" ({record['departure_time']})" if "departure_time" in record else ""
    g = record["grid"]
    return (f"plan for {record['mission']['name']}: depart at {record['departure_s']:.0f} s"
            f"{when}, arrive at {record['arrival_s']:.0f} s\n"
            f"  predicted     {record['predicted_total_energy_J']:.1f} J total "
            f"({record['predicted_energy_J']:.1f} J propulsion, "
            f"{record['predicted_hotel_energy_J']:.1f} J hotel)\n"
            f"  myopic eq. 9  {record['predicted_myopic_total_energy_J']:.1f} J total, same "
            f"departure (same model)\n"
            f"  grid          ds {g['station_spacing_m']:g} m, dt {g['time_step_s']:g} s, "
            f"dV {g['speed_step_mps']:g} m/s; planned in {record['planning_time_s']:.1f} s "
            f"({record['planning_cpu_s']:.1f} s CPU)\n"
            f"  written to    {out_dir}\n")
