"""``auvpf.load_run`` refuses a damaged run folder with an error naming the file.

Issue 20, hostile 4 and 18: a ``trajectory.csv`` cut mid-line (half the rows, NaN cells) was
accepted, and a ``summary.json`` holding a list raised a raw ``AttributeError``.
"""

from __future__ import annotations

import json
import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import auvpf
from auvpf import cli
from auvpf.inputs import InputError


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    base = tmp_path_factory.mktemp("run")
    mission = base / "m.yaml"
    mission.write_text("waypoints: [[0, 0, 0], [3, 0, 0]]\n")
    out = base / "run"
    assert cli.main(["run", "--mission", str(mission), "--method", "los", "--out",
                     str(out), "--no-figures"]) == 0
    return out


def _copy(run_folder, tmp_path):
    folder = tmp_path / "copy"
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(run_folder, folder)
    return folder


def _refused(folder, name):
    with pytest.raises(InputError) as info:
        auvpf.load_run(folder)
    assert info.value.source == str(folder / name), info.value
    assert "\n" not in str(info.value)
    return info.value


def test_an_intact_run_loads(run_folder):
    df = auvpf.load_run(run_folder)
    assert len(df) == df.attrs["summary"]["trajectory_rows"]


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(0.0, 1.0, exclude_max=True))
def test_a_trajectory_cut_anywhere_is_refused(run_folder, tmp_path, fraction):
    folder = _copy(run_folder, tmp_path)
    log = folder / "trajectory.csv"
    data = log.read_bytes()
    log.write_bytes(data[:int(fraction * len(data))])
    err = _refused(folder, "trajectory.csv")
    assert "truncated" in err.message or "missing column" in err.message or \
        "not a trajectory.csv" in err.message, err


def test_a_trajectory_cut_at_a_line_end_is_refused_by_the_row_count(run_folder, tmp_path):
    folder = _copy(run_folder, tmp_path)
    log = folder / "trajectory.csv"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:len(lines) // 2]))
    err = _refused(folder, "trajectory.csv")
    rows = json.loads((folder / "summary.json").read_text())["trajectory_rows"]
    assert f"{len(lines) // 2 - 1} rows, but summary.json says {rows}" in err.message


@pytest.mark.parametrize("damage, field, needle", [
    (lambda cells: cells.__setitem__(2, ""), "y_m", "an empty cell"),
    (lambda cells: cells.__setitem__(1, "nan"), "x_m", "expected a number"),
    (lambda cells: cells.__setitem__(-2, "7.5"), "target", "a whole number"),
    (lambda cells: cells.__setitem__(-1, "tru"), "feasible", "true or false"),
])
def test_a_damaged_cell_is_refused_with_its_line(run_folder, tmp_path, damage, field, needle):
    folder = _copy(run_folder, tmp_path)
    log = folder / "trajectory.csv"
    lines = log.read_text().splitlines()
    cells = lines[5].split(",")
    damage(cells)
    lines[5] = ",".join(cells)
    log.write_text("\n".join(lines) + "\n")
    err = _refused(folder, "trajectory.csv")
    assert err.field == field and needle in err.message and "line 6" in err.message, err


def test_a_ragged_last_row_is_refused(run_folder, tmp_path):
    folder = _copy(run_folder, tmp_path)
    log = folder / "trajectory.csv"
    text = log.read_text()
    log.write_text(text[:text.rindex(",", 0, len(text) - 40)] + "\n")  # a row with fewer cells
    _refused(folder, "trajectory.csv")


@pytest.mark.parametrize("content, needle", [
    ("[1, 2]\n", "got an array"), ('"run"\n', "got a string"), ("null\n", "got null"),
    ("3\n", "got a number"), ("{\"steps\": \"many\"}\n", "steps"),
    ("{\"completed\": true}\n", "steps"), ("{\"steps\": 3\n", "not valid JSON")])
def test_a_summary_that_is_not_an_object_is_refused(run_folder, tmp_path, content, needle):
    folder = _copy(run_folder, tmp_path)
    (folder / "summary.json").write_text(content)
    err = _refused(folder, "summary.json")
    assert needle in str(err), err


def test_columns_must_be_csv_or_log(run_folder):
    with pytest.raises(InputError) as info:
        auvpf.load_run(run_folder, columns="short")
    assert info.value.field == "columns"
