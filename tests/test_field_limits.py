"""Absurd current fields are refused at load: uniform speeds the vehicle cannot stem (the
rule of ``--current``, one home: :func:`auvpf.currents.check_speed`), gridded nodes faster
than any ocean current, infinite values, latitudes outside -90..90 and longitudes outside
-360..360.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvpf import cli
from auvpf.currents import (
    MAX_PLAUSIBLE_CURRENT_MPS,
    ConstantCurrent,
    GriddedCurrent,
    SumCurrent,
    TangentPlane,
    check_speed,
    make_grid_arrays,
)
from auvpf.inputs import InputError
from auvpf.vehicle import default_vehicle

TOP = default_vehicle().max_surge_speed  # 2 T_max / X_u of DROP-Sphere, m/s
ORIGIN = "43.2,7.3"


def _one_error(capsys, *needles):
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _run(field, out, *extra):
    return cli.main(["run", "--mission", "lawnmower", "--method", "los", "--current-field",
                     str(field), "--origin", ORIGIN, "--out", str(out), *extra])


def _uniform_grid(vn, ve, vd=0.0):
    x = y = np.array([-100.0, 0.0, 100.0])
    vel = np.zeros((1, 2, 3, 3, 3))
    vel[..., 0], vel[..., 1], vel[..., 2] = vn, ve, vd
    return GriddedCurrent(make_grid_arrays(x, y, np.array([0.0, 50.0]), np.zeros(1), vel),
                          TangentPlane(43.2, 7.3), None, "g.nc",
                          {"variables": {"east": "uo", "north": "vo", "up": "wo"}})


@settings(max_examples=80)
@given(fraction=st.floats(0.0, 3.0), angle=st.floats(0.0, 2 * np.pi),
       kind=st.sampled_from(["grid", "constant", "sum"]))
def test_a_field_is_refused_exactly_when_it_reaches_its_limit(fraction, angle, kind):
    # uniform fields: the vehicle's top speed; grids: the fastest plausible ocean current
    limit = MAX_PLAUSIBLE_CURRENT_MPS if kind == "grid" else TOP
    speed = fraction * limit
    vn, ve = speed * np.cos(angle), speed * np.sin(angle)
    field = {"grid": lambda: _uniform_grid(vn, ve),
             "constant": lambda: ConstantCurrent(vn, ve),
             "sum": lambda: SumCurrent((ConstantCurrent(vn / 2, ve / 2),
                                        ConstantCurrent(vn / 2, ve / 2)))}[kind]()
    actual = float(np.hypot(vn, ve))
    if actual < limit or (kind == "grid" and actual == limit):
        check_speed(field, TOP, "the limit", "f.yaml")
    else:
        with pytest.raises(InputError) as info:
            check_speed(field, TOP, "the limit", "f.yaml")
        assert f"{actual:.4g} m/s" in info.value.message
        assert info.value.source == ("g.nc" if kind == "grid" else "f.yaml")


def test_a_grid_faster_than_the_vehicle_but_plausible_is_loaded():
    # a node the mission may never meet: the vehicle's feasibility is not the file's fault
    check_speed(_uniform_grid(1.5 * TOP, 0.0), TOP, "the limit")


def test_the_largest_node_names_its_variable():
    g = _uniform_grid(0.1, 0.2)
    g.arrays.velocity_mps[0, 1, 2, 0] = (0.3, 0.1, -40.0)  # a fast upwelling at one node
    with pytest.raises(InputError) as info:
        check_speed(g, TOP, "the limit")
    assert info.value.field == "wo" and "40 m/s" in info.value.message
    assert "50 m" in info.value.message  # the node's depth


@pytest.fixture
def cmems(tmp_path):
    from test_netcdf import cmems_file

    def make(name, **kw):
        # the depths and times of the lawnmower mission's box and time limit
        kw.setdefault("depths", [0.494, 2.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0])
        kw.setdefault("times", np.datetime64("2024-05-01T00:00")
                      + np.arange(3) * np.timedelta64(2, "h"))
        return cmems_file(tmp_path / name, **kw)
    return make


@pytest.mark.parametrize("uo, vo, needles", [
    (50.0, 0.04, ["fast.nc", "uo", "50 m/s", "not a plausible ocean current"]),
    (0.04, 1e30, ["huge.nc", "vo", "1e+30 m/s"]),
])
def test_the_cli_refuses_an_absurd_grid(uo, vo, needles, cmems, tmp_path, capsys):
    path = cmems(needles[0], uo=uo, vo=vo)
    out = tmp_path / "out"
    assert _run(path, out) == 2
    _one_error(capsys, *needles)
    assert not out.exists()


def test_the_cli_refuses_fast_constant_field_files(tmp_path, capsys):
    out = tmp_path / "out"
    fast = tmp_path / "fast.yaml"
    fast.write_text("kind: constant\nvelocity_mps: [0.0, 50.0]\n")
    pair = tmp_path / "pair.yaml"
    pair.write_text("kind: sum\nfields:\n  - {kind: constant, velocity_mps: [0.6, 0]}\n"
                    "  - {kind: constant, velocity_mps: [0.6, 0]}\n")
    for field, speed in ((fast, "50 m/s"), (pair, "1.2 m/s")):
        assert cli.main(["run", "--mission", "lawnmower", "--method", "los",
                         "--current-field", str(field), "--out", str(out)]) == 2
        _one_error(capsys, field.name, speed)
        assert not out.exists()
    # --current keeps its message
    assert cli.main(["run", "--mission", "lawnmower", "--method", "los", "--current", "0,50",
                     "--out", str(out)]) == 2
    _one_error(capsys, "--current", "speed", "50 m/s", f"2 T_max / X_u = {TOP:.4g} m/s")


@pytest.mark.parametrize("axis, values", [
    ("latitude", np.array([89.0, 90.5, 92.0])),
    ("latitude", np.array([-95.0, -93.0, -91.0])),
    ("longitude", np.array([359.0, 361.0, 363.0])),
    ("longitude", np.array([-400.0, -399.0, -398.0])),
])
def test_coordinates_off_the_globe_are_refused(axis, values, cmems):
    from auvpf.currents import open_netcdf_current

    path = cmems(f"{axis}.nc", **{axis[:3]: values})
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, (43.2, 7.3))
    assert info.value.field == axis and "deg" in info.value.message


def test_infinite_velocities_are_refused(cmems):
    from auvpf.currents import open_netcdf_current

    path = cmems("inf.nc", uo=np.inf)
    with pytest.raises(InputError) as info:
        open_netcdf_current(path, (43.2, 7.3))
    assert info.value.field == "uo" and "infinite" in info.value.message
