"""Sweep messages that name what they are about: an invalid drawn controller model names the
spec file; a full disk names the file that could not be written; a closed stdout says where
the outputs went."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import yaml

from auvpf import cli
from auvpf.studies import store as store_module

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _spec(folder, **extra):
    (folder / "m.yaml").write_text(yaml.safe_dump(
        {"name": "m", "waypoints": [[0, 0, 0], [12, 0, 1]]}))
    spec = folder / "spec.yaml"
    spec.write_text(yaml.safe_dump({"missions": ["m.yaml"], "methods": ["los"], "samples": 2,
                                    "max_time_s": 100, **extra}))
    return spec


def test_an_invalid_drawn_model_names_the_spec_file(tmp_path, capsys):
    # centre of gravity just below the centre of buoyancy: a drawn z_g may capsize it
    (tmp_path / "low_arm.yaml").write_text("name: low arm\nz_b: 0.01\nz_g: 0.0102\n")
    spec = _spec(tmp_path, vehicle="low_arm.yaml", samples=6,
                 uncertainty={"model": {"z_g": 0.3}})
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {spec}: uncertainty.model (z_g, z_b): the controller model "
                          f"drawn for run "), err
    assert err.count("\n") == 1 and not (tmp_path / "o").exists()


def test_a_full_disk_names_the_file(tmp_path, monkeypatch, capsys):
    def full(path, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))  # as a write() gives it: no name

    monkeypatch.setattr(store_module, "write_bytes_atomic", full)
    out = tmp_path / "o"
    assert cli.main(["sweep", str(_spec(tmp_path)), "--out", str(out), "--jobs", "1"]) == 1
    err = [x for x in capsys.readouterr().err.splitlines() if not x.startswith("sweep: ")]
    assert len(err) == 1, err
    assert err[0].startswith(f"error: {out / 'parts' / 'part-'}"), err
    assert f"cannot write it: {os.strerror(errno.ENOSPC)}" in err[0]
    assert "0 of 2 runs are kept" in err[0]


def test_closed_stdout_says_where_the_outputs_are(tmp_path):
    spec, out = _spec(tmp_path, samples=1), tmp_path / "o"
    proc = subprocess.run(f'"{sys.executable}" -m auvpf sweep "{spec}" --out "{out}" --jobs 1 '
                          f'>&-', shell=True, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": SRC, "MPLBACKEND": "Agg"})
    assert proc.returncode == 1, proc.stderr
    last = proc.stderr.splitlines()[-1]
    assert last.startswith("error: cannot write to stdout") and f"outputs are in {out}" in last
    assert (out / "results.parquet").is_file() and (out / "summary.md").is_file()
