"""Stage 2: setpoint-tracking MPCs for the horizontal (eq. 10) and vertical (eq. 11) planes.

How each MPC is solved (one quadratic program per plane and control step):

1. The plane's nonlinear model (the 6-DOF model of :mod:`auvpf.vehicle` restricted to the
   plane, see :func:`horizontal_model` and :func:`vertical_model`) is linearised about the
   *measured state* at time t: ``x_dot ~ f(x0) + A (x - x0) + B u`` (inputs enter linearly).
2. The affine model is discretised with the control period ``dt`` by the 4th-order Taylor
   series of the matrix exponential (``|A dt| < 0.4`` here, error below 1e-4).
3. The states are eliminated (condensed form): the decision vector is the ``2N`` thrusts
   ``U = [T_a(0), T_b(0), ..., T_a(N-1), T_b(N-1)]``, and the predicted outputs
   ``y(k|t)``, ``k = 1..N`` (k = 1 is one period ahead; the horizon does not count the
   current state) are affine in U.
4. The cost of eq. 10 / 11, ``sum_{k=1}^{N} lambda (speed_k - speed_s)^2 + (angle_k -
   angle_s)^2``, plus the small regularisation ``rho * sum_j |U_j|^2`` (N^-2), is a strictly
   convex QP with box bounds ``-T_max <= U <= T_max``, solved by DAQP (dual active set).

Why ``rho``: in eq. 10 the last input ``T1(N-1) - T2(N-1)`` changes no predicted yaw angle
(it acts on yaw rate only, which reaches the angle one step later), and in eq. 11 the last
differential input likewise affects no predicted pitch angle: without an extra term the Hessian
is singular. ``rho = 1e-4`` N^-2 is the smallest value that keeps DAQP's factorisation well
conditioned in our tests; it changes the tracked steady state by far less than 1 %.

Angles: the angle setpoint is unwrapped to lie within pi of the measured angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import daqp
import numpy as np
from numba import njit

from .vehicle import Vehicle, ssa


@dataclass(frozen=True)
class MPCSettings:
    """Settings shared by both tracking MPCs.

    Attributes
    ----------
    horizon : int
        Prediction horizon N (steps); the paper uses 10.
    dt : float
        Control period (s); the paper uses 0.1.
    surge_weight : float
        ``lambda_h`` of eq. 10 (rad^2 s^2 / m^2), > 1; the paper uses 50.
    heave_weight : float
        ``lambda_v`` of eq. 11; the paper uses 50.
    input_weight : float
        ``rho`` (N^-2), the regularisation on the thrusts (see module docstring).
    """

    horizon: int = 10
    dt: float = 0.1
    surge_weight: float = 50.0
    heave_weight: float = 50.0
    input_weight: float = 1e-4


@dataclass
class QPStats:
    """Per-solve statistics reported by the solver (last solve)."""

    exitflag: int = 0
    iterations: int = 0
    solves: int = 0
    failures: int = 0


@njit(cache=True)
def _discretise(A: np.ndarray, dt: float):
    """``Phi = exp(A dt)`` and ``Psi = int_0^dt exp(A s) ds`` by 4th-order Taylor series."""
    n = A.shape[0]
    Ad = A * dt
    Ad2 = Ad @ Ad
    Ad3 = Ad2 @ Ad
    eye = np.eye(n)
    phi = eye + Ad + Ad2 / 2.0 + Ad3 / 6.0 + (Ad3 @ Ad) / 24.0
    psi = dt * (eye + Ad / 2.0 + Ad2 / 6.0 + Ad3 / 24.0)
    return phi, psi


def condense(phi: np.ndarray, gamma: np.ndarray, drift: np.ndarray, x0: np.ndarray,
             outputs, horizon: int):
    """Prediction matrices of ``x(k+1) = Phi x(k) + Gamma u(k) + drift``.

    Returns ``(S, y_free)`` with the stacked outputs ``Y = [y(1); ...; y(N)] = S U + y_free``,
    ``y(k) = x(k)[outputs]`` (``outputs``: sequence of state indices).
    """
    return _condense(np.ascontiguousarray(phi, dtype=float),
                     np.ascontiguousarray(gamma, dtype=float),
                     np.asarray(drift, dtype=float), np.asarray(x0, dtype=float),
                     np.asarray(outputs, dtype=np.int64), int(horizon))


@njit(cache=True)
def _condense(phi, gamma, drift, x0, outputs, horizon):
    """Compiled body of :func:`condense`."""
    nx, nu = gamma.shape
    ny = outputs.shape[0]
    S = np.zeros((horizon * ny, horizon * nu))
    y_free = np.empty(horizon * ny)
    blocks = np.empty((horizon, ny, nu))
    p = gamma.copy()
    x = x0.copy()
    for k in range(horizon):
        for i in range(ny):
            blocks[k, i, :] = p[outputs[i], :]  # C Phi^k Gamma
            y_free[k * ny + i] = 0.0
        p = phi @ p
        x = phi @ x + drift
        for i in range(ny):
            y_free[k * ny + i] = x[outputs[i]]
    for k in range(horizon):
        for j in range(k + 1):
            S[k * ny:(k + 1) * ny, j * nu:(j + 1) * nu] = blocks[k - j]
    return S, y_free


@njit(cache=True)
def tracking_qp(f0, A, B, x0, outputs, weights, refs, horizon, dt, input_weight):
    """Condensed QP ``min 0.5 U'HU + f'U`` of a tracking cost (eqs. 10-11).

    Cost ``sum_{k=1}^{N} sum_i weights[i] (x(k)[outputs[i]] - refs[i])^2 + rho |U|^2`` for the
    affine model ``x_dot = f0 + A (x - x0) + B u`` discretised with ``dt``.
    """
    phi, psi = _discretise(A, dt)
    gamma = psi @ B
    drift = psi @ (f0 - A @ x0)
    S, y_free = _condense(phi, gamma, drift, x0, outputs, horizon)
    ny = outputs.shape[0]
    m = S.shape[1]
    H = np.zeros((m, m))
    f = np.zeros(m)
    for r in range(S.shape[0]):
        w = weights[r % ny]
        e = y_free[r] - refs[r % ny]
        for a in range(m):
            sa = S[r, a] * w
            if sa == 0.0:
                continue
            f[a] += 2.0 * sa * e
            for b in range(m):
                H[a, b] += 2.0 * sa * S[r, b]
    for a in range(m):
        H[a, a] += 2.0 * input_weight
    return H, f


def solve_box_qp(H: np.ndarray, f: np.ndarray, lower: np.ndarray,
                 upper: np.ndarray) -> tuple[np.ndarray, int, int]:
    """``min 0.5 x'Hx + f'x`` s.t. ``lower <= x <= upper`` with DAQP.

    Returns ``(x, exitflag, iterations)``; ``exitflag`` 1 means optimal.
    """
    A = np.zeros((0, len(f)))
    x, _fval, exitflag, info = daqp.solve(H, f, A, upper, lower)
    return np.asarray(x, dtype=float), int(exitflag), int(info["iterations"])


# ---------------------------------------------------------------------- plane models
def horizontal_model(v: Vehicle, x: np.ndarray, theta: float = 0.0):
    """Horizontal-plane dynamics (zero heave, roll and pitch motion) for eq. 10.

    State ``x = [u_r, v_r, r, psi]``, input ``[T1, T2]``. From eq. 1 with
    ``w_r = p = q = phi = 0`` and the pitch angle held at ``theta``:

    * ``m11 u_dot = T1 + T2 - X_u u_r + m22 v_r r - (W - B) sin(theta)``
    * ``m22 v_dot = -Y_v v_r - m11 u_r r``
    * ``m66 r_dot = l_2 (T1 - T2) - N_r r - (m22 - m11) u_r v_r``
    * ``psi_dot = r / cos(theta)`` (eq. 1a with ``phi = q = 0``)

    with ``m11 = m - X_udot``, ``m22 = m - Y_vdot``, ``m66 = I_z - N_rdot``.

    Returns
    -------
    f0, A, B : numpy.ndarray
        ``f(x, 0)`` (4,), its Jacobian ``df/dx`` (4, 4) and the input matrix (4, 2).
    """
    m11, m22, m66 = v.m - v.X_udot, v.m - v.Y_vdot, v.I_z - v.N_rdot
    u, vv, r = x[0], x[1], x[2]
    sec = 1.0 / math.cos(theta)
    f0 = np.array([(-v.X_u * u + m22 * vv * r - (v.W - v.B) * math.sin(theta)) / m11,
                   (-v.Y_v * vv - m11 * u * r) / m22,
                   (-v.N_r * r - (m22 - m11) * u * vv) / m66,
                   r * sec])
    A = np.array([[-v.X_u / m11, m22 * r / m11, m22 * vv / m11, 0.0],
                  [-m11 * r / m22, -v.Y_v / m22, -m11 * u / m22, 0.0],
                  [-(m22 - m11) * vv / m66, -(m22 - m11) * u / m66, -v.N_r / m66, 0.0],
                  [0.0, 0.0, sec, 0.0]])
    B = np.array([[1.0 / m11, 1.0 / m11], [0.0, 0.0], [v.l_2 / m66, -v.l_2 / m66], [0.0, 0.0]])
    return f0, A, B


def vertical_model(v: Vehicle, x: np.ndarray, u_r: float):
    """Vertical-plane dynamics (constant surge ``u_r``, zero sway and roll) for eq. 11.

    State ``x = [w_r, q, theta]``, input ``[T3, T4]``. From eq. 1 with
    ``v_r = p = r = phi = 0`` and ``u_r`` constant:

    * ``m33 w_dot = T3 + T4 - Z_w w_r + (m11 u_r + m z_g q) q + (W - B) cos(theta)``
    * ``m55 q_dot = l_1 (T3 - T4) - M_q q - (m11 - m33) u_r w_r - m z_g q w_r
      - (z_g W - z_b B) sin(theta) - (x_g W - x_b B) cos(theta)``
    * ``theta_dot = q``

    with ``m33 = m - Z_wdot``, ``m55 = I_y - M_qdot``.
    """
    m11, m33, m55 = v.m - v.X_udot, v.m - v.Z_wdot, v.I_y - v.M_qdot
    mzg = v.m * v.z_g
    bg_z = v.restoring_moment_arm
    bg_x = v.x_g * v.W - v.x_b * v.B
    w, q, th = x[0], x[1], x[2]
    sth, cth = math.sin(th), math.cos(th)
    f0 = np.array([(-v.Z_w * w + (m11 * u_r + mzg * q) * q + (v.W - v.B) * cth) / m33,
                   (-v.M_q * q - (m11 - m33) * u_r * w - mzg * q * w - bg_z * sth
                    - bg_x * cth) / m55,
                   q])
    A = np.array([[-v.Z_w / m33, (m11 * u_r + 2.0 * mzg * q) / m33, -(v.W - v.B) * sth / m33],
                  [(-(m11 - m33) * u_r - mzg * q) / m55, (-v.M_q - mzg * w) / m55,
                   (-bg_z * cth + bg_x * sth) / m55],
                  [0.0, 1.0, 0.0]])
    B = np.array([[1.0 / m33, 1.0 / m33], [v.l_1 / m55, -v.l_1 / m55], [0.0, 0.0]])
    return f0, A, B


# ---------------------------------------------------------------------- the controllers
@dataclass
class PlaneMPC:
    """Linear time-varying MPC of one plane (shared machinery of eqs. 10 and 11).

    Outputs tracked: a speed (weight ``lambda``) and an angle (weight 1).
    """

    vehicle: Vehicle
    settings: MPCSettings = field(default_factory=MPCSettings)
    stats: QPStats = field(default_factory=QPStats)

    speed_index: ClassVar[int] = 0  #: index of the tracked speed in the plane's state
    angle_index: ClassVar[int] = 0  #: index of the tracked angle in the plane's state

    def _weight(self) -> float:
        raise NotImplementedError

    def solve_linearised(self, f0, A, B, x0, speed_ref, angle_ref):
        """Build and solve the condensed QP; returns the first move ``(2,)`` and the plan."""
        s = self.settings
        outputs = np.array([self.speed_index, self.angle_index])
        weights = np.array([self._weight(), 1.0])
        H, f = tracking_qp(f0, A, B, x0, outputs, weights, np.array([speed_ref, angle_ref]),
                           s.horizon, s.dt, s.input_weight)
        bound = np.full(2 * s.horizon, self.vehicle.T_max)
        U, exitflag, iters = solve_box_qp(H, f, -bound, bound)
        self.stats.solves += 1
        self.stats.exitflag, self.stats.iterations = exitflag, iters
        if exitflag < 1 or not np.all(np.isfinite(U)):
            self.stats.failures += 1
            raise FloatingPointError(f"QP solver failed (DAQP exitflag {exitflag})")
        return U[0:2].copy(), U


class HorizontalMPC(PlaneMPC):
    """Eq. (10): thrusts ``T1, T2`` tracking ``u_r,s`` (weight ``lambda_h``) and ``psi_s``."""

    speed_index = 0
    angle_index = 3

    def _weight(self) -> float:
        return self.settings.surge_weight

    def solve(self, u_r: float, v_r: float, r: float, psi: float, theta: float,
              u_r_setpoint: float, psi_setpoint: float) -> np.ndarray:
        """First move ``[T1, T2]`` (N) for the measured horizontal state.

        Parameters are the measured relative surge and sway (m/s), yaw rate (rad/s), yaw and
        pitch (rad), and the setpoints (m/s, rad).
        """
        x0 = np.array([u_r, v_r, r, psi])
        f0, A, B = horizontal_model(self.vehicle, x0, theta)
        psi_ref = psi + ssa(psi_setpoint - psi)
        return self.solve_linearised(f0, A, B, x0, u_r_setpoint, psi_ref)[0]


class VerticalMPC(PlaneMPC):
    """Eq. (11): thrusts ``T3, T4`` tracking ``w_r,s`` (weight ``lambda_v``) and ``theta_s``."""

    speed_index = 0
    angle_index = 2

    def _weight(self) -> float:
        return self.settings.heave_weight

    def solve(self, u_r: float, w_r: float, q: float, theta: float,
              w_r_setpoint: float, theta_setpoint: float) -> np.ndarray:
        """First move ``[T3, T4]`` (N) for the measured vertical state (m/s, rad/s, rad)."""
        x0 = np.array([w_r, q, theta])
        f0, A, B = vertical_model(self.vehicle, x0, u_r)
        return self.solve_linearised(f0, A, B, x0, w_r_setpoint, theta_setpoint)[0]
