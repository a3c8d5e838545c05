"""Closed loop: plant (eq. 1 with saturated thrusters), controller, waypoint switching.

The loop is ``out = controller.step(x, current_estimate, segment); x = plant_step(x, out)``.
Thrusts are held over each control period (zero-order hold); the plant integrates eq. 1 with
classical RK4 in ``substeps`` sub-steps per period, because the roll mode of DROP-Sphere is
stiff (``K_p / (I_x - K_pdot)`` ~ 45 1/s, above RK4's stability limit at 0.1 s). The
convergence test in ``tests/test_simulation.py`` shows that halving the sub-step changes a
mission's energy by far less than 0.5 %.

The log is a NumPy structured array with named columns (:data:`LOG_COLUMNS`), filled from a
buffer preallocated for the maximum mission time and named once at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .controllers import PathFollowingController, Segment
from .currents import CurrentField
from .missions import Mission, advance_target
from .vehicle import Vehicle, rk4_plant_step, saturate, state_derivative

#: Columns of the simulation log (SI units: s, m, rad, m/s, rad/s, N).
LOG_COLUMNS = (
    "t", "x", "y", "z", "phi", "theta", "psi", "u_r", "v_r", "w_r", "p", "q", "r",
    "T1", "T2", "T3", "T4", "u_r_s", "w_r_s", "theta_s", "psi_s", "target", "feasible")

LOG_DTYPE = np.dtype([(c, np.int32 if c == "target" else (np.bool_ if c == "feasible"
                       else np.float64)) for c in LOG_COLUMNS])


@dataclass(frozen=True)
class SimulationSettings:
    """Closed-loop settings.

    Attributes
    ----------
    dt : float
        Control period (s).
    substeps : int
        RK4 sub-steps of the plant per control period.
    max_time_s : float or None
        Stop (``completed = False``) after this time (s). ``None``: the path length at
        0.05 m/s plus 600 s (:func:`default_max_time`).
    advance_when_passed : bool
        Give a waypoint up (counted in ``missed_waypoints``) when the vehicle passes the plane
        through it normal to its segment without coming within the acceptance radius; see
        :func:`auvpf.missions.advance_target`. In the paper's runs every waypoint is reached
        first, so this changes none of them. ``False``: the paper's 2 m rule alone (a vehicle
        that overshoots may orbit until the time limit).
    """

    dt: float = 0.1
    substeps: int = 4
    max_time_s: float | None = None
    advance_when_passed: bool = True


@dataclass
class SimulationResult:
    """A closed-loop run: the log, whether all waypoints were reached, and run counters."""

    log: np.ndarray
    mission: Mission
    vehicle: Vehicle
    method: str
    completed: bool
    waypoints_reached: int
    travel_time_s: float
    termination: str
    solver_fallbacks: int
    infeasible_setpoints: int
    dt: float
    missed_waypoints: int = 0

    @property
    def steps(self) -> int:
        """Number of control steps logged."""
        return len(self.log)


def plant_step(vehicle: Vehicle, x: np.ndarray, thrusts: np.ndarray, current: CurrentField,
               t: float, dt: float, substeps: int) -> np.ndarray:
    """Integrate eq. 1 over one control period with the thrusts held (RK4 sub-steps).

    The thrusts are saturated to ``+-T_max`` here, inside the plant: the commanded and the
    delivered thrust are kept apart. A field that declares ``is_constant = True`` runs the
    compiled kernel :func:`auvpf.vehicle.rk4_plant_step`; any other field is asked for the
    current at every RK4 stage.
    """
    return _integrate(vehicle, x, saturate(vehicle, thrusts), current, t, dt, substeps)


def _integrate(vehicle: Vehicle, x: np.ndarray, delivered: np.ndarray, current: CurrentField,
               t: float, dt: float, substeps: int) -> np.ndarray:
    """:func:`plant_step` with thrusts already saturated (the closed loop saturates once)."""
    if getattr(current, "is_constant", False):
        return rk4_plant_step(*vehicle.plant_arrays, x, delivered,
                              np.asarray(current.velocity(x[0:3], t), dtype=float), dt, substeps)
    h = dt / substeps
    for i in range(substeps):
        ti = t + i * h

        def f(xs, ts):
            return state_derivative(vehicle, xs, delivered, current.velocity(xs[0:3], ts))

        k1 = f(x, ti)
        k2 = f(x + 0.5 * h * k1, ti + 0.5 * h)
        k3 = f(x + 0.5 * h * k2, ti + 0.5 * h)
        k4 = f(x + h * k3, ti + h)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


@njit(cache=True)
def _diverged(x) -> bool:
    """A non-finite state, or a relative speed above 50 m/s."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return True
    return abs(x[6]) > 50.0 or abs(x[7]) > 50.0 or abs(x[8]) > 50.0


