"""Missions: the paper's two built-in missions (Sec. IV-B, eq. 14) and mission files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf.inputs import InputError
from auvpf.missions import (
    Mission,
    dump_mission_yaml,
    get_mission,
    inspection,
    lawnmower,
    load_mission,
    make_mission,
    mission_from_mapping,
)


def test_inspection_mission_eq14():
    m = inspection()
    wp = m.waypoints
    assert wp.shape == (13, 3)
    # i = 0: angle pi * 9 / 6 = 270 deg -> (7 cos 270 + 7, 7 sin 270 + 7, 0) = (7, 0, 0)
    np.testing.assert_allclose(wp[0], [7.0, 0.0, 0.0], atol=1e-12)
    # i = 1: angle 330 deg -> (7 + 7 sqrt(3) / 2, 7 - 3.5, 2) = (13.0621778, 3.5, 2)
    np.testing.assert_allclose(wp[1], [7.0 + 3.5 * math.sqrt(3.0), 3.5, 2.0], atol=1e-12)
    # i = 3: angle 450 = 90 deg -> (7, 14, 6)
    np.testing.assert_allclose(wp[3], [7.0, 14.0, 6.0], atol=1e-12)
    # all on the circle of radius 7 about (7, 7), z = 2 i; i = 12 is back at (7, 0), 24 m deep
    np.testing.assert_allclose(np.hypot(wp[:, 0] - 7.0, wp[:, 1] - 7.0), 7.0, atol=1e-12)
    np.testing.assert_allclose(wp[:, 2], 2.0 * np.arange(13), atol=0)
    np.testing.assert_allclose(wp[12], [7.0, 0.0, 24.0], atol=1e-12)
    # the angle steps by 2 pi / 6 = 60 deg per waypoint (two turns): 12 segments, each a
    # 60 deg chord 2 * 7 sin 30 deg = 7 m going 2 m deeper: 12 sqrt(49 + 4) = 87.3613187 m
    assert m.n_segments == 12
    assert m.path_length == pytest.approx(12.0 * math.sqrt(53.0), abs=1e-9)
    assert 12.0 * math.sqrt(53.0) == pytest.approx(87.3613187, abs=1e-7)
    # the first chord heads (270 + 330) / 2 + 90 = 390 = 30 deg
    assert m.initial_heading() == pytest.approx(math.pi / 6)


def test_lawnmower_mission():
    m = lawnmower()
    assert m.waypoints.shape == (8, 3)
    assert m.n_segments == 7
    np.testing.assert_allclose(m.waypoints[0], [0, 0, 0])
    np.testing.assert_allclose(m.waypoints[1], [30, 0, 10])
    np.testing.assert_allclose(m.waypoints[-1], [0, 30, 3])
    assert m.initial_heading() == pytest.approx(0.0)
    # sqrt(900 + 100) + sqrt(100 + 9) + sqrt(900 + 36) + sqrt(100 + 1) + sqrt(900 + 16)
    # + sqrt(100 + 1) + sqrt(900 + 4)
    expected = (math.sqrt(1000) + math.sqrt(109) + math.sqrt(936) + math.sqrt(101)
                + math.sqrt(916) + math.sqrt(101) + math.sqrt(904))
    assert m.path_length == pytest.approx(expected)


def test_paper_settings_are_the_defaults():
    m = lawnmower()
    assert m.acceptance_radius_m == 2.0 and m.lookahead_m == 2.0


def test_mission_waypoints_are_read_only():
    m = lawnmower()
    with pytest.raises(ValueError):
        m.waypoints[0, 0] = 1.0


def test_get_mission_by_name_and_path(tmp_path):
    assert get_mission("inspection").n_segments == 12
    path = tmp_path / "m.yaml"
    path.write_text(dump_mission_yaml(lawnmower()))
    m = get_mission(str(path))
    np.testing.assert_allclose(m.waypoints, lawnmower().waypoints)


def test_load_yaml_mission(tmp_path):
    path = tmp_path / "dive.yaml"
    path.write_text("name: dive\nwaypoints:\n  - [0, 0, 0]\n  - [10, 0, 5]\n  - [10, 10, 5.5]\n"
                    "acceptance_radius_m: 1.5\nlookahead_m: 3\n")
    m = load_mission(path)
    assert m.name == "dive"
    np.testing.assert_allclose(m.waypoints, [[0, 0, 0], [10, 0, 5], [10, 10, 5.5]])
    assert m.acceptance_radius_m == 1.5 and m.lookahead_m == 3.0
    # default name: the file stem
    path2 = tmp_path / "other.yaml"
    path2.write_text("waypoints: [[0, 0, 0], [1, 2, 3]]\n")
    assert load_mission(path2).name == "other"


def test_yaml_round_trip(tmp_path):
    path = tmp_path / "insp.yaml"
    path.write_text(dump_mission_yaml(inspection()))
    m = load_mission(path)
    np.testing.assert_allclose(m.waypoints, inspection().waypoints, atol=1e-12)
    assert m.name == "inspection"


def test_load_csv_mission(tmp_path):
    path = tmp_path / "route.csv"
    path.write_text("x,y,z\n0,0,0\n5,0,1\n\n5,5,2.5\n")
    m = load_mission(path)
    np.testing.assert_allclose(m.waypoints, [[0, 0, 0], [5, 0, 1], [5, 5, 2.5]])
    assert m.name == "route"
    assert m.initial_heading() == pytest.approx(0.0)


@pytest.mark.parametrize("text, field", [
    ("name: a\n", "waypoints"),
    ("waypoints: 3\n", "waypoints"),
    ("waypoints: [[0, 0, 0], [1, 2]]\n", "waypoints[1]"),
    ("waypoints: [[0, 0, zero], [1, 2, 3]]\n", "waypoints[0][2]"),
    ("waypoints: [[0, 0, .inf], [1, 2, 3]]\n", "waypoints[0][2]"),
    ("waypoints: [[0, 0, 0]]\n", "waypoints"),
    ("waypoints: [[0, 0, 0], [1, 2, 3]]\nspeed: 3\n", "speed"),
    ("waypoints: [[0, 0, 0], [1, 2, 3]]\nacceptance_radius_m: -1\n", "acceptance_radius_m"),
    ("waypoints: [[0, 0, 0], [1, 2, 3]]\nlookahead_m: 0\n", "lookahead_m"),
    ("waypoints: [[0, 0, 0], [1, 2, 3]]\nname: 5\n", "name"),
    ("- [0, 0, 0]\n", ""),
])
def test_bad_yaml_mission_names_the_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_mission(path)
    assert info.value.field == field
    assert field in str(info.value) and str(path) in str(info.value)


@pytest.mark.parametrize("text, field", [
    ("a,b,c\n0,0,0\n1,1,1\n", "header"),
    ("x,y,z\n0,0,0\n1,one,1\n", "line 3: y"),
    ("x,y,z\n0,0,0\n1,1\n", "line 3"),
    ("x,y,z\n0,0,0\n1,1,nan\n", "line 3: z"),
    ("x,y,z\n0,0,0\n", "waypoints"),
    ("", ""),
])
def test_bad_csv_mission_names_the_field(tmp_path, text, field):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_mission(path)
    assert info.value.field == field
    assert field in str(info.value)


def test_unreadable_mission_files(tmp_path):
    with pytest.raises(InputError):
        load_mission(tmp_path / "missing.yaml")
    with pytest.raises(InputError):
        load_mission(tmp_path)  # a directory
    bad = tmp_path / "broken.yaml"
    bad.write_text("waypoints: [[0, 0, 0]\n")
    with pytest.raises(InputError):
        load_mission(bad)


def test_make_mission_validates():
    with pytest.raises(InputError):
        make_mission([[0, 0, 0], [1, 1]])
    with pytest.raises(InputError):
        make_mission([[0, 0, 0], [1, 1, math.nan]])
    with pytest.raises(InputError):
        mission_from_mapping({"waypoints": [[0, 0, 0], [1, 1, 1]], "lookahead_m": True})
    m = make_mission([[0, 0, 0], [0, 0, 5], [3, 4, 5]])
    assert isinstance(m, Mission)
    # WP_1 is straight below WP_0: the heading is taken from the next waypoint with a
    # horizontal offset, atan2(4, 3)
    assert m.initial_heading() == pytest.approx(math.atan2(4.0, 3.0))
