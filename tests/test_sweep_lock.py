"""The lock of a sweep's output folder is the lock of every auvpf command, beside the folder.

A second sweep on a folder in use prints only its ``error:`` line (no plan line first) and
exits with code 1, as the README says of a folder in use (an environment condition: try
again later); nothing of the folder is touched.
"""

from __future__ import annotations

import yaml

from auvpf import cli
from auvpf.io import OutputBusyError, OutputLock
from auvpf.studies import store as store_module


def _spec(folder):
    (folder / "m.yaml").write_text(yaml.safe_dump(
        {"name": "m", "waypoints": [[0, 0, 0], [12, 0, 1]]}))
    spec = folder / "spec.yaml"
    spec.write_text(yaml.safe_dump({"missions": ["m.yaml"], "methods": ["los"],
                                    "samples": 1, "max_time_s": 200}))
    return spec


def test_second_sweep_on_a_folder_in_use_exits_1_with_one_line(tmp_path, capsys):
    spec = _spec(tmp_path)
    out = tmp_path / "out"
    with OutputLock(out) as held:  # another auvpf process producing the folder
        assert held.path.parent == tmp_path and held.path.name.startswith(".out")
        capsys.readouterr()
        assert cli.main(["sweep", str(spec), "--out", str(out), "--jobs", "1"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "", "printed before the error line"
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "in use" in lines[0]
    assert not out.exists()


def test_the_running_sweep_holds_the_lock_beside_the_folder(tmp_path, monkeypatch, capsys):
    spec = _spec(tmp_path)
    out = tmp_path / "out"
    seen = []
    real = store_module.ResultStore.write_part

    def write_part(self, rows):
        try:
            OutputLock(out).acquire().release()
            seen.append("free")
        except OutputBusyError:
            seen.append("held")
        return real(self, rows)

    monkeypatch.setattr(store_module.ResultStore, "write_part", write_part)
    assert cli.main(["sweep", str(spec), "--out", str(out), "--jobs", "1"]) == 0
    assert seen == ["held"]
    assert not [p for p in out.rglob("*") if "lock" in p.name]  # none inside the folder
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".auvpf.lock")]  # released
