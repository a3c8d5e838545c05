"""Ocean current fields: the plant and the controller ask for the earth-frame current.

A current field (:class:`CurrentField`) gives ``velocity(position, t)`` -- the current
``[V_c^x, V_c^y, V_c^z]`` (m/s, NED) at ``position`` (m, NED, mission frame) and time ``t``
(s since the mission start) --, its spatial Jacobian ``gradient(position, t)`` (``dV_i/dx_j``,
1/s), its partial time derivative ``time_derivative(position, t)`` (m/s^2), ``describe()``
(JSON-able) and ``is_constant`` (True only when the same everywhere and always).

The paper assumes a constant, irrotational, horizontal current (its assumptions i-ii), for
which eq. 1 in relative velocities is exact: :class:`ConstantCurrent`. The other fields break
some of these assumptions (each docstring says which):

* :mod:`.analytic` -- :class:`TidalCurrent`, :class:`ShearCurrent`, :class:`CylinderFlow`,
  :class:`GaussMarkovCurrent`, :class:`SumCurrent`;
* :mod:`.channel` -- :class:`ChannelTideCurrent`, a tide along a channel of varying width;
* :mod:`.grid` -- :class:`GriddedCurrent`, its arrays :class:`GridArrays` and the compiled
  kernels :func:`grid_current` and :func:`grid_current_into` (in place);
* :mod:`.netcdf` -- CF-convention NetCDF reader and a sample writer (need xarray, netCDF4);
* :mod:`.files` -- YAML specs by ``kind`` and :func:`load_current_field`;
* :mod:`.form` and :mod:`.sampler` -- every field's compiled form
  (``field.sampler(until_s)``, a :class:`FieldSampler`, sums included) and the compiled
  ``sample(p, t) -> (V, grad V, dV/dt)``: what the plant integrates, whatever the kind
  (:func:`field_sampler`).

Checks against a mission and a vehicle: :func:`check_origin` (the mission frame can sit
there), :func:`check_covers` (a grid covers the mission's box and time limit) and
:func:`check_speed` (no current the vehicle cannot stem).
"""

import math

import numpy as np

from ..inputs import InputError
from ._common import errors_from
from .analytic import (
    ConstantCurrent,
    CurrentField,
    CylinderFlow,
    GaussMarkovCurrent,
    ShearCurrent,
    SumCurrent,
    TidalConstituent,
    TidalCurrent,
    parse_current,
)
from .channel import ChannelTideCurrent
from .files import field_files, field_from_spec, load_current_field
from .form import FieldSampler, field_sampler
from .grid import (
    GridArrays,
    GriddedCurrent,
    TangentPlane,
    bbox_of,
    grid_current,
    grid_current_into,
    make_grid_arrays,
)
from .mapped import MappedGridArrays, MappedGridCurrent

#: Margin (m) beyond a mission's waypoints (plus its acceptance radius) that a current field
#: must cover: room for the vehicle's overshoot at the turns.
FIELD_MARGIN_M = 10.0


def load_current_for_mission(path, waypoints, acceptance_radius_m: float,
                             duration_s: float | None, *, origin=None, start_time=None,
                             expected_s=None):
    """Load a current-field file for one mission, as ``auvpf run`` and ``auvpf sweep`` do.

    A gridded file is read only in the mission's box (the waypoints' bounding box widened by
    :data:`FIELD_MARGIN_M` plus ``acceptance_radius_m``) over ``duration_s``, and is checked
    to cover it (:func:`check_covers`) and to hold no node faster than any ocean current
    (:func:`check_plausible`).

    Parameters
    ----------
    path : str or os.PathLike
        A YAML spec or a NetCDF grid (:func:`load_current_field`).
    waypoints : array_like (n, 3)
        The mission's waypoints (m, NED).
    acceptance_radius_m : float
        The mission's acceptance radius (m).
    duration_s : float or None
        The run's time limit (s): the time window read; None: the whole time axis.
    origin : (float, float) or None
        Latitude and longitude (deg) of the mission frame's origin.
    start_time : str, datetime or None
        The mission's start in the field's time.
    expected_s : callable or None
        ``expected_s(field) -> s``: how long the mission is expected to take in this field
        (``auvpf run``: :func:`auvpf.planning.expected_mission_time`, eq. 9 along the path
        with a margin). Given, the file must cover ``0 .. min(expected, duration_s)`` rather
        than the whole time limit: a run that outlives the file ends
        ``outside_current_field``. None: it must cover ``duration_s``.

    Raises
    ------
    InputError
        The file is not valid, needs an origin, or does not cover the mission.
    """
    import numpy as np

    wps = np.asarray(waypoints, dtype=float)
    bbox = np.array([wps.min(axis=0), wps.max(axis=0)])
    margin = FIELD_MARGIN_M + float(acceptance_radius_m)
    field = load_current_field(path, origin=origin, start_time=start_time, bbox_ned_m=bbox,
                               duration_s=duration_s, margin_m=margin,
                               check_time=expected_s is None)
    if expected_s is None:
        check_covers(field, bbox, duration_s, margin)
    else:
        check_covers(field, bbox, None, margin)
        check_plausible(field)
        needed = float(expected_s(field))
        if duration_s is not None:
            needed = min(needed, float(duration_s))
        try:
            check_covers(field, bbox, needed, margin)
        except InputError as exc:
            if exc.field != "time":
                raise
            raise InputError(exc.source, exc.field, f"{exc.message}; the mission is expected "
                                                    f"to take {needed:.0f} s (eq. 9's "
                                                    f"setpoints along the path, with a "
                                                    f"margin)") from None
    check_plausible(field)
    return field


