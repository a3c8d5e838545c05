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
   convex QP with box bounds ``-T_max <= U <= T_max``. It is solved by :func:`box_qp`, a
   compiled projected-Newton kernel (default), or by DAQP (dual active set,
   ``MPCSettings(qp_solver="daqp")``); both give the same solution to 1e-8 (tested).

Steps 1-4 run as one compiled call per plane and step.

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
    qp_solver : {"native", "daqp"}
        QP solver: the compiled projected-Newton kernel :func:`box_qp` (default) or DAQP.
    """

    horizon: int = 10
    dt: float = 0.1
    surge_weight: float = 50.0
    heave_weight: float = 50.0
    input_weight: float = 1e-4
    qp_solver: str = "native"


@dataclass
class QPStats:
    """Per-solve statistics reported by the solver (last solve)."""

    exitflag: int = 0
    iterations: int = 0
    solves: int = 0
    failures: int = 0


@njit(cache=True)
def _mm(A, B):
    """``A @ B`` by loops: for these 2-20 sized matrices ~10x faster than a BLAS call."""
    n, k = A.shape
    m = B.shape[1]
    C = np.zeros((n, m))
    for i in range(n):
        for p in range(k):
            a = A[i, p]
            if a != 0.0:
                for j in range(m):
                    C[i, j] += a * B[p, j]
    return C


@njit(cache=True)
def _mv(A, x):
    """``A @ x`` by loops (see :func:`_mm`)."""
    n, k = A.shape
    y = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for p in range(k):
            acc += A[i, p] * x[p]
        y[i] = acc
    return y


@njit(cache=True)
def _dot(x, y):
    """``x @ y`` by a loop (see :func:`_mm`)."""
    acc = 0.0
    for i in range(x.shape[0]):
        acc += x[i] * y[i]
    return acc


@njit(cache=True)
def _discretise(A: np.ndarray, dt: float):
    """``Phi = exp(A dt)`` and ``Psi = int_0^dt exp(A s) ds`` by 4th-order Taylor series."""
    n = A.shape[0]
    Ad = A * dt
    Ad2 = _mm(Ad, Ad)
    Ad3 = _mm(Ad2, Ad)
    eye = np.eye(n)
    phi = eye + Ad + Ad2 / 2.0 + Ad3 / 6.0 + _mm(Ad3, Ad) / 24.0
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
        p = _mm(phi, p)
        x = _mv(phi, x) + drift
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
    affine model ``x_dot = f0 + A (x - x0) + B u`` discretised with ``dt``; equal to
    ``H = 2 (S' Q S + rho I)``, ``f = 2 S' Q (y_free - ref)`` with ``S, y_free`` from
    :func:`condense`, but assembled from the ``N`` Markov blocks ``P_i = C Phi^i Gamma``
    without forming ``S``: block ``(j, j + d)`` of ``S' Q S`` is
    ``sum_{i=d}^{N-1-j} P_i' Q P_{i-d}``, a running sum over ``j`` (O(N^2) small blocks
    instead of O(N^3) products; ``tests/test_mpc.py`` compares both).
    """
    phi, psi = _discretise(A, dt)
    gamma = _mm(psi, B)
    drift = _mv(psi, f0 - _mv(A, x0))
    nx, nu = gamma.shape
    ny = outputs.shape[0]
    N = horizon
    P = np.empty((N, ny, nu))  # Markov blocks C Phi^i Gamma
    e = np.empty((N, ny))  # free-response error y_free(k+1) - ref
    p = gamma.copy()
    p_next = np.empty_like(p)
    x = x0.copy()
    x_next = np.empty_like(x)
    for k in range(N):
        for i in range(ny):
            for c in range(nu):
                P[k, i, c] = p[outputs[i], c]
        for r in range(nx):  # p <- Phi p, x <- Phi x + drift, in place
            acc_x = drift[r]
            for q in range(nx):
                acc_x += phi[r, q] * x[q]
            x_next[r] = acc_x
            for c in range(nu):
                acc = 0.0
                for q in range(nx):
                    acc += phi[r, q] * p[q, c]
                p_next[r, c] = acc
        p, p_next = p_next, p
        x, x_next = x_next, x
        for i in range(ny):
            e[k, i] = x[outputs[i]] - refs[i]
    m = N * nu
    H = np.zeros((m, m))
    for d in range(N):
        blk = np.zeros((nu, nu))
        for j in range(N - 1 - d, -1, -1):
            i_hi = N - 1 - j  # new term i = N-1-j of the running sum
            for a in range(nu):
                for b in range(nu):
                    acc = 0.0
                    for o in range(ny):
                        acc += P[i_hi, o, a] * weights[o] * P[i_hi - d, o, b]
                    blk[a, b] += acc
            # block (j, j+d) holds P_{k-j}' Q P_{k-j-d}: rows of U_j, columns of U_{j+d}
            for a in range(nu):
                for b in range(nu):
                    H[j * nu + a, (j + d) * nu + b] = 2.0 * blk[a, b]
                    H[(j + d) * nu + b, j * nu + a] = 2.0 * blk[a, b]
    for a in range(m):
        H[a, a] += 2.0 * input_weight
    f = np.zeros(m)
    for j in range(N):
        for a in range(nu):
            acc = 0.0
            for k in range(j, N):
                for o in range(ny):
                    acc += P[k - j, o, a] * weights[o] * e[k, o]
            f[j * nu + a] = 2.0 * acc
    return H, f


