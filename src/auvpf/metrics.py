"""Metrics of Table I and Fig. 5: energy, travel time, 3D cross-track error, energy per DOF.

Thrusts are held over each control period, so the integrals below are exact sums.
"""

from __future__ import annotations

import math

import numpy as np

from .simulation import SimulationResult


def propulsion_energy(log: np.ndarray, alpha: float, dt: float) -> float:
    """Propulsion energy ``int sum_i alpha T_i^2 dt`` (J) (eq. 3 integrated)."""
    t = np.column_stack((log["T1"], log["T2"], log["T3"], log["T4"]))
    return float(alpha * np.sum(t * t) * dt)


def energy_by_dof(log: np.ndarray, alpha: float, dt: float) -> dict[str, float]:
    """Energy per degree of freedom (J), as in the paper's Fig. 5.

    Since ``T1^2 + T2^2 = ((T1 + T2)^2 + (T1 - T2)^2) / 2``: surge from ``T1 + T2``, yaw from
    ``T1 - T2``, heave from ``T3 + T4``, pitch from ``T3 - T4``; the four add up to
    :func:`propulsion_energy` exactly.
    """
    c = 0.5 * alpha * dt
    return {
        "surge": float(c * np.sum((log["T1"] + log["T2"]) ** 2)),
        "yaw": float(c * np.sum((log["T1"] - log["T2"]) ** 2)),
        "heave": float(c * np.sum((log["T3"] + log["T4"]) ** 2)),
        "pitch": float(c * np.sum((log["T3"] - log["T4"]) ** 2)),
    }


def distance_to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance (m) of each of ``points`` (n, 3) to the segment ``a``-``b``."""
    ab = b - a
    L2 = float(ab @ ab)
    if L2 == 0.0:
        return np.linalg.norm(points - a, axis=1)
    s = np.clip((points - a) @ ab / L2, 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


def cross_track_error_3d(log: np.ndarray, waypoints: np.ndarray, radius: float) -> float:
    """Mean 3D cross-track error (m), Table I.

    Mean distance to the active 3D segment over the samples farther than ``radius`` from
    both of its waypoints (the paper: "when the vehicle is away from the waypoint by 2 m").
    NaN if no sample qualifies.
    """
    pos = np.column_stack((log["x"], log["y"], log["z"]))
    total, count = 0.0, 0
    for target in np.unique(log["target"]):
        sel = log["target"] == target
        a, b = waypoints[target - 1], waypoints[target]
        p = pos[sel]
        away = (np.linalg.norm(p - a, axis=1) > radius) & (np.linalg.norm(p - b, axis=1) > radius)
        if np.any(away):
            d = distance_to_segment(p[away], a, b)
            total += float(np.sum(d))
            count += int(d.size)
    return total / count if count else math.nan


def summarize(result: SimulationResult) -> dict:
    """The run's summary (what ``summary.json`` holds)."""
    v, log, dt = result.vehicle, result.log, result.dt
    return {
        "mission": result.mission.name,
        "method": result.method,
        "completed": bool(result.completed),
        "termination": result.termination,
        "waypoints_reached": int(result.waypoints_reached),
        "missed_waypoints": int(result.missed_waypoints),
        "waypoints_total": int(result.mission.n_segments),
        "energy_J": propulsion_energy(log, v.alpha, dt),
        "travel_time_s": float(result.travel_time_s) if result.completed else None,
        "cross_track_m": cross_track_error_3d(log, result.mission.waypoints,
                                              result.mission.acceptance_radius_m),
        "energy_by_dof_J": energy_by_dof(log, v.alpha, dt),
        "steps": int(result.steps),
        "solver_fallbacks": int(result.solver_fallbacks),
        "infeasible_setpoints": int(result.infeasible_setpoints),
    }
