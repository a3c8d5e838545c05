"""One run of a sweep: build the disturbances, simulate, summarise into a row.

A run is exactly what ``auvpf run`` does (:func:`auvpf.simulation.simulate`, then
:func:`auvpf.metrics.summarize`) with the spec's vehicle, mission, method and current, plus
the run's uncertainty models (:mod:`auvpf.studies.uncertainty`) and the spec's thruster
faults (:attr:`~auvpf.studies.spec.SweepSpec.faults`, every run alike); with no uncertainty
and no faults the numbers are those of ``auvpf run`` to the bit. A run that a fault leaves
unable to follow the path is a row with ``termination = "uncontrollable"`` and ``completed``
false.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

from ..controllers import make_controller
from ..inputs import InputError
from ..metrics import summarize
from ..missions import Mission
from ..simulation import default_max_time, simulate
from .spec import CurrentCase, Run, SweepSpec
from .uncertainty import (
    current_estimate_for_run,
    navigation_for_run,
    perturbed_vehicle,
    sensor_navigation_for_run,
)

#: Degrees of freedom of the energy split (``summarize()["energy_by_dof_J"]``).
DOFS = ("surge", "heave", "pitch", "yaw")
#: Columns of ``results.parquet`` (one row per run) and their Arrow types.
COLUMNS: tuple[tuple[str, str], ...] = (
    ("run", "int64"),  # position in the product order
    ("mission", "string"),
    ("method", "string"),
    ("current", "string"),  # "[0.0417, 0.0963]" or the field file as the spec names it
    ("current_x_mps", "float64"),  # NaN for a current field
    ("current_y_mps", "float64"),
    ("sample", "int64"),
    ("seed", "int64"),
    ("energy_J", "float64"),  # propulsion (the paper's energy)
    # eq. 3's split by DOF (DROP-Sphere's layout); null for any other thruster layout
    *((f"energy_{d}_J", "float64") for d in DOFS),
    ("hotel_energy_J", "float64"),  # the vehicle's hotel_load_W over the run; 0 without one
    ("total_energy_J", "float64"),  # propulsion + hotel
    ("travel_time_s", "float64"),  # null if the path was not finished
    ("cross_track_m", "float64"),  # null if no sample qualified
    ("completed", "bool"),
    ("termination", "string"),
    ("waypoints_reached", "int64"),
    ("missed_waypoints", "int64"),
    ("waypoints_total", "int64"),
    ("solver_fallbacks", "int64"),
    ("infeasible_setpoints", "int64"),
    ("steps", "int64"),
    ("key", "string"),
    ("disturbance_key", "string"),
)
COLUMN_NAMES = tuple(name for name, _ in COLUMNS)


def arrow_schema():
    """The :mod:`pyarrow` schema of :data:`COLUMNS`."""
    import pyarrow as pa

    return pa.schema([(name, pa.type_for_alias(kind)) for name, kind in COLUMNS])


def _current_field(case: CurrentCase, mission, max_time_s: float | None):
    """The current field of a case for a mission (a field file is loaded in the mission's box
    over its time limit, as ``auvpf run`` loads it), built once per process."""
    if case.is_constant:
        return _field_for(case, (), 0.0, None, None)
    duration = default_max_time(mission) if max_time_s is None else max_time_s
    return _field_for(case, tuple(map(tuple, mission.waypoints.tolist())),
                      mission.acceptance_radius_m, mission.origin, duration)


@lru_cache(maxsize=8)
def _field_for(case: CurrentCase, waypoints: tuple, acceptance_radius_m: float, origin,
               duration_s: float | None):
    if case.is_constant:
        return case.build()
    import numpy as np

    mission = Mission(np.array(waypoints), acceptance_radius_m=acceptance_radius_m,
                      origin=origin)
    return case.build(mission, duration_s)


def _finite_or_none(value):
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def simulate_run(spec: SweepSpec, run: Run):
    """Simulate one run; returns the :class:`~auvpf.simulation.SimulationResult`."""
    entry = spec.missions[run.mission_index]
    mission = entry.mission
    truth = _current_field(spec.currents[run.current_index], mission, spec.max_time_s)
    settings = spec.controller_settings(mission)
    dt = settings.mpc.dt  # the control period: the grid of the Gauss-Markov processes
    u = spec.uncertainty
    vehicle = perturbed_vehicle(spec.vehicle, u.model, spec.seed, run.disturbance_key)
    controller = make_controller(run.method, vehicle, settings)
    estimate = current_estimate_for_run(truth, u.current_estimate, spec.seed,
                                        run.disturbance_key, dt)
    navigation = navigation_for_run(u.position, spec.seed, run.disturbance_key, dt)
    if u.sensors is not None:
        navigation = sensor_navigation_for_run(u, mission, spec.seed, run.disturbance_key, dt)
    return simulate(spec.vehicle, mission, controller, truth,
                    current_estimate=None if estimate is truth else estimate,
                    settings=spec.simulation_settings(), navigation=navigation,
                    faults=spec.faults)


def run_row(spec: SweepSpec, run: Run) -> dict:
    """Simulate one run and return its row of ``results.parquet`` (:data:`COLUMNS`)."""
    summary = summarize(simulate_run(spec, run))
    case = spec.currents[run.current_index]
    row = {
        "run": run.index, "mission": summary["mission"], "method": run.method,
        "current": case.label, "current_x_mps": case.vx, "current_y_mps": case.vy,
        "sample": run.sample, "seed": spec.seed, "energy_J": summary["energy_J"],
        **{f"energy_{d}_J": summary["energy_by_dof_J"].get(d) for d in DOFS},
        "hotel_energy_J": summary["hotel_energy_J"], "total_energy_J": summary["total_energy_J"],
        "travel_time_s": _finite_or_none(summary["travel_time_s"]),
        "cross_track_m": _finite_or_none(summary["cross_track_m"]),
    }
    for name in ("completed", "termination", "waypoints_reached", "missed_waypoints",
                 "waypoints_total", "solver_fallbacks", "infeasible_setpoints", "steps"):
        row[name] = summary[name]
    row["key"] = run.key
    row["disturbance_key"] = run.disturbance_key
    return row


def run_batch(spec: SweepSpec, runs: Sequence[Run]) -> list[dict]:
    """The rows of a batch of runs, in the batch's order (the unit of work of the engines)."""
    return [run_row(spec, run) for run in runs]


def check_model_draws(spec: SweepSpec) -> None:
    """Draw every run's controller model now, so an invalid draw is a bad input (exit 2)
    before anything is written rather than a failure in the middle of the sweep."""
    if spec.uncertainty.model is None or not spec.uncertainty.model.active:
        return
    for key in dict.fromkeys(run.disturbance_key for run in spec.runs()):
        try:
            perturbed_vehicle(spec.vehicle, spec.uncertainty.model, spec.seed, key)
        except InputError as exc:  # named by the spec file that asked for the model error
            field = "uncertainty.model" + (f" ({exc.field})" if exc.field else "")
            raise InputError(spec.source or "spec", field, exc.message) from None
