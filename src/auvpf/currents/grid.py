"""Gridded currents in the mission frame: the array bundle, the compiled kernel, the field.

A gridded current is held as :class:`GridArrays`: plain NumPy axes in the mission's metric
frame (``x_m`` north and ``y_m`` east of the origin, ``z_m`` depth, ``t_s`` s since the
mission start) and the velocities ``(nt, nz, nx, ny, 3)`` in NED. :func:`grid_current` is
the compiled kernel (trilinear in space, linear in time) that returns the velocity, its
spatial Jacobian and its time derivative in one pass; the compiled plant can call it at every
RK4 stage. :class:`GriddedCurrent` wraps it as a current field.

Interpolation conventions (all documented choices):

* the derivatives are those of the interpolant itself, cell by cell (so they are exact
  derivatives of what ``velocity`` returns, discontinuous across cell faces);
* above the shallowest level (``z < z_m[0]``) the shallowest value is held (zero vertical
  shear there); an axis with a single point (one depth level, one time) is uniform along it;
* outside the grid otherwise -- north, east, deeper than the deepest level, before the first
  or after the last time -- everything is NaN (the run ends: the vehicle left the data);
* if any corner of the cell (8 in space, times 2 in time) is NaN -- land, a structure, the
  sea floor --, the result is NaN rather than an average of the wet corners, so that a
  coast or a pier never smears into the neighbouring water.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np
from numba import njit

from ..inputs import InputError
from ._common import as_positive
from .form import grid_sampler
from .frame import TangentPlane


class GridArrays(NamedTuple):
    """A gridded current in the mission frame, ready for the compiled kernel.

    Attributes
    ----------
    x_m, y_m : numpy.ndarray
        North and east axes (m from the mission origin), strictly increasing, >= 2 points.
    z_m : numpy.ndarray
        Depth axis (m, positive down), strictly increasing; one point = uniform in depth.
    t_s : numpy.ndarray
        Time axis (s since the mission start), strictly increasing; one point = steady.
    velocity_mps : numpy.ndarray
        ``(nt, nz, nx, ny, 3)`` current ``[V_N, V_E, V_D]`` (m/s), C-contiguous float64;
        NaN where there is no water.
    x_uniform, y_uniform, z_uniform, t_uniform : bool
        The axis is (nearly) evenly spaced: the cell is found by index arithmetic (then
        corrected against the axis), else by binary search.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    t_s: np.ndarray
    velocity_mps: np.ndarray
    x_uniform: bool
    y_uniform: bool
    z_uniform: bool
    t_uniform: bool


