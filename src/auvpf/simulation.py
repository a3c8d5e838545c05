"""Closed loop: plant (eq. 1 with saturated thrusters), controller, waypoint switching.

The loop is ``out = controller.step(x, current_estimate, segment); x = plant_step(x, out)``.
Thrusts are held over each control period (zero-order hold); the control period is the
controller's (:attr:`auvpf.controllers.PathFollowingController.dt`, the MPCs' discretisation
step), so the two cannot disagree. The plant integrates eq. 1 with classical RK4
(:func:`auvpf.fossen.rk4`) in ``substeps`` sub-steps per period, because the roll mode of
DROP-Sphere is stiff (``K_p / (I_x - K_pdot)`` ~ 45 1/s, above RK4's stability limit at 0.1 s).
The convergence test in ``tests/test_simulation.py`` shows that halving the sub-step changes a
mission's energy by far less than 0.5 %.

Outcomes (:attr:`SimulationResult.termination`):

* ``completed``: every waypoint was reached within the acceptance radius;
* ``missed_waypoints``: the path was flown to its end, but at least one waypoint was passed
  without coming within its radius (:func:`auvpf.missions.advance_target`);
* ``timeout``: the time limit ran out first;
* ``diverged``: the plant's state became non-finite or implausibly fast;
* ``outside_current_field``: the current is not defined at the vehicle (land or a structure
  in a gridded field, the inside of the cylinder flow, or the edge of the grid);
* ``surfaced``: the vehicle's centre rose more than :data:`SURFACE_MARGIN_M` above the sea
  surface (``z < -SURFACE_MARGIN_M``): it is out of the water, where eq. 1 (a submerged
  vehicle with constant buoyancy) no longer holds;
* ``navigation_diverged``: the navigation filter's estimate became non-finite or its
  covariance stopped being positive definite (:mod:`auvpf.navigation`); the run stops rather
  than fly on a wrong estimate;
* ``cannot_make_headway``: the vehicle spent :data:`HEADWAY_WINDOW_S` at full thrust on every
  horizontal thruster without coming :data:`HEADWAY_MIN_M` closer to its target waypoint (the
  current is beyond what it can stem; ``simulate``'s ``saturated_window_s``, on by default,
  so in sweeps, studies and Table I too), or, with ``headway_window_s`` (``auvpf run``), it
  came no closer for that long whatever its thrust;
* ``uncontrollable``: a thruster fault (:class:`Fault`) left a layout that cannot follow the
  path.

The sea surface is ``z = 0``. Waypoints are at ``z >= 0``
(:func:`auvpf.missions.make_mission`); a vehicle may break the surface a little (a mission
that starts at ``z = 0`` does), and above ``z = 0`` every current field holds its surface
value (:class:`~auvpf.currents.ShearCurrent`, the top level of a
:class:`~auvpf.currents.GriddedCurrent`; the other fields are uniform in depth).

Only ``completed`` sets :attr:`SimulationResult.completed`.

The log is a NumPy structured array with named columns (:data:`auvpf.runlog.LOG_COLUMNS`,
units in :data:`auvpf.runlog.LOG_UNITS`), filled from named per-group buffers preallocated
for the time limit: one row per control step. :attr:`SimulationResult.trajectory` adds the
final state, the one at which completion was decided (what ``trajectory.csv`` holds); the
metrics use the log.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numba import njit
from numba.core import event

from .controllers import (
    METHODS,
    ControllerSettings,
    PathFollowingController,
    Segment,
    make_controller,
)
from .currents import ConstantCurrent, CurrentField
from .currents.sampler import as_sampler, field_sampler, sample_into
from .fossen import Rzyx, rk4
from .inputs import InputError, as_finite_float
from .missions import Mission, advance_target, default_max_time  # default_max_time: re-exported
from .runlog import (
    CURRENT_COLUMNS,
    LOG_COLUMNS,
    LOG_DTYPE,
    SETPOINT_COLUMNS,
    STATE_COLUMNS,
    THRUST_COLUMNS,
    log_dtype,
    log_unit,
    thrust_columns,
)
from .vehicle import Vehicle, default_vehicle, integrate_plant, plant_derivative_varying

if TYPE_CHECKING:
    import pandas

#: Bytes of log per control step (what a time limit costs in memory).
LOG_BYTES_PER_STEP = LOG_DTYPE.itemsize + 8 * len(LOG_COLUMNS)
#: Largest log a run may allocate (bytes): the time limit is refused above it.
MAX_LOG_BYTES = 2 * 2**30
#: What the controller may be told of the current (:attr:`SimulationSettings.current_knowledge`).
CURRENT_KNOWLEDGE = ("local", "segment", "filter", "forecast+filter")
#: The knowledge settings whose current comes from the navigation filter.
FILTER_KNOWLEDGE = ("filter", "forecast+filter")
#: Points over the rest of the segment averaged by ``current_knowledge="segment"``.
SEGMENT_SAMPLES = 8
#: Lowest speed over ground (m/s) at which the forecast along the segment is timed.
MIN_FORECAST_SPEED = 0.05
#: What :func:`simulate` uses of a controller (a wrapper around one needs the same).
CONTROLLER_PROTOCOL = ("step", "reset", "name", "dt", "settings", "solver_fallbacks",
                       "infeasible_setpoints")
#: How far (m) the vehicle's centre may rise above the sea surface (z = 0) before the run ends
#: ``surfaced``. DROP-Sphere's thrusters sit 0.28 m from its centre (``l_1``): at 1 m above
#: the surface all of it is out of the water.
SURFACE_MARGIN_M = 1.0
#: Outcomes of a run.
TERMINATIONS = ("completed", "missed_waypoints", "timeout", "diverged", "outside_current_field",
                "surfaced", "navigation_diverged", "uncontrollable", "cannot_make_headway")
#: Columns of :attr:`SimulationResult.navigation` (the filter's estimates, one row per step).
NAVIGATION_COLUMNS = ("t", "x_hat", "y_hat", "z_hat", "V_c_x_hat", "V_c_y_hat")
NAVIGATION_DTYPE = np.dtype([(c, np.float64) for c in NAVIGATION_COLUMNS])

#: A run that comes no closer than this (m) to its target waypoint ...
HEADWAY_MIN_M = 0.1
#: ... for this long (s) at full thrust on every horizontal thruster ends
#: ``cannot_make_headway`` (a current beyond the vehicle: it spins or drifts with the
#: thrusters saturated instead of flying to the time limit at full power); in ``auvpf run``
#: also for this long at any thrust. See :func:`simulate`'s ``saturated_window_s`` and
#: ``headway_window_s``.
HEADWAY_WINDOW_S = 60.0
#: A thruster is at full thrust when it delivers at least this fraction of its bound (the
#: MPCs' solutions reach a bound to within their tolerance).
FULL_THRUST_FRACTION = 0.99


@dataclass(frozen=True)
class Fault:
    """A thruster that fails during a run: from ``at_s`` (s) on it delivers no thrust, and the
    controller re-plans without it (:func:`simulate`)."""

    thruster: str
    at_s: float


@runtime_checkable
class Navigation(Protocol):
    """What the controller is told of the vehicle's state (a navigation-error model)."""

    def measure(self, t: float, x: np.ndarray) -> np.ndarray:
        """The measured state (12,) at time ``t`` (s) given the true state ``x``."""
        ...


