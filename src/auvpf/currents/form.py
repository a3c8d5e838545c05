"""The compiled form of a current field, as data: the record and how each kind fills it.

:class:`FieldSampler` is what ``field.sampler(until_s)`` returns and what the compiled
sampler (:mod:`.sampler`, :func:`~.sampler.sample_into`) and the plant read: kind codes and
packed parameters of the analytic parts, the grids. This module holds the record, the kind
codes, each kind's ``pack_*`` layout and the sum of records; it imports no kernel, so the
fields (:mod:`.analytic`, :mod:`.channel`, :mod:`.grid`, :mod:`.mapped`) can build their
records without an import circle.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

#: Kind codes of the analytic parts (the index of their branch in :func:`_analytic_into`).
KIND_CONSTANT, KIND_TIDAL, KIND_SHEAR, KIND_CYLINDER, KIND_GAUSS_MARKOV, KIND_CHANNEL = range(6)


class FieldSampler(NamedTuple):
    """A current field's compiled form (see the module docstring).

    Attributes
    ----------
    constant : bool
        Every part is the same everywhere and always: the plant holds the current over a
        control period (eq. 1 as the paper has it).
    kinds : numpy.ndarray
        ``(n,)`` int64 kind code (``KIND_*``) of each analytic part.
    starts : numpy.ndarray
        ``(n + 1,)`` int64: part ``i``'s parameters are ``params[starts[i]:starts[i + 1]]``.
    params : numpy.ndarray
        The analytic parts' parameters, float64 (SI units, as each ``pack_*`` lays them out).
    grids : tuple of tuples
        Gridded parts in the mission frame, each a :class:`~.grid.GridArrays` as a plain
        tuple (``tuple(arrays)``, its fields in order; named again inside the compiled code).
    mapped : tuple of tuples
        Gridded parts in a file's own coordinates, each a
        :class:`~.mapped.MappedGridArrays` as a plain tuple.

    Notes
    -----
    numba types a plain tuple in C but a named one in Python, field by field: a call with
    the record costs ~6.6 us of typing, with ``tuple(sampler)`` and plain grids ~2.3 us (the
    plant's whole step is ~50 us). So the grids are held as plain tuples and the plant
    passes ``tuple(sampler)``; :func:`as_sampler` names them again inside.
    until_s : float
        The sampler holds the field for times ``t < until_s`` (s): a Gauss-Markov series is
        generated only as far as asked; ``inf`` for every other kind.
    """

    constant: bool
    kinds: np.ndarray
    starts: np.ndarray
    params: np.ndarray
    grids: tuple
    mapped: tuple
    until_s: float


def analytic_sampler(kind: int, params, constant: bool = False,
                     until_s: float = math.inf) -> FieldSampler:
    """The sampler of one analytic part: kind code ``kind`` with its packed ``params``."""
    p = np.ascontiguousarray(params, dtype=np.float64).reshape(-1)
    return FieldSampler(bool(constant), np.array([kind], dtype=np.int64),
                        np.array([0, p.size], dtype=np.int64), p, (), (), float(until_s))


def grid_sampler(arrays) -> FieldSampler:
    """The sampler of one gridded part (:class:`~.grid.GridArrays`)."""
    return FieldSampler(False, np.empty(0, dtype=np.int64), np.zeros(1, dtype=np.int64),
                        np.empty(0), (tuple(arrays),), (), math.inf)


def mapped_sampler(arrays) -> FieldSampler:
    """The sampler of one gridded part in a file's own coordinates
    (:class:`~.mapped.MappedGridArrays`)."""
    return FieldSampler(False, np.empty(0, dtype=np.int64), np.zeros(1, dtype=np.int64),
                        np.empty(0), (), (tuple(arrays),), math.inf)


def sum_sampler(parts) -> FieldSampler:
    """The sampler of a sum: the parts' analytic blocks, grids and mapped grids, joined."""
    parts = list(parts)
    kinds = np.concatenate([s.kinds for s in parts]).astype(np.int64)
    params = np.concatenate([s.params for s in parts]).astype(np.float64)
    starts, offset = [0], 0
    for s in parts:
        starts.extend(int(offset + e) for e in s.starts[1:])
        offset += s.params.size
    return FieldSampler(all(s.constant for s in parts), kinds, np.array(starts, dtype=np.int64),
                        params, tuple(g for s in parts for g in s.grids),
                        tuple(g for s in parts for g in s.mapped),
                        min(s.until_s for s in parts))


def field_sampler(field, until_s: float = 0.0) -> FieldSampler | None:
    """``field.sampler(until_s)``, or None for a field without a compiled form.

    Parameters
    ----------
    field : CurrentField
    until_s : float
        The latest time (s) the sampler is to hold the field at (a Gauss-Markov series is
        generated that far).
    """
    make = getattr(field, "sampler", None)
    if not callable(make):
        return None
    return make(until_s)


def memo_sampler(memo: list, until_s: float, build) -> FieldSampler | None:
    """The sampler held in ``memo`` (a field's one-element cache) if it holds ``until_s``,
    else ``build(until_s)``, kept there. The cache is a memo of a pure function of the field,
    not state."""
    if memo and (memo[0] is None or until_s < memo[0].until_s):
        return memo[0]
    s = build(until_s)
    memo[:] = [s]
    return s


# ---------------------------------------------------------------------- kinds: packing
def pack_constant(v) -> list[float]:
    """``[V_x, V_y, V_z]`` (m/s)."""
    return [float(c) for c in v]


def pack_tidal(mean, amp, omega, phase) -> list[float]:
    """``[mean (3), k, then per constituent A_x, A_y, A_z, omega, phase]`` (m/s, rad/s, rad)."""
    out = [*(float(c) for c in mean), float(len(omega))]
    for a, w, ph in zip(amp, omega, phase, strict=True):
        out.extend([float(a[0]), float(a[1]), float(a[2]), float(w), float(ph)])
    return out


def pack_shear(power: bool, depth_m: float, exponent: float, surface, bottom) -> list[float]:
    """``[power (0/1), D (m), exponent, V_s (3), V_b (3)]``."""
    return [1.0 if power else 0.0, float(depth_m), float(exponent),
            *(float(c) for c in surface), *(float(c) for c in bottom)]


def pack_cylinder(free_stream, center, radius_m) -> list[float]:
    """``[U_x, U_y (m/s), c_x, c_y, a (m)]``."""
    return [*(float(c) for c in free_stream), *(float(c) for c in center), float(radius_m)]


def pack_gauss_markov(mean, dt_s: float, series: np.ndarray) -> list | np.ndarray:
    """``[mean (3), dt_s, points, then the deviations (points, 3) row by row]`` (m/s, s)."""
    head = np.array([*(float(c) for c in mean), float(dt_s), float(len(series))])
    return np.concatenate([head, np.asarray(series, dtype=np.float64).reshape(-1)])


def pack_channel(axis, origin, reference_width_m, mean_mps, distance, width,
                 amp, omega, phase) -> list[float]:
    """``[cos chi, sin chi, x_0, y_0, w_ref, U_0, stations, k, distance (stations),
    width (stations), then per constituent A, omega, phase]`` (m, m/s, rad/s, rad)."""
    out = [float(axis[0]), float(axis[1]), float(origin[0]), float(origin[1]),
           float(reference_width_m), float(mean_mps), float(len(distance)), float(len(omega))]
    out.extend(float(d) for d in distance)
    out.extend(float(w) for w in width)
    for a, w, ph in zip(amp, omega, phase, strict=True):
        out.extend([float(a), float(w), float(ph)])
    return out
