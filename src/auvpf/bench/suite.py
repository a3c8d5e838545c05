"""The benchmark suite: run every benchmark, print the table, write ``bench/results.json``.

:func:`run_benchmarks` runs the sections of :mod:`auvpf.bench` in order and rewrites the
JSON (atomically, :func:`auvpf.io.write_json_atomic`) after each; :func:`format_results_table`
is the printed table; :func:`run` is the ``auvpf bench`` subcommand (its arguments are in
:mod:`auvpf.bench.command`, light enough for :mod:`auvpf.cli` to build its parser with).
``--out`` is checked by :func:`check_out_file` before anything runs.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from ..currents import ConstantCurrent, SumCurrent
from ..inputs import InputError, check_path_text
from ..io import OutputError, nearest_existing_ancestor, write_json_atomic
from ..metrics import summarize
from ..missions import get_mission
from ..mpc import MPCSettings
from ..simulation import SimulationResult, fly
from ..vehicle import Vehicle, default_vehicle, shipped_vehicle
from .command import DEFAULT_OUT, out_file
from .compare import nmpc_loop, side_by_side
from .memory import time_table1
from .navigation import time_control_with_filter, time_filter_steps
from .problems import PLANES, problems_from_log, transient_problems_from_log
from .reference import casadi_model_mismatch, optional_module
from .timing import (
    WAYPOINT_COUNTS,
    grid_like,
    machine_info,
    tide_like,
    time_closed_loop,
    time_controller_steps,
    time_plant_steps_in_turn,
    time_waypoint_scaling,
)

#: The current of the benchmark runs ``(V_c^x, V_c^y)`` (m/s, NED): Table I's first case.
BENCH_CURRENT: tuple[float, float] = (0.0417, 0.0963)
#: The mission of the controller, plant and side-by-side benchmarks.
BENCH_MISSION = "lawnmower"
#: Methods whose control step is timed.
BENCH_METHODS: tuple[str, ...] = ("proposed", "los", "eco", "ilos", "alos")
#: Wall-time budget of the closed loop with the NMPC (s); a longer estimate runs the
#: (shorter) fallback mission instead.
NMPC_LOOP_BUDGET_S = 900.0
#: The shorter mission of the NMPC loop when the lawnmower would exceed the budget.
NMPC_FALLBACK_MISSION = "inspection"
#: ``progress(message)``: where the benchmark reports what it is doing.
ProgressCallback = Callable[[str], None]


# ---------------------------------------------------------------------- the results file
def check_out_file(text, source: str = "--out") -> Path:
    """The results file: a file name whose folder exists or can be created, and is writable.

    Nothing is left behind: writability is tested by creating and deleting a probe file in
    the folder (or, if the folder does not exist yet, in its nearest existing ancestor, where
    it would be created).

    Raises
    ------
    InputError
        ``text`` is empty or has a NUL byte, names a folder (an existing one, ``.``, ``..``
        or a name ending with a path separator), an existing non-regular file (a device, a
        pipe), or a file whose folder cannot be created or written to.
    """
    text = check_path_text(text, source)
    if os.path.basename(text) in ("", ".", ".."):
        raise InputError(source, "", f"{text!r} names a folder; expected a file name such as "
                                     f"{os.path.join(text, 'results.json')!r}")
    path = Path(text)
    try:
        if path.is_dir():
            raise InputError(source, "", f"{text} is a folder; expected a file name such as "
                                         f"{os.path.join(text, 'results.json')}")
        if (path.exists() or path.is_symlink()) and not path.is_file():
            raise InputError(source, "", f"{text} exists and is not a regular file")
        for part in path.parts:
            if len(os.fsencode(part)) > 255:
                raise InputError(source, "", f"a name in {text!r} is longer than 255 bytes")
        folder = path.absolute().parent
        base = nearest_existing_ancestor(folder)
        if not base.is_dir():
            raise InputError(source, "", f"cannot create the folder of {text}: {base} is not "
                                         f"a folder")
        fd, probe = tempfile.mkstemp(prefix=".auvpf-bench-probe-", dir=base)
        os.close(fd)
        os.unlink(probe)
    except InputError:
        raise
    except (OSError, ValueError) as exc:
        raise InputError(source, "", f"cannot write {text}: "
                                     f"{getattr(exc, 'strerror', None) or exc}") from None
    return path


@dataclass
class _Results:
    """The results being collected, written after every section (``complete`` at the end)."""

    path: Path
    data: dict = field(default_factory=dict)

    def checkpoint(self) -> None:
        write_json_atomic(self.path, self.data)


#: The sweep of the throughput benchmark: both missions, both of the paper's methods, one
#: current, a current-estimate error, 10 samples = 40 runs.
THROUGHPUT_SPEC = {
    "name": "bench throughput", "missions": ["lawnmower", "inspection"],
    "methods": ["proposed", "los"], "currents": [[0.0417, 0.0963]], "samples": 10, "seed": 3,
    "uncertainty": {"current_estimate": {"bias_mps": 0.02, "noise_mps": 0.01,
                                         "time_constant_s": 60}}}


def _sweep_throughput(notes: list) -> dict | None:
    """:func:`auvpf.studies.throughput` on :data:`THROUGHPUT_SPEC`, in a fresh interpreter.

    A fresh process, like the Table I timing: the local Dask cluster's scheduler runs in the
    measuring process, and in the suite's own process (CasADi, do-mpc and the logs of the
    earlier sections loaded) it made Dask look 0.84x the pool where a fresh process measured
    0.94x. Dask is measured only if installed.
    """
    import json
    import subprocess
    import sys

    have_dask = optional_module("distributed") is not None
    if not have_dask:
        notes.append("dask distributed is not installed (pip install 'auvpf[cluster]'): the "
                     "sweep throughput has no Dask row")
    code = ("import json, sys\n"
            "from auvpf.bench.suite import THROUGHPUT_SPEC\n"
            "from auvpf.studies import throughput\n"
            "from auvpf.studies.spec import spec_from_mapping\n"
            "if __name__ == '__main__':\n"
            "    out = throughput(spec_from_mapping(THROUGHPUT_SPEC, 'bench'), jobs=(1, 2),\n"
            f"                     dask={have_dask!r})\n"
            "    print(json.dumps(out))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=1800)
    if proc.returncode != 0:
        notes.append(f"sweep throughput failed: {proc.stderr.strip().splitlines()[-1:]}")
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------- the suite
def run_benchmarks(out_path: Path | str = DEFAULT_OUT, quick: bool = False,
                   progress: ProgressCallback | None = print, samples: int = 50,
                   vehicle: Vehicle | None = None) -> dict:
    """Run the benchmark suite and write its results as JSON (atomically).

    Parameters
    ----------
    out_path : path-like
        The JSON file (:func:`check_out_file`; its folder is created). It is rewritten after
        every section with ``"complete": false``, and a last time with ``"complete": true``.
    quick : bool
        Skip Table I, the waypoint scaling and the NMPC loop (their entries are None) and
        compare only 6 states of each kind side by side; for a first look, not for the quoted
        figures.
    progress : callable or None
        ``progress(message)`` before each section (None: silent).
    samples : int
        States sampled along the lawnmower run for the side-by-side comparison.
    vehicle : Vehicle or None
        None: DROP-Sphere (:func:`auvpf.vehicle.default_vehicle`).

    Returns
    -------
    dict
        What was written (the keys are listed in :mod:`auvpf.bench`).

    Raises
    ------
    InputError
        ``out_path`` is not a writable file name (nothing is run or written).
    """
    path = check_out_file(out_path, "out_path")
    say = progress or (lambda _msg: None)
    vehicle = default_vehicle() if vehicle is None else vehicle
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{path.parent}: cannot create the folder: {exc.strerror}") from None
    current = ConstantCurrent(*BENCH_CURRENT)
    have_casadi = optional_module("casadi") is not None
    have_do_mpc = optional_module("do_mpc") is not None
    mpc_settings = MPCSettings()
    res = _Results(path, {
        "complete": False, "quick": bool(quick), "machine": machine_info(),
        "setup": {"mission": BENCH_MISSION, "current_mps": list(BENCH_CURRENT),
                  "mpc": {"horizon": mpc_settings.horizon, "dt_s": mpc_settings.dt,
                          "surge_weight": mpc_settings.surge_weight,
                          "heave_weight": mpc_settings.heave_weight,
                          "input_weight": mpc_settings.input_weight}},
        "notes": []})
    data, notes = res.data, res.data["notes"]

    # Table I first: RUSAGE_CHILDREN is a maximum over every child this process has had
    if quick:
        data["table1_wall_s"] = data["table1_peak_rss_mb"] = data["table1"] = None
        notes.append("quick: Table I not timed")
    else:
        say("[bench] Table I: run_table1(jobs=2) in a fresh interpreter ...")
        t1 = time_table1(jobs=2)
        data["table1_wall_s"], data["table1_peak_rss_mb"], data["table1"] = \
            t1["wall_s"], t1["peak_rss_mb"], t1
        res.checkpoint()

    # controller step, plant step
    mission = get_mission(BENCH_MISSION)
    runs: dict[str, SimulationResult] = {}
    data["controller_step_us"] = {}
    for method in BENCH_METHODS:
        say(f"[bench] closed loop: {BENCH_MISSION} / {method} ...")
        runs[method] = fly(method, vehicle, mission, current)
        say(f"[bench] controller step: replaying {runs[method].steps} steps of {method} ...")
        data["controller_step_us"][method] = time_controller_steps(vehicle, runs[method],
                                                                   current)
    say("[bench] navigation filter step, and the control step with the filter ...")
    data["filter_step_us"] = time_filter_steps(runs["proposed"])
    data["control_step_with_filter_us"] = time_control_with_filter(vehicle, runs["proposed"])
    # a layout of eight thrusters: the BlueROV2 Heavy (stage 2 in thruster space)
    heavy = shipped_vehicle("bluerov2_heavy")
    data["controller_step_us_bluerov2_heavy"] = {}
    for method in BENCH_METHODS:
        say(f"[bench] BlueROV2 Heavy: {BENCH_MISSION} / {method} and its step replay ...")
        run = fly(method, heavy, mission, current)
        data["controller_step_us_bluerov2_heavy"][method] = time_controller_steps(heavy, run,
                                                                                  current)
    res.checkpoint()
    say("[bench] plant step, constant, gridded and gridded + tide current (in turn) ...")
    grid = grid_like(current, mission)
    plant = time_plant_steps_in_turn(vehicle, runs["proposed"], {
        "constant": current, "grid": grid, "grid_tide": SumCurrent((grid, tide_like()))})
    data["plant_step_us"] = plant
    plant["grid_ratio"] = plant["grid"]["median"] / plant["constant"]["median"]
    plant["grid_tide_ratio"] = plant["grid_tide"]["median"] / plant["grid"]["median"]
    say("[bench] whole lawnmower run, constant and gridded current ...")
    data["gridded_run"] = time_closed_loop(vehicle, mission, "proposed",
                                           {"constant": current, "grid": grid},
                                           repeats=1 if quick else 3)
    data["lawnmower_runs"] = {m: {k: v for k, v in summarize(r).items()
                                  if k in ("energy_J", "travel_time_s", "cross_track_m",
                                           "completed", "steps", "solver_fallbacks")}
                              for m, r in runs.items()}
    res.checkpoint()

    # waypoint scaling: one line, more and more waypoints
    if quick:
        data["waypoint_scaling"] = None
        notes.append("quick: no waypoint scaling")
    else:
        say(f"[bench] waypoint scaling: {', '.join(map(str, WAYPOINT_COUNTS))} waypoints ...")
        data["waypoint_scaling"] = time_waypoint_scaling(vehicle, WAYPOINT_COUNTS)
        res.checkpoint()

    # sweep throughput: 1 and 2 pool workers and a Dask LocalCluster, the same spec
    if quick:
        data["sweep_throughput"] = None
        notes.append("quick: sweep throughput not measured")
    else:
        say(f"[bench] sweep throughput: {THROUGHPUT_SPEC['samples'] * 4} runs with 1 and 2 "
            f"workers and a Dask LocalCluster ...")
        data["sweep_throughput"] = _sweep_throughput(notes)
        res.checkpoint()

    # side by side: evenly spaced states, then the states farthest from their setpoints
    count = 6 if quick else samples
    log = runs["proposed"].log
    uniform = problems_from_log(log, count)
    transients = {key: transient_problems_from_log(log, cls(vehicle, mpc_settings), count)
                  for key, cls in PLANES.items()}
    if not have_casadi:
        data["side_by_side"] = None
        notes.append("casadi is not installed (pip install 'auvpf[bench]'): no side-by-side "
                     "comparison and no NMPC loop")
    else:
        data["casadi_model_mismatch"] = casadi_model_mismatch(vehicle)
        sbs: dict = {"method": "proposed", "mission": BENCH_MISSION,
                     "sampling": "horizontal, vertical: states evenly spaced in time along "
                                 "the run; transients: the states with the largest tracking "
                                 "cost, >= 10 steps apart",
                     "transients": {}}
        data["side_by_side"] = sbs
        if not have_do_mpc:
            notes.append("do-mpc is not installed (pip install 'auvpf[bench]'): not compared")
        for label, sets in (("evenly spaced", uniform), ("transients", transients)):
            for key in PLANES:
                say(f"[bench] side by side, {key}, {label}: {len(sets[key])} problems, "
                    f"ours / IPOPT{' / do-mpc' if have_do_mpc else ''} ...")
                out = side_by_side(vehicle, sets[key], mpc_settings, with_do_mpc=have_do_mpc)
                if label == "transients":
                    sbs["transients"][key] = out
                else:
                    sbs[key] = out
        res.checkpoint()

    # NMPC in the loop
    data["nmpc_loop_energy_rel_diff"] = data["nmpc_loop_time_rel_diff"] = None
    data["nmpc_loop"] = None
    if quick:
        notes.append("quick: no NMPC loop")
    elif have_casadi:
        per_step_s = sum(data["side_by_side"][k]["ipopt_solve_us_median"] for k in PLANES) / 1e6
        estimate = per_step_s * runs["proposed"].steps
        mission_name, ours = BENCH_MISSION, runs["proposed"]
        if estimate > NMPC_LOOP_BUDGET_S:
            mission_name, ours = NMPC_FALLBACK_MISSION, None
            notes.append(f"NMPC loop on {NMPC_FALLBACK_MISSION}: the lawnmower was estimated "
                         f"at {estimate:.0f} s > {NMPC_LOOP_BUDGET_S:.0f} s")
        say(f"[bench] NMPC in the loop: {mission_name}, proposed (the lawnmower estimated at "
            f"{estimate:.0f} s from the cold IPOPT solve times) ...")
        loop = nmpc_loop(vehicle, mission_name, current, "proposed", ours)
        loop["estimated_lawnmower_s"] = estimate
        data["nmpc_loop"] = loop
        data["nmpc_loop_energy_rel_diff"] = loop["energy_rel_diff"]
        data["nmpc_loop_time_rel_diff"] = loop["time_rel_diff"]

    data["complete"] = True
    res.checkpoint()
    return data


# ---------------------------------------------------------------------- the table
def _fmt(value, spec: str = ".1f", none: str = "n/a") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return none
    return format(value, spec)


def _timing_row(label: str, st: dict) -> str:
    """One row of the timing table: label, median, p99 and max (us), and the count."""
    return (f"  {label:<36}{_fmt(st.get('median')):>10}{_fmt(st.get('p99')):>10}"
            f"{_fmt(st.get('max')):>10}{st.get('n', 0):>8}")


def _pct(fraction: float | None) -> float | None:
    return None if fraction is None else 100.0 * fraction


def _waypoint_lines(scaling: dict | None) -> list[str]:
    if not scaling:
        return ["waypoint scaling: n/a"]
    title = (f"waypoint scaling, {_fmt(scaling.get('length_m'), '.0f')} m line, "
             f"{scaling.get('method', 'n/a')}")
    lines = [f"{title:<42}{'wall s':>8}{'steps':>10}"]
    for run_ in scaling.get("runs") or []:
        flag = "" if run_.get("completed") else "  (not completed)"
        lines.append(f"  {format(run_['waypoints'], ',') + ' waypoints':<40}"
                     f"{_fmt(run_.get('wall_s'), '.2f'):>8}{run_.get('steps', 0):>10}{flag}")
    big, small = scaling.get("wall_ratio_of") or (None, None)
    label = f"ratio {big:,} / {small:,} waypoints" if big and small else "ratio"
    lines.append(f"  {label:<40}{_fmt(scaling.get('wall_ratio'), '.2f'):>8}")
    return lines


def format_results_table(results: dict) -> str:
    """The benchmark results as a plain-text table (for the terminal and the README).

    Parameters
    ----------
    results : dict
        What :func:`run_benchmarks` returned or wrote; missing entries show as ``n/a``.

    Returns
    -------
    str
        Several lines, ending with a newline.
    """
    m = results.get("machine") or {}
    v = m.get("versions") or {}
    lines = [f"auvpf benchmark, {m.get('date_utc', 'n/a')}"
             f"{' (quick)' if results.get('quick') else ''}",
             f"machine: {m.get('platform', 'n/a')}, {m.get('cpu_model') or 'CPU n/a'}, "
             f"{m.get('cpu_count', 'n/a')} CPUs; {m.get('python', 'n/a')}",
             "versions: " + ", ".join(f"{k} {v[k] or 'n/a'}" for k in sorted(v)), ""]
    setup = results.get("setup") or {}
    cur = setup.get("current_mps") or BENCH_CURRENT
    lines.append(f"control step, {setup.get('mission', BENCH_MISSION)} at "
                 f"[{cur[0]:g}, {cur[1]:g}] m/s   median us    p99 us    max us   steps")
    steps = results.get("controller_step_us") or {}
    for method in sorted(steps, key=lambda k: (BENCH_METHODS + (k,)).index(k)):
        st = steps[method]
        lines.append(_timing_row(method, st))
    fs = results.get("filter_step_us") or {}
    for label, st in (("filter step (observe, typical)", fs.get("observe") or {}),
                      ("filter step, compiled kernel", fs.get("kernel") or {}),
                      ("control step with filter, proposed",
                       results.get("control_step_with_filter_us") or {})):
        if st:
            lines.append(_timing_row(label, st))
    for method, st in (results.get("controller_step_us_bluerov2_heavy") or {}).items():
        lines.append(_timing_row(f"BlueROV2 Heavy, {method}", st))
    ps = (results.get("plant_step_us") or {}).get("constant") or {}
    lines.append(_timing_row("plant, one 0.1 s period", ps))
    pg = (results.get("plant_step_us") or {}).get("grid") or {}
    if pg:
        lines.append(_timing_row("plant, gridded current", pg))
        lines.append(f"  gridded / constant plant step: "
                     f"{_fmt(results['plant_step_us'].get('grid_ratio'), '.2f')}x")
    pt = (results.get("plant_step_us") or {}).get("grid_tide") or {}
    if pt:
        lines.append(_timing_row("plant, gridded + tidal (a sum)", pt))
        lines.append(f"  gridded + tidal / gridded plant step: "
                     f"{_fmt(results['plant_step_us'].get('grid_tide_ratio'), '.2f')}x")
    gr = results.get("gridded_run") or {}
    if gr:
        lines.append(f"  lawnmower run, proposed: constant {_fmt(gr['constant']['wall_s'], '.2f')}"
                     f" s, gridded {_fmt(gr['grid']['wall_s'], '.2f')} s "
                     f"({_fmt(gr.get('ratio'), '.2f')}x)")
    lines.append("")
    if results.get("table1_wall_s") is None:
        lines.append("Table I, 20 runs, 2 processes: n/a")
    else:
        pss = (results.get("table1") or {}).get("peak_pss_total_mb")
        lines.append(f"Table I, 20 runs, 2 processes: {_fmt(results['table1_wall_s'])} s wall, "
                     f"peak RSS {_fmt(results.get('table1_peak_rss_mb'), '.0f')} MB "
                     f"(largest process), all processes {_fmt(pss, '.0f')} MB (PSS)")
    lines.append("")
    lines.extend(_waypoint_lines(results.get("waypoint_scaling")))
    sw = results.get("sweep_throughput")
    if sw:
        lines.append("")
        one, two = (_fmt(sw.get(f"pool_{n}_runs_per_s"), ".2f") for n in (1, 2))
        eff = _fmt(100 * sw["parallel_efficiency"], ".0f")
        dask, ratio = _fmt(sw.get("dask_local_2_runs_per_s"), ".2f"), \
            _fmt(sw.get("dask_over_pool"), ".2f")
        lines.append(f"sweep, {sw['runs']} runs: 1 worker {one} runs/s, 2 workers {two} runs/s "
                     f"(parallel efficiency {eff} %), Dask LocalCluster {dask} runs/s "
                     f"(x{ratio} of the pool); identical results: "
                     f"{sw.get('identical_results')}")
    lines.append("")
    sbs = results.get("side_by_side")
    if sbs:
        lines.append("side by side, per solve    ours us  IPOPT us  do-mpc us   x IPOPT  "
                     "x do-mpc  |dT| max N  |dT| med N  cost rel med")
        sets = [(key, sbs.get(key)) for key in PLANES]
        short = {"horizontal": "horiz.", "vertical": "vert."}
        sets += [(f"{short.get(key, key)} transients", (sbs.get("transients") or {}).get(key))
                 for key in PLANES]
        for label, p in sets:
            if not p:
                continue
            lines.append(
                f"  {label + ' (' + str(p.get('samples')) + ')':<24}"
                f"{_fmt(p.get('ours_solve_us_median')):>9}"
                f"{_fmt(p.get('ipopt_solve_us_median'), '.0f'):>10}"
                f"{_fmt(p.get('do_mpc_solve_us_median'), '.0f'):>11}"
                f"{_fmt(p.get('speedup_vs_ipopt'), '.0f'):>10}"
                f"{_fmt(p.get('speedup_vs_do_mpc'), '.0f'):>10}"
                f"{_fmt(p.get('first_move_diff_max_N'), '.3g'):>12}"
                f"{_fmt(p.get('first_move_diff_median_N'), '.2g'):>12}"
                f"{_fmt(p.get('cost_rel_diff_median'), '.2e'):>14}")
    else:
        lines.append("side by side: n/a (casadi not installed)")
    lines.append("")
    loop = results.get("nmpc_loop")
    if loop:
        lines.append(f"NMPC in the loop ({loop['mission']}, {loop['method']}): energy "
                     f"{_fmt(loop['nmpc']['energy_J'])} J vs ours {_fmt(loop['ours']['energy_J'])}"
                     f" J ({_fmt(_pct(loop.get('energy_rel_diff')), '+.2g')} %), time "
                     f"{_fmt(loop['nmpc']['travel_time_s'])} s vs ours "
                     f"{_fmt(loop['ours']['travel_time_s'])} s "
                     f"({_fmt(_pct(loop.get('time_rel_diff')), '+.2g')} %)")
    else:
        lines.append("NMPC in the loop: n/a")
    for note in results.get("notes") or []:
        lines.append(f"note: {note}")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------- command line
def run(args: argparse.Namespace, stdout: TextIO, stderr: TextIO) -> int:
    """``auvpf bench``: check ``--out``, run the suite, print the table, write the JSON.

    Parameters
    ----------
    args : argparse.Namespace
        ``out`` (str or None, see :func:`~auvpf.bench.command.out_file`) and ``quick``
        (bool), from :func:`auvpf.bench.command.add_arguments`.
    stdout, stderr : text streams
        The table goes to ``stdout``; progress messages to ``stderr``.

    Returns
    -------
    int
        0 on success.

    Raises
    ------
    InputError
        ``--out`` is not a writable file name (:func:`check_out_file`); nothing was run.
    """
    path = check_out_file(out_file(args), "--out")

    def progress(message: str) -> None:
        stderr.write(f"{message}\n")
        stderr.flush()

    results = run_benchmarks(path, quick=bool(args.quick), progress=progress)
    stdout.write(format_results_table(results))
    stdout.write(f"\nwritten to {path}\n")
    return 0
