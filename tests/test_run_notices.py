"""What ``auvpf run`` says besides its summary (issue 20, item 8).

* an incomplete run printed "travel time n/a s";
* reusing an ``--out`` folder replaced the old run without a word;
* the compile notice appeared only on a terminal, so a piped first run was silent for a minute.
"""

from __future__ import annotations

import pytest

from auvpf import cli, simulation


@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    return path


def _run(mission_file, out, max_time="0.5", figures=False):
    return cli.main(["run", "--mission", str(mission_file), "--method", "los", "--out",
                     str(out), "--max-time", max_time, *(() if figures else ("--no-figures",))])


def test_an_incomplete_run_says_so_without_a_unit_after_n_a(tmp_path, mission_file, capsys):
    assert _run(mission_file, tmp_path / "out") == cli.EXIT_INCOMPLETE
    out = capsys.readouterr().out
    assert "travel time   n/a (not completed)\n" in out
    assert "n/a s" not in out and "n/a m" not in out and "n/a J" not in out


def test_format_run_summary_units_only_with_numbers():
    summary = {"mission": "m", "method": "los", "completed": True, "termination": "completed",
               "waypoints_reached": 1, "waypoints_total": 1, "energy_J": 12.0,
               "energy_by_dof_J": {}, "travel_time_s": 3.0, "cross_track_m": None, "steps": 30,
               "solver_fallbacks": 0, "infeasible_setpoints": 0, "current_x_mps": 0.0,
               "current_y_mps": 0.0}
    text = cli.format_run_summary(summary, "o")
    assert "travel time   3.0 s\n" in text and "energy        12.0 J propulsion" in text
    assert "cross-track   n/a (no sample away from the waypoints)\n" in text


def test_a_second_run_on_the_same_out_says_it_replaced_the_first(tmp_path, mission_file,
                                                                 capsys):
    out = tmp_path / "out"
    assert _run(mission_file, out, figures=True) == cli.EXIT_INCOMPLETE
    first = capsys.readouterr().err
    assert "note:" not in first  # nothing was there
    assert _run(mission_file, out, max_time="0.3", figures=True) == cli.EXIT_INCOMPLETE
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == (f"note: replaced the previous outputs in {out} "
                        f"({', '.join(cli.RUN_OUTPUTS)})")
    assert len(lines) == 2 and lines[1].startswith("error: the run did not complete")


def test_the_compile_notice_is_printed_when_stderr_is_not_a_terminal(tmp_path, mission_file,
                                                                      capsys, monkeypatch):
    real = simulation.warm_up

    def compiling(vehicle=None, on_compile=None):  # as on a first run: a kernel compiles
        on_compile()
        return real(vehicle)

    monkeypatch.setattr(simulation, "warm_up", compiling)
    assert _run(mission_file, tmp_path / "out") == cli.EXIT_INCOMPLETE
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"note: {cli.COMPILING_MESSAGE}"  # capsys is not a terminal
