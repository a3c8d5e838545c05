"""The BlueROV2 Heavy's faster control step (docs/performance.md, "The Heavy's step (stop 22)"):
each faster kernel gives the numbers, bit for bit, of the plain loop it replaced, and the step's
work array leaves it few fresh arrays."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba.core.runtime import _nrt_python
from test_step_cost import CURRENT, _states  # the states of test_step_cost's off-path leg

from auvpf.controllers import Segment, make_controller
from auvpf.currents import ConstantCurrent
from auvpf.linalg import solve_spd
from auvpf.missions import make_mission
from auvpf.mpc import layout_params, layout_track, layout_track_into, layout_work_size
from auvpf.qp import (
    _tracking_hessian,
    _tracking_hessian_nu3,
    _tracking_qp_into,
    tracking_qp_size,
)
from auvpf.runlog import STATE_COLUMNS
from auvpf.setpoints import _layout_power, _layout_thrusts
from auvpf.simulation import SimulationSettings, fly
from auvpf.vehicle import load_vehicle, shipped_vehicle, table_power, table_power_at

HEAVY = shipped_vehicle("bluerov2_heavy")


# ---------------------------------------------------------------------- the replaced loops
def _scan_table_power(thrust, n, xs, ys):
    """table_power as it was: the segment by a scan from j = 1."""
    if thrust <= xs[0]:
        return ys[0]
    if thrust >= xs[n - 1]:
        return ys[n - 1]
    j = 1
    while xs[j] < thrust:
        j += 1
    f = (thrust - xs[j - 1]) / (xs[j] - xs[j - 1])
    return ys[j - 1] + f * (ys[j] - ys[j - 1])


def _rowwise_solve_spd(H, b):
    """solve_spd as it was: one row at a time."""
    H = H.copy()
    r = H.shape[0]
    x = np.empty(r)
    scale = max((abs(H[k, k]) for k in range(r)), default=0.0)
    shift = 1e-13 * (scale + 1e-300)
    for j in range(r):
        acc = H[j, j]
        for k in range(j):
            acc -= H[j, k] * H[j, k]
        if acc <= shift:
            acc += shift * 1e3
        H[j, j] = math.sqrt(acc)
        for i in range(j + 1, r):
            acc2 = H[i, j]
            for k in range(j):
                acc2 -= H[i, k] * H[j, k]
            H[i, j] = acc2 / H[j, j]
    for i in range(r):
        acc = b[i]
        for k in range(i):
            acc -= H[i, k] * x[k]
        x[i] = acc / H[i, i]
    for i in range(r - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, r):
            acc -= H[k, i] * x[k]
        x[i] = acc / H[i, i]
    return np.tril(H), x


def _loop_gradient(P, weights, e, N, nu, ny):
    """tracking_qp's f as it was: one input at a time."""
    f = np.zeros(N * nu)
    for j in range(N):
        for a in range(nu):
            acc = 0.0
            for k in range(j, N):
                for o in range(ny):
                    acc += P[k - j, o, a] * weights[o] * e[k, o]
            f[j * nu + a] = 2.0 * acc
    return f


# ---------------------------------------------------------------------- table power
@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-50.0, 60.0, allow_nan=False), min_size=2, max_size=40, unique=True),
       st.lists(st.floats(-80.0, 80.0, allow_nan=False), min_size=1, max_size=30),
       st.integers(0, 2**31 - 1))
def test_table_power_bisection_is_the_scan_bit_for_bit(points, thrusts, seed):
    xs = np.zeros(64)
    ys = np.zeros(64)
    n = len(points)
    xs[:n] = np.sort(points)
    ys[:n] = np.random.default_rng(seed).uniform(0.0, 400.0, n)
    probes = list(thrusts) + list(xs[:n]) + [math.nan, math.inf, -math.inf]
    for t in probes:
        ours, scan = table_power(float(t), n, xs, ys), _scan_table_power(float(t), n, xs, ys)
        assert ours == scan or (math.isnan(ours) and math.isnan(scan)), (t, ours, scan)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-50.0, 60.0, allow_nan=False), min_size=2, max_size=40, unique=True),
       st.lists(st.floats(-80.0, 80.0, allow_nan=False), min_size=1, max_size=30),
       st.integers(-3, 45))
