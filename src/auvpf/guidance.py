"""Line-of-sight guidance in the horizontal (eq. 4) and vertical (eq. 12) planes.

All angles in rad, positions in m (NED). ``wp_prev`` is the last-visited waypoint
``WP_{i-1}`` and ``wp_next`` the target ``WP_i``. The functions are compiled (numba) so that the
controllers' compiled step calls the same code; positions are NumPy arrays. The exception is
:func:`closest_point_on_segment` (the projection onto a segment), vectorised NumPy for whole
logs.

Besides the paper's laws, two that need no current knowledge (the ``ilos`` and ``alos``
methods, :mod:`auvpf.controllers`; derivations in ``docs/baselines.md``):

* integral LOS (ILOS; Borhaug, Pavlov and Pettersen 2008; Lekkas and Fossen 2014):
  :func:`ilos_yaw_setpoint`, :func:`ilos_pitch_setpoint` and the integral state's rate
  :func:`ilos_integral_rate`;
* adaptive LOS (ALOS; Fossen 2023 in the horizontal plane, Fossen and Aguiar 2024 in 3D): the
  setpoints are eqs. 4 and 12 with the crab-angle estimates in place of ``beta`` and ``alpha``
  (:func:`los_yaw_setpoint`, :func:`los_pitch_setpoint`), the estimates move by
  :func:`alos_estimate_rate`, kept in their bound by :func:`projection`.

The laws' forms are those of Fossen's MSS toolbox (``GNC/ILOSpsi.m``, ``GNC/ALOSpsi.m``,
``GNC/ALOS3D.m``, github.com/cybergalactic/MSS), which cites the papers below.

References
----------
E. Borhaug, A. Pavlov and K. Y. Pettersen, "Integral LOS control for path following of
underactuated marine surface vessels in the presence of constant ocean currents", Proc. 47th
IEEE CDC, 2008, pp. 4984-4991.
A. M. Lekkas and T. I. Fossen, "Integral LOS path following for curved paths based on a
monotone cubic Hermite spline parametrization", IEEE Trans. Control Syst. Technol. 22(6),
2014, pp. 2287-2301.
T. I. Fossen, "An adaptive line-of-sight (ALOS) guidance law for path following of aircraft
and marine craft", IEEE Trans. Control Syst. Technol. 31(6), 2023, pp. 2887-2894.
T. I. Fossen and A. P. Aguiar, "A uniform semiglobal exponential stable adaptive
line-of-sight (ALOS) guidance law for 3-D path following", Automatica 163, 2024, 111556.
M. Krstic, I. Kanellakopoulos and P. Kokotovic, *Nonlinear and Adaptive Control Design*,
Wiley, 1995 (the parameter projection).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def closest_point_on_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point of the segment ``a``-``b`` nearest to each of ``points`` (m, NED).

    The orthogonal projection ``a + s (b - a)``, ``s = (p - a).(b - a) / |b - a|^2`` clipped to
    ``[0, 1]`` (the segment's ends); a zero-length segment is its point (``s = 0``). NumPy,
    vectorised over many points (the metrics and figures of a whole log), not compiled.

    Parameters
    ----------
    points : numpy.ndarray (n, 3)
        Positions (m).
    a, b : numpy.ndarray (3,) or (n, 3)
        The segment's start and end (m): one segment, or one per point.

    Returns
    -------
    numpy.ndarray (n, 3)
        The nearest points of the segments (m).
    """
    points = np.asarray(points, dtype=float)
    a = np.broadcast_to(np.asarray(a, dtype=float), points.shape)
    ab = np.broadcast_to(np.asarray(b, dtype=float), points.shape) - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    s = np.einsum("ij,ij->i", points - a, ab) / np.where(L2 > 0.0, L2, 1.0)
    s = np.clip(np.where(L2 > 0.0, s, 0.0), 0.0, 1.0)
    return a + s[:, None] * ab


@njit(cache=True)
def horizontal_path_angle(wp_prev: np.ndarray, wp_next: np.ndarray) -> float:
    """Path-tangential angle ``gamma_p^h = atan2(WP_i^y - WP_{i-1}^y, WP_i^x - WP_{i-1}^x)``.

    Part of eq. (4). Returns 0 for a purely vertical segment (no horizontal direction).
    """
    return math.atan2(wp_next[1] - wp_prev[1], wp_next[0] - wp_prev[0])


@njit(cache=True)
def horizontal_cross_track_error(position: np.ndarray, wp_prev: np.ndarray,
                                 gamma_h: float) -> float:
    """Cross-track error ``y_e = -(x - WP^x) sin(gamma) + (y - WP^y) cos(gamma)`` (m), eq. (4).

    Positive when the vehicle is to starboard of (to the right of) the path direction.
    """
    return (-(position[0] - wp_prev[0]) * math.sin(gamma_h)
            + (position[1] - wp_prev[1]) * math.cos(gamma_h))


