"""What the subcommands share: the time limit, the current's speed check, the mission and
the plots loaded lazily, ``note:`` lines and the outputs a command replaces."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from ..inputs import DECIMAL_NUMBER, InputError, printable

#: Longest simulated time (s) of one run, given by ``--max-time`` or derived from the path
#: length; the simulation log is allocated for it (about 170 bytes per 0.1 s step).
MAX_SIMULATED_TIME_S = 1e5
#: Exit code of a run that ended without completing its mission (outputs written).
EXIT_INCOMPLETE = 3


def parse_max_time(text: str | None, source: str = "--max-time") -> float | None:
    """``--max-time``: seconds of simulated time, 0 < S <= :data:`MAX_SIMULATED_TIME_S`; or None."""
    if text is None:
        return None
    if not isinstance(text, str) or not DECIMAL_NUMBER.fullmatch(text.strip()):
        raise InputError(source, "", f"expected a number of seconds (a plain decimal number "
                                     f"such as 600 or 1e4), got {printable(repr(text))}")
    value = float(text.strip())
    if not (math.isfinite(value) and 0.0 < value <= MAX_SIMULATED_TIME_S):
        raise InputError(source, "", f"expected a number of seconds > 0 and <= "
                                     f"{MAX_SIMULATED_TIME_S:g}, got {text!r}")
    return value


def check_time_limit(mission, max_time: float | None, source: str = "--mission") -> None:
    """Reject a run whose time limit (``--max-time`` or the default) is too long to log.

    The default limit is :func:`auvpf.missions.default_max_time` (the path at 0.05 m/s plus
    600 s); above :data:`MAX_SIMULATED_TIME_S` the user has to pass ``--max-time``.
    """
    if max_time is not None:
        return
    from ..missions import default_max_time

    limit = default_max_time(mission)
    if not limit <= MAX_SIMULATED_TIME_S:
        raise InputError(source, "", f"the path is {mission.path_length:.6g} m long; its default "
                                     f"time limit {limit:.6g} s exceeds "
                                     f"{MAX_SIMULATED_TIME_S:g} s; pass --max-time "
                                     f"S <= {MAX_SIMULATED_TIME_S:g}")


def check_current_speed(current, vehicle, source: str = "--current",
                        vehicle_source: str | None = None) -> None:
    """Reject a current at least as fast as the vehicle's top steady relative speed.

    The top speed is ``2 T_max / X_u`` (m/s, both horizontal thrusters at ``T_max``); the
    vehicle cannot make headway against a current at least that fast. A field file is
    checked by :func:`auvpf.currents.check_speed` (every loaded node of a grid).
    """
    from ..currents import check_speed

    of = f" of {vehicle_source}" if vehicle_source else ""
    check_speed(current, vehicle.max_surge_speed,
                f"2 T_max / X_u = {vehicle.max_surge_speed:.4g} m/s{of}", source)


def _load_mission(text: str):
    from ..missions import resolve_mission

    return resolve_mission(text, source="--mission")


def _import_plots():
    """The plotting functions of :mod:`auvpf.plots`, imported lazily (before any run).

    They draw on :class:`matplotlib.figure.Figure` objects, so no display is needed.
    """
    from ..io import OutputError

    try:
        from ..plots import plot_energy_by_dof, plot_trajectory, write_run_figures
    except ImportError as exc:
        raise OutputError(f"cannot make figures: {exc}; nothing written") from None
    return plot_trajectory, plot_energy_by_dof, write_run_figures


def _note(stream: TextIO, line: str) -> None:
    """One ``note:`` line on ``stream`` at once, on a terminal or not (a piped first run is not
    silent while it compiles); a stream that cannot be written is left alone (the command's
    own output and ``error:`` lines say what matters)."""
    try:
        stream.write(f"note: {line}\n")
        stream.flush()
    except (OSError, ValueError):
        pass


#: What ``run`` and ``table1`` print (a ``note:`` line on stderr) before compiling the numba
#: kernels; not when they are cached on disk or already loaded.
COMPILING_MESSAGE = "compiling the numba kernels (once; about a minute, cached afterwards)"


def previous_outputs(out_dir: Path, names: Sequence[str]) -> list[str]:
    """The files of ``names`` already in ``out_dir`` (a previous run that will be replaced)."""
    return [name for name in names if (out_dir / name).is_file()]


def _note_replaced(stream: TextIO, out_dir: Path, replaced: Sequence[str]) -> None:
    """Say that the outputs of a previous run in ``out_dir`` were replaced (if there were)."""
    if replaced:
        _note(stream, f"replaced the previous outputs in {out_dir} ({', '.join(replaced)})")


def _origin_argument(args: argparse.Namespace, mission) -> tuple[tuple | None, str]:
    """The mission frame's origin (``--origin``, else the mission file's ``origin``) checked
    for a tangent plane (``|latitude| < 89.9 deg``), and what it is called in messages.

    Raises
    ------
    InputError
        Malformed, or too near a pole; named ``--origin`` or the mission file's ``origin``.
    """
    from ..currents.grid import TangentPlane
    from ..missions import parse_origin

    if args.origin is not None:
        origin, source, named = parse_origin(args.origin, "--origin", "LAT,LON"), "--origin", \
            "--origin"
    else:
        origin, source, named = mission.origin, mission.source, "the mission's origin"
    if origin is not None:
        try:
            TangentPlane(*origin)
        except InputError as exc:
            field = exc.field if source == "--origin" else f"origin.{exc.field}"
            raise InputError(source, field, f"{exc.message} (the local tangent plane of the "
                                            f"mission frame degenerates at a pole)") from None
    return origin, named


def _one_line(text: str) -> str:
    return " ".join(str(text).split())
