"""Every field kind of the README's table, given as a ``--current-field`` file, runs through
the CLI on a tiny mission: exit 0, the outputs written, the kind and the file in summary.json.

The kinds are read from the README's table, so a kind added there without a case here fails.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from auvpf import cli

README = Path(__file__).resolve().parents[1] / "docs" / "currents.md"  # the table of kinds
ORIGIN = (43.2, 7.3)
#: Two waypoints 4 m apart, with an origin on the globe for the gridded fields.
TINY_MISSION = ("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [4, 0, 1]\n"
                "acceptance_radius_m: 2.0\nlookahead_m: 2.0\norigin: [43.2, 7.3]\n")

CONSTANT = "kind: constant\nvelocity_mps: [0.02, 0.03]\n"
SPECS = {
    "constant": CONSTANT,
    "tidal": ("kind: tidal\nmean_mps: [0.02, 0.03, 0.0]\nconstituents:\n"
              "  - amplitude_mps: [0.02, 0.01, 0.0]\n    period_s: 44714.0\n"
              "    phase_deg: 0.0\n"),
    "shear": ("kind: shear\nprofile: power\nsurface_mps: [0.05, 0.0, 0.0]\n"
              "bottom_mps: [0.0, 0.0, 0.0]\ndepth_m: 40.0\n"),
    "cylinder": ("kind: cylinder\nfree_stream_mps: [0.02, 0.03]\ncenter_m: [40.0, 40.0]\n"
                 "radius_m: 3.0\n"),
    "gauss_markov": ("kind: gauss_markov\nmean_mps: [0.02, 0.02, 0.0]\n"
                     "sigma_mps: [0.01, 0.01, 0.0]\ntime_constant_s: 600.0\nseed: 1\n"),
    "channel_tide": ("kind: channel_tide\nheading_deg: 0\ndistance_m: [0, 10]\n"
                     "width_m: [10, 5]\nmean_mps: 0.02\nconstituents:\n"
                     "  - {amplitude_mps: 0.01, period_s: 44714.0}\n"),
    "sum": "kind: sum\nfields:\n  - part.yaml\n  - {kind: constant, velocity_mps: [0.01, 0]}\n",
    "netcdf": "kind: netcdf\npath: grid.nc\n",
}


def _readme_kinds() -> list[str]:
    text = README.read_text()
    section = text[text.index("# Currents from ocean models"):]
    section = section[:section.index("```")]
    return re.findall(r"^\| `(\w+)` \|", section, flags=re.MULTILINE)


def _grid(path: Path) -> None:
    from test_netcdf import cmems_file

    lat = np.arange(43.19, 43.21001, 1 / 480)
    lon = np.arange(7.29, 7.31001, 1 / 480)
    cmems_file(path, lat=lat, lon=lon, depths=[0.0, 10.0, 20.0],
               times=np.datetime64("2024-05-01T00:00") + np.arange(2) * np.timedelta64(2, "h"))


def test_the_readme_table_lists_exactly_the_tested_kinds():
    assert sorted(_readme_kinds()) == sorted(SPECS)


def _run(tmp_path: Path, field: Path, capsys) -> dict:
    mission = tmp_path / "tiny.yaml"
    mission.write_text(TINY_MISSION)
    out = tmp_path / "out"
    code = cli.main(["run", "--mission", str(mission), "--method", "proposed",
                     "--current-field", str(field), "--out", str(out), "--no-figures"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "internal error" not in captured.err
    assert (out / "trajectory.csv").stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True
    assert summary["current_field"]["file"] == str(field)
    if "current_x_mps" not in summary:  # a constant current is printed as its vector
        assert str(field) in captured.out
    return summary


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(SPECS))
def test_every_kind_runs_from_a_field_file(kind, tmp_path, capsys):
    if kind == "netcdf":
        pytest.importorskip("xarray")
    (tmp_path / "part.yaml").write_text(CONSTANT)
    if kind == "netcdf":
        _grid(tmp_path / "grid.nc")
    field = tmp_path / "field.yaml"
    field.write_text(SPECS[kind])
    summary = _run(tmp_path, field, capsys)
    assert summary["current_field"]["kind"] == kind
    assert summary["provenance"]["current"]["kind"] == kind


@pytest.mark.slow
def test_a_raw_netcdf_file_runs(tmp_path, capsys):
    pytest.importorskip("xarray")
    _grid(tmp_path / "grid.nc")
    summary = _run(tmp_path, tmp_path / "grid.nc", capsys)
    assert summary["current_field"]["kind"] == "netcdf"


@pytest.mark.slow
def test_a_constant_field_file_gives_the_same_run_as_the_current_option(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    field = tmp_path / "a" / "field.yaml"
    field.write_text(CONSTANT)
    from_file = _run(tmp_path / "a", field, capsys)
    mission = tmp_path / "a" / "tiny.yaml"
    out = tmp_path / "b"
    assert cli.main(["run", "--mission", str(mission), "--method", "proposed",
                     "--current", "0.02,0.03", "--out", str(out), "--no-figures"]) == 0
    capsys.readouterr()
    option = json.loads((out / "summary.json").read_text())
    assert from_file["energy_J"] == option["energy_J"]
    assert from_file["current_x_mps"] == option["current_x_mps"] == 0.02
