"""Missions: waypoints, the switching rule and the paper's two missions (Sec. IV-B, eq. 14)."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .errors import InputError, as_finite_float, check_keys

MISSION_KEYS = frozenset({"name", "waypoints", "acceptance_radius_m", "lookahead_m"})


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
        LOS lookahead distance ``Delta_h = Delta_v`` (m); the paper uses 2 m.
    name : str
    """

    waypoints: np.ndarray
    acceptance_radius_m: float = 2.0
    lookahead_m: float = 2.0
    name: str = field(default="mission", compare=False)

    def __post_init__(self):
        wp = np.array(self.waypoints, dtype=float)
        wp.setflags(write=False)
        object.__setattr__(self, "waypoints", wp)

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


def mission_from_mapping(data, source: str = "mission") -> Mission:
    """Build and validate a :class:`Mission` from ``{waypoints: [[x, y, z], ...], ...}``."""
    if not isinstance(data, Mapping):
        raise InputError(source, "", "expected a mapping with a 'waypoints' list")
    check_keys(data, MISSION_KEYS, source)
    if "waypoints" not in data:
        raise InputError(source, "waypoints", "missing")
    wps = data["waypoints"]
    if not isinstance(wps, list | tuple):
        raise InputError(source, "waypoints", "expected a list of [x, y, z] triples")
    rows = []
    for i, wp in enumerate(wps):
        if not isinstance(wp, list | tuple) or len(wp) != 3:
            raise InputError(source, f"waypoints[{i}]", f"expected [x, y, z], got {wp!r}")
        rows.append([as_finite_float(c, source, f"waypoints[{i}][{j}]") for j, c in enumerate(wp)])
    kwargs = {}
    for key in ("acceptance_radius_m", "lookahead_m"):
        if key in data:
            value = as_finite_float(data[key], source, key)
            if value <= 0.0:
                raise InputError(source, key, f"must be > 0, got {data[key]!r}")
            kwargs[key] = value
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise InputError(source, "name", f"expected a string, got {name!r}")
    return make_mission(rows, source=source, name=name, **kwargs)


def make_mission(waypoints, source: str = "mission", name: str = "mission",
                 **kwargs) -> Mission:
    """Validate waypoints (at least two, finite) and build a :class:`Mission`."""
    try:
        wp = np.array(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise InputError(source, "waypoints", "expected an (n, 3) array of numbers") from None
    if wp.ndim != 2 or wp.shape[1] != 3:
        raise InputError(source, "waypoints", f"expected an (n, 3) array, got shape {wp.shape}")
    if len(wp) < 2:
        raise InputError(source, "waypoints", f"need at least 2 waypoints, got {len(wp)}")
    if not np.all(np.isfinite(wp)):
        raise InputError(source, "waypoints", "all coordinates must be finite")
    for key in ("acceptance_radius_m", "lookahead_m"):
        if key in kwargs and not (math.isfinite(kwargs[key]) and kwargs[key] > 0.0):
            raise InputError(source, key, f"must be a finite number > 0, got {kwargs[key]!r}")
    return Mission(wp, name=name, **kwargs)


def _mission_from_csv(text: str, source: str) -> Mission:
    reader = csv.reader(io.StringIO(text))
    rows = [r for r in reader if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError(source, "", "empty file; expected an x,y,z header and rows")
    header = [h.strip().lower() for h in rows[0]]
    if header != ["x", "y", "z"]:
        raise InputError(source, "header", f"expected 'x,y,z', got {','.join(rows[0])!r}")
    wps = []
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) != 3:
            raise InputError(source, f"line {lineno}", f"expected 3 values, got {len(row)}")
        values = []
        for name, cell in zip("xyz", row, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise InputError(source, f"line {lineno}: {name}",
                                 f"expected a number, got {cell.strip()!r}") from None
            values.append(as_finite_float(value, source, f"line {lineno}: {name}"))
        wps.append(values)
    return make_mission(wps, source=source, name=Path(source).stem)


def load_mission(path: Path | str) -> Mission:
    """Load a mission file: YAML (``waypoints: [[x, y, z], ...]``) or CSV (``x,y,z`` header)."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(source, "", "file not found") from None
    except IsADirectoryError:
        raise InputError(source, "", "is a directory, expected a file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(source, "", f"cannot read: {exc}") from None
    if Path(path).suffix.lower() == ".csv":
        return _mission_from_csv(text, source)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        raise InputError(source, "", "not valid YAML") from None
    return mission_from_mapping(data, source)


def lawnmower() -> Mission:
    """The paper's lawnmower-type mission (8 waypoints, Sec. IV-B)."""
    return Mission(np.array([(0, 0, 0), (30, 0, 10), (30, 10, 7), (0, 10, 1), (0, 20, 2),
                             (30, 20, 6), (30, 30, 5), (0, 30, 3)], dtype=float),
                   name="lawnmower")


def inspection() -> Mission:
    """The paper's spar-inspection mission, eq. (14): 13 waypoints on a rising circle.

    ``WP_i = (7 cos(pi (2i + 9) / 6) + 7, 7 sin(pi (2i + 9) / 6) + 7, 2 i)`` m, i = 0..12.
    """
    i = np.arange(13, dtype=float)
    ang = math.pi * (2.0 * i + 9.0) / 6.0
    wp = np.column_stack((7.0 * np.cos(ang) + 7.0, 7.0 * np.sin(ang) + 7.0, 2.0 * i))
    return Mission(wp, name="inspection")


BUILTIN_MISSIONS = {"lawnmower": lawnmower, "inspection": inspection}


def get_mission(name_or_path: str) -> Mission:
    """A built-in mission by name, or a mission file."""
    if name_or_path in BUILTIN_MISSIONS:
        return BUILTIN_MISSIONS[name_or_path]()
    return load_mission(name_or_path)


def dump_mission_yaml(mission: Mission) -> str:
    """The mission as YAML text that :func:`load_mission` reads back."""
    return yaml.safe_dump({"name": mission.name,
                           "waypoints": mission.waypoints.tolist(),
                           "acceptance_radius_m": mission.acceptance_radius_m,
                           "lookahead_m": mission.lookahead_m}, sort_keys=False)
