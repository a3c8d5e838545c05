"""Figure tests: the objects are there, and no two texts overlap.

Text extents are those of the saved picture: the figure is laid out by the Agg renderer
(:func:`auvpf.plots.laid_out_renderer`) and each text measured with ``get_window_extent``
(a 3D text through :func:`auvpf.plots.text_extent`, which projects it first). No simulation
is run: the logs are synthetic (``tests/test_plots.py``'s ``fake_result``).
"""

from __future__ import annotations

import itertools
import re

import matplotlib.colors as mcolors
import numpy as np
import pytest
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from test_plots import fake_result

from auvpf import plots
from auvpf.currents import ConstantCurrent, CylinderFlow, SumCurrent, TidalCurrent
from auvpf.missions import inspection, lawnmower, make_mission

SPAR = CylinderFlow(free_stream_mps=(0.0417, 0.0963), center_m=(7.0, 7.0), radius_m=3.0)


def drawn_texts(fig):
    """Every text of the picture: fixed ones (ticks, axis labels, titles, legends) and the
    axes' own (waypoint numbers, the current's label, bar labels)."""
    texts = list(plots.fixed_texts(fig))
    for ax in fig.axes:
        texts += [t for t in ax.texts if t.get_visible() and t.get_text()]
    return texts


def overlaps(fig) -> list[tuple[str, str]]:
    renderer = plots.laid_out_renderer(fig)
    boxes = [(t.get_text(), plots.text_extent(t, renderer)) for t in drawn_texts(fig)]
    # a 3D axis keeps labels of ticks beyond its ends far off the page, undrawn
    boxes = [(text, box) for text, box in boxes if box.overlaps(fig.bbox)]
    return [(a, b) for (a, box_a), (b, box_b) in itertools.combinations(boxes, 2)
            if box_a.overlaps(box_b)]


def survey(n: int = 200, rows: int = 10):
    """A dense lawnmower survey: ``n`` waypoints in ``rows`` rows 4 m apart."""
    per = n // rows
    points = []
    for r in range(rows):
        xs = np.linspace(0.0, 60.0, per)
        points += [[x, 4.0 * r, 3.0] for x in (xs[::-1] if r % 2 else xs)]
    return make_mission(np.array(points), name="survey200")


def helix(n: int = 200):
    """``n`` waypoints on a descending octagon: 25 stacks of waypoints in the plan view."""
    i = np.arange(n)
    angle = 2.0 * np.pi * i / 8.0
    return make_mission(np.column_stack((10.0 * np.cos(angle), 10.0 * np.sin(angle), 0.2 * i)),
                        name="helix200")


MISSIONS = {"lawnmower": lawnmower, "inspection": inspection, "survey200": survey,
            "helix200": helix}


# ---------------------------------------------------------------------- no overlaps
@pytest.mark.parametrize("name", list(MISSIONS))
@pytest.mark.parametrize("figure", ["trajectory", "views", "time_series"])
def test_no_two_texts_overlap(name, figure):
    mission = MISSIONS[name]()
    results = {"proposed": fake_result(mission, 0.3, "proposed", n=400),
               "los": fake_result(mission, -0.3, "los", n=400)}
    if figure == "trajectory":
        fig = plots.trajectory_figure(results, mission)
    elif figure == "views":
        fig = plots.trajectory_views_figure(results, mission)
    else:
        fig = plots.time_series_figure(results["proposed"])
    assert overlaps(fig) == []


def test_200_waypoint_plan_view_numbers_a_readable_subset():
    mission = survey()
    fig = plots.trajectory_views_figure({"los": fake_result(mission, 0.0, "los")}, mission)
    ax_h = fig.axes[0]
    numbers = [t.get_text() for t in ax_h.texts if t.get_gid() != "current"]
    assert "0" in numbers and "199" in numbers          # the ends are always numbered
    assert 10 <= len(numbers) <= plots.MAX_WAYPOINT_LABELS
    assert ax_h.get_title() == f"Horizontal plane ({len(numbers)} of 200 waypoints numbered)"
    assert overlaps(fig) == []


