"""Figures: files written atomically as PNG, content of the axes (no simulation is run)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import matplotlib.colors as mcolors
import numpy as np
import pytest

from auvpf import plots
from auvpf.currents import ConstantCurrent
from auvpf.fossen import ssa
from auvpf.missions import inspection, make_mission
from auvpf.simulation import LOG_DTYPE, SimulationResult
from auvpf.vehicle import default_vehicle

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def mission():
    return make_mission([[0.0, 0.0, 0.0], [20.0, 0.0, 6.0], [20.0, 10.0, 3.0]],
                        name="synthetic")


def fake_result(mission, offset_m: float, method: str, n: int = 120) -> SimulationResult:
    """A run that moves along the mission's path, shifted east by ``offset_m``."""
    wps = mission.waypoints
    log = np.zeros(n, dtype=LOG_DTYPE)
    s = np.linspace(0.0, mission.n_segments, n)          # path parameter, segment units
    seg = np.minimum(s.astype(int), mission.n_segments - 1)
    frac = (s - seg)[:, None]
    pos = wps[seg] + frac * (wps[seg + 1] - wps[seg])
    log["t"] = 0.5 * np.arange(n)
    log["x"], log["y"], log["z"] = pos[:, 0], pos[:, 1] + offset_m, pos[:, 2]
    log["target"] = seg + 1
    log["u_r"] = 0.3 * (1.0 - np.exp(-log["t"] / 5.0))
    log["u_r_s"] = 0.3
    log["w_r"], log["w_r_s"] = 0.01, 0.02
    log["theta"], log["theta_s"] = -0.1, -0.12
    log["psi"] = np.linspace(2.9, 3.4, n)                 # crosses +pi, unwrapped
    log["psi_s"] = ssa(log["psi"] + 0.05)   # wrapped to [-pi, pi)
    log["T1"], log["T2"], log["T3"], log["T4"] = 2.0, 1.5, -1.0, 1.0
    log["feasible"] = True
    return SimulationResult(
        log=log, mission=mission, vehicle=default_vehicle(), method=method,
        current=ConstantCurrent(0.0417, 0.0963), current_estimate=ConstantCurrent(0.0417, 0.0963),
        completed=True, waypoints_reached=mission.n_segments, missed_waypoints=0,
        travel_time_s=float(log["t"][-1]), termination="completed", solver_fallbacks=0,
        infeasible_setpoints=0, dt=0.5)


@pytest.fixture(scope="module")
def results(mission):
    return {"Proposed": fake_result(mission, 0.4, "proposed"),
            "LOS": fake_result(mission, -0.3, "los")}


SUMMARIES = {
    "Proposed": {"mission": "lawnmower", "energy_J": 2483.1,
                 "energy_by_dof_J": {"surge": 900.0, "yaw": 300.5, "heave": 1100.0,
                                     "pitch": 182.6}},
    "LOS": {"mission": "lawnmower", "energy_J": 3053.7,
            "energy_by_dof_J": {"surge": 1500.0, "yaw": 250.2, "heave": 400.0,
                                "pitch": 903.5}},
}


def assert_png(path, min_bytes=10_000):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > min_bytes
    # nothing but the figure is left in the directory (no temporary file)
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]


# -- saving ---------------------------------------------------------------------------------

def test_plot_trajectory_writes_png(tmp_path, results, mission):
    out = plots.plot_trajectory(results, mission, tmp_path / "trajectory.png")
    assert out == tmp_path / "trajectory.png"
    assert_png(out)


def test_plot_energy_by_dof_writes_png(tmp_path):
    out = plots.plot_energy_by_dof(SUMMARIES, str(tmp_path / "energy.png"))
    assert_png(out)


def test_plot_time_series_and_views_write_png(tmp_path, results, mission):
    assert_png(plots.plot_time_series(results["LOS"], tmp_path / "ts.png"))
    (tmp_path / "ts.png").unlink()
    assert_png(plots.plot_trajectory_views(results, mission, tmp_path / "views.png"))


def test_saved_png_has_200_dpi(tmp_path):
    out = plots.plot_energy_by_dof(SUMMARIES, tmp_path / "energy.png")
    data = out.read_bytes()
    i = data.index(b"pHYs")             # pixels per metre, x and y
    ppm = int.from_bytes(data[i + 4:i + 8], "big")
    assert ppm == round(200 / 0.0254)


def test_failed_save_leaves_old_file_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "energy.png"
    target.write_bytes(b"old figure")
    fig = plots.energy_by_dof_figure(SUMMARIES)

    def broken_savefig(fname, **kwargs):
        Path(fname).write_bytes(b"half a PNG")
        raise RuntimeError("disk full")

    monkeypatch.setattr(fig, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="disk full"):
        plots.save_figure(fig, target)
    assert target.read_bytes() == b"old figure"
    assert [p.name for p in tmp_path.iterdir()] == ["energy.png"]


