"""Missions: waypoints, the switching rule and the paper's two missions (Sec. IV-B, eq. 14)."""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml
from numba import njit

from .inputs import (
    MAX_MISSION_FILE_BYTES,
    MAX_NAME_LENGTH,
    InputError,
    as_finite_float,
    check_keys,
    check_name,
    check_path_text,
    describe,
    load_yaml_text,
    parse_finite_float,
    path_error,
    printable,
    read_input_text,
)

#: Keys of a YAML mission file.
MISSION_KEYS = frozenset({"name", "waypoints", "acceptance_radius_m", "lookahead_m", "origin"})
#: Most waypoints a mission may have (1,000 are fine).
MAX_WAYPOINTS = 100_000
#: Largest waypoint coordinate (m) accepted: 1,000 km from the origin in any axis.
MAX_COORDINATE_M = 1e6


@dataclass(frozen=True)
class Mission:
    """A path of straight lines between waypoints ``WP_0 ... WP_Nw`` (NED, m).

    ``WP_0`` is the vehicle's initial location. The vehicle starts at rest at ``WP_0``
    heading towards ``WP_1``; the target switches to the next waypoint when the vehicle is
    within ``acceptance_radius_m`` (3D distance) of the current target.

    Parameters
    ----------
    waypoints : numpy.ndarray
        ``(N_w + 1, 3)`` array of ``[x, y, z]`` (m).
    acceptance_radius_m : float
        Course-transition distance (m); the paper uses 2 m.
    lookahead_m : float
        LOS lookahead distance ``Delta_h = Delta_v`` (m) the mission is to be flown with; the
        paper uses 2 m. The controller's setting is the one that runs
        (:attr:`auvpf.controllers.ControllerSettings.lookahead_m`):
        :meth:`~auvpf.controllers.ControllerSettings.for_mission` takes it from here, and
        :func:`auvpf.simulation.simulate` refuses a controller whose lookahead differs.
    name : str
    source : str
        Where the mission came from: a file path, ``"built-in"`` or ``""`` (the API).
    origin : (float, float) or None
        Latitude and longitude (deg, WGS-84) of the mission frame's origin on the globe, where
        a gridded current field (ocean-model output) needs it; ``None``: not placed.
    """

    waypoints: np.ndarray
    acceptance_radius_m: float = 2.0
    lookahead_m: float = 2.0
    name: str = field(default="mission", compare=False)
    source: str = field(default="", compare=False)
    origin: tuple[float, float] | None = field(default=None, compare=False)

    def __post_init__(self):
        # the same checks as make_mission (which passes checked values, the fast path here)
        wp = _checked_waypoints(self.waypoints, "Mission")
        for key in ("acceptance_radius_m", "lookahead_m"):
            object.__setattr__(self, key, _distance(getattr(self, key), "Mission", key))
        check_name(self.name, "Mission")
        if not isinstance(self.source, str):
            raise InputError("Mission", "source", f"expected a string, got "
                                                  f"{describe(self.source)}")
        wp.setflags(write=False)
        object.__setattr__(self, "waypoints", wp)
        if self.origin is not None:
            object.__setattr__(self, "origin", parse_origin(self.origin, "Mission", "origin"))

    @property
    def n_segments(self) -> int:
        """Number of segments ``N_w``."""
        return len(self.waypoints) - 1

    @property
    def path_length(self) -> float:
        """Total 3D path length (m)."""
        return float(np.sum(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)))

    def initial_heading(self) -> float:
        """Yaw (rad) from ``WP_0`` towards the first waypoint with a horizontal offset."""
        for wp in self.waypoints[1:]:
            d = wp[:2] - self.waypoints[0, :2]
            if math.hypot(d[0], d[1]) > 1e-9:
                return math.atan2(d[1], d[0])
        return 0.0