@runtime_checkable
class FilteredNavigation(Protocol):
    """A navigation filter in the loop (:class:`auvpf.navigation.FilterNavigation`): it is
    given the true state and current (what its sensors see) and returns the estimated state,
    the current estimate and whether it is healthy; waypoint switching uses its position."""

    def observe(self, t: float, x: np.ndarray, current_ned: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, bool]:
        """``(state (12,), current (3,) m/s, healthy)`` at time ``t`` (s)."""
        ...


@dataclass(frozen=True)
class SimulationSettings:
    """Closed-loop settings.

    Attributes
    ----------
    substeps : int
        RK4 sub-steps of the plant per control period (the period is the controller's).
    max_time_s : float or None
        Stop (``termination = "timeout"``) after this time (s). ``None``: the path length at
        0.05 m/s plus 600 s (:func:`default_max_time`).
    advance_when_passed : bool
        Give a waypoint up (counted in ``missed_waypoints``; the run is then not completed)
        when the vehicle passes the plane through it normal to its segment without coming
        within the acceptance radius; see :func:`auvpf.missions.advance_target`. ``False``:
        the paper's 2 m rule alone (a vehicle that overshoots may orbit until the time limit).
    current_knowledge : {"local", "segment", "filter", "forecast+filter"}
        What the controller is told of the current: ``"local"``, the (estimated) current at
        the vehicle (the paper's setting); ``"segment"``, its mean over the rest of the active
        segment (:data:`SEGMENT_SAMPLES` points from the vehicle's position to the target
        waypoint, each at the time the vehicle gets there at its present speed towards the
        target), which is what eq. 8 assumes holds until the waypoint.
        For a constant current both are the same. ``"filter"``: the navigation filter's
        estimate (a :class:`FilteredNavigation` must be given); ``"forecast+filter"``: the
        same with the forecast (``current_estimate``) as the filter's prior.
    """

    substeps: int = 4
    max_time_s: float | None = None
    advance_when_passed: bool = True
    current_knowledge: str = "local"

    def __post_init__(self):
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int | np.integer) \
                or not 1 <= self.substeps <= 1000:
            raise InputError("SimulationSettings", "substeps",
                             f"expected a whole number from 1 to 1000, got {self.substeps!r}")
        if self.current_knowledge not in CURRENT_KNOWLEDGE:
            raise InputError("SimulationSettings", "current_knowledge",
                             f"expected one of {', '.join(CURRENT_KNOWLEDGE)}, got "
                             f"{self.current_knowledge!r}")
        if self.max_time_s is not None:
            value = as_finite_float(self.max_time_s, "SimulationSettings", "max_time_s")
            if value <= 0.0:
                raise InputError("SimulationSettings", "max_time_s",
                                 f"expected a time > 0 (s), got {self.max_time_s!r}")


