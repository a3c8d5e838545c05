"""Minimum-power thrust allocation within the thrusters' bounds (Fossen 2021, sec. 11.2).

A layout of ``n`` thrusters acts on the body through ``tau = B T`` (``B`` 6 x n, column
``[d; r x d]`` for a thruster at ``r`` pushing along the unit vector ``d``). Given a generalised
force ``tau`` (N, N m) the allocation solves the small quadratic program

    min_T  sum_i alpha_i T_i^2     s.t.   B_r T = tau_r,   T_min,i <= T_i <= T_max,i

where ``B_r, tau_r`` are ``B`` and ``tau`` on an orthonormal basis of the range of ``B``
(the rows that no thruster acts on, such as DROP-Sphere's sway and roll, drop out; see
:func:`reduced_allocation`). ``alpha_i`` (W/N^2) is each thruster's quadratic power ratio.

Closed form when no bound is active: ``T = W^-1 B_r' (B_r W^-1 B_r')^-1 tau_r`` with
``W = diag(2 alpha)`` (the weighted pseudo-inverse). With bounds the problem is solved through
its dual: for multipliers ``lambda`` the minimiser over the box is separable,
``T_i(lambda) = clip((B_r' lambda)_i / w_i, T_min,i, T_max,i)``, and the concave dual
``g(lambda)`` has gradient ``tau_r - B_r T(lambda)``. :func:`allocate_into` maximises it by a
semismooth Newton method (the Hessian over the thrusters not at a bound) with a backtracking
line search; it starts from the closed form's multipliers, so with no active bound it returns
the closed form after one step. ``tests/test_allocation.py`` checks it against DAQP to 1e-8.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .linalg import solve_spd

#: Iteration limit of :func:`allocate_into`.
ALLOCATION_MAX_ITER = 60
#: Relative tolerance on the equality residual ``|B_r T - tau_r|`` of :func:`allocate_into`.
ALLOCATION_TOL = 1e-12
#: Rows of ``B`` (and directions of its range) below this fraction of its largest entry are
#: taken as zero: no thruster acts there.
RANGE_TOL = 1e-9


def reduced_allocation(B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, B_r)``: an orthonormal basis ``Q`` (6 x r) of the range of ``B`` and ``B_r = Q' B``.

    ``tau`` is attainable (without bounds) iff ``(I - Q Q') tau = 0``; the allocation
    constrains ``Q' tau``. ``r`` is the rank of ``B`` (directions with a singular value below
    :data:`RANGE_TOL` times the largest are left out).
    """
    B = np.asarray(B, dtype=float)
    U, s, _ = np.linalg.svd(B, full_matrices=False)
    if s.size == 0 or s[0] == 0.0:
        return np.zeros((B.shape[0], 0)), np.zeros((0, B.shape[1]))
    r = int(np.sum(s > RANGE_TOL * s[0]))
    Q = U[:, :r]
    return Q, Q.T @ B


def pseudo_inverse(B_r: np.ndarray, weights: np.ndarray, free: np.ndarray) -> np.ndarray:
    """The weighted pseudo-inverse ``W^-1 B_r' (B_r W^-1 B_r')^-1`` (n x r) over the thrusters
    with ``free`` True (the others get zero rows); the closed form of the allocation."""
    B_r = np.asarray(B_r, dtype=float)
    winv = np.where(free, 1.0 / np.asarray(weights, dtype=float), 0.0)
    H = (B_r * winv) @ B_r.T
    return (winv[:, None] * B_r.T) @ np.linalg.pinv(H)


@njit(cache=True)
def _dual_value(B_r, tau_r, w, lower, upper, lam, T):
    """``g(lambda)`` of the dual; writes ``T(lambda)`` into ``T``."""
    r, n = B_r.shape
    g = 0.0
    for k in range(r):
        g += lam[k] * tau_r[k]
    for i in range(n):
        s = 0.0
        for k in range(r):
            s += B_r[k, i] * lam[k]
        t = min(max(s / w[i], lower[i]), upper[i])
        T[i] = t
        g += 0.5 * w[i] * t * t - s * t
    return g


