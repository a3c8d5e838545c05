"""Thruster layouts in the vehicle file (issue 18): the allocation matrix of Fossen (2021)
sec. 11.2, validation, failed thrusters, shipped vehicles, and the steady state of any layout.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from auvpf import cli
from auvpf.inputs import InputError
from auvpf.setpoints import steady_state_allocation
from auvpf.vehicle import (
    default_vehicle,
    integrate_plant,
    layout_matrix,
    load_vehicle,
    resolve_vehicle,
    shipped_vehicle,
    state_derivative,
    thrust_allocation_matrix,
    thruster_power,
    vehicle_from_mapping,
)

V = default_vehicle()
HEAVY = shipped_vehicle("bluerov2_heavy")


def _old_B(l_1, l_2):
    """Eq. 2 as auvpf wrote it before layouts."""
    return np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0],
                     [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, l_1, -l_1], [l_2, -l_2, 0.0, 0.0]])


# ---------------------------------------------------------------------- DROP-Sphere, new form
def test_new_form_file_gives_the_old_B_exactly():
    assert V.is_legacy_layout and len(V.thrusters) == 4
    assert (V.l_1, V.l_2, V.T_max, V.alpha) == (0.279, 0.1694, 7.86, 0.4052)
    old = _old_B(0.279, 0.1694)
    assert np.array_equal(thrust_allocation_matrix(V), old)
    # the general [d; r x d] columns of the file's thrusters are the same numbers, bit for bit
    assert np.array_equal(layout_matrix(V.thrusters), old)
    plant = V.plant_arrays[0]
    assert plant["n_thr"] == 4 and np.array_equal(plant["alloc"][:, :4], old)
    assert not plant["alloc"][:, 4:].any()  # the padding of the one plant dtype


def test_the_plant_compiles_once_for_every_layout():
    """DROP-Sphere, the Heavy (8 thrusters) and the six-thruster example share one plant
    record type, so the compiled plant serves them all: no signature is added after the first
    vehicle's step (a dtype per thruster count compiled the plant again for each)."""
    from pathlib import Path

    from auvpf.currents import ConstantCurrent
    from auvpf.simulation import integrate_plant_field, plant_step
    from auvpf.vehicle import load_vehicle

    six = load_vehicle(Path(__file__).resolve().parents[1] / "examples" /
                       "bluerov2_standard.yaml")
    heavy = resolve_vehicle("bluerov2_heavy")
    assert (six.n_thrusters, heavy.n_thrusters) == (6, 8)
    assert V.plant_arrays.dtype == heavy.plant_arrays.dtype == six.plant_arrays.dtype
    current = ConstantCurrent(0.02, -0.01)
    steps = []
    for vehicle in (V, heavy, six):
        x = plant_step(vehicle, np.zeros(12), np.full(vehicle.n_thrusters, 1.0), current, 0.0,
                       0.1, 4)
        steps.append(x)
        if vehicle is V:
            compiled = len(integrate_plant_field.signatures)
    assert len(integrate_plant_field.signatures) == compiled
    # the padding is not thrust: each vehicle's own allocation drives it
    assert all(np.all(np.isfinite(x)) for x in steps)
    assert not np.array_equal(steps[1], steps[2])


def test_old_keys_still_read_as_before(tmp_path):
    path = tmp_path / "wide.yaml"
    path.write_text("l_2: 0.2\nT_max: 5\nalpha: 0.5\n")
    v = load_vehicle(path)
    assert v.is_legacy_layout and (v.l_1, v.l_2, v.T_max, v.alpha) == (0.279, 0.2, 5.0, 0.5)
    assert np.array_equal(thrust_allocation_matrix(v), _old_B(0.279, 0.2))
    assert [t.T_max_N for t in v.thrusters] == [5.0] * 4


def test_thrusters_and_legacy_keys_together_are_refused():
    entry = {"name": "a", "position_m": [0, 0, 0], "direction": [1, 0, 0], "T_min_N": -1,
             "T_max_N": 1, "alpha_W_per_N2": 0.3}
    with pytest.raises(InputError, match="not both") as exc:
        vehicle_from_mapping({"thrusters": [entry], "l_1": 0.3}, "v.yaml", V)
    assert "thrusters" in exc.value.field and "l_1" in exc.value.field