@dataclass
class SimulationResult:
    """A closed-loop run: the log, the outcome, and what it was run with.

    Attributes
    ----------
    log : numpy.ndarray
        Structured array, one row per control step, columns
        :data:`auvpf.runlog.LOG_COLUMNS`.
    mission, vehicle, method, current, current_estimate
        What was run: the plant's vehicle, the method name, the true current field and the
        one the controller was told.
    completed : bool
        Every waypoint reached within the acceptance radius.
    termination : str
        One of :data:`TERMINATIONS`.
    waypoints_reached, missed_waypoints : int
        Of the ``mission.n_segments`` waypoints to reach (``WP_1 .. WP_Nw``).
    travel_time_s : float
        Time at which the path was finished (s); NaN if it was not.
    final : numpy.ndarray or None
        The state at which the run ended as 0 or 1 rows of the log's dtype;
        :attr:`trajectory` is the log with it.
    """

    log: np.ndarray
    mission: Mission
    vehicle: Vehicle
    method: str
    current: CurrentField
    current_estimate: CurrentField
    completed: bool
    termination: str
    waypoints_reached: int
    missed_waypoints: int
    travel_time_s: float
    solver_fallbacks: int
    infeasible_setpoints: int
    dt: float
    settings: SimulationSettings = field(default_factory=SimulationSettings)
    controller_settings: ControllerSettings = field(default_factory=ControllerSettings)
    max_time_s: float = math.nan
    controller_vehicle: Vehicle | None = None  #: the vehicle the controller believes in
    #: the state at which the run ended, as 0 or 1 log rows (see :attr:`trajectory`)
    final: np.ndarray | None = None
    #: the navigation filter's estimates, one row per log row (:data:`NAVIGATION_COLUMNS`);
    #: None without a filter
    navigation: np.ndarray | None = None

    @property
    def trajectory(self) -> np.ndarray:
        """The log with the final state appended: what ``trajectory.csv`` holds.

        :attr:`log` has one row per control step, the state at its start and the thrusts
        held over it, so its last state is one period before the end. This adds the state
        at which the run ended (completion decided, or the time limit reached), with zero
        thrusts (no thrust is delivered after the end; summing ``alpha T^2 dt`` over the rows
        still gives the propulsion energy), the last setpoints held and the current there;
        the final waypoint's distance can be checked from it. Nothing is added when that
        state is not finite (a diverged run) or the current is undefined there. The metrics
        are computed from :attr:`log` alone.
        """
        if self.final is None or not len(self.final):
            return self.log
        return np.concatenate((self.log, self.final))

    @property
    def steps(self) -> int:
        """Number of control steps logged."""
        return len(self.log)

    @property
    def waypoints_total(self) -> int:
        """Waypoints to reach: ``WP_1 .. WP_Nw`` (the start ``WP_0`` is not counted)."""
        return self.mission.n_segments

    def to_pandas(self) -> pandas.DataFrame:
        """The :attr:`trajectory` (the log and the final state) as a
        :class:`pandas.DataFrame` with the log's column names (units in ``df.attrs["units"]``);
        ``trajectory.csv`` names the columns with their units
        (:func:`auvpf.runlog.log_with_units`)."""
        import pandas as pd

        trajectory = self.trajectory
        df = pd.DataFrame({name: trajectory[name] for name in trajectory.dtype.names})
        df.attrs["units"] = {name: log_unit(name) for name in trajectory.dtype.names}
        return df


def plant_step(vehicle: Vehicle, x: np.ndarray, thrusts: np.ndarray, current: CurrentField,
               t: float, dt: float, substeps: int) -> np.ndarray:
    """Integrate eq. 1 over one control period with the thrusts held (RK4 sub-steps).

    The thrusts are saturated to ``+-T_max`` here, inside the plant: the commanded and the
    delivered thrust are kept apart. The field is asked for its compiled form
    (``current.sampler``, :mod:`auvpf.currents.sampler`), which
    :func:`integrate_plant_field` samples at every RK4 stage; a constant one is held over the
    period (eq. 1 as the paper has it, :func:`auvpf.vehicle.plant_derivative`), any other
    adds the current's acceleration along the path
    (:func:`auvpf.vehicle.plant_derivative_varying`). A field without a compiled form (a
    user's own class) is asked for its velocity, gradient and time derivative in Python.
    """
    return _integrate(vehicle, np.asarray(x, dtype=float), vehicle.saturate(thrusts), current,
                      t, dt, substeps)


def _integrate(vehicle: Vehicle, x: np.ndarray, delivered: np.ndarray, current: CurrentField,
               t: float, dt: float, substeps: int) -> np.ndarray:
    """:func:`plant_step` with thrusts already saturated (the closed loop saturates once).

    The field's sampler is a memo on the field: asked at every step, built once per run
    (a Gauss-Markov series is extended as the run goes on)."""
    arrays = vehicle.plant_arrays
    sampler = field_sampler(current, t + dt)
    if sampler is not None:
        return integrate_plant_field(x, arrays, delivered, tuple(sampler), float(t), dt,
                                     substeps)
    # a field without a compiled form: sampled in Python
    if getattr(current, "is_constant", False):
        ned = np.asarray(current.velocity(x[0:3], t), dtype=float)
        return integrate_plant(x, arrays, delivered, ned, dt, substeps)

    def f(ts, xs, _args):
        pos = xs[0:3]
        return plant_derivative_varying(ts, xs, (
            arrays, delivered, np.asarray(current.velocity(pos, ts), dtype=float),
            np.asarray(current.gradient(pos, ts), dtype=float),
            np.asarray(current.time_derivative(pos, ts), dtype=float)))

    h = dt / substeps
    for i in range(substeps):
        x = rk4.py_func(f, t + i * h, x, h, None)
    return x


