"""Tests of the 6-DOF plant (eqs. 1-3) and of the vehicle parameter files.

Expected numbers are derived by hand from the DROP-Sphere table (docs/vehicle_parameters.md);
each derivation is written next to the assertion. Frequently used hand values:

* ``B - W = 201.586 - 200.116 = 1.47 N`` (positively buoyant);
* ``m11 = m - X_udot = 20.42 + 10 = 30.42 kg``, ``m22 = m33 = 20.42 + 20 = 40.42 kg``;
* ``I_x - K_pdot = 0.12052 + 0.1 = 0.22052``, ``I_y - M_qdot = 2.943099``,
  ``I_z - N_rdot = 3.006087`` (kg m^2);
* ``m z_g = 20.42 * 0.00178 = 0.0363476 kg m``;
* ``BG_z = z_g W - z_b B = 0.00178 * 200.116 + 0.009 * 201.586
  = 0.35620648 + 1.814274 = 2.17048048 N m``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf.fossen import Rzyx, Smtrx, Tzyx, eulerang, gvect, m2c, sat, ssa
from auvpf.inputs import InputError
from auvpf.setpoints import steady_state_thrusts
from auvpf.vehicle import (
    GRAVITY_MPS2,
    damping_matrix,
    default_vehicle,
    free_ascent_speed,
    load_vehicle,
    mass_matrix,
    relative_acceleration,
    state_derivative,
    thrust_allocation_matrix,
    thruster_power,
    vehicle_from_mapping,
)

# The hand-derived numbers below use docs/vehicle_parameters.md's assumed Z_w = 10 and M_q = 10
# (the shipped defaults were fitted to 15 and 5, see README); every other value is the shipped
# default.
V = default_vehicle().with_values(Z_w=10.0, M_q=10.0)


def restoring(eta):
    """Fossen's g(eta) of ``V`` (eq. 4.6) at the attitude of ``eta``."""
    return gvect(V.W, V.B, float(eta[4]), float(eta[3]), V.r_g, V.r_b)
M11, M22, M33 = 30.42, 40.42, 40.42
MZG = 0.0363476
BG_Z = 2.17048048


def _state(eta=(0, 0, 0, 0, 0, 0), nu=(0, 0, 0, 0, 0, 0)) -> np.ndarray:
    return np.array([*eta, *nu], dtype=float)


# ---------------------------------------------------------------------- parameters
def test_default_vehicle_is_the_drop_sphere_table():
    shipped = default_vehicle()
    # The two fitted values (README, "Parameter fit"); the rest is the table of
    # docs/vehicle_parameters.md.
    assert shipped.Z_w == 15.0 and shipped.M_q == 5.0
    assert shipped.with_values(Z_w=10.0, M_q=10.0) == V
    assert shipped.name == "DROP-Sphere" and V.name == "DROP-Sphere (modified)"
    table = {"m": 20.42, "W": 200.116, "B": 201.586, "I_x": 0.12052, "I_y": 0.943099,
             "I_z": 1.006087, "x_g": 0.0, "y_g": 0.0, "z_g": 0.00178, "x_b": 0.0, "y_b": 0.0,
             "z_b": -0.009, "X_udot": -10.0, "Y_vdot": -20.0, "Z_wdot": -20.0, "K_pdot": -0.1,
             "M_qdot": -2.0, "N_rdot": -2.0, "X_u": 15.0, "Y_v": 10.0, "Z_w": 10.0,
             "K_p": 10.0, "M_q": 10.0, "N_r": 10.0, "l_1": 0.279, "l_2": 0.1694,
             "T_max": 7.86, "alpha": 0.4052}
    for key, value in table.items():
        assert getattr(V, key) == pytest.approx(value, abs=1e-12), key
    assert V.B - V.W == pytest.approx(1.47, abs=1e-9)


