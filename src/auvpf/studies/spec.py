"""A sweep specification: what to run, validated where it enters, and the runs it expands to.

A spec (YAML) names missions, methods, currents, a vehicle, a number of Monte-Carlo samples,
a seed and optional uncertainty models (:mod:`auvpf.studies.uncertainty`). Its runs are the
Cartesian product ``missions x methods x currents x samples``, in that order (the *product
order*: the order of the rows of ``results.parquet``).

Every run has a *key*: the SHA-256 of the canonical JSON (:func:`canonical_json`) of its full
specification -- the mission's content (waypoints, acceptance radius, lookahead, name), the
method, the current, the vehicle's parameters, the uncertainty settings, the thruster faults
(only when the spec has some, so that a spec without them keeps its keys), the sample index,
the sweep seed and the closed-loop and controller settings. Keys are stable across processes,
machines and Python hash seeds; a run's random numbers are derived from its key (see
:func:`auvpf.studies.uncertainty.run_seed_sequence`), never from its worker or its position.

Spec keys (:data:`SPEC_KEYS`)::

    name: my study                          # optional, the report's title
    missions: [lawnmower, inspection, my_mission.yaml]   # required
    methods: [proposed, los]                # default: every method
    currents: [[0, 0], [0.0417, 0.0963]]    # constant currents, north and east (m/s);
                                            # default [[0, 0]] unless current_fields is given
    current_fields: [tide.yaml]             # current-field files (auvpf.currents loader)
    vehicle: my_auv.yaml                    # a file, or a shipped name (bluerov2_heavy)
    samples: 50                             # Monte-Carlo samples per case, default 1
    seed: 11                                # whole number >= 0, default 0
    max_time_s: 2000                        # time limit of each run (s); default from the path
    uncertainty:                            # optional; none: the paper's perfect knowledge
      current_estimate: {bias_mps: 0.02, noise_mps: 0.01, time_constant_s: 60}
      position: {noise_m: 0.3, time_constant_s: 30, white_m: 0.05, depth_noise_m: 0}
      model: {X_u: 0.1, Z_w: 0.2, M_q: 0.2}
      sensors: typical                      # or a sensor file: the filter in the loop
                                            # (not with current_estimate or position)
    faults:                                 # optional; thrusters that fail during every run
      - {thruster: h_front_port, at_s: 60}  # a thruster of the vehicle's layout, time (s)

A fault (:class:`auvpf.simulation.Fault`) stops its thruster at the first control step at or
after ``at_s`` in every run of the sweep; the allocation re-plans without it, and a run whose
layout left cannot follow the path ends ``termination: uncontrollable`` (not completed). Each
thruster fails at most once, and not one the vehicle file already lists in
``failed_thrusters``; ``faults: []`` is the same as no faults.

File names in a spec (missions, vehicle, current fields) are relative to the spec's folder.

Every file a run reads is hashed (SHA-256 of its bytes, :func:`file_sha256`) and listed in
:attr:`SweepSpec.input_files`: the mission and vehicle files, and each current-field file
with everything it refers to, all the way down (the parts of a ``sum``, the grid of a
``netcdf`` spec; :func:`auvpf.currents.field_files`). A field's part of the run key is the
hash of all of its files, so a resume never mixes rows of two different fields
(:mod:`auvpf.studies.store` names the file that changed).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import numbers
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..controllers import METHODS, ControllerSettings
from ..inputs import (
    InputError,
    as_finite_float,
    check_keys,
    check_known_keys,
    close_key,
    describe,
    load_yaml_text,
    printable,
    read_input_text,
)
from ..missions import BUILTIN_MISSIONS, Mission, get_mission
from ..simulation import Fault, SimulationSettings, default_max_time
from ..vehicle import SHIPPED_VEHICLES, Vehicle, default_vehicle, resolve_vehicle
from .uncertainty import UncertaintySpec, uncertainty_from_mapping

#: Keys of a sweep spec.
SPEC_KEYS = frozenset({"name", "missions", "methods", "currents", "current_fields", "vehicle",
                       "samples", "seed", "max_time_s", "uncertainty", "faults"})
#: Keys of one entry of a spec's ``faults`` list.
FAULT_KEYS = frozenset({"thruster", "at_s"})
#: Largest spec file read (bytes).
MAX_SPEC_FILE_BYTES = 2**20
#: Most runs one sweep may have.
MAX_RUNS = 10_000_000
#: Longest simulated time of one run (s), as ``auvpf run --max-time`` allows.
MAX_TIME_S = 1e5
#: Format version of the spec and key layout (part of every key).
KEY_VERSION = 1
#: Bytes read at a time when hashing an input file.
HASH_CHUNK_BYTES = 2**20


# ---------------------------------------------------------------------- canonical JSON
def _canonical(obj):
    """``obj`` with numbers as floats (``-0.0`` as ``0.0``), tuples as lists, keys sorted."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, numbers.Integral):
        return int(obj)
    if isinstance(obj, numbers.Real):
        value = float(obj)
        if not math.isfinite(value):
            raise ValueError(f"cannot hash a non-finite number {value!r}")
        return value + 0.0
    if isinstance(obj, Mapping):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_canonical(v) for v in obj]
    if hasattr(obj, "tolist"):
        return _canonical(obj.tolist())
    raise TypeError(f"cannot hash a {type(obj).__name__}")


