"""The compiled form of a current field: one sampler per kind, sums included.

In the style of OceanParcels' fields, a field knows how to sample itself in compiled code:
``field.sampler(until_s)`` returns a :class:`FieldSampler`, a record of plain arrays that
:func:`sample_into` (compiled) turns into the current ``V`` (m/s, NED), its Jacobian
``grad V`` (``J[i, j] = dV_i/dx_j``, 1/s) and its time derivative ``dV/dt`` (m/s^2) at a
position ``p`` (m, NED, mission frame) and time ``t`` (s), all three in one call, written into
caller-owned scratch. The plant (:func:`auvpf.simulation.integrate_plant_field`) asks the
field for its sampler once and calls it at every RK4 stage; it does not look at the field's
type. A field without ``sampler`` (a user's own class) is sampled in Python instead.

A :class:`FieldSampler` is a sum of parts (a single field is a sum of one):

* analytic parts, each a kind code (``KIND_*``) and a block of ``params``
  (``params[starts[i]:starts[i + 1]]``, laid out as the kind's ``pack_*`` function says),
  sampled by that kind's compiled ``*_into`` function through :func:`_analytic_into`;
* gridded parts: ``grids`` (:class:`~.grid.GridArrays`, sampled by
  :func:`~.grid.grid_current_into`) and ``mapped`` (:class:`~.mapped.MappedGridArrays`,
  :func:`~.mapped.mapped_current_into`), the kernels the fields' own methods call.

The parts add (NaN in any part is NaN in the sum, as :class:`~.analytic.SumCurrent` says),
the first part written directly (a single field's numbers are its kernel's, bit for bit).

The record, the kind codes and each kind's parameter layout are data, in :mod:`.form`
(which the fields import); this module holds the compiled samplers. Adding a kind: a
``KIND_*`` code and a ``pack_*`` function in :mod:`.form` (the field's parameters as floats),
a compiled ``*_into(params, o, p, t, v, J, dvdt) -> bool`` here (False, and NaN, where the
field is undefined) with its branch in :func:`_analytic_into`, and a ``sampler`` method on
the field returning :func:`~.form.analytic_sampler` of its packed parameters.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload

from .form import (
    KIND_CHANNEL,
    KIND_CONSTANT,
    KIND_CYLINDER,
    KIND_GAUSS_MARKOV,
    KIND_SHEAR,
    KIND_TIDAL,
    FieldSampler,
    analytic_sampler,
    field_sampler,
)
from .grid import GridArrays, grid_current_into
from .mapped import MappedGridArrays, mapped_current_into

__all__ = ["FieldSampler", "KIND_CHANNEL", "KIND_CONSTANT", "KIND_CYLINDER",
           "KIND_GAUSS_MARKOV", "KIND_SHEAR", "KIND_TIDAL", "analytic_sampler", "as_sampler",
           "field_sampler", "sample", "sample_into"]


# ---------------------------------------------------------------------- kinds: samplers
@njit(cache=True)
def _nan(v, J, dvdt):
    v[:] = np.nan
    J[:, :] = np.nan
    dvdt[:] = np.nan
    return False


@njit(cache=True)
def _constant_into(params, o, p, t, v, J, dvdt):
    """:class:`~.analytic.ConstantCurrent`: ``V`` everywhere and always."""
    for i in range(3):
        v[i] = params[o + i]
        dvdt[i] = 0.0
        for j in range(3):
            J[i, j] = 0.0
    return True


#: Floats per constituent in the packed parameters: a tide's (three amplitudes, omega, phase)
#: and a channel's (its speed's amplitude, omega, phase). NumPy integers: numba compiles a
#: kernel again for each Python constant that compiled code passes it
#: (tests/test_compile_once.py).
TIDE_STRIDE, CHANNEL_STRIDE = np.int64(5), np.int64(3)


@njit(cache=True)
def _harmonics(params, o, k, stride, t):
    """``(sum_k A_k cos(omega_k t + phi_k), -sum_k A_k omega_k sin(...))`` per component
    for ``k`` constituents of ``stride`` floats (amplitudes first, then omega and phase)."""
    ncomp = stride - 2
    val = np.zeros(3)
    rate = np.zeros(3)
    for n in range(k):
        b = o + n * stride
        arg = params[b + ncomp] * t + params[b + ncomp + 1]
        c = math.cos(arg)
        s = -(params[b + ncomp] * math.sin(arg))
        for i in range(ncomp):
            val[i] += c * params[b + i]
            rate[i] += s * params[b + i]
    return val, rate


@njit(cache=True)
def _tidal_into(params, o, p, t, v, J, dvdt):
    """:class:`~.analytic.TidalCurrent`: ``mean + sum A cos(omega t + phi)``, uniform."""
    val, rate = _harmonics(params, o + 4, int(params[o + 3]), TIDE_STRIDE, t)
    for i in range(3):
        v[i] = params[o + i] + val[i]
        dvdt[i] = rate[i]
        for j in range(3):
            J[i, j] = 0.0
    return True


@njit(cache=True)
def _shear_into(params, o, p, t, v, J, dvdt):
    """:class:`~.analytic.ShearCurrent`: linear or power profile in depth, steady."""
    D = params[o + 1]
    z = p[2]
    if z <= 0.0:
        f, df = 1.0, 0.0
    elif z >= D:
        f, df = 0.0, 0.0
    elif params[o] == 0.0:
        f, df = 1.0 - z / D, -1.0 / D
    else:
        e = params[o + 2]
        h = (D - z) / D
        f, df = h ** e, -e * h ** (e - 1.0) / D
    for i in range(3):
        vs, vb = params[o + 3 + i], params[o + 6 + i]
        v[i] = vb + (vs - vb) * f
        J[i, 0] = 0.0
        J[i, 1] = 0.0
        J[i, 2] = (vs - vb) * df
        dvdt[i] = 0.0
    return True


@njit(cache=True)
def _cylinder_into(params, o, p, t, v, J, dvdt):
    """:class:`~.analytic.CylinderFlow`: potential flow past a vertical cylinder; NaN inside."""
    a = params[o + 4]
    zeta = complex(p[0] - params[o + 2], p[1] - params[o + 3])
    if not abs(zeta) >= a * (1.0 - 1e-12):
        return _nan(v, J, dvdt)
    W = complex(params[o], params[o + 1])
    conj_v = W.conjugate() - W * (a * a) / (zeta * zeta)  # V_x - i V_y
    d = 2.0 * W * (a * a) / (zeta * zeta * zeta)  # d(V_x - i V_y)/d zeta
    v[0], v[1], v[2] = conj_v.real, -conj_v.imag, 0.0
    J[0, 0], J[0, 1], J[0, 2] = d.real, -d.imag, 0.0
    J[1, 0], J[1, 1], J[1, 2] = -d.imag, -d.real, 0.0
    J[2, 0], J[2, 1], J[2, 2] = 0.0, 0.0, 0.0
    dvdt[:] = 0.0
    return True


#: Time steps per block and the most blocks of a Gauss-Markov series (their home is
#: :mod:`.analytic`; repeated here as the compiled code's constants, checked by the tests).
_GM_BLOCK, _GM_MAX_BLOCKS = 4096, 1024


@njit(cache=True)
def _gauss_markov_into(params, o, p, t, v, J, dvdt):
    """:class:`~.analytic.GaussMarkovCurrent`: linear between the series' grid points."""
    for i in range(3):
        for j in range(3):
            J[i, j] = 0.0
    if not math.isfinite(t):
        v[:] = np.nan
        dvdt[:] = np.nan
        return False
    dt_s = params[o + 3]
    points = int(params[o + 4])
    series = o + 5
    s = max(t, 0.0) / dt_s
    if s >= _GM_BLOCK * _GM_MAX_BLOCKS:  # after the series: its last value held
        if points != _GM_BLOCK * _GM_MAX_BLOCKS + 1:  # not generated that far
            v[:] = np.nan
            dvdt[:] = np.nan
            return False
        k, w, held = points - 1, 0.0, True
    else:
        k = int(math.floor(s))
        w, held = s - k, False
        if k + 1 >= points:  # beyond what the sampler was built for
            v[:] = np.nan
            dvdt[:] = np.nan
            return False
    for i in range(3):
        left = params[series + 3 * k + i]
        right = left if held else params[series + 3 * (k + 1) + i]
        v[i] = params[o + i] + (1.0 - w) * left + w * right
        dvdt[i] = 0.0 if t < 0.0 else (right - left) / dt_s
    return True


