"""Gridded currents from NetCDF files (CMEMS, HYCOM, ROMS z-levels, ...) by CF conventions.

Reading (:func:`open_netcdf_current`) goes through xarray with the netCDF4 engine, which
decodes packed integers (``scale_factor``, ``add_offset``, ``_FillValue``, ``missing_value``)
and CF times. Variables are found by what the file says, not by guessing:

* velocities by ``standard_name`` (``eastward_sea_water_velocity``,
  ``northward_sea_water_velocity``, ``upward_sea_water_velocity``; then model variants that
  contain these names, e.g. ``surface_eastward_sea_water_velocity``), then by the common
  names ``uo``/``vo``/``wo`` (CMEMS), ``water_u``/``water_v``/``water_w`` (HYCOM), ``u``/``v``/
  ``w``. Units m/s (``m s-1``, ``m/s``, ``meter second-1`` ...) or cm/s (converted); any other
  unit is refused. File u is east, v north, w up: ``V_N = v``, ``V_E = u``, ``V_D = -w``.
* axes by ``standard_name``, ``units`` (``degrees_north``, ``degrees_east``), ``positive``,
  ``axis`` and then names. Longitudes may be -180..180 or 0..360. The vertical axis is depth
  positive down unless ``positive: up`` (or, without a ``positive`` attribute, a
  ``height``/``altitude`` standard name or all values <= 0 as in ROMS z-level output), in m,
  km or ft (international foot, 0.3048 m). No vertical axis: uniform in depth; no time
  axis: steady.

The file's grid is converted once into the mission frame (:class:`~.grid.TangentPlane`) and
only the mission's sub-box plus one cell of margin is read into memory. A classic (NetCDF3)
file shorter than its header says is refused first (:mod:`.netcdf3`): the library would read
the missing data as zeros.

Writing (:func:`write_sample_netcdf`) samples any current field into a small CMEMS-like file
(``uo``/``vo``[/``wo``], latitude/longitude/depth/time, CF attributes) for docs and tests.
"""

from __future__ import annotations

import os

import numpy as np

from ..inputs import InputError, describe
from .grid import (
    GriddedCurrent,
    TangentPlane,
    as_bbox,
    as_datetime64,
    check_axes_cover,
    make_grid_arrays,
)
from .netcdf3 import check_netcdf3_complete

_EAST, _NORTH, _UP = "eastward_sea_water_velocity", "northward_sea_water_velocity", \
    "upward_sea_water_velocity"
#: Fallback variable names, most specific first (CMEMS, HYCOM, generic).
COMMON_NAMES = {"east": ("uo", "water_u", "u"), "north": ("vo", "water_v", "v"),
                "up": ("wo", "water_w", "w")}
_STANDARD = {"east": _EAST, "north": _NORTH, "up": _UP}

_MPS = {"m s-1", "m/s", "m s^-1", "m.s-1", "m*s-1", "m s**-1", "ms-1", "m sec-1", "m/sec",
        "meter second-1", "meters second-1", "metre second-1", "metres second-1",
        "meter/second", "meters/second", "metre/second", "metres/second",
        "meters per second", "metres per second", "meter per second", "metre per second"}
_CMPS = {"cm s-1", "cm/s", "cm s^-1", "cm.s-1", "cm*s-1", "cm s**-1", "cm sec-1", "cm/sec",
         "centimeter second-1", "centimeters second-1", "centimetre second-1",
         "centimetres second-1", "centimeters/second", "centimetres/second",
         "centimeters per second", "centimetres per second"}
_LAT_UNITS = {"degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn"}
_LON_UNITS = {"degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese"}
_LENGTH = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
           "km": 1000.0, "kilometer": 1000.0, "kilometers": 1000.0, "kilometre": 1000.0,
           "kilometres": 1000.0, "ft": 0.3048, "foot": 0.3048, "feet": 0.3048}
_NAMES = {"time": ("time", "t", "time_counter", "ocean_time", "mt"),
          "latitude": ("latitude", "lat", "nav_lat", "y_lat"),
          "longitude": ("longitude", "lon", "nav_lon", "x_lon"),
          "depth": ("depth", "z", "lev", "level", "deptht", "depthu", "depthv", "depthw",
                    "depth_below_surface")}


