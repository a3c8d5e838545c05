"""The path-following controllers behind one interface.

* :class:`EnergyOptimalController`: the paper's proposed method (Sec. III): yaw by LOS
  (eq. 4), relative surge, relative heave and pitch by the energy optimisation of eq. 9, then the
  two tracking MPCs (eqs. 10-11).
* :class:`LOSController`: the paper's benchmark (Sec. IV-A): yaw by LOS (eq. 4), zero relative
  heave, pitch by vertical LOS (eq. 12), surge by eq. 13, the same tracking MPCs.
* :class:`EcoController`: the proposed method with energy-aware course transitions (not in
  the paper): the turn is planned (:mod:`auvpf.turns`): it begins before the waypoint, the yaw
  setpoint moves at the energy-optimal turn rate ``r*``, the crab change is scheduled with
  the turn, and stage 2 prices the yaw differential thrust.
* :class:`ILOSController` and :class:`ALOSController`: the benchmark with steering that
  needs no current knowledge (not in the paper): integral LOS (Borhaug et al. 2008) or
  adaptive LOS (Fossen 2023; Fossen and Aguiar 2024) in both planes instead of the crab and
  attack angles of eqs. 4 and 12; zero relative heave and the surge of eq. 13 as the
  benchmark (``docs/baselines.md``).

Both are usable outside our simulator::

    ctrl = EnergyOptimalController(vehicle)
    out = ctrl.step(state, current_estimate, Segment(wp_prev, wp_next))
    # eco plans the turn onto the next leg when it knows it:
    out = ctrl.step(state, current_estimate, Segment(wp_prev, wp_next, next_end=wp_after))
    out.thrusts      # [T1, T2, T3, T4] (N)
    out.setpoints    # what stage 1 chose

``state`` is ``[x, y, z, phi, theta, psi, u_r, v_r, w_r, p, q, r]`` (NED position in m, Euler
angles in rad, velocities relative to the water in {b}); ``current_estimate`` the earth-frame
current ``[V_c^x, V_c^y, V_c^z]`` (m/s) at the vehicle.

Sideslip in eq. 4 (``sideslip`` setting): ``"crab"`` (default) uses the steady-state crab angle
on the path (course ``gamma_p^h``) from the current estimate and the relative-speed setpoint
(:func:`auvpf.guidance.crab_angle`); the LOS term ``atan(y_e / Delta_h)`` then steers onto the
path as in still water. (Crabbing for the LOS course instead saturated at 90 deg after each turn,
when the course points 45 deg off the path into a cross-current.)
``"measured"`` uses the paper's ``beta`` from the measured velocity over ground. The measured
law closes a loop through the heading, which made a vehicle that is slow relative to the
current spin on the spot; the README compares the two in the zero-current cases.
``"course"`` crabs for the LOS course ``chi_d = gamma_p^h - atan(y_e / Delta_h)`` rather than
for the path: the heading that makes the velocity over ground point along ``chi_d`` (exact for
any ratio of current to speed below one), so the vehicle approaches the path at the angle LOS
asks for. Crabbing for the path turns the heading, not the course, by the LOS angle: with a
current near the relative speed the approach then slows to a few cm/s (the BlueROV2 Heavy,
flying 0.08 m/s through a 0.15 m/s current, converged by 0.03 m/s and left a mean 0.69 m 3D
cross-track error on the inspection legs). Left unset (``None``), ``sideslip`` and
``crab_time_constant_s`` take the vehicle file's ``guidance:`` values
(:attr:`auvpf.vehicle.Vehicle.guidance`), else the paper's ``"crab"`` and 10 s.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import ClassVar, Literal, NamedTuple

import numpy as np
from numba import njit

from .fossen import I_PHI, I_PSI, I_Q, I_R, I_THETA, I_U, I_V, I_W, Rzyx, sat, ssa
from .guidance import (
    alos_estimate_rate,
    attack_angle,
    crab_angle,
    horizontal_cross_track_error,
    horizontal_path_angle,
    ilos_integral_rate,
    ilos_pitch_setpoint,
    ilos_yaw_setpoint,
    los_course,
    los_pitch_setpoint,
    los_yaw_setpoint,
    sideslip_angle,
    vertical_cross_track_error,
    vertical_path_angle,
)
from .inputs import InputError, describe
from .methods import METHOD_LABELS, METHODS, method_label  # noqa: F401 (re-exported)
from .mpc import (
    HORIZONTAL_DTYPE,
    VERTICAL_DTYPE,
    HorizontalMPC,
    MPCSettings,
    PlaneProblem,
    VerticalMPC,
    horizontal_plan_into,
    layout_params,
    layout_track_into,
    layout_work_size,
    plane_workspace_size,
    vertical_plan_into,
)
from .records import record
from .setpoints import (
    PITCH_LIMIT,
    STEADY_STATE_DTYPE,
    SteadySetpoints,
    _optimal_setpoints,
    _optimal_surge_setpoint,
    current_geometry,
    steady_state_params,
)
from .turns import (
    PLAN_INPUTS,
    TurnSettings,
    all_finite,
    eco_yaw_setpoint,
    ending_ramp_reference,
    mean_ramp_reference,
    same_point,
)
from .vehicle import SIDESLIP_TERMS, Vehicle

#: The float64 dtype of native arrays (an identity test is ~0.1 us cheaper per step than ``==``;
#: any other float64 dtype object takes the full check, with the same result).
_FLOAT64 = np.dtype(np.float64)
_SHAPE_STATE, _SHAPE_CURRENT = (12,), (3,)


def _real_vector(value, size: int, source: str, field: str, what: str) -> np.ndarray:
    """``value`` as a float array of shape ``(size,)``: a shape and type check, no loop.

    Integers and floats only (no booleans, strings, complex or objects); the values are not
    checked (NaN stands for a missing measurement). A float64 array of the right shape (what
    the closed loop passes every step) is returned as it is, at once.
    """
    if type(value) is np.ndarray and value.dtype is _FLOAT64 and value.shape == (size,):
        return value
    try:
        array = np.asarray(value)
    except (TypeError, ValueError):  # a ragged nesting
        raise InputError(source, field, f"expected {what}, got {describe(value)}") from None
    if array.shape != (size,) or array.dtype.kind not in "fiu":
        got = f"shape {array.shape}" if array.shape != (size,) else f"dtype {array.dtype}"
        raise InputError(source, field, f"expected {what}, got {got}: {describe(value)}")
    return array if array.dtype == np.float64 else array.astype(np.float64)


@dataclass(frozen=True)
class Segment:
    """The active path segment: from the last-visited waypoint to the target (m, NED).

    ``start`` and ``end`` are finite positions ``[x, y, z]`` (m), stored as read-only float
    arrays; anything else raises :class:`~auvpf.inputs.InputError`. ``next_end`` is the
    waypoint after the target (``WP_{i+1}``), or ``None`` when the target is the last one or
    the caller does not say: only ``eco`` reads it (to plan the turn onto the next leg);
    ``Segment(start, end)`` stays valid for every method.
    """

    start: np.ndarray
    end: np.ndarray
    next_end: np.ndarray | None = None

    def __post_init__(self):
        for name in ("start", "end", "next_end"):
            if name == "next_end" and self.next_end is None:
                continue
            point = np.array(_real_vector(getattr(self, name), 3, "Segment", name,
                                          "a position [x, y, z] (m) of 3 numbers"))
            if not np.all(np.isfinite(point)):
                raise InputError("Segment", name, f"expected a finite position [x, y, z] (m), "
                                                  f"got {describe(point.tolist())}")
            point.setflags(write=False)
            object.__setattr__(self, name, point)
        # the three points as the compiled step takes them: one (3, 3) array, rows start,
        # end and next_end (NaN: none), so that a step passes one array for the segment
        points = np.full((3, 3), np.nan)
        points[0], points[1] = self.start, self.end
        if self.next_end is not None:
            points[2] = self.next_end
        points.setflags(write=False)
        object.__setattr__(self, "_points", points)


@dataclass(frozen=True)
class Setpoints:
    """Stage-1 setpoints (m/s, rad) and whether the setpoint problem was feasible."""

    u_r: float
    w_r: float
    theta: float
    psi: float
    feasible: bool = True


@dataclass(frozen=True)
class ControlOutput:
    """Commanded thrusts ``[T1, T2, T3, T4]`` (N, within +-T_max) and the setpoints."""

    thrusts: np.ndarray
    setpoints: Setpoints


class StageOne(NamedTuple):
    """Stage 1 of one control step inside the compiled code (:func:`_stage1`).

    The compiled kernels pass it on by value (no cost); the kernels called from Python
    (:func:`_control_step_kernel`, :func:`_layout_step_kernel`) return its fields flat,
    because numba boxes a returned NamedTuple through its Python class: 3.3 us more per call
    than a flat tuple for a step's nested result (measured), a tenth of a control step.

    Attributes
    ----------
    u_r, w_r : float
        Relative surge and heave velocity setpoints (m/s).
    theta, psi : float
        Pitch and yaw setpoints (rad).
    feasible : bool
        Whether the setpoint problem was feasible.
    fallbacks : int
        Fallbacks of this step: 1 if stage 1 held its previous setpoints; the step kernels
        add one per plane whose QP failed.
    """

    u_r: float
    w_r: float
    theta: float
    psi: float
    feasible: bool
    fallbacks: int


_new_object = object.__new__


#: The paper's values of the guidance settings a vehicle file may tune (``guidance:``):
#: eq. 4's sideslip term and the crab filter.
GUIDANCE_DEFAULTS: dict[str, object] = {"sideslip": "crab", "crab_time_constant_s": 10.0}


@dataclass(frozen=True)
class ControllerSettings:
    """Settings of both controllers.

    Attributes
    ----------
    lookahead_m : float
        LOS lookahead ``Delta_h = Delta_v`` (m); the paper uses 2 m.
    mpc : MPCSettings
        Tracking MPC settings (N = 10, dt = 0.1 s, lambda_h = lambda_v = 50).
    sideslip : {"crab", "measured", "course"} or None
        Sideslip term of eq. 4 (see module docstring). ``None``: the vehicle's
        (``Vehicle.guidance``), else ``"crab"``.
    pitch_limit : float
        Pitch range of the proposed method's setpoint search (rad), see
        :func:`auvpf.setpoints.optimal_setpoints`.
    crab_time_constant_s : float or None
        First-order filter on the crab angle (s), ``0`` for none (``None``: the vehicle's, else
        10 s): the heading step at a course
        transition is then the path's change of direction, and the crab for the new leg builds
        up at a yaw rate the vehicle can afford (the steady crab of a slow vehicle in a
        cross-current reaches 60 deg, which unfiltered made 150-deg full-thrust turns). With no
        current the crab is zero and the filter changes nothing.
    los_pitch_limit : float
        The benchmark's pitch setpoint (eq. 12) is clipped to this (rad): on a steep or
        vertical segment ``gamma_p^v`` reaches -90 deg, where the Euler angles of eq. 1a are
        singular. No Table I run comes near it.
    eco : TurnSettings
        The ``eco`` method's course-transition knobs (:class:`auvpf.turns.TurnSettings`);
        read by ``eco`` only.
    ilos_sigma_h, ilos_sigma_v : float
        ILOS integral gains ``sigma`` (m/s, > 0) in the horizontal and vertical planes
        (:func:`auvpf.guidance.ilos_integral_rate`); read by ``ilos`` only. Default 0.1 m/s:
        ours, not from the sources (they leave ``sigma`` to the designer). Linearised about
        the path, with the heading (pitch) tracked exactly and relative speed ``U``, the
        cross-track error obeys ``s^2 + (U / Delta) s + U sigma / Delta^2 = 0``: damping
        ``zeta = sqrt(U / sigma) / 2``, critical at ``sigma = U / 4``; 0.1 m/s gives
        ``zeta`` = 0.5 at U = 0.1 m/s and 1 at 0.4 m/s (eq. 13 picks 0.02-0.4 m/s in the
        Table I currents, the lower end with the current from behind). Measured on the
        lawnmower in a 0.15 m/s cross-current: 0.04 m/s left a mean 3D cross-track error of
        0.95 m, 0.1 m/s 0.69 m, 0.2 m/s 0.67 m.
    alos_gamma_h, alos_gamma_v : float
        ALOS adaptation gains ``gamma`` (1/(m s), > 0) in the two planes
        (:func:`auvpf.guidance.alos_estimate_rate`); read by ``alos`` only. Default 0.025:
        ours, the ILOS default's equivalent at ``Delta = 2`` m (linearised, ALOS is ILOS with
        ``gamma = sigma / Delta^2``: ``s^2 + (U / Delta) s + U gamma = 0``). Fossen's MSS
        toolbox suggests 0.001 for a 5-20 m lookahead (``ALOSpsi.m``). Measured as above:
        0.01 left 0.60 m, 0.025 0.52 m, 0.05 0.44 m (with 7 % and 11 % more energy than 0.01).
    alos_bound : float
        Bound ``M`` (rad, in (0, pi/2)) of the projection that keeps the ALOS estimates in
        ``|beta_hat|, |alpha_hat| <= M + eps`` (:func:`auvpf.guidance.projection`); read by
        ``alos`` only. Default 60 deg (ours): the largest crab the default crab filter's
        notes report for a slow vehicle in a cross-current.
    alos_margin : float
        The projection's ``eps`` (rad, > 0); default 0.01 rad (ours; MSS uses 0.001).
    attack_angle_limit : float
        ``|alpha|`` of eq. 12 is clipped to this (rad); and ``alpha = 0`` when the vehicle does
        not move forward over ground (``u_r + u_c <= 0.01`` m/s), where ``atan2`` flips by
        ``pi`` (the benchmark's pitch setpoint swung between +-160 deg there).
    """

    lookahead_m: float = 2.0
    mpc: MPCSettings = field(default_factory=MPCSettings)
    sideslip: Literal["crab", "measured", "course"] | None = None
    pitch_limit: float = PITCH_LIMIT
    attack_angle_limit: float = math.radians(30.0)
    crab_time_constant_s: float | None = None
    los_pitch_limit: float = math.radians(60.0)
    eco: TurnSettings = field(default_factory=TurnSettings)
    ilos_sigma_h: float = 0.1
    ilos_sigma_v: float = 0.1
    alos_gamma_h: float = 0.025
    alos_gamma_v: float = 0.025
    alos_bound: float = math.radians(60.0)
    alos_margin: float = 0.01

    def for_mission(self, mission) -> ControllerSettings:
        """These settings with the mission's LOS lookahead (``Mission.lookahead_m``)."""
        return replace(self, lookahead_m=float(mission.lookahead_m))

    def for_vehicle(self, vehicle: Vehicle) -> ControllerSettings:
        """These settings with the unset (``None``) guidance fields resolved: the vehicle's
        ``guidance:`` values (:attr:`auvpf.vehicle.Vehicle.guidance`), else the paper's
        (:data:`GUIDANCE_DEFAULTS`). A value set here wins over the vehicle's."""
        tuning = dict(vehicle.guidance)
        return replace(self, **{
            name: tuning.get(name, default) if getattr(self, name) is None
            else getattr(self, name) for name, default in GUIDANCE_DEFAULTS.items()})


    def identity(self) -> dict:
        """The settings as a sweep's run keys hash them (:mod:`auvpf.studies.spec`).

        ``dataclasses.asdict`` of the settings, without the fields of
        :data:`KEY_NEUTRAL_DEFAULTS` while they hold their defaults: the ILOS/ALOS gains came
        after the run keys, which also seed each run's disturbances, so a spec that leaves
        them alone keeps its keys and its Monte-Carlo draws; one that changes them gets new
        keys.
        """
        out = asdict(self)
        for key, default in GUIDANCE_DEFAULTS.items():  # unset hashes as the paper's value
            if out[key] is None:
                out[key] = default
        for key, default in KEY_NEUTRAL_DEFAULTS.items():
            if out[key] == default:
                del out[key]
        return out


#: Settings left out of :meth:`ControllerSettings.identity` at these (their default) values.
KEY_NEUTRAL_DEFAULTS: dict[str, float] = {
    name: getattr(ControllerSettings, name)
    for name in ("ilos_sigma_h", "ilos_sigma_v", "alos_gamma_h", "alos_gamma_v", "alos_bound",
                 "alos_margin")}


# ---------------------------------------------------------------------- compiled step
#: The settings as the compiled step reads them (from :class:`ControllerSettings`): a
#: one-element record (:mod:`auvpf.records`), read as ``cfg[0].lookahead``.
CONFIG_DTYPE = np.dtype([
    ("lookahead", "f8"),  # Delta_h = Delta_v (m)
    ("measured_sideslip", "?"),  # the paper's measured beta in eq. 4 (else the filtered crab)
    ("course_sideslip", "?"),  # the crab for the LOS course (else for the path)
    ("pitch_limit", "f8"),  # eq. 9 pitch range (rad)
    ("attack_angle_limit", "f8"),  # |alpha| bound of eq. 12 (rad)
    ("crab_time_constant", "f8"),  # crab filter (s)
    ("los_pitch_limit", "f8"),  # eq. 12 pitch setpoint bound (rad)
    ("horizon", "i8"),  # N
    ("dt", "f8"),  # control period (s)
    ("surge_weight", "f8"),  # lambda_h
    ("heave_weight", "f8"),  # lambda_v
    ("input_weight", "f8"),  # rho (N^-2)
    ("T_max", "f8"),  # thrust limit (N)
    # eco only (auvpf.turns.TurnSettings and the vehicle's yaw constants)
    ("turn_rate_scale", "f8"),  # r_lim = scale * r* on straight legs and gentle turns
    ("turn_miss_distance", "f8"),  # d_miss (m)
    ("turn_drift_distance", "f8"),  # d_drift (m)
    ("turn_deviation_distance", "f8"),  # d_dev (m)
    ("turn_trochoid", "?"),  # plan turns over ground in the current (trochoid_plan)
    ("turn_landing", "?"),  # a heading change is never slower than landing_rate
    ("turn_landing_overshoot", "f8"),  # d_over (m)
    ("turn_landing_offset", "f8"),  # d_off (m)
    ("turn_max_lead", "f8"),  # L_cap (m)
    ("turn_leg_fraction", "f8"),  # f_leg
    ("turn_max_rate", "f8"),  # r_max (rad/s)
    ("turn_thrust_per_rate", "f8"),  # K = N_r / l_2 (N s/rad)
    ("yaw_input_weight", "f8"),  # rho_d (N^-2)
    ("turn_feedforward", "?"),  # the MPC gets the ramp's mean over its horizon
    # ilos and alos only
    ("ilos_sigma_h", "f8"), ("ilos_sigma_v", "f8"),  # ILOS integral gains sigma (m/s)
    ("alos_gamma_h", "f8"), ("alos_gamma_v", "f8"),  # ALOS adaptation gains (1/(m s))
    ("alos_bound", "f8"), ("alos_margin", "f8"),  # projection M and eps (rad)
])


def kernel_config(settings: ControllerSettings, vehicle: Vehicle) -> np.ndarray:
    """The :data:`CONFIG_DTYPE` record of a controller's settings and vehicle (unset
    guidance fields resolved, :meth:`ControllerSettings.for_vehicle`)."""
    settings = settings.for_vehicle(vehicle)
    m, e = settings.mpc, settings.eco
    return record(
        CONFIG_DTYPE, lookahead=settings.lookahead_m,
        measured_sideslip=settings.sideslip == "measured",
        course_sideslip=settings.sideslip == "course", pitch_limit=settings.pitch_limit,
        attack_angle_limit=settings.attack_angle_limit,
        crab_time_constant=settings.crab_time_constant_s,
        los_pitch_limit=settings.los_pitch_limit, horizon=m.horizon, dt=m.dt,
        surge_weight=m.surge_weight, heave_weight=m.heave_weight, input_weight=m.input_weight,
        T_max=vehicle.T_max, turn_rate_scale=e.rate_scale,
        turn_miss_distance=e.miss_distance_m, turn_drift_distance=e.drift_distance_m,
        turn_deviation_distance=e.deviation_distance_m, turn_trochoid=e.trochoid,
        turn_landing=e.landing, turn_landing_overshoot=e.landing_overshoot_m,
        turn_landing_offset=e.landing_offset_m, turn_max_lead=e.max_lead_m,
        turn_leg_fraction=e.leg_fraction,
        turn_max_rate=e.max_rate_fraction * 2.0 * vehicle.T_max * vehicle.l_2 / vehicle.N_r,
        turn_thrust_per_rate=vehicle.N_r / vehicle.l_2, yaw_input_weight=e.yaw_input_weight,
        turn_feedforward=e.feedforward, ilos_sigma_h=settings.ilos_sigma_h,
        ilos_sigma_v=settings.ilos_sigma_v, alos_gamma_h=settings.alos_gamma_h,
        alos_gamma_v=settings.alos_gamma_v, alos_bound=settings.alos_bound,
        alos_margin=settings.alos_margin)


#: The controller's memory between steps: one record, updated in place by the compiled step.
MEMORY_DTYPE = np.dtype([
    ("has_steady", np.bool_),  # a previous eq. 9 optimum exists (the search's warm start)
    ("steady_target", np.float64, (3,)),  # ... for this target waypoint (m)
    ("steady_v_uw", np.float64), ("steady_theta", np.float64),  # (m/s, rad)
    ("steady_feasible", np.bool_),
    ("has_crab", np.bool_), ("crab", np.float64),  # filtered crab angle (rad)
    ("has_setpoints", np.bool_),  # previous setpoints (the fallback)
    ("u_r_s", np.float64), ("w_r_s", np.float64), ("theta_s", np.float64),
    ("psi_s", np.float64), ("setpoints_feasible", np.bool_),
    ("thrusts", np.float64, (4,)),  # the last thrusts T1 .. T4 (N); a failed plane keeps its own
    # eco only: the planned turn
    ("eco_has_corner", np.bool_),  # a corner is planned ...
    ("eco_corner", np.float64, (3,)),  # ... at this waypoint (m) ...
    ("eco_corner_rate", np.float64),  # ... with this turn rate r_turn (rad/s) ...
    ("eco_corner_sign", np.float64),  # ... this way round (sign of Delta psi) ...
    ("eco_latched", np.bool_),  # ... and its turn has begun (guiding on the next leg)
    ("eco_turning", np.bool_),  # a turn is in progress (the rate limit was active)
    ("eco_turn_sign", np.float64),  # the way round of the turn in progress (+1, -1; 0 none)
    ("eco_rate_limit", np.float64),  # the yaw setpoint's rate limit (rad/s)
    ("eco_yaw_rate", np.float64),  # the yaw setpoint's rate at the last step (rad/s)
    ("eco_ramp_left", np.float64),  # heading change (rad) left to the LOS heading after it
    ("eco_lead", np.float64),  # lead distance L of the coming corner (m)
    ("eco_next_speed", np.float64),  # eq. 9's horizontal relative speed on the next leg (m/s)
    ("eco_closest", np.float64),  # closest 3D distance to the corner since the latch (m)
    ("eco_aborted", np.bool_),  # the early turn missed its corner: guide to it on leg 1
    ("eco_corner_speed", np.float64),  # relative speed U_r of the planned turn (m/s) ...
    ("eco_turn_speed", np.float64),  # ... and the one the present rate limit is for (m/s)
    ("eco_plan_pending", np.bool_),  # the coming corner's plan is to be made from ...
    ("eco_plan_in", np.float64, (PLAN_INPUTS,)),  # ... these inputs (auvpf.turns)
    # ilos and alos only: the states of the laws, zeroed when the segment changes
    ("comp_has_segment", np.bool_),  # the states belong to this segment:
    ("comp_start", np.float64, (3,)), ("comp_end", np.float64, (3,)),  # (m)
    ("ilos_y_int", np.float64), ("ilos_z_int", np.float64),  # ILOS integral states (s)
    ("alos_beta_hat", np.float64), ("alos_alpha_hat", np.float64),  # ALOS estimates (rad)
])



def _union_dtype(*dtypes: np.dtype) -> np.dtype:
    """The fields of ``dtypes`` in order, each name once (a repeated name must have the same
    type: in these records it is the same vehicle constant)."""
    fields: dict[str, np.dtype] = {}
    for dtype in dtypes:
        for name in dtype.names:
            kind = dtype.fields[name][0]
            if fields.setdefault(name, kind) != kind:
                raise TypeError(f"record field {name!r}: {fields[name]} and {kind}")
    return np.dtype(list(fields.items()))


#: The controller's one record at the compiled boundary: the eq. 9 parameters
#: (:data:`auvpf.setpoints.STEADY_STATE_DTYPE`), both planes' model parameters
#: (:data:`auvpf.mpc.HORIZONTAL_DTYPE`, :data:`auvpf.mpc.VERTICAL_DTYPE`), the settings
#: (:data:`CONFIG_DTYPE`) and the memory (:data:`MEMORY_DTYPE`). The kernels read fields by
#: name, so this record stands for each of the five; numba types a structured array on every
#: call through its slow path (~0.4 us each), so one record instead of five saves ~1.5 us of
#: every control step.
KERNEL_DTYPE = _union_dtype(STEADY_STATE_DTYPE, HORIZONTAL_DTYPE, VERTICAL_DTYPE, CONFIG_DTYPE,
                            MEMORY_DTYPE)


def _kernel_record(*records: np.ndarray) -> np.ndarray | None:
    """A :data:`KERNEL_DTYPE` record holding the fields of ``records`` (the memory zero), or
    None if two records disagree on a shared field (then the five are passed apart)."""
    out = np.zeros(1, dtype=KERNEL_DTYPE)
    seen: dict[str, object] = {}
    for rec in records:
        for name in rec.dtype.names:
            value = rec[0][name]
            if name in seen and not (seen[name] == value):
                return None
            seen[name] = value
            out[0][name] = value
    return out


#: Method codes of the compiled step (one per controller class, :attr:`_method`).
METHOD_PROPOSED, METHOD_LOS, METHOD_ECO, METHOD_ILOS, METHOD_ALOS = 0, 1, 2, 3, 4


@njit(cache=True)
def _ground_velocity_body(state, current_ned):
    """Velocity over ground in {b}: ``nu_r[0:3] + R(Theta)^T V_c`` (m/s)."""
    R = Rzyx(state[I_PHI], state[I_THETA], state[I_PSI])
    out = np.empty(3)
    for i in range(3):
        out[i] = state[I_U + i] + R[0, i] * current_ned[0] + R[1, i] * current_ned[1] \
            + R[2, i] * current_ned[2]
    return out


@njit(cache=True)
def _steady_proposed(sp, cfg, mem, state, current_ned, seg_end):
    """Eq. 9 with the warm start kept in the memory record ``mem[0]``."""
    m = mem[0]
    d_xy, d_z, current_speed, psi_cd = current_geometry(state, seg_end, current_ned)
    gv, gt = math.nan, math.nan
    if m.has_steady and m.steady_feasible and same_point(m.steady_target, seg_end):
        gv, gt = m.steady_v_uw, m.steady_theta
    res = _optimal_setpoints(sp, d_xy, d_z, current_speed, psi_cd, cfg[0].pitch_limit, gv, gt)
    m.has_steady = True
    m.steady_target[:] = seg_end
    m.steady_v_uw, m.steady_theta = res.v_uw, res.theta
    m.steady_feasible = res.feasible
    return res


@njit(cache=True)
def _steady_los(sp, cfg, state, current_ned, seg_start, seg_end):
    """``w_r,s = 0``, ``theta_s`` by eq. 12 (guarded), ``u_r,s`` by eq. 13."""
    gamma_v = vertical_path_angle(seg_start, seg_end)
    z_e = vertical_cross_track_error(state, seg_start, gamma_v)
    ground = _ground_velocity_body(state, current_ned)
    limit = cfg[0].attack_angle_limit
    alpha = 0.0 if ground[0] <= 0.01 else min(max(attack_angle(ground), -limit), limit)
    theta_s = los_pitch_setpoint(gamma_v, z_e, cfg[0].lookahead, alpha)
    theta_s = min(max(theta_s, -cfg[0].los_pitch_limit), cfg[0].los_pitch_limit)
    d_xy, _d_z, current_speed, psi_cd = current_geometry(state, seg_end, current_ned)
    return _optimal_surge_setpoint(sp, 0.0, theta_s, d_xy, current_speed, psi_cd)


@njit(cache=True)
def _yaw_setpoint(cfg, mem, state, current_ned, seg_start, seg_end, relative_speed):
    """Eq. 4 with the configured sideslip term; the crab filter's state is in ``mem[0]``."""
    m = mem[0]
    gamma_h = horizontal_path_angle(seg_start, seg_end)
    y_e = horizontal_cross_track_error(state, seg_start, gamma_h)
    if cfg[0].measured_sideslip:
        beta = sideslip_angle(_ground_velocity_body(state, current_ned), state[I_THETA])
    else:
        # the crab for the path (eq. 4 as the paper flies it) or for the LOS course
        course = los_course(gamma_h, y_e, cfg[0].lookahead) if cfg[0].course_sideslip \
            else gamma_h
        beta = crab_angle(current_ned, course, relative_speed)
        tau = cfg[0].crab_time_constant
        if m.has_crab and tau > 0.0:
            gain = min(1.0, cfg[0].dt / tau)
            beta = m.crab + gain * (beta - m.crab)
        m.has_crab = True
        m.crab = beta
    return los_yaw_setpoint(gamma_h, y_e, cfg[0].lookahead, beta)


@njit(cache=True)
def _compensation_segment(mem, seg_start, seg_end):
    """Zero the ILOS/ALOS states in ``mem[0]`` when the segment is not theirs (a switch).

    The states estimate the crab and attack angles relative to one straight leg (for a
    crab, ``asin(V_c^perp / U)`` with the current's component across this leg), which the
    next leg does not share: each leg starts from zero, as the sources' analyses of one
    straight line do (Fossen's MSS toolbox keeps them across a switch instead).
    """
    m = mem[0]
    if not (m.comp_has_segment and same_point(m.comp_start, seg_start)
            and same_point(m.comp_end, seg_end)):
        m.comp_has_segment = True
        m.comp_start[:] = seg_start
        m.comp_end[:] = seg_end
        m.ilos_y_int, m.ilos_z_int = 0.0, 0.0
        m.alos_beta_hat, m.alos_alpha_hat = 0.0, 0.0


#: ``advance`` of :func:`_compensated_stage1` in the step: a NumPy bool, as the Python-side
#: calls pass (a literal ``True`` is another argument type to numba, compiled separately).
_ADVANCE = np.bool_(True)


@njit(cache=True)
def _compensated_stage1(method, sp, cfg, mem, state, current_ned, seg_start, seg_end,
                        advance):
    """Stage 1 of ``ilos`` and ``alos``: ``(steady setpoints, psi_s)``.

    * ILOS (Borhaug et al. 2008, per plane): ``theta_s = gamma_p^v + atan((z_e + sigma_v
      z_int) / Delta_v)``, ``psi_s = gamma_p^h - atan((y_e + sigma_h y_int) / Delta_h)``;
    * ALOS (Fossen and Aguiar 2024): eq. 12 with ``alpha = alpha_hat`` and eq. 4 with
      ``beta = beta_hat``;
    * both: ``theta_s`` clipped to ``los_pitch_limit``, ``w_r,s = 0`` and ``u_r,s`` by eq. 13
      at ``theta_s``, as the benchmark (:func:`_steady_los`); ``y_e``, ``z_e``, ``gamma_p^h``
      and ``gamma_p^v`` as in eqs. 4 and 12. Neither setpoint reads ``current_ned``; eq. 13
      does, as the benchmark's.

    With ``advance`` the states in ``mem[0]`` then move one control period by forward Euler
    (:func:`auvpf.guidance.ilos_integral_rate`, :func:`auvpf.guidance.alos_estimate_rate`),
    from zero on each new segment (:func:`_compensation_segment`).
    """
    _compensation_segment(mem, seg_start, seg_end)
    m = mem[0]
    c = cfg[0]
    delta = c.lookahead
    gamma_v = vertical_path_angle(seg_start, seg_end)
    z_e = vertical_cross_track_error(state, seg_start, gamma_v)
    gamma_h = horizontal_path_angle(seg_start, seg_end)
    y_e = horizontal_cross_track_error(state, seg_start, gamma_h)
    if method == METHOD_ILOS:
        theta_s = ilos_pitch_setpoint(gamma_v, z_e, delta, c.ilos_sigma_v, m.ilos_z_int)
        psi_s = ilos_yaw_setpoint(gamma_h, y_e, delta, c.ilos_sigma_h, m.ilos_y_int)
    else:
        theta_s = los_pitch_setpoint(gamma_v, z_e, delta, m.alos_alpha_hat)
        psi_s = los_yaw_setpoint(gamma_h, y_e, delta, m.alos_beta_hat)
    theta_s = min(max(theta_s, -c.los_pitch_limit), c.los_pitch_limit)
    d_xy, _d_z, current_speed, psi_cd = current_geometry(state, seg_end, current_ned)
    st = _optimal_surge_setpoint(sp, 0.0, theta_s, d_xy, current_speed, psi_cd)
    if advance:
        if method == METHOD_ILOS:
            dz = ilos_integral_rate(z_e, delta, c.ilos_sigma_v, m.ilos_z_int)
            dy = ilos_integral_rate(y_e, delta, c.ilos_sigma_h, m.ilos_y_int)
            m.ilos_z_int += c.dt * dz
            m.ilos_y_int += c.dt * dy
        else:
            da = alos_estimate_rate(z_e, delta, c.alos_gamma_v, m.alos_alpha_hat,
                                    c.alos_bound, c.alos_margin)
            db = alos_estimate_rate(y_e, delta, c.alos_gamma_h, m.alos_beta_hat,
                                    c.alos_bound, c.alos_margin)
            m.alos_alpha_hat += c.dt * da
            m.alos_beta_hat += c.dt * db
    return st, psi_s


@njit(cache=True)
def _stage1(method, sp, cfg, mem, state, current_ned, seg_start, seg_end, seg_next):
    """Stage 1 of any method with its fallback (compiled).

    Eq. 9 (proposed) or eqs. 12-13 (LOS) and eq. 4; eco: eq. 9 and
    :func:`auvpf.turns.eco_yaw_setpoint` (``seg_next`` is the waypoint after the target, NaN
    if none; only eco reads it); ilos and alos: :func:`_compensated_stage1` (its states advance one
    period; not on a fallback step). A non-finite measurement or current
    estimate, or non-finite setpoints, fall back to the previous setpoints (or level, still,
    heading held, flagged infeasible). Returns them as a :class:`StageOne` and keeps them in
    the memory record ``mem[0]``.
    """
    m = mem[0]
    u_s, w_s, th_s, psi_s, feasible = math.nan, math.nan, math.nan, math.nan, False
    if all_finite(state) and all_finite(current_ned):
        if method == METHOD_ECO:
            st = _steady_proposed(sp, cfg, mem, state, current_ned, seg_end)
            u_s, w_s, th_s, feasible = st.u_r, st.w_r, st.theta, st.feasible
            psi_s = eco_yaw_setpoint(sp, cfg, mem, state, current_ned, seg_start, seg_end,
                                      seg_next, st)
        elif method == METHOD_ILOS or method == METHOD_ALOS:
            st, psi_s = _compensated_stage1(method, sp, cfg, mem, state, current_ned,
                                            seg_start, seg_end, _ADVANCE)
            u_s, w_s, th_s, feasible = st.u_r, st.w_r, st.theta, st.feasible
        else:
            if method == METHOD_PROPOSED:
                st = _steady_proposed(sp, cfg, mem, state, current_ned, seg_end)
            else:
                st = _steady_los(sp, cfg, state, current_ned, seg_start, seg_end)
            u_s, w_s, th_s, feasible = st.u_r, st.w_r, st.theta, st.feasible
            psi_s = _yaw_setpoint(cfg, mem, state, current_ned, seg_start, seg_end, st.v_uw)
    fallbacks = 0
    if not math.isfinite(u_s + w_s + th_s + psi_s):
        fallbacks = 1
        m.has_steady = False
        m.has_crab = False
        m.eco_yaw_rate = 0.0  # eco's turn plan stays: the setpoint is held, not re-planned
        if m.has_setpoints:
            u_s, w_s, th_s, psi_s = m.u_r_s, m.w_r_s, m.theta_s, m.psi_s
            feasible = m.setpoints_feasible
        else:
            u_s, w_s, th_s, psi_s, feasible = 0.0, 0.0, 0.0, state[I_PSI], False
    m.has_setpoints = True
    m.u_r_s, m.w_r_s, m.theta_s, m.psi_s = u_s, w_s, th_s, psi_s
    m.setpoints_feasible = feasible
    return StageOne(u_s, w_s, th_s, psi_s, feasible, fallbacks)


@njit(cache=True)
def _control_step(method, sp, hp, vp, cfg, mem, warm_h, warm_v, state, current_ned,
                  seg_start, seg_end, seg_next):
    """One control step of any method, compiled end to end.

    :func:`_stage1`, then stage 2 (eqs. 10-11); a failed QP keeps that plane's previous
    thrusts. Eco's eq. 10 adds ``rho_d sum (T1 - T2)^2``
    (:func:`auvpf.mpc.horizontal_plan` with ``rho_d``) and, with ``turn_feedforward``, tracks the
    ramp's mean over the horizon (:func:`auvpf.turns.mean_ramp_reference`). Returns
    ``(thrusts, s)``: the four thrusts (N) and the :class:`StageOne` ``s``, its
    ``fallbacks`` including the planes whose QP failed; ``mem``, ``warm_h`` and ``warm_v`` are
    updated in place.
    """
    s1 = _stage1(method, sp, cfg, mem, state, current_ned, seg_start, seg_end, seg_next)
    u_s, w_s, th_s, psi_s = s1.u_r, s1.w_r, s1.theta, s1.psi
    fallbacks = s1.fallbacks
    m = mem[0]
    c = cfg[0]
    horizon = c.horizon
    thrusts = m.thrusts.copy()
    # one scratch for both planes, in turn (each plan's first thrusts are read at once)
    ws = np.empty(plane_workspace_size(horizon) + 2 * horizon + 7)
    iws = np.empty(2 + 4 * horizon, dtype=np.int64)
    U = ws[0:2 * horizon]
    xh = ws[2 * horizon:2 * horizon + 4]
    xv = ws[2 * horizon + 4:2 * horizon + 7]
    ws_plane = ws[2 * horizon + 7:]
    psi = state[I_PSI]
    psi_ref = psi + ssa(psi_s - psi)
    xh[0], xh[1], xh[2], xh[3] = state[I_U], state[I_V], state[I_R], psi
    eco = method == METHOD_ECO
    if eco and c.turn_feedforward:
        psi_ref = mean_ramp_reference(psi_ref, m.eco_yaw_rate, horizon, c.dt)
    horizontal = PlaneProblem(u_s, psi_ref, horizon, c.dt, c.surge_weight, c.input_weight,
                              c.yaw_input_weight if eco else 0.0, c.T_max)
    status, _it = horizontal_plan_into(hp, xh, state[I_THETA], horizontal, warm_h, U, ws_plane,
                                       iws)
    if status >= 1:
        thrusts[0], thrusts[1] = U[0], U[1]
    else:
        fallbacks += 1
        warm_h[:] = 0.0
    xv[0], xv[1], xv[2] = state[I_W], state[I_Q], state[I_THETA]
    vertical = PlaneProblem(w_s, th_s, horizon, c.dt, c.heave_weight, c.input_weight, 0.0,
                            c.T_max)
    status, _it = vertical_plan_into(vp, xv, state[I_U], vertical, warm_v, U, ws_plane, iws)
    if status >= 1:
        thrusts[2], thrusts[3] = U[0], U[1]
    else:
        fallbacks += 1
        warm_v[:] = 0.0
    t_max = cfg[0].T_max
    for i in range(4):  # fossen.sat, in place
        thrusts[i] = min(max(thrusts[i], -t_max), t_max)
    m.thrusts[:] = thrusts
    return thrusts, StageOne(u_s, w_s, th_s, psi_s, s1.feasible, fallbacks)


@njit(cache=True)
def _control_step_kernel(method, k, warm_h, warm_v, state, current_ned, points):
    """:func:`_control_step` with the one :data:`KERNEL_DTYPE` record ``k`` as the steady-state,
    plane, settings and memory records and the segment's ``(3, 3)`` points (rows start, end,
    next end): the same kernel, fewer arguments to type and wrap per call. Returns
    ``(thrusts, u_r, w_r, theta, psi, feasible, fallbacks)``: the :class:`StageOne` flat,
    which Python unpacks without boxing a NamedTuple."""
    thrusts, s = _control_step(method, k, k, k, k, k, warm_h, warm_v, state, current_ned,
                               points[0], points[1], points[2])
    return thrusts, s.u_r, s.w_r, s.theta, s.psi, s.feasible, s.fallbacks


@njit(cache=True)
def _layout_step(method, sp, cfg, mem, lay, hp, vp, work, state, current_ned, seg_start,
                 seg_end, seg_next):
    """One control step of a layout other than eq. 2's, compiled end to end:
    :func:`_stage1`, then :func:`auvpf.mpc.layout_track_into` with eco's yaw price and ramp
    feedforward: the mean over the horizon of the yaw setpoint's ramp that stops at the LOS
    heading (:func:`auvpf.turns.ending_ramp_reference`; eq. 2's layout keeps the unbounded ramp
    of :func:`auvpf.turns.mean_ramp_reference`, Table I unchanged). ``work``
    (:func:`auvpf.mpc.layout_work_size`) holds the previous thrusts (n,) on entry and the new
    ones on exit, then both planes' warm starts and the scratch; returns ``(copy of the
    thrusts, s)``, the :class:`StageOne` ``s`` with a plane whose QP failed counted as a
    fallback."""
    s1 = _stage1(method, sp, cfg, mem, state, current_ned, seg_start, seg_end, seg_next)
    u_s, w_s, th_s, psi_s = s1.u_r, s1.w_r, s1.theta, s1.psi
    c = cfg[0]
    psi = state[I_PSI]
    psi_ref = psi + ssa(psi_s - psi)
    yaw_weight = 0.0
    if method == METHOD_ECO:
        yaw_weight = c.yaw_input_weight
        if c.turn_feedforward:
            psi_ref = ending_ramp_reference(psi_ref, mem[0].eco_yaw_rate, mem[0].eco_ramp_left,
                                            c.horizon, c.dt)
    failed = layout_track_into(lay, hp, vp, state, u_s, w_s, th_s, psi_ref, c.horizon, c.dt,
                               c.surge_weight, c.heave_weight, c.input_weight, yaw_weight, work)
    return work[0:lay[0].n].copy(), StageOne(u_s, w_s, th_s, psi_s, s1.feasible,
                                             s1.fallbacks + failed)


@njit(cache=True)
def _layout_step_kernel(method, k, lay, work, state, current_ned, points):
    """:func:`_layout_step` with the one :data:`KERNEL_DTYPE` record ``k`` as the steady-state,
    settings, memory and both planes' records (as :func:`_control_step_kernel`; its result
    flat, as there)."""
    out, s = _layout_step(method, k, k, k, lay, k, k, work, state, current_ned, points[0],
                          points[1], points[2])
    return out, s.u_r, s.w_r, s.theta, s.psi, s.feasible, s.fallbacks


class PathFollowingController:
    """Two-stage controller (Fig. 1): stage-1 setpoints, stage-2 tracking MPCs.

    Subclasses choose the stage-1 law; the yaw setpoint and the MPCs are shared. The object
    keeps only a small memory (a :data:`MEMORY_DTYPE` record: previous thrusts and setpoints,
    the previous eq. 9 optimum, the crab filter; and the QP warm starts) and counters;
    :meth:`reset` clears them. :meth:`step` runs as one compiled call (:func:`_control_step`);
    :meth:`setpoints`, :meth:`steady_setpoints` and :meth:`yaw_setpoint` expose its stage 1
    from the same compiled functions.
    """

    #: Method name (the key of :data:`CONTROLLERS`, ``--method``).
    name: ClassVar[str] = "controller"
    #: Legend label in figures and tables.
    label: ClassVar[str] = "controller"
    _method: ClassVar[int] = -1

    def __init__(self, vehicle: Vehicle, settings: ControllerSettings | None = None):
        if not isinstance(vehicle, Vehicle):
            raise InputError(type(self).__name__, "vehicle",
                             f"expected a Vehicle, got {type(vehicle).__name__}")
        self.vehicle = vehicle
        self.settings = (settings or ControllerSettings()).for_vehicle(vehicle)
        st, m = self.settings, self.settings.mpc
        if st.sideslip not in SIDESLIP_TERMS:
            raise InputError("ControllerSettings", "sideslip",
                             f"expected one of {', '.join(map(repr, SIDESLIP_TERMS))}, got "
                             f"{describe(st.sideslip)}")
        tau = st.crab_time_constant_s
        if isinstance(tau, bool) or not isinstance(tau, (int, float)) \
                or not (math.isfinite(tau) and tau >= 0):
            raise InputError("ControllerSettings", "crab_time_constant_s",
                             f"expected a finite number >= 0 (s), got {describe(tau)}")
        for key in ("ilos_sigma_h", "ilos_sigma_v", "alos_gamma_h", "alos_gamma_v",
                    "alos_margin"):
            value = getattr(st, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError("ControllerSettings", key,
                                 f"expected a finite number > 0, got {describe(value)}")
        if not (isinstance(st.alos_bound, (int, float))
                and 0.0 < st.alos_bound < 0.5 * math.pi):
            raise InputError("ControllerSettings", "alos_bound",
                             f"expected an angle in (0, pi/2) rad, got {describe(st.alos_bound)}")
        if m.qp_solver != "native":
            raise InputError("MPCSettings", "qp_solver", "the controllers use the compiled "
                             "'native' solver; DAQP is available in HorizontalMPC/VerticalMPC")
        self.horizontal_mpc = HorizontalMPC(vehicle, m)
        self.vertical_mpc = VerticalMPC(vehicle, m)
        self._steady_params = steady_state_params(vehicle)
        self._config = kernel_config(st, vehicle)
        self._kernel_hp = self.horizontal_mpc.params
        self._kernel_vp = self.vertical_mpc.params
        self._kernel = _kernel_record(self._steady_params, self._kernel_hp, self._kernel_vp,
                                      self._config, np.zeros(1, dtype=MEMORY_DTYPE))
        # What the Python-side entry points (setpoints, steady_setpoints, yaw_setpoint, a
        # replaced MPC's step) pass as the steady-state and settings records: the kernel record
        # where there is one. It holds the same values, and the compiled stage 1 then has the
        # argument types the step compiled it for; the records apart compiled all of stage 1
        # again (some 10 s) on a first call.
        self._sp = self._steady_params if self._kernel is None else self._kernel
        self._cfg = self._config if self._kernel is None else self._kernel
        # a layout other than eq. 2's: stage 2 in thruster space (auvpf.mpc.layout_track)
        self._layout = None if vehicle.is_legacy_layout else layout_params(vehicle)
        self.reset()

    @property
    def dt(self) -> float:
        """Control period (s): the MPCs' discretisation step, and the closed loop's."""
        return self.settings.mpc.dt

    def reset(self) -> None:
        """Forget the previous thrusts, setpoints, warm starts and counters (new run)."""
        if self._kernel is None:
            self._memory = np.zeros(1, dtype=MEMORY_DTYPE)
        else:  # the memory lives in the kernel record
            fields = self._kernel[0]
            for name in MEMORY_DTYPE.names:
                fields[name] = 0
            self._memory = self._kernel
        self.horizontal_mpc.reset()
        self.vertical_mpc.reset()
        if self._layout is not None:
            # one work array (auvpf.mpc.layout_track_into): the thrusts, both warm starts, the
            # scratch of the planes' QPs
            lay, horizon = self._layout[0], self.settings.mpc.horizon
            n, n_h, n_v = int(lay["n"]), int(lay["n_h"]), int(lay["n_v"])
            self._layout_work = np.zeros(layout_work_size(n, n_h, n_v, horizon))
            self._layout_thrusts = self._layout_work[0:n]
            self._layout_warm_h = self._layout_work[n:n + horizon * n_h]
            self._layout_warm_v = self._layout_work[n + horizon * n_h:n + horizon * (n_h + n_v)]
        self.solver_fallbacks = 0
        self.infeasible_setpoints = 0

    # ------------------------------------------------------------------ stage 1
    def steady_setpoints(self, state: np.ndarray, current_ned: np.ndarray,
                         segment: Segment) -> SteadySetpoints:
        """Relative surge, relative heave and pitch setpoints (updates the warm start)."""
        raise NotImplementedError

    def yaw_setpoint(self, state: np.ndarray, current_ned: np.ndarray, segment: Segment,
                     relative_speed: float) -> float:
        """Eq. (4) with the configured sideslip term (rad); updates the crab filter."""
        return _yaw_setpoint(self._cfg, self._memory, np.asarray(state, dtype=float),
                             np.asarray(current_ned, dtype=float),
                             np.asarray(segment.start, dtype=float),
                             np.asarray(segment.end, dtype=float), float(relative_speed))

    def setpoints(self, state: np.ndarray, current_ned: np.ndarray,
                  segment: Segment) -> Setpoints:
        """Stage 1: all four setpoints ``u_r,s, w_r,s, theta_s, psi_s``."""
        sp = self.steady_setpoints(state, current_ned, segment)
        psi_s = self.yaw_setpoint(state, current_ned, segment, sp.v_uw)
        return Setpoints(sp.u_r, sp.w_r, sp.theta, psi_s, sp.feasible)

    def _stage1_setpoints(self, state, current_ned, segment) -> Setpoints:
        """Stage 1 exactly as :meth:`step` runs it (one compiled call, the memory moves): the
        :meth:`setpoints` of the methods whose yaw law keeps state of its own."""
        s = _stage1(self._method, self._sp, self._cfg, self._memory,
                    np.asarray(state, dtype=float), np.asarray(current_ned, dtype=float),
                    np.asarray(segment.start, dtype=float), np.asarray(segment.end, dtype=float),
                    _next_end(segment))
        return Setpoints(s.u_r, s.w_r, s.theta, s.psi, s.feasible)

    # ------------------------------------------------------------------ both stages
    def step(self, state: np.ndarray, current_ned: np.ndarray,
             segment: Segment) -> ControlOutput:
        """One control step: measured state and current estimate in, four thrusts out.

        With the built-in MPCs this is one compiled call; if ``horizontal_mpc`` or
        ``vertical_mpc`` was replaced by another object with the same ``solve`` method (a
        nonlinear MPC, say), stage 1 runs compiled and stage 2 calls those objects, with the
        same fallbacks.

        Raises
        ------
        InputError
            ``state`` is not 12 real numbers, ``current_ned`` not 3, or ``segment`` not a
            :class:`Segment`. NaN values are allowed (a missing measurement: the controller
            falls back and counts it in :attr:`solver_fallbacks`).
        """
        # _real_vector's own fast path, inline: the closed loop passes float64 vectors
        if type(state) is not np.ndarray or state.dtype is not _FLOAT64 \
                or state.shape != _SHAPE_STATE:
            state = _real_vector(state, 12, "step", "state", "a state of 12 numbers [x, y, z, "
                                 "phi, theta, psi, u_r, v_r, w_r, p, q, r]")
        if type(current_ned) is not np.ndarray or current_ned.dtype is not _FLOAT64 \
                or current_ned.shape != _SHAPE_CURRENT:
            current_ned = _real_vector(current_ned, 3, "step", "current_ned", "a current "
                                       "estimate [V_c^x, V_c^y, V_c^z] (m/s) of 3 numbers")
        if not isinstance(segment, Segment):
            raise InputError("step", "segment", f"expected a Segment(start, end), got "
                                                f"{describe(segment)}")
        hmpc, vmpc = self.horizontal_mpc, self.vertical_mpc
        k = self._kernel
        if self._layout is not None:
            if k is None or hmpc.params is not self._kernel_hp \
                    or vmpc.params is not self._kernel_vp:
                return self._step_layout(state, current_ned, segment)
            thrusts, u_s, w_s, th_s, psi_s, feasible, fallbacks = _layout_step_kernel(
                self._method, k, self._layout, self._layout_work, state, current_ned,
                segment._points)
        elif type(hmpc) is not HorizontalMPC or type(vmpc) is not VerticalMPC:
            return self._step_composed(state, current_ned, segment.start, segment.end,
                                       _next_end(segment))
        elif k is not None and hmpc.params is self._kernel_hp \
                and vmpc.params is self._kernel_vp:
            thrusts, u_s, w_s, th_s, psi_s, feasible, fallbacks = _control_step_kernel(
                self._method, k, hmpc.warm_start, vmpc.warm_start, state, current_ned,
                segment._points)
        else:  # no kernel record, or MPC parameters replaced since: the five records apart
            after = _next_end(segment)
            thrusts, s = _control_step(
                self._method, self._sp, hmpc.params, vmpc.params, self._cfg, self._memory,
                hmpc.warm_start, vmpc.warm_start, state, current_ned, segment.start,
                segment.end, after)
            u_s, w_s, th_s, psi_s, feasible, fallbacks = s
        if fallbacks:
            self.solver_fallbacks += fallbacks
        if not feasible:
            self.infeasible_setpoints += 1
        # ControlOutput(thrusts, Setpoints(...)) without the frozen dataclasses' __init__
        # (an object.__setattr__ per field, about half of this method's own cost): the same
        # objects, equal and immutable as before
        setpoints = _new_object(Setpoints)
        fields = setpoints.__dict__
        fields["u_r"], fields["w_r"], fields["theta"], fields["psi"] = u_s, w_s, th_s, psi_s
        fields["feasible"] = feasible
        out = _new_object(ControlOutput)
        fields = out.__dict__
        fields["thrusts"], fields["setpoints"] = thrusts, setpoints
        return out

    def _step_layout(self, state, current_ned, segment) -> ControlOutput:
        """:meth:`step` for a layout other than eq. 2's when the MPCs' parameters were replaced
        since construction: :func:`_layout_step` with the records apart (stage 1 as for any
        vehicle, the layout's steady state of :mod:`auvpf.setpoints`; stage 2 by
        :func:`auvpf.mpc.layout_track`, one thrust per thruster)."""
        thrusts, s = _layout_step(
            self._method, self._sp, self._cfg, self._memory, self._layout,
            self.horizontal_mpc.params, self.vertical_mpc.params, self._layout_work, state,
            current_ned, segment.start, segment.end, _next_end(segment))
        return self._output(thrusts, Setpoints(s.u_r, s.w_r, s.theta, s.psi, s.feasible),
                            s.fallbacks)

    def _output(self, thrusts, setpoints: Setpoints, fallbacks: int) -> ControlOutput:
        self.solver_fallbacks += fallbacks
        if not setpoints.feasible:
            self.infeasible_setpoints += 1
        return ControlOutput(thrusts, setpoints)

    def _step_composed(self, state, current_ned, start, end, after) -> ControlOutput:
        """:meth:`step` with user-supplied stage-2 objects (stage 1 and fallbacks shared;
        eco's stage-2 terms are not added to a user's MPC)."""
        s = _stage1(self._method, self._sp, self._cfg, self._memory, state,
                    current_ned, start, end, after)
        thrusts, failed = self._track(state, s.u_r, s.w_r, s.theta, s.psi)
        return self._output(thrusts, Setpoints(s.u_r, s.w_r, s.theta, s.psi, s.feasible),
                            s.fallbacks + failed)

    def _track(self, state, u_s, w_s, th_s, psi_s) -> tuple[np.ndarray, int]:
        """Stage 2 through the ``horizontal_mpc`` / ``vertical_mpc`` objects, in Python: the
        saturated thrusts (N, also kept in the memory) and the number of planes whose solve
        failed (each keeps its previous thrusts)."""
        m = self._memory[0]
        thrusts = np.array(m["thrusts"])
        u_r, v_r, w_r, _p, q, r = state[6:12]
        theta, psi = state[I_THETA], state[I_PSI]
        failed = 0
        try:
            thrusts[0:2] = self.horizontal_mpc.solve(u_r, v_r, r, psi, theta, u_s, psi_s)
        except FloatingPointError:
            failed += 1
        try:
            thrusts[2:4] = self.vertical_mpc.solve(u_r, w_r, q, theta, w_s, th_s)
        except FloatingPointError:
            failed += 1
        thrusts = sat(thrusts, self.vehicle.T_max)
        m["thrusts"] = thrusts
        return thrusts, failed


class EnergyOptimalController(PathFollowingController):
    """The paper's proposed energy-optimal 3D path-following controller (Sec. III)."""

    name = "proposed"
    label = METHOD_LABELS[name]
    _method = METHOD_PROPOSED

    def steady_setpoints(self, state, current_ned, segment):
        """Eq. (9) from the vehicle's position, the target waypoint and the current estimate.

        Within a segment the search starts from the previous step's optimum (continuity);
        the first step of each segment searches the whole domain.
        """
        return _steady_proposed(
            self._sp, self._cfg, self._memory, np.asarray(state, dtype=float),
            np.asarray(current_ned, dtype=float), np.asarray(segment.end, dtype=float))


class LOSController(PathFollowingController):
    """The paper's benchmark: conventional 3D LOS-based control (Sec. IV-A, eqs. 12-13)."""

    name = "los"
    label = METHOD_LABELS[name]
    _method = METHOD_LOS

    def steady_setpoints(self, state, current_ned, segment):
        """``w_r,s = 0``, ``theta_s`` by eq. (12), ``u_r,s`` by eq. (13)."""
        return _steady_los(
            self._sp, self._cfg, np.asarray(state, dtype=float),
            np.asarray(current_ned, dtype=float), np.asarray(segment.start, dtype=float),
            np.asarray(segment.end, dtype=float))


class EcoController(EnergyOptimalController):
    """The proposed method with energy-aware course transitions (``eco``, not in the paper).

    Stage 1: eq. 9 as the proposed method; the yaw setpoint by :func:`auvpf.turns.eco_yaw_setpoint`
    (turn anticipation onto the next leg, the yaw setpoint rate-limited at the energy-optimal
    turn rate of :mod:`auvpf.turns`, the crab of each leg unfiltered and scheduled with the
    turn). Stage 2: eq. 10 with ``rho_d sum (T1 - T2)^2`` and the ramp feedforward; eq. 11 as
    the proposed method. Knobs: ``ControllerSettings.eco`` (:class:`auvpf.turns.TurnSettings`).
    It plans a turn only when the segment says where the path goes next
    (``Segment(start, end, next_end)``, as :func:`auvpf.simulation.simulate` passes it);
    without ``next_end`` it still rate-limits the yaw setpoint.
    """

    name = "eco"
    label = METHOD_LABELS[name]
    _method = METHOD_ECO

    def yaw_setpoint(self, state, current_ned, segment, relative_speed):
        """The eco yaw setpoint (rad) of :meth:`setpoints` (``relative_speed`` is not used:
        eco's yaw setpoint takes eq. 9's own)."""
        return self.setpoints(state, current_ned, segment).psi

    def setpoints(self, state, current_ned, segment):
        """Stage 1: eq. 9 and the eco yaw setpoint (the memory's previous setpoint moves)."""
        return self._stage1_setpoints(state, current_ned, segment)


class _CompensatedLOSController(PathFollowingController):
    """The benchmark with the ILOS or ALOS steering (:func:`_compensated_stage1`).

    The laws' states (integral states or crab-angle estimates) live in the memory record and
    advance once per :meth:`step` or :meth:`setpoints` call; :meth:`steady_setpoints` reads
    them without moving them; :meth:`reset` and a change of segment zero them.
    """

    def _at_present_states(self, state, current_ned, segment):
        """``(steady setpoints, psi_s)`` of the laws at their present states (not advanced)."""
        return _compensated_stage1(
            self._method, self._sp, self._cfg, self._memory,
            np.asarray(state, dtype=float), np.asarray(current_ned, dtype=float),
            np.asarray(segment.start, dtype=float), np.asarray(segment.end, dtype=float),
            False)

    def steady_setpoints(self, state, current_ned, segment):
        """``w_r,s = 0``, the ILOS/ALOS pitch, ``u_r,s`` by eq. (13) (the states stay)."""
        return self._at_present_states(state, current_ned, segment)[0]

    def yaw_setpoint(self, state, current_ned, segment, relative_speed):
        """The ILOS/ALOS yaw setpoint (rad) at the present states (``relative_speed`` and
        ``current_ned`` are not used by the law)."""
        return self._at_present_states(state, current_ned, segment)[1]

    def setpoints(self, state, current_ned, segment):
        """Stage 1 as :meth:`step` runs it: the setpoints, then the states advance one period."""
        return self._stage1_setpoints(state, current_ned, segment)

    @property
    def guidance_states(self) -> dict[str, float]:
        """The laws' states now: ``y_int``, ``z_int`` (s; ILOS) or ``beta_hat``,
        ``alpha_hat`` (rad; ALOS)."""
        m = self._memory[0]
        if self._method == METHOD_ILOS:
            return {"y_int": float(m["ilos_y_int"]), "z_int": float(m["ilos_z_int"])}
        return {"beta_hat": float(m["alos_beta_hat"]), "alpha_hat": float(m["alos_alpha_hat"])}


class ILOSController(_CompensatedLOSController):
    """Integral LOS (Borhaug, Pavlov and Pettersen 2008) in both planes, the benchmark's speed.

    ``psi_s = gamma_p^h - atan((y_e + sigma_h y_int) / Delta_h)`` and ``theta_s = gamma_p^v +
    atan((z_e + sigma_v z_int) / Delta_v)``, the integral states by
    :func:`auvpf.guidance.ilos_integral_rate`; ``w_r,s = 0``, ``u_r,s`` by eq. 13. Gains:
    ``ControllerSettings.ilos_sigma_h``, ``ilos_sigma_v``.
    """

    name = "ilos"
    label = METHOD_LABELS[name]
    _method = METHOD_ILOS


class ALOSController(_CompensatedLOSController):
    """Adaptive LOS (Fossen 2023; in 3D Fossen and Aguiar 2024), the benchmark's speed.

    ``psi_s = gamma_p^h - beta_hat - atan(y_e / Delta_h)`` and ``theta_s = gamma_p^v +
    alpha_hat + atan(z_e / Delta_v)`` (eqs. 4 and 12 with the estimates for ``beta`` and
    ``alpha``), the estimates by :func:`auvpf.guidance.alos_estimate_rate` with projection;
    ``w_r,s = 0``, ``u_r,s`` by eq. 13. Gains: ``ControllerSettings.alos_gamma_h``,
    ``alos_gamma_v``, ``alos_bound``, ``alos_margin``.
    """

    name = "alos"
    label = METHOD_LABELS[name]
    _method = METHOD_ALOS


_NO_NEXT_END = np.full(3, np.nan)
_NO_NEXT_END.setflags(write=False)


def _next_end(segment: Segment) -> np.ndarray:
    """``segment.next_end``, or NaNs (what the compiled step reads as "no next leg")."""
    return _NO_NEXT_END if segment.next_end is None else segment.next_end


#: The methods by name: the one registry (``--method``, figures, tables).
CONTROLLERS: dict[str, type[PathFollowingController]] = {
    cls.name: cls for cls in (EnergyOptimalController, LOSController, EcoController,
                              ILOSController, ALOSController)}


def make_controller(method: str, vehicle: Vehicle, settings: ControllerSettings | None = None,
                    mission=None) -> PathFollowingController:
    """A controller by method name (one of :data:`METHODS`): the one place a run builds its
    controller.

    ``settings`` (default :class:`ControllerSettings`) with, given a ``mission``
    (:class:`auvpf.missions.Mission`), its LOS lookahead
    (:meth:`ControllerSettings.for_mission`); the guidance fields left unset take the
    vehicle's (:meth:`ControllerSettings.for_vehicle`)."""
    try:
        cls = CONTROLLERS[method]
    except (KeyError, TypeError):
        raise InputError("method", "", f"unknown method {method!r}; expected one of "
                         f"{', '.join(CONTROLLERS)}") from None
    if mission is not None:
        settings = (settings or ControllerSettings()).for_mission(mission)
    return cls(vehicle, settings)