def test_columns_are_d_and_r_cross_d():
    B = thrust_allocation_matrix(HEAVY)
    assert B.shape == (6, 8)
    for i, t in enumerate(HEAVY.thrusters):
        np.testing.assert_allclose(B[0:3, i], t.direction, atol=0)
        np.testing.assert_allclose(B[3:6, i], np.cross(t.position_m, t.direction), atol=1e-15)
    assert np.linalg.matrix_rank(B) == 6  # the Heavy is fully actuated


def test_power_table_is_the_convex_envelope_of_the_t200_points():
    t = HEAVY.thrusters[0]
    xs, ys = map(np.asarray, t.power_table)
    slopes = np.diff(ys) / np.diff(xs)
    assert np.all(np.diff(slopes) >= -1e-12)  # convex
    assert t.power(0.0) == 0.0 and t.power(51.436) == pytest.approx(381.28)
    # the measured point 30.47 N / 166.4 W lies above the chord of its neighbours: replaced
    assert 30.47 not in t.power_table[0]
    assert t.power(30.47) < 166.4
    P = thruster_power(HEAVY, np.array([[10.142] * 8]))
    np.testing.assert_allclose(P, 28.8)


# ---------------------------------------------------------------------- validation, CLI
@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n")
    return path


def _run(tmp_path, mission_file, vehicle, extra=()):
    out = tmp_path / "out"
    rc = cli.main(["run", "--mission", str(mission_file), "--method", "los", "--vehicle",
                   vehicle, "--out", str(out), "--max-time", "0.3", *extra])
    return rc, out


THRUSTER = ("  - {{name: {name}, position_m: [0.0, {y}, 0.0], direction: {d}, T_min_N: {lo}, "
            "T_max_N: 8, {power}}}\n")


def _layout_text(**change):
    rows = [dict(name="port", y=-0.17, d="[1, 0, 0]", lo=-8, power="alpha_W_per_N2: 0.4"),
            dict(name="starboard", y=0.17, d="[1, 0, 0]", lo=-8, power="alpha_W_per_N2: 0.4"),
            dict(name="v1", y=0.0, d="[0, 0, 1]", lo=-8, power="alpha_W_per_N2: 0.4"),
            dict(name="v2", y=0.1, d="[0, 0, 1]", lo=-8, power="alpha_W_per_N2: 0.4")]
    for key, value in change.items():
        rows[0][key] = value
    return "thrusters:\n" + "".join(THRUSTER.format(**r) for r in rows)


@pytest.mark.parametrize("change, field, words", [
    (dict(d="[0, 0, 0]"), "thrusters[0].direction", "zero-length"),
    (dict(name="starboard"), "thrusters[1].name", "duplicate"),
    (dict(lo=9), "thrusters[0].T_min_N", "above"),
    (dict(power="power_table: {thrust_N: [-8, 0, 4, 8], power_W: [30, 0, 20, 10]}"),
     "thrusters[0].power_table.power_W", "not monotone"),
])
def test_bad_layouts_are_one_error_line(tmp_path, mission_file, capsys, change, field, words):
    path = tmp_path / "bad.yaml"
    path.write_text(_layout_text(**change))
    rc, out = _run(tmp_path, mission_file, str(path))
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: {field}") and words in err


def test_a_layout_that_cannot_actuate_yaw_is_refused_naming_it():
    # two vertical thrusters on the centre line and one horizontal: no yaw moment
    text = {"thrusters": [
        {"name": "h", "position_m": [0, 0, 0], "direction": [1, 0, 0], "T_min_N": -5,
         "T_max_N": 5, "alpha_W_per_N2": 0.4},
        {"name": "v1", "position_m": [0.2, 0, 0], "direction": [0, 0, 1], "T_min_N": -5,
         "T_max_N": 5, "alpha_W_per_N2": 0.4},
        {"name": "v2", "position_m": [-0.2, 0, 0], "direction": [0, 0, 1], "T_min_N": -5,
         "T_max_N": 5, "alpha_W_per_N2": 0.4}]}
    with pytest.raises(InputError, match="cannot actuate yaw") as exc:
        vehicle_from_mapping(text, "v.yaml", V)
    assert exc.value.field == "thrusters" and "surge" not in exc.value.message.split("on its")[0]