def advance_target(position: np.ndarray, waypoints: np.ndarray, target: int, radius: float,
                   advance_when_passed: bool = True) -> tuple[int, int, int]:
    """The course-transition rule: the target after the vehicle's move to ``position``.

    The target ``WP_i`` is *reached* when the vehicle is within ``radius`` (m, 3D) of it (the
    paper's rule). With ``advance_when_passed`` it is also given up as *missed* when the
    vehicle has passed the plane through ``WP_i`` normal to the segment
    ``WP_{i-1} -> WP_i`` without coming within the radius: otherwise a vehicle that overshoots
    orbits the waypoint for ever. A zero-length segment (repeated waypoint) is reached at once.
    Several waypoints can be passed in one call.

    Returns
    -------
    target : int
        The new target index (``len(waypoints)`` when the mission is over).
    reached, missed : int
        How many waypoints were reached and missed in this call.
    """
    return _advance_target(np.asarray(position, dtype=float), waypoints, int(target),
                           float(radius), bool(advance_when_passed))


@njit(cache=True)
def _advance_target(position, waypoints, target, radius, advance_when_passed):
    """Compiled body of :func:`advance_target` (it runs every control step)."""
    reached = 0
    missed = 0
    n = waypoints.shape[0]
    while target < n:
        dd = 0.0
        dseg = 0.0
        seg2 = 0.0
        for k in range(3):
            d = position[k] - waypoints[target, k]
            seg = waypoints[target, k] - waypoints[target - 1, k]
            dd += d * d
            dseg += d * seg
            seg2 += seg * seg
        if dd < radius * radius:
            reached += 1
        elif seg2 == 0.0:
            reached += 1
        elif advance_when_passed and dseg > 0.0:
            missed += 1
        else:
            break
        target += 1
    return target, reached, missed


def default_max_time(mission: Mission) -> float:
    """Default time limit of a run (s): the path at 0.05 m/s plus 600 s."""
    return mission.path_length / 0.05 + 600.0


def mission_from_mapping(data, source: str = "mission") -> Mission:
    """Build and validate a :class:`Mission` from ``{waypoints: [[x, y, z], ...], ...}``.

    Parameters
    ----------
    data : Mapping
        Keys :data:`MISSION_KEYS`: ``waypoints`` (required; a list of ``[x, y, z]`` in m,
        NED), ``acceptance_radius_m`` and ``lookahead_m`` (m, > 0; default 2 m) and ``name``
        (default: the stem of ``source``, control characters escaped).
    source : str
        Name of the input (file path) for error messages.

    Raises
    ------
    InputError
        Not a mapping, an unknown or missing key, or a value :func:`make_mission` rejects.
    """
    if not isinstance(data, Mapping):
        got = "an empty document" if data is None else \
            f"a {type(data).__name__} ({describe(data)})"
        raise InputError(source, "", f"expected a mapping with a 'waypoints' list, got {got}")
    check_keys(data, MISSION_KEYS, source)
    if "waypoints" not in data:
        raise InputError(source, "waypoints", "missing; expected a list of [x, y, z] (m)")
    wps = data["waypoints"]
    if not isinstance(wps, list | tuple):
        raise InputError(source, "waypoints",
                         f"expected a list of [x, y, z] waypoints (m), got {describe(wps)}")
    kwargs = {key: data[key] for key in ("acceptance_radius_m", "lookahead_m") if key in data}
    name = data.get("name", _default_name(source))
    mission = make_mission(wps, source=source, name=name, **kwargs)
    if "origin" in data:
        mission = replace(mission, origin=parse_origin(data["origin"], source, "origin"))
    return mission


