"""A ``gauss_markov`` field with a grid step finer than the plant's integration step
(e.g. ``dt_s: 0.0001``, whose series would end after 419 s) is refused where it enters:
``auvpf sweep`` and ``auvpf run`` end with one line naming the file and ``dt_s`` (exit 2)
before any run, not with an internal ValueError in the middle of one.
"""

from __future__ import annotations

import pytest
import yaml

from auvpf import cli
from auvpf.currents import GaussMarkovCurrent
from auvpf.currents.analytic import (
    GAUSS_MARKOV_BLOCK,
    GAUSS_MARKOV_MAX_BLOCKS,
    GAUSS_MARKOV_MIN_DT_S,
)
from auvpf.inputs import InputError
from auvpf.simulation import SimulationSettings

FIELD = {"kind": "gauss_markov", "mean_mps": [0.03, 0.02, 0.0],
         "sigma_mps": [0.01, 0.01, 0.0], "time_constant_s": 60.0, "seed": 1}


def test_min_step_is_the_plants_and_covers_the_longest_run():
    from auvpf.studies.spec import MAX_TIME_S

    assert GAUSS_MARKOV_MIN_DT_S * GAUSS_MARKOV_BLOCK * GAUSS_MARKOV_MAX_BLOCKS >= MAX_TIME_S
    settings = SimulationSettings()
    assert GAUSS_MARKOV_MIN_DT_S == pytest.approx(0.1 / settings.substeps)
    GaussMarkovCurrent(**{k: v for k, v in FIELD.items() if k != "kind"},
                       dt_s=GAUSS_MARKOV_MIN_DT_S)
    with pytest.raises(InputError, match="dt_s"):
        GaussMarkovCurrent(**{k: v for k, v in FIELD.items() if k != "kind"}, dt_s=0.0001)


@pytest.mark.parametrize("command", ["sweep", "run"])
def test_tiny_dt_is_refused_before_the_run(tmp_path, capsys, command):
    (tmp_path / "gm.yaml").write_text(yaml.safe_dump({**FIELD, "dt_s": 0.0001}))
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(
        {"name": "m", "waypoints": [[0, 0, 0], [12, 0, 1]]}))
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(
        {"missions": ["m.yaml"], "methods": ["los"], "current_fields": ["gm.yaml"],
         "max_time_s": 600}))
    out = tmp_path / "out"
    if command == "sweep":
        argv = ["sweep", str(tmp_path / "spec.yaml"), "--out", str(out), "--jobs", "1"]
    else:
        argv = ["run", "--mission", str(tmp_path / "m.yaml"), "--method", "los",
                "--current-field", str(tmp_path / "gm.yaml"), "--out", str(out),
                "--max-time", "600"]
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(f"error: {tmp_path / 'gm.yaml'}: dt_s: expected a grid step "
                                   f">= {GAUSS_MARKOV_MIN_DT_S:g} s"), captured.err
    assert captured.err.count("\n") == 1 and captured.out == "" and not out.exists()
