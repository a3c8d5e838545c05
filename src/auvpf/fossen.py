"""Fossen's kinematics and kinetics toolbox: one compiled, pure function per concept.

Names, argument order and equation numbers follow Fossen, *Handbook of Marine Craft
Hydrodynamics and Motion Control* (2nd ed., 2021) and his Python Vehicle Simulator
(``Smtrx``, ``Rzyx``, ``Tzyx``, ``m2c``, ``gvect``, ``ssa``, ``sat``), so that a reader with the
book open finds each equation. NED earth frame {n}, body frame {b} with x forward, y
starboard, z down; SI units (m, rad, N, N m, kg, s).

Every function is compiled with numba (they run inside the plant's RK4 loop and the compiled
controller step) and is pure: arrays in, new arrays out. They can be called from Python too;
``rk4.py_func`` is the same RK4 step as plain Python, for right-hand sides that numba cannot
compile (CasADi symbols, Python current fields).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Indices into the 12-state vector ``x = [eta; nu_r]`` of the plant and the controllers:
#: ``eta = [x, y, z, phi, theta, psi]`` (NED position, m; Euler angles, rad) and
#: ``nu_r = [u_r, v_r, w_r, p, q, r]`` (body-frame velocity relative to the water, m/s, and
#: angular velocity, rad/s), Fossen's eq. 2.19 order; :data:`auvpf.runlog.STATE_COLUMNS` names
#: the same entries. numba reads them as compile-time constants.
I_X, I_Y, I_Z, I_PHI, I_THETA, I_PSI, I_U, I_V, I_W, I_P, I_Q, I_R = range(12)


@njit(cache=True)
def Smtrx(a: np.ndarray) -> np.ndarray:  # noqa: N802 (Fossen's name)
    """Skew-symmetric matrix ``S(a)`` with ``S(a) b = a x b`` (Fossen eq. 2.10)."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2] = -a[2], a[1]
    S[1, 0], S[1, 2] = a[2], -a[0]
    S[2, 0], S[2, 1] = -a[1], a[0]
    return S


@njit(cache=True)
def Rzyx(phi: float, theta: float, psi: float) -> np.ndarray:  # noqa: N802
    """Rotation matrix from {b} to {n}, zyx convention (Fossen eq. 2.18); angles in rad."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0] = cpsi * cth
    R[0, 1] = -spsi * cphi + cpsi * sth * sphi
    R[0, 2] = spsi * sphi + cpsi * cphi * sth
    R[1, 0] = spsi * cth
    R[1, 1] = cpsi * cphi + sphi * sth * spsi
    R[1, 2] = -cpsi * sphi + sth * spsi * cphi
    R[2, 0] = -sth
    R[2, 1] = cth * sphi
    R[2, 2] = cth * cphi
    return R


@njit(cache=True)
def Tzyx(phi: float, theta: float) -> np.ndarray:  # noqa: N802
    """Euler-angle rate transformation, ``Theta_dot = T(Theta) omega`` (Fossen eq. 2.28).

    Singular at ``theta = +-90 deg`` (returns non-finite entries there).
    """
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    T = np.zeros((3, 3))
    T[0, 0], T[0, 1], T[0, 2] = 1.0, sphi * tth, cphi * tth
    T[1, 1], T[1, 2] = cphi, -sphi
    T[2, 1], T[2, 2] = sphi / cth, cphi / cth
    return T


@njit(cache=True)
def eulerang(phi: float, theta: float, psi: float) -> np.ndarray:
    """6-DOF transformation ``J(eta) = diag(R(Theta), T(Theta))`` (Fossen eq. 2.40)."""
    J = np.zeros((6, 6))
    J[0:3, 0:3] = Rzyx(phi, theta, psi)
    J[3:6, 3:6] = Tzyx(phi, theta)
    return J


@njit(cache=True)
def m2c(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Coriolis-centripetal matrix ``C(nu)`` from a 6x6 mass matrix (Fossen eq. 3.46).

    Applied to ``M = M_RB + M_A`` and the relative velocity it gives ``C_RB(nu_r) + C_A(nu_r)``,
    the term ``f_c(nu_r) = C(nu_r) nu_r`` of the paper's eq. 1b.
    """
    Ms = 0.5 * (M + M.T)
    dt_dnu1 = np.zeros(3)
    dt_dnu2 = np.zeros(3)
    for i in range(3):
        for j in range(6):
            dt_dnu1[i] += Ms[i, j] * nu[j]
            dt_dnu2[i] += Ms[i + 3, j] * nu[j]
    S1 = Smtrx(dt_dnu1)
    C = np.zeros((6, 6))
    C[0:3, 3:6] = -S1
    C[3:6, 0:3] = -S1
    C[3:6, 3:6] = -Smtrx(dt_dnu2)
    return C


@njit(cache=True)
def gvect(W: float, B: float, theta: float, phi: float, r_bg: np.ndarray,
          r_bb: np.ndarray) -> np.ndarray:
    """Restoring forces and moments ``g(eta)`` of a submerged body (Fossen eq. 4.6).

    Parameters
    ----------
    W, B : float
        Weight and buoyancy (N).
    theta, phi : float
        Pitch and roll (rad).
    r_bg, r_bb : numpy.ndarray
        Centres of gravity and of buoyancy in {b} (m).

    Returns
    -------
    numpy.ndarray
        ``[X, Y, Z, K, M, N]`` (N, N m), on the left-hand side of the equations of motion.
    """
    sth, cth = math.sin(theta), math.cos(theta)
    sphi, cphi = math.sin(phi), math.cos(phi)
    xg, yg, zg = r_bg[0], r_bg[1], r_bg[2]
    xb, yb, zb = r_bb[0], r_bb[1], r_bb[2]
    g = np.empty(6)
    g[0] = (W - B) * sth
    g[1] = -(W - B) * cth * sphi
    g[2] = -(W - B) * cth * cphi
    g[3] = -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi
    g[4] = (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi
    g[5] = -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth
    return g


@njit(cache=True)
def ssa(angle):
    """Smallest signed angle: ``angle`` (rad, a float or an array) wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def sat(x: np.ndarray, x_max: float) -> np.ndarray:
    """Saturation: each element of ``x`` clipped to ``[-x_max, x_max]`` (a new array).

    Hand-written because ``np.clip`` costs about 10 us on four numbers from Python, and this
    runs every control step; ``tests/test_vehicle.py`` compares it with ``np.clip``.
    """
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = min(max(x[i], -x_max), x_max)
    return out


@njit(cache=True, inline="always")
def rk4(f, t: float, x, h: float, args):
    """One classical 4th-order Runge-Kutta step of ``x_dot = f(t, x, args)`` over ``h`` (s).

    In compiled code ``f`` is a compiled function named at the call site; the step is inlined
    there (``inline="always"``), so the caller stays cacheable (a function passed as a value
    would not be). ``rk4.py_func`` is the same step for any Python callable and any ``x``
    with ``+`` and ``*`` (NumPy arrays, CasADi symbols).
    """
    k1 = f(t, x, args)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1, args)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2, args)
    k4 = f(t + h, x + h * k3, args)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
