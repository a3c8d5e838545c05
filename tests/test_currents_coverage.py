"""A forecast must cover the mission's expected length (eq. 9 along the path), not its time
limit (issue 17, item 5): a 661 s mission was refused by a file with 30 minutes left."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf import cli
from auvpf.currents import ConstantCurrent, load_current_for_mission, write_sample_netcdf
from auvpf.headway import EXPECTED_TIME_EXTRA_S, EXPECTED_TIME_FACTOR, expected_mission_time
from auvpf.inputs import InputError
from auvpf.missions import make_mission
from auvpf.setpoints import optimal_setpoints
from auvpf.simulation import default_max_time
from auvpf.vehicle import default_vehicle

ORIGIN = (43.2, 7.3)
WAYPOINTS = np.array([[0.0, 0.0, 0.0], [40.0, 0.0, 2.0], [40.0, 30.0, 2.0]])


def sample(path, minutes, current=(0.03, 0.02)):
    axis = np.arange(-20.0, 60.01, 10.0)
    write_sample_netcdf(str(path), ConstantCurrent(*current), ORIGIN, x_m=axis, y_m=axis,
                        depth_m=(0.494, 20.0), times_s=np.arange(0.0, minutes * 60.0 + 1, 300.0))
    return path


def test_expected_time_is_eq9_along_the_path_with_the_margin():
    v = default_vehicle()
    current = ConstantCurrent(0.0, 0.0)
    got = expected_mission_time(v, [[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]], current,
                                spacing_m=100.0)
    sp = optimal_setpoints(v, 100.0, 0.0, 0.0, 0.0)
    assert got == pytest.approx(EXPECTED_TIME_FACTOR * 100.0 / sp.u_h + EXPECTED_TIME_EXTRA_S)
    # a following current shortens it against a head current of the same speed
    head = expected_mission_time(v, WAYPOINTS, ConstantCurrent(-0.1, 0.0))
    follow = expected_mission_time(v, WAYPOINTS, ConstantCurrent(0.1, 0.0))
    assert follow < head
    # a cross-current faster than the vehicle: no estimate
    assert expected_mission_time(v, WAYPOINTS, ConstantCurrent(0.0, 2.0)) == math.inf


def test_a_file_shorter_than_the_time_limit_but_longer_than_the_mission_is_read(tmp_path):
    v = default_vehicle()
    mission = make_mission(WAYPOINTS)
    limit = default_max_time(mission)
    path = sample(tmp_path / "f.nc", 30)
    assert limit > 1800.0  # the time limit alone would refuse this file
    with pytest.raises(InputError) as info:
        load_current_for_mission(path, WAYPOINTS, 2.0, limit, origin=ORIGIN)
    assert info.value.field == "time"
    field = load_current_for_mission(
        path, WAYPOINTS, 2.0, limit, origin=ORIGIN,
        expected_s=lambda f: expected_mission_time(v, WAYPOINTS, f))
    assert expected_mission_time(v, WAYPOINTS, field) < 1800.0
    assert field.arrays.t_s[-1] == 1800.0  # what the file has of the time limit


def test_a_file_shorter_than_the_mission_is_refused_naming_the_expected_length(
        tmp_path, capsys):
    mission = tmp_path / "m.yaml"
    mission.write_text("origin: [43.2, 7.3]\nwaypoints: [[0, 0, 0], [40, 0, 2], [40, 30, 2]]\n")
    path = sample(tmp_path / "short.nc", 5)
    out = tmp_path / "out"
    rc = cli.main(["run", "--mission", str(mission), "--method", "proposed", "--current-field",
                   str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert err.count("\n") == 1 and err.startswith(f"error: {path}: time: the mission spans")
    assert "the mission is expected to take" in err and "eq. 9" in err


def test_the_planner_samples_and_shifts_a_file_like_its_velocity(tmp_path):
    from auvpf.currents import open_netcdf_current
    from auvpf.planning import TimeShiftedCurrent, sample_forecast, shift_time

    field = open_netcdf_current(sample(tmp_path / "p.nc", 30, current=(0.05, -0.02)), ORIGIN)
    rng = np.random.default_rng(1)
    points = rng.uniform([-10.0, -10.0, 0.0], [50.0, 50.0, 15.0], size=(7, 3))
    times = np.array([0.0, 100.0, 1500.0])
    got = sample_forecast(field, points, times)
    want = np.array([[field.velocity(p, t)[0:2] for t in times] for p in points])
    np.testing.assert_array_equal(got, want)
    shifted = shift_time(field, 600.0)
    assert not isinstance(shifted, TimeShiftedCurrent)  # the file's own clock moved
    for p in points:
        np.testing.assert_allclose(shifted.velocity(p, 100.0), field.velocity(p, 700.0),
                                   rtol=0, atol=1e-15)
