"""Control-step times of several checkouts, side by side, on one machine.

``make bench`` times each commit's controller on that commit's own closed-loop log; across
machines only ratios compare. This script gives the ratios of commits measured in turn:

1. record the logs once, with the checkout on the path::

       PYTHONPATH=src python tools/step_side_by_side.py record /tmp/steps

   (the lawnmower at [0.0417, 0.0963] m/s, Table I's first current, for each method: the
   states and the segment points of every control step, ``/tmp/steps_<method>.npz``);
2. replay them through each checkout's ``make_controller(method, vehicle).step``, alternating
   the checkouts (a ``git archive`` of each in its own folder)::

       for r in 1 2 3 4 5; do for c in /tmp/old /tmp/new; do
           PYTHONPATH=$c/src python tools/step_side_by_side.py replay /tmp/steps proposed los
       done; done

   Each replay prints the median step time (us) of the better of two passes over the log.

Only the API that every release has is used (``default_vehicle``, ``make_controller``,
``Segment``; a ``Segment`` without its next waypoint where a release has no such argument),
so the oldest landing replays the same states. The controllers see the recorded states, not
their own: their decisions differ a little from their own closed loop, their work per step
does not (``docs/performance.md``, "The step against the issues' own measurements").
"""

from __future__ import annotations

import inspect
import sys
import time

import numpy as np

CURRENT = (0.0417, 0.0963)


def record(prefix: str) -> None:
    from auvpf.controllers import Segment, make_controller
    from auvpf.currents import ConstantCurrent
    from auvpf.missions import lawnmower
    from auvpf.runlog import STATE_COLUMNS
    from auvpf.simulation import simulate
    from auvpf.vehicle import default_vehicle

    vehicle = default_vehicle()
    for method in ("proposed", "los", "eco"):
        result = simulate(vehicle, lawnmower(), make_controller(method, vehicle),
                          ConstantCurrent(*CURRENT))
        log, wps = result.log, result.mission.waypoints
        states = np.column_stack([log[c] for c in STATE_COLUMNS]).astype(float)
        points = np.stack([Segment(wps[int(k) - 1], wps[int(k)],
                                   wps[int(k) + 1] if int(k) + 1 < len(wps) else None)._points
                           for k in log["target"]])
        np.savez(f"{prefix}_{method}.npz", states=states, points=points)
        print(f"{prefix}_{method}.npz: {len(states)} steps")


def replay(prefix: str, methods: list[str]) -> None:
    from auvpf.controllers import Segment, make_controller
    from auvpf.vehicle import default_vehicle

    vehicle = default_vehicle()
    current = np.array([CURRENT[0], CURRENT[1], 0.0])
    with_next = len(inspect.signature(Segment).parameters) > 2
    clock = time.perf_counter_ns
    out = []
    for method in methods:
        data = np.load(f"{prefix}_{method}.npz")
        states, points = data["states"], data["points"]
        segments = [Segment(p[0], p[1], None if np.isnan(p[2, 0]) else p[2]) if with_next
                    else Segment(p[0], p[1]) for p in points]
        warm = make_controller(method, vehicle)
        for i in range(100):
            warm.step(states[i], current, segments[i])
        medians = []
        for _ in range(2):
            step = make_controller(method, vehicle).step
            times = np.empty(len(states), dtype=np.int64)
            for i in range(len(states)):
                start = clock()
                step(states[i], current, segments[i])
                times[i] = clock() - start
            medians.append(float(np.median(times)) / 1e3)
        out.append(f"{method} {min(medians):.2f}")
    print(" ".join(out))


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "record":
        record(sys.argv[2])
    elif len(sys.argv) >= 4 and sys.argv[1] == "replay":
        replay(sys.argv[2], sys.argv[3:])
    else:
        sys.exit("usage: step_side_by_side.py record PREFIX | replay PREFIX METHOD [METHOD ...]")
