"""Our MPC against the nonlinear MPC tools, on the same problems and in the loop.

* :func:`side_by_side`: the problems of one plane (:mod:`auvpf.bench.problems`) solved by
  (a) our MPC (:meth:`auvpf.mpc.PlaneMPC.plan`), (b) CasADi + IPOPT as a full nonlinear MPC
  (:class:`~auvpf.bench.reference.NonlinearPlaneMPC`), the reference for accuracy, and (c)
  do-mpc set up with the same model, cost and bounds
  (:class:`~auvpf.bench.reference.DoMPCPlaneMPC`): times per solve, speed-ups, first-move
  and optimal-cost differences (both plans' costs by the same nonlinear RK4 rollout,
  :func:`~auvpf.bench.problems.plan_cost`).
* :func:`nmpc_loop`: one whole mission with the nonlinear reference MPCs in the loop in place
  of ours (same stage 1).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from ..currents import CurrentField
from ..metrics import summarize
from ..missions import get_mission
from ..mpc import MPCSettings
from ..simulation import SimulationResult, fly, simulate
from ..vehicle import Vehicle
from .problems import PlaneProblem, our_plan, plan_cost
from .reference import DoMPCPlaneMPC, NonlinearPlaneMPC, nmpc_controller, optional_module
from .timing import timing_summary_us


def relative_difference(ours: float | None, reference: float | None) -> float | None:
    """``(ours - reference) / reference`` (a fraction); None if either is missing, not
    finite, or the reference is 0."""
    if ours is None or reference is None or reference == 0.0:
        return None
    if not (math.isfinite(ours) and math.isfinite(reference)):
        return None
    return (ours - reference) / reference


def side_by_side(vehicle: Vehicle, problems: Sequence[PlaneProblem],
                 settings: MPCSettings | None = None, *, with_do_mpc: bool = True,
                 rk4_substeps: int = 1, repeats: int = 20, reference_repeats: int = 3) -> dict:
    """Our MPC, CasADi + IPOPT and do-mpc on the same problems of one plane.

    Parameters
    ----------
    vehicle : Vehicle
    problems : sequence of PlaneProblem
        All of one plane.
    settings : MPCSettings or None
        The MPC settings of all three (horizon, period, weights).
    with_do_mpc : bool
        Also solve with do-mpc (skipped with a note if do-mpc is not installed).
    rk4_substeps : int
        RK4 steps per period in the nonlinear MPCs and in the cost rollout.
    repeats : int
        Our MPC is timed this many times per problem (it takes microseconds), each call of
        :meth:`~auvpf.mpc.PlaneMPC.plan` from a cold start (its warm start reset first):
        like the references, it solves each problem from scratch.
    reference_repeats : int
        IPOPT and do-mpc are timed this many times per problem (each from the same cold
        start, so with the same result). The median per problem is used for all three, then
        the median over the problems: one solve slowed down by another process on the
        machine does not move the figure.

    Returns
    -------
    dict
        ``ours_solve_us_median``, ``ipopt_solve_us_median``, ``do_mpc_solve_us_median`` (us),
        ``speedup_vs_ipopt`` and ``speedup_vs_do_mpc`` (their median / ours),
        ``first_move_diff_max_N`` and ``first_move_diff_median_N`` (max over the two thrusts
        of ``|ours - IPOPT|``, N), ``cost_rel_diff_median``, ``cost_rel_diff_max`` and
        ``cost_rel_diff_min`` (``(J(ours) - J(IPOPT)) / J(IPOPT)``, both plans' nonlinear RK4
        cost; below zero beyond round-off would mean IPOPT stopped short of the optimum),
        ``do_mpc_vs_ipopt_first_move_diff_max_N``, ``ours_vs_logged_thrusts_max_N`` (our
        cold-start first move against the thrusts the closed loop applied at that state, N:
        0 up to the QP tolerance; None for problems not from a log), ``ipopt_failures``,
        ``saturated`` (problems whose reference first move is at a thrust limit),
        ``samples`` and the per-problem values under ``per_problem``.

    Raises
    ------
    ImportError
        CasADi is not installed.
    """
    settings = settings or MPCSettings()
    problems = list(problems)
    if not problems:
        raise ValueError("no problems given")
    plane = problems[0].plane
    if any(p.plane is not plane for p in problems):
        raise ValueError("all problems must be of one plane")
    ours = plane(vehicle, settings)
    nlp = NonlinearPlaneMPC(vehicle, plane, settings, rk4_substeps=rk4_substeps)
    notes = []
    dompc = None
    if with_do_mpc:
        if optional_module("do_mpc") is None:
            notes.append("do-mpc is not installed (pip install 'auvpf[bench]'): not compared")
        else:
            dompc = DoMPCPlaneMPC(vehicle, plane, settings, rk4_substeps=rk4_substeps)
    # warm-up: compilation and first-call overheads are not part of a solve
    our_plan(ours, problems[0])
    nlp.solve_problem(problems[0])
    if dompc is not None:
        dompc.first_move(problems[0])

    clock = time.perf_counter_ns
    horizon = settings.horizon
    rows = []
    for prob in problems:
        x0, parameter = np.array(prob.x0), prob.parameter
        speed_ref, angle_ref = prob.speed_setpoint, prob.angle_reference
        times = []
        for _ in range(max(1, repeats)):
            ours.reset()
            start = clock()
            U = ours.plan(x0, parameter, speed_ref, angle_ref)
            times.append(clock() - start)
        plan = np.asarray(U, dtype=float).reshape(horizon, 2)
        refs = [nlp.solve_problem(prob) for _ in range(max(1, reference_repeats))]
        ref = refs[0]
        cost_ours = plan_cost(ours, prob, plan, rk4_substeps)
        cost_ref = plan_cost(ours, prob, ref.plan, rk4_substeps)
        row = {"log_index": prob.log_index, "ours_us": float(np.median(times)) / 1e3,
               "ipopt_us": float(np.median([r.solve_time_ns for r in refs])) / 1e3,
               "ipopt_success": ref.success,
               "ipopt_iterations": ref.iterations,
               "first_move_diff_N": float(np.max(np.abs(plan[0] - ref.plan[0]))),
               "vs_logged_thrusts_N": None if prob.logged_thrusts is None
               else float(np.max(np.abs(plan[0] - prob.logged_thrusts))),
               "saturated": bool(np.max(np.abs(ref.plan[0])) >= vehicle.T_max - 1e-6),
               "cost_ours": cost_ours, "cost_ipopt": cost_ref,
               "cost_rel_diff": relative_difference(cost_ours, cost_ref)}
        if dompc is not None:
            solves = [dompc.first_move(prob) for _ in range(max(1, reference_repeats))]
            dmove = solves[0][0]
            row["do_mpc_us"] = float(np.median([t for _m, t in solves])) / 1e3
            row["do_mpc_vs_ipopt_N"] = float(np.max(np.abs(dmove - ref.plan[0])))
        rows.append(row)

    def values(key):
        return [r[key] for r in rows if r.get(key) is not None]

    def med(key):
        vals = values(key)
        return float(np.median(vals)) if vals else None

    def worst(key):
        vals = values(key)
        return float(np.max(vals)) if vals else None

    ok = [r for r in rows if r["ipopt_success"]]
    diffs = [r["first_move_diff_N"] for r in ok]
    cost_diffs = [r["cost_rel_diff"] for r in ok if r["cost_rel_diff"] is not None]
    ours_us, ipopt_us, dompc_us = med("ours_us"), med("ipopt_us"), med("do_mpc_us")
    return {
        "samples": len(rows),
        "ours_solve_us_median": ours_us,
        "ipopt_solve_us_median": ipopt_us,
        "do_mpc_solve_us_median": dompc_us,
        "speedup_vs_ipopt": ipopt_us / ours_us if ipopt_us and ours_us else None,
        "speedup_vs_do_mpc": dompc_us / ours_us if dompc_us and ours_us else None,
        "first_move_diff_max_N": float(np.max(diffs)) if diffs else None,
        "first_move_diff_median_N": float(np.median(diffs)) if diffs else None,
        "cost_rel_diff_median": float(np.median(cost_diffs)) if cost_diffs else None,
        "cost_rel_diff_max": float(np.max(cost_diffs)) if cost_diffs else None,
        "cost_rel_diff_min": float(np.min(cost_diffs)) if cost_diffs else None,
        "do_mpc_vs_ipopt_first_move_diff_max_N": worst("do_mpc_vs_ipopt_N"),
        "ours_vs_logged_thrusts_max_N": worst("vs_logged_thrusts_N"),
        "ipopt_failures": len(rows) - len(ok),
        "saturated": sum(1 for r in rows if r["saturated"]),
        "ipopt_iterations_median": med("ipopt_iterations"),
        "rk4_substeps": rk4_substeps,
        "repeats": {"ours": max(1, repeats), "ipopt": max(1, reference_repeats),
                    "do_mpc": max(1, reference_repeats) if dompc is not None else 0},
        "notes": notes,
        "per_problem": rows,
    }


def nmpc_loop(vehicle: Vehicle, mission_name: str, current: CurrentField,
              method: str = "proposed", ours: SimulationResult | None = None,
              rk4_substeps: int = 1) -> dict:
    """One mission with the nonlinear reference MPCs in the loop, against ours.

    Parameters
    ----------
    vehicle : Vehicle
    mission_name : str
        Built-in mission name or mission file.
    current : CurrentField
    method : str
        Stage 1 of this method is used by both loops.
    ours : SimulationResult or None
        Our run of the same mission, method and current (None: run it here).
    rk4_substeps : int

    Returns
    -------
    dict
        ``energy_rel_diff`` and ``time_rel_diff`` (``(ours - nmpc) / nmpc``, fractions),
        ``cross_track_rel_diff``, both runs' summaries (``ours``, ``nmpc``: energy J, travel
        time s, cross-track m, completed, termination, steps, solver fallbacks), the NMPC's
        per-solve time (us) and IPOPT failures per plane, and the loop's wall time (s).
    """
    mission = get_mission(mission_name)
    if ours is None:
        ours = fly(method, vehicle, mission, current)
    controller = nmpc_controller(method, vehicle, rk4_substeps=rk4_substeps, mission=mission)
    start = time.perf_counter()
    nmpc = simulate(vehicle, mission, controller, current)
    wall = time.perf_counter() - start
    keys = ("energy_J", "travel_time_s", "cross_track_m", "completed", "termination", "steps",
            "solver_fallbacks")
    s_ours, s_nmpc = summarize(ours), summarize(nmpc)
    return {
        "mission": mission.name,
        "method": method,
        "energy_rel_diff": relative_difference(s_ours["energy_J"], s_nmpc["energy_J"]),
        "time_rel_diff": relative_difference(s_ours["travel_time_s"], s_nmpc["travel_time_s"]),
        "cross_track_rel_diff": relative_difference(s_ours["cross_track_m"],
                                                    s_nmpc["cross_track_m"]),
        "ours": {k: s_ours[k] for k in keys},
        "nmpc": {k: s_nmpc[k] for k in keys},
        "nmpc_solve_us": {
            "horizontal": timing_summary_us(controller.horizontal_mpc.solve_times_ns),
            "vertical": timing_summary_us(controller.vertical_mpc.solve_times_ns)},
        "nmpc_ipopt_failures": {"horizontal": controller.horizontal_mpc.failures,
                                "vertical": controller.vertical_mpc.failures},
        "wall_s": wall,
        "rk4_substeps": rk4_substeps,
    }
