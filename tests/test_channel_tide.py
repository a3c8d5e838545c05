"""The channel tide (YAML kind ``channel_tide``): hand-derived values, derivatives, flux, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvpf import cli
from auvpf.currents import ChannelTideCurrent, load_current_field
from auvpf.inputs import InputError

M2 = 44714.0
NARROWS = dict(heading_deg=0.0, distance_m=[0, 1300, 1350, 2650, 2700, 4000],
               width_m=[600, 600, 300, 300, 600, 600], mean_mps=-0.02,
               constituents=[{"amplitude_mps": 0.2, "period_s": M2, "phase_deg": 0.0}])


def test_hand_derived_values():
    c = ChannelTideCurrent(**NARROWS)
    # outside the narrows at flood peak: -0.02 + 0.2, north
    np.testing.assert_allclose(c.velocity(np.array([100.0, 50.0, 5.0]), 0.0), [0.18, 0.0, 0.0],
                               rtol=0, atol=1e-15)
    # in the narrows (half the width): twice as fast
    np.testing.assert_allclose(c.velocity(np.array([2000.0, -80.0, 3.0]), 0.0),
                               [0.36, 0.0, 0.0], rtol=0, atol=1e-15)
    # halfway down the ramp from 600 m to 300 m (w = 450 m): f = 600/450 = 4/3
    # a quarter period later the tide is slack: only the mean is left
    np.testing.assert_allclose(c.velocity(np.array([1325.0, 0.0, 0.0]), M2 / 4),
                               [-0.02 * 4 / 3, 0.0, 0.0], rtol=0, atol=1e-15)
    # before the first and after the last station the width is held
    np.testing.assert_allclose(c.velocity(np.array([-500.0, 0, 0]), 0.0),
                               c.velocity(np.array([5000.0, 0, 0]), 0.0), rtol=0, atol=0)


def test_heading_and_origin_turn_and_move_the_axis():
    c = ChannelTideCurrent(heading_deg=90.0, distance_m=[0, 100], width_m=[100, 50],
                           mean_mps=0.1, origin_m=[10.0, 20.0])
    # east axis through (10, 20): s = y - 20; at y = 70 the width is 75 m: f = 100/75
    v = c.velocity(np.array([-999.0, 70.0, 0.0]), 123.0)
    np.testing.assert_allclose(v, [0.0, 0.1 * 100 / 75, 0.0], atol=1e-15)
    assert c.along_axis([-999.0, 70.0, 0.0]) == pytest.approx(50.0)


def test_volume_flux_is_kept_along_the_channel():
    c = ChannelTideCurrent(**NARROWS)
    for s in np.linspace(-100, 4100, 85):
        f, _ = c.width_factor(float(s))
        width = np.interp(s, NARROWS["distance_m"], NARROWS["width_m"])
        assert f * width == pytest.approx(600.0, rel=1e-14)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-200, 4200), y=st.floats(-300, 300), t=st.floats(0, 2 * M2),
       heading=st.floats(-180, 180))
def test_gradient_and_time_derivative_are_the_field_s(x, y, t, heading):
    c = ChannelTideCurrent(**{**NARROWS, "heading_deg": heading})
    p = np.array([x, y, 4.0])
    s = c.along_axis(p)
    if min(abs(s - d) for d in NARROWS["distance_m"]) < 0.5:
        return  # the width's kinks: one-sided derivatives differ there
    h = 1e-3
    J = np.column_stack([(c.velocity(p + h * e, t) - c.velocity(p - h * e, t)) / (2 * h)
                         for e in np.eye(3)])
    np.testing.assert_allclose(c.gradient(p, t), J, rtol=0, atol=1e-9)
    dt = 1.0
    dv = (c.velocity(p, t + dt) - c.velocity(p, t - dt)) / (2 * dt)
    np.testing.assert_allclose(c.time_derivative(p, t), dv, rtol=0, atol=1e-9)
    # curl-free, horizontal
    G = c.gradient(p, t)
    assert G[0, 1] == pytest.approx(G[1, 0], abs=1e-15) and not G[2].any()


def test_yaml_file_reads_into_the_same_field(tmp_path):
    path = tmp_path / "narrows.yaml"
    path.write_text("kind: channel_tide\nheading_deg: 0\n"
                    "distance_m: [0, 1300, 1350, 2650, 2700, 4000]\n"
                    "width_m: [600, 600, 300, 300, 600, 600]\nmean_mps: -0.02\n"
                    "constituents:\n  - {amplitude_mps: 0.2, period_s: 44714.0}\n")
    field = load_current_field(str(path))
    assert field == ChannelTideCurrent(**NARROWS)
    assert field.describe()["kind"] == "channel_tide"


@pytest.mark.parametrize("change, where, what", [
    ({"distance_m": [0, 100, 100], "width_m": [1, 1, 1]}, "distance_m[2]",
     "strictly increasing"),
    ({"width_m": [600, 0, 300, 300, 600, 600]}, "width_m[1]", "> 0"),
    ({"width_m": [600, 600]}, "width_m", "one width per station"),
    ({"distance_m": [5]}, "distance_m", "at least two"),
    ({"constituents": [{"amplitude_mps": [0.2, 0, 0], "period_s": M2}]},
     "constituents[0].amplitude_mps", "expected a number"),
    ({"constituents": [{"amplitude_mps": 0.2, "period_s": -1.0}]},
     "constituents[0].period_s", "> 0"),
])
def test_bad_values_name_the_field(change, where, what):
    with pytest.raises(InputError) as err:
        ChannelTideCurrent(**{**NARROWS, **change})
    assert err.value.field == where and what in str(err.value)


def test_bad_file_is_one_error_line(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("kind: channel_tide\nheading_deg: 0\ndistance_m: [0, 10]\n"
                    "width_m: [5, -1]\nconstituents: []\n")
    # in-process: an exception escaping main would fail the test (no traceback possible)
    code = cli.main(["run", "--mission", "lawnmower", "--method", "proposed",
                     "--current-field", str(path), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 2 and not (tmp_path / "out").exists() and captured.out == ""
    assert captured.err == f"error: {path}: width_m[1]: expected a number > 0, got -1\n"


def test_without_constituents_it_is_a_steady_channel_flow():
    c = ChannelTideCurrent(heading_deg=45.0, distance_m=[0, 10], width_m=[10, 10],
                           mean_mps=0.1, constituents=[])
    v = c.velocity(np.zeros(3), 0.0)
    np.testing.assert_allclose(v, [0.1 / math.sqrt(2), 0.1 / math.sqrt(2), 0.0], atol=1e-16)
    assert not c.time_derivative(np.zeros(3), 5.0).any()


def test_velocities_at_once_are_the_pointwise_ones():
    c = ChannelTideCurrent(**{**NARROWS, "heading_deg": 30.0, "origin_m": [5.0, -7.0]})
    rng = np.random.default_rng(3)
    positions = rng.uniform([-300, -300, 0], [4300, 300, 20], size=(40, 3))
    times = rng.uniform(0, 2 * M2, size=25)
    at_once = c.velocities(positions, times)
    one_by_one = np.array([[c.velocity(p, t) for t in times] for p in positions])
    np.testing.assert_allclose(at_once, one_by_one, rtol=0, atol=1e-15)
