"""Hotel load and the controller's own vehicle (``--controller-vehicle``), end to end."""

from __future__ import annotations

import json

import pytest

from auvpf import cli

pytestmark = pytest.mark.slow


def _run(tmp_path, name, *extra):
    out = tmp_path / name
    code = cli.main(["run", "--mission", "lawnmower", "--method", "proposed", "--out",
                     str(out), "--no-figures", *extra])
    return code, json.loads((out / "summary.json").read_text())


def test_a_controller_that_knows_the_hotel_load_saves_energy(tmp_path, capsys):
    (tmp_path / "auv20.yaml").write_text("hotel_load_W: 20\n")
    (tmp_path / "auv0.yaml").write_text("hotel_load_W: 0\n")
    aware_code, aware = _run(tmp_path, "aware", "--vehicle", str(tmp_path / "auv20.yaml"))
    blind_code, blind = _run(tmp_path, "blind", "--vehicle", str(tmp_path / "auv20.yaml"),
                             "--controller-vehicle", str(tmp_path / "auv0.yaml"))
    capsys.readouterr()
    assert aware_code == 0 and blind_code == 0
    assert aware["completed"] and blind["completed"]
    # the plant's hotel load is counted in both; propulsion energy stays the paper's measure
    for s in (aware, blind):
        assert s["hotel_energy_J"] == pytest.approx(20.0 * s["steps"] * 0.1)
        assert s["total_energy_J"] == pytest.approx(s["energy_J"] + s["hotel_energy_J"])
    assert aware["travel_time_s"] <= 0.5 * blind["travel_time_s"]
    assert aware["total_energy_J"] <= 0.7 * blind["total_energy_J"]
    prov = aware["provenance"]
    assert prov["controller_vehicle"] == "the plant's vehicle"
    assert blind["provenance"]["controller_vehicle"]["parameters"]["hotel_load_W"] == 0.0


@pytest.mark.parametrize("text, needle", [("hotel_load_W: -1\n", "hotel_load_W"),
                                          ("X_uu: 3\n", "X_uu"),
                                          ("W: 220\n", "W")])
def test_controller_vehicle_is_validated_like_the_vehicle(text, needle, tmp_path, capsys):
    path = tmp_path / "ctrl.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    assert cli.main(["run", "--mission", "lawnmower", "--method", "los",
                     "--controller-vehicle", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {path}: {needle}")
    assert not out.exists()