@njit(cache=True)
def _plant_derivative_field(t, x, args):
    """:func:`auvpf.vehicle.plant_derivative_varying` with the current from a field's
    compiled form (:func:`auvpf.currents.sampler.sample_into`).

    ``args = (plant record, thrusts, FieldSampler, scratch)``, ``scratch = (V, grad V,
    dV/dt`` and three arrays of the same shapes for the parts of a sum). (The scratch in one
    nested tuple: a flat tuple of nine made every stage some 0.7 us slower.)
    """
    plant, thrusts, field_, scratch = args
    v, grad, dvdt, pv, pgrad, pdvdt = scratch
    sample_into(field_, x[0:3], t, v, grad, dvdt, pv, pgrad, pdvdt)
    return plant_derivative_varying(t, x, (plant, thrusts, v, grad, dvdt))


@njit(cache=True)
def integrate_plant_field(x, plant, thrusts, field_, t, dt, substeps):
    """Integrate the plant over ``dt`` (s) in ``substeps`` RK4 steps in the current of a
    field's compiled form ``field_`` (a :class:`~auvpf.currents.sampler.FieldSampler`, or
    ``tuple()`` of one, which costs less to pass in), compiled end to end.

    A constant field is sampled once, at the start, and held
    (:func:`auvpf.vehicle.integrate_plant`); any other is sampled at every RK4 stage.
    """
    field_ = as_sampler(field_)
    scratch = (np.empty(3), np.empty((3, 3)), np.empty(3),
               np.empty(3), np.empty((3, 3)), np.empty(3))
    if field_.constant:
        v, grad, dvdt, pv, pgrad, pdvdt = scratch
        sample_into(field_, x[0:3], t, v, grad, dvdt, pv, pgrad, pdvdt)
        return integrate_plant(x, plant, thrusts, v, dt, substeps)
    args = (plant, thrusts, field_, scratch)
    h = dt / substeps
    for i in range(substeps):
        x = rk4(_plant_derivative_field, t + i * h, x, h, args)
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


def check_time_limit(max_time_s: float, dt: float, source: str = "max_time_s") -> int:
    """Steps of a run with this time limit; refuse one whose log would not fit in memory.

    Raises
    ------
    InputError
        The log of ``max_time_s / dt`` steps (:data:`LOG_BYTES_PER_STEP` each) exceeds
        :data:`MAX_LOG_BYTES`.
    """
    steps = int(math.ceil(max_time_s / dt))
    if steps * LOG_BYTES_PER_STEP > MAX_LOG_BYTES:
        limit = MAX_LOG_BYTES / LOG_BYTES_PER_STEP * dt
        raise InputError(source, "", f"a time limit of {max_time_s:.6g} s needs a log of "
                                     f"{steps * LOG_BYTES_PER_STEP / 2**30:.3g} GiB "
                                     f"({steps} steps of {dt:g} s); the most is "
                                     f"{MAX_LOG_BYTES / 2**30:g} GiB, a limit of "
                                     f"{limit:.6g} s")
    return steps


