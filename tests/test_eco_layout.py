"""Eco on a thruster layout other than eq. 2's (the BlueROV2 Heavy): the yaw feedforward of a
ramp that ends at the LOS heading, the corner plan that flies the cheaper way round, the
planned turn's radius held at the speed flown, and a latched turn's crab for the speed flown
before the switch.

Eq. 2's layout (DROP-Sphere) keeps the paper-era behaviour (Table I is bit-identical,
``tests/test_table1_regression.py``); the comparisons below pin both.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvpf.controllers import ControllerSettings, Segment, kernel_config, make_controller
from auvpf.experiments import table1_cases
from auvpf.guidance import crab_angle
from auvpf.simulation import SimulationSettings, simulate
from auvpf.turns import (
    TurnCorner,
    TurnCost,
    corner_plan,
    course_ground_speed,
    ending_ramp_reference,
    keep_corner_inputs,
    lead_bound,
    mean_ramp_reference,
    planned_corner,
    speed_held_rate,
    trochoid_plan,
    turned_corner,
)
from auvpf.vehicle import shipped_vehicle, thruster_power

HEAVY = shipped_vehicle("bluerov2_heavy")


# ---------------------------------------------------------------------- the ending ramp
@settings(max_examples=200, deadline=None)
@given(psi=st.floats(-4.0, 4.0), rate=st.floats(-6.0, 6.0), left=st.floats(-4.0, 4.0),
       horizon=st.integers(1, 20), dt=st.sampled_from([0.05, 0.1, 0.2]))
def test_ending_ramp_is_the_mean_of_the_ramp_stopped_at_its_heading(psi, rate, left, horizon,
                                                                    dt):
    got = ending_ramp_reference(psi, rate, left, horizon, dt)
    k = np.arange(1, horizon + 1)
    if rate * left > 0.0:  # brute force: the ramp, stopped where it reaches psi + left
        want = psi + math.copysign(np.mean(np.minimum(abs(rate) * k * dt, abs(left))), rate)
    else:  # moving away from its heading, or still: the present point
        want = psi
    assert got == pytest.approx(want, abs=1e-12)
    # it never passes the heading the ramp moves to, and is the unbounded ramp's mean
    # (auvpf.turns.mean_ramp_reference) when the ramp does not end within the horizon
    assert abs(got - psi) <= abs(left) + 1e-12
    if rate * left > 0.0 and abs(left) >= abs(rate) * horizon * dt:
        assert got == pytest.approx(mean_ramp_reference(psi, rate, horizon, dt), abs=1e-12)


def test_ending_ramp_by_hand():
    # 0.3 rad left at 1 rad/s, 10 steps of 0.1 s: 0.1, 0.2, 0.3 x 8 -> mean 0.27
    assert ending_ramp_reference(1.0, 1.0, 0.3, 10, 0.1) == pytest.approx(1.27)
    assert ending_ramp_reference(1.0, -1.0, -0.3, 10, 0.1) == pytest.approx(0.73)
    assert mean_ramp_reference(1.0, 1.0, 10, 0.1) == pytest.approx(1.55)  # overshoots 1.3


def test_heavy_eco_first_step_does_not_overshoot_the_los_heading():
    """A start 0.8 rad off eco's heading: the straight-leg rate limit r* (about 5 rad/s on the
    Heavy, whose yaw damping is small) lets the setpoint jump 0.5 rad in one step, and the
    unbounded ramp's mean had handed the MPC a reference 2.4 rad past the LOS heading: 1664 W
    at the first step against the proposed method's 678 W (the Heavy's inspection at
    [0.0417, 0.0963], 487 J more on its first leg)."""
    state = np.zeros(12)
    state[0], state[5] = 7.0, math.radians(30.0)
    seg = Segment([7.0, 0.0, 0.0], [13.06217783, 3.5, 2.0], [13.06217783, 10.5, 4.0])
    current = np.array([0.0417, 0.0963, 0.0])
    power = {}
    for method in ("proposed", "eco"):
        ctrl = make_controller(method, HEAVY)
        out = ctrl.step(state, current, seg)
        power[method] = float(np.sum(thruster_power(HEAVY, np.asarray(out.thrusts))))
    assert power["eco"] <= 1.01 * power["proposed"]


# ---------------------------------------------------------------------- which way round
CFG = kernel_config(ControllerSettings(), HEAVY)[0]


def _corner(v1, v2=0.127, current=(0.0417, 0.0963), courses=(0.5 * math.pi, 0.0)):
    """The corner and cost of corner_plan for a corner of the Heavy's lawnmower (north, then
    east)."""
    cur = np.array([*current, 0.0])
    g1, g2 = courses
    b1, b2 = crab_angle(cur, g1, v1), crab_angle(cur, g2, v2)
    dchi = math.remainder(g2 - g1, 2.0 * math.pi)
    dpsi = dchi - math.remainder(b2 - b1, 2.0 * math.pi)
    return (TurnCorner(g1, g2, g1 - b1, dpsi, 0.5 * (v1 + v2), cur[0], cur[1],
                       course_ground_speed(cur, g1, v1, b1),
                       course_ground_speed(cur, g2, v2, b2), 5.0, 5.0),
            TurnCost(12.0, CFG["turn_thrust_per_rate"], HEAVY.alpha, 1.5, 1.5,
                     CFG["turn_max_rate"]))


def _both_ways(args):
    corner, cost = args
    dpsi = corner.heading_change
    other = dpsi - math.copysign(2.0 * math.pi, dpsi)
    shorter, longer = (dpsi, other) if abs(dpsi) <= math.pi else (other, dpsi)
    return [(d, trochoid_plan(turned_corner(corner, d), cost)) for d in (shorter, longer)]


def _corner_plan(args, cheapest):
    plan = corner_plan(*args, cheapest)
    return plan.feasible, plan.lead, plan.turn_rate, plan.heading_change


def test_corner_plan_flies_the_cheaper_way_on_a_layout_the_shorter_on_eq_2s():
    """The lawnmower's corner at (0, 20) in [0.0417, 0.0963] at 0.060 m/s on leg 1: the crabs
    make Delta psi = -3.200 rad. The shorter way (+3.083 rad) is a fast turn of +14 J, the
    other a slow one that cuts the corner, -255 J (the run had flown the +14 J one when its
    speed drifted to this, a 4-rad turn at 3 rad/s: 209 J more than the proposed method)."""
    args = _corner(0.060)
    (short, (ok_s, _, _, e_short, _)), (long_, (ok_l, _, _, e_long, _)) = _both_ways(args)
    assert ok_s and ok_l and abs(short) < math.pi < abs(long_) and e_long < e_short
    planned, _lead, _rate, dpsi = _corner_plan(args, False)  # eq. 2's layout
    assert planned and dpsi == short
    planned, lead, rate, dpsi = _corner_plan(args, True)  # any other layout
    assert planned and dpsi == long_
    assert (lead, rate) == trochoid_plan(turned_corner(args[0], long_), args[1])[1:3]


@settings(max_examples=100, deadline=None)
@given(v1=st.floats(0.03, 0.3), v2=st.floats(0.03, 0.3), cx=st.floats(-0.15, 0.15),
       cy=st.floats(-0.15, 0.15), g1=st.floats(-math.pi, math.pi),
       turn=st.floats(0.3, 2.8), port=st.booleans())
def test_corner_plan_is_the_least_energy_of_the_two_ways(v1, v2, cx, cy, g1, turn, port):
    g2 = g1 + (-turn if port else turn)
    args = _corner(v1, v2, (cx, cy), (g1, g2))
    plans = [(d, p) for d, p in _both_ways(args) if p[0]]
    planned, lead, rate, dpsi = _corner_plan(args, True)
    assert planned == bool(plans)
    if plans:
        best = min(p[3] for _, p in plans)
        d, p = next((d, p) for d, p in plans if p[3] == best)
        assert (dpsi, lead, rate) == (d, p[1], p[2])
    # eq. 2's layout: the shorter way if it has a plan, else the other
    planned, lead, rate, dpsi = _corner_plan(args, False)
    if plans:
        assert (dpsi, lead, rate) == (plans[0][0], plans[0][1][1], plans[0][1][2])


# ---------------------------------------------------------------------- the planned radius
@settings(max_examples=200, deadline=None)
@given(rate=st.floats(1e-3, 5.0), planned=st.floats(0.01, 2.0), speed=st.floats(0.01, 2.0))
def test_speed_held_rate_keeps_the_planned_radius(rate, planned, speed):
    held = speed_held_rate(rate, planned, speed)
    assert speed / held == pytest.approx(planned / rate, rel=1e-12)  # radius U / r
    assert speed_held_rate(rate, planned, planned) == pytest.approx(rate, rel=1e-15)
    for bad in (0.0, -0.1, math.nan, math.inf):  # no speed to scale by: the rate as it is
        assert speed_held_rate(rate, bad, speed) == rate
        assert speed_held_rate(rate, planned, bad) == rate


def test_heavy_still_water_inspection_turn_flies_its_planned_radius():
    """The Heavy's inspection in still water: the corner at WP1 is planned at
    ``(v_1 + v_2) / 2`` with ``v_2`` eq. 9 from the corner (0.0933 m/s), but once the target
    has switched stage 1 commands 0.0981 m/s; at the planned heading rate the arc through the
    water was wider than planned (before :func:`speed_held_rate`: radius 6.39 m against
    6.06 m), and eco flew 1.7 m more than the proposed method over the mission. The radius
    flown after the switch, ``U / r`` from the log, is now the plan's ``U_plan / r_plan``."""
    case = table1_cases([(0.0, 0.0)], missions=["inspection"], methods=["eco"],
                        figure_current=None)[0]
    ctrl = make_controller("eco", HEAVY, mission=case.mission)
    plans, step = [], ctrl.step

    def recording(state, current, segment):
        out = step(state, current, segment)
        planned_corner(ctrl._sp, ctrl._cfg, ctrl._memory)  # this step's plan, if not made
        m = ctrl._memory[0]
        plans.append((float(m["eco_corner_speed"]), float(m["eco_corner_rate"])))
        return out

    ctrl.step = recording
    result = simulate(HEAVY, case.mission, ctrl, case.current,
                      settings=SimulationSettings(max_time_s=90.0))
    log = result.log
    n = min(len(log), len(plans))
    target = log["target"][:n]
    switch = int(np.argmax(target == 2))  # the first step guided to WP2 (past WP1)
    assert switch > 0
    u_plan, r_plan = plans[switch - 1]  # WP1's plan (the next step plans WP2's corner)
    u_h = np.cos(log["theta"]) * log["u_r"] + np.sin(log["theta"]) * log["w_r"]
    window = slice(switch + 50, switch + 250)  # 5 s after the switch, 20 s of the turn
    radius = np.median(u_h[window] / log["r"][window])
    assert radius == pytest.approx(u_plan / r_plan, rel=0.01)


