"""Currents that vary in space and time, in the closed loop and through the CLI.

* Passive drifters: a neutrally buoyant vehicle (W = B, CG = CB) with its thrusters off,
  released at rest relative to the water, moves with the water. Its track must follow a fluid
  particle integrated on its own by a tight-tolerance ODE solver within 1 cm over 600 s, in a
  tidal field and in the potential flow around a cylinder. Without the plant's current
  acceleration terms it does not (the tests check that too, so they can fail).
* A uniform current given as a CMEMS-like or a HYCOM-like NetCDF file gives the same energy
  and travel time as ``--current`` within 0.5 %, for both missions and both methods.
* An analytic field and the same field sampled into NetCDF agree within 2 %.
* Bad current-field input: one ``error:`` line, exit 2, nothing written.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auvpf import cli
from auvpf.controllers import ControllerSettings, make_controller
from auvpf.currents import ConstantCurrent, CylinderFlow, TidalCurrent, write_sample_netcdf
from auvpf.metrics import summarize
from auvpf.missions import get_mission
from auvpf.simulation import SimulationSettings, plant_step, simulate
from auvpf.vehicle import default_vehicle

pytestmark = pytest.mark.slow
xr = pytest.importorskip("xarray")

DRIFT_S = 600.0
DT = 0.1


def _neutral_vehicle():
    """DROP-Sphere made neutrally buoyant with CG = CB (no restoring force or moment)."""
    v = default_vehicle()
    return dataclasses.replace(v, W=v.B, x_g=v.x_b, y_g=v.y_b, z_g=v.z_b)


def _drift(field, start, plant_step_fn=plant_step, vehicle=None):
    vehicle = _neutral_vehicle() if vehicle is None else vehicle
    x = np.zeros(12)
    x[0:3] = start
    track = [x[0:3].copy()]
    for k in range(int(DRIFT_S / DT)):
        x = plant_step_fn(vehicle, x, np.zeros(4), field, k * DT, DT, 4)
        track.append(x[0:3].copy())
    return np.array(track)


def _particle(field, start):
    times = np.arange(int(DRIFT_S / DT) + 1) * DT
    sol = solve_ivp(lambda t, p: field.velocity(p, t), (0.0, DRIFT_S), np.asarray(start, float),
                    t_eval=times, rtol=1e-11, atol=1e-12, method="DOP853")
    return sol.y.T


TIDE = TidalCurrent(mean_mps=(0.02, 0.03, 0.0), constituents=(
    {"amplitude_mps": (0.08, 0.04, 0.0), "period_s": 44714.0, "phase_deg": 0.0},
    {"amplitude_mps": (0.10, -0.05, 0.0), "period_s": 600.0, "phase_deg": 30.0}))
SPAR = CylinderFlow(free_stream_mps=(0.1, 0.02), center_m=(7.0, 7.0), radius_m=3.0)


@pytest.mark.parametrize("field, start", [(TIDE, (0.0, 0.0, 5.0)),
                                          (SPAR, (-30.0, 3.5, 5.0))],
                         ids=["tidal", "cylinder"])
def test_passive_drifter_follows_a_fluid_particle(field, start):
    track = _drift(field, start)
    particle = _particle(field, start)
    error = np.max(np.linalg.norm(track - particle, axis=1))
    assert error < 0.01, error
    # the particle really was carried: metres, and round the cylinder
    assert np.linalg.norm(particle[-1] - particle[0]) > 10.0


def test_without_the_froude_krylov_force_the_drifter_lags():
    # The plant with the fluid-acceleration force removed (m_f = 0: the rigid-body term only)
    # no longer carries the neutrally buoyant body with the water.
    from auvpf.fossen import rk4
    from auvpf.vehicle import plant_derivative_varying

    vehicle = _neutral_vehicle()
    plant = vehicle.plant_arrays.copy()
    plant[0]["m_f"] = 0.0

    def no_fk_step(_vehicle, x, thrusts, field, t, dt, substeps):
        def f(ts, xs, _args):
            p = xs[0:3]
            return plant_derivative_varying(ts, xs, (plant, thrusts, field.velocity(p, ts),
                                                     field.gradient(p, ts),
                                                     field.time_derivative(p, ts)))
        h = dt / substeps
        for i in range(substeps):
            x = rk4.py_func(f, t + i * h, x, h, None)
        return x

    track = _drift(TIDE, (0.0, 0.0, 5.0), plant_step_fn=no_fk_step, vehicle=vehicle)
    particle = _particle(TIDE, (0.0, 0.0, 5.0))
    assert np.max(np.linalg.norm(track - particle, axis=1)) > 0.1


def test_current_acceleration_terms_against_the_dense_form():
    from auvpf.fossen import Rzyx, gvect
    from auvpf.vehicle import mass_matrix, plant_derivative_varying, rigid_body_mass_matrix

    v = default_vehicle()
    rng = np.random.default_rng(4)
    for _ in range(5):
        x = np.zeros(12)
        x[3:6] = rng.uniform(-0.3, 0.3, 3)
        x[6:9] = rng.uniform(-0.2, 0.2, 3)
        V = rng.uniform(-0.1, 0.1, 3)
        G = rng.uniform(-0.01, 0.01, (3, 3))
        dVdt = rng.uniform(-1e-3, 1e-3, 3)
        out = plant_derivative_varying(0.0, x, (v.plant_arrays, np.zeros(4), V, G, dVdt))
        R = Rzyx(*x[3:6])
        p_dot = R @ x[6:9] + V
        a_b = R.T @ (dVdt + G @ p_dot)
        m_f = v.m * v.B / v.W
        extra = -rigid_body_mass_matrix(v)[:, 0:3] @ a_b + np.r_[m_f * a_b,
                                                                 m_f * np.cross(v.r_b, a_b)]
        M = mass_matrix(v)
        nu = x[6:12]
        from auvpf.fossen import m2c

        rhs = extra - m2c(M, nu) @ nu - np.diag([v.X_u, v.Y_v, v.Z_w, v.K_p, v.M_q, v.N_r]) @ nu \
            - gvect(v.W, v.B, x[4], x[3], v.r_g, v.r_b)
        np.testing.assert_allclose(out[0:3], p_dot, atol=1e-14)
        np.testing.assert_allclose(out[6:12], np.linalg.solve(M, rhs), atol=1e-12)


# ---------------------------------------------------------------------- NetCDF vs --current
UNIFORM = (0.0417, 0.0963)  # north, east (m/s)


def _cmems(tmp_path):
    from test_netcdf import cmems_file

    depths = [0.494, 2.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0]
    times = np.datetime64("2024-05-01T00:00") + np.arange(3) * np.timedelta64(2, "h")
    return cmems_file(tmp_path / "cmems.nc", uo=UNIFORM[1], vo=UNIFORM[0], times=times,
                      depths=depths), "43.2,7.3"


def _hycom(tmp_path):
    from test_netcdf import hycom_file

    depth = [0.0, 2.0, 5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0]
    return hycom_file(tmp_path / "hycom.nc", water_u=UNIFORM[1], water_v=UNIFORM[0],
                      depth=depth), "-33.75,-70.0"


def _summary(out):
    return json.loads((out / "summary.json").read_text())


CASES = [(mission, method) for mission in ("lawnmower", "inspection")
         for method in ("proposed", "los")]


@pytest.fixture(scope="module")
def constant_runs(tmp_path_factory):
    """The ``--current`` summary of each case, run once for both NetCDF layouts."""
    folder = tmp_path_factory.mktemp("constant")
    summaries = {}
    for mission, method in CASES:
        out = folder / f"c-{mission}-{method}"
        code = cli.main(["run", "--mission", mission, "--method", method, "--current",
                         f"{UNIFORM[0]},{UNIFORM[1]}", "--out", str(out), "--no-figures"])
        summaries[mission, method] = code, _summary(out)
    return summaries


@pytest.mark.parametrize("layout", [_cmems, _hycom], ids=["cmems", "hycom"])
def test_uniform_netcdf_current_matches_the_constant_current(layout, constant_runs, tmp_path,
                                                             capsys):
    path, origin = layout(tmp_path)
    for mission, method in CASES:
        code, sa = constant_runs[mission, method]
        assert code == 0
        b = tmp_path / f"f-{mission}-{method}"
        assert cli.main(["run", "--mission", mission, "--method", method,
                         "--current-field", str(path), "--origin", origin,
                         "--out", str(b), "--no-figures"]) == 0
        sb = _summary(b)
        for key in ("energy_J", "travel_time_s"):
            assert sb[key] == pytest.approx(sa[key], rel=5e-3), (mission, method, key)
        assert sb["current_field"]["kind"] == "netcdf"
        assert sb["current_field"]["file"] == str(path)
        assert sb["current_field"]["origin_deg"] == pytest.approx(
            [float(c) for c in origin.split(",")])
    capsys.readouterr()


def test_analytic_field_and_its_netcdf_sample_agree(tmp_path):
    mission = get_mission("inspection")
    spar = CylinderFlow(free_stream_mps=(0.0417, 0.0963), center_m=(7.0, 7.0), radius_m=3.0)
    path = tmp_path / "spar.nc"
    write_sample_netcdf(path, spar, (43.2, 7.3), x_m=np.arange(-12.0, 26.01, 0.5),
                        y_m=np.arange(-12.0, 26.01, 0.5), depth_m=(0.494, 30.0))
    from auvpf.currents import load_current_field

    sampled = load_current_field(path, origin=(43.2, 7.3))
    v = default_vehicle()
    out = {}
    for name, field in (("analytic", spar), ("sampled", sampled)):
        ctrl = make_controller("proposed", v, ControllerSettings().for_mission(mission))
        out[name] = summarize(simulate(v, mission, ctrl, field))
        assert out[name]["completed"], name
    for key in ("energy_J", "travel_time_s"):
        assert out["sampled"][key] == pytest.approx(out["analytic"][key], rel=0.02), key


def test_segment_knowledge_differs_from_local_in_the_spar_flow():
    mission = get_mission("inspection")
    v = default_vehicle()
    runs = {}
    for knowledge in ("local", "segment"):
        ctrl = make_controller("proposed", v, ControllerSettings().for_mission(mission))
        runs[knowledge] = summarize(simulate(
            v, mission, ctrl, SPAR, settings=SimulationSettings(current_knowledge=knowledge)))
        assert runs[knowledge]["completed"]
    assert runs["local"]["energy_J"] != runs["segment"]["energy_J"]
    # for a constant current the two are the same run
    const = {}
    for knowledge in ("local", "segment"):
        ctrl = make_controller("los", v, ControllerSettings().for_mission(mission))
        const[knowledge] = summarize(simulate(
            v, mission, ctrl, ConstantCurrent(0.05, 0.02),
            settings=SimulationSettings(current_knowledge=knowledge)))
    assert const["local"]["energy_J"] == const["segment"]["energy_J"]


def test_a_run_into_the_cylinder_ends_with_a_clear_reason():
    # a path straight through the spar: the run stops where the current is undefined
    mission = get_mission("lawnmower")
    pile = CylinderFlow(free_stream_mps=(0.0, 0.0), center_m=(15.0, 0.0), radius_m=3.0)
    v = default_vehicle()
    ctrl = make_controller("los", v, ControllerSettings().for_mission(mission))
    res = simulate(v, mission, ctrl, pile)
    assert res.termination == "outside_current_field" and not res.completed
    assert np.all(np.isfinite(res.log["V_c_x"]))


# ---------------------------------------------------------------------- bad input
def _one_error(capsys, *needles):
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.fixture
def tide_file(tmp_path):
    path = tmp_path / "tide.yaml"
    path.write_text("kind: tidal\nmean_mps: [0.02, 0.03, 0.0]\nconstituents:\n"
                    "  - amplitude_mps: [0.08, 0.04, 0.0]\n    period_s: 44714.0\n"
                    "    phase_deg: 0.0\n")
    return path


@pytest.mark.parametrize("name, text, needles", [
    ("kind.yaml", "kind: vortex\n", ["kind.yaml", "kind"]),
    ("key.yaml", "kind: cylinder\nfree_stream_mps: [0.1, 0]\ncenter_m: [0, 0]\n"
                 "radius_m: 1\ncolour: red\n", ["key.yaml", "colour"]),
    ("nan.yaml", "kind: cylinder\nfree_stream_mps: [.nan, 0]\ncenter_m: [0, 0]\n"
                 "radius_m: 1\n", ["nan.yaml", "free_stream_mps"]),
])
def test_bad_field_files_are_one_error_line(name, text, needles, tmp_path, capsys):
    path = tmp_path / name
    path.write_text(text)
    out = tmp_path / "out"
    assert cli.main(["run", "--mission", "lawnmower", "--method", "los", "--current-field",
                     str(path), "--out", str(out)]) == 2
    _one_error(capsys, *needles)
    assert not out.exists()


def test_current_and_current_field_together_is_an_error(tide_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["run", "--mission", "lawnmower", "--method", "los", "--current", "0,0",
                     "--current-field", str(tide_file), "--out", str(out)]) == 2
    _one_error(capsys, "--current", "--current-field")
    assert not out.exists()


def test_netcdf_without_velocities_or_outside_the_mission(tmp_path, capsys):
    path, origin = _cmems(tmp_path)
    ds = xr.open_dataset(path).load()
    ds.drop_vars(["uo", "vo"]).to_netcdf(tmp_path / "novel.nc")
    out = tmp_path / "out"
    cases = [
        (["--current-field", str(tmp_path / "novel.nc"), "--origin", origin],
         ["novel.nc", "velocity"]),
        (["--current-field", str(path), "--origin", "10.0,7.3"], ["cmems.nc", "latitude"]),
        # 10 min left in the file: less than the mission's expected length (issue 17: the
        # file must cover that, not the time limit, so --max-time 20000 alone is no error)
        (["--current-field", str(path), "--origin", origin, "--start-time",
          "2024-05-01T03:50"], ["cmems.nc", "time", "expected to take"]),
    ]
    for extra, needles in cases:
        assert cli.main(["run", "--mission", "lawnmower", "--method", "los", "--out",
                         str(out), *extra]) == 2, extra
        _one_error(capsys, *needles)
        assert not out.exists()
