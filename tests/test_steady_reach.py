"""A layout's steady state at and beyond its thrusters' reach (auvpf.setpoints._layout_thrusts).

The top surge speed puts thrusters exactly at their bounds; rounding must not send it to the
bounded allocation, and a force beyond what the thrusters reach must be refused at once, with
the answer the bounded allocation gives.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from auvpf.allocation import allocate
from auvpf.setpoints import BOUND_SLACK, steady_state_allocation, steady_state_params
from auvpf.vehicle import shipped_vehicle

HEAVY = shipped_vehicle("bluerov2_heavy")


def _steady_tau(v, u_r, w_r, theta):
    """Eq. 5's generalised force [surge, 0, heave, 0, pitch, 0] (N, N m)."""
    sp = steady_state_params(v)[0]
    sth, cth = math.sin(theta), math.cos(theta)
    surge = sp["X_u"] * u_r + sp["W_minus_B"] * sth
    heave = sp["Z_w"] * w_r - sp["W_minus_B"] * cth
    pitch = sp["restoring_z"] * sth + sp["restoring_x"] * cth + sp["m11_minus_m33"] * u_r * w_r
    return np.array([surge, 0.0, heave, 0.0, pitch, 0.0])


def test_the_top_surge_speed_is_within_reach_at_the_bounds():
    u_max = HEAVY.max_surge_speed
    T, ok = steady_state_allocation(HEAVY, u_max, 0.0, 0.0)
    lower, upper = HEAVY.thrust_bounds
    assert ok
    assert np.all(T >= lower) and np.all(T <= upper)
    horizontal = [i for i, t in enumerate(HEAVY.thrusters) if abs(t.direction[2]) < 0.5]
    np.testing.assert_allclose(T[horizontal], upper[horizontal], rtol=0, atol=1e-7)
    # the thrusts give the force, to the rounding allowance
    tau = _steady_tau(HEAVY, u_max, 0.0, 0.0)
    np.testing.assert_allclose(HEAVY.allocation_matrix @ T, tau,
                               atol=BOUND_SLACK * 10 * (1 + np.abs(tau).max()))


def test_a_surge_beyond_reach_is_refused():
    T, ok = steady_state_allocation(HEAVY, 1.01 * HEAVY.max_surge_speed, 0.0, 0.0)
    assert not ok
    lower, upper = HEAVY.thrust_bounds
    _, attainable = allocate(HEAVY.allocation_matrix, _steady_tau(
        HEAVY, 1.01 * HEAVY.max_surge_speed, 0.0, 0.0), HEAVY.thruster_alphas, lower, upper)
    assert not attainable


def _weak_heavy():
    """The Heavy with one horizontal thruster limited to 20 N forward: where the closed form
    asks more of it, the other three can make up for it (the bounded allocation's case)."""
    first = dataclasses.replace(HEAVY.thrusters[0], T_max_N=20.0)
    return dataclasses.replace(HEAVY, thrusters=(first, *HEAVY.thrusters[1:]))


@pytest.mark.parametrize("vehicle", [HEAVY, _weak_heavy()], ids=["heavy", "weak"])
def test_steady_feasibility_is_the_bounded_allocations(vehicle):
    lower, upper = vehicle.thrust_bounds
    A = steady_state_params(vehicle)[0]["alloc_A"][:vehicle.n_thrusters]
    seen = {True: 0, False: 0, "rescued": 0}
    for u in np.linspace(0.0, 1.2, 13):
        for w in np.linspace(-1.0, 1.0, 9):
            for theta in np.linspace(-0.7, 0.7, 8):
                u_r = u * HEAVY.max_surge_speed
                _T, ok = steady_state_allocation(vehicle, u_r, w, theta)
                tau = _steady_tau(vehicle, u_r, w, theta)
                T_ref, attainable = allocate(vehicle.allocation_matrix, tau,
                                             vehicle.thruster_alphas, lower, upper)
                closed = A @ tau[[0, 2, 4]]
                if attainable:
                    # clear of the reach's edge (the rounding allowance): the same answer
                    if np.min(np.minimum(T_ref - lower, upper - T_ref)) > -1e-9 and \
                            np.abs(vehicle.allocation_matrix @ T_ref - tau).max() < 1e-9:
                        assert ok, (u, w, theta)
                        seen[True] += 1
                        seen["rescued"] += bool(np.any(closed > upper + 1e-6)
                                                or np.any(closed < lower - 1e-6))
                elif np.abs(vehicle.allocation_matrix @ T_ref - tau).max() > 1e-6:
                    assert not ok, (u, w, theta)
                    seen[False] += 1
    assert seen[True] > 100 and seen[False] > 100, seen
    if vehicle is not HEAVY:
        assert seen["rescued"] > 20, seen  # the bounded allocation's case is exercised
