"""Ocean current fields: the plant and the controller ask for the earth-frame current.

A current field is any object with ``velocity(position, t) -> ndarray(3)`` giving the current
``[V_c^x, V_c^y, V_c^z]`` (m/s, NED) at ``position`` (m, NED) and time ``t`` (s). A field may
declare ``is_constant = True`` when it is the same everywhere and always. The paper uses
a constant, irrotational current with no vertical component (its assumptions i-ii); this module
ships that field. The plant's eq. 1 in relative velocities is exact for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from .inputs import InputError, as_finite_float, describe, parse_finite_float


@runtime_checkable
class CurrentField(Protocol):
    """Anything that gives the earth-frame current at a position and time."""

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        """Current ``[V_c^x, V_c^y, V_c^z]`` (m/s, NED) at ``position`` (m) and ``t`` (s)."""
        ...


@dataclass(frozen=True)
class ConstantCurrent:
    """Constant, irrotational, horizontal current (the paper's assumptions i-ii).

    Parameters
    ----------
    vx, vy : float
        North and east components ``V_c^x, V_c^y`` (m/s).
    """

    vx: float = 0.0
    vy: float = 0.0
    #: The same everywhere and always: lets the plant use its compiled integrator.
    is_constant: ClassVar[bool] = True

    def __post_init__(self):
        # numbers only (no booleans, no strings), finite; stored as Python floats
        for name in ("vx", "vy"):
            object.__setattr__(self, name,
                               as_finite_float(getattr(self, name), "ConstantCurrent", name))

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        """The same ``[vx, vy, 0]`` (m/s) everywhere and always."""
        return np.array([self.vx, self.vy, 0.0])

    def describe(self) -> dict:
        """The field as data (``summary.json``): kind and velocity (m/s, NED)."""
        return {"kind": "constant", "velocity_mps": [self.vx, self.vy, 0.0]}

    @property
    def speed(self) -> float:
        """Horizontal magnitude ``U_c`` (m/s)."""
        return math.hypot(self.vx, self.vy)


def parse_current(text: str, source: str = "--current") -> ConstantCurrent:
    """Parse ``"VX,VY"`` (m/s, north and east) into a :class:`ConstantCurrent`.

    Raises
    ------
    InputError
        Not two comma-separated parts, or a part that is not a finite number (the error
        quotes the part as given, e.g. ``'1e400'``).
    """
    if not isinstance(text, str):
        raise InputError(source, "", f"expected VX,VY in m/s, got {describe(text)}")
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2:
        raise InputError(source, "", f"expected VX,VY in m/s (two numbers separated by a "
                                     f"comma), got {describe(text)}")
    vx, vy = (parse_finite_float(part, source, name)
              for name, part in zip(("VX", "VY"), parts, strict=True))
    return ConstantCurrent(vx, vy)
