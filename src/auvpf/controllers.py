"""The two path-following controllers behind one interface.

* :class:`EnergyOptimalController`: the paper's proposed method (Sec. III): yaw by LOS
  (eq. 4), relative surge, relative heave and pitch by the energy optimisation of eq. 9, then the
  two tracking MPCs (eqs. 10-11).
* :class:`LOSController`: the paper's benchmark (Sec. IV-A): yaw by LOS (eq. 4), zero relative
  heave, pitch by vertical LOS (eq. 12), surge by eq. 13, the same tracking MPCs.

Both are usable outside our simulator::

    ctrl = EnergyOptimalController(vehicle)
    out = ctrl.step(state, current_estimate, Segment(wp_prev, wp_next))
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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numba import njit

from .errors import InputError
from .guidance import (
    attack_angle,
    crab_angle,
    horizontal_cross_track_error,
    horizontal_path_angle,
    los_pitch_setpoint,
    los_yaw_setpoint,
    sideslip_angle,
    vertical_cross_track_error,
    vertical_path_angle,
)
from .mpc import (
    HorizontalMPC,
    MPCSettings,
    VerticalMPC,
    _horizontal_first_move,
    _vertical_first_move,
)
from .setpoints import (
    PITCH_LIMIT,
    SteadySetpoints,
    _optimal_setpoints,
    _optimal_surge_setpoint,
    speed_limit,
)
from .vehicle import Rzyx, Vehicle


@dataclass(frozen=True)
class Segment:
    """The active path segment: from the last-visited waypoint to the target (m, NED)."""

    start: np.ndarray
    end: np.ndarray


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


@dataclass(frozen=True)
class ControllerSettings:
    """Settings of both controllers.

    Attributes
    ----------
    lookahead_m : float
        LOS lookahead ``Delta_h = Delta_v`` (m); the paper uses 2 m.
    mpc : MPCSettings
        Tracking MPC settings (N = 10, dt = 0.1 s, lambda_h = lambda_v = 50).
    sideslip : {"crab", "measured"}
        Sideslip term of eq. 4 (see module docstring).
    pitch_limit : float
        Pitch range of the proposed method's setpoint search (rad), see
        :func:`auvpf.setpoints.optimal_setpoints`.
    crab_time_constant_s : float
        First-order filter on the crab angle (s), ``0`` for none: the heading step at a course
        transition is then the path's change of direction, and the crab for the new leg builds
        up at a yaw rate the vehicle can afford (the steady crab of a slow vehicle in a
        cross-current reaches 60 deg, which unfiltered made 150-deg full-thrust turns). With no
        current the crab is zero and the filter changes nothing.
    los_pitch_limit : float
        The benchmark's pitch setpoint (eq. 12) is clipped to this (rad): on a steep or
        vertical segment ``gamma_p^v`` reaches -90 deg, where the Euler angles of eq. 1a are
        singular. No Table I run comes near it.
    attack_angle_limit : float
        ``|alpha|`` of eq. 12 is clipped to this (rad); and ``alpha = 0`` when the vehicle does
        not move forward over ground (``u_r + u_c <= 0.01`` m/s), where ``atan2`` flips by
        ``pi`` (the benchmark's pitch setpoint swung between +-160 deg there).
    """

    lookahead_m: float = 2.0
    mpc: MPCSettings = field(default_factory=MPCSettings)
    sideslip: Literal["crab", "measured"] = "crab"
    pitch_limit: float = PITCH_LIMIT
    attack_angle_limit: float = math.radians(30.0)
    crab_time_constant_s: float = 10.0
    los_pitch_limit: float = math.radians(60.0)


# ---------------------------------------------------------------------- compiled step
# Layout of the controller's memory (a float array, updated in place by the compiled step).
_M_HAS_STEADY, _M_KEY, _M_V, _M_TH, _M_FEAS = 0, 1, 4, 5, 6  # previous eq. 9 optimum
_M_HAS_CRAB, _M_CRAB = 7, 8  # filtered crab angle
_M_HAS_SP, _M_SP = 9, 10  # previous setpoints u, w, theta, psi, feasible (10..14)
_M_THRUSTS = 15  # previous thrusts (15..18)
_MEMORY_SIZE = 19
# Layout of the settings array.
(_C_LOOKAHEAD, _C_MEASURED, _C_PITCH_LIMIT, _C_ATTACK_LIMIT, _C_CRAB_TAU, _C_LOS_PITCH,
 _C_HORIZON, _C_DT, _C_LAM_H, _C_LAM_V, _C_RHO, _C_TMAX, _C_VHI) = range(13)


@njit(cache=True)
def _current_geometry(position, target, current_ned):
    """``d_xy, d_z, U_c, psi_cd`` of eqs. 8-9 (m, m, m/s, rad)."""
    dx, dy = target[0] - position[0], target[1] - position[1]
    psi_d = math.atan2(dy, dx)
    u_c = math.hypot(current_ned[0], current_ned[1])
    psi_c = math.atan2(current_ned[1], current_ned[0])
    return math.hypot(dx, dy), target[2] - position[2], u_c, psi_c - psi_d


@njit(cache=True)
def _ground_velocity_body(state, current_ned):
    """Velocity over ground in {b}: ``nu_r[0:3] + R(Theta)^T V_c`` (m/s)."""
    R = Rzyx(state[3], state[4], state[5])
    out = np.empty(3)
    for i in range(3):
        out[i] = state[6 + i] + R[0, i] * current_ned[0] + R[1, i] * current_ned[1] \
            + R[2, i] * current_ned[2]
    return out


@njit(cache=True)
def _steady_proposed(sp, cfg, mem, state, current_ned, seg_end):
    """Eq. 9 with the warm start kept in ``mem`` (fields of :class:`SteadySetpoints`)."""
    d_xy, d_z, u_c, psi_cd = _current_geometry(state, seg_end, current_ned)
    gv, gt = math.nan, math.nan
    if mem[_M_HAS_STEADY] > 0.0 and mem[_M_FEAS] > 0.0 and mem[_M_KEY] == seg_end[0] \
            and mem[_M_KEY + 1] == seg_end[1] and mem[_M_KEY + 2] == seg_end[2]:
        gv, gt = mem[_M_V], mem[_M_TH]
    res = _optimal_setpoints(sp, d_xy, d_z, u_c, psi_cd, cfg[_C_PITCH_LIMIT], gv, gt,
                             cfg[_C_VHI])
    mem[_M_HAS_STEADY] = 1.0
    mem[_M_KEY], mem[_M_KEY + 1], mem[_M_KEY + 2] = seg_end[0], seg_end[1], seg_end[2]
    mem[_M_V], mem[_M_TH] = res[3], res[2]
    mem[_M_FEAS] = 1.0 if res[6] else 0.0
    return res


@njit(cache=True)
def _steady_los(sp, cfg, state, current_ned, seg_start, seg_end):
    """``w_r,s = 0``, ``theta_s`` by eq. 12 (guarded), ``u_r,s`` by eq. 13."""
    gamma_v = vertical_path_angle(seg_start, seg_end)
    z_e = vertical_cross_track_error(state, seg_start, gamma_v)
    ground = _ground_velocity_body(state, current_ned)
    limit = cfg[_C_ATTACK_LIMIT]
    alpha = 0.0 if ground[0] <= 0.01 else min(max(attack_angle(ground), -limit), limit)
    theta_s = los_pitch_setpoint(gamma_v, z_e, cfg[_C_LOOKAHEAD], alpha)
    theta_s = min(max(theta_s, -cfg[_C_LOS_PITCH]), cfg[_C_LOS_PITCH])
    d_xy, _d_z, u_c, psi_cd = _current_geometry(state, seg_end, current_ned)
    return _optimal_surge_setpoint(sp, 0.0, theta_s, d_xy, u_c, psi_cd)


@njit(cache=True)
def _yaw_setpoint(cfg, mem, state, current_ned, seg_start, seg_end, relative_speed):
    """Eq. 4 with the configured sideslip term; the crab filter's state is in ``mem``."""
    lookahead = cfg[_C_LOOKAHEAD]
    gamma_h = horizontal_path_angle(seg_start, seg_end)
    y_e = horizontal_cross_track_error(state, seg_start, gamma_h)
    if cfg[_C_MEASURED] > 0.0:
        beta = sideslip_angle(_ground_velocity_body(state, current_ned), state[4])
    else:
        beta = crab_angle(current_ned, gamma_h, relative_speed)
        tau = cfg[_C_CRAB_TAU]
        if mem[_M_HAS_CRAB] > 0.0 and tau > 0.0:
            gain = min(1.0, cfg[_C_DT] / tau)
            beta = mem[_M_CRAB] + gain * (beta - mem[_M_CRAB])
        mem[_M_HAS_CRAB] = 1.0
        mem[_M_CRAB] = beta
    return los_yaw_setpoint(gamma_h, y_e, lookahead, beta)


@njit(cache=True)
def _control_step(method, sp, hp, vp, cfg, mem, warm_h, warm_v, state, current_ned,
                  seg_start, seg_end):
    """One control step of either method (0 proposed, 1 LOS), compiled end to end.

    Stage 1 (eq. 9 or eqs. 12-13, then eq. 4) and stage 2 (eqs. 10-11) with the fallbacks:
    a non-finite measurement or current estimate, or non-finite setpoints -> the previous
    setpoints (or level, still, heading held); a failed QP -> that plane's previous thrusts.
    Returns ``(thrusts, u_s, w_s, theta_s, psi_s, feasible, fallbacks)``; ``mem``, ``warm_h``
    and ``warm_v`` are updated in place.
    """
    fallbacks = 0
    finite_inputs = True
    for i in range(state.shape[0]):
        finite_inputs = finite_inputs and math.isfinite(state[i])
    for i in range(current_ned.shape[0]):
        finite_inputs = finite_inputs and math.isfinite(current_ned[i])
    u_s, w_s, th_s, psi_s, feasible = math.nan, math.nan, math.nan, math.nan, False
    if finite_inputs:
        if method == 0:
            st = _steady_proposed(sp, cfg, mem, state, current_ned, seg_end)
        else:
            st = _steady_los(sp, cfg, state, current_ned, seg_start, seg_end)
        u_s, w_s, th_s, feasible = st[0], st[1], st[2], st[6]
        psi_s = _yaw_setpoint(cfg, mem, state, current_ned, seg_start, seg_end, st[3])
    if not math.isfinite(u_s + w_s + th_s + psi_s):
        fallbacks += 1
        mem[_M_HAS_STEADY] = 0.0
        mem[_M_HAS_CRAB] = 0.0
        if mem[_M_HAS_SP] > 0.0:
            u_s, w_s, th_s, psi_s = mem[_M_SP], mem[_M_SP + 1], mem[_M_SP + 2], mem[_M_SP + 3]
            feasible = mem[_M_SP + 4] > 0.0
        else:
            u_s, w_s, th_s, psi_s, feasible = 0.0, 0.0, 0.0, state[5], False
    mem[_M_HAS_SP] = 1.0
    mem[_M_SP], mem[_M_SP + 1], mem[_M_SP + 2], mem[_M_SP + 3] = u_s, w_s, th_s, psi_s
    mem[_M_SP + 4] = 1.0 if feasible else 0.0
    thrusts = np.empty(4)
    for i in range(4):
        thrusts[i] = mem[_M_THRUSTS + i]
    horizon, dt, rho, t_max = int(cfg[_C_HORIZON]), cfg[_C_DT], cfg[_C_RHO], cfg[_C_TMAX]
    psi = state[5]
    d = psi_s - psi
    psi_ref = psi + ((d + math.pi) % (2.0 * math.pi) - math.pi)
    xh = np.array([state[6], state[7], state[11], psi])
    U, status, _it = _horizontal_first_move(hp, xh, state[4], u_s, psi_ref, horizon, dt,
                                            cfg[_C_LAM_H], rho, t_max, warm_h)
    if status >= 1:
        thrusts[0], thrusts[1] = U[0], U[1]
    else:
        fallbacks += 1
        warm_h[:] = 0.0
    xv = np.array([state[8], state[10], state[4]])
    U, status, _it = _vertical_first_move(vp, xv, state[6], w_s, th_s, horizon, dt,
                                          cfg[_C_LAM_V], rho, t_max, warm_v)
    if status >= 1:
        thrusts[2], thrusts[3] = U[0], U[1]
    else:
        fallbacks += 1
        warm_v[:] = 0.0
    for i in range(4):
        thrusts[i] = min(max(thrusts[i], -t_max), t_max)
        mem[_M_THRUSTS + i] = thrusts[i]
    return thrusts, u_s, w_s, th_s, psi_s, feasible, fallbacks


class PathFollowingController:
    """Two-stage controller (Fig. 1): stage-1 setpoints, stage-2 tracking MPCs.

    Subclasses choose the stage-1 law; the yaw setpoint and the MPCs are shared. The object
    keeps only a small memory (previous thrusts and setpoints, the previous eq. 9 optimum, the
    crab filter, the QP warm starts) and counters; :meth:`reset` clears them. :meth:`step` runs
    as one compiled call (:func:`_control_step`); :meth:`setpoints`, :meth:`steady_setpoints`
    and :meth:`yaw_setpoint` expose its stage 1 from the same compiled functions.
    """

    name = "controller"
    _method = -1

    def __init__(self, vehicle: Vehicle, settings: ControllerSettings | None = None):
        self.vehicle = vehicle
        self.settings = settings or ControllerSettings()
        st, m = self.settings, self.settings.mpc
        if st.sideslip not in ("crab", "measured"):
            raise InputError("ControllerSettings", "sideslip",
                             f"expected 'crab' or 'measured', got {st.sideslip!r}")
        if m.qp_solver != "native":
            raise InputError("MPCSettings", "qp_solver", "the controllers use the compiled "
                             "'native' solver; DAQP is available in HorizontalMPC/VerticalMPC")
        self.horizontal_mpc = HorizontalMPC(vehicle, m)
        self.vertical_mpc = VerticalMPC(vehicle, m)
        self._cfg = np.array([
            st.lookahead_m, 1.0 if st.sideslip == "measured" else 0.0, st.pitch_limit,
            st.attack_angle_limit, st.crab_time_constant_s, st.los_pitch_limit,
            float(m.horizon), m.dt, m.surge_weight, m.heave_weight, m.input_weight,
            vehicle.T_max, speed_limit(vehicle)])
        self.reset()

    def reset(self) -> None:
        """Forget the previous thrusts, setpoints, warm starts and counters (new run)."""
        self._memory = np.zeros(_MEMORY_SIZE)
        self.horizontal_mpc.reset()
        self.vertical_mpc.reset()
        self.solver_fallbacks = 0
        self.infeasible_setpoints = 0

    @property
    def previous_thrusts(self) -> np.ndarray:
        """The last thrusts returned by :meth:`step` (N)."""
        return self._memory[_M_THRUSTS:_M_THRUSTS + 4].copy()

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

    # ------------------------------------------------------------------ both stages
    def step(self, state: np.ndarray, current_ned: np.ndarray,
             segment: Segment) -> ControlOutput:
        """One control step: measured state and current estimate in, four thrusts out.

        With the built-in MPCs this is one compiled call; if ``horizontal_mpc`` or
        ``vertical_mpc`` was replaced by another object with the same ``solve`` method (a
        nonlinear MPC, say), the step composes stage 1 and those objects in Python, with the
        same fallbacks.
        """
        if type(self.horizontal_mpc) is not HorizontalMPC \
                or type(self.vertical_mpc) is not VerticalMPC:
            return self._step_composed(state, current_ned, segment)
        thrusts, u_s, w_s, th_s, psi_s, feasible, fallbacks = _control_step(
            self._method, self.vehicle.steady_params, self.horizontal_mpc._params,
            self.vertical_mpc._params, self._cfg, self._memory, self.horizontal_mpc._warm,
            self.vertical_mpc._warm, np.asarray(state, dtype=float),
            np.asarray(current_ned, dtype=float), np.asarray(segment.start, dtype=float),
            np.asarray(segment.end, dtype=float))
        self.solver_fallbacks += fallbacks
        if not feasible:
            self.infeasible_setpoints += 1
        return ControlOutput(thrusts, Setpoints(u_s, w_s, th_s, psi_s, feasible))

    def _step_composed(self, state, current_ned, segment) -> ControlOutput:
        """:meth:`step` with user-supplied stage-2 objects (same fallbacks as the kernel)."""
        state = np.asarray(state, dtype=float)
        current_ned = np.asarray(current_ned, dtype=float)
        mem = self._memory
        if np.all(np.isfinite(state)) and np.all(np.isfinite(current_ned)):
            sp = self.setpoints(state, current_ned, segment)
        else:
            sp = Setpoints(math.nan, math.nan, math.nan, math.nan, False)
        if not math.isfinite(sp.u_r + sp.w_r + sp.theta + sp.psi):
            self.solver_fallbacks += 1
            mem[_M_HAS_STEADY] = mem[_M_HAS_CRAB] = 0.0
            sp = Setpoints(*mem[_M_SP:_M_SP + 4], feasible=bool(mem[_M_SP + 4] > 0.0)) \
                if mem[_M_HAS_SP] > 0.0 else Setpoints(0.0, 0.0, 0.0, float(state[5]), False)
        mem[_M_HAS_SP] = 1.0
        mem[_M_SP:_M_SP + 5] = sp.u_r, sp.w_r, sp.theta, sp.psi, float(sp.feasible)
        if not sp.feasible:
            self.infeasible_setpoints += 1
        u_r, v_r, w_r, _p, q, r = state[6:12]
        theta, psi = state[4], state[5]
        thrusts = mem[_M_THRUSTS:_M_THRUSTS + 4].copy()
        try:
            thrusts[0:2] = self.horizontal_mpc.solve(u_r, v_r, r, psi, theta, sp.u_r, sp.psi)
        except FloatingPointError:
            self.solver_fallbacks += 1
        try:
            thrusts[2:4] = self.vertical_mpc.solve(u_r, w_r, q, theta, sp.w_r, sp.theta)
        except FloatingPointError:
            self.solver_fallbacks += 1
        thrusts = np.clip(thrusts, -self.vehicle.T_max, self.vehicle.T_max)
        mem[_M_THRUSTS:_M_THRUSTS + 4] = thrusts
        return ControlOutput(thrusts, sp)


class EnergyOptimalController(PathFollowingController):
    """The paper's proposed energy-optimal 3D path-following controller (Sec. III)."""

    name = "proposed"
    _method = 0

    def steady_setpoints(self, state, current_ned, segment):
        """Eq. (9) from the vehicle's position, the target waypoint and the current estimate.

        Within a segment the search starts from the previous step's optimum (continuity);
        the first step of each segment searches the whole domain.
        """
        return SteadySetpoints(*_steady_proposed(
            self.vehicle.steady_params, self._cfg, self._memory, np.asarray(state, dtype=float),
            np.asarray(current_ned, dtype=float), np.asarray(segment.end, dtype=float)))


class LOSController(PathFollowingController):
    """The paper's benchmark: conventional 3D LOS-based control (Sec. IV-A, eqs. 12-13)."""

    name = "los"
    _method = 1

    def steady_setpoints(self, state, current_ned, segment):
        """``w_r,s = 0``, ``theta_s`` by eq. (12), ``u_r,s`` by eq. (13)."""
        return SteadySetpoints(*_steady_los(
            self.vehicle.steady_params, self._cfg, np.asarray(state, dtype=float),
            np.asarray(current_ned, dtype=float), np.asarray(segment.start, dtype=float),
            np.asarray(segment.end, dtype=float)))


CONTROLLERS = {"proposed": EnergyOptimalController, "los": LOSController}


def make_controller(method: str, vehicle: Vehicle,
                    settings: ControllerSettings | None = None) -> PathFollowingController:
    """A controller by method name: ``"proposed"`` or ``"los"``."""
    try:
        cls = CONTROLLERS[method]
    except KeyError:
        raise InputError("method", "", f"unknown method {method!r}; expected one of "
                         f"{', '.join(CONTROLLERS)}") from None
    return cls(vehicle, settings)
