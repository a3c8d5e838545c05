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
shown as ``"Proposed"`` and ``"LOS"`` (:func:`auvpf.methods.method_label`), other
keys as they are. Their insertion order fixes the colour of each method, the same in every
figure. Files are saved with :func:`auvpf.io.save_figure_atomic` (temporary file, then
:func:`os.replace`).

The ocean current of the runs (``result.current``) is stated in the titles (``current
[V_c^x, V_c^y] m/s``, north and east, as ``--current`` takes it) and drawn as arrows in the
3D and horizontal views. Waypoint numbers are thinned to at most
:data:`MAX_WAYPOINT_LABELS` on long missions, so a 10,000-waypoint plot stays readable and
fast.

Backend
-------
Nothing here imports :mod:`matplotlib.pyplot` or needs a GUI backend. An invalid
``MPLBACKEND`` in the environment makes ``import matplotlib`` itself raise; when that is
the only problem, this module imports matplotlib as if ``MPLBACKEND`` were unset (the
variable is restored afterwards, so child processes and the user see it unchanged) and
saves figures as usual.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np


def _import_matplotlib():
    """Import :mod:`matplotlib`, tolerating an invalid ``MPLBACKEND`` (see the module notes).

    matplotlib validates ``MPLBACKEND`` while it is imported and raises ``ValueError`` for
    an unknown name, although a bare :class:`~matplotlib.figure.Figure` saved by the Agg
    canvas never uses the backend. Only that case is handled: the half-imported matplotlib
    modules are dropped and the import is repeated with the variable hidden, then restored.
    Any other error propagates.
    """
    before = set(sys.modules)
    try:
        import matplotlib
    except ValueError as exc:
        backend = os.environ.get("MPLBACKEND")
        if not backend or "backend" not in str(exc):
            raise
        for name in set(sys.modules) - before:
            if name == "matplotlib" or name.startswith(("matplotlib.", "mpl_toolkits")):
                del sys.modules[name]
        del os.environ["MPLBACKEND"]
        try:
            import matplotlib
        finally:
            os.environ["MPLBACKEND"] = backend
    return matplotlib


_import_matplotlib()

from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from mpl_toolkits.mplot3d import proj3d  # noqa: E402

from .fossen import ssa  # noqa: E402
from .guidance import closest_point_on_segment  # noqa: E402
from .io import save_figure_atomic  # noqa: E402
from .methods import method_label  # noqa: E402

if TYPE_CHECKING:
    from .missions import Mission
    from .simulation import SimulationResult

#: Resolution of saved raster figures (dots per inch).
DPI = 200

#: Degrees of freedom, in the order of the bars (keys of ``summarize()["energy_by_dof_J"]``).
DOF_ORDER = ("surge", "heave", "pitch", "yaw")

#: Colour-blind-safe colours (Okabe-Ito), assigned to methods in insertion order.
METHOD_COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9")

#: Most waypoints numbered in a trajectory figure; longer missions are thinned evenly
#: (``WP_0`` and the last waypoint always numbered, the path's markers thinned alike).
MAX_WAYPOINT_LABELS = 25

#: Names of the files :func:`write_run_figures` writes, in order.
RUN_FIGURES = ("trajectory.png", "trajectory_views.png", "time_series.png")

#: Course transitions drawn in the time series at most (more would be a grey wash).
MAX_TRANSITION_LINES = 100

_PATH_COLOR = "0.25"
_CURRENT_COLOR = "#882255"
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
    onto it in 3D and clipped to the segment's ends
    (:func:`auvpf.guidance.closest_point_on_segment`).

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
    return closest_point_on_segment(_positions(log), wps[target - 1], wps[target])[:, 2]


def _padded_limits(lo: float, hi: float, min_span: float) -> tuple[float, float]:
    """Limits around ``[lo, hi]`` with 5 % padding and a span of at least ``min_span``."""
    span = max(hi - lo, min_span)
    mid = 0.5 * (lo + hi)
    half = 0.5 * span * 1.05
    return mid - half, mid + half


# --------------------------------------------------------------------------------------
# waypoint numbers, start and end
# --------------------------------------------------------------------------------------

def labelled_waypoints(n_waypoints: int, limit: int = MAX_WAYPOINT_LABELS) -> np.ndarray:
    """Indices of the waypoints that get a number (and a marker) in the trajectory figures.

    All of ``0 ... n_waypoints - 1`` up to ``limit`` waypoints; beyond, ``limit`` indices
    spread evenly over the mission, always including ``0`` (``WP_0``) and the last one.

    Parameters
    ----------
    n_waypoints : int
        Number of waypoints ``N_w + 1``.
    limit : int, optional
        Most indices returned (at least 2), default :data:`MAX_WAYPOINT_LABELS`.

    Returns
    -------
    numpy.ndarray
        Increasing ``int`` indices.
    """
    if n_waypoints <= limit:
        return np.arange(n_waypoints)
    return np.unique(np.round(np.linspace(0, n_waypoints - 1, max(limit, 2))).astype(int))


def _label_offsets(xy: np.ndarray, centre: np.ndarray | None = None) -> np.ndarray:
    """Unit vectors pointing from ``centre`` (default: the centroid of ``xy``) to each point.

    Used to push waypoint numbers outward, away from the path; a point at the centre gets
    ``(0, 1)`` (label above).
    """
    d = xy - (xy.mean(axis=0) if centre is None else centre)
    norm = np.linalg.norm(d, axis=1)
    out = np.tile([0.0, 1.0], (len(xy), 1))
    ok = norm > 1e-9 * max(1.0, float(np.max(norm, initial=0.0)))
    out[ok] = d[ok] / norm[ok, None]
    return out


def _group_text(ks: list[int]) -> str:
    """The label of waypoints on top of each other: ``"1, 7"``; ``"0, 8, ..., 24"`` (first,
    second and last) for more than three, so a stack stays one short label."""
    return ", ".join(map(str, ks)) if len(ks) <= 3 else f"{ks[0]}, {ks[1]}, ..., {ks[-1]}"


def _thinning_note(n_waypoints: int, labelled: np.ndarray) -> str:
    return "" if len(labelled) == n_waypoints else \
        f"{len(labelled)} of {n_waypoints} waypoints numbered"


def _start_end_markers(ax, wps: np.ndarray, three_d: bool) -> None:
    """Mark ``WP_0`` (filled triangle) and the last waypoint (larger open square, drawn
    below, so both show when they coincide); two lines labelled for the legend."""
    last = len(wps) - 1
    for k, marker, size, face, label, z in (
            (0, "^", 8.0, "black", "start (WP$_0$)", 7),
            (last, "s", 10.0, "none", f"end (WP$_{{{last}}}$)", 6)):
        coords = (wps[k:k + 1, 1], wps[k:k + 1, 0]) + ((wps[k:k + 1, 2],) if three_d else ())
        ax.plot(*coords, linestyle="none", marker=marker, markersize=size,
                markerfacecolor=face, markeredgecolor="black", markeredgewidth=1.3,
                label=label, zorder=z)


# --------------------------------------------------------------------------------------
# the ocean current
# --------------------------------------------------------------------------------------

def _format_speed(value: float) -> str:
    return f"{value + 0.0:.4g}"


#: Instants (from 0 to the end of the run) at which a current's speed range is sampled.
RANGE_TIMES = 13


