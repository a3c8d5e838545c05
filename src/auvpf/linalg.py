"""Small dense linear algebra for the compiled kernels: the Cholesky factor and an SPD solve.

One home for the factorisation that the MPC's QP (:mod:`auvpf.qp`) and the thruster
allocation and a layout's stage 2 (:mod:`auvpf.allocation`, :mod:`auvpf.mpc`) use. Hand-written
rather than ``numpy.linalg``: the matrices are 2 x 2 to 30 x 30 and are factored several times
in every control step, where a LAPACK call through numba costs more than the arithmetic and
allocates its result (``tests/test_qp.py`` and ``tests/test_hstep.py`` hold both kernels to the
textbook loops and to NumPy).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def cholesky_into(Hf, L, n, shift):
    """Cholesky factor ``Hf = L L'`` of the leading ``n x n`` block (of which it reads the lower
    triangle only) into the lower triangle of ``L`` (``L`` may be ``Hf``: in place).

    A pivot not above ``shift``: with ``shift > 0`` it is raised by ``1e3 shift`` (a tiny
    regularisation of a semidefinite matrix, :func:`solve_spd`) and the factor goes on; with
    ``shift = 0`` the factor stops and returns False (the block is not positive definite, or
    not finite). True otherwise.

    The textbook column order (each entry's sum over ``c`` in increasing order), with the
    entries below the diagonal four rows at a time: four independent sums interleaved, as in
    :func:`auvpf.qp._mv_into`, the same numbers (``tests/test_qp.py`` holds it to the
    one-row-at-a-time loop)."""
    for a in range(n):
        acc = Hf[a, a]
        for c in range(a):
            acc -= L[a, c] * L[a, c]
        if not acc > shift:
            if not shift > 0.0:
                return False
            acc += shift * 1e3
        laa = math.sqrt(acc)
        L[a, a] = laa
        b = a + 1
        while b + 3 < n:
            s0, s1, s2, s3 = Hf[b, a], Hf[b + 1, a], Hf[b + 2, a], Hf[b + 3, a]
            for c in range(a):
                lac = L[a, c]
                s0 -= L[b, c] * lac
                s1 -= L[b + 1, c] * lac
                s2 -= L[b + 2, c] * lac
                s3 -= L[b + 3, c] * lac
            L[b, a], L[b + 1, a] = s0 / laa, s1 / laa
            L[b + 2, a], L[b + 3, a] = s2 / laa, s3 / laa
            b += 4
        while b < n:
            acc2 = Hf[b, a]
            for c in range(a):
                acc2 -= L[b, c] * L[a, c]
            L[b, a] = acc2 / laa
            b += 1
    return True


@njit(cache=True)
def cholesky_solve_into(L, b, x, n):
    """Solve ``L L' x = b`` for the leading ``n`` unknowns, ``L`` the lower triangle of
    :func:`cholesky_into`'s factor: forward, then back substitution into ``x`` (``b`` is read
    only). The forward sums over the solved unknowns run four rows at a time (independent sums
    interleaved, each in its own order), so the same numbers as one row at a time
    (``tests/test_hstep.py``)."""
    i = 0
    while i + 3 < n:  # rows i..i+3: their sums over the unknowns solved before row i, then on
        s0, s1, s2, s3 = b[i], b[i + 1], b[i + 2], b[i + 3]
        for k in range(i):
            xk = x[k]
            s0 -= L[i, k] * xk
            s1 -= L[i + 1, k] * xk
            s2 -= L[i + 2, k] * xk
            s3 -= L[i + 3, k] * xk
        x[i] = s0 / L[i, i]
        s1 -= L[i + 1, i] * x[i]
        x[i + 1] = s1 / L[i + 1, i + 1]
        s2 -= L[i + 2, i] * x[i]
        s2 -= L[i + 2, i + 1] * x[i + 1]
        x[i + 2] = s2 / L[i + 2, i + 2]
        s3 -= L[i + 3, i] * x[i]
        s3 -= L[i + 3, i + 1] * x[i + 1]
        s3 -= L[i + 3, i + 2] * x[i + 2]
        x[i + 3] = s3 / L[i + 3, i + 3]
        i += 4
    while i < n:
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
        i += 1
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]


@njit(cache=True)
def solve_spd(H, b, x):
    """Solve ``H x = b`` for a small symmetric positive (semi-)definite ``H``: its
    :func:`cholesky_into` in place, a pivot that vanishes (at most ``1e-13`` of the largest
    diagonal entry) shifted, then the two triangular solves. ``H`` is overwritten.

    The substitutions are :func:`cholesky_solve_into`'s. On the BlueROV2 Heavy's 30 x 30
    horizontal plane the interleaved factor and forward sums took the plane's solve from about
    6 to 2 us."""
    r = H.shape[0]
    scale = 0.0
    for k in range(r):
        scale = max(scale, abs(H[k, k]))
    cholesky_into(H, H, r, 1e-13 * (scale + 1e-300))
    cholesky_solve_into(H, b, x, r)