def check_covers(field, bbox_ned_m, duration_s, margin_m: float = 0.0, source=None) -> None:
    """Check that every gridded part of ``field`` covers the mission (see
    :meth:`GriddedCurrent.check_covers`); analytic fields cover everything."""
    if isinstance(field, SumCurrent):
        for part in field.fields:
            check_covers(part, bbox_ned_m, duration_s, margin_m, source)
    elif callable(getattr(field, "check_covers", None)):
        field.check_covers(bbox_ned_m, duration_s, margin_m, source)


#: Fastest current a gridded field may hold (m/s): about the fastest tidal currents known,
#: some 20 knots in the Saltstraumen and Moskstraumen straits (Norway). A faster node is bad
#: data, not an ocean.
MAX_PLAUSIBLE_CURRENT_MPS = 10.0


def check_speed(field, top_speed_mps: float, limit: str, source: str | None = None) -> None:
    """Refuse a current at least as fast as ``top_speed_mps`` (the one home of this rule).

    A vehicle cannot make headway against a uniform current at least as fast as its top
    steady relative speed (``--current``'s rule, :func:`auvpf.cli.check_current_speed`):
    checked for a constant field or a sum of them (its speed ``|V|``), and for each constant
    part of any other sum. A gridded field is checked against
    :data:`MAX_PLAUSIBLE_CURRENT_MPS` instead, at every node the run loaded (the largest,
    with the variable and the node): a forecast may hold nodes faster than the vehicle near
    a mission that never meets them (the loaded box reaches the grid cells around the
    mission, kilometres away on a coarse grid), but no ocean current runs faster than that
    bound, so a faster node is bad data (a wrong unit, a fill value). The other analytic
    fields are not checked.

    Parameters
    ----------
    field : CurrentField
    top_speed_mps : float
        The vehicle's top steady relative speed (m/s).
    limit : str
        The limit in the message (``"2 T_max / X_u = 1.048 m/s of v.yaml"``).
    source : str or None
        The input blamed for a constant field (``--current``); a gridded field names its file.

    Raises
    ------
    InputError
        The field reaches ``top_speed_mps`` (or is not finite).
    """
    def refuse(where_source, field_name, speed, at=""):
        raise InputError(where_source, field_name,
                         f"current speed {speed:.4g} m/s{at} is not below the vehicle's "
                         f"maximum steady relative speed {limit}")

    if getattr(field, "is_constant", False):  # a constant field, or a sum of them
        v = np.asarray(field.velocity(np.zeros(3), 0.0), dtype=float)
        speed = math.hypot(*(float(c) for c in v))  # ConstantCurrent.speed's for vz = 0
        if not speed < top_speed_mps:
            refuse(source or "current", "speed", speed)
    elif isinstance(field, SumCurrent):
        for part in field.fields:
            check_speed(part, top_speed_mps, limit, source)
    elif isinstance(field, GriddedCurrent | MappedGridCurrent):
        check_plausible(field)


def check_plausible(field) -> None:
    """Refuse a gridded field (or a sum holding one) with a loaded node faster than
    :data:`MAX_PLAUSIBLE_CURRENT_MPS`, naming the file, the variable and the node.

    Raises
    ------
    InputError
        A node is faster than any ocean current (bad data: a wrong unit, a fill value).
    """
    if isinstance(field, SumCurrent):
        for part in field.fields:
            check_plausible(part)
    elif isinstance(field, GriddedCurrent | MappedGridCurrent):
        fastest = field.fastest()
        if fastest is not None and not fastest[0] <= MAX_PLAUSIBLE_CURRENT_MPS:
            raise InputError(field.source, fastest[1],
                             f"current speed {fastest[0]:.4g} m/s (at {fastest[2]}) is not a "
                             f"plausible ocean current (the fastest tidal races run at about "
                             f"{MAX_PLAUSIBLE_CURRENT_MPS:g} m/s); check the file's units")


def check_origin(origin, source: str, field: str = "") -> None:
    """Refuse an origin ``(lat, lon)`` (deg) that the mission frame's tangent plane cannot
    use (:class:`TangentPlane`: ``|latitude| < 89.9``), naming where it was given (``source``
    and ``field``), not the file it is used with."""
    with errors_from(source, f"{field}." if field else ""):
        TangentPlane(*origin)


def open_netcdf_current(*args, **kwargs):
    """:func:`auvpf.currents.netcdf.open_netcdf_current` (imports xarray on first use)."""
    from .netcdf import open_netcdf_current as _open

    return _open(*args, **kwargs)


def write_sample_netcdf(*args, **kwargs):
    """:func:`auvpf.currents.netcdf.write_sample_netcdf` (imports xarray on first use)."""
    from .netcdf import write_sample_netcdf as _write

    return _write(*args, **kwargs)


__all__ = [
    "ChannelTideCurrent", "ConstantCurrent", "CurrentField", "CylinderFlow", "FIELD_MARGIN_M",
    "FieldSampler", "field_sampler",
    "GaussMarkovCurrent", "GridArrays", "GriddedCurrent", "MAX_PLAUSIBLE_CURRENT_MPS",
    "MappedGridArrays", "MappedGridCurrent", "ShearCurrent", "SumCurrent",
    "TangentPlane", "TidalConstituent", "TidalCurrent", "bbox_of", "check_covers", "check_origin",
    "check_plausible", "check_speed", "field_files", "field_from_spec", "grid_current",
    "grid_current_into", "load_current_field", "load_current_for_mission", "make_grid_arrays",
    "open_netcdf_current", "parse_current", "write_sample_netcdf",
]