def canonical_json(obj) -> str:
    """Canonical JSON text: sorted keys, no spaces, floats as round-trip ``repr``."""
    return json.dumps(_canonical(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def digest(obj) -> str:
    """SHA-256 (hex) of :func:`canonical_json` of ``obj``."""
    return hashlib.sha256(canonical_json(obj).encode("utf-8")).hexdigest()


# ---------------------------------------------------------------------- input files
def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 (hex) of a file's bytes, read in chunks of :data:`HASH_CHUNK_BYTES`.

    A sparse file (a grid declared far larger than what is stored) is hashed without reading
    its holes: the digest is then of its size and of each stored extent with its offset (so
    it differs from the plain SHA-256, and changes with any stored byte, the size or the
    layout).

    Raises
    ------
    OSError
        The file cannot be read.
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        fd = fh.fileno()
        size = os.fstat(fd).st_size
        extents = _data_extents(fd, size)
        if extents == [(0, size)]:
            extents = None  # no hole: the plain SHA-256 of the bytes
        else:
            h.update(f"sparse file of {size} bytes\n".encode())
        for start, end in extents or [(0, size)]:
            if extents is not None:
                h.update(f"extent {start} {end}\n".encode())
            fh.seek(start)
            left = end - start
            while left > 0:
                chunk = fh.read(min(HASH_CHUNK_BYTES, left))
                if not chunk:
                    break
                h.update(chunk)
                left -= len(chunk)
    return h.hexdigest()


def _data_extents(fd: int, size: int) -> list[tuple[int, int]]:
    """``[(start, end), ...]`` of the stored data of a file (``SEEK_DATA``/``SEEK_HOLE``);
    the whole file where the system cannot tell."""
    if not hasattr(os, "SEEK_DATA") or size == 0:
        return [(0, size)]
    out, offset = [], 0
    try:
        while offset < size:
            try:
                start = os.lseek(fd, offset, os.SEEK_DATA)
            except OSError:  # ENXIO: only a hole is left
                break
            end = os.lseek(fd, start, os.SEEK_HOLE)
            out.append((start, min(end, size)))
            offset = end
    except OSError:
        return [(0, size)]
    return out


@dataclass(frozen=True)
class InputFile:
    """A file the runs of a sweep read.

    Attributes
    ----------
    label : str
        Its path relative to the spec's folder (as the report and messages show it).
    path : str
        Its resolved path.
    sha256 : str
        :func:`file_sha256` of its bytes.
    size : int
        Bytes.
    """

    label: str
    path: str
    sha256: str
    size: int

    def record(self) -> dict:
        """What ``spec.json`` keeps of it."""
        return {"file": self.label, "sha256": self.sha256, "size": self.size}


def input_file(path: str, base: Path, source: str, key: str) -> InputFile:
    """Hash ``path`` (label relative to ``base``).

    Raises
    ------
    InputError
        It cannot be read.
    """
    label = os.path.relpath(os.path.abspath(path), os.path.abspath(base))
    try:
        return InputFile(label, path, file_sha256(path), os.stat(path).st_size)
    except OSError as exc:
        raise InputError(source, key, f"cannot read {label}: "
                                      f"{exc.strerror or exc}") from None


def tree_digest(files) -> str:
    """The hash of a current field's files (:class:`InputFile`, the top-level one first).

    A field file that refers to no other is its own SHA-256; otherwise the digest of each
    file's path relative to the first one's folder with its SHA-256.
    """
    files = list(files)
    if len(files) == 1:
        return files[0].sha256
    top = os.path.dirname(os.path.abspath(files[0].path))
    return digest([[os.path.relpath(os.path.abspath(f.path), top), f.sha256] for f in files])


# ---------------------------------------------------------------------- currents
@dataclass(frozen=True)
class CurrentCase:
    """One current of a sweep: a constant current, or a current-field file.

    Attributes
    ----------
    vx, vy : float
        North and east components (m/s) of a constant current; NaN for a field.
    path : str or None
        A current-field file (resolved path) loaded in the worker by
        ``auvpf.currents.load_current_field`` (the extension point for non-constant
        currents); ``None`` for a constant current.
    content_sha256 : str
        :func:`tree_digest` of the field file and of every file it refers to (part of the run
        key); empty for a constant current.
    files : tuple of InputFile
        The field's files (the top-level one first); empty for a constant current.
    entry : str
        The field file as the spec names it (normalised: ``./a/tide.yaml`` is
        ``a/tide.yaml``), relative to the spec's folder unless absolute: the case's label, so
        two files of one name in two folders are two cases.
    """

    vx: float = 0.0
    vy: float = 0.0
    path: str | None = None
    content_sha256: str = ""
    files: tuple = field(default=(), compare=False)
    entry: str = ""

    @property
    def is_constant(self) -> bool:
        """A constant current (not a field file)."""
        return self.path is None

    @property
    def label(self) -> str:
        """``[0.0417, 0.0963]``, or the field file as the spec names it (:attr:`entry`)."""
        if self.is_constant:
            return f"[{self.vx:g}, {self.vy:g}]"
        return self.entry or os.path.basename(self.path)

    def identity(self) -> dict:
        """What the run key holds of the current."""
        if self.is_constant:
            return {"kind": "constant", "velocity_mps": [self.vx, self.vy]}
        return {"kind": "field", "file": self.label, "sha256": self.content_sha256}

    def build(self, mission: Mission | None = None, duration_s: float | None = None):
        """The current field object (in the worker), for ``mission`` over ``duration_s`` (s)
        (:func:`load_current_field_file`)."""
        from ..currents import ConstantCurrent

        if self.is_constant:
            return ConstantCurrent(self.vx, self.vy)
        return load_current_field_file(self.path, mission, duration_s)


#: Extensions of NetCDF grids (a sweep needs them behind a ``kind: netcdf`` spec).
NETCDF_EXTENSIONS = (".nc", ".nc4", ".netcdf")


def load_current_field_file(path: str, mission: Mission | None = None,
                            duration_s: float | None = None):
    """Load a current-field file, for ``mission`` over ``duration_s`` (s) if given.

    With a mission, exactly as ``auvpf run`` loads it
    (:func:`auvpf.currents.load_current_for_mission`): a gridded file is read only in the
    mission's box, and refused if it does not cover it; the origin is the mission's (a
    ``netcdf`` spec may give its own).
    """
    from ..currents import load_current_field, load_current_for_mission

    if mission is None:
        return load_current_field(path)
    return load_current_for_mission(path, mission.waypoints, mission.acceptance_radius_m,
                                    duration_s, origin=mission.origin)


# ---------------------------------------------------------------------- spec
@dataclass(frozen=True)
class MissionEntry:
    """A mission of the sweep: as the spec names it, and its content."""

    entry: str
    mission: Mission

    def identity(self) -> dict:
        """What the run key holds of the mission: its content, not its file name."""
        m = self.mission
        return {"name": m.name, "waypoints": m.waypoints.tolist(),
                "acceptance_radius_m": m.acceptance_radius_m, "lookahead_m": m.lookahead_m}


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep specification (see the module docstring for the keys).

    Attributes
    ----------
    missions : tuple of MissionEntry
    methods : tuple of str
    currents : tuple of CurrentCase
    vehicle : Vehicle
        The plant's vehicle (and the controller's, unless ``uncertainty.model`` perturbs it).
    samples : int
        Monte-Carlo samples per case (mission x method x current), >= 1.
    seed : int
        Sweep seed, >= 0.
    max_time_s : float or None
        Time limit of each run (s); ``None``: :func:`auvpf.simulation.default_max_time`.
    uncertainty : UncertaintySpec
    faults : tuple of Fault
        Thrusters that fail during every run (:func:`auvpf.simulation.simulate`), in the
        spec's order; empty: none.
    name : str
    source : str
        The spec file (or ``""``).
    input_files : tuple of InputFile
        Every file the runs read (mission, vehicle and current-field files, all the way
        down), each once; ``spec.json`` keeps their hashes.
    """

    missions: tuple[MissionEntry, ...]
    methods: tuple[str, ...]
    currents: tuple[CurrentCase, ...]
    vehicle: Vehicle
    samples: int = 1
    seed: int = 0
    max_time_s: float | None = None
    uncertainty: UncertaintySpec = field(default_factory=UncertaintySpec)
    faults: tuple[Fault, ...] = ()
    name: str = "sweep"
    source: str = ""
    input_files: tuple = field(default=(), compare=False)

    @property
    def n_runs(self) -> int:
        """Number of runs: missions x methods x currents x samples."""
        return len(self.missions) * len(self.methods) * len(self.currents) * self.samples

    def simulation_settings(self) -> SimulationSettings:
        """Closed-loop settings of every run (those of ``auvpf run``; with sensors, the
        current comes from the navigation filter)."""
        if self.uncertainty.sensors is not None:
            return SimulationSettings(max_time_s=self.max_time_s, current_knowledge="filter")
        return SimulationSettings(max_time_s=self.max_time_s)

    def controller_settings(self, mission: Mission) -> ControllerSettings:
        """Controller settings of a run of ``mission`` (those of ``auvpf run``)."""
        return ControllerSettings().for_mission(mission)

    def fault_identity(self) -> list[dict]:
        """The faults as the spec gives them, ``[{thruster, at_s}, ...]`` (the run keys and
        the spec hash hold this when there are faults)."""
        return [{"thruster": f.thruster, "at_s": f.at_s} for f in self.faults]

    def identity(self) -> dict:
        """Everything that decides the results (the spec hash is of this); ``faults`` only
        when there are some, so that a spec without them keeps its hash."""
        out = {
            "key_version": KEY_VERSION,
            "missions": [m.identity() for m in self.missions],
            "methods": list(self.methods),
            "currents": [c.identity() for c in self.currents],
            "vehicle": self.vehicle.identity(),
            "samples": self.samples,
            "seed": self.seed,
            "uncertainty": self.uncertainty.identity(),
            "simulation_settings": dataclasses.asdict(self.simulation_settings()),
            "controller_settings": [self.controller_settings(m.mission).identity()
                                    for m in self.missions],
        }
        if self.faults:
            out["faults"] = self.fault_identity()
        return out

    @property
    def spec_hash(self) -> str:
        """SHA-256 of :meth:`identity` (stored in the output folder)."""
        return digest(self.identity())

    def runs(self) -> list[Run]:
        """The runs in product order: missions x methods x currents x samples."""
        out = []
        settings = dataclasses.asdict(self.simulation_settings())
        vehicle = self.vehicle.identity()
        uncertainty = self.uncertainty.identity()
        faults = {"faults": self.fault_identity()} if self.faults else {}
        for i, mission in enumerate(self.missions):
            ident = mission.identity()
            ctrl = self.controller_settings(mission.mission).identity()
            for method in self.methods:
                for j, current in enumerate(self.currents):
                    for sample in range(self.samples):
                        disturbance = {
                            "key_version": KEY_VERSION, "mission": ident,
                            "current": current.identity(), "vehicle": vehicle,
                            "uncertainty": uncertainty, "sample": sample, "seed": self.seed,
                            "simulation_settings": settings, "controller_settings": ctrl,
                            **faults}
                        d_key = digest(disturbance)
                        key = digest({"disturbance": d_key, "method": method})
                        out.append(Run(index=len(out), mission_index=i, method=method,
                                       current_index=j, sample=sample, key=key,
                                       disturbance_key=d_key))
        return out


@dataclass(frozen=True)
class Run:
    """One run of a sweep.

    Attributes
    ----------
    index : int
        Position in the product order (the row of ``results.parquet``).
    mission_index, current_index : int
        Into :attr:`SweepSpec.missions` and :attr:`SweepSpec.currents`.
    method : str
    sample : int
        Monte-Carlo sample, ``0 .. samples - 1``.
    key : str
        SHA-256 of the run's full specification (the disturbance key plus the method).
    disturbance_key : str
        SHA-256 of the run's specification without the method: every method of a sample sees
        the disturbance realisation drawn from it (common random numbers).
    """

    index: int
    mission_index: int
    method: str
    current_index: int
    sample: int
    key: str
    disturbance_key: str


# ---------------------------------------------------------------------- loading
def _whole_number(value, source: str, key: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise InputError(source, key, f"expected a whole number >= {minimum}, got "
                                          f"{describe(value)}")
    if value < minimum:
        raise InputError(source, key, f"expected a whole number >= {minimum}, got {value!r}")
    return int(value)


def _list_of(data, key: str, source: str) -> list:
    value = data[key]
    if not isinstance(value, list) or not value:
        raise InputError(source, key, f"expected a non-empty list, got {describe(value)}")
    return value


def _resolve(name, base: Path, source: str, key: str) -> str:
    if not isinstance(name, str) or not name.strip():
        raise InputError(source, key, f"expected a file name, got {describe(name)}")
    path = Path(name).expanduser()
    return str(path if path.is_absolute() else base / path)


def _load_missions(data, source: str, base: Path) -> tuple[MissionEntry, ...]:
    entries = []
    for i, name in enumerate(_list_of(data, "missions", source)):
        key = f"missions[{i}]"
        if isinstance(name, str) and name in BUILTIN_MISSIONS:
            entries.append(MissionEntry(name, get_mission(name)))
            continue
        path = _resolve(name, base, source, key)
        if not os.path.exists(path):
            raise InputError(source, key, f"{name!r} is neither a built-in mission "
                                          f"({', '.join(BUILTIN_MISSIONS)}) nor an existing "
                                          f"file")
        entries.append(MissionEntry(name, get_mission(path)))
    names = [e.mission.name for e in entries]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise InputError(source, f"missions[{i}]", f"a second mission named {n!r}; give "
                                                       f"each mission file its own name")
    return tuple(entries)


def _load_currents(data, source: str, base: Path, vehicle: Vehicle,
                   missions: tuple[MissionEntry, ...] = (), max_time: float | None = None
                   ) -> tuple[CurrentCase, ...]:
    cases: list[CurrentCase] = []
    if "currents" in data:
        for i, pair in enumerate(_list_of(data, "currents", source)):
            key = f"currents[{i}]"
            if not isinstance(pair, list) or len(pair) != 2:
                raise InputError(source, key, f"expected [north, east] in m/s, got "
                                              f"{describe(pair)}")
            vx, vy = (as_finite_float(v, source, f"{key}[{j}]") + 0.0
                      for j, v in enumerate(pair))
            if math.hypot(vx, vy) >= vehicle.max_surge_speed:
                raise InputError(source, key, f"current speed {math.hypot(vx, vy):.4g} m/s is "
                                              f"not below the vehicle's maximum steady relative "
                                              f"speed 2 T_max / X_u = "
                                              f"{vehicle.max_surge_speed:.4g} m/s")
            cases.append(CurrentCase(vx, vy))
    if "current_fields" in data:
        for i, name in enumerate(_list_of(data, "current_fields", source)):
            key = f"current_fields[{i}]"
            path = _resolve(name, base, source, key)
            if not os.path.isfile(path):
                raise InputError(source, key, f"{name!r}: file not found")
            if os.path.splitext(path)[1].lower() in NETCDF_EXTENSIONS:
                raise InputError(source, key, f"{name!r} is a NetCDF grid, which needs the "
                                              f"latitude and longitude of the mission frame's "
                                              f"origin; list a YAML field spec instead: kind: "
                                              f"netcdf, path: {os.path.basename(path)}, "
                                              f"origin_deg: [LAT, LON]")
            # validated here for every mission (sub-box, coverage), loaded again in the workers
            for entry in missions or (None,):
                mission = entry.mission if entry is not None else None
                duration = None if mission is None else (
                    default_max_time(mission) if max_time is None else max_time)
                try:
                    load_current_field_file(path, mission, duration)
                except InputError as exc:
                    if len(missions) < 2:
                        raise
                    raise InputError(exc.source, exc.field, f"{exc.message} (mission "
                                                            f"{mission.name!r})") from None
            from ..currents import field_files

            files = tuple(input_file(p, base, source, key) for p in field_files(path))
            cases.append(CurrentCase(math.nan, math.nan, path, tree_digest(files), files,
                                     os.path.normpath(name)))
    if not cases:
        cases.append(CurrentCase(0.0, 0.0))
    idents = [canonical_json(c.identity()) for c in cases]
    for i, ident in enumerate(idents):
        if ident in idents[:i]:
            raise InputError(source, "currents", f"the current {cases[i].label} is listed "
                                                 f"twice")
    return tuple(cases)


def _load_faults(data, source: str, vehicle: Vehicle) -> tuple[Fault, ...]:
    """``faults``: a list of ``{thruster: NAME, at_s: T}``, each a thruster of ``vehicle``'s
    layout that has not failed yet (each once) and a finite time >= 0 (s)."""
    raw = data.get("faults")
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise InputError(source, "faults", f"expected a list of {{thruster: NAME, at_s: T}}, "
                                           f"got {describe(raw)}")
    names = [t.name for t in vehicle.thrusters]
    shown = ", ".join(printable(n) for n in names)
    out: list[Fault] = []
    for i, entry in enumerate(raw):
        key = f"faults[{i}]"
        if not isinstance(entry, Mapping):
            raise InputError(source, key, f"expected a mapping {{thruster: NAME, at_s: T}}, "
                                          f"got {describe(entry)}")
        check_known_keys(entry, FAULT_KEYS, source, prefix=f"{key}.")
        for name in ("thruster", "at_s"):
            if name not in entry:
                what = f"a thruster of {printable(vehicle.name)} ({shown})" \
                    if name == "thruster" else "the time of the fault (s), a number >= 0"
                raise InputError(source, f"{key}.{name}", f"missing; expected {what}")
        thruster = entry["thruster"]
        if not isinstance(thruster, str) or thruster not in names:
            hint = close_key(thruster, set(names)) if isinstance(thruster, str) else None
            near = f" (did you mean {printable(repr(hint))}?)" if hint else ""
            raise InputError(source, f"{key}.thruster",
                             f"{describe(thruster)} is not a thruster of "
                             f"{printable(vehicle.name)}{near}; its thrusters: {shown}")
        if thruster in vehicle.failed_thrusters:
            raise InputError(source, f"{key}.thruster",
                             f"{printable(repr(thruster))} has failed already (the vehicle's "
                             f"failed_thrusters)")
        if any(f.thruster == thruster for f in out):
            raise InputError(source, f"{key}.thruster", f"{printable(repr(thruster))} fails "
                                                        f"twice; list each thruster once")
        at_s = as_finite_float(entry["at_s"], source, f"{key}.at_s") + 0.0
        if not at_s >= 0.0:
            raise InputError(source, f"{key}.at_s", f"expected a time >= 0 s, got {at_s!r}")
        out.append(Fault(thruster, at_s))
    return tuple(out)


def spec_from_mapping(data, source: str = "spec", base_dir: str | os.PathLike | None = None
                      ) -> SweepSpec:
    """Validate a spec mapping (as read from YAML) and build a :class:`SweepSpec`.

    Raises
    ------
    InputError
        An unknown key (at any level), a missing or empty list, an unknown method, a mission
        or vehicle file that does not exist or is invalid, a current that is not two finite
        numbers or is too fast for the vehicle, samples < 1, a seed that is not a whole number
        >= 0, a sigma that is not a finite number >= 0 ... (see
        :func:`auvpf.studies.uncertainty.uncertainty_from_mapping`), a fault that is not
        ``{thruster, at_s}`` with a working thruster of the vehicle (each once) and a finite
        time >= 0 (s).
    """
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    if not isinstance(data, Mapping):
        raise InputError(source, "", f"expected a mapping with a 'missions' list, got "
                                     f"{describe(data)}")
    check_keys(data, SPEC_KEYS, source)
    if "missions" not in data:
        raise InputError(source, "missions", "missing; expected a list of missions")
    name = data.get("name", Path(source).stem or "sweep")
    if not isinstance(name, str) or not name.strip() or len(name) > 255:
        raise InputError(source, "name", f"expected 1 to 255 characters, got {describe(name)}")
    vehicle = default_vehicle()
    files: list[InputFile] = []
    if isinstance(data.get("vehicle"), str) and data["vehicle"] in SHIPPED_VEHICLES:
        vehicle = resolve_vehicle(data["vehicle"])  # by name, as --vehicle NAME
    elif "vehicle" in data:
        vehicle_path = _resolve(data["vehicle"], base, source, "vehicle")
        vehicle = resolve_vehicle(str(vehicle_path), source, "vehicle")
        files.append(input_file(vehicle_path, base, source, "vehicle"))
    methods = tuple(_list_of(data, "methods", source)) if "methods" in data else METHODS
    for i, method in enumerate(methods):
        if not isinstance(method, str) or method not in METHODS:
            raise InputError(source, f"methods[{i}]", f"unknown method {describe(method)}; "
                                                      f"expected one of {', '.join(METHODS)}")
    if len(set(methods)) != len(methods):
        raise InputError(source, "methods", "a method is listed twice")
    samples = _whole_number(data.get("samples", 1), source, "samples", 1)
    seed = _whole_number(data.get("seed", 0), source, "seed", 0)
    if seed >= 2**63:
        raise InputError(source, "seed", f"expected a whole number below 2**63, got {seed}")
    max_time = None
    if data.get("max_time_s") is not None:
        max_time = as_finite_float(data["max_time_s"], source, "max_time_s")
        if not 0.0 < max_time <= MAX_TIME_S:
            raise InputError(source, "max_time_s", f"expected a time > 0 and <= "
                                                   f"{MAX_TIME_S:g} s, got {max_time!r}")
    missions = _load_missions(data, source, base)
    for i, entry in enumerate(missions):
        if entry.entry not in BUILTIN_MISSIONS:
            files.append(input_file(_resolve(entry.entry, base, source, f"missions[{i}]"), base,
                                    source, f"missions[{i}]"))
    if max_time is None:
        for i, m in enumerate(missions):
            if not default_max_time(m.mission) <= MAX_TIME_S:
                raise InputError(source, f"missions[{i}]",
                                 f"the path is {m.mission.path_length:.6g} m long; its default "
                                 f"time limit exceeds {MAX_TIME_S:g} s; set max_time_s")
    currents = _load_currents(data, source, base, vehicle, missions, max_time)
    for case in currents:
        files.extend(case.files)
    uncertainty = uncertainty_from_mapping(data.get("uncertainty"), source, base)
    faults = _load_faults(data, source, vehicle)
    if uncertainty.sensors_file:
        files.append(input_file(uncertainty.sensors_file, base, source, "uncertainty.sensors"))
    unique = {os.path.realpath(f.path): f for f in reversed(files)}  # the first of each
    files = [f for f in files if unique[os.path.realpath(f.path)] is f]
    spec = SweepSpec(missions=missions, methods=methods, currents=currents, vehicle=vehicle,
                     samples=samples, seed=seed, max_time_s=max_time, uncertainty=uncertainty,
                     faults=faults, name=name, source=source, input_files=tuple(files))
    if spec.n_runs > MAX_RUNS:
        raise InputError(source, "samples", f"the sweep has {spec.n_runs} runs; the most is "
                                            f"{MAX_RUNS}")
    return spec


def load_spec(path: str | os.PathLike) -> SweepSpec:
    """Read and validate a sweep spec file (YAML); file names in it are relative to it."""
    source = str(path)
    text = read_input_text(path, MAX_SPEC_FILE_BYTES, source)
    data = load_yaml_text(text, source)
    return spec_from_mapping(data, source, base_dir=Path(source).resolve().parent)
