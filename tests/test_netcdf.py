"""Gridded currents from NetCDF: CMEMS, HYCOM and ROMS-like layouts, coverage, NaN, kernel."""

from __future__ import annotations

import math

import numpy as np
import pytest

xr = pytest.importorskip("xarray")
pytest.importorskip("netCDF4")

from auvpf.currents import (  # noqa: E402 (after the optional-dependency skip)
    ConstantCurrent,
    CylinderFlow,
    GriddedCurrent,
    MappedGridCurrent,
    TidalCurrent,
    check_covers,
    load_current_field,
    make_grid_arrays,
    open_netcdf_current,
    write_sample_netcdf,
)
from auvpf.currents.grid import TangentPlane  # noqa: E402
from auvpf.currents.mapped import mapped_current, mapped_current_into  # noqa: E402
from auvpf.inputs import InputError  # noqa: E402

ORIGIN = (43.2, 7.3)
CMEMS_DEPTHS = [0.494, 1.541, 2.646, 3.819, 5.078, 6.441, 7.930, 9.573, 11.405, 13.467]


def cmems_file(path, uo=0.0963, vo=0.0417, lat=None, lon=None, times=None, depths=None):
    """A file laid out like a CMEMS product: float32 uo/vo (time, depth, latitude, longitude)."""
    lat = np.arange(43.15, 43.25001, 1 / 240) if lat is None else lat
    lon = np.arange(7.25, 7.35001, 1 / 240) if lon is None else lon
    times = (np.datetime64("2024-05-01T00:00") + np.arange(4) * np.timedelta64(1, "h")
             if times is None else times)
    depths = CMEMS_DEPTHS if depths is None else depths
    shape = (len(times), len(depths), len(lat), len(lon))
    attrs = {"units": "m s-1"}
    ds = xr.Dataset(
        {"uo": (("time", "depth", "latitude", "longitude"), np.full(shape, uo, np.float32),
                {**attrs, "standard_name": "eastward_sea_water_velocity"}),
         "vo": (("time", "depth", "latitude", "longitude"), np.full(shape, vo, np.float32),
                {**attrs, "standard_name": "northward_sea_water_velocity"})},
        coords={"time": ("time", times, {"standard_name": "time", "axis": "T"}),
                "depth": ("depth", np.array(depths, np.float32),
                          {"standard_name": "depth", "units": "m", "positive": "down"}),
                "latitude": ("latitude", lat.astype(np.float32),
                             {"standard_name": "latitude", "units": "degrees_north"}),
                "longitude": ("longitude", lon.astype(np.float32),
                              {"standard_name": "longitude", "units": "degrees_east"})})
    ds.to_netcdf(path, engine="netcdf4",
                 encoding={"time": {"units": "hours since 1950-01-01", "dtype": "float64"}})
    return path


def hycom_file(path, water_u=0.125, water_v=-0.25, land=None, depth=None):
    """Like HYCOM: int16 water_u/water_v packed with scale_factor/add_offset/_FillValue,
    longitudes 0..360, time in hours since 2000-01-01, latitude north to south."""
    lat = np.arange(-33.5, -34.00001, -0.04)
    lon = np.arange(289.6, 290.40001, 0.08)  # 70.4..69.6 deg W
    times = np.datetime64("2024-01-10T00:00") + np.arange(3) * np.timedelta64(3, "h")
    depth = np.array([0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0]) \
        if depth is None else np.asarray(depth, dtype=float)
    shape = (len(times), len(depth), len(lat), len(lon))
    u, v = np.full(shape, water_u), np.full(shape, water_v)
    if land is not None:
        u[land], v[land] = np.nan, np.nan
    dims = ("time", "depth", "lat", "lon")
    ds = xr.Dataset(
        {"water_u": (dims, u, {"units": "m/s", "standard_name": "eastward_sea_water_velocity"}),
         "water_v": (dims, v, {"units": "m/s",
                               "standard_name": "northward_sea_water_velocity"})},
        coords={"time": ("time", times, {"axis": "T"}),
                "depth": ("depth", depth, {"units": "m", "positive": "down", "axis": "Z"}),
                "lat": ("lat", lat, {"units": "degrees_north"}),
                "lon": ("lon", lon, {"units": "degrees_east"})})
    packed = {"dtype": "int16", "scale_factor": 0.001, "add_offset": 0.0, "_FillValue": -30000}
    ds.to_netcdf(path, engine="netcdf4", encoding={
        "water_u": packed, "water_v": packed,
        "time": {"units": "hours since 2000-01-01 00:00:00", "dtype": "float64"}})
    return path