@njit(cache=True)
def sideslip_angle(ground_velocity_body: np.ndarray, theta: float) -> float:
    """Sideslip under currents ``beta = atan2(v, u cos(theta) + w sin(theta))`` (rad), eq. (4).

    Parameters
    ----------
    ground_velocity_body : numpy.ndarray
        ``[u_r + u_c, v_r + v_c, w_r + w_c]`` (m/s): velocity over ground in {b}.
    theta : float
        Pitch angle (rad).
    """
    u, v, w = ground_velocity_body[0], ground_velocity_body[1], ground_velocity_body[2]
    return math.atan2(v, u * math.cos(theta) + w * math.sin(theta))


@njit(cache=True)
def crab_angle(current_ned: np.ndarray, course: float, relative_speed: float) -> float:
    """Steady-state sideslip (crab) angle ``beta_ss`` (rad) that makes the course ``course``.

    A vehicle moving through the water at ``relative_speed`` (m/s) along its heading ``psi``,
    carried by the horizontal current, moves over ground along ``course`` when
    ``relative_speed * sin(psi - course) + V_c^perp = 0`` with
    ``V_c^perp = -V_c^x sin(course) + V_c^y cos(course)``; so
    ``beta_ss = course - psi = asin(V_c^perp / relative_speed)``.

    This replaces the measured sideslip of eq. (4) by default: it depends on the current
    estimate and the relative-speed setpoint only, so it closes no loop through the heading
    (the measured one made a slow vehicle spin on the spot in a strong current). When
    ``|V_c^perp| >= relative_speed`` no heading holds the course; the result saturates at
    ``+-pi/2`` (head straight across the current).
    """
    v_perp = -current_ned[0] * math.sin(course) + current_ned[1] * math.cos(course)
    if relative_speed <= 1e-9:
        return 0.0 if abs(v_perp) < 1e-12 else math.copysign(0.5 * math.pi, v_perp)
    ratio = max(-1.0, min(1.0, v_perp / relative_speed))
    return math.asin(ratio)


@njit(cache=True)
def los_course(gamma_h: float, y_e: float, lookahead: float) -> float:
    """The course eq. (4) steers for, ``chi_d = gamma_p^h - atan(y_e / Delta_h)`` (rad)."""
    return gamma_h - math.atan(y_e / lookahead)


@njit(cache=True)
def los_yaw_setpoint(gamma_h: float, y_e: float, lookahead: float, beta: float) -> float:
    """Eq. (4), LOS yaw angle setpoint ``psi_s = gamma_p^h - atan(y_e / Delta_h) - beta`` (rad)."""
    return los_course(gamma_h, y_e, lookahead) - beta


@njit(cache=True)
def vertical_path_angle(wp_prev: np.ndarray, wp_next: np.ndarray) -> float:
    """Vertical path angle ``gamma_p^v = atan2(WP_{i-1}^z - WP_i^z, horizontal length)``, eq. (12).

    Negative for a descending segment (z grows downwards).
    """
    dxy = math.hypot(wp_next[0] - wp_prev[0], wp_next[1] - wp_prev[1])
    return math.atan2(wp_prev[2] - wp_next[2], dxy)


@njit(cache=True)
def vertical_cross_track_error(position: np.ndarray, wp_prev: np.ndarray,
                               gamma_v: float) -> float:
    """Vertical cross-track error of eq. (12) (m).

    ``z_e = sqrt((x - WP^x)^2 + (y - WP^y)^2) sin(gamma_v) + (z - WP^z) cos(gamma_v)``;
    positive when the vehicle is below (deeper than) the path.
    """
    dxy = math.hypot(position[0] - wp_prev[0], position[1] - wp_prev[1])
    return dxy * math.sin(gamma_v) + (position[2] - wp_prev[2]) * math.cos(gamma_v)


@njit(cache=True)
def attack_angle(ground_velocity_body: np.ndarray) -> float:
    """Angle of attack under currents ``alpha = atan2(w_r + w_c, u_r + u_c)`` (rad), eq. (12)."""
    return math.atan2(ground_velocity_body[2], ground_velocity_body[0])


@njit(cache=True)
def los_pitch_setpoint(gamma_v: float, z_e: float, lookahead: float, alpha: float) -> float:
    """Eq. (12), LOS pitch setpoint ``theta_s = gamma_p^v + atan(z_e / Delta_v) + alpha`` (rad)."""
    return gamma_v + math.atan(z_e / lookahead) + alpha