def test_save_replaces_existing_file(tmp_path):
    target = tmp_path / "energy.png"
    target.write_bytes(b"old figure")
    plots.plot_energy_by_dof(SUMMARIES, target)
    assert_png(target)


def test_unknown_format_rejected_before_writing(tmp_path):
    with pytest.raises(ValueError, match="xyz"):
        plots.save_figure(plots.energy_by_dof_figure(SUMMARIES), tmp_path / "energy.xyz")
    assert list(tmp_path.iterdir()) == []


def test_missing_directory_raises(tmp_path):
    with pytest.raises(OSError, match="does not exist"):
        plots.plot_energy_by_dof(SUMMARIES, tmp_path / "no" / "such" / "dir.png")


# -- trajectory -----------------------------------------------------------------------------

def test_trajectory_has_path_and_one_line_per_method(results, mission):
    fig = plots.trajectory_figure(results, mission)
    (ax,) = fig.axes
    assert len(ax.lines) == 1 + len(results)
    assert [line.get_label() for line in ax.lines] == ["Path (waypoints)", "Proposed", "LOS"]
    # east on the first plot axis, north on the second, depth on the third
    east, north, depth = ax.lines[0].get_data_3d()
    wps = mission.waypoints
    np.testing.assert_allclose(np.column_stack((north, east, depth)), wps)
    assert ax.lines[0].get_marker() == "o"
    east, north, depth = ax.lines[1].get_data_3d()
    log = results["Proposed"].log
    np.testing.assert_allclose(np.column_stack((north, east, depth)),
                               np.column_stack((log["x"], log["y"], log["z"])))
    # waypoints numbered 0 .. N_w
    assert sorted(t.get_text() for t in ax.texts) == [str(k) for k in range(len(wps))]
    legend_texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend_texts == ["Path (waypoints)", "Proposed", "LOS"]


def test_trajectory_depth_axis_inverted_and_labelled(results, mission):
    (ax,) = plots.trajectory_figure(results, mission).axes
    top, bottom = ax.get_zlim()
    assert top > bottom                    # depth grows downward
    assert bottom <= 0.0 and top >= 6.0    # all of the path is inside the limits
    assert ax.get_zlabel() == "depth z (m)"
    assert ax.get_xlabel() == "east y (m)" and ax.get_ylabel() == "north x (m)"


def test_trajectory_box_aspect_follows_data(results, mission):
    (ax,) = plots.trajectory_figure(results, mission).axes
    box = np.asarray(ax.get_box_aspect())
    spans = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
    np.testing.assert_allclose(box / box.max(), spans / spans.max(), rtol=1e-6)
    assert spans[1] == pytest.approx(spans.max())   # 20 m north is the longest extent


def test_trajectory_path_only_and_title(mission):
    fig = plots.trajectory_figure({}, mission)
    assert len(fig.axes[0].lines) == 1
    assert "synthetic" in fig.get_suptitle()


def test_views_figure(results):
    m = inspection()
    res = {"Proposed": fake_result(m, 0.2, "proposed")}
    fig = plots.trajectory_views_figure(res, m)
    ax_h, ax_d = fig.axes
    assert ax_d.yaxis_inverted()
    assert ax_d.get_ylabel() == "depth z (m)"
    # WP0, WP6 and WP12 coincide in the horizontal plane: one label for the three
    labels = {t.get_text() for t in ax_h.texts}
    assert "0, 6, 12" in labels and "1, 7" in labels
    assert len(ax_h.lines) == 2 and len(ax_d.lines) == 2


def test_path_depth_at_vehicle():
    wps = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 10.0], [10.0, 10.0, 0.0]])
    log = np.zeros(4, dtype=LOG_DTYPE)
    log["x"] = [5.0, 12.0, 10.0, -3.0]
    log["y"] = [0.0, 0.0, 5.0, 0.0]
    log["z"] = [5.0, 0.0, 5.0, 0.0]
    log["target"] = [1, 1, 2, 1]
    np.testing.assert_allclose(plots.path_depth_at_vehicle(log, wps),
                               [5.0, 6.0, 5.0, 0.0])
    # 2nd sample: projection of (12, 0, 0) on (0,0,0)-(10,0,10) is s = 0.6


# -- energy per DOF -------------------------------------------------------------------------

def test_bar_heights_equal_energies():
    fig = plots.energy_by_dof_figure(SUMMARIES)
    (ax,) = fig.axes
    assert len(ax.containers) == len(SUMMARIES)
    for container, summary in zip(ax.containers, SUMMARIES.values(), strict=True):
        heights = [bar.get_height() for bar in container]
        expected = [summary["energy_by_dof_J"][d] for d in plots.DOF_ORDER]
        np.testing.assert_allclose(heights, expected)
    assert [t.get_text() for t in ax.get_xticklabels()] == ["Surge", "Heave", "Pitch", "Yaw"]
    assert ax.get_ylabel() == "energy (J)"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["Proposed (total 2483.1 J)", "LOS (total 3053.7 J)"]
    assert "lawnmower" in fig.get_suptitle()


