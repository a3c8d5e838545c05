"""LOS guidance in the horizontal (eq. 4) and vertical (eq. 12) planes, against hand values.

NED: x north, y east, z down. Cases are chosen so the expected angles are exact by geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf.guidance import (
    attack_angle,
    crab_angle,
    horizontal_cross_track_error,
    horizontal_path_angle,
    los_pitch_setpoint,
    los_yaw_setpoint,
    sideslip_angle,
    vertical_cross_track_error,
    vertical_path_angle,
)

ORIGIN = np.zeros(3)


# ---------------------------------------------------------------------- eq. 4
def test_horizontal_path_angle_hand_values():
    # atan2(dy, dx): north-east 45 deg, east 90 deg, south 180 deg, west -90 deg
    assert horizontal_path_angle(ORIGIN, np.array([10.0, 10.0, 3.0])) == pytest.approx(math.pi / 4)
    assert horizontal_path_angle(ORIGIN, np.array([0.0, 5.0, 0.0])) == pytest.approx(math.pi / 2)
    assert horizontal_path_angle(ORIGIN, np.array([-5.0, 0.0, 0.0])) == pytest.approx(math.pi)
    assert horizontal_path_angle(ORIGIN, np.array([0.0, -5.0, 0.0])) == pytest.approx(-math.pi / 2)
    # purely vertical segment: documented as 0
    assert horizontal_path_angle(ORIGIN, np.array([0.0, 0.0, 5.0])) == 0.0


def test_cross_track_error_sign_and_value():
    # Path from the origin to the north-east (gamma = 45 deg). The point (0, 2) lies east of
    # the origin, i.e. to the right (starboard) of a vehicle heading NE:
    # y_e = -0 * sin 45 + 2 cos 45 = sqrt(2) > 0.
    gamma = math.pi / 4
    assert horizontal_cross_track_error(np.array([0.0, 2.0, 0.0]), ORIGIN, gamma) == pytest.approx(
        math.sqrt(2.0))
    # a point on the path has y_e = 0; its mirror (2, 0) is to port: y_e = -sqrt(2)
    assert horizontal_cross_track_error(np.array([3.0, 3.0, 9.0]), ORIGIN, gamma) == pytest.approx(
        0.0, abs=1e-12)
    assert horizontal_cross_track_error(np.array([2.0, 0.0, 0.0]), ORIGIN, gamma) == pytest.approx(
        -math.sqrt(2.0))
    # path heading north from (5, 5): a vehicle at (7, 8) is 3 m east (starboard)
    assert horizontal_cross_track_error(np.array([7.0, 8.0, 0.0]), np.array([5.0, 5.0, 0.0]),
                                        0.0) == pytest.approx(3.0)


def test_los_yaw_setpoint_steers_back_to_the_path():
    # Path north (gamma = 0), vehicle 2 m to starboard, lookahead 2 m, no sideslip:
    # psi_s = 0 - atan(2 / 2) - 0 = -45 deg (turn to port, towards the path).
    assert los_yaw_setpoint(0.0, 2.0, 2.0, 0.0) == pytest.approx(-math.pi / 4)
    # on the path with a sideslip of +10 deg (drift to starboard): head 10 deg to port
    assert los_yaw_setpoint(0.0, 0.0, 2.0, math.radians(10)) == pytest.approx(math.radians(-10))
    # gamma 45 deg, y_e = 2 / sqrt(3): atan(y_e / 2) = atan(1 / sqrt(3)) = 30 deg: psi_s = 15 deg
    y_e = 2.0 / math.sqrt(3.0)
    assert los_yaw_setpoint(math.pi / 4, y_e, 2.0, 0.0) == pytest.approx(math.radians(15))


def test_sideslip_angle_hand_values():
    # beta = atan2(v, u cos(theta) + w sin(theta))
    assert sideslip_angle(np.array([1.0, 1.0, 0.0]), 0.0) == pytest.approx(math.pi / 4)
    # theta = 90 deg: the horizontal component along the heading is w: atan2(0.5, 0.5)
    assert sideslip_angle(np.array([0.3, 0.5, 0.5]), math.pi / 2) == pytest.approx(math.pi / 4)
    # theta = 60 deg, u = 1, w = 0: along-heading horizontal = 0.5, v = -0.5 -> -45 deg
    assert sideslip_angle(np.array([1.0, -0.5, 0.0]), math.pi / 3) == pytest.approx(-math.pi / 4)


def test_crab_angle_holds_the_course_against_a_cross_current():
    # Course north, current 0.1 m/s east, relative speed 0.2 m/s: the heading must point
    # 30 deg to port, since 0.2 sin(30 deg) = 0.1: beta_ss = course - psi = asin(0.5) = 30 deg.
    current = np.array([0.0, 0.1, 0.0])
    beta = crab_angle(current, 0.0, 0.2)
    assert beta == pytest.approx(math.pi / 6)
    psi = 0.0 - beta
    ground = 0.2 * np.array([math.cos(psi), math.sin(psi)]) + current[:2]
    assert ground[1] == pytest.approx(0.0, abs=1e-15)  # no drift across the course
    assert ground[0] == pytest.approx(0.2 * math.sqrt(3) / 2)
    # course east, current 0.1 north (from the course's view: to port): beta = -30 deg
    assert crab_angle(np.array([0.1, 0.0, 0.0]), math.pi / 2, 0.2) == pytest.approx(-math.pi / 6)
    # a current along the course needs no crab
    assert crab_angle(np.array([0.3, 0.0, 0.0]), 0.0, 0.2) == pytest.approx(0.0, abs=1e-15)


def test_crab_angle_saturates_when_no_heading_holds_the_course():
    assert crab_angle(np.array([0.0, 0.3, 0.0]), 0.0, 0.2) == pytest.approx(math.pi / 2)
    assert crab_angle(np.array([0.0, -0.3, 0.0]), 0.0, 0.2) == pytest.approx(-math.pi / 2)
    assert crab_angle(np.array([0.0, 0.1, 0.0]), 0.0, 0.0) == pytest.approx(math.pi / 2)
    assert crab_angle(np.zeros(3), 0.0, 0.0) == 0.0


# ---------------------------------------------------------------------- eq. 12
def test_vertical_path_angle_is_negative_when_descending():
    # descend 10 m over 10 m horizontally: gamma_v = atan2(0 - 10, 10) = -45 deg
    assert vertical_path_angle(ORIGIN, np.array([10.0, 0.0, 10.0])) == pytest.approx(-math.pi / 4)
    # lawnmower first leg (0,0,0) -> (30,0,10): -atan(1/3)
    assert vertical_path_angle(ORIGIN, np.array([30.0, 0.0, 10.0])) == pytest.approx(
        -math.atan(1.0 / 3.0))
    # ascend 4 m over the horizontal run |(3, 4)| = 5 m: gamma_v = atan2(4 - 0, 5) > 0
    assert vertical_path_angle(np.array([0.0, 0.0, 4.0]), np.array([3.0, 4.0, 0.0])) == (
        pytest.approx(math.atan2(4.0, 5.0)))
    assert vertical_path_angle(ORIGIN, np.array([0.0, 0.0, 5.0])) == pytest.approx(-math.pi / 2)


def test_vertical_cross_track_error_hand_values():
    gamma = -math.pi / 4  # descending 45 deg along x
    # on the path
    assert vertical_cross_track_error(np.array([5.0, 0.0, 5.0]), ORIGIN, gamma) == pytest.approx(
        0.0, abs=1e-12)
    # 2 m deeper than the path point (5, 0, 5): perpendicular distance 2 sin 45 = sqrt(2),
    # positive (below the path): 5 sin(-45) + 7 cos(-45) = 2 / sqrt(2)
    assert vertical_cross_track_error(np.array([5.0, 0.0, 7.0]), ORIGIN, gamma) == pytest.approx(
        math.sqrt(2.0))
    # level path, 1.5 m above it: z_e = -1.5
    assert vertical_cross_track_error(np.array([3.0, 4.0, 8.5]), np.array([0.0, 0.0, 10.0]),
                                      0.0) == pytest.approx(-1.5)


def test_attack_angle_hand_values():
    assert attack_angle(np.array([1.0, 0.3, 1.0])) == pytest.approx(math.pi / 4)
    assert attack_angle(np.array([math.sqrt(3.0), 0.0, -1.0])) == pytest.approx(-math.pi / 6)


def test_los_pitch_setpoint_signs():
    # Descending 45 deg path, on it, moving along it with the body level: ground velocity in
    # {b} = [1, 0, 1] -> alpha = 45 deg; flight-path angle theta - alpha = -45 deg = gamma_v,
    # so theta_s = gamma_v + 0 + alpha = 0 (keep level).
    gamma = -math.pi / 4
    alpha = attack_angle(np.array([1.0, 0.0, 1.0]))
    assert los_pitch_setpoint(gamma, 0.0, 2.0, alpha) == pytest.approx(0.0, abs=1e-12)
    # level path, vehicle 2 m below it (z_e = +2), lookahead 2, no attack angle:
    # theta_s = 0 + atan(1) = +45 deg: nose up, towards the path
    assert los_pitch_setpoint(0.0, 2.0, 2.0, 0.0) == pytest.approx(math.pi / 4)
    # 2 m above: nose down
    assert los_pitch_setpoint(0.0, -2.0, 2.0, 0.0) == pytest.approx(-math.pi / 4)
