"""The output folder of a sweep: written as results arrive, whole or not at all, resumable.

Layout of ``DIR``::

    spec.json          the spec's identity and its SHA-256 (written once, atomically)
    parts/part-*.parquet   one file per finished batch of runs (atomically: temporary file,
                       fsync, os.replace)
    results.parquet    every run, in product order, assembled from the parts at the end
                       (atomically)
    summary.md, *.png  the report (:mod:`auvpf.studies.report`), each file atomically

The sweep writing to ``DIR`` holds its lock (:class:`auvpf.io.OutputLock`, the lock of every
``auvpf`` command): a hidden ``.<DIR>.auvpf.lock`` beside the folder, in its parent. A second
sweep (or run) on ``DIR`` stops at once with :class:`auvpf.io.OutputBusyError` (exit code 1:
the input is fine, try again later).

A sweep killed at any moment (even ``kill -9``) leaves only whole parts (and at most hidden
``.part-*.tmp`` files, removed by the next sweep); rerunning the spec skips the runs whose keys
are in the parts. A folder whose ``spec.json`` holds another spec's hash is refused; when an
input file changed since (a mission, the vehicle, a current field or any file it refers to:
``spec.json`` keeps their SHA-256), the message names it. ``fresh=True`` (``auvpf sweep
--fresh``) discards what the sweep in the folder wrote and starts again.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Sequence
from pathlib import Path

from .. import __version__
from ..inputs import InputError
from ..io import (
    OutputError,
    OutputLock,
    json_text,
    os_error_text,
    write_bytes_atomic,
    write_text_atomic,
)
from .runs import arrow_schema
from .spec import Run, SweepSpec, digest

SPEC_FILE = "spec.json"
RESULTS_FILE = "results.parquet"
PARTS_DIR = "parts"


@contextlib.contextmanager
def writing(path: str | os.PathLike):
    """Turn an :class:`OSError` while writing ``path`` (a full disk: ``ENOSPC`` names no file)
    into an :class:`~auvpf.io.OutputError` that names it."""
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(f"{path}: cannot write it: {os_error_text(exc)}") from None


def _parquet_bytes(table) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return sink.getvalue().to_pybytes()


def warm_up_io() -> None:
    """Import pyarrow and encode an empty part once (about 0.5 s the first time in a
    process), so that the first batch's part is not slower than the others."""
    _parquet_bytes(arrow_schema().empty_table())