def test_total_defaults_to_sum_of_dofs():
    summaries = {"A": {"energy_by_dof_J": {"surge": 1.0, "yaw": 2.0, "heave": 3.0,
                                           "pitch": 4.5}}}
    (ax,) = plots.energy_by_dof_figure(summaries).axes
    assert ax.get_legend().get_texts()[0].get_text() == "A (total 10.5 J)"


def test_energy_input_errors():
    with pytest.raises(ValueError, match="at least one"):
        plots.energy_by_dof_figure({})
    with pytest.raises(ValueError, match="pitch"):
        plots.energy_by_dof_figure({"A": {"energy_by_dof_J": {"surge": 1.0, "yaw": 1.0,
                                                             "heave": 1.0}}})
    with pytest.raises(ValueError, match="energy_by_dof_J"):
        plots.energy_by_dof_figure({"A": {"energy_J": 1.0}})


def test_simulation_method_names_shown_as_display_names(mission):
    res = {"proposed": fake_result(mission, 0.0, "proposed"),
           "los": fake_result(mission, 0.1, "los")}
    (ax,) = plots.trajectory_figure(res, mission).axes
    assert [ln.get_label() for ln in ax.lines[1:]] == ["Proposed", "LOS"]
    fig = plots.energy_by_dof_figure({"los": SUMMARIES["LOS"], "other": SUMMARIES["LOS"]})
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts == ["LOS (total 3053.7 J)", "other (total 3053.7 J)"]


def test_method_colours_agree_between_figures(results, mission):
    (ax3d,) = plots.trajectory_figure(results, mission).axes
    (axbar,) = plots.energy_by_dof_figure(SUMMARIES).axes
    for line, container in zip(ax3d.lines[1:], axbar.containers, strict=True):
        assert mcolors.same_color(line.get_color(), container[0].get_facecolor())


# -- time series ----------------------------------------------------------------------------

def test_time_series_setpoints_and_thrusts(results):
    result = results["Proposed"]
    fig = plots.time_series_figure(result)
    assert len(fig.axes) == 6
    (ax_u, ax_w), (ax_psi, ax_theta), (ax_th, ax_tv) = np.reshape(fig.axes, (3, 2))
    log = result.log
    np.testing.assert_allclose(ax_u.lines[0].get_ydata(), log["u_r"])
    np.testing.assert_allclose(ax_u.lines[1].get_ydata(), log["u_r_s"])
    np.testing.assert_allclose(ax_w.lines[1].get_ydata(), log["w_r_s"])
    np.testing.assert_allclose(ax_theta.lines[1].get_ydata(), np.degrees(log["theta_s"]))
    # the yaw setpoint is drawn next to the (unwrapped) yaw, not 360 deg away
    psi, psi_s = ax_psi.lines[0].get_ydata(), ax_psi.lines[1].get_ydata()
    np.testing.assert_allclose(psi_s - psi, math.degrees(0.05), atol=1e-9)
    assert [ln.get_label() for ln in ax_th.lines[:2]] == ["$T_1$", "$T_2$"]
    np.testing.assert_allclose(ax_tv.lines[1].get_ydata(), log["T4"])
    # +-T_max drawn on both thrust panels
    t_max = result.vehicle.T_max
    for ax in (ax_th, ax_tv):
        levels = sorted(ln.get_ydata()[0] for ln in ax.lines[2:4])
        assert levels == pytest.approx([-t_max, t_max])
    assert ax_th.get_ylabel() == "thrust (N)" and ax_th.get_xlabel() == "time t (s)"
    assert fig.get_suptitle() == "Tracking (Proposed, synthetic mission)"


def test_time_series_without_vehicle(results):
    log = results["LOS"].log

    class Bare:
        pass

    bare = Bare()
    bare.log = log
    fig = plots.time_series_figure(bare)
    assert fig.get_suptitle() == "Tracking"
    # no thrust limits without a vehicle: besides T1, T2 only the course-transition line
    others = [ln for ln in fig.axes[4].lines if not ln.get_label().startswith("$T")]
    assert len(others) == 1
    assert np.ptp(others[0].get_xdata()) == 0.0     # vertical, at the transition
    assert others[0].get_xdata()[0] == log["t"][np.flatnonzero(np.diff(log["target"]))[0] + 1]


# -- no global state ------------------------------------------------------------------------

def test_import_and_plotting_leave_pyplot_and_backend_alone(tmp_path):
    code = (
        "import sys, matplotlib\n"
        "matplotlib.use('svg')\n"
        "import auvpf, auvpf.plots as p\n"
        "from auvpf.missions import lawnmower\n"
        "p.plot_trajectory({}, lawnmower(), sys.argv[1])\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend()\n")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "t.png")], check=True)
    assert (tmp_path / "t.png").read_bytes()[:8] == PNG_MAGIC