def _xarray():
    try:
        import xarray
    except ImportError:  # pragma: no cover - an optional dependency
        raise InputError("netcdf", "", "reading NetCDF needs xarray and netCDF4 "
                                       "(pip install xarray netCDF4)") from None
    return xarray


# ---------------------------------------------------------------------- reading
def open_netcdf_current(path, origin, start_time=None, bbox_ned_m=None,
                        duration_s: float | None = None, margin_m: float = 0.0,
                        variables: dict | None = None, source: str | None = None
                        ) -> GriddedCurrent:
    """Read a gridded current from a NetCDF file into the mission frame.

    Parameters
    ----------
    path : str or os.PathLike
    origin : (float, float)
        Latitude and longitude (deg) of the mission origin (x = y = 0); inside the grid.
    start_time : datetime, numpy.datetime64, ISO 8601 str or None
        The mission's ``t = 0`` (UTC); default the file's first time. Ignored by a steady
        file (no time axis).
    bbox_ned_m : array_like or None
        ``[[min x, min y, min z], [max x, max y, max z]]`` (m, NED) of the mission; if given
        the file must cover it (grown by ``margin_m``) and only that sub-box (plus one cell)
        is read. None reads the whole file.
    duration_s : float or None
        The mission's time limit (s): the file must cover ``start_time .. + duration_s``,
        and only that time window (plus one step) is read.
    margin_m : float
        Margin (m) around the box.
    variables : dict or None
        Explicit variable names ``{"east": ..., "north": ..., "up": ...}`` (skip the search).
    source : str or None
        The file's name in messages (default ``str(path)``).

    Raises
    ------
    InputError
        Not a readable NetCDF file; no (or ambiguous) velocity variables; unknown units;
        axes that cannot be identified or are not monotonic; the origin off the grid; the
        mission outside the file in space or in time (naming the axis and both extents).
    """
    source = str(path) if source is None else source
    name = os.fspath(path)
    if os.path.isdir(name):
        raise InputError(source, "", "is a directory, not a NetCDF file")
    if not os.path.isfile(name):
        raise InputError(source, "", "file not found")
    check_netcdf3_complete(name, source)
    xr = _xarray()
    try:
        ds = xr.open_dataset(name, engine="netcdf4", mask_and_scale=True, decode_times=True,
                             decode_timedelta=False)
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad input file
        raise InputError(source, "", f"cannot read as NetCDF: {type(exc).__name__}: "
                                     f"{' '.join(str(exc).split())[:200]}") from None
    with ds:
        return _read(ds, source, TangentPlane(*_origin(origin, source)), start_time,
                     bbox_ned_m, duration_s, margin_m, variables or {})


def _origin(origin, source):
    try:
        lat, lon = origin
    except (TypeError, ValueError):
        raise InputError(source, "origin", f"expected (latitude, longitude) in deg, got "
                                           f"{describe(origin)}") from None
    try:
        TangentPlane(lat, lon)
    except InputError as exc:
        raise InputError(source, f"origin.{exc.field}", exc.message) from None
    return lat, lon


