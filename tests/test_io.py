"""Atomic output writing (auvpf.io): no temporary files left, failing sets write nothing."""

from __future__ import annotations

import errno
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvpf import io as aio


def _listing(folder):
    """All entries below ``folder`` (relative paths), hidden ones included."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _umask() -> int:
    old = os.umask(0)
    os.umask(old)
    return old


# ---------------------------------------------------------------------- single files
def test_write_text_atomic_writes_and_leaves_no_temp_file(tmp_path):
    target = tmp_path / "a.txt"
    assert aio.write_text_atomic(target, "héllo\nworld\n") == target
    assert target.read_bytes() == "héllo\nworld\n".encode()
    assert _listing(tmp_path) == ["a.txt"]
    # usual permissions (not mkstemp's 0600)
    assert target.stat().st_mode & 0o777 == 0o666 & ~_umask()


def test_write_text_atomic_replaces_existing_file(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    aio.write_text_atomic(target, "new")
    assert target.read_text() == "new"
    assert _listing(tmp_path) == ["a.txt"]


def test_write_into_missing_folder_fails_without_creating_it(tmp_path):
    with pytest.raises(aio.OutputError):
        aio.write_text_atomic(tmp_path / "missing" / "a.txt", "x")
    assert _listing(tmp_path) == []


def test_failed_json_write_keeps_old_file_and_no_temp(tmp_path):
    target = tmp_path / "s.json"
    target.write_text('{"old": 1}\n')
    with pytest.raises(TypeError):
        aio.write_json_atomic(target, {"bad": object()})
    assert target.read_text() == '{"old": 1}\n'
    assert _listing(tmp_path) == ["s.json"]


def test_json_format_sorted_indented_nan_as_null(tmp_path):
    target = tmp_path / "s.json"
    obj = {"b": 0.1 + 0.2, "a": math.nan, "c": {"z": np.float64(1.5), "y": np.int32(3)},
           "d": [np.inf, -np.inf, True, None], "e": np.array([1.0, 2.0]), "f": np.bool_(False)}
    aio.write_json_atomic(target, obj)
    text = target.read_text()
    assert "NaN" not in text and "Infinity" not in text
    data = json.loads(text)
    assert data == {"a": None, "b": 0.30000000000000004, "c": {"y": 3, "z": 1.5},
                    "d": [None, None, True, None], "e": [1.0, 2.0], "f": False}
    assert list(data) == sorted(data)
    assert text.startswith('{\n  "a": null,\n  "b": 0.30000000000000004,')
    assert text.endswith("}\n")


def test_figure_save_failure_leaves_nothing(tmp_path):
    class BrokenFigure:
        def savefig(self, fname, **kwargs):
            with open(fname, "wb") as fh:
                fh.write(b"\x89PNG half")
            raise RuntimeError("renderer crashed")

    with pytest.raises(RuntimeError, match="renderer crashed"):
        aio.save_figure_atomic(BrokenFigure(), tmp_path / "f.png")
    assert _listing(tmp_path) == []


def test_save_figure_atomic_writes_png(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    aio.save_figure_atomic(fig, tmp_path / "f.png", dpi=30)
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _listing(tmp_path) == ["f.png"]


# ---------------------------------------------------------------------- CSV
def test_csv_from_structured_array_in_column_order(tmp_path):
    arr = np.zeros(2, dtype=[("t", float), ("x", float), ("ok", bool), ("k", np.int32)])
    arr["t"] = [0.0, 0.1]
    arr["x"] = [1.0 / 3.0, math.nan]
    arr["ok"] = [True, False]
    arr["k"] = [1, 2]
    aio.write_csv_atomic(tmp_path / "a.csv", arr, ["t", "k", "x", "ok"])
    lines = (tmp_path / "a.csv").read_text().splitlines()
    assert lines == ["t,k,x,ok", "0.0,1,0.3333333333333333,true", "0.1,2,,false"]
    assert _listing(tmp_path) == ["a.csv"]


def test_csv_from_rows_of_mappings_and_sequences():
    text = aio.csv_text([{"a": 1, "b": None, "extra": 9}, {"a": "x,y", "b": 2.5}], ["a", "b"])
    assert text == 'a,b\n1,\n"x,y",2.5\n'
    assert aio.csv_text([(1, 2)], ["a", "b"]) == "a,b\n1,2\n"


@settings(max_examples=60)
@given(rows=st.integers(0, 6), seed=st.integers(0, 2**32 - 1),
       kinds=st.lists(st.sampled_from(["f8", "f4", "i8", "u2", "?"]), min_size=1, max_size=5))
def test_csv_numeric_tables_match_the_cell_by_cell_format(rows, seed, kinds):
    """The column-wise writer of numeric tables gives the cells of ``_csv_cell`` one by one."""
    rng = np.random.default_rng(seed)
    names = [f"c{j}" for j in range(len(kinds))]
    arr = np.zeros(rows, dtype=[(n, k) for n, k in zip(names, kinds, strict=True)])
    specials = np.array([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-300, 1e300, 0.1])
    for n, k in zip(names, kinds, strict=True):
        if k.startswith("f"):
            values = rng.standard_normal(rows) * 10.0 ** rng.integers(-8, 8, rows)
            pick = rng.random(rows) < 0.3
            values[pick] = rng.choice(specials, pick.sum())
            arr[n] = values
        else:
            arr[n] = rng.integers(0, 2 if k == "?" else 60000, rows)
    order = list(reversed(names))
    one_by_one = [[rec[c] for c in order] for rec in arr]  # a list: the cell-by-cell path
    assert aio.csv_text(arr, order) == aio.csv_text(one_by_one, order)
    flat = rng.standard_normal((rows, 3))
    flat[rng.random((rows, 3)) < 0.2] = math.nan
    assert aio.csv_text(flat, ["a", "b", "c"]) == aio.csv_text([list(r) for r in flat],
                                                              ["a", "b", "c"])


def test_csv_bad_rows_raise_and_write_nothing(tmp_path):
    with pytest.raises(ValueError, match="no column"):
        aio.write_csv_atomic(tmp_path / "a.csv", [{"a": 1}], ["a", "b"])
    arr = np.zeros(1, dtype=[("t", float)])
    with pytest.raises(ValueError, match="no column"):
        aio.write_csv_atomic(tmp_path / "a.csv", arr, ["t", "x"])
    assert _listing(tmp_path) == []


# ---------------------------------------------------------------------- OutputSet
def test_output_set_commits_all_files_and_creates_folder(tmp_path):
    out = tmp_path / "deep" / "out"
    with aio.OutputSet(out) as outputs:
        outputs.write_text("a.md", "# a\n")
        outputs.write_json("s.json", {"x": 1})
        outputs.write_csv("t.csv", [{"c": 1}], ["c"])
        outputs.path("raw.bin").write_bytes(b"\x00\x01")
        assert not out.exists()  # nothing visible before the commit
    assert _listing(tmp_path) == ["deep", "deep/out", "deep/out/a.md", "deep/out/raw.bin",
                                  "deep/out/s.json", "deep/out/t.csv"]
    assert json.loads((out / "s.json").read_text()) == {"x": 1}
    assert outputs.committed == [out / n for n in ("a.md", "s.json", "t.csv", "raw.bin")]


def test_failing_output_set_writes_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="simulation blew up"):
        with aio.OutputSet(out) as outputs:
            outputs.write_text("a.md", "# a\n")
            outputs.write_json("s.json", {"x": 1})
            raise RuntimeError("simulation blew up")
    assert _listing(tmp_path) == []


def test_output_set_with_missing_declared_file_writes_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(aio.OutputError, match="fig.png"):
        with aio.OutputSet(out) as outputs:
            outputs.write_text("a.md", "# a\n")
            outputs.path("fig.png")  # declared, never produced
    assert _listing(tmp_path) == []


def test_failing_output_set_keeps_previous_outputs(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.md").write_text("old")
    with pytest.raises(KeyError):
        with aio.OutputSet(out) as outputs:
            outputs.write_text("a.md", "new")
            raise KeyError("x")
    assert _listing(tmp_path) == ["out", "out/a.md"]
    assert (out / "a.md").read_text() == "old"


def _fail_renames_to(monkeypatch, name):
    """Make ``os.replace`` in :mod:`auvpf.io` fail (EACCES) for a destination named ``name``."""
    real_replace = os.replace

    def flaky_replace(src, dst):
        if os.path.basename(dst) == name:
            raise PermissionError(13, "Permission denied")
        return real_replace(src, dst)

    monkeypatch.setattr(aio.os, "replace", flaky_replace)


def test_output_set_rolls_back_when_a_rename_fails(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.md").write_text("old a")
    _fail_renames_to(monkeypatch, "b.md")
    with pytest.raises(aio.OutputError, match="nothing written"):
        with aio.OutputSet(out) as outputs:
            outputs.write_text("c.md", "new c")
            outputs.write_text("a.md", "new a")
            outputs.path("b.md").write_text("new b")
    monkeypatch.undo()
    assert _listing(tmp_path) == ["out", "out/a.md"]
    assert (out / "a.md").read_text() == "old a"


def test_output_set_removes_declared_files_at_commit_and_puts_them_back_on_failure(
        tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    for name in ("a.md", "old.png", "mine.txt"):
        (out / name).write_text(f"old {name}")
    # a failed commit: the new file rolled back, the removed one put back
    _fail_renames_to(monkeypatch, "b.md")
    with pytest.raises(aio.OutputError, match="nothing written"):
        with aio.OutputSet(out) as outputs:
            outputs.write_text("a.md", "new a")
            outputs.remove("old.png")
            outputs.remove("never.png")
            outputs.write_text("b.md", "new b")
    monkeypatch.undo()
    assert _listing(tmp_path) == ["out", "out/a.md", "out/mine.txt", "out/old.png"]
    assert (out / "old.png").read_text() == "old old.png"
    assert (out / "a.md").read_text() == "old a.md"
    # a good commit: written, removed, the rest untouched
    with aio.OutputSet(out) as outputs:
        outputs.write_text("a.md", "new a")
        outputs.remove("old.png")
        outputs.remove("never.png")
    assert _listing(tmp_path) == ["out", "out/a.md", "out/mine.txt"]
    assert (out / "a.md").read_text() == "new a"
    with pytest.raises(ValueError, match="cannot also be removed"):
        with aio.OutputSet(out) as outputs:
            outputs.write_text("a.md", "x")
            outputs.remove("a.md")
    assert (out / "a.md").read_text() == "new a"


def test_output_set_refuses_a_file_as_folder(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(aio.OutputError, match="not a folder"):
        with aio.OutputSet(tmp_path / "f"):
            pass
    with pytest.raises(ValueError, match="plain file name"):
        with aio.OutputSet(tmp_path / "o") as outputs:
            outputs.path("../escape.txt")
    assert _listing(tmp_path) == ["f"]


def test_oserror_while_staging_becomes_one_output_error(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(aio.OutputError, match="out: cannot write outputs "
                                              r"\(No space left on device\); nothing written"):
        with aio.OutputSet(out) as outputs:
            outputs.write_text("a.md", "# a\n")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert _listing(tmp_path) == []


def test_oserror_while_committing_becomes_one_output_error(tmp_path, monkeypatch):
    def full(path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    out = tmp_path / "out"
    with pytest.raises(aio.OutputError, match="No space left on device"):
        with aio.OutputSet(out) as outputs:
            outputs.path("raw.bin").write_bytes(b"\x00")
            monkeypatch.setattr(aio, "_fsync_file", full)
    assert _listing(tmp_path) == []


# ---------------------------------------------------------------------- OutputLock
needs_flock = pytest.mark.skipif(aio.fcntl is None, reason="no fcntl.flock")


@needs_flock
def test_output_lock_is_exclusive_and_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    with aio.OutputLock(out) as lock:
        assert lock.held and lock.path == tmp_path / ".out.auvpf.lock"
        assert lock.path.read_text() == f"{os.getpid()}\n"
        with pytest.raises(aio.OutputBusyError, match=f"pid {os.getpid()}") as info:
            aio.OutputLock(tmp_path / "." / "out").acquire()  # the same folder, spelled apart
        assert info.value.pid == os.getpid() and isinstance(info.value, aio.OutputError)
        assert not out.exists()
    assert not lock.held and _listing(tmp_path) == []
    with aio.OutputLock(out):  # free again
        pass


@needs_flock
def test_output_lock_across_processes_and_after_death(tmp_path):
    """A lock held by another process refuses; its death (SIGKILL) frees it."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    code = ("import sys, time\nfrom auvpf.io import OutputLock\n"
            "lock = OutputLock(sys.argv[1]).acquire()\nprint('held', flush=True)\n"
            "time.sleep(600)\n")
    holder = subprocess.Popen([sys.executable, "-c", code, str(out)], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        with pytest.raises(aio.OutputBusyError, match=f"pid {holder.pid}"):
            aio.OutputLock(out).acquire()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    time.sleep(0.05)
    assert _listing(tmp_path) == [".out.auvpf.lock"]  # hidden, stale, harmless
    with aio.OutputLock(out):
        pass
    assert _listing(tmp_path) == []


@needs_flock
def test_output_lock_inside_the_folder_when_its_parent_is_read_only(tmp_path, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    real_access = os.access
    monkeypatch.setattr(aio.os, "access", lambda p, mode: False if Path(p) == tmp_path
                        else real_access(p, mode))
    with aio.OutputLock(out) as lock:
        assert lock.path == out / ".auvpf.lock"
    assert _listing(tmp_path) == ["out"]


def test_load_run_reads_back_a_run(tmp_path):
    import auvpf
    from auvpf import cli

    mission = tmp_path / "m.yaml"
    mission.write_text("waypoints: [[0, 0, 0], [3, 0, 0]]\n")
    out = tmp_path / "run"
    assert cli.main(["run", "--mission", str(mission), "--method", "los", "--out",
                     str(out), "--no-figures"]) == 0
    df = auvpf.load_run(out)
    summary = df.attrs["summary"]
    # the control steps and the final state; the CSV's column names (with units)
    assert len(df) == summary["steps"] + 1 and summary["completed"]
    assert df.columns[0] == "t_s" and "T1_N" in df.columns and df.attrs["units"]["T1_N"] == "N"
    alpha = 0.4052
    energy = alpha * 0.1 * float((df[["T1_N", "T2_N", "T3_N", "T4_N"]] ** 2).to_numpy().sum())
    assert energy == pytest.approx(summary["energy_J"])
    old = auvpf.load_run(out, columns="log")  # the log's names, as before
    assert list(old.columns[:2]) == ["t", "x"] and old.attrs["units"]["T1"] == "N"
    assert (old.to_numpy() == df.to_numpy()).all()


def test_load_run_refuses_a_folder_that_is_not_a_run(tmp_path):
    import auvpf
    from auvpf.inputs import InputError

    with pytest.raises(InputError, match="summary.json: missing"):
        auvpf.load_run(tmp_path)
