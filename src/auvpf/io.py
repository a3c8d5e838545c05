"""Atomic output files: nothing half-written, ever.

Every writer here writes to a temporary file in the destination's folder, flushes and
``fsync``\\ s it, then renames it over the destination with :func:`os.replace` (atomic on POSIX
and Windows within one file system). A reader therefore sees either the old file or the
complete new one, and a crash leaves at most a hidden ``.<name>.<random>.tmp`` file that is
removed on the spot when the failure is a Python exception.

:class:`OutputSet` extends this to a *set* of files: every file of a run is staged in a hidden
folder and the files are moved into the output folder only when all of them were produced, so
a run that fails (bad input, a crash in the simulation, a missing figure) writes nothing, and
not even the output folder is created.

Formats
-------
* JSON: sorted keys, indent 2, floats written with Python's shortest round-trip ``repr``,
  NaN and +-inf written as ``null`` (JSON has no NaN); NumPy scalars and arrays become numbers
  and lists.
* CSV: a header row with the given columns, then one row per record; floats as round-trip
  ``repr``, booleans as ``true``/``false``, ``None`` and NaN as an empty cell.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import secrets
import shutil
import socket
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from types import TracebackType

import numpy as np

__all__ = [
    "OutputError",
    "OutputSet",
    "csv_text",
    "json_text",
    "nearest_existing_ancestor",
    "remove_stale_staging",
    "save_figure_atomic",
    "to_jsonable",
    "write_bytes_atomic",
    "write_csv_atomic",
    "write_json_atomic",
    "write_text_atomic",
]


class OutputError(OSError):
    """An output file or folder could not be produced."""


# ---------------------------------------------------------------------- single files
def _temp_file(directory: Path, name: str) -> tuple[int, Path]:
    """Create a new hidden temporary file ``.<name>.<random>.tmp`` in ``directory``.

    Unlike :func:`tempfile.mkstemp` (mode 0600), the file gets the usual permissions
    (0666 minus the umask), which it keeps after the rename.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = directory / f".{name}.{secrets.token_hex(6)}.tmp"
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise OutputError(f"{directory}: cannot create a temporary file for {name}")


def _fsync_directory(directory: Path) -> None:
    """``fsync`` a folder so that a rename in it survives a power cut (no-op where unsupported)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _fsync_file(path: Path) -> None:
    """``fsync`` an existing file's content."""
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


def _atomic_write(path: Path | str, produce: Callable[[Path], None]) -> Path:
    """Let ``produce(tmp_path)`` write a temporary file, then rename it to ``path``.

    The temporary file lives in ``path``'s folder (same file system, so the rename is
    atomic) and is removed if ``produce`` or the rename fails.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise OutputError(f"{directory}: output folder does not exist")
    fd, tmp = _temp_file(directory, path.name)
    os.close(fd)
    try:
        produce(tmp)
        _fsync_file(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_directory(directory)
    return path


def write_bytes_atomic(path: Path | str, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, :func:`os.replace`).

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist.
    data : bytes

    Returns
    -------
    pathlib.Path
        The destination.
    """
    return _atomic_write(path, lambda tmp: tmp.write_bytes(data))


