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
from .mpc import HorizontalMPC, MPCSettings, VerticalMPC
from .setpoints import PITCH_LIMIT, SteadySetpoints, optimal_setpoints, optimal_surge_setpoint
from .vehicle import Rzyx, Vehicle, saturate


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


def _current_geometry(position: np.ndarray, target: np.ndarray, current_ned: np.ndarray):
    """``d_xy, d_z, U_c, psi_cd`` of eqs. 8-9 (m, m, m/s, rad)."""
    d = target - position
    d_xy = math.hypot(d[0], d[1])
    psi_d = math.atan2(d[1], d[0])
    u_c = math.hypot(current_ned[0], current_ned[1])
    psi_c = math.atan2(current_ned[1], current_ned[0])
    return d_xy, float(d[2]), u_c, psi_c - psi_d


class PathFollowingController:
    """Two-stage controller (Fig. 1): stage-1 setpoints, stage-2 tracking MPCs.

    Subclasses implement :meth:`steady_setpoints` (surge, heave, pitch); the yaw setpoint and
    the MPCs are shared. The object keeps only the previous thrusts (the fallback if a QP fails)
    and counters; :meth:`reset` clears them.
    """

    name = "controller"

    def __init__(self, vehicle: Vehicle, settings: ControllerSettings | None = None):
        self.vehicle = vehicle
        self.settings = settings or ControllerSettings()
        self.horizontal_mpc = HorizontalMPC(vehicle, self.settings.mpc)
        self.vertical_mpc = VerticalMPC(vehicle, self.settings.mpc)
        self.reset()

    def reset(self) -> None:
        """Forget the previous thrusts, setpoints and counters (call before a new run)."""
        self.previous_thrusts = np.zeros(4)
        self.horizontal_mpc.reset()
        self.vertical_mpc.reset()
        self.previous_steady: tuple[tuple[float, ...], SteadySetpoints] | None = None
        self.crab_filtered: float | None = None
        self.previous_setpoints: Setpoints | None = None
        self.solver_fallbacks = 0
        self.infeasible_setpoints = 0

    # ------------------------------------------------------------------ stage 1
    def steady_setpoints(self, state: np.ndarray, current_ned: np.ndarray,
                         segment: Segment) -> SteadySetpoints:
        """Relative surge, relative heave and pitch setpoints."""
        raise NotImplementedError

    def yaw_setpoint(self, state: np.ndarray, current_ned: np.ndarray, segment: Segment,
                     relative_speed: float) -> float:
        """Eq. (4) with the configured sideslip term (rad)."""
        lookahead = self.settings.lookahead_m
        gamma_h = horizontal_path_angle(segment.start, segment.end)
        y_e = horizontal_cross_track_error(state, segment.start, gamma_h)
        if self.settings.sideslip == "measured":
            beta = sideslip_angle(ground_velocity_body(state, current_ned), state[4])
        else:
            beta = crab_angle(current_ned, gamma_h, relative_speed)
            tau = self.settings.crab_time_constant_s
            if self.crab_filtered is not None and tau > 0.0:
                gain = min(1.0, self.settings.mpc.dt / tau)
                beta = self.crab_filtered + gain * (beta - self.crab_filtered)
            self.crab_filtered = beta
        return los_yaw_setpoint(gamma_h, y_e, lookahead, beta)

    def setpoints(self, state: np.ndarray, current_ned: np.ndarray,
                  segment: Segment) -> Setpoints:
        """Stage 1: all four setpoints ``u_r,s, w_r,s, theta_s, psi_s``."""
        sp = self.steady_setpoints(state, current_ned, segment)
        psi_s = self.yaw_setpoint(state, current_ned, segment, sp.v_uw)
        return Setpoints(sp.u_r, sp.w_r, sp.theta, psi_s, sp.feasible)

    # ------------------------------------------------------------------ stage 2
    def step(self, state: np.ndarray, current_ned: np.ndarray,
             segment: Segment) -> ControlOutput:
        """One control step: measured state and current estimate in, four thrusts out."""
        state = np.asarray(state, dtype=float)
        current_ned = np.asarray(current_ned, dtype=float)
        try:
            sp = self.setpoints(state, current_ned, segment)
            if not math.isfinite(sp.u_r + sp.w_r + sp.theta + sp.psi):
                raise FloatingPointError("non-finite setpoint")
        except (FloatingPointError, ValueError, ZeroDivisionError):
            # setpoint stage failed: keep the last good setpoints (or hold still and level)
            self.solver_fallbacks += 1
            self.previous_steady = None
            sp = self.previous_setpoints if self.previous_setpoints is not None else \
                Setpoints(0.0, 0.0, 0.0, float(state[5]), feasible=False)
        if not sp.feasible:
            self.infeasible_setpoints += 1
        self.previous_setpoints = sp
        u_r, v_r, w_r, _p, q, r = state[6:12]
        theta, psi = state[4], state[5]
        thrusts = self.previous_thrusts.copy()
        try:
            thrusts[0:2] = self.horizontal_mpc.solve(u_r, v_r, r, psi, theta, sp.u_r, sp.psi)
        except FloatingPointError:
            self.solver_fallbacks += 1
        try:
            thrusts[2:4] = self.vertical_mpc.solve(u_r, w_r, q, theta, sp.w_r, sp.theta)
        except FloatingPointError:
            self.solver_fallbacks += 1
        thrusts = saturate(self.vehicle, thrusts)
        self.previous_thrusts = thrusts
        return ControlOutput(thrusts, sp)


