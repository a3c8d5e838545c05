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

from .linalg import cholesky_into, cholesky_solve_into

#: QP solvers of :func:`solve_box_qp`.
QP_SOLVERS = ("native", "daqp")
#: Iteration limit and gradient tolerance of :func:`box_qp` in the MPCs. The limit is a NumPy
#: integer: a Python one is a literal to numba, which compiled :func:`box_qp` and its callees
#: again for it beside the ``int64`` a Python caller passes.
BOX_QP_MAX_ITER, BOX_QP_TOL = np.int64(50), 1e-10


@dataclass
class QPStats:
    """Statistics of :meth:`auvpf.mpc.PlaneMPC.solve` (the last solve's exit flag and
    iterations; counts of solves and failures). Not updated by the controllers' compiled step."""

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
def _mm_into(A, B, C):
    """``C = A @ B`` in place, by the loops of :func:`_mm` (the same sums in the same order)."""
    n, k = A.shape
    m = B.shape[1]
    C[:, :] = 0.0
    for i in range(n):
        for p in range(k):
            a = A[i, p]
            if a != 0.0:
                for j in range(m):
                    C[i, j] += a * B[p, j]


@njit(cache=True)
def _mv_into(A, x, y):
    """``y = A @ x`` in place: the sums of :func:`_mv`, each in the same order (so the same
    numbers), four rows at a time. Each row's sum is a chain of dependent additions, which
    one at a time leave the floating-point unit waiting on the previous one; four
    independent chains interleave (with the two below, the compiled control step went from
    about 23.4 to 19.6 us, ``docs/performance.md``). ``tests/test_qp.py`` holds the result
    equal to :func:`_mv`'s."""
    n, k = A.shape
    i = 0
    while i + 3 < n:
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for p in range(k):
            xp = x[p]
            s0 += A[i, p] * xp
            s1 += A[i + 1, p] * xp
            s2 += A[i + 2, p] * xp
            s3 += A[i + 3, p] * xp
        y[i], y[i + 1], y[i + 2], y[i + 3] = s0, s1, s2, s3
        i += 4
    while i < n:
        acc = 0.0
        for p in range(k):
            acc += A[i, p] * x[p]
        y[i] = acc
        i += 1