def roms_file(path, u=0.05, v=0.02, w=0.001):
    """ROMS-like z-level output: negative z with positive: up, non-uniform levels, names
    u/v/w without standard names, units 'meter second-1', time in seconds."""
    z = np.array([-60.0, -40.0, -25.0, -15.0, -8.0, -3.0, 0.0])
    lat = np.linspace(43.19, 43.21, 9)
    lon = np.linspace(7.28, 7.32, 11)
    t = np.arange(5) * 1800.0
    shape = (len(t), len(z), len(lat), len(lon))
    dims = ("ocean_time", "z", "lat", "lon")
    units = {"units": "meter second-1"}
    ds = xr.Dataset(
        {"u": (dims, np.full(shape, u), units), "v": (dims, np.full(shape, v), units),
         "w": (dims, np.full(shape, w), units)},
        coords={"ocean_time": ("ocean_time", t,
                               {"units": "seconds since 2024-03-01 12:00:00",
                                "calendar": "gregorian"}),
                "z": ("z", z, {"units": "m", "positive": "up"}),
                "lat": ("lat", lat, {"units": "degree_north"}),
                "lon": ("lon", lon, {"units": "degree_east"})})
    ds.to_netcdf(path, engine="netcdf4")
    return path


def random_points(rng, lo, hi, n=40):
    return rng.uniform(lo, hi, size=(n, 3))


def on_plane(origin, p, v_north, v_east, v_down=0.0):
    """A current of ``v_north``, ``v_east`` (m/s, the local north and east at the point
    ``p`` of the mission frame) in the mission frame's axes, which turn from the local ones
    by the meridian convergence of the tangent plane (``TangentPlane.north_east_axes``)."""
    frame = TangentPlane(*origin)
    lat, lon = frame.geodetic(p[0], p[1])
    m = frame.north_east_axes(lat, lon)
    return np.array([*(m @ np.array([v_north, v_east])), v_down])


# ---------------------------------------------------------------------- layouts
def test_cmems_uniform_current_is_reproduced(tmp_path):
    path = cmems_file(tmp_path / "cmems.nc")
    f = open_netcdf_current(path, ORIGIN)
    assert isinstance(f, MappedGridCurrent)
    vn, ve = np.float32(0.0417), np.float32(0.0963)
    rng = np.random.default_rng(0)
    for p in random_points(rng, [-3e3, -3e3, 0.0], [3e3, 3e3, 13.0]):
        t = rng.uniform(0.0, 3 * 3600.0)
        np.testing.assert_allclose(f.velocity(p, t), on_plane(ORIGIN, p, vn, ve), rtol=0,
                                   atol=1e-9)
        # the turn by the meridian convergence varies in space: 0.1 m/s tan(lat) / R
        np.testing.assert_allclose(f.gradient(p, t), 0.0, atol=2e-8)
        np.testing.assert_allclose(f.time_derivative(p, t), 0.0, atol=1e-15)
    # above the shallowest level (0.494 m) the shallowest value is held
    np.testing.assert_allclose(f.velocity(np.array([0.0, 0.0, -0.3]), 0.0), [vn, ve, 0.0],
                               rtol=1e-10)
    assert f.describe()["variables"] == {"east": "uo", "north": "vo"}
    assert f.start_time == np.datetime64("2024-05-01T00:00")


def test_hycom_packed_int16_and_longitudes_0_360(tmp_path):
    path = hycom_file(tmp_path / "hycom.nc")
    for origin in ((-33.75, -70.0), (-33.75, 290.0)):
        f = open_netcdf_current(path, origin, start_time="2024-01-10T01:30:00Z")
        rng = np.random.default_rng(1)
        for p in random_points(rng, [-1e4, -1e4, 0.0], [1e4, 1e4, 29.0]):
            np.testing.assert_allclose(f.velocity(p, rng.uniform(0, 4 * 3600)),
                                       on_plane(origin, p, -0.25, 0.125), rtol=0, atol=1e-7)
        assert f.convention_360
        assert f.arrays.t_s[0] == -1.5 * 3600  # t = 0 is 01:30, the file starts at 00:00


