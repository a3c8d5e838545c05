"""The benchmark suite (:mod:`auvpf.bench`): the problems read from a log, the side-by-side
comparison's structure and accuracy, the nonlinear reference MPC's model, the samplers, the
waypoint scaling, the results table and the ``--out`` checks of ``auvpf bench``.

No timing assertions: speed is measured by ``make bench``, never by a timed test. The tests
that need CasADi or do-mpc (the ``bench`` extra) are skipped without them.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from auvpf.bench import command, compare, problems, reference, suite, timing
from auvpf.bench.memory import process_tree, pss_kb
from auvpf.bench.problems import PLANES, PlaneProblem
from auvpf.cli import main
from auvpf.controllers import Segment, make_controller
from auvpf.currents import ConstantCurrent, SumCurrent
from auvpf.fossen import rk4
from auvpf.missions import get_mission
from auvpf.mpc import HorizontalMPC, VerticalMPC
from auvpf.runlog import LOG_DTYPE
from auvpf.simulation import SimulationSettings, simulate
from auvpf.vehicle import default_vehicle

V = default_vehicle()
#: First-move tolerance of ours against the nonlinear reference (N): 0.13 % of T_max. The
#: benchmark's lawnmower samples stay below 2e-3 N; a wrong model or cost would be off by
#: tenths of a newton.
FIRST_MOVE_TOL_N = 1e-2

PROBLEMS = {
    "horizontal": [
        # at rest, speed up and turn: thrusts saturate
        PlaneProblem(HorizontalMPC, [0.0, 0.0, 0.0, 0.0], 0.0, 0.3, 0.5),
        # mid-turn at a course transition of the lawnmower (from its log)
        PlaneProblem(HorizontalMPC, [0.127, 0.06, -0.232, 1.282], 0.012, 0.136, 0.481),
        # yaw setpoint across +-pi: tracked as 3.1 + 0.083 rad, not -3.1
        PlaneProblem(HorizontalMPC, [0.2, 0.01, 0.0, 3.1], 0.05, 0.2, -3.1),
    ],
    "vertical": [
        PlaneProblem(VerticalMPC, [0.0, 0.0, 0.0], 0.0, 0.0, 0.3),
        PlaneProblem(VerticalMPC, [0.05, 0.003, 0.029], 0.133, 0.05, 0.031),
        PlaneProblem(VerticalMPC, [-0.037, -0.004, -0.033], 0.203, -0.037, -0.2),
    ],
}


# ---------------------------------------------------------------------- no optional packages
def test_yaw_reference_is_unwrapped_like_our_mpc():
    p = PROBLEMS["horizontal"][2]
    assert p.angle_reference == pytest.approx(3.1 + (2.0 * math.pi - 6.2))
    assert PROBLEMS["vertical"][2].angle_reference == pytest.approx(-0.2, abs=1e-15)


def test_plane_problem_checks_its_state():
    with pytest.raises(ValueError, match="4 values"):
        PlaneProblem(HorizontalMPC, [0.0, 0.0, 0.0], 0.0, 0.1, 0.0)
    with pytest.raises(ValueError, match="PlaneMPC class"):
        PlaneProblem("horizontal", [0.0, 0.0, 0.0], 0.0, 0.1, 0.0)


def _solve(mpc, p: PlaneProblem) -> np.ndarray:
    """The controller-facing ``solve`` of each MPC class on a problem (its own arguments)."""
    x = p.x0
    if isinstance(mpc, HorizontalMPC):
        return mpc.solve(x[0], x[1], x[2], x[3], p.parameter, p.speed_setpoint,
                         p.angle_setpoint)
    return mpc.solve(p.parameter, x[0], x[1], x[2], p.speed_setpoint, p.angle_setpoint)


def test_our_plan_is_what_solve_returns_and_costs_no_more_than_zero_thrust():
    for key, cls in PLANES.items():
        mpc = cls(V)
        for p in PROBLEMS[key]:
            plan = problems.our_plan(mpc, p)
            assert plan.shape == (10, 2)
            assert np.all(np.abs(plan) <= V.T_max + 1e-9)
            mpc.reset()
            np.testing.assert_allclose(plan[0], _solve(mpc, p), atol=1e-8)
            assert problems.plan_cost(mpc, p, plan) <= problems.plan_cost(mpc, p,
                                                                         np.zeros((10, 2)))
    with pytest.raises(ValueError, match="VerticalMPC problem"):
        problems.our_plan(HorizontalMPC(V), PROBLEMS["vertical"][0])


def test_plan_cost_substeps_converge():
    mpc = HorizontalMPC(V)
    p = PROBLEMS["horizontal"][1]
    plan = problems.our_plan(mpc, p)
    one, many = problems.plan_cost(mpc, p, plan), problems.plan_cost(mpc, p, plan, 8)
    assert one == pytest.approx(many, rel=1e-3)


def _log(n: int = 200) -> np.ndarray:
    """A synthetic log: on its setpoints except a yaw error at rows 50-59 and 120."""
    log = np.zeros(n, dtype=LOG_DTYPE)
    log["t"] = 0.1 * np.arange(n)
    log["u_r"] = log["u_r_s"] = 0.2
    log["target"] = 1
    log["psi_s"][50:60] = np.linspace(1.0, 0.1, 10)
    log["psi_s"][120] = 0.5
    log["theta_s"][150] = 0.3
    log["T1"], log["T4"] = 1.5, -0.5
    return log


def test_problems_from_log_are_evenly_spaced_and_read_the_columns_the_mpc_names():
    log = _log()
    sets = problems.problems_from_log(log, 5)
    assert [p.log_index for p in sets["horizontal"]] == [0, 50, 100, 149, 199]
    h, v = sets["horizontal"][1], sets["vertical"][1]
    np.testing.assert_array_equal(h.x0, [0.2, 0.0, 0.0, 0.0])
    assert (h.plane, h.speed_setpoint, h.angle_setpoint, h.parameter) == \
        (HorizontalMPC, 0.2, 1.0, 0.0)
    assert (v.plane, v.parameter, v.speed_setpoint) == (VerticalMPC, 0.2, 0.0)
    np.testing.assert_array_equal(h.logged_thrusts, [1.5, 0.0])
    np.testing.assert_array_equal(v.logged_thrusts, [0.0, -0.5])


def test_transient_problems_are_the_worst_states_kept_apart():
    log = _log()
    horizontal = HorizontalMPC(V)
    # rows 51-59 have the next-largest yaw errors but are within 10 steps of row 50
    picked = problems.transient_problems_from_log(log, horizontal, count=2, min_separation=10)
    assert [p.log_index for p in picked] == [50, 120]
    close = problems.transient_problems_from_log(log, horizontal, count=2, min_separation=1)
    assert [p.log_index for p in close] == [50, 51]
    vertical = problems.transient_problems_from_log(log, VerticalMPC(V), count=1)
    assert vertical[0].log_index == 150


def _short_run(seconds: float):
    """The first ``seconds`` (s) of the inspection mission, proposed, at the bench current."""
    return simulate(V, get_mission("inspection"), make_controller("proposed", V),
                    ConstantCurrent(*suite.BENCH_CURRENT),
                    settings=SimulationSettings(max_time_s=seconds))


def test_our_cold_plan_reproduces_the_closed_loop_thrusts():
    """A problem read from a real log gives the thrusts the compiled controller applied."""
    result = _short_run(20.0)
    sets = problems.problems_from_log(result.log, 8)
    for key, cls in PLANES.items():
        mpc = cls(V)
        for p in sets[key]:
            plan = problems.our_plan(mpc, p)
            np.testing.assert_allclose(plan[0], p.logged_thrusts, atol=1e-6)


def test_helpers():
    assert compare.relative_difference(101.0, 100.0) == pytest.approx(0.01)
    assert compare.relative_difference(None, 1.0) is None
    assert compare.relative_difference(1.0, 0.0) is None
    assert compare.relative_difference(math.nan, 1.0) is None
    s = timing.timing_summary_us([1000, 2000, 3000])
    assert (s["median"], s["max"], s["n"]) == (2.0, 3.0, 3)
    assert timing.timing_summary_us([])["median"] is None
    info = timing.machine_info()
    assert {"date_utc", "platform", "cpu_count", "versions", "git"} <= set(info)


@pytest.mark.skipif(not os.path.exists("/proc/self/smaps_rollup"), reason="Linux /proc only")
def test_process_tree_and_pss_of_this_process():
    assert process_tree(os.getpid())[0] == os.getpid()
    assert pss_kb(os.getpid()) > 0
    assert pss_kb(2**31 - 1) == 0  # no such process


def test_controller_and_plant_step_timing_structure():
    current = ConstantCurrent(*suite.BENCH_CURRENT)
    result = _short_run(5.0)
    steps = timing.time_controller_steps(V, result, current, warmup_steps=5)
    assert steps["n"] == result.steps == 50
    assert steps["replay_max_thrust_diff_N"] == pytest.approx(0.0, abs=1e-9)
    plant = timing.time_plant_steps(V, result, current)
    assert (plant["n"], plant["dt_s"], plant["substeps"]) == (50, 0.1, 4)
    assert plant["median"] > 0.0


def test_plant_steps_in_turn_time_a_grid_and_its_sum_with_a_tide():
    current = ConstantCurrent(*suite.BENCH_CURRENT)
    result = _short_run(3.0)
    grid = timing.grid_like(current, get_mission("inspection"), spacing_m=10.0)
    out = timing.time_plant_steps_in_turn(V, result, {
        "grid": grid, "grid_tide": SumCurrent((grid, timing.tide_like()))}, rounds=2)
    assert set(out) == {"grid", "grid_tide"}
    for row in out.values():
        assert row["n"] == result.steps == 30 and row["median"] > 0.0


def test_results_table_shows_the_grid_and_tide_plant_step():
    row = {"median": 50.0, "p99": 60.0, "max": 70.0, "n": 10}
    results = {"plant_step_us": {"constant": row, "grid": row,
                                 "grid_tide": {**row, "median": 55.0}, "grid_ratio": 1.0,
                                 "grid_tide_ratio": 1.1}}
    text = suite.format_results_table(results)
    assert "plant, gridded + tidal (a sum)" in text and "55.0" in text
    assert "gridded + tidal / gridded plant step: 1.10x" in text


def test_waypoint_scaling_structure():
    out = timing.time_waypoint_scaling(V, counts=(2, 50), line_m=((0.0, 0.0, 0.0),
                                                                   (10.0, 0.0, 1.0)))
    assert [r["waypoints"] for r in out["runs"]] == [2, 50]
    assert [r["segments"] for r in out["runs"]] == [1, 49]
    for run in out["runs"]:
        assert run["completed"] and run["termination"] == "completed"
        assert run["wall_s"] == pytest.approx(run["simulate_s"] + run["summarize_s"])
        assert run["wall_s"] > 0.0 and run["steps"] > 0
    assert out["runs"][1]["waypoints_reached"] == 49
    assert out["wall_ratio"] == pytest.approx(out["runs"][1]["wall_s"] / out["runs"][0]["wall_s"])
    assert out["wall_ratio_of"] == [50, 2]
    assert out["length_m"] == pytest.approx(math.hypot(10.0, 1.0))
    # the same line and method: the energy barely depends on how the line is split
    energies = [r["energy_J"] for r in out["runs"]]
    assert energies[1] == pytest.approx(energies[0], rel=0.05)


def test_results_table_shows_missing_entries_as_na():
    results = {"quick": True, "machine": {"versions": {"numpy": "2", "casadi": None}},
               "controller_step_us": {"proposed": {"median": 30.0, "p99": 80.0, "max": 200.0,
                                                   "n": 10}},
               "plant_step_us": {"constant": {"median": 20.5, "p99": 30.0, "max": 40.0,
                                              "n": 10}},
               "table1_wall_s": None, "side_by_side": None, "nmpc_loop": None,
               "waypoint_scaling": None, "notes": ["casadi is not installed"]}
    text = suite.format_results_table(results)
    assert "proposed" in text and "30.0" in text and "20.5" in text
    assert "casadi n/a" in text
    assert "side by side: n/a" in text and "NMPC in the loop: n/a" in text
    assert "waypoint scaling: n/a" in text
    assert text.endswith("\n")


def test_results_table_shows_the_waypoint_scaling():
    scaling = {"length_m": 400.0, "method": "proposed", "wall_ratio": 1.03,
               "wall_ratio_of": [10000, 2],
               "runs": [{"waypoints": 2, "segments": 1, "wall_s": 2.0, "steps": 40621,
                         "completed": True},
                        {"waypoints": 10000, "segments": 9999, "wall_s": 2.06,
                         "steps": 40622, "completed": True}]}
    text = suite.format_results_table({"waypoint_scaling": scaling})
    assert "10,000 waypoints" in text and "2.06" in text and "40622" in text
    assert "ratio 10,000 / 2 waypoints" in text and "1.03" in text


# ---------------------------------------------------------------------- auvpf bench --out
def _bench(argv, capsys):
    code = main(["bench", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _assert_refused(code, out, err):
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --out: "), err


def test_bench_out_refuses_an_existing_folder(tmp_path, capsys):
    (tmp_path / "bench").mkdir()
    before = sorted(tmp_path.rglob("*"))
    code, out, err = _bench(["--quick", "--out", str(tmp_path / "bench")], capsys)
    _assert_refused(code, out, err)
    assert "is a folder" in err
    assert sorted(tmp_path.rglob("*")) == before


@pytest.mark.parametrize("name", [".", "..", "results/", "results/."])
def test_bench_out_refuses_folder_names(tmp_path, capsys, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    code, out, err = _bench(["--quick", "--out", name], capsys)
    _assert_refused(code, out, err)
    assert "folder" in err
    assert list(tmp_path.iterdir()) == []


def test_bench_out_refuses_a_file_as_parent(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("x")
    code, out, err = _bench(["--quick", "--out", str(tmp_path / "notes.txt" / "r.json")],
                            capsys)
    _assert_refused(code, out, err)
    assert "not a folder" in err
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]
    assert (tmp_path / "notes.txt").read_text() == "x"


def test_bench_out_refuses_a_non_writable_folder(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):  # root writes anyway: use a folder nobody can write
            target = "/proc/auvpf-bench/results.json"
            if sys.platform != "linux" or not os.path.isdir("/proc"):
                pytest.skip("no non-writable folder (running as root without /proc)")
        else:
            target = str(locked / "sub" / "results.json")
        code, out, err = _bench(["--quick", "--out", target], capsys)
        _assert_refused(code, out, err)
        assert "cannot write" in err
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o700)


def test_bench_out_refuses_a_device(capsys):
    if not os.path.exists("/dev/null"):
        pytest.skip("no /dev/null")
    code, out, err = _bench(["--quick", "--out", "/dev/null"], capsys)
    _assert_refused(code, out, err)
    assert "not a regular file" in err


def test_check_out_file_accepts_a_new_file_in_a_new_folder(tmp_path):
    path = suite.check_out_file(str(tmp_path / "a" / "b" / "results.json"))
    assert path.name == "results.json"
    assert list(tmp_path.iterdir()) == []  # nothing created, the probe removed


def test_bench_parser_has_the_suites_arguments():
    from auvpf.cli import build_parser

    args = build_parser().parse_args(["bench", "--quick"])
    assert args.quick and command.out_file(args) == command.DEFAULT_QUICK_OUT
    assert command.out_file(build_parser().parse_args(["bench"])) == command.DEFAULT_OUT


@pytest.mark.parametrize("argv, expected", [
    (["--quick"], os.path.join("results", "bench_quick.json")),
    ([], os.path.join("bench", "results.json")),
    (["--quick", "--out", os.path.join("bench", "results.json")],
     os.path.join("bench", "results.json")),
])
def test_bench_quick_leaves_the_committed_results_alone(tmp_path, monkeypatch, capsys, argv,
                                                        expected):
    """--quick writes to results/ (ignored) by default; bench/results.json needs --out."""
    written = []

    def fake_run(path, quick=False, progress=None):
        written.append((Path(path), quick))
        return {"quick": quick}

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(suite, "run_benchmarks", fake_run)
    monkeypatch.setattr(suite, "format_results_table", lambda results: "table\n")
    code, out, _ = _bench(argv, capsys)
    assert code == 0
    assert written == [(Path(expected), "--quick" in argv)]
    assert out.endswith(f"written to {expected}\n")
    help_text = suite_help()
    assert "results/bench_quick.json" in help_text and "--quick" in help_text


def suite_help() -> str:
    from auvpf.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return " ".join(sub.choices["bench"].format_help().split())


# ---------------------------------------------------------------------- CasADi + IPOPT
def test_casadi_model_is_auvpfs_plane_model():
    pytest.importorskip("casadi")
    mismatch = reference.casadi_model_mismatch(V, samples=50)
    assert mismatch["horizontal"] < 1e-12 and mismatch["vertical"] < 1e-12


def test_casadi_rk4_is_fossens_rk4():
    pytest.importorskip("casadi")
    for cls in PLANES.values():
        mpc = cls(V)
        step = reference.casadi_rk4(reference.casadi_plane_rhs(V, cls), 0.1, 2)
        x = np.full(len(cls.state_names), 0.1)
        u, p = np.array([3.0, -1.0]), 0.2
        expected = x.copy()
        for _ in range(2):
            expected = rk4.py_func(lambda _t, xs, a: problems.model_rhs(a[0], xs, a[1], a[2]),
                                   0.0, expected, 0.05, (mpc, u, p))
        np.testing.assert_allclose(np.asarray(step(x, u, p)).ravel(), expected, atol=1e-12)


@pytest.mark.parametrize("key", list(PLANES))
def test_side_by_side_matches_the_nonlinear_reference(key):
    pytest.importorskip("casadi")
    out = compare.side_by_side(V, PROBLEMS[key], with_do_mpc=False, repeats=1)
    for name in ("ours_solve_us_median", "ipopt_solve_us_median", "do_mpc_solve_us_median",
                 "speedup_vs_ipopt", "speedup_vs_do_mpc", "first_move_diff_max_N",
                 "first_move_diff_median_N", "cost_rel_diff_median", "per_problem"):
        assert name in out
    assert out["samples"] == len(out["per_problem"]) == 3
    assert out["ipopt_failures"] == 0
    assert out["do_mpc_solve_us_median"] is None and out["speedup_vs_do_mpc"] is None
    assert out["first_move_diff_max_N"] < FIRST_MOVE_TOL_N
    assert out["ours_vs_logged_thrusts_max_N"] is None  # not problems from a log
    # the reference is the optimum of the nonlinear problem: ours costs no less (round-off)
    for row in out["per_problem"]:
        assert row["cost_ours"] >= row["cost_ipopt"] * (1.0 - 1e-9)
    assert out["cost_rel_diff_median"] < 1e-3
    assert out["saturated"] >= 1  # the first problem starts from rest


def test_side_by_side_on_log_problems_checks_the_logged_thrusts():
    pytest.importorskip("casadi")
    sets = problems.problems_from_log(_short_run(10.0).log, 2)
    out = compare.side_by_side(V, sets["vertical"], with_do_mpc=False, repeats=1,
                               reference_repeats=1)
    assert out["ours_vs_logged_thrusts_max_N"] < 1e-6


def test_nonlinear_mpcs_drop_into_a_controller():
    pytest.importorskip("casadi")
    ctrl = reference.nmpc_controller("proposed", V)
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
@pytest.mark.parametrize("key", list(PLANES))
def test_do_mpc_solves_the_same_problem(key):
    pytest.importorskip("casadi")
    pytest.importorskip("do_mpc")
    problem = PROBLEMS[key][1]
    dompc = reference.DoMPCPlaneMPC(V, PLANES[key])
    move, elapsed_ns = dompc.first_move(problem)
    ref = reference.NonlinearPlaneMPC(V, PLANES[key]).solve_problem(problem)
    assert ref.success and elapsed_ns > 0
    np.testing.assert_allclose(move, ref.plan[0], atol=1e-6)


def test_gridded_bench_current_equals_the_constant_one_and_times_both():
    from auvpf.bench.timing import grid_like, time_closed_loop
    from auvpf.currents import ConstantCurrent
    from auvpf.missions import make_mission
    from auvpf.vehicle import default_vehicle

    v = default_vehicle()
    mission = make_mission([[0, 0, 0], [4, 0, 1]])
    current = ConstantCurrent(0.03, -0.02)
    grid = grid_like(current, mission, spacing_m=2.0, margin_m=5.0)
    np.testing.assert_allclose(grid.velocity(np.array([1.3, -0.7, 0.4]), 12.0),
                               current.velocity(None, 0.0), atol=1e-15)
    out = time_closed_loop(v, mission, "los", {"constant": current, "grid": grid}, repeats=1)
    assert out["ratio"] > 0 and out["grid"]["wall_s"] > 0
    assert out["grid"]["energy_J"] == pytest.approx(out["constant"]["energy_J"], rel=1e-9)
