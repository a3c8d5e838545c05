"""Input errors that name the file, the field, the value and what was expected.

Every user input (mission, vehicle, current, CLI argument) is checked where it enters; a
problem raises :class:`InputError`, which the CLI prints as one ``error:`` line and exit code 2.

This module also holds the checks shared by the loaders:

* :func:`as_finite_float` -- a number (not a boolean, not a string), finite;
* :func:`check_keys` -- no unknown keys;
* :func:`read_input_text` -- a regular, UTF-8 text file of at most ``max_bytes``;
* :func:`load_yaml_text` -- YAML with duplicate keys rejected and YAML 1.2 exponent floats
  (``1e3``) read as numbers;
* :func:`describe` -- a short, bounded ``repr`` of a value for the messages.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import reprlib
import stat
from collections.abc import Mapping

import yaml

#: Largest mission file read (bytes): 100,000 waypoints written in full precision fit.
MAX_MISSION_FILE_BYTES = 16 * 2**20
#: Largest vehicle file read (bytes).
MAX_VEHICLE_FILE_BYTES = 2**20


class InputError(ValueError):
    """A user input is missing, malformed or out of range.

    Parameters
    ----------
    source : str
        Where the input came from: a file path, ``"--current"``, ``"argument"`` ...
    field : str
        The field (key, column, argument) that is wrong; empty if the whole input is.
    message : str
        What is wrong and what was expected (including the offending value).
    """

    def __init__(self, source: str, field: str, message: str):
        self.source = str(source)
        self.field = str(field)
        self.message = str(message)
        where = self.source if not self.field else f"{self.source}: {self.field}"
        super().__init__(f"{where}: {self.message}")


_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4
_REPR.maxlevel = 2


def describe(value) -> str:
    """A short ``repr`` of ``value`` for an error message (bounded in length and depth).

    YAML aliases can make a small file expand to a huge nested object; its full ``repr``
    would not end, this one does.
    """
    if isinstance(value, bool):
        return f"{value!r} (a boolean)"
    if isinstance(value, str):
        return f"the string {_REPR.repr(str(value))}"
    text = _REPR.repr(value)
    return text if len(text) <= 120 else text[:117] + "..."


def as_finite_float(value, source: str, field: str) -> float:
    """Return ``value`` as a finite float, or raise :class:`InputError`.

    Accepted: Python and NumPy integers and floats. Rejected: booleans (YAML turns ``yes``
    into ``True``, which is not a number), strings (also numeric ones such as ``"5"``),
    ``None``, containers, NaN and +-inf (YAML reads ``1.0e+400`` as inf).
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(source, field, f"expected a number, got {describe(value)}")
    try:
        out = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(source, field, f"expected a finite number, got {describe(value)}") \
            from None
    if not math.isfinite(out):
        raise InputError(source, field, f"expected a finite number, got {describe(value)}")
    return out


def parse_finite_float(text: str, source: str, field: str) -> float:
    """Parse ``text`` (a command-line value, a CSV cell) as a finite float.

    The error quotes ``text`` as given, so ``1e400`` is reported as ``'1e400'``, not ``inf``.
    """
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(source, field, f"expected a number, got {_REPR.repr(text)}") from None
    if not math.isfinite(value):
        raise InputError(source, field,
                         f"expected a finite number, got {_REPR.repr(text)}")
    return value


def check_keys(mapping: Mapping, allowed: set[str] | frozenset[str], source: str,
               prefix: str = "") -> None:
    """Raise :class:`InputError` for the first key of ``mapping`` not in ``allowed``."""
    for key in mapping:
        if not isinstance(key, str) or key not in allowed:
            shown = key if isinstance(key, str) else _REPR.repr(key)
            raise InputError(source, f"{prefix}{shown}",
                             f"unknown key; expected one of: {', '.join(sorted(allowed))}")


def check_path_text(text, source: str) -> str:
    """A file or folder name from the command line: a non-empty string without NUL bytes."""
    if not isinstance(text, str | os.PathLike):
        raise InputError(source, "", f"expected a file name, got {describe(text)}")
    text = os.fspath(text)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if not text.strip():
        raise InputError(source, "", "empty file name")
    if "\x00" in text:
        raise InputError(source, "", f"file name contains a NUL byte: {_REPR.repr(text)}")
    return text


# ---------------------------------------------------------------------- reading files
def read_input_text(path, max_bytes: int, source: str | None = None) -> str:
    """The text of an input file: a regular file, at most ``max_bytes``, UTF-8.

    A UTF-8 byte-order mark is dropped.

    Raises
    ------
    InputError
        Missing file, a folder, a device or pipe, too large, unreadable, not UTF-8 text (a
        binary file), or containing NUL bytes.
    """
    source = str(path) if source is None else source
    name = check_path_text(path, source)
    try:
        info = os.stat(name)
    except FileNotFoundError:
        raise InputError(source, "", "file not found") from None
    except (OSError, ValueError) as exc:
        raise InputError(source, "", f"cannot read: {_os_reason(exc)}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(source, "", "is a directory, expected a file")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(source, "", "is not a regular file (a device, pipe or socket?)")
    if info.st_size > max_bytes:
        raise InputError(source, "", f"file is {info.st_size} bytes, larger than the limit "
                                     f"of {max_bytes} bytes ({max_bytes / 2**20:g} MiB)")
    try:
        with open(name, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise InputError(source, "", f"cannot read: {_os_reason(exc)}") from None
    if len(data) > max_bytes:
        raise InputError(source, "", f"file is larger than the limit of {max_bytes} bytes")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(source, "", f"not a UTF-8 text file (byte 0x{data[exc.start]:02x} "
                                     f"at offset {exc.start}; a binary file?)") from None
    if "\x00" in text:
        raise InputError(source, "", f"not a text file (NUL byte at offset "
                                     f"{text.index(chr(0))}; a binary file?)")
    return text


def _os_reason(exc: BaseException) -> str:
    return str(getattr(exc, "strerror", None) or exc)


# ---------------------------------------------------------------------- YAML
class _StrictLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """Safe YAML loader that rejects duplicate keys and reads ``1e3`` as a number."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:
                    continue  # unhashable: the base constructor reports it
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"duplicate key {_REPR.repr(key)}", key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (PyYAML) needs a dot and a signed exponent in a float ("1.0e+3"); YAML 1.2 and
# every user also write "1e3" and "2.5e-1". Those would otherwise be read as strings.
_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def load_yaml_text(text: str, source: str):
    """Parse YAML ``text`` (safe types only; duplicate keys are an error).

    Raises
    ------
    InputError
        Not valid YAML (with the line and the parser's reason), a duplicate key, or nesting
        too deep to parse.
    """
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = getattr(mark, "line", None)
        where = f" at line {line + 1}" if line is not None else ""
        problem = getattr(exc, "problem", None)
        reason = f": {' '.join(str(problem).split())}" if problem else ""
        raise InputError(source, "", f"not valid YAML{where}{reason}") from None
    except RecursionError:
        raise InputError(source, "", "not valid YAML: nested too deeply") from None