def simulate(vehicle: Vehicle, mission: Mission, controller: PathFollowingController,
             current: CurrentField, current_estimate: CurrentField | None = None,
             settings: SimulationSettings | None = None,
             navigation: Navigation | None = None,
             faults: tuple[Fault, ...] | list[Fault] = (),
             headway_window_s: float | None = None,
             saturated_window_s: float | None = HEADWAY_WINDOW_S) -> SimulationResult:
    """Run a mission in closed loop.

    Parameters
    ----------
    vehicle : Vehicle
        The plant's parameters (may differ from the controller's model).
    mission : Mission
    controller : PathFollowingController
        Reset at the start of the run; its control period is the loop's.
    current : CurrentField
        The true current the plant is subject to.
    current_estimate : CurrentField or None
        What the controller is told; ``None`` means the true current (the paper's setting).
        It is asked at the true position.
    settings : SimulationSettings or None
    headway_window_s : float or None
        End the run ``cannot_make_headway`` when the vehicle has come no closer than
        :data:`HEADWAY_MIN_M` to its target for this long (s), whatever its thrust;
        ``auvpf run`` passes :data:`HEADWAY_WINDOW_S`. None (the default): no such end.
    saturated_window_s : float or None
        End the run ``cannot_make_headway`` when the vehicle has spent this long (s, the
        control steps counted) with every working horizontal thruster at full thrust
        (:data:`FULL_THRUST_FRACTION` of its bound, either sign) since it last came
        :data:`HEADWAY_MIN_M` closer to its target (or took a new one). Default
        :data:`HEADWAY_WINDOW_S`, for every caller (Table I, sweeps, studies); None: the time
        limit decides. Neither window changes a run it does not end: the watch only reads the
        state and the delivered thrusts. (Not settings, so that the settings' records and the
        sweeps' hashes stay as they were.)
    navigation : Navigation, FilteredNavigation or None
        What the controller is told of the state: ``navigation.measure(t, x)`` returns the
        measured state (12,) from the true one (navigation error; waypoint switching uses the
        true state). A :class:`FilteredNavigation` (``observe(t, x, current)``, a navigation
        filter on simulated sensors) gives the estimated state and current; waypoint switching
        then uses the estimated position, as on a real vehicle, and the result's
        :attr:`~SimulationResult.navigation` holds the estimates. ``None``: the true state
        (the paper's perfect knowledge). The log and the metrics always use the true state.
    faults : sequence of Fault
        Thrusters that fail during the run: at the first control step at or after ``at_s`` the
        plant holds the thruster at zero and a controller of the built-in kind is rebuilt for
        the vehicle without it (its allocation re-plans; its memory starts afresh). A layout
        left unable to follow the path (:func:`auvpf.vehicle.check_layout`) ends the run,
        ``termination = "uncontrollable"``.

    Returns
    -------
    SimulationResult

    Raises
    ------
    InputError
        An argument of the wrong kind, or a time limit whose log would not fit in memory.
    """
    settings = SimulationSettings() if settings is None else settings
    _check_arguments(vehicle, mission, controller, current, current_estimate, settings)
    filtered = navigation is not None and callable(getattr(navigation, "observe", None))
    if navigation is not None and not filtered \
            and not callable(getattr(navigation, "measure", None)):
        raise InputError("simulate", "navigation", f"expected an object with measure(t, x) "
                                                   f"or observe(t, x, current), got "
                                                   f"{type(navigation).__name__}")
    if settings.current_knowledge in FILTER_KNOWLEDGE and not filtered:
        raise InputError("simulate", "settings.current_knowledge",
                         f"{settings.current_knowledge!r} needs a navigation filter "
                         f"(navigation=auvpf.navigation.FilterNavigation(...))")
    if navigation is not None and callable(getattr(navigation, "reset", None)):
        navigation.reset()
    estimate = current if current_estimate is None else current_estimate
    dt = controller.dt
    max_time = settings.max_time_s if settings.max_time_s is not None \
        else default_max_time(mission)
    max_steps = check_time_limit(max_time, dt, "SimulationSettings.max_time_s")
    times = np.empty(max_steps)
    states = np.empty((max_steps, len(STATE_COLUMNS)))
    thrust_names = THRUST_COLUMNS if vehicle.is_legacy_layout \
        else thrust_columns(vehicle.n_thrusters)
    thrust_log = np.empty((max_steps, len(thrust_names)))
    setpoint_log = np.empty((max_steps, len(SETPOINT_COLUMNS)))
    current_log = np.empty((max_steps, len(CURRENT_COLUMNS)))
    constant = bool(getattr(current, "is_constant", False))
    segment_mean = settings.current_knowledge == "segment" \
        and not getattr(estimate, "is_constant", False)
    told_by_filter = settings.current_knowledge in FILTER_KNOWLEDGE
    nav_log = np.empty((max_steps, len(NAVIGATION_COLUMNS) - 1)) if filtered else None
    v_const = np.asarray(current.velocity(mission.waypoints[0], 0.0), dtype=float) \
        if constant else None
    targets = np.empty(max_steps, dtype=np.int32)
    feasible = np.empty(max_steps, dtype=np.bool_)
    controller.reset()

    wps = mission.waypoints
    radius = mission.acceptance_radius_m
    target = 1
    segment = _segment(wps, 1)
    x = initial_state(mission)
    t = 0.0
    termination = "timeout"
    n = 0
    travel_time = math.nan
    reached = missed = 0
    plant = vehicle
    pending = sorted(faults, key=lambda f: f.at_s)
    carried = [0, 0]  # fallbacks and infeasible setpoints of controllers replaced by a fault
    closest = math.inf  # the closest approach (m) to the target, and when it last improved
    closest_t = 0.0
    headway_window = _window(headway_window_s, "headway_window_s")
    saturated_window = _window(saturated_window_s, "saturated_window_s")
    watch = headway_window is not None or saturated_window is not None
    horizontal = _horizontal_bounds(plant)
    stalled = 0  # control steps at full horizontal thrust since the last headway
    while n < max_steps:
        if pending and t >= pending[0].at_s:
            fault = pending.pop(0)
            try:
                plant, controller = _apply_fault(plant, controller, fault)
            except InputError:
                termination = "uncontrollable"
                break
            horizontal = _horizontal_bounds(plant)
            carried[0] += controller.carried[0]
            carried[1] += controller.carried[1]
        if filtered:  # the vehicle's own estimate decides the waypoint switching
            v_here = v_const if constant else \
                np.asarray(current.velocity(x[0:3], t), dtype=float)
            if not np.all(np.isfinite(v_here)):
                termination = "outside_current_field"
                break
            measured, nav_current, healthy = navigation.observe(t, x, v_here)
            if not healthy:
                termination = "navigation_diverged"
                break
            switch_at = measured[0:3]
        else:
            switch_at = x[0:3]
        new_target, r_new, m_new = advance_target(switch_at, wps, target, radius,
                                                  settings.advance_when_passed)
        reached += r_new
        missed += m_new
        if new_target >= len(wps):
            termination = "completed" if missed == 0 else "missed_waypoints"
            travel_time = t
            break
        if new_target != target:
            target = new_target
            segment = _segment(wps, target)
            closest = math.inf
        if watch:
            to_target = math.dist(x[0:3], wps[target])
            if to_target < closest - HEADWAY_MIN_M:
                closest, closest_t, stalled = to_target, t, 0
            elif (headway_window is not None and t - closest_t > headway_window) or \
                    (saturated_window is not None
                     and stalled * dt >= saturated_window - 1e-9):
                termination = "cannot_make_headway"
                break
        if not filtered:
            v_here = v_const if constant else \
                np.asarray(current.velocity(x[0:3], t), dtype=float)
            if not np.all(np.isfinite(v_here)):
                termination = "outside_current_field"
                break
            measured = x if navigation is None else navigation.measure(t, x)
        if told_by_filter:
            told = nav_current
        elif segment_mean:
            along = float(np.dot(_ground_velocity_ned(x) + v_here, segment.end - x[0:3]))
            dist = float(np.linalg.norm(segment.end - x[0:3]))
            speed = max(along / dist, MIN_FORECAST_SPEED) if dist > 0.0 else MIN_FORECAST_SPEED
            told = segment_mean_current(estimate, x[0:3], segment.end, t, speed)
        elif estimate is current:  # the paper's perfect knowledge: asked once per step
            told = v_here
        else:
            told = estimate.velocity(x[0:3], t)
        out = controller.step(measured, told, segment)
        delivered = plant.saturate(out.thrusts)
        if saturated_window is not None and _at_full_thrust(delivered, horizontal):
            stalled += 1
        sp = out.setpoints
        times[n] = t
        states[n] = x
        thrust_log[n] = delivered
        setpoint_log[n] = (sp.u_r, sp.w_r, sp.theta, sp.psi)
        current_log[n] = v_here
        targets[n] = target
        feasible[n] = sp.feasible
        if filtered:
            nav_log[n, 0:3] = measured[0:3]
            nav_log[n, 3:5] = nav_current[0:2]
        x = _integrate(plant, x, delivered, current, t, dt, settings.substeps)
        n += 1
        t = round(n * dt, 9)
        if _diverged(x):
            termination = "diverged"
            if not constant and not _current_defined_along(current, states[n - 1],
                                                          current_log[n - 1], t - dt, dt):
                termination = "outside_current_field"
            break
        if x[2] < -SURFACE_MARGIN_M:
            termination = "surfaced"
            break
    log = np.zeros(n, dtype=LOG_DTYPE if vehicle.is_legacy_layout
                   else log_dtype(vehicle.n_thrusters))
    log["t"] = times[:n]
    for group, names in ((states, STATE_COLUMNS), (thrust_log, thrust_names),
                         (setpoint_log, SETPOINT_COLUMNS), (current_log, CURRENT_COLUMNS)):
        for i, name in enumerate(names):
            log[name] = group[:n, i]
    log["target"] = targets[:n]
    log["feasible"] = feasible[:n]
    final = _final_row(x, t, current, target, log)
    nav = None
    if filtered:
        nav = np.zeros(n, dtype=NAVIGATION_DTYPE)
        nav["t"] = times[:n]
        for i, name in enumerate(NAVIGATION_COLUMNS[1:]):
            nav[name] = nav_log[:n, i]
    return SimulationResult(
        log=log, mission=mission, vehicle=vehicle, method=controller.name, current=current,
        current_estimate=estimate, completed=termination == "completed",
        termination=termination, waypoints_reached=reached, missed_waypoints=missed,
        travel_time_s=travel_time, solver_fallbacks=controller.solver_fallbacks + carried[0],
        infeasible_setpoints=controller.infeasible_setpoints + carried[1], dt=dt,
        settings=settings,
        controller_settings=controller.settings, max_time_s=float(max_time),
        controller_vehicle=getattr(controller, "vehicle", None), final=final, navigation=nav)