def make_grid_arrays(x_m, y_m, z_m, t_s, velocity_mps, source: str = "grid") -> GridArrays:
    """Check and pack the axes and velocities into a :class:`GridArrays`.

    Raises
    ------
    InputError
        An axis not 1-D, not finite or not strictly increasing; fewer than 2 points north or
        east; ``velocity_mps`` not of shape ``(nt, nz, nx, ny, 3)``.
    """
    axes = {}
    for name, values, least in (("x_m", x_m, 2), ("y_m", y_m, 2), ("z_m", z_m, 1),
                                ("t_s", t_s, 1)):
        a = np.ascontiguousarray(values, dtype=np.float64)
        if a.ndim != 1 or a.size < least:
            raise InputError(source, name, f"expected a 1-D axis of at least {least} points, "
                                           f"got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError(source, name, "axis values are not all finite")
        if a.size > 1 and not np.all(np.diff(a) > 0):
            raise InputError(source, name, "axis is not strictly increasing")
        axes[name] = a
    vel = np.ascontiguousarray(velocity_mps, dtype=np.float64)
    shape = (axes["t_s"].size, axes["z_m"].size, axes["x_m"].size, axes["y_m"].size, 3)
    if vel.shape != shape:
        raise InputError(source, "velocity_mps", f"expected shape (nt, nz, nx, ny, 3) = "
                                                 f"{shape}, got {vel.shape}")
    return GridArrays(axes["x_m"], axes["y_m"], axes["z_m"], axes["t_s"], vel,
                      *(is_uniform(axes[n]) for n in ("x_m", "y_m", "z_m", "t_s")))


def is_uniform(axis: np.ndarray, rtol: float = 1e-3) -> bool:
    """Steps equal within ``rtol`` (a hint for the kernel; it corrects the guess anyway)."""
    if axis.size < 3:
        return True
    steps = np.diff(axis)
    return bool(np.max(np.abs(steps - steps.mean())) <= rtol * steps.mean())


# ---------------------------------------------------------------------- compiled kernel
#: ``hold_before`` of :func:`_locate`: hold the first value before the axis (depth, above the
#: shallowest level) or not. NumPy booleans: numba compiles a kernel again for each Python
#: constant that compiled code passes it (tests/test_compile_once.py).
HOLD_BEFORE, UNDEFINED_BEFORE = np.bool_(True), np.bool_(False)


@njit(cache=True)
def _locate(axis, uniform, q, hold_before):
    """Cell of ``q`` on ``axis``: ``(i0, i1, w, inv_step, inside)``.

    ``q = (1 - w) axis[i0] + w axis[i1]`` and ``d/dq = inv_step * (f[i1] - f[i0])``. A single
    point is uniform (``i0 = i1``, ``inv_step = 0``). Before the first point the first value
    is held if ``hold_before`` (``w = 0``, ``inv_step = 0``), else ``inside`` is False (also
    after the last point and for NaN).
    """
    n = axis.shape[0]
    if n == 1:
        return 0, 0, 0.0, 0.0, q == q
    if q < axis[0] and hold_before:
        return 0, 1, 0.0, 0.0, True
    if not (q >= axis[0] and q <= axis[n - 1]):
        return 0, 1, 0.0, 0.0, False
    if uniform:
        i = int((q - axis[0]) * (n - 1) / (axis[n - 1] - axis[0]))
        if i > n - 2:
            i = n - 2
        while i > 0 and q < axis[i]:
            i -= 1
        while i < n - 2 and q >= axis[i + 1]:
            i += 1
    else:
        i = np.searchsorted(axis, q, side="right") - 1
        if i > n - 2:
            i = n - 2
    inv = 1.0 / (axis[i + 1] - axis[i])
    return i, i + 1, (q - axis[i]) * inv, inv, True


@njit(cache=True)
def grid_current_into(g, position, t, velocity, gradient, time_derivative):
    """:func:`grid_current` writing into caller-owned arrays (no allocation in a hot loop).

    ``velocity`` (3,), ``gradient`` (3, 3) and ``time_derivative`` (3,) are overwritten; the
    return value is False (and the outputs NaN) where the field is undefined.
    """
    velocity[:] = np.nan
    gradient[:, :] = np.nan
    time_derivative[:] = np.nan
    x0, x1, wx, sx, okx = _locate(g.x_m, g.x_uniform, position[0], UNDEFINED_BEFORE)
    y0, y1, wy, sy, oky = _locate(g.y_m, g.y_uniform, position[1], UNDEFINED_BEFORE)
    z0, z1, wz, sz, okz = _locate(g.z_m, g.z_uniform, position[2], HOLD_BEFORE)
    t0, t1, wt, st, okt = _locate(g.t_s, g.t_uniform, t, UNDEFINED_BEFORE)
    if not (okx and oky and okz and okt):
        return False
    V = g.velocity_mps
    v0 = v1 = v2 = 0.0          # value
    dt0 = dt1 = dt2 = 0.0       # d/dt
    J00 = J01 = J02 = J10 = J11 = J12 = J20 = J21 = J22 = 0.0
    for a in range(2):
        it = t0 if a == 0 else t1
        ft = 1.0 - wt if a == 0 else wt
        gt = -st if a == 0 else st
        for b in range(2):
            iz = z0 if b == 0 else z1
            fz = 1.0 - wz if b == 0 else wz
            gz = -sz if b == 0 else sz
            for c in range(2):
                ix = x0 if c == 0 else x1
                fx = 1.0 - wx if c == 0 else wx
                gx = -sx if c == 0 else sx
                for d in range(2):
                    iy = y0 if d == 0 else y1
                    fy = 1.0 - wy if d == 0 else wy
                    gy = -sy if d == 0 else sy
                    c0, c1, c2 = V[it, iz, ix, iy, 0], V[it, iz, ix, iy, 1], V[it, iz, ix, iy, 2]
                    if c0 != c0 or c1 != c1 or c2 != c2:
                        return False  # a dry corner: NaN, never an average of the wet ones
                    w = ft * fz * fx * fy
                    wdx, wdy, wdz = ft * fz * gx * fy, ft * fz * fx * gy, ft * gz * fx * fy
                    wdt = gt * fz * fx * fy
                    v0 += w * c0
                    v1 += w * c1
                    v2 += w * c2
                    J00 += wdx * c0
                    J01 += wdy * c0
                    J02 += wdz * c0
                    J10 += wdx * c1
                    J11 += wdy * c1
                    J12 += wdz * c1
                    J20 += wdx * c2
                    J21 += wdy * c2
                    J22 += wdz * c2
                    dt0 += wdt * c0
                    dt1 += wdt * c1
                    dt2 += wdt * c2
    velocity[0], velocity[1], velocity[2] = v0, v1, v2
    gradient[0, 0], gradient[0, 1], gradient[0, 2] = J00, J01, J02
    gradient[1, 0], gradient[1, 1], gradient[1, 2] = J10, J11, J12
    gradient[2, 0], gradient[2, 1], gradient[2, 2] = J20, J21, J22
    time_derivative[0], time_derivative[1], time_derivative[2] = dt0, dt1, dt2
    return True


@njit(cache=True)
def grid_current(g, position, t):
    """Current, Jacobian and time derivative of a gridded field at one point (compiled).

    Parameters
    ----------
    g : GridArrays
        The grid in the mission frame.
    position : numpy.ndarray
        ``(3,)`` NED position (m) in the mission frame (z = depth).
    t : float
        Time (s since the mission start).

    Returns
    -------
    velocity : numpy.ndarray
        ``(3,)`` current ``[V_N, V_E, V_D]`` (m/s): trilinear in space, linear in time.
    gradient : numpy.ndarray
        ``(3, 3)`` Jacobian ``J[i, j] = dV_i/dx_j`` (1/s) of the interpolant in its cell.
    time_derivative : numpy.ndarray
        ``(3,)`` ``dV/dt`` (m/s^2) of the interpolant at a fixed point.

    All three are NaN outside the grid (bar the held layer above the shallowest level) and
    when any corner of the space-time cell is NaN (see the module docstring).
    """
    v = np.empty(3)
    J = np.empty((3, 3))
    dvdt = np.empty(3)
    grid_current_into(g, position, t, v, J, dvdt)
    return v, J, dvdt


def as_datetime64(value, source: str, field: str = "start_time") -> np.datetime64:
    """A time (datetime, numpy.datetime64, ISO 8601 string) as UTC ``datetime64[ns]``."""
    if isinstance(value, np.datetime64):
        if np.isnat(value):
            raise InputError(source, field, "not a time (NaT)")
        return value.astype("datetime64[ns]")
    if isinstance(value, str):
        try:
            value = _dt.datetime.fromisoformat(value.strip())
        except ValueError:
            raise InputError(source, field, f"expected an ISO 8601 time such as "
                                            f"2024-05-01T06:00:00Z, got {value!r}") from None
    if isinstance(value, _dt.date) and not isinstance(value, _dt.datetime):
        value = _dt.datetime(value.year, value.month, value.day)
    if not isinstance(value, _dt.datetime):
        raise InputError(source, field, f"expected a time (ISO 8601 string or datetime), "
                                        f"got {type(value).__name__}")
    if value.tzinfo is not None:
        value = value.astimezone(_dt.UTC).replace(tzinfo=None)
    return np.datetime64(value, "ns")


def _iso(t: np.datetime64) -> str:
    return str(np.datetime_as_string(t, unit="s")) + "Z"


# ---------------------------------------------------------------------- coverage
def as_bbox(bbox_ned_m, source: str) -> np.ndarray:
    """``bbox_ned_m`` as a ``(2, 3)`` array: rows ``[min x, min y, min z]``, ``[max ...]``."""
    b = np.asarray(bbox_ned_m, dtype=float)
    if b.shape != (2, 3) or not np.all(np.isfinite(b)) or np.any(b[0] > b[1]):
        raise InputError(source, "bbox_ned_m", f"expected [[min x, min y, min z], [max x, "
                                               f"max y, max z]] (m, finite, min <= max), "
                                               f"got {bbox_ned_m!r}")
    return b


def check_axes_cover(x_m, y_m, z_m, t_s, frame: TangentPlane, start_time, bbox_ned_m,
                     duration_s, margin_m: float, source: str,
                     convention_360: bool = False) -> None:
    """Raise :class:`InputError` unless the axes cover the mission's box and time.

    The box (grown by ``margin_m`` north, east and down) must lie within the latitude,
    longitude and depth axes (above the shallowest level is fine: it is held); the time
    ``0..duration_s`` must lie within ``t_s``. An axis of one point (uniform) always covers.
    The message names the axis and both extents, in degrees, metres or UTC times.
    """
    margin = as_positive(margin_m, source, "margin_m", allow_zero=True)
    if bbox_ned_m is not None:
        lo, hi = as_bbox(bbox_ned_m, source)
        lo, hi = lo - margin, hi + margin
        tol = 1e-6  # m: the round trip metres -> degrees -> metres of a file's own axes
        if not (x_m[0] <= lo[0] + tol and hi[0] <= x_m[-1] + tol):
            raise InputError(source, "latitude", _spans(
                frame.geodetic([lo[0], hi[0]], 0.0)[0], frame.geodetic([x_m[0], x_m[-1]], 0.0)[0],
                "deg N",
                (lo[0], hi[0]), (x_m[0], x_m[-1]), "north", margin))
        if not (y_m[0] <= lo[1] + tol and hi[1] <= y_m[-1] + tol):
            lon = frame.geodetic(0.0, [lo[1], hi[1]], convention_360)[1]
            grid = frame.geodetic(0.0, [y_m[0], y_m[-1]], convention_360)[1]
            raise InputError(source, "longitude", _spans(lon, grid, "deg E", (lo[1], hi[1]),
                                                         (y_m[0], y_m[-1]), "east", margin))
        if len(z_m) > 1 and hi[2] > z_m[-1]:
            raise InputError(source, "depth", f"the mission reaches {hi[2]:.6g} m (margin "
                                              f"{margin:g} m included) but the file covers "
                                              f"{z_m[0]:.6g}..{z_m[-1]:.6g} m")
    if duration_s is not None and len(t_s) > 1:
        duration = as_positive(duration_s, source, "duration_s", allow_zero=True)
        if not (t_s[0] <= 0.0 and duration <= t_s[-1]):
            def at(s):
                return _iso(start_time + np.timedelta64(int(round(s * 1e9)), "ns"))
            raise InputError(source, "time", f"the mission spans {at(0.0)}..{at(duration)} "
                                             f"({duration:g} s) but the file covers "
                                             f"{at(t_s[0])}..{at(t_s[-1])}")


def _spans(mission, grid, unit: str, mission_m=None, grid_m=None, direction: str = "",
           margin: float = 0.0) -> str:
    text = (f"the mission spans {mission[0]:.6f}..{mission[1]:.6f} {unit} but the file "
            f"covers {grid[0]:.6f}..{grid[1]:.6f} {unit}")
    if mission_m is not None and grid_m is not None:
        text += (f" ({mission_m[0]:.1f}..{mission_m[1]:.1f} m {direction} of the origin, "
                 f"margin {margin:g} m included, against {grid_m[0]:.1f}..{grid_m[1]:.1f} m)")
    return text


# ---------------------------------------------------------------------- the field
class NodeField:
    """The field protocol of a current held on nodes and evaluated by a compiled kernel
    (:class:`GriddedCurrent`, :class:`auvpf.currents.mapped.MappedGridCurrent`).

    A subclass gives ``_evaluate(position, t) -> (velocity, gradient, time_derivative)`` (the
    kernel on its arrays) and ``_make_sampler()`` (its compiled form, made once into the
    dataclass field ``_compiled``); ``velocity``, ``gradient`` and ``time_derivative`` are the
    three parts of one evaluation.
    """

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        return self._evaluate(np.asarray(position, dtype=float), float(t))[0]

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        return self._evaluate(np.asarray(position, dtype=float), float(t))[1]

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        return self._evaluate(np.asarray(position, dtype=float), float(t))[2]

    def sampler(self, until_s: float = 0.0):
        """The compiled form (:mod:`auvpf.currents.sampler`), made at the first call."""
        if not self._compiled:  # a memo (the plant asks at every step); valid at any time
            self._compiled.append(self._make_sampler())
        return self._compiled[0]


def fastest_node(velocity_mps: np.ndarray, info) -> tuple[tuple, float, str] | None:
    """The node of the largest speed ``|V|`` (m/s, 3D) of ``velocity_mps`` (``(..., 3)``):
    ``(index, speed, variable)``, ``variable`` being the file's name (from ``info``'s
    ``variables``) of the largest component there; None if every node is NaN."""
    speed = np.sqrt(np.sum(velocity_mps * velocity_mps, axis=-1))
    if velocity_mps.size == 0 or np.all(np.isnan(speed)):
        return None
    index = np.unravel_index(int(np.nanargmax(speed)), speed.shape)
    k = int(np.argmax(np.abs(velocity_mps[index])))
    role = ("north", "east", "up")[k]
    variable = ((info or {}).get("variables") or {}).get(role, f"{role}ward velocity")
    return index, float(speed[index]), str(variable)


@dataclass(frozen=True, eq=False)
class GriddedCurrent(NodeField):
    """A current field interpolated from a grid (a NetCDF forecast, a model run, a sample).

    None of the paper's assumptions holds in general: it varies in space and time, has
    vorticity and may have a vertical component. ``velocity``, ``gradient`` and
    ``time_derivative`` wrap the compiled :func:`grid_current` (see the module docstring for
    the interpolation, the held surface layer and NaN).

    Parameters
    ----------
    arrays : GridArrays
        The grid in the mission frame.
    frame : TangentPlane
        The mission origin on the globe (for messages in degrees).
    start_time : numpy.datetime64 or None
        The mission's ``t = 0`` (UTC); None for a steady grid.
    source : str
        Where the grid came from (the file name in messages).
    info : dict
        Provenance for ``describe()`` (variables, units, file extents); JSON-able.
    convention_360 : bool
        The file's longitudes are 0..360 (messages use its convention).
    """

    arrays: GridArrays
    frame: TangentPlane
    start_time: np.datetime64 | None = None
    source: str = "grid"
    info: dict | None = None
    convention_360: bool = False
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "netcdf"
    is_constant: ClassVar[bool] = False

    def __post_init__(self):
        if not isinstance(self.arrays, GridArrays):
            raise InputError(self.source, "arrays", "expected GridArrays (make_grid_arrays)")
        if not isinstance(self.frame, TangentPlane):
            raise InputError(self.source, "frame", "expected a TangentPlane")

    def _evaluate(self, position, t):
        return grid_current(self.arrays, position, t)

    def _make_sampler(self):
        """:func:`grid_current_into` on :attr:`arrays`."""
        return grid_sampler(self.arrays)

    def check_covers(self, bbox_ned_m, duration_s: float | None, margin_m: float = 0.0,
                     source: str | None = None) -> None:
        """Raise :class:`InputError` unless the loaded grid covers the mission.

        Parameters
        ----------
        bbox_ned_m : array_like
            ``[[min x, min y, min z], [max x, max y, max z]]`` of the mission (m, NED).
        duration_s : float or None
            The mission's time limit (s); None skips the time check.
        margin_m : float
            Grown on every side of the box (m), e.g. the acceptance radius plus an overshoot.
        source : str or None
            Name in the message; default the file's.
        """
        g = self.arrays
        check_axes_cover(g.x_m, g.y_m, g.z_m, g.t_s, self.frame, self.start_time, bbox_ned_m,
                         duration_s, margin_m, self.source if source is None else source,
                         self.convention_360)

    def fastest(self) -> tuple[float, str, str] | None:
        """The largest speed ``|V|`` (m/s, 3D) among the loaded nodes: ``(speed, variable,
        where)``, the variable being the file's name of the largest component there
        (``uo``) and ``where`` the node in degrees, m and UTC; None if every node is NaN."""
        found = fastest_node(self.arrays.velocity_mps, self.info)
        if found is None:
            return None
        (it, iz, ix, iy), speed, variable = found
        g = self.arrays
        lat, lon = (float(c) for c in self.frame.geodetic(g.x_m[ix], g.y_m[iy],
                                                           self.convention_360))
        where = (f"{lat:.5f} deg N, {lon:.5f} deg E, "
                 f"{g.z_m[iz]:g} m")
        if self.start_time is not None:
            when = self.start_time + np.timedelta64(int(round(g.t_s[it] * 1e9)), "ns")
            where += f", {_iso(when)}"
        return speed, variable, where

    def describe(self) -> dict:
        """Provenance (``summary.json``): the file, origin, start time, the loaded grid and
        the file's variables, units and extents (not a spec to rebuild the field from)."""
        g = self.arrays
        out = {"kind": self.kind, "path": self.source,
               "origin_deg": [self.frame.lat_deg, self.frame.lon_deg],
               "start_time": None if self.start_time is None else _iso(self.start_time),
               "grid_points": {"time": len(g.t_s), "depth": len(g.z_m), "north": len(g.x_m),
                               "east": len(g.y_m)},
               "loaded_extent_m": {"north": [float(g.x_m[0]), float(g.x_m[-1])],
                                   "east": [float(g.y_m[0]), float(g.y_m[-1])],
                                   "depth": [float(g.z_m[0]), float(g.z_m[-1])]},
               "loaded_time_s": [float(g.t_s[0]), float(g.t_s[-1])]}
        if self.info:
            out.update(self.info)
        return out


def bbox_of(points) -> np.ndarray:
    """The ``(2, 3)`` NED bounding box of ``points`` (n, 3), m: e.g. a mission's waypoints."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    return np.stack([p.min(axis=0), p.max(axis=0)])