def test_roms_z_levels_positive_up_and_vertical_velocity(tmp_path):
    f = open_netcdf_current(roms_file(tmp_path / "roms.nc"), ORIGIN)
    np.testing.assert_array_equal(f.arrays.level_depth_m[0, :, 0, 0],
                                  [0.0, 3.0, 8.0, 15.0, 25.0, 40.0, 60.0])
    rng = np.random.default_rng(2)
    for p in random_points(rng, [-800.0, -1500.0, 0.0], [800.0, 1500.0, 60.0]):
        # V_N = v, V_E = u, V_D = -w
        np.testing.assert_allclose(f.velocity(p, rng.uniform(0, 7200.0)),
                                   on_plane(ORIGIN, p, 0.02, 0.05, -0.001), rtol=0, atol=1e-9)


def test_cm_per_second_is_converted_and_other_units_refused(tmp_path):
    path = tmp_path / "cms.nc"
    ds = xr.open_dataset(roms_file(tmp_path / "r.nc")).load()
    for name in ("u", "v", "w"):
        ds[name] = ds[name] * 100.0
        ds[name].attrs["units"] = "cm/s"
    ds.to_netcdf(path)
    f = open_netcdf_current(path, ORIGIN)
    np.testing.assert_allclose(f.velocity(np.zeros(3), 0.0), [0.02, 0.05, -0.001], rtol=1e-9)
    ds["u"].attrs["units"] = "knots"
    ds.to_netcdf(tmp_path / "knots.nc")
    with pytest.raises(InputError) as info:
        open_netcdf_current(tmp_path / "knots.nc", ORIGIN)
    assert info.value.source == str(tmp_path / "knots.nc")
    assert info.value.field == "u" and "'knots'" in info.value.message


def test_steady_file_without_time_or_depth(tmp_path):
    path = tmp_path / "surface.nc"
    lat, lon = np.linspace(43.1, 43.3, 5), np.linspace(7.2, 7.4, 6)
    ds = xr.Dataset({"u": (("lat", "lon"), np.full((5, 6), 0.3), {"units": "m/s"}),
                     "v": (("lat", "lon"), np.full((5, 6), 0.1), {"units": "m/s"})},
                    coords={"lat": ("lat", lat, {"units": "degrees_north"}),
                            "lon": ("lon", lon, {"units": "degrees_east"})})
    ds.to_netcdf(path)
    f = open_netcdf_current(path, ORIGIN)
    for z, t in ((0.0, 0.0), (500.0, 1e6)):  # uniform in depth, steady
        p = np.array([100.0, -200.0, z])
        np.testing.assert_allclose(f.velocity(p, t), on_plane(ORIGIN, p, 0.1, 0.3), atol=1e-9)
    assert f.start_time is None
    f.check_covers([[-1e3, -1e3, 0.0], [1e3, 1e3, 200.0]], duration_s=1e7)


# ---------------------------------------------------------------------- analytic vs sampled
def test_cylinder_far_field_sample_agrees_within_2_percent(tmp_path):
    field = CylinderFlow((0.0417, 0.0963), (7.0, 7.0), 3.0)
    path = tmp_path / "pile.nc"
    write_sample_netcdf(path, field, ORIGIN, x_m=np.arange(-40.0, 60.01, 2.0),
                        y_m=np.arange(-40.0, 60.01, 2.0), depth_m=[0.494, 5.0, 20.0])
    assert path.stat().st_size < 2**20
    f = load_current_field(path, origin=ORIGIN)
    rng = np.random.default_rng(4)
    checked = 0
    for p in random_points(rng, [-38.0, -38.0, 0.0], [58.0, 58.0, 19.0], 200):
        if math.hypot(p[0] - 7.0, p[1] - 7.0) < 12.0:
            continue
        exact, got = field.velocity(p, 0.0), f.velocity(p, 50.0)
        assert np.linalg.norm(got - exact) <= 0.02 * np.linalg.norm(exact)
        checked += 1
    assert checked > 100


def test_tidal_sample_agrees_within_2_percent(tmp_path):
    tide = TidalCurrent((0.02, 0.03, 0.0), [((0.08, 0.04, 0.0), 44714.0, 30.0)])
    path = tmp_path / "tide.nc"
    write_sample_netcdf(path, tide, ORIGIN, x_m=[-500.0, 0.0, 500.0], y_m=[-500.0, 0.0, 500.0],
                        depth_m=[0.494, 50.0], times_s=np.arange(0.0, 86400.1, 900.0),
                        start_time="2024-06-01T00:00:00")
    f = open_netcdf_current(path, ORIGIN)
    rng = np.random.default_rng(5)
    for p in random_points(rng, [-400.0, -400.0, 0.0], [400.0, 400.0, 49.0]):
        t = rng.uniform(0.0, 86400.0)
        exact = tide.velocity(p, t)
        assert np.linalg.norm(f.velocity(p, t) - exact) <= 0.02 * np.linalg.norm(exact)
        # the slope of a linear piece is first-order: |error| <= (dt / 2) |A| omega^2
        omega = 2 * math.pi / 44714.0
        bound = 0.5 * 900.0 * math.hypot(0.08, 0.04) * omega**2
        assert np.linalg.norm(f.time_derivative(p, t) - tide.time_derivative(p, t)) <= bound


