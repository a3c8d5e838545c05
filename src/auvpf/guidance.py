"""Line-of-sight guidance in the horizontal (eq. 4) and vertical (eq. 12) planes.

All angles in rad, positions in m (NED). ``wp_prev`` is the last-visited waypoint
``WP_{i-1}`` and ``wp_next`` the target ``WP_i``. The functions are compiled (numba) so that the
controllers' compiled step calls the same code; positions are NumPy arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
def los_yaw_setpoint(gamma_h: float, y_e: float, lookahead: float, beta: float) -> float:
    """Eq. (4), LOS yaw angle setpoint ``psi_s = gamma_p^h - atan(y_e / Delta_h) - beta`` (rad)."""
    return gamma_h - math.atan(y_e / lookahead) - beta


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
