"""Metrics of Table I and Fig. 5: energy, travel time, 3D cross-track error, energy per DOF.

Thrusts are held over each control period, so the integrals below are exact sums.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .guidance import closest_point_on_segment
from .simulation import SimulationResult


def propulsion_energy(log: np.ndarray, alpha: float, dt: float) -> float:
    """Propulsion energy ``int sum_i alpha T_i^2 dt`` (J) (eq. 3 integrated), eq. 2's layout.

    The power is :func:`auvpf.vehicle.quadratic_power` summed over the thrusters and the rows,
    with the common ``alpha`` and ``dt`` factored out of the sum (Table I's rounding;
    ``tests/test_one_home.py`` checks that it agrees with the sum of the powers).
    """
    t = np.column_stack((log["T1"], log["T2"], log["T3"], log["T4"]))
    return float(alpha * np.sum(t * t) * dt)


def hotel_energy(hotel_load_W: float, steps: int, dt: float) -> float:
    """Energy of the hotel load over the run (J): ``P_hotel`` times the logged time."""
    return float(hotel_load_W * steps * dt)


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
    """Euclidean distance (m) of each of ``points`` (n, 3) to the segment ``a``-``b``.

    ``a`` and ``b`` are one segment (3,) or one segment per point (n, 3); a zero-length
    segment is its point. The nearest point is :func:`auvpf.guidance.closest_point_on_segment`.
    """
    return np.linalg.norm(points - closest_point_on_segment(points, a, b), axis=1)


def cross_track_error_3d(log: np.ndarray, waypoints: np.ndarray, radius: float) -> float:
    """Mean 3D cross-track error (m), Table I.

    Mean distance to the active 3D segment over the samples farther than ``radius`` from
    both of its waypoints (the paper: "when the vehicle is away from the waypoint by 2 m").
    NaN if no sample qualifies. Vectorised over the samples: the cost does not grow with the
    number of waypoints.
    """
    if len(log) == 0:
        return math.nan
    pos = np.column_stack((log["x"], log["y"], log["z"]))
    target = np.asarray(log["target"], dtype=np.int64)
    a, b = waypoints[target - 1], waypoints[target]
    away = (np.linalg.norm(pos - a, axis=1) > radius) & (np.linalg.norm(pos - b, axis=1) > radius)
    if not np.any(away):
        return math.nan
    return float(np.mean(distance_to_segment(pos[away], a[away], b[away])))


def summarize(result: SimulationResult) -> dict:
    """The run's summary (what ``summary.json`` holds).

    ``energy_J`` is propulsion energy (eq. 3 integrated, comparable with the paper);
    ``hotel_energy_J`` the plant vehicle's hotel load over the run and ``total_energy_J`` the
    sum;
    ``waypoints_total`` counts the waypoints to reach, ``WP_1 .. WP_Nw`` (the start ``WP_0``
    is not one); ``travel_time_s`` is the time at which the path was finished (None if it was
    not); ``provenance`` says how the run was made.
    """
    v, log, dt = result.vehicle, result.log, result.dt
    legacy = v.is_legacy_layout
    if legacy:  # eq. 2's layout: eq. 3's power and its split by DOF
        energy, by_dof, per_thruster = propulsion_energy(log, v.alpha, dt), \
            energy_by_dof(log, v.alpha, dt), {}
    else:  # any other layout: each thruster's power model, and energy by thruster
        per_thruster = {"energy_by_thruster_J": layout_energy(result)}
        energy, by_dof = float(sum(per_thruster["energy_by_thruster_J"].values())), {}
    finished = result.termination in ("completed", "missed_waypoints")
    out = {
        "mission": result.mission.name,
        "method": result.method,
        "completed": bool(result.completed),
        "termination": result.termination,
        "waypoints_reached": int(result.waypoints_reached),
        "missed_waypoints": int(result.missed_waypoints),
        "waypoints_total": int(result.waypoints_total),
        "energy_J": energy,
        "hotel_energy_J": hotel_energy(v.hotel_load_W, len(log), dt),
        "travel_time_s": float(result.travel_time_s) if finished else None,
        "cross_track_m": cross_track_error_3d(log, result.mission.waypoints,
                                              result.mission.acceptance_radius_m),
        "energy_by_dof_J": by_dof,
        **per_thruster,
        "steps": int(result.steps),
        "solver_fallbacks": int(result.solver_fallbacks),
        "infeasible_setpoints": int(result.infeasible_setpoints),
    }
    out["total_energy_J"] = out["energy_J"] + out["hotel_energy_J"]
    out.update(current_columns(result.current))
    if not getattr(result.current, "is_constant", False):
        out["current_field"] = current_field_record(result.current)
    out["provenance"] = provenance(result)
    if not legacy:
        out["provenance"]["vehicle"]["layout"] = v.layout_dict()
    out.update(navigation_errors(result))
    return out


def navigation_errors(result: SimulationResult) -> dict:
    """The navigation filter's errors against the truth (empty for a run without a filter).

    ``navigation_error_rms_m`` and ``navigation_error_max_m``: the 3D distance between the
    estimated and the true position over the log's rows (m); ``current_estimate_error_rms_mps``:
    the RMS of the horizontal current estimate's error at the vehicle (m/s). None when the run
    has no rows.
    """
    nav = getattr(result, "navigation", None)
    if nav is None:
        return {}
    log = result.log
    if not len(log):
        return {"navigation_error_rms_m": None, "navigation_error_max_m": None,
                "current_estimate_error_rms_mps": None}
    err = np.sqrt((nav["x_hat"] - log["x"]) ** 2 + (nav["y_hat"] - log["y"]) ** 2
                  + (nav["z_hat"] - log["z"]) ** 2)
    cerr2 = (nav["V_c_x_hat"] - log["V_c_x"]) ** 2 + (nav["V_c_y_hat"] - log["V_c_y"]) ** 2
    return {"navigation_error_rms_m": float(np.sqrt(np.mean(err ** 2))),
            "navigation_error_max_m": float(np.max(err)),
            "current_estimate_error_rms_mps": float(np.sqrt(np.mean(cerr2)))}
def layout_energy(result: SimulationResult) -> dict[str, float]:
    """Propulsion energy of each thruster (J) of a layout: its power model
    (:func:`auvpf.vehicle.thruster_power`) summed over the log (thrusts held per period)."""
    from .runlog import thrust_columns
    from .vehicle import thruster_power

    v, log = result.vehicle, result.log
    T = np.column_stack([log[c] for c in thrust_columns(v.n_thrusters)])
    power = thruster_power(v, T) if len(log) else np.zeros((0, v.n_thrusters))
    return {t.name: float(np.sum(power[:, i]) * result.dt) for i, t in enumerate(v.thrusters)}


def current_columns(current) -> dict:
    """``current_x_mps``, ``current_y_mps`` of a constant current (empty for other fields)."""
    if getattr(current, "is_constant", False) and hasattr(current, "vx"):
        return {"current_x_mps": float(current.vx), "current_y_mps": float(current.vy)}
    return {}


def _described(field) -> dict | None:
    """``field.describe()`` (a JSON-able dict), or None for a field without one."""
    describe = getattr(field, "describe", None)
    return describe() if callable(describe) else None


def current_field_record(current) -> dict:
    """``kind``, ``file``, ``origin_deg`` and ``start_time`` of a current field (JSON-able)."""
    d = _described(current) or {"kind": type(current).__name__}
    return {"kind": d.get("kind"), "file": d.get("path"), "origin_deg": d.get("origin_deg"),
            "start_time": d.get("start_time")}


def provenance(result: SimulationResult) -> dict:
    """How a run was made: auvpf's version, the vehicle, mission, current and settings."""
    from . import __version__

    current = _described(result.current) or {"kind": type(result.current).__name__}
    estimate = result.current_estimate
    return {
        "auvpf_version": __version__,
        "vehicle": {"name": result.vehicle.name, "parameters": result.vehicle.as_dict()},
        "controller_vehicle": "the plant's vehicle" if result.controller_vehicle in
        (None, result.vehicle) else {"name": result.controller_vehicle.name,
                                     "parameters": result.controller_vehicle.as_dict()},
        "mission": {"name": result.mission.name, "source": result.mission.source,
                    "waypoints": int(len(result.mission.waypoints)),
                    "acceptance_radius_m": float(result.mission.acceptance_radius_m)},
        "current": current,
        "current_estimate": "true current" if estimate is result.current
        else (_described(estimate) or type(estimate).__name__),
        "controller_settings": _settings_dict(result.controller_settings),
        "simulation_settings": _settings_dict(result.settings),
        "control_period_s": float(result.dt),
        "max_time_s": float(result.max_time_s),
    }


def _settings_dict(settings) -> dict:
    return dataclasses.asdict(settings) if dataclasses.is_dataclass(settings) else {}