def test_kernel_derivatives_are_those_of_the_interpolant(tmp_path):
    path = tmp_path / "pile.nc"
    field = CylinderFlow((0.1, 0.05), (-8.0, -8.0), 2.0)
    write_sample_netcdf(path, field, ORIGIN, x_m=np.arange(-5.0, 30.01, 2.5),
                        y_m=np.arange(-5.0, 30.01, 2.5), depth_m=[0.0, 10.0, 30.0],
                        times_s=[0.0, 600.0, 1200.0], dtype="float64")
    f = open_netcdf_current(path, ORIGIN)
    rng = np.random.default_rng(6)
    h = 1e-5
    for _ in range(30):
        # stay 0.01 m away from the cell faces (the interpolant has kinks there)
        p = np.array([10.0 + 2.5 * rng.integers(0, 8) + rng.uniform(0.01, 2.49),
                      10.0 + 2.5 * rng.integers(0, 8) + rng.uniform(0.01, 2.49),
                      rng.choice([0.0, 10.0]) + rng.uniform(0.01, 9.99)])
        t = rng.uniform(1.0, 1199.0)
        J = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            J[:, j] = (f.velocity(p + e, t) - f.velocity(p - e, t)) / (2 * h)
        np.testing.assert_allclose(f.gradient(p, t), J, rtol=1e-6, atol=1e-10)
        fd_t = (f.velocity(p, t + 1e-3) - f.velocity(p, t - 1e-3)) / 2e-3
        np.testing.assert_allclose(f.time_derivative(p, t), fd_t, rtol=1e-6, atol=1e-12)


def test_the_kernel_runs_inside_compiled_code(tmp_path):
    from numba import njit

    @njit
    def north_speed_sum(g, points, t):
        total = 0.0
        for i in range(points.shape[0]):
            total += mapped_current(g, points[i], t)[0][0]
        return total

    @njit
    def in_place(g, p, t):
        v, J, dvdt = np.empty(3), np.empty((3, 3)), np.empty(3)
        ok = mapped_current_into(g, p, t, v, J, dvdt)
        return ok, v

    f = open_netcdf_current(cmems_file(tmp_path / "c.nc"), ORIGIN)
    points = np.zeros((10, 3))
    assert north_speed_sum(f.arrays, points, 10.0) == pytest.approx(10 * np.float32(0.0417))
    ok, v = in_place(f.arrays, np.array([10.0, 20.0, 3.0]), 100.0)
    assert ok and v[1] == pytest.approx(np.float32(0.0963), rel=1e-5)
    ok, v = in_place(f.arrays, np.array([1e5, 20.0, 3.0]), 100.0)  # off the grid
    assert not ok and np.all(np.isnan(v))


# ---------------------------------------------------------------------- NaN
def test_nan_cells_do_not_smear(tmp_path):
    # one land node at (lat index 6, lon index 5) at every time and depth
    land = (slice(None), slice(None), 6, 5)
    f = open_netcdf_current(hycom_file(tmp_path / "coast.nc", land=land), (-33.75, -70.0))
    frame = TangentPlane(-33.75, -70.0)
    lat, lon, dlat, dlon = -33.5 - 0.04 * 6, 289.6 + 0.08 * 5, 0.04, 0.08

    def at(i, j, z):  # the mission-frame place of the file's (lat, lon) + (i, j) cells
        x, y = frame.ned(lat + i * dlat, lon + j * dlon)
        return np.array([float(x), float(y), z])

    for sx in (-0.5, 0.5):  # the four cells around the land node
        for sy in (-0.5, 0.5):
            p = at(sx, sy, 5.0)
            assert np.all(np.isnan(f.velocity(p, 0.0)))
            assert np.all(np.isnan(f.gradient(p, 0.0)))
    # one cell further: exactly the water's value, nothing of the land leaks in
    for p in (at(1.5, 0.0, 5.0), at(0.0, -1.5, 5.0), at(-1.01, 0.0, 1.0)):
        # the nodes' turns, interpolated: within 1e-7 m/s of the turn at the point
        np.testing.assert_allclose(f.velocity(p, 0.0), on_plane((-33.75, -70.0), p, -0.25, 0.125),
                                   rtol=0, atol=1e-7)


