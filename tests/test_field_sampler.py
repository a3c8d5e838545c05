"""One field protocol (issue 15, item 3): every current kind's compiled sampler.

The compiled ``sample(p, t) -> (V, grad V, dV/dt)`` of each kind agrees with the field's
Python ``velocity``, ``gradient`` and ``time_derivative`` (to 1e-12 for the analytic kinds, bit
for bit for the grids, whose kernels are the same); a sum's sampler is the sum of its parts';
the plant integrates any field through its sampler and falls back to Python only for a field
without one, which gives the same steps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvpf.bench.timing import grid_like, tide_like
from auvpf.currents import (
    ChannelTideCurrent,
    ConstantCurrent,
    CylinderFlow,
    GaussMarkovCurrent,
    ShearCurrent,
    SumCurrent,
    TidalCurrent,
    analytic,
)
from auvpf.currents import sampler as sampler_module
from auvpf.currents.frame import TangentPlane
from auvpf.currents.grid import grid_current
from auvpf.currents.mapped import (
    MappedGridCurrent,
    make_lattice,
    make_mapped_arrays,
    mapped_current,
)
from auvpf.currents.sampler import FieldSampler, analytic_sampler, field_sampler, sample
from auvpf.missions import make_mission
from auvpf.simulation import integrate_plant_field, plant_step
from auvpf.vehicle import default_vehicle

V = default_vehicle()
TIDE = TidalCurrent((0.03, 0.02, 0.001), [((0.08, -0.05, 0.0), 600.0, 30.0),
                                           ((0.02, 0.01, 0.003), 300.0, -10.0)])
FIELDS = {
    "constant": ConstantCurrent(0.04, -0.09, 0.002),
    "tidal": TIDE,
    "tidal_no_constituents": TidalCurrent((0.1, -0.2, 0.0), []),
    "shear_linear": ShearCurrent("linear", (0.1, 0.05, 0.0), (0.0, -0.02, 0.01), 20.0),
    "shear_power": ShearCurrent("power", (0.1, 0.05, 0.0), (0.0, -0.02, 0.0), 30.0, 0.2),
    "cylinder": CylinderFlow((0.08, 0.04), (15.0, 12.0), 2.0),
    "gauss_markov": GaussMarkovCurrent((0.05, 0.03, 0.0), (0.02, 0.02, 0.01), 60.0, 7, 0.05),
    "channel_tide": ChannelTideCurrent(20.0, (-10.0, 20.0, 50.0), (40.0, 25.0, 35.0), 0.05,
                                       [{"amplitude_mps": 0.06, "period_s": 500.0,
                                         "phase_deg": 15.0},
                                        {"amplitude_mps": -0.02, "period_s": 210.0,
                                         "phase_deg": 95.0}], origin_m=(3.0, -4.0)),
}
#: The Gauss-Markov field's blocks span 4096 * 0.05 s = 204.8 s: the times reach the third.
T_MAX = 500.0
positions = st.tuples(st.floats(-30.0, 60.0), st.floats(-30.0, 60.0), st.floats(-3.0, 40.0))
times = st.floats(-20.0, T_MAX)


def python_sample(field, p, t):
    return (np.asarray(field.velocity(p, t), dtype=float),
            np.asarray(field.gradient(p, t), dtype=float),
            np.asarray(field.time_derivative(p, t), dtype=float))


def assert_agree(field, p, t, atol=1e-12):
    got = sample(field_sampler(field, T_MAX), p, t)
    for name, a, b in zip(("velocity", "gradient", "time derivative"), got,
                          python_sample(field, p, t), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=atol, equal_nan=True, err_msg=name)


@pytest.mark.parametrize("name", sorted(FIELDS))
@settings(max_examples=120, deadline=None)
@given(p=positions, t=times)
def test_compiled_sampler_agrees_with_the_python_methods(name, p, t):
    assert_agree(FIELDS[name], np.array(p), t)


@settings(max_examples=60, deadline=None)
@given(mean=st.tuples(*[st.floats(-0.5, 0.5)] * 3),
       amps=st.lists(st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5),
                               st.floats(-0.1, 0.1), st.floats(10.0, 5e4),
                               st.floats(-360.0, 360.0)), max_size=4),
       t=st.floats(-1e5, 1e5))
def test_tidal_sampler_for_any_constituents(mean, amps, t):
    field = TidalCurrent(mean, [((a, b, c), period, phase) for a, b, c, period, phase in amps])
    assert_agree(field, np.zeros(3), t)


@settings(max_examples=60, deadline=None)
@given(heading=st.floats(-360.0, 360.0),
       steps=st.lists(st.tuples(st.floats(1.0, 50.0), st.floats(5.0, 200.0)), min_size=2,
                      max_size=6),
       s=st.floats(-100.0, 400.0), across=st.floats(-50.0, 50.0), t=st.floats(0.0, 1e4))
def test_channel_sampler_for_any_stations(heading, steps, s, across, t):
    distance = np.cumsum([d for d, _ in steps]) - 20.0
    field = ChannelTideCurrent(heading, distance.tolist(), [w for _, w in steps], 0.03,
                               [{"amplitude_mps": 0.1, "period_s": 700.0, "phase_deg": 40.0}])
    chi = math.radians(heading)
    p = np.array([s * math.cos(chi) - across * math.sin(chi),
                  s * math.sin(chi) + across * math.cos(chi), 3.0])
    assert_agree(field, p, t)


def test_cylinder_sampler_is_nan_inside_and_exact_on_the_wall():
    field = FIELDS["cylinder"]
    s = field_sampler(field)
    for p in (np.array([15.0, 12.0, 0.0]), np.array([16.9, 12.0, 5.0])):
        assert all(np.all(np.isnan(a)) for a in sample(s, p, 0.0))
    wall = np.array([15.0 + 2.0 * math.cos(0.3), 12.0 + 2.0 * math.sin(0.3), 1.0])
    v = sample(s, wall, 0.0)[0]
    assert abs(v[0] * math.cos(0.3) + v[1] * math.sin(0.3)) < 1e-15  # no flow through it
    assert_agree(field, wall, 0.0)


def test_gauss_markov_sampler_grows_with_the_time_asked_and_matches_the_blocks():
    field = GaussMarkovCurrent((0.05, 0.0, 0.0), (0.02, 0.02, 0.0), 60.0, 3, 0.05)
    first = field.sampler(10.0)
    block_s = analytic.GAUSS_MARKOV_BLOCK * 0.05
    assert first.until_s == pytest.approx(block_s)
    assert field.sampler(100.0) is first  # the memo holds it
    later = field.sampler(2.5 * block_s)
    assert later is not first and later.until_s == pytest.approx(3 * block_s)
    # beyond what a sampler holds: NaN, never a wrong value
    assert np.all(np.isnan(sample(first, np.zeros(3), 1.5 * block_s)[0]))
    for t in (block_s - 1e-9, block_s, 2 * block_s + 0.01, 0.0, -3.0):
        assert_agree(field, np.zeros(3), t)
    assert (sampler_module._GM_BLOCK, sampler_module._GM_MAX_BLOCKS) == (
        analytic.GAUSS_MARKOV_BLOCK, analytic.GAUSS_MARKOV_MAX_BLOCKS)
    assert np.all(np.isnan(sample(later, np.zeros(3), math.nan)[0]))


# ---------------------------------------------------------------------- grids: bit for bit
MISSION = make_mission([[0, 0, 5], [30, 0, 8], [30, 25, 6]], name="sampler")
GRID = grid_like(TidalCurrent((0.05, 0.07, 0.0), [((0.03, 0.02, 0.01), 900.0, 0.0)]),
                 MISSION, spacing_m=4.0, depths_m=(0.0, 5.0, 10.0, 20.0),
                 times_s=(0.0, 300.0, 600.0))


def mapped_like(grid):
    """The grid in 'file coordinates' equal to the mission's metres (the identity map)."""
    g = grid.arrays
    box = np.array([[g.x_m[0], g.y_m[0], 0.0], [g.x_m[-1], g.y_m[-1], 20.0]])
    lattice = make_lattice(box, lambda x, y: (x + 0.0, y + 0.0), "test")
    nt, nz, nx, ny, _ = g.velocity_mps.shape
    depth = np.broadcast_to(g.z_m[None, :, None, None], (nt, nz, nx, ny)).copy()
    return MappedGridCurrent(make_mapped_arrays(lattice, g.x_m, g.y_m, g.t_s, depth,
                                                g.velocity_mps, "test"), TangentPlane(43.2, 7.3))


