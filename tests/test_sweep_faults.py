"""Thruster faults at a time in a sweep spec (``faults: [{thruster: NAME, at_s: T}]``).

* Every bad entry is one ``error: SPEC: faults...`` line, exit 2, nothing written; a thruster
  that is not in the spec's vehicle names the vehicle's thrusters (and the closest one).
* Every run of the sweep flies with the faults, as :func:`auvpf.simulation.simulate` with
  ``faults=`` flies it: DROP-Sphere without ``port`` from 5 s on ends ``uncontrollable``
  (counted as not completed); the BlueROV2 Heavy without a vectored thruster still completes.
* The faults are part of the spec hash (a changed list is refused on resume) and of the run
  keys; a spec without them keeps its keys and its results (``faults: []`` is none).
"""

from __future__ import annotations

import dataclasses
import json
from importlib import resources

import pandas as pd
import pytest
import yaml

from auvpf import cli
from auvpf.controllers import ControllerSettings, make_controller
from auvpf.currents import ConstantCurrent
from auvpf.inputs import InputError
from auvpf.metrics import summarize
from auvpf.simulation import Fault, SimulationSettings, simulate
from auvpf.studies.spec import KEY_VERSION, digest, load_spec
from auvpf.vehicle import SHIPPED_VEHICLES, load_vehicle, shipped_vehicle

MISSION = {"name": "short", "waypoints": [[0, 0, 0], [12, 0, 1], [12, 10, 2]]}
CURRENT = [0.0417, 0.0963]
HEAVY_FILE = str(resources.files("auvpf").joinpath("data", SHIPPED_VEHICLES["bluerov2_heavy"]))


def _spec(folder, name: str = "spec.yaml", **extra):
    (folder / "short.yaml").write_text(yaml.safe_dump(MISSION))
    spec = folder / name
    spec.write_text(yaml.safe_dump({"missions": ["short.yaml"], "methods": ["proposed", "los"],
                                    "currents": [CURRENT], "max_time_s": 200, **extra}))
    return spec


def _sweep(spec, out, *extra) -> int:
    return cli.main(["sweep", str(spec), "--out", str(out), "--jobs", "1", *extra])


def _api_row(spec_path, method: str, faults=()):
    """The run as the API flies it: the spec's vehicle, mission and current, ``faults``."""
    spec = load_spec(spec_path)
    mission = spec.missions[0].mission
    controller = make_controller(method, spec.vehicle,
                                 ControllerSettings().for_mission(mission))
    return summarize(simulate(spec.vehicle, mission, controller, ConstantCurrent(*CURRENT),
                              settings=SimulationSettings(max_time_s=spec.max_time_s),
                              faults=list(faults)))


DROP_NAMES = "port, starboard, vertical_aft, vertical_fore"


@pytest.mark.parametrize(("faults", "field", "words"), [
    ("port", "faults", "expected a list of {thruster: NAME, at_s: T}, got the string 'port'"),
    ({"thruster": "port", "at_s": 5}, "faults", "expected a list"),
    (["port"], "faults[0]", "expected a mapping {thruster: NAME, at_s: T}, got the string"),
    ([{"thruster": "prot", "at_s": 5}], "faults[0].thruster",
     f"the string 'prot' is not a thruster of DROP-Sphere (did you mean 'port'?); its "
     f"thrusters: {DROP_NAMES}"),
    ([{"thruster": 3, "at_s": 5}], "faults[0].thruster",
     f"3 is not a thruster of DROP-Sphere; its thrusters: {DROP_NAMES}"),
    ([{"at_s": 5}], "faults[0].thruster",
     f"missing; expected a thruster of DROP-Sphere ({DROP_NAMES})"),
    ([{"thruster": "port"}], "faults[0].at_s", "missing; expected the time of the fault"),
    ([{"thruster": "port", "at": 5}], "faults[0].at",
     "unknown key 'faults[0].at' (did you mean 'faults[0].at_s'?)"),
    ([{"thruster": "port", "at_s": -1}], "faults[0].at_s", "expected a time >= 0 s, got -1.0"),
    ([{"thruster": "port", "at_s": float("nan")}], "faults[0].at_s",
     "expected a finite number, got nan"),
    ([{"thruster": "port", "at_s": float("inf")}], "faults[0].at_s", "expected a finite number"),
    ([{"thruster": "port", "at_s": "5"}], "faults[0].at_s", "expected a number, got the string"),
    ([{"thruster": "port", "at_s": True}], "faults[0].at_s", "expected a number, got True"),
    ([{"thruster": "port", "at_s": 5}, {"thruster": "port", "at_s": 9}], "faults[1].thruster",
     "'port' fails twice; list each thruster once"),
])
def test_a_bad_fault_is_one_line_and_nothing_written(tmp_path, capsys, faults, field, words):
    spec = _spec(tmp_path, faults=faults)
    out = tmp_path / "out"
    assert _sweep(spec, out) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"error: {spec}: {field}: "), lines[0]
    assert words in lines[0], lines[0]
    assert captured.out == "" and not out.exists()


