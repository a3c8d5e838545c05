"""Energy-aware course transitions: the turn law of the ``eco`` method.

The paper's eq. 8 counts steady-state power only (Sec. III-B, IV-B: "the yaw control energy is
not captured"), so at each course transition the proposed method's yaw setpoint jumps to the
next leg and the tracking MPC turns at full differential thrust (~50 W for DROP-Sphere,
against 2-4 W cruising). This module plans the turn instead. All angles in rad, rates in
rad/s, positions in m (NED), powers in W. The functions are compiled (numba) so that the
controller's compiled step calls the same code.

Yaw power of a steady turn
--------------------------
In a steady turn at yaw rate ``r`` the yaw moment balances the damping,
``l_2 (T1 - T2) = N_r r`` (eq. 2 and the yaw row of eq. 1, linear damping), so the differential
thrust is ``Delta T = K r`` with ``K = N_r / l_2`` (N s/rad). With ``T1,2 = T_s +- Delta T / 2``
the power of eq. 3 is ``alpha (T1^2 + T2^2) = 2 alpha T_s^2 + alpha Delta T^2 / 2``: the turn
adds ``P_yaw(r) = alpha (K r)^2 / 2`` to the cruise power (:func:`yaw_power`).

Energy-optimal turn rate
------------------------
A heading change ``Delta psi`` at the rate ``r`` lasts ``|Delta psi| / r`` and costs the yaw
power plus the steady power ``P_0 = P_cruise + P_hotel`` spent over that time
(:func:`turn_energy`)::

    E(r) = (alpha K^2 r^2 / 2 + P_0) |Delta psi| / r

``dE/dr = |Delta psi| (alpha K^2 / 2 - P_0 / r^2) = 0`` gives (:func:`optimal_turn_rate`)::

    r* = sqrt(2 P_0 / alpha) / K = (l_2 / N_r) sqrt(2 P_0 / alpha),

where the yaw power equals ``P_0``, and ``E(r*) = 2 P_0 |Delta psi| / r* =
|Delta psi| K sqrt(2 alpha P_0)``. DROP-Sphere (``K = 59.0`` N s/rad, ``alpha = 0.4052``) at
``P_0 = 2`` W: ``r* = 0.0532`` rad/s (3.05 deg/s), against 0.266 rad/s at full differential
thrust.

Turn geometry (anticipation)
----------------------------
Between a leg of course ``chi_1`` and the next of course ``chi_2`` (``Delta chi =
ssa(chi_2 - chi_1)``) the heading must change by ``Delta psi = Delta chi - ssa(beta_2 -
beta_1)``, the course change less the change of the steady crab angle ``beta = chi - psi``
(:func:`auvpf.guidance.crab_angle`): the crab is scheduled with the turn, not after it, and
the heading turns the way the course does (``|Delta psi|`` may exceed pi; the turn is
committed to the sign of ``Delta psi``, :func:`rate_limited_heading`). A turn that takes
``T`` seconds along an arc of radius ``R`` at the ground speed ``U_g`` has
``T = |Delta chi| R / U_g`` and the heading rate ``r = |Delta psi| / T``. At ``r*``:
``R* = U_g max(|Delta psi|, |Delta chi|) / (r* |Delta chi|)`` (the max: a crab change that
shrinks the heading change does not shrink the arc below the still-water one, ``U_g / r*``).
The arc tangent to both legs starts ``L = R tan(|Delta chi| / 2)`` before the waypoint (the
lead distance) and passes it at ``R (sec(|Delta chi| / 2) - 1)``. Two constraints bound ``R``
(:func:`turn_plan`):

* the waypoint must still be reached: ``R (sec(h) - 1) <= d_miss`` (``h = |Delta chi| / 2``),
  ``R <= R_miss = d_miss cos(h) / (1 - cos(h))``;
* the arc must fit on the legs: ``L <= f_leg min(leg_1, leg_2)``,
  ``R <= f_leg min(leg_1, leg_2) / tan(h)``.

With ``R = min(R*, R_miss, R_leg)`` the turn's rate limit is
``r_turn = |Delta psi| U_g / (R |Delta chi|) >= r*`` (capped at ``r_max``) and the lead
``L = R tan(h)``. A sharp turn (``|Delta chi|`` near pi) therefore gets a short lead and a
fast rate; a gentle one the energy-optimal rate. With no course change
(``|Delta chi| < 1e-6``) there is no corner: ``L = 0`` and ``r_turn = r*`` for the crab change
alone.

Drift: the arc is drawn in still water. In a current ``V_c`` the heading turns at ``r`` while
the water carries the vehicle ``|V_c| T = |V_c| |Delta psi| / r`` off the planned turn (the
ground track is a trochoid, not an arc); when the crab flips sign between two legs across a
strong current, ``|Delta psi|`` nears pi and a slow turn becomes a loop metres wide. The turn's
rate is therefore at least ``r_drift = |V_c| |Delta psi| / d_drift`` (applied to ``r*`` before
``R*`` is formed): the current moves the vehicle at most ``d_drift`` during the turn. With no
current ``r_drift = 0``.

Rate limit
----------
The yaw setpoint moves towards the LOS heading (eq. 4 on the guided leg) by at most
``r dt`` per control period (:func:`rate_limited_heading`): the turn is flown at the planned
rate instead of at full thrust.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .fossen import ssa
from .mpc import _horizontal_model, _plane_qp, _shift_plan
from .qp import BOX_QP_MAX_ITER, BOX_QP_TOL, box_qp

#: Course change (rad) below which two legs are taken as one straight line (no corner).
STRAIGHT_COURSE_CHANGE = 1e-6
#: Floor on the ground speed of the turn geometry (m/s): a vehicle held still by the current
#: plans its turn as if it moved at 1 cm/s (zero lead, the energy-optimal rate).
MIN_GROUND_SPEED = 0.01


@dataclass(frozen=True)
class TurnSettings:
    """Tuning knobs of the ``eco`` method's course transitions (read by ``eco`` only).

    Defaults chosen on the zero-current Table I cases (lawnmower and inspection, eco's summed
    energy there; proposed: 3917 J): ``miss_distance_m`` 1.5 (2820 J; 1.0: 2866 J, 0.5:
    3004 J); ``rate_scale`` 0.35-0.5 was better there (2566-2617 J at d_miss 1.5) but in
    validation on the other currents it missed a waypoint (inspection, [-0.0541, 0.1382]),
    and 0.75 left a cross-track error of 0.52 m, so it stays at 1, the turn model's
    optimum; ``yaw_input_weight`` 0.003 saved 0.2 % there at 4x the cross-track error, 0.01
    gave 1.3 m, so it is 0 (the term is there, off); ``feedforward`` on (off: +0.03 %).

    Attributes
    ----------
    rate_scale : float
        The straight-leg and gentle-turn yaw rate limit is ``rate_scale * r*``
        (:func:`optimal_turn_rate`); 1 is the energy optimum of the turn model.
    miss_distance_m : float
        ``d_miss`` (m): the planned arc passes the waypoint at most this far off, so that it
        is reached (the paper's acceptance radius is 2 m).
    drift_distance_m : float
        ``d_drift`` (m): the current may carry the vehicle at most this far during a turn
        (:func:`turn_plan`). It does nothing without a current, so it cannot be tuned on the
        zero-current cases: 1 m (``d_miss``) kept every Table I cross-track error below
        0.4 m but cost 9 % of eco's energy; 3 m is the largest of 1, 2, 3, 5 m that kept
        them below 0.5 m.
    leg_fraction : float
        ``f_leg``: the lead distance is at most this fraction of the shorter of the two legs.
    max_rate_fraction : float
        ``r_max`` as a fraction of the top yaw rate ``2 T_max l_2 / N_r`` (full differential
        thrust).
    yaw_input_weight : float
        ``rho_d`` (N^-2): stage 2 adds ``rho_d sum_k (T1(k) - T2(k))^2`` to eq. 10, a price
        on the yaw differential where tracking does not pay for the thrust.
    feedforward : bool
        Hand the MPC the ramp's mean over its horizon, ``psi_s + r_s (N + 1) dt / 2``,
        instead of the present point of the ramp (eq. 10 takes a constant reference).
    """

    rate_scale: float = 1.0
    miss_distance_m: float = 1.5
    drift_distance_m: float = 3.0
    leg_fraction: float = 0.5
    max_rate_fraction: float = 0.8
    yaw_input_weight: float = 0.0
    feedforward: bool = True


@njit(cache=True)
def yaw_power(turn_rate, thrust_per_rate, alpha):
    """``P_yaw = alpha (K r)^2 / 2`` (W): the power a steady turn at ``r`` (rad/s) adds.

    ``thrust_per_rate`` is ``K = N_r / l_2`` (N s/rad), ``alpha`` the power ratio of eq. 3
    (W/N^2).
    """
    d = thrust_per_rate * turn_rate
    return 0.5 * alpha * d * d


@njit(cache=True)
def turn_energy(turn_rate, heading_change, thrust_per_rate, alpha, steady_power):
    """``E(r) = (alpha (K r)^2 / 2 + P_0) |Delta psi| / r`` (J) of a turn at ``r`` (rad/s).

    ``steady_power`` is ``P_0 = P_cruise + P_hotel`` (W); ``inf`` for ``r <= 0``.
    """
    if turn_rate <= 0.0:
        return math.inf
    return (yaw_power(turn_rate, thrust_per_rate, alpha) + steady_power) \
        * abs(heading_change) / turn_rate


@njit(cache=True)
def optimal_turn_rate(thrust_per_rate, alpha, steady_power):
    """``r* = sqrt(2 P_0 / alpha) / K`` (rad/s), the minimiser of :func:`turn_energy`.

    ``K = N_r / l_2`` (N s/rad), ``alpha`` (W/N^2), ``P_0 = P_cruise + P_hotel`` (W, >= 0).
    """
    return math.sqrt(2.0 * max(steady_power, 0.0) / alpha) / thrust_per_rate


@njit(cache=True)
def turn_plan(course_change, heading_change, ground_speed, rate, miss_distance, leg_limit,
              max_rate, current_speed=0.0, drift_distance=math.inf):
    """Lead distance ``L`` (m) and heading rate ``r_turn`` (rad/s) of a planned turn.

    Parameters
    ----------
    course_change, heading_change : float
        ``Delta chi`` and ``Delta psi`` (rad, signed).
    ground_speed : float
        ``U_g`` (m/s), floored at :data:`MIN_GROUND_SPEED`.
    rate : float
        The energy-optimal rate ``r*`` (rad/s, times the rate scale).
    miss_distance : float
        ``d_miss`` (m).
    leg_limit : float
        Largest lead ``f_leg min(leg_1, leg_2)`` (m).
    max_rate : float
        ``r_max`` (rad/s).
    current_speed, drift_distance : float
        ``|V_c|`` (m/s) and ``d_drift`` (m): the rate is at least ``|V_c| |Delta psi| /
        d_drift`` (module docstring, "Drift").

    Returns
    -------
    lead, turn_rate : float
        ``L = R tan(h)`` and ``r_turn = min(r_max, max(r*, r_drift, |Delta psi| U_g /
        (R |Delta chi|)))`` with ``R = min(R*, R_miss, R_leg)`` (module docstring).
    """
    dchi = abs(course_change)
    dpsi = abs(heading_change)
    if drift_distance > 0.0:
        rate = max(rate, current_speed * dpsi / drift_distance)
    rate = min(rate, max_rate)
    if dchi < STRAIGHT_COURSE_CHANGE or rate <= 0.0:
        return 0.0, rate
    u_g = max(ground_speed, MIN_GROUND_SPEED)
    h = 0.5 * min(dchi, math.pi)
    radius = u_g * max(dpsi, dchi) / (rate * dchi)  # R* (at least the arc of the course alone)
    cos_h = math.cos(h)
    if cos_h < 1.0:
        radius = min(radius, miss_distance * cos_h / (1.0 - cos_h))  # R_miss
    tan_h = math.tan(h)
    if tan_h > 0.0:
        radius = min(radius, leg_limit / tan_h)  # R_leg
    if radius <= 1e-9:
        return min(leg_limit, miss_distance), max_rate
    lead = radius * tan_h
    turn_rate = max(rate, dpsi * u_g / (radius * dchi))
    return lead, min(turn_rate, max_rate)


@njit(cache=True)
def rate_limited_heading(previous, target, turn_rate, dt, direction=0.0):
    """``psi_s = psi_prev + clip(delta, -r dt, r dt)`` (rad), ``delta = ssa(psi_target -
    psi_prev)``.

    ``direction`` (+1 counter-clockwise seen from above... i.e. increasing ``psi``, -1
    decreasing, 0 free) commits a turn to one way round: a ``delta`` of more than pi/2 the
    other way is taken the long way (``delta -+ 2 pi``), so that a heading change near pi is
    not flown back and forth as the target crosses the antipode. Returns
    ``(psi_s, saturated)``: ``saturated`` when the limit was active.
    """
    step = ssa(target - previous)
    if direction * step < 0.0 and abs(step) > 0.5 * math.pi:
        step += math.copysign(2.0 * math.pi, direction)
    limit = turn_rate * dt
    if step > limit:
        return previous + limit, True
    if step < -limit:
        return previous - limit, True
    return previous + step, False


@njit(cache=True)
def mean_ramp_reference(psi_s, yaw_rate, horizon, dt):
    """``psi_s + r_s (N + 1) dt / 2`` (rad): the best constant fit to the ramp
    ``psi_s + r_s k dt`` over the predicted steps ``k = 1..N`` of eq. 10."""
    return psi_s + yaw_rate * 0.5 * (horizon + 1) * dt


@njit(cache=True)
def eco_horizontal_plan(hp, x0, theta, speed_ref, angle_ref, horizon, dt, speed_weight,
                        input_weight, yaw_input_weight, t_max, warm):
    """Eq. 10 plus ``rho_d sum_{j=0}^{N-1} (T1(j) - T2(j))^2`` (compiled).

    The condensed QP of :func:`auvpf.mpc.horizontal_plan` with ``2 rho_d [[1, -1], [-1, 1]]``
    added to each input block of the Hessian; solved and warm-started the same way. Returns
    ``(U, status, iterations)``.
    """
    f0, A, B = _horizontal_model(hp, x0, theta)
    H, f = _plane_qp(f0, A, B, x0, 0, 3, speed_ref, angle_ref, horizon, dt, speed_weight,
                     input_weight)
    w = 2.0 * yaw_input_weight
    for j in range(horizon):
        a = 2 * j
        H[a, a] += w
        H[a + 1, a + 1] += w
        H[a, a + 1] -= w
        H[a + 1, a] -= w
    bound = np.full(2 * horizon, t_max)
    U, status, iterations = box_qp(H, f, -bound, bound, BOX_QP_MAX_ITER, BOX_QP_TOL, warm)
    return U, _shift_plan(U, status, warm), iterations
