"""Errors in a field spec name the spec file and its field, not the file it points to, and
are found before the run (one ``error:`` line, exit 2, nothing written)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf import cli
from auvpf.currents import GaussMarkovCurrent, analytic, load_current_field
from auvpf.currents.analytic import GAUSS_MARKOV_BLOCK
from auvpf.inputs import InputError

ORIGIN = (43.2, 7.3)
BOX = [[0.0, 0.0, 0.0], [10.0, 10.0, 5.0]]


@pytest.fixture
def grid(tmp_path):
    pytest.importorskip("xarray")
    from test_netcdf import cmems_file

    return cmems_file(tmp_path / "g.nc")


@pytest.mark.parametrize("value, needle", [
    ("garbage", "ISO 8601"), ("12", "expected a time"), ("2024-13-01T00:00", "ISO 8601"),
])
def test_a_bad_start_time_is_the_spec_files(value, needle, grid, tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(f"kind: netcdf\npath: g.nc\norigin_deg: [43.2, 7.3]\nstart_time: {value}\n")
    with pytest.raises(InputError) as info:
        load_current_field(spec, origin=ORIGIN)
    assert info.value.source == str(spec) and info.value.field == "start_time"
    assert needle in info.value.message
    nested = tmp_path / "sum.yaml"
    nested.write_text(f"kind: sum\nfields:\n  - {{kind: netcdf, path: g.nc, "
                      f"start_time: '{value}'}}\n")
    with pytest.raises(InputError) as info:
        load_current_field(nested, origin=ORIGIN)
    assert info.value.source == str(nested) and info.value.field == "fields[0].start_time"


def test_a_good_start_time_in_a_spec_still_works(grid, tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text("kind: netcdf\npath: g.nc\nstart_time: 2024-05-01T01:00:00Z\n")
    field = load_current_field(spec, origin=ORIGIN)
    assert str(field.start_time).startswith("2024-05-01T01:00")


@pytest.mark.parametrize("text, field", [
    ("kind: gauss_markov\nmean_mps: [0, 0, 0]\nsigma_mps: [0.1, 0.1, 0]\n"
     "time_constant_s: 600\nseed: 1\ndt_s: 0.0001\n", "dt_s"),
    ("kind: sum\nfields:\n  - {kind: constant, velocity_mps: [0, 0]}\n"
     "  - {kind: gauss_markov, mean_mps: [0, 0, 0], sigma_mps: [0.1, 0.1, 0],\n"
     "     time_constant_s: 600, seed: 1, dt_s: 0.0001}\n", "fields[1].dt_s"),
    ("kind: gauss_markov\nmean_mps: [0, 0, 0]\nsigma_mps: [0.1, 0.1, 0]\n"
     "time_constant_s: -1\nseed: 1\n", "time_constant_s"),
    ("kind: tidal\nmean_mps: [0, 0, 0]\nconstituents:\n  - {amplitude_mps: [0.1, 0, 0], "
     "period_s: 0, phase_deg: 0}\n", "constituents[0].period_s"),
])
def test_a_bad_field_model_names_the_spec_file(text, field, tmp_path):
    spec = tmp_path / "model.yaml"
    spec.write_text(text)
    with pytest.raises(InputError) as info:
        load_current_field(spec, bbox_ned_m=BOX, duration_s=1000.0)
    assert info.value.source == str(spec) and info.value.field == field


def test_a_short_gauss_markov_series_is_refused_before_the_run(tmp_path, capsys):
    spec = tmp_path / "gm.yaml"
    spec.write_text("kind: gauss_markov\nmean_mps: [0, 0, 0]\nsigma_mps: [0.01, 0.01, 0]\n"
                    "time_constant_s: 600\nseed: 1\ndt_s: 0.0001\n")
    out = tmp_path / "out"
    assert cli.main(["run", "--mission", "lawnmower", "--method", "los", "--current-field",
                     str(spec), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {spec}: dt_s: "), lines
    assert not out.exists()


def test_after_its_series_a_gauss_markov_current_holds_its_last_value(monkeypatch):
    monkeypatch.setattr(analytic, "GAUSS_MARKOV_MAX_BLOCKS", 3)  # a short series, quickly
    gm = GaussMarkovCurrent(mean_mps=(0.1, 0.0, 0.0), sigma_mps=(0.01, 0.01, 0.0),
                            time_constant_s=5.0, seed=2, dt_s=0.5)
    end = 3 * GAUSS_MARKOV_BLOCK * 0.5
    assert gm.series_s == pytest.approx(end)
    last = gm.velocity(np.zeros(3), end + 1.0)
    assert np.all(np.isfinite(last))
    assert np.array_equal(gm.velocity(np.zeros(3), 1e9), last)
    assert np.array_equal(gm.time_derivative(np.zeros(3), 1e9), np.zeros(3))
    gm.check_covers(duration_s=math.nextafter(end, 0.0))
    with pytest.raises(InputError):
        gm.check_covers(duration_s=end)


def test_a_grid_without_an_origin_says_how_to_give_one(grid, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["run", "--mission", "lawnmower", "--method", "los", "--current-field",
                     str(grid), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {grid}: origin: "), lines
    for way in ("--origin LAT,LON", "origin: [lat, lon]", "origin_deg"):
        assert way in lines[0]
    assert not out.exists()


def test_a_polar_origin_is_blamed_on_where_it_was_given(grid, tmp_path, capsys):
    mission = tmp_path / "polar.yaml"
    mission.write_text("name: polar\norigin: [-89.95, 0]\nwaypoints:\n  - [0, 0, 0]\n"
                       "  - [4, 0, 1]\n")
    out = tmp_path / "out"
    for argv, start in ((["--mission", "lawnmower", "--origin", "-89.95,0"],
                         "error: --origin: latitude: "),
                        (["--mission", str(mission)], f"error: {mission}: origin.latitude: ")):
        assert cli.main(["run", *argv, "--method", "los", "--current-field", str(grid),
                         "--out", str(out)]) == 2
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1 and lines[0].startswith(start), lines
        assert "89.9" in lines[0] and str(grid) not in lines[0]
        assert not out.exists()