# ---------------------------------------------------------------------- the latched turn's crab
@pytest.mark.parametrize("current", [(0.0417, 0.0963), (0.0841, -0.1718), (-0.0342, -0.0678)])
def test_heavy_latched_turn_crabs_for_the_speed_flown_before_the_switch(current):
    """A latched turn guides on the next leg while the target is still the corner, so stage 1
    still commands leg 1's relative speed ``v_1``. The LOS heading on leg 2 must crab for that
    speed: ``psi = chi_los - asin(V_perp(chi_los) / v_1)``, ``chi_los = chi_2 - atan(y_e /
    Delta)`` (sideslip "course", the Heavy's). It had crabbed for eq. 9's speed on leg 2,
    ``v_2``, which is not flown until the switch: at the inspection's corner at WP3 at
    [-0.0342, -0.0678] (1 m before it ``v_2`` is 0.054 against ``v_1`` 0.141 m/s) the setpoint
    had swung 14 deg the wrong way before the corner, and eco lost 4.6 s and 50 J there."""
    wp2, wp3, wp4 = (np.array([13.06217783, 10.5, 4.0]), np.array([7.0, 14.0, 6.0]),
                     np.array([0.93782217, 10.5, 8.0]))
    seg = Segment(wp2, wp3, wp4)
    cur = np.array([current[0], current[1], 0.0])
    leg = wp3 - wp2
    state = np.zeros(12)
    state[:3] = wp3 - leg / np.hypot(leg[0], leg[1])  # 1 m (horizontally) before the corner
    first = make_controller("eco", HEAVY)
    assert first._cfg[0]["course_sideslip"]
    sp = first.setpoints(state, cur, seg)
    m = first._memory[0]
    assert m["eco_latched"]  # within the lead: guided on leg 2, the target still WP3
    v1 = math.cos(sp.theta) * sp.u_r + math.sin(sp.theta) * sp.w_r
    chi2 = math.atan2(wp4[1] - wp3[1], wp4[0] - wp3[0])
    y_e = -math.sin(chi2) * (state[0] - wp3[0]) + math.cos(chi2) * (state[1] - wp3[1])
    chi_los = chi2 - math.atan(y_e / first._cfg[0]["lookahead"])
    v_perp = -cur[0] * math.sin(chi_los) + cur[1] * math.cos(chi_los)
    want = chi_los - math.asin(v_perp / v1)
    v2 = float(m["eco_next_speed"])
    before = chi_los - math.asin(max(-1.0, min(1.0, v_perp / v2)))  # crabbed for v_2
    assert abs(math.remainder(before - want, 2.0 * math.pi)) > math.radians(3.0)
    # from that heading (no setpoint yet: the previous one is the state's) eco holds it
    state[5] = want
    second = make_controller("eco", HEAVY)
    psi_s = second.setpoints(state, cur, seg).psi
    assert math.remainder(psi_s - want, 2.0 * math.pi) == pytest.approx(0.0, abs=1e-9)