@njit(cache=True)
def _channel_into(params, o, p, t, v, J, dvdt):
    """:class:`~.channel.ChannelTideCurrent`: ``f(s) U(t) d`` along the channel's axis."""
    c, sn = params[o], params[o + 1]
    wref = params[o + 4]
    m = int(params[o + 6])
    k = int(params[o + 7])
    d0 = o + 8
    w0 = d0 + m
    s = (p[0] - params[o + 2]) * c + (p[1] - params[o + 3]) * sn
    if s <= params[d0] or s >= params[d0 + m - 1]:
        width = params[w0] if s <= params[d0] else params[w0 + m - 1]
        f, df = wref / width, 0.0
    elif s == s:
        i = 0
        while i < m - 2 and s >= params[d0 + i + 1]:
            i += 1
        slope = (params[w0 + i + 1] - params[w0 + i]) / (params[d0 + i + 1] - params[d0 + i])
        width = params[w0 + i] + slope * (s - params[d0 + i])
        f, df = wref / width, -wref * slope / width ** 2
    else:
        return _nan(v, J, dvdt)
    val, rate = _harmonics(params, w0 + m, k, CHANNEL_STRIDE, t)
    U = params[o + 5] + val[0]
    dU = rate[0]
    direction = (c, sn, 0.0)
    for i in range(3):
        v[i] = f * U * direction[i]
        dvdt[i] = f * dU * direction[i]
        for j in range(3):
            J[i, j] = df * U * (direction[i] * direction[j])
    return True


