"""Stage 1: steady-state thrusts and power (eqs. 5-7), U_h (eq. 8), E (8b), eqs. 9 and 13.

Hand values use the DROP-Sphere numbers (see tests/test_vehicle.py's header):
``B - W = 1.47 N``, ``m11 - m33 = 30.42 - 40.42 = -10 kg``, ``BG_z = 2.17048048 N m``,
``l_1 = 0.279 m``, ``alpha = 0.4052 W/N^2``, ``X_u = 15``, ``Z_w = 10``, ``T_max = 7.86 N``.

The brute-force references below compute the steady thrusts from the test's own derivation of
eq. 1b at equilibrium (:func:`_thrusts_from_plant_balance`, itself checked against the plant),
not with the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvpf import setpoints
from auvpf.setpoints import (
    STABLE_SPEED_FRACTION,
    SteadySetpoints,
    energy_estimate,
    optimal_setpoints,
    optimal_surge_setpoint,
    speed_towards_waypoint,
    steady_state_power,
    steady_state_thrusts,
)
from auvpf.vehicle import default_vehicle, relative_acceleration, thrust_allocation_matrix

# The hand-derived numbers below use docs/vehicle_parameters.md's assumed Z_w = 10 and M_q = 10
# (the shipped defaults were fitted to 15 and 5, see README); every other value is the shipped
# default.
V = default_vehicle().with_values(Z_w=10.0, M_q=10.0)
STRONG = math.hypot(0.0841, -0.1718)  # 0.19128 m/s, Table I's strongest current
#: The optimiser searches |theta| <= 60 deg only (setpoints.PITCH_LIMIT, "the steady model is
#: not meant for steeper attitudes"); eq. 9 itself has no pitch bound. Optimality is checked
#: within that range.
PITCH_LIMIT = getattr(setpoints, "PITCH_LIMIT", math.radians(60.0))


def _thrusts_from_plant_balance(u, w, th):
    """Equilibrium of eq. 1b at nu_r = [u, 0, w, 0, 0, 0], eta = [.., 0, th, ..], by hand.

    Surge: T1 + T2 = X_u u + (W - B) sin th; heave: T3 + T4 = Z_w w - (W - B) cos th;
    pitch (Munk term of C_A, restoring moment): l_1 (T3 - T4) = (m11 - m33) u w + BG_z sin th
    (x_g = x_b = 0); yaw: T1 = T2.
    """
    s, c = np.sin(th), np.cos(th)
    surge = 15.0 * u - 1.47 * s
    heave = 10.0 * w + 1.47 * c
    diff = (-10.0 * u * w + 2.17048048 * s) / 0.279
    return 0.5 * surge, 0.5 * surge, 0.5 * (heave + diff), 0.5 * (heave - diff)


def _u_h(v_uw, uc, psi_cd):
    """Eq. 8 by hand, NaN where the square root is undefined."""
    rad = np.asarray(v_uw, dtype=float) ** 2 - (uc * math.sin(psi_cd)) ** 2
    with np.errstate(invalid="ignore"):
        return np.where(rad >= 0.0, np.sqrt(np.abs(rad)), np.nan) + uc * math.cos(psi_cd)


def _on_manifold(v_uw, th, d_xy, d_z, uc, psi_cd):
    """(u_r, w_r, U_h) on the 9b manifold: z_dot = d_z U_h / d_xy, V_uw given.

    Inverting V_uw = c u + s w, z_dot = -s u + c w (a rotation by th):
    u = c V_uw - s z_dot, w = s V_uw + c z_dot.
    """
    u_h = _u_h(v_uw, uc, psi_cd)
    z_dot = d_z * u_h / d_xy
    c, s = np.cos(th), np.sin(th)
    return c * v_uw - s * z_dot, s * v_uw + c * z_dot, u_h


def _feasible_energy(u, w, th, u_h, d_xy):
    thr = _thrusts_from_plant_balance(u, w, th)
    ok = np.isfinite(u_h) & (u_h > 1e-6)
    power = 0.0
    for t in thr:
        ok &= np.abs(t) <= V.T_max
        power = power + 0.4052 * t * t
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ok, power * d_xy / np.where(ok, u_h, 1.0), np.inf)


def _brute_force_eq9(d_xy, d_z, uc, psi_cd, n_v=240, n_th=121):
    vs = np.linspace(1e-4, 1.6, n_v)
    ths = np.linspace(-PITCH_LIMIT, PITCH_LIMIT, n_th)
    VV, TH = np.meshgrid(vs, ths, indexing="ij")
    u, w, u_h = _on_manifold(VV, TH, d_xy, d_z, uc, psi_cd)
    e = _feasible_energy(u, w, TH, u_h, d_xy)
    # eq. 9's directional-stability bound on the relative surge (STABLE_SPEED_FRACTION)
    e = np.where(u <= STABLE_SPEED_FRACTION * V.directional_stability_speed, e, np.inf)
    return float(np.min(e))


def _check_eq9_constraints(r: SteadySetpoints, d_xy, d_z, uc, psi_cd):
    s, c = math.sin(r.theta), math.cos(r.theta)
    # V_uw and U_h as reported are those of the returned (u_r, w_r, theta)
    assert r.v_uw == pytest.approx(c * r.u_r + s * r.w_r, rel=1e-9, abs=1e-12)
    assert r.u_h == pytest.approx(float(_u_h(r.v_uw, uc, psi_cd)), rel=1e-9, abs=1e-12)
    # 9b: d_xy / U_h == d_z / z_dot, written as d_z U_h == z_dot d_xy (also for d_z = 0)
    z_dot = -s * r.u_r + c * r.w_r
    assert z_dot * d_xy == pytest.approx(d_z * r.u_h, rel=1e-8, abs=1e-10)
    # 9c
    assert r.u_h > 0.0
    # thruster limits on the steady thrusts
    for t in _thrusts_from_plant_balance(r.u_r, r.w_r, r.theta):
        assert abs(t) <= V.T_max + 1e-9
    # the directional-stability bound
    assert r.u_r <= STABLE_SPEED_FRACTION * V.directional_stability_speed + 1e-12
    # reported energy is E of eq. 8b at the returned setpoint
    e = energy_estimate(V, r.u_r, r.w_r, r.theta, uc, psi_cd, d_xy)
    assert r.energy == pytest.approx(e, rel=1e-9)


# ---------------------------------------------------------------------- eqs. 5-7
def test_own_balance_holds_the_plant():
    # guard for the brute-force references: the test's hand balance is an equilibrium
    for u, w, th in [(0.2, 0.1, 0.3), (0.05, -0.2, -0.5), (0.4, 0.3, 0.9)]:
        T = np.array(_thrusts_from_plant_balance(u, w, th))
        acc = relative_acceleration(V, np.array([0, 0, 0, 0, th, 0.0]),
                                    np.array([u, 0, w, 0, 0, 0.0]),
                                    thrust_allocation_matrix(V) @ T)
        np.testing.assert_allclose(acc, 0.0, atol=1e-9)


def test_steady_state_thrusts_hand_values():
    # level cruise u_r = 0.2: T1 = T2 = 15 * 0.2 / 2 = 1.5; T3 = T4 = (B - W) / 2 = 0.735
    np.testing.assert_allclose(steady_state_thrusts(V, 0.2, 0.0, 0.0), [1.5, 1.5, 0.735, 0.735],
                               atol=1e-12)
    # hover pitched 0.2 rad: T1 = T2 = -1.47 sin(0.2) / 2 = -0.14602196;
    # (T3 + T4) / 2 = 1.47 cos(0.2) / 2 = 0.72034893;
    # (T3 - T4) / 2 = BG_z sin(0.2) / (2 l_1) = 0.43120790 / 0.558 = 0.77277402
    np.testing.assert_allclose(steady_state_thrusts(V, 0.0, 0.0, 0.2),
                               [-0.14602196, -0.14602196, 1.49312296, -0.05242509], atol=1e-7)
    # Munk moment at u_r = 0.3, w_r = 0.1, level: (m11 - m33) u w = -0.3 N m;
    # (T3 + T4) / 2 = (10 * 0.1 + 1.47) / 2 = 1.235; (T3 - T4) / 2 = -0.3 / 0.558 = -0.5376344
    np.testing.assert_allclose(steady_state_thrusts(V, 0.3, 0.1, 0.0),
                               [2.25, 2.25, 0.6973656, 1.7726344], atol=1e-7)


def test_steady_state_thrusts_broadcast():
    t = steady_state_thrusts(V, np.array([0.2, 0.0]), 0.0, np.array([0.0, 0.2]))
    assert all(np.shape(ti) == (2,) for ti in t)
    np.testing.assert_allclose([ti[0] for ti in t], [1.5, 1.5, 0.735, 0.735], atol=1e-12)
    np.testing.assert_allclose(t[2][1], 1.49312296, atol=1e-7)


def test_steady_state_power_hand_value():
    # eq. 7 at level u_r = 0.2: 0.4052 (2 * 1.5^2 + 2 * 0.735^2) = 0.4052 * 5.58045 = 2.26119834 W
    assert steady_state_power(V, 0.2, 0.0, 0.0) == pytest.approx(2.26119834, rel=1e-9)
    # hover: c = 0.4052 * 2 * 0.735^2 = 0.43779834 W
    assert steady_state_power(V, 0.0, 0.0, 0.0) == pytest.approx(0.43779834, rel=1e-9)


# ---------------------------------------------------------------------- eq. 8
def test_speed_towards_waypoint_hand_values():
    # U_c = 0.5 at psi_cd = atan2(3, 4): V_c^a = 0.4, V_c^p = 0.3.
    # V_uw = 0.5: sqrt(0.25 - 0.09) + 0.4 = 0.4 + 0.4 = 0.8
    psi = math.atan2(3.0, 4.0)
    assert speed_towards_waypoint(0.5, 0.5, psi) == pytest.approx(0.8)
    # head current of the same geometry (V_c^a = -0.4): 0.4 - 0.4 = 0
    assert speed_towards_waypoint(0.5, 0.5, math.pi - psi) == pytest.approx(0.0, abs=1e-12)
    # no current: U_h = V_uw; pure cross current 0.1 at V_uw = 0.3: sqrt(0.08) = 0.28284271
    assert speed_towards_waypoint(0.3, 0.0, 1.0) == pytest.approx(0.3)
    assert speed_towards_waypoint(0.3, 0.1, math.pi / 2) == pytest.approx(math.sqrt(0.08))
    # following / opposing current: 0.3 +- 0.1
    assert speed_towards_waypoint(0.3, 0.1, 0.0) == pytest.approx(0.4)
    assert speed_towards_waypoint(0.3, 0.1, math.pi) == pytest.approx(0.2)


def test_speed_towards_waypoint_nan_where_undefined():
    # V_uw = 0.2 < |V_c^p| = 0.3: no heading holds the line
    assert math.isnan(speed_towards_waypoint(0.2, 0.5, math.atan2(3.0, 4.0)))
    out = speed_towards_waypoint(np.array([0.2, 0.5, 1.0]), 0.5, math.atan2(3.0, 4.0))
    assert out.shape == (3,)
    assert math.isnan(out[0])
    np.testing.assert_allclose(out[1:], [0.8, math.sqrt(0.91) + 0.4])


def test_energy_estimate_hand_values():
    # E = P d / U_h = 2.26119834 * 10 / 0.2 = 113.059917 J
    assert energy_estimate(V, 0.2, 0.0, 0.0, 0.0, 0.0, 10.0) == pytest.approx(113.059917)
    # following current 0.1: U_h = 0.3, E = 2.26119834 * 10 / 0.3 = 75.373278 J
    assert energy_estimate(V, 0.2, 0.0, 0.0, 0.1, 0.0, 10.0) == pytest.approx(75.373278)
    # opposing current 0.3 > 0.2: U_h = -0.1, the waypoint is never reached
    assert energy_estimate(V, 0.2, 0.0, 0.0, 0.3, math.pi, 10.0) == math.inf
    # cross current 0.3 > V_uw: undefined
    assert math.isnan(energy_estimate(V, 0.2, 0.0, 0.0, 0.3, math.pi / 2, 10.0))


# ---------------------------------------------------------------------- eq. 9
@pytest.mark.parametrize("d_xy, d_z, uc, psi_cd", [
    (30.0, 10.0, 0.0, 0.0), (30.0, 0.0, STRONG, 2.0), (10.0, -6.0, STRONG, -1.0),
    (14.0, 3.0, 0.1, math.pi), (5.0, 2.0, 0.105, 0.7),
    # head current on a level leg: the optimum lies on the optimiser's 60 deg pitch bound
    (30.0, 0.0, STRONG, math.pi)])
def test_optimal_setpoints_constraints_and_local_minimum(d_xy, d_z, uc, psi_cd):
    r = optimal_setpoints(V, d_xy, d_z, uc, psi_cd)
    assert r.feasible and r.slope_scale == 1.0
    _check_eq9_constraints(r, d_xy, d_z, uc, psi_cd)
    # local minimum along the 9b manifold (parametrised by V_uw and theta): no feasible
    # neighbour (within the optimiser's pitch range) has a lower E
    e_best = r.energy
    for step in (1e-4, 1e-3, 1e-2):
        for dv in (-step, 0.0, step):
            for dth in (-step, 0.0, step):
                v_uw, th = r.v_uw + dv, r.theta + dth
                if abs(th) > PITCH_LIMIT:
                    continue
                u, w, u_h = _on_manifold(v_uw, th, d_xy, d_z, uc, psi_cd)
                e = float(_feasible_energy(u, w, th, u_h, d_xy))
                if math.isfinite(e):
                    assert e >= e_best * (1.0 - 1e-9), (dv, dth, e, e_best)


def test_optimal_speed_on_a_level_leg_without_current():
    # d_z = 0, U_c = 0, theta = 0: u_r = V, w_r = 0, T1 = T2 = X_u V / 2,
    # T3 = T4 = (B - W) / 2, so P = alpha X_u^2 V^2 / 2 + c with the hover power
    # c = alpha (B - W)^2 / 2 = 0.43779834 W. E / d = P / V is least at
    # V* = sqrt(2 c / (alpha X_u^2)) = (B - W) / X_u = 1.47 / 15 = 0.098 m/s, where
    # E / d = alpha X_u (B - W) = 0.4052 * 15 * 1.47 = 8.93466 J/m.
    # Pitch correction: dP/dtheta at theta = 0 is alpha (B - W) V (Z_w - X_u) < 0 and
    # d2P/dtheta2 ~ alpha * 54 (dominated by (BG_z / l_1)^2 = 60.5), so theta* ~ 0.72 / 54
    # = 0.013 rad and E drops by ~0.2 %; V* moves by less than 1 %.
    r = optimal_setpoints(V, 30.0, 0.0, 0.0, 0.0)
    assert r.feasible
    assert r.v_uw == pytest.approx(0.098, rel=0.01)
    assert r.u_h == pytest.approx(r.v_uw)
    assert 0.0 < r.theta < math.radians(1.5)
    assert 0.99 * 8.93466 <= r.energy / 30.0 <= 8.93466 * (1 + 1e-9)
    assert r.energy / 30.0 < 8.93466 * 0.999  # the pitch correction is used, ~0.2 %
    _check_eq9_constraints(r, 30.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("d_xy, d_z", [(30.0, 10.0), (10.0, -6.0), (20.0, 0.0), (4.0, 3.0)])
def test_optimal_setpoints_feasible_in_strong_current_all_directions(d_xy, d_z):
    for psi_cd in np.linspace(-math.pi, math.pi, 25):
        r = optimal_setpoints(V, d_xy, d_z, STRONG, float(psi_cd))
        values = [r.u_r, r.w_r, r.theta, r.v_uw, r.u_h, r.energy]
        assert all(math.isfinite(x) for x in values), (psi_cd, r)
        assert r.feasible, (psi_cd, r)
        _check_eq9_constraints(r, d_xy, d_z, STRONG, float(psi_cd))


def test_optimal_setpoints_relaxes_an_impossible_slope():
    # Following current 0.4 m/s: U_h >= 0.4, so d_z / d_xy = 20 needs z_dot >= 8 m/s, far
    # beyond (2 T_max + 1.47) / Z_w ~ 1.7 m/s: 9b is relaxed (flagged), values stay finite.
    r = optimal_setpoints(V, 1.0, 20.0, 0.4, 0.0)
    assert not r.feasible
    assert r.slope_scale < 1.0
    assert all(math.isfinite(x) for x in (r.u_r, r.w_r, r.theta))
    if r.slope_scale > 0.0:
        _check_eq9_constraints(r, 1.0, 20.0 * r.slope_scale, 0.4, 0.0)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(d_xy=st.floats(1.0, 60.0), d_z=st.floats(-12.0, 12.0),
       uc=st.floats(0.0, 0.4999), psi_cd=st.floats(-math.pi, math.pi))
def test_optimal_setpoints_property(d_xy, d_z, uc, psi_cd):
    r = optimal_setpoints(V, d_xy, d_z, uc, psi_cd)
    assert all(math.isfinite(x) for x in (r.u_r, r.w_r, r.theta, r.v_uw))
    brute = _brute_force_eq9(d_xy, d_z, uc, psi_cd)
    if math.isfinite(brute):
        # a feasible point exists (found on a grid): the optimiser must find one too, and be
        # at least as good as the grid up to 0.1 %
        assert r.feasible, (r, brute)
        assert r.energy <= brute * (1.0 + 1e-3), (r, brute)
    if r.feasible:
        _check_eq9_constraints(r, d_xy, d_z, uc, psi_cd)
    else:
        assert r.slope_scale < 1.0


# ---------------------------------------------------------------------- eq. 13
def test_optimal_surge_setpoint_hand_value():
    # w_r = 0, theta = 0, no current: E(u) = (alpha X_u^2 u^2 / 2 + c) d / u, minimum at
    # u = (B - W) / X_u = 0.098 m/s with E = alpha X_u (B - W) d = 8.93466 * 10 J.
    r = optimal_surge_setpoint(V, 0.0, 0.0, 10.0, 0.0, 0.0)
    assert r.u_r == pytest.approx(0.098, abs=1e-5)
    assert r.energy == pytest.approx(89.3466, rel=1e-8)
    assert r.w_r == 0.0 and r.theta == 0.0


@pytest.mark.parametrize("w_r, theta, d_xy, uc, psi_cd", [
    (0.0, -math.atan(1 / 3), 30.0, 0.105, 1.0), (0.0, 0.2, 20.0, STRONG, 2.5),
    (0.0, -0.5, 15.0, STRONG, math.pi / 2), (0.0, 0.1, 8.0, 0.3, math.pi),
    (0.0, 0.0, 12.0, STRONG, 0.0)])
def test_optimal_surge_setpoint_matches_dense_grid(w_r, theta, d_xy, uc, psi_cd):
    r = optimal_surge_setpoint(V, w_r, theta, d_xy, uc, psi_cd)
    us = np.linspace(1e-5, 2 * V.T_max / V.X_u, 200_001)
    u_h = _u_h(math.cos(theta) * us + math.sin(theta) * w_r, uc, psi_cd)
    e = _feasible_energy(us, w_r, theta, u_h, d_xy)
    k = int(np.argmin(e))
    assert math.isfinite(e[k])
    assert r.energy <= e[k] * (1.0 + 1e-9)
    assert r.energy == pytest.approx(energy_estimate(V, r.u_r, w_r, theta, uc, psi_cd, d_xy),
                                     rel=1e-9)
    assert r.u_r == pytest.approx(us[k], abs=1e-3)
    assert r.u_h > 0.0
    for t in _thrusts_from_plant_balance(r.u_r, w_r, theta):
        assert abs(t) <= V.T_max + 1e-9


# ---------------------------------------------------------------------- hotel load
def _closed_form_level_speed(v, hotel_W):
    """argmin_u (P_surge(u) + P_heave + P_hotel) / u on a level path with no current.

    Level, w_r = 0: T1 = T2 = X_u u / 2 and T3 = T4 = (B - W) / 2 (x_g W = x_b B), so
    P = alpha X_u^2 u^2 / 2 + alpha (W - B)^2 / 2, and d/du (P + P_hotel) / u = 0 gives
    u* = sqrt((alpha (W - B)^2 / 2 + P_hotel) / (alpha X_u^2 / 2)).
    """
    a = v.alpha
    return math.sqrt((a * (v.W - v.B) ** 2 / 2.0 + hotel_W) / (a * v.X_u ** 2 / 2.0))


@pytest.mark.parametrize("hotel_W", [0.0, 2.0, 5.0])
def test_hotel_load_optimum_matches_the_closed_form(hotel_W):
    v = default_vehicle().with_values(hotel_load_W=hotel_W)
    sp = optimal_setpoints(v, 30.0, 0.0, 0.0, 0.0)
    expected = _closed_form_level_speed(v, hotel_W)
    assert sp.u_r == pytest.approx(expected, rel=0.01)
    assert abs(sp.theta) < 1e-3 and abs(sp.w_r) < 1e-3
    # hand value for 5 W: sqrt((0.4052 * 1.47^2 / 2 + 5) / (0.4052 * 15^2 / 2)) = 0.3454 m/s
    if hotel_W == 5.0:
        assert expected == pytest.approx(0.3454, abs=1e-4)


def test_hotel_load_enters_the_energy_estimate():
    v0, v20 = default_vehicle(), default_vehicle().with_values(hotel_load_W=20.0)
    e0 = energy_estimate(v0, 0.3, 0.0, 0.0, 0.0, 0.0, 30.0)
    e20 = energy_estimate(v20, 0.3, 0.0, 0.0, 0.0, 0.0, 30.0)
    assert e20 - e0 == pytest.approx(20.0 * 30.0 / 0.3)  # P_hotel d / U_h


def test_directional_stability_bound_of_the_optimum():
    # DROP-Sphere: sqrt(Y_v N_r / (m11 (m22 - m11))) = sqrt(100 / (30.42 * 10)) = 0.5734 m/s
    v = default_vehicle().with_values(hotel_load_W=20.0)
    assert v.directional_stability_speed == pytest.approx(0.57335, abs=1e-4)
    sp = optimal_setpoints(v, 30.0, 0.0, 0.0, 0.0)
    # the unbounded optimum is 0.6696 m/s: the setpoint stops at 0.9 x 0.5734
    assert _closed_form_level_speed(v, 20.0) == pytest.approx(0.6696, abs=1e-4)
    assert sp.u_r == pytest.approx(0.9 * v.directional_stability_speed, rel=1e-3)