class ResultStore:
    """The output folder of one sweep.

    Parameters
    ----------
    directory : path-like
    spec : SweepSpec
    source : str
        How the folder was given (``--out``), for error messages.
    fresh : bool
        Discard what a sweep in the folder wrote (:meth:`check`, :meth:`open`).
    locked : bool
        The caller already holds the folder's :class:`auvpf.io.OutputLock` (``auvpf sweep``
        takes it before it prints anything); otherwise :meth:`open` takes it.
    """

    def __init__(self, directory: str | os.PathLike, spec: SweepSpec, source: str = "--out",
                 fresh: bool = False, locked: bool = False):
        self.directory = Path(directory)
        self.spec = spec
        self.source = source
        self.fresh = fresh
        self._discard = False  # the folder holds a sweep that fresh discards
        self.locked = locked
        self._lock = None

    # ------------------------------------------------------------------ paths
    @property
    def parts_dir(self) -> Path:
        """``DIR/parts``."""
        return self.directory / PARTS_DIR

    @property
    def results_path(self) -> Path:
        """``DIR/results.parquet``."""
        return self.directory / RESULTS_FILE

    def part_paths(self) -> list[Path]:
        """The finished parts, sorted by name (hidden temporary files are not parts)."""
        if not self.parts_dir.is_dir():
            return []
        return sorted(p for p in self.parts_dir.glob("part-*.parquet") if p.is_file())

    # ------------------------------------------------------------------ checks (read only)
    def check(self) -> None:
        """Refuse a folder that holds another spec's results, or anything but a sweep.

        Reads only; creates nothing. With ``fresh``, a folder holding any sweep is accepted
        (its files are discarded by :meth:`open`).

        Raises
        ------
        InputError
            ``DIR/spec.json`` holds another spec's hash (the message names the input file
            that changed, if one did) or is unreadable, or ``DIR`` is not empty and holds no
            ``spec.json``.
        """
        d = self.directory
        if not d.exists():
            return
        spec_file = d / SPEC_FILE
        if not spec_file.is_file():
            visible = [p.name for p in d.iterdir() if not p.name.startswith(".")]
            if visible:
                raise InputError(self.source, "", f"{d} is not empty and holds no sweep (no "
                                                  f"{SPEC_FILE}); use a new or empty folder")
            return
        try:
            stored = json.loads(spec_file.read_text("utf-8"))
            stored_hash = stored["spec_hash"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise InputError(self.source, "", f"{spec_file} is not a sweep's spec file: "
                                              f"{exc}") from None
        if self.fresh:
            self._discard = True
            return
        if stored_hash != self.spec.spec_hash:
            self._check_inputs(stored)
            raise InputError(self.source, "", f"{d} holds the results of another spec "
                                              f"({SPEC_FILE} hash {str(stored_hash)[:12]}, this "
                                              f"spec {self.spec.spec_hash[:12]}); use another "
                                              f"--out folder")

    def _check_inputs(self, stored: dict) -> None:
        """Name an input file whose content differs from the one the folder's runs read."""
        now = {f.label: f for f in self.spec.input_files}
        for record in stored.get("inputs") or ():
            if not isinstance(record, dict):
                continue
            current = now.get(record.get("file"))
            if current is not None and current.sha256 != record.get("sha256"):
                raise InputError(self.source, "", f"{current.label} changed since the sweep in "
                                                  f"{self.directory} started (SHA-256 "
                                                  f"{str(record.get('sha256'))[:12]} then, "
                                                  f"{current.sha256[:12]} now), so its kept "
                                                  f"runs are of the old file; pass --fresh to "
                                                  f"discard them and start again, or use "
                                                  f"another --out folder")

    def done_keys(self) -> set[str]:
        """Keys of the runs already in the parts (none when they are to be discarded)."""
        import pyarrow.parquet as pq

        if self._discard:
            return set()
        from .runs import COLUMN_NAMES

        keys: set[str] = set()
        for path in self.part_paths():
            try:
                names = pq.read_schema(path).names
                keys.update(pq.read_table(path, columns=["key"]).column("key").to_pylist())
            except Exception as exc:  # a part is written atomically: this is not ours
                raise OutputError(f"{path}: cannot read a result part: {exc}") from None
            missing = [c for c in COLUMN_NAMES if c not in names]
            if missing:
                raise InputError(self.source, "", f"{path} was written by an earlier auvpf "
                                                  f"(no column {missing[0]}); use a new --out "
                                                  f"folder")
        return keys

    def pending(self, runs: Sequence[Run]) -> list[Run]:
        """The runs whose keys are not in the parts, in product order."""
        done = self.done_keys()
        return [r for r in runs if r.key not in done]

    def results_complete(self, runs: Sequence[Run]) -> bool:
        """``results.parquet`` holds exactly these runs."""
        import pyarrow.parquet as pq

        if not self.results_path.is_file():
            return False
        try:
            keys = pq.read_table(self.results_path, columns=["key"]).column("key").to_pylist()
        except Exception:
            return False
        return keys == [r.key for r in runs]

    # ------------------------------------------------------------------ writing
    def open(self) -> None:
        """Take the lock (unless the caller holds it), create ``DIR`` and ``DIR/parts``, write
        ``spec.json`` (first time), and remove temporary files left by a killed sweep.

        Raises
        ------
        auvpf.io.OutputBusyError
            Another process holds the lock of ``DIR``.
        """
        if not self.locked and self._lock is None:
            self._lock = OutputLock(self.directory).acquire()
        try:
            self.parts_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            self.close()
            raise OutputError(f"cannot create {self.parts_dir}: {exc.strerror or exc}") \
                from None
        spec_file = self.directory / SPEC_FILE
        if self._discard:
            self._discard_previous()
        if not spec_file.is_file():
            with writing(spec_file):
                write_text_atomic(spec_file, json_text({
                    "spec_hash": self.spec.spec_hash, "name": self.spec.name,
                    "source": self.spec.source, "n_runs": self.spec.n_runs,
                    "auvpf_version": __version__,
                    "inputs": [f.record() for f in self.spec.input_files],
                    "spec": self.spec.identity()}))
        for tmp in self.parts_dir.glob(".*.tmp"):
            with contextlib.suppress(OSError):
                tmp.unlink()

    def _discard_previous(self) -> None:
        """Delete what an earlier sweep wrote here (``fresh``): its parts, results, report and
        ``spec.json`` (last: until it is gone, the folder is still that sweep's)."""
        d = self.directory
        doomed = [*self.part_paths(), d / RESULTS_FILE, d / "summary.md",
                  *d.glob("cases_*.png"), *d.glob("savings_*.png"), d / SPEC_FILE]
        for path in doomed:
            try:
                path.unlink(missing_ok=True)
            except OSError as exc:
                raise OutputError(f"{path}: cannot delete it: {exc.strerror or exc}") from None
        self._discard = False

    def close(self) -> None:
        """Release the lock (if :meth:`open` took it)."""
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def write_part(self, rows: Sequence[dict]) -> Path:
        """Write one batch's rows as a part, atomically; returns its path."""
        import pyarrow as pa

        rows = sorted(rows, key=lambda r: r["run"])
        table = pa.Table.from_pylist(list(rows), schema=arrow_schema())
        name = f"part-{rows[0]['run']:09d}-{digest([r['key'] for r in rows])[:16]}.parquet"
        with writing(self.parts_dir / name):
            return write_bytes_atomic(self.parts_dir / name, _parquet_bytes(table))

    def read_parts(self, runs: Sequence[Run]):
        """Every run's row from the parts, in product order (a :class:`pyarrow.Table`).

        Raises
        ------
        OutputError
            A run of ``runs`` is in no part.
        """
        import pyarrow as pa
        import pyarrow.compute as pc
        import pyarrow.parquet as pq

        tables = [pq.read_table(p, schema=arrow_schema()) for p in self.part_paths()]
        table = pa.concat_tables(tables) if tables else arrow_schema().empty_table()
        order = {r.key: r.index for r in runs}
        keys = table.column("key").to_pylist()
        first: dict[str, int] = {}
        for i, key in enumerate(keys):
            if key in order:
                first.setdefault(key, i)
        missing = len(order) - len(first)
        if missing:
            raise OutputError(f"{self.parts_dir}: {missing} of {len(order)} runs are missing")
        rows = sorted(first.values(), key=lambda i: order[keys[i]])
        table = table.take(pa.array(rows, type=pa.int64()))
        if not pc.all(pc.equal(table.column("run"),
                               pa.array(range(len(runs)), type=pa.int64()))).as_py():
            raise OutputError(f"{self.parts_dir}: the parts do not match the spec's runs")
        return table

    def assemble(self, runs: Sequence[Run]):
        """(Re)write ``results.parquet`` from the parts, atomically; returns the table."""
        table = self.read_parts(runs)
        with writing(self.results_path):
            write_bytes_atomic(self.results_path, _parquet_bytes(table))
        return table

    def __enter__(self) -> ResultStore:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def read_results(directory: str | os.PathLike):
    """``DIR/results.parquet`` as a :class:`pandas.DataFrame`."""
    import pandas as pd

    return pd.read_parquet(Path(directory) / RESULTS_FILE)