def _read(ds, source, frame, start_time, bbox, duration_s, margin_m, names):
    found = {role: _find_velocity(ds, role, names.get(role), source)
             for role in ("east", "north", "up")}
    for role in ("east", "north"):
        if found[role] is None:
            raise InputError(source, f"{role}ward velocity",
                             f"not found: no variable with standard_name {_STANDARD[role]!r} "
                             f"(or a model variant), nor one named "
                             f"{' / '.join(COMMON_NAMES[role])}; variables in the file: "
                             f"{', '.join(map(str, ds.data_vars)) or 'none'}")
    u = ds[found["east"]]
    dims = u.dims
    for role in ("north", "up"):
        if found[role] is not None and ds[found[role]].dims != dims:
            raise InputError(source, found[role], f"dimensions {ds[found[role]].dims} differ "
                                                  f"from {found['east']}'s {dims}")
    scale = {role: _velocity_scale(ds[v], source) for role, v in found.items() if v}

    roles, squeeze = {}, {}
    for dim in dims:
        role = _dim_role(ds, dim, source)
        if role is None:
            if ds.sizes[dim] == 1:
                squeeze[dim] = 0
                continue
            raise InputError(source, str(dim), f"dimension of {found['east']} is not time, "
                                                f"depth, latitude or longitude")
        if role in roles.values():
            raise InputError(source, str(dim), f"a second {role} axis")
        roles[dim] = role
    by_role = {r: d for d, r in roles.items()}
    for role in ("latitude", "longitude"):
        if role not in by_role:
            raise InputError(source, role, f"no {role} axis among {found['east']}'s "
                                           f"dimensions {dims}")

    # axes in the mission frame, each sorted (files may run north to south, 0..360, ...)
    lat = _coordinate(ds, by_role["latitude"], source)
    lon = _coordinate(ds, by_role["longitude"], source)
    for role, values, bound in (("latitude", lat, 90.0), ("longitude", lon, 360.0)):
        if len(values) < 2:
            raise InputError(source, role, f"expected at least 2 points, got {len(values)}")
        if np.max(np.abs(values)) > bound:
            raise InputError(source, role, f"values {values.min():.6g}..{values.max():.6g} "
                                           f"deg are not all within -{bound:g}..{bound:g} deg")
    convention_360 = bool(np.max(lon) > 180.0)
    repeats = {}  # role -> (positions in the sorted axis, file indices of the repeats)
    x_all, x_order, repeats["latitude"] = _sorted_axis(frame.north_m(lat))
    y_all, y_order, repeats["longitude"] = _sorted_axis(frame.east_m(lon))
    # the widest step of the file's own longitudes (m): a wider step of the wrapped, sorted
    # axis is the gap of a regional file seen across the antimeridian of the origin
    y_step = 1.01 * np.max(np.abs(frame.east_m(frame.lon_deg + np.diff(lon))))
    if not x_all[0] <= 0.0 <= x_all[-1]:
        raise InputError(source, "origin", f"latitude {frame.lat_deg:.5f} deg N is off the "
                                           f"grid's {lat.min():.5f}..{lat.max():.5f} deg N")
    i = int(np.searchsorted(y_all, 0.0, side="right")) - 1
    if not (y_all[0] <= 0.0 <= y_all[-1]) or (
            i < len(y_all) - 1 and y_all[i + 1] - y_all[i] > y_step):
        origin_lon = frame.lon_deg % 360.0 if convention_360 else frame.lon_deg
        raise InputError(source, "origin", f"longitude {origin_lon:.5f} deg E is off the "
                                           f"grid's {lon.min():.5f}..{lon.max():.5f} deg E")
    if "depth" in by_role:
        z_all, z_order, repeats["depth"] = _sorted_axis(_depth(ds, by_role["depth"], source))
    else:
        z_all, z_order = np.zeros(1), np.zeros(1, dtype=int)
    if "time" in by_role:
        times = _times(ds, by_role["time"], source)
        t_sorted, t_order, repeats["time"] = _sorted_axis(times)
        start = t_sorted[0] if start_time is None else as_datetime64(start_time, source)
        t_all = (t_sorted - start) / np.timedelta64(1, "s")
    else:
        start, t_all, t_order = None, np.zeros(1), np.zeros(1, dtype=int)

    check_axes_cover(x_all, y_all, z_all, t_all, frame, start, bbox, duration_s, margin_m,
                     source, convention_360)
    if bbox is not None:
        lo, hi = as_bbox(bbox, source)
        keep_x = _window(x_all, lo[0] - margin_m, hi[0] + margin_m)
        keep_y = _window(y_all, lo[1] - margin_m, hi[1] + margin_m)
        keep_z = _window(z_all, -np.inf, hi[2] + margin_m)
    else:
        keep_x, keep_y, keep_z = (slice(None),) * 3
    keep_t = _window(t_all, 0.0, duration_s) if duration_s is not None else slice(None)

    if len(y_all[keep_y]) > 1 and np.max(np.diff(y_all[keep_y])) > y_step:
        raise InputError(source, "longitude", "the mission crosses a gap in the file's "
                                              "longitudes (a regional file across 180 deg "
                                              "from the origin)")
    pick = {by_role["latitude"]: x_order[keep_x], by_role["longitude"]: y_order[keep_y]}
    if "depth" in by_role:
        pick[by_role["depth"]] = z_order[keep_z]
    if "time" in by_role:
        pick[by_role["time"]] = t_order[keep_t]
    shape = [len(t_all[keep_t]), len(z_all[keep_z]), len(x_all[keep_x]), len(y_all[keep_y])]
    keeps = {"latitude": (keep_x, x_order), "longitude": (keep_y, y_order),
             "depth": (keep_z, z_order), "time": (keep_t, t_order)}
    for role, (positions, indices) in repeats.items():
        _check_repeats(ds, found, squeeze, pick, roles, by_role[role], role, positions,
                       indices, keeps[role], source)
    vel = np.zeros((*shape, 3))
    for role, k, sign in (("north", 0, 1.0), ("east", 1, 1.0), ("up", 2, -1.0)):
        if found[role] is None:
            continue
        vel[..., k] = sign * scale[role] * _load(ds[found[role]], squeeze, pick, roles, shape)
        if np.any(np.isinf(vel[..., k])):
            raise InputError(source, found[role], "infinite values in the mission's box")
    arrays = make_grid_arrays(x_all[keep_x], y_all[keep_y], z_all[keep_z], t_all[keep_t],
                              vel, source)
    info = {"variables": {r: v for r, v in found.items() if v},
            "units": {r: str(ds[v].attrs.get("units")) for r, v in found.items() if v},
            "file_extent": {"latitude_deg": [float(lat.min()), float(lat.max())],
                            "longitude_deg": [float(lon.min()), float(lon.max())],
                            "depth_m": [float(z_all[0]), float(z_all[-1])],
                            "time_s": [float(t_all[0]), float(t_all[-1])]}}
    return GriddedCurrent(arrays, frame, start, source, info, convention_360)