def test_table_power_from_any_hint_is_the_scan_bit_for_bit(points, thrusts, hint):
    xs, ys = np.zeros(64), np.zeros(64)
    n = len(points)
    xs[:n] = np.sort(points)
    ys[:n] = np.linspace(0.0, 300.0, n) ** 1.1
    last = hint
    for t in list(thrusts) + list(xs[:n]) + [math.nan]:
        for h in (hint, last):  # a given hint, and the segment of the previous lookup
            ours, j = table_power_at(float(t), n, xs, ys, h)
            scan = _scan_table_power(float(t), n, xs, ys)
            assert ours == scan or (math.isnan(ours) and math.isnan(scan)), (t, h, ours, scan)
            assert 0 <= j < n
        last = j


def test_the_layouts_power_from_its_last_segments_is_the_scan():
    sp = make_controller("proposed", HEAVY)._kernel  # the record the step's kernels read
    p = sp[0]
    rng = np.random.default_rng(11)
    for _ in range(200):  # thrusts near the last ones, and jumps
        p["alloc_T"][:8] = p["alloc_T"][:8] + rng.normal(scale=rng.choice([0.1, 20.0]), size=8)
        expected = sum(_scan_table_power(float(p["alloc_T"][i]), int(p["thr_npts"][i]),
                                         p["thr_T"][i], p["thr_P"][i]) for i in range(8))
        assert _layout_power(p) == expected


# ---------------------------------------------------------------------- stage 2's kernels
@pytest.mark.parametrize("seed", range(5))
def test_three_input_hessian_is_the_general_loop_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    for _ in range(30):
        N, ny = int(rng.integers(1, 12)), int(rng.integers(1, 4))
        P, w = rng.normal(size=(N, ny, 3)), rng.uniform(0.5, 60.0, ny)
        general, ours = np.full((3 * N, 3 * N), np.nan), np.full((3 * N, 3 * N), np.nan)
        _tracking_hessian(P, w, N, 3, ny, np.zeros((3, 3)), general)
        _tracking_hessian_nu3(P, w, N, ny, ours)
        np.testing.assert_array_equal(ours, general)


@pytest.mark.parametrize("nu", (1, 2, 3, 4))
def test_tracking_gradient_is_the_one_input_loop_bit_for_bit(nu):
    rng = np.random.default_rng(nu)
    for _ in range(20):
        nx, ny, N = int(rng.integers(2, 5)), int(rng.integers(1, 4)), int(rng.integers(1, 12))
        A, B = 0.3 * rng.normal(size=(nx, nx)), rng.normal(size=(nx, nu))
        f0, x0 = rng.normal(size=nx), rng.normal(size=nx)
        outputs = rng.integers(0, nx, ny)
        weights, refs = rng.uniform(0.5, 60.0, ny), rng.normal(size=ny)
        H, f = np.zeros((N * nu, N * nu)), np.zeros(N * nu)
        ws = np.zeros(tracking_qp_size(nx, nu, ny, N))
        _tracking_qp_into(f0, A, B, x0, outputs, weights, refs, N, 0.1, 1e-4, H, f, ws)
        off = 6 * nx * nx + 3 * nx * nu + 5 * nx  # the Markov blocks and errors in the scratch
        P = ws[off:off + N * ny * nu].reshape((N, ny, nu))
        e = ws[off + N * ny * nu:off + N * ny * nu + N * ny].reshape((N, ny))
        np.testing.assert_array_equal(f, _loop_gradient(P, weights, e, N, nu, ny))


@pytest.mark.parametrize("n", (1, 2, 3, 4, 5, 7, 8, 13, 20, 30))
def test_solve_spd_is_the_row_at_a_time_solve_bit_for_bit(n):
    rng = np.random.default_rng(n)
    for singular in (False, True):
        M = rng.normal(size=(n, n))
        H = M @ M.T + 1e-3 * np.eye(n)
        if singular:  # a vanishing pivot: the diagonal shift
            H[:, -1] = H[-1, :] = 0.0
        b = rng.normal(size=n)
        ours, x = H.copy(), np.empty(n)
        solve_spd(ours, b, x)
        with np.errstate(all="ignore"):  # the 1 x 1 zero matrix: its tiny pivot overflows x
            factor, expected = _rowwise_solve_spd(H, b)
        np.testing.assert_array_equal(x, expected)
        np.testing.assert_array_equal(np.tril(ours), factor)


# ---------------------------------------------------------------------- the layout records
def test_layout_record_outputs_are_the_ones_the_step_built():
    six = load_vehicle(Path(__file__).parents[1] / "examples" / "bluerov2_standard.yaml")
    for v in (HEAVY, dataclasses.replace(HEAVY, failed_thrusters=("h_front_port",)), six):
        p = layout_params(v)[0]
        assert list(p["outputs_h"][:p["n_out_h"]]) == ([0, 3, 1] if p["sway"] else [0, 3])
        assert list(p["outputs_v"][:p["n_out_v"]]) == ([0, 2] if p["pitch"] else [0])
        assert list(p["fallback_rows_h"]) == [0, 1, 5]
        assert list(p["fallback_rows_v"][:2]) == [2, 4]


