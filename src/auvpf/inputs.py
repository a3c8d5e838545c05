"""Input errors that name the file, the field, the value and what was expected.

Every user input (mission, vehicle, current, CLI argument) is checked where it enters; a
problem raises :class:`InputError`, which the CLI prints as one ``error:`` line and exit code 2.

This module also holds the checks shared by the loaders:

* :func:`as_finite_float` -- a number (not a boolean, not a string), finite;
* :func:`parse_finite_float` -- text (a command-line value, a CSV cell) in the plain ASCII
  decimal grammar :data:`DECIMAL_NUMBER`, finite;
* :func:`check_keys` -- no unknown keys;
* :func:`check_known_keys` -- every unknown key in one error, each with a "did you mean";
* :func:`check_name` -- a mission or vehicle name: one printable line;
* :func:`read_input_text` -- a regular, UTF-8 text file of at most ``max_bytes``;
* :func:`load_yaml_text` -- YAML with duplicate keys rejected, where only plain decimal
  numbers (also YAML 1.2 exponents such as ``1e3``) are numbers;
* :func:`describe` -- a short, bounded ``repr`` of a value for the messages;
* :func:`printable` -- text with control characters escaped, safe to print on a terminal;
* :func:`parse_jobs` and :func:`default_jobs` -- ``--jobs`` of ``table1`` and ``sweep``.

Numbers are plain ASCII decimals everywhere (files and command line): an optional sign,
digits, an optional fraction and an optional exponent (``7``, ``-0.25``, ``.5``, ``1e3``,
``2.5E-1``). Python's ``float()`` and YAML 1.1 also accept other forms, which are refused
here: full-width and other non-ASCII digits (``１``), digit separators (``1_000``), hex, octal
and binary (``0x10``, ``0o17``, ``017``, ``0b11``), sexagesimal (``1:30``) and the spellings of
infinity and NaN (``inf``, ``nan``; YAML's ``.inf`` and ``.nan`` are read as such and then
refused as not finite).
"""

from __future__ import annotations

import difflib
import errno
import math
import numbers
import os
import re
import reprlib
import stat
import unicodedata
from collections.abc import Mapping

import yaml

#: Largest mission file read (bytes): 100,000 waypoints written in full precision fit.
MAX_MISSION_FILE_BYTES = 16 * 2**20
#: Largest vehicle file read (bytes).
MAX_VEHICLE_FILE_BYTES = 2**20
#: Longest mission or vehicle name (characters).
MAX_NAME_LENGTH = 255
#: Most worker processes ``--jobs`` may ask for (``table1`` and ``sweep``).
MAX_JOBS = 256
#: Most worker processes used when ``--jobs`` is not given.
DEFAULT_MAX_JOBS = 2