def parse_origin(value, source: str, field: str = "origin") -> tuple[float, float]:
    """``[lat, lon]`` (deg): latitude in [-90, 90], longitude in [-180, 360).

    ``value`` is a sequence of two numbers, or the text ``"LAT,LON"`` (the CLI's ``--origin``).
    """
    if isinstance(value, str):
        parts = [p.strip() for p in value.split(",")]
        if len(parts) != 2:
            raise InputError(source, field, f"expected LAT,LON in degrees, got {describe(value)}")
        lat, lon = (parse_finite_float(p, source, f"{field}: {name}")
                    for p, name in zip(parts, ("LAT", "LON"), strict=True))
    else:
        if isinstance(value, str | bytes | Mapping) or not hasattr(value, "__len__") \
                or len(value) != 2:
            raise InputError(source, field, f"expected [lat, lon] in degrees, got "
                                            f"{describe(value)}")
        lat = as_finite_float(value[0], source, f"{field}[0]")
        lon = as_finite_float(value[1], source, f"{field}[1]")
    if not -90.0 <= lat <= 90.0:
        raise InputError(source, field, f"latitude {lat:g} deg is outside [-90, 90]")
    if not -180.0 <= lon < 360.0:
        raise InputError(source, field, f"longitude {lon:g} deg is outside [-180, 360)")
    return (lat, lon)


def _coordinate(value, source: str, field: str) -> float:
    """A waypoint coordinate: a finite number of metres within :data:`MAX_COORDINATE_M`."""
    out = as_finite_float(value, source, field)
    if abs(out) > MAX_COORDINATE_M:
        raise InputError(source, field, f"expected a coordinate within +-{MAX_COORDINATE_M:g} m "
                                        f"of the origin, got {describe(value)}")
    return out


def _distance(value, source: str, field: str) -> float:
    """``acceptance_radius_m``, ``lookahead_m``: a finite number of metres > 0."""
    distance = as_finite_float(value, source, field)
    if distance <= 0.0:
        raise InputError(source, field, f"expected a distance > 0 (m), got {describe(value)}")
    return distance


def _too_many_waypoints(source: str, count: int | None) -> InputError:
    """The error for a mission of ``count`` (None: more than the limit) waypoints."""
    got = f"more than {MAX_WAYPOINTS}" if count is None else str(count)
    return InputError(source, "waypoints", f"got {got} waypoints; expected at most "
                                           f"{MAX_WAYPOINTS} (split the mission)")