def write_text_atomic(path: Path | str, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; line endings are written as given (``\\n``).

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist.
    text : str
    encoding : str
        Text encoding (default UTF-8).

    Returns
    -------
    pathlib.Path
        The destination.
    """
    return write_bytes_atomic(path, text.encode(encoding))


def to_jsonable(obj):
    """``obj`` with NumPy values turned into Python ones and NaN/+-inf into ``None``.

    Mappings (keys turned into ``str``), lists, tuples and arrays are converted recursively.

    Raises
    ------
    TypeError
        For an object JSON cannot represent.
    """
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON: {obj!r}")


def json_text(obj) -> str:
    """``obj`` as JSON text: sorted keys, indent 2, NaN as ``null``, trailing newline."""
    return json.dumps(to_jsonable(obj), sort_keys=True, indent=2, allow_nan=False) + "\n"


def write_json_atomic(path: Path | str, obj) -> Path:
    """Write ``obj`` as JSON to ``path`` atomically (format: :func:`json_text`).

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist.
    obj
        Mappings, sequences, numbers (Python or NumPy), strings, booleans, ``None``.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    text = json_text(obj)  # serialise first: a TypeError leaves no temporary file
    return write_text_atomic(path, text)


def _csv_cell(value) -> str:
    """One CSV cell: round-trip floats, ``true``/``false``, empty for None and NaN."""
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        value = float(value)
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def _records(data, columns: Sequence[str]) -> Iterable[Sequence]:
    """Rows of ``data`` as sequences of values in the order of ``columns``."""
    if isinstance(data, np.ndarray):
        if data.dtype.names is None:
            array = np.atleast_2d(data)
            if array.shape[1] != len(columns):
                raise ValueError(f"array has {array.shape[1]} columns, expected {len(columns)}")
            return (list(row) for row in array)
        missing = [c for c in columns if c not in data.dtype.names]
        if missing:
            raise ValueError(f"structured array has no column(s) {', '.join(missing)}")
        return ([rec[c] for c in columns] for rec in data)
    rows = []
    for i, row in enumerate(data):
        if isinstance(row, Mapping):
            missing = [c for c in columns if c not in row]
            if missing:
                raise ValueError(f"row {i} has no column(s) {', '.join(missing)}")
            rows.append([row[c] for c in columns])
        else:
            if len(row) != len(columns):
                raise ValueError(f"row {i} has {len(row)} values, expected {len(columns)}")
            rows.append(list(row))
    return rows


def csv_text(data, columns: Sequence[str]) -> str:
    """``data`` as CSV text with a header of ``columns`` (cell format: module docstring).

    Parameters
    ----------
    data : numpy structured array, 2D array, or iterable of mappings or sequences
        The records; a structured array or a mapping is read by column name (extra fields are
        left out), a sequence or a 2D array row must have the columns in order.
    columns : sequence of str
        Column names, in output order.
    """
    columns = list(columns)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in _records(data, columns):
        writer.writerow([_csv_cell(v) for v in row])
    return buf.getvalue()


def write_csv_atomic(path: Path | str, data, columns: Sequence[str]) -> Path:
    """Write ``data`` as CSV to ``path`` atomically (format: :func:`csv_text`).

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist.
    data : numpy structured array, 2D array, or iterable of mappings or sequences
    columns : sequence of str
        Header and column order.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    text = csv_text(data, columns)
    return write_text_atomic(path, text)


def _figure_format(path: Path, fmt: str | None) -> str:
    if fmt:
        return fmt
    suffix = path.suffix.lstrip(".").lower()
    if not suffix:
        raise ValueError(f"{path}: no file extension to infer the figure format from")
    return suffix


def save_figure_atomic(fig, path: Path | str, fmt: str | None = None, **savefig_kwargs) -> Path:
    """Save a Matplotlib figure to ``path`` atomically.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path-like
        Destination; the format is taken from its extension unless ``fmt`` is given.
    fmt : str or None
        Matplotlib format name (``"png"``, ``"pdf"``, ...).
    **savefig_kwargs
        Passed to :meth:`matplotlib.figure.Figure.savefig` (``dpi``, ``bbox_inches``, ...).

    Returns
    -------
    pathlib.Path
        The destination.
    """
    path = Path(path)
    fmt = _figure_format(path, fmt)
    return _atomic_write(path, lambda tmp: fig.savefig(tmp, format=fmt, **savefig_kwargs))


# ---------------------------------------------------------------------- sets of files
_STAGING_PREFIX = ".auvpf-staging-"


def _host_tag() -> str:
    """This host's name reduced to ``[A-Za-z0-9_]`` (part of the staging folder names)."""
    return re.sub(r"\W", "_", socket.gethostname() or "host")[:40] or "host"


def _staging_prefix() -> str:
    return f"{_STAGING_PREFIX}{_host_tag()}-{os.getpid()}-"


def _pid_running(pid: int) -> bool:
    """Whether process ``pid`` exists (POSIX; elsewhere always True, nothing is removed)."""
    if os.name != "posix" or pid <= 0:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # e.g. another user's process
    return True


def remove_stale_staging(folder: Path | str) -> list[Path]:
    """Delete staging folders in ``folder`` left by processes of this host that have died.

    Only folders named ``.auvpf-staging-<this host>-<pid>-*`` whose process no longer runs
    are removed (a run killed by SIGKILL leaves one). Returns the folders removed.
    """
    pattern = re.compile(re.escape(f"{_STAGING_PREFIX}{_host_tag()}-") + r"(\d+)-")
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        match = pattern.match(entry.name)
        if match and entry.is_dir(follow_symlinks=False) and not _pid_running(int(match[1])):
            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(Path(entry.path))
    return removed


def nearest_existing_ancestor(path: Path | str) -> Path:
    """``path`` itself if it exists, else its closest existing parent folder."""
    path = Path(os.path.abspath(path))
    while not path.exists():
        path = path.parent
    return path


class OutputSet:
    """Stage several output files and publish them only if every one was produced.

    Files are written into a hidden staging folder next to the output folder (inside its
    nearest existing ancestor, so the final renames stay on one file system), named
    ``.auvpf-staging-<host>-<pid>-<random>``: never like an output. Leaving the
    ``with`` block normally checks that every declared file exists, creates the output folder
    and moves the files in; leaving it by an exception deletes the staging folder, so nothing
    is written, not even the output folder.

    Parameters
    ----------
    directory : path-like
        The output folder (created on commit if missing).

    Examples
    --------
    >>> with OutputSet("results/run") as out:           # doctest: +SKIP
    ...     out.write_json("summary.json", summary)
    ...     out.write_csv("trajectory.csv", log, LOG_COLUMNS)
    ...     plot_trajectory(results, mission, out.path("trajectory.png"))

    Notes
    -----
    Each file is replaced atomically. If a rename fails halfway through the commit, the files
    already moved are rolled back (the previous versions are restored), so the folder holds
    either the old set or the new one. A process killed outright (SIGKILL, power cut) leaves
    its hidden staging folder behind, and the output folder as it was (or, if it died during
    the renames, each file either old or new, never truncated); the next :meth:`open` in that
    place removes staging folders of processes of this host that no longer run.
    """

    def __init__(self, directory: Path | str):
        self.directory = Path(directory)
        self._staging: Path | None = None
        self._names: list[str] = []
        self.committed: list[Path] = []

    # -------------------------------------------------------------- context manager
    def __enter__(self) -> OutputSet:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()

    def open(self) -> None:
        """Create the staging folder (called by ``with``)."""
        if self._staging is not None:
            raise RuntimeError("OutputSet is already open")
        if self.directory.exists() and not self.directory.is_dir():
            raise OutputError(f"{self.directory}: exists and is not a folder")
        base = nearest_existing_ancestor(self.directory)
        if not base.is_dir():
            raise OutputError(f"{base}: is not a folder, cannot create {self.directory}")
        remove_stale_staging(base)
        try:
            self._staging = Path(tempfile.mkdtemp(prefix=_staging_prefix(), dir=base))
        except OSError as exc:
            raise OutputError(f"{base}: cannot write here ({exc.strerror or exc})") from None
        self._names = []
        self.committed = []

    # -------------------------------------------------------------- staging
    def path(self, name: str) -> Path:
        """Declare the output file ``name`` and return the staged path to write it to.

        Use it for writers that take a path (e.g. plotting functions that save themselves).
        The file must exist when the set is committed.
        """
        if self._staging is None:
            raise RuntimeError("OutputSet is not open; use it in a 'with' block")
        if not name or Path(name).name != name or name.startswith("."):
            raise ValueError(f"output name must be a plain file name, got {name!r}")
        if name not in self._names:
            self._names.append(name)
        return self._staging / name

    def write_text(self, name: str, text: str) -> Path:
        """Stage a text file (UTF-8); returns its final path."""
        write_text_atomic(self.path(name), text)
        return self.directory / name

    def write_json(self, name: str, obj) -> Path:
        """Stage a JSON file (format: :func:`json_text`); returns its final path."""
        write_json_atomic(self.path(name), obj)
        return self.directory / name

    def write_csv(self, name: str, data, columns: Sequence[str]) -> Path:
        """Stage a CSV file (format: :func:`csv_text`); returns its final path."""
        write_csv_atomic(self.path(name), data, columns)
        return self.directory / name

    def save_figure(self, name: str, fig, **savefig_kwargs) -> Path:
        """Stage a Matplotlib figure (format from the extension); returns its final path."""
        save_figure_atomic(fig, self.path(name), **savefig_kwargs)
        return self.directory / name

    # -------------------------------------------------------------- publish / discard
    def commit(self) -> list[Path]:
        """Move every staged file into the output folder; all or nothing.

        Raises
        ------
        OutputError
            A declared file was not produced, or the output folder cannot be written. In both
            cases the output folder is left as it was.
        """
        if self._staging is None:
            raise RuntimeError("OutputSet is not open")
        staging = self._staging
        created: list[Path] = []
        try:
            missing = [n for n in self._names if not (staging / n).is_file()]
            if missing:
                raise OutputError(f"{self.directory}: output(s) not produced: "
                                  f"{', '.join(missing)}; nothing written")
            for name in self._names:
                _fsync_file(staging / name)
            created = self._make_directory()
            self.committed = self._move_all(staging)
        except BaseException:
            for folder in reversed(created):
                try:
                    folder.rmdir()
                except OSError:
                    pass
            raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)
            self._staging = None
        _fsync_directory(self.directory)
        return self.committed

    def discard(self) -> None:
        """Delete the staging folder and everything in it; the output folder is untouched."""
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None

    def _make_directory(self) -> list[Path]:
        """Create the output folder and missing parents; return the folders created."""
        created = []
        path = Path(os.path.abspath(self.directory))
        todo = []
        while not path.exists():
            todo.append(path)
            path = path.parent
        for folder in reversed(todo):
            try:
                folder.mkdir()
            except OSError as exc:
                raise OutputError(f"{folder}: cannot create folder "
                                  f"({exc.strerror or exc})") from None
            created.append(folder)
        if not self.directory.is_dir():
            raise OutputError(f"{self.directory}: exists and is not a folder")
        return created

    def _move_all(self, staging: Path) -> list[Path]:
        """Rename each staged file into place, rolling back all of them if one fails."""
        backups = staging / ".previous"
        backups.mkdir()
        done: list[tuple[Path, Path | None]] = []
        try:
            for name in self._names:
                final = self.directory / name
                backup = None
                if final.exists():
                    if final.is_dir():
                        raise OutputError(f"{final}: is a folder, cannot replace it by a file")
                    backup = backups / name
                    _keep_copy(final, backup)
                os.replace(staging / name, final)
                done.append((final, backup))
        except BaseException as exc:
            for final, backup in reversed(done):
                try:
                    if backup is None:
                        final.unlink(missing_ok=True)
                    else:
                        os.replace(backup, final)
                except OSError:
                    pass
            if isinstance(exc, OSError) and not isinstance(exc, OutputError):
                raise OutputError(f"{self.directory}: cannot write outputs "
                                  f"({exc.strerror or exc}); nothing written") from None
            raise
        return [final for final, _ in done]


def _keep_copy(src: Path, dst: Path) -> None:
    """Keep the previous version of ``src`` at ``dst`` (a hard link, or a copy)."""
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)