def _window(value, name: str) -> float | None:
    """A watch window of :func:`simulate` (s, > 0), or None."""
    if value is None:
        return None
    window = as_finite_float(value, "simulate", name)
    if window <= 0.0:
        raise InputError("simulate", name, f"expected a number of seconds > 0, got {window:g}")
    return window


def _horizontal_bounds(vehicle: Vehicle) -> tuple[tuple[int, float, float], ...]:
    """``(index, lower, upper)`` (N) of each working thruster that pushes more horizontally
    than vertically (DROP-Sphere: T1 and T2), for :func:`_at_full_thrust`."""
    lower, upper = vehicle.thrust_bounds
    return tuple((i, float(lower[i]), float(upper[i]))
                 for i, t in enumerate(vehicle.thrusters)
                 if math.hypot(t.direction[0], t.direction[1]) > abs(t.direction[2])
                 and (lower[i] < 0.0 or upper[i] > 0.0))


def _at_full_thrust(delivered: np.ndarray, horizontal) -> bool:
    """Whether every thruster of ``horizontal`` (:func:`_horizontal_bounds`) delivers at least
    :data:`FULL_THRUST_FRACTION` of its upper or its lower bound."""
    for i, lower, upper in horizontal:
        thrust = delivered[i]
        if not ((upper > 0.0 and thrust >= FULL_THRUST_FRACTION * upper)
                or (lower < 0.0 and thrust <= FULL_THRUST_FRACTION * lower)):
            return False
    return bool(horizontal)


