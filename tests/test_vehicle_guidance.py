"""A vehicle's own tuning of eq. 4 (``guidance:`` in a vehicle file), and the crab for the LOS
course (``sideslip: course``), issue 18's BlueROV2 Heavy on the inspection mission."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvpf.controllers import ControllerSettings, Segment, make_controller
from auvpf.currents import ConstantCurrent
from auvpf.inputs import InputError
from auvpf.metrics import summarize
from auvpf.missions import get_mission
from auvpf.simulation import simulate
from auvpf.vehicle import default_vehicle, load_vehicle, shipped_vehicle

LOOKAHEAD = 2.0
EAST = Segment(np.array([0.0, 0.0, 0.0]), np.array([0.0, 20.0, 0.0]))  # gamma_p^h = 90 deg


def _state(y_e_north: float) -> np.ndarray:
    """On the eastward leg at 5 m, ``y_e_north`` m north of it (y_e = -north for this leg)."""
    x = np.zeros(12)
    x[0], x[1], x[5], x[6] = y_e_north, 5.0, math.pi / 2, 0.1
    return x


def _yaw(sideslip: str, x, current, speed: float) -> float:
    ctrl = make_controller("los", default_vehicle(), ControllerSettings(
        lookahead_m=LOOKAHEAD, sideslip=sideslip, crab_time_constant_s=0.0))
    return ctrl.yaw_setpoint(x, np.array([*current, 0.0]), EAST, speed)


@settings(max_examples=60, deadline=None)
@given(north=st.floats(-3.0, 3.0), cx=st.floats(-0.1, 0.1), cy=st.floats(-0.1, 0.1),
       speed=st.floats(0.12, 0.5))
def test_the_course_crab_sends_the_ground_velocity_along_the_los_course(north, cx, cy, speed):
    # the LOS course for the eastward leg: chi_d = 90 deg - atan(y_e / Delta), y_e = -north;
    # flying psi at `speed` through the water, the velocity over ground must point along chi_d
    chi_d = math.pi / 2 - math.atan(-north / LOOKAHEAD)
    psi = _yaw("course", _state(north), (cx, cy), speed)
    ground = speed * np.array([math.cos(psi), math.sin(psi)]) + np.array([cx, cy])
    across = -ground[0] * math.sin(chi_d) + ground[1] * math.cos(chi_d)
    along = ground[0] * math.cos(chi_d) + ground[1] * math.sin(chi_d)
    assert abs(across) < 1e-12 and along > 0.0


def test_the_path_crab_is_the_papers_eq_4_with_the_crab_of_the_path():
    # 1 m north of the eastward leg (y_e = -1), current 0.06 m/s north, 0.1 m/s through the
    # water: psi = 90 deg - atan(-1 / 2) - asin(V_perp / U), V_perp = -0.06 sin 90 = -0.06
    psi = _yaw("crab", _state(1.0), (0.06, 0.0), 0.1)
    assert psi == pytest.approx(math.pi / 2 + math.atan(0.5) - math.asin(-0.6), abs=1e-12)
    # the course crab differs: chi_d = 90 + 26.57 deg, V_perp(chi_d) = -0.06 sin(chi_d)
    chi = math.pi / 2 + math.atan(0.5)
    psi_c = _yaw("course", _state(1.0), (0.06, 0.0), 0.1)
    assert psi_c == pytest.approx(chi - math.asin(-0.06 * math.sin(chi) / 0.1), abs=1e-12)


def test_the_heavy_file_tunes_eq_4_and_explicit_settings_win():
    heavy = shipped_vehicle("bluerov2_heavy")
    assert dict(heavy.guidance) == {"sideslip": "course", "crab_time_constant_s": 0.0}
    assert make_controller("proposed", heavy).settings.sideslip == "course"
    ctrl = make_controller("proposed", heavy, ControllerSettings(sideslip="crab"))
    assert ctrl.settings.sideslip == "crab" and ctrl.settings.crab_time_constant_s == 0.0
    paper = make_controller("proposed", default_vehicle()).settings
    assert default_vehicle().guidance == ()
    assert (paper.sideslip, paper.crab_time_constant_s) == ("crab", 10.0)
    # an unset setting hashes as the paper's value: a sweep's run keys (and draws) keep
    assert ControllerSettings().identity() == ControllerSettings(
        sideslip="crab", crab_time_constant_s=10.0).identity()


@pytest.mark.parametrize("text, field, words", [
    ("guidance: course\n", "guidance", "expected a mapping"),
    ("guidance: {sideslip: curse}\n", "guidance.sideslip", "expected one of crab, measured"),
    ("guidance: {crab_time_constant_s: -1}\n", "guidance.crab_time_constant_s", ">= 0"),
    ("guidance: {crab_time_constant: 1}\n", "guidance.crab_time_constant",
     "did you mean 'guidance.crab_time_constant_s'"),
])
def test_a_bad_guidance_section_is_one_error(tmp_path, text, field, words):
    path = tmp_path / "v.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        load_vehicle(path)
    assert err.value.field.startswith(field) and words in err.value.message
    assert str(path) in str(err.value)


def test_a_guidance_section_names_the_vehicle_modified(tmp_path):
    path = tmp_path / "v.yaml"
    path.write_text("name: tuned\nguidance: {sideslip: course}\n")
    v = load_vehicle(path)
    assert dict(v.guidance) == {"sideslip": "course"}
    assert make_controller("los", v).settings.crab_time_constant_s == 10.0


@pytest.mark.slow
def test_the_heavy_holds_the_inspection_legs_in_the_strongest_cross_current():
    # issue 18: the 3D cross-track error at most 0.5 m; with the crab for the path this case
    # left 0.69 m (proposed) and 0.50 m (LOS)
    heavy = shipped_vehicle("bluerov2_heavy")
    mission = get_mission("inspection")
    for method in ("proposed", "los"):
        r = simulate(heavy, mission, make_controller(
            method, heavy, ControllerSettings().for_mission(mission)),
            ConstantCurrent(-0.0541, 0.1382))
        s = summarize(r)
        assert r.completed and s["cross_track_m"] <= 0.5, (method, s["cross_track_m"])