def _window(axis: np.ndarray, lo: float, hi: float):
    """Slice of the sorted ``axis`` covering ``lo..hi`` plus one cell on each side."""
    n = len(axis)
    i0 = max(int(np.searchsorted(axis, lo, side="right")) - 2, 0)
    i1 = min(int(np.searchsorted(axis, hi, side="left")) + 2, n)
    if n > 1:
        i1 = max(i1, min(i0 + 2, n))
    return slice(i0, i1)


def _load(var, squeeze, pick, roles, shape) -> np.ndarray:
    """Read the picked indices of ``var`` as float64 ``(nt, nz, nx, ny)``.

    The reader gets one contiguous block per axis (netCDF reads are fastest that way); the
    sort into the mission's order happens in memory.
    """
    var = var.isel(squeeze) if squeeze else var
    blocks, inner = {}, {}
    for dim, idx in pick.items():
        lo, hi = int(idx.min()), int(idx.max())
        blocks[dim] = slice(lo, hi + 1)
        inner[dim] = idx - lo
    data = var.isel(blocks)
    order = [d for r in ("time", "depth", "latitude", "longitude")
             for d, rr in roles.items() if rr == r]
    values = np.asarray(data.transpose(*order).values, dtype=np.float64)
    values = values[np.ix_(*[inner[d] for d in order])]
    return values.reshape(shape)


def _load_points(var, squeeze, pick, roles) -> np.ndarray:
    """:func:`_load` of the picked indices, in the file's axis order (time, depth, lat, lon
    among those present), without the reshape to four axes."""
    order = [d for r in ("time", "depth", "latitude", "longitude")
             for d, rr in roles.items() if rr == r]
    shape = [len(pick[d]) for d in order]
    return _load(var, squeeze, pick, roles, shape)


def _find_velocity(ds, role: str, explicit: str | None, source: str) -> str | None:
    if explicit is not None:
        if explicit not in ds.data_vars:
            raise InputError(source, f"variables.{role}", f"no variable {explicit!r} in the "
                                                          f"file")
        return explicit
    standard = _STANDARD[role]
    exact, variants = [], []
    for name, var in ds.data_vars.items():
        sn = str(var.attrs.get("standard_name", "")).strip().lower()
        if sn == standard:
            exact.append(str(name))
        elif standard in sn and "due_to" not in sn and "stokes" not in sn:
            variants.append(str(name))
    for candidates in (exact, variants):
        if len(candidates) == 1:
            return candidates[0]
        if len(candidates) > 1:
            raise InputError(source, f"{role}ward velocity",
                             f"several variables with standard_name {standard!r}: "
                             f"{', '.join(candidates)}; name one (variables: {role}: ...)")
    for name in COMMON_NAMES[role]:
        if name in ds.data_vars:
            return name
    return None