def test_cylinder_sample_is_nan_near_the_pile_and_exact_elsewhere(tmp_path):
    field = CylinderFlow((0.1, 0.0), (0.0, 0.0), 3.0)
    path = tmp_path / "pile.nc"
    write_sample_netcdf(path, field, ORIGIN, x_m=np.arange(-10.0, 10.01, 1.0),
                        y_m=np.arange(-10.0, 10.01, 1.0), depth_m=[0.0, 10.0])
    f = open_netcdf_current(path, ORIGIN)
    assert np.all(np.isnan(f.velocity(np.array([0.2, 0.3, 1.0]), 0.0)))
    # a cell with one dry corner (the node (3, 0) is wet, (2, 0) is dry)
    assert np.all(np.isnan(f.velocity(np.array([2.5, 0.5, 1.0]), 0.0)))
    # the node (3, 0) lies on the pile's surface to 1e-9 m (its place in the frame is that of
    # its latitude and longitude): the next cell out is all wet
    v = f.velocity(np.array([4.5, 0.5, 1.0]), 0.0)
    assert np.all(np.isfinite(v))


# ---------------------------------------------------------------------- errors
def test_no_velocity_variables(tmp_path):
    path = tmp_path / "temperature.nc"
    xr.Dataset({"thetao": (("lat", "lon"), np.zeros((3, 3)), {"units": "degC"})},
               coords={"lat": [43.1, 43.2, 43.3], "lon": [7.2, 7.3, 7.4]}).to_netcdf(path)
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, ORIGIN)
    assert info.value.source == str(path)
    assert info.value.field == "eastward velocity"
    assert "eastward_sea_water_velocity" in info.value.message and "thetao" in info.value.message


def test_not_a_netcdf_file(tmp_path):
    path = tmp_path / "bad.nc"
    path.write_text("hello")
    with pytest.raises(InputError, match="cannot read as NetCDF"):
        open_netcdf_current(path, ORIGIN)
    with pytest.raises(InputError) as info:
        load_current_field(path)
    assert info.value.field == "origin"


def test_origin_off_the_grid(tmp_path):
    path = cmems_file(tmp_path / "cmems.nc")
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, (43.2, 8.0))
    assert info.value.field == "origin"
    assert "longitude 8.00000 deg E" in info.value.message and "7.25000" in info.value.message
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, (44.0, 7.3))
    assert info.value.field == "origin" and "latitude" in info.value.message


def test_mission_outside_the_grid_in_space(tmp_path):
    path = cmems_file(tmp_path / "forecast.nc")
    box = [[-1000.0, -2000.0, 0.0], [1000.0, 5000.0, 10.0]]  # 5 km east leaves the file
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, ORIGIN, bbox_ned_m=box)
    msg = str(info.value)
    assert msg.startswith(f"{path}: longitude: the mission spans 7.27")
    assert "deg E but the file covers 7.250000..7.350000 deg E" in msg
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, ORIGIN, bbox_ned_m=[[0, 0, 0], [10, 10, 20.0]])
    assert info.value.field == "depth" and "0.494..13.467 m" in info.value.message
    # a margin can push the box out
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, ORIGIN, bbox_ned_m=[[0, 0, 0], [10, 10, 5.0]], margin_m=6e3)
    assert info.value.field == "latitude"


def test_mission_outside_the_grid_in_time(tmp_path):
    path = cmems_file(tmp_path / "forecast.nc")
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, ORIGIN, duration_s=4 * 3600.0)
    assert info.value.field == "time"
    assert ("the mission spans 2024-05-01T00:00:00Z..2024-05-01T04:00:00Z (14400 s) but the "
            "file covers 2024-05-01T00:00:00Z..2024-05-01T03:00:00Z") in info.value.message
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, ORIGIN, start_time="2024-04-30T23:00:00", duration_s=60.0)
    assert info.value.field == "time"
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, ORIGIN, start_time="yesterday")
    assert info.value.field == "start_time"