def ground_velocity_body(state: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
    """Velocity over ground in {b}: ``nu_r[0:3] + R(Theta)^T V_c`` (m/s)."""
    R = Rzyx(state[3], state[4], state[5])
    return state[6:9] + R.T @ current_ned


class EnergyOptimalController(PathFollowingController):
    """The paper's proposed energy-optimal 3D path-following controller (Sec. III)."""

    name = "proposed"

    def steady_setpoints(self, state, current_ned, segment):
        """Eq. (9) from the vehicle's position, the target waypoint and the current estimate.

        Within a segment the search starts from the previous step's optimum (continuity);
        the first step of each segment searches the whole domain.
        """
        d_xy, d_z, u_c, psi_cd = _current_geometry(state[0:3], segment.end, current_ned)
        key = tuple(segment.end)
        guess = None
        if self.previous_steady is not None and self.previous_steady[0] == key \
                and self.previous_steady[1].feasible:
            guess = (self.previous_steady[1].v_uw, self.previous_steady[1].theta)
        sp = optimal_setpoints(self.vehicle, d_xy, d_z, u_c, psi_cd,
                               pitch_limit=self.settings.pitch_limit, initial_guess=guess)
        self.previous_steady = (key, sp)
        return sp


class LOSController(PathFollowingController):
    """The paper's benchmark: conventional 3D LOS-based control (Sec. IV-A, eqs. 12-13)."""

    name = "los"

    def steady_setpoints(self, state, current_ned, segment):
        """``w_r,s = 0``, ``theta_s`` by eq. (12), ``u_r,s`` by eq. (13)."""
        gamma_v = vertical_path_angle(segment.start, segment.end)
        z_e = vertical_cross_track_error(state, segment.start, gamma_v)
        ground = ground_velocity_body(state, current_ned)
        limit = self.settings.attack_angle_limit
        alpha = 0.0 if ground[0] <= 0.01 else min(max(attack_angle(ground), -limit), limit)
        theta_s = los_pitch_setpoint(gamma_v, z_e, self.settings.lookahead_m, alpha)
        lim = self.settings.los_pitch_limit
        theta_s = min(max(theta_s, -lim), lim)
        d_xy, _d_z, u_c, psi_cd = _current_geometry(state[0:3], segment.end, current_ned)
        return optimal_surge_setpoint(self.vehicle, 0.0, theta_s, d_xy, u_c, psi_cd)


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