def test_the_thrusters_named_are_the_spec_vehicles(tmp_path, capsys):
    heavy = shipped_vehicle("bluerov2_heavy")
    spec = _spec(tmp_path, vehicle=HEAVY_FILE, faults=[{"thruster": "port", "at_s": 5}])
    assert _sweep(spec, tmp_path / "out") == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith(f"error: {spec}: faults[0].thruster: the string 'port' is not a "
                           f"thruster of BlueROV2 Heavy"), line
    assert line.endswith("its thrusters: " + ", ".join(t.name for t in heavy.thrusters))
    # one that the vehicle file has failed already cannot fail again
    text = open(HEAVY_FILE, encoding="utf-8").read()
    (tmp_path / "lame.yaml").write_text(text + "\nfailed_thrusters: [h_front_port]\n")
    assert load_vehicle(tmp_path / "lame.yaml").failed_thrusters == ("h_front_port",)
    spec = _spec(tmp_path, vehicle="lame.yaml",
                 faults=[{"thruster": "h_front_port", "at_s": 5}])
    assert _sweep(spec, tmp_path / "out") == 2
    line = capsys.readouterr().err.strip()
    assert line == (f"error: {spec}: faults[0].thruster: 'h_front_port' has failed already "
                    f"(the vehicle's failed_thrusters)")
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def drop_port(tmp_path_factory):
    """DROP-Sphere with ``port`` failed at 5 s: a sweep of two runs into ``out``."""
    folder = tmp_path_factory.mktemp("drop_port")
    spec = _spec(folder, faults=[{"thruster": "port", "at_s": 5.0}])
    assert _sweep(spec, folder / "out") == 0  # incomplete runs: exit 0, as every sweep
    return spec, folder / "out"


def test_drop_sphere_without_port_ends_uncontrollable(drop_port):
    spec, out = drop_port
    df = pd.read_parquet(out / "results.parquet")
    assert list(df["method"]) == ["proposed", "los"]
    assert list(df["termination"]) == ["uncontrollable"] * 2
    assert not df["completed"].any() and df["travel_time_s"].isna().all()
    for _, row in df.iterrows():  # the run of the API with the same fault, to the bit
        api = _api_row(spec, row["method"], [Fault("port", 5.0)])
        assert api["termination"] == "uncontrollable"
        assert (row["steps"], row["energy_J"]) == (api["steps"], api["energy_J"])
        assert row["steps"] * ControllerSettings().mpc.dt == pytest.approx(5.0, abs=0.15)
    summary = (out / "summary.md").read_text()
    assert "- completed: 0 of 2" in summary
    assert "- thruster fault in every run: port at 5 s" in summary
    assert "| 0/1 (0 %) |" in summary


def test_the_faults_are_recorded_and_a_changed_list_is_refused(drop_port, capsys):
    spec, out = drop_port
    stored = json.loads((out / "spec.json").read_text())
    assert stored["spec"]["faults"] == [{"thruster": "port", "at_s": 5.0}]
    assert stored["spec_hash"] == load_spec(spec).spec_hash
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    capsys.readouterr()
    assert _sweep(spec, out) == 0 and "nothing to do" in capsys.readouterr().out
    for changed in ([{"thruster": "port", "at_s": 6.0}], [{"thruster": "starboard", "at_s": 5}],
                    None):
        other = _spec(spec.parent, "other.yaml",
                      **({} if changed is None else {"faults": changed}))
        assert load_spec(other).spec_hash != stored["spec_hash"]
        assert _sweep(other, out) == 2
        captured = capsys.readouterr()
        lines = captured.err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: --out: "), captured.err
        assert "holds the results of another spec" in lines[0]
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before  # nothing touched