MAPPED = mapped_like(GRID)


@settings(max_examples=80, deadline=None)
@given(p=positions, t=st.floats(-10.0, 620.0))
def test_grid_and_mapped_samplers_are_their_kernels_bit_for_bit(p, t):
    p = np.array(p)
    for field, kernel in ((GRID, grid_current), (MAPPED, mapped_current)):
        got = sample(field_sampler(field), p, t)
        want = kernel(field.arrays, p, t)
        for a, b in zip(got, want, strict=True):
            assert np.array_equal(a, b, equal_nan=True)


# ---------------------------------------------------------------------- sums
def test_a_sum_of_samplers_is_the_sampler_of_the_sum():
    parts = (TIDE, FIELDS["cylinder"], FIELDS["channel_tide"], GRID, MAPPED,
             FIELDS["gauss_markov"], ConstantCurrent(0.01, 0.02))
    total = SumCurrent(parts)
    s = field_sampler(total, T_MAX)
    assert len(s.kinds) == 5 and len(s.grids) == 1 and len(s.mapped) == 1
    assert not s.constant
    rng = np.random.default_rng(15)
    for p, t in zip(rng.uniform([-5, -5, -2], [40, 35, 19], size=(300, 3)),
                    rng.uniform(0.0, 590.0, size=300), strict=True):
        assert_agree(total, p, t)
    # NaN inside the cylinder, as in the Python sum
    assert np.all(np.isnan(sample(s, np.array([15.0, 12.0, 3.0]), 1.0)[0]))
    # a sum of sums, and a sum of constants (held by the plant)
    nested = SumCurrent((SumCurrent((TIDE, GRID)), MAPPED))
    assert_agree(nested, np.array([10.0, 3.0, 4.0]), 100.0)
    assert field_sampler(SumCurrent((ConstantCurrent(0.1), ConstantCurrent(0.0, 0.2)))).constant


