"""The two baselines that need no current knowledge, ILOS and ALOS, on the Table I cases.

Runs the paper's 10 cases (the lawnmower and inspection missions under the five Table I
currents) with ``proposed``, ``los``, ``ilos`` and ``alos`` (default settings, the controller
told the true current as in Table I; the ILOS/ALOS steering does not read it, their eq. 13
speed does, as the benchmark's) one after the other, and prints a Markdown table: energy (J),
travel time (s) and Table I's 3D cross-track error (m) per method, and the energy of each
method against LOS. About 3 minutes on one core once the kernels are compiled::

    nice -n 10 python examples/baselines_table.py [--out DIR]

``--out DIR`` also writes ``DIR/baselines.csv`` (one row per run) and ``DIR/baselines.md``.
``--vehicle NAME|FILE`` flies another vehicle and ``--methods`` other methods (LOS is always
flown, as the reference); the BlueROV2 Heavy's table in ``docs/vehicles.md`` is::

    nice -n 10 python examples/baselines_table.py --vehicle bluerov2_heavy --methods proposed,eco
"""

from __future__ import annotations

import argparse
from pathlib import Path

from auvpf.experiments import TABLE1_CURRENTS, format_current, run_case, table1_cases
from auvpf.io import write_csv_atomic, write_text_atomic
from auvpf.methods import METHODS as ALL_METHODS
from auvpf.methods import method_label
from auvpf.vehicle import SHIPPED_VEHICLES, Vehicle, load_vehicle, shipped_vehicle

METHODS = ("proposed", "los", "ilos", "alos")
COLUMNS = ("current", "mission", "method", "completed", "energy_J", "travel_time_s",
           "cross_track_m")


def run_all(methods=METHODS, vehicle: Vehicle | None = None) -> list[dict]:
    """One row per case (current, mission, method in Table I's order), serially."""
    rows = []
    for case in table1_cases(TABLE1_CURRENTS, methods=methods, figure_current=None):
        summary, _result = run_case(case, vehicle)
        rows.append({"current": format_current(case.current), "mission": case.mission.name,
                     "method": case.method, "completed": summary["completed"],
                     "energy_J": summary["energy_J"], "travel_time_s": summary["travel_time_s"],
                     "cross_track_m": summary["cross_track_m"]})
        print(f"{rows[-1]['current']} {case.mission.name} {case.method}: "
              f"{summary['energy_J']:.1f} J", flush=True)
    return rows


def _number(value, digits: int) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def markdown(rows: list[dict], methods=METHODS) -> str:
    """The table: one line per case, each method's energy, time and cross-track error."""
    METHODS = methods  # noqa: N806 (the table's methods, in its column order)
    by_case: dict[tuple[str, str], dict[str, dict]] = {}
    for row in rows:
        by_case.setdefault((row["current"], row["mission"]), {})[row["method"]] = row
    labels = [method_label(m) for m in METHODS]
    header = ["Current [Vx, Vy] (m/s)", "Mission"]
    header += [f"{label} E (J)" for label in labels]
    header += [f"{label} t (s)" for label in labels]
    header += [f"{label} xt (m)" for label in labels]
    header += [f"{label} vs LOS (%)" for label in labels if label != "LOS"]
    lines = ["| " + " | ".join(header) + " |",
             "| --- | --- |" + " ---: |" * (len(header) - 2)]
    ratios: dict[str, list[float]] = {m: [] for m in METHODS if m != "los"}
    for (current, mission), runs in by_case.items():
        cells = [current, mission]
        cells += [_number(runs[m]["energy_J"], 1) for m in METHODS]
        cells += [_number(runs[m]["travel_time_s"], 1) for m in METHODS]
        cells += [_number(runs[m]["cross_track_m"], 4) for m in METHODS]
        for m in ratios:
            if runs[m]["completed"] and runs["los"]["completed"]:
                change = 100.0 * (runs[m]["energy_J"] - runs["los"]["energy_J"]) \
                    / runs["los"]["energy_J"]
                ratios[m].append(change)
                cells.append(f"{change:+.1f}")
            else:
                cells.append("n/a")
        lines.append("| " + " | ".join(cells) + " |")
    completed = {m: sum(r["completed"] for r in rows if r["method"] == m) for m in METHODS}
    lines += ["", "Completed: " + ", ".join(f"{method_label(m)} {completed[m]}/{len(by_case)}"
                                             for m in METHODS) + ".",
              "Mean energy against LOS over the cases both completed: "
              + ", ".join(f"{method_label(m)} {sum(v) / len(v):+.1f} %"
                          for m, v in ratios.items() if v) + "."]
    if "proposed" in METHODS and "eco" in METHODS:
        both = [r for r in by_case.values() if r["eco"]["completed"] and r["proposed"]["completed"]]
        lines.append(f"Eco below the proposed method's energy in "
                     f"{sum(r['eco']['energy_J'] < r['proposed']['energy_J'] for r in both)} of "
                     f"the {len(both)} cases both completed.")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="also write DIR/baselines.csv and DIR/baselines.md")
    parser.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                        help=f"a shipped vehicle ({', '.join(SHIPPED_VEHICLES)}) or a vehicle "
                             f"file (default DROP-Sphere)")
    parser.add_argument("--methods", default=",".join(m for m in METHODS if m != "los"),
                        metavar="LIST", help="methods besides LOS, comma-separated "
                                             "(default %(default)s)")
    args = parser.parse_args(argv)
    methods = ("los",) + tuple(m for m in args.methods.split(",") if m and m != "los")
    unknown = [m for m in methods if m not in ALL_METHODS]
    if unknown:
        parser.error(f"--methods: unknown {', '.join(unknown)}; expected {', '.join(ALL_METHODS)}")
    methods = tuple(sorted(methods, key=ALL_METHODS.index))
    vehicle = None if args.vehicle is None else shipped_vehicle(args.vehicle) \
        if args.vehicle in SHIPPED_VEHICLES else load_vehicle(args.vehicle)
    rows = run_all(methods, vehicle)
    text = markdown(rows, methods)
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_csv_atomic(out / "baselines.csv", rows, COLUMNS)
        write_text_atomic(out / "baselines.md", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
