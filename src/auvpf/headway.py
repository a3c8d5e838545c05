"""Can the vehicle make headway along the path in this current, and how long will it take?

The pre-dive check of ``auvpf run`` (:func:`check_headway`, issue 17) and the expected length
of a mission in a forecast (:func:`expected_mission_time`, which the coverage check of a
current file uses). Both read the current through ``field.velocity`` and the vehicle's
parameters only; no compiled kernel runs for a constant current, so a mission the vehicle
cannot fly is refused within about a second of the command's start, before the controllers
are imported.
"""

from __future__ import annotations

import math

import numpy as np

from .inputs import InputError

#: Margin on the expected length of a mission (:func:`expected_mission_time`): eq. 9's steady
#: setpoints leave out the dive, the turns and the controller's transients. The 30 runs of
#: Table I took 0.54-0.98 of their estimate before the margin (LOS flies faster than eq. 9).
EXPECTED_TIME_FACTOR = 1.25
#: Added to the expected length (s), for the same reasons (the first seconds of a run).
EXPECTED_TIME_EXTRA_S = 120.0
#: Spacing (m) of the stations at which :func:`expected_mission_time` samples the current.
EXPECTED_TIME_SPACING_M = 20.0


def expected_mission_time(vehicle, waypoints, field, t0_s: float = 0.0,
                          spacing_m: float = EXPECTED_TIME_SPACING_M) -> float:
    """How long a mission is expected to take in ``field`` (s), with a margin.

    The path is cut into stations at most ``spacing_m`` apart (each leg in equal parts); from
    each station to the next the vehicle is taken at eq. 9's speed towards the waypoint
    (:func:`auvpf.setpoints.optimal_setpoints`: the leg's remaining horizontal distance and
    depth, the current sampled at the station at the time reached so far, held within the
    field's time span). The sum is multiplied by :data:`EXPECTED_TIME_FACTOR` and
    :data:`EXPECTED_TIME_EXTRA_S` is added. A station where eq. 9 has no positive speed towards
    the waypoint makes the estimate ``inf`` (the pre-dive check, :func:`check_headway`, says
    why); a current undefined there (NaN) counts as none.

    Parameters
    ----------
    vehicle : Vehicle
    waypoints : array_like (n, 3)
        The mission's waypoints (m, NED).
    field : CurrentField
    t0_s : float
        The departure (s of the field's clock).
    spacing_m : float
        Largest distance (m) between stations.
    """
    from .setpoints import optimal_setpoints

    wps = np.asarray(waypoints, dtype=float)
    lo, hi = forecast_span(field)
    t = float(t0_s)
    total = 0.0
    for a, b in zip(wps[:-1], wps[1:], strict=True):
        leg = b - a
        length = float(np.linalg.norm(leg))
        if length <= 0.0:
            continue
        n = max(1, math.ceil(length / spacing_m - 1e-9))
        psi_d = math.atan2(leg[1], leg[0])
        for i in range(n):
            p = a + leg * (i / n)
            v = np.asarray(field.velocity(p, min(max(t, lo), hi)), dtype=float)
            v = np.where(np.isfinite(v), v, 0.0)
            to_go = b - p
            d_xy = math.hypot(to_go[0], to_go[1])
            step_xy, step_z = math.hypot(leg[0], leg[1]) / n, abs(leg[2]) / n
            sp = optimal_setpoints(vehicle, d_xy, float(to_go[2]), math.hypot(v[0], v[1]),
                                   math.atan2(v[1], v[0]) - psi_d)
            if step_xy > 1e-9:
                if not sp.u_h > 0.0:
                    return math.inf
                dt = step_xy / sp.u_h
            else:  # a vertical leg: at eq. 9's heave
                w = abs(sp.w_r) if abs(sp.w_r) > 1e-3 else 0.05
                dt = step_z / w
            total += dt
            t += dt
    return EXPECTED_TIME_FACTOR * total + EXPECTED_TIME_EXTRA_S


#: The least headway (m/s) a leg must leave at the vehicle's limit speed (see
#: :func:`check_headway`).
MIN_HEADWAY_MPS = 0.0
#: The largest current across a leg, as a fraction of the limit relative speed of
#: :func:`headway_limit`, that :func:`check_headway` lets fly. Measured (runs of constant
#: currents across the lawnmower's long legs, bisected to 0.003 m/s; DROP-Sphere, limit
#: 0.516 m/s): the proposed method completes 0.338 m/s (0.65 of the limit), LOS 0.350 (0.68),
#: eco 0.381 (0.74); all three end ``cannot_make_headway`` from 0.385 m/s on. Beyond about
#: 0.75 the crab angle the leg needs leaves the yaw no authority with the thrusters
#: saturated, whatever the headway eq. 8 promises.
MAX_CROSS_FRACTION = 0.75


