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
from auvpf.controllers import Segment, make_controller
from auvpf.currents import ConstantCurrent, parse_current
from auvpf.inputs import (
    MAX_MISSION_FILE_BYTES,
    MAX_VEHICLE_FILE_BYTES,
    InputError,
    as_finite_float,
    describe,
    load_yaml_text,
    parse_finite_float,
    printable,
)
from auvpf.io import check_output_dir
from auvpf.missions import (
    MAX_COORDINATE_M,
    MAX_WAYPOINTS,
    Mission,
    lawnmower,
    load_mission,
    make_mission,
    mission_from_mapping,
    resolve_mission,
)
from auvpf.vehicle import (
    ADDED_MASS_PARAMETERS,
    BODY_POSITION_PARAMETERS,
    POSITIVE_PARAMETERS,
    TIME_CONSTANT_RANGE_S,
    TOP_SPEED_RANGE_MPS,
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
    err = _error(check_output_dir, path)
    assert err.source == "--out" and needle in err.message, err
    assert os.listdir(tmp_path) == []


# ---------------------------------------------------------------------- strict numbers
#: Number forms that Python's float() or PyYAML's YAML 1.1 resolvers accept, and we do not.
NOT_DECIMAL = ["１０", "1_000", "0x10", "0o17", "0b11", "1:30", "٣", "½", "inf", "nan",
               "-Infinity", "+inf", "1e", "e3", "1.2.3", "--1", "1e+", "0x1p3"]


@pytest.mark.parametrize("text", NOT_DECIMAL)
def test_yaml_reads_only_decimal_numbers(text):
    # PyYAML (YAML 1.1) read 0x10 as 16, 0b11 as 3, 1_000 as 1000 and 1:30 as 90
    assert load_yaml_text(f"a: {text}\n", "x.yaml") == {"a": text}


def test_yaml_decimal_forms_are_numbers():
    data = load_yaml_text("a: 7\nb: -0.25\nc: .5\nd: 5.\ne: +3\nf: 1E3\ng: 2.5e-1\nh: 017\n"
                          "i: 09\nj: .inf\nk: 0\n", "x.yaml")
    # YAML 1.2 core schema: 017 is seventeen (YAML 1.1 made it octal 15), 09 is nine
    assert data == {"a": 7, "b": -0.25, "c": 0.5, "d": 5.0, "e": 3, "f": 1000.0, "g": 0.25,
                    "h": 17, "i": 9, "j": math.inf, "k": 0}
    assert type(data["a"]) is int and type(data["f"]) is float


@pytest.mark.parametrize("text, needle", [
    ("a: !!int 0x10\n", "'0x10'"), ("a: !!float 1_0\n", "'1_0'"), ("a: !!int 1.5\n", "'1.5'")])
def test_yaml_explicit_number_tags_follow_the_same_grammar(text, needle):
    err = _error(load_yaml_text, text, "x.yaml")
    assert err.message.startswith("not valid YAML at line 1") and needle in err.message


def test_yaml_huge_integers_do_not_crash():
    assert load_yaml_text("a: " + "9" * 5000 + "\n", "x.yaml") == {"a": math.inf}


@pytest.mark.parametrize("text", ["0x10", "1_000", "0o17", "0b11", "1:30", "１０"])
def test_vehicle_file_refuses_non_decimal_numbers(tmp_path, text):
    err = _error(load_vehicle, _write(tmp_path, "v.yaml", f"X_u: {text}\n"))
    assert err.field == "X_u" and f"the string '{text}'" in err.message, err
    assert "plain decimal number" in err.message


@pytest.mark.parametrize("text", ["0x10", "1_000", "1:30", "１０"])
def test_mission_yaml_refuses_non_decimal_numbers(tmp_path, text):
    err = _error(load_mission, _write(tmp_path, "m.yaml",
                                      f"waypoints: [[0, 0, 0], [1, {text}, 1]]\n"))
    assert err.field == "waypoints[1][1]" and repr(text) in err.message, err


@pytest.mark.parametrize("cell", ["１", "1_0", "0x10", "inf", "nan", "Infinity", "٣", "1:30"])
def test_mission_csv_refuses_non_decimal_numbers(tmp_path, cell):
    err = _error(load_mission, _write(tmp_path, "m.csv", f"x,y,z\n0,0,0\n{cell},0,0\n"))
    assert err.field == "line 3: x" and repr(cell) in err.message, err


@pytest.mark.parametrize("text, field", [
    ("１,0", "VX"), ("1_0,0", "VX"), ("0,0x1", "VY"), ("inf,0", "VX"), ("0,Infinity", "VY"),
    ("٣,0", "VX"), ("0,1:30", "VY")])
def test_parse_current_refuses_non_decimal_numbers(text, field):
    err = _error(parse_current, text)
    assert err.field == field and "finite number" in err.message, err


@pytest.mark.parametrize("text, value", [
    ("2", 2.0), ("-0.5", -0.5), (" 1e3 ", 1000.0), (".5", 0.5), ("5.", 5.0), ("+2.5E-1", 0.25)])
def test_parse_finite_float_accepts_the_decimal_grammar(text, value):
    assert parse_finite_float(text, "s", "f") == value


def test_parse_finite_float_refuses_non_strings():
    assert "expected a number" in _error(parse_finite_float, 3.0, "s", "f").message


# ---------------------------------------------------------------------- printable names
def test_printable_escapes_control_characters():
    assert printable("DROP-Sphere é ö 日本") == "DROP-Sphere é ö 日本"  # unchanged
    assert printable("a\x1b[2Jb") == "a\\x1b[2Jb"
    assert printable("\x00\t\n\x7f\x85\x9b") == "\\x00\\x09\\x0a\\x7f\\x85\\x9b"
    assert printable("x\u202eevil\u2028") == "x\\u202eevil\\u2028"  # bidi override, LS
    assert printable("bad\udcff") == "bad\\udcff"  # an undecodable byte of a file name
    assert printable(printable("a\x1bb")) == printable("a\x1bb")
    assert printable(12) == "12"


def test_describe_escapes_control_characters():
    for value in ("\x1b[2J", ["\x1b[2J"], {"k": "\x9b"}):
        text = describe(value)
        assert "\x1b" not in text and "\x9b" not in text and "\\x" in text


@pytest.mark.parametrize("name", ["a\x1b[2Jb", "line\nbreak", "tab\there", "\x7fdel",
                                  "c1\x9b31m", "rtl\u202eoverride"])
def test_names_with_control_characters_are_refused(tmp_path, name):
    # mission and vehicle names: refused where they enter (files, API), the error escaped
    for func, args, kwargs in [
            (make_mission, ([[0, 0, 0], [1, 1, 1]],), {"name": name, "source": "api"}),
            (Mission, (np.array([[0.0, 0, 0], [1, 1, 1]]),), {"name": name}),
            (vehicle_from_mapping, ({"name": name},), {"source": "v", "defaults": V})]:
        err = _error(func, *args, **kwargs)
        assert err.field == "name" and "control character" in err.message, err
        assert printable(str(err)) == str(err)
    path = _write(tmp_path, "m.yaml", "waypoints: [[0, 0, 0], [1, 1, 1]]\nname: "
                  + '"' + name.encode("unicode_escape").decode("ascii") + '"\n')
    err = _error(load_mission, path)
    assert err.field == "name" and printable(str(err)) == str(err)


def test_file_stem_names_are_escaped_not_refused(tmp_path):
    # the default name is the file's stem: its control characters are escaped, so the file
    # still loads (the user did not write that name)
    path = _write(tmp_path, "a\x1b[2Jb.csv", "x,y,z\n0,0,0\n1,1,1\n")
    assert load_mission(path).name == "a\\x1b[2Jb"


def test_error_text_escapes_file_names_and_keys(tmp_path):
    path = _write(tmp_path, "v\x1b[2J.yaml", "\"X_u\\e[2J\": 3\n")
    err = _error(load_vehicle, path)
    assert err.field == "X_u\x1b[2J" and err.source == str(path)  # the attributes as given
    assert "\x1b" not in str(err) and "X_u\\x1b[2J" in str(err)


def test_cli_error_line_has_no_control_characters(tmp_path, capsys):
    mission = _write(tmp_path, "m.yaml", 'waypoints: [[0, 0, 0], [1, 1, 1]]\nname: "\\e[2J"\n')
    rc = cli.main(["run", "--mission", str(mission), "--method", "los",
                   "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error: ") and "\x1b" not in err and "\\x1b" in err


# ---------------------------------------------------------------------- --mission resolution
def test_builtin_name_and_local_file_is_ambiguous(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    builtin = resolve_mission("lawnmower")  # no such file: the built-in
    assert builtin.source == "built-in"
    np.testing.assert_array_equal(builtin.waypoints, lawnmower().waypoints)
    _write(tmp_path, "lawnmower", "waypoints: [[0, 0, 0], [3, 4, 5]]\n")
    err = _error(resolve_mission, "lawnmower")
    assert err.source == "--mission" and "'./lawnmower'" in err.message
    assert "both a built-in mission and a file" in err.message and "rename" in err.message
    # the file, by a path with a folder part
    assert resolve_mission("./lawnmower").n_segments == 1
    assert resolve_mission(str(tmp_path / "lawnmower")).n_segments == 1
    (tmp_path / "inspection").mkdir()  # a folder of that name is ambiguous too
    assert "'./inspection'" in _error(resolve_mission, "inspection").message


def test_cli_mission_argument_uses_resolve_mission(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    _write(tmp_path, "inspection", "waypoints: [[0, 0, 0], [3, 4, 5]]\n")
    rc = cli.main(["run", "--mission", "inspection", "--method", "los", "--out", "out"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error: --mission: ") and "./inspection" in err
    assert sorted(os.listdir(tmp_path)) == ["inspection"]


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="needs symbolic links")
def test_mission_symlink_loop_and_broken_link(tmp_path):
    loop_a, loop_b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    os.symlink(loop_b, loop_a)
    os.symlink(loop_a, loop_b)
    for func in (resolve_mission, load_mission, load_vehicle):
        err = _error(func, str(loop_a))
        assert "loop of symbolic links" in err.message and "not an existing" not in err.message
    broken = tmp_path / "broken.yaml"
    os.symlink(tmp_path / "gone.yaml", broken)
    for func in (resolve_mission, load_mission):
        err = _error(func, str(broken))
        assert "broken symbolic link" in err.message and "gone.yaml" in err.message
    err = _error(resolve_mission, str(tmp_path / "nope.yaml"))
    assert "neither a built-in mission" in err.message


def test_resolve_mission_needs_a_file_name():
    assert "empty file name" in _error(resolve_mission, "").message
    assert "expected a file name" in _error(resolve_mission, 3).message


# ---------------------------------------------------------------------- vehicle plausibility
def test_huge_inertia_gets_a_true_reason():
    # was: "mass matrix ... not positive definite ... inertias ... too small"
    err = _error(vehicle_from_mapping, {"I_z": 1e30}, source="v.yaml", defaults=V)
    assert "too small" not in err.message and "yaw time constant" in err.message
    assert err.field == "I_z, N_rdot, N_r" and "1e+29 s" in err.message


@pytest.mark.parametrize("values, field", [
    ({"X_u": 1.0e-300}, "T_max, X_u"),  # passed, then ZeroDivisionError in speed_limit
    ({"Z_w": 1.0e-300}, "T_max, Z_w"),
    ({"T_max": 200.0}, "T_max, X_u"),  # 26.7 m/s
    ({"T_max": 0.05}, "T_max, X_u"),  # 6.7 mm/s ... and the thrusters cannot hold 1.47 N
    ({"X_u": 1e4, "Y_v": 1e4}, "T_max, X_u")])
def test_top_speeds_must_be_plausible(values, field):
    err = _error(vehicle_from_mapping, values, source="v.yaml", defaults=V)
    assert err.field == field and "top steady" in err.message and "m/s" in err.message, err


@pytest.mark.parametrize("dof, values, field", [
    ("surge", {"m": 1e6}, "m, X_udot, X_u"),
    ("sway", {"Y_v": 1e-3}, "m, Y_vdot, Y_v"),
    ("heave", {"Z_wdot": -1e6}, "m, Z_wdot, Z_w"),
    ("roll", {"I_x": 1e-4, "K_pdot": -1e-5}, "I_x, K_pdot, K_p"),  # 11 us
    ("pitch", {"M_q": 1e5}, "I_y, M_qdot, M_q"),
    ("yaw", {"I_z": 1e30}, "I_z, N_rdot, N_r")])
def test_time_constants_must_be_plausible(dof, values, field):
    err = _error(vehicle_from_mapping, values, source="v.yaml", defaults=V)
    assert err.field == field and f"the {dof} time constant" in err.message, err


def test_shipped_vehicle_is_well_inside_the_bounds():
    taus = [(V.m - V.X_udot) / V.X_u, (V.m - V.Y_vdot) / V.Y_v, (V.m - V.Z_wdot) / V.Z_w,
            (V.I_x - V.K_pdot) / V.K_p, (V.I_y - V.M_qdot) / V.M_q, (V.I_z - V.N_rdot) / V.N_r]
    assert 10 * TIME_CONSTANT_RANGE_S[0] < min(taus) and max(taus) < TIME_CONSTANT_RANGE_S[1] / 10
    for speed in (2 * V.T_max / V.X_u, 2 * V.T_max / V.Z_w):
        assert 10 * TOP_SPEED_RANGE_MPS[0] < speed < TOP_SPEED_RANGE_MPS[1] / 10
    assert abs(V.W - V.B) < 0.2 * 2 * V.T_max


@pytest.mark.parametrize("values, way", [
    ({"m": 22.45, "W": 220.0}, "sinks"),  # 18.4 N down; the vertical thrusters hold 15.72 N
    ({"m": 25.0, "B": 201.586}, "sinks"),  # W = m g = 245 N
    ({"m": 102.0, "W": 1000.0}, "sinks"), ({"B": 250.0}, "rises"), ({"T_max": 0.5}, "rises")])
def test_net_buoyancy_must_be_within_the_vertical_thrust(values, way):
    err = _error(vehicle_from_mapping, values, source="v.yaml", defaults=V)
    assert err.field == "W, B, T_max" and way in err.message and "cannot hold" in err.message


def test_roll_needs_a_restoring_moment():
    err = _error(vehicle_from_mapping, {"z_g": -0.01}, source="v.yaml", defaults=V)
    assert err.field == "z_g, z_b" and "capsize" in err.message
    _error(vehicle_from_mapping, {"z_g": 0.0, "z_b": 0.0}, source="v.yaml", defaults=V)


def test_ill_conditioned_mass_matrix_is_named_as_such():
    # every bound holds, but 1e12 kg against 1e-2 kg m^2: 14 orders of magnitude
    values = {"m": 1e12, "B": 9.8e12, "X_u": 1e12, "Y_v": 1e12, "Z_w": 1e12, "T_max": 1e12,
              "z_g": 0.0, "I_x": 1e-2, "K_pdot": 0.0, "K_p": 1.0}
    err = _error(vehicle_from_mapping, values, source="v.yaml", defaults=V)
    assert "ill-conditioned" in err.message and "too small" not in err.message


@pytest.mark.parametrize("values", [
    {}, {"Z_w": 10.0, "M_q": 10.0}, {"z_g": 0.0}, {"T_max": 5}, {"m": 21.0, "X_u": 12.0},
    {"T_max": 0.8}, {"I_x": 1.0e-2, "K_pdot": -1.0e-3}])
def test_vehicles_used_by_the_tests_stay_valid(values):
    vehicle_from_mapping(values, source="v.yaml", defaults=V)


# ---------------------------------------------------------------------- above the surface
@pytest.mark.parametrize("waypoints, field", [
    ([[0, 0, 0], [1, 1, -0.5]], "waypoints[1][2]"),
    (np.array([[0, 0, -1.0], [1, 1, 1]]), "waypoints[0][2]"),
    ([[0, 0, 0], [1, 1, 2], [2, 2, -1e-9]], "waypoints[2][2]")])
def test_waypoints_above_the_surface_are_refused(waypoints, field):
    for func, kwargs in [(make_mission, {"source": "api"}), (Mission, {})]:
        err = _error(func, waypoints, **kwargs)
        assert err.field == field and "above the surface" in err.message, err


def test_surface_waypoints_are_valid(tmp_path):
    assert make_mission([[0, 0, 0], [1, 1, -0.0]]).waypoints[1, 2] == 0.0
    err = _error(load_mission, _write(tmp_path, "m.csv", "x,y,z\n0,0,0\n1,1,-2\n"))
    assert err.field == "waypoints[1][2]" and "z = -2 m" in err.message
    err = _error(load_mission, _write(tmp_path, "m.yaml", "waypoints: [[0, 0, -3], [1, 1, 1]]\n"))
    assert err.field == "waypoints[0][2]"


# ---------------------------------------------------------------------- Python API boundary
def test_mission_built_directly_checks_like_make_mission():
    err = _error(Mission, [[0, 0, 0], [1, "2", 0]])
    assert (err.source, err.field) == ("Mission", "waypoints[1][1]") and "string" in err.message
    assert _error(Mission, [[0, 0, 0], [1, True, 0]]).field == "waypoints[1][1]"
    assert _error(Mission, np.zeros((2, 3)), name=3).field == "name"
    assert _error(Mission, np.zeros((2, 3)), acceptance_radius_m="2").field \
        == "acceptance_radius_m"
    m = Mission([[0, 0, 0], [1, 2, 3]], lookahead_m=np.float32(1.5))
    assert m.lookahead_m == 1.5 and type(m.lookahead_m) is float


@pytest.mark.parametrize("start, needle", [
    (np.zeros((1, 3)), "shape (1, 3)"), ([0, 0], "shape (2,)"), (["0", "0", "0"], "dtype"),
    ("abc", "shape ()"), ([True, False, True], "dtype bool"), ([0, 0, math.nan], "finite"),
    ([0, math.inf, 0], "finite"), ([[0, 0, 0], [1]], "expected a position"),
    (None, "expected a position"), ([1j, 0, 0], "dtype complex")])
def test_segment_points_are_checked(start, needle):
    err = _error(Segment, start, [1.0, 0.0, 0.0])
    assert (err.source, err.field) == ("Segment", "start") and needle in err.message, err
    assert _error(Segment, [0.0, 0.0, 0.0], start).field == "end"


def test_segment_stores_read_only_floats():
    seg = Segment([0, 0, 0], (1, 2, 3))
    assert seg.end.dtype == np.float64 and seg.end.tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(ValueError):
        seg.end[0] = 5.0


@pytest.fixture(scope="module")
def los_controller():
    return make_controller("los", V)


STATE = np.zeros(12)
CURRENT = np.zeros(3)
SEGMENT = Segment(np.zeros(3), np.array([10.0, 0.0, 2.0]))


@pytest.mark.parametrize("args, field, needle", [
    ((np.zeros(11), CURRENT, SEGMENT), "state", "shape (11,)"),
    ((np.zeros((12, 1)), CURRENT, SEGMENT), "state", "shape (12, 1)"),
    ((["0"] * 12, CURRENT, SEGMENT), "state", "dtype"),
    (([None] * 12, CURRENT, SEGMENT), "state", "dtype object"),
    ((np.zeros(12, dtype=bool), CURRENT, SEGMENT), "state", "dtype bool"),
    (("state", CURRENT, SEGMENT), "state", "shape ()"),
    ((STATE, np.zeros(2), SEGMENT), "current_ned", "shape (2,)"),
    ((STATE, [0.0, "0", 0.0], SEGMENT), "current_ned", "dtype"),
    ((STATE, CURRENT, (np.zeros(3), np.ones(3))), "segment", "expected a Segment"),
    ((STATE, CURRENT, None), "segment", "expected a Segment")])
def test_controller_step_checks_its_inputs(los_controller, args, field, needle):
    err = _error(los_controller.step, *args)
    assert (err.source, err.field) == ("step", field) and needle in err.message, err


def test_controller_step_still_takes_nan_measurements_and_lists(los_controller):
    los_controller.reset()
    state = STATE.copy()
    state[8] = math.nan  # a missing heave reading: the tested fallback handles it
    out = los_controller.step(state, [0.0, 0.0, 0.0], SEGMENT)
    assert np.all(np.isfinite(out.thrusts))
    out = los_controller.step(list(range(12)), np.array([0, 0, 0]), SEGMENT)  # ints are fine
    assert np.all(np.abs(out.thrusts) <= V.T_max)
    los_controller.step(STATE, np.full(3, math.nan), SEGMENT)  # a failed current estimate