def test_the_attainability_check_skipped_could_refuse_no_force():
    # the controller's kernel record, whose steady-state fields the step's kernels read (the
    # kernel compiled for it is loaded, not compiled again for the steady-state record alone)
    sp = make_controller("proposed", HEAVY)._kernel
    assert sp[0]["alloc_spans"]
    checked = sp.copy()
    checked[0]["alloc_spans"] = False
    rng = np.random.default_rng(7)
    forces = list(rng.normal(scale=[60.0, 60.0, 10.0], size=(300, 3)))
    forces += [np.array([1e12, -1e12, 1e9]), np.array([math.inf, 0.0, 0.0]),
               np.array([math.nan, 1.0, 0.0]), np.zeros(3)]
    for surge, heave, pitch in forces:
        assert _layout_thrusts(sp[0], surge, heave, pitch) == \
            _layout_thrusts(checked[0], surge, heave, pitch)
        np.testing.assert_array_equal(sp[0]["alloc_T"], checked[0]["alloc_T"])


# ---------------------------------------------------------------------- the work array


@pytest.mark.parametrize("method", ("proposed", "los", "eco"))
def test_the_heavys_step_allocates_few_arrays(method):
    # the six argument arrays numba wraps, the returned thrusts and stage 1's few (LOS's
    # rotation and ground velocity): 7 or 9; with a fresh array per plane matrix there were 30
    # or more. States of a steady leg: with no bound active (the box QP, rare in a run, has its
    # own fresh arrays)
    line = make_mission(np.array([[0.0, 0.0, 2.0], [60.0, 0.0, 2.0]]), source="test")
    log = fly(method, HEAVY, line, ConstantCurrent(0.0417, 0.0963),
              settings=SimulationSettings(max_time_s=40.0)).log
    states = [np.array([row[c] for c in STATE_COLUMNS]) for row in log[200:230]]
    segment = Segment(line.waypoints[0], line.waypoints[1])
    ctrl = make_controller(method, HEAVY, mission=line)
    for s in states[:3]:
        ctrl.step(s, CURRENT, segment)
    was_enabled = _nrt_python.memsys_stats_enabled()
    _nrt_python.memsys_enable_stats()
    try:
        before = _nrt_python.memsys_get_stats_alloc()
        for s in states[3:]:
            ctrl.step(s, CURRENT, segment)
        per_step = (_nrt_python.memsys_get_stats_alloc() - before) / len(states[3:])
    finally:
        if not was_enabled:
            _nrt_python.memsys_disable_stats()
    assert per_step <= 9, per_step


def test_layout_track_is_the_step_on_its_work_array():
    ctrl = make_controller("proposed", HEAVY)
    lay, k = ctrl._layout, ctrl._kernel
    p, c = lay[0], k[0]
    horizon = int(c["horizon"])
    n, n_h, n_v = int(p["n"]), int(p["n_h"]), int(p["n_v"])
    assert ctrl._layout_work.size == layout_work_size(n, n_h, n_v, horizon)
    rng = np.random.default_rng(3)
    thrusts, warm_h, warm_v = np.zeros(n), np.zeros(horizon * n_h), np.zeros(horizon * n_v)
    for s in _states(10):
        u_s, w_s, th_s, psi_ref = 0.4 + 0.1 * rng.random(), 0.01, 0.02, 0.1 * rng.random()
        args = (s, u_s, w_s, th_s, psi_ref, horizon, float(c["dt"]), float(c["surge_weight"]),
                float(c["heave_weight"]), float(c["input_weight"]), 0.0)
        # the planes' own records (the same values as the kernel record's plane fields), as
        # tests/test_layout_reduced.py passes them: one compile of the wrappers for both
        hp, vp = ctrl.horizontal_mpc.params, ctrl.vertical_mpc.params
        failed = layout_track(lay, hp, vp, *args, warm_h, warm_v, thrusts)
        assert failed == 0
        work = ctrl._layout_work
        assert layout_track_into(lay, hp, vp, *args, work) == 0
        np.testing.assert_array_equal(ctrl._layout_thrusts, thrusts)
        np.testing.assert_array_equal(ctrl._layout_warm_h, warm_h)
        np.testing.assert_array_equal(ctrl._layout_warm_v, warm_v)