def headway_limit(vehicle) -> tuple[float, str]:
    """The fastest relative horizontal speed the vehicle holds (m/s) and what sets it: its
    directionally stable speed (eq. 9's cap on the relative surge,
    :data:`auvpf.setpoints.STABLE_SPEED_FRACTION` of
    :attr:`~auvpf.vehicle.Vehicle.directional_stability_speed`) or its thrust
    (``2 T_max / X_u``, :attr:`~auvpf.vehicle.Vehicle.max_surge_speed`), the lower."""
    from .setpoints import STABLE_SPEED_FRACTION

    stable = STABLE_SPEED_FRACTION * vehicle.directional_stability_speed
    thrust = vehicle.max_surge_speed
    if stable <= thrust:
        return stable, (f"{STABLE_SPEED_FRACTION:g} x the directionally stable speed "
                        f"{vehicle.directional_stability_speed:.3g} m/s of {vehicle.name}")
    return thrust, f"2 T_max / X_u of {vehicle.name}"


def check_headway(vehicle, waypoints, field, t0_s: float = 0.0,
                  spacing_m: float = EXPECTED_TIME_SPACING_M, source: str = "current") -> None:
    """Refuse a mission with a leg the vehicle cannot make headway along (before the dive).

    Along each leg, at stations at most ``spacing_m`` apart, the current (sampled at the time
    the vehicle would get there at its limit speed, held within the field's time span) is
    split into its components along (``V_a``) and across (``V_p``) the leg; at the limit
    relative speed ``U`` of :func:`headway_limit` the speed made good along the leg is
    eq. 8's ``U_h = sqrt(U^2 - V_p^2) + V_a``. A station with
    ``|V_p| >= MAX_CROSS_FRACTION U`` (measured: no method holds the crab angle beyond it) or
    ``U_h <= MIN_HEADWAY_MPS`` refuses the mission. A vertical leg asks for ``|V| < U``
    (the vehicle must hold its place). Passing is necessary, not sufficient: the proposed
    method and LOS fail a little below the cross limit (see :data:`MAX_CROSS_FRACTION`); such
    a run ends ``cannot_make_headway`` after 60 s without headway.

    Raises
    ------
    InputError
        Naming ``source``, the leg (``leg 3 (WP2 -> WP3)``), the current there and the limit.
    """
    limit, why = headway_limit(vehicle)
    wps = np.asarray(waypoints, dtype=float)
    lo, hi = forecast_span(field)
    t = float(t0_s)
    for k, (a, b) in enumerate(zip(wps[:-1], wps[1:], strict=True)):
        leg = b - a
        length = float(np.linalg.norm(leg))
        if length <= 0.0:
            continue
        horizontal = math.hypot(leg[0], leg[1])
        n = max(1, math.ceil(length / spacing_m - 1e-9))
        for i in range(n + 1):
            p = a + leg * (i / n)
            v = np.asarray(field.velocity(p, min(max(t, lo), hi)), dtype=float)
            if not np.all(np.isfinite(v[0:2])):
                continue  # no water here: the run reports it (outside_current_field)
            speed = math.hypot(v[0], v[1])
            name = f"leg {k + 1} (WP{k} -> WP{k + 1})"
            towards = math.degrees(math.atan2(v[1], v[0])) % 360.0
            where = f"the current {speed:.3g} m/s towards {towards:.0f} deg"
            if horizontal < 1e-6 * length:
                if not speed < limit:
                    raise InputError(source, name, f"{where} is not below the vehicle's "
                                                   f"limit {limit:.3g} m/s ({why}): it cannot "
                                                   f"hold its place to descend")
                continue
            ux, uy = leg[0] / horizontal, leg[1] / horizontal
            v_a = v[0] * ux + v[1] * uy
            v_p = -v[0] * uy + v[1] * ux
            u_h = math.sqrt(limit * limit - v_p * v_p) + v_a if abs(v_p) < limit else -math.inf
            cross = MAX_CROSS_FRACTION * limit
            if not (u_h > MIN_HEADWAY_MPS and abs(v_p) < cross):
                across = f"{abs(v_p):.3g} m/s across and {v_a:+.3g} m/s along"
                raise InputError(source, name, f"{where} ({across}) is beyond the vehicle: "
                                               f"at most {cross:.3g} m/s across a leg "
                                               f"({MAX_CROSS_FRACTION:g} x its limit "
                                               f"{limit:.3g} m/s relative, {why}) and "
                                               f"headway > 0; --allow-infeasible flies it "
                                               f"anyway")
            if i < n:
                t += horizontal / n / u_h




def forecast_span(field) -> tuple[float, float]:
    """The times (s of the field's clock) a field is defined over: ``(-inf, inf)`` for
    analytic fields, a gridded forecast's first and last time, the overlap of a sum's parts."""
    parts = getattr(field, "fields", None)
    if parts is not None:
        lo, hi = -math.inf, math.inf
        for part in parts:
            a, b = forecast_span(part)
            lo, hi = max(lo, a), min(hi, b)
        return lo, hi
    arrays = getattr(field, "arrays", None)
    t_s = getattr(arrays, "t_s", None)
    if t_s is not None and len(t_s) > 1:
        return float(t_s[0]), float(t_s[-1])
    return -math.inf, math.inf


