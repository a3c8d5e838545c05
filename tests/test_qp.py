"""The QP machinery of the MPCs: condensing and the box-QP solvers (native and DAQP)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit
from scipy.optimize import lsq_linear, minimize

from auvpf.linalg import cholesky_into
from auvpf.qp import (
    _mv,
    _mv_into,
    _tracking_hessian,
    _tracking_hessian_nu2,
    box_qp,
    condense,
    solve_box_qp,
)


def test_condense_matches_direct_simulation():
    rng = np.random.default_rng(3)
    nx, nu, N = 4, 2, 6
    phi = np.eye(nx) + 0.1 * rng.normal(size=(nx, nx))
    gamma = rng.normal(size=(nx, nu))
    drift = rng.normal(size=nx)
    x0 = rng.normal(size=nx)
    outputs = np.array([0, 3])
    S, y_free = condense(phi, gamma, drift, x0, outputs, N)
    assert S.shape == (N * 2, N * nu) and y_free.shape == (N * 2,)
    U = rng.normal(size=N * nu)
    x = x0.copy()
    Y = []
    for k in range(N):  # y(1) is one step ahead of x0
        x = phi @ x + gamma @ U[k * nu:(k + 1) * nu] + drift
        Y.extend(x[[0, 3]])
    np.testing.assert_allclose(S @ U + y_free, Y, atol=1e-12)
    # causality: y(k) depends on u(0..k-1) only
    assert not S[0:2, nu:].any()


def test_condense_accepts_the_documented_tuple_of_outputs():
    # The published signature (commit 4b94ce6): ``outputs: tuple[int, ...]``.
    phi, gamma = np.eye(2), np.array([[1.0], [0.5]])
    S, y_free = condense(phi, gamma, np.zeros(2), np.array([1.0, 2.0]), (1,), 2)
    # x(1) = x0 + gamma u0, x(2) = x(1) + gamma u1: y = x[1] -> [[0.5, 0], [0.5, 0.5]], [2, 2]
    np.testing.assert_allclose(S, [[0.5, 0.0], [0.5, 0.5]])
    np.testing.assert_allclose(y_free, [2.0, 2.0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_box_qp_agrees_with_scipy(seed):
    rng = np.random.default_rng(seed)
    n = 10
    G = rng.normal(size=(n, n))
    H = G @ G.T + 0.5 * np.eye(n)
    f = 5.0 * rng.normal(size=n)
    lower = -rng.uniform(0.2, 1.0, n)
    upper = rng.uniform(0.2, 1.0, n)
    x, exitflag, _iters = solve_box_qp(H, f, lower, upper)
    assert exitflag == 1
    # 0.5 x'Hx + f'x = 0.5 |L'x + L^-1 f|^2 + const with H = L L': a bounded least-squares
    L = np.linalg.cholesky(H)
    ref = lsq_linear(L.T, -np.linalg.solve(L, f), bounds=(lower, upper), method="bvls",
                     tol=1e-14)
    np.testing.assert_allclose(x, ref.x, atol=1e-7)
    assert np.sum(np.isclose(x, lower) | np.isclose(x, upper)) >= 1  # some bound is active
    res = minimize(lambda z: 0.5 * z @ H @ z + f @ z, np.zeros(n), jac=lambda z: H @ z + f,
                   bounds=list(zip(lower, upper, strict=True)), method="L-BFGS-B",
                   options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 10_000})
    np.testing.assert_allclose(x, res.x, atol=1e-5)


def _random_box_qp(seed, n=20):
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(n, n))
    H = G @ G.T + 1e-2 * np.eye(n)
    f = 10.0 * rng.normal(size=n)
    bound = rng.uniform(0.5, 8.0, n)
    return H, f, -bound, bound


@pytest.mark.parametrize("seed", range(8))
def test_native_box_qp_agrees_with_daqp(seed):
    H, f, lower, upper = _random_box_qp(seed)
    x_native, status_native, _ = solve_box_qp(H, f, lower, upper, "native")
    x_daqp, status_daqp, _ = solve_box_qp(H, f, lower, upper, "daqp")
    assert status_native == 1 and status_daqp == 1
    np.testing.assert_allclose(x_native, x_daqp, atol=1e-8)


def test_box_qp_warm_start_gives_the_same_solution():
    H, f, lower, upper = _random_box_qp(11)
    cold, _, it_cold = box_qp(H, f, lower, upper, 50, 1e-10, np.zeros(len(f)))
    warm, _, it_warm = box_qp(H, f, lower, upper, 50, 1e-10, cold + 1e-3)
    np.testing.assert_allclose(cold, warm, atol=1e-9)
    assert it_warm <= it_cold


def test_unknown_solver_is_refused():
    H, f, lower, upper = _random_box_qp(0, n=2)
    with pytest.raises(ValueError, match="unknown QP solver"):
        solve_box_qp(H, f, lower, upper, "osqp")


# --------------------------------------------------------------------------------------
# The interleaved kernels (four independent sums at a time) give the one-at-a-time loops'
# numbers bit for bit: the controllers' thrusts, and so Table I, depend on it.

@njit(cache=False)
def _cholesky_rowwise(Hf, L, n):
    """The textbook loop, one entry at a time (the order of :func:`cholesky_into`'s sums)."""
    for a in range(n):
        acc = Hf[a, a]
        for c in range(a):
            acc -= L[a, c] * L[a, c]
        if not acc > 0.0:
            return False
        L[a, a] = np.sqrt(acc)
        for b in range(a + 1, n):
            acc2 = Hf[b, a]
            for c in range(a):
                acc2 -= L[b, c] * L[a, c]
            L[b, a] = acc2 / L[a, a]
    return True


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 23), st.integers(1, 23), st.integers(0, 2**32 - 1))
def test_interleaved_matrix_vector_product_is_the_row_loop(n, k, seed):
    rng = np.random.default_rng(seed)
    A, x = rng.normal(size=(n, k)) * 10.0 ** rng.uniform(-3, 3, (n, 1)), rng.normal(size=k)
    y = np.full(n, np.nan)
    _mv_into(A, x, y)
    assert np.array_equal(y, _mv(A, x))
    np.testing.assert_allclose(y, A @ x, rtol=1e-12, atol=1e-12 * np.abs(A).sum())


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 22), st.integers(0, 2**32 - 1), st.booleans())
def test_interleaved_cholesky_is_the_textbook_loop(n, seed, spd):
    rng = np.random.default_rng(seed)
    G = rng.normal(size=(n, n))
    Hf = G @ G.T + (n * np.eye(n) if spd else -2.0 * n * np.eye(n))
    L1, L2 = np.zeros((n, n)), np.zeros((n, n))
    ok1, ok2 = cholesky_into(Hf, L1, n, 0.0), _cholesky_rowwise(Hf, L2, n)
    assert ok1 == ok2 == spd
    if spd:
        assert np.array_equal(L1, L2)
        np.testing.assert_allclose(np.tril(L1), np.linalg.cholesky(Hf), rtol=1e-9, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 15), st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_two_input_hessian_is_the_general_loop(N, ny, seed):
    rng = np.random.default_rng(seed)
    P, weights = rng.normal(size=(N, ny, 2)), rng.uniform(0.01, 5.0, ny)
    H1, H2 = np.full((2 * N, 2 * N), np.nan), np.full((2 * N, 2 * N), np.nan)
    _tracking_hessian(P, weights, N, 2, ny, np.empty((2, 2)), H1)
    _tracking_hessian_nu2(P, weights, N, ny, H2)
    assert np.array_equal(H1, H2)
    # and it is 2 S' Q S of the stacked Markov blocks
    S = np.zeros((N * ny, 2 * N))
    for k in range(N):
        for j in range(k + 1):
            S[k * ny:(k + 1) * ny, 2 * j:2 * j + 2] = P[k - j]
    Q = np.diag(np.tile(weights, N))
    np.testing.assert_allclose(H1, 2.0 * S.T @ Q @ S, rtol=1e-10, atol=1e-10)