#: The only number grammar accepted (ASCII digits only): sign, digits, fraction, exponent.
DECIMAL_NUMBER = re.compile(
    r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?\Z", re.ASCII)
#: The integers of :data:`DECIMAL_NUMBER` (YAML reads them as ``int``, base 10).
DECIMAL_INTEGER = re.compile(r"[-+]?[0-9]+\Z", re.ASCII)
#: YAML's spellings of infinity and NaN: read as floats, so the error says "finite".
_YAML_INF_NAN = re.compile(r"(?:[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))\Z")
#: An example of the grammar for the messages.
_DECIMAL_HINT = "a plain decimal number such as 2, -0.5 or 1e3"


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
        # the text is printed: control characters in a file name or a key are escaped
        where = printable(self.source) if not self.field else \
            f"{printable(self.source)}: {printable(self.field)}"
        super().__init__(f"{where}: {printable(self.message)}")


_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 4
_REPR.maxlevel = 2


#: Unicode categories escaped by :func:`printable`: controls (C0, DEL, C1), format characters
#: (bidirectional overrides, zero-width characters), surrogates (undecodable bytes of a file
#: name), unassigned code points, and line and paragraph separators.
_UNPRINTABLE_CATEGORIES = frozenset({"Cc", "Cf", "Cs", "Cn", "Zl", "Zp"})


def _escape(char: str) -> str:
    code = ord(char)
    return f"\\x{code:02x}" if code < 0x100 else \
        f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def printable(text) -> str:
    """``text`` with every control character escaped, safe to print on one terminal line.

    Escaped as ``\\xNN``, ``\\uNNNN`` or ``\\UNNNNNNNN`` (as Python's ``repr`` writes them):
    C0 controls (also tab and newline), DEL and C1 controls, so an ANSI escape sequence such as
    ``"\\x1b[2J"`` cannot clear the screen; format characters (bidirectional overrides, which
    reorder what is shown); lone surrogates (undecodable bytes of a file name, which a strict
    UTF-8 stream cannot write); unassigned code points; line and paragraph separators. Every
    other character, also non-ASCII letters and symbols, is kept; text without such characters
    is returned unchanged.
    """
    text = str(text)
    if text.isascii() and text.isprintable():
        return text  # the common case, fast
    return "".join(_escape(c) if unicodedata.category(c) in _UNPRINTABLE_CATEGORIES else c
                   for c in text)


def describe(value) -> str:
    """A short ``repr`` of ``value`` for an error message (bounded in length and depth).

    YAML aliases can make a small file expand to a huge nested object; its full ``repr``
    would not end, this one does. Control characters are escaped (:func:`printable`).
    """
    if isinstance(value, bool):
        return f"{value!r} (a boolean)"
    if isinstance(value, str):
        return f"the string {printable(_REPR.repr(str(value)))}"
    text = printable(_REPR.repr(value))
    return text if len(text) <= 120 else text[:117] + "..."


def as_finite_float(value, source: str, field: str) -> float:
    """Return ``value`` as a finite float, or raise :class:`InputError`.

    Accepted: Python and NumPy integers and floats. Rejected: booleans (YAML turns ``yes``
    into ``True``, which is not a number), strings (also numeric ones such as ``"5"``, and
    the YAML forms that are not plain decimals, ``0x10``, ``1_000``, ``1:30``, which the YAML
    reader leaves as strings), ``None``, containers, NaN and +-inf (YAML reads ``1.0e+400``
    as inf).
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        hint = f" ({_DECIMAL_HINT})" if isinstance(value, str) and \
            any(c.isdigit() for c in value[:100]) else ""
        raise InputError(source, field, f"expected a number, got {describe(value)}{hint}")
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

    Only the plain ASCII decimal grammar :data:`DECIMAL_NUMBER` (surrounding ASCII
    whitespace allowed) is a number: ``float()`` would also take ``'１'``, ``'1_0'``,
    ``'inf'`` and ``'nan'``. The error quotes ``text`` as given, so ``1e400`` is reported as
    ``'1e400'``, not ``inf``.
    """
    if not isinstance(text, str):
        raise InputError(source, field, f"expected a number, got {describe(text)}")
    if DECIMAL_NUMBER.match(text.strip(" \t\r\n\f\v")) is None:
        raise InputError(source, field,
                         f"expected a finite number ({_DECIMAL_HINT}), got "
                         f"{printable(_REPR.repr(text))}")
    value = float(text)
    if not math.isfinite(value):
        raise InputError(source, field,
                         f"expected a finite number, got {printable(_REPR.repr(text))}")
    return value


def check_keys(mapping: Mapping, allowed: set[str] | frozenset[str], source: str,
               prefix: str = "") -> None:
    """Raise :class:`InputError` for the first key of ``mapping`` not in ``allowed``."""
    for key in mapping:
        if not isinstance(key, str) or key not in allowed:
            shown = key if isinstance(key, str) else _REPR.repr(key)
            raise InputError(source, f"{prefix}{shown}",
                             f"unknown key; expected one of: {', '.join(sorted(allowed))}")


def close_key(key: str, allowed: set[str] | frozenset[str]) -> str | None:
    """The allowed key closest to the unknown ``key`` (:func:`difflib.get_close_matches`,
    case ignored), or None when none is close enough."""
    by_lower = {}
    for name in sorted(allowed):
        by_lower.setdefault(name.lower(), name)
    match = difflib.get_close_matches(key.lower(), list(by_lower), n=1, cutoff=0.6)
    return by_lower[match[0]] if match else None


def check_known_keys(mapping: Mapping, allowed: set[str] | frozenset[str], source: str,
                     prefix: str = "", hints: Mapping[str, str] | None = None) -> None:
    """Raise one :class:`InputError` naming *every* key of ``mapping`` not in ``allowed``.

    Each unknown key gets a suggestion when an allowed key is close to it
    (``'hotel_load' (did you mean 'hotel_load_W'?)``), or when ``hints`` maps its lower-case
    spelling to one (``{"mass": "m"}``); the allowed keys are listed at the end. The error's
    field is the unknown keys, comma-separated, each with ``prefix``.
    """
    unknown = [key for key in mapping if not isinstance(key, str) or key not in allowed]
    if not unknown:
        return
    shown, parts = [], []
    for key in unknown:
        name = key if isinstance(key, str) else _REPR.repr(key)
        shown.append(f"{prefix}{name}")
        hint = None
        if isinstance(key, str):
            hint = (hints or {}).get(key.lower()) or close_key(key, allowed)
        parts.append(f"'{prefix}{name}'" + (f" (did you mean '{prefix}{hint}'?)" if hint else ""))
    what = "unknown key" if len(unknown) == 1 else f"{len(unknown)} unknown keys"
    raise InputError(source, ", ".join(shown),
                     f"{what} {', '.join(parts)}; expected one of: {', '.join(sorted(allowed))}")


def check_name(name, source: str, field: str = "name") -> str:
    """A mission or vehicle name: a string of 1 to :data:`MAX_NAME_LENGTH` characters, not
    blank, without control characters (the ones :func:`printable` escapes: an ANSI escape,
    a newline, a bidirectional override ...), since it is printed and written to files."""
    if not isinstance(name, str):
        raise InputError(source, field, f"expected a string, got {describe(name)}")
    if not name.strip() or len(name) > MAX_NAME_LENGTH:
        raise InputError(source, field, f"expected 1 to {MAX_NAME_LENGTH} characters, got "
                                        f"{describe(name)} ({len(name)} characters)")
    shown = printable(name)
    if shown != name:
        bad = next(i for i, c in enumerate(name)
                   if unicodedata.category(c) in _UNPRINTABLE_CATEGORIES)
        raise InputError(source, field, f"contains the control character "
                                        f"{_escape(name[bad])} at position {bad}: "
                                        f"{describe(name)}; a name is one printable line")
    return name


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


# ---------------------------------------------------------------------- --jobs
def default_jobs() -> int:
    """Worker processes when ``--jobs`` is not given: ``min(2, the CPUs this process may use)``.

    The one default of ``table1`` and ``sweep``. Two, not every core: the results do not depend
    on the number of workers, and a command started on a shared machine (a login node, a
    workstation others use) should not take all of it unasked; ``--jobs N`` takes more. The
    CPUs are those of :func:`os.sched_getaffinity` where it exists (a ``taskset`` or a
    container's CPU set), else :func:`os.cpu_count`.
    """
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count() or 1
    return max(1, min(DEFAULT_MAX_JOBS, usable))


def parse_jobs(text: str | None, source: str = "--jobs") -> int:
    """``--jobs``: ASCII digits only (``[0-9]+``), a whole number from 1 to :data:`MAX_JOBS`.

    ``None`` (not given) is :func:`default_jobs`. Refused: a sign, blanks, digit separators
    (``1_0``), other scripts' digits (``\u0662``, full-width ``\uff12``), which ``int()``
    would take, and anything above :data:`MAX_JOBS` (however many digits). The commands also
    start no more workers than they have runs to do.

    Raises
    ------
    InputError
        Anything else.
    """
    if text is None:
        return default_jobs()
    if not isinstance(text, str) or _JOBS.fullmatch(text) is None:
        raise InputError(source, "", f"expected a whole number of worker processes from 1 to "
                                     f"{MAX_JOBS} (ASCII digits 0-9 only), got "
                                     f"{printable(_REPR.repr(text))}")
    digits = text.lstrip("0")
    if len(digits) > len(str(MAX_JOBS)) or int(digits or "0") > MAX_JOBS:
        shown = text if len(text) <= 30 else f"{text[:27]}... ({len(text)} digits)"
        raise InputError(source, "", f"at most {MAX_JOBS} worker processes, got {shown}")
    if int(digits or "0") < 1:
        raise InputError(source, "", f"expected a whole number >= 1, got {text!r}")
    return int(digits)


#: ``--jobs``: ASCII digits only.
_JOBS = re.compile(r"[0-9]+", re.ASCII)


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
    except (OSError, ValueError) as exc:
        raise path_error(name, source, exc) from None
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


def path_error(name: str, source: str, exc: BaseException) -> InputError:
    """The :class:`InputError` for an ``os.stat(name)`` that raised ``exc``.

    A missing file, a dangling symbolic link (the link exists, its target does not) and a
    symbolic-link loop (``ELOOP``) each get their own message.
    """
    code = getattr(exc, "errno", None)
    if code == errno.ELOOP:
        return InputError(source, "", "cannot be resolved: a loop of symbolic links (ELOOP)")
    if isinstance(exc, FileNotFoundError):
        try:
            target = os.readlink(name)
        except (OSError, ValueError):
            return InputError(source, "", "file not found")  # not a link (or gone)
        return InputError(source, "", f"is a broken symbolic link: its target "
                                      f"{printable(_REPR.repr(target))} does not exist")
    return InputError(source, "", f"cannot read: {_os_reason(exc)}")


# ---------------------------------------------------------------------- YAML
class _StrictLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """Safe YAML loader that rejects duplicate keys; only plain decimals are numbers."""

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


_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"

# Which plain scalars are numbers. PyYAML's YAML 1.1 resolvers read "0x10" as 16, "017" as
# 15, "1_000" as 1000 and "1:30" as 90, and need a dot and a signed exponent in a float
# ("1.0e+3"). Ours: the decimal grammar only, as YAML 1.2's core schema writes it (so "1e3"
# and "017" = 17 are numbers) without its hex and octal forms; anything else stays a string,
# which the number checks refuse with the text quoted.
_StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag not in (_INT_TAG, _FLOAT_TAG)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_StrictLoader.add_implicit_resolver(_INT_TAG, DECIMAL_INTEGER, list("-+0123456789"))
_StrictLoader.add_implicit_resolver(_FLOAT_TAG, DECIMAL_NUMBER, list("-+0123456789."))
_StrictLoader.add_implicit_resolver(_FLOAT_TAG, _YAML_INF_NAN, list("-+."))


def _construct_int(loader, node):
    """A YAML int (also an explicit ``!!int``): decimal digits only, base 10."""
    text = loader.construct_scalar(node)
    if DECIMAL_INTEGER.match(text) is None:
        raise yaml.constructor.ConstructorError(
            None, None, f"expected a decimal integer, got {printable(_REPR.repr(text))}",
            node.start_mark)
    if len(text) > 400:  # beyond any finite float; int() refuses > 4300 digits anyway
        return float(text)
    return int(text, 10)


def _construct_float(loader, node):
    """A YAML float (also an explicit ``!!float``): :data:`DECIMAL_NUMBER`, ``.inf``, ``.nan``."""
    text = loader.construct_scalar(node)
    if DECIMAL_NUMBER.match(text) is not None:
        return float(text)
    if _YAML_INF_NAN.match(text) is not None:
        return float(text.replace(".", "").lower())
    raise yaml.constructor.ConstructorError(
        None, None, f"expected a decimal number, got {printable(_REPR.repr(text))}",
        node.start_mark)


_StrictLoader.add_constructor(_INT_TAG, _construct_int)
_StrictLoader.add_constructor(_FLOAT_TAG, _construct_float)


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
