"""The sea surface: z = 0. A vehicle pushed out of the water ends its run ``surfaced``, and no
current field is sampled above the surface (each holds its surface value there).
"""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from auvpf import cli
from auvpf.controllers import ControllerSettings, make_controller
from auvpf.currents import (
    ConstantCurrent,
    CylinderFlow,
    GaussMarkovCurrent,
    ShearCurrent,
    SumCurrent,
    TidalCurrent,
    make_grid_arrays,
)
from auvpf.currents.grid import GriddedCurrent, TangentPlane
from auvpf.missions import make_mission
from auvpf.simulation import SURFACE_MARGIN_M, TERMINATIONS, SimulationSettings, simulate
from auvpf.vehicle import default_vehicle

TINY = ("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [6, 0, 1]\n"
        "acceptance_radius_m: 2.0\nlookahead_m: 2.0\n")


def _grid():
    """A grid whose levels start 0.5 m down, sheared with depth."""
    x = y = np.array([-50.0, 0.0, 50.0])
    z = np.array([0.5, 5.0, 20.0])
    vel = np.zeros((1, 3, 3, 3, 3))
    vel[0, :, :, :, 0] = np.array([0.3, 0.2, 0.0])[:, None, None]
    vel[0, :, :, :, 2] = np.array([0.01, 0.02, 0.0])[:, None, None]
    return GriddedCurrent(make_grid_arrays(x, y, z, np.zeros(1), vel, "test"),
                          TangentPlane(43.2, 7.3), None, "test", {}, False)


FIELDS = {
    "constant": ConstantCurrent(0.02, 0.03, 0.01),
    "tidal": TidalCurrent(mean_mps=(0.02, 0.03, 0.0),
                          constituents=[{"amplitude_mps": (0.05, 0.01, 0.0),
                                         "period_s": 44714.0, "phase_deg": 0.0}]),
    "shear": ShearCurrent(profile="power", surface_mps=(0.3, 0.1, 0.0),
                          bottom_mps=(0.0, 0.0, 0.0), depth_m=40.0),
    "cylinder": CylinderFlow(free_stream_mps=(0.1, 0.05), center_m=(7.0, 7.0), radius_m=3.0),
    "gauss_markov": GaussMarkovCurrent(mean_mps=(0.02, 0.02, 0.0), sigma_mps=(0.01, 0.01, 0.0),
                                       time_constant_s=600.0, seed=1),
    "grid": _grid(),
}
FIELDS["sum"] = SumCurrent((FIELDS["shear"], FIELDS["grid"]))


@settings(max_examples=60)
@given(kind=st.sampled_from(sorted(FIELDS)), x=st.floats(-20.0, 20.0),
       y=st.floats(-20.0, 20.0), above=st.floats(1e-6, 1e4), t=st.floats(0.0, 3000.0))
def test_above_the_surface_every_field_holds_its_surface_value(kind, x, y, above, t):
    field = FIELDS[kind]
    surface = field.velocity(np.array([x, y, 0.0]), t)
    up = field.velocity(np.array([x, y, -above]), t)
    assert np.array_equal(up, surface, equal_nan=True)
    grad = field.gradient(np.array([x, y, -above]), t)
    assert np.all(np.nan_to_num(grad[:, 2]) == 0.0)  # no vertical shear above the surface


def test_surfaced_is_a_termination():
    assert "surfaced" in TERMINATIONS


def test_an_upwelling_ends_the_run_surfaced_not_885_m_above_the_sea():
    mission = make_mission([[0, 0, 0], [20, 0, 8]], name="climb")
    v = default_vehicle()
    ctrl = make_controller("proposed", v, ControllerSettings().for_mission(mission))
    res = simulate(v, mission, ctrl, ConstantCurrent(0.0, 0.0, -0.5),
                   settings=SimulationSettings(max_time_s=600.0))
    assert res.termination == "surfaced" and not res.completed
    # the log ends within a step of the surface margin (0.5 m/s * 0.1 s per step)
    assert res.log["z"].min() >= -SURFACE_MARGIN_M - 0.1
    assert res.log["t"][-1] < 60.0


def test_a_buoyant_start_at_the_surface_does_not_count_as_surfacing():
    # DROP-Sphere is buoyant and starts at z = 0: it breaks the surface a little, not by 1 m
    mission = make_mission([[0, 0, 0], [8, 0, 0], [8, 8, 0]], name="at the surface")
    v = default_vehicle()
    ctrl = make_controller("los", v, ControllerSettings().for_mission(mission))
    res = simulate(v, mission, ctrl, ConstantCurrent(0.0417, 0.0963))
    assert res.termination == "completed"
    assert res.log["z"].min() > -SURFACE_MARGIN_M


def test_the_cli_says_surfaced_exit_3_outputs_written(tmp_path, capsys):
    mission = tmp_path / "tiny.yaml"
    mission.write_text(TINY)
    field = tmp_path / "up.yaml"
    field.write_text("kind: constant\nvelocity_mps: [0.0, 0.0, -0.5]\n")
    out = tmp_path / "out"
    code = cli.main(["run", "--mission", str(mission), "--method", "los", "--current-field",
                     str(field), "--out", str(out)])
    err = capsys.readouterr().err.splitlines()
    assert code == 3
    assert len(err) == 1 and err[0].startswith("error: ") and "surfaced" in err[0], err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["termination"] == "surfaced" and summary["completed"] is False
    assert (out / "trajectory.csv").exists()