@njit(cache=True)
def ilos_yaw_setpoint(gamma_h: float, y_e: float, lookahead: float, sigma: float,
                      y_int: float) -> float:
    """Integral LOS yaw setpoint ``psi_s = gamma_p^h - atan((y_e + sigma y_int) / Delta_h)`` (rad).

    Borhaug et al. (2008) (the form of MSS ``ILOSpsi.m``): eq. 4 without the sideslip term,
    the cross-track error ``y_e`` (m) augmented by ``sigma y_int`` (``sigma`` in m/s, the
    integral state ``y_int`` in s, :func:`ilos_integral_rate`). On a straight path with a
    constant cross-current the integral state settles where ``atan(sigma y_int / Delta_h)``
    is the crab angle ``beta_ss`` (:func:`crab_angle`), with ``y_e = 0``.
    """
    return gamma_h - math.atan((y_e + sigma * y_int) / lookahead)


@njit(cache=True)
def ilos_pitch_setpoint(gamma_v: float, z_e: float, lookahead: float, sigma: float,
                        z_int: float) -> float:
    """Integral LOS pitch setpoint ``theta_s = gamma_p^v + atan((z_e + sigma z_int) / Delta_v)``.

    The law of :func:`ilos_yaw_setpoint` in the vertical plane (rad): eq. 12 without the
    attack angle, ``z_e`` (m, positive below the path) augmented by ``sigma z_int``. The
    integral state settles where ``atan(sigma z_int / Delta_v)`` is the attack angle that
    the vehicle flies at on the path.
    """
    return gamma_v + math.atan((z_e + sigma * z_int) / lookahead)


@njit(cache=True)
def ilos_integral_rate(error: float, lookahead: float, sigma: float, integral: float) -> float:
    """Rate of the ILOS integral state ``d/dt e_int = Delta e / (Delta^2 + (e + sigma e_int)^2)``.

    Borhaug et al. (2008): ``error`` is ``y_e`` or ``z_e`` (m), ``integral`` the state (s),
    ``lookahead`` ``Delta`` (m), ``sigma`` (m/s); the result is dimensionless (s/s). The
    denominator grows with the augmented error, so the state integrates slowly while the
    vehicle is far from the path (the anti-windup of the law) and at ``e / Delta`` near it;
    it stops only on the path (``e = 0``), at any value of the state.
    """
    augmented = error + sigma * integral
    return lookahead * error / (lookahead * lookahead + augmented * augmented)


@njit(cache=True)
def projection(estimate: float, update: float, bound: float, margin: float) -> float:
    """Smooth parameter projection ``Proj(theta_hat, tau)`` of a scalar estimate.

    Krstic, Kanellakopoulos and Kokotovic (1995), as used by Fossen (2023) for the ALOS crab
    estimate: ``tau`` unchanged while ``|theta_hat| <= M`` or ``tau`` points back inside;
    otherwise ``(1 - c) tau`` with ``c = min(1, (theta_hat^2 - M^2) / ((M + eps)^2 - M^2))``,
    which fades the update out between ``M`` and ``M + eps``, so that an estimate that starts
    within ``M`` never leaves ``[-(M + eps), M + eps]``.

    Parameters
    ----------
    estimate : float
        ``theta_hat`` (rad).
    update : float
        ``tau``, the unprojected update direction (here the cross-track error, m).
    bound, margin : float
        ``M`` (rad, > 0) and ``eps`` (rad, > 0).
    """
    if abs(estimate) > bound and estimate * update > 0.0:
        outer = bound + margin
        c = min(1.0, (estimate * estimate - bound * bound) / (outer * outer - bound * bound))
        return (1.0 - c) * update
    return update


@njit(cache=True)
def alos_estimate_rate(error: float, lookahead: float, gain: float, estimate: float,
                       bound: float, margin: float) -> float:
    """Rate of the ALOS crab-angle estimate (rad/s).

    Fossen (2023), horizontal plane, ``d/dt beta_hat = gamma_h Delta_h / sqrt(Delta_h^2 +
    y_e^2) Proj(beta_hat, y_e)``; Fossen and Aguiar (2024) add the vertical plane, ``d/dt
    alpha_hat = gamma_v Delta_v / sqrt(Delta_v^2 + z_e^2) Proj(alpha_hat, z_e)``. ``error`` is
    ``y_e`` or ``z_e`` (m), ``gain`` ``gamma`` (1/(m s)), ``estimate`` ``beta_hat`` or
    ``alpha_hat`` (rad), ``bound`` and ``margin`` the projection's ``M`` and ``eps``
    (:func:`projection`). The setpoints are eq. 4 with ``beta = beta_hat`` and eq. 12 with
    ``alpha = alpha_hat`` (:func:`los_yaw_setpoint`, :func:`los_pitch_setpoint`); on a straight
    path with a constant cross-current ``beta_hat`` settles at the crab angle of
    :func:`crab_angle`, with ``y_e = 0``.
    """
    scale = lookahead / math.sqrt(lookahead * lookahead + error * error)
    return gain * scale * projection(estimate, error, bound, margin)
