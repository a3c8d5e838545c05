"""One home per concept (issue 15, item 5): each concept is computed by one function, checked
here against hand-derived numbers, and the former homes give its answer bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from auvpf.bench import problems
from auvpf.bench.problems import PlaneProblem, plan_cost, tracking_stage_cost
from auvpf.currents.analytic import GAUSS_MARKOV_BLOCK, GaussMarkovCurrent, gauss_markov_series
from auvpf.guidance import closest_point_on_segment
from auvpf.metrics import distance_to_segment, propulsion_energy
from auvpf.mpc import HorizontalMPC, VerticalMPC
from auvpf.plots import path_depth_at_vehicle
from auvpf.qp import tracking_qp
from auvpf.setpoints import (
    steady_state_allocation,
    steady_state_power,
    steady_state_thrusts,
)
from auvpf.studies.uncertainty import CHUNK, GaussMarkovSequence
from auvpf.vehicle import (
    default_vehicle,
    quadratic_power,
    shipped_vehicle,
    table_power,
    thrust_power,
    thruster_power,
)

V = default_vehicle()
HEAVY = shipped_vehicle("bluerov2_heavy")


# ---------------------------------------------------------------------- eq. 3, thruster power
def _table(thruster):
    xs, ys = (np.asarray(c, dtype=float) for c in thruster.power_table)
    return len(xs), xs, ys


def test_quadratic_power_hand_values():
    # DROP-Sphere alpha = 0.4052 W/N^2: 7.86 N -> 0.4052 * 61.7796 = 25.03309392 W
    assert V.alpha == 0.4052
    assert quadratic_power(V.alpha, 7.86) == pytest.approx(25.03309392, rel=1e-14)
    assert quadratic_power(V.alpha, -2.0) == pytest.approx(1.6208, rel=1e-15)
    np.testing.assert_allclose(quadratic_power(V.alpha, np.array([1.0, -2.0, 0.0])),
                               [0.4052, 1.6208, 0.0], rtol=1e-15)


def test_table_power_hand_values():
    # the Heavy's envelope has (25.266 N, 123.2 W) and (35.363 N, 204.64 W) as neighbours
    # (the measured 30.47 N point lies above their chord): halfway, 123.2 + 81.44 / 2 W
    n, xs, ys = _table(HEAVY.thrusters[0])
    assert 25.266 in xs and 35.363 in xs and 30.47 not in xs
    mid = 0.5 * (25.266 + 35.363)
    assert table_power(mid, n, xs, ys) == pytest.approx(163.92, rel=1e-12)
    assert table_power(10.142, n, xs, ys) == pytest.approx(28.8, rel=1e-12)  # a table point
    assert table_power(80.0, n, xs, ys) == 381.28  # beyond the ends: the end values held
    assert table_power(-80.0, n, xs, ys) == 388.768
    assert thrust_power(mid, 9.9, n, xs, ys) == table_power(mid, n, xs, ys)
    assert thrust_power(2.0, 0.25, 0, xs, ys) == 1.0  # no table: 0.25 * 2^2


def test_former_homes_of_the_power_give_the_one_home_bit_for_bit():
    T = np.random.default_rng(7).uniform(-45.0, 55.0, 2000)
    for t in HEAVY.thrusters:  # a power table (np.interp rounds differently: fails before)
        n, xs, ys = _table(t)
        expected = np.array([thrust_power(x, 0.0, n, xs, ys) for x in T])
        np.testing.assert_array_equal(t.power(T), expected)
    np.testing.assert_array_equal(V.thrusters[0].power(T), [V.alpha * x * x for x in T])
    grid = np.stack([T] * HEAVY.n_thrusters, axis=-1)
    np.testing.assert_array_equal(thruster_power(HEAVY, grid)[:, 3], HEAVY.thrusters[3].power(T))
    four = grid[:, :4]
    np.testing.assert_array_equal(thruster_power(V, four), V.alpha * four * four)


def test_setpoint_search_prices_the_steady_thrusts_with_the_one_home():
    # a layout: eq. 7 is the sum of each thruster's thrust_power at the steady allocation
    for u_r, w_r, theta in ((0.3, 0.02, 0.05), (0.15, -0.05, -0.1)):
        thrusts, ok = steady_state_allocation(HEAVY, u_r, w_r, theta)
        assert ok
        total = 0.0
        for t, x in zip(HEAVY.thrusters, thrusts, strict=True):
            total += thrust_power(x, t.alpha_W_per_N2, *_table(t))
        assert steady_state_power(HEAVY, u_r, w_r, theta) == total
        # eq. 2's layout: alpha factored out of the sum, equal to rounding
        t4 = steady_state_thrusts(V, u_r, w_r, theta)
        direct = sum(float(quadratic_power(V.alpha, x)) for x in t4)
        assert steady_state_power(V, u_r, w_r, theta) == pytest.approx(direct, rel=1e-14)


def test_propulsion_energy_is_the_integrated_power():
    rng = np.random.default_rng(3)
    log = np.zeros(50, dtype=[(c, float) for c in ("T1", "T2", "T3", "T4")])
    for c in log.dtype.names:
        log[c] = rng.uniform(-7.86, 7.86, len(log))
    T = np.column_stack([log[c] for c in log.dtype.names])
    direct = float(np.sum(thruster_power(V, T)) * 0.1)
    assert propulsion_energy(log, V.alpha, 0.1) == pytest.approx(direct, rel=1e-13)


# ---------------------------------------------------------------------- Gauss-Markov step
def test_gauss_markov_series_hand_values():
    # phi = 0.5, gain 2: x1 = 0.5 * 4 + 2 * 1 = 4, x2 = 0.5 * 4 + 2 * (-1) = 0, x3 = 0 + 2 * 3
    w = np.array([[1.0, 0.0], [-1.0, 0.0], [3.0, 1.0]])
    out = gauss_markov_series(np.array([4.0, 8.0]), 0.5, np.array([2.0, 0.0]), w)
    np.testing.assert_array_equal(out, [[4.0, 8.0], [4.0, 4.0], [0.0, 2.0], [6.0, 1.0]])


def test_gauss_markov_current_is_the_one_step_on_its_stream():
    sigma, tau, dt, seed = np.array([0.03, 0.02, 0.0]), 40.0, 0.5, 5
    gm = GaussMarkovCurrent(mean_mps=(0.1, -0.05, 0.0), sigma_mps=tuple(sigma),
                            time_constant_s=tau, seed=seed, dt_s=dt)
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0,)))
    phi = math.exp(-dt / tau)
    start = sigma * rng.standard_normal(3)
    eps = rng.standard_normal((GAUSS_MARKOV_BLOCK, 3)) * (sigma * math.sqrt(1 - phi ** 2))
    ref = [start]  # the recursion written out, as the field generated it before
    for e in eps:
        ref.append(phi * ref[-1] + e)
    got = np.array([gm.velocity(np.zeros(3), k * dt) for k in range(GAUSS_MARKOV_BLOCK + 1)])
    np.testing.assert_array_equal(got, np.asarray(gm.mean_mps) + np.array(ref))


def test_study_sequence_is_the_one_step_on_its_stream():
    sigma, tau, h = np.array([0.01, 0.02]), 60.0, 0.1
    seq = GaussMarkovSequence(np.random.SeedSequence(11), sigma, tau, h)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(11)))
    phi, gain = math.exp(-h / tau), math.sqrt(-math.expm1(-2.0 * h / tau))
    last, unit = rng.standard_normal(2), []
    for _ in range(2):  # two chunks, filtered as the study did before (scipy's lfilter)
        w = rng.standard_normal((CHUNK, 2))
        chunk = lfilter([gain], [1.0, -phi], w, axis=0, zi=(phi * last)[None, :])[0]
        last = chunk[-1]
        unit.append(chunk)
    np.testing.assert_array_equal(seq.grid(2 * CHUNK), np.concatenate(unit) * sigma)


# ---------------------------------------------------------------------- projection on a segment
def test_closest_point_on_segment_hand_values():
    a, b = np.array([0.0, 0.0, 0.0]), np.array([10.0, 0.0, 10.0])
    pts = np.array([[12.0, 0.0, 0.0], [-5.0, 1.0, 0.0], [20.0, 0.0, 20.0], [5.0, 3.0, 5.0]])
    # (12, 0, 0): s = 120 / 200 = 0.6 -> (6, 0, 6); before a -> a; after b -> b; on it -> foot
    np.testing.assert_allclose(closest_point_on_segment(pts, a, b),
                               [[6, 0, 6], [0, 0, 0], [10, 0, 10], [5, 0, 5]], atol=1e-15)
    np.testing.assert_array_equal(closest_point_on_segment(pts[:1], a, a), [a])  # a point


def test_metrics_and_plots_project_with_the_one_home():
    rng = np.random.default_rng(2)
    wps = rng.uniform(-20.0, 20.0, (6, 3))
    wps[3] = wps[2]  # a zero-length leg
    log = np.zeros(300, dtype=[("x", float), ("y", float), ("z", float), ("target", int)])
    pos = rng.uniform(-25.0, 25.0, (len(log), 3))
    log["x"], log["y"], log["z"] = pos.T
    log["target"] = rng.integers(1, len(wps), len(log))
    a, b = wps[log["target"] - 1], wps[log["target"]]
    near = closest_point_on_segment(pos, a, b)
    np.testing.assert_array_equal(path_depth_at_vehicle(log, wps), near[:, 2])
    np.testing.assert_array_equal(distance_to_segment(pos, a, b),
                                  np.linalg.norm(pos - near, axis=1))


# ---------------------------------------------------------------------- tracking cost, eqs. 10-11
def test_tracking_stage_cost_hand_value():
    # lambda = 4: 4 * 0.5^2 + 0.3^2 = 1.09
    assert tracking_stage_cost(4.0, 0.5, -0.3) == pytest.approx(1.09, rel=1e-15)
    np.testing.assert_array_equal(tracking_stage_cost(2.0, np.array([1.0, 0.0]),
                                                      np.array([0.0, 3.0])), [2.0, 9.0])


class _AffinePlane:
    """An MPC of one plane whose model is its linearisation at ``x0`` (affine everywhere)."""

    def __init__(self, mpc, x0, parameter):
        self.settings, self.speed_weight = mpc.settings, mpc.speed_weight
        self.speed_index, self.angle_index = mpc.speed_index, mpc.angle_index
        self.f0, self.A, self.B = mpc.model(np.asarray(x0, dtype=float), parameter)
        self.x0 = np.asarray(x0, dtype=float)

    def model(self, x, _parameter):
        return self.f0 + self.A @ (x - self.x0), self.A, self.B


@pytest.mark.parametrize("cls, x0, parameter, speed_sp, angle_sp", [
    (HorizontalMPC, [0.2, 0.01, 0.02, 0.3], 0.05, 0.25, 0.6),
    (VerticalMPC, [0.02, 0.01, 0.05], 0.2, -0.03, -0.1)])
def test_plan_cost_is_the_cost_tracking_qp_condenses(cls, x0, parameter, speed_sp, angle_sp):
    # on an affine model RK4 is qp's 4th-order Taylor discretisation, so the bench's cost and
    # the QP's are one: cost(U) - cost(0) = U'HU / 2 + f'U
    mpc = cls(V)
    plane = _AffinePlane(mpc, x0, parameter)
    problem = PlaneProblem(cls, x0, parameter, speed_sp, angle_sp)
    s = mpc.settings
    H, f = tracking_qp(plane.f0, plane.A, plane.B, plane.x0,
                       np.array([cls.speed_index, cls.angle_index]),
                       np.array([mpc.speed_weight, 1.0]),
                       np.array([speed_sp, problem.angle_reference]), s.horizon, s.dt,
                       s.input_weight)
    zero = plan_cost(plane, problem, np.zeros(2 * s.horizon))
    for seed in range(3):
        U = np.random.default_rng(seed).uniform(-V.T_max, V.T_max, 2 * s.horizon)
        assert plan_cost(plane, problem, U) - zero == pytest.approx(0.5 * U @ H @ U + f @ U,
                                                                    rel=1e-9, abs=1e-12)


def test_transient_problems_rank_by_the_stage_cost():
    mpc = HorizontalMPC(V)
    log = np.zeros(40, dtype=[(c, float) for c in (*mpc.state_names, mpc.parameter_name,
                                                   *mpc.setpoint_names, *mpc.thrust_names)])
    rng = np.random.default_rng(4)
    for c in log.dtype.names:
        log[c] = rng.uniform(-0.5, 0.5, len(log))
    speed_name, angle_name = mpc.setpoint_names
    score = tracking_stage_cost(mpc.speed_weight, log["u_r"] - log[speed_name],
                                np.angle(np.exp(1j * (log[angle_name] - log["psi"]))))
    picked = problems.transient_problems_from_log(log, mpc, count=1)
    assert [p.log_index for p in picked] == [int(np.argmax(score))]


def test_casadi_reference_minimises_the_same_cost():
    pytest.importorskip("casadi")
    from auvpf.bench.reference import NonlinearPlaneMPC

    mpc = HorizontalMPC(V)
    problem = PlaneProblem(HorizontalMPC, [0.2, 0.01, 0.02, 0.3], 0.05, 0.25, 0.6)
    sol = NonlinearPlaneMPC(V, HorizontalMPC).solve_problem(problem)
    assert sol.success
    assert sol.cost == pytest.approx(plan_cost(mpc, problem, sol.plan), rel=1e-9)


def test_nmpc_controller_is_built_for_the_mission():
    pytest.importorskip("casadi")
    from auvpf.bench.reference import NonlinearHorizontalMPC, nmpc_controller
    from auvpf.missions import make_mission

    mission = make_mission([[0, 0, 0], [4, 0, 1]], lookahead_m=3.5)
    ctrl = nmpc_controller("los", V, mission=mission)
    assert ctrl.settings.lookahead_m == 3.5  # make_controller's for_mission
    assert isinstance(ctrl.horizontal_mpc, NonlinearHorizontalMPC)
    assert nmpc_controller("los", V).settings.lookahead_m == 2.0


def test_table_power_is_np_interp_to_rounding():
    rng = np.random.default_rng(5)
    for t in HEAVY.thrusters:
        xs, ys = (np.asarray(c, dtype=float) for c in t.power_table)
        thrust = np.concatenate([rng.uniform(xs[0] - 5.0, xs[-1] + 5.0, 2000), xs])
        ours = np.array([table_power(float(f), len(xs), xs, ys) for f in thrust])
        np.testing.assert_allclose(ours, np.interp(thrust, xs, ys), rtol=1e-13, atol=1e-12)


def test_named_state_indices_are_the_log_columns():
    """``fossen.I_*`` index the 12-state vector in the order of the log's state columns."""
    from auvpf import fossen
    from auvpf.runlog import STATE_COLUMNS

    names = ("I_X", "I_Y", "I_Z", "I_PHI", "I_THETA", "I_PSI", "I_U", "I_V", "I_W", "I_P",
             "I_Q", "I_R")
    assert [getattr(fossen, n) for n in names] == list(range(12))
    assert [n[2:].lower() for n in names] == [c.removesuffix("_r") for c in STATE_COLUMNS]