def test_stacked_waypoints_share_one_short_label():
    mission = helix()
    fig = plots.trajectory_views_figure({"los": fake_result(mission, 0.0, "los")}, mission)
    numbers = [t.get_text() for t in fig.axes[0].texts if t.get_gid() != "current"]
    assert numbers and all(len(n.split(", ")) <= 4 for n in numbers), numbers
    assert any("..." in n for n in numbers)
    assert plots._group_text([1, 7]) == "1, 7"
    assert plots._group_text([0, 8, 16, 24]) == "0, 8, ..., 24"


@pytest.mark.parametrize("name", list(MISSIONS))
def test_current_label_clear_of_tick_labels(name):
    mission = MISSIONS[name]()
    results = {"proposed": fake_result(mission, 0.3, "proposed", n=400)}
    for fig in (plots.trajectory_figure(results, mission),
                plots.trajectory_views_figure(results, mission)):
        renderer = plots.laid_out_renderer(fig)
        ax = fig.axes[0]
        (label,) = [t for t in ax.texts if t.get_gid() == "current" and t.get_text()]
        box = plots.text_extent(label, renderer)
        axes = [ax.xaxis, ax.yaxis] + ([ax.zaxis] if hasattr(ax, "zaxis") else [])
        ticks = [t for axis in axes for t in [*plots.drawn_ticklabels(axis), axis.label]
                 if t.get_visible() and t.get_text()]
        assert ticks
        for tick in ticks:
            assert not box.overlaps(plots.text_extent(tick, renderer)), tick.get_text()


def test_inspection_legend_clear_of_axis_labels():
    mission = inspection()
    results = {"proposed": fake_result(mission, 0.3, "proposed", n=400),
               "los": fake_result(mission, -0.3, "los", n=400)}
    fig = plots.trajectory_figure(results, mission)
    renderer = plots.laid_out_renderer(fig)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()][:3] == ["Path (waypoints)", "Proposed",
                                                               "LOS"]
    (ax,) = fig.axes
    labels = [axis.label for axis in (ax.xaxis, ax.yaxis, ax.zaxis)]
    ticks = [t for axis in (ax.xaxis, ax.yaxis, ax.zaxis) for t in plots.drawn_ticklabels(axis)]
    frame = legend.get_window_extent(renderer)
    for text in labels + ticks:
        assert not frame.overlaps(text.get_window_extent(renderer)), text.get_text()


# ---------------------------------------------------------------------- the spar
def test_spar_is_drawn_in_the_spar_run():
    mission = inspection()
    results = {"proposed": fake_result(mission, 0.0, "proposed", current=SPAR)}
    fig = plots.trajectory_views_figure(results, mission)
    ax_h = fig.axes[0]
    (disc,) = [p for p in ax_h.patches if p.get_gid() == "spar"]
    assert isinstance(disc, Circle)
    assert disc.center == (7.0, 7.0) and disc.radius == 3.0       # east, north (m)
    assert "spar (radius 3 m)" in [t.get_text() for t in fig.legends[0].get_texts()]
    fig3d = plots.trajectory_figure(results, mission)
    (ax,) = fig3d.axes
    (surface,) = [c for c in ax.collections if c.get_gid() == "spar"]
    assert "spar (radius 3 m)" in [t.get_text() for t in fig3d.legends[0].get_texts()]
    # no spar without one
    plain = {"proposed": fake_result(mission, 0.0, "proposed")}
    assert not [p for p in plots.trajectory_views_figure(plain, mission).axes[0].patches
                if p.get_gid() == "spar"]
    # in a sum too
    summed = {"proposed": fake_result(
        mission, 0.0, "proposed", current=SumCurrent([SPAR, ConstantCurrent(0.01, 0.0)]))}
    assert plots.structures(summed["proposed"].current) == [(7.0, 7.0, 3.0)]


