"""Analytic current fields: derivatives against finite differences, physics oracles, files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf.currents import (
    ConstantCurrent,
    CurrentField,
    CylinderFlow,
    GaussMarkovCurrent,
    ShearCurrent,
    SumCurrent,
    TidalCurrent,
    field_from_spec,
    load_current_field,
)
from auvpf.inputs import InputError

M2 = 44714.0

TIDE = TidalCurrent((0.02, 0.03, 0.0), [
    {"amplitude_mps": [0.08, 0.04, 0.0], "period_s": M2, "phase_deg": 0.0},
    {"amplitude_mps": [0.02, -0.01, 0.005], "period_s": 43200.0, "phase_deg": 40.0}])
CYLINDER = CylinderFlow((0.0417, 0.0963), (7.0, 7.0), 3.0)
SHEAR_LINEAR = ShearCurrent("linear", (0.3, 0.1, 0.0), (0.05, -0.02, 0.01), 40.0)
SHEAR_POWER = ShearCurrent("power", (0.3, 0.1, 0.0), (0.0, 0.0, 0.0), 40.0)
GAUSS_MARKOV = GaussMarkovCurrent((0.05, 0.05, 0.0), (0.02, 0.02, 0.005), 600.0, seed=7)
FIELDS = {
    "constant": ConstantCurrent(0.1, -0.2, 0.01),
    "tidal": TIDE,
    "shear_linear": SHEAR_LINEAR,
    "shear_power": SHEAR_POWER,
    "cylinder": CYLINDER,
    "gauss_markov": GAUSS_MARKOV,
    "sum": SumCurrent((TIDE, CYLINDER, SHEAR_POWER)),
}


def central_gradient(field, p, t, h=1e-4):
    J = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        J[:, j] = (field.velocity(p + e, t) - field.velocity(p - e, t)) / (2 * h)
    return J


def central_time_derivative(field, p, t, h=1e-3):
    return (field.velocity(p, t + h) - field.velocity(p, t - h)) / (2 * h)


def sample_points(rng, n=25):
    """Points in the water: outside the cylinder, between the surface and the shear bottom,
    and times away from the Gauss-Markov grid points (the interpolant has kinks there)."""
    out = []
    while len(out) < n:
        p = rng.uniform([-20.0, -20.0, 0.5], [30.0, 30.0, 39.0])
        t = math.floor(rng.uniform(0.0, 50000.0)) + rng.uniform(0.1, 0.9)
        if math.hypot(p[0] - 7.0, p[1] - 7.0) > 3.2:
            out.append((p, t))
    return out


@pytest.mark.parametrize("name", sorted(FIELDS))
def test_gradient_and_time_derivative_match_finite_differences(name):
    field = FIELDS[name]
    assert isinstance(field, CurrentField)
    rng = np.random.default_rng(1)
    for p, t in sample_points(rng):
        J = field.gradient(p, t)
        assert J.shape == (3, 3)
        np.testing.assert_allclose(J, central_gradient(field, p, t), rtol=1e-5, atol=1e-9)
        dvdt = field.time_derivative(p, t)
        assert dvdt.shape == (3,)
        np.testing.assert_allclose(dvdt, central_time_derivative(field, p, t), rtol=1e-5,
                                   atol=1e-10)


@pytest.mark.parametrize("name", sorted(FIELDS))
def test_describe_is_json_and_rebuilds_the_field(name):
    import json

    field = FIELDS[name]
    spec = json.loads(json.dumps(field.describe()))
    again = field_from_spec(spec)
    assert again == field
    p, t = np.array([1.0, 2.0, 3.0]), 1234.5
    np.testing.assert_array_equal(again.velocity(p, t), field.velocity(p, t))


def test_only_the_constant_field_is_constant():
    assert ConstantCurrent(0.1, 0.2).is_constant
    assert SumCurrent((ConstantCurrent(0.1, 0.0), ConstantCurrent(0.0, 0.1))).is_constant
    for name in ("tidal", "shear_linear", "cylinder", "gauss_markov", "sum"):
        assert not FIELDS[name].is_constant, name


def test_constant_current_vertical_component_and_positional_use():
    c = ConstantCurrent(0.1, 0.2)
    assert c.vz == 0.0 and c.describe() == {"kind": "constant", "velocity_mps": [0.1, 0.2, 0.0]}
    c3 = ConstantCurrent(0.1, 0.2, -0.05)
    np.testing.assert_array_equal(c3.velocity(np.zeros(3), 0.0), [0.1, 0.2, -0.05])
    assert c3.speed == pytest.approx(math.hypot(0.1, 0.2))
    with pytest.raises(InputError) as info:
        ConstantCurrent(0.0, 0.0, "0.1")
    assert info.value.field == "vz"


# ---------------------------------------------------------------------- tidal
def test_tidal_current_formula():
    # one constituent: v = mean + A cos(2 pi t / T + phase)
    tide = TidalCurrent((0.02, 0.03, 0.0), [((0.08, 0.04, 0.0), M2, 90.0)])
    np.testing.assert_allclose(tide.velocity(np.zeros(3), 0.0), [0.02, 0.03, 0.0], atol=1e-15)
    # a quarter period later cos(pi/2 + pi/2) = -1
    np.testing.assert_allclose(tide.velocity(np.ones(3), M2 / 4), [-0.06, -0.01, 0.0],
                               atol=1e-15)
    np.testing.assert_array_equal(tide.gradient(np.ones(3), 5.0), np.zeros((3, 3)))


# ---------------------------------------------------------------------- shear
def test_shear_profiles_hit_the_end_values_and_hold_outside():
    for f in (SHEAR_LINEAR, SHEAR_POWER):
        np.testing.assert_allclose(f.velocity(np.array([0, 0, 0.0]), 0), f.surface_mps)
        np.testing.assert_allclose(f.velocity(np.array([0, 0, 40.0]), 0), f.bottom_mps)
        np.testing.assert_allclose(f.velocity(np.array([0, 0, -2.0]), 0), f.surface_mps)
        np.testing.assert_allclose(f.velocity(np.array([5, 9, 55.0]), 0), f.bottom_mps)
        assert not np.any(f.gradient(np.array([0, 0, 55.0]), 0))
    # halfway: linear is the mean; the 1/7 law is 0.5 ** (1/7) = 0.9057 of the surface value
    np.testing.assert_allclose(SHEAR_LINEAR.velocity(np.array([0, 0, 20.0]), 0),
                               [0.175, 0.04, 0.005])
    np.testing.assert_allclose(SHEAR_POWER.velocity(np.array([0, 0, 20.0]), 0)[0],
                               0.3 * 0.5 ** (1 / 7))


def test_shear_exponent_only_for_power():
    assert SHEAR_POWER.exponent == pytest.approx(1 / 7)
    with pytest.raises(InputError) as info:
        ShearCurrent("linear", (0, 0, 0), (0, 0, 0), 10.0, exponent=0.5)
    assert info.value.field == "exponent"
    with pytest.raises(InputError) as info:
        ShearCurrent("log", (0, 0, 0), (0, 0, 0), 10.0)
    assert info.value.field == "profile"


# ---------------------------------------------------------------------- cylinder
def test_cylinder_no_flow_through_the_wall():
    a, c = CYLINDER.radius_m, np.array(CYLINDER.center_m)
    for theta in np.linspace(0.0, 2 * math.pi, 37):
        n = np.array([math.cos(theta), math.sin(theta)])
        v = CYLINDER.velocity(np.array([*(c + a * n), 4.0]), 0.0)
        assert abs(v[:2] @ n) < 1e-15
        assert v[2] == 0.0
    # the tangential speed on the wall peaks at twice the free stream (theta = 90 deg to it)
    U = np.array(CYLINDER.free_stream_mps)
    side = np.array([-U[1], U[0]]) / np.linalg.norm(U)
    v = CYLINDER.velocity(np.array([*(c + a * side), 0.0]), 0.0)
    assert np.linalg.norm(v) == pytest.approx(2 * np.linalg.norm(U), rel=1e-12)


def test_cylinder_is_irrotational_and_divergence_free():
    rng = np.random.default_rng(3)
    for p, t in sample_points(rng, 50):
        J = CYLINDER.gradient(p, t)
        assert abs(np.trace(J)) < 1e-15
        assert abs(J[1, 0] - J[0, 1]) < 1e-15  # vertical vorticity dV_y/dx - dV_x/dy
        assert not np.any(J[2]) and not np.any(J[:, 2])


def test_cylinder_free_stream_far_away_and_nan_inside():
    far = CYLINDER.velocity(np.array([7.0 + 3e3, 7.0 - 2e3, 1.0]), 0.0)
    np.testing.assert_allclose(far, [0.0417, 0.0963, 0.0], atol=1e-7)
    for f in (CYLINDER.velocity, CYLINDER.gradient, CYLINDER.time_derivative):
        assert np.all(np.isnan(f(np.array([7.5, 6.0, 2.0]), 0.0)))
    # a stream along x gives the textbook U (1 - a^2/r^2 cos 2 theta, -a^2/r^2 sin 2 theta)
    f = CylinderFlow((1.0, 0.0), (0.0, 0.0), 1.0)
    r, th = 2.0, 0.3
    np.testing.assert_allclose(
        f.velocity(np.array([r * math.cos(th), r * math.sin(th), 0.0]), 0.0),
        [1 - math.cos(2 * th) / r**2, -math.sin(2 * th) / r**2, 0.0], atol=1e-15)


# ---------------------------------------------------------------------- Gauss-Markov
def test_gauss_markov_reproducible_and_independent_of_query_order():
    times = np.linspace(0.0, 3 * 4096 * 1.0 + 10.0, 200)
    a = GaussMarkovCurrent((0.05, 0.05, 0.0), (0.02, 0.02, 0.0), 600.0, seed=11)
    b = GaussMarkovCurrent((0.05, 0.05, 0.0), (0.02, 0.02, 0.0), 600.0, seed=11)
    forward = np.array([a.velocity(np.zeros(3), t) for t in times])
    backward = np.array([b.velocity(np.zeros(3), t) for t in times[::-1]])[::-1]
    np.testing.assert_array_equal(forward, backward)
    other = GaussMarkovCurrent((0.05, 0.05, 0.0), (0.02, 0.02, 0.0), 600.0, seed=12)
    assert not np.allclose(forward, [other.velocity(np.zeros(3), t) for t in times])
    # uniform in space
    np.testing.assert_array_equal(a.velocity(np.array([1e3, -4e2, 30.0]), 777.3),
                                  a.velocity(np.zeros(3), 777.3))


def test_gauss_markov_statistics():
    tau, sigma = 20.0, 0.03
    f = GaussMarkovCurrent((0.1, 0.0, 0.0), (sigma, 2 * sigma, 0.0), tau, seed=5)
    t = np.arange(0.0, 200_000.0, 1.0)
    v = np.array([f.velocity(np.zeros(3), s) for s in t])
    dev = v - v.mean(axis=0)
    # about 5000 correlation times: the sample std is within a few percent of sigma
    assert v[:, 0].mean() == pytest.approx(0.1, abs=0.003)
    assert dev[:, 0].std() == pytest.approx(sigma, rel=0.06)
    assert dev[:, 1].std() == pytest.approx(2 * sigma, rel=0.06)
    assert np.all(v[:, 2] == 0.0)
    lag = int(tau)
    rho = np.mean(dev[:-lag, 0] * dev[lag:, 0]) / dev[:, 0].var()
    assert rho == pytest.approx(math.exp(-1.0), abs=0.05)
    assert abs(np.corrcoef(dev[:, 0], dev[:, 1])[0, 1]) < 0.05  # components independent


def test_gauss_markov_validation():
    with pytest.raises(InputError) as info:
        GaussMarkovCurrent((0, 0, 0), (0.01, -0.01, 0), 600.0, seed=1)
    assert info.value.field == "sigma_mps[1]"
    with pytest.raises(InputError) as info:
        GaussMarkovCurrent((0, 0, 0), (0.01, 0.01, 0), 600.0, seed=1.5)
    assert info.value.field == "seed"
    with pytest.raises(InputError) as info:
        GaussMarkovCurrent((0, 0, 0), (0.01, 0.01, 0), 0.0, seed=1)
    assert info.value.field == "time_constant_s"


def test_sum_adds_and_propagates_nan():
    s = SumCurrent((CYLINDER, ConstantCurrent(0.1, 0.0)))
    p = np.array([20.0, 1.0, 3.0])
    np.testing.assert_allclose(s.velocity(p, 0.0), CYLINDER.velocity(p, 0.0) + [0.1, 0, 0])
    assert np.all(np.isnan(s.velocity(np.array([7.0, 7.0, 0.0]), 0.0)))
    with pytest.raises(InputError) as info:
        SumCurrent((CYLINDER, "tide.yaml"))
    assert info.value.field == "fields[1]"


# ---------------------------------------------------------------------- YAML files
TIDAL_YAML = """\
kind: tidal                        # uniform; t = seconds since the mission start
mean_mps: [0.02, 0.03, 0.0]        # north, east, down
constituents:
  - amplitude_mps: [0.08, 0.04, 0.0]
    period_s: 44714.0              # M2
    phase_deg: 0.0                 # v = mean + sum(amplitude * cos(2 pi t / period + phase))