# ---------------------------------------------------------------------- the plan where needed
DROP = shipped_vehicle("drop_sphere")


@pytest.mark.parametrize("trochoid", [True, False])
@pytest.mark.parametrize("vehicle", [HEAVY, DROP], ids=["heavy", "drop_sphere"])
@settings(max_examples=150, deadline=None)
@given(course_1=st.floats(-math.pi, math.pi), course_change=st.floats(-3.1, 3.1),
       speed_1=st.floats(0.02, 0.6), speed_2=st.floats(0.02, 0.6),
       current=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)),
       legs=st.tuples(st.floats(0.05, 80.0), st.floats(0.05, 80.0)),
       steady_power=st.floats(0.5, 200.0))
def test_a_corner_plan_leads_by_at_most_its_bound(vehicle, trochoid, course_1, course_change,
                                                  speed_1, speed_2, current, legs,
                                                  steady_power):
    """A corner is planned only where its turn may begin (the along-track distance to it
    within :func:`lead_bound`): no plan, either way round or by :func:`turn_plan`, leads by
    more than the bound, so a step that skips the plan latches exactly as one that made it.
    The controller's own records (compiled for them by the step)."""
    ctrl = make_controller("eco", vehicle)
    ctrl._cfg[0]["turn_trochoid"] = trochoid
    cur = np.array([*current, 0.0])
    course_2 = course_1 + course_change
    b1, b2 = crab_angle(cur, course_1, speed_1), crab_angle(cur, course_2, speed_2)
    dchi = math.remainder(course_2 - course_1, 2.0 * math.pi)
    dpsi = dchi - math.remainder(b2 - b1, 2.0 * math.pi)
    keep_corner_inputs(ctrl._memory, course_1, course_2, course_1 - b1, dchi, dpsi, speed_1,
                       speed_2, cur, course_ground_speed(cur, course_1, speed_1, b1),
                       course_ground_speed(cur, course_2, speed_2, b2), legs[0], legs[1],
                       steady_power, 0.3)
    bound = lead_bound(ctrl._cfg, ctrl._memory)
    m = ctrl._memory[0]
    assert m["eco_plan_pending"]
    planned_corner(ctrl._sp, ctrl._cfg, ctrl._memory)
    assert not m["eco_plan_pending"]
    lead = float(m["eco_lead"])
    assert math.isfinite(lead) and 0.0 <= lead <= bound
    assert bound <= max(0.5 * legs[0], 0.5 * min(legs)) * (1.0 + 1e-8)  # f_leg 0.5


