"""Sensor models and suites (auvpf.sensors), and ``auvpf run --sensors`` end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from auvpf import cli
from auvpf.fossen import Rzyx
from auvpf.inputs import InputError
from auvpf.navigation import NAV_DTYPE, nav_record
from auvpf.sensors import (
    BUILTIN_SUITES,
    NOISE_COLUMNS,
    load_sensor_suite,
    sense,
    suite_from_mapping,
)


# ---------------------------------------------------------------------- suites
def test_builtin_suites_load():
    assert BUILTIN_SUITES == ("perfect", "typical")
    perfect, typical = (load_sensor_suite(name) for name in BUILTIN_SUITES)
    assert perfect.is_perfect and not typical.is_perfect
    assert typical.fixes is not None and typical.fixes.interval_s == 10.0
    assert typical.dvl.bottom_track.max_altitude_m == 75.0
    json.dumps(typical.identity())  # JSON-able (part of a sweep's run key)


def test_typical_suite_names_its_sources():
    """The typical file says where its numbers come from (device by device) and which are
    assumptions."""
    from auvpf.sensors import builtin_suite_path

    text = open(builtin_suite_path("typical"), encoding="utf-8").read()
    for device in ("Nortek DVL1000", "Xsens MTi-300", "Paroscientific", "USBL"):
        assert device in text, device
    assert text.count("assumption") >= 5


@pytest.mark.parametrize(("data", "field", "words"), [
    ({"dvl": {"rate": 8}}, "dvl.rate", "did you mean 'dvl.rate_hz'"),
    ({"dvl": {"bottom_track": {"noise_mps": -0.1}}}, "dvl.bottom_track.noise_mps", ">= 0"),
    ({"dvl": {"rate_hz": 0}}, "dvl.rate_hz", "> 0"),
    ({"dvl": {"bottom_track": {"dropout_probability": 1.0}}},
     "dvl.bottom_track.dropout_probability", "below 1"),
    ({"dvl": {"bottom_track": {"min_altitude_m": 10, "max_altitude_m": 5}}},
     "dvl.bottom_track.min_altitude_m", "above max_altitude_m"),
    ({"ahrs": {"angle_noise_deg": "0.2"}}, "ahrs.angle_noise_deg", "expected a number"),
    ({"fixes": {"transceiver_m": [0, 0]}}, "fixes.transceiver_m", "[north, east, down]"),
    ({"fixes": {"interval_s": math.inf}}, "fixes.interval_s", "finite"),
    ({"filter": {"acceleration_psd": 0}}, "filter.acceleration_psd", "> 0"),
    ({"depth": [1, 2]}, "depth", "expected a mapping"),
    ({"sonar": {}}, "sonar", "unknown key"),
])
def test_bad_suite_names_the_field(data, field, words):
    with pytest.raises(InputError) as info:
        suite_from_mapping(data, "s.yaml")
    assert info.value.source == "s.yaml" and info.value.field == field
    assert words in info.value.message


def test_unknown_suite_name():
    with pytest.raises(InputError, match="neither a built-in sensor suite"):
        load_sensor_suite("nosuch", "--sensors")


# ---------------------------------------------------------------------- the models
def _sample(suite, x, current, steps=4000, seed=1, bias=0.0):
    cfg = nav_record(suite, np.zeros(3))[0]
    rng = np.random.default_rng(seed)
    out, valid = np.zeros(len(NOISE_COLUMNS)), np.zeros(5, dtype=np.bool_)
    due = np.ones(4, dtype=np.bool_)
    rows, flags = [], []
    for _ in range(steps):
        sense(cfg, x, current, bias, rng.standard_normal(len(NOISE_COLUMNS)), rng.random(1),
              due, out, valid)
        rows.append(out.copy())
        flags.append(valid.copy())
    return np.array(rows), np.array(flags)


def _state():
    x = np.zeros(12)
    x[0:3] = [10.0, -4.0, 6.0]
    x[3:6] = [0.05, -0.1, 1.2]
    x[6:9] = [0.6, 0.05, -0.02]
    x[9:12] = [0.01, 0.0, -0.02]
    return x


def test_bottom_track_is_the_velocity_over_ground_in_body_with_its_noise():
    suite = load_sensor_suite("typical")
    x, c = _state(), np.array([0.1, -0.05, 0.0])
    rows, flags = _sample(suite, x, c)
    R = Rzyx(*x[3:6])
    expected = x[6:9] + R.T @ c
    bt = rows[flags[:, 0], 0:3]
    assert 0.95 < len(bt) / len(rows) < 0.995  # 2 % dropouts
    np.testing.assert_allclose(bt.mean(axis=0), expected, atol=4 * 0.003 / math.sqrt(len(bt)))
    np.testing.assert_allclose(bt.std(axis=0), 0.003, rtol=0.1)
    wt = rows[flags[:, 1], 3:6]
    np.testing.assert_allclose(wt.mean(axis=0), x[6:9], atol=4 * 0.01 / math.sqrt(len(wt)))


def test_ahrs_heading_bias_and_rate_noise():
    suite = load_sensor_suite("typical")
    x = _state()
    rows, _ = _sample(suite, x, np.zeros(3), bias=0.02)
    assert rows[:, 8].mean() == pytest.approx(x[5] + 0.02, abs=3e-4)
    assert rows[:, 6].std() == pytest.approx(math.radians(0.2), rel=0.1)
    # the gyro's noise density over the Nyquist band of 100 Hz
    assert rows[:, 9].std() == pytest.approx(math.radians(0.007) * math.sqrt(50.0), rel=0.1)


def test_no_bottom_lock_above_the_dvl_range():
    suite = load_sensor_suite("typical")
    x = _state()
    x[2] = 1.0  # 49 m above a 50 m seabed: in range
    _, flags = _sample(suite, x, np.zeros(3), steps=200)
    assert flags[:, 0].any()
    deep = suite_from_mapping({**_typical_data(), "seabed_depth_m": 200.0}, "t")
    _, flags = _sample(deep, x, np.zeros(3), steps=200)
    assert not flags[:, 0].any() and flags[:, 1].all()  # water track still there


def _typical_data():
    import yaml

    from auvpf.sensors import builtin_suite_path

    return yaml.safe_load(open(builtin_suite_path("typical"), encoding="utf-8"))


def test_fix_noise_grows_with_range():
    suite = load_sensor_suite("typical")
    near, far = _state(), _state()
    near[0:3] = [1.0, 0.0, 0.0]
    far[0:3] = [100.0, 0.0, 0.0]
    sig = []
    for x in (near, far):
        rows, flags = _sample(suite, x, np.zeros(3), steps=3000)
        sig.append(rows[flags[:, 4], 13].std())
    assert sig[0] == pytest.approx(0.5 + 0.035 * 1.0, rel=0.1)
    assert sig[1] == pytest.approx(0.5 + 0.035 * 100.0, rel=0.1)


def test_record_has_every_field():
    rec = nav_record(load_sensor_suite("typical"), np.zeros(3))
    assert rec.dtype == NAV_DTYPE and np.all(np.isfinite(rec[0]["fix_x_m"]))


# ---------------------------------------------------------------------- the command line
@pytest.fixture
def mission_file(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("name: tiny\nwaypoints:\n  - [0, 0, 0]\n  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    return path


def _run(args, capsys):
    rc = cli.main(["run", *args])
    return rc, capsys.readouterr()


def test_sensors_perfect_is_the_run_without_sensors(tmp_path, mission_file, capsys):
    summaries = []
    for extra in ([], ["--sensors", "perfect"]):
        out = tmp_path / f"out{len(extra)}"
        rc, cap = _run(["--mission", str(mission_file), "--method", "proposed", "--current",
                        "0.03,0.02", "--out", str(out), "--max-time", "60", "--no-figures",
                        *extra], capsys)
        assert rc == 0, cap.err
        summaries.append((json.loads((out / "summary.json").read_text()),
                          (out / "trajectory.csv").read_bytes()))
    assert summaries[0] == summaries[1]
    assert "navigation_error_rms_m" not in summaries[0][0]


def test_filter_run_reports_the_navigation_errors(tmp_path, mission_file, capsys):
    out = tmp_path / "f"
    rc, cap = _run(["--mission", str(mission_file), "--method", "los", "--current", "0.05,0",
                    "--sensors", "typical", "--current-knowledge", "filter", "--out", str(out),
                    "--max-time", "80", "--no-figures"], capsys)
    assert rc in (0, 3), cap.err
    summary = json.loads((out / "summary.json").read_text())
    for key in ("navigation_error_rms_m", "navigation_error_max_m",
                "current_estimate_error_rms_mps"):
        assert isinstance(summary[key], float) and summary[key] >= 0.0, key
    assert summary["navigation_error_max_m"] >= summary["navigation_error_rms_m"] > 0.0
    assert summary["sensors"]["sensors"] == "typical"


def test_bad_sensor_file_is_one_error_line_exit_2(tmp_path, mission_file, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("dvl:\n  bottom_track:\n    noise_mps: -1\n")
    out = tmp_path / "never"
    rc, cap = _run(["--mission", str(mission_file), "--method", "los", "--sensors", str(bad),
                    "--out", str(out)], capsys)
    assert rc == 2
    assert cap.err == (f"error: {bad}: dvl.bottom_track.noise_mps: expected a standard "
                       f"deviation (m/s) >= 0, got -1\n")
    assert not out.exists()


@pytest.mark.parametrize("text", ["dvl: [", "dvl: {rate_hz: 8, rate_hz: 9}\n", "\x00"])
def test_malformed_sensor_file_exit_2(tmp_path, mission_file, capsys, text):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    rc, cap = _run(["--mission", str(mission_file), "--method", "los", "--sensors", str(bad),
                    "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and cap.err.startswith(f"error: {bad}") and cap.err.count("\n") == 1


def test_forecast_filter_needs_a_current_field(tmp_path, mission_file, capsys):
    rc, cap = _run(["--mission", str(mission_file), "--method", "los",
                    "--current-knowledge", "forecast+filter", "--out", str(tmp_path / "o")],
                   capsys)
    assert rc == 2 and "forecast+filter needs --current-field" in cap.err


def test_diverging_filter_exit_3(tmp_path, mission_file, capsys):
    wild = tmp_path / "wild.yaml"
    wild.write_text("dvl: {bottom_track: {noise_mps: 0.01}, water_track: {noise_mps: 0.01}}\n"
                    "ahrs: {}\nfilter: {acceleration_psd: 1.0e+300}\n")
    out = tmp_path / "d"
    rc, cap = _run(["--mission", str(mission_file), "--method", "los", "--sensors", str(wild),
                    "--current-knowledge", "filter", "--out", str(out), "--max-time", "20",
                    "--no-figures"],
                   capsys)
    assert rc == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["termination"] == "navigation_diverged" and summary["completed"] is False
    assert "navigation filter diverged" in cap.err


# ---------------------------------------------------------------------- sweep specs
def _spec(tmp_path, mission_file, uncertainty, **extra):
    from auvpf.studies.spec import spec_from_mapping

    data = {"missions": [str(mission_file)], "methods": ["proposed", "los"], "samples": 2,
            "max_time_s": 15, "uncertainty": uncertainty, **extra}
    return spec_from_mapping(data, str(tmp_path / "spec.yaml"), base_dir=tmp_path)


def test_spec_with_sensors_runs_the_filter(tmp_path, mission_file):
    from auvpf.studies.runs import simulate_run

    spec = _spec(tmp_path, mission_file, {"sensors": "typical"})
    assert spec.simulation_settings().current_knowledge == "filter"
    assert spec.identity()["uncertainty"]["sensors"]["name"] == "typical"
    runs = spec.runs()
    a, b = (simulate_run(spec, r) for r in runs[:2])  # proposed, samples 0 and 1
    assert a.navigation is not None and b.navigation is not None
    assert not np.array_equal(a.navigation["x_hat"][:50], b.navigation["x_hat"][:50])
    again = simulate_run(spec, runs[0])
    np.testing.assert_array_equal(a.navigation["x_hat"], again.navigation["x_hat"])
    # the LOS run of sample 0 sees the same sensor noise: the same initial estimate
    los = simulate_run(spec, next(r for r in runs if r.method == "los" and r.sample == 0))
    assert los.navigation["x_hat"][0] == a.navigation["x_hat"][0]
    plain = _spec(tmp_path, mission_file, None)
    assert plain.spec_hash != spec.spec_hash


def test_spec_sensor_file_is_hashed_and_relative(tmp_path, mission_file):
    (tmp_path / "mine.yaml").write_text("dvl: {bottom_track: {}, water_track: {}}\nahrs: {}\n")
    spec = _spec(tmp_path, mission_file, {"sensors": "mine.yaml"})
    assert "mine.yaml" in [f.label for f in spec.input_files]
    assert spec.uncertainty.sensors.name == "mine"


@pytest.mark.parametrize(("uncertainty", "field", "words"), [
    ({"sensors": "typical", "position": {"noise_m": 0.3, "time_constant_s": 30}},
     "uncertainty.position", "not with uncertainty.sensors"),
    ({"sensors": "nosuch.yaml"}, "uncertainty.sensors", "neither a built-in sensor suite"),
    ({"sensors": 3}, "uncertainty.sensors", "expected a sensor suite"),
])
def test_spec_bad_sensors(tmp_path, mission_file, uncertainty, field, words):
    with pytest.raises(InputError) as info:
        _spec(tmp_path, mission_file, uncertainty)
    assert info.value.field == field and words in info.value.message


def test_paper_sensors_spec_loads():
    from pathlib import Path

    from auvpf.methods import METHODS
    from auvpf.studies.spec import load_spec

    path = Path(__file__).resolve().parent.parent / "studies" / "paper_sensors.yaml"
    spec = load_spec(path)
    assert spec.methods == METHODS and spec.samples >= 20
    assert len(spec.missions) * len(spec.currents) == 10
    assert spec.uncertainty.sensors.name == "typical"
