"""Metrics of Table I and Fig. 5 on hand-made logs (named columns, as the simulator writes)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf.metrics import (
    cross_track_error_3d,
    distance_to_segment,
    energy_by_dof,
    propulsion_energy,
)

DTYPE = np.dtype([("x", float), ("y", float), ("z", float), ("T1", float), ("T2", float),
                  ("T3", float), ("T4", float), ("target", np.int32)])


def _log(rows):
    log = np.zeros(len(rows), dtype=DTYPE)
    for i, row in enumerate(rows):
        for key, value in row.items():
            log[i][key] = value
    return log


def test_propulsion_energy_hand_value():
    # alpha = 0.5, dt = 0.1: T = [1, 2, 3, 4] for one period, zero for the next:
    # 0.5 * (1 + 4 + 9 + 16) * 0.1 = 1.5 J
    log = _log([{"T1": 1, "T2": 2, "T3": 3, "T4": 4}, {}])
    assert propulsion_energy(log, 0.5, 0.1) == pytest.approx(1.5, rel=1e-15)
    # with the DROP-Sphere alpha: 0.4052 * 30 * 0.1 = 1.2156 J
    assert propulsion_energy(log, 0.4052, 0.1) == pytest.approx(1.2156, rel=1e-12)


def test_energy_by_dof_hand_values_and_sum():
    # c = alpha dt / 2 = 0.025: surge (1 + 2)^2 c = 0.225, yaw (1 - 2)^2 c = 0.025,
    # heave (3 + 4)^2 c = 1.225, pitch (3 - 4)^2 c = 0.025; total 1.5 J
    log = _log([{"T1": 1, "T2": 2, "T3": 3, "T4": 4}])
    e = energy_by_dof(log, 0.5, 0.1)
    assert e == pytest.approx({"surge": 0.225, "yaw": 0.025, "heave": 1.225, "pitch": 0.025})
    assert sum(e.values()) == pytest.approx(propulsion_energy(log, 0.5, 0.1), rel=1e-14)


def test_energy_by_dof_adds_up_on_random_logs():
    rng = np.random.default_rng(4)
    log = np.zeros(5000, dtype=DTYPE)
    for k in ("T1", "T2", "T3", "T4"):
        log[k] = rng.uniform(-7.86, 7.86, len(log))
    e = energy_by_dof(log, 0.4052, 0.1)
    assert set(e) == {"surge", "yaw", "heave", "pitch"}
    assert all(v >= 0 for v in e.values())
    assert sum(e.values()) == pytest.approx(propulsion_energy(log, 0.4052, 0.1), rel=1e-12)


def test_distance_to_segment_hand_values():
    a, b = np.zeros(3), np.array([10.0, 0.0, 0.0])
    pts = np.array([[5.0, 3.0, 4.0],    # beside the middle: sqrt(9 + 16) = 5
                    [-3.0, 0.0, 4.0],   # before a: |(-3, 0, 4)| = 5
                    [13.0, 4.0, 0.0],   # past b: |(3, 4, 0)| = 5
                    [2.0, 0.0, 0.0]])   # on the segment: 0
    np.testing.assert_allclose(distance_to_segment(pts, a, b), [5, 5, 5, 0], atol=1e-12)
    # a degenerate segment is a point
    np.testing.assert_allclose(distance_to_segment(pts[:1], a, a), [math.sqrt(25 + 25)])


def test_cross_track_error_3d_hand_log():
    wps = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]])
    log = _log([
        {"x": 1.0, "y": 0.5, "z": 0.0, "target": 1},   # within 2 m of WP_0: left out
        {"x": 5.0, "y": 1.0, "z": 0.0, "target": 1},   # 1 m from segment 0-1
        {"x": 5.0, "y": 0.0, "z": -3.0, "target": 1},  # 3 m above it
        {"x": 10.5, "y": 5.0, "z": 0.0, "target": 2},  # 0.5 m from segment 1-2
        {"x": 10.0, "y": 9.0, "z": 0.0, "target": 2},  # within 2 m of WP_2: left out
    ])
    # mean of 1, 3 and 0.5 = 1.5 m
    assert cross_track_error_3d(log, wps, 2.0) == pytest.approx(1.5)
    # with a 0.1 m radius all five count: (0.5 + 1 + 3 + 0.5 + 0) / 5 = 1.0 m
    assert cross_track_error_3d(log, wps, 0.1) == pytest.approx(1.0)
    # nothing away from the waypoints: NaN
    assert math.isnan(cross_track_error_3d(log[:1], wps, 2.0))
