"""The eco method: its turn law against hand-derived numbers, its registry and CLI entry, and
small closed loops (one sharp turn: less energy than proposed, completed, on the path).

Degenerate missions (repeated waypoint, vertical segment, start inside the radius,
unbeatable current, injected faults) run eco in ``tests/test_degenerate.py``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from auvpf import cli
from auvpf.controllers import (
    CONTROLLERS,
    METHODS,
    ControllerSettings,
    EcoController,
    EnergyOptimalController,
    Segment,
    make_controller,
    method_label,
)
from auvpf.currents import ConstantCurrent
from auvpf.inputs import InputError
from auvpf.metrics import summarize
from auvpf.missions import make_mission
from auvpf.mpc import PlaneProblem, _horizontal_model, horizontal_params, horizontal_plan
from auvpf.qp import tracking_qp
from auvpf.simulation import simulate
from auvpf.turns import (
    TurnSettings,
    mean_ramp_reference,
    optimal_turn_rate,
    rate_limited_heading,
    turn_energy,
    turn_plan,
    yaw_power,
)
from auvpf.vehicle import default_vehicle

V = default_vehicle()
K = V.N_r / V.l_2  # 10 / 0.1694 = 59.032 N s/rad


# ---------------------------------------------------------------------- r*, by hand
def test_optimal_turn_rate_closed_form_by_hand():
    # P_0 = 2 W: r* = sqrt(2 * 2 / 0.4052) / 59.032 = 3.14193 / 59.032 = 0.053224 rad/s
    assert K == pytest.approx(59.0319, abs=1e-4)
    r = optimal_turn_rate(K, V.alpha, 2.0)
    assert r == pytest.approx(0.053224, abs=2e-6)
    # at r* the yaw power equals P_0, and E(r*) = |dpsi| K sqrt(2 alpha P_0)
    assert yaw_power(r, K, V.alpha) == pytest.approx(2.0, rel=1e-12)
    e = turn_energy(r, math.pi / 2, K, V.alpha, 2.0)
    assert e == pytest.approx(math.pi / 2 * K * math.sqrt(2 * V.alpha * 2.0), rel=1e-12)
    assert e == pytest.approx(118.06, abs=0.01)  # J, a 90-deg turn
    # it is the minimum: slower and faster turns cost more
    for f in (0.5, 0.9, 1.1, 2.0):
        assert turn_energy(f * r, math.pi / 2, K, V.alpha, 2.0) > e
    # E(r) / E(r*) = (x + 1 / x) / 2 with x = r / r*: full differential thrust
    # (2 T_max = 15.72 N, r = 0.26630 rad/s, x = 5.0034) costs 2.6016 times as much
    r_max = 2 * V.T_max / K
    assert r_max == pytest.approx(0.26630, abs=1e-5)
    assert turn_energy(r_max, math.pi / 2, K, V.alpha, 2.0) / e == pytest.approx(2.6016,
                                                                                 abs=1e-4)
    assert optimal_turn_rate(K, V.alpha, 0.0) == 0.0
    assert turn_energy(0.0, 1.0, K, V.alpha, 2.0) == math.inf


# ---------------------------------------------------------------------- geometry, by hand
def test_turn_plan_still_water_by_hand():
    h90 = math.pi / 2
    # R* = U / r = 0.15 / 0.05 = 3 m, L = R tan(45 deg) = 3 m (no binding constraint)
    lead, rate = turn_plan(h90, h90, 0.15, 0.05, 10.0, 100.0, 1.0)
    assert (lead, rate) == (pytest.approx(3.0), pytest.approx(0.05))
    # d_miss = 1 m: R_miss = cos45 / (1 - cos45) = 2.41421 m, r = 0.15 / R = 0.062132
    lead, rate = turn_plan(h90, h90, 0.15, 0.05, 1.0, 100.0, 1.0)
    assert lead == pytest.approx(2.41421, abs=1e-5)
    assert rate == pytest.approx(0.062132, abs=1e-6)
    # a 4 m leg at f_leg = 0.5: L <= 2 m, R = 2 m, r = 0.075
    lead, rate = turn_plan(-h90, -h90, 0.15, 0.05, 10.0, 2.0, 1.0)
    assert (lead, rate) == (pytest.approx(2.0), pytest.approx(0.075))
    # capped at r_max
    assert turn_plan(h90, h90, 0.15, 0.05, 10.0, 2.0, 0.06)[1] == pytest.approx(0.06)
    # no corner: no lead, r* for the crab change alone
    assert turn_plan(0.0, 0.3, 0.15, 0.05, 1.0, 100.0, 1.0) == (0.0, pytest.approx(0.05))
    # a reversal (180 deg): R_miss = 0, the lead is d_miss and the rate r_max
    assert turn_plan(math.pi, math.pi, 0.15, 0.05, 1.0, 100.0, 0.2) \
        == (pytest.approx(1.0), pytest.approx(0.2))


def test_turn_plan_drift_floor_by_hand():
    # |V_c| = 0.1 m/s, dpsi = 90 deg, d_drift = 3 m: r >= 0.1 * 1.5708 / 3 = 0.052360
    h90 = math.pi / 2
    lead, rate = turn_plan(h90, h90, 0.15, 0.05, 10.0, 100.0, 1.0, 0.1, 3.0)
    assert rate == pytest.approx(0.052360, abs=1e-6)
    assert lead == pytest.approx(0.15 / 0.052360, abs=1e-4)  # R = U / r, L = R tan 45
    # no current, no floor
    assert turn_plan(h90, h90, 0.15, 0.05, 10.0, 100.0, 1.0, 0.0, 3.0)[1] == 0.05


def test_rate_limit_by_hand():
    # 0.05 rad/s over 0.1 s: at most 0.005 rad per step
    assert rate_limited_heading(0.0, 1.0, 0.05, 0.1) == (pytest.approx(0.005), True)
    assert rate_limited_heading(0.0, -1.0, 0.05, 0.1) == (pytest.approx(-0.005), True)
    assert rate_limited_heading(0.0, 0.003, 0.05, 0.1) == (pytest.approx(0.003), False)
    # the short way round across +-pi
    assert rate_limited_heading(3.1, -3.1, 0.05, 0.1)[0] == pytest.approx(3.105)
    # a turn committed to decreasing psi takes a 3-rad change the long way
    assert rate_limited_heading(0.0, 3.0, 0.05, 0.1, -1.0)[0] == pytest.approx(-0.005)
    assert rate_limited_heading(0.0, 3.0, 0.05, 0.1, 1.0)[0] == pytest.approx(0.005)
    # a small change against the committed way is still taken directly
    assert rate_limited_heading(0.0, -0.002, 0.05, 0.1, 1.0)[0] == pytest.approx(-0.002)
    # the ramp's mean over k = 1..10 at 0.1 s: psi_s + r * 0.55 s
    assert mean_ramp_reference(0.2, 0.05, 10, 0.1) == pytest.approx(0.2275)


@pytest.mark.parametrize("rho_d", [0.0, 0.05, 2.0])
def test_eco_plan_is_eq_10_plus_the_yaw_price(rho_d):
    """Eco's plan is eq. 10's with ``rho_d`` in the problem: the condensed QP of eq. 10 with
    ``2 rho_d [[1, -1], [-1, 1]]`` added to each input block, here where no bound is active
    (so its optimum is ``-H^-1 f``); a higher price leaves a smaller differential."""
    hp = horizontal_params(V)
    x0 = np.array([0.12, 0.01, 0.02, 0.3])
    n, dt, lam, rho = 10, 0.1, 50.0, 1e-4
    U = horizontal_plan(hp, x0, 0.05, PlaneProblem(0.13, 0.35, n, dt, lam, rho, rho_d, V.T_max),
                        np.zeros(2 * n))[0]
    f0, A, B = _horizontal_model(hp, x0, 0.05)
    H, f = tracking_qp(f0, A, B, x0, np.array([0, 3]), np.array([lam, 1.0]),
                       np.array([0.13, 0.35]), n, dt, rho)
    price = 2.0 * rho_d * np.array([[1.0, -1.0], [-1.0, 1.0]])
    H = H + np.kron(np.eye(n), price)
    expected = np.linalg.solve(H, -f)
    assert np.all(np.abs(expected) < V.T_max)
    np.testing.assert_allclose(U, expected, rtol=1e-7, atol=1e-9)
    if rho_d > 0.0:
        plain = horizontal_plan(hp, x0, 0.05, PlaneProblem(0.13, 0.35, n, dt, lam, rho, 0.0,
                                                           V.T_max), np.zeros(2 * n))[0]
        assert abs(U[0] - U[1]) < abs(plain[0] - plain[1])


# ---------------------------------------------------------------------- registry and interface
def test_registry_and_labels():
    assert METHODS == ("proposed", "los", "eco", "ilos", "alos")
    assert CONTROLLERS["eco"] is EcoController
    assert isinstance(make_controller("eco", V), EcoController)
    assert issubclass(EcoController, EnergyOptimalController)
    assert method_label("eco") == "Eco"


def test_segment_next_end_is_optional_and_checked():
    seg = Segment([0, 0, 0], [10, 0, 1])
    assert seg.next_end is None
    seg = Segment([0, 0, 0], [10, 0, 1], next_end=(10, 5, 1))
    assert seg.next_end.tolist() == [10.0, 5.0, 1.0] and not seg.next_end.flags.writeable
    with pytest.raises(InputError, match="next_end"):
        Segment([0, 0, 0], [10, 0, 1], next_end=[1, 2])
    with pytest.raises(InputError, match="next_end"):
        Segment([0, 0, 0], [10, 0, 1], next_end=[1, 2, math.nan])


def test_eco_outside_the_simulator_with_and_without_next_end():
    state = np.zeros(12)
    state[0] = 8.5  # 1.5 m before the corner of a 90-deg turn to starboard (+psi)
    for seg in (Segment([0, 0, 0], [10, 0, 0]), Segment([0, 0, 0], [10, 0, 0], [10, 10, 0])):
        ctrl = make_controller("eco", V)
        out = ctrl.step(state, np.zeros(3), seg)
        assert np.all(np.abs(out.thrusts) <= V.T_max) and np.all(np.isfinite(out.thrusts))
    # with the next leg, the turn has begun: the setpoint moved towards it, at most r dt
    assert 0.0 < out.setpoints.psi <= ctrl.settings.eco.max_rate_fraction * 2 * V.T_max / K \
        * ctrl.dt + 1e-12
    assert ctrl._memory[0]["eco_latched"]


def test_turn_settings_reach_the_kernel():
    ctrl = EcoController(V, ControllerSettings(eco=TurnSettings(rate_scale=0.5,
                                                                yaw_input_weight=0.01)))
    cfg = ctrl._config[0]
    assert cfg["turn_rate_scale"] == 0.5 and cfg["yaw_input_weight"] == 0.01
    assert cfg["turn_thrust_per_rate"] == pytest.approx(K)
    assert cfg["turn_max_rate"] == pytest.approx(0.8 * 2 * V.T_max / K)


# ---------------------------------------------------------------------- closed loop
SHARP_TURN = [[0, 0, 0], [14, 0, 1], [6, 8, 2]]  # a 135-deg turn


@pytest.mark.slow
@pytest.mark.parametrize("current", [(0.0, 0.0), (0.03, -0.05)])
def test_one_sharp_turn_eco_saves_energy_completes_and_stays_on_the_path(current):
    mission = make_mission(SHARP_TURN)
    out = {}
    for method in ("proposed", "eco"):
        res = simulate(V, mission, make_controller(method, V), ConstantCurrent(*current))
        out[method] = summarize(res)
    eco, prop = out["eco"], out["proposed"]
    assert eco["completed"] and eco["missed_waypoints"] == 0
    assert eco["energy_J"] < prop["energy_J"]
    assert eco["energy_by_dof_J"]["yaw"] < prop["energy_by_dof_J"]["yaw"]
    assert eco["cross_track_m"] < 0.5
    assert eco["travel_time_s"] <= 1.25 * prop["travel_time_s"]


@pytest.mark.slow
def test_cli_run_method_eco(tmp_path, capsys):
    mission = tmp_path / "m.yaml"
    mission.write_text("waypoints:\n  - [0, 0, 0]\n  - [6, 0, 1]\n  - [6, 5, 1]\n")
    out = tmp_path / "res"
    rc = cli.main(["run", "--mission", str(mission), "--method", "eco", "--current",
                   "0.02,0.01", "--out", str(out), "--no-figures"])
    assert rc == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "eco" and summary["completed"]
    assert summary["provenance"]["controller_settings"]["eco"]["rate_scale"] == 1.0
