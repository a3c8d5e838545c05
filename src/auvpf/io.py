"""Atomic output files: nothing half-written, ever.

Every writer here writes to a temporary file in the destination's folder, flushes and
``fsync``\\ s it, then renames it over the destination with :func:`os.replace` (atomic on POSIX
and Windows within one file system). A reader therefore sees either the old file or the
complete new one, and a crash leaves at most a hidden ``.<name>.<random>.tmp`` file that is
removed on the spot when the failure is a Python exception.

:class:`OutputSet` extends this to a *set* of files: every file of a run is staged in a hidden
folder and the files are moved into the output folder only when all of them were produced, so
a run that fails (bad input, a crash in the simulation, a missing figure) writes nothing, and
not even the output folder is created. An :class:`OSError` while the set is produced or
published (a full disk, a folder that went read-only) becomes one :class:`OutputError` that
names the output folder.

:class:`OutputLock` keeps two processes from producing the same output folder at once, and
:func:`probe_writable` tests a folder by creating and removing a file in it.
:func:`check_output_dir` checks a command's ``--out`` for real before anything runs, and
:func:`prepare_output` checks it and locks it until the running command
(:class:`RunningCommand`) has ended.

This module is low in the layers (docs/architecture.md): it imports only
:mod:`auvpf.inputs`, and NumPy inside the functions that convert its values.

Formats
-------
* JSON: sorted keys, indent 2, floats written with Python's shortest round-trip ``repr``,
  NaN and +-inf written as ``null`` (JSON has no NaN); NumPy scalars and arrays become numbers
  and lists.
* CSV: a header row with the given columns, then one row per record; floats as round-trip
  ``repr``, booleans as ``true``/``false``, ``None`` and NaN as an empty cell.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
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

try:
    import fcntl
except ImportError:  # not POSIX (Windows): OutputLock does nothing
    fcntl = None

__all__ = [
    "OutputBusyError",
    "OutputError",
    "OutputLock",
    "OutputSet",
    "RunningCommand",
    "check_output_dir",
    "csv_text",
    "json_text",
    "nearest_existing_ancestor",
    "os_error_text",
    "prepare_output",
    "probe_writable",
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


class OutputBusyError(OutputError):
    """The output folder is locked by another process (see :class:`OutputLock`).

    Attributes
    ----------
    directory : pathlib.Path
        The output folder.
    pid : int or None
        The process holding the lock, if it could be read from the lock file.
    """

    def __init__(self, directory: Path | str, pid: int | None):
        self.directory, self.pid = Path(directory), pid
        who = f"pid {pid}" if pid else "pid unknown"
        super().__init__(f"{directory} is in use by another auvpf run ({who}); try again "
                         f"when it has finished")


def os_error_text(exc: BaseException) -> str:
    """The reason of an :class:`OSError` in words (``strerror``), e.g. "No space left on device"."""
    return getattr(exc, "strerror", None) or str(exc) or type(exc).__name__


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
    import numpy as np  # here, not at the top: ``auvpf --help`` imports this module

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
    import numpy as np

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
    import numpy as np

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
    cells = _numeric_columns(data, columns)
    if cells is not None and len(cells) > 1:
        # numeric cells never need quoting; the writer would quote a lone empty cell
        buf.writelines(",".join(row) + "\n" for row in zip(*cells, strict=True))
    elif cells is not None:
        writer.writerows(zip(*cells, strict=True))
    else:
        for row in _records(data, columns):
            writer.writerow([_csv_cell(v) for v in row])
    return buf.getvalue()


def _numeric_columns(data, columns: Sequence[str]) -> list[list[str]] | None:
    """The cells of a numeric NumPy table, column by column; None for any other ``data``.

    The same cells as :func:`_csv_cell` gives one by one, faster: a run's log has a quarter of a
    million of them (a 9,480-row log: 0.30 s, against 0.89 s cell by cell).
    """
    import numpy as np

    if not isinstance(data, np.ndarray) or data.ndim not in (1, 2) or not columns:
        return None
    if data.dtype.names is None:
        if data.ndim != 2 or data.shape[1] != len(columns):
            return None
        arrays = [data[:, j] for j in range(data.shape[1])]
    else:
        if data.ndim != 1 or any(c not in data.dtype.names for c in columns):
            return None
        arrays = [data[c] for c in columns]
    if any(a.ndim != 1 or a.dtype.kind not in "biuf" for a in arrays):
        return None
    return [_column_cells(a) for a in arrays]


def _column_cells(array) -> list[str]:
    """One numeric column's CSV cells (format: :func:`_csv_cell`)."""
    import numpy as np

    kind = array.dtype.kind
    if kind == "b":
        return ["true" if v else "false" for v in array.tolist()]
    if kind in "iu":
        return list(map(str, array.tolist()))
    values = array.astype(float, copy=False)
    cells = list(map(repr, values.tolist()))
    for i in np.flatnonzero(~np.isfinite(values)).tolist():
        cells[i] = ""
    return cells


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
        self._removals: list[str] = []
        self.committed: list[Path] = []

    # -------------------------------------------------------------- context manager
    def __enter__(self) -> OutputSet:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.commit()
            return
        self.discard()
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"{self.directory}: cannot write outputs ({os_error_text(exc)}); "
                              f"nothing written") from exc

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
        self._removals = []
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

    def remove(self, name: str) -> None:
        """Declare that the output folder's file ``name`` (an earlier run's) goes at commit.

        For an output this set does not write any more: e.g. ``auvpf run --no-figures`` over
        a folder that holds an earlier run's figures. The file is removed with the commit,
        all or nothing: a failed commit puts it back. A file that does not exist is no error.
        """
        if self._staging is None:
            raise RuntimeError("OutputSet is not open; use it in a 'with' block")
        if not name or Path(name).name != name or name.startswith("."):
            raise ValueError(f"output name must be a plain file name, got {name!r}")
        if name in self._names:
            raise ValueError(f"{name!r} is written by this set, it cannot also be removed")
        if name not in self._removals:
            self._removals.append(name)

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
            A declared file was not produced, or the output folder cannot be written (any
            :class:`OSError`, a full disk included). In both cases the output folder is left
            as it was.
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
        except BaseException as exc:
            for folder in reversed(created):
                try:
                    folder.rmdir()
                except OSError:
                    pass
            if isinstance(exc, OSError) and not isinstance(exc, OutputError):
                raise OutputError(f"{self.directory}: cannot write outputs "
                                  f"({os_error_text(exc)}); nothing written") from exc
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
        """Rename each staged file into place and the removed files out (into the staging
        folder, deleted with it), rolling back all of them if one fails (and re-raising:
        :meth:`commit` words the error)."""
        backups = staging / ".previous"
        backups.mkdir()
        done: list[tuple[Path, Path | None]] = []
        removed: list[tuple[Path, Path]] = []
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
            for name in self._removals:  # an earlier run's file this set no longer writes
                final = self.directory / name
                if final.is_file():
                    os.replace(final, backups / name)
                    removed.append((final, backups / name))
        except BaseException:
            for final, backup in reversed(removed):
                try:
                    os.replace(backup, final)
                except OSError:
                    pass
            for final, backup in reversed(done):
                try:
                    if backup is None:
                        final.unlink(missing_ok=True)
                    else:
                        os.replace(backup, final)
                except OSError:
                    pass
            raise  # an OSError becomes commit's one OutputError line
        return [final for final, _ in done]