def test_a_spec_without_faults_keeps_its_keys_and_results(tmp_path, capsys):
    """The run keys and the spec hash of a spec without faults are those of the layout
    before faults (rebuilt here from the parts), ``faults: []`` is the same spec, and the
    rows are the API's runs without faults."""
    plain = _spec(tmp_path, "plain.yaml", max_time_s=3)
    empty = _spec(tmp_path, "empty.yaml", max_time_s=3, faults=[])
    spec = load_spec(plain)
    mission = spec.missions[0]
    old_identity = {
        "key_version": KEY_VERSION, "missions": [mission.identity()],
        "methods": ["proposed", "los"], "currents": [spec.currents[0].identity()],
        "vehicle": spec.vehicle.as_dict(), "samples": 1, "seed": 0,
        "uncertainty": spec.uncertainty.identity(),
        "simulation_settings": dataclasses.asdict(spec.simulation_settings()),
        "controller_settings": [spec.controller_settings(mission.mission).identity()]}
    assert spec.spec_hash == digest(old_identity)
    disturbance = digest({
        "key_version": KEY_VERSION, "mission": mission.identity(),
        "current": spec.currents[0].identity(), "vehicle": spec.vehicle.as_dict(),
        "uncertainty": spec.uncertainty.identity(), "sample": 0, "seed": 0,
        "simulation_settings": old_identity["simulation_settings"],
        "controller_settings": old_identity["controller_settings"][0]})
    assert [r.key for r in spec.runs()] == [digest({"disturbance": disturbance, "method": m})
                                            for m in ("proposed", "los")]
    assert load_spec(empty).spec_hash == spec.spec_hash
    faulted = load_spec(_spec(tmp_path, "faulted.yaml", max_time_s=3,
                              faults=[{"thruster": "port", "at_s": 50}]))
    assert faulted.spec_hash != spec.spec_hash
    assert not {r.key for r in faulted.runs()} & {r.key for r in spec.runs()}
    assert not {r.disturbance_key for r in faulted.runs()} & \
        {r.disturbance_key for r in spec.runs()}
    assert _sweep(plain, tmp_path / "plain") == 0
    assert _sweep(empty, tmp_path / "empty") == 0
    capsys.readouterr()
    assert (tmp_path / "plain" / "results.parquet").read_bytes() == \
        (tmp_path / "empty" / "results.parquet").read_bytes()
    df = pd.read_parquet(tmp_path / "plain" / "results.parquet")
    for _, row in df.iterrows():
        api = _api_row(plain, row["method"])
        assert (row["steps"], row["energy_J"], row["energy_surge_J"]) == \
            (api["steps"], api["energy_J"], api["energy_by_dof_J"]["surge"])
    assert "fault" not in (tmp_path / "plain" / "summary.md").read_text()
    assert "faults" not in json.loads((tmp_path / "plain" / "spec.json").read_text())["spec"]


@pytest.mark.slow
def test_bluerov2_heavy_without_a_vectored_thruster_completes(tmp_path, capsys):
    faulted = _spec(tmp_path, "faulted.yaml", vehicle=HEAVY_FILE,
                    faults=[{"thruster": "h_front_port", "at_s": 20}])
    intact = _spec(tmp_path, "intact.yaml", vehicle=HEAVY_FILE)
    assert _sweep(faulted, tmp_path / "faulted") == 0
    assert _sweep(intact, tmp_path / "intact") == 0
    capsys.readouterr()
    df = pd.read_parquet(tmp_path / "faulted" / "results.parquet")
    ref = pd.read_parquet(tmp_path / "intact" / "results.parquet")
    assert df["completed"].all() and list(df["termination"]) == ["completed"] * 2
    assert ref["completed"].all()
    # a layout of its own: no split by DOF, the energy by thruster's sum instead
    assert df["energy_surge_J"].isna().all() and ref["energy_surge_J"].isna().all()
    for (_, row), (_, base) in zip(df.iterrows(), ref.iterrows(), strict=True):
        api = _api_row(faulted, row["method"], [Fault("h_front_port", 20.0)])
        assert (row["steps"], row["energy_J"]) == (api["steps"], api["energy_J"])
        assert row["energy_J"] != base["energy_J"]  # the fault made a difference
    assert "- thruster fault in every run: h_front_port at 20 s" in \
        (tmp_path / "faulted" / "summary.md").read_text()
    assert "- completed: 2 of 2" in (tmp_path / "faulted" / "summary.md").read_text()


def test_the_spec_hash_covers_the_layout_and_the_guidance(tmp_path):
    """Two vehicles that differ only in a thruster (or only in ``guidance:``) are two specs;
    DROP-Sphere's vehicle identity is its parameters alone, as before layouts."""
    heavy = yaml.safe_load(open(HEAVY_FILE).read())
    moved = json.loads(json.dumps(heavy))
    moved["thrusters"][0]["position_m"][0] += 0.01
    untuned = {k: v for k, v in heavy.items() if k != "guidance"}
    hashes = []
    for i, data in enumerate((heavy, moved, untuned)):
        (tmp_path / f"v{i}.yaml").write_text(yaml.safe_dump(data))
        hashes.append(load_spec(_spec(tmp_path, f"s{i}.yaml", vehicle=f"v{i}.yaml")).spec_hash)
    assert len(set(hashes)) == 3
    drop = load_spec(_spec(tmp_path, "d.yaml"))
    assert drop.vehicle.identity() == drop.vehicle.as_dict()


def test_a_spec_names_a_shipped_vehicle(tmp_path):
    """``vehicle: bluerov2_heavy`` is the shipped vehicle, as ``--vehicle NAME``; a name that is
    neither shipped nor a file is one line naming it."""
    spec = load_spec(_spec(tmp_path, vehicle="bluerov2_heavy",
                           faults=[{"thruster": "h_front_port", "at_s": 5}]))
    assert spec.vehicle == shipped_vehicle("bluerov2_heavy")
    assert spec.vehicle.identity() == load_vehicle(HEAVY_FILE).identity()
    with pytest.raises(InputError) as err:
        load_spec(_spec(tmp_path, "bad.yaml", vehicle="bluerov3"))
    assert err.value.field == "vehicle" and "shipped: drop_sphere, bluerov2_heavy" in str(err.value)