# ---------------------------------------------------------------------- eq. 2: allocation
def test_allocation_is_sum_of_r_cross_f_for_the_documented_geometry():
    # vehicle.py's docstring: T1 port (y = -l_2) and T2 starboard (y = +l_2) thrust along +x_b;
    # T3 at x = -l_1 and T4 at x = +l_1 thrust along +z_b (down).
    l1, l2 = V.l_1, V.l_2
    positions = [np.array([0.0, -l2, 0.0]), np.array([0.0, l2, 0.0]),
                 np.array([-l1, 0.0, 0.0]), np.array([l1, 0.0, 0.0])]
    directions = [np.array([1.0, 0.0, 0.0])] * 2 + [np.array([0.0, 0.0, 1.0])] * 2
    rng = np.random.default_rng(0)
    B = thrust_allocation_matrix(V)
    assert B.shape == (6, 4)
    for _ in range(5):
        T = rng.uniform(-V.T_max, V.T_max, 4)
        force = sum(t * d for t, d in zip(T, directions, strict=True))
        moment = sum(np.cross(r, t * d) for r, t, d in zip(positions, T, directions, strict=True))
        np.testing.assert_allclose(B @ T, np.concatenate((force, moment)), atol=1e-12)


def test_allocation_hand_values_eq2():
    # T = [1, 2, 3, 4] N: tau = [1+2, 0, 3+4, 0, l_1 (3-4), l_2 (1-2)]
    #                         = [3, 0, 7, 0, -0.279, -0.1694]
    np.testing.assert_allclose(thrust_allocation_matrix(V) @ np.array([1.0, 2.0, 3.0, 4.0]),
                               [3.0, 0.0, 7.0, 0.0, -0.279, -0.1694], atol=1e-12)


def test_pitch_moment_sign_convention_t3_minus_t4_is_nose_up():
    # Convention (vehicle.py): T3 acts at x = -l_1, so T3 > T4 pushes the tail down: nose up,
    # q_dot > 0. At rest, level, with T = [0, 0, 1, -1]: tau_5 = 2 l_1 = 0.558 N m and the
    # heave force is zero, so q_dot ~ 0.558 / (I_y - M_qdot) = 0.558 / 2.943099 = 0.1896 rad/s^2.
    acc = relative_acceleration(V, np.zeros(6), np.zeros(6),
                                thrust_allocation_matrix(V) @ np.array([0.0, 0.0, 1.0, -1.0]))
    assert acc[4] == pytest.approx(0.558 / 2.943099, rel=1e-3)


