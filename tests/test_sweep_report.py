"""What a sweep says it wrote is what it wrote; ``studies/compare.py`` on a missing study is one
``error:`` line, not a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml

from auvpf import cli

ROOT = Path(__file__).resolve().parents[1]


def test_a_sweep_without_los_lists_only_what_it_wrote(tmp_path, capsys):
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(
        {"name": "m", "waypoints": [[0, 0, 0], [12, 0, 1]]}))
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({"missions": ["m.yaml"], "methods": ["proposed"],
                                    "samples": 1, "max_time_s": 200}))
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--jobs", "1"]) == 0
    said = capsys.readouterr().out.splitlines()[-1]
    listed = said.split(": ", 1)[1].split(", ")
    assert listed == ["results.parquet", "summary.md", "cases_m.png"], said
    written = sorted(p.name for p in out.iterdir() if p.is_file() and p.name != "spec.json")
    assert written == sorted(listed)


def test_compare_with_a_missing_study_is_one_error_line(tmp_path):
    (tmp_path / "table1.csv").write_text("mission,current_x_mps,current_y_mps,method,energy_J,"
                                         "completed\nlawnmower,0,0,los,2,True\n"
                                         "lawnmower,0,0,proposed,1,True\n")
    proc = subprocess.run([sys.executable, str(ROOT / "studies" / "compare.py"), str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    missing = tmp_path / "study_current" / "results.parquet"
    assert proc.stderr.startswith(f"error: {missing}: not found; run `make study` first")
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    proc = subprocess.run([sys.executable, str(ROOT / "studies" / "compare.py"),
                           str(tmp_path / "nowhere")], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert proc.stderr.startswith("error: ") and "table1.csv: not found" in proc.stderr