class PythonOnly:
    """A user's field class: the protocol's methods, no compiled form."""

    is_constant = False

    def __init__(self, inner):
        self.inner = inner

    def velocity(self, p, t):
        return self.inner.velocity(p, t)

    def gradient(self, p, t):
        return self.inner.gradient(p, t)

    def time_derivative(self, p, t):
        return self.inner.time_derivative(p, t)

    def describe(self):
        return {"kind": "python"}


def _steps(field, n=40):
    x = np.zeros(12)
    x[0:3] = (2.0, 3.0, 4.0)
    x[6] = 0.3
    thrusts = np.array([6.0, 5.0, -2.0, 1.5])
    out = []
    for k in range(n):
        x = plant_step(V, x, thrusts, field, 0.1 * k, 0.1, 4)
        out.append(x)
    return np.array(out)


def test_a_field_without_a_compiled_form_runs_in_python_with_the_same_steps():
    assert field_sampler(PythonOnly(GRID)) is None
    assert field_sampler(SumCurrent((GRID, PythonOnly(TIDE)))) is None
    # the grids: the compiled plant and the Python one are the same arithmetic, bit for bit
    for field in (GRID, MAPPED):
        assert np.array_equal(_steps(field), _steps(PythonOnly(field)))
    # analytic kinds and sums: the same to rounding
    for field in (TIDE, FIELDS["channel_tide"], SumCurrent((GRID, TIDE))):
        np.testing.assert_allclose(_steps(field), _steps(PythonOnly(field)), rtol=0,
                                   atol=1e-12)


def test_the_plant_asks_the_field_for_its_sampler_not_its_type():
    """A new kind is one sampler: a class the plant has never heard of is integrated through
    the record it returns (here a constant that its Python methods contradict)."""

    class NewKind(PythonOnly):
        def sampler(self, until_s=0.0):
            return analytic_sampler(sampler_module.KIND_CONSTANT, [0.2, -0.1, 0.0],
                                    constant=True)

    field = NewKind(ConstantCurrent(0.0, 0.0))
    assert np.array_equal(_steps(field, 10), _steps(ConstantCurrent(0.2, -0.1), 10))
    assert not np.array_equal(_steps(field, 10), _steps(ConstantCurrent(0.0, 0.0), 10))


def test_constant_current_is_held_as_before():
    """The constant field's plant step is eq. 1 with the current held (Table I's numbers)."""
    from auvpf.vehicle import integrate_plant

    x = np.zeros(12)
    x[6] = 0.4
    thrusts = np.array([5.0, 4.0, 1.0, -1.0])
    c = ConstantCurrent(0.0417, 0.0963)
    want = integrate_plant(x, V.plant_arrays, V.saturate(thrusts),
                           np.array([0.0417, 0.0963, 0.0]), 0.1, 4)
    assert np.array_equal(plant_step(V, x, thrusts, c, 3.0, 0.1, 4), want)
    s = field_sampler(c)
    assert isinstance(s, FieldSampler) and s.constant and field_sampler(c) is s
    assert np.array_equal(integrate_plant_field(x, V.plant_arrays, V.saturate(thrusts), s,
                                                3.0, 0.1, 4), want)


def test_bench_sum_of_a_grid_and_a_tide_is_compiled():
    s = field_sampler(SumCurrent((GRID, tide_like())))
    assert s is not None and len(s.grids) == 1 and list(s.kinds) == [sampler_module.KIND_TIDAL]


def test_gauss_markov_sampler_at_a_non_finite_time_generates_nothing_more():
    field = GaussMarkovCurrent((0.05, 0.0, 0.0), (0.02, 0.02, 0.0), 60.0, 3, 1.0)
    s = field.sampler(math.nan)
    assert len(field._blocks) == 1 and s.until_s == analytic.GAUSS_MARKOV_BLOCK * 1.0
    x = plant_step(V, np.zeros(12), np.zeros(4), field, math.nan, 0.1, 4)
    assert np.all(np.isnan(x[0:3]))  # NaN current: the run ends, as on the Python path


@pytest.mark.parametrize("field", [GRID, MAPPED], ids=["grid", "mapped"])
def test_a_run_in_a_grid_logs_what_the_python_plant_logs(field):
    """The compiled sampler changes no number of a gridded run (np.array_equal on the log)."""
    from auvpf.controllers import ControllerSettings, make_controller
    from auvpf.simulation import SimulationSettings, simulate

    def run(current):
        ctrl = make_controller("proposed", V, ControllerSettings().for_mission(MISSION))
        return simulate(V, MISSION, ctrl, current, settings=SimulationSettings(max_time_s=20.0))

    compiled, python = run(field), run(PythonOnly(field))
    assert compiled.steps == python.steps == 200
    for name in compiled.log.dtype.names:
        assert np.array_equal(compiled.log[name], python.log[name]), name
