"""Eco against the proposed method on missions of our own: sharp turns and random ones.

Runs ``proposed`` and ``eco`` on ``examples/zigzag_climb.yaml`` and ``examples/square.yaml``
under the five Table I currents, and on ``--random N`` random missions (3-6 legs of 5-25 m,
course changes up to 149 deg, depths 1-7 m) each under a random constant current of up to
0.18 m/s (seeded: mission ``i`` is ``numpy.random.default_rng(i)``). Prints a Markdown table
for the first and a summary for the second (completed, eco / proposed summed, the cases where
eco used more energy). About 1 minute per 100 random missions on 2 cores::

    python examples/eco_missions.py [--random 200] [--jobs 2]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from auvpf.controllers import make_controller
from auvpf.currents import ConstantCurrent
from auvpf.experiments import TABLE1_CURRENTS, format_current
from auvpf.metrics import summarize
from auvpf.missions import load_mission, make_mission
from auvpf.simulation import simulate
from auvpf.vehicle import default_vehicle

HERE = Path(__file__).parent
METHODS = ("proposed", "eco")


def random_case(seed: int):
    """Mission and current number ``seed`` of the random set."""
    rng = np.random.default_rng(seed)
    n = rng.integers(3, 7)
    wp = [np.array([0.0, 0.0, 5.0])]
    heading = rng.uniform(-np.pi, np.pi)
    for _ in range(n):
        heading += rng.uniform(-2.6, 2.6)
        length = rng.uniform(5, 25)
        nxt = wp[-1] + [length * np.cos(heading), length * np.sin(heading), rng.uniform(-2, 2)]
        nxt[2] = max(1.0, nxt[2])
        wp.append(nxt)
    speed, angle = rng.uniform(0, 0.18), rng.uniform(-np.pi, np.pi)
    return make_mission(np.array(wp)), ConstantCurrent(speed * np.cos(angle),
                                                       speed * np.sin(angle))


def _run(task):
    kind, ref, index, method = task
    if kind == "file":
        mission, current = load_mission(HERE / f"{ref}.yaml"), TABLE1_CURRENTS[index]
    else:
        mission, current = random_case(index)
    vehicle = default_vehicle()
    ctrl = make_controller(method, vehicle, mission=mission)
    row = summarize(simulate(vehicle, mission, ctrl, current))
    return task, current, row


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=200, help="random missions (0: none)")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    files = ("zigzag_climb", "square")
    tasks = [("file", f, i, m) for f in files for i in range(len(TABLE1_CURRENTS))
             for m in METHODS]
    tasks += [("random", "", i, m) for i in range(args.random) for m in METHODS]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = {(t[0], t[1], t[2], t[3]): (c, r) for t, c, r in pool.map(_run, tasks)}

    def cell(kind, ref, i):
        (_c, e), (_c2, p) = results[(kind, ref, i, "eco")], results[(kind, ref, i, "proposed")]
        done = "" if e["completed"] else " (incomplete)"
        ratio = e["energy_J"] / p["energy_J"]
        return f"{e['energy_J']:.1f} / {p['energy_J']:.1f} ({ratio:.3f}){done}"

    print("| current | " + " | ".join(files) + " |")
    print("|---|" + "---|" * len(files))
    for i, current in enumerate(TABLE1_CURRENTS):
        print(f"| {format_current(current)} | " + " | ".join(cell("file", f, i) for f in files)
              + " |")
    if args.random:
        eco = [results[("random", "", i, "eco")][1] for i in range(args.random)]
        prop = [results[("random", "", i, "proposed")][1] for i in range(args.random)]
        both = [(i, e, p) for i, (e, p) in enumerate(zip(eco, prop, strict=True)) if e["completed"]
                and p["completed"]]
        worse = [(i, e["energy_J"] / p["energy_J"]) for i, e, p in both
                 if e["energy_J"] > p["energy_J"]]
        ratio = sum(e["energy_J"] for _, e, _ in both) / sum(p["energy_J"] for _, _, p in both)
        print(f"\nrandom missions: {args.random}; completed: eco "
              f"{sum(e['completed'] for e in eco)}, proposed {sum(p['completed'] for p in prop)}"
              f"; summed energy eco / proposed (both completed, {len(both)}): {ratio:.3f}; "
              f"eco used more energy in {len(worse)}: "
              + ", ".join(f"#{i} x{r:.3f}" for i, r in worse))
        xt = np.array([[e["cross_track_m"], p["cross_track_m"]] for _, e, p in both])
        print(f"mean 3D cross-track: eco {np.nanmean(xt[:, 0]):.3f} m, proposed "
              f"{np.nanmean(xt[:, 1]):.3f} m")


if __name__ == "__main__":
    main()