@njit(cache=True)
def _analytic_into(kind, params, o, p, t, v, J, dvdt):
    """Dispatch part ``kind`` (its parameters from ``params[o]``) to its sampler."""
    if kind == KIND_CONSTANT:
        return _constant_into(params, o, p, t, v, J, dvdt)
    if kind == KIND_TIDAL:
        return _tidal_into(params, o, p, t, v, J, dvdt)
    if kind == KIND_SHEAR:
        return _shear_into(params, o, p, t, v, J, dvdt)
    if kind == KIND_CYLINDER:
        return _cylinder_into(params, o, p, t, v, J, dvdt)
    if kind == KIND_GAUSS_MARKOV:
        return _gauss_markov_into(params, o, p, t, v, J, dvdt)
    if kind == KIND_CHANNEL:
        return _channel_into(params, o, p, t, v, J, dvdt)
    return _nan(v, J, dvdt)


# ---------------------------------------------------------------------- the sum
@njit(cache=True)
def _add(v, J, dvdt, pv, pJ, pd):
    for i in range(3):
        v[i] += pv[i]
        dvdt[i] += pd[i]
        for j in range(3):
            J[i, j] += pJ[i, j]


def _grid_parts(grids, p, t, v, J, dvdt, pv, pJ, pd, first):
    """Add the parts of ``grids`` (compiled, typed by the tuple: see the overload below);
    returns ``(ok, first)``."""


def _mapped_parts(mapped, p, t, v, J, dvdt, pv, pJ, pd, first):
    """:func:`_grid_parts` for the mapped grids."""


def _parts_overload(stub, kernel, record):
    """An implementation of ``stub`` (:func:`_grid_parts`, :func:`_mapped_parts`) that
    samples each part of the tuple, ``record(*part)``, with ``kernel``: the first one, then
    the rest (a no-op for an empty tuple: numba cannot iterate one, and the parts' types may
    differ)."""

    def typer(parts, p, t, v, J, dvdt, pv, pJ, pd, first):
        if not isinstance(parts, types.BaseTuple):
            return None
        if len(parts) == 0:
            return lambda parts, p, t, v, J, dvdt, pv, pJ, pd, first: (True, first)

        def impl(parts, p, t, v, J, dvdt, pv, pJ, pd, first):
            part = record(*parts[0])
            if first:
                ok = kernel(part, p, t, v, J, dvdt)
            else:
                ok = kernel(part, p, t, pv, pJ, pd)
                _add(v, J, dvdt, pv, pJ, pd)
            rest_ok, first = stub(parts[1:], p, t, v, J, dvdt, pv, pJ, pd, False)
            return ok and rest_ok, first

        return impl

    return typer


overload(_grid_parts, inline="always")(
    _parts_overload(_grid_parts, grid_current_into, GridArrays))
overload(_mapped_parts, inline="always")(
    _parts_overload(_mapped_parts, mapped_current_into, MappedGridArrays))


@njit(cache=True, inline="always")
def as_sampler(fields):
    """A :class:`FieldSampler` from its fields in order (``tuple(sampler)``; compiled)."""
    return FieldSampler(*fields)


@njit(cache=True, inline="always")
def sample_into(s, p, t, v, J, dvdt, pv, pJ, pd):
    """``V``, ``grad V`` and ``dV/dt`` of the field ``s`` (:class:`FieldSampler`) at ``p``
    (m, NED) and ``t`` (s), written into ``v`` (3,), ``J`` (3, 3) and ``dvdt`` (3,).

    ``pv``, ``pJ``, ``pd`` are scratch of the same shapes (a part of a sum). Returns False
    where some part is undefined (its outputs NaN, and so the sum's)."""
    ok = True
    first = True
    for n in range(s.kinds.shape[0]):
        o = s.starts[n]
        if first:
            ok = _analytic_into(s.kinds[n], s.params, o, p, t, v, J, dvdt) and ok
            first = False
        else:
            ok = _analytic_into(s.kinds[n], s.params, o, p, t, pv, pJ, pd) and ok
            _add(v, J, dvdt, pv, pJ, pd)
    ok_g, first = _grid_parts(s.grids, p, t, v, J, dvdt, pv, pJ, pd, first)
    ok_m, first = _mapped_parts(s.mapped, p, t, v, J, dvdt, pv, pJ, pd, first)
    ok = ok and ok_g and ok_m
    if first:  # no part at all: still water
        v[:] = 0.0
        J[:, :] = 0.0
        dvdt[:] = 0.0
    return ok


@njit(cache=True)
def sample(s, p, t):
    """``(V (3,) m/s, grad V (3, 3) 1/s, dV/dt (3,) m/s^2)`` of the field ``s`` at ``p`` (m,
    NED) and ``t`` (s), as new arrays (:func:`sample_into`)."""
    v = np.empty(3)
    J = np.empty((3, 3))
    dvdt = np.empty(3)
    sample_into(s, p, t, v, J, dvdt, np.empty(3), np.empty((3, 3)), np.empty(3))
    return v, J, dvdt