def test_drop_sphere_with_a_horizontal_thruster_failed_is_refused(tmp_path, mission_file,
                                                                  capsys):
    path = tmp_path / "failed.yaml"
    path.write_text("failed_thrusters: [port]\n")
    rc, out = _run(tmp_path, mission_file, str(path))
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert err.startswith(f"error: {path}: failed_thrusters: the layout with port failed cannot "
                          f"actuate surge and yaw")
    assert len(err.strip().splitlines()) == 1


def test_unknown_failed_thruster_is_refused():
    with pytest.raises(InputError, match="not a thruster of the layout") as exc:
        vehicle_from_mapping({"failed_thrusters": ["bow"]}, "v.yaml", V)
    assert exc.value.field == "failed_thrusters[0]"


def test_heavy_with_a_vectored_thruster_failed_is_accepted():
    v = vehicle_from_mapping({"failed_thrusters": ["h_front_port"]}, "v.yaml", HEAVY)
    lower, upper = v.thrust_bounds
    assert lower[1] == upper[1] == 0.0 and not v.is_legacy_layout
    assert v.saturate(np.full(8, 100.0))[1] == 0.0


def test_vehicle_by_name_on_the_command_line(tmp_path, mission_file, capsys):
    rc, out = _run(tmp_path, mission_file, "bluerov2_heavy")
    printed = capsys.readouterr()
    assert rc == 3, printed.err
    assert "propulsion (h_front_starboard " in printed.out  # energy by thruster, not "()"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["provenance"]["vehicle"]["name"] == "BlueROV2 Heavy"
    assert len(summary["energy_by_thruster_J"]) == 8
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert "T8_N" in header
    assert resolve_vehicle("drop_sphere") == V
    with pytest.raises(InputError, match="shipped: drop_sphere, bluerov2_heavy"):
        resolve_vehicle("bluerov3")


# ---------------------------------------------------------------------- steady state
@pytest.mark.parametrize("u_r, w_r, theta", [
    (0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.25, 0.05, 0.1), (0.4, -0.1, -0.2), (0.1, 0.2, 0.3)])
def test_steady_state_holds_the_heavy_at_constant_velocity(u_r, w_r, theta):
    T, ok = steady_state_allocation(HEAVY, u_r, w_r, theta)
    assert ok
    x = np.array([1.0, 2.0, 3.0, 0.0, theta, 0.7, u_r, 0.0, w_r, 0.0, 0.0, 0.0])
    current = np.array([0.05, -0.1, 0.0])
    d = state_derivative(HEAVY, x, T, current)
    np.testing.assert_allclose(d[6:12], 0.0, atol=1e-10)
    # integrated over 5 s the velocity and attitude stay put
    y = integrate_plant(x.copy(), HEAVY.plant_arrays, T, current, 5.0, 200)
    np.testing.assert_allclose(y[3:12], x[3:12], atol=1e-8)


def test_steady_state_is_minimum_power():
    # level cruise: the four vectored thrusters share the surge force, the vertical ones hold
    # the net weight and the horizontal thrusters' pitch moment (85 mm below the CG)
    T, ok = steady_state_allocation(HEAVY, 0.3, 0.0, 0.0)
    assert ok
    X = HEAVY.X_u * 0.3
    np.testing.assert_allclose(T[0:4], X / 4 / math.cos(math.pi / 4), rtol=1e-9)
    tau = thrust_allocation_matrix(HEAVY) @ T
    np.testing.assert_allclose(tau, [X, 0, HEAVY.B - HEAVY.W, 0, 0, 0], atol=1e-9)
