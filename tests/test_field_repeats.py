"""A coordinate value given twice in a NetCDF file, on any axis (latitude, longitude, depth,
time): one point if its data are the same, refused if they differ (the file is ambiguous).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

xr = pytest.importorskip("xarray")
pytest.importorskip("netCDF4")

from auvpf.currents import open_netcdf_current  # noqa: E402 (after the optional skip)
from auvpf.inputs import InputError  # noqa: E402

ORIGIN = (43.2, 7.3)
DIMS = ("time", "depth", "latitude", "longitude")


def _dataset(n_lon: int = 5) -> xr.Dataset:
    rng = np.random.default_rng(3)
    shape = (3, 3, 5, n_lon)
    attrs = {"units": "m s-1"}
    return xr.Dataset(
        {"uo": (DIMS, rng.uniform(-0.2, 0.2, shape),
                {**attrs, "standard_name": "eastward_sea_water_velocity"}),
         "vo": (DIMS, rng.uniform(-0.2, 0.2, shape),
                {**attrs, "standard_name": "northward_sea_water_velocity"})},
        coords={"time": ("time", np.datetime64("2024-05-01T00:00")
                         + np.arange(3) * np.timedelta64(1, "h"), {"standard_name": "time"}),
                "depth": ("depth", [0.5, 5.0, 10.0],
                          {"standard_name": "depth", "units": "m", "positive": "down"}),
                "latitude": ("latitude", 43.2 + 0.01 * np.arange(-2, 3),
                             {"standard_name": "latitude", "units": "degrees_north"}),
                "longitude": ("longitude", 7.3 + 0.01 * np.arange(-2, n_lon - 2),
                              {"standard_name": "longitude", "units": "degrees_east"})})


def _with_repeat(ds: xr.Dataset, dim: str, which: int, where: int, change: str | None):
    """``ds`` with point ``which`` of ``dim`` given again at position ``where``; ``change``
    names a variable whose repeated data differ."""
    copy = ds.isel({dim: [which]})
    if change is not None:
        copy[change] = copy[change] + 0.01
    parts = [ds.isel({dim: slice(0, where)}), copy, ds.isel({dim: slice(where, None)})]
    return xr.concat(parts, dim=dim, data_vars="all")


def _field(ds: xr.Dataset, path: Path):
    ds.to_netcdf(path, engine="netcdf4")
    return open_netcdf_current(path, ORIGIN)


POINTS = np.array([[0.0, 0.0, 2.0], [500.0, -300.0, 7.0], [-900.0, 800.0, 0.5]])


@settings(max_examples=30)
@given(dim=st.sampled_from(DIMS), which=st.integers(0, 2), where=st.integers(0, 3),
       change=st.sampled_from([None, "uo", "vo"]))
def test_a_repeated_value_is_one_point_or_refused(dim, which, where, change):
    ds = _dataset()
    with tempfile.TemporaryDirectory() as tmp:
        if change is None:
            plain = _field(ds, Path(tmp) / "plain.nc")
            repeated = _field(_with_repeat(ds, dim, which, where, None), Path(tmp) / "r.nc")
            for p in POINTS:
                for t in (0.0, 1800.0, 7200.0):
                    assert np.array_equal(repeated.velocity(p, t), plain.velocity(p, t))
        else:
            path = Path(tmp) / "conflict.nc"
            with pytest.raises(InputError) as info:
                _field(_with_repeat(ds, dim, which, where, change), path)
            assert info.value.source == str(path)
            assert info.value.field == dim and change in info.value.message
            assert "twice" in info.value.message


def test_conflicting_longitudes_outside_the_mission_box_are_not_read(tmp_path):
    # a repeat far from the mission is never loaded, so it cannot be ambiguous for the run
    ds = _with_repeat(_dataset(n_lon=10), "longitude", 9, 10, "uo")  # 7.37 deg E, 5.7 km
    path = tmp_path / "far.nc"
    ds.to_netcdf(path, engine="netcdf4")
    field = open_netcdf_current(path, ORIGIN, bbox_ned_m=[[-10, -10, 0], [10, 10, 5]],
                                margin_m=0.0)
    assert np.all(np.isfinite(field.velocity(np.zeros(3), 0.0)))
    with pytest.raises(InputError, match="twice"):
        open_netcdf_current(path, ORIGIN)
