"""Monte-Carlo sweeps (auvpf.studies, ``auvpf sweep``): engines agree bit for bit, a sweep
killed with SIGKILL resumes to the same rows, a finished sweep is not rerun, zero uncertainty
is ``simulate`` exactly, random numbers follow the run's key (not the order or the worker),
every method of a sample sees the same disturbances, bad inputs write nothing.

A short custom mission (3 waypoints, ~11 m) keeps every sweep to a few seconds.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from auvpf import cli
from auvpf.controllers import ControllerSettings, make_controller
from auvpf.currents import ConstantCurrent
from auvpf.metrics import summarize
from auvpf.simulation import SimulationSettings, simulate
from auvpf.studies import (
    GaussMarkovSequence,
    load_spec,
    run_batch,
    run_row,
    run_seed_sequence,
    throughput,
)
from auvpf.studies.uncertainty import (
    current_estimate_for_run,
    navigation_for_run,
    perturbed_vehicle,
)

SRC = str(Path(__file__).resolve().parents[1] / "src")
UNCERTAINTY = {
    "current_estimate": {"bias_mps": 0.02, "noise_mps": 0.01, "time_constant_s": 60},
    "position": {"noise_m": 0.3, "time_constant_s": 30, "white_m": 0.05},
    "model": {"X_u": 0.1, "Z_w": 0.2, "M_q": 0.2},
}


def write_spec(folder: Path, name: str = "spec.yaml", **overrides) -> Path:
    """A 12-run spec (1 mission x 2 methods x 2 currents x 3 samples) with every model."""
    mission = folder / "short.yaml"
    if not mission.exists():
        mission.write_text(yaml.safe_dump(
            {"name": "short", "waypoints": [[0, 0, 0], [6, 0, 1], [6, 5, 2]]}))
    spec = {"missions": ["short.yaml"], "methods": ["proposed", "los"],
            "currents": [[0, 0], [0.0417, 0.0963]], "samples": 3, "seed": 11,
            "max_time_s": 200, "uncertainty": UNCERTAINTY}
    spec.update(overrides)
    spec = {k: v for k, v in spec.items() if v is not None}
    path = folder / name
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def sweep(spec: Path, out: Path, *extra: str) -> int:
    return cli.main(["sweep", str(spec), "--out", str(out), *extra])


def results(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "results.parquet")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 12-run sweep, uninterrupted, in this process (--jobs 1), into ``out`` next to the
    spec (tests copy that folder with :func:`finished_sweep`, never write into it)."""
    folder = tmp_path_factory.mktemp("reference")
    spec = write_spec(folder)
    assert sweep(spec, folder / "out", "--jobs", "1") == 0
    return spec, results(folder / "out")


def finished_sweep(reference, out: Path) -> Path:
    """A finished ``--jobs 1`` sweep of the reference spec in ``out``: a copy of the reference
    fixture's output folder (the same files a fresh sweep writes), without running it again."""
    spec, _ = reference
    shutil.copytree(spec.parent / "out", out)
    return out


# ---------------------------------------------------------------------- engines
def test_reference_rows_in_product_order(reference):
    spec_path, df = reference
    spec = load_spec(spec_path)
    runs = spec.runs()
    assert len(df) == 12 == spec.n_runs
    assert list(df["key"]) == [r.key for r in runs]
    assert list(df["run"]) == list(range(12))
    assert list(df["method"]) == ["proposed"] * 6 + ["los"] * 6
    assert list(df["sample"]) == [0, 1, 2] * 4
    assert df["key"].is_unique
    # with 0.3 m of navigation noise a run may pass a waypoint outside its 2 m radius: it is
    # then not completed, and says so
    assert (df["completed"] == (df["termination"] == "completed")).all()
    assert df["completed"].sum() >= 10
    dof = df[["energy_surge_J", "energy_heave_J", "energy_pitch_J", "energy_yaw_J"]].sum(axis=1)
    np.testing.assert_allclose(dof, df["energy_J"], rtol=1e-12)
    # the samples differ (the disturbances do something)
    assert df.groupby(["method", "current"])["energy_J"].nunique().min() == 3


@pytest.mark.parametrize("engine", [["--jobs", "2"], ["--jobs", "2", "--dask", "local"]],
                         ids=["pool2", "dask-local2"])
def test_engines_give_the_same_rows(reference, tmp_path, engine, capsys):
    spec, expected = reference
    assert sweep(spec, tmp_path / "out", *engine) == 0
    pd.testing.assert_frame_equal(results(tmp_path / "out"), expected, check_exact=True)
    err = capsys.readouterr().err
    assert "12/12 runs" in err and "ETA" in err  # plain progress lines (not a TTY)