def _apply_fault(plant: Vehicle, controller, fault: Fault):
    """The plant and the controller after ``fault``: the thruster held at zero in both
    vehicles, and a new controller of the same kind (``carried``: the old one's counters).

    Raises
    ------
    InputError
        The thruster is not in the layout, or the layout left cannot follow the path.
    """
    from .vehicle import vehicle_from_mapping

    source = f"fault at {fault.at_s:g} s"

    def failed(v: Vehicle) -> Vehicle:
        names = [*v.failed_thrusters, fault.thruster]
        return vehicle_from_mapping({"failed_thrusters": names, "name": v.name}, source, v)

    plant = failed(plant)
    counts = (controller.solver_fallbacks, controller.infeasible_setpoints)
    if isinstance(controller, PathFollowingController):
        controller = type(controller)(failed(controller.vehicle), controller.settings)
    controller.carried = counts
    return plant, controller


def _final_row(x: np.ndarray, t: float, current: CurrentField, target: int,
               log: np.ndarray) -> np.ndarray:
    """The log row of the state at which the run ended (0 or 1 rows of the log's dtype).

    The state ``x`` at time ``t`` (s) where completion (or the time limit) was decided, the
    current there, the target of the last segment flown, zero thrusts (the thrusters stop)
    and the setpoints and feasibility of the last control step held (at rest on the initial
    heading for a run without a step). Empty when the state or the current there is not
    finite (a diverged run, or one that left the current field).
    """
    row = np.zeros(1, dtype=log.dtype)
    if not np.all(np.isfinite(x)):
        return row[:0]
    v = np.asarray(current.velocity(x[0:3], t), dtype=float)
    if not np.all(np.isfinite(v)):
        return row[:0]
    row["t"] = t
    for i, name in enumerate(STATE_COLUMNS):
        row[name] = x[i]
    for i, name in enumerate(CURRENT_COLUMNS):
        row[name] = v[i]
    row["target"] = target
    if len(log):
        for name in (*SETPOINT_COLUMNS, "feasible"):
            row[name] = log[name][-1]
    else:
        row["psi_s"] = x[5]
        row["feasible"] = True
    return row


def _segment(wps: np.ndarray, target: int) -> Segment:
    """The active segment ``WP_{target-1} -> WP_target`` with the waypoint after it
    (``next_end``, None at the last one), which the ``eco`` method plans its turn onto."""
    after = wps[target + 1] if target + 1 < len(wps) else None
    return Segment(wps[target - 1], wps[target], next_end=after)


def segment_mean_current(field: CurrentField, position: np.ndarray, target: np.ndarray,
                         t: float, speed: float = math.inf,
                         samples: int = SEGMENT_SAMPLES) -> np.ndarray:
    """Mean current (m/s, NED) of the forecast over the rest of the segment.

    ``samples`` points evenly from ``position`` to ``target`` (m), each at the time the vehicle
    gets there at ``speed`` (m/s, over ground towards the target; ``inf``: all at ``t``).
    Points where the field is undefined (NaN) are left out (all of them: NaN).
    """
    s = np.linspace(0.0, 1.0, samples)
    dist = float(np.linalg.norm(target - position))
    total, count = np.zeros(3), 0
    for f in s:
        when = t + (f * dist / speed if math.isfinite(speed) else 0.0)
        v = np.asarray(field.velocity(position + f * (target - position), when), dtype=float)
        if np.all(np.isfinite(v)):
            total += v
            count += 1
    return total / count if count else np.full(3, np.nan)


def _current_defined_along(current, x, v, t, dt) -> bool:
    """Whether the current is defined along the last step (its end estimated over ground).

    Tells a plant that diverged because it flew into an undefined part of a current field
    (NaN there) from one that diverged by itself.
    """
    start = np.asarray(x[0:3], dtype=float)
    ground = _ground_velocity_ned(x) + v
    for frac in (0.25, 0.5, 0.75, 1.0):
        p = start + frac * dt * ground
        if not np.all(np.isfinite(np.asarray(current.velocity(p, t + frac * dt), dtype=float))):
            return False
    return True


def _ground_velocity_ned(x) -> np.ndarray:
    """``R(Theta) v_r`` (m/s, NED): the velocity through the water in {n}."""
    return Rzyx(x[3], x[4], x[5]) @ np.asarray(x[6:9], dtype=float)