def _velocity_scale(var, source: str) -> float:
    units = var.attrs.get("units")
    if units is None:
        raise InputError(source, str(var.name), "no units (expected m/s or cm/s)")
    key = " ".join(str(units).strip().lower().split())
    if key in _MPS:
        return 1.0
    if key in _CMPS:
        return 0.01
    raise InputError(source, str(var.name), f"units {str(units)!r} are not a velocity in m/s "
                                            f"or cm/s")


def _dim_role(ds, dim, source: str) -> str | None:
    if dim not in ds.variables:
        return _by_name(str(dim))
    c = ds[dim]
    attrs = {k: str(v).strip().lower() for k, v in c.attrs.items()}
    sn, axis, units = attrs.get("standard_name", ""), attrs.get("axis", ""), \
        attrs.get("units", "")
    if np.issubdtype(c.dtype, np.datetime64) or sn == "time" or axis == "t":
        return "time"
    if sn in ("latitude", "grid_latitude") or units in _LAT_UNITS:
        return "latitude"
    if sn in ("longitude", "grid_longitude") or units in _LON_UNITS:
        return "longitude"
    if (sn in ("depth", "height", "altitude", "height_above_mean_sea_level")
            or "positive" in attrs or axis == "z"):
        return "depth"
    if axis in ("x", "y") and units.startswith("degree"):  # plain "degrees" with an axis
        return "longitude" if axis == "x" else "latitude"
    return _by_name(str(dim))


def _by_name(name: str) -> str | None:
    for role, names in _NAMES.items():
        if name.lower() in names:
            return role
    return None


def _coordinate(ds, dim, source: str) -> np.ndarray:
    if dim not in ds.variables:
        raise InputError(source, str(dim), "the dimension has no coordinate variable")
    values = np.asarray(ds[dim].values, dtype=np.float64)
    if values.ndim != 1 or not np.all(np.isfinite(values)):
        raise InputError(source, str(dim), "expected a 1-D, finite coordinate")
    return values


def _sorted_axis(values: np.ndarray):
    """Strictly increasing axis, the file's index of each point (its first occurrence), and
    the repeated points: ``(their positions in the sorted axis, their file indices)``."""
    sorted_values, index, inverse = np.unique(values, return_index=True, return_inverse=True)
    again = np.setdiff1d(np.arange(len(values)), index)
    return sorted_values, index, (inverse.reshape(-1)[again], again)


def _check_repeats(ds, found, squeeze, pick, roles, dim, role, positions, indices, keep,
                   source) -> None:
    """A coordinate value given twice (a global file's seam written twice, a repeated time)
    is one point only if its data are the same (NaN equal to NaN) in every velocity of the
    mission's box; otherwise the file is ambiguous and refused."""
    window, order = keep
    kept = np.arange(len(order))[window]
    inside = np.isin(positions, kept)
    if not np.any(inside):
        return
    for i, j in zip(order[positions[inside]], indices[inside], strict=True):
        for var in (v for v in found.values() if v):
            a = _load_points(ds[var], squeeze, {**pick, dim: np.array([i])}, roles)
            b = _load_points(ds[var], squeeze, {**pick, dim: np.array([j])}, roles)
            if not np.array_equal(a, b, equal_nan=True):
                raise InputError(source, role, f"{dim} {ds[dim].values[j]} is given twice "
                                               f"(indices {i} and {j}) with different {var}")


def _depth(ds, dim, source: str) -> np.ndarray:
    values = _coordinate(ds, dim, source)
    c = ds[dim]
    units = c.attrs.get("units")
    key = str(units).strip().lower() if units is not None else None
    if key not in _LENGTH:
        raise InputError(source, str(dim), f"vertical units {units!r} are not one auvpf "
                                           f"reads (m, km or ft)")
    values = values * _LENGTH[key]
    positive = str(c.attrs.get("positive", "")).strip().lower()
    sn = str(c.attrs.get("standard_name", "")).strip().lower()
    if positive not in ("", "up", "down"):
        raise InputError(source, str(dim), f"positive is {positive!r}, expected up or down")
    up = positive == "up" or (not positive and (sn in ("height", "altitude") or (
        sn != "depth" and np.all(values <= 0) and np.any(values < 0))))
    return -values if up else values