@njit(cache=True)
def allocate_into(B_r, tau_r, w, lower, upper, lam, T):
    """Minimum-power allocation (module docstring) into ``T`` (n,); ``lam`` (r,) holds the
    start multipliers on entry (zeros: start from the closed form) and the optimum on exit.

    ``w = 2 alpha`` (W/N^2), ``lower <= upper`` (N; equal bounds hold a thruster, e.g. a failed
    one at 0). Returns ``(status, iterations)``: status 1 solved, 0 not attainable within the
    bounds (the dual is unbounded: ``T`` is then the best effort of the last iterate).
    """
    r, n = B_r.shape
    grad = np.empty(r)
    d = np.empty(r)
    H = np.empty((r, r))
    trial = np.empty(r)
    Tt = np.empty(n)
    norm_tau = 0.0
    for k in range(r):
        norm_tau = max(norm_tau, abs(tau_r[k]))
    tol = ALLOCATION_TOL * (1.0 + norm_tau)
    all_zero = True
    for k in range(r):
        if lam[k] != 0.0:
            all_zero = False
    if all_zero:
        # the closed form's multipliers: every thruster that is not held counts as free
        for a in range(r):
            for b in range(r):
                acc = 0.0
                for i in range(n):
                    if lower[i] < upper[i]:
                        acc += B_r[a, i] * B_r[b, i] / w[i]
                H[a, b] = acc
        for k in range(r):
            grad[k] = tau_r[k]
        solve_spd(H, grad, lam)
    g = _dual_value(B_r, tau_r, w, lower, upper, lam, T)
    for it in range(ALLOCATION_MAX_ITER):
        res = 0.0
        for k in range(r):
            acc = tau_r[k]
            for i in range(n):
                acc -= B_r[k, i] * T[i]
            grad[k] = acc
            res = max(res, abs(acc))
        if res <= tol:
            return 1, it
        # a certificate of infeasibility: no thrust within the bounds reaches as far as tau_r
        # along the ascent direction grad (the box's support function falls short of grad' tau)
        reach, target = 0.0, 0.0
        for k in range(r):
            target += grad[k] * tau_r[k]
        for i in range(n):
            c = 0.0
            for k in range(r):
                c += grad[k] * B_r[k, i]
            reach += max(c * lower[i], c * upper[i])
        if reach < target - tol * (1.0 + abs(target)):
            return 0, it
        for a in range(r):
            for b in range(r):
                H[a, b] = 0.0
        for i in range(n):
            s = 0.0
            for k in range(r):
                s += B_r[k, i] * lam[k]
            x = s / w[i]
            if lower[i] < upper[i] and lower[i] <= x <= upper[i]:
                for a in range(r):
                    for b in range(r):
                        H[a, b] += B_r[a, i] * B_r[b, i] / w[i]
        solve_spd(H, grad, d)
        slope = 0.0
        for k in range(r):
            slope += grad[k] * d[k]
        step = 1.0
        accepted = False
        for _ in range(40):
            for k in range(r):
                trial[k] = lam[k] + step * d[k]
            gt = _dual_value(B_r, tau_r, w, lower, upper, trial, Tt)
            if gt >= g + 1e-4 * step * slope or gt >= g and step < 1e-6:
                accepted = True
                break
            step *= 0.5
        if not accepted:  # no ascent left: a maximum (or an unbounded dual's plateau)
            break
        for k in range(r):
            lam[k] = trial[k]
        for i in range(n):
            T[i] = Tt[i]
        g = gt
        big = 0.0
        for k in range(r):
            big = max(big, abs(lam[k]))
        if big > 1e15:
            return 0, it
    res = 0.0
    for k in range(r):
        acc = tau_r[k]
        for i in range(n):
            acc -= B_r[k, i] * T[i]
        res = max(res, abs(acc))
    return (1 if res <= 1e3 * tol else 0), ALLOCATION_MAX_ITER


def allocate(B: np.ndarray, tau: np.ndarray, alpha: np.ndarray, lower: np.ndarray,
             upper: np.ndarray) -> tuple[np.ndarray, bool]:
    """Minimum-power thrusts ``T`` (N) for the generalised force ``tau`` (6,), and whether
    ``tau`` is attainable within the bounds (module docstring).

    ``B`` is the 6 x n allocation matrix, ``alpha`` (n,) the power ratios (W/N^2, > 0),
    ``lower``/``upper`` (n,) the thrust bounds (N). The components of ``tau`` outside the range
    of ``B`` make it unattainable.
    """
    Q, B_r = reduced_allocation(B)
    tau = np.asarray(tau, dtype=float)
    tau_r = Q.T @ tau
    outside = tau - Q @ tau_r
    scale = 1.0 + float(np.max(np.abs(tau))) if tau.size else 1.0
    T = np.zeros(B.shape[1])
    if B_r.shape[0] == 0:
        return T, bool(np.max(np.abs(tau)) == 0.0)
    lam = np.zeros(B_r.shape[0])
    status, _ = allocate_into(np.ascontiguousarray(B_r), tau_r, 2.0 * np.asarray(alpha, float),
                              np.asarray(lower, float), np.asarray(upper, float), lam, T)
    return T, bool(status == 1 and np.max(np.abs(outside)) <= 1e-9 * scale)
