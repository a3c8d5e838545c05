"""Eco's trade-off: energy against cross-track error as each tuning knob moves.

Runs eco on the 10 Table I cases (5 currents x 2 missions) for each value of each knob of
:class:`auvpf.turns.TurnSettings` (the others at their defaults), sums the energies, averages
the 3D cross-track errors, and writes ``docs/figures/eco_tradeoff.png`` and
``docs/figures/eco_tradeoff.csv``. Proposed and LOS over the same cases are drawn for
reference. About 3-4 minutes on 2 cores::

    python examples/eco_tradeoff.py [--jobs 2] [--out docs/figures]
"""

from __future__ import annotations

import argparse
import csv
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from auvpf.controllers import ControllerSettings, make_controller
from auvpf.experiments import table1_cases
from auvpf.metrics import summarize
from auvpf.plots import plot_eco_tradeoff
from auvpf.simulation import simulate
from auvpf.turns import TurnSettings
from auvpf.vehicle import default_vehicle

#: The knobs swept and their values (the default of each is among them).
SWEEPS = {
    "miss_distance_m": (1.0, 1.25, 1.5, 1.75),
    "landing_overshoot_m": (0.1, 0.15, 0.25, 0.5, 1.0),
    "max_lead_m": (3.0, 5.0, 8.0),
    "deviation_distance_m": (1.0, 1.5, 2.0),
    "rate_scale": (0.5, 1.0, 2.0),
    "yaw_input_weight": (0.0, 0.001, 0.003),
}


def _run(args):
    method, knob, value, index = args
    case = table1_cases(methods=(method,), figure_current=None)[index]
    vehicle = default_vehicle()
    turn = TurnSettings() if knob is None else replace(TurnSettings(), **{knob: value})
    settings = ControllerSettings(eco=turn)
    row = summarize(simulate(vehicle, case.mission,
                             make_controller(method, vehicle, settings, mission=case.mission),
                             case.current))
    return method, knob, value, index, row


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default=str(Path(__file__).parent.parent / "docs" / "figures"))
    args = parser.parse_args(argv)
    n_cases = len(table1_cases(methods=("eco",), figure_current=None))
    tasks = [("eco", knob, v, i) for knob, values in SWEEPS.items() for v in values
             for i in range(n_cases)]
    tasks += [(m, None, 0.0, i) for m in ("proposed", "los") for i in range(n_cases)]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(_run, tasks))
    groups: dict = {}
    for method, knob, value, _i, row in results:
        groups.setdefault((method, knob, value), []).append(row)

    def point(rows, value=None):
        return {"value": value, "energy_J": sum(r["energy_J"] for r in rows),
                "cross_track_m": sum(r["cross_track_m"] for r in rows) / len(rows),
                "max_cross_track_m": max(r["cross_track_m"] for r in rows),
                "completed": all(r["completed"] for r in rows),
                "n_completed": sum(r["completed"] for r in rows)}

    sweeps = {knob: [point(groups[("eco", knob, v)], v) for v in values]
              for knob, values in SWEEPS.items()}
    baseline = {m: point(groups[(m, None, 0.0)]) for m in ("proposed", "los")}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot_eco_tradeoff(sweeps, out / "eco_tradeoff.png", baseline=baseline,
                      title=f"Eco over the {n_cases} Table I cases: summed energy against "
                            f"mean cross-track error")
    columns = ("method", "knob", "value", "energy_J", "cross_track_m", "max_cross_track_m",
               "n_completed")
    with (out / "eco_tradeoff.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for m, p in baseline.items():
            w.writerow([m, "", "", f"{p['energy_J']:.1f}", f"{p['cross_track_m']:.4f}",
                        f"{p['max_cross_track_m']:.4f}", p["n_completed"]])
        for knob, points in sweeps.items():
            for p in points:
                w.writerow(["eco", knob, p["value"], f"{p['energy_J']:.1f}",
                            f"{p['cross_track_m']:.4f}", f"{p['max_cross_track_m']:.4f}",
                            p["n_completed"]])
    print((out / "eco_tradeoff.csv").read_text())


if __name__ == "__main__":
    main()