def _check_arguments(vehicle, mission, controller, current, current_estimate, settings):
    """:func:`simulate`'s arguments are of the documented kinds (one :class:`InputError`)."""
    checks = (("vehicle", vehicle, Vehicle), ("mission", mission, Mission),
              ("settings", settings, SimulationSettings))
    for name, value, kind in checks:
        if not isinstance(value, kind):
            raise InputError("simulate", name, f"expected a {kind.__name__}, got "
                                               f"{type(value).__name__}")
    if not isinstance(controller, PathFollowingController):
        missing = [a for a in CONTROLLER_PROTOCOL if not hasattr(controller, a)]
        if missing:
            raise InputError("simulate", "controller",
                             f"expected a PathFollowingController (or an object with "
                             f"{', '.join(CONTROLLER_PROTOCOL)}), got "
                             f"{type(controller).__name__} without {', '.join(missing)}")
    for name, value in (("current", current), ("current_estimate", current_estimate)):
        if value is not None and not callable(getattr(value, "velocity", None)):
            raise InputError("simulate", name, f"expected a current field with "
                                               f"velocity(position, t), got "
                                               f"{type(value).__name__}")
    if current is not None and not getattr(current, "is_constant", False):
        for method in ("gradient", "time_derivative"):
            if not callable(getattr(current, method, None)):
                raise InputError("simulate", "current", f"a current that varies needs "
                                                        f"{method}(position, t) for the plant "
                                                        f"(the current's acceleration); "
                                                        f"{type(current).__name__} has none")
    if current is None:
        raise InputError("simulate", "current", "expected a current field, got None")
    if mission.lookahead_m != controller.settings.lookahead_m:
        raise InputError("simulate", "mission.lookahead_m",
                         f"the mission is to be flown with a lookahead of "
                         f"{mission.lookahead_m:g} m but the controller uses "
                         f"{controller.settings.lookahead_m:g} m; build the controller with "
                         f"ControllerSettings().for_mission(mission)")


def fly(method: str, vehicle: Vehicle, mission: Mission, current: CurrentField, *,
        settings: SimulationSettings | None = None) -> SimulationResult:
    """One closed-loop run of ``method``: the controller built for ``mission`` with the
    vehicle's own settings (:func:`auvpf.controllers.make_controller`), then :func:`simulate`.

    The one place where a method name, a vehicle, a mission and a current become a run:
    Table I's cases and the benchmarks' closed loops go through it. A run whose controller has
    other settings, a controller vehicle, sensors or faults (``auvpf run``, the studies) builds
    its controller and calls :func:`simulate` itself.

    Parameters
    ----------
    method : str
        A key of :data:`auvpf.controllers.CONTROLLERS` (``proposed``, ``los``, ``eco``,
        ``ilos``, ``alos``).
    vehicle : Vehicle
        The plant, and the controller's model of it.
    mission : Mission
        The path; the controller's lookahead and turn settings follow it.
    current : CurrentField
        The current the plant moves in (and the controller knows, as in the paper).
    settings : SimulationSettings or None
        Closed-loop settings (time limit, current knowledge ...).

    Returns
    -------
    SimulationResult
    """
    controller = make_controller(method, vehicle, mission=mission)
    return simulate(vehicle, mission, controller, current, settings=settings)


#: Waypoints (m, NED) of the mission :func:`warm_up` flies a few steps of.
WARM_UP_WAYPOINTS = ((0.0, 0.0, 0.0), (3.0, 0.0, 0.5), (3.0, 3.0, 1.0))
#: Control steps of each method in :func:`warm_up`.
WARM_UP_STEPS = 3


# ---------------------------------------------------------------------- compiling once
class _CompileListener(event.Listener):
    """Counts numba compilations (not cache loads); calls ``on_first`` before the first."""

    def __init__(self, on_first: Callable[[], None] | None):
        self.on_first = on_first
        self.compiled = 0

    def on_start(self, ev: event.Event) -> None:
        if self.compiled == 0 and self.on_first is not None:
            self.on_first()
        self.compiled += 1

    def on_end(self, ev: event.Event) -> None:
        pass


def warm_up(vehicle: Vehicle | None = None,
            on_compile: Callable[[], None] | None = None) -> int:
    """Make every numba kernel a case runs ready in this process.

    Flies :data:`WARM_UP_STEPS` control steps of each method (controller and plant) on a
    3 m mission. Kernels in numba's on-disk cache are loaded from it; the others are
    compiled, and saved to the cache. ``auvpf run`` and ``auvpf table1`` call it before their
    runs (with the compile notice); a sweep before forking its pool and on each Dask worker,
    so that no worker spends its first batch compiling.

    Parameters
    ----------
    vehicle : Vehicle or None
        ``None``: DROP-Sphere.
    on_compile : callable or None
        Called once, just before the first kernel is actually compiled (never when every
        kernel is cached or already loaded); e.g. to say that this will take a while.
        Detected with numba's ``numba:compile`` event, which a cache load does not fire.

    Returns
    -------
    int
        Number of kernels compiled (0: nothing needed compiling).
    """
    vehicle = default_vehicle() if vehicle is None else vehicle
    mission = Mission(np.array(WARM_UP_WAYPOINTS), name="warm-up")
    listener = _CompileListener(on_compile)
    with event.install_listener("numba:compile", listener):
        for method in METHODS:
            controller = make_controller(method, vehicle, mission=mission)
            settings = SimulationSettings(max_time_s=WARM_UP_STEPS * controller.dt)
            simulate(vehicle, mission, controller, ConstantCurrent(0.01, -0.01),
                     settings=settings)
    return listener.compiled
