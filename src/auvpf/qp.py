"""Condensed tracking QPs and their box-constrained solvers (the numerical core of eqs. 10-11).

* :func:`tracking_qp`: the quadratic program ``min 0.5 U'HU + f'U`` of a tracking cost over
  an affine model discretised with the control period (4th-order Taylor series of the matrix
  exponential), condensed in the inputs ``U = [u(0), ..., u(N-1)]``; outputs at ``k = 1..N``
  (k = 1 is one period ahead; the horizon does not count the current state).
* :func:`condense`: the explicit prediction matrices ``Y = S U + y_free`` (a reference for
  :func:`tracking_qp`, which assembles the same Hessian from the Markov blocks).
* :func:`box_qp`: a compiled projected-Newton solver for ``lower <= U <= upper``;
  :func:`solve_box_qp` calls it, or DAQP (a dual active-set solver) as an option. Both give
  the same solution to 1e-8 (``tests/test_qp.py``).
* :class:`QPStats`: per-solve statistics reported by the solver.

The small matrix helpers ``_mm``, ``_mv``, ``_dot`` are loops because for these 2-20 sized
matrices they are about 10x faster in compiled code than a BLAS call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import daqp
import numpy as np
from numba import njit

#: QP solvers of :func:`solve_box_qp`.
QP_SOLVERS = ("native", "daqp")
#: Iteration limit and gradient tolerance of :func:`box_qp` in the MPCs.
BOX_QP_MAX_ITER, BOX_QP_TOL = 50, 1e-10


@dataclass
class QPStats:
    """Per-solve statistics reported by the solver (last solve)."""

    exitflag: int = 0
    iterations: int = 0
    solves: int = 0
    failures: int = 0


@njit(cache=True)
def _mm(A, B):
    """``A @ B`` by loops: for these 2-20 sized matrices ~10x faster than a BLAS call."""
    n, k = A.shape
    m = B.shape[1]
    C = np.zeros((n, m))
    for i in range(n):
        for p in range(k):
            a = A[i, p]
            if a != 0.0:
                for j in range(m):
                    C[i, j] += a * B[p, j]
    return C


@njit(cache=True)
def _mv(A, x):
    """``A @ x`` by loops (see :func:`_mm`)."""
    n, k = A.shape
    y = np.zeros(n)
    for i in range(n):
        acc = 0.0
        for p in range(k):
            acc += A[i, p] * x[p]
        y[i] = acc
    return y


@njit(cache=True)
def _dot(x, y):
    """``x @ y`` by a loop (see :func:`_mm`)."""
    acc = 0.0
    for i in range(x.shape[0]):
        acc += x[i] * y[i]
    return acc


@njit(cache=True)
def _discretise(A: np.ndarray, dt: float):
    """``Phi = exp(A dt)`` and ``Psi = int_0^dt exp(A s) ds`` by 4th-order Taylor series."""
    n = A.shape[0]
    Ad = A * dt
    Ad2 = _mm(Ad, Ad)
    Ad3 = _mm(Ad2, Ad)
    eye = np.eye(n)
    phi = eye + Ad + Ad2 / 2.0 + Ad3 / 6.0 + _mm(Ad3, Ad) / 24.0
    psi = dt * (eye + Ad / 2.0 + Ad2 / 6.0 + Ad3 / 24.0)
    return phi, psi


def condense(phi: np.ndarray, gamma: np.ndarray, drift: np.ndarray, x0: np.ndarray,
             outputs, horizon: int):
    """Prediction matrices of ``x(k+1) = Phi x(k) + Gamma u(k) + drift``.

    Returns ``(S, y_free)`` with the stacked outputs ``Y = [y(1); ...; y(N)] = S U + y_free``,
    ``y(k) = x(k)[outputs]`` (``outputs``: sequence of state indices).
    """
    return _condense(np.ascontiguousarray(phi, dtype=float),
                     np.ascontiguousarray(gamma, dtype=float),
                     np.asarray(drift, dtype=float), np.asarray(x0, dtype=float),
                     np.asarray(outputs, dtype=np.int64), int(horizon))


@njit(cache=True)
def _condense(phi, gamma, drift, x0, outputs, horizon):
    """Compiled body of :func:`condense`."""
    nx, nu = gamma.shape
    ny = outputs.shape[0]
    S = np.zeros((horizon * ny, horizon * nu))
    y_free = np.empty(horizon * ny)
    blocks = np.empty((horizon, ny, nu))
    p = gamma.copy()
    x = x0.copy()
    for k in range(horizon):
        for i in range(ny):
            blocks[k, i, :] = p[outputs[i], :]  # C Phi^k Gamma
            y_free[k * ny + i] = 0.0
        p = _mm(phi, p)
        x = _mv(phi, x) + drift
        for i in range(ny):
            y_free[k * ny + i] = x[outputs[i]]
    for k in range(horizon):
        for j in range(k + 1):
            S[k * ny:(k + 1) * ny, j * nu:(j + 1) * nu] = blocks[k - j]
    return S, y_free


@njit(cache=True)
def tracking_qp(f0, A, B, x0, outputs, weights, refs, horizon, dt, input_weight):
    """Condensed QP ``min 0.5 U'HU + f'U`` of a tracking cost (eqs. 10-11).

    Cost ``sum_{k=1}^{N} sum_i weights[i] (x(k)[outputs[i]] - refs[i])^2 + rho |U|^2`` for the
    affine model ``x_dot = f0 + A (x - x0) + B u`` discretised with ``dt``; equal to
    ``H = 2 (S' Q S + rho I)``, ``f = 2 S' Q (y_free - ref)`` with ``S, y_free`` from
    :func:`condense`, but assembled from the ``N`` Markov blocks ``P_i = C Phi^i Gamma``
    without forming ``S``: block ``(j, j + d)`` of ``S' Q S`` is
    ``sum_{i=d}^{N-1-j} P_i' Q P_{i-d}``, a running sum over ``j`` (O(N^2) small blocks
    instead of O(N^3) products; ``tests/test_mpc.py`` compares both).
    """
    phi, psi = _discretise(A, dt)
    gamma = _mm(psi, B)
    drift = _mv(psi, f0 - _mv(A, x0))
    nx, nu = gamma.shape
    ny = outputs.shape[0]
    N = horizon
    P = np.empty((N, ny, nu))  # Markov blocks C Phi^i Gamma
    e = np.empty((N, ny))  # free-response error y_free(k+1) - ref
    p = gamma.copy()
    p_next = np.empty_like(p)
    x = x0.copy()
    x_next = np.empty_like(x)
    for k in range(N):
        for i in range(ny):
            for c in range(nu):
                P[k, i, c] = p[outputs[i], c]
        for r in range(nx):  # p <- Phi p, x <- Phi x + drift, in place
            acc_x = drift[r]
            for q in range(nx):
                acc_x += phi[r, q] * x[q]
            x_next[r] = acc_x
            for c in range(nu):
                acc = 0.0
                for q in range(nx):
                    acc += phi[r, q] * p[q, c]
                p_next[r, c] = acc
        p, p_next = p_next, p
        x, x_next = x_next, x
        for i in range(ny):
            e[k, i] = x[outputs[i]] - refs[i]
    m = N * nu
    H = np.zeros((m, m))
    for d in range(N):
        blk = np.zeros((nu, nu))
        for j in range(N - 1 - d, -1, -1):
            i_hi = N - 1 - j  # new term i = N-1-j of the running sum
            for a in range(nu):
                for b in range(nu):
                    acc = 0.0
                    for o in range(ny):
                        acc += P[i_hi, o, a] * weights[o] * P[i_hi - d, o, b]
                    blk[a, b] += acc
            # block (j, j+d) holds P_{k-j}' Q P_{k-j-d}: rows of U_j, columns of U_{j+d}
            for a in range(nu):
                for b in range(nu):
                    H[j * nu + a, (j + d) * nu + b] = 2.0 * blk[a, b]
                    H[(j + d) * nu + b, j * nu + a] = 2.0 * blk[a, b]
    for a in range(m):
        H[a, a] += 2.0 * input_weight
    f = np.zeros(m)
    for j in range(N):
        for a in range(nu):
            acc = 0.0
            for k in range(j, N):
                for o in range(ny):
                    acc += P[k - j, o, a] * weights[o] * e[k, o]
            f[j * nu + a] = 2.0 * acc
    return H, f


@njit(cache=True)
def box_qp(H, f, lower, upper, max_iter, tol, x_init):
    """Projected-Newton solver of ``min 0.5 x'Hx + f'x`` s.t. ``lower <= x <= upper``.

    The small hand-written kernel of the hot path (Bertsekas' projected Newton method, as in
    Tassa et al.'s ``boxQP``): at each iteration the variables at a bound whose gradient points
    out of the box are clamped, a Newton step is taken on the free ones (Cholesky of the free
    block of H) and an Armijo search along the projected path keeps the iterate in the box.
    For these 20-variable, strictly convex problems it converges in 1-5 iterations; called
    from compiled code it takes about a tenth of DAQP's time including DAQP's Python call
    (``make bench``). ``tests/test_mpc.py`` checks it against DAQP on random and MPC problems.

    ``x_init`` (projected into the box) is the starting point; the MPCs pass their previous
    plan shifted by one step, which usually has the optimal active set already.

    Returns
    -------
    x : numpy.ndarray
    status : int
        1 converged, 0 iteration limit, -1 not positive definite / non-finite.
    iterations : int
    """
    n = f.shape[0]
    x = np.zeros(n)
    for i in range(n):
        xi = x_init[i] if math.isfinite(x_init[i]) else 0.0
        x[i] = min(max(xi, lower[i]), upper[i])
    Hx = _mv(H, x)
    grad = Hx + f
    value = 0.5 * _dot(x, Hx) + _dot(f, x)
    free = np.ones(n, dtype=np.bool_)
    idx = np.empty(n, dtype=np.int64)
    Hf = np.empty((n, n))
    gf = np.empty(n)
    L = np.zeros((n, n))
    y = np.empty(n)
    d = np.empty(n)
    dx = np.zeros(n)
    xc = np.empty(n)
    Hxc = np.empty(n)
    for it in range(max_iter):
        nfree = 0
        for i in range(n):
            at_lo = x[i] <= lower[i] and grad[i] > 0.0
            at_hi = x[i] >= upper[i] and grad[i] < 0.0
            free[i] = not (at_lo or at_hi)
            if free[i]:
                nfree += 1
        if nfree == 0:
            return x, 1, it
        k = 0
        gnorm = 0.0
        for i in range(n):
            if free[i]:
                idx[k] = i
                gnorm += grad[i] * grad[i]
                k += 1
        if gnorm < tol * tol:
            return x, 1, it
        for a in range(nfree):
            gf[a] = grad[idx[a]]
            for b in range(nfree):
                Hf[a, b] = H[idx[a], idx[b]]
        # Cholesky Hf = L L' (lower triangle of the first nfree rows and columns)
        for a in range(nfree):
            acc = Hf[a, a]
            for c in range(a):
                acc -= L[a, c] * L[a, c]
            if not acc > 0.0:
                return x, -1, it
            L[a, a] = math.sqrt(acc)
            for b in range(a + 1, nfree):
                acc2 = Hf[b, a]
                for c in range(a):
                    acc2 -= L[b, c] * L[a, c]
                L[b, a] = acc2 / L[a, a]
        for a in range(nfree):
            acc = -gf[a]
            for c in range(a):
                acc -= L[a, c] * y[c]
            y[a] = acc / L[a, a]
        for a in range(nfree - 1, -1, -1):
            acc = y[a]
            for c in range(a + 1, nfree):
                acc -= L[c, a] * d[c]
            d[a] = acc / L[a, a]
        dx[:] = 0.0
        for a in range(nfree):
            dx[idx[a]] = d[a]
        slope = _dot(dx, grad)
        step = 1.0
        accepted = False
        vc = value
        for _ in range(30):
            for i in range(n):
                xc[i] = min(max(x[i] + step * dx[i], lower[i]), upper[i])
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += H[i, j] * xc[j]
                Hxc[i] = acc
            vc = 0.5 * _dot(xc, Hxc) + _dot(f, xc)
            if vc - value <= 0.1 * step * slope or vc < value - 1e-300:
                accepted = True
                break
            step *= 0.5
        if not accepted:
            return x, 1, it
        improvement = value - vc
        x[:] = xc
        value = vc
        for i in range(n):
            grad[i] = Hxc[i] + f[i]
        if improvement <= 1e-14 * (1.0 + abs(value)):
            return x, 1, it + 1
    return x, 0, max_iter


def solve_box_qp(H: np.ndarray, f: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 solver: str = "native", x_init: np.ndarray | None = None
                 ) -> tuple[np.ndarray, int, int]:
    """``min 0.5 x'Hx + f'x`` s.t. ``lower <= x <= upper``.

    Parameters
    ----------
    solver : {"native", "daqp"}
        ``"native"``: :func:`box_qp`; ``"daqp"``: the DAQP dual active-set solver.
    x_init : numpy.ndarray or None
        Warm start of :func:`box_qp` (DAQP starts cold); ``None`` starts at 0.

    Returns
    -------
    x, status, iterations
        ``status`` 1 means optimal (DAQP's exitflag for ``"daqp"``).
    """
    H = np.ascontiguousarray(H, dtype=float)
    f = np.ascontiguousarray(f, dtype=float)
    lower = np.ascontiguousarray(lower, dtype=float)
    upper = np.ascontiguousarray(upper, dtype=float)
    if solver == "daqp":
        A = np.zeros((0, len(f)))
        x, _fval, exitflag, info = daqp.solve(H, f, A, upper, lower)
        return np.asarray(x, dtype=float), int(exitflag), int(info["iterations"])
    if solver != "native":
        raise ValueError(f"unknown QP solver {solver!r}; expected one of {QP_SOLVERS}")
    start = np.zeros(len(f)) if x_init is None else np.asarray(x_init, dtype=float)
    x, status, iterations = box_qp(H, f, lower, upper, BOX_QP_MAX_ITER, BOX_QP_TOL, start)
    return x, int(status), int(iterations)