@njit(cache=True)
def box_qp(H, f, lower, upper, max_iter, tol, x_init):
    """Projected-Newton solver of ``min 0.5 x'Hx + f'x`` s.t. ``lower <= x <= upper``.

    The small hand-written kernel of the hot path (Bertsekas' projected Newton method, as in
    Tassa et al.'s ``boxQP``): at each iteration the variables at a bound whose gradient points
    out of the box are clamped, a Newton step is taken on the free ones (Cholesky of the free
    block of H) and an Armijo search along the projected path keeps the iterate in the box.
    For these 20-variable, strictly convex problems it converges in 1-5 iterations; called
    from compiled code it takes about a tenth of DAQP's time including DAQP's Python call
    (``make bench``). ``tests/test_mpc.py`` checks it against DAQP on random and MPC problems.

    ``x_init`` (projected into the box) is the starting point; the MPCs pass their previous
    plan shifted by one step, which usually has the optimal active set already.

    Returns
    -------
    x : numpy.ndarray
    status : int
        1 converged, 0 iteration limit, -1 not positive definite / non-finite.
    iterations : int
    """
    n = f.shape[0]
    x = np.zeros(n)
    for i in range(n):
        xi = x_init[i] if math.isfinite(x_init[i]) else 0.0
        x[i] = min(max(xi, lower[i]), upper[i])
    Hx = _mv(H, x)
    grad = Hx + f
    value = 0.5 * _dot(x, Hx) + _dot(f, x)
    free = np.ones(n, dtype=np.bool_)
    idx = np.empty(n, dtype=np.int64)
    Hf = np.empty((n, n))
    gf = np.empty(n)
    L = np.zeros((n, n))
    y = np.empty(n)
    d = np.empty(n)
    dx = np.zeros(n)
    xc = np.empty(n)
    Hxc = np.empty(n)
    for it in range(max_iter):
        nfree = 0
        for i in range(n):
            at_lo = x[i] <= lower[i] and grad[i] > 0.0
            at_hi = x[i] >= upper[i] and grad[i] < 0.0
            free[i] = not (at_lo or at_hi)
            if free[i]:
                nfree += 1
        if nfree == 0:
            return x, 1, it
        k = 0
        gnorm = 0.0
        for i in range(n):
            if free[i]:
                idx[k] = i
                gnorm += grad[i] * grad[i]
                k += 1
        if gnorm < tol * tol:
            return x, 1, it
        for a in range(nfree):
            gf[a] = grad[idx[a]]
            for b in range(nfree):
                Hf[a, b] = H[idx[a], idx[b]]
        # Cholesky Hf = L L' (lower triangle of the first nfree rows and columns)
        for a in range(nfree):
            acc = Hf[a, a]
            for c in range(a):
                acc -= L[a, c] * L[a, c]
            if not acc > 0.0:
                return x, -1, it
            L[a, a] = math.sqrt(acc)
            for b in range(a + 1, nfree):
                acc2 = Hf[b, a]
                for c in range(a):
                    acc2 -= L[b, c] * L[a, c]
                L[b, a] = acc2 / L[a, a]
        for a in range(nfree):
            acc = -gf[a]
            for c in range(a):
                acc -= L[a, c] * y[c]
            y[a] = acc / L[a, a]
        for a in range(nfree - 1, -1, -1):
            acc = y[a]
            for c in range(a + 1, nfree):
                acc -= L[c, a] * d[c]
            d[a] = acc / L[a, a]
        dx[:] = 0.0
        for a in range(nfree):
            dx[idx[a]] = d[a]
        slope = _dot(dx, grad)
        step = 1.0
        accepted = False
        vc = value
        for _ in range(30):
            for i in range(n):
                xc[i] = min(max(x[i] + step * dx[i], lower[i]), upper[i])
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += H[i, j] * xc[j]
                Hxc[i] = acc
            vc = 0.5 * _dot(xc, Hxc) + _dot(f, xc)
            if vc - value <= 0.1 * step * slope or vc < value - 1e-300:
                accepted = True
                break
            step *= 0.5
        if not accepted:
            return x, 1, it
        improvement = value - vc
        x[:] = xc
        value = vc
        for i in range(n):
            grad[i] = Hxc[i] + f[i]
        if improvement <= 1e-14 * (1.0 + abs(value)):
            return x, 1, it + 1
    return x, 0, max_iter


