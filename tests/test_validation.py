"""Input validation where inputs enter: mission, vehicle and current, files and Python API.

Every rejected input raises :class:`auvpf.inputs.InputError` naming the source (file or
argument), the field, the offending value and what was expected. The CLI side (one ``error:``
line, exit code 2, nothing written) is in ``tests/test_cli.py`` and ``tests/test_fuzz_cli.py``.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest

from auvpf import cli
from auvpf.currents import ConstantCurrent, parse_current
from auvpf.inputs import (
    MAX_MISSION_FILE_BYTES,
    MAX_VEHICLE_FILE_BYTES,
    InputError,
    as_finite_float,
    describe,
    load_yaml_text,
)
from auvpf.missions import (
    MAX_COORDINATE_M,
    MAX_WAYPOINTS,
    Mission,
    load_mission,
    make_mission,
    mission_from_mapping,
)
from auvpf.vehicle import (
    ADDED_MASS_PARAMETERS,
    BODY_POSITION_PARAMETERS,
    POSITIVE_PARAMETERS,
    default_vehicle,
    load_vehicle,
    vehicle_from_mapping,
)

V = default_vehicle()


def _error(func, *args, **kwargs) -> InputError:
    with pytest.raises(InputError) as info:
        func(*args, **kwargs)
    return info.value


def _write(tmp_path, name, content):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


# ---------------------------------------------------------------------- numbers
@pytest.mark.parametrize("value, shown", [
    (True, "True (a boolean)"), (np.bool_(False), "False"), ("5", "the string '5'"),
    (None, "None"), ([1.0], "[1.0]"), (math.nan, "nan"), (-math.inf, "-inf"),
    (complex(1, 0), "(1+0j)")])
def test_as_finite_float_rejects_non_numbers_and_non_finite(value, shown):
    err = _error(as_finite_float, value, "src", "fld")
    assert (err.source, err.field) == ("src", "fld")
    assert shown in err.message and "expected" in err.message


@pytest.mark.parametrize("value", [3, 2.5, np.float64(1.5), np.int64(7), np.float32(0.25)])
def test_as_finite_float_accepts_python_and_numpy_numbers(value):
    out = as_finite_float(value, "src", "fld")
    assert type(out) is float and out == float(value)


def test_describe_is_bounded_for_alias_bombs():
    # nine levels of nine aliases: 9^9 leaves if expanded; the repr must stay short
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    lines.append("name: *a8")
    data = load_yaml_text("\n".join(lines) + "\n", "bomb.yaml")
    start = time.perf_counter()
    text = describe(data["name"])
    assert len(text) < 200 and time.perf_counter() - start < 1.0


# ---------------------------------------------------------------------- YAML reader
def test_yaml_duplicate_keys_are_an_error():
    err = _error(load_yaml_text, "waypoints: []\nname: a\nname: b\n", "m.yaml")
    assert err.source == "m.yaml" and "duplicate key 'name'" in err.message
    assert "line 3" in err.message


def test_yaml_exponent_floats_are_numbers_and_overflow_is_inf():
    data = load_yaml_text("a: 1e3\nb: -2.5E-1\nc: 1e400\nd: '1e3'\ne: 7\n", "x.yaml")
    assert data == {"a": 1000.0, "b": -0.25, "c": math.inf, "d": "1e3", "e": 7}


def test_yaml_errors_give_line_and_reason():
    err = _error(load_yaml_text, "a: [1, 2\n", "x.yaml")
    assert err.message.startswith("not valid YAML at line") and ":" in err.message


# ---------------------------------------------------------------------- missions: API
def test_make_mission_accepts_1000_waypoints_list_and_array():
    rng = np.random.default_rng(0)
    wp = np.cumsum(rng.uniform(-5.0, 5.0, size=(1000, 3)), axis=0)
    wp[:, 2] = np.abs(wp[:, 2])  # depths: z >= 0
    m_list = make_mission(wp.tolist())
    m_array = make_mission(wp)
    assert m_list.waypoints.shape == (1000, 3)
    np.testing.assert_array_equal(m_list.waypoints, m_array.waypoints)
    assert m_list.n_segments == 999


def test_make_mission_waypoint_limit():
    wp = np.zeros((MAX_WAYPOINTS, 3))
    wp[:, 0] = np.arange(MAX_WAYPOINTS) * 0.5
    assert make_mission(wp).waypoints.shape == (MAX_WAYPOINTS, 3)
    too_many = np.zeros((MAX_WAYPOINTS + 1, 3))
    for given in (too_many, too_many.tolist()):
        err = _error(make_mission, given, source="api")
        assert err.field == "waypoints"
        assert str(MAX_WAYPOINTS + 1) in err.message and str(MAX_WAYPOINTS) in err.message


@pytest.mark.parametrize("waypoints, field, needle", [
    ([[0, 0, 0], [1, True, 0]], "waypoints[1][1]", "boolean"),
    ([[0, 0, 0], [1, "2", 0]], "waypoints[1][1]", "the string '2'"),
    ([[0, 0, 0], [1, None, 0]], "waypoints[1][1]", "None"),
    ([[0, 0, 0], [1, math.nan, 0]], "waypoints[1][1]", "finite"),
    ([[0, 0, 0], [1, 0, 2 * MAX_COORDINATE_M]], "waypoints[1][2]", "within"),
    ([[0, 0, 0], [1, 2]], "waypoints[1]", "[1, 2]"),
    ([[0, 0, 0], "abc"], "waypoints[1]", "'abc'"),
    ([[0, 0, 0], {"x": 1, "y": 2, "z": 3}], "waypoints[1]", "expected [x, y, z]"),
    ([[0, 0, 0]], "waypoints", "at least 2"),
    ([], "waypoints", "at least 2"),
    ("0,0,0;1,1,1", "waypoints", "expected a list"),
    (5, "waypoints", "expected a list"),
    (np.array([[0, 0, 0], [1, 1, 1]], dtype=bool), "waypoints[0][0]", "expected a number"),
    (np.array([["0", "0", "0"], ["1", "1", "1"]]), "waypoints[0][0]", "the string '0'"),
    (np.zeros((3, 2)), "waypoints", "shape (3, 2)"),
    (np.array([[0.0, 0, 0], [1, np.inf, 0]]), "waypoints[1][1]", "finite"),
])
def test_make_mission_rejects_bad_waypoints(waypoints, field, needle):
    err = _error(make_mission, waypoints, source="api")
    assert (err.source, err.field) == ("api", field)
    assert needle in err.message, err.message


@pytest.mark.parametrize("kwargs, field, needle", [
    ({"acceptance_radius_m": 0.0}, "acceptance_radius_m", "> 0"),
    ({"acceptance_radius_m": -2}, "acceptance_radius_m", "-2"),
    ({"lookahead_m": math.inf}, "lookahead_m", "finite"),
    ({"lookahead_m": True}, "lookahead_m", "boolean"),
    ({"lookahead_m": "2"}, "lookahead_m", "string"),
    ({"speed": 1.0}, "speed", "unknown key"),
    ({"name": 3}, "name", "expected a string"),
    ({"name": ""}, "name", "characters"),
    ({"name": "x" * 300}, "name", "characters"),
])
def test_make_mission_rejects_bad_settings(kwargs, field, needle):
    err = _error(make_mission, [[0, 0, 0], [1, 1, 1]], source="api", **kwargs)
    assert err.field == field and needle in err.message, err


def test_make_mission_accepts_numpy_and_generators():
    m = make_mission(iter([(0, 0, 0), (1.0, 2.0, 3.0)]), acceptance_radius_m=np.float64(1.5))
    assert isinstance(m, Mission) and m.acceptance_radius_m == 1.5
    assert type(m.acceptance_radius_m) is float


@pytest.mark.parametrize("data, needle", [
    (None, "empty document"), ([[0, 0, 0], [1, 1, 1]], "got a list"),
    ("waypoints", "got a str"), (3, "got a int")])
def test_mission_from_mapping_needs_a_mapping(data, needle):
    err = _error(mission_from_mapping, data, source="m.yaml")
    assert err.field == "" and needle in err.message and "'waypoints'" in err.message


# ---------------------------------------------------------------------- missions: files
@pytest.mark.parametrize("name, content, field, needle", [
    ("e.yaml", "", "", "empty file"),
    ("e.csv", " \n\n", "", "empty file"),
    ("c.yaml", "# only a comment\n", "", "empty document"),
    ("b.yaml", b"\x89PNG\r\n\x1a\n\x00\x01\x02", "", "not a UTF-8 text file"),
    ("n.csv", b"x,y,z\n0,0,0\n\x00\x00\x00\n", "", "NUL byte"),
    ("d.yaml", "waypoints: [[0, 0, 0], [1, 1, 1]]\nwaypoints: [[0, 0, 0], [2, 2, 2]]\n", "",
     "duplicate key 'waypoints'"),
    ("i.yaml", "waypoints: [[0, 0, 0], [1e400, 1, 1]]\n", "waypoints[1][0]", "finite"),
    ("y.yaml", "waypoints: [[0, 0, 0], [1, yes, 1]]\n", "waypoints[1][1]", "boolean"),
    ("s.yaml", "waypoints: [[0, 0, 0], [1, nan, 1]]\n", "waypoints[1][1]", "string 'nan'"),
    ("r.yaml", "waypoints: [[0, 0, 0], [1, 1, 1]]\nacceptance_radius_m: .nan\n",
     "acceptance_radius_m", "finite"),
    ("t.yaml", "waypoints: [[0, 0, 0], [1, 1, 1]]\nlookahead_m: '2'\n", "lookahead_m",
     "string '2'"),
    ("l.yaml", "- [0, 0, 0]\n- [1, 1, 1]\n", "", "got a list"),
    ("q.yaml", "waypoints: [[0, 0, 0], [1, 1, 1]\n", "", "not valid YAML at line"),
    ("deep.yaml", "waypoints: " + "[" * 5000 + "]" * 5000 + "\n", "", "YAML"),
    ("i.csv", "x,y,z\n0,0,0\n1e400,0,0\n", "line 3: x", "'1e400'"),
    ("t.csv", "x,y,z\n0,0,0\n\n\n1,true,0\n", "line 5: y", "'true'"),
    ("f.csv", "x,y,z\n0,0,0\n1,1,1\n5,5,1e7\n", "line 4: z", "within"),
    ("w.csv", "x,y,z\n0,0,0\n1,1,1,1\n", "line 3", "expected 3 values"),
    ("big.csv", "x,y,z\n0,0,0\n" + "1" * 200_000 + ",0,0\n", "line 3", "not valid CSV"),
    ("h.csv", "x;y;z\n0;0;0\n", "header", "'x;y;z'"),
])
def test_bad_mission_files(tmp_path, name, content, field, needle):
    path = _write(tmp_path, name, content)
    err = _error(load_mission, path)
    assert err.source == str(path) and err.field == field
    assert needle in err.message, err.message
    assert str(path) in str(err) and "\n" not in str(err)


def test_mission_file_limits(tmp_path):
    huge = tmp_path / "huge.yaml"
    with open(huge, "wb") as fh:  # sparse: the size is checked before anything is read
        fh.truncate(MAX_MISSION_FILE_BYTES + 1)
    err = _error(load_mission, huge)
    assert "larger than the limit" in err.message and str(MAX_MISSION_FILE_BYTES) in err.message
    rows = "".join(f"{0.5 * i:g},0,0\n" for i in range(MAX_WAYPOINTS + 1))
    err = _error(load_mission, _write(tmp_path, "many.csv", "x,y,z\n" + rows))
    assert err.field == "waypoints" and f"more than {MAX_WAYPOINTS}" in err.message
    err = _error(load_mission, _write(tmp_path, "many.yaml", "waypoints:\n" + "".join(
        f"  - [{0.5 * i:g}, 0, 0]\n" for i in range(MAX_WAYPOINTS + 1))))
    assert err.field == "waypoints" and str(MAX_WAYPOINTS + 1) in err.message


def test_mission_files_with_1000_waypoints_are_accepted(tmp_path):
    rows = [(0.5 * i, 3.0 * (i % 2), 0.01 * i) for i in range(1000)]
    csv_path = _write(tmp_path, "k.csv", "x,y,z\n" + "".join(f"{x!r},{y!r},{z!r}\n"
                                                          for x, y, z in rows))
    yaml_path = _write(tmp_path, "k.yaml", "waypoints:\n" + "".join(
        f"  - [{x!r}, {y!r}, {z!r}]\n" for x, y, z in rows))
    a, b = load_mission(csv_path), load_mission(yaml_path)
    assert a.waypoints.shape == (1000, 3)
    np.testing.assert_array_equal(a.waypoints, np.array(rows))
    np.testing.assert_array_equal(a.waypoints, b.waypoints)


def test_mission_file_conveniences(tmp_path):
    # a UTF-8 byte-order mark, spaces around cells and YAML 1.2 exponents are fine
    m = load_mission(_write(tmp_path, "bom.csv", "\ufeffx, y, z\n0, 0, 0\n 1e1 ,0,0\n"))
    np.testing.assert_array_equal(m.waypoints, [[0, 0, 0], [10, 0, 0]])
    m = load_mission(_write(tmp_path, "e.yaml", "waypoints: [[0, 0, 0], [1e1, 0, 2.5e-1]]\n"))
    np.testing.assert_array_equal(m.waypoints, [[0, 0, 0], [10, 0, 0.25]])


def test_mission_files_that_are_not_regular_files(tmp_path):
    assert "is a directory" in _error(load_mission, tmp_path).message
    assert _error(load_mission, tmp_path / "no.yaml").message == "file not found"
    assert "NUL" in _error(load_mission, "a\x00b.yaml").message
    if hasattr(os, "mkfifo"):
        fifo = tmp_path / "pipe.yaml"
        os.mkfifo(fifo)
        assert "not a regular file" in _error(load_mission, fifo).message  # and no hang


# ---------------------------------------------------------------------- vehicles
@pytest.mark.parametrize("key", sorted(POSITIVE_PARAMETERS))
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_vehicle_positive_parameters(key, value):
    err = _error(vehicle_from_mapping, {key: value}, source="v.yaml", defaults=V)
    assert err.field == key and "> 0" in err.message and repr(value) in err.message


@pytest.mark.parametrize("key", sorted(ADDED_MASS_PARAMETERS))
def test_vehicle_added_mass_must_not_be_positive(key):
    err = _error(vehicle_from_mapping, {key: 0.5}, source="v.yaml", defaults=V)
    assert err.field == key and "<= 0" in err.message and "0.5" in err.message


@pytest.mark.parametrize("key", sorted(BODY_POSITION_PARAMETERS))
def test_vehicle_positions_within_10_m(key):
    err = _error(vehicle_from_mapping, {key: 10.5}, source="v.yaml", defaults=V)
    assert err.field == key and "10 m" in err.message and "10.5" in err.message


def test_vehicle_mass_matrix_must_be_positive_definite():
    # 20 kg 5 m below the origin with inertias of 0.1 kg m^2 about it: impossible
    err = _error(vehicle_from_mapping, {"z_g": 5.0, "I_x": 0.1, "I_y": 0.1}, source="v",
                 defaults=V)
    assert "positive definite" in err.message and err.field == "I_x, I_y, I_z"


@pytest.mark.parametrize("mapping, field, needle", [
    ({"m": True}, "m", "boolean"),
    ({"m": "20"}, "m", "the string '20'"),
    ({"m": None}, "m", "None"),
    ({"m": [20]}, "m", "[20]"),
    ({"m": math.inf}, "m", "finite"),
    ({"m": np.bool_(True)}, "m", "expected a number"),
    ({"mass": 20}, "mass", "unknown key"),
    ({1: 20}, "1", "unknown key"),
    ({"m": {"value": 20, "unit": 5}}, "m.unit", "expected a string"),
    ({"m": {"value": 20, "note": "x"}}, "m.note", "unknown key"),
    ({"m": {"unit": "kg"}}, "m.value", "missing"),
    ({"name": ["a"]}, "name", "expected a string"),
    ({"name": ""}, "name", "characters"),
])
def test_vehicle_bad_values(mapping, field, needle):
    err = _error(vehicle_from_mapping, mapping, source="v.yaml", defaults=V)
    assert err.field == field and needle in err.message, err


def test_vehicle_api_types():
    assert "got a list" in _error(vehicle_from_mapping, [1, 2], source="v").message
    assert "defaults" in _error(vehicle_from_mapping, {}, source="v", defaults={}).message
    v = vehicle_from_mapping({"m": np.float64(21.0), "T_max": 5}, source="v", defaults=V)
    assert v.m == 21.0 and type(v.m) is float and type(v.T_max) is float


@pytest.mark.parametrize("content, field, needle", [
    ("m: 20\nm: 21\n", "", "duplicate key 'm'"),
    (b"\xff\xfe\x00m\x00:\x00", "", "not a UTF-8 text file"),
    ("parameters: 3\n", "parameters", "expected a mapping"),
    ("parameters: {m: 20}\nextra: 1\n", "extra", "unknown key"),
    ("42\n", "", "got a int"),
    ("m: 1e400\n", "m", "finite"),
    ("m: 2e1\nX_u: 1.5e1\n", None, None),  # YAML 1.2 exponents are numbers
])
def test_vehicle_files(tmp_path, content, field, needle):
    path = _write(tmp_path, "v.yaml", content)
    if field is None:
        v = load_vehicle(path)
        assert (v.m, v.X_u) == (20.0, 15.0)
        return
    err = _error(load_vehicle, path)
    assert err.source == str(path) and err.field == field and needle in err.message, err


def test_vehicle_file_limits(tmp_path):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as fh:
        fh.truncate(MAX_VEHICLE_FILE_BYTES + 1)
    assert "larger than the limit" in _error(load_vehicle, big).message
    # documented: an empty file or one with only comments is the default vehicle
    assert load_vehicle(_write(tmp_path, "c.yaml", "# defaults\n")) == V


# ---------------------------------------------------------------------- currents
@pytest.mark.parametrize("vx, needle", [
    (True, "boolean"), ("0.1", "string"), (None, "None"), (math.nan, "finite"),
    (np.bool_(True), "expected a number")])
def test_constant_current_rejects_non_numbers(vx, needle):
    err = _error(ConstantCurrent, vx, 0.0)
    assert err.source == "ConstantCurrent" and err.field == "vx" and needle in err.message


def test_constant_current_stores_floats():
    c = ConstantCurrent(np.float64(0.1), 0)
    assert type(c.vx) is float and type(c.vy) is float
    assert c == ConstantCurrent(0.1, 0.0)


@pytest.mark.parametrize("text, field, needle", [
    ("1e400,0", "VX", "'1e400'"), ("0,-inf", "VY", "'-inf'"), ("0,nan", "VY", "'nan'"),
    ("true,0", "VX", "'true'"), ("", "", "VX,VY"), ("1;2", "", "'1;2'"),
    ("0,0,0", "", "two numbers")])
def test_parse_current_quotes_the_text(text, field, needle):
    err = _error(parse_current, text)
    assert err.source == "--current" and err.field == field and needle in err.message, err


def test_parse_current_rejects_non_strings():
    assert "expected VX,VY" in _error(parse_current, 0.1).message


# ---------------------------------------------------------------------- CLI helpers
@pytest.mark.parametrize("text", ["0", "-1", "nan", "inf", "1e400", "1e9", "soon", ""])
def test_max_time_bounds(text):
    err = _error(cli.parse_max_time, text)
    assert err.source == "--max-time" and repr(text) in err.message


def test_max_time_accepts_up_to_the_limit():
    assert cli.parse_max_time(f"{cli.MAX_SIMULATED_TIME_S:g}") == cli.MAX_SIMULATED_TIME_S
    assert cli.parse_max_time(" 0.5 ") == 0.5


def test_default_time_limit_must_fit():
    long = make_mission([[0, 0, 0], [10_000.0, 0, 0]], name="long")
    err = _error(cli.check_time_limit, long, None)
    assert err.source == "--mission" and "--max-time" in err.message
    cli.check_time_limit(long, 600.0)  # an explicit limit is fine
    cli.check_time_limit(make_mission([[0, 0, 0], [100.0, 0, 0]]), None)


@pytest.mark.parametrize("path, needle", [
    ("", "empty"), ("   ", "empty"), ("a\x00b", "NUL"), ("x" * 300, "cannot use"),
    ("ok/" + "y" * 300 + "/z", "longer than 255 bytes")])
def test_output_dir_names(tmp_path, monkeypatch, path, needle):
    monkeypatch.chdir(tmp_path)
    err = _error(cli.check_output_dir, path)
    assert err.source == "--out" and needle in err.message, err
    assert os.listdir(tmp_path) == []
