"""Gridded currents interpolated in the file's own coordinates (geographic, projected, s-levels).

A forecast's grid is rectilinear in its own horizontal coordinates -- latitude and longitude,
the X and Y of a map projection, the rotated latitude and longitude of a rotated pole -- not
in the mission frame (:class:`~.frame.TangentPlane`). :class:`MappedGridArrays` keeps it so:

* the horizontal axes ``a`` (the file's rows: latitude, Y, grid latitude) and ``b`` (its
  columns: longitude, X, grid longitude), strictly increasing, in the file's units;
* a *lattice* over the mission's box in the mission frame (spacing ``lattice_step_m``) holding
  the file coordinates ``(a, b)`` of each lattice node, computed exactly by pyproj at load; the
  kernel interpolates it bilinearly, which places a point within ``h^2 / 8`` times the map's
  second derivative of its exact place (measured for a geographic grid over a 20 km box, the
  25 m lattice of :func:`lattice_step`: 1.2e-5 m at 45 deg N, 7e-5 m at 80 deg N);
* the depth of every level in every column and at every time, ``(nt, nk, na, nb)`` (m, positive
  down, increasing in ``k``): one profile broadcast for z-levels, the s-coordinate transform of
  ROMS and CROCO for terrain-following levels (:mod:`.scoord`);
* the velocities ``(nt, nk, na, nb, 3)`` already turned, node by node at load, into the mission
  frame's north, east and down (:meth:`~.frame.TangentPlane.north_east_axes`, and the file's
  own grid directions for grid-relative velocities).

Interpolation (:func:`mapped_current_into`, compiled): in each of the four columns of the
horizontal cell around the point, at each of the two times around ``t``, the profile is
interpolated linearly in depth between the two levels around the point's depth (above the
shallowest level its value is held; deeper than the deepest level it is NaN, the sea floor);
the four columns are then combined bilinearly in ``(a, b)`` and the two times linearly. On
z-levels this is trilinear interpolation in ``(a, b, z)``, the same as
:class:`~.grid.GriddedCurrent` on a grid in metres. The derivatives are those of the
interpolant, the horizontal ones through the lattice's Jacobian ``d(a, b)/d(x, y)``. A NaN
among the values used (land, below the sea floor) makes the result NaN, never an average of
the wet ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np
from numba import njit

from ..inputs import InputError
from .form import mapped_sampler
from .frame import TangentPlane
from .grid import UNDEFINED_BEFORE, NodeField, _iso, _locate, as_bbox, fastest_node, is_uniform

#: Finest and coarsest spacing (m) of the lattice of file coordinates, and its largest size.
LATTICE_MIN_STEP_M, LATTICE_MAX_STEP_M, LATTICE_MAX_NODES = 2.0, 25.0, 1024


class MappedGridArrays(NamedTuple):
    """A gridded current in the file's own coordinates, ready for the compiled kernel.

    Attributes
    ----------
    lattice_x0_m, lattice_y0_m, lattice_step_m : float
        South-west corner and spacing (m) of the lattice in the mission frame.
    lattice_ab : numpy.ndarray
        ``(nlx, nly, 2)`` file coordinates ``(a, b)`` of each lattice node.
    a_axis, b_axis : numpy.ndarray
        The file's horizontal axes (its units), strictly increasing, >= 2 points each.
    t_s : numpy.ndarray
        Time axis (s since the mission start), strictly increasing; one point = steady.
    level_depth_m : numpy.ndarray
        ``(nt, nk, na, nb)`` depth (m, positive down) of each level, increasing in ``k``.
    velocity_mps : numpy.ndarray
        ``(nt, nk, na, nb, 3)`` current ``[V_N, V_E, V_D]`` (m/s) in the mission frame;
        NaN where there is no water.
    a_uniform, b_uniform, t_uniform : bool
        The axis is (nearly) evenly spaced (a hint for the cell search).
    """

    lattice_x0_m: float
    lattice_y0_m: float
    lattice_step_m: float
    lattice_ab: np.ndarray
    a_axis: np.ndarray
    b_axis: np.ndarray
    t_s: np.ndarray
    level_depth_m: np.ndarray
    velocity_mps: np.ndarray
    a_uniform: bool
    b_uniform: bool
    t_uniform: bool


def lattice_step(bbox_ned_m) -> float:
    """Spacing (m) of the lattice over a box: its longer side over 400, within
    :data:`LATTICE_MIN_STEP_M` .. :data:`LATTICE_MAX_STEP_M`."""
    b = np.asarray(bbox_ned_m, dtype=float)
    side = float(np.max(b[1, :2] - b[0, :2]))
    return min(max(side / 400.0, LATTICE_MIN_STEP_M), LATTICE_MAX_STEP_M)


def make_lattice(bbox_ned_m, to_file, source: str):
    """The lattice over ``bbox_ned_m`` (``(2, 3)``, m): ``(x0, y0, step, ab)``.

    ``to_file(x_m, y_m) -> (a, b)`` maps mission-frame points (arrays) to file coordinates.
    The spacing is :func:`lattice_step`, widened if the box would need more than
    :data:`LATTICE_MAX_NODES` nodes a side.
    """
    lo, hi = as_bbox(bbox_ned_m, source)
    step = lattice_step(bbox_ned_m)
    side = float(np.max(hi[:2] - lo[:2]))
    step = max(step, side / (LATTICE_MAX_NODES - 1))
    nx = max(int(math.ceil((hi[0] - lo[0]) / step)) + 1, 2)
    ny = max(int(math.ceil((hi[1] - lo[1]) / step)) + 1, 2)
    x = lo[0] + step * np.arange(nx)
    y = lo[1] + step * np.arange(ny)
    xx, yy = np.meshgrid(x, y, indexing="ij")
    a, b = to_file(xx, yy)
    ab = np.ascontiguousarray(np.stack([a, b], axis=-1), dtype=np.float64)
    return float(lo[0]), float(lo[1]), float(step), ab


def make_mapped_arrays(lattice, a_axis, b_axis, t_s, level_depth_m, velocity_mps,
                       source: str = "grid") -> MappedGridArrays:
    """Check and pack a :class:`MappedGridArrays` (``lattice`` from :func:`make_lattice`)."""
    axes = {}
    for name, values, least in (("a_axis", a_axis, 2), ("b_axis", b_axis, 2), ("t_s", t_s, 1)):
        v = np.ascontiguousarray(values, dtype=np.float64)
        if v.ndim != 1 or v.size < least or not np.all(np.isfinite(v)) or (
                v.size > 1 and not np.all(np.diff(v) > 0)):
            raise InputError(source, name, f"expected a finite, strictly increasing 1-D axis "
                                           f"of at least {least} points")
        axes[name] = v
    depth = np.ascontiguousarray(level_depth_m, dtype=np.float64)
    vel = np.ascontiguousarray(velocity_mps, dtype=np.float64)
    shape = (axes["t_s"].size, depth.shape[1] if depth.ndim == 4 else -1,
             axes["a_axis"].size, axes["b_axis"].size)
    if depth.ndim != 4 or depth.shape != shape or vel.shape != (*shape, 3):
        raise InputError(source, "velocity_mps", f"expected level depths (nt, nk, na, nb) and "
                                                 f"velocities (nt, nk, na, nb, 3) with "
                                                 f"(nt, na, nb) = {shape[0], shape[2], shape[3]}"
                                                 f", got {depth.shape} and {vel.shape}")
    x0, y0, step, ab = lattice
    return MappedGridArrays(float(x0), float(y0), float(step),
                            np.ascontiguousarray(ab, dtype=np.float64), axes["a_axis"],
                            axes["b_axis"], axes["t_s"], depth, vel,
                            *(is_uniform(axes[n]) for n in ("a_axis", "b_axis", "t_s")))


# ---------------------------------------------------------------------- compiled kernel
@njit(cache=True)
def _column(depths, q):
    """Levels around depth ``q`` in one column: ``(k0, k1, w, inv_step, inside)``; above the
    shallowest level held (``w = inv_step = 0``), deeper than the deepest outside."""
    n = depths.shape[0]
    if n == 1:
        return 0, 0, 0.0, 0.0, q == q
    if q < depths[0]:
        return 0, 0, 0.0, 0.0, True
    if not q <= depths[n - 1]:
        return 0, 0, 0.0, 0.0, False
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if q < depths[mid]:
            hi = mid
        else:
            lo = mid
    inv = 1.0 / (depths[hi] - depths[lo])
    return lo, hi, (q - depths[lo]) * inv, inv, True


@njit(cache=True)
def lattice_coordinates(g, x, y):
    """File coordinates ``(a, b)`` of the mission-frame point ``(x, y)`` (m) and their
    Jacobian ``(da/dx, da/dy, db/dx, db/dy)``: bilinear in the lattice; ``ok`` False off it."""
    ab = g.lattice_ab
    nx, ny = ab.shape[0], ab.shape[1]
    h = g.lattice_step_m
    fx = (x - g.lattice_x0_m) / h
    fy = (y - g.lattice_y0_m) / h
    if not (fx >= 0.0 and fx <= nx - 1 and fy >= 0.0 and fy <= ny - 1):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    i = min(int(fx), nx - 2)
    j = min(int(fy), ny - 2)
    u, w = fx - i, fy - j
    a00, a10, a01, a11 = ab[i, j, 0], ab[i + 1, j, 0], ab[i, j + 1, 0], ab[i + 1, j + 1, 0]
    b00, b10, b01, b11 = ab[i, j, 1], ab[i + 1, j, 1], ab[i, j + 1, 1], ab[i + 1, j + 1, 1]
    a = (1 - u) * (1 - w) * a00 + u * (1 - w) * a10 + (1 - u) * w * a01 + u * w * a11
    b = (1 - u) * (1 - w) * b00 + u * (1 - w) * b10 + (1 - u) * w * b01 + u * w * b11
    da_dx = ((1 - w) * (a10 - a00) + w * (a11 - a01)) / h
    da_dy = ((1 - u) * (a01 - a00) + u * (a11 - a10)) / h
    db_dx = ((1 - w) * (b10 - b00) + w * (b11 - b01)) / h
    db_dy = ((1 - u) * (b01 - b00) + u * (b11 - b10)) / h
    return a, b, da_dx, da_dy, db_dx, db_dy, True


@njit(cache=True)
def mapped_current_into(g, position, t, velocity, gradient, time_derivative):
    """Current, Jacobian and time derivative at one point of a :class:`MappedGridArrays`,
    written into caller-owned arrays (see the module docstring); False (and NaN) where the
    field is undefined. Same outputs as :func:`~.grid.grid_current_into`."""
    velocity[:] = np.nan
    gradient[:, :] = np.nan
    time_derivative[:] = np.nan
    a, b, da_dx, da_dy, db_dx, db_dy, ok = lattice_coordinates(g, position[0], position[1])
    if not ok:
        return False
    a0, a1, wa, sa, oka = _locate(g.a_axis, g.a_uniform, a, UNDEFINED_BEFORE)
    b0, b1, wb, sb, okb = _locate(g.b_axis, g.b_uniform, b, UNDEFINED_BEFORE)
    t0, t1, wt, st, okt = _locate(g.t_s, g.t_uniform, t, UNDEFINED_BEFORE)
    if not (oka and okb and okt):
        return False
    z = position[2]
    V = g.velocity_mps
    D = g.level_depth_m
    v0 = v1 = v2 = 0.0  # value
    a0_ = a1_ = a2_ = 0.0  # d/da
    b0_ = b1_ = b2_ = 0.0  # d/db
    z0_ = z1_ = z2_ = 0.0  # d/dz
    t0_ = t1_ = t2_ = 0.0  # d/dt
    for p in range(2):
        it = t0 if p == 0 else t1
        ft = 1.0 - wt if p == 0 else wt
        gt = -st if p == 0 else st
        for q in range(2):
            ia = a0 if q == 0 else a1
            fa = 1.0 - wa if q == 0 else wa
            ga = -sa if q == 0 else sa
            for r in range(2):
                ib = b0 if r == 0 else b1
                fb = 1.0 - wb if r == 0 else wb
                gb = -sb if r == 0 else sb
                k0, k1, wz, sz, okz = _column(D[it, :, ia, ib], z)
                if not okz:
                    return False
                lo0, lo1, lo2 = V[it, k0, ia, ib, 0], V[it, k0, ia, ib, 1], V[it, k0, ia, ib, 2]
                hi0, hi1, hi2 = V[it, k1, ia, ib, 0], V[it, k1, ia, ib, 1], V[it, k1, ia, ib, 2]
                if lo0 != lo0 or lo1 != lo1 or lo2 != lo2 or hi0 != hi0 or hi1 != hi1 \
                        or hi2 != hi2:
                    return False  # a dry value: NaN, never an average of the wet ones
                c0 = (1.0 - wz) * lo0 + wz * hi0
                c1 = (1.0 - wz) * lo1 + wz * hi1
                c2 = (1.0 - wz) * lo2 + wz * hi2
                w = ft * fa * fb
                wa_, wb_, wt_ = ft * ga * fb, ft * fa * gb, gt * fa * fb
                v0 += w * c0
                v1 += w * c1
                v2 += w * c2
                a0_ += wa_ * c0
                a1_ += wa_ * c1
                a2_ += wa_ * c2
                b0_ += wb_ * c0
                b1_ += wb_ * c1
                b2_ += wb_ * c2
                z0_ += w * sz * (hi0 - lo0)
                z1_ += w * sz * (hi1 - lo1)
                z2_ += w * sz * (hi2 - lo2)
                t0_ += wt_ * c0
                t1_ += wt_ * c1
                t2_ += wt_ * c2
    velocity[0], velocity[1], velocity[2] = v0, v1, v2
    gradient[0, 0], gradient[0, 1] = a0_ * da_dx + b0_ * db_dx, a0_ * da_dy + b0_ * db_dy
    gradient[1, 0], gradient[1, 1] = a1_ * da_dx + b1_ * db_dx, a1_ * da_dy + b1_ * db_dy
    gradient[2, 0], gradient[2, 1] = a2_ * da_dx + b2_ * db_dx, a2_ * da_dy + b2_ * db_dy
    gradient[0, 2], gradient[1, 2], gradient[2, 2] = z0_, z1_, z2_
    time_derivative[0], time_derivative[1], time_derivative[2] = t0_, t1_, t2_
    return True


@njit(cache=True)
def mapped_current(g, position, t):
    """``(velocity, gradient, time_derivative)`` of :func:`mapped_current_into` as new
    arrays: ``(3,)`` m/s, ``(3, 3)`` 1/s with ``J[i, j] = dV_i/dx_j``, ``(3,)`` m/s^2."""
    v = np.empty(3)
    J = np.empty((3, 3))
    dvdt = np.empty(3)
    mapped_current_into(g, position, t, v, J, dvdt)
    return v, J, dvdt


@njit(cache=True)
def mapped_current_many(g, positions, times, out):
    """Velocities ``out[i, j]`` (m/s) at ``positions[i]`` and ``times[j]`` (compiled loop)."""
    v = np.empty(3)
    J = np.empty((3, 3))
    dvdt = np.empty(3)
    for i in range(positions.shape[0]):
        for j in range(times.shape[0]):
            mapped_current_into(g, positions[i], times[j], v, J, dvdt)
            out[i, j, 0], out[i, j, 1], out[i, j, 2] = v[0], v[1], v[2]


# ---------------------------------------------------------------------- the field
@dataclass(frozen=True, eq=False)
class MappedGridCurrent(NodeField):
    """A current field read from a file and interpolated in the file's own coordinates.

    Varies in space and time, may have vorticity and a vertical component (none of the
    paper's assumptions holds). ``velocity``, ``gradient`` and ``time_derivative`` wrap the
    compiled :func:`mapped_current`; the plant calls :func:`mapped_current_into` directly.

    Parameters
    ----------
    arrays : MappedGridArrays
    frame : TangentPlane
        The mission origin on the globe.
    start_time : numpy.datetime64 or None
        The mission's ``t = 0`` (UTC); None for a steady file.
    source : str
        The file's name in messages.
    info : dict
        Provenance for ``describe()`` (variables, units, grid, file extents); JSON-able.
    convention_360 : bool
        The file's longitudes are 0..360 (messages use its convention).
    axis_names : (str, str)
        The roles of the axes ``a`` and ``b`` in messages (``latitude``, ``y`` ...).
    axis_units : (str, str)
        Their units in messages (``deg N``, ``m``).
    axis_offsets : (float, float)
        The file's coordinates of the origin: the arrays hold ``a`` and ``b`` less these.
    label : callable or None
        ``label(k, *values)``: file coordinates of axis ``k`` as messages show them.
    node_xy_m : numpy.ndarray or None
        ``(na, nb, 2)`` north and east (m) of the loaded nodes in the mission frame (for
        figures: the structures among them).
    """

    arrays: MappedGridArrays
    frame: TangentPlane
    start_time: np.datetime64 | None = None
    source: str = "grid"
    info: dict | None = None
    convention_360: bool = False
    axis_names: tuple = ("latitude", "longitude")
    axis_units: tuple = ("deg N", "deg E")
    axis_offsets: tuple = (0.0, 0.0)
    label: object = None
    node_xy_m: np.ndarray | None = None
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "netcdf"
    is_constant: ClassVar[bool] = False

    def _evaluate(self, position, t):
        return mapped_current(self.arrays, position, t)

    def _make_sampler(self):
        """:func:`mapped_current_into` on :attr:`arrays`."""
        return mapped_sampler(self.arrays)

    def sample(self, positions, times) -> np.ndarray:
        """Velocities ``(P, T, 3)`` (m/s) at every position ``(P, 3)`` and time ``(T,)``."""
        p = np.ascontiguousarray(positions, dtype=float).reshape(-1, 3)
        t = np.ascontiguousarray(times, dtype=float).reshape(-1)
        out = np.empty((len(p), len(t), 3))
        mapped_current_many(self.arrays, p, t, out)
        return out

    def check_covers(self, bbox_ned_m, duration_s: float | None, margin_m: float = 0.0,
                     source: str | None = None) -> None:
        """Raise :class:`InputError` unless the loaded grid covers the box (m, NED, grown by
        ``margin_m``) and the time ``0 .. duration_s`` (s; None skips the time check)."""
        check_mapped_covers(self.arrays, self.frame, self.start_time, bbox_ned_m, duration_s,
                            margin_m, self.source if source is None else source,
                            self.axis_names, self.axis_units, self.axis_offsets, self.label)

    def fastest(self) -> tuple[float, str, str] | None:
        """The largest speed ``|V|`` (m/s) among the loaded nodes: ``(speed, variable,
        where)`` (see :meth:`auvpf.currents.GriddedCurrent.fastest`); None if all NaN."""
        g = self.arrays
        found = fastest_node(g.velocity_mps, self.info)
        if found is None:
            return None
        (it, ik, ia, ib), speed, variable = found
        a, b = g.a_axis[ia] + self.axis_offsets[0], g.b_axis[ib] + self.axis_offsets[1]
        if self.label is not None:
            a, b = self.label(0, a)[0], self.label(1, b)[0]
        where = (f"{self.axis_names[0]} {a:.6g} {self.axis_units[0]}, "
                 f"{self.axis_names[1]} {b:.6g} {self.axis_units[1]}, "
                 f"{g.level_depth_m[it, ik, ia, ib]:.6g} m")
        if self.start_time is not None:
            when = self.start_time + np.timedelta64(int(round(g.t_s[it] * 1e9)), "ns")
            where += f", {_iso(when)}"
        return speed, variable, where

    def describe(self) -> dict:
        """Provenance (``summary.json``): the file, origin, start time, the loaded grid and
        the file's variables, units, grid and extents (not a spec to rebuild the field)."""
        g = self.arrays
        out = {"kind": self.kind, "path": self.source,
               "origin_deg": [self.frame.lat_deg, self.frame.lon_deg],
               "start_time": None if self.start_time is None else _iso(self.start_time),
               "grid_points": {"time": len(g.t_s), "level": int(g.level_depth_m.shape[1]),
                               self.axis_names[0]: len(g.a_axis),
                               self.axis_names[1]: len(g.b_axis)},
               "lattice_step_m": g.lattice_step_m,
               "loaded_time_s": [float(g.t_s[0]), float(g.t_s[-1])]}
        if self.info:
            out.update(self.info)
        return out


def check_mapped_covers(g: MappedGridArrays, frame, start_time, bbox_ned_m, duration_s,
                        margin_m, source, axis_names=("a", "b"), axis_units=("", ""),
                        offsets=(0.0, 0.0), label=None) -> None:
    """Raise :class:`InputError` unless the grid ``g`` covers the mission's box and time.

    The box grown by ``margin_m`` must lie within the lattice (built at load for the
    mission) and the file coordinates of the lattice's nodes over it within the file's axes;
    the message names the axis and both extents in the file's coordinates (``offsets`` added
    back, shown by ``label(k, *values)``). A column shallower than the mission is the sea
    floor, not a gap: the run ends there. The time ``0 .. duration_s`` must lie within ``t_s``.
    """
    from .grid import check_axes_cover

    if bbox_ned_m is not None:
        lo, hi = as_bbox(bbox_ned_m, source)
        lo, hi = lo - margin_m, hi + margin_m
        nx, ny = g.lattice_ab.shape[:2]
        h = g.lattice_step_m
        x1, y1 = g.lattice_x0_m + (nx - 1) * h, g.lattice_y0_m + (ny - 1) * h
        tol = 1e-6
        if not (g.lattice_x0_m <= lo[0] + tol and hi[0] <= x1 + tol
                and g.lattice_y0_m <= lo[1] + tol and hi[1] <= y1 + tol):
            north = not (g.lattice_x0_m <= lo[0] + tol and hi[0] <= x1 + tol)
            raise InputError(source, axis_names[0 if north else 1],
                             f"the mission spans {lo[0]:.1f}..{hi[0]:.1f}"
                                                   f" m north and {lo[1]:.1f}..{hi[1]:.1f} m "
                                                   f"east (margin {margin_m:g} m included) "
                                                   f"but the field was loaded for "
                                                   f"{g.lattice_x0_m:.1f}..{x1:.1f} m north "
                                                   f"and {g.lattice_y0_m:.1f}..{y1:.1f} m east")
        i0 = max(int(math.floor((lo[0] - g.lattice_x0_m) / h + 1e-9)), 0)
        i1 = min(int(math.ceil((hi[0] - g.lattice_x0_m) / h - 1e-9)), nx - 1)
        j0 = max(int(math.floor((lo[1] - g.lattice_y0_m) / h + 1e-9)), 0)
        j1 = min(int(math.ceil((hi[1] - g.lattice_y0_m) / h - 1e-9)), ny - 1)
        ab = g.lattice_ab[i0:i1 + 1, j0:j1 + 1]
        for k, axis in ((0, g.a_axis), (1, g.b_axis)):
            values = ab[..., k]
            slack = 1e-9 * max(1.0, float(np.max(np.abs(axis))))
            if np.all(np.isfinite(values)) and axis[0] - slack <= values.min() and \
                    values.max() <= axis[-1] + slack:
                continue
            span = (float(np.nanmin(values)) + offsets[k], float(np.nanmax(values)) + offsets[k])
            grid = (float(axis[0]) + offsets[k], float(axis[-1]) + offsets[k])
            if label is not None:
                span, grid = label(k, *span), label(k, *grid)
            raise InputError(source, axis_names[k], f"the mission spans {span[0]:.6f}.."
                                                    f"{span[1]:.6f} {axis_units[k]} but the "
                                                    f"file covers {grid[0]:.6f}.."
                                                    f"{grid[1]:.6f} {axis_units[k]} (margin "
                                                    f"{margin_m:g} m included)")
    if duration_s is not None:
        check_axes_cover(np.zeros(2), np.zeros(2), np.zeros(1), g.t_s, frame, start_time, None,
                         duration_s, margin_m, source)
