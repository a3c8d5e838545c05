"""The layout MPCs' least-norm solve (auvpf.mpc._reduced_plane) against the thruster-space box QP.

With no bound active, the QP of a plane over its thrusters has its optimum at the least-norm
thrusts of some forces; the reduced solve finds it in the space of those forces. It must give
the box QP's answer (to the solver's tolerance) where it is used, and leave the box QP to
answer where a bound is active.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvpf.controllers import make_controller
from auvpf.mpc import _minimum_norm_map, layout_params, layout_track
from auvpf.vehicle import load_vehicle, shipped_vehicle


def _heavy(failed: tuple[str, ...] = ()):
    v = shipped_vehicle("bluerov2_heavy")
    return dataclasses.replace(v, failed_thrusters=failed) if failed else v


def _track(vehicle, lay, state, setpoints, warm=None):
    ctl = make_controller("proposed", vehicle)
    m = ctl.settings.mpc
    p = lay[0]
    warm_h = np.zeros(m.horizon * int(p["n_h"])) if warm is None else warm[0].copy()
    warm_v = np.zeros(m.horizon * int(p["n_v"])) if warm is None else warm[1].copy()
    thrusts = np.zeros(int(p["n"]))
    u_s, w_s, th_s, psi_ref = setpoints
    failed = layout_track(lay, ctl.horizontal_mpc.params, ctl.vertical_mpc.params,
                          np.asarray(state, float), u_s, w_s, th_s, psi_ref, m.horizon, m.dt,
                          m.surge_weight, m.heave_weight, m.input_weight, 0.0, warm_h, warm_v,
                          thrusts)
    return thrusts, failed, (warm_h, warm_v)


def _without_reduction(lay):
    full = lay.copy()
    full[0]["reduced_h"] = False
    full[0]["reduced_v"] = False
    return full


def test_the_map_gives_the_forces_with_the_least_norm_thrusts():
    v = _heavy()
    B = v.allocation_matrix
    lower, upper = v.thrust_bounds
    working = (lower < upper).astype(float)
    plane = [0, 1, 2, 3]
    ok, R, fmap = _minimum_norm_map(B, plane, working, [0, 1, 5])
    assert ok
    rng = np.random.default_rng(3)
    for _ in range(20):
        vv = rng.normal(size=3)
        T = fmap[:4, :3] @ vv
        # B_r T = R v, and |T| = |v|: no other thrusts of those forces have a smaller norm
        np.testing.assert_allclose(B[np.ix_([0, 1, 5], plane)] @ T, R @ vv, atol=1e-12)
        assert np.linalg.norm(T) == pytest.approx(np.linalg.norm(vv), rel=1e-12)
        np.testing.assert_allclose(T, np.linalg.pinv(B[np.ix_([0, 1, 5], plane)]) @ (R @ vv),
                                   atol=1e-12)


def test_a_plane_without_authority_has_no_reduced_map():
    v = _heavy()
    B = v.allocation_matrix.copy()
    B[5, :4] = 0.0  # no yaw moment from the horizontal thrusters: B_r W B_r' is singular
    lower, upper = v.thrust_bounds
    ok, _R, _map = _minimum_norm_map(B, [0, 1, 2, 3], (lower < upper).astype(float),
                                     [0, 1, 5])
    assert not ok


def test_a_failed_thruster_gets_no_thrust_from_the_map():
    v = _heavy(("h_front_port",))
    lay = layout_params(v)
    p = lay[0]
    assert p["reduced_h"]
    j = list(p["idx_h"][:p["n_h"]]).index(1)  # h_front_port is thruster 1
    assert np.all(p["map_h"][j] == 0.0)


states = st.tuples(
    st.floats(-0.3, 1.2), st.floats(-0.2, 0.2), st.floats(-0.3, 0.3),  # u_r, v_r, w_r
    st.floats(-0.2, 0.2), st.floats(-0.2, 0.2),  # q, r
    st.floats(-0.4, 0.4), st.floats(-3.0, 3.0))  # theta, psi
setpoints = st.tuples(st.floats(0.0, 1.2), st.floats(-0.3, 0.3), st.floats(-0.4, 0.4),
                      st.floats(-0.6, 0.6))


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: Layouts of every shape the reduced solve meets: the Heavy (4 + 4 thrusters, 3 and 2
#: forces), with a horizontal or a vertical thruster failed, the standard BlueROV2 (its two
#: vertical thrusters act in heave only: one force) and a five-thruster AUV (three
#: horizontal thrusters for three forces: no redundancy).
VEHICLES = {
    "heavy": lambda: _heavy(),
    "heavy-h-failed": lambda: _heavy(("h_front_port",)),
    "heavy-v-failed": lambda: _heavy(("v_aft_port",)),
    "bluerov2-standard": lambda: load_vehicle(EXAMPLES / "bluerov2_standard.yaml"),
    "five-thruster": lambda: load_vehicle(EXAMPLES / "five_thruster_auv.yaml"),
}


@functools.cache
def _vehicle(name: str):
    return VEHICLES[name]()


@pytest.mark.parametrize("name", list(VEHICLES))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=states, sp=setpoints)
def test_reduced_solve_gives_the_box_qp_answer(name, x, sp):
    v = _vehicle(name)
    lay = layout_params(v)
    assert lay[0]["reduced_h"] and lay[0]["reduced_v"]
    u_r, v_r, w_r, q, r, theta, psi = x
    state = [0, 0, 5, 0, theta, psi, u_r, v_r, w_r, 0.0, q, r]
    setp = (sp[0], sp[1], sp[2], psi + sp[3])
    reduced, f1, _ = _track(v, lay, state, setp)
    full, f2, _ = _track(v, _without_reduction(lay), state, setp)
    assert f1 == f2 == 0
    # the box QP stops at its own tolerance; the reduced solve is exact to rounding
    np.testing.assert_allclose(reduced, full, atol=1e-6 * (1.0 + np.abs(full).max()))


def test_an_active_bound_is_left_to_the_box_qp():
    v = _heavy()
    lay = layout_params(v)
    state = [0, 0, 5, 0, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0]
    setp = (3.0, 0.0, 0.0, 1.5)  # far beyond what the thrusters can track in one horizon
    reduced, _, _ = _track(v, lay, state, setp)
    full, _, _ = _track(v, _without_reduction(lay), state, setp)
    lower, upper = v.thrust_bounds
    h = list(lay[0]["idx_h"][:lay[0]["n_h"]])
    assert np.all(np.isclose(full[h], upper[h]))  # the horizontal plane is at its bounds
    # where the horizontal plan is the box QP's on both paths; the vertical plane, within
    # its bounds, is solved reduced in one
    np.testing.assert_array_equal(reduced[h], full[h])
    np.testing.assert_allclose(reduced, full, atol=1e-9)


def test_the_warm_start_is_the_shifted_plan_on_both_paths():
    v = _heavy()
    lay = layout_params(v)
    state = [0, 0, 5, 0, 0.05, 0.3, 0.4, 0.02, 0.01, 0, 0.01, 0.02]
    setp = (0.6, 0.0, 0.0, 0.35)
    _t1, _f1, warm1 = _track(v, lay, state, setp)
    _t2, _f2, warm2 = _track(v, _without_reduction(lay), state, setp)
    for a, b in zip(warm1, warm2, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