def _times(ds, dim, source: str) -> np.ndarray:
    values = ds[dim].values
    if not np.issubdtype(values.dtype, np.datetime64):
        units = ds[dim].attrs.get("units", ds[dim].encoding.get("units"))
        calendar = ds[dim].encoding.get("calendar", ds[dim].attrs.get("calendar"))
        raise InputError(source, str(dim), f"cannot read the times (units {units!r}, calendar "
                                           f"{calendar!r}): expected CF time units such as "
                                           f"'hours since 2000-01-01' in a standard calendar")
    if np.any(np.isnat(values)):
        raise InputError(source, str(dim), "missing time values")
    return values.astype("datetime64[ns]")


# ---------------------------------------------------------------------- writing
def write_sample_netcdf(path, field, origin, x_m, y_m, depth_m=(0.494,), times_s=None,
                        start_time="2024-01-01T00:00:00", dtype="float32",
                        vertical: bool | None = None) -> None:
    """Sample a current field onto a grid and write a CMEMS-like NetCDF file.

    Parameters
    ----------
    path : str or os.PathLike
    field : CurrentField
        Sampled at every grid node (mission frame); NaN (a structure) is written as the
        fill value.
    origin : (float, float)
        Latitude and longitude (deg) of the mission origin.
    x_m, y_m : array_like
        North and east node positions (m from the origin), increasing; written as
        ``latitude``/``longitude`` (deg, float64) by the tangent plane.
    depth_m : array_like
        Depth levels (m, positive down); CMEMS' first level is 0.494 m.
    times_s : array_like or None
        Times (s since ``start_time``); None writes a steady file (no time axis).
    start_time : str or datetime
        UTC time of ``t = 0``; times are written as ``seconds since`` it.
    dtype : str
        Storage type of the velocities (CMEMS uses float32).
    vertical : bool or None
        Write ``wo`` (upward velocity); default: only if the field has a vertical component.
    """
    xr = _xarray()
    frame = TangentPlane(*origin)
    x, y = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
    z = np.asarray(depth_m, dtype=float)
    ts = np.zeros(1) if times_s is None else np.asarray(times_s, dtype=float)
    vel = np.empty((len(ts), len(z), len(x), len(y), 3))
    for a, t in enumerate(ts):
        for b, d in enumerate(z):
            for i, xi in enumerate(x):
                for j, yj in enumerate(y):
                    vel[a, b, i, j] = field.velocity(np.array([xi, yj, d]), float(t))
    if vertical is None:
        vertical = bool(np.any(np.nan_to_num(vel[..., 2]) != 0.0))
    start = as_datetime64(start_time, "write_sample_netcdf")
    coords = {"depth": ("depth", z, {"standard_name": "depth", "long_name": "Depth",
                                     "units": "m", "positive": "down", "axis": "Z"}),
              "latitude": ("latitude", frame.latitude(x),
                           {"standard_name": "latitude", "units": "degrees_north",
                            "axis": "Y"}),
              "longitude": ("longitude", frame.longitude(y),
                            {"standard_name": "longitude", "units": "degrees_east",
                             "axis": "X"})}
    dims = ("depth", "latitude", "longitude")
    if times_s is not None:
        coords["time"] = ("time", start + (ts * 1e9).astype("timedelta64[ns]"),
                          {"standard_name": "time", "axis": "T"})
        dims = ("time", *dims)
    else:
        vel = vel[0]

    def var(k, sign, standard, long_name):
        return (dims, (sign * vel[..., k]).astype(dtype),
                {"standard_name": standard, "long_name": long_name, "units": "m s-1"})

    data = {"uo": var(1, 1.0, _EAST, "Eastward velocity"),
            "vo": var(0, 1.0, _NORTH, "Northward velocity")}
    if vertical:
        data["wo"] = var(2, -1.0, _UP, "Upward velocity")
    ds = xr.Dataset(data, coords=coords,
                    attrs={"Conventions": "CF-1.8", "title": "auvpf sample current",
                           "source": f"auvpf write_sample_netcdf of {field.describe()}"[:1000]})
    encoding = {name: {"_FillValue": np.array(-32767.0, dtype=dtype).item(), "zlib": True}
                for name in data}
    if times_s is not None:
        encoding["time"] = {"units": f"seconds since {str(start)[:19].replace('T', ' ')}",
                            "calendar": "standard", "dtype": "float64"}
    ds.to_netcdf(os.fspath(path), engine="netcdf4", encoding=encoding)
