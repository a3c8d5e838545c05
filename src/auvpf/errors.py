"""Input errors that name the file, the field and what is wrong.

Every user input (mission, vehicle, current, CLI argument) is checked where it enters; a
problem raises :class:`InputError`, which the CLI prints as one ``error:`` line and exit code 2.
"""

from __future__ import annotations

import math
from collections.abc import Mapping


class InputError(ValueError):
    """A user input is missing, malformed or out of range.

    Parameters
    ----------
    source : str
        Where the input came from: a file path, ``"--current"``, ``"argument"`` ...
    field : str
        The field (key, column, argument) that is wrong; empty if the whole input is.
    message : str
        What is wrong and what was expected.
    """

    def __init__(self, source: str, field: str, message: str):
        self.source = str(source)
        self.field = str(field)
        self.message = str(message)
        where = self.source if not self.field else f"{self.source}: {self.field}"
        super().__init__(f"{where}: {self.message}")


def as_finite_float(value, source: str, field: str) -> float:
    """Return ``value`` as a finite float, or raise :class:`InputError`.

    Booleans are rejected (YAML turns ``yes`` into ``True``, which is not a number).
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(source, field, f"expected a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise InputError(source, field, f"expected a finite number, got {value!r}")
    return out


def check_keys(mapping: Mapping, allowed: set[str] | frozenset[str], source: str,
               prefix: str = "") -> None:
    """Raise :class:`InputError` for the first key of ``mapping`` not in ``allowed``."""
    for key in mapping:
        if not isinstance(key, str) or key not in allowed:
            raise InputError(source, f"{prefix}{key}",
                             f"unknown key; expected one of: {', '.join(sorted(allowed))}")