def test_only_the_sub_box_is_loaded_and_check_covers(tmp_path):
    rng = np.random.default_rng(8)
    field = TidalCurrent((0.02, 0.03, 0.0), [((0.08, 0.04, 0.0), 44714.0, 30.0)])
    path = tmp_path / "big.nc"
    # a file larger than the box in every dimension (the box needs 4 x 4 x 8 x 8 of its
    # 13 x 4 x 21 x 26 cells), small enough to be sampled in a fraction of a second
    write_sample_netcdf(path, field, ORIGIN, x_m=np.arange(-1000.0, 1000.1, 100.0),
                        y_m=np.arange(-1000.0, 1500.1, 100.0), depth_m=[0.5, 10.0, 50.0, 100.0],
                        times_s=np.arange(0.0, 43200.1, 3600.0))
    full = open_netcdf_current(path, ORIGIN)
    assert full.arrays.velocity_mps.shape == (13, 4, 21, 26, 3)
    box = np.array([[-120.0, 30.0, 0.0], [250.0, 480.0, 8.0]])
    sub = open_netcdf_current(path, ORIGIN, bbox_ned_m=box, duration_s=7000.0, margin_m=10.0)
    assert sub.arrays.velocity_mps.shape == (4, 4, 8, 8, 3)  # cells with the box, +1 each side
    g = sub.arrays
    assert g.lattice_x0_m <= -130.0 and g.lattice_x0_m + g.lattice_step_m * (
        g.lattice_ab.shape[0] - 1) >= 260.0
    for p in random_points(rng, box[0] - 10.0, box[1] + 10.0):
        t = rng.uniform(0.0, 7000.0)
        # the two lattices (of the box, of the whole file) place a point within 1e-4 m
        np.testing.assert_allclose(sub.velocity(p, t), full.velocity(p, t), rtol=0, atol=1e-9)
    sub.check_covers(box, 7000.0, margin_m=10.0)
    check_covers(sub, box, 7000.0, 10.0)
    with pytest.raises(InputError) as info:
        sub.check_covers(box, 7000.0, margin_m=500.0, source="forecast.nc")
    assert str(info.value).startswith("forecast.nc: latitude: the mission spans")
    with pytest.raises(InputError) as info:
        sub.check_covers(box, 30000.0)
    assert info.value.field == "time"


def test_yaml_netcdf_spec(tmp_path):
    cmems_file(tmp_path / "forecast.nc")
    (tmp_path / "current.yaml").write_text(
        "kind: sum\nfields:\n  - kind: netcdf\n    path: forecast.nc\n"
        "    origin_deg: [43.2, 7.3]\n    start_time: 2024-05-01T01:00:00Z\n"
        "  - {kind: constant, velocity_mps: [0.01, 0.0]}\n")
    f = load_current_field(tmp_path / "current.yaml", duration_s=3600.0,
                           bbox_ned_m=[[0, 0, 0], [100, 100, 5]])
    np.testing.assert_allclose(f.velocity(np.zeros(3), 100.0),
                               [float(np.float32(0.0417)) + 0.01, np.float32(0.0963), 0.0],
                               rtol=1e-10)
    assert f.fields[0].start_time == np.datetime64("2024-05-01T01:00")
    with pytest.raises(InputError) as info:
        load_current_field(tmp_path / "current.yaml", origin=(43.0, 7.3))
    assert info.value.field == "fields[0].origin_deg"


def test_make_grid_arrays_validation():
    with pytest.raises(InputError) as info:
        make_grid_arrays([0.0, 1.0], [1.0, 0.0], [0.0], [0.0], np.zeros((1, 1, 2, 2, 3)))
    assert info.value.field == "y_m"
    with pytest.raises(InputError) as info:
        make_grid_arrays([0.0, 1.0], [0.0, 1.0], [0.0], [0.0], np.zeros((1, 2, 2, 3)))
    assert info.value.field == "velocity_mps"
    g = make_grid_arrays([0.0, 1.0], [0.0, 2.0], [0.0], [0.0], np.ones((1, 1, 2, 2, 3)))
    f = GriddedCurrent(g, TangentPlane(*ORIGIN))
    np.testing.assert_array_equal(f.velocity(np.array([0.5, 1.0, 0.0]), 0.0), np.ones(3))
    assert np.all(np.isnan(f.velocity(np.array([1.5, 1.0, 0.0]), 0.0)))  # outside: NaN
    assert ConstantCurrent(1, 1, 1).velocity(np.zeros(3), 0).tolist() == [1, 1, 1]
