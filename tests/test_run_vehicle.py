"""``auvpf run --vehicle FILE``: the vehicle of the file is the one in ``summary.json``.

Issue 20, item 6: a modified vehicle was still called "DROP-Sphere", ``m`` alone left ``W``
at the default, every unknown key but the first went unreported and a ``{value, unit}``
entry's unit was ignored. Runs are cut short with ``--max-time`` (exit code 3).
"""

from __future__ import annotations

import json

import pytest

from auvpf import cli


@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    return path


def _run(tmp_path, mission_file, vehicle_text, name="heavy.yaml"):
    vehicle = tmp_path / name
    vehicle.write_text(vehicle_text)
    out = tmp_path / "out"
    rc = cli.main(["run", "--mission", str(mission_file), "--method", "los",
                   "--vehicle", str(vehicle), "--out", str(out), "--max-time", "0.3",
                   "--no-figures"])
    return rc, out


def test_summary_names_the_vehicle_of_the_file_and_its_derived_weight(tmp_path, mission_file,
                                                                      capsys):
    rc, out = _run(tmp_path, mission_file, "m: 21\nhotel_load_W: {value: 0.02, unit: kW}\n")
    assert rc == 3, capsys.readouterr().err
    vehicle = json.loads((out / "summary.json").read_text())["provenance"]["vehicle"]
    assert vehicle["name"] == "heavy"  # the file's stem; it was "DROP-Sphere"
    params = vehicle["parameters"]
    assert params["W"] == pytest.approx(21 * 9.8) and params["hotel_load_W"] == 20.0


def test_all_unknown_vehicle_keys_are_one_error_line(tmp_path, mission_file, capsys):
    rc, out = _run(tmp_path, mission_file, "hotel_load: 20\nX_uu: 3\n")
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert "hotel_load, X_uu" in err and "did you mean 'hotel_load_W'?" in err
    assert "did you mean 'X_u'?" in err


def test_a_unit_of_the_wrong_quantity_is_one_error_line(tmp_path, mission_file, capsys):
    rc, out = _run(tmp_path, mission_file, "hotel_load_W: {value: 20, unit: kg}\n")
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists() and err.count("\n") == 1
    assert "heavy.yaml: hotel_load_W.unit: 'kg' is a unit of mass" in err
