"""Named records at the compiled boundary.

The compiled kernels take their parameters as a one-element NumPy structured array (a
*record*) with named fields, so that a field has one name from Python to the kernel and no
positional offset crosses the boundary. A kernel reads ``params[0].X_u``. A record is used
rather than a ``NamedTuple`` because numba dispatches a call with a structured array about
0.6 us faster than one with an 11-field NamedTuple (measured: 0.38 vs 0.96 us per call). A
record still costs about 0.4 us more per call than a plain float array (numba types it through
its Python-level path, whatever its size), so the controller step passes one record holding
all five of its records' fields (:data:`auvpf.controllers.KERNEL_DTYPE`), not five.
"""

from __future__ import annotations

import numpy as np


def record(dtype: np.dtype, **values) -> np.ndarray:
    """A one-element structured array of ``dtype`` with every field set from ``values``.

    Raises
    ------
    KeyError
        A field of ``dtype`` is missing from ``values``, or ``values`` has an unknown name.
    """
    names = set(dtype.names)
    unknown = set(values) - names
    missing = names - set(values)
    if unknown or missing:
        raise KeyError(f"record fields: unknown {sorted(unknown)}, missing {sorted(missing)}")
    out = np.zeros(1, dtype=dtype)
    for name, value in values.items():
        out[0][name] = value
    return out


def as_dict(rec: np.ndarray) -> dict:
    """The fields of a one-element record as ``{name: value}`` (arrays as lists)."""
    return {name: (rec[0][name].tolist() if np.ndim(rec[0][name]) else rec[0][name].item())
            for name in rec.dtype.names}
