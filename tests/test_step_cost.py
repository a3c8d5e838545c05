"""The control step's fixed costs: fresh arrays, records at the compiled boundary, output
objects; and that the cheaper paths give the same numbers as the general ones."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numba.core.runtime import _nrt_python

from auvpf.controllers import (
    KERNEL_DTYPE,
    ControlOutput,
    Segment,
    Setpoints,
    make_controller,
)
from auvpf.mpc import (
    MPCSettings,
    PlaneProblem,
    horizontal_params,
    horizontal_plan,
    horizontal_plan_into,
    plane_workspace_size,
    vertical_params,
    vertical_plan,
    vertical_plan_into,
)
from auvpf.qp import _box_qp_into, box_qp, box_qp_size
from auvpf.vehicle import default_vehicle, shipped_vehicle

V = default_vehicle()
METHODS = ("proposed", "los", "eco")
#: Fresh arrays per step allowed: the argument arrays numba wraps (five), the scratch (two),
#: the thrusts, LOS's rotation and ground velocity: 9 (proposed, eco) or 11 (LOS). Before the
#: scratch there were 116-118.
MAX_ALLOCATIONS_PER_STEP = 12


def _states(n: int = 40) -> list[np.ndarray]:
    """A vehicle moving along x towards the corner of a 90-degree turn, slightly off-path."""
    out = []
    for i in range(n):
        s = np.zeros(12)
        s[0:3] = [0.4 * i, 0.3, 2.0 + 0.01 * i]
        s[4], s[5] = 0.02, 0.05
        s[6], s[7], s[8], s[11] = 0.45, 0.01, 0.02, 0.003
        out.append(s)
    return out


SEGMENT = Segment(np.zeros(3), np.array([20.0, 0.0, 3.0]), np.array([20.0, 20.0, 3.0]))
CURRENT = np.array([0.0417, 0.0963, 0.0])


def _run(ctrl, states):
    outs = [ctrl.step(s, CURRENT, SEGMENT) for s in states]
    return (np.array([o.thrusts for o in outs]),
            np.array([(o.setpoints.u_r, o.setpoints.w_r, o.setpoints.theta, o.setpoints.psi)
                      for o in outs]))


@pytest.mark.parametrize("method", METHODS)
def test_a_control_step_allocates_few_arrays(method):
    ctrl = make_controller(method, V)
    states = _states()
    for s in states[:3]:  # compile / load, first-step search
        ctrl.step(s, CURRENT, SEGMENT)
    was_enabled = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()
    try:
        before = _nrt_python.memsys_get_stats_alloc()
        for s in states[3:]:
            ctrl.step(s, CURRENT, SEGMENT)
        per_step = (_nrt_python.memsys_get_stats_alloc() - before) / len(states[3:])
    finally:
        if not was_enabled:
            _nrt_python.memsys_disable_stats()
    assert per_step <= MAX_ALLOCATIONS_PER_STEP


@pytest.mark.parametrize("method", METHODS)
def test_the_one_kernel_record_gives_the_numbers_of_the_five(method):
    fast = make_controller(method, V)
    apart = make_controller(method, V)
    assert fast._kernel is not None and fast._kernel.dtype == KERNEL_DTYPE
    # replaced (equal) MPC parameters: the step passes the five records apart
    apart.horizontal_mpc.params = apart.horizontal_mpc.params.copy()
    apart.vertical_mpc.params = apart.vertical_mpc.params.copy()
    states = _states()
    t_fast, sp_fast = _run(fast, states)
    t_apart, sp_apart = _run(apart, states)
    np.testing.assert_array_equal(t_fast, t_apart)
    np.testing.assert_array_equal(sp_fast, sp_apart)
    # the memory is the kernel record's, and reset clears it
    assert fast._memory is fast._kernel
    assert fast._memory[0]["has_setpoints"]
    fast.reset()
    assert not fast._memory[0]["has_setpoints"] and fast._memory[0]["thrusts"][0] == 0.0
    assert fast._kernel[0]["lookahead"] == fast._config[0]["lookahead"]
    t_again, _ = _run(fast, states)
    np.testing.assert_array_equal(t_again, t_fast)


@pytest.mark.parametrize("method", ("proposed", "ilos"))
def test_stage_one_from_python_uses_the_steps_compiled_kernels(method):
    """``setpoints`` and ``steady_setpoints`` pass the kernel record as the steady-state and
    settings records, so stage 1's kernels are called with the argument types the step
    compiled them for (the records apart compiled the whole of stage 1 again on a first call,
    some 10 s); and they give the setpoints of the step's own stage 1."""
    import numba

    from auvpf.controllers import _compensated_stage1, _steady_proposed, _yaw_setpoint

    x = _states(1)[0]
    ctrl = make_controller(method, V)
    stepped = ctrl.step(x, CURRENT, SEGMENT).setpoints
    # (kernel, positions of its steady-state and settings records)
    kernels = ((_steady_proposed, (0, 1)), (_yaw_setpoint, (0,)),
               (_compensated_stage1, (1, 2)))
    before = [set(k.signatures) for k, _ in kernels]
    ctrl.reset()
    first = ctrl.setpoints(x, CURRENT, SEGMENT)
    ctrl.steady_setpoints(x, CURRENT, SEGMENT)
    kernel_type = numba.typeof(ctrl._kernel)
    for (kernel, positions), old in zip(kernels, before, strict=True):
        for sig in set(kernel.signatures) - old:
            assert all(sig[i] == kernel_type for i in positions), (kernel, sig)
    assert ctrl._sp is ctrl._kernel and ctrl._cfg is ctrl._kernel
    assert (first.u_r, first.w_r, first.theta, first.psi) == \
        (stepped.u_r, stepped.w_r, stepped.theta, stepped.psi)  # the step's own stage 1