def solve_box_qp(H: np.ndarray, f: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 solver: str = "native") -> tuple[np.ndarray, int, int]:
    """``min 0.5 x'Hx + f'x`` s.t. ``lower <= x <= upper``.

    Parameters
    ----------
    solver : {"native", "daqp"}
        ``"native"``: :func:`box_qp`; ``"daqp"``: the DAQP dual active-set solver.

    Returns
    -------
    x, status, iterations
        ``status`` 1 means optimal (DAQP's exitflag for ``"daqp"``).
    """
    H = np.ascontiguousarray(H, dtype=float)
    f = np.ascontiguousarray(f, dtype=float)
    lower = np.ascontiguousarray(lower, dtype=float)
    upper = np.ascontiguousarray(upper, dtype=float)
    if solver == "daqp":
        A = np.zeros((0, len(f)))
        x, _fval, exitflag, info = daqp.solve(H, f, A, upper, lower)
        return np.asarray(x, dtype=float), int(exitflag), int(info["iterations"])
    if solver != "native":
        raise ValueError(f"unknown QP solver {solver!r}; expected 'native' or 'daqp'")
    x, status, iterations = box_qp(H, f, lower, upper, 50, 1e-10, np.zeros(len(f)))
    return x, int(status), int(iterations)


# ---------------------------------------------------------------------- plane models
def horizontal_params(v: Vehicle) -> np.ndarray:
    """``[m11, m22, m66, X_u, Y_v, N_r, W - B, l_2]`` for :func:`horizontal_model`."""
    return np.array([v.m - v.X_udot, v.m - v.Y_vdot, v.I_z - v.N_rdot, v.X_u, v.Y_v, v.N_r,
                     v.W - v.B, v.l_2])


def vertical_params(v: Vehicle) -> np.ndarray:
    """``[m11, m33, m55, m z_g, Z_w, M_q, W - B, z_g W - z_b B, x_g W - x_b B, l_1]``."""
    return np.array([v.m - v.X_udot, v.m - v.Z_wdot, v.I_y - v.M_qdot, v.m * v.z_g, v.Z_w,
                     v.M_q, v.W - v.B, v.restoring_moment_arm, v.x_g * v.W - v.x_b * v.B,
                     v.l_1])


@njit(cache=True)
def _horizontal_model(hp, x, theta):
    m11, m22, m66, X_u, Y_v, N_r, WmB, l2 = hp[0], hp[1], hp[2], hp[3], hp[4], hp[5], hp[6], \
        hp[7]
    u, vv, r = x[0], x[1], x[2]
    sec = 1.0 / math.cos(theta)
    f0 = np.empty(4)
    f0[0] = (-X_u * u + m22 * vv * r - WmB * math.sin(theta)) / m11
    f0[1] = (-Y_v * vv - m11 * u * r) / m22
    f0[2] = (-N_r * r - (m22 - m11) * u * vv) / m66
    f0[3] = r * sec
    A = np.zeros((4, 4))
    A[0, 0], A[0, 1], A[0, 2] = -X_u / m11, m22 * r / m11, m22 * vv / m11
    A[1, 0], A[1, 1], A[1, 2] = -m11 * r / m22, -Y_v / m22, -m11 * u / m22
    A[2, 0], A[2, 1], A[2, 2] = -(m22 - m11) * vv / m66, -(m22 - m11) * u / m66, -N_r / m66
    A[3, 2] = sec
    B = np.zeros((4, 2))
    B[0, 0], B[0, 1] = 1.0 / m11, 1.0 / m11
    B[2, 0], B[2, 1] = l2 / m66, -l2 / m66
    return f0, A, B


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
    return _horizontal_model(horizontal_params(v), np.asarray(x, dtype=float), float(theta))