def test_a_corner_is_planned_only_near_it_and_its_plan_is_the_steps():
    """On the Heavy's lawnmower eco plans a corner at the steps near it only, and the plan
    made there is the one the step's inputs give (planned again from the kept inputs: the
    same numbers). Most of each leg makes no plan: that is what the skip saves."""
    case = table1_cases([(0.0417, 0.0963)], missions=["lawnmower"], methods=["eco"],
                        figure_current=None)[0]
    ctrl = make_controller("eco", HEAVY, mission=case.mission)
    pending, step = [], ctrl.step

    def recording(state, current, segment):
        out = step(state, current, segment)
        m = ctrl._memory[0]
        pending.append(bool(m["eco_plan_pending"]))
        if not m["eco_plan_pending"] and m["eco_has_corner"] and not m["eco_latched"]:
            made = (float(m["eco_lead"]), float(m["eco_corner_rate"]))
            m["eco_plan_pending"] = True  # plan again from the kept inputs
            planned_corner(ctrl._sp, ctrl._cfg, ctrl._memory)
            assert (float(m["eco_lead"]), float(m["eco_corner_rate"])) == made
        return out

    ctrl.step = recording
    result = simulate(HEAVY, case.mission, ctrl, case.current,
                      settings=SimulationSettings(max_time_s=300.0))
    assert len(result.log) > 1000
    share = np.mean(pending)
    assert 0.3 < share < 1.0  # skipped on most steps of a leg, made near the corners