def _keep_copy(src: Path, dst: Path) -> None:
    """Keep the previous version of ``src`` at ``dst`` (a hard link, or a copy)."""
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


# ---------------------------------------------------------------------- checks and locks
def probe_writable(folder: Path | str) -> None:
    """Create and remove a hidden empty file in ``folder``: can files be made there?

    :func:`os.access` says yes for root everywhere, and for folders such as ``/proc`` or a
    read-only mount where creating a file fails all the same; this asks the file system.

    Raises
    ------
    OSError
        The file could not be created (or removed).
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    probe = Path(folder) / f".auvpf-probe-{os.getpid()}-{secrets.token_hex(4)}"
    os.close(os.open(probe, flags, 0o600))
    os.unlink(probe)


_LOCK_SUFFIX = ".auvpf.lock"


def _lock_folder(target: Path) -> Path:
    """Where the lock file of output folder ``target`` (a real path) lives.

    The nearest existing ancestor of ``target``'s parent, so that the lock is never inside the
    output folder; the output folder itself only if it exists and that place is not writable.
    """
    if target.parent == target:
        return target
    folder = nearest_existing_ancestor(target.parent)
    if target.is_dir() and not os.access(folder, os.W_OK | os.X_OK):
        return target
    return folder


def _lock_name(folder: Path, target: Path) -> str:
    """``.<path of target below folder, '/' as '%'>.auvpf.lock``; a digest if that is too long."""
    parts = target.relative_to(folder).parts
    name = "." + "%".join(parts) + _LOCK_SUFFIX if parts else _LOCK_SUFFIX
    if len(os.fsencode(name)) > 255:
        digest = hashlib.sha256(os.fsencode(str(target))).hexdigest()[:20]
        name = f".auvpf-{digest}{_LOCK_SUFFIX}"
    return name


def _flock_exclusive(path: Path, create: bool) -> int | None:
    """Lock the file ``path`` exclusively without waiting; return its descriptor.

    Returns None when the file does not exist and ``create`` is False. After the lock is
    taken, ``path`` must still name the locked file (a holder deletes it on release, so a
    descriptor of a deleted file is worthless): otherwise it is tried again.

    Raises
    ------
    BlockingIOError
        Another process holds the lock.
    OSError
        The file cannot be opened or created.
    """
    flags = (os.O_RDWR | os.O_CREAT if create else os.O_RDONLY) | \
        getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        try:
            fd = os.open(path, flags, 0o644)
        except FileNotFoundError:
            if create:
                raise
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            try:
                same = os.path.samestat(os.fstat(fd), os.lstat(path))
            except FileNotFoundError:
                same = False
        except BaseException:
            os.close(fd)
            raise
        if same:
            return fd
        os.close(fd)
    raise OutputError(f"{path}: cannot take the lock (the file keeps being replaced)")


def _unlock_and_remove(fd: int, path: Path) -> None:
    """Delete the lock file ``path`` (if it is still ours), release the lock, close ``fd``."""
    try:
        with contextlib.suppress(OSError):
            if os.path.samestat(os.fstat(fd), os.lstat(path)):
                os.unlink(path)
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_UN)  # also for descriptors inherited by forked workers
    finally:
        os.close(fd)


def _lock_owner(path: Path) -> int | None:
    """The process id written in a lock file, or None."""
    try:
        with open(path, "rb") as fh:
            return int(fh.read(32).strip() or b"0") or None
    except (OSError, ValueError):
        return None


class OutputLock:
    """An exclusive lock on an output folder: one process at a time produces it.

    A hidden lock file ``.<name>.auvpf.lock`` is made next to the output folder (in its
    parent, or in the nearest existing ancestor with the missing folders in the name, e.g.
    ``.results%run.auvpf.lock``) and locked with :func:`fcntl.flock`; it holds the owner's
    process id and is deleted on release. The kernel releases the lock of a process that dies,
    even by SIGKILL: the lock file it leaves behind is hidden, blocks nobody, and is removed by
    the next run. Lock files of the same folder in places further up (left there by a run that
    started before a parent folder was created) are checked too.

    Does nothing where :mod:`fcntl` is missing (Windows).

    Parameters
    ----------
    directory : path-like
        The output folder; it need not exist.

    Raises
    ------
    OutputBusyError
        From :meth:`acquire` (and ``with``): another process holds the lock.
    OutputError
        The lock file cannot be created.
    """

    def __init__(self, directory: Path | str):
        self.directory = Path(directory)
        self.path: Path | None = None
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, exc_type, exc, tb) -> None:
        self.release()

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> OutputLock:
        """Take the lock without waiting; returns ``self``."""
        if self._fd is not None:
            raise RuntimeError("OutputLock is already held")
        if fcntl is None:
            return self
        target = Path(os.path.realpath(self.directory))
        for _ in range(100):
            folder = _lock_folder(target)
            path = folder / _lock_name(folder, target)
            try:
                fd = _flock_exclusive(path, create=True)
            except BlockingIOError:
                raise OutputBusyError(self.directory, _lock_owner(path)) from None
            except OSError as exc:
                raise OutputError(f"{self.directory}: cannot create the lock file {path} "
                                  f"({os_error_text(exc)})") from None
            if _lock_folder(target) != folder:  # a folder on the way appeared meanwhile
                _unlock_and_remove(fd, path)
                continue
            try:
                self._check_further_up(folder, target)
            except BaseException:
                _unlock_and_remove(fd, path)
                raise
            with contextlib.suppress(OSError):  # the id is for the message of the others
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
            self._fd, self.path = fd, path
            return self
        raise OutputError(f"{self.directory}: cannot take the lock (its parent folders keep "
                          f"changing)")

    def _check_further_up(self, folder: Path, target: Path) -> None:
        """Refuse if a lock file of ``target`` further up is held; delete stale ones."""
        for ancestor in folder.parents:
            other = ancestor / _lock_name(ancestor, target)
            try:
                fd = _flock_exclusive(other, create=False)
            except BlockingIOError:
                raise OutputBusyError(self.directory, _lock_owner(other)) from None
            except OSError:
                continue
            if fd is not None:
                _unlock_and_remove(fd, other)

    def release(self) -> None:
        """Delete the lock file and release the lock (no-op if not held)."""
        fd, path = self._fd, self.path
        self._fd = None
        if fd is not None and path is not None:
            _unlock_and_remove(fd, path)


# ---------------------------------------------------------------------- a command's output folder
class RunningCommand:
    """What a running command has set up: the locks to release, and its output folder.

    Inside ``with RunningCommand() as command:`` it is the running command, the one whose
    :attr:`cleanup` :func:`prepare_output` enters the output lock into; commands nest
    (:func:`auvpf.cli.main` may be called from within a command). Leaving the block does not
    close :attr:`cleanup`: the caller does, after the outputs are published.

    Attributes
    ----------
    cleanup : contextlib.ExitStack
        What to release when the command has ended (the output lock).
    out_dir : pathlib.Path or None
        The output folder, once :func:`prepare_output` has checked it.
    """

    def __init__(self):
        self.cleanup = contextlib.ExitStack()
        self.out_dir: Path | None = None

    def __enter__(self) -> RunningCommand:
        _COMMANDS.append(self)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        _COMMANDS.remove(self)


#: The commands being run, innermost last.
_COMMANDS: list[RunningCommand] = []


def check_output_dir(path: str, source: str = "--out", names: Sequence[str] = ()) -> Path:
    """``--out``: a folder that exists or can be created, and is writable; nothing is left.

    The check is real: a hidden file is created and removed in the folder if it exists, else
    in its nearest existing ancestor (where the folder will be created).

    Parameters
    ----------
    path : str
        The output folder.
    source : str
        Where ``path`` came from (for the error message).
    names : sequence of str
        The files that will be written into the folder; none of them may be a folder.

    Raises
    ------
    InputError
        ``path`` is empty or has a NUL byte, exists as a file, is (or goes through) a dangling
        symbolic link, holds a folder named like one of ``names``, its nearest existing
        ancestor is not a folder or no file can be created in it, or the operating system
        rejects the name (too long ...).
    """
    from .inputs import InputError, check_path_text

    path = check_path_text(path, source)
    out = Path(path)
    try:
        if out.exists() and not out.is_dir():
            raise InputError(source, "", f"{path} exists and is not a folder")
        for place in (Path(os.path.abspath(out)), *Path(os.path.abspath(out)).parents):
            if os.path.lexists(place):
                if not os.path.exists(place):
                    raise InputError(source, "", f"{place} is a symbolic link to a missing "
                                                 f"target (or a loop)")
                break
        for name in names:
            if (out / name).is_dir():
                raise InputError(source, "", f"{out / name} is a folder; the output file "
                                             f"{name} cannot be written there")
        base = nearest_existing_ancestor(out)
        if not base.is_dir():
            raise InputError(source, "", f"cannot create {path}: {base} is not a folder")
        if not os.access(base, os.W_OK | os.X_OK):
            raise InputError(source, "", f"cannot write to {base}")
        for part in out.parts:
            if len(os.fsencode(part)) > 255:
                raise InputError(source, "", f"a folder name in {path!r} is longer than 255 "
                                             f"bytes")
        try:
            probe_writable(base)
        except OSError as exc:
            raise InputError(source, "", f"cannot create files in {base} "
                                         f"({os_error_text(exc)})") from None
    except (OSError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(source, "", f"cannot use {path!r}: "
                                     f"{getattr(exc, 'strerror', None) or exc}") from None
    return out


def prepare_output(path: str, names: Sequence[str] = (), source: str = "--out",
                   stack: contextlib.ExitStack | None = None) -> Path:
    """Check ``--out`` (:func:`check_output_dir`) and lock it until the command has ended.

    Called before anything is simulated. The lock (:class:`auvpf.io.OutputLock`) is released
    by ``stack``, by default that of the running command (:class:`RunningCommand`; for
    ``auvpf``, when :func:`auvpf.cli.main` returns, after the outputs are published).

    Raises
    ------
    InputError
        ``path`` cannot be used (exit code 2).
    auvpf.io.OutputBusyError
        Another process is producing the same folder (exit code 1).
    RuntimeError
        No ``stack``, and no command running.
    """
    if stack is None:
        if not _COMMANDS:
            raise RuntimeError("prepare_output needs an ExitStack outside auvpf.cli.main")
        command = _COMMANDS[-1]
        stack = command.cleanup
    else:
        command = None
    out = check_output_dir(path, source=source, names=names)
    stack.enter_context(OutputLock(out))
    if command is not None:
        command.out_dir = out
    return out