# ---------------------------------------------------------------------- kinematics
def test_smtrx_hand_value():
    # [1, 2, 3] x [4, 5, 6] = [2*6 - 3*5, 3*4 - 1*6, 1*5 - 2*4] = [-3, 6, -3]
    S = Smtrx(np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(S @ np.array([4.0, 5.0, 6.0]), [-3.0, 6.0, -3.0], atol=1e-15)
    np.testing.assert_allclose(S, -S.T, atol=0)


def test_rzyx_hand_cases_and_orthonormal():
    # yaw 90 deg: body x (forward) points east
    np.testing.assert_allclose(Rzyx(0.0, 0.0, math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # pitch 30 deg nose up: body x = [cos 30, 0, -sin 30] (up is -z in NED)
    np.testing.assert_allclose(Rzyx(0.0, math.radians(30), 0.0) @ [1, 0, 0],
                               [math.sqrt(3) / 2, 0.0, -0.5], atol=1e-15)
    # roll 90 deg to starboard: body y (starboard) points down
    np.testing.assert_allclose(Rzyx(math.pi / 2, 0.0, 0.0) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    R = Rzyx(0.3, -0.4, 2.0)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


def test_tzyx_hand_values():
    np.testing.assert_allclose(Tzyx(0.0, 0.0), np.eye(3), atol=1e-15)
    # phi = 0, theta = 45 deg: tan = 1, 1/cos = sqrt(2)
    expected = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 0.0, math.sqrt(2.0)]])
    np.testing.assert_allclose(Tzyx(0.0, math.pi / 4), expected, atol=1e-14)


def test_eulerang_is_block_diagonal():
    eta = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    J = eulerang(*eta[3:6])
    np.testing.assert_allclose(J[0:3, 0:3], Rzyx(0.1, 0.2, 0.3), atol=1e-15)
    np.testing.assert_allclose(J[3:6, 3:6], Tzyx(0.1, 0.2), atol=1e-15)
    assert not J[0:3, 3:6].any() and not J[3:6, 0:3].any()


def test_ssa_wraps_to_minus_pi_pi():
    assert ssa(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert ssa(-3 * math.pi / 2) == pytest.approx(math.pi / 2)
    assert ssa(0.5) == pytest.approx(0.5)
    assert ssa(math.pi) == pytest.approx(-math.pi)  # [-pi, pi): +pi maps to -pi
    assert ssa(4 * math.pi + 0.1) == pytest.approx(0.1)
    np.testing.assert_allclose(ssa(np.array([2 * math.pi, -0.25])), [0.0, -0.25], atol=1e-12)


def test_state_derivative_kinematics_hand_values():
    # Heading east (psi = 90 deg), u_r = 1 m/s, current [0.1, 0.2, 0]: x_dot = 0 + 0.1,
    # y_dot = 1 + 0.2. Rates at theta = 45 deg, phi = 0, r = 1: phi_dot = tan(45) r = 1,
    # psi_dot = r / cos(45) = sqrt(2).
    x = _state((0, 0, 0, 0, math.pi / 4, math.pi / 2), (1.0, 0, 0, 0, 0, 1.0))
    d = state_derivative(V, x, np.zeros(4), np.array([0.1, 0.2, 0.0]))
    c45 = math.cos(math.pi / 4)
    # body x at pitch 45 heading east: [0, cos 45, -sin 45]
    np.testing.assert_allclose(d[0:3], [0.1, c45 + 0.2, -c45], atol=1e-12)
    np.testing.assert_allclose(d[3:6], [1.0, 0.0, math.sqrt(2.0)], atol=1e-12)


# ---------------------------------------------------------------------- kinetics
def test_mass_matrix_hand_entries():
    M = mass_matrix(V)
    np.testing.assert_allclose(np.diag(M), [M11, M22, M33, 0.22052, 2.943099, 3.006087],
                               atol=1e-12)
    # -m S(r_g) with r_g = [0, 0, z_g]: M[0,4] = m z_g, M[1,3] = -m z_g (and the transposes)
    assert M[0, 4] == pytest.approx(MZG, abs=1e-12)
    assert M[4, 0] == pytest.approx(MZG, abs=1e-12)
    assert M[1, 3] == pytest.approx(-MZG, abs=1e-12)
    assert M[3, 1] == pytest.approx(-MZG, abs=1e-12)
    np.testing.assert_allclose(M, M.T, atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_m2c_hand_value_horizontal_motion():
    # nu = [u, v, 0, 0, 0, r] = [0.3, 0.1, 0, 0, 0, 0.2]. With [d1; d2] = M nu:
    #   d1 = [m11 u, m22 v, 0] = [9.126, 4.042, 0]
    #   d2 = [-m z_g v, m z_g u, (I_z - N_rdot) r] = [-0.00363476, 0.01090428, 0.6012174]
    # C nu = [-(d1 x nu2), -(d1 x nu1) - (d2 x nu2)] (Fossen 3.46), nu1 = [u, v, 0],
    # nu2 = [0, 0, r]:
    #   d1 x nu2 = [4.042 * 0.2, -9.126 * 0.2, 0] = [0.8084, -1.8252, 0]
    #   d1 x nu1 = [0, 0, 9.126 * 0.1 - 4.042 * 0.3] = [0, 0, -0.3]
    #   d2 x nu2 = [0.01090428 * 0.2, 0.00363476 * 0.2, 0] = [0.002180856, 0.000726952, 0]
    # so C nu = [-0.8084, 1.8252, 0, -0.002180856, -0.000726952, 0.3];
    # the last is the Munk yaw moment (m22 - m11) u v = 10 * 0.03.
    nu = np.array([0.3, 0.1, 0.0, 0.0, 0.0, 0.2])
    C = m2c(mass_matrix(V), nu)
    np.testing.assert_allclose(C @ nu, [-0.8084, 1.8252, 0.0, -0.002180856, -0.000726952, 0.3],
                               atol=1e-9)


def test_m2c_munk_pitch_moment_and_skew_symmetry():
    # nu = [u, 0, w, 0, 0, 0]: d1 = [m11 u, 0, m33 w], (C nu)_5 = -(d1 x nu1)_y
    #   = -(m33 w u - m11 u w) = (m11 - m33) u w = -10 * 0.3 * 0.1 = -0.3 N m.
    nu = np.array([0.3, 0.0, 0.1, 0.0, 0.0, 0.0])
    C = m2c(mass_matrix(V), nu)
    assert (C @ nu)[4] == pytest.approx(-0.3, abs=1e-12)
    # C(nu) is skew-symmetric for a symmetric M: no power, nu' C nu = 0
    rng = np.random.default_rng(1)
    for _ in range(5):
        nu = rng.normal(size=6)
        C = m2c(mass_matrix(V), nu)
        np.testing.assert_allclose(C, -C.T, atol=1e-12)


def test_damping_matrix_is_diagonal_linear_damping():
    np.testing.assert_allclose(damping_matrix(V), np.diag([15.0, 10, 10, 10, 10, 10]), atol=0)


def test_gvect_hand_values():
    # level: g = [0, 0, -(W - B), 0, 0, 0] = [0, 0, 1.47, 0, 0, 0] (net upward force on LHS)
    np.testing.assert_allclose(restoring(np.zeros(6)), [0, 0, 1.47, 0, 0, 0], atol=1e-9)
    # theta = 30 deg: X = (W - B) sin 30 = -0.735, Z = 1.47 cos 30 = 1.273057,
    # M = BG_z sin 30 = 1.08524024 (restoring: on the LHS, so a nose-up pitch is pushed down)
    g = restoring(np.array([0, 0, 0, 0, math.radians(30), 0]))
    np.testing.assert_allclose(g, [-0.735, 0, 1.47 * math.sqrt(3) / 2, 0, BG_Z / 2, 0],
                               atol=1e-9)
    # phi = 30 deg: Y = -(W - B) sin 30 = 0.735, Z = 1.273057, K = BG_z sin 30
    g = restoring(np.array([0, 0, 0, math.radians(30), 0, 0]))
    np.testing.assert_allclose(g, [0, 0.735, 1.47 * math.sqrt(3) / 2, BG_Z / 2, 0, 0],
                               atol=1e-9)


def test_thruster_power_and_saturation_hand_values():
    # alpha T^2 with alpha = 0.4052: 1 -> 0.4052, -2 -> 1.6208, 7.86 -> 0.4052 * 61.7796
    np.testing.assert_allclose(thruster_power(V, [1.0, -2.0, 0.0, 7.86]),
                               [0.4052, 1.6208, 0.0, 25.03309392], atol=1e-9)
    np.testing.assert_allclose(sat(np.array([10.0, -10.0, 3.0, -7.86]), V.T_max),
                               [7.86, -7.86, 3.0, -7.86])
    x = np.linspace(-20.0, 20.0, 41)
    np.testing.assert_array_equal(sat(x, 7.86), np.clip(x, -7.86, 7.86))


def test_relative_acceleration_matches_dense_form_of_eq1b():
    # The compiled plant against the textbook matrix form m_t^-1 (tau - C nu - D nu - g).
    rng = np.random.default_rng(2)
    M = mass_matrix(V)
    D = damping_matrix(V)
    for _ in range(10):
        eta = np.concatenate((rng.normal(size=3), rng.uniform(-0.6, 0.6, 3)))
        nu = rng.normal(scale=0.3, size=6)
        tau = rng.normal(size=6)
        expected = np.linalg.solve(M, tau - m2c(M, nu) @ nu - D @ nu - restoring(eta))
        np.testing.assert_allclose(relative_acceleration(V, eta, nu, tau), expected,
                                   rtol=1e-10, atol=1e-12)
        x = np.concatenate((eta, nu))
        T = rng.uniform(-5, 5, 4)
        d = state_derivative(V, x, T, np.array([0.05, -0.1, 0.0]))
        np.testing.assert_allclose(
            d[6:12], relative_acceleration(V, eta, nu, thrust_allocation_matrix(V) @ T),
            rtol=1e-10, atol=1e-12)


# ---------------------------------------------------------------------- eq. 6 holds the plant
@pytest.mark.parametrize("u_r, w_r, theta", [
    (0.0, 0.0, 0.0), (0.2, 0.0, 0.0), (0.15, 0.05, 0.1), (0.3, -0.1, -0.25),
    (0.05, 0.2, 0.6), (0.4, 0.3, -0.5), (0.0, -0.15, 0.3)])
def test_steady_state_thrusts_hold_the_plant(u_r, w_r, theta):
    # Eq. 6 (corrected) must be an equilibrium of eq. 1b at constant (u_r, w_r, theta) with
    # v_r = p = q = r = phi = 0.
    T = np.array(steady_state_thrusts(V, u_r, w_r, theta), dtype=float)
    x = _state((3.0, -2.0, 5.0, 0.0, theta, 1.1), (u_r, 0, w_r, 0, 0, 0))
    d = state_derivative(V, x, T, np.array([0.0841, -0.1718, 0.0]))
    np.testing.assert_allclose(d[6:12], 0.0, atol=1e-10)
    acc = relative_acceleration(V, x[0:6], x[6:12], thrust_allocation_matrix(V) @ T)
    np.testing.assert_allclose(acc, 0.0, atol=1e-10)


def test_printed_heave_sign_of_eq5_would_sink_the_balance():
    # Hover, level, at rest. Plant: m33 w_dot = T3 + T4 + (W - B) cos(theta), so holding still
    # needs T3 + T4 = B - W = +1.47 N (push down against the buoyancy): T3 = T4 = 0.735 N.
    T = steady_state_thrusts(V, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(T, [0.0, 0.0, 0.735, 0.735], atol=1e-9)
    # The printed eq. 5b, T3 + T4 = (W - B) cos(theta) = -1.47 N, pushes up instead; the plant
    # then accelerates upwards at w_dot = (-1.47 - 1.47) / m33 = -2.94 / 40.42 = -0.0727 m/s^2.
    tau = thrust_allocation_matrix(V) @ np.array([0.0, 0.0, -0.735, -0.735])
    acc = relative_acceleration(V, np.zeros(6), np.zeros(6), tau)
    assert acc[2] == pytest.approx(-2.94 / 40.42, rel=1e-9)


def test_printed_pitch_arm_l2_of_eq6_would_not_hold_pitch():
    # At theta = 0.2 rad, u_r = w_r = 0 the restoring moment is BG_z sin 0.2 = 0.43121 N m.
    # The plant needs l_1 (T3 - T4) = 0.43121, i.e. T3 - T4 = 1.54556 N; the printed arm l_2
    # gives T3 - T4 = 0.43121 / 0.1694 = 2.54552 N, an excess moment of
    # 0.279 * 0.99996 = 0.27899 N m, q_dot ~ 0.279 / 2.943 = 0.0948 rad/s^2.
    t1, t2, t3, t4 = steady_state_thrusts(V, 0.0, 0.0, 0.2)
    assert t3 - t4 == pytest.approx(BG_Z * math.sin(0.2) / 0.279, rel=1e-9)
    mean = 0.5 * (t3 + t4)
    half = 0.5 * BG_Z * math.sin(0.2) / 0.1694
    tau = thrust_allocation_matrix(V) @ np.array([t1, t2, mean + half, mean - half])
    acc = relative_acceleration(V, np.array([0, 0, 0, 0, 0.2, 0]), np.zeros(6), tau)
    assert acc[4] == pytest.approx(0.27899 / 2.943099, rel=2e-3)


# ---------------------------------------------------------------------- free ascent, roll
def _rk4(f, x, h, n):
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_free_ascent_settles_at_buoyancy_over_damping():
    # All thrusters off, still water, from rest: m33 w_dot = -Z_w w + (W - B), so
    # w -> (W - B) / Z_w = -1.47 / 10 = -0.147 m/s (rising), time constant
    # m33 / Z_w = 4.042 s. Depth: z(t) = w_inf (t - tau (1 - exp(-t / tau)));
    # z(60) = -0.147 (60 - 4.042 (1 - 3.6e-7)) = -8.22583 m.
    assert free_ascent_speed(V) == pytest.approx(-0.147, abs=1e-12)

    def f(x):
        return state_derivative(V, x, np.zeros(4), np.zeros(3))

    x = _rk4(f, np.zeros(12), 0.01, 6000)
    assert x[8] == pytest.approx(-0.147, abs=1e-6)
    assert x[2] == pytest.approx(-8.22583, abs=1e-4)
    np.testing.assert_allclose(x[[0, 1, 3, 4, 5, 6, 7, 9, 10, 11]], 0.0, atol=1e-9)


def test_roll_mode_is_stiff():
    # K_p / (I_x - K_pdot) = 10 / (0.12052 + 0.1) = 45.35 1/s: explicit Euler at the 0.1 s
    # control period has the factor |1 - 4.535| = 3.5 > 1 (unstable); the plant must be
    # sub-stepped. In the plant, p = 1 rad/s alone gives p_dot ~ -45.35 rad/s^2 (the
    # sway-roll mass coupling m z_g changes it by ~0.015 %).
    assert V.K_p / (V.I_x - V.K_pdot) == pytest.approx(45.35, abs=0.01)
    acc = relative_acceleration(V, np.zeros(6), np.array([0, 0, 0, 1.0, 0, 0]), np.zeros(6))
    assert acc[3] == pytest.approx(-45.35, rel=1e-3)


# ---------------------------------------------------------------------- vehicle files
def test_yaml_vehicle_keeps_defaults_for_missing_keys(tmp_path):
    path = tmp_path / "heavy.yaml"
    path.write_text("name: heavy\nm: 21.0\nX_u: {value: 12.0, unit: N s/m, source: test}\n")
    v = load_vehicle(path)
    assert v.name == "heavy"
    assert v.m == 21.0 and v.X_u == 12.0
    # W follows m (W = m g, g = 9.8 m/s^2 as in the lab code); B, the displacement, is kept
    assert v.W == pytest.approx(21.0 * 9.8) and v.B == V.B
    assert v.l_1 == V.l_1 and v.alpha == V.alpha
    assert v.Z_w == default_vehicle().Z_w
    assert v.mass_matrix[0, 0] == pytest.approx(31.0)  # 21 + 10


def test_yaml_vehicle_parameters_layout(tmp_path):
    path = tmp_path / "v.yaml"
    path.write_text("name: other\nparameters:\n  T_max: {value: 5.0, unit: N, source: x}\n")
    v = load_vehicle(path)
    assert v.T_max == 5.0 and v.name == "other" and v.m == V.m


def test_empty_yaml_vehicle_is_the_default(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    assert load_vehicle(path) == default_vehicle()


@pytest.mark.parametrize("text, field", [
    ("m: 20.0\nmass: 3.0\n", "mass"),
    ("m: -1.0\n", "m"),
    ("m: 0\n", "m"),
    ("T_max: 0.0\n", "T_max"),
    ("X_udot: 5.0\n", "X_udot"),
    ("alpha: abc\n", "alpha"),
    ("Z_w: yes\n", "Z_w"),
    ("X_u: .nan\n", "X_u"),
    ("X_u: {value: 1.0, units: N}\n", "X_u.units"),
    ("X_u: {unit: N}\n", "X_u.value"),
])
def test_bad_vehicle_file_names_the_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_vehicle(path)
    assert info.value.field == field
    assert field in str(info.value)
    assert str(path) in str(info.value)


def test_unreadable_vehicle_files_raise_input_error(tmp_path):
    with pytest.raises(InputError):
        load_vehicle(tmp_path / "missing.yaml")
    bad = tmp_path / "broken.yaml"
    bad.write_text("m: [1, 2\n")
    with pytest.raises(InputError):
        load_vehicle(bad)


def test_vehicle_from_mapping_without_defaults_requires_every_key():
    data = V.as_dict()
    del data["l_2"]
    with pytest.raises(InputError) as info:
        vehicle_from_mapping(data, source="test", defaults=None)
    assert info.value.field == "l_2"
    with pytest.raises(InputError) as info:
        vehicle_from_mapping({"m": -3.0}, source="test", defaults=V)
    assert info.value.field == "m"
    assert V.with_values(m=21.0).W == pytest.approx(21.0 * 9.8)
    with pytest.raises(InputError):
        V.with_values(Z_w=-1.0)


# ---------------------------------------------------------------------- mass, weight, buoyancy
def _vehicle_file(tmp_path, text, name="v.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_mass_alone_gives_a_consistent_weight(tmp_path):
    # was: m = 25 kg with W = 200.116 N left over, i.e. g = 8.0 m/s^2
    v = load_vehicle(_vehicle_file(tmp_path, "m: 25\nB: 246\n"))
    assert v.W / v.m == pytest.approx(GRAVITY_MPS2, rel=1e-12) and v.B == 246.0
    assert v.plant_arrays[0]["W"] == pytest.approx(245.0)


def test_mass_alone_that_sinks_the_vehicle_asks_for_the_buoyancy(tmp_path):
    # 25 kg in DROP-Sphere's hull: W = 245 N against B = 201.6 N, more than 2 T_max = 15.7 N
    path = _vehicle_file(tmp_path, "m: 25\n")
    with pytest.raises(InputError) as info:
        load_vehicle(path)
    err = info.value
    assert err.field == "m, B" and "\n" not in str(err) and "sinks" in err.message
    assert "W = m g = 245 N from m = 25 kg: give B" in err.message


def test_weight_alone_must_agree_with_the_mass(tmp_path):
    # a camera frame of 0.08 kg: W = 200.9 N is within 1 % of m g, accepted as given
    v = load_vehicle(_vehicle_file(tmp_path, "W: 200.9\n"))
    assert (v.m, v.W, v.B) == (default_vehicle().m, 200.9, default_vehicle().B)
    with pytest.raises(InputError) as info:
        load_vehicle(_vehicle_file(tmp_path, "W: 220\n"))
    assert info.value.field == "W" and "m g = 200.116 N" in info.value.message


@pytest.mark.parametrize("g", [9.8, 9.81, 9.80665])
def test_mass_and_weight_within_local_gravity_are_accepted(tmp_path, g):
    v = load_vehicle(_vehicle_file(tmp_path, f"m: 21\nW: {21 * g!r}\n"))
    assert v.W == 21 * g


def test_mass_and_weight_that_disagree_are_refused(tmp_path):
    path = _vehicle_file(tmp_path, "m: 25\nW: 200.116\n")
    with pytest.raises(InputError) as info:
        load_vehicle(path)
    err = info.value
    assert err.source == str(path) and err.field == "m, W" and "\n" not in str(err)
    assert "m g = 245 N" in err.message and "9.8 m/s^2" in err.message


def test_the_default_vehicle_is_unchanged_by_the_weight_rule():
    shipped = default_vehicle()
    assert (shipped.m, shipped.W, shipped.B) == (20.42, 200.116, 201.586)


# ---------------------------------------------------------------------- vehicle names
def test_a_vehicle_file_is_named_by_its_name_key_or_its_stem(tmp_path):
    assert load_vehicle(_vehicle_file(tmp_path, "m: 21\n", "heavy_sphere.yaml")).name == \
        "heavy_sphere"
    assert load_vehicle(_vehicle_file(tmp_path, "name: Mk II\nm: 21\n")).name == "Mk II"


def test_the_package_vehicle_file_keeps_its_name():
    from importlib import resources

    path = resources.files("auvpf").joinpath("data/drop_sphere.yaml")
    assert load_vehicle(str(path)).name == "DROP-Sphere" == default_vehicle().name


def test_a_modified_vehicle_is_not_called_by_the_default_name():
    shipped = default_vehicle()
    assert shipped.with_values(hotel_load_W=20.0).name == "DROP-Sphere (modified)"
    assert shipped.with_values(hotel_load_W=0.0).name == "DROP-Sphere"  # nothing changed
    assert shipped.with_values(T_max=7.0, name="weak").name == "weak"
    assert vehicle_from_mapping({"X_u": 14.0}, defaults=shipped).name == "DROP-Sphere (modified)"


# ---------------------------------------------------------------------- unknown keys
def test_every_unknown_key_is_reported_with_a_suggestion(tmp_path):
    path = _vehicle_file(tmp_path, "hotel_load: 20\nmass: 21\nX_u: 15\nzzz_qqq: 1\n")
    with pytest.raises(InputError) as info:
        load_vehicle(path)
    err = info.value
    assert err.field == "hotel_load, mass, zzz_qqq" and "\n" not in str(err)
    assert "3 unknown keys" in err.message
    assert "'hotel_load' (did you mean 'hotel_load_W'?)" in err.message
    assert "'mass' (did you mean 'm'?)" in err.message
    assert "'zzz_qqq';" in err.message and "zzz_qqq' (did you mean" not in err.message


def test_unknown_key_suggestion_ignores_case_and_reaches_the_entry_keys(tmp_path):
    with pytest.raises(InputError) as info:
        load_vehicle(_vehicle_file(tmp_path, "HOTEL_LOAD_W: 20\n"))
    assert "did you mean 'hotel_load_W'?" in info.value.message
    with pytest.raises(InputError) as info:
        load_vehicle(_vehicle_file(tmp_path, "X_u: {value: 15, units: N s/m, sourc: me}\n"))
    assert info.value.field == "X_u.units, X_u.sourc"
    assert "did you mean 'X_u.unit'?" in info.value.message
    assert "did you mean 'X_u.source'?" in info.value.message


# ---------------------------------------------------------------------- units
@pytest.mark.parametrize("text, key, expected", [
    ("hotel_load_W: {value: 20, unit: kW}", "hotel_load_W", 20000.0),
    ("hotel_load_W: {value: 500, unit: mW}", "hotel_load_W", 0.5),
    ("hotel_load_W: {value: 20, unit: W}", "hotel_load_W", 20.0),
    ("m: {value: 21000, unit: g}", "m", 21.0),
    ("l_1: {value: 27.9, unit: cm}", "l_1", 0.279),
    ("z_g: {value: 0.1, unit: in}", "z_g", 0.00254),
    ("l_2: {value: 0.5, unit: ft}", "l_2", 0.1524),
    ("T_max: {value: 0.00786, unit: kN}", "T_max", 7.86),
    ("I_z: {value: 1.0, unit: kg*m²}", "I_z", 1.0),
    ("X_u: {value: 15, unit: kg/s}", "X_u", 15.0),
])
def test_the_unit_of_an_entry_is_converted(tmp_path, text, key, expected):
    v = load_vehicle(_vehicle_file(tmp_path, text + "\n"))
    assert getattr(v, key) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("text, needles", [
    ("hotel_load_W: {value: 20, unit: kg}", ["'kg' is a unit of mass", "W, mW, kW"]),
    ("l_1: {value: 1, unit: N}", ["'N' is a unit of force", "m, cm, mm, km, ft, in"]),
    ("l_1: {value: 1, unit: furlong}", ["unit 'furlong' not supported for l_1 (a length)",
                                        "use m, cm"]),
    ("alpha: {value: 0.4, unit: W/N}", ["not supported for alpha", "use W/N^2"]),
])
def test_a_unit_of_another_quantity_is_refused(tmp_path, text, needles):
    path = _vehicle_file(tmp_path, text + "\n")
    key = text.split(":")[0]
    with pytest.raises(InputError) as info:
        load_vehicle(path)
    assert info.value.field == f"{key}.unit" and "\n" not in str(info.value)
    for needle in needles:
        assert needle in info.value.message, info.value.message