def initial_state(mission: Mission) -> np.ndarray:
    """At rest at ``WP_0``, level, heading towards ``WP_1``."""
    x = np.zeros(12)
    x[0:3] = mission.waypoints[0]
    x[5] = mission.initial_heading()
    return x


def default_max_time(mission: Mission) -> float:
    """Default time limit (s): the path at 0.05 m/s plus 600 s."""
    return mission.path_length / 0.05 + 600.0


def simulate(vehicle: Vehicle, mission: Mission, controller: PathFollowingController,
             current: CurrentField, current_estimate: CurrentField | None = None,
             settings: SimulationSettings | None = None) -> SimulationResult:
    """Run a mission in closed loop.

    Parameters
    ----------
    vehicle : Vehicle
        The plant's parameters (may differ from the controller's model).
    mission : Mission
    controller : PathFollowingController
        Reset at the start of the run.
    current : CurrentField
        The true current the plant is subject to.
    current_estimate : CurrentField or None
        What the controller is told; ``None`` means the true current (the paper's setting).
    settings : SimulationSettings or None

    Returns
    -------
    SimulationResult
    """
    settings = settings or SimulationSettings()
    estimate = current if current_estimate is None else current_estimate
    dt = settings.dt
    max_time = settings.max_time_s if settings.max_time_s is not None \
        else default_max_time(mission)
    max_steps = int(math.ceil(max_time / dt))
    buf = np.zeros((max_steps, len(LOG_COLUMNS)))  # filled row by row, named at the end
    controller.reset()

    wps = mission.waypoints
    radius = mission.acceptance_radius_m
    segments = [Segment(wps[i - 1], wps[i]) for i in range(1, len(wps))]
    target = 1
    x = initial_state(mission)
    t = 0.0
    termination = "timeout"
    n = 0
    travel_time = math.nan
    reached = missed = 0
    while n < max_steps:
        target, r_new, m_new = advance_target(x[0:3], wps, target, radius,
                                              settings.advance_when_passed)
        reached += r_new
        missed += m_new
        if target >= len(wps):
            termination = "completed"
            travel_time = t
            break
        out = controller.step(x, estimate.velocity(x[0:3], t), segments[target - 1])
        thrusts = saturate(vehicle, out.thrusts)
        sp = out.setpoints
        row = buf[n]
        row[0] = t
        row[1:13] = x
        row[13:17] = thrusts
        row[17], row[18], row[19], row[20] = sp.u_r, sp.w_r, sp.theta, sp.psi
        row[21] = target
        row[22] = sp.feasible
        x = _integrate(vehicle, x, thrusts, current, t, dt, settings.substeps)
        n += 1
        t = round(n * dt, 9)
        if _diverged(x):
            termination = "diverged"
            break
    log = np.zeros(n, dtype=LOG_DTYPE)
    for i, name in enumerate(LOG_COLUMNS):
        log[name] = buf[:n, i]
    return SimulationResult(
        log=log, mission=mission, vehicle=vehicle, method=controller.name,
        completed=termination == "completed", waypoints_reached=reached,
        travel_time_s=travel_time, termination=termination,
        solver_fallbacks=controller.solver_fallbacks,
        infeasible_setpoints=controller.infeasible_setpoints, dt=dt, missed_waypoints=missed)
