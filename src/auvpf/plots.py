"""Figures of Sec. IV: vehicle trajectories (Figs. 3-4), energy per DOF (Fig. 5), time series.

Every function builds a :class:`matplotlib.figure.Figure` directly, so no pyplot state
machine is involved and importing :mod:`auvpf` never changes the user's backend; PNG files
are rendered by the Agg canvas that matplotlib attaches to a bare ``Figure`` when saving.

Frames and conventions
----------------------
Positions are NED (``x`` north, ``y`` east, ``z`` down, m), as in the simulation log. The
3D and the horizontal views put east on the horizontal axis and north on the vertical one,
and depth increases downward (the z axis is inverted). Since NED is right-handed, this
east-north-up arrangement shows the scene as it is; plotting ``x, y`` on the first two axes
with depth downward would show its mirror image (a clockwise circle would turn
anticlockwise).

The ``results`` and ``summaries`` mappings are keyed by the legend label (e.g.
``"Proposed"``, ``"LOS"``); the simulation's method names ``"proposed"`` and ``"los"`` are
shown as ``"Proposed"`` and ``"LOS"`` (:func:`auvpf.controllers.method_label`), other keys as they are. Their
insertion order fixes the colour of each method, the same in every figure. Files are saved
with :func:`auvpf.io.save_figure_atomic` (temporary file, then :func:`os.replace`).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from .controllers import method_label
from .fossen import ssa
from .io import save_figure_atomic

if TYPE_CHECKING:
    from .missions import Mission
    from .simulation import SimulationResult

#: Resolution of saved raster figures (dots per inch).
DPI = 200

#: Degrees of freedom, in the order of the bars (keys of ``summarize()["energy_by_dof_J"]``).
DOF_ORDER = ("surge", "heave", "pitch", "yaw")

#: Colour-blind-safe colours (Okabe-Ito), assigned to methods in insertion order.
METHOD_COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9")

_PATH_COLOR = "0.25"
_FONT_LABEL = 10
_FONT_TICK = 9
_FONT_LEGEND = 9
_FONT_TITLE = 11


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------

def _method_color(index: int) -> str:
    return METHOD_COLORS[index % len(METHOD_COLORS)]


def _display(label) -> str:
    """Legend text of a results/summaries key: ``"proposed"`` -> ``"Proposed"`` etc."""
    return method_label(label)


def _new_figure(width_in: float, height_in: float) -> Figure:
    """A bare figure (no pyplot) with constrained layout, size in inches."""
    return Figure(figsize=(width_in, height_in), layout="constrained")


def _style_axes(ax) -> None:
    ax.tick_params(labelsize=_FONT_TICK)


def _positions(log: np.ndarray) -> np.ndarray:
    """``(n, 3)`` NED positions (m) of a log."""
    return np.column_stack((log["x"], log["y"], log["z"])).astype(float)


def _switch_times(log: np.ndarray) -> np.ndarray:
    """Times (s) at which the target waypoint changes (course transitions)."""
    target = np.asarray(log["target"])
    if target.size < 2:
        return np.empty(0)
    return np.asarray(log["t"], dtype=float)[1:][np.diff(target) != 0]


def path_depth_at_vehicle(log: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """Depth (m, NED z) of the path at the vehicle's projection on its active segment.

    For each sample the active segment is ``WP_{target-1} -> WP_target`` (the log's
    ``target`` column, 1-based as in the simulation); the vehicle position is projected
    onto it in 3D and clipped to the segment's ends.

    Parameters
    ----------
    log : numpy.ndarray
        Structured simulation log (columns ``x``, ``y``, ``z`` in m and ``target``).
    waypoints : numpy.ndarray
        ``(N_w + 1, 3)`` NED waypoints (m).

    Returns
    -------
    numpy.ndarray
        Path depth (m), one per log sample.
    """
    wps = np.asarray(waypoints, dtype=float)
    target = np.clip(np.asarray(log["target"], dtype=int), 1, len(wps) - 1)
    a, b = wps[target - 1], wps[target]
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    rel = np.einsum("ij,ij->i", _positions(log) - a, ab)
    s = np.clip(np.divide(rel, length2, out=np.zeros_like(rel), where=length2 > 0.0),
                0.0, 1.0)
    return a[:, 2] + s * ab[:, 2]


def _padded_limits(lo: float, hi: float, min_span: float) -> tuple[float, float]:
    """Limits around ``[lo, hi]`` with 5 % padding and a span of at least ``min_span``."""
    span = max(hi - lo, min_span)
    mid = 0.5 * (lo + hi)
    half = 0.5 * span * 1.05
    return mid - half, mid + half


# --------------------------------------------------------------------------------------
# trajectory (Figs. 3-4)
# --------------------------------------------------------------------------------------

def _label_offsets(xy: np.ndarray) -> np.ndarray:
    """Unit vectors pointing from the centroid of the points ``xy`` (n, 2) to each point.

    Used to push waypoint numbers outward, away from the path; a point at the centroid
    gets ``(0, 1)`` (label above).
    """
    d = xy - xy.mean(axis=0)
    norm = np.linalg.norm(d, axis=1)
    out = np.tile([0.0, 1.0], (len(xy), 1))
    ok = norm > 1e-9 * max(1.0, float(np.max(norm, initial=0.0)))
    out[ok] = d[ok] / norm[ok, None]
    return out


def trajectory_figure(results: Mapping[str, SimulationResult], mission: Mission, *,
                      title: str | None = None, elev: float = 28.0,
                      azim: float = -60.0) -> Figure:
    """3D vehicle trajectories of one or more methods on a mission (the paper's Figs. 3-4).

    The path is drawn as straight lines between the waypoints, with the waypoints as
    markers numbered ``0 ... N_w`` (``WP_0`` is the start). Each method's trajectory is one
    line labelled by its key in ``results``. Axes: east ``y`` (m) to the right, north ``x``
    (m) into the picture, depth ``z`` (m) increasing downward (inverted axis), so the
    picture is not mirrored (see the module docstring). The box aspect follows the data
    ranges (equal scale on all three axes, except that no axis is drawn shorter than a
    third of the longest).

    Parameters
    ----------
    results : Mapping[str, SimulationResult]
        Legend label -> run; only ``result.log`` (columns ``x``, ``y``, ``z`` in m, NED) is
        used. May be empty (path only).
    mission : Mission
        Provides ``waypoints`` (``(N_w + 1, 3)``, m, NED) and ``name``.
    title : str or None, optional
        Figure title; default ``"Vehicle trajectory (<mission name> mission)"``.
    elev, azim : float, optional
        Viewing elevation and azimuth (deg) of the 3D axes (matplotlib's ``view_init``).

    Returns
    -------
    matplotlib.figure.Figure
        One 3D axes; ``ax.lines[0]`` is the path, then one line per method in order. The
        legend is a figure legend below the axes (``fig.legends[0]``).
    """
    wps = np.asarray(mission.waypoints, dtype=float)
    points = [wps] + [_positions(r.log) for r in results.values()]
    allp = np.vstack(points)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    longest = float(np.max(hi - lo))
    longest = longest if longest > 0.0 else 1.0
    min_span = longest / 3.0
    ylim = _padded_limits(lo[1], hi[1], min_span)   # east  -> plot x
    xlim = _padded_limits(lo[0], hi[0], min_span)   # north -> plot y
    zlim = _padded_limits(lo[2], hi[2], min_span)   # depth -> plot z, inverted
    spans = np.array([ylim[1] - ylim[0], xlim[1] - xlim[0], zlim[1] - zlim[0]])

    # a taller figure for a tall box, so that neither leaves wide empty margins
    tallness = spans[2] / max(spans[0], spans[1])
    fig = _new_figure(6.4, float(np.clip(3.6 + 2.4 * tallness, 4.4, 7.2)))
    ax = fig.add_subplot(projection="3d")
    ax.plot(wps[:, 1], wps[:, 0], wps[:, 2], color=_PATH_COLOR, linestyle="--",
            linewidth=1.2, marker="o", markersize=4.5, markerfacecolor="white",
            markeredgewidth=1.1, label="Path (waypoints)", zorder=3)
    for i, (label, pos) in enumerate(zip(results, points[1:], strict=True)):
        ax.plot(pos[:, 1], pos[:, 0], pos[:, 2], color=_method_color(i), linewidth=1.6,
                label=_display(label))

    ax.set_xlim(*ylim)
    ax.set_ylim(*xlim)
    ax.set_zlim(zlim[1], zlim[0])
    ax.set_box_aspect(tuple(spans))

    # waypoint numbers, pushed horizontally outward from the path's centre
    shift = 0.06 * longest * _label_offsets(wps[:, :2])
    for k, ((x, y, z), (sx, sy)) in enumerate(zip(wps, shift, strict=True)):
        ax.text(y + sy, x + sx, z, str(k), fontsize=8, color="black", ha="center",
                va="center", zorder=5)

    ax.set_xlabel("east y (m)", fontsize=_FONT_LABEL, labelpad=4)
    ax.set_ylabel("north x (m)", fontsize=_FONT_LABEL, labelpad=4)
    ax.set_zlabel("depth z (m)", fontsize=_FONT_LABEL, labelpad=4)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
    _style_axes(ax)
    ax.view_init(elev=elev, azim=azim)
    fig.legend(loc="outside lower center", ncols=min(len(results) + 1, 4),
               fontsize=_FONT_LEGEND, frameon=False)
    fig.suptitle(title if title is not None else
                 f"Vehicle trajectory ({getattr(mission, 'name', 'mission')} mission)",
                 fontsize=_FONT_TITLE)
    return fig


def trajectory_views_figure(results: Mapping[str, SimulationResult], mission: Mission, *,
                            title: str | None = None) -> Figure:
    """Companion of :func:`trajectory_figure`: horizontal view and depth over time.

    Left: the horizontal plane (east ``y`` right, north ``x`` up, equal scale, m) with the
    path, the numbered waypoints and each method's track. Right: each method's depth ``z``
    (m, increasing downward) over time (s), with the depth of the path at the vehicle's
    projection on its active segment (:func:`path_depth_at_vehicle`) dashed in the same
    colour; the gap between the two is the vertical path-following error that the paper
    discusses for the proposed method far from the waypoints.

    Parameters
    ----------
    results : Mapping[str, SimulationResult]
        Legend label -> run (uses ``log`` columns ``t`` in s, ``x``, ``y``, ``z`` in m,
        ``target``).
    mission : Mission
        Provides ``waypoints`` (m, NED) and ``name``.
    title : str or None, optional
        Figure title; default ``"Vehicle trajectory (<mission name> mission)"``.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: ``(horizontal, depth)``.
    """
    wps = np.asarray(mission.waypoints, dtype=float)
    fig = _new_figure(9.0, 4.4)
    ax_h, ax_d = fig.subplots(1, 2, width_ratios=(1.0, 1.25))

    ax_h.plot(wps[:, 1], wps[:, 0], color=_PATH_COLOR, linestyle="--", linewidth=1.2,
              marker="o", markersize=4.5, markerfacecolor="white", markeredgewidth=1.1,
              label="Path (waypoints)", zorder=3)
    # waypoints on top of each other in the horizontal plane share one label ("1, 7")
    groups: dict[int, list[int]] = {}
    tol = 1e-6 * max(1.0, float(np.ptp(wps[:, :2])))
    for k in range(len(wps)):
        first = next((g for g in groups if np.allclose(wps[g, :2], wps[k, :2], atol=tol)),
                     k)
        groups.setdefault(first, []).append(k)
    heads = np.array(list(groups))
    directions = _label_offsets(wps[heads, :2])
    for head, (dx, dy) in zip(heads, directions, strict=True):
        ax_h.annotate(", ".join(str(k) for k in groups[head]), (wps[head, 1], wps[head, 0]),
                      xytext=(7.0 * dy, 7.0 * dx), textcoords="offset points", fontsize=8,
                      ha="left" if dy > 0.3 else ("right" if dy < -0.3 else "center"),
                      va="bottom" if dx > 0.3 else ("top" if dx < -0.3 else "center"))
    for i, (label, result) in enumerate(results.items()):
        log = result.log
        color = _method_color(i)
        ax_h.plot(log["y"], log["x"], color=color, linewidth=1.4, label=_display(label))
        ax_d.plot(log["t"], log["z"], color=color, linewidth=1.4)
        ax_d.plot(log["t"], path_depth_at_vehicle(log, wps), color=color, linewidth=1.0,
                  linestyle="--")
    # room for the waypoint numbers: pad by 10 % of the larger span on every side
    horiz = np.vstack([wps[:, :2]] + [_positions(r.log)[:, :2] for r in results.values()])
    horiz = horiz[np.all(np.isfinite(horiz), axis=1)]
    pad = 0.1 * max(float(np.max(np.ptp(horiz, axis=0))), 1.0)
    ax_h.set_xlim(horiz[:, 1].min() - pad, horiz[:, 1].max() + pad)
    ax_h.set_ylim(horiz[:, 0].min() - pad, horiz[:, 0].max() + pad)
    ax_h.set_aspect("equal", adjustable="box")
    ax_h.set_xlabel("east y (m)", fontsize=_FONT_LABEL)
    ax_h.set_ylabel("north x (m)", fontsize=_FONT_LABEL)
    ax_h.set_title("Horizontal plane", fontsize=_FONT_LABEL)

    ax_d.invert_yaxis()
    ax_d.set_xlabel("time t (s)", fontsize=_FONT_LABEL)
    ax_d.set_ylabel("depth z (m)", fontsize=_FONT_LABEL)
    ax_d.set_title("Depth over time", fontsize=_FONT_LABEL)
    if results:
        style_key = [Line2D([], [], color="0.2", linewidth=1.4, label="vehicle"),
                     Line2D([], [], color="0.2", linewidth=1.0, linestyle="--",
                            label="path at the vehicle's position")]
        ax_d.legend(handles=style_key, fontsize=_FONT_LEGEND - 1, loc="best",
                    framealpha=0.9)
    for ax in (ax_h, ax_d):
        ax.grid(True, linewidth=0.4, alpha=0.5)
        _style_axes(ax)
    fig.legend(handles=ax_h.get_lines(), loc="outside lower center",
               ncols=min(len(results) + 1, 4), fontsize=_FONT_LEGEND, frameon=False)
    fig.suptitle(title if title is not None else
                 f"Vehicle trajectory ({getattr(mission, 'name', 'mission')} mission)",
                 fontsize=_FONT_TITLE)
    return fig


# --------------------------------------------------------------------------------------
# energy per DOF (Fig. 5)
# --------------------------------------------------------------------------------------

def _dof_energies(label: str, summary: Mapping) -> tuple[list[float], float]:
    try:
        by_dof = summary["energy_by_dof_J"]
    except (KeyError, TypeError):
        raise ValueError(f"summary of {label!r} has no 'energy_by_dof_J' mapping") from None
    missing = [d for d in DOF_ORDER if d not in by_dof]
    if missing:
        raise ValueError(f"energy_by_dof_J of {label!r} lacks {', '.join(missing)}; "
                         f"expected {', '.join(DOF_ORDER)}")
    values = [float(by_dof[d]) for d in DOF_ORDER]
    total = summary.get("energy_J")
    total = float(total) if total is not None else float(sum(values))
    return values, total


def energy_by_dof_figure(summaries: Mapping[str, Mapping], *, title: str | None = None) -> Figure:
    """Grouped bars of the propulsion energy per degree of freedom (the paper's Fig. 5).

    One group per DOF (surge, heave, pitch, yaw, from :func:`auvpf.metrics.energy_by_dof`:
    surge from ``T1 + T2``, yaw from ``T1 - T2``, heave from ``T3 + T4``, pitch from
    ``T3 - T4``), one bar per method, each bar labelled with its value; the legend gives
    each method's total energy.

    Parameters
    ----------
    summaries : Mapping[str, dict]
        Legend label -> a :func:`auvpf.metrics.summarize` dict (or anything with an
        ``"energy_by_dof_J"`` mapping of the four DOFs in J, optionally ``"energy_J"`` and
        ``"mission"``). The total is ``energy_J`` if present, else the sum over DOFs.
    title : str or None, optional
        Figure title; default ``"Energy per DOF (<mission> mission)"`` when all summaries
        name the same mission, else ``"Energy per DOF"``.

    Returns
    -------
    matplotlib.figure.Figure
        One axes; ``ax.containers[i]`` holds the bars of the ``i``-th method, in
        :data:`DOF_ORDER`, with heights in J.

    Raises
    ------
    ValueError
        If ``summaries`` is empty or a summary lacks a DOF.
    """
    if not summaries:
        raise ValueError("energy_by_dof_figure needs at least one summary")
    data = [(_display(label), *_dof_energies(str(label), s)) for label, s in summaries.items()]
    n = len(data)
    fig = _new_figure(6.4, 4.0)
    ax = fig.add_subplot()
    group = np.arange(len(DOF_ORDER), dtype=float)
    width = 0.8 / n
    ymax = max(max(values) for _, values, _ in data)
    for i, (label, values, total) in enumerate(data):
        offset = (i - 0.5 * (n - 1)) * width
        bars = ax.bar(group + offset, values, width=width * 0.95, color=_method_color(i),
                      label=f"{label} (total {total:.1f} J)", zorder=2)
        ax.bar_label(bars, fmt="{:.0f}", fontsize=8, padding=2)
    ax.set_xticks(group, [d.capitalize() for d in DOF_ORDER], fontsize=_FONT_LABEL)
    ax.set_xlabel("degree of freedom", fontsize=_FONT_LABEL)
    ax.set_ylabel("energy (J)", fontsize=_FONT_LABEL)
    ax.set_ylim(0.0, 1.15 * ymax if ymax > 0.0 else 1.0)
    ax.grid(True, axis="y", linewidth=0.4, alpha=0.5, zorder=0)
    ax.set_axisbelow(True)
    _style_axes(ax)
    ax.legend(fontsize=_FONT_LEGEND, loc="best", framealpha=0.9)
    if title is None:
        missions = {s.get("mission") for s in summaries.values()}
        mission = missions.pop() if len(missions) == 1 else None
        title = f"Energy per DOF ({mission} mission)" if mission else "Energy per DOF"
    fig.suptitle(title, fontsize=_FONT_TITLE)
    return fig


# --------------------------------------------------------------------------------------
# time series (tracking check)
# --------------------------------------------------------------------------------------

def time_series_figure(result: SimulationResult, *, title: str | None = None) -> Figure:
    """Setpoints against actual values, and thrusts, over time, for one run.

    Left column, horizontal-plane control: relative surge velocity ``u_r`` (m/s), yaw
    ``psi`` (deg), horizontal thrusts ``T1, T2`` (N). Right column, vertical-plane control:
    relative heave velocity ``w_r`` (m/s), pitch ``theta`` (deg), vertical thrusts
    ``T3, T4`` (N). Setpoints are dashed. Yaw is unwrapped and its setpoint drawn at the
    nearest multiple of 360 deg to the actual yaw, so the gap is the true heading error.
    Thin grey lines mark course transitions; the thrust limits ``+-T_max`` are dotted when
    ``result.vehicle`` provides them.

    Parameters
    ----------
    result : SimulationResult
        Uses ``log`` (columns ``t``, ``u_r``, ``u_r_s``, ``w_r``, ``w_r_s``, ``theta``,
        ``theta_s``, ``psi``, ``psi_s``, ``T1`` ... ``T4``, ``target``) and, if present,
        ``vehicle.T_max`` (N), ``method`` and ``mission.name``.
    title : str or None, optional
        Figure title; default ``"Tracking (<method>, <mission> mission)"``.

    Returns
    -------
    matplotlib.figure.Figure
        Six axes sharing the time axis, ``(3, 2)`` grid, row by row.
    """
    log = result.log
    t = np.asarray(log["t"], dtype=float)
    psi = np.unwrap(np.asarray(log["psi"], dtype=float)) if len(log) else np.empty(0)
    psi_s = psi + ssa(np.asarray(log["psi_s"], dtype=float) - psi)
    fig = _new_figure(9.0, 6.6)
    axes = fig.subplots(3, 2, sharex=True)

    def pair(ax, actual, setpoint, name, unit):
        ax.plot(t, actual, color=METHOD_COLORS[0], linewidth=1.2, label=f"{name}")
        ax.plot(t, setpoint, color=METHOD_COLORS[1], linewidth=1.1, linestyle="--",
                label=f"{name} setpoint")
        ax.set_ylabel(f"{name} ({unit})", fontsize=_FONT_LABEL)
        ax.legend(fontsize=_FONT_LEGEND - 1, loc="best", framealpha=0.9)

    pair(axes[0, 0], log["u_r"], log["u_r_s"], "$u_r$", "m/s")
    pair(axes[0, 1], log["w_r"], log["w_r_s"], "$w_r$", "m/s")
    pair(axes[1, 0], np.degrees(psi), np.degrees(psi_s), r"$\psi$", "deg")
    pair(axes[1, 1], np.degrees(log["theta"]), np.degrees(log["theta_s"]), r"$\theta$", "deg")

    t_max = getattr(getattr(result, "vehicle", None), "T_max", None)
    for ax, names, colors in ((axes[2, 0], ("T1", "T2"), ("#0072B2", "#56B4E9")),
                              (axes[2, 1], ("T3", "T4"), ("#D55E00", "#E69F00"))):
        for name, color in zip(names, colors, strict=True):
            ax.plot(t, log[name], color=color, linewidth=1.0, label=f"$T_{name[1]}$")
        if t_max is not None:
            for sign in (1.0, -1.0):
                ax.axhline(sign * float(t_max), color="0.4", linewidth=0.8, linestyle=":")
        ax.set_ylabel("thrust (N)", fontsize=_FONT_LABEL)
        ax.set_xlabel("time t (s)", fontsize=_FONT_LABEL)
        ax.legend(fontsize=_FONT_LEGEND - 1, loc="best", framealpha=0.9, ncols=2)

    axes[0, 0].set_title("Horizontal plane (surge, yaw)", fontsize=_FONT_LABEL)
    axes[0, 1].set_title("Vertical plane (heave, pitch)", fontsize=_FONT_LABEL)
    switches = _switch_times(log)
    for ax in axes.flat:
        for ts in switches:
            ax.axvline(ts, color="0.75", linewidth=0.6, zorder=0)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        _style_axes(ax)
    if title is None:
        method = getattr(result, "method", None)
        method = _display(method) if method else None
        mission = getattr(getattr(result, "mission", None), "name", None)
        parts = [p for p in (method, f"{mission} mission" if mission else None) if p]
        title = f"Tracking ({', '.join(parts)})" if parts else "Tracking"
    fig.suptitle(title, fontsize=_FONT_TITLE)
    return fig


# --------------------------------------------------------------------------------------
# saving
# --------------------------------------------------------------------------------------

def save_figure(fig: Figure, path: Path | str, *, dpi: int = DPI) -> Path:
    """Save ``fig`` atomically with :func:`auvpf.io.save_figure_atomic`.

    The figure is written to a temporary file beside ``path``, then renamed over it with
    :func:`os.replace`; if rendering or writing fails, the temporary file is removed and an
    existing file at ``path`` is left untouched, so no half-written figure remains. The page
    is cropped to the drawn content (``bbox_inches="tight"``). The format follows the suffix
    (``.png``, ``.pdf``, ``.svg``, ...; PNG if there is none).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : pathlib.Path or str
        Destination; its folder must exist.
    dpi : int, optional
        Resolution of raster formats (dots per inch), default :data:`DPI` (200).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        If the suffix is not a format matplotlib can write (nothing is written).
    auvpf.io.OutputError
        If the folder does not exist.
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    if fmt not in fig.canvas.get_supported_filetypes():
        raise ValueError(f"cannot save a figure as {fmt!r} ({path})")
    save_figure_atomic(fig, path, fmt=fmt, dpi=dpi, bbox_inches="tight", pad_inches=0.08)
    return path


def plot_trajectory(results: Mapping[str, SimulationResult], mission: Mission,
                    path: Path | str, *, dpi: int = DPI) -> Path:
    """Save :func:`trajectory_figure` of ``results`` on ``mission`` to ``path`` (atomic).

    Parameters
    ----------
    results : Mapping[str, SimulationResult]
        Legend label -> run.
    mission : Mission
    path : pathlib.Path or str
        Destination (PNG unless the suffix says otherwise).
    dpi : int, optional
        Dots per inch, default 200.

    Returns
    -------
    pathlib.Path
    """
    return save_figure(trajectory_figure(results, mission), path, dpi=dpi)


def plot_trajectory_views(results: Mapping[str, SimulationResult], mission: Mission,
                          path: Path | str, *, dpi: int = DPI) -> Path:
    """Save :func:`trajectory_views_figure` to ``path`` (atomic); see :func:`plot_trajectory`."""
    return save_figure(trajectory_views_figure(results, mission), path, dpi=dpi)


def plot_energy_by_dof(summaries: Mapping[str, Mapping], path: Path | str, *,
                       dpi: int = DPI) -> Path:
    """Save :func:`energy_by_dof_figure` of ``summaries`` to ``path`` (atomic).

    Parameters
    ----------
    summaries : Mapping[str, dict]
        Legend label -> :func:`auvpf.metrics.summarize` dict.
    path : pathlib.Path or str
        Destination (PNG unless the suffix says otherwise).
    dpi : int, optional
        Dots per inch, default 200.

    Returns
    -------
    pathlib.Path
    """
    return save_figure(energy_by_dof_figure(summaries), path, dpi=dpi)


def plot_time_series(result: SimulationResult, path: Path | str, *, dpi: int = DPI) -> Path:
    """Save :func:`time_series_figure` of ``result`` to ``path`` (atomic)."""
    return save_figure(time_series_figure(result), path, dpi=dpi)