def speed_range(speeds) -> str:
    """The range of ``speeds`` (m/s) as text: ``"0.0902-0.122 m/s"``, with more digits
    (up to 6) while the two ends would read the same, ``"constant 0.122 m/s"`` when they
    are equal, ``"no finite samples"`` for none."""
    v = np.asarray(speeds, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return "no finite samples"
    lo, hi = float(v.min()), float(v.max())
    for digits in range(3, 7):
        a, b = f"{lo:.{digits}g}", f"{hi:.{digits}g}"
        if a != b:
            return f"{a}-{b} m/s"
    return f"constant {hi:.3g} m/s"


def _run_current(results: Mapping[str, SimulationResult]):
    """The current field shared by all runs, or ``None`` (no runs, none given, or differing)."""
    fields = [getattr(r, "current", None) for r in results.values()]
    fields = [f for f in fields if f is not None]
    if not fields:
        return None

    def key(f):
        describe = getattr(f, "describe", None)
        return repr(describe()) if callable(describe) else id(f)

    return fields[0] if len({key(f) for f in fields}) == 1 else None


class _CurrentSamples:
    """The current sampled over the mission area at ``t = 0``.

    Attributes
    ----------
    points : numpy.ndarray
        ``(k, 3)`` NED positions (m) of the samples (one for a constant field).
    velocity : numpy.ndarray
        ``(k, 3)`` current ``[V_c^x, V_c^y, V_c^z]`` (m/s, NED) there.
    uniform : bool
        The field declares ``is_constant`` (one arrow stands for all of it).
    text : str
        For a title: ``"current [0.0417, 0.0963] m/s"`` (north, east; the down component
        too when it is not zero), or for other fields ``"current <kind>, 0.02-0.11 m/s"``:
        the range of the speed over the samples and over the run's duration ``t_end``
        (:data:`RANGE_TIMES` instants from 0 to ``t_end`` s), with as many digits as it
        takes to tell the ends apart, or ``"current <kind>, constant 0.122 m/s"`` when
        every sample has the same speed.
    """

    def __init__(self, field, wps: np.ndarray, grid: int = 4, t_end: float = 0.0):
        lo, hi = wps.min(axis=0), wps.max(axis=0)
        depth = float(np.median(wps[:, 2]))
        self.uniform = bool(getattr(field, "is_constant", False))
        if self.uniform:
            points = np.array([[0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), depth]])
        else:
            fractions = (np.arange(grid) + 0.5) / grid
            north = lo[0] + fractions * (hi[0] - lo[0])
            east = lo[1] + fractions * (hi[1] - lo[1])
            nn, ee = np.meshgrid(np.unique(north), np.unique(east), indexing="ij")
            points = np.column_stack((nn.ravel(), ee.ravel(), np.full(nn.size, depth)))
        velocity = np.array([np.asarray(field.velocity(pt, 0.0), dtype=float).reshape(3)
                             for pt in points])
        ok = np.all(np.isfinite(velocity), axis=1)
        self.points, self.velocity = points[ok], velocity[ok]
        speed = np.linalg.norm(self.velocity, axis=1)
        if self.uniform and len(self.velocity):
            v = self.velocity[0]
            comps = v if v[2] != 0.0 else v[:2]
            self.text = f"current [{', '.join(_format_speed(c) for c in comps)}] m/s"
        else:
            describe = getattr(field, "describe", None)
            kind = describe().get("kind") if callable(describe) else None
            kind = kind or type(field).__name__
            speeds = [speed]
            if t_end > 0.0 and np.isfinite(t_end):
                for t in np.linspace(0.0, float(t_end), RANGE_TIMES)[1:]:
                    v = np.array([np.asarray(field.velocity(pt, float(t)), dtype=float)
                                  .reshape(3) for pt in points])
                    speeds.append(np.linalg.norm(v[np.all(np.isfinite(v), axis=1)], axis=1))
            every = np.concatenate(speeds)
            self.text = f"current {kind}, {speed_range(every)}"

    @property
    def speed(self) -> np.ndarray:
        """Magnitudes (m/s) of :attr:`velocity`."""
        return np.linalg.norm(self.velocity, axis=1)


def _run_end(results) -> float:
    """The latest logged time (s) of the runs (0 without any)."""
    ends = [float(np.nanmax(r.log["t"])) for r in results.values()
            if getattr(r, "log", None) is not None and len(r.log)]
    return max(ends, default=0.0)


def _current_samples(results, wps) -> _CurrentSamples | None:
    field = _run_current(results)
    return None if field is None else _CurrentSamples(field, wps, t_end=_run_end(results))


