"""``auvpf run --current-field FILE.nc``: the errors about the origin name ``--origin``.

Issue 20, item 8 and hostile 19: a NetCDF run without an origin did not name ``--origin``,
and ``--origin -89.95,0`` was blamed on the file's ``origin.latitude``.
"""

from __future__ import annotations

import numpy as np
import pytest

from auvpf import cli
from auvpf.currents import CylinderFlow, write_sample_netcdf

ORIGIN = (43.2, 7.3)


@pytest.fixture(scope="module")
def field_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("nc") / "spar.nc"
    axis = np.arange(-15.0, 29.01, 2.0)
    write_sample_netcdf(str(path), CylinderFlow(free_stream_mps=(0.04, 0.09),
                                                center_m=(7.0, 7.0), radius_m=3.0),
                        ORIGIN, x_m=axis, y_m=axis, depth_m=(0.494, 40.0), times_s=(0.0, 7200.0))
    return path


def _error(capsys, tmp_path, field_file, *extra, mission="inspection"):
    out = tmp_path / "out"
    rc = cli.main(["run", "--mission", mission, "--method", "los", "--current-field",
                   str(field_file), "--out", str(out), *extra])
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists(), err
    assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err
    return err.strip()


def test_a_netcdf_run_without_an_origin_names_the_option(capsys, tmp_path, field_file):
    err = _error(capsys, tmp_path, field_file)
    assert err.startswith(f"error: {field_file}: origin: ") and "pass --origin LAT,LON" in err


def test_an_origin_at_a_pole_is_blamed_on_the_option(capsys, tmp_path, field_file):
    err = _error(capsys, tmp_path, field_file, "--origin", "-89.95,0")
    assert err.startswith("error: --origin: latitude: expected |latitude| < 89.9 deg"), err
    assert str(field_file) not in err


def test_an_origin_off_the_grid_names_where_it_came_from(capsys, tmp_path, field_file):
    err = _error(capsys, tmp_path, field_file, "--origin", "43.2,9")
    assert err.startswith(f"error: {field_file}: origin (--origin 43.2,9): longitude"), err


def test_a_mission_origin_at_a_pole_is_blamed_on_the_mission_file(capsys, tmp_path,
                                                                  field_file):
    mission = tmp_path / "polar.yaml"
    mission.write_text("origin: [-89.95, 0]\nwaypoints: [[0, 0, 0], [3, 0, 1]]\n")
    err = _error(capsys, tmp_path, field_file, mission=str(mission))
    assert err.startswith(f"error: {mission}: origin.latitude: expected |latitude| < 89.9"), err