@njit(cache=True)
def _discretise_into(A, dt, Ad, Ad2, Ad3, Ad4, phi, psi):
    """:func:`_discretise` into given ``(n, n)`` arrays (``Ad .. Ad4`` are scratch)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            Ad[i, j] = A[i, j] * dt
    _mm_into(Ad, Ad, Ad2)
    _mm_into(Ad2, Ad, Ad3)
    _mm_into(Ad3, Ad, Ad4)
    for i in range(n):
        for j in range(n):
            e = 1.0 if i == j else 0.0
            phi[i, j] = e + Ad[i, j] + Ad2[i, j] / 2.0 + Ad3[i, j] / 6.0 + Ad4[i, j] / 24.0
            psi[i, j] = dt * (e + Ad[i, j] / 2.0 + Ad2[i, j] / 6.0 + Ad3[i, j] / 24.0)


@njit(cache=True)
def _discretise(A: np.ndarray, dt: float):
    """``Phi = exp(A dt)`` and ``Psi = int_0^dt exp(A s) ds`` by 4th-order Taylor series."""
    n = A.shape[0]
    scratch = np.empty((6, n, n))
    _discretise_into(A, dt, scratch[0], scratch[1], scratch[2], scratch[3], scratch[4],
                     scratch[5])
    return scratch[4].copy(), scratch[5].copy()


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
def tracking_qp_size(nx, nu, ny, horizon):
    """Floats of scratch that :func:`_tracking_qp_into` needs (``nx`` states, ``nu`` inputs,
    ``ny`` outputs, horizon ``N``)."""
    return 6 * nx * nx + 3 * nx * nu + 5 * nx + horizon * ny * (nu + 1) + nu * nu


@njit(cache=True)
def _tracking_hessian(P, weights, N, nu, ny, blk, H):
    """``H = 2 S' Q S`` (without ``rho``) from the Markov blocks ``P`` ``(N, ny, nu)``: block
    ``(j, j + d)`` is the running sum ``sum_{i=d}^{N-1-j} P_i' Q P_{i-d}`` over ``j``
    (see :func:`tracking_qp`), accumulated in the scratch ``blk`` ``(nu, nu)``."""
    for d in range(N):
        blk[:, :] = 0.0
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


@njit(cache=True)
def _tracking_hessian_nu2(P, weights, N, ny, H):
    """:func:`_tracking_hessian` for two inputs (both planes of eq. 2's layout): the same
    products and sums in the same order, and the same writes in the same order (the two
    off-diagonal entries of a diagonal block are written twice, the second value staying),
    with the running block sum in four scalars instead of the scratch ``blk``, which the
    compiler must reload from memory at every term (``tests/test_qp.py`` holds both to the
    same numbers)."""
    for d in range(N):
        b00 = 0.0
        b01 = 0.0
        b10 = 0.0
        b11 = 0.0
        for j in range(N - 1 - d, -1, -1):
            i_hi = N - 1 - j
            i_lo = i_hi - d
            a00 = 0.0
            a01 = 0.0
            a10 = 0.0
            a11 = 0.0
            for o in range(ny):
                w = weights[o]
                p0 = P[i_hi, o, 0] * w
                p1 = P[i_hi, o, 1] * w
                q0 = P[i_lo, o, 0]
                q1 = P[i_lo, o, 1]
                a00 += p0 * q0
                a01 += p0 * q1
                a10 += p1 * q0
                a11 += p1 * q1
            b00 += a00
            b01 += a01
            b10 += a10
            b11 += a11
            r = 2 * j
            c = 2 * (j + d)
            H[r, c] = 2.0 * b00
            H[c, r] = 2.0 * b00
            H[r, c + 1] = 2.0 * b01
            H[c + 1, r] = 2.0 * b01
            H[r + 1, c] = 2.0 * b10
            H[c, r + 1] = 2.0 * b10
            H[r + 1, c + 1] = 2.0 * b11
            H[c + 1, r + 1] = 2.0 * b11


@njit(cache=True)
def _tracking_hessian_nu3(P, weights, N, ny, H):
    """:func:`_tracking_hessian` for three inputs (the BlueROV2 Heavy's horizontal plane in
    its forces, :func:`auvpf.mpc._reduced_plane`), as :func:`_tracking_hessian_nu2` is for two:
    the same products, sums and writes in the same order, the running block in nine scalars
    (``tests/test_hstep.py`` holds it to the general loop)."""
    for d in range(N):
        b00 = b01 = b02 = 0.0
        b10 = b11 = b12 = 0.0
        b20 = b21 = b22 = 0.0
        for j in range(N - 1 - d, -1, -1):
            i_hi = N - 1 - j
            i_lo = i_hi - d
            a00 = a01 = a02 = 0.0
            a10 = a11 = a12 = 0.0
            a20 = a21 = a22 = 0.0
            for o in range(ny):
                w = weights[o]
                p0 = P[i_hi, o, 0] * w
                p1 = P[i_hi, o, 1] * w
                p2 = P[i_hi, o, 2] * w
                q0 = P[i_lo, o, 0]
                q1 = P[i_lo, o, 1]
                q2 = P[i_lo, o, 2]
                a00 += p0 * q0
                a01 += p0 * q1
                a02 += p0 * q2
                a10 += p1 * q0
                a11 += p1 * q1
                a12 += p1 * q2
                a20 += p2 * q0
                a21 += p2 * q1
                a22 += p2 * q2
            b00 += a00
            b01 += a01
            b02 += a02
            b10 += a10
            b11 += a11
            b12 += a12
            b20 += a20
            b21 += a21
            b22 += a22
            r = 3 * j
            c = 3 * (j + d)
            H[r, c] = 2.0 * b00
            H[c, r] = 2.0 * b00
            H[r, c + 1] = 2.0 * b01
            H[c + 1, r] = 2.0 * b01
            H[r, c + 2] = 2.0 * b02
            H[c + 2, r] = 2.0 * b02
            H[r + 1, c] = 2.0 * b10
            H[c, r + 1] = 2.0 * b10
            H[r + 1, c + 1] = 2.0 * b11
            H[c + 1, r + 1] = 2.0 * b11
            H[r + 1, c + 2] = 2.0 * b12
            H[c + 2, r + 1] = 2.0 * b12
            H[r + 2, c] = 2.0 * b20
            H[c, r + 2] = 2.0 * b20
            H[r + 2, c + 1] = 2.0 * b21
            H[c + 1, r + 2] = 2.0 * b21
            H[r + 2, c + 2] = 2.0 * b22
            H[c + 2, r + 2] = 2.0 * b22



@njit(cache=True)
def _tracking_qp_into(f0, A, B, x0, outputs, weights, refs, horizon, dt, input_weight, H, f,
                      ws):
    """:func:`tracking_qp` into ``H`` ``(N nu, N nu)`` and ``f`` ``(N nu,)``, with the
    scratch ``ws`` (:func:`tracking_qp_size` floats) instead of fresh arrays: the same
    operations in the same order, so the same numbers."""
    nx, nu = B.shape
    ny = outputs.shape[0]
    N = horizon
    off = 0
    Ad = ws[off:off + nx * nx].reshape((nx, nx))
    off += nx * nx
    Ad2 = ws[off:off + nx * nx].reshape((nx, nx))
    off += nx * nx
    Ad3 = ws[off:off + nx * nx].reshape((nx, nx))
    off += nx * nx
    Ad4 = ws[off:off + nx * nx].reshape((nx, nx))
    off += nx * nx
    phi = ws[off:off + nx * nx].reshape((nx, nx))
    off += nx * nx
    psi = ws[off:off + nx * nx].reshape((nx, nx))
    off += nx * nx
    gamma = ws[off:off + nx * nu].reshape((nx, nu))
    off += nx * nu
    p = ws[off:off + nx * nu].reshape((nx, nu))
    off += nx * nu
    p_next = ws[off:off + nx * nu].reshape((nx, nu))
    off += nx * nu
    Ax0 = ws[off:off + nx]
    off += nx
    rhs = ws[off:off + nx]
    off += nx
    drift = ws[off:off + nx]
    off += nx
    x = ws[off:off + nx]
    off += nx
    x_next = ws[off:off + nx]
    off += nx
    P = ws[off:off + N * ny * nu].reshape((N, ny, nu))  # Markov blocks C Phi^i Gamma
    off += N * ny * nu
    e = ws[off:off + N * ny].reshape((N, ny))  # free-response error y_free(k+1) - ref
    off += N * ny
    blk = ws[off:off + nu * nu].reshape((nu, nu))
    _discretise_into(A, dt, Ad, Ad2, Ad3, Ad4, phi, psi)
    _mm_into(psi, B, gamma)
    _mv_into(A, x0, Ax0)
    for r in range(nx):
        rhs[r] = f0[r] - Ax0[r]
    _mv_into(psi, rhs, drift)
    p[:, :] = gamma
    x[:] = x0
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
    H[:, :] = 0.0
    if nu == 2:  # both planes of eq. 2's layout: the loop below with the block in scalars
        _tracking_hessian_nu2(P, weights, N, ny, H)
    elif nu == 3:  # a layout's horizontal plane in surge, sway and yaw force
        _tracking_hessian_nu3(P, weights, N, ny, H)
    else:
        _tracking_hessian(P, weights, N, nu, ny, blk, H)
    for a in range(m):
        H[a, a] += 2.0 * input_weight
    f[:] = 0.0
    for j in range(N):
        if nu == 2 or nu == 3:  # the inputs' sums side by side, each in the loop's order below
            acc0 = 0.0
            acc1 = 0.0
            acc2 = 0.0
            for k in range(j, N):
                for o in range(ny):
                    we = e[k, o]
                    w = weights[o]
                    acc0 += P[k - j, o, 0] * w * we
                    acc1 += P[k - j, o, 1] * w * we
                    if nu == 3:
                        acc2 += P[k - j, o, 2] * w * we
            f[j * nu] = 2.0 * acc0
            f[j * nu + 1] = 2.0 * acc1
            if nu == 3:
                f[j * nu + 2] = 2.0 * acc2
            continue
        for a in range(nu):
            acc = 0.0
            for k in range(j, N):
                for o in range(ny):
                    acc += P[k - j, o, a] * weights[o] * e[k, o]
            f[j * nu + a] = 2.0 * acc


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
    nx, nu = B.shape
    m = horizon * nu
    H = np.empty((m, m))
    f = np.empty(m)
    ws = np.empty(tracking_qp_size(nx, nu, outputs.shape[0], horizon))
    _tracking_qp_into(f0, A, B, x0, outputs, weights, refs, horizon, dt, input_weight, H, f, ws)
    return H, f


@njit(cache=True)
def box_qp_size(n):
    """Floats of scratch that :func:`_box_qp_into` needs for ``n`` variables (and ``2 n``
    integers)."""
    return 2 * n * n + 7 * n


@njit(cache=True)
def _box_qp_into(H, f, lower, upper, max_iter, tol, x_init, x, ws, iws):
    """:func:`box_qp` with the solution written into ``x`` ``(n,)`` and the scratch ``ws``
    (:func:`box_qp_size` floats) and ``iws`` (``2 n`` int64) instead of fresh arrays: the
    same operations in the same order. Returns ``(status, iterations)``."""
    n = f.shape[0]
    for i in range(n):
        xi = x_init[i] if math.isfinite(x_init[i]) else 0.0
        x[i] = min(max(xi, lower[i]), upper[i])
    off = 0
    Hx = ws[off:off + n]
    off += n
    grad = ws[off:off + n]
    off += n
    Hf = ws[off:off + n * n].reshape((n, n))
    off += n * n
    L = ws[off:off + n * n].reshape((n, n))
    off += n * n
    gf = ws[off:off + n]
    off += n
    d = ws[off:off + n]
    off += n
    dx = ws[off:off + n]
    off += n
    xc = ws[off:off + n]
    off += n
    Hxc = ws[off:off + n]
    free = iws[0:n]
    idx = iws[n:2 * n]
    _mv_into(H, x, Hx)
    for i in range(n):
        grad[i] = Hx[i] + f[i]
    value = 0.5 * _dot(x, Hx) + _dot(f, x)
    L[:, :] = 0.0
    dx[:] = 0.0
    for it in range(max_iter):
        # an int64 from the start: numba's type inference first resolves a call with a
        # counter's initial literal type and compiled cholesky_into for Literal[int](0) too
        nfree = np.int64(0)
        for i in range(n):
            at_lo = x[i] <= lower[i] and grad[i] > 0.0
            at_hi = x[i] >= upper[i] and grad[i] < 0.0
            free[i] = 0 if (at_lo or at_hi) else 1
            if free[i]:
                nfree += 1
        if nfree == 0:
            return 1, it
        k = 0
        gnorm = 0.0
        for i in range(n):
            if free[i]:
                idx[k] = i
                gnorm += grad[i] * grad[i]
                k += 1
        if gnorm < tol * tol:
            return 1, it
        for a in range(nfree):
            gf[a] = -grad[idx[a]]  # the Newton step solves H_ff d = -g_f
        if nfree == n:  # no bound active: the factor of H itself
            factored = cholesky_into(H, L, n, 0.0)
        else:  # the free block's lower triangle, which is all the factorisation reads
            for a in range(nfree):
                for b in range(a, nfree):
                    Hf[b, a] = H[idx[b], idx[a]]
            factored = cholesky_into(Hf, L, nfree, 0.0)
        if not factored:
            return -1, it
        cholesky_solve_into(L, gf, d, nfree)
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
            _mv_into(H, xc, Hxc)
            vc = 0.5 * _dot(xc, Hxc) + _dot(f, xc)
            if vc - value <= 0.1 * step * slope or vc < value - 1e-300:
                accepted = True
                break
            step *= 0.5
        if not accepted:
            return 1, it
        improvement = value - vc
        x[:] = xc
        value = vc
        for i in range(n):
            grad[i] = Hxc[i] + f[i]
        if improvement <= 1e-14 * (1.0 + abs(value)):
            return 1, it + 1
    return 0, max_iter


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
    x = np.empty(n)
    status, iterations = _box_qp_into(H, f, lower, upper, max_iter, tol, x_init, x,
                                      np.empty(box_qp_size(n)), np.empty(2 * n, dtype=np.int64))
    return x, status, iterations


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
