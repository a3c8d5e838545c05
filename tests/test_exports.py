"""Trajectory exports (auvpf.exports): MCAP read back with the ``mcap`` reader, CF NetCDF read
back with xarray, and ``auvpf run --formats``.

The writers are tested on a synthetic log (no simulation); one CLI test runs a tiny mission.
The protobuf messages are decoded with the schema stored in the MCAP file itself (a
``FileDescriptorSet``), by a wire-format reader below, so the test needs no protobuf package.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os

import numpy as np
import pandas as pd
import pytest

from auvpf import cli, exports
from auvpf.currents import ConstantCurrent
from auvpf.currents.grid import TangentPlane
from auvpf.fossen import Rzyx
from auvpf.inputs import InputError
from auvpf.io import OutputSet
from auvpf.missions import make_mission
from auvpf.runlog import LOG_COLUMNS, LOG_CSV_NAMES, LOG_DTYPE
from auvpf.simulation import SimulationResult
from auvpf.vehicle import default_vehicle

mcap_reader = pytest.importorskip("mcap.reader")
pytest.importorskip("foxglove")
xr = pytest.importorskip("xarray")

ORIGIN = (43.2951, 5.3740)


def fake_result(origin=ORIGIN, current=None, n: int = 57) -> SimulationResult:
    """A run with every log column varied (angles, thrusts, current), no simulation."""
    mission = make_mission([[0.0, 0.0, 0.0], [20.0, 0.0, 6.0], [20.0, 10.0, 3.0]],
                           name="synthetic")
    if origin is not None:
        mission = dataclasses.replace(mission, origin=origin)
    rng = np.random.default_rng(7)
    log = np.zeros(n, dtype=LOG_DTYPE)
    for c in LOG_COLUMNS:
        if c not in ("target", "feasible"):
            log[c] = rng.uniform(-1.0, 1.0, n)
    log["t"] = 0.1 * np.arange(n)
    log["x"], log["y"], log["z"] = np.linspace(0, 20, n), np.linspace(0, 10, n), 3.0
    log["psi"] = np.linspace(-3.0, 3.0, n)
    log["target"] = np.minimum(1 + np.arange(n) // 30, 2)
    log["feasible"] = np.arange(n) % 5 != 0
    current = ConstantCurrent(0.05, -0.02) if current is None else current
    return SimulationResult(
        log=log, mission=mission, vehicle=default_vehicle(), method="proposed",
        current=current, current_estimate=current, completed=True, waypoints_reached=2,
        missed_waypoints=0, travel_time_s=float(log["t"][-1]), termination="completed",
        solver_fallbacks=0, infeasible_setpoints=0, dt=0.1)


def write_all(tmp_path, result, formats=("csv", "mcap", "netcdf")):
    out_dir = tmp_path / "run"
    with OutputSet(out_dir) as out:
        exports.write_formats(out, result, formats)
    return out_dir


# ---------------------------------------------------------------------- protobuf reader
def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = value = 0
    while True:
        b = buf[i]
        value |= (b & 0x7F) << shift
        i += 1
        if not b & 0x80:
            return value, i
        shift += 7


def _fields(buf: bytes) -> dict[int, list]:
    """Protobuf wire format: field number -> raw values (int, 8- or 4-byte bytes, bytes)."""
    out: dict[int, list] = {}
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(buf, i)
        elif wire == 1:
            value, i = buf[i:i + 8], i + 8
        elif wire == 2:
            size, i = _varint(buf, i)
            value, i = buf[i:i + size], i + size
        elif wire == 5:
            value, i = buf[i:i + 4], i + 4
        else:
            raise ValueError(f"wire type {wire}")
        out.setdefault(number, []).append(value)
    return out


def _descriptors(schema_data: bytes) -> dict[str, dict[str, tuple[int, int, str]]]:
    """Message name -> {field name: (number, type, type name)} of a FileDescriptorSet."""
    messages = {}
    for file in _fields(schema_data).get(1, []):
        f = _fields(file)
        package = f.get(2, [b""])[0].decode()
        for msg in f.get(4, []):
            m = _fields(msg)
            fields = {}
            for fd in m.get(2, []):
                d = _fields(fd)
                fields[d[1][0].decode()] = (d[3][0], d[5][0], d.get(6, [b""])[0].decode())
            messages[f".{package}.{m[1][0].decode()}"] = fields
    return messages


def decode(data: bytes, name: str, types) -> dict:
    """A protobuf message as a dict, fields named by the schema (proto3 defaults filled)."""
    raw = _fields(data)
    out = {}
    for field, (number, kind, type_name) in types[name].items():
        values = raw.get(number)
        if kind == 11:  # a message
            out[field] = decode(values[0], type_name, types) if values else None
        elif kind == 9:  # a string
            out[field] = values[0].decode() if values else ""
        elif kind == 1:  # a double
            out[field] = float(np.frombuffer(values[0], "<f8")[0]) if values else 0.0
        else:
            out[field] = values[0] if values else 0
    return out


# ---------------------------------------------------------------------- MCAP
def read_mcap(path):
    with open(path, "rb") as fh:
        data = fh.read()
    reader = mcap_reader.make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    messages = {}
    for schema, channel, message in reader.iter_messages():
        messages.setdefault(channel.topic, []).append((schema, message))
    metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return summary, messages, metadata


def test_mcap_channels_schemas_and_counts(tmp_path):
    result = fake_result()
    summary, messages, metadata = read_mcap(write_all(tmp_path, result) / "trajectory.mcap")
    topics = {c.topic: (summary.schemas[c.schema_id].name, c.message_encoding)
              for c in summary.channels.values()}
    assert topics == {
        "/tf": ("foxglove.FrameTransform", "protobuf"),
        "/vehicle/pose": ("foxglove.PoseInFrame", "protobuf"),
        "/mission/scene": ("foxglove.SceneUpdate", "protobuf"),
        "/vehicle/state": ("auvpf.VehicleState", "json"),
        "/control/setpoints": ("auvpf.Setpoints", "json"),
        "/control/thrusts": ("auvpf.Thrusts", "json"),
        "/environment/current": ("auvpf.Current", "json"),
    }
    counts = {summary.channels[k].topic: v
              for k, v in summary.statistics.channel_message_counts.items()}
    n = len(result.log)
    assert counts == {t: (1 if t == "/mission/scene" else n) for t in topics}
    assert {t: len(v) for t, v in messages.items()} == counts
    assert metadata["auvpf"]["method"] == "proposed"
    assert "no date" in metadata["auvpf"]["time_origin"]


def test_mcap_pose_equals_the_csv_row(tmp_path):
    result = fake_result()
    folder = write_all(tmp_path, result)
    csv = pd.read_csv(folder / "trajectory.csv")
    _, messages, _ = read_mcap(folder / "trajectory.mcap")
    schema = messages["/vehicle/pose"][0][0]
    types = _descriptors(schema.data)
    k = 23
    row = csv.iloc[k]
    _, message = messages["/vehicle/pose"][k]
    pose = decode(message.data, ".foxglove.PoseInFrame", types)
    assert pose["frame_id"] == "ned"
    stamp = pose["timestamp"]
    assert stamp["seconds"] + 1e-9 * stamp["nanos"] == pytest.approx(row["t_s"], abs=1e-9)
    assert message.log_time == round(row["t_s"] * 1e9) == message.publish_time
    p = pose["pose"]["position"]
    assert [p["x"], p["y"], p["z"]] == [row["x_m"], row["y_m"], row["z_m"]]
    q = pose["pose"]["orientation"]
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(rotation, Rzyx(row["phi_rad"], row["theta_rad"], row["psi_rad"]),
                               atol=1e-12)
    # the transform says the same: body in ned
    tf_schema, tf_message = messages["/tf"][k]
    tf = decode(tf_message.data, ".foxglove.FrameTransform", _descriptors(tf_schema.data))
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("ned", "body")
    assert tf["translation"] == p and tf["rotation"] == q


def test_mcap_plottable_messages_hold_the_csv_columns(tmp_path):
    result = fake_result()
    folder = write_all(tmp_path, result)
    csv = pd.read_csv(folder / "trajectory.csv")
    _, messages, _ = read_mcap(folder / "trajectory.mcap")
    for topic, columns in exports.MCAP_PLOTS.items():
        schema = json.loads(messages[topic][0][0].data)
        names = [LOG_CSV_NAMES[c] for c in columns]
        assert list(schema["properties"]) == names
        records = pd.DataFrame([json.loads(m.data) for _, m in messages[topic]])
        assert list(records.columns) == names
        for name in names:
            np.testing.assert_array_equal(records[name].to_numpy(), csv[name].to_numpy(),
                                          err_msg=f"{topic} {name}")


def test_mcap_scene_has_waypoints_and_paths(tmp_path):
    result = fake_result()
    _, messages, _ = read_mcap(write_all(tmp_path, result, ("mcap",)) / "trajectory.mcap")
    schema, message = messages["/mission/scene"][0]
    scene = _fields(message.data)
    types = _descriptors(schema.data)
    entities = [decode(e, ".foxglove.SceneEntity", types) for e in scene[2]]
    assert [e["id"] for e in entities] == ["waypoints", "planned_path", "travelled_path"]
    raw = [_fields(e) for e in scene[2]]
    spheres_field = types[".foxglove.SceneEntity"]["spheres"][0]
    lines_field = types[".foxglove.SceneEntity"]["lines"][0]
    assert len(raw[0][spheres_field]) == len(result.mission.waypoints)
    points_field = types[".foxglove.LinePrimitive"]["points"][0]
    planned = [decode(p, ".foxglove.Point3", types)
               for p in _fields(raw[1][lines_field][0])[points_field]]
    np.testing.assert_array_equal([[p["x"], p["y"], p["z"]] for p in planned],
                                  result.mission.waypoints)
    travelled = _fields(raw[2][lines_field][0])[points_field]
    assert len(travelled) == len(result.log)


def test_quaternion_matches_rzyx_everywhere():
    rng = np.random.default_rng(3)
    angles = rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi], (200, 3))
    q = exports.euler2q(angles[:, 0], angles[:, 1], angles[:, 2])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)
    assert np.all(q[:, 3] >= 0.0)
    for (x, y, z, w), a in zip(q, angles, strict=True):
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        np.testing.assert_allclose(r, Rzyx(*a), atol=1e-12)


# ---------------------------------------------------------------------- NetCDF
def test_netcdf_is_a_cf_trajectory_equal_to_the_csv(tmp_path):
    result = fake_result()
    folder = write_all(tmp_path, result)
    csv = pd.read_csv(folder / "trajectory.csv")
    with xr.open_dataset(folder / "trajectory.nc", engine="netcdf4") as ds:
        assert ds.attrs["Conventions"] == "CF-1.8"
        assert ds.attrs["featureType"] == "trajectory"
        assert ds["trajectory"].attrs["cf_role"] == "trajectory_id"
        assert ds["trajectory"].ndim == 0
        assert ds["time"].encoding["units"] == "seconds since 1970-01-01 00:00:00"
        assert "no date" in ds["time"].attrs["comment"]
        seconds = (ds["time"].values - np.datetime64("1970-01-01")) / np.timedelta64(1, "s")
        np.testing.assert_allclose(seconds, csv["t_s"], rtol=0, atol=1e-9)
        standard = {"z": "depth", "phi": "platform_roll", "theta": "platform_pitch",
                    "psi": "platform_yaw", "V_c_x": "northward_sea_water_velocity",
                    "V_c_y": "eastward_sea_water_velocity", "lat": "latitude",
                    "lon": "longitude", "time": "time"}
        for name, value in standard.items():
            assert ds[name].attrs["standard_name"] == value, name
        assert ds["z"].attrs["positive"] == "down"
        for c in LOG_COLUMNS[1:]:
            var = ds[c]
            assert var.attrs["long_name"], c
            assert var.encoding.get("units", var.attrs.get("units")), c
            np.testing.assert_array_equal(var.values.astype(float),
                                          csv[LOG_CSV_NAMES[c]].to_numpy(dtype=float), c)
            if c != "z":
                assert set(var.encoding["coordinates"].split()) == {"time", "lat", "lon", "z"}
        assert ds["u_r"].attrs["units"] == "m s-1" and ds["T1"].attrs["units"] == "N"
        assert ds["lat"].attrs["units"] == "degrees_north"
        frame = TangentPlane(*ORIGIN)
        lat, lon = frame.geodetic(csv["x_m"], csv["y_m"])
        np.testing.assert_allclose(ds["lat"], lat, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ds["lon"], lon, rtol=0, atol=1e-12)
        # back through the projection: the mission frame's positions
        x, y = frame.ned(ds["lat"].values, ds["lon"].values)
        np.testing.assert_allclose(x, csv["x_m"], atol=1e-6)
        np.testing.assert_allclose(y, csv["y_m"], atol=1e-6)


def test_netcdf_without_origin_has_no_latitude(tmp_path):
    result = fake_result(origin=None)
    with xr.open_dataset(write_all(tmp_path, result, ("netcdf",)) / "trajectory.nc") as ds:
        assert "lat" not in ds and "lon" not in ds
        assert ds["x"].encoding["coordinates"] == "time z"
    assert sorted(os.listdir(tmp_path / "run")) == ["trajectory.nc"]


def test_netcdf_current_dates_both_files(tmp_path):
    from auvpf.currents.netcdf import open_netcdf_current, write_sample_netcdf

    origin = (10.0, -40.0)
    path = tmp_path / "field.nc"
    write_sample_netcdf(path, ConstantCurrent(0.05, 0.02), origin, [-100, 100], [-100, 100],
                        times_s=[0.0, 7200.0], start_time="2024-05-01T06:00:00")
    field = open_netcdf_current(path, origin, start_time="2024-05-01T06:30:00")
    result = fake_result(origin=None, current=field)  # the field's origin is used
    folder = write_all(tmp_path, result, ("csv", "mcap", "netcdf"))
    with xr.open_dataset(folder / "trajectory.nc") as ds:
        assert ds["time"].encoding["units"] == "seconds since 2024-05-01 06:30:00"
        assert "comment" not in ds["time"].attrs
        np.testing.assert_allclose(ds["lat"], TangentPlane(*origin).geodetic(
            result.log["x"], result.log["y"])[0])
        assert ds["time"].values[0] == np.datetime64("2024-05-01T06:30:00")
    _, messages, metadata = read_mcap(folder / "trajectory.mcap")
    start_ns = int(np.datetime64("2024-05-01T06:30:00", "ns").astype(np.int64))
    times = [m.log_time for _, m in messages["/vehicle/pose"]]
    assert times == [start_ns + round(t * 1e9) for t in result.log["t"]]
    assert "2024-05-01 06:30:00" in metadata["auvpf"]["time_origin"]


# ---------------------------------------------------------------------- --formats
def test_parse_formats():
    assert exports.parse_formats(None) == ("csv",)
    assert exports.parse_formats(" NetCDF ,csv,netcdf") == ("netcdf", "csv")
    for bad in ("", ",", "csv,parquet", "mcap;netcdf"):
        with pytest.raises(InputError, match="--formats"):
            exports.parse_formats(bad)


def test_mcap_without_the_extra_names_it(monkeypatch, tmp_path, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "foxglove" else real(name, *a))
    with pytest.raises(InputError, match=r"logs.*pip install '\.\[logs\]'"):
        exports.parse_formats("csv,mcap")
    assert exports.parse_formats("csv,netcdf") == ("csv", "netcdf")
    assert cli.main(["run", "--mission", "lawnmower", "--method", "los", "--formats", "mcap",
                     "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: --formats: mcap: ") and "logs" in err
    assert not (tmp_path / "out").exists()


def test_unknown_format_is_one_line_and_writes_nothing(tmp_path, capsys):
    assert cli.main(["run", "--mission", "lawnmower", "--method", "los", "--formats",
                     "csv,hdf5", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--formats" in err and "'hdf5'" in err
    assert os.listdir(tmp_path) == []


def test_run_writes_the_chosen_formats(tmp_path, capsys):
    mission = tmp_path / "tiny.yaml"
    mission.write_text("name: tiny\norigin: [43.3, 5.37]\nwaypoints:\n  - [0, 0, 0]\n"
                       "  - [3, 0, 0.5]\n  - [3, 3, 1]\n")
    out = tmp_path / "out"
    assert cli.main(["run", "--mission", str(mission), "--method", "proposed", "--current",
                     "0.03,0.02", "--out", str(out), "--max-time", "3",
                     "--formats", "mcap,netcdf", "--no-figures"]) == 3
    names = set(os.listdir(out))
    assert {"trajectory.mcap", "trajectory.nc", "summary.json"} <= names
    assert "trajectory.csv" not in names
    run = json.loads((out / "summary.json").read_text())
    rows = run["trajectory_rows"]  # the control steps and the final state, as the CSV's
    assert rows == run["steps"] + 1
    summary, _, _ = read_mcap(out / "trajectory.mcap")
    assert max(summary.statistics.channel_message_counts.values()) == rows
    with xr.open_dataset(out / "trajectory.nc") as ds:
        assert ds.sizes["obs"] == rows and "lat" in ds
