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

Turn over ground in the current (the plan)
------------------------------------------
The heading turns at a constant rate ``r`` from the steady heading of leg 1 to that of leg 2
while the current carries the vehicle: over ground the turn is a trochoid, not an arc.
:func:`trochoid_plan` gives its start (the lead ``L`` before the waypoint) so that it ends on
leg 2, and its rate. Every distance of the plan scales as ``1 / r`` (the turns of all rates
are one curve scaled about the waypoint), so the constraints (pass the waypoint within
``d_miss``, stay within ``d_dev`` of the legs, fit on the legs) are lower bounds on ``r``,
and the energy, the yaw power over the turn plus the steady power ``P_0`` over the time the
turn adds against flying the two legs, is ``E(r) = A r + B / r``: closed form, no search.
In still water ``B < 0`` (an arc cuts the corner, it saves time) and the plan is the slowest
turn that passes within ``d_miss``; with a crab change and no corner it is ``r*`` above.

Heading change: ``Delta psi = Delta chi - ssa(beta_2 - beta_1)``, the course change less the
change of the steady crab ``beta = chi - psi`` (:func:`auvpf.guidance.crab_angle`; leg 2's
crab at eq. 9's relative speed on leg 2, solved once per corner): the crab is scheduled with
the turn, not after it. Its magnitude may exceed pi (a crab that flips sign across a strong
current); the plan takes the shorter way round (through the current) if it has a plan, else
the other, and commits the turn to that way (:func:`rate_limited_heading`). The lead is at
most ``min(f_leg leg, L_cap)``: a 10 m lead across a 0.19 m/s current missed its waypoint on
the square (the plan's errors grow with its size).

Flying the plan (closed loop)
-----------------------------
* Once the along-track distance to the waypoint is at most ``L`` the guidance switches to
  leg 2 (eq. 4 on leg 2, latched for this corner) and the yaw setpoint ramps at ``r``. On a
  thruster layout eq. 4's crab on leg 2 is, until the target switches, the one for the
  relative speed stage 1 still commands (leg 1's eq. 9): the speed the vehicle flies then.
* Any heading change, planned or not, is never slower than :func:`landing_rate`: the rate
  at which the rest of the change, flown over ground in the current, carries the vehicle at
  most ``d_over`` past the guided leg and at most ``d_off`` away from it.
* A turn that passes its closest approach to the waypoint without reaching it (the vehicle
  ``TURN_ABORT_DISTANCE`` farther than that, :mod:`auvpf.controllers`) is abandoned: the
  guidance goes back to leg 1 and the corner is flown as a plain corner.

Fallback (:func:`turn_plan`): for legs that are nearly parallel (``|sin Delta chi| < 0.05``,
a reversal) or when no trochoid fits, the turn is planned on a still-water arc, ``R =
min(R*, R_miss, R_leg)``, ``L = R tan(h)``, ``h = |Delta chi| / 2``: ``R* = U_g max(|Delta
psi|, |Delta chi|) / (r* |Delta chi|)``, ``R_miss = d_miss cos(h) / (1 - cos(h))`` (the arc
passes the waypoint at ``R (sec(h) - 1)``), ``R_leg = f_leg min(leg_1, leg_2) / tan(h)``;
``r_turn = |Delta psi| U_g / (R |Delta chi|)``, at least ``r*`` and the drift floor
``|V_c| |Delta psi| / d_drift`` (the current moves the vehicle at most ``d_drift`` during the
turn), at most ``r_max``.

Rate limit
----------
The yaw setpoint moves towards the LOS heading (eq. 4 on the guided leg) by at most
``r dt`` per control period (:func:`rate_limited_heading`): the turn is flown at the planned
rate instead of at full thrust. On a straight leg the limit is ``rate_scale r*``, raised by
:func:`landing_rate` where the heading change would carry the vehicle off the leg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from numba import njit

from .fossen import I_PSI, I_X, I_Y, I_Z, ssa
from .guidance import (
    crab_angle,
    horizontal_cross_track_error,
    horizontal_path_angle,
    los_course,
    los_yaw_setpoint,
)
from .setpoints import _optimal_setpoints, _steady_state_power, current_geometry

#: Course change (rad) below which two legs are taken as one straight line (no corner).
STRAIGHT_COURSE_CHANGE = 1e-6
#: Floor on the ground speed of the turn geometry (m/s): a vehicle held still by the current
#: plans its turn as if it moved at 1 cm/s (zero lead, the energy-optimal rate).
MIN_GROUND_SPEED = 0.01


@dataclass(frozen=True)
class TurnSettings:
    """Tuning knobs of the ``eco`` method's course transitions (read by ``eco`` only).

    Defaults chosen on the two zero-current Table I cases (lawnmower and inspection; eco's
    summed energy there, 2571 J at the defaults; proposed: 3917 J), one knob at a time:

    * ``trochoid`` on (off, the still-water arc plan: 2820 J);
    * ``miss_distance_m`` 1.5: 1.25 gives 2629 J, 1.75 2519 J, 1.9 2489 J and 2.0 (the
      acceptance radius) misses a waypoint; the energy falls all the way to that cliff, so
      1.5 keeps 0.5 m for tracking and navigation error;
    * ``leg_fraction`` 0.5 (0.4: 2610 J, 0.6: 2575 J);
    * ``deviation_distance_m`` 1.5 (1.0: 2590 J; 2.0: the same as 1.5);
    * ``max_lead_m`` 5 (3: 2652 J; 8: the same as 5; the zero-current leads are at most
      3.6 m);
    * ``landing_overshoot_m`` 0.25 (0.1: 2596 J, 0.0: 2878 J; 0.15 to 1.0 within 0.1 J of
      each other: 0.25 is inside that plateau, not at its edge), ``landing_offset_m`` 1.0
      (0.5 to 1.5 the same);
    * ``rate_scale``, ``max_rate_fraction`` and ``drift_distance_m`` do nothing there (the
      straight legs need no crab change; ``d_drift`` acts in the fallback only): kept at
      1 (the turn model's optimum), 0.8 and 3 m;
    * ``yaw_input_weight`` 0 (0.001: 2633 J), ``feedforward`` on (off: 2576 J).

    The values that do nothing without a current (``max_lead_m``, the landing bounds) were
    then checked on the other eight cases and on the zig-zag and square missions; the
    figure ``docs/figures/eco_tradeoff.png`` shows each knob's trade-off on all ten.

    Attributes
    ----------
    rate_scale : float
        The straight-leg yaw rate limit is ``rate_scale * r*`` (:func:`optimal_turn_rate`);
        1 is the energy optimum of the turn model.
    miss_distance_m : float
        ``d_miss`` (m): the planned turn passes the waypoint at most this far off, so that it
        is reached (the paper's acceptance radius is 2 m).
    drift_distance_m : float
        ``d_drift`` (m), fallback plan only (:func:`turn_plan`): the current may carry the
        vehicle at most this far during a turn.
    leg_fraction : float
        ``f_leg``: the lead is at most this fraction of leg 1, and the turn ends at most this
        fraction of leg 2 along it.
    max_rate_fraction : float
        ``r_max`` as a fraction of the top yaw rate ``2 T_max l_2 / N_r`` (full differential
        thrust).
    yaw_input_weight : float
        ``rho_d`` (N^-2): stage 2 adds ``rho_d sum_k (T1(k) - T2(k))^2`` to eq. 10, a price
        on the yaw differential where tracking does not pay for the thrust.
    feedforward : bool
        Hand the MPC the ramp's mean over its horizon, ``psi_s + r_s (N + 1) dt / 2``,
        instead of the present point of the ramp (eq. 10 takes a constant reference).
    deviation_distance_m : float
        ``d_dev`` (m): the planned turn stays this close to the two legs
        (:func:`trochoid_plan`).
    trochoid : bool
        Plan turns over ground in the current (:func:`trochoid_plan`); off: the still-water
        arc of :func:`turn_plan` for every corner.
    landing : bool
        Never turn slower than :func:`landing_rate`.
    landing_overshoot_m, landing_offset_m : float
        ``d_over`` and ``d_off`` (m) of :func:`landing_rate`.
    max_lead_m : float
        ``L_cap`` (m): the longest lead of a planned turn, whatever the legs' lengths.
    """

    rate_scale: float = 1.0
    miss_distance_m: float = 1.5
    drift_distance_m: float = 3.0
    leg_fraction: float = 0.5
    max_rate_fraction: float = 0.8
    yaw_input_weight: float = 0.0
    feedforward: bool = True
    deviation_distance_m: float = 1.5
    trochoid: bool = True
    landing: bool = True
    landing_overshoot_m: float = 0.25
    landing_offset_m: float = 1.0
    max_lead_m: float = 5.0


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
        d_drift`` (the drift floor of the module docstring's turn-rate rule).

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
def committed_change(previous, target, direction):
    """``delta = ssa(psi_target - psi_prev)`` (rad), taken the long way (``delta -+ 2 pi``)
    when it is more than pi/2 against ``direction`` (+1 increasing ``psi``, -1 decreasing,
    0 free): the heading change still to come of a turn committed to one way round."""
    step = ssa(target - previous)
    if direction * step < 0.0 and abs(step) > 0.5 * math.pi:
        step += math.copysign(2.0 * math.pi, direction)
    return step


@njit(cache=True)
def rate_limited_heading(previous, target, turn_rate, dt, direction=0.0):
    """``psi_s = psi_prev + clip(delta, -r dt, r dt)`` (rad), ``delta = ssa(psi_target -
    psi_prev)``.

    ``direction`` (+1: increasing ``psi``, which in NED, z down, is clockwise seen from
    above, a turn to starboard; -1: decreasing, to port; 0: free) commits a turn to one way
    round: a ``delta`` of more than pi/2 the other way is taken the long way
    (``delta -+ 2 pi``), so that a heading change near pi is not flown back and forth as the
    target crosses the antipode. Returns
    ``(psi_s, saturated)``: ``saturated`` when the limit was active.
    """
    step = committed_change(previous, target, direction)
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
def ending_ramp_reference(psi_s, yaw_rate, remaining, horizon, dt):
    """``psi_s + (1/N) sum_k min(|r_s| k dt, |Delta|)`` signed (rad): the mean over the predicted
    steps ``k = 1..N`` of eq. 10 of the ramp ``psi_s + r_s k dt`` that stops at the heading it
    moves to, ``remaining = Delta`` (rad) past ``psi_s``. A ramp moving away from it, or none,
    is the present point ``psi_s``; a ramp that does not end within the horizon is
    :func:`mean_ramp_reference`."""
    if yaw_rate * remaining <= 0.0:
        return psi_s
    step, left = abs(yaw_rate) * dt, abs(remaining)
    total = 0.0
    for k in range(1, horizon + 1):
        total += min(step * k, left)
    return psi_s + math.copysign(total / horizon, yaw_rate)


@njit(cache=True)
def _turn_displacement(relative_speed, sign, sin_0, cos_0, psi, turned, current_x, current_y):
    """``Q = (U_r / s) (sin psi - sin psi_0, cos psi_0 - cos psi) + V_c |psi - psi_0|`` (m/s
    times rad): ``r`` times the ground displacement of a turn at the rate ``r`` from the
    heading ``psi_0`` (``sin_0, cos_0``) to ``psi`` (``turned = |psi - psi_0|``,
    ``sign = s = +-1``); see :func:`trochoid_plan`."""
    return (relative_speed * sign * (math.sin(psi) - sin_0) + current_x * turned,
            relative_speed * sign * (cos_0 - math.cos(psi)) + current_y * turned)


#: Points (besides the start) at which :func:`trochoid_plan` samples the planned ground track.
TROCHOID_SAMPLES = 24
#: Smallest ``|sin(Delta chi)|`` for which :func:`trochoid_plan` can place a turn between two
#: legs (near 0 the legs are parallel: straight on, or a reversal); below it, :func:`turn_plan`.
MIN_CORNER_SINE = 0.05
#: Floor on a planned turn's rate (rad/s).
MIN_TURN_RATE = 1e-3


@njit(cache=True)
def _ray_distance(px, py, ex, ey):
    """Distance (m) of the point ``p`` from the ray ``t e``, ``t >= 0`` (``|e| = 1``)."""
    t = max(px * ex + py * ey, 0.0)
    return math.hypot(px - t * ex, py - t * ey)


class TurnCorner(NamedTuple):
    """A corner between two legs, and the motion along them, as :func:`trochoid_plan` plans a
    turn through it (the symbols are its docstring's).

    Attributes
    ----------
    course_1, course_2 : float
        ``chi_1, chi_2`` (rad), the courses of the two legs.
    heading_1, heading_change : float
        ``psi_1`` (rad), the steady heading on leg 1, and ``Delta psi`` (rad, signed).
    relative_speed : float
        ``U_r`` (m/s), the horizontal speed through the water.
    current_x, current_y : float
        ``V_c`` (m/s, NED).
    ground_speed_1, ground_speed_2 : float
        ``U_g1, U_g2`` (m/s), the steady ground speeds along the legs (floored at
        :data:`MIN_GROUND_SPEED`).
    max_lead, max_along : float
        ``L_max`` and ``a_max`` (m): the longest lead on leg 1, and the farthest along leg 2
        the turn may end.
    """

    course_1: float
    course_2: float
    heading_1: float
    heading_change: float
    relative_speed: float
    current_x: float
    current_y: float
    ground_speed_1: float
    ground_speed_2: float
    max_lead: float
    max_along: float


class TurnCost(NamedTuple):
    """What a turn costs, and how near the legs it must stay (:func:`trochoid_plan`).

    Attributes
    ----------
    steady_power : float
        ``P_0 = P_cruise + P_hotel`` (W).
    thrust_per_rate, alpha : float
        ``K = N_r / l_2`` (N s/rad) and the power ratio of eq. 3 (W/N^2).
    miss_distance, deviation_distance : float
        ``d_miss`` and ``d_dev`` (m).
    max_rate : float
        ``r_max`` (rad/s).
    """

    steady_power: float
    thrust_per_rate: float
    alpha: float
    miss_distance: float
    deviation_distance: float
    max_rate: float


class TurnPlan(NamedTuple):
    """A planned turn (:func:`trochoid_plan`, :func:`corner_plan`).

    Attributes
    ----------
    feasible : bool
        A turn of this shape fits (:func:`corner_plan`: either way round).
    lead, turn_rate : float
        ``L`` (m) and ``r`` (rad/s); NaN when not feasible.
    energy : float
        ``E(r)`` (J, relative to flying the two legs); ``inf`` when not feasible.
    heading_change : float
        ``Delta psi`` (rad, signed) of the turn planned (:func:`corner_plan`: the way round
        flown; the corner's if none).
    """

    feasible: bool
    lead: float
    turn_rate: float
    energy: float
    heading_change: float


@njit(cache=True)
def trochoid_plan(corner, cost):
    """The energy-optimal turn between two legs, drawn over ground in the current (compiled).

    The heading turns at a constant rate ``r`` from the steady heading of leg 1, ``psi_1``,
    by ``Delta psi`` (signed, :func:`auvpf.controllers` schedules the crab change with it)
    while the vehicle moves at the relative speed ``U_r`` along its heading and the
    horizontal current ``V_c`` carries it: the ground track is a trochoid, not an arc.
    Over ground, from the turn's start, after the heading has turned to ``psi`` (``s`` the
    sign of ``Delta psi``)::

        p(psi) = Q(psi) / r,   Q(psi) = (U_r / s) (sin psi - sin psi_1, cos psi_1 - cos psi)
                                        + V_c |psi - psi_1|.

    The turn starts the lead ``L`` before the corner ``W`` on leg 1 (unit vector ``e_1``)
    and must end on the line of leg 2 (unit vector ``e_2``, normal ``n_2``):
    ``n_2 . (-L e_1 + Q(psi_2) / r) = 0``, so ``L = L_1 / r`` with
    ``L_1 = n_2 . Q(psi_2) / n_2 . e_1``. Relative to ``W`` the whole track is then
    ``G(psi) / r``, ``G = Q - L_1 e_1``: the turns of all rates are one curve scaled by
    ``1 / r`` about ``W``, and every distance of the plan is a number over ``r``. The
    constraints therefore bound ``r`` from below:

    * the waypoint is reached: ``min |G| / r <= d_miss``;
    * the track stays near the legs: ``max_psi min(dist(G, leg 1), dist(G, leg 2)) / r <=
      d_dev`` (distances to the two rays from ``W``);
    * the turn fits on the legs: ``L_1 / r <= L_max`` and ``a_1 / r <= a_max``, where
      ``a_1 / r = e_2 . G(psi_2) / r`` is how far along leg 2 the turn ends (the caller
      passes ``L_max = min(f_leg leg_1, L_cap)``, ``a_max = min(f_leg leg_2, L_cap)``).

    Energy: the turn's yaw power (:func:`yaw_power`) over its time ``|Delta psi| / r``, plus
    the steady power ``P_0`` over the time it adds against flying the two legs, ``|Delta
    psi| / r - L / U_g1 - a / U_g2``::

        E(r) = A r + B / r,  A = alpha K^2 |Delta psi| / 2,
                             B = P_0 (|Delta psi| - L_1 / U_g1 - a_1 / U_g2),

    minimal at ``r = sqrt(B / A)`` if ``B > 0`` (with no corner, ``L_1 = a_1 = 0``, this is
    :func:`optimal_turn_rate`), else at the smallest feasible rate: the turn then saves
    time as well as yaw energy (in still water a turn on an arc cuts the corner). ``r`` is
    clipped to the feasible range ``[r_lo, r_max]``.

    Parameters
    ----------
    corner : TurnCorner
        The two legs and the motion along them.
    cost : TurnCost
        ``P_0``, ``K``, ``alpha``, ``d_miss``, ``d_dev`` and ``r_max``.

    Returns
    -------
    TurnPlan
        ``feasible`` False when no turn of this shape fits (parallel legs, or
        ``r_lo > r_max``); the caller then uses :func:`turn_plan`. A turn that would land on
        leg 2 only if begun past the corner (``L_1 < 0``) begins at the corner
        (``L_1 = 0``), and its landing offset counts in the deviation. Else ``lead``
        ``L = L_1 / r`` (m), ``turn_rate`` ``r`` (rad/s) and ``energy`` ``E(r)`` (J);
        ``heading_change`` is the corner's.
    """
    course_1, course_2, heading_1 = corner.course_1, corner.course_2, corner.heading_1
    heading_change, relative_speed = corner.heading_change, corner.relative_speed
    current_x, current_y = corner.current_x, corner.current_y
    c1, s1 = math.cos(course_1), math.sin(course_1)
    c2, s2 = math.cos(course_2), math.sin(course_2)
    n_dot_e1 = -s2 * c1 + c2 * s1
    dpsi = abs(heading_change)
    if abs(n_dot_e1) < MIN_CORNER_SINE or dpsi < STRAIGHT_COURSE_CHANGE \
            or not math.isfinite(heading_1 + heading_change + relative_speed):
        return TurnPlan(False, math.nan, math.nan, math.inf, heading_change)
    sign = 1.0 if heading_change >= 0.0 else -1.0
    sin_1, cos_1 = math.sin(heading_1), math.cos(heading_1)
    heading_2 = heading_1 + heading_change
    qx, qy = _turn_displacement(relative_speed, sign, sin_1, cos_1, heading_2, dpsi,
                                current_x, current_y)
    # a turn that would land on leg 2 only if begun past W begins at W: its landing
    # offset, n_2 . Q / r, is then bounded with the deviation
    lead_1 = max((-s2 * qx + c2 * qy) / n_dot_e1, 0.0)
    along_2 = c2 * (qx - lead_1 * c1) + s2 * (qy - lead_1 * s1)
    passing = lead_1  # |G| at the start (on leg 1)
    deviation = 0.0
    for j in range(1, TROCHOID_SAMPLES + 1):
        turned = dpsi * j / TROCHOID_SAMPLES
        psi = heading_1 + sign * turned
        qx, qy = _turn_displacement(relative_speed, sign, sin_1, cos_1, psi, turned,
                                    current_x, current_y)
        gx, gy = qx - lead_1 * c1, qy - lead_1 * s1
        passing = min(passing, math.hypot(gx, gy))
        deviation = max(deviation, min(_ray_distance(gx, gy, -c1, -s1),
                                       _ray_distance(gx, gy, c2, s2)))
    r_lo = max(MIN_TURN_RATE, passing / cost.miss_distance,
               deviation / cost.deviation_distance, lead_1 / corner.max_lead,
               along_2 / corner.max_along)
    if not r_lo <= cost.max_rate:
        return TurnPlan(False, math.nan, math.nan, math.inf, heading_change)
    a = 0.5 * cost.alpha * cost.thrust_per_rate * cost.thrust_per_rate * dpsi
    b = cost.steady_power * (dpsi - lead_1 / max(corner.ground_speed_1, MIN_GROUND_SPEED)
                             - along_2 / max(corner.ground_speed_2, MIN_GROUND_SPEED))
    rate = math.sqrt(b / a) if b > 0.0 else r_lo
    rate = min(max(rate, r_lo), cost.max_rate)
    return TurnPlan(True, lead_1 / rate, rate, a * rate + b / rate, heading_change)


@njit(cache=True)
def turned_corner(corner, heading_change):
    """``corner`` (a :class:`TurnCorner`) with the heading change ``heading_change`` (rad,
    signed): the same corner, turned the other way round."""
    return TurnCorner(corner.course_1, corner.course_2, corner.heading_1, heading_change,
                      corner.relative_speed, corner.current_x, corner.current_y,
                      corner.ground_speed_1, corner.ground_speed_2, corner.max_lead,
                      corner.max_along)


@njit(cache=True)
def corner_plan(corner, cost, cheapest):
    """:func:`trochoid_plan` of a corner, one way round or the other (compiled).

    The corner's ``heading_change`` is ``Delta psi`` (rad, signed), ``Delta psi -+ 2 pi`` the
    other way round. Without ``cheapest`` (eq. 2's layout: the paper's vehicle, Table I
    unchanged) the shorter way is planned first (a crab that flips across a strong current
    turns through the current, not with the course) and the other only if it has no plan.
    With ``cheapest`` (any other layout) both are planned and the one of less energy ``E(r)``
    is flown: where the crabs of the two legs make ``|Delta psi|`` near pi, the shorter way
    flips with every small change of the legs' speeds, and a fast turn one way may be planned
    where a slow one the other way costs less. ``corner`` and ``cost`` are :func:`trochoid_plan`'s.

    Returns
    -------
    TurnPlan
        The plan flown (``feasible``: either way has a plan; its ``heading_change`` is the
        way round flown); if neither way has one, the plan of the corner as given.
    """
    heading_change = corner.heading_change
    other = heading_change - math.copysign(2.0 * math.pi, heading_change)
    chosen = TurnPlan(False, math.nan, math.nan, math.inf, heading_change)
    for way in range(2):
        dpsi_way = heading_change if (way == 0) == (abs(heading_change) <= math.pi) else other
        plan = trochoid_plan(turned_corner(corner, dpsi_way), cost)
        if plan.feasible and (not chosen.feasible or plan.energy < chosen.energy):
            chosen = plan
            if not cheapest:
                break
    return chosen


#: Points at which :func:`landing_rate` samples the rest of a turn.
LANDING_SAMPLES = 12


@njit(cache=True)
def landing_rate(cross_track, course, heading, heading_remaining, relative_speed, current_x,
                 current_y, overshoot, offset, max_rate):
    """The slowest turn rate (rad/s) that keeps a turn in progress near the guided leg
    (compiled).

    The closed-loop half of :func:`trochoid_plan`: from the present heading ``psi`` with
    ``Delta psi_rem`` still to turn (signed), a turn at the rate ``r`` has moved the vehicle
    by ``Q_j / r`` over ground when the heading has turned by ``j Delta psi_rem / M``
    (``Q`` of :func:`trochoid_plan`, from ``psi``; ``j = 1..M``, :data:`LANDING_SAMPLES`),
    to the cross-track error ``y_e + k_j / r`` from the leg (course ``chi``, normal
    ``n = (-sin chi, cos chi)``, ``k_j = n . Q_j``, ``y_e = n . (p - WP)`` of eq. 4). Two
    bounds, one per side of the leg: the turn may carry the vehicle at most ``d_over``
    (``overshoot``) past the leg, and no farther than ``d_off`` (``offset``) from it on the side
    it is on::

        |k_j| / r <= d_over + |y_e|   (k_j towards the leg: k_j y_e < 0),
        |k_j| / r <= d_off - |y_e|    (k_j away from it),

    so ``r_land = max_j`` of ``|k_j| / (d_over + |y_e|)`` and ``|k_j| / (d_off - |y_e|)`` over
    the samples of each kind, at most ``r_max``; a vehicle already ``d_off`` or more off the
    leg that would turn away from it gets ``r_max``. With ``M = 1`` and a vehicle on its way
    to the leg this is the rate that ends the turn within ``d_over`` past it.
    """
    sign = 1.0 if heading_remaining >= 0.0 else -1.0
    rem = abs(heading_remaining)
    sin_0, cos_0 = math.sin(heading), math.cos(heading)
    n_x, n_y = -math.sin(course), math.cos(course)
    rate = 0.0
    for j in range(1, LANDING_SAMPLES + 1):
        turned = rem * j / LANDING_SAMPLES
        psi = heading + sign * turned
        qx, qy = _turn_displacement(relative_speed, sign, sin_0, cos_0, psi, turned,
                                    current_x, current_y)
        k = n_x * qx + n_y * qy
        if k * cross_track < 0.0:
            rate = max(rate, abs(k) / (overshoot + abs(cross_track)))
        elif k != 0.0:
            margin = offset - abs(cross_track)
            if margin <= 0.0:
                return max_rate
            rate = max(rate, abs(k) / margin)
    return min(rate, max_rate)


# ---------------------------------------------------------------------- the eco yaw law
#: An eco turn begun before its corner is abandoned (guidance back on the leg to the corner)
#: once the vehicle is this much farther (m) from the corner than its closest approach since
#: the turn began, the corner not reached: the plan has failed (the target would switch at
#: the closest approach if it were within the acceptance radius).
TURN_ABORT_DISTANCE = 0.5


@njit(cache=True)
def same_point(stored, point) -> bool:
    """Whether the memory's waypoint ``stored`` (3,) is exactly ``point`` (3,): the plans kept
    in the memory belong to one waypoint and are redone when the target changes."""
    return stored[0] == point[0] and stored[1] == point[1] and stored[2] == point[2]


@njit(cache=True)
def all_finite(a):
    """Whether every element of the 1-D array ``a`` is finite."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


@njit(cache=True)
def course_ground_speed(current_ned, course, relative_speed, crab):
    """Ground speed along a course (m/s): ``V cos(beta) + V_c^x cos(chi) + V_c^y sin(chi)``."""
    return relative_speed * math.cos(crab) + current_ned[0] * math.cos(course) \
        + current_ned[1] * math.sin(course)


@njit(cache=True)
def begin_turn(mem, turn_rate, sign):
    """Start a planned turn in the memory record ``mem[0]``: its rate limit, its way round,
    and the relative speed its rate was planned at (:func:`speed_held_rate`)."""
    m = mem[0]
    m.eco_turning = True
    m.eco_rate_limit = turn_rate
    m.eco_turn_sign = sign
    m.eco_turn_speed = m.eco_corner_speed


@njit(cache=True)
def speed_held_rate(rate, planned_speed, speed):
    """``r U / U_plan`` (rad/s): a turn's heading rate for the relative speed ``U`` (m/s)
    that stage 1 commands now, the turn planned at ``r`` (rad/s) for ``U_plan`` (m/s).

    A turn of heading rate ``r`` flown at the relative speed ``U`` has the radius ``U / r``
    through the water (over ground in still water; in a current the trochoid of
    :func:`trochoid_plan`, whose distances all scale with ``U / r`` to first order in
    ``|V_c| / U``). The plan fixes that geometry (its lead ``L`` is where the turn begins);
    scaling the rate with the commanded speed keeps it when the speed differs from the
    plan's, ``U_plan = (v_1 + v_2) / 2`` with ``v_2`` eq. 9 on leg 2 solved from the corner
    (once per corner): stage 1 solves it again from the vehicle's position once the target
    switches, and where eq. 9's optimum is flat in speed the two differ (BlueROV2 Heavy,
    still-water inspection: ``v_2`` 0.0933 m/s from the corner, 0.0981 m/s flown; past the
    switch the arc through the water had a radius of 6.39 m against the plan's 6.06 m).
    Returns ``rate`` unchanged if either speed is not a finite number > 0.
    """
    if planned_speed > 0.0 and speed > 0.0 and math.isfinite(planned_speed + speed):
        return rate * speed / planned_speed
    return rate


#: Where :func:`keep_corner_inputs` keeps a corner's plan inputs in the memory's
#: ``eco_plan_in`` (:func:`planned_corner` plans from them).
(PLAN_COURSE_1, PLAN_COURSE_2, PLAN_HEADING_1, PLAN_COURSE_CHANGE, PLAN_HEADING_CHANGE,
 PLAN_SPEED_1, PLAN_SPEED_2, PLAN_CURRENT_X, PLAN_CURRENT_Y, PLAN_GROUND_SPEED_1,
 PLAN_GROUND_SPEED_2, PLAN_LEG_1, PLAN_LEG_2, PLAN_STEADY_POWER, PLAN_RATE) = range(15)
#: Size of the memory's ``eco_plan_in``.
PLAN_INPUTS = 15
#: Relative margin of :func:`lead_bound` over the largest lead a plan can have (rounding).
LEAD_BOUND_MARGIN = 1e-9


@njit(cache=True)
def keep_corner_inputs(mem, course_1, course_2, heading_1, course_change, heading_change,
                       speed_1, speed_2, current_ned, ground_speed_1, ground_speed_2, leg_1,
                       leg_2, steady_power, rate):
    """Keep this step's inputs of the coming corner's plan in ``mem[0].eco_plan_in``, to be
    planned by :func:`planned_corner` when the plan is needed (``eco_plan_pending``).

    The plan (:func:`corner_plan`, :func:`turn_plan`) costs about 4 us on a layout (both ways
    round, 24 samples each), and is needed at a step only where the turn may begin (the
    along-track distance to the corner within :func:`lead_bound`) or at the step after the
    target switched past the corner unlatched (the last step's plan); elsewhere it is not
    computed. A plan computed later from the kept inputs is the one this step would have
    computed, bit for bit. Angles (rad), speeds (m/s), lengths (m), power (W): the legs'
    courses ``chi_1, chi_2``, leg 1's steady heading ``chi_1 - beta_1``, ``Delta chi``,
    ``Delta psi``, the relative speeds ``v_1, v_2``, the horizontal current (NED), the ground
    speeds along the courses, the legs' horizontal lengths, ``P_0`` and the straight-leg rate
    limit ``r*`` (:func:`turn_plan`'s ``rate``).
    """
    m = mem[0]
    a = m.eco_plan_in
    a[PLAN_COURSE_1], a[PLAN_COURSE_2], a[PLAN_HEADING_1] = course_1, course_2, heading_1
    a[PLAN_COURSE_CHANGE], a[PLAN_HEADING_CHANGE] = course_change, heading_change
    a[PLAN_SPEED_1], a[PLAN_SPEED_2] = speed_1, speed_2
    a[PLAN_CURRENT_X], a[PLAN_CURRENT_Y] = current_ned[0], current_ned[1]
    a[PLAN_GROUND_SPEED_1], a[PLAN_GROUND_SPEED_2] = ground_speed_1, ground_speed_2
    a[PLAN_LEG_1], a[PLAN_LEG_2] = leg_1, leg_2
    a[PLAN_STEADY_POWER], a[PLAN_RATE] = steady_power, rate
    m.eco_plan_pending = True


@njit(cache=True)
def _fallback_plan(cfg, a):
    """:func:`turn_plan` of the kept inputs ``a`` (``mem[0].eco_plan_in``): ``(L, r_turn)``."""
    c = cfg[0]
    return turn_plan(a[PLAN_COURSE_CHANGE], a[PLAN_HEADING_CHANGE],
                     0.5 * (a[PLAN_GROUND_SPEED_1] + a[PLAN_GROUND_SPEED_2]), a[PLAN_RATE],
                     c.turn_miss_distance, c.turn_leg_fraction * min(a[PLAN_LEG_1], a[PLAN_LEG_2]),
                     c.turn_max_rate, math.hypot(a[PLAN_CURRENT_X], a[PLAN_CURRENT_Y]),
                     c.turn_drift_distance)


@njit(cache=True)
def lead_bound(cfg, mem):
    """An upper bound (m) on the lead ``L`` of the kept corner's plan, without planning it.

    :func:`trochoid_plan`'s lead is at most its ``max_lead``, ``min(f_leg leg_1, L_cap)``
    (its rate is at least ``L_1 / max_lead``); where it has no plan the lead is
    :func:`turn_plan`'s, which is cheap (closed form) and computed here. Widened by
    :data:`LEAD_BOUND_MARGIN` for rounding. A turn cannot begin where the along-track distance
    to the corner exceeds it.
    """
    c = cfg[0]
    a = mem[0].eco_plan_in
    bound = _fallback_plan(cfg, a)[0]
    if c.turn_trochoid:
        bound = max(bound, min(c.turn_leg_fraction * a[PLAN_LEG_1], c.turn_max_lead))
    return bound * (1.0 + LEAD_BOUND_MARGIN)


@njit(cache=True)
def planned_corner(sp, cfg, mem) -> bool:
    """Plan the corner of the inputs kept by :func:`keep_corner_inputs`, if that is pending:
    the lead ``L`` (``eco_lead``), the turn's rate (``eco_corner_rate``), its relative speed
    ``(v_1 + v_2) / 2`` (``eco_corner_speed``) and its way round (``eco_corner_sign``) in
    ``mem[0]``. :func:`corner_plan` (eq. 2's layout: the shorter way round first; another:
    the cheaper way) if ``turn_trochoid``, else or where it has no plan :func:`turn_plan`.
    Returns True (for use in a condition)."""
    m = mem[0]
    if not m.eco_plan_pending:
        return True
    c = cfg[0]
    p = sp[0]
    a = m.eco_plan_in
    speed = 0.5 * (a[PLAN_SPEED_1] + a[PLAN_SPEED_2])
    dpsi = a[PLAN_HEADING_CHANGE]
    planned = False
    lead, r_turn = math.nan, math.nan
    if c.turn_trochoid:
        plan = corner_plan(
            TurnCorner(a[PLAN_COURSE_1], a[PLAN_COURSE_2], a[PLAN_HEADING_1], dpsi, speed,
                       a[PLAN_CURRENT_X], a[PLAN_CURRENT_Y], a[PLAN_GROUND_SPEED_1],
                       a[PLAN_GROUND_SPEED_2],
                       min(c.turn_leg_fraction * a[PLAN_LEG_1], c.turn_max_lead),
                       min(c.turn_leg_fraction * a[PLAN_LEG_2], c.turn_max_lead)),
            TurnCost(a[PLAN_STEADY_POWER], c.turn_thrust_per_rate, p.alpha,
                     c.turn_miss_distance, c.turn_deviation_distance, c.turn_max_rate),
            p.n_thr > 0)
        planned, lead, r_turn, dpsi = plan.feasible, plan.lead, plan.turn_rate, \
            plan.heading_change
    if not planned:
        lead, r_turn = _fallback_plan(cfg, a)
    m.eco_lead = lead
    m.eco_corner_rate = r_turn
    m.eco_corner_speed = speed  # the turn's relative speed in the plan
    m.eco_corner_sign = 1.0 if dpsi >= 0.0 else -1.0
    m.eco_plan_pending = False
    return True


@njit(cache=True)
def eco_yaw_setpoint(sp, cfg, mem, state, current_ned, seg_start, seg_end, seg_next, st):
    """The eco yaw setpoint (rad): eq. 4 on the guided leg, rate-limited (:mod:`auvpf.turns`).

    * ``P_0 = P^t(u_r,s, w_r,s, theta_s) + P_hotel`` (eqs. 6-7 at the eq. 9 setpoints),
      ``r* = rate_scale sqrt(2 P_0 / alpha) / K``, at most ``r_max``: the straight-leg limit;
    * if the next leg is known (``seg_next`` finite, both legs with a horizontal length):
      eq. 9 on the next leg from the corner (once per corner) gives its relative speed
      ``v_2``; ``chi_1, chi_2``, the steady crabs ``beta_1`` (at ``v_1``, this leg's) and
      ``beta_2`` (at ``v_2``), ``Delta chi``, ``Delta psi`` and the ground speeds along the
      two courses; :func:`auvpf.turns.trochoid_plan` (at ``(v_1 + v_2) / 2``; which way
      round: :func:`corner_plan`) gives the lead ``L`` and the turn's rate ``r_turn``, or
      :func:`auvpf.turns.turn_plan` if it has none (made only where it is needed, from the
      step's inputs: :func:`keep_corner_inputs`). Once the along-track distance to the
      target is at most ``L`` the guidance switches to the next leg (latched for this corner)
      and the rate limit is ``r_turn`` until the setpoint has caught up with the LOS heading;
      a latched turn that gets :data:`TURN_ABORT_DISTANCE` farther from the corner than its
      closest approach, the corner not reached, is abandoned (guidance back on this leg);
    * eq. 4 on the guided leg with its steady crab, ``psi_LOS = chi - atan(y_e / Delta_h) -
      beta`` (with ``sideslip="course"``, ``beta`` is the crab for the LOS course
      ``chi - atan(y_e / Delta_h)`` at the guided leg's speed; the turn plans keep the legs'
      crabs), then ``psi_s`` moves towards it at most at the rate limit, which is never below
      :func:`auvpf.turns.landing_rate` for the heading change still to come. On a layout
      (``sp.n_thr > 0``) a latched turn's crab on leg 2 (both terms) is for ``v``, the speed
      stage 1 commands until the target switches, not ``v_2``: a crab holds a course at the
      speed flown (:func:`auvpf.guidance.crab_angle`), and ``V_perp / v`` differs from
      ``V_perp / v_2`` most where the current is strong against slow legs (the Heavy's
      inspection at [-0.0342, -0.0678], 1 m before WP3: ``v_2`` 0.054 against ``v``
      0.141 m/s; there the setpoint had swung 14 deg the wrong way before the corner). Eq. 2's
      layout keeps ``v_2`` (Table I unchanged).

    Updates the eco fields of ``mem[0]`` (``eco_ramp_left``: the heading change from ``psi_s``
    to ``psi_LOS`` the way the turn goes, for :func:`ending_ramp_reference`); the previous
    setpoint is ``mem[0].psi_s``.
    """
    m = mem[0]
    c = cfg[0]
    v = st.v_uw
    gamma = horizontal_path_angle(seg_start, seg_end)
    beta = crab_angle(current_ned, gamma, v)
    p = sp[0]
    p0 = _steady_state_power(p, st.u_r, st.w_r, st.theta) + p.hotel_load
    rate = min(c.turn_rate_scale * optimal_turn_rate(c.turn_thrust_per_rate, p.alpha, p0),
               c.turn_max_rate)
    if m.eco_has_corner and same_point(m.eco_corner, seg_start):
        # the target has switched past the planned corner
        if not m.eco_latched:  # the turn had not begun (lead within the acceptance radius)
            planned_corner(sp, cfg, mem)  # the plan of the last step before the switch
            begin_turn(mem, m.eco_corner_rate, m.eco_corner_sign)
        m.eco_has_corner = False
        m.eco_latched = False
    guide_start = seg_start
    v_guided = v  # the relative speed on the guided leg
    len1 = math.hypot(seg_end[0] - seg_start[0], seg_end[1] - seg_start[1])
    len2 = math.hypot(seg_next[0] - seg_end[0], seg_next[1] - seg_end[1])
    if all_finite(seg_next) and len1 > 1e-6 and len2 > 1e-6:
        if not (m.eco_has_corner and same_point(m.eco_corner, seg_end)):
            m.eco_has_corner = True
            m.eco_corner[:] = seg_end
            m.eco_latched = False
            m.eco_aborted = False
            # eq. 9 on the next leg, from the corner (once per corner): its crab and speed
            d_xy2, d_z2, u_c2, psi_cd2 = current_geometry(seg_end, seg_next, current_ned)
            m.eco_next_speed = _optimal_setpoints(sp, d_xy2, d_z2, u_c2, psi_cd2,
                                                  c.pitch_limit, math.nan, math.nan).v_uw
        gamma2 = horizontal_path_angle(seg_end, seg_next)
        v2 = m.eco_next_speed if math.isfinite(m.eco_next_speed) else v
        beta2 = crab_angle(current_ned, gamma2, v2)
        if not m.eco_latched:  # a latched turn flies its plan: no new one until it ends
            dchi = ssa(gamma2 - gamma)
            dpsi = dchi - ssa(beta2 - beta)
            u_g1 = course_ground_speed(current_ned, gamma, v, beta)
            u_g2 = course_ground_speed(current_ned, gamma2, v2, beta2)
            keep_corner_inputs(mem, gamma, gamma2, gamma - beta, dchi, dpsi, v, v2,
                               current_ned, u_g1, u_g2, len1, len2, p0, rate)
        remaining = (seg_end[0] - state[I_X]) * math.cos(gamma) \
            + (seg_end[1] - state[I_Y]) * math.sin(gamma)
        distance = math.sqrt((seg_end[0] - state[I_X]) ** 2 + (seg_end[1] - state[I_Y]) ** 2
                             + (seg_end[2] - state[I_Z]) ** 2)
        if not m.eco_latched and not m.eco_aborted \
                and remaining <= lead_bound(cfg, mem) and planned_corner(sp, cfg, mem) \
                and remaining <= m.eco_lead:
            m.eco_latched = True
            m.eco_closest = distance
            begin_turn(mem, m.eco_corner_rate, m.eco_corner_sign)
        if m.eco_latched:
            m.eco_closest = min(m.eco_closest, distance)
            if distance > m.eco_closest + TURN_ABORT_DISTANCE:
                # past its closest approach and the corner not reached: back to leg 1
                m.eco_latched = False
                m.eco_aborted = True
                m.eco_turning = False
        if m.eco_latched:
            guide_start, gamma, beta, v_guided = seg_end, gamma2, beta2, v2
            if p.n_thr > 0:  # a layout: the crab for the speed flown until the switch
                v_guided = v
                beta = crab_angle(current_ned, gamma2, v)
    else:
        m.eco_has_corner = False
        m.eco_latched = False
        m.eco_plan_pending = False
        m.eco_lead = 0.0
    if not m.eco_turning:
        m.eco_rate_limit = rate
        m.eco_turn_sign = 0.0
        m.eco_turn_speed = v
    elif p.n_thr > 0:  # a layout: the turn keeps its planned radius at the speed flown now
        m.eco_rate_limit = speed_held_rate(m.eco_rate_limit, m.eco_turn_speed, v)
        m.eco_turn_speed = v
    y_e = horizontal_cross_track_error(state, guide_start, gamma)
    if c.course_sideslip:  # the crab for the LOS course on the guided leg (sideslip "course")
        beta = crab_angle(current_ned, los_course(gamma, y_e, c.lookahead), v_guided)
    psi_los = los_yaw_setpoint(gamma, y_e, c.lookahead, beta)
    previous = m.psi_s if m.has_setpoints else state[I_PSI]
    if c.turn_landing:
        # never slower than the rate that lands the heading change on the guided leg
        remaining = committed_change(previous, gamma - beta, m.eco_turn_sign)
        if m.eco_turn_sign * remaining >= 0.0:
            m.eco_rate_limit = max(m.eco_rate_limit, landing_rate(
                y_e, gamma, previous, remaining, v, current_ned[0], current_ned[1],
                c.turn_landing_overshoot, c.turn_landing_offset, c.turn_max_rate))
    psi_s, saturated = rate_limited_heading(previous, psi_los, m.eco_rate_limit, c.dt,
                                            m.eco_turn_sign)
    m.eco_turning = saturated
    m.eco_yaw_rate = (psi_s - previous) / c.dt
    m.eco_ramp_left = committed_change(psi_s, psi_los, m.eco_turn_sign)
    return psi_s
