"""A sweep keeps the vehicle's hotel load: ``hotel_energy_J`` and ``total_energy_J`` in
``results.parquet`` (always; 0 and the propulsion energy without a hotel load), and in
``summary.md`` the total energy and its paired saving, each table saying which energy it is.
"""

from __future__ import annotations

import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml

from auvpf import cli
from auvpf.controllers import ControllerSettings
from auvpf.missions import get_mission

HOTEL_W = 20.0


def _spec(folder, vehicle: str | None, name: str):
    (folder / "short.yaml").write_text(yaml.safe_dump(
        {"name": "short", "waypoints": [[0, 0, 0], [12, 0, 1], [12, 10, 2]]}))
    spec = {"missions": ["short.yaml"], "methods": ["proposed", "los"],
            "currents": [[0.0417, 0.0963]], "samples": 1, "max_time_s": 200}
    if vehicle is not None:
        (folder / "hotel_auv.yaml").write_text(vehicle)
        spec["vehicle"] = "hotel_auv.yaml"
    path = folder / name
    path.write_text(yaml.safe_dump(spec))
    return path


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hotel")
    plain = _spec(folder, None, "plain.yaml")
    hotel = _spec(folder, f"name: hotel AUV\nhotel_load_W: {HOTEL_W}\n", "hotel.yaml")
    out = {}
    for label, spec in (("plain", plain), ("hotel", hotel)):
        assert cli.main(["sweep", str(spec), "--out", str(folder / label), "--jobs", "1"]) == 0
        out[label] = folder / label
    return out


def test_hotel_columns_in_results(sweeps):
    hotel = pd.read_parquet(sweeps["hotel"] / "results.parquet")
    plain = pd.read_parquet(sweeps["plain"] / "results.parquet")
    dt = ControllerSettings().for_mission(get_mission(str(sweeps["hotel"].parent /
                                                          "short.yaml"))).mpc.dt
    for df in (hotel, plain):
        assert {"hotel_energy_J", "total_energy_J"} <= set(df.columns)
        assert df["completed"].all()
    # the hotel load draws P for every logged step
    assert list(hotel["hotel_energy_J"]) == pytest.approx(list(HOTEL_W * hotel["steps"] * dt),
                                                           rel=1e-12)
    assert (hotel["hotel_energy_J"] > 0).all()
    assert list(hotel["total_energy_J"]) == list(hotel["energy_J"] + hotel["hotel_energy_J"])
    assert list(plain["hotel_energy_J"]) == [0.0, 0.0]
    assert list(plain["total_energy_J"]) == list(plain["energy_J"])


def test_summary_shows_total_energy_and_says_which_energy(sweeps):
    text = (sweeps["hotel"] / "summary.md").read_text()
    assert f"- hotel load: {HOTEL_W:g} W" in text
    assert "| propulsion energy (J) |" in text and "| total energy (J) |" in text
    assert "## Saving of propulsion energy against LOS" in text
    assert "## Saving of total energy (propulsion + hotel) against LOS" in text
    df = pd.read_parquet(sweeps["hotel"] / "results.parquet")
    los, prop = (df[df["method"] == m]["total_energy_J"].iloc[0] for m in ("los", "proposed"))
    assert f"{100 * (los - prop) / los:.2f} %" in text  # the one pair's total-energy saving
    plain = (sweeps["plain"] / "summary.md").read_text()
    assert "total energy" not in plain and "hotel" not in plain
    assert "## Saving of propulsion energy against LOS" in plain


def test_parts_without_the_hotel_columns_are_refused(sweeps, tmp_path, capsys):
    """A folder from an auvpf before these columns: one clear line, not a crash."""
    import shutil

    out = tmp_path / "old"
    shutil.copytree(sweeps["plain"], out)
    (out / "results.parquet").unlink()
    for part in (out / "parts").glob("part-*.parquet"):
        table = pq.read_table(part)
        pq.write_table(table.drop(["hotel_energy_J", "total_energy_J"]), part)
    spec = sweeps["plain"].parent / "plain.yaml"
    capsys.readouterr()
    assert cli.main(["sweep", str(spec), "--out", str(out), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out: ") and "earlier auvpf" in err
    assert "hotel_energy_J" in err and err.count("\n") == 1
