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
* :mod:`.grid` -- :class:`GriddedCurrent`, its arrays :class:`GridArrays` and the compiled
  kernels :func:`grid_current` and :func:`grid_current_into` (in place);
* :mod:`.netcdf` -- CF-convention NetCDF reader and a sample writer (need xarray, netCDF4);
* :mod:`.files` -- YAML specs by ``kind`` and :func:`load_current_field`.
"""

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
from .files import field_files, field_from_spec, load_current_field
from .grid import (
    GridArrays,
    GriddedCurrent,
    TangentPlane,
    bbox_of,
    grid_current,
    grid_current_into,
    make_grid_arrays,
)

#: Margin (m) beyond a mission's waypoints (plus its acceptance radius) that a current field
#: must cover: room for the vehicle's overshoot at the turns.
FIELD_MARGIN_M = 10.0


def load_current_for_mission(path, waypoints, acceptance_radius_m: float, duration_s: float,
                             *, origin=None, start_time=None):
    """Load a current-field file for one mission, as ``auvpf run`` and ``auvpf sweep`` do.

    A gridded file is read only in the mission's box (the waypoints' bounding box widened by
    :data:`FIELD_MARGIN_M` plus ``acceptance_radius_m``) over ``duration_s``, and is checked
    to cover it (:func:`check_covers`).

    Parameters
    ----------
    path : str or os.PathLike
        A YAML spec or a NetCDF grid (:func:`load_current_field`).
    waypoints : array_like (n, 3)
        The mission's waypoints (m, NED).
    acceptance_radius_m : float
        The mission's acceptance radius (m).
    duration_s : float
        The run's time limit (s).
    origin : (float, float) or None
        Latitude and longitude (deg) of the mission frame's origin.
    start_time : str, datetime or None
        The mission's start in the field's time.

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
                               duration_s=duration_s, margin_m=margin)
    check_covers(field, bbox, duration_s, margin)
    return field


def check_covers(field, bbox_ned_m, duration_s, margin_m: float = 0.0, source=None) -> None:
    """Check that every gridded part of ``field`` covers the mission (see
    :meth:`GriddedCurrent.check_covers`); analytic fields cover everything."""
    if isinstance(field, SumCurrent):
        for part in field.fields:
            check_covers(part, bbox_ned_m, duration_s, margin_m, source)
    elif callable(getattr(field, "check_covers", None)):
        field.check_covers(bbox_ned_m, duration_s, margin_m, source)


def open_netcdf_current(*args, **kwargs):
    """:func:`auvpf.currents.netcdf.open_netcdf_current` (imports xarray on first use)."""
    from .netcdf import open_netcdf_current as _open

    return _open(*args, **kwargs)


def write_sample_netcdf(*args, **kwargs):
    """:func:`auvpf.currents.netcdf.write_sample_netcdf` (imports xarray on first use)."""
    from .netcdf import write_sample_netcdf as _write

    return _write(*args, **kwargs)


__all__ = [
    "FIELD_MARGIN_M", "load_current_for_mission",
    "ConstantCurrent", "CurrentField", "CylinderFlow", "GaussMarkovCurrent", "GridArrays",
    "GriddedCurrent", "ShearCurrent", "SumCurrent", "TangentPlane", "TidalConstituent",
    "TidalCurrent", "bbox_of", "check_covers", "field_files", "field_from_spec", "grid_current",
    "grid_current_into", "load_current_field", "make_grid_arrays", "open_netcdf_current",
    "parse_current", "write_sample_netcdf",
]