@njit(cache=True)
def _vertical_model(vp, x, u_r):
    m11, m33, m55, mzg, Z_w, M_q, WmB = vp[0], vp[1], vp[2], vp[3], vp[4], vp[5], vp[6]
    bg_z, bg_x, l1 = vp[7], vp[8], vp[9]
    w, q, th = x[0], x[1], x[2]
    sth, cth = math.sin(th), math.cos(th)
    f0 = np.empty(3)
    f0[0] = (-Z_w * w + (m11 * u_r + mzg * q) * q + WmB * cth) / m33
    f0[1] = (-M_q * q - (m11 - m33) * u_r * w - mzg * q * w - bg_z * sth - bg_x * cth) / m55
    f0[2] = q
    A = np.zeros((3, 3))
    A[0, 0], A[0, 1], A[0, 2] = -Z_w / m33, (m11 * u_r + 2.0 * mzg * q) / m33, -WmB * sth / m33
    A[1, 0] = (-(m11 - m33) * u_r - mzg * q) / m55
    A[1, 1] = (-M_q - mzg * w) / m55
    A[1, 2] = (-bg_z * cth + bg_x * sth) / m55
    A[2, 1] = 1.0
    B = np.zeros((3, 2))
    B[0, 0], B[0, 1] = 1.0 / m33, 1.0 / m33
    B[1, 0], B[1, 1] = l1 / m55, -l1 / m55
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
    return _vertical_model(vertical_params(v), np.asarray(x, dtype=float), float(u_r))


@njit(cache=True)
def _horizontal_first_move(hp, x0, theta, speed_ref, angle_ref, horizon, dt, speed_weight,
                           input_weight, t_max, u_init):
    """Eq. 10 at one state: model, condensed QP and :func:`box_qp` in one compiled call."""
    f0, A, B = _horizontal_model(hp, x0, theta)
    return _plane_first_move(f0, A, B, x0, 0, 3, speed_ref, angle_ref, horizon, dt,
                             speed_weight, input_weight, t_max, u_init)


@njit(cache=True)
def _vertical_first_move(vp, x0, u_r, speed_ref, angle_ref, horizon, dt, speed_weight,
                         input_weight, t_max, u_init):
    """Eq. 11 at one state: model, condensed QP and :func:`box_qp` in one compiled call."""
    f0, A, B = _vertical_model(vp, x0, u_r)
    return _plane_first_move(f0, A, B, x0, 0, 2, speed_ref, angle_ref, horizon, dt,
                             speed_weight, input_weight, t_max, u_init)


@njit(cache=True)
def _plane_first_move(f0, A, B, x0, speed_index, angle_index, speed_ref, angle_ref, horizon,
                      dt, speed_weight, input_weight, t_max, u_init):
    outputs = np.array([speed_index, angle_index])
    weights = np.array([speed_weight, 1.0])
    refs = np.array([speed_ref, angle_ref])
    H, f = tracking_qp(f0, A, B, x0, outputs, weights, refs, horizon, dt, input_weight)
    bound = np.full(2 * horizon, t_max)
    U, status, iterations = box_qp(H, f, -bound, bound, 50, 1e-10, u_init)
    m = U.shape[0]
    for i in range(m):
        if not math.isfinite(U[i]):
            return U, -1, iterations
    # next warm start: the plan shifted by one step, written into u_init in place
    for i in range(m - 2):
        u_init[i] = U[i + 2]
    return U, status, iterations


