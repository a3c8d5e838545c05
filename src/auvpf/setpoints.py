"""Stage 1: steady-state energy estimate and energy-optimal setpoints (eqs. 5-9, 13).

The steady-state model (eq. 5) is derived from the same 6-DOF model the plant integrates
(:mod:`auvpf.vehicle`), with ``p = q = r = v_r = phi = 0`` and constant ``u_r, w_r, theta``.
This corrects two slips of the printed eq. 5 (see ``../shared/drop-sphere.md``):

* heave: Fossen's restoring vector gives ``T3 + T4 = Z_w w_r - (W - B) cos(theta)``; the paper
  prints ``+ (W - B) cos(theta)``, which points the wrong way for a buoyant vehicle;
* pitch: the moment arm is ``l_1`` (eq. 2), not ``l_2``; and the plant's added-mass Coriolis
  term adds the Munk moment ``(m11 - m33) u_r w_r`` (``m11 = m - X_udot``, ``m33 = m - Z_wdot``),
  so that the thrusts of eq. 6 hold the plant exactly at a constant velocity and pitch.

Optimisation of eq. 9: the relative velocity is written in the rotated pair
``V_uw = cos(theta) u_r + sin(theta) w_r`` (horizontal, along the heading) and
``z_dot = -sin(theta) u_r + cos(theta) w_r`` (vertical). Constraint 9b,
``d_xy / U_h = d_z / z_dot``, then fixes ``z_dot = d_z U_h(V_uw) / d_xy``, leaving the two free
variables ``(V_uw, theta)``; ``u_r = cos V - sin z_dot``, ``w_r = sin V + cos z_dot``. The
search runs only inside the feasible domain (eq. 8 defined, 9c ``U_h > 0``, every steady thrust
within ``+-T_max``): a coarse grid over that domain, then a shrinking pattern search around the
best grid point. No iterate ever leaves the domain, so a strong cross-current (where eq. 8 is
undefined for slow speeds) cannot trap it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .vehicle import Vehicle

#: Pitch search range of the optimiser (rad); the steady model is not meant for steeper attitudes.
PITCH_LIMIT = math.radians(60.0)


# ---------------------------------------------------------------------- eqs. 5-8
def steady_state_thrusts(v: Vehicle, u_r, w_r, theta):
    """Eqs. (5)-(6), steady-state thrusts ``T_a^1 .. T_a^4`` (N), consistent with the plant.

    ``T1 = T2 = (X_u u_r + (W - B) sin(theta)) / 2``;
    ``T3,4 = (Z_w w_r - (W - B) cos(theta)) / 2 +- M_y / (2 l_1)`` with
    ``M_y = (z_g W - z_b B) sin(theta) + (x_g W - x_b B) cos(theta) + (m11 - m33) u_r w_r``.

    Arguments broadcast (scalars or arrays, m/s and rad).
    """
    sth, cth = np.sin(theta), np.cos(theta)
    surge = v.X_u * u_r + (v.W - v.B) * sth
    heave = v.Z_w * w_r - (v.W - v.B) * cth
    m11, m33 = v.m - v.X_udot, v.m - v.Z_wdot
    pitch = (v.restoring_moment_arm * sth + (v.x_g * v.W - v.x_b * v.B) * cth
             + (m11 - m33) * u_r * w_r)
    t12 = 0.5 * surge
    return t12, t12, 0.5 * heave + pitch / (2.0 * v.l_1), 0.5 * heave - pitch / (2.0 * v.l_1)


def steady_state_power(v: Vehicle, u_r, w_r, theta):
    """Eq. (7), ``P^t = sum_i h_p(T_a^i)`` (W) at the steady-state thrusts of eq. (6)."""
    t1, t2, t3, t4 = steady_state_thrusts(v, u_r, w_r, theta)
    return v.alpha * (t1 * t1 + t2 * t2 + t3 * t3 + t4 * t4)


def speed_towards_waypoint(v_uw, current_speed: float, psi_cd: float):
    """Eq. (8), ``U_h = sqrt(V_uw^2 - (V_c^p)^2) + V_c^a`` (m/s).

    ``V_c^a = U_c cos(psi_cd)`` and ``V_c^p = U_c sin(psi_cd)`` are the current's components
    along and across the line to the waypoint. Returns NaN where eq. 8 is undefined
    (``V_uw < |V_c^p|``).
    """
    v_a = current_speed * math.cos(psi_cd)
    v_p = current_speed * math.sin(psi_cd)
    radicand = np.asarray(v_uw, dtype=float) ** 2 - v_p * v_p
    with np.errstate(invalid="ignore"):
        out = np.where(radicand >= 0.0, np.sqrt(np.maximum(radicand, 0.0)) + v_a, np.nan)
    return out if out.ndim else float(out)


def energy_estimate(v: Vehicle, u_r, w_r, theta, current_speed: float, psi_cd: float,
                    d_xy: float):
    """Eq. (8b), ``E = P^t d_xy / U_h`` (J), with ``V_uw = cos(theta) u_r + sin(theta) w_r``.

    NaN where eq. 8 is undefined, ``inf`` where ``U_h <= 0`` (the waypoint is never reached).
    """
    v_uw = np.cos(theta) * u_r + np.sin(theta) * w_r
    u_h = speed_towards_waypoint(v_uw, current_speed, psi_cd)
    power = steady_state_power(v, u_r, w_r, theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.where(u_h > 0.0, power * d_xy / np.where(u_h > 0.0, u_h, 1.0), np.inf)
    e = np.where(np.isnan(u_h), np.nan, e)
    return e if np.ndim(e) else float(e)


# ---------------------------------------------------------------------- eq. 9
@dataclass(frozen=True)
class SteadySetpoints:
    """Result of the setpoint optimisation (eq. 9 or eq. 13).

    Attributes
    ----------
    u_r, w_r : float
        Relative surge and heave velocity setpoints (m/s).
    theta : float
        Pitch setpoint (rad).
    v_uw : float
        Relative speed along the heading in the horizontal plane (m/s).
    u_h : float
        Predicted speed towards the waypoint, eq. 8 (m/s).
    energy : float
        Estimated energy to the waypoint, eq. 8b (J).
    feasible : bool
        ``False`` when the constraints could not all be met and a best-effort setpoint was
        returned instead (``slope_scale < 1`` says 9b was relaxed).
    slope_scale : float
        Factor applied to the slope ``d_z / d_xy`` of 9b (1 when 9b holds).
    """

    u_r: float
    w_r: float
    theta: float
    v_uw: float
    u_h: float
    energy: float
    feasible: bool = True
    slope_scale: float = 1.0


def _speed_domain(v: Vehicle, current_speed: float, psi_cd: float) -> tuple[float, float]:
    """Open interval of ``V_uw`` (m/s) where eq. 8 is defined and ``U_h > 0`` (9c)."""
    v_a = current_speed * math.cos(psi_cd)
    v_p = abs(current_speed * math.sin(psi_cd))
    v_lo = v_p if v_a >= 0.0 else current_speed
    v_hi = 2.0 * v.T_max / min(v.X_u, v.Z_w)
    return v_lo, v_hi


def _eq9_objective(v: Vehicle, v_uw, theta, slope, current_speed, psi_cd):
    """``P^t / U_h`` (J/m) and feasibility on arrays of ``(V_uw, theta)`` under 9b."""
    u_h = speed_towards_waypoint(v_uw, current_speed, psi_cd)
    z_dot = slope * u_h
    sth, cth = np.sin(theta), np.cos(theta)
    u_r = cth * v_uw - sth * z_dot
    w_r = sth * v_uw + cth * z_dot
    thrusts = steady_state_thrusts(v, u_r, w_r, theta)
    within = np.ones(np.shape(u_r), dtype=bool)
    power = 0.0
    for t in thrusts:
        within &= np.abs(t) <= v.T_max
        power = power + v.alpha * t * t
    ok = within & (u_h > 1e-6) & np.isfinite(u_h)
    with np.errstate(divide="ignore", invalid="ignore"):
        cost = np.where(ok, power / np.where(ok, u_h, 1.0), np.inf)
    return cost, u_r, w_r, u_h


def _pattern_search(objective, v_lo, v_hi, grid_v=24, grid_theta=25, iterations=20):
    """Minimise ``objective(V, theta)`` over ``(v_lo, v_hi] x [-PITCH_LIMIT, PITCH_LIMIT]``.

    Coarse grid (denser at low speed, where the optimum of a slow AUV lies), then a 5x5
    local grid that shrinks by half each iteration around the best feasible point.
    Returns ``(V, theta, cost)``; cost is ``inf`` if no feasible point was found.
    """
    s = np.linspace(0.0, 1.0, grid_v + 1)[1:]
    vs = v_lo + (v_hi - v_lo) * s * s
    ths = np.linspace(-PITCH_LIMIT, PITCH_LIMIT, grid_theta)
    V, TH = np.meshgrid(vs, ths, indexing="ij")
    cost = objective(V, TH)
    k = int(np.argmin(cost))
    best_v, best_th, best_c = float(V.flat[k]), float(TH.flat[k]), float(cost.flat[k])
    if not math.isfinite(best_c):
        return best_v, best_th, best_c
    # local spacing: the coarse grid's at the best point
    i = min(int(np.searchsorted(vs, best_v)), grid_v - 1)
    dv = max(vs[min(i + 1, grid_v - 1)] - vs[i], vs[i] - vs[max(i - 1, 0)], 1e-4)
    dth = ths[1] - ths[0]
    offsets = np.linspace(-1.0, 1.0, 5)
    for _ in range(iterations):
        cv = np.clip(best_v + dv * offsets, v_lo + 1e-9, v_hi)
        ct = np.clip(best_th + dth * offsets, -PITCH_LIMIT, PITCH_LIMIT)
        V, TH = np.meshgrid(cv, ct, indexing="ij")
        cost = objective(V, TH)
        k = int(np.argmin(cost))
        if cost.flat[k] <= best_c:
            best_v, best_th, best_c = float(V.flat[k]), float(TH.flat[k]), float(cost.flat[k])
        dv *= 0.5
        dth *= 0.5
    return best_v, best_th, best_c


def optimal_setpoints(v: Vehicle, d_xy: float, d_z: float, current_speed: float,
                      psi_cd: float) -> SteadySetpoints:
    """Eq. (9): ``u_r,s, w_r,s, theta_s = argmin E(u_r, w_r, theta, U_c, psi_cd)``.

    Subject to 9b (equal arrival times in the horizontal and vertical plane), 9c (``U_h > 0``)
    and the thruster limits on the steady-state thrusts of eq. 6.

    Parameters
    ----------
    v : Vehicle
    d_xy : float
        Horizontal distance to the target waypoint (m).
    d_z : float
        Depth to go, ``WP^z - z`` (m, positive = descend).
    current_speed : float
        Horizontal current magnitude ``U_c`` (m/s).
    psi_cd : float
        ``psi_c - psi_d``: current direction relative to the line to the waypoint (rad).

    Returns
    -------
    SteadySetpoints
        If 9b cannot be met within the thruster limits, the slope ``d_z / d_xy`` is halved
        until it can (``feasible=False``, ``slope_scale < 1``). If the current leaves no
        feasible speed at all, the best-effort setpoint is full surge with zero heave and
        pitch (``feasible=False``).
    """
    d_xy_eff = max(d_xy, 1e-3)
    v_lo, v_hi = _speed_domain(v, current_speed, psi_cd)
    scale = 1.0
    for _ in range(12):
        slope = scale * d_z / d_xy_eff

        def objective(V, TH, slope=slope):
            return _eq9_objective(v, V, TH, slope, current_speed, psi_cd)[0]

        if v_hi > v_lo:
            bv, bth, bc = _pattern_search(objective, v_lo, v_hi)
        else:
            bc = math.inf
        if math.isfinite(bc):
            _, u_r, w_r, u_h = _eq9_objective(v, np.array(bv), np.array(bth), slope,
                                              current_speed, psi_cd)
            return SteadySetpoints(float(u_r), float(w_r), bth, bv, float(u_h),
                                   bc * d_xy, feasible=scale == 1.0, slope_scale=scale)
        scale *= 0.5
    return best_effort_setpoints(v, current_speed, psi_cd, d_xy)


def best_effort_setpoints(v: Vehicle, current_speed: float, psi_cd: float,
                          d_xy: float) -> SteadySetpoints:
    """Setpoint when no feasible steady state exists: full surge, no heave, level (flagged)."""
    u_max = (2.0 * v.T_max) / v.X_u
    u_h = speed_towards_waypoint(u_max, current_speed, psi_cd)
    u_h = float(u_h) if np.isfinite(u_h) else -math.inf
    return SteadySetpoints(u_max, 0.0, 0.0, u_max, u_h, math.inf, feasible=False,
                           slope_scale=0.0)


def optimal_surge_setpoint(v: Vehicle, w_r: float, theta: float, d_xy: float,
                           current_speed: float, psi_cd: float,
                           grid: int = 48, iterations: int = 30) -> SteadySetpoints:
    """Eq. (13), benchmark: ``u_r,s = argmin_{u_r} E(u_r, w_r,s, theta_s, U_c, psi_cd)``, U_h > 0.

    ``w_r`` and ``theta`` are the benchmark's given setpoints (0 and the LOS pitch of eq. 12).
    The search is a grid over the feasible surge range followed by golden-section refinement
    inside the bracket of the best grid point.
    """
    d_xy_eff = max(d_xy, 1e-3)
    cth, sth = math.cos(theta), math.sin(theta)
    u_hi = 2.0 * v.T_max / v.X_u

    def cost(u):
        e = np.asarray(energy_estimate(v, u, w_r, theta, current_speed, psi_cd, d_xy_eff))
        thr = steady_state_thrusts(v, u, w_r, theta)
        ok = np.isfinite(e)
        for t in thr:
            ok &= np.abs(t) <= v.T_max
        return np.where(ok, e, np.inf)

    us = np.linspace(0.0, u_hi, grid + 1)[1:]
    cs = cost(us)
    k = int(np.argmin(cs))
    if not math.isfinite(cs[k]):
        return best_effort_setpoints(v, current_speed, psi_cd, d_xy)
    lo, hi = us[max(k - 1, 0)], us[min(k + 1, grid - 1)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    ca, cb = float(cost(a)), float(cost(b))
    for _ in range(iterations):
        if ca < cb:
            hi, b, cb = b, a, ca
            a = hi - g * (hi - lo)
            ca = float(cost(a))
        else:
            lo, a, ca = a, b, cb
            b = lo + g * (hi - lo)
            cb = float(cost(b))
    u_best, c_best = (a, ca) if ca < cb else (b, cb)
    if c_best > cs[k]:
        u_best, c_best = float(us[k]), float(cs[k])
    v_uw = cth * u_best + sth * w_r
    u_h = float(speed_towards_waypoint(v_uw, current_speed, psi_cd))
    return SteadySetpoints(float(u_best), float(w_r), float(theta), float(v_uw), u_h,
                           float(c_best) * d_xy / d_xy_eff)
