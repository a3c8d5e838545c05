"""What a sweep's runs read is hashed all the way down, and labelled by its path.

* A resume never mixes rows of two fields: a field spec that is a ``sum`` of a part file, or
  a ``kind: netcdf`` spec whose grid is replaced, is refused when the part or the grid
  changed (exit 2, one line naming the file), and ``--fresh`` starts again.
* :func:`auvpf.studies.spec.file_sha256` is the SHA-256 of the bytes, and a sparse file's
  holes are not read but still counted.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np
import pandas as pd
import pytest
import yaml

from auvpf import cli
from auvpf.currents import ConstantCurrent, field_files
from auvpf.studies.spec import file_sha256

MISSION = {"name": "short", "waypoints": [[0, 0, 0], [12, 0, 1], [12, 10, 2]]}


def tidal(mean_north: float) -> str:
    return yaml.safe_dump({"kind": "tidal", "mean_mps": [mean_north, 0.02, 0.0],
                           "constituents": [{"amplitude_mps": [0.02, 0.0, 0.0],
                                             "period_s": 600.0}]})


def write_sweep(folder, fields: list[str]) -> str:
    (folder / "short.yaml").write_text(yaml.safe_dump(MISSION))
    spec = folder / "spec.yaml"
    spec.write_text(yaml.safe_dump({"missions": ["short.yaml"], "methods": ["los"],
                                    "current_fields": fields, "samples": 1,
                                    "max_time_s": 200}))
    return str(spec)


def sweep(spec, out, *extra) -> int:
    return cli.main(["sweep", str(spec), "--out", str(out), "--jobs", "1", *extra])


def test_changed_nested_part_is_refused_then_fresh_starts_again(tmp_path, capsys):
    (tmp_path / "fields").mkdir()
    (tmp_path / "fields" / "part.yaml").write_text(tidal(0.03))
    (tmp_path / "cf.yaml").write_text(yaml.safe_dump(
        {"kind": "sum", "fields": ["fields/part.yaml", {"kind": "constant",
                                                        "velocity_mps": [0.0, 0.01]}]}))
    spec = write_sweep(tmp_path, ["cf.yaml"])
    out = tmp_path / "out"
    assert sweep(spec, out) == 0
    first = pd.read_parquet(out / "results.parquet")
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    (tmp_path / "fields" / "part.yaml").write_text(tidal(-0.03))  # cf.yaml is unchanged
    capsys.readouterr()
    assert sweep(spec, out) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --out: "), captured.err
    assert os.path.join("fields", "part.yaml") + " changed since the sweep" in lines[0]
    assert "--fresh" in lines[0] and captured.out == ""
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before  # nothing touched
    assert sweep(spec, out, "--fresh") == 0
    second = pd.read_parquet(out / "results.parquet")
    assert second["key"][0] != first["key"][0]
    assert second["energy_J"][0] != first["energy_J"][0]
    assert len(list((out / "parts").glob("part-*.parquet"))) == 1  # the old part is gone
    capsys.readouterr()
    assert sweep(spec, out) == 0 and "nothing to do" in capsys.readouterr().out


def test_replaced_netcdf_grid_is_refused(tmp_path, capsys):
    pytest.importorskip("netCDF4")
    from auvpf.currents import write_sample_netcdf

    origin = (43.2, 7.3)
    x = np.linspace(-30.0, 40.0, 8)

    def grid(vx: float) -> None:
        write_sample_netcdf(tmp_path / "daily.nc", ConstantCurrent(vx, 0.02), origin, x, x,
                            depth_m=(0.0, 30.0))

    grid(0.03)
    (tmp_path / "forecast.yaml").write_text(yaml.safe_dump(
        {"kind": "netcdf", "path": "daily.nc", "origin_deg": list(origin)}))
    spec = write_sweep(tmp_path, ["forecast.yaml"])
    assert field_files(tmp_path / "forecast.yaml") == [str(tmp_path / "forecast.yaml"),
                                                       str(tmp_path / "daily.nc")]
    out = tmp_path / "out"
    assert sweep(spec, out) == 0
    grid(-0.03)  # the same name, tomorrow's forecast
    capsys.readouterr()
    assert sweep(spec, out) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out: daily.nc changed since the sweep") and \
        err.count("\n") == 1, err


def test_file_sha256_plain_and_sparse(tmp_path):
    plain = tmp_path / "plain.bin"
    data = os.urandom(3 * 2**20 + 17)
    plain.write_bytes(data)
    assert file_sha256(plain) == hashlib.sha256(data).hexdigest()
    sparse = tmp_path / "sparse.nc"
    with open(sparse, "wb") as fh:
        fh.write(b"head")
        fh.truncate(2**34)  # declared 16 GiB, a few bytes stored
    one = file_sha256(sparse)
    with open(sparse, "r+b") as fh:
        fh.seek(2)
        fh.write(b"X")
    two = file_sha256(sparse)
    assert one != two and len(one) == 64
    with open(sparse, "r+b") as fh:
        fh.truncate(2**34 + 1)
    assert file_sha256(sparse) not in (one, two)


def test_same_file_name_in_two_folders_is_two_cases(tmp_path):
    for folder, north in (("north", 0.04), ("south", -0.04)):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "tide.yaml").write_text(tidal(north))
    spec = write_sweep(tmp_path, ["north/tide.yaml", "./south/tide.yaml"])
    out = tmp_path / "out"
    assert sweep(spec, out) == 0
    df = pd.read_parquet(out / "results.parquet")
    labels = [os.path.join("north", "tide.yaml"), os.path.join("south", "tide.yaml")]
    assert list(df["current"]) == labels and df["energy_J"].nunique() == 2
    summary = (out / "summary.md").read_text()
    for label in labels:
        assert f"| short | {label} | LOS |" in summary
