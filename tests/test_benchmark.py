"""The benchmark suite (:mod:`auvpf.benchmark`): the side-by-side comparison's structure and
accuracy, the nonlinear reference MPC's model, the samplers and the results table.

No timing assertions: speed is measured by ``make bench``, never by a timed test. The tests
that need CasADi or do-mpc (the ``bench`` extra) are skipped without them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf import benchmark as bench
from auvpf.controllers import Segment, make_controller
from auvpf.simulation import LOG_DTYPE
from auvpf.vehicle import default_vehicle

V = default_vehicle()
#: First-move tolerance of ours against the nonlinear reference (N): 0.13 % of T_max. The
#: benchmark's lawnmower samples stay below 2e-3 N; a wrong model or cost would be off by
#: tenths of a newton.
FIRST_MOVE_TOL_N = 1e-2

PROBLEMS = {
    "horizontal": [
        # at rest, speed up and turn: thrusts saturate
        bench.PlaneProblem("horizontal", [0.0, 0.0, 0.0, 0.0], 0.0, 0.3, 0.5),
        # mid-turn at a course transition of the lawnmower (from its log)
        bench.PlaneProblem("horizontal", [0.127, 0.06, -0.232, 1.282], 0.012, 0.136, 0.481),
        # yaw setpoint across +-pi: tracked as 3.1 + 0.083 rad, not -3.1
        bench.PlaneProblem("horizontal", [0.2, 0.01, 0.0, 3.1], 0.05, 0.2, -3.1),
    ],
    "vertical": [
        bench.PlaneProblem("vertical", [0.0, 0.0, 0.0], 0.0, 0.0, 0.3),
        bench.PlaneProblem("vertical", [0.05, 0.003, 0.029], 0.133, 0.05, 0.031),
        bench.PlaneProblem("vertical", [-0.037, -0.004, -0.033], 0.203, -0.037, -0.2),
    ],
}


# ---------------------------------------------------------------------- no optional packages
def test_yaw_reference_is_unwrapped_like_our_mpc():
    p = PROBLEMS["horizontal"][2]
    assert p.angle_reference == pytest.approx(3.1 + (2.0 * math.pi - 6.2))
    assert PROBLEMS["vertical"][2].angle_reference == -0.2


def test_plane_problem_checks_its_state():
    with pytest.raises(ValueError, match="4 values"):
        bench.PlaneProblem("horizontal", [0.0, 0.0, 0.0], 0.0, 0.1, 0.0)
    with pytest.raises(ValueError, match="plane"):
        bench.PlaneProblem("lateral", [0.0, 0.0, 0.0], 0.0, 0.1, 0.0)


def test_our_plan_is_what_solve_returns_and_costs_no_more_than_zero_thrust():
    for plane, problems in PROBLEMS.items():
        mpc = bench.our_mpc(V, plane)
        for p in problems:
            plan = bench.our_plan(V, p)
            assert plan.shape == (10, 2)
            assert np.all(np.abs(plan) <= V.T_max + 1e-9)
            np.testing.assert_allclose(plan[0], bench.our_first_move(mpc, p), atol=1e-8)
            assert bench.plan_cost(V, p, plan) <= bench.plan_cost(V, p, np.zeros((10, 2)))


def _log(n: int = 200) -> np.ndarray:
    """A synthetic log: on its setpoints except a yaw error at rows 50-59 and 120."""
    log = np.zeros(n, dtype=LOG_DTYPE)
    log["t"] = 0.1 * np.arange(n)
    log["u_r"] = log["u_r_s"] = 0.2
    log["target"] = 1
    log["psi_s"][50:60] = np.linspace(1.0, 0.1, 10)
    log["psi_s"][120] = 0.5
    log["theta_s"][150] = 0.3
    return log


def test_problems_from_log_are_evenly_spaced_and_read_the_setpoints():
    log = _log()
    sets = bench.problems_from_log(log, 5)
    assert [p.log_index for p in sets["horizontal"]] == [0, 50, 100, 149, 199]
    h, v = sets["horizontal"][1], sets["vertical"][1]
    np.testing.assert_array_equal(h.x0, [0.2, 0.0, 0.0, 0.0])
    assert (h.speed_setpoint, h.angle_setpoint, h.parameter) == (0.2, 1.0, 0.0)
    assert (v.plane, v.parameter, v.speed_setpoint) == ("vertical", 0.2, 0.0)


def test_transient_problems_are_the_worst_states_kept_apart():
    log = _log()
    # rows 51-59 have the next-largest yaw errors but are within 10 steps of row 50
    picked = bench.transient_problems_from_log(log, "horizontal", count=2, min_separation=10)
    assert [p.log_index for p in picked] == [50, 120]
    close = bench.transient_problems_from_log(log, "horizontal", count=2, min_separation=1)
    assert [p.log_index for p in close] == [50, 51]
    vertical = bench.transient_problems_from_log(log, "vertical", count=1)
    assert vertical[0].log_index == 150


def test_helpers():
    assert bench.relative_difference(101.0, 100.0) == pytest.approx(0.01)
    assert bench.relative_difference(None, 1.0) is None
    assert bench.relative_difference(1.0, 0.0) is None
    s = bench.timing_summary_us([1000, 2000, 3000])
    assert (s["median"], s["max"], s["n"]) == (2.0, 3.0, 3)
    assert bench.timing_summary_us([])["median"] is None


def test_results_table_shows_missing_entries_as_na():
    results = {"quick": True, "machine": {"versions": {"numpy": "2", "casadi": None}},
               "controller_step_us": {"proposed": {"median": 30.0, "p99": 80.0, "max": 200.0,
                                                   "n": 10}},
               "plant_step_us": {"median": 20.0, "p99": 30.0, "max": 40.0, "n": 10},
               "table1_wall_s": None, "side_by_side": None, "nmpc_loop": None,
               "notes": ["casadi is not installed"]}
    text = bench.format_results_table(results)
    assert "proposed" in text and "30.0" in text
    assert "casadi n/a" in text
    assert "side by side: n/a" in text and "NMPC in the loop: n/a" in text
    assert text.endswith("\n")


# ---------------------------------------------------------------------- CasADi + IPOPT
def test_casadi_model_is_auvpfs_plane_model():
    pytest.importorskip("casadi")
    mismatch = bench.casadi_model_mismatch(V, samples=50)
    assert mismatch["horizontal"] < 1e-12 and mismatch["vertical"] < 1e-12


@pytest.mark.parametrize("plane", bench.PLANES)
def test_side_by_side_matches_the_nonlinear_reference(plane):
    pytest.importorskip("casadi")
    out = bench.side_by_side(V, PROBLEMS[plane], with_do_mpc=False, repeats=1)
    for key in ("ours_solve_us_median", "ipopt_solve_us_median", "do_mpc_solve_us_median",
                "speedup_vs_ipopt", "speedup_vs_do_mpc", "first_move_diff_max_N",
                "first_move_diff_median_N", "cost_rel_diff_median", "per_problem"):
        assert key in out
    assert out["samples"] == len(out["per_problem"]) == 3
    assert out["ipopt_failures"] == 0
    assert out["do_mpc_solve_us_median"] is None and out["speedup_vs_do_mpc"] is None
    assert out["first_move_diff_max_N"] < FIRST_MOVE_TOL_N
    assert out["ours_plan_vs_solve_max_N"] < 1e-8
    # the reference is the optimum of the nonlinear problem: ours costs no less (round-off)
    for row in out["per_problem"]:
        assert row["cost_ours"] >= row["cost_ipopt"] * (1.0 - 1e-9)
    assert out["cost_rel_diff_median"] < 1e-3
    assert out["saturated"] >= 1  # the first problem starts from rest


def test_nonlinear_mpcs_drop_into_a_controller():
    pytest.importorskip("casadi")
    ctrl = bench.nmpc_controller("proposed", V)
    ours = make_controller("proposed", V)
    state = np.zeros(12)
    current = np.array([0.0417, 0.0963, 0.0])
    segment = Segment(np.zeros(3), np.array([30.0, 0.0, 10.0]))
    for _ in range(2):
        a = ctrl.step(state, current, segment)
        b = ours.step(state, current, segment)
        assert a.thrusts.shape == (4,)
        assert np.all(np.abs(a.thrusts) <= V.T_max)
        assert a.setpoints == b.setpoints
        np.testing.assert_allclose(a.thrusts, b.thrusts, atol=FIRST_MOVE_TOL_N)
        state = state + 0.01
    assert len(ctrl.horizontal_mpc.solve_times_ns) == 2
    assert ctrl.solver_fallbacks == 0


# ---------------------------------------------------------------------- do-mpc
@pytest.mark.parametrize("plane", bench.PLANES)
def test_do_mpc_solves_the_same_problem(plane):
    pytest.importorskip("casadi")
    pytest.importorskip("do_mpc")
    problem = PROBLEMS[plane][1]
    dompc = bench.DoMPCPlaneMPC(V, plane)
    move, elapsed_ns = dompc.first_move(problem)
    ref = bench.NonlinearPlaneMPC(V, plane).solve_problem(problem)
    assert ref.success and elapsed_ns > 0
    np.testing.assert_allclose(move, ref.plan[0], atol=1e-6)