def test_batch_order_does_not_change_a_run(reference):
    """A run's result depends on its key only: run alone, or in reverse order, it is the same."""
    spec_path, expected = reference
    spec = load_spec(spec_path)
    runs = spec.runs()
    rows = run_batch(spec, list(reversed(runs[3:9])))
    got = pd.DataFrame(sorted(rows, key=lambda r: r["run"]))
    want = expected.iloc[3:9].reset_index(drop=True)
    for column in ("energy_J", "travel_time_s", "cross_track_m", "key"):
        assert list(got[column]) == list(want[column])
    assert run_row(spec, runs[10])["energy_J"] == expected["energy_J"][10]


# ---------------------------------------------------------------------- kill -9, resume
WRAPPER = textwrap.dedent('''
    """auvpf sweep with each run slowed down (so that a kill lands in the middle)."""
    import sys
    import time

    import auvpf.studies.runs as runs
    from auvpf.cli import main

    real = runs.run_row


    def slow_row(spec, run):
        time.sleep(0.15)
        return real(spec, run)


    runs.run_row = slow_row
    sys.exit(main(sys.argv[1:]))
''')


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        with open(task / "children") as fh:
            out += [int(c) for c in fh.read().split()]
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ")[-1][0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="Linux /proc")
def test_kill9_then_rerun_gives_the_same_rows(reference, tmp_path, capsys):
    spec, expected = reference
    wrapper = tmp_path / "slow_sweep.py"
    wrapper.write_text(WRAPPER)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": SRC}
    log = open(tmp_path / "sweep.log", "wb")  # a file, not a pipe: orphans cannot block us
    proc = subprocess.Popen([sys.executable, str(wrapper), "sweep", str(spec), "--out", str(out),
                             "--jobs", "2"], env=env, stdout=log, stderr=log,
                            start_new_session=True)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "parts").glob("part-*.parquet"))) < 2:
            assert proc.poll() is None, (tmp_path / "sweep.log").read_text()
            assert time.monotonic() < deadline, "no parts written"
            time.sleep(0.02)
        workers = _children(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        assert workers, "the pool had no worker processes"
        parts = list((out / "parts").glob("part-*.parquet"))
        assert 2 <= len(parts) < 12 and not (out / "results.parquet").exists()
        # the workers die with their parent (PR_SET_PDEATHSIG)
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(_alive(w) for w in workers), "pool workers outlived their parent"
    finally:
        log.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        for w in workers:  # only if the test failed: do not leave orphans behind
            if _alive(w):
                os.kill(w, signal.SIGKILL)
    capsys.readouterr()
    assert sweep(spec, out, "--jobs", "1") == 0
    said = capsys.readouterr().out
    done_before = int(said.split(" runs, ")[1].split(" already done")[0])
    assert done_before >= 2
    pd.testing.assert_frame_equal(results(out), expected, check_exact=True)


def test_rerunning_a_finished_sweep_does_nothing(reference, tmp_path, capsys):
    spec, _ = reference
    out = tmp_path / "out"
    finished_sweep(reference, out)
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    capsys.readouterr()
    # an unreachable scheduler is not even contacted: there is nothing to run
    assert sweep(spec, out, "--dask", "tcp://127.0.0.1:1") == 0
    assert "nothing to do" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before


def test_results_file_lost_is_reassembled_without_running(reference, tmp_path, capsys):
    spec, expected = reference
    out = tmp_path / "out"
    finished_sweep(reference, out)
    (out / "results.parquet").unlink()
    capsys.readouterr()
    assert sweep(spec, out, "--jobs", "1") == 0
    assert "12 already done, 0 to run" in capsys.readouterr().out
    pd.testing.assert_frame_equal(results(out), expected, check_exact=True)


def test_a_folder_of_another_spec_is_refused(reference, tmp_path, capsys):
    spec, _ = reference
    out = tmp_path / "out"
    finished_sweep(reference, out)
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    other = write_spec(tmp_path, "other.yaml", seed=12)
    capsys.readouterr()
    assert sweep(other, out, "--jobs", "1") == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out: ") and "another spec" in err and err.count("\n") == 1
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before


# ---------------------------------------------------------------------- the paper's setting
def test_zero_uncertainty_is_simulate_exactly(tmp_path):
    spec_path = write_spec(tmp_path, uncertainty=None, samples=1, max_time_s=None,
                           missions=["short.yaml", "inspection"])
    spec = load_spec(spec_path)
    runs = [r for r in spec.runs() if r.mission_index == 0 or r.current_index == 1]
    rows = run_batch(spec, runs)
    vehicle = spec.vehicle
    for run, row in zip(runs, rows, strict=True):
        mission = spec.missions[run.mission_index].mission
        c = spec.currents[run.current_index]
        controller = make_controller(run.method, vehicle,
                                     ControllerSettings().for_mission(mission))
        s = summarize(simulate(vehicle, mission, controller, ConstantCurrent(c.vx, c.vy),
                               settings=SimulationSettings(max_time_s=None)))
        assert row["energy_J"] == s["energy_J"]
        assert row["energy_surge_J"] == s["energy_by_dof_J"]["surge"]
        assert row["energy_yaw_J"] == s["energy_by_dof_J"]["yaw"]
        assert row["travel_time_s"] == s["travel_time_s"]
        assert row["cross_track_m"] == s["cross_track_m"]
        for key in ("termination", "waypoints_reached", "missed_waypoints", "steps",
                    "solver_fallbacks"):
            assert row[key] == s[key]


# ---------------------------------------------------------------------- random numbers
def test_keys_are_stable_across_processes_and_hash_seeds(reference):
    spec_path, expected = reference
    code = ("import sys; from auvpf.studies import load_spec; "
            "print(' '.join(r.key for r in load_spec(sys.argv[1]).runs()))")
    keys = []
    for hash_seed in ("1", "12345"):
        env = {**os.environ, "PYTHONPATH": SRC, "PYTHONHASHSEED": hash_seed}
        keys.append(subprocess.run([sys.executable, "-c", code, str(spec_path)], env=env,
                                   capture_output=True, text=True, check=True).stdout.split())
    assert keys[0] == keys[1] == list(expected["key"])


def test_gauss_markov_is_independent_of_query_order():
    seq = run_seed_sequence(11, "ab" * 32, "current_noise")
    forward = GaussMarkovSequence(seq, [0.01, 0.01], 60.0, 0.1)
    backward = GaussMarkovSequence(run_seed_sequence(11, "ab" * 32, "current_noise"),
                                   [0.01, 0.01], 60.0, 0.1)
    times = [round(0.1 * k, 9) for k in range(0, 9000, 7)]
    late = [backward.at(t) for t in reversed(times)][::-1]
    early = [forward.at(t) for t in times]
    np.testing.assert_array_equal(np.array(early), np.array(late))
    other = GaussMarkovSequence(run_seed_sequence(12, "ab" * 32, "current_noise"),
                                [0.01, 0.01], 60.0, 0.1)
    assert not np.array_equal(other.at(5.0), forward.at(5.0))


def test_gauss_markov_statistics():
    """Exact discretisation: stationary sigma and lag-1 correlation exp(-h / tau)."""
    gm = GaussMarkovSequence(run_seed_sequence(3, "0" * 64, "position_drift"), [2.0], 0.5, 0.1)
    x = gm.grid(200_000)[:, 0]
    assert abs(np.std(x) - 2.0) < 0.05
    rho = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert abs(rho - math.exp(-0.1 / 0.5)) < 0.01
    assert gm.at(0.25) == pytest.approx(0.5 * (x[2] + x[3]))


def test_common_random_numbers_across_methods(reference):
    """Proposed and LOS of one sample see the same current estimate, navigation and model."""
    spec = load_spec(reference[0])
    runs = spec.runs()
    by = {(r.method, r.current_index, r.sample): r for r in runs}
    p, los, other = by["proposed", 1, 2], by["los", 1, 2], by["los", 1, 1]
    assert p.key != los.key and p.disturbance_key == los.disturbance_key
    assert other.disturbance_key != los.disturbance_key
    u, truth, dt = spec.uncertainty, ConstantCurrent(0.0417, 0.0963), 0.1

    def realisation(run):
        est = current_estimate_for_run(truth, u.current_estimate, spec.seed,
                                       run.disturbance_key, dt)
        nav = navigation_for_run(u.position, spec.seed, run.disturbance_key, dt)
        veh = perturbed_vehicle(spec.vehicle, u.model, spec.seed, run.disturbance_key)
        t = [round(0.1 * k, 9) for k in range(0, 3000, 13)]
        return (np.array([est.velocity(np.zeros(3), s) for s in t]),
                np.array([nav.measure(s, np.zeros(12)) for s in t]),
                np.array([veh.X_u, veh.Z_w, veh.M_q, veh.B]))

    for a, b in zip(realisation(p), realisation(los), strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(realisation(p), realisation(other), strict=True):
        assert not np.array_equal(a, b)
    # and so do the simulations: the estimate the closed loop gave each controller
    from auvpf.studies import simulate_run

    est_p, est_los = (simulate_run(spec, r).current_estimate for r in (p, los))
    assert est_p is not est_los
    np.testing.assert_array_equal(est_p.bias_mps, est_los.bias_mps)
    for t in (0.0, 12.3, 40.0):
        np.testing.assert_array_equal(est_p.velocity(np.zeros(3), t),
                                      est_los.velocity(np.zeros(3), t))
    # the drawn model: only the listed parameters move, within +-3 sigma; B is untouched
    veh = perturbed_vehicle(spec.vehicle, u.model, spec.seed, p.disturbance_key)
    nominal = spec.vehicle
    for name, sigma in (("X_u", 0.1), ("Z_w", 0.2), ("M_q", 0.2)):
        assert abs(getattr(veh, name) / getattr(nominal, name) - 1.0) <= 3 * sigma + 1e-12
    assert veh.B == nominal.B and veh.as_dict().keys() == nominal.as_dict().keys()


def test_throughput_reports_rates(reference):
    spec = load_spec(write_spec(Path(reference[0]).parent, "tiny.yaml", samples=1,
                                uncertainty=None, currents=[[0, 0]]))
    out = throughput(spec, jobs=(1, 2), dask=False, repeats=2)
    assert out["runs"] == 2 and out["repeats"] == 2 and out["identical_results"]
    assert out["pool_1_runs_per_s"] > 0 and out["pool_2_runs_per_s"] > 0
    assert 0 < out["parallel_efficiency"]


# ---------------------------------------------------------------------- bad input
BAD_SPECS = {
    "unknown top key": {"sample": 3},
    "unknown nested key": {"uncertainty": {"position": {"noise_m": 0.3, "tau": 30}}},
    "unknown model parameter": {"uncertainty": {"model": {"X_uu": 0.1}}},
    "unknown uncertainty": {"uncertainty": {"wind": {}}},
    "zero samples": {"samples": 0},
    "negative samples": {"samples": -2},
    "missing mission file": {"missions": ["short.yaml", "nowhere.yaml"]},
    "non-numeric sigma": {"uncertainty": {"current_estimate": {"bias_mps": "0.02"}}},
    "negative sigma": {"uncertainty": {"position": {"noise_m": -0.3, "time_constant_s": 3}}},
    "negative model sigma": {"uncertainty": {"model": {"Z_w": -0.1}}},
    "model sigma too large": {"uncertainty": {"model": {"Z_w": 0.5}}},
    "noise without time constant": {"uncertainty": {"current_estimate": {"noise_mps": 0.01}}},
    "unknown method": {"methods": ["proposed", "pid"]},
    "current not a pair": {"currents": [[0.1]]},
    "current too fast": {"currents": [[5.0, 0.0]]},
    "negative seed": {"seed": -1},
}


@pytest.mark.parametrize("overrides", BAD_SPECS.values(), ids=BAD_SPECS.keys())
def test_bad_spec_is_one_error_line_and_writes_nothing(tmp_path, capsys, overrides):
    spec = write_spec(tmp_path, **overrides)
    out = tmp_path / "out"
    assert sweep(spec, out, "--jobs", "1") == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert not out.exists()


def test_unreachable_dask_is_one_error_line_and_writes_nothing(tmp_path, capsys):
    spec = write_spec(tmp_path)
    out = tmp_path / "out"
    assert sweep(spec, out, "--dask", "tcp://127.0.0.1:1") == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --dask: ") and "tcp://127.0.0.1:1" in err
    assert err.count("\n") == 1 and not out.exists()


@pytest.mark.parametrize("jobs", ["0", "two"])
def test_bad_jobs(tmp_path, capsys, jobs):
    assert sweep(write_spec(tmp_path), tmp_path / "out", "--jobs", jobs) == 2
    assert capsys.readouterr().err.startswith("error: --jobs")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parents[1] / "studies")
                                        .glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_study_specs_are_valid(path):
    spec = load_spec(path)
    assert spec.n_runs >= 12
    if path.name == "paper_sensors.yaml":  # issue 16: every method, >= 20 paired samples
        assert spec.samples >= 20 and spec.uncertainty.sensors is not None
        assert {m.entry for m in spec.missions} == {"lawnmower", "inspection"}
    elif path.name.startswith("paper_"):
        assert spec.n_runs == 1000 and spec.samples == 50 and spec.uncertainty.active
        assert {m.entry for m in spec.missions} == {"lawnmower", "inspection"}


def test_sweep_figures_label_their_axes_and_name_the_uncertainty(reference):
    """The cases and savings figures have an x-axis label and say what was varied."""
    from auvpf.studies.report import case_table, cases_figure, paired_savings, savings_figure

    spec_path, df = reference
    spec = load_spec(spec_path)
    figures = [cases_figure(case_table(df), "short", spec),
               savings_figure(paired_savings(df), "short", spec)]
    for fig in figures:
        for ax in fig.axes:
            assert ax.get_xlabel().startswith("current")
        titles = [ax.get_title() for ax in fig.axes]
        titles.append(fig._suptitle.get_text() if fig._suptitle is not None else "")
        text = "\n".join(titles)
        for name in ("current estimate", "position", "model"):
            assert name in text, text