def test_spar_of_a_netcdf_field_is_found_from_its_dry_nodes(tmp_path):
    from auvpf.currents.netcdf import open_netcdf_current, write_sample_netcdf

    axis = np.arange(-15.0, 29.01, 0.5)
    path = tmp_path / "spar.nc"
    write_sample_netcdf(path, SPAR, (43.2, 7.3), x_m=axis, y_m=axis)
    field = open_netcdf_current(path, (43.2, 7.3))
    ((north, east, radius),) = plots.structures(field, depth_m=10.0)
    assert north == pytest.approx(7.0, abs=0.05) and east == pytest.approx(7.0, abs=0.05)
    assert radius == pytest.approx(3.0, abs=0.15)
    mission = inspection()
    fig = plots.trajectory_views_figure(
        {"proposed": fake_result(mission, 0.0, "proposed", current=field)}, mission)
    assert [p for p in fig.axes[0].patches if p.get_gid() == "spar"]


# ---------------------------------------------------------------------- titles, legends
def test_tide_title_reads_a_real_range():
    mission = lawnmower()
    tide = TidalCurrent(mean_mps=(0.02, 0.03, 0.0),
                        constituents=[{"amplitude_mps": (0.08, 0.04, 0.0),
                                       "period_s": 44714.0, "phase_deg": 0.0}])
    result = fake_result(mission, 0.0, "proposed", n=4000, current=tide)  # 2000 s
    title = plots.time_series_figure(result).get_suptitle()
    lo, hi = re.search(r"current tidal, ([0-9.]+)-([0-9.]+) m/s", title).groups()
    assert lo != hi
    speeds = [np.linalg.norm(tide.velocity(np.zeros(3), t)) for t in np.linspace(0, 1999.5, 99)]
    assert float(lo) == pytest.approx(min(speeds), rel=5e-3)
    assert float(hi) == pytest.approx(max(speeds), rel=5e-3)
    assert plots.speed_range([0.1221, 0.1224]) == "0.1221-0.1224 m/s"
    assert plots.speed_range([0.122, 0.122]) == "constant 0.122 m/s"
    assert plots.speed_range([np.nan]) == "no finite samples"
    # a tide that does not change over the run reads "constant"
    still = TidalCurrent(mean_mps=(0.1, 0.05, 0.0), constituents=[])
    fig = plots.trajectory_views_figure(
        {"los": fake_result(mission, 0.0, "los", current=still)}, mission)
    assert "current tidal, constant 0.112 m/s" in fig.get_suptitle()


def _same_colour(a, b) -> bool:
    return np.allclose(mcolors.to_rgba(a), mcolors.to_rgba(b))


@pytest.mark.parametrize("methods", [["proposed"], ["proposed", "los"]])
def test_legend_colours_match_their_traces(methods):
    mission = lawnmower()
    results = {m: fake_result(mission, 0.2 * i, m) for i, m in enumerate(methods)}
    fig = plots.trajectory_views_figure(results, mission)
    figures = [fig, plots.trajectory_figure(results, mission),
               plots.time_series_figure(results[methods[0]])]
    for f in figures:
        legends = [*f.legends, *[ax.get_legend() for ax in f.axes if ax.get_legend()]]
        for legend in legends:
            axes = f.axes if legend in f.legends else [legend.axes]
            drawn = [(line.get_color(), line.get_linestyle()) for ax in axes
                     for line in ax.get_lines()]
            for handle in legend.legend_handles:
                if not isinstance(handle, Line2D) or handle.get_linestyle() == "None":
                    continue   # markers and patches
                assert any(_same_colour(handle.get_color(), c) and handle.get_linestyle() == s
                           for c, s in drawn), (legend.get_texts(), handle.get_color())
