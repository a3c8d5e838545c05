"""Stage 2: the tracking MPCs of eqs. 10 and 11, their plane models and the QP machinery.

Hand values use the DROP-Sphere numbers (tests/test_vehicle.py's header): ``X_u = 15``,
``Z_w = 10``, ``B - W = 1.47 N``, ``BG_z = 2.17048048 N m``, ``l_1 = 0.279 m``,
``m11 - m33 = -10 kg``, ``T_max = 7.86 N``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf.mpc import (
    HorizontalMPC,
    MPCSettings,
    VerticalMPC,
    horizontal_model,
    vertical_model,
)
from auvpf.vehicle import (
    default_vehicle,
    mass_matrix,
    relative_acceleration,
    thrust_allocation_matrix,
)

# The hand-derived numbers below use docs/vehicle_parameters.md's assumed Z_w = 10 and M_q = 10
# (the shipped defaults were fitted to 15 and 5, see README); every other value is the shipped
# default.
V = default_vehicle().with_values(Z_w=10.0, M_q=10.0)
TOL_T = 1e-9


def test_settings_default_to_the_paper():
    s = MPCSettings()
    assert (s.horizon, s.dt, s.surge_weight, s.heave_weight) == (10, 0.1, 50.0, 50.0)


# ---------------------------------------------------------------------- thrust limits
@pytest.mark.parametrize("state, setpoint", [
    ((0.0, 0.0, 0.0, 0.0, 0.0), (1.5, 2.5)),
    ((0.6, 0.1, 0.2, 1.0, 0.3), (-1.0, -2.0)),
    ((0.0, 0.0, 0.0, 0.0, 0.0), (0.0, math.pi - 0.01)),
])
def test_horizontal_mpc_respects_thrust_limits(state, setpoint):
    T = HorizontalMPC(V).solve(*state, *setpoint)
    assert T.shape == (2,)
    assert np.all(np.abs(T) <= V.T_max + TOL_T)
    assert np.max(np.abs(T)) == pytest.approx(V.T_max, abs=1e-6)  # a large error saturates


@pytest.mark.parametrize("state, setpoint", [
    ((0.2, 0.0, 0.0, 0.0), (1.5, -0.8)),
    ((0.1, -0.3, 0.2, 0.5), (-1.2, 0.9)),
])
def test_vertical_mpc_respects_thrust_limits(state, setpoint):
    T = VerticalMPC(V).solve(*state, *setpoint)
    assert T.shape == (2,)
    assert np.all(np.abs(T) <= V.T_max + TOL_T)
    assert np.max(np.abs(T)) == pytest.approx(V.T_max, abs=1e-6)


# ---------------------------------------------------------------------- steady state
def test_horizontal_mpc_at_steady_state_returns_steady_thrusts():
    # u_r = 0.3, level: T1 = T2 = X_u u / 2 = 2.25 N. Pitched 0.2 rad: T1 + T2 =
    # 4.5 + (W - B) sin 0.2 = 4.5 - 0.29204392 = 4.20795608, each 2.10397804 N.
    # The regularisation rho = 1e-4 shifts this by well under 0.02 N.
    T = HorizontalMPC(V).solve(0.3, 0.0, 0.0, 0.5, 0.0, 0.3, 0.5)
    np.testing.assert_allclose(T, [2.25, 2.25], atol=0.02)
    T = HorizontalMPC(V).solve(0.3, 0.0, 0.0, -2.0, 0.2, 0.3, -2.0)
    np.testing.assert_allclose(T, [2.10397804, 2.10397804], atol=0.02)


def test_vertical_mpc_at_steady_state_returns_steady_thrusts():
    # u_r = 0.2, w_r = 0, level: T3 = T4 = (B - W) / 2 = 0.735 N.
    T = VerticalMPC(V).solve(0.2, 0.0, 0.0, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(T, [0.735, 0.735], atol=0.02)
    # u_r = 0.2, w_r = 0.1, theta = 0.2: (T3 + T4) / 2 = (10 * 0.1 + 1.47 cos 0.2) / 2
    # = 1.22034893; l_1 (T3 - T4) = BG_z sin 0.2 + (m11 - m33) u w = 0.43120790 - 0.2,
    # (T3 - T4) / 2 = 0.23120790 / 0.558 = 0.41435108: T3 = 1.63470001, T4 = 0.80599785
    T = VerticalMPC(V).solve(0.2, 0.1, 0.0, 0.2, 0.1, 0.2)
    np.testing.assert_allclose(T, [1.63470001, 0.80599785], atol=0.02)


# ---------------------------------------------------------------------- closed loop
def _rk4_plane(model, x, T, dt, substeps, *args):
    def f(xs):
        f0, _A, B = model(V, xs, *args)
        return f0 + B @ T

    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_horizontal_mpc_closed_loop_step_response():
    # From a steady cruise at u_r = 0.3 heading 0, step the setpoints to u_r = 0.5,
    # psi = 0.6 rad and close the loop on the horizontal model for 30 s.
    mpc = HorizontalMPC(V)
    x = np.array([0.3, 0.0, 0.0, 0.0])
    for _ in range(300):
        T = mpc.solve(x[0], x[1], x[2], x[3], 0.0, 0.5, 0.6)
        assert np.all(np.abs(T) <= V.T_max + TOL_T)
        x = _rk4_plane(horizontal_model, x, T, 0.1, 10, 0.0)
    assert x[0] == pytest.approx(0.5, abs=2e-3)
    assert x[3] == pytest.approx(0.6, abs=2e-3)
    assert abs(x[2]) < 1e-3 and abs(x[1]) < 1e-3
    # steady thrust at the new setpoint: X_u * 0.5 / 2 = 3.75 N each
    np.testing.assert_allclose(T, [3.75, 3.75], atol=0.05)


def test_vertical_mpc_closed_loop_step_response():
    # u_r = 0.2 held; from rest level, step to w_r = 0.1 m/s and theta = 0.3 rad.
    mpc = VerticalMPC(V)
    x = np.zeros(3)
    for _ in range(300):
        T = mpc.solve(0.2, x[0], x[1], x[2], 0.1, 0.3)
        assert np.all(np.abs(T) <= V.T_max + TOL_T)
        x = _rk4_plane(vertical_model, x, T, 0.1, 10, 0.2)
    assert x[0] == pytest.approx(0.1, abs=2e-3)
    assert x[2] == pytest.approx(0.3, abs=2e-3)
    assert abs(x[1]) < 1e-3


# ---------------------------------------------------------------------- plane models
def _full_rhs(eta, nu, T):
    """Generalised force of eq. 1b, m_t nu_dot = tau - C nu - D nu - g, from the 6-DOF plant."""
    tau = thrust_allocation_matrix(V) @ T
    return mass_matrix(V) @ relative_acceleration(V, eta, nu, tau)


@pytest.mark.parametrize("x, theta, T", [
    ((0.3, 0.05, 0.1, 0.4), 0.0, (2.0, 1.0)),
    ((0.2, -0.1, -0.3, -2.0), 0.3, (-1.0, 4.0)),
    ((0.5, 0.2, 0.2, 1.0), -0.4, (0.0, 0.0)),
])
def test_horizontal_model_agrees_with_6dof(x, theta, T):
    # Under the plane's assumptions (w_r = p = q = phi = 0, p_dot = q_dot = 0), rows surge,
    # sway and yaw of m_t nu_dot reduce to m11 u_dot, m22 v_dot, m66 r_dot.
    x = np.array(x)
    T = np.array(T)
    f0, _A, B = horizontal_model(V, x, theta)
    acc = f0 + B @ T
    eta = np.array([0.0, 0.0, 0.0, 0.0, theta, x[3]])
    nu = np.array([x[0], x[1], 0.0, 0.0, 0.0, x[2]])
    rhs = _full_rhs(eta, nu, np.array([T[0], T[1], 0.0, 0.0]))
    M = mass_matrix(V)
    np.testing.assert_allclose(acc[[0, 1, 2]] * M[[0, 1, 5], [0, 1, 5]], rhs[[0, 1, 5]],
                               atol=1e-10)
    # With z_g = 0 (no rigid-body coupling) and vertical thrusters holding pitch and heave,
    # the 6-DOF accelerations themselves agree.
    v0 = V.with_values(z_g=0.0)
    f0, _A, B = horizontal_model(v0, x, theta)
    acc = f0 + B @ T
    full = relative_acceleration(v0, eta, nu, thrust_allocation_matrix(v0)
                                 @ np.array([T[0], T[1], 0.0, 0.0]))
    np.testing.assert_allclose(acc[0:3], full[[0, 1, 5]], atol=1e-10)


@pytest.mark.parametrize("theta", [0.0, 0.3, -0.6, 1.0])
def test_horizontal_model_yaw_kinematics_match_eq1a(theta):
    # Eq. 1a with phi = 0, q = 0: psi_dot = (sin(phi) q + cos(phi) r) / cos(theta)
    # = r / cos(theta) (Fossen 2.28, third row of T(Theta)). With the pitch angle held at
    # theta, the plane model's psi_dot must be r / cos(theta): at theta = 0.3 and r = 0.1,
    # 0.1 / 0.955336 = 0.104675 rad/s; at theta = 1.0 rad, 0.1 / 0.540302 = 0.185082 rad/s.
    x = np.array([0.3, 0.0, 0.1, 0.2])
    f0, _A, B = horizontal_model(V, x, theta)
    psi_dot = (f0 + B @ np.array([1.0, 1.0]))[3]
    assert psi_dot == pytest.approx(0.1 / math.cos(theta), rel=1e-9)


@pytest.mark.parametrize("x, u_r, T", [
    ((0.1, 0.05, 0.2), 0.3, (1.0, 2.0)),
    ((-0.2, -0.1, -0.5), 0.1, (3.0, -1.0)),
    ((0.0, 0.0, 0.0), 0.0, (0.0, 0.0)),
])
def test_vertical_model_agrees_with_6dof(x, u_r, T):
    # Under the plane's assumptions (v_r = p = r = phi = 0, u_r constant), rows heave and
    # pitch of m_t nu_dot reduce to m33 w_dot and m55 q_dot.
    x = np.array(x)
    T = np.array(T)
    f0, _A, B = vertical_model(V, x, u_r)
    acc = f0 + B @ T
    eta = np.array([0.0, 0.0, 0.0, 0.0, x[2], 0.0])
    nu = np.array([u_r, 0.0, x[0], 0.0, x[1], 0.0])
    rhs = _full_rhs(eta, nu, np.array([0.0, 0.0, T[0], T[1]]))
    M = mass_matrix(V)
    np.testing.assert_allclose(acc[0:2] * M[[2, 4], [2, 4]], rhs[[2, 4]], atol=1e-10)
    assert acc[2] == pytest.approx(x[1])


def test_plane_models_input_matrices_hand_values():
    # horizontal: 1 / m11 = 1 / 30.42 per N on u_dot; +-l_2 / m66 = 0.1694 / 3.006087 on r_dot
    _f, _A, B = horizontal_model(V, np.zeros(4), 0.0)
    np.testing.assert_allclose(B, [[1 / 30.42, 1 / 30.42], [0, 0],
                                   [0.1694 / 3.006087, -0.1694 / 3.006087], [0, 0]], atol=1e-12)
    # vertical: 1 / m33 = 1 / 40.42; +-l_1 / m55 = 0.279 / 2.943099
    _f, _A, B = vertical_model(V, np.zeros(3), 0.2)
    np.testing.assert_allclose(B, [[1 / 40.42, 1 / 40.42],
                                   [0.279 / 2.943099, -0.279 / 2.943099], [0, 0]], atol=1e-12)


def _fd_jacobian(fun, x, h=1e-6):
    J = np.empty((len(x), len(x)))
    for j in range(len(x)):
        e = np.zeros(len(x))
        e[j] = h
        J[:, j] = (fun(x + e) - fun(x - e)) / (2 * h)
    return J


@pytest.mark.parametrize("x, theta", [((0.3, 0.05, 0.1, 0.4), 0.0),
                                      ((0.2, -0.1, -0.3, -2.0), 0.3)])
def test_horizontal_jacobian_matches_finite_differences(x, theta):
    x = np.array(x)
    _f, A, _B = horizontal_model(V, x, theta)
    J = _fd_jacobian(lambda xs: horizontal_model(V, xs, theta)[0], x)
    np.testing.assert_allclose(A, J, atol=1e-7)


@pytest.mark.parametrize("x, u_r", [((0.1, 0.05, 0.2), 0.3), ((-0.2, -0.1, -0.5), 0.1)])
def test_vertical_jacobian_matches_finite_differences(x, u_r):
    x = np.array(x)
    _f, A, _B = vertical_model(V, x, u_r)
    J = _fd_jacobian(lambda xs: vertical_model(V, xs, u_r)[0], x)
    np.testing.assert_allclose(A, J, atol=1e-7)


@pytest.mark.parametrize("state, setpoints", [((0.0, 0.0, 0.0, 0.0, 0.0), (0.5, 0.6)),
                                              ((0.2, 0.05, 0.1, 1.0, 0.1), (0.1, -2.5))])
def test_horizontal_daqp_option_matches_the_native_solver(state, setpoints):
    native = HorizontalMPC(V)
    dq = HorizontalMPC(V, MPCSettings(qp_solver="daqp"))
    for _ in range(3):  # the warm start carries over between steps on both paths
        a = native.solve(*state, *setpoints)
        b = dq.solve(*state, *setpoints)
        np.testing.assert_allclose(a, b, atol=1e-7)
    np.testing.assert_allclose(native.warm_start, dq.warm_start, atol=1e-6)
    assert dq.stats.solves == 3 and dq.stats.failures == 0


def test_vertical_daqp_option_matches_the_native_solver():
    native = VerticalMPC(V)
    dq = VerticalMPC(V, MPCSettings(qp_solver="daqp"))
    for setpoints in ((0.1, 0.3), (-0.2, -0.4)):
        np.testing.assert_allclose(native.solve(0.2, 0.0, 0.0, 0.0, *setpoints),
                                   dq.solve(0.2, 0.0, 0.0, 0.0, *setpoints), atol=1e-7)


def test_unknown_qp_solver_is_an_input_error():
    from auvpf.inputs import InputError

    with pytest.raises(InputError, match="qp_solver"):
        HorizontalMPC(V, MPCSettings(qp_solver="osqp"))