"""
CYLINDER_YAML = """\
kind: cylinder                     # steady potential flow around a vertical cylinder
free_stream_mps: [0.0417, 0.0963]  # north, east, far from the cylinder
center_m: [7.0, 7.0]               # north, east in the mission frame
radius_m: 3.0
"""


def test_the_fixed_layouts_load(tmp_path):
    (tmp_path / "tide.yaml").write_text(TIDAL_YAML)
    (tmp_path / "pile.yml").write_text(CYLINDER_YAML)
    tide = load_current_field(tmp_path / "tide.yaml")
    assert tide == TidalCurrent((0.02, 0.03, 0.0), [((0.08, 0.04, 0.0), 44714.0, 0.0)])
    assert load_current_field(tmp_path / "pile.yml") == CYLINDER
    (tmp_path / "both.yaml").write_text(
        "kind: sum\nfields:\n  - tide.yaml\n  - {kind: constant, velocity_mps: [0.1, 0]}\n"
        "  - {kind: shear, profile: power, surface_mps: [0.3, 0.1, 0], bottom_mps: [0, 0, 0],"
        " depth_m: 40}\n")
    both = load_current_field(tmp_path / "both.yaml")
    assert both.fields[0] == tide and both.fields[1] == ConstantCurrent(0.1, 0.0)
    assert both.fields[2] == SHEAR_POWER


@pytest.mark.parametrize("text, field, words", [
    ("kind: whirlpool\n", "kind", "unknown kind"),
    ("radius_m: 3\n", "kind", "missing"),
    (CYLINDER_YAML + "height_m: 4\n", "height_m", "unknown key"),
    (CYLINDER_YAML.replace("radius_m: 3.0", "radius_m: three"), "radius_m", "expected a number"),
    (CYLINDER_YAML.replace("radius_m: 3.0", "radius_m: .nan"), "radius_m", "finite"),
    (CYLINDER_YAML.replace("radius_m: 3.0", "radius_m: 1e400"), "radius_m", "finite"),
    (CYLINDER_YAML.replace("radius_m: 3.0", "radius_m: -3.0"), "radius_m", "> 0"),
    (CYLINDER_YAML.replace("[7.0, 7.0]", "[7.0, yes]"), "center_m[1]", "boolean"),
    (CYLINDER_YAML.replace("[7.0, 7.0]", "[7.0]"), "center_m", "expected 2 numbers"),
    (TIDAL_YAML.replace("period_s: 44714.0", "period_s: .inf"), "constituents[0].period_s",
     "finite"),
    (TIDAL_YAML.replace("phase_deg: 0.0", "phase_deg: 0.0\n    speed: 1"),
     "constituents[0].speed", "unknown key"),
    (TIDAL_YAML.replace("[0.02, 0.03, 0.0]", "[0.02, '0.03', 0.0]"), "mean_mps[1]",
     "expected a number"),
    ("kind: sum\nfields:\n  - {kind: cylinder, free_stream_mps: [1, 0], center_m: [0, 0],"
     " radius_m: 0}\n", "fields[0].radius_m", "> 0"),
    ("kind: gauss_markov\nmean_mps: [0, 0, 0]\nsigma_mps: [0.1, 0.1, 0]\n"
     "time_constant_s: 60\n", "seed", "missing"),
    ("kind: constant\nvelocity_mps: [0.1, nan]\n", "velocity_mps[1]", "expected a number"),
])
def test_yaml_errors_name_the_file_and_the_field(tmp_path, text, field, words):
    path = tmp_path / "current.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_current_field(path)
    assert info.value.source == str(path)
    assert info.value.field == field
    assert words in info.value.message


def test_yaml_file_errors(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        load_current_field(tmp_path / "missing.yaml")
    (tmp_path / "c.txt").write_text(CYLINDER_YAML)
    with pytest.raises(InputError, match="unknown current file type"):
        load_current_field(tmp_path / "c.txt")
    (tmp_path / "loop.yaml").write_text("kind: sum\nfields: [loop.yaml]\n")
    with pytest.raises(InputError, match="includes itself"):
        load_current_field(tmp_path / "loop.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(InputError, match="expected a mapping"):
        load_current_field(tmp_path / "list.yaml")
    (tmp_path / "part.yaml").write_text("kind: constant\nvelocity_mps: [1, 2, 3, 4]\n")
    (tmp_path / "outer.yaml").write_text("kind: sum\nfields: [part.yaml]\n")
    with pytest.raises(InputError) as info:  # the nested file's error names the nested file
        load_current_field(tmp_path / "outer.yaml")
    assert info.value.source.endswith("part.yaml") and info.value.field == "velocity_mps"