# ---------------------------------------------------------------------- the controllers
@dataclass
class PlaneMPC:
    """Linear time-varying MPC of one plane (shared machinery of eqs. 10 and 11).

    Outputs tracked: a speed (weight ``lambda``) and an angle (weight 1). ``solver`` picks
    the QP solver: ``"native"`` (compiled :func:`box_qp`, default) or ``"daqp"``.
    """

    vehicle: Vehicle
    settings: MPCSettings = field(default_factory=MPCSettings)
    stats: QPStats = field(default_factory=QPStats)

    speed_index: ClassVar[int] = 0  #: index of the tracked speed in the plane's state
    angle_index: ClassVar[int] = 0  #: index of the tracked angle in the plane's state

    def __post_init__(self):
        self._params = self._vehicle_params(self.vehicle)
        self.reset()

    def reset(self) -> None:
        """Forget the previous plan (the QP's warm start)."""
        self._warm = np.zeros(2 * self.settings.horizon)


    @staticmethod
    def _vehicle_params(vehicle: Vehicle) -> np.ndarray:
        raise NotImplementedError

    def _weight(self) -> float:
        raise NotImplementedError

    def _check(self, U, status, iterations):
        stats = self.stats
        stats.solves += 1
        stats.exitflag, stats.iterations = status, iterations
        if status < 1:
            stats.failures += 1
            self.reset()
            raise FloatingPointError(f"QP solver failed (status {status})")
        return U

    def solve_linearised(self, f0, A, B, x0, speed_ref, angle_ref):
        """Build and solve the condensed QP; returns the first move ``(2,)`` and the plan."""
        s = self.settings
        outputs = np.array([self.speed_index, self.angle_index])
        weights = np.array([self._weight(), 1.0])
        H, f = tracking_qp(f0, A, B, np.asarray(x0, dtype=float), outputs, weights,
                           np.array([speed_ref, angle_ref], dtype=float), s.horizon, s.dt,
                           s.input_weight)
        bound = np.full(2 * s.horizon, self.vehicle.T_max)
        U = self._check(*solve_box_qp(H, f, -bound, bound, s.qp_solver))
        return U[0:2].copy(), U


class HorizontalMPC(PlaneMPC):
    """Eq. (10): thrusts ``T1, T2`` tracking ``u_r,s`` (weight ``lambda_h``) and ``psi_s``."""

    speed_index = 0
    angle_index = 3

    _vehicle_params = staticmethod(horizontal_params)

    def _weight(self) -> float:
        return self.settings.surge_weight

    def solve(self, u_r: float, v_r: float, r: float, psi: float, theta: float,
              u_r_setpoint: float, psi_setpoint: float) -> np.ndarray:
        """First move ``[T1, T2]`` (N) for the measured horizontal state.

        Parameters are the measured relative surge and sway (m/s), yaw rate (rad/s), yaw and
        pitch (rad), and the setpoints (m/s, rad).
        """
        s = self.settings
        x0 = np.array([u_r, v_r, r, psi], dtype=float)
        psi_ref = psi + ssa(psi_setpoint - psi)
        if s.qp_solver != "native":
            f0, A, B = _horizontal_model(self._params, x0, float(theta))
            return self.solve_linearised(f0, A, B, x0, u_r_setpoint, psi_ref)[0]
        U, status, iterations = _horizontal_first_move(
            self._params, x0, float(theta), float(u_r_setpoint), float(psi_ref), s.horizon,
            s.dt, s.surge_weight, s.input_weight, self.vehicle.T_max, self._warm)
        return self._check(U, status, iterations)[0:2]


class VerticalMPC(PlaneMPC):
    """Eq. (11): thrusts ``T3, T4`` tracking ``w_r,s`` (weight ``lambda_v``) and ``theta_s``."""

    speed_index = 0
    angle_index = 2

    _vehicle_params = staticmethod(vertical_params)

    def _weight(self) -> float:
        return self.settings.heave_weight

    def solve(self, u_r: float, w_r: float, q: float, theta: float,
              w_r_setpoint: float, theta_setpoint: float) -> np.ndarray:
        """First move ``[T3, T4]`` (N) for the measured vertical state (m/s, rad/s, rad)."""
        s = self.settings
        x0 = np.array([w_r, q, theta], dtype=float)
        if s.qp_solver != "native":
            f0, A, B = _vertical_model(self._params, x0, float(u_r))
            return self.solve_linearised(f0, A, B, x0, w_r_setpoint, theta_setpoint)[0]
        U, status, iterations = _vertical_first_move(
            self._params, x0, float(u_r), float(w_r_setpoint), float(theta_setpoint),
            s.horizon, s.dt, s.heave_weight, s.input_weight, self.vehicle.T_max, self._warm)
        return self._check(U, status, iterations)[0:2]
