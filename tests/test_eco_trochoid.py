"""Eco's turn plan over ground (:func:`auvpf.turns.trochoid_plan`), its closed-loop guard
(:func:`auvpf.turns.landing_rate`) and abandoned turns, against hand-derived numbers and
properties; and eco against the proposed method on whole missions (the issue's targets).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvpf.controllers import ControllerSettings, make_controller
from auvpf.currents import ConstantCurrent
from auvpf.experiments import TABLE1_CURRENTS
from auvpf.metrics import summarize
from auvpf.missions import load_mission, make_mission
from auvpf.simulation import simulate
from auvpf.turns import TurnCorner, TurnCost, landing_rate, trochoid_plan
from auvpf.vehicle import default_vehicle

V = default_vehicle()
K = V.N_r / V.l_2
R_MAX = 0.8 * 2 * V.T_max / K
EXAMPLES = Path(__file__).parent.parent / "examples"


def _plan(course_1, course_2, heading_1, dpsi, u, cx=0.0, cy=0.0, ug1=None, ug2=None,
          max_lead=5.0, max_along=5.0, p0=2.0, d_miss=1.5, d_dev=1.5):
    ug1 = u if ug1 is None else ug1
    ug2 = u if ug2 is None else ug2
    plan = trochoid_plan(TurnCorner(course_1, course_2, heading_1, dpsi, u, cx, cy, ug1, ug2,
                                    max_lead, max_along),
                         TurnCost(p0, K, V.alpha, d_miss, d_dev, R_MAX))
    assert plan.heading_change == dpsi
    return plan.feasible, plan.lead, plan.turn_rate, plan.energy


# ---------------------------------------------------------------------- the plan, by hand
def test_still_water_right_angle_is_the_arc_through_d_miss():
    # chi 0 -> pi/2, no crab: Q(psi_2) = U (1, 1), n_2 = (-1, 0), n_2 . e_1 = -1, so
    # L_1 = U and a_1 = U: an arc of radius R = U / r tangent to both legs. It passes W at
    # R (sqrt 2 - 1) (the sample at psi = pi/4), strays R (1 - 1/sqrt 2) from the legs.
    # B = P_0 (pi/2 - 2) < 0: the slowest feasible rate, set by d_miss:
    # r = U (sqrt 2 - 1) / d_miss = 0.2 * 0.414214 / 1.5 = 0.0552285 rad/s,
    # L = d_miss / (sqrt 2 - 1) = 3.62132 m (turn_plan's R_miss for 90 deg).
    ok, lead, rate, energy = _plan(0.0, math.pi / 2, 0.0, math.pi / 2, 0.2)
    assert ok
    assert rate == pytest.approx(0.2 * (math.sqrt(2) - 1) / 1.5, rel=1e-12)
    assert lead == pytest.approx(1.5 / (math.sqrt(2) - 1), rel=1e-12)
    a = 0.5 * V.alpha * K * K * math.pi / 2
    b = 2.0 * (math.pi / 2 - 2.0)
    assert energy == pytest.approx(a * rate + b / rate, rel=1e-12)
    # a looser d_miss: the lead cap binds (L = 5 m, r = U / 5)
    ok, lead, rate, _ = _plan(0.0, math.pi / 2, 0.0, math.pi / 2, 0.2, d_miss=10.0,
                              d_dev=10.0)
    assert ok and lead == pytest.approx(5.0) and rate == pytest.approx(0.04)


def test_a_current_along_leg_2_carries_the_end_of_the_turn():
    # V_c = (0, c) adds c |Delta psi| to Q_y: L_1 stays U (n_2 . V_c = 0), a_1 = U + c pi/2
    # (d_dev and d_miss loose, the lead cap binds: r = L_1 / 5).
    c = 0.05
    ok, lead, rate, _ = _plan(0.0, math.pi / 2, 0.0, math.pi / 2, 0.2, cy=c, max_along=50.0,
                              d_miss=10.0, d_dev=10.0)
    assert ok and rate == pytest.approx(0.2 / 5.0) and lead == pytest.approx(5.0)
    # the turn ends on leg 2, (U + c pi / 2) / r along it
    end_y = (0.2 + c * math.pi / 2) / rate
    assert end_y == pytest.approx(5.0 + c * math.pi / 2 / rate)


def test_a_crab_change_on_top_of_the_corner_gets_the_interior_optimum():
    # chi 0 -> pi/2 with 1 rad more of heading change (psi_2 = pi/2 + 1), still water:
    # Q = U (cos 1, 1 + sin 1) = U (0.540302, 1.841471), L_1 = 0.540302 U,
    # a_1 = 1.841471 U; B = P_0 (2.570796 - 0.540302 - 1.841471) = 0.189023 P_0 > 0:
    # r = sqrt(B / A), A = alpha K^2 2.570796 / 2 (bounds loose)
    u, p0 = 0.2, 2.0
    ok, lead, rate, _ = _plan(0.0, math.pi / 2, 0.0, math.pi / 2 + 1.0, u, p0=p0,
                              d_miss=10.0, d_dev=10.0, max_lead=50.0, max_along=50.0)
    b = p0 * (math.pi / 2 + 1.0 - math.cos(1.0) - 1.0 - math.sin(1.0))
    assert b == pytest.approx(0.189023 * p0, rel=1e-5)
    a = 0.5 * V.alpha * K * K * (math.pi / 2 + 1.0)
    assert ok and rate == pytest.approx(math.sqrt(b / a), rel=1e-12)
    assert lead == pytest.approx(math.cos(1.0) * u / rate, rel=1e-12)


def test_parallel_legs_and_too_tight_turns_have_no_plan():
    assert not _plan(0.0, 0.0, 0.0, 0.5, 0.2)[0]  # straight on (crab change only)
    assert not _plan(0.0, math.pi, 0.0, math.pi, 0.2)[0]  # a reversal
    # r_lo above r_max: d_miss 1 cm with U = 0.3 needs r = 0.3 * 0.414 / 0.01 > r_max
    ok, lead, rate, energy = _plan(0.0, math.pi / 2, 0.0, math.pi / 2, 0.3, d_miss=0.01)
    assert not ok and math.isnan(lead) and math.isnan(rate) and energy == math.inf


@settings(max_examples=200, deadline=None)
@given(course_1=st.floats(-math.pi, math.pi), turn=st.floats(0.3, 2.8),
       side=st.sampled_from([-1.0, 1.0]), crab=st.floats(-0.6, 0.6),
       u=st.floats(0.05, 0.5), cx=st.floats(-0.15, 0.15), cy=st.floats(-0.15, 0.15))
def test_a_planned_turn_ends_on_leg_2_and_keeps_its_bounds(course_1, turn, side, crab, u, cx,
                                                          cy):
    course_2 = course_1 + side * turn
    heading_1 = course_1 - crab
    dpsi = side * turn + 0.3 * crab
    ok, lead, rate, _ = _plan(course_1, course_2, heading_1, dpsi, u, cx, cy)
    if not ok:
        return
    assert 0.0 <= lead <= 5.0 + 1e-9 and 0.0 < rate <= R_MAX + 1e-12
    # fly the plan (exact integral of a constant-rate heading ramp) from W - L e_1
    s = math.copysign(1.0, dpsi)
    qx = u * s * (math.sin(heading_1 + dpsi) - math.sin(heading_1)) + cx * abs(dpsi)
    qy = u * s * (math.cos(heading_1) - math.cos(heading_1 + dpsi)) + cy * abs(dpsi)
    ex = -lead * math.cos(course_1) + qx / rate
    ey = -lead * math.sin(course_1) + qy / rate
    cross = -math.sin(course_2) * ex + math.cos(course_2) * ey
    if lead > 0.0:  # not begun at W (L_1 clipped at 0): it lands on leg 2's line
        assert abs(cross) < 1e-9 * max(1.0, abs(ex) + abs(ey))
    else:  # begun at W: the landing offset is within d_dev
        assert abs(cross) <= 1.5 + 1e-9


# ---------------------------------------------------------------------- landing rate, by hand
def test_landing_rate_by_hand():
    # on the leg (course 0, y_e = 0), heading 0.5 rad off it, no current: the rest of the
    # turn carries the vehicle k = U (1 - cos 0.5) = 0.2 * 0.122417 to the side: away from
    # the leg, so r >= k / d_off = 0.0244835 rad/s (d_off = 1 m)
    r = landing_rate(0.0, 0.0, 0.5, -0.5, 0.2, 0.0, 0.0, 0.25, 1.0, R_MAX)
    assert r == pytest.approx(0.2 * (1 - math.cos(0.5)) / 1.0, rel=1e-12)
    # 1 m short of the leg, heading towards it: it may overshoot by d_over = 0.25 m,
    # r >= k / (d_over + |y_e|) = 0.0244835 / 1.25
    r = landing_rate(-1.0, 0.0, 0.5, -0.5, 0.2, 0.0, 0.0, 0.25, 1.0, R_MAX)
    assert r == pytest.approx(0.2 * (1 - math.cos(0.5)) / 1.25, rel=1e-12)
    # already 1 m (d_off) off and the turn carries it farther: full rate
    assert landing_rate(1.0, 0.0, 0.5, -0.5, 0.2, 0.0, 0.0, 0.25, 1.0, R_MAX) == R_MAX
    # nothing left to turn: no bound
    assert landing_rate(0.3, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.25, 1.0, R_MAX) == 0.0
    # a current across the leg adds V_c |Delta psi_rem| to the drift: 0.1 * 0.5 more
    r = landing_rate(0.0, 0.0, 0.5, -0.5, 0.2, 0.0, 0.1, 0.25, 1.0, R_MAX)
    assert r == pytest.approx((0.2 * (1 - math.cos(0.5)) + 0.05) / 1.0, rel=1e-12)


# ---------------------------------------------------------------------- closed loop
#: A random mission on which an early turn once missed its waypoint and circled until the
#: time limit; the turn is now abandoned and the corner flown on leg 1.
ABANDONED = [[0.0, 0.0, 5.0], [-16.06552470383466, -3.416374878763768, 4.285763193391936],
             [-1.3131053674788227, -23.172386469469973, 2.3740467460402233],
             [-8.421076391959891, -20.60648826117879, 3.7891199847514843],
             [-3.7707456930195713, -17.268142501076802, 2.6745450932136716],
             [-11.815683498158673, -0.9293164704969179, 3.8571763536152908],
             [5.003435128864261, 0.9657295408820148, 4.020426568778788]]


@pytest.mark.slow
def test_a_turn_that_misses_its_waypoint_is_abandoned_and_the_mission_completes():
    mission = make_mission(ABANDONED)
    ctrl = make_controller("eco", V, ControllerSettings().for_mission(mission))
    aborted = []

    class Watch:  # reads the controller's memory before each step
        def measure(self, t, x):
            aborted.append(bool(ctrl._memory[0]["eco_aborted"]))
            return x

    res = simulate(V, mission, ctrl, ConstantCurrent(-0.09151977046047563, 0.04328676233075447),
                   navigation=Watch())
    assert any(aborted)
    assert res.termination == "completed"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["zigzag_climb", "square"])
def test_eco_never_uses_more_energy_than_proposed_on_sharp_turns(name):
    """The issue's own missions with sharp turns, under the five currents of Table I."""
    mission = load_mission(EXAMPLES / f"{name}.yaml")
    for current in TABLE1_CURRENTS:
        out = {}
        for method in ("proposed", "eco"):
            ctrl = make_controller(method, V, ControllerSettings().for_mission(mission))
            out[method] = summarize(simulate(V, mission, ctrl, current))
        assert out["eco"]["completed"], (name, current)
        assert out["eco"]["energy_J"] < out["proposed"]["energy_J"], (name, current)


# Eco against proposed on the ten cases of Table I: tests/test_table1_regression.py, on the
# Table I run itself (it flies both methods on those cases).