@pytest.mark.parametrize("method", ("proposed", "los", "eco", "alos"))
def test_a_layouts_compiled_step_gives_the_numbers_of_its_python_path(method):
    heavy = shipped_vehicle("bluerov2_heavy")
    fast = make_controller(method, heavy)
    apart = make_controller(method, heavy)
    # replaced (equal) MPC parameters: stage 1 and layout_track called apart, from Python
    apart.horizontal_mpc.params = apart.horizontal_mpc.params.copy()
    apart.vertical_mpc.params = apart.vertical_mpc.params.copy()
    states = _states()
    t_fast, sp_fast = _run(fast, states)
    t_apart, sp_apart = _run(apart, states)
    assert t_fast.shape == (len(states), heavy.n_thrusters)
    np.testing.assert_array_equal(t_fast, t_apart)
    np.testing.assert_array_equal(sp_fast, sp_apart)
    assert fast.solver_fallbacks == apart.solver_fallbacks
    out = fast.step(states[0], CURRENT, SEGMENT)
    assert type(out) is ControlOutput and type(out.setpoints) is Setpoints
    assert out.thrusts is not fast._layout_thrusts  # a copy: the caller may keep it


def test_a_controller_whose_mpc_parameters_are_replaced_follows_them():
    ctrl = make_controller("proposed", V)
    other = V.with_values(Z_w=2.0 * V.Z_w)
    ctrl.vertical_mpc.params = vertical_params(other)  # a different vehicle's plane model
    ref = make_controller("proposed", V)
    t, _ = _run(ctrl, _states(5))
    t_ref, _ = _run(ref, _states(5))
    assert not np.array_equal(t, t_ref)  # the replaced parameters are used, not the record


def test_control_output_is_the_frozen_dataclasses():
    out = make_controller("proposed", V).step(_states(1)[0], CURRENT, SEGMENT)
    assert type(out) is ControlOutput and type(out.setpoints) is Setpoints
    sp = out.setpoints
    assert sp == Setpoints(sp.u_r, sp.w_r, sp.theta, sp.psi, sp.feasible)
    assert out == ControlOutput(out.thrusts, Setpoints(sp.u_r, sp.w_r, sp.theta, sp.psi,
                                                       sp.feasible))
    with pytest.raises(dataclasses.FrozenInstanceError):
        sp.u_r = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        out.thrusts = np.zeros(4)
    assert repr(sp).startswith("Setpoints(u_r=")


@pytest.mark.parametrize("plane", ["horizontal", "vertical", "eco"])
def test_plans_into_a_dirty_scratch_equal_the_fresh_ones(plane):
    """The scratch of one step is not cleared: nothing a plan reads may come from the last."""
    m = MPCSettings()
    n = m.horizon
    rng = np.random.default_rng(7)
    for _ in range(5):
        warm_a = rng.uniform(-V.T_max, V.T_max, 2 * n)
        warm_b = warm_a.copy()
        U = np.full(2 * n, np.nan)
        ws = rng.normal(0.0, 1e6, plane_workspace_size(n))
        ws[::7] = np.nan
        iws = rng.integers(-5, 5, 2 + 4 * n)
        if plane == "vertical":
            x0 = np.array([rng.normal(0, 0.05), rng.normal(0, 0.05), rng.normal(0, 0.1)])
            args = (vertical_params(V), x0, 0.5, PlaneProblem(0.05, 0.1, n, m.dt, m.heave_weight,
                                                              m.input_weight, 0.0, V.T_max))
            U_ref, status_ref, it_ref = vertical_plan(*args, warm_a)
            status, it = vertical_plan_into(*args, warm_b, U, ws, iws)
        else:
            x0 = np.array([0.4 + rng.normal(0, 0.05), rng.normal(0, 0.02), rng.normal(0, 0.02),
                           rng.normal(0, 0.5)])
            eco = plane == "eco"
            args = (horizontal_params(V), x0, 0.03,
                    PlaneProblem(0.5, x0[3] + 0.4, n, m.dt, m.surge_weight, m.input_weight,
                                 2e-3 if eco else 0.0, V.T_max))
            U_ref, status_ref, it_ref = horizontal_plan(*args, warm_a)
            status, it = horizontal_plan_into(*args, warm_b, U, ws, iws)
        assert (status, it) == (status_ref, it_ref) and status >= 1
        np.testing.assert_array_equal(U, U_ref)
        np.testing.assert_array_equal(warm_b, warm_a)


def test_box_qp_into_a_dirty_scratch_equals_box_qp():
    rng = np.random.default_rng(3)
    for n in (1, 4, 20):
        M = rng.normal(size=(n, n))
        H = M @ M.T + n * np.eye(n)
        f = rng.normal(0.0, 10.0, n)
        lo, hi = -np.ones(n), np.ones(n)
        x0 = rng.uniform(-2.0, 2.0, n)
        x_ref, status_ref, it_ref = box_qp(H, f, lo, hi, 50, 1e-10, x0)
        x = np.full(n, np.nan)
        ws = np.full(box_qp_size(n), np.nan)
        iws = rng.integers(-9, 9, 2 * n)
        status, it = _box_qp_into(H, f, lo, hi, 50, 1e-10, x0, x, ws, iws)
        assert (status, it) == (status_ref, it_ref)
        np.testing.assert_array_equal(x, x_ref)