def _checked_waypoints(waypoints, source: str) -> np.ndarray:
    """The checks of :func:`make_mission` on ``waypoints``; a new ``(n, 3)`` float array.

    A numeric NumPy array is checked with whole-array operations; anything else point by
    point, so that the error names the first bad coordinate ``waypoints[i][j]``.
    """
    if isinstance(waypoints, np.ndarray) and waypoints.dtype.kind in "fiu":
        wp = np.array(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 3:
            raise InputError(source, "waypoints",
                             f"expected an (n, 3) array of [x, y, z] (m), got shape {wp.shape}")
        if len(wp) > MAX_WAYPOINTS:
            raise _too_many_waypoints(source, len(wp))
        bad = np.argwhere(~(np.abs(wp) <= MAX_COORDINATE_M))  # NaN compares False
        if len(bad):
            i, j = (int(k) for k in bad[0])
            _coordinate(float(wp[i, j]), source, f"waypoints[{i}][{j}]")
    else:
        if isinstance(waypoints, str | bytes | Mapping) or not hasattr(waypoints, "__iter__"):
            raise InputError(source, "waypoints", f"expected a list of [x, y, z] waypoints "
                                                  f"(m), got {describe(waypoints)}")
        if not hasattr(waypoints, "__len__"):
            waypoints = list(itertools.islice(waypoints, MAX_WAYPOINTS + 1))
        if len(waypoints) > MAX_WAYPOINTS:
            raise _too_many_waypoints(source, len(waypoints))
        rows = []
        for i, point in enumerate(waypoints):
            if isinstance(point, str | bytes | Mapping) or not hasattr(point, "__len__") \
                    or len(point) != 3:
                raise InputError(source, f"waypoints[{i}]",
                                 f"expected [x, y, z] (m), got {describe(point)}")
            rows.append([_coordinate(c, source, f"waypoints[{i}][{j}]")
                         for j, c in enumerate(point)])
        wp = np.array(rows, dtype=float).reshape(-1, 3)
    if len(wp) < 2:
        raise InputError(source, "waypoints",
                         f"need at least 2 waypoints (a start and a target), got {len(wp)}")
    above = np.flatnonzero(wp[:, 2] < 0.0)
    if len(above):
        i = int(above[0])
        raise InputError(source, f"waypoints[{i}][2]",
                         f"z = {wp[i, 2]:g} m is above the surface; z is the depth (NED, "
                         f"positive down) and must be >= 0")
    return wp


def make_mission(waypoints, source: str = "mission", name: str = "mission",
                 **kwargs) -> Mission:
    """Validate waypoints and settings and build a :class:`Mission` (the checked Python API).

    :class:`Mission` itself runs the same checks (with the source ``"Mission"``).

    Parameters
    ----------
    waypoints : (n, 3) array-like
        ``[x, y, z]`` (m, NED), 2 <= n <= :data:`MAX_WAYPOINTS`; every coordinate a number
        (not a boolean or a string), finite and within :data:`MAX_COORDINATE_M` of the origin;
        the depth ``z >= 0`` (a waypoint above the surface cannot be reached).
    source : str
        Name of the input for error messages.
    name : str
        Mission name, 1 to :data:`~auvpf.inputs.MAX_NAME_LENGTH` characters, without control
        characters (:func:`auvpf.inputs.check_name`).
    **kwargs
        ``acceptance_radius_m`` and ``lookahead_m`` (m): finite numbers > 0.

    Raises
    ------
    InputError
        Naming the field (``waypoints[i][j]``, ``acceptance_radius_m`` ...) and the value.
    """
    check_keys(kwargs, {"acceptance_radius_m", "lookahead_m"}, source)
    wp = _checked_waypoints(waypoints, source)
    settings = {key: _distance(value, source, key) for key, value in kwargs.items()}
    check_name(name, source)
    return Mission(wp, name=name, source=source, **settings)


def _default_name(source: str) -> str:
    """The name of a mission file without a ``name``: its stem, control characters escaped."""
    stem = printable(Path(source).stem)[:MAX_NAME_LENGTH]
    return stem if stem.strip() else "mission"


def _mission_from_csv(text: str, source: str) -> Mission:
    """A mission from CSV text: an ``x,y,z`` header, then one waypoint (m) per line."""
    reader = csv.reader(io.StringIO(text))
    header = None
    wps = []
    try:
        for row in reader:
            if not row or not any(c.strip() for c in row):
                continue  # blank lines are allowed anywhere
            line = f"line {reader.line_num}"
            if header is None:
                header = [h.strip().lower() for h in row]
                if header != ["x", "y", "z"]:
                    raise InputError(source, "header",
                                     f"expected 'x,y,z', got {describe(','.join(row))}")
                continue
            if len(row) != 3:
                raise InputError(source, line,
                                 f"expected 3 values x,y,z (m), got {len(row)}: "
                                 f"{describe(','.join(row))}")
            if len(wps) == MAX_WAYPOINTS:
                raise _too_many_waypoints(source, None)
            wps.append([_coordinate(parse_finite_float(cell.strip(), source, f"{line}: {axis}"),
                                    source, f"{line}: {axis}")
                        for axis, cell in zip("xyz", row, strict=True)])
    except csv.Error as exc:
        raise InputError(source, f"line {reader.line_num}", f"not valid CSV: {exc}") from None
    if header is None:
        raise InputError(source, "", "empty file; expected an x,y,z header and rows")
    return make_mission(np.array(wps, dtype=float).reshape(-1, 3), source=source,
                        name=_default_name(source))


def load_mission(path: Path | str) -> Mission:
    """Load a mission file: YAML (``waypoints: [[x, y, z], ...]``) or CSV (``x,y,z`` header).

    A file ending in ``.csv`` is read as CSV, any other as YAML. The file must be UTF-8 text
    of at most :data:`auvpf.inputs.MAX_MISSION_FILE_BYTES`; YAML duplicate keys are an error.

    Raises
    ------
    InputError
        Unreadable, binary, empty or too large file, invalid YAML or CSV, or invalid content
        (see :func:`mission_from_mapping`, :func:`make_mission`).
    """
    source = str(path)
    text = read_input_text(path, MAX_MISSION_FILE_BYTES, source)
    if not text.strip():
        raise InputError(source, "", "empty file; expected YAML with a 'waypoints' list or "
                                     "CSV with an x,y,z header")
    if Path(source).suffix.lower() == ".csv":
        return _mission_from_csv(text, source)
    return mission_from_mapping(load_yaml_text(text, source), source)


def lawnmower() -> Mission:
    """The paper's lawnmower-type mission (8 waypoints, Sec. IV-B)."""
    return Mission(np.array([(0, 0, 0), (30, 0, 10), (30, 10, 7), (0, 10, 1), (0, 20, 2),
                             (30, 20, 6), (30, 30, 5), (0, 30, 3)], dtype=float),
                   name="lawnmower", source="built-in")


def inspection() -> Mission:
    """The paper's spar-inspection mission, eq. (14): 13 waypoints on a rising circle.

    ``WP_i = (7 cos(pi (2i + 9) / 6) + 7, 7 sin(pi (2i + 9) / 6) + 7, 2 i)`` m, i = 0..12.
    """
    i = np.arange(13, dtype=float)
    ang = math.pi * (2.0 * i + 9.0) / 6.0
    wp = np.column_stack((7.0 * np.cos(ang) + 7.0, 7.0 * np.sin(ang) + 7.0, 2.0 * i))
    return Mission(wp, name="inspection", source="built-in")


BUILTIN_MISSIONS = {"lawnmower": lawnmower, "inspection": inspection}


def get_mission(name_or_path: str) -> Mission:
    """A built-in mission by name, or a mission file (the built-in wins: for programs such as
    the Table I runner; a user's argument goes through :func:`resolve_mission`)."""
    if name_or_path in BUILTIN_MISSIONS:
        return BUILTIN_MISSIONS[name_or_path]()
    return load_mission(name_or_path)


def resolve_mission(text, source: str = "--mission") -> Mission:
    """The mission a user's argument names: a built-in mission or a mission file.

    ``lawnmower`` and ``inspection`` (:data:`BUILTIN_MISSIONS`) are the built-in missions,
    anything else is a file path. A bare built-in name while a file (or folder, or link) of
    that name exists in the working folder is ambiguous and an error: write ``./lawnmower``
    (any path with a folder part) for the file, or rename the file for the built-in.

    Raises
    ------
    InputError
        From ``source``: not a file name, ambiguous, neither a built-in name nor an existing
        file, a symbolic-link loop or a broken link. From the file: see :func:`load_mission`.
    """
    text = check_path_text(text, source)
    if text in BUILTIN_MISSIONS:
        if os.path.lexists(text):
            raise InputError(source, "", f"{text!r} is both a built-in mission and a file "
                                         f"in the working folder; write "
                                         f"{os.path.join('.', text)!r} for the file, or rename "
                                         f"the file to use the built-in mission")
        return BUILTIN_MISSIONS[text]()
    try:
        os.stat(text)
    except FileNotFoundError as exc:
        if os.path.islink(text):
            raise path_error(text, source, exc) from None
        raise InputError(source, "", f"{text!r} is neither a built-in mission "
                                     f"({', '.join(BUILTIN_MISSIONS)}) nor an existing "
                                     f"file") from None
    except (OSError, ValueError) as exc:
        raise path_error(text, source, exc) from None
    return load_mission(text)


def dump_mission_yaml(mission: Mission) -> str:
    """The mission as YAML text that :func:`load_mission` reads back."""
    data = {"name": mission.name, "waypoints": mission.waypoints.tolist(),
            "acceptance_radius_m": mission.acceptance_radius_m,
            "lookahead_m": mission.lookahead_m}
    if mission.origin is not None:
        data["origin"] = list(mission.origin)
    return yaml.safe_dump(data, sort_keys=False)