def structures(field, depth_m: float = 0.0) -> list[tuple[float, float, float]]:
    """The vertical structures (spars, piles) of a current field: ``(north, east, radius)``
    (m, mission frame).

    Every :class:`auvpf.currents.CylinderFlow` in the field (in a ``sum`` too), exactly;
    and, for a gridded field (a NetCDF file such as ``examples/spar_current.py`` writes),
    each island of no-water (NaN) nodes at the level nearest ``depth_m`` that does not
    touch the edge of the loaded grid (land along a coast does), as the circle of the same
    area about its centroid.
    """
    from scipy import ndimage

    from .currents import CylinderFlow
    from .currents.grid import GriddedCurrent
    from .currents.mapped import MappedGridCurrent

    found, stack = [], [field]
    while stack:
        f = stack.pop(0)
        if isinstance(f, CylinderFlow):
            found.append((float(f.center_m[0]), float(f.center_m[1]), float(f.radius_m)))
        elif isinstance(f, MappedGridCurrent) and f.node_xy_m is not None:
            g, xy = f.arrays, f.node_xy_m  # a file, on its own grid: the nodes' places
            mid = (g.level_depth_m.shape[2] // 2, g.level_depth_m.shape[3] // 2)
            level = int(np.argmin(np.abs(g.level_depth_m[0, :, mid[0], mid[1]] - depth_m)))
            dry = np.isnan(g.velocity_mps[0, level, :, :, 0])
            islands, count = ndimage.label(dry)
            cell = abs(float(np.mean(np.diff(xy[:, 0, 0])) * np.mean(np.diff(xy[0, :, 1]))))
            for k in range(1, count + 1):
                ii, jj = np.nonzero(islands == k)
                if ii.min() == 0 or jj.min() == 0 or ii.max() == dry.shape[0] - 1 \
                        or jj.max() == dry.shape[1] - 1:
                    continue
                found.append((float(xy[ii, jj, 0].mean()), float(xy[ii, jj, 1].mean()),
                              float(np.sqrt(len(ii) * cell / np.pi))))
        elif isinstance(f, GriddedCurrent):
            g = f.arrays
            level = int(np.argmin(np.abs(g.z_m - depth_m)))
            dry = np.isnan(g.velocity_mps[0, level, :, :, 0])
            islands, count = ndimage.label(dry)
            for k in range(1, count + 1):
                ii, jj = np.nonzero(islands == k)
                if ii.min() == 0 or jj.min() == 0 or ii.max() == dry.shape[0] - 1 \
                        or jj.max() == dry.shape[1] - 1:
                    continue
                cell = float(np.mean(np.diff(g.x_m)) * np.mean(np.diff(g.y_m)))
                found.append((float(g.x_m[ii].mean()), float(g.y_m[jj].mean()),
                              float(np.sqrt(len(ii) * cell / np.pi))))
        stack.extend(getattr(f, "fields", ()) or ())
    return found


def _run_structures(results, wps) -> list[tuple[float, float, float]]:
    field = _run_current(results)
    return [] if field is None else structures(field, float(np.median(wps[:, 2])))


def _structure_label(found) -> str:
    radii = sorted({float(f"{r:.2g}") for _, _, r in found})
    return (f"spar (radius {radii[0]:g} m)" if len(found) == 1 else
            f"{len(found)} spars (radius {', '.join(f'{r:g}' for r in radii)} m)")


_SPAR_FACE, _SPAR_EDGE = "0.75", "0.3"


def _title(base: str, mission, current: _CurrentSamples | None, *parts: str | None,
           note: str = "") -> str:
    """``"<base> (<parts>, <mission> mission, <current>, <note>)"``, leaving out what is
    missing."""
    name = getattr(mission, "name", None)
    items = [*parts, f"{name} mission" if name else None,
             current.text if current is not None else None, note]
    items = [i for i in items if i]
    return f"{base} ({', '.join(items)})" if items else base


def _occupied_points(wps: np.ndarray, tracks: list[np.ndarray], limit: int = 1500):
    """NED points (``(m, 3)``) on the path (densified) and the tracks, subsampled."""
    per_segment = max(2, limit // max(len(wps) - 1, 1))
    s = np.linspace(0.0, 1.0, per_segment)[None, :, None]
    path = (wps[:-1, None, :] + s * (wps[1:, None, :] - wps[:-1, None, :])).reshape(-1, 3)
    pts = [path] + [t for t in tracks if len(t)]
    pts = [p[:: max(1, len(p) // limit)] for p in pts]
    allp = np.vstack(pts)
    return allp[np.all(np.isfinite(allp), axis=1)]


def _project(ax, ned: np.ndarray) -> np.ndarray:
    """Screen-plane (projected) coordinates ``(n, 2)`` of NED points in a 3D axes."""
    px, py, _ = proj3d.proj_transform(ned[:, 1], ned[:, 0], ned[:, 2], ax.get_proj())
    return np.column_stack((px, py))


def _draw_current_3d(ax, current: _CurrentSamples, occupied: np.ndarray, hull: np.ndarray,
                     xlim, ylim, zlim):
    """Arrows of the current in the 3D axes (plot axes: east, north, depth), ``gid="current"``.

    A constant field is one arrow of fixed length (15 % of the larger horizontal span of the
    axes) labelled with its speed, put where it is farthest on the screen from the path,
    the tracks and the waypoint numbers (``occupied``, NED, m) inside the box's projected
    ``hull``; a non-uniform field is drawn at its samples, lengths proportional to speed
    (the fastest 12 % of the span, labelled). Call after the view is set. Returns the
    label (None without arrows).
    """
    speed = current.speed
    if len(speed) == 0 or float(speed.max()) == 0.0:
        return None
    span = max(xlim[1] - xlim[0], ylim[1] - ylim[0])
    v = current.velocity
    if current.uniform:
        length = 0.15 * span
        vec = (length * v[0] / speed[0])[None, :]
        fr = np.linspace(0.12, 0.88, 9)
        zs = (zlim[0] + 0.1 * (zlim[1] - zlim[0]), float(current.points[0, 2]),
              zlim[1] - 0.1 * (zlim[1] - zlim[0]))
        cand = np.array([[xlim[0] + a * (xlim[1] - xlim[0]),
                          ylim[0] + b * (ylim[1] - ylim[0]), z]
                         for a in fr for b in fr for z in zs])
        occ = _project(ax, occupied)
        size = float(np.max(np.ptp(hull, axis=0)))
        screen = _project(ax, cand)
        screen_vec = _project(ax, cand + 0.5 * vec) - _project(ax, cand - 0.5 * vec)
        # the label below the arrow on the screen: keep that clear too
        occ = np.vstack((occ, occ + [0.0, 0.05 * size]))

        def in_box(samples):        # the arrow and, under its middle, the label
            flat = np.vstack((samples.reshape(-1, 2),
                              samples[:, samples.shape[1] // 2] - [0.0, 0.06 * size]))
            inside = _inside(flat, hull, 0.04 * size)
            return (inside[:-len(samples)].reshape(len(samples), -1).all(axis=1)
                    & inside[-len(samples):])

        # one vector for all candidates: a perspective changes it little across the box
        best = _freest(screen, np.median(screen_vec, axis=0), occ, in_box)
        centre = cand[best]
        tails = centre[None, :] - 0.5 * vec
        label_at = centre
        label = f"{speed[0]:.3g} m/s"
    else:
        scale = 0.12 * span / float(speed.max())
        tails, vec = current.points, scale * v
        fastest = int(np.argmax(speed))
        label_at = tails[fastest] + vec[fastest]
        label = f"{speed[fastest]:.3g} m/s"
    q = ax.quiver(tails[:, 1], tails[:, 0], tails[:, 2], vec[:, 1], vec[:, 0], vec[:, 2],
                  color=_CURRENT_COLOR, linewidth=2.0, arrow_length_ratio=0.35)
    q.set_gid("current")
    # the label a little below the arrow's middle on the screen (an annotation in the
    # projected plane, so that its extent is known before drawing; _declutter may move it)
    px, py, _ = proj3d.proj_transform(label_at[1:2], label_at[0:1], label_at[2:3],
                                      ax.get_proj())
    return ax.annotate(f"current\n{label}", (float(px[0]), float(py[0])),
                       xytext=(0.0, -0.6), textcoords="offset fontsize", fontsize=8,
                       color=_CURRENT_COLOR, ha="center", va="top", gid="current",
                       linespacing=1.1, annotation_clip=False, zorder=10)


def _freest(candidates: np.ndarray, vec: np.ndarray, occupied: np.ndarray,
            allowed=None) -> int:
    """Index of the candidate centre (``(k, d)``) whose arrow ``centre +- vec / 2`` (and a
    label below it) lies farthest from the ``occupied`` points; ``allowed(samples)`` may
    veto candidates (``(k, s, d) -> (k,) bool``)."""
    from scipy.spatial import cKDTree

    along = np.linspace(-0.5, 0.5, 7)
    samples = candidates[:, None, :] + along[None, :, None] * vec[None, None, :]
    if len(occupied) == 0:
        return 0
    distance, _ = cKDTree(occupied).query(samples.reshape(-1, samples.shape[-1]))
    clearance = distance.reshape(samples.shape[:2]).min(axis=1)
    if allowed is not None:
        clearance = np.where(allowed(samples), clearance, -1.0)
    return int(np.argmax(clearance))


def _draw_current_plan(ax, current: _CurrentSamples, occupied: np.ndarray):
    """The current in the horizontal view (east right, north up, equal scale), with
    ``gid="current"``: a constant field is one arrow (12 % of the larger span of the
    axes) where it is farthest from ``occupied`` (``(m, 2)`` plot points: east, north),
    labelled ``"current\\n<speed> m/s"``; another field is a quiver of its samples to
    scale, the scale stated in the axes title. Nothing for a current with no horizontal
    part (zero, or purely vertical). Call after the limits and the title."""
    speed, v = current.speed, current.velocity
    if len(v) == 0 or float(np.hypot(v[:, 0], v[:, 1]).max()) == 0.0:
        return
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    span = max(xlim[1] - xlim[0], ylim[1] - ylim[0])
    if current.uniform:
        vec = 0.12 * span * np.array([v[0, 1], v[0, 0]]) / float(np.hypot(v[0, 0], v[0, 1]))
        fr = np.linspace(0.15, 0.85, 11)
        cand = np.array([[xlim[0] + a * (xlim[1] - xlim[0]), ylim[0] + b * (ylim[1] - ylim[0])]
                         for a in fr for b in fr])
        # the label sits under the arrow: keep that clear too
        below = np.array([0.0, -0.06 * span])
        pts = np.vstack((occupied, occupied - below))
        centre = cand[_freest(cand, vec, pts)]
        arrow = ax.annotate("", xy=tuple(centre + 0.5 * vec), xytext=tuple(centre - 0.5 * vec),
                            arrowprops={"arrowstyle": "-|>", "color": _CURRENT_COLOR,
                                        "linewidth": 2.0, "mutation_scale": 14,
                                        "shrinkA": 0.0, "shrinkB": 0.0}, zorder=4)
        arrow.set_gid("current")
        return ax.annotate(f"current\n{speed[0]:.3g} m/s", tuple(centre),
                           xytext=(0.0, -0.6), textcoords="offset fontsize",
                           fontsize=8, color=_CURRENT_COLOR, ha="center", va="top",
                           gid="current", linespacing=1.1)
    scale = float(speed.max()) / (0.12 * span)      # m/s per m of arrow
    p = current.points
    q = ax.quiver(p[:, 1], p[:, 0], v[:, 1], v[:, 0], color=_CURRENT_COLOR, angles="xy",
                  scale_units="xy", scale=scale, width=0.006, zorder=4)
    q.set_gid("current")
    # the scale in the title (a key arrow would crowd a narrow axes)
    ax.set_title(f"{ax.get_title()}\ncurrent arrows to scale, longest {speed.max():.3g} m/s",
                 fontsize=_FONT_LABEL)
    return None


# --------------------------------------------------------------------------------------
# text that must not overlap
# --------------------------------------------------------------------------------------

def laid_out_renderer(fig: Figure):
    """Lay ``fig`` out (constrained layout, 3D projections) and return its Agg renderer, so
    that text extents (:func:`text_extent`) are those of the saved picture."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.draw_without_rendering()
    return fig.canvas.get_renderer()


def text_extent(text, renderer):
    """Display-space box of a text artist, a 3D one (``ax.text(x, y, z, ...)``) included:
    matplotlib projects a :class:`~mpl_toolkits.mplot3d.art3d.Text3D` only while drawing
    it, so its own ``get_window_extent`` outside a draw is that of the unprojected
    coordinates."""
    from matplotlib.text import Text
    from mpl_toolkits.mplot3d.art3d import Text3D

    if isinstance(text, Text3D):
        x, y, z = text.get_position_3d()
        px, py, _ = proj3d.proj_transform([x], [y], [z], text.axes.get_proj())
        saved = text._x, text._y
        text._x, text._y = float(px[0]), float(py[0])
        try:
            return Text.get_window_extent(text, renderer)
        finally:
            text._x, text._y = saved
    return text.get_window_extent(renderer)


def drawn_ticklabels(axis) -> list:
    """The tick labels that ``axis`` draws (those of the ticks in its view; ``get_ticklabels``
    also returns labels of ticks outside it, at stale positions)."""
    ticks = axis._update_ticks()
    return [label for tick in ticks for label in (tick.label1, tick.label2)
            if label.get_visible() and label.get_text()]


def fixed_texts(fig: Figure) -> list:
    """The texts of ``fig`` that stay where matplotlib puts them: tick labels, axis labels,
    axes and figure titles, legend entries."""
    out = [fig._suptitle] if fig._suptitle is not None else []
    for ax in fig.axes:
        axes = [ax.xaxis, ax.yaxis] + ([ax.zaxis] if hasattr(ax, "zaxis") else [])
        for axis in axes:
            out += drawn_ticklabels(axis)
            out.append(axis.label)
        out += [ax.title, ax._left_title, ax._right_title]
        legend = ax.get_legend()
        if legend is not None:
            out += legend.get_texts()
    for legend in fig.legends:
        out += legend.get_texts()
    return [t for t in out if t is not None and t.get_visible() and t.get_text()]


def _boxes(texts, renderer, pad: float = 1.0) -> list:
    return [text_extent(t, renderer).padded(pad) for t in texts]


def _hits(box, boxes) -> bool:
    return any(box.overlaps(b) for b in boxes)


def _keep_apart(texts, renderer, taken: list) -> list:
    """Remove each of ``texts`` (in priority order) whose box overlaps ``taken`` (boxes) or
    a text kept before it; returns the kept ones (``taken`` gains their boxes)."""
    kept = []
    for text in texts:
        box = text_extent(text, renderer).padded(1.0)
        if _hits(box, taken):
            text.remove()
            continue
        taken.append(box)
        kept.append(text)
    return kept


def _priority(n: int) -> list[int]:
    """``0 .. n-1`` in the order their labels are kept: the ends, then the midpoints of the
    gaps, coarse to fine (so whatever is kept is spread evenly)."""
    if n <= 2:
        return list(range(n))
    order, seen, gaps = [0, n - 1], {0, n - 1}, [(0, n - 1)]
    while gaps:
        nxt = []
        for a, b in gaps:
            m = (a + b) // 2
            if m not in seen:
                seen.add(m)
                order.append(m)
            if m - a > 1:
                nxt.append((a, m))
            if b - m > 1:
                nxt.append((m, b))
        gaps = nxt
    return order


def _place_current_label(label, renderer, taken: list, frame, offsets) -> None:
    """Move the current's label (an annotation) to the first of ``offsets`` (``(dx, dy,
    ha, va)`` in font sizes) where it is inside ``frame`` and clear of ``taken``."""
    first = None
    for dx, dy, ha, va in offsets:
        label.set_position((dx, dy))
        label.set_ha(ha)
        label.set_va(va)
        box = label.get_window_extent(renderer).padded(1.0)
        first = first or (dx, dy, ha, va)
        inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 \
            and box.y1 <= frame.y1
        if inside and not _hits(box, taken):
            taken.append(box)
            return
    dx, dy, ha, va = first
    label.set_position((dx, dy))
    label.set_ha(ha)
    label.set_va(va)
    taken.append(label.get_window_extent(renderer).padded(1.0))


#: Where the current's label may go around its anchor (font sizes): below, above, right,
#: left, and further out.
_LABEL_OFFSETS = ((0.0, -0.6, "center", "top"), (0.0, 0.6, "center", "bottom"),
                  (1.0, 0.0, "left", "center"), (-1.0, 0.0, "right", "center"),
                  (0.0, -2.0, "center", "top"), (0.0, 2.0, "center", "bottom"),
                  (3.0, 0.0, "left", "center"), (-3.0, 0.0, "right", "center"))


def _legend_below_axis_labels(fig: Figure, ax, legend):
    """Move the figure ``legend`` under the lowest tick or axis label of the 3D ``ax``.

    The constrained layout leaves room for an outside legend by the axes' tight box, which
    for a 3D box misses parts of its slanted axis labels; when the legend would overlap
    them, the layout is frozen as it is and the legend is anchored just below them (the
    saved picture is cropped to its content, so it grows to hold the legend). Returns the
    renderer of the layout when nothing moved (else None: the figure needs laying out)."""
    renderer = laid_out_renderer(fig)
    axis_texts = [t for axis in (ax.xaxis, ax.yaxis, ax.zaxis)
                  for t in [*drawn_ticklabels(axis), axis.label]
                  if t.get_visible() and t.get_text()]
    boxes = _boxes(axis_texts, renderer, pad=2.0)
    if not boxes or not _hits(legend.get_window_extent(renderer), boxes):
        return renderer
    lowest = min(b.y0 for b in boxes)
    handles, labels = legend.legend_handles, [t.get_text() for t in legend.get_texts()]
    ncols = legend._ncols
    legend.remove()
    fig.set_layout_engine("none")
    x = fig.transFigure.inverted().transform((0.0, lowest))[1]
    fig.legend(handles=handles, labels=labels, loc="upper center", bbox_to_anchor=(0.5, x),
               ncols=ncols, fontsize=_FONT_LEGEND, frameon=False)
    return None


def _declutter(fig: Figure, ax, numbers: list, current_label, renderer=None) -> list:
    """After the figure is complete: put the current's label where no fixed text is (tick
    and axis labels, titles, legends), then keep the waypoint ``numbers`` (in the order of
    :func:`labelled_waypoints`) that overlap neither those nor each other, the ends and an
    even spread first. Returns the kept numbers. ``renderer``: of a layout of the figure as
    it is (None: lay it out)."""
    renderer = renderer or laid_out_renderer(fig)
    taken = _boxes(fixed_texts(fig), renderer)
    if current_label is not None:
        _place_current_label(current_label, renderer, taken, ax.get_window_extent(renderer),
                             _LABEL_OFFSETS)
    order = [numbers[k] for k in _priority(len(numbers))]
    kept = set(map(id, _keep_apart(order, renderer, taken)))
    return [t for t in numbers if id(t) in kept]


# --------------------------------------------------------------------------------------
# trajectory (Figs. 3-4)
# --------------------------------------------------------------------------------------

def _convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (``(h, 2)``) of 2D points (monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 12))))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 0:
            lower.pop()
        lower.append(pt)
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 0:
            upper.pop()
        upper.append(pt)
    return np.array(lower[:-1] + upper[:-1])


def _inside(points: np.ndarray, hull: np.ndarray, margin: float) -> np.ndarray:
    """Whether each point (``(n, 2)``) lies inside the CCW ``hull``, ``margin`` from its edges."""
    a, b = hull, np.roll(hull, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    rel = points[:, None, :] - a[None, :, :]
    signed = (edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]) / length
    return np.all(signed >= margin, axis=1)


def _label_positions_3d(ax, wps: np.ndarray, index: np.ndarray):
    """Positions (plot axes east, north, depth) for the numbers of waypoints ``index``.

    Returns the positions (``(k, 3)``) and the projected box of the axes (a convex polygon
    in screen-plane coordinates).

    Each number is put a small distance on the screen away from its waypoint, outward from
    the projected centroid of the path; if that would leave the projected box of the axes
    (where the tick labels are), a quarter turn either way or inward instead. Computed with
    the axes' projection as set (limits, box aspect, view), so call it after those.
    """
    M = ax.get_proj()
    east, north, depth = wps[:, 1], wps[:, 0], wps[:, 2]
    px, py, pz = proj3d.proj_transform(east, north, depth, M)
    proj = np.column_stack((px, py))
    corners = np.array([[x, y, z] for x in ax.get_xlim() for y in ax.get_ylim()
                        for z in ax.get_zlim()])
    cx, cy, _ = proj3d.proj_transform(corners[:, 0], corners[:, 1], corners[:, 2], M)
    hull = _convex_hull(np.column_stack((cx, cy)))
    size = float(np.max(np.ptp(hull, axis=0)))
    step, margin = 0.045 * size, 0.03 * size
    outward = _label_offsets(proj[index], centre=proj.mean(axis=0))
    turn = np.column_stack((-outward[:, 1], outward[:, 0]))
    chosen = proj[index] - step * outward                       # fallback: inward
    placed = np.zeros(len(index), dtype=bool)
    for direction in (outward, turn, -turn):
        cand = proj[index] + step * direction
        ok = ~placed & _inside(cand, hull, margin)
        chosen[ok] = cand[ok]
        placed |= ok
    x, y, z = proj3d.inv_transform(chosen[:, 0], chosen[:, 1], pz[index], np.linalg.inv(M))
    return np.column_stack((x, y, z)), hull


def trajectory_figure(results: Mapping[str, SimulationResult], mission: Mission, *,
                      title: str | None = None, elev: float = 28.0,
                      azim: float = -60.0) -> Figure:
    """3D vehicle trajectories of one or more methods on a mission (the paper's Figs. 3-4).

    The path is drawn as straight lines between the waypoints, with the waypoints as
    markers numbered ``0 ... N_w`` (``WP_0`` is the start; on missions of more than
    :data:`MAX_WAYPOINT_LABELS` waypoints only those of :func:`labelled_waypoints` are
    marked and numbered). The numbers stay inside the box of the axes, clear of the tick
    labels. ``WP_0`` and the last waypoint carry start and end markers. Each method's
    trajectory is one line labelled by its key in ``results``. The runs' current
    (``result.current``, when all runs share one) is drawn as arrows (see below) and
    stated in the title. Axes: east ``y`` (m) to the right, north ``x`` (m) into the
    picture, depth ``z`` (m) increasing downward (inverted axis), so the picture is not
    mirrored (see the module docstring). The box aspect follows the data ranges (equal
    scale on all three axes, except that no axis is drawn shorter than a third of the
    longest).

    The current: a field with ``is_constant`` is one horizontal arrow in the freest spot of
    the box on the screen, of fixed length (15 % of the larger horizontal span), labelled
    with its speed (m/s); any other field is sampled with
    ``current.velocity(position, t=0)`` on a 4 x 4 grid over the waypoints' horizontal
    extent at that depth, arrows to scale (the fastest 12 % of the span, labelled).

    Parameters
    ----------
    results : Mapping[str, SimulationResult]
        Legend label -> run; uses ``result.log`` (columns ``x``, ``y``, ``z`` in m, NED)
        and ``result.current`` if present. May be empty (path only).
    mission : Mission
        Provides ``waypoints`` (``(N_w + 1, 3)``, m, NED) and ``name``.
    title : str or None, optional
        Figure title; default ``"Vehicle trajectory (<mission name> mission, current [vx,
        vy] m/s)"``.
    elev, azim : float, optional
        Viewing elevation and azimuth (deg) of the 3D axes (matplotlib's ``view_init``).

    Returns
    -------
    matplotlib.figure.Figure
        One 3D axes; ``ax.lines[0]`` is the path, then one line per method in order, then
        the start and the end marker. The current's arrows and their label have
        ``gid == "current"``. The legend is a figure legend below the axes
        (``fig.legends[0]``).

    Notes
    -----
    The numbers are placed for the given view; rotating the saved figure interactively
    keeps them beside their waypoints only approximately.
    """
    wps = np.asarray(mission.waypoints, dtype=float)
    tracks = [_positions(r.log) for r in results.values()]
    allp = np.vstack([wps] + tracks)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    longest = float(np.max(hi - lo))
    longest = longest if longest > 0.0 else 1.0
    min_span = longest / 3.0
    ylim = _padded_limits(lo[1], hi[1], min_span)   # east  -> plot x
    xlim = _padded_limits(lo[0], hi[0], min_span)   # north -> plot y
    zlim = _padded_limits(lo[2], hi[2], min_span)   # depth -> plot z, inverted
    spans = np.array([ylim[1] - ylim[0], xlim[1] - xlim[0], zlim[1] - zlim[0]])
    labelled = labelled_waypoints(len(wps))
    current = _current_samples(results, wps)

    # a taller figure for a tall box, so that neither leaves wide empty margins
    tallness = spans[2] / max(spans[0], spans[1])
    fig = _new_figure(6.4, float(np.clip(3.6 + 2.4 * tallness, 4.4, 7.2)))
    ax = fig.add_subplot(projection="3d")
    ax.plot(wps[:, 1], wps[:, 0], wps[:, 2], color=_PATH_COLOR, linestyle="--",
            linewidth=1.2, marker="o", markersize=4.5, markerfacecolor="white",
            markeredgewidth=1.1, markevery=labelled.tolist(), label="Path (waypoints)",
            zorder=3)
    for i, (label, pos) in enumerate(zip(results, tracks, strict=True)):
        ax.plot(pos[:, 1], pos[:, 0], pos[:, 2], color=_method_color(i), linewidth=1.6,
                label=_display(label))
    _start_end_markers(ax, wps, three_d=True)
    spars = _run_structures(results, wps)
    handles = list(ax.get_lines())
    if spars:
        from matplotlib.patches import Patch

        angle = np.linspace(0.0, 2.0 * np.pi, 49)
        for north, east, radius in spars:
            ee = east + radius * np.sin(angle)[None, :].repeat(2, axis=0)
            nn = north + radius * np.cos(angle)[None, :].repeat(2, axis=0)
            zz = np.array([[zlim[0]], [zlim[1]]]).repeat(len(angle), axis=1)
            surface = ax.plot_surface(ee, nn, zz, color=_SPAR_FACE, alpha=0.35,
                                      linewidth=0.0, shade=False, zorder=1)
            surface.set_gid("spar")
        handles.append(Patch(facecolor=_SPAR_FACE, edgecolor=_SPAR_EDGE,
                             label=_structure_label(spars)))

    ax.set_xlim(*ylim)
    ax.set_ylim(*xlim)
    ax.set_zlim(zlim[1], zlim[0])
    ax.set_box_aspect(tuple(spans))
    ax.view_init(elev=elev, azim=azim)

    label_at, hull = _label_positions_3d(ax, wps, labelled)
    numbers = [ax.text(x, y, z, str(k), fontsize=8, color="black", ha="center",
                       va="center", zorder=5)
               for k, (x, y, z) in zip(labelled, label_at, strict=True)]
    current_label = None
    if current is not None:
        occupied = np.vstack((_occupied_points(wps, tracks), label_at[:, [1, 0, 2]]))
        current_label = _draw_current_3d(ax, current, occupied, hull, xlim, ylim, zlim)

    ax.set_xlabel("east y (m)", fontsize=_FONT_LABEL, labelpad=4)
    ax.set_ylabel("north x (m)", fontsize=_FONT_LABEL, labelpad=4)
    ax.set_zlabel("depth z (m)", fontsize=_FONT_LABEL, labelpad=4)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]))
    _style_axes(ax)
    legend = fig.legend(handles=handles, loc="outside lower center",
                        ncols=min(len(results) + 3, 4), fontsize=_FONT_LEGEND, frameon=False)

    def full_title(shown):
        return title if title is not None else _title(
            "Vehicle trajectory", mission, current, note=_thinning_note(len(wps), shown))

    fig.suptitle(full_title(labelled), fontsize=_FONT_TITLE)
    renderer = _legend_below_axis_labels(fig, ax, legend)
    kept = _declutter(fig, ax, numbers, current_label, renderer)
    fig.suptitle(full_title([t.get_text() for t in kept]), fontsize=_FONT_TITLE)
    return fig


def trajectory_views_figure(results: Mapping[str, SimulationResult], mission: Mission, *,
                            title: str | None = None) -> Figure:
    """Companion of :func:`trajectory_figure`: horizontal view and depth over time.

    Left: the horizontal plane (east ``y`` right, north ``x`` up, equal scale, m) with the
    path, the numbered waypoints (thinned as in :func:`trajectory_figure`; waypoints on
    top of each other share one number, ``"1, 7"``), start and end markers, each method's
    track, and the runs' current: for a constant field an arrow toward where it flows, put
    where it is farthest from the path, the tracks and the numbers, labelled with its
    speed (``"current 0.105 m/s"``; nothing for no current); for any other field arrows
    to scale at its samples (``current.velocity(position, t=0)``, 4 x 4 grid, median
    waypoint depth), the longest speed in the axes title.
    Right: each method's depth ``z`` (m, increasing downward) over time (s), with the depth
    of the path at the vehicle's projection on its active segment
    (:func:`path_depth_at_vehicle`) dashed in the same colour; the gap between the two is
    the vertical path-following error that the paper discusses for the proposed method far
    from the waypoints.

    Parameters
    ----------
    results : Mapping[str, SimulationResult]
        Legend label -> run (uses ``log`` columns ``t`` in s, ``x``, ``y``, ``z`` in m,
        ``target``, and ``current`` if present).
    mission : Mission
        Provides ``waypoints`` (m, NED) and ``name``.
    title : str or None, optional
        Figure title; default ``"Vehicle trajectory (<mission name> mission, current [vx,
        vy] m/s)"``.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: ``(horizontal, depth)``. In the horizontal one, ``lines`` are the path,
        one track per method, the start and the end marker; the current's artists have
        ``gid == "current"``.
    """
    wps = np.asarray(mission.waypoints, dtype=float)
    labelled = labelled_waypoints(len(wps))
    current = _current_samples(results, wps)
    fig = _new_figure(9.0, 4.4)
    ax_h, ax_d = fig.subplots(1, 2, width_ratios=(1.0, 1.25))

    ax_h.plot(wps[:, 1], wps[:, 0], color=_PATH_COLOR, linestyle="--", linewidth=1.2,
              marker="o", markersize=4.5, markerfacecolor="white", markeredgewidth=1.1,
              markevery=labelled.tolist(), label="Path (waypoints)", zorder=3)
    for i, (label, result) in enumerate(results.items()):
        log = result.log
        color = _method_color(i)
        ax_h.plot(log["y"], log["x"], color=color, linewidth=1.4, label=_display(label))
        ax_d.plot(log["t"], log["z"], color=color, linewidth=1.4)
        ax_d.plot(log["t"], path_depth_at_vehicle(log, wps), color=color, linewidth=1.0,
                  linestyle="--")
    _start_end_markers(ax_h, wps, three_d=False)
    spars = _run_structures(results, wps)
    handles = list(ax_h.get_lines())
    if spars:
        from matplotlib.patches import Circle

        for k, (north, east, radius) in enumerate(spars):
            disc = Circle((east, north), radius, facecolor=_SPAR_FACE, edgecolor=_SPAR_EDGE,
                          linewidth=1.0, zorder=2, gid="spar",
                          label=_structure_label(spars) if k == 0 else None)
            ax_h.add_patch(disc)
            if k == 0:
                handles.append(disc)

    # waypoints on top of each other in the horizontal plane share one label ("1, 7"),
    # listing the numbered ones only
    tol = 1e-6 * max(1.0, float(np.ptp(wps[:, :2])))
    _, group = np.unique(np.round(wps[:, :2] / tol).astype(np.int64), axis=0,
                         return_inverse=True)
    group = group.ravel()
    members: dict[int, list[int]] = {}
    for k in labelled:
        members.setdefault(int(group[k]), []).append(int(k))
    heads = np.array([ks[0] for ks in members.values()])
    directions = _label_offsets(wps[heads, :2], centre=wps[:, :2].mean(axis=0))
    numbers = []
    for ks, (dx, dy) in zip(members.values(), directions, strict=True):
        head = ks[0]
        numbers.append(ax_h.annotate(_group_text(ks), (wps[head, 1], wps[head, 0]),
                      xytext=(7.0 * dy, 7.0 * dx), textcoords="offset points", fontsize=8,
                      ha="left" if dy > 0.3 else ("right" if dy < -0.3 else "center"),
                      va="bottom" if dx > 0.3 else ("top" if dx < -0.3 else "center"),
                      annotation_clip=False))
    # room for the waypoint numbers: pad by 10 % of the larger span on every side
    horiz = np.vstack([wps[:, :2]] + [_positions(r.log)[:, :2] for r in results.values()])
    horiz = horiz[np.all(np.isfinite(horiz), axis=1)]
    pad = 0.1 * max(float(np.max(np.ptp(horiz, axis=0))), 1.0)
    ax_h.set_xlim(horiz[:, 1].min() - pad, horiz[:, 1].max() + pad)
    ax_h.set_ylim(horiz[:, 0].min() - pad, horiz[:, 0].max() + pad)
    ax_h.set_aspect("equal", adjustable="box")
    ax_h.set_xlabel("east y (m)", fontsize=_FONT_LABEL)
    ax_h.set_ylabel("north x (m)", fontsize=_FONT_LABEL)
    note = _thinning_note(len(wps), labelled)
    ax_h.set_title(f"Horizontal plane ({note})" if note else "Horizontal plane",
                   fontsize=_FONT_LABEL)
    if current is not None:
        # where the numbers are, roughly (they are offset in points, not in metres)
        heads_xy = wps[heads][:, [1, 0]]
        label_xy = heads_xy + 0.3 * pad * directions[:, [1, 0]]
        occupied = _occupied_points(wps, [_positions(r.log) for r in results.values()])
        current_label = _draw_current_plan(ax_h, current,
                                           np.vstack((occupied[:, [1, 0]], label_xy)))
    else:
        current_label = None

    ax_d.invert_yaxis()
    ax_d.set_xlabel("time t (s)", fontsize=_FONT_LABEL)
    ax_d.set_ylabel("depth z (m)", fontsize=_FONT_LABEL)
    ax_d.set_title("Depth over time", fontsize=_FONT_LABEL)
    if results:
        # each entry in the colour of the trace it names
        style_key = []
        for i, label in enumerate(results):
            name = "" if len(results) == 1 else f"{_display(label)}: "
            style_key += [Line2D([], [], color=_method_color(i), linewidth=1.4,
                                 label=f"{name}vehicle"),
                          Line2D([], [], color=_method_color(i), linewidth=1.0,
                                 linestyle="--", label=f"{name}path at the vehicle's position")]
        ax_d.legend(handles=style_key, fontsize=_FONT_LEGEND - 1, loc="best",
                    framealpha=0.9)
    for ax in (ax_h, ax_d):
        ax.grid(True, linewidth=0.4, alpha=0.5)
        _style_axes(ax)
    fig.legend(handles=handles, loc="outside lower center",
               ncols=min(len(results) + 3, 5), fontsize=_FONT_LEGEND, frameon=False)
    fig.suptitle(title if title is not None else _title("Vehicle trajectory", mission, current),
                 fontsize=_FONT_TITLE)
    kept = set(map(id, _declutter(fig, ax_h, numbers, current_label)))
    if len(kept) < len(numbers):
        shown = sum(len(ks) for ks, t in zip(members.values(), numbers, strict=True)
                    if id(t) in kept)
        heading = ax_h.get_title().split("\n")
        heading[0] = f"Horizontal plane ({shown} of {len(wps)} waypoints numbered)"
        ax_h.set_title("\n".join(heading), fontsize=_FONT_LABEL)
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


def energy_label(value_J: float) -> str:
    """Text of a bar of :func:`energy_by_dof_figure`: the energy (J) with a sensible precision.

    Whole joules from 10 J up (``"1221"``), one decimal below (``"2.0"``), ``"<0.1"`` for
    a positive value below 0.1 J, ``"0"`` for zero; so a near-zero bar reads as near zero
    rather than as a rounded whole number.
    """
    value = float(value_J)
    if value == 0.0:
        return "0"
    if abs(value) >= 10.0:
        return f"{value:.0f}"
    if abs(value) >= 0.1:
        return f"{value:.1f}"
    return "<0.1" if value > 0.0 else ">-0.1"


def energy_by_dof_figure(summaries: Mapping[str, Mapping], *, title: str | None = None) -> Figure:
    """Grouped bars of the propulsion energy per degree of freedom (the paper's Fig. 5).

    One group per DOF (surge, heave, pitch, yaw, from :func:`auvpf.metrics.energy_by_dof`:
    surge from ``T1 + T2``, yaw from ``T1 - T2``, heave from ``T3 + T4``, pitch from
    ``T3 - T4``), one bar per method, each bar labelled with its value
    (:func:`energy_label`) just above its top; labels of bars lower than 2 % of the tallest
    (which look like no bar) are drawn in their method's colour so that they read as that
    bar's value. The legend gives each method's total energy.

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
        :data:`DOF_ORDER`, with heights in J; ``ax.texts`` holds the value labels
        (annotations anchored at each bar's top centre), method by method.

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
        texts = ax.bar_label(bars, labels=[energy_label(v) for v in values], fontsize=8,
                             padding=2)
        for text, value in zip(texts, values, strict=True):
            if value < 0.02 * ymax:
                text.set_color(_method_color(i))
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
    Thin grey lines mark course transitions (one collection per axes; left out when there
    are more than :data:`MAX_TRANSITION_LINES`); the thrust limits ``+-T_max`` are dotted
    when ``result.vehicle`` provides them.

    Parameters
    ----------
    result : SimulationResult
        Uses ``log`` (columns ``t``, ``u_r``, ``u_r_s``, ``w_r``, ``w_r_s``, ``theta``,
        ``theta_s``, ``psi``, ``psi_s``, ``T1`` ... ``T4``, ``target``) and, if present,
        ``vehicle.T_max`` (N), ``method``, ``mission.name`` and ``current``.
    title : str or None, optional
        Figure title; default ``"Tracking (<method>, <mission> mission, current [vx, vy]
        m/s)"``.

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
        if 0 < len(switches) <= MAX_TRANSITION_LINES:
            ax.vlines(switches, 0.0, 1.0, transform=ax.get_xaxis_transform(), colors="0.75",
                      linewidth=0.6, zorder=0, gid="transitions")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        _style_axes(ax)
    if title is None:
        method = getattr(result, "method", None)
        mission = getattr(result, "mission", None)
        current = None
        if getattr(result, "current", None) is not None and mission is not None:
            current = _CurrentSamples(result.current,
                                      np.asarray(mission.waypoints, dtype=float),
                                      t_end=_run_end({"run": result}))
        title = _title("Tracking", mission, current, _display(method) if method else None)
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


def plot_run(result: SimulationResult, path: Path | str | None = None, **kwargs) -> Figure:
    """The trajectory figure of one run (:func:`trajectory_figure`), saved if ``path`` is given.

    Parameters
    ----------
    result : SimulationResult
        The run; its method names the track.
    path : path-like or None
        Where to save it (PNG, PDF ... by extension); None: not saved.
    **kwargs
        Passed on to :func:`trajectory_figure`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig = trajectory_figure({result.method: result}, result.mission, **kwargs)
    if path is not None:
        save_figure(fig, path)
    return fig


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


def write_run_figures(result: SimulationResult, path_for: Callable[[str], Path | str], *,
                      dpi: int = DPI) -> list[Path]:
    """Write the three figures of one run: the files :data:`RUN_FIGURES`, in that order.

    * ``trajectory.png``: :func:`trajectory_figure` (3D view);
    * ``trajectory_views.png``: :func:`trajectory_views_figure` (horizontal plane, depth);
    * ``time_series.png``: :func:`time_series_figure` (setpoints, thrusts).

    The run is shown under its method's name (``{result.method: result}``) on
    ``result.mission``; the figures state ``result.current``. Each file is saved with
    :func:`save_figure` (atomic, PNG, ``dpi``) to the path ``path_for(name)`` returns;
    ``path_for`` is called once per file, just before that file is written.

    Parameters
    ----------
    result : SimulationResult
        The run (``log``, ``mission``, ``method``, ``vehicle``, ``current``).
    path_for : callable
        ``name -> path`` (``pathlib.Path`` or ``str``) of the file to write, whose folder
        exists; e.g. ``OutputSet.path`` inside ``with OutputSet(out_dir) as out:`` (the
        figures are then published with the set's other files, or not at all) or
        ``lambda name: folder / name``.
    dpi : int, optional
        Resolution, default :data:`DPI` (200).

    Returns
    -------
    list of pathlib.Path
        The paths written (as ``path_for`` returned them), in the order of
        :data:`RUN_FIGURES`.

    Raises
    ------
    Exception
        Whatever drawing or saving raises (e.g. :class:`auvpf.io.OutputError`); the files
        written before stay, which an :class:`auvpf.io.OutputSet` then discards.

    Examples
    --------
    >>> with OutputSet(out_dir) as out:                       # doctest: +SKIP
    ...     write_run_figures(result, out.path)
    """
    results = {result.method: result}
    makers = {
        "trajectory.png": lambda: trajectory_figure(results, result.mission),
        "trajectory_views.png": lambda: trajectory_views_figure(results, result.mission),
        "time_series.png": lambda: time_series_figure(result),
    }
    return [save_figure(makers[name](), path_for(name), dpi=dpi) for name in RUN_FIGURES]


# --------------------------------------------------------------------------------------
# eco's trade-off
# --------------------------------------------------------------------------------------

def eco_tradeoff_figure(sweeps: Mapping[str, list[Mapping]], *,
                        baseline: Mapping[str, Mapping] | None = None,
                        title: str | None = None, energy_target: float | None = 0.8,
                        cross_track_bar_m: float | None = 0.5) -> Figure:
    """Energy against cross-track error as each of eco's knobs moves (one line per knob).

    Parameters
    ----------
    sweeps : Mapping[str, list of dict]
        Knob name (a :class:`auvpf.turns.TurnSettings` field) -> points in the order of the
        knob's values, each ``{"value", "energy_J", "cross_track_m", "completed"}`` and
        optionally ``"max_cross_track_m"``: the energy summed over the cases (J), the mean
        and the largest of their 3D cross-track errors (m), and whether every case completed
        (an incomplete point is drawn hollow). Each point is labelled with its value.
    baseline : Mapping[str, dict] or None
        Other methods over the same cases, ``{label: {"energy_J", "cross_track_m"}}``,
        drawn as single markers (e.g. ``"proposed"``, ``"los"``).
    title : str or None
    energy_target, cross_track_bar_m : float or None
        Drawn on the right panel as dashed lines: ``energy_target`` times the baseline
        ``"proposed"`` energy (if given), and the bar on the largest cross-track error (m).

    Returns
    -------
    matplotlib.figure.Figure
        Left: x the mean cross-track error (m), y the summed energy (J), with the baselines.
        Right (when the points carry ``max_cross_track_m``): eco's points only, x the largest
        cross-track error of any case, with the targets.
    """
    zoom = all("max_cross_track_m" in p for points in sweeps.values() for p in points)
    fig = _new_figure(12.0 if zoom else 7.0, 4.8)
    axes = [fig.add_subplot(1, 2 if zoom else 1, 1)]
    if zoom:
        axes.append(fig.add_subplot(1, 2, 2))
    for ax, x_key in zip(axes, ("cross_track_m", "max_cross_track_m"), strict=False):
        for i, (knob, points) in enumerate(sweeps.items()):
            color = _method_color(i + 2)
            x = [p[x_key] for p in points]
            y = [p["energy_J"] for p in points]
            ax.plot(x, y, color=color, linewidth=1.2, label=knob)
            for p in points:
                ax.plot(p[x_key], p["energy_J"], "o", color=color, markersize=5,
                        markerfacecolor=color if p.get("completed", True) else "white")
                if ax is axes[-1]:
                    ax.annotate(f"{p['value']:g}", (p[x_key], p["energy_J"]),
                                textcoords="offset points", xytext=(4, 3), fontsize=7,
                                color=color)
        ax.grid(True, alpha=0.3)
        _style_axes(ax)
    ax = axes[0]
    for j, (label, point) in enumerate((baseline or {}).items()):
        ax.plot(point["cross_track_m"], point["energy_J"], "s", color=_method_color(j),
                markersize=7, label=_display(label))
    ax.set_xlabel("mean 3D cross-track error (m)", fontsize=_FONT_LABEL)
    ax.set_ylabel("summed propulsion energy (J)", fontsize=_FONT_LABEL)
    ax.legend(fontsize=_FONT_LEGEND)
    if zoom:
        ax = axes[1]
        proposed = (baseline or {}).get("proposed")
        if energy_target is not None and proposed is not None:
            ax.axhline(energy_target * proposed["energy_J"], color="0.4", linestyle="--",
                       linewidth=1.0, label=f"{energy_target:g} x proposed")
        if cross_track_bar_m is not None:
            ax.axvline(cross_track_bar_m, color="0.4", linestyle=":", linewidth=1.0,
                       label=f"{cross_track_bar_m:g} m bar")
        ax.set_xlabel("largest 3D cross-track error of any case (m)", fontsize=_FONT_LABEL)
        ax.set_title("eco's knobs, with the targets", fontsize=_FONT_LABEL)
        ax.legend(fontsize=_FONT_LEGEND - 1, loc="center right")
    fig.suptitle(title or "Eco: energy against cross-track error as each knob moves",
                 fontsize=_FONT_TITLE)
    return fig


def plot_eco_tradeoff(sweeps: Mapping[str, list[Mapping]], path: Path | str, *,
                      baseline: Mapping[str, Mapping] | None = None,
                      title: str | None = None, dpi: int = DPI) -> Path:
    """Save :func:`eco_tradeoff_figure` to ``path`` (atomic); returns the path."""
    return save_figure(eco_tradeoff_figure(sweeps, baseline=baseline, title=title), path,
                       dpi=dpi)
