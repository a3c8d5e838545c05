"""Closed-loop tests: waypoints visited, integrator convergence, regression, determinism."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from auvpf.controllers import make_controller
from auvpf.currents import ConstantCurrent
from auvpf.metrics import summarize
from auvpf.missions import inspection, make_mission
from auvpf.runlog import LOG_COLUMNS
from auvpf.setpoints import steady_state_thrusts
from auvpf.simulation import SimulationSettings, fly, plant_step, simulate
from auvpf.vehicle import default_vehicle, shipped_vehicle

V = default_vehicle()
REFERENCE = Path(__file__).parent / "data" / "reference_inspection.json"
#: Relative tolerance of the regression test: the stored numbers come from the same code; what
#: may differ across machines is floating-point summation order (numba / BLAS), orders of
#: magnitude below this.
REGRESSION_RTOL = 0.005


def _short_mission():
    # About 25 m of path with a climb, a descent and two turns.
    return make_mission([[0, 0, 0], [8, 0, 2], [8, 6, 1], [0, 6, 3]], name="short")


@pytest.mark.slow
@pytest.mark.parametrize("method", ["proposed", "los"])
@pytest.mark.parametrize("current", [(0.0, 0.0), (0.0417, 0.0963), (0.0841, -0.1718)])
def test_short_mission_visits_every_waypoint(method, current):
    mission = _short_mission()
    res = simulate(V, mission, make_controller(method, V), ConstantCurrent(*current))
    assert res.completed and res.termination == "completed"
    assert res.waypoints_reached == mission.n_segments
    # every target index was active at some point, in order
    assert list(np.unique(res.log["target"])) == [1, 2, 3]
    assert np.all(np.diff(res.log["target"]) >= 0)
    # thrusts within the limits, and the log has all named columns
    for name in ("T1", "T2", "T3", "T4"):
        assert np.max(np.abs(res.log[name])) <= V.T_max + 1e-12
    assert res.log.dtype.names == LOG_COLUMNS
    s = summarize(res)
    assert s["completed"] and s["travel_time_s"] > 0 and s["energy_J"] > 0
    assert s["cross_track_m"] < 0.5
    assert s["solver_fallbacks"] == 0


def test_steady_thrusts_hold_the_integrated_plant():
    # Eq. 6 thrusts, held for 20 s through the RK4 plant: velocity and pitch stay put.
    u_r, w_r, theta = 0.12, 0.04, 0.1
    thrusts = np.array(steady_state_thrusts(V, u_r, w_r, theta))
    x = np.zeros(12)
    x[4], x[6], x[8] = theta, u_r, w_r
    for k in range(200):
        x = plant_step(V, x, thrusts, ConstantCurrent(0.05, -0.02), 0.1 * k, 0.1, 4)
    np.testing.assert_allclose(x[6:12], [u_r, 0, w_r, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(x[3:6], [0, theta, 0], atol=1e-9)


@pytest.mark.slow
def test_halving_the_plant_step_changes_mission_energy_by_less_than_half_a_percent():
    # The roll mode is stiff (~45 1/s); 4 RK4 sub-steps per 0.1 s is the default.
    mission = inspection()
    cur = ConstantCurrent(0.0417, 0.0963)
    out = {}
    for substeps in (4, 8):
        res = simulate(V, mission, make_controller("proposed", V), cur,
                       settings=SimulationSettings(substeps=substeps))
        out[substeps] = summarize(res)
        assert res.completed
    rel = abs(out[8]["energy_J"] - out[4]["energy_J"]) / out[8]["energy_J"]
    assert rel < 0.005
    assert abs(out[8]["travel_time_s"] - out[4]["travel_time_s"]) <= 0.01 * out[8][
        "travel_time_s"]


def _inspection_summaries():
    cur = ConstantCurrent(0.0417, 0.0963)
    return {m: summarize(simulate(V, inspection(), make_controller(m, V), cur))
            for m in ("proposed", "los")}


@pytest.mark.slow
def test_inspection_mission_matches_stored_reference():
    """Regression: inspection mission at [0.0417, 0.0963] m/s, both methods.

    ``tests/data/reference_inspection.json`` was written by this code before any speed work;
    energy, travel time and cross-track error must stay within 0.5 %.
    """
    ref = json.loads(REFERENCE.read_text())
    got = _inspection_summaries()
    for method in ("proposed", "los"):
        for key in ("energy_J", "travel_time_s", "cross_track_m"):
            assert got[method][key] == pytest.approx(ref[method][key], rel=REGRESSION_RTOL), \
                (method, key)
        assert got[method]["completed"] is True
        assert got[method]["waypoints_reached"] == 12


@pytest.mark.slow
def test_same_inputs_give_identical_summaries():
    mission = _short_mission()
    cur = ConstantCurrent(0.03, -0.05)
    a = summarize(simulate(V, mission, make_controller("proposed", V), cur))
    b = summarize(simulate(V, mission, make_controller("proposed", V), cur))
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def test_controller_reused_across_runs_starts_fresh():
    # A second run with the same controller object gives the same result (no leaked state).
    mission = _short_mission()
    ctrl = make_controller("los", V)
    cur = ConstantCurrent(0.02, 0.02)
    a = summarize(simulate(V, mission, ctrl, cur))
    b = summarize(simulate(V, mission, ctrl, cur))
    assert a == b


def test_timeout_ends_the_run_with_completed_false():
    res = simulate(V, _short_mission(), make_controller("proposed", V), ConstantCurrent(),
                   settings=SimulationSettings(max_time_s=5.0))
    assert not res.completed and res.termination == "timeout"
    assert res.steps == 50
    assert summarize(res)["travel_time_s"] is None


class _FieldLike:
    """A current field that does not declare itself constant (the plant asks at every stage)."""

    def __init__(self, vx, vy):
        self.calls = 0
        self._v = np.array([vx, vy, 0.0])

    def velocity(self, position, t):
        self.calls += 1
        return self._v.copy()

    def gradient(self, position, t):
        return np.zeros((3, 3))

    def time_derivative(self, position, t):
        return np.zeros(3)


def test_general_current_fields_use_the_same_plant():
    # The compiled constant-current integrator and the generic per-stage path agree.
    mission = _short_mission()
    field = _FieldLike(0.04, -0.03)
    a = summarize(simulate(V, mission, make_controller("proposed", V), field))
    b = summarize(simulate(V, mission, make_controller("proposed", V),
                           ConstantCurrent(0.04, -0.03)))
    assert field.calls > 4 * a["steps"]  # asked at every RK4 stage
    for key in ("energy_J", "travel_time_s", "cross_track_m"):
        assert a[key] == pytest.approx(b[key], rel=1e-9)


@pytest.mark.parametrize("method", ["proposed", "eco"])
def test_fly_is_the_controller_for_the_mission_then_simulate(method):
    """``fly`` is the run every caller wrote out: the controller built for the mission (its
    lookahead and turn settings), then ``simulate``; the same log, bit for bit."""
    settings = SimulationSettings(max_time_s=20.0)
    mission = inspection()
    current = ConstantCurrent(0.0417, 0.0963)
    for vehicle in (default_vehicle(), shipped_vehicle("bluerov2_heavy")):
        by_hand = simulate(vehicle, mission, make_controller(method, vehicle, mission=mission),
                           current, settings=settings)
        flown = fly(method, vehicle, mission, current, settings=settings)
        assert flown.steps == by_hand.steps > 100
        assert flown.method == method and flown.vehicle is vehicle
        for name in LOG_COLUMNS:
            np.testing.assert_array_equal(flown.log[name], by_hand.log[name], err_msg=name)
