"""The ILOS and ALOS baselines (issue 16, item 4): the pure laws, their equilibria, the
closed-loop kinematic model, the controllers' memory, and whole runs.

Hand-derived equilibria (``docs/baselines.md``). A kinematic vehicle moving along its heading
``psi`` at relative speed ``U`` through a constant current, on a straight path of direction
``chi`` (``V_c^perp = -V_c^x sin chi + V_c^y cos chi``), has ``dy_e/dt = U sin(psi - chi) +
V_c^perp``. On the path (``y_e = 0``) and at rest in it (``dy_e/dt = 0``) the heading offset is
the crab angle, ``chi - psi = beta_ss = asin(V_c^perp / U)``
(:func:`auvpf.guidance.crab_angle`). ILOS sets ``chi - psi = atan((y_e + sigma y_int) /
Delta)``, so its integral state settles at ``y_int* = (Delta / sigma) tan(beta_ss)``; ALOS
sets ``chi - psi = beta_hat + atan(y_e / Delta)``, so ``beta_hat* = beta_ss``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvpf import cli
from auvpf.controllers import (
    ALOSController,
    ControllerSettings,
    ILOSController,
    Segment,
    make_controller,
)
from auvpf.guidance import (
    alos_estimate_rate,
    crab_angle,
    horizontal_cross_track_error,
    ilos_integral_rate,
    ilos_pitch_setpoint,
    ilos_yaw_setpoint,
    los_yaw_setpoint,
    projection,
)
from auvpf.inputs import InputError
from auvpf.methods import METHODS, method_label
from auvpf.vehicle import default_vehicle

DT = 0.1  # s, the control period


def _fly(law, speed, current, course, y0, lookahead, gain, duration, bound=1.0):
    """The kinematic closed loop: heading = setpoint, ``p' = U [cos psi, sin psi] + V_c``.

    Returns the final cross-track error (m) and the law's state (ILOS: ``y_int`` in s; ALOS:
    ``beta_hat`` in rad), both integrated by forward Euler at :data:`DT`.
    """
    start = np.zeros(3)
    pos = np.array([-y0 * math.sin(course), y0 * math.cos(course), 0.0])
    state = 0.0
    for _ in range(int(round(duration / DT))):
        y_e = horizontal_cross_track_error(pos, start, course)
        if law == "ilos":
            psi = ilos_yaw_setpoint(course, y_e, lookahead, gain, state)
            rate = ilos_integral_rate(y_e, lookahead, gain, state)
        else:
            psi = los_yaw_setpoint(course, y_e, lookahead, state)
            rate = alos_estimate_rate(y_e, lookahead, gain, state, bound, 0.01)
        state += DT * rate
        pos[0] += DT * (speed * math.cos(psi) + current[0])
        pos[1] += DT * (speed * math.sin(psi) + current[1])
    return horizontal_cross_track_error(pos, start, course), state


# ---------------------------------------------------------------------- the pure laws
def test_ilos_laws_hand_numbers():
    # Delta = 2 m, sigma = 0.1 m/s: rate = Delta e / (Delta^2 + (e + sigma e_int)^2)
    assert ilos_integral_rate(1.0, 2.0, 0.1, 0.0) == pytest.approx(2.0 / 5.0)
    assert ilos_integral_rate(1.0, 2.0, 0.1, 10.0) == pytest.approx(2.0 / 8.0)  # e + 1 = 2
    assert ilos_integral_rate(0.0, 2.0, 0.1, 37.0) == 0.0  # on the path the state stays
    # far from the path the state integrates slowly (the law's anti-windup): 20/404 vs 10/4
    assert ilos_integral_rate(10.0, 2.0, 0.1, 0.0) == pytest.approx(20.0 / 104.0)
    # psi_s = gamma - atan((y_e + sigma y_int) / Delta); theta_s = gamma_v + atan(...)
    assert ilos_yaw_setpoint(0.3, 1.0, 2.0, 0.1, 10.0) == pytest.approx(0.3 - math.atan(1.0))
    assert ilos_pitch_setpoint(-0.1, 1.0, 2.0, 0.1, 10.0) == pytest.approx(-0.1 + math.atan(1.0))


def test_projection_hand_numbers():
    # inside the bound, or pointing back in: unchanged
    assert projection(0.5, 2.0, 1.0, 0.1) == 2.0
    assert projection(1.05, -2.0, 1.0, 0.1) == -2.0
    assert projection(-1.05, 2.0, 1.0, 0.1) == 2.0
    # between M and M + eps, pointing out: faded by c = (1.05^2 - 1) / (1.1^2 - 1) = 0.4881
    c = (1.05**2 - 1.0) / (1.1**2 - 1.0)
    assert projection(1.05, 2.0, 1.0, 0.1) == pytest.approx((1.0 - c) * 2.0)
    assert projection(-1.05, -2.0, 1.0, 0.1) == pytest.approx(-(1.0 - c) * 2.0)
    # at and beyond M + eps: stopped
    assert projection(1.1, 2.0, 1.0, 0.1) == pytest.approx(0.0)
    assert projection(1.5, 2.0, 1.0, 0.1) == 0.0
    # ALOS rate = gamma Delta / sqrt(Delta^2 + e^2) Proj: 0.025 * 2 / sqrt(8) * 2 at e = 2
    assert alos_estimate_rate(2.0, 2.0, 0.025, 0.0, 1.0, 0.1) == pytest.approx(
        0.025 * 2.0 / math.sqrt(8.0) * 2.0)


@pytest.mark.parametrize(("speed", "v_perp"), [(0.5, 0.1), (0.3, -0.15), (1.0, 0.6)])
def test_ilos_integral_settles_at_the_crab_angle(speed, v_perp):
    lookahead, sigma, course = 2.0, 0.1, math.radians(30.0)
    current = (-v_perp * math.sin(course), v_perp * math.cos(course))
    y_e, y_int = _fly("ilos", speed, current, course, 3.0, lookahead, sigma, 3000.0)
    beta_ss = math.asin(v_perp / speed)
    assert beta_ss == pytest.approx(crab_angle(np.array([*current, 0.0]), course, speed))
    # y_int* = (Delta / sigma) tan(asin(V_perp / U)); e.g. 20 * 0.2 / sqrt(0.96) = 4.0825 s
    assert y_int == pytest.approx(lookahead / sigma * math.tan(beta_ss), rel=1e-6)
    assert abs(y_e) < 1e-6


@pytest.mark.parametrize(("speed", "v_perp"), [(0.5, 0.1), (0.3, -0.15), (1.0, 0.6)])
def test_alos_estimate_settles_at_the_crab_angle(speed, v_perp):
    lookahead, gamma, course = 2.0, 0.025, math.radians(-120.0)
    current = (-v_perp * math.sin(course), v_perp * math.cos(course))
    y_e, beta_hat = _fly("alos", speed, current, course, -3.0, lookahead, gamma, 3000.0)
    # beta_hat* = asin(V_perp / U): 0.201358 rad at 0.1 / 0.5
    assert beta_hat == pytest.approx(math.asin(v_perp / speed), rel=1e-6)
    assert abs(y_e) < 1e-6


def test_alos_projection_holds_the_estimate_when_no_heading_suffices():
    # V_perp = 0.45 m/s at U = 0.5: the crab would be 64 deg; with M = 0.5 rad the estimate
    # stops within one step past M + eps and the vehicle settles off the path, at
    # atan(y_e / Delta) = asin(0.9) - beta_hat
    y_e, beta_hat = _fly("alos", 0.5, (0.0, 0.45), 0.0, 0.0, 2.0, 0.025, 2000.0, bound=0.5)
    assert 0.5 < beta_hat < 0.51 + DT * 0.025 * 2.0
    assert y_e == pytest.approx(2.0 * math.tan(math.asin(0.9) - beta_hat), rel=1e-3)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(law=st.sampled_from(["ilos", "alos"]), speed=st.floats(0.2, 1.0),
       ratio=st.floats(-0.5, 0.5), along=st.floats(-0.5, 0.5), course=st.floats(-3.1, 3.1),
       y0=st.floats(-10.0, 10.0), lookahead=st.floats(1.0, 5.0))
def test_kinematic_closed_loop_converges_to_the_path(law, speed, ratio, along, course, y0,
                                                     lookahead):
    """Any constant current up to half the speed across the path (and any along it), any
    start within 10 m: both laws at their default gains bring the cross-track error below
    1 cm within 800 s (the slowest linearised mode, U = 0.2 m/s and Delta = 5 m, decays with
    a time constant of about 100 s)."""
    gains = ControllerSettings()
    gain = gains.ilos_sigma_h if law == "ilos" else gains.alos_gamma_h
    v_perp, v_along = ratio * speed, along * speed
    current = (v_along * math.cos(course) - v_perp * math.sin(course),
               v_along * math.sin(course) + v_perp * math.cos(course))
    y_e, _state = _fly(law, speed, current, course, y0, lookahead, gain, 800.0,
                       bound=gains.alos_bound)
    assert abs(y_e) < 0.01


# ---------------------------------------------------------------------- the controllers
def test_registered_with_labels():
    assert "ilos" in METHODS and "alos" in METHODS
    assert (method_label("ilos"), method_label("alos")) == ("ILOS", "ALOS")
    vehicle = default_vehicle()
    assert isinstance(make_controller("ilos", vehicle), ILOSController)
    assert isinstance(make_controller("alos", vehicle), ALOSController)


def _state(x, y, z, psi=0.0, u_r=0.3):
    return np.array([x, y, z, 0.0, 0.0, psi, u_r, 0.0, 0.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("method", ["ilos", "alos"])
def test_steering_reads_no_current(method):
    """The yaw and pitch setpoints are the same whatever the current estimate (the speed
    of eq. 13 is the benchmark's, which reads it)."""
    vehicle = default_vehicle()
    seg = Segment([0.0, 0.0, 5.0], [30.0, 0.0, 10.0])
    out = []
    for current in ([0.0, 0.0, 0.0], [0.1, -0.15, 0.0]):
        ctrl = make_controller(method, vehicle)
        for _ in range(3):
            sp = ctrl.setpoints(_state(4.0, 1.2, 5.5), np.array(current), seg)
        out.append(sp)
    assert out[0].psi == out[1].psi and out[0].theta == out[1].theta
    assert out[0].w_r == out[1].w_r == 0.0
    assert out[0].u_r != out[1].u_r


@pytest.mark.parametrize("method", ["ilos", "alos"])
def test_states_advance_per_step_and_restart_on_a_new_segment(method):
    vehicle = default_vehicle()
    cfg = ControllerSettings()
    ctrl = make_controller(method, vehicle, cfg)
    seg1 = Segment([0.0, 0.0, 5.0], [30.0, 0.0, 5.0])
    seg2 = Segment([30.0, 0.0, 5.0], [30.0, 10.0, 5.0])
    current = np.zeros(3)
    h_key, v_key = ("y_int", "z_int") if method == "ilos" else ("beta_hat", "alpha_hat")
    # first step on seg1 at y_e = 1 m, z_e = 0.5 m (below the path): one Euler step from 0
    ctrl.step(_state(10.0, 1.0, 5.5), current, seg1)
    if method == "ilos":
        expect_h = DT * 2.0 * 1.0 / (4.0 + 1.0)
        expect_v = DT * 2.0 * 0.5 / (4.0 + 0.25)
    else:
        expect_h = DT * cfg.alos_gamma_h * 2.0 / math.sqrt(5.0) * 1.0
        expect_v = DT * cfg.alos_gamma_v * 2.0 / math.sqrt(4.25) * 0.5
    states = ctrl.guidance_states
    assert states[h_key] == pytest.approx(expect_h) and states[v_key] == pytest.approx(expect_v)
    for _ in range(20):
        ctrl.step(_state(10.0, 1.0, 5.5), current, seg1)
    assert ctrl.guidance_states[h_key] > 10 * expect_h
    # steady_setpoints and yaw_setpoint read the states without moving them
    before = ctrl.guidance_states
    ctrl.steady_setpoints(_state(10.0, 1.0, 5.5), current, seg1)
    ctrl.yaw_setpoint(_state(10.0, 1.0, 5.5), current, seg1, 0.3)
    assert ctrl.guidance_states == before
    # a non-finite measurement falls back and leaves them alone
    out = ctrl.step(_state(np.nan, 1.0, 5.5), current, seg1)
    assert ctrl.guidance_states == before and np.all(np.isfinite(out.thrusts))
    # the switch to seg2: from zero again (on seg2 y_e = 0, z_e = 0.5 m)
    ctrl.step(_state(30.0, 2.0, 5.5), current, seg2)
    states = ctrl.guidance_states
    assert states[h_key] == pytest.approx(0.0, abs=1e-12)
    assert states[v_key] == pytest.approx(expect_v)
    ctrl.reset()
    assert ctrl.guidance_states == {h_key: 0.0, v_key: 0.0}


@pytest.mark.parametrize(("key", "value"), [("ilos_sigma_h", 0.0), ("alos_gamma_v", -1.0),
                                            ("alos_margin", math.nan),
                                            ("alos_bound", 2.0)])
def test_bad_gain_is_refused(key, value):
    from dataclasses import replace
    with pytest.raises(InputError, match=key):
        ILOSController(default_vehicle(), replace(ControllerSettings(), **{key: value}))


# ---------------------------------------------------------------------- whole runs
def test_cli_run_ilos_completes(tmp_path, capsys):
    mission = tmp_path / "tiny.yaml"
    mission.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    out = tmp_path / "run"
    rc = cli.main(["run", "--mission", str(mission), "--method", "ilos", "--current",
                   "0.0,0.05", "--out", str(out), "--max-time", "300", "--no-figures"])
    assert rc == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True and summary["method"] == "ilos"
    assert summary["provenance"]["controller_settings"]["ilos_sigma_h"] == 0.1


@pytest.mark.slow
def test_lawnmower_cross_current_compensated():
    """Lawnmower, 0.15 m/s east (across its 30 m north-south legs). Measured (3D mean
    cross-track error, Table I's metric): ILOS 0.69 m, ALOS 0.52 m, the same benchmark with
    no compensation (ALOS with gamma = 1e-12, i.e. eq. 4 with beta = 0 and eq. 12 with
    alpha = 0) 1.42 m. Bound: both complete, each below 0.8 x the uncompensated error and
    below 0.9 m."""
    from dataclasses import replace

    from auvpf.currents import ConstantCurrent
    from auvpf.metrics import summarize
    from auvpf.missions import get_mission
    from auvpf.simulation import simulate

    vehicle = default_vehicle()
    mission = get_mission("lawnmower")
    base = ControllerSettings().for_mission(mission)
    current = ConstantCurrent(0.0, 0.15)
    runs = {}
    for name, method, cfg in (("ilos", "ilos", base), ("alos", "alos", base),
                              ("none", "alos", replace(base, alos_gamma_h=1e-12,
                                                       alos_gamma_v=1e-12))):
        runs[name] = summarize(simulate(vehicle, mission, make_controller(method, vehicle, cfg),
                                        current))
    assert all(r["completed"] for r in runs.values())
    for name in ("ilos", "alos"):
        assert runs[name]["cross_track_m"] < 0.9
        assert runs[name]["cross_track_m"] < 0.8 * runs["none"]["cross_track_m"]


def test_figures_label_and_colour_every_method():
    """A trajectory figure of all five methods: each labelled as in methods.py, each trace
    in its own colour."""
    from matplotlib import colors as mcolors

    from auvpf import plots
    from auvpf.currents import ConstantCurrent
    from auvpf.missions import make_mission
    from auvpf.simulation import SimulationSettings, simulate

    vehicle = default_vehicle()
    mission = make_mission([[0, 0, 0], [3, 0, 0.5], [3, 3, 1]])
    results = {m: simulate(vehicle, mission, make_controller(m, vehicle),
                           ConstantCurrent(0.0, 0.05), settings=SimulationSettings(max_time_s=2))
               for m in METHODS}
    fig = plots.trajectory_views_figure(results, mission)
    legends = [*fig.legends, *[ax.get_legend() for ax in fig.axes if ax.get_legend()]]
    texts = {t.get_text() for legend in legends for t in legend.get_texts()}
    assert {"ILOS", "ALOS", "LOS", "Proposed", "Eco"} <= texts
    plan = fig.axes[0]
    labels = {method_label(m) for m in METHODS}
    colours = {line.get_label(): mcolors.to_hex(line.get_color()) for line in plan.get_lines()
               if line.get_label() in labels}
    assert set(colours) == labels and len(set(colours.values())) == len(METHODS)


def test_sweep_keys_and_draws_unchanged_by_the_new_settings():
    """The run keys seed each run's disturbances: adding the ILOS/ALOS gains to
    ControllerSettings must not change them (nor, so, any study's Monte-Carlo draws). The
    digests are those of examples/small_sweep.yaml on the commit before ILOS/ALOS (78e04aa);
    hashing ``dataclasses.asdict`` of the new settings gives a different spec hash. A spec
    whose controller settings differ in a gain gets new keys."""
    from dataclasses import replace
    from pathlib import Path

    from auvpf.studies.spec import load_spec

    spec = load_spec(Path(__file__).parent.parent / "examples" / "small_sweep.yaml")
    runs = spec.runs()
    assert spec.spec_hash == "832047c562279aaad81e00e1c12d73f0cd385b5ed9c4b4c5c00fe14134910768"
    assert runs[0].disturbance_key \
        == "24841e68a87800122f1b9a3a1f4fb4101ca2ea7c1d43633797eb2c5072b86e8f"
    assert runs[-1].key == "0b1a881fea07f10f0d3fb988fa8184f2677e5d8b067b952a2247c9c8d6567309"
    base = ControllerSettings()
    assert "ilos_sigma_h" not in base.identity() and "lookahead_m" in base.identity()
    assert replace(base, ilos_sigma_h=0.2).identity()["ilos_sigma_h"] == 0.2


def test_sweep_spec_takes_the_baselines(tmp_path):
    from auvpf.studies.spec import spec_from_mapping

    spec = spec_from_mapping({"missions": ["inspection"], "methods": ["los", "ilos", "alos"],
                              "currents": [[0.0, 0.1]]}, "spec.yaml", tmp_path)
    assert spec.methods == ("los", "ilos", "alos") and spec.n_runs == 3
    assert len({run.key for run in spec.runs()}) == 3
    assert len({run.disturbance_key for run in spec.runs()}) == 1  # paired samples
    with pytest.raises(InputError, match="methods"):
        spec_from_mapping({"missions": ["inspection"], "methods": ["iloss"]}, "spec.yaml",
                          tmp_path)
