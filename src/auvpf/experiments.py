"""The paper's Table I experiment (Sec. IV-B): 5 currents x 2 missions x 2 methods.

Data flow: :func:`table1_cases` lists the 20 cases in the paper's order (current, then
mission, then method); :func:`run_table1` runs them (in parallel processes) with
:func:`run_case`; :func:`compare_with_paper` puts the paper's Table I
(:func:`load_paper_table`, a copy of ``shared/paper/table1.csv`` shipped as package data) next
to our values; :func:`savings_summary` computes the energy saving of the proposed method over
the LOS benchmark per case and on average; :func:`format_comparison_markdown` and
:func:`format_comparison_text` render it all.

Definitions (all in %):

* difference of a cell: ``100 (ours - paper) / paper``;
* saving of a case (one current, one mission): ``100 (E_los - E_proposed) / E_los``;
* average saving, two ways: the mean of the per-case savings, and the saving on the summed
  energies ``100 (sum E_los - sum E_proposed) / sum E_los``.

The paper's text states an average saving of 13.81 % (:data:`PAPER_TEXT_AVERAGE_SAVING_PCT`);
its own Table I gives 19.66 % as the mean of the per-case savings and 18.69 % on the summed
energies. Our averages are compared with the ones computed from the paper's table.
"""

from __future__ import annotations

import csv
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .controllers import ControllerSettings, make_controller
from .currents import ConstantCurrent
from .inputs import InputError
from .metrics import summarize
from .missions import get_mission
from .simulation import SimulationResult, SimulationSettings, simulate
from .vehicle import Vehicle, default_vehicle

#: The five constant currents ``[V_c^x, V_c^y]`` (m/s, NED) of Table I, in the paper's order.
TABLE1_CURRENTS: list[tuple[float, float]] = [
    (0.0417, 0.0963), (0.0841, -0.1718), (-0.0342, -0.0678), (-0.0541, 0.1382), (0.0, 0.0)]
#: The missions of Table I (built-in mission names).
TABLE1_MISSIONS: tuple[str, ...] = ("lawnmower", "inspection")
#: The methods of Table I: the proposed controller and the 3D LOS benchmark.
TABLE1_METHODS: tuple[str, ...] = ("proposed", "los")
#: The current of the paper's trajectory and energy figures (Figs. 3-5), m/s.
FIGURE_CURRENT: tuple[float, float] = (0.0417, 0.0963)
#: Average energy saving stated in the paper's text (%), for reference.
PAPER_TEXT_AVERAGE_SAVING_PCT = 13.81

#: Columns of the paper's table (``paper_table1.csv``).
PAPER_COLUMNS: tuple[str, ...] = (
    "current_x_mps", "current_y_mps", "mission", "method", "energy_J", "travel_time_s",
    "cross_track_m")
#: Columns of our ``table1.csv``: the paper's, then ours-only and the paper's values.
TABLE1_CSV_COLUMNS: tuple[str, ...] = PAPER_COLUMNS + (
    "completed", "paper_energy_J", "paper_travel_time_s", "paper_cross_track_m")
#: The compared metrics: our key, the paper's key, the difference key.
METRICS: tuple[tuple[str, str, str], ...] = (
    ("energy_J", "paper_energy_J", "energy_diff_pct"),
    ("travel_time_s", "paper_travel_time_s", "travel_time_diff_pct"),
    ("cross_track_m", "paper_cross_track_m", "cross_track_diff_pct"),
)


# ---------------------------------------------------------------------- cases
@dataclass(frozen=True)
class Case:
    """One run of Table I.

    Attributes
    ----------
    mission : str
        Built-in mission name or mission file path (see :func:`auvpf.missions.get_mission`).
    method : str
        ``"proposed"`` or ``"los"``.
    current_xy : tuple of float
        Constant current ``(V_c^x, V_c^y)`` (m/s, NED).
    keep_result : bool
        Return the full :class:`~auvpf.simulation.SimulationResult` (with its log) from the
        worker, for figures. Only the figure current's cases set it, so that the logs of the
        other runs are not shipped between processes.
    """

    mission: str
    method: str
    current_xy: tuple[float, float]
    keep_result: bool = False

    @property
    def label(self) -> str:
        """``"lawnmower proposed [0.0417, 0.0963]"``."""
        return f"{self.mission} {self.method} {format_current(self.current_xy)}"


def format_current(current_xy: Sequence[float]) -> str:
    """A current as the paper writes it: ``[0.0417, 0.0963]``, ``[0, 0]``."""
    return "[" + ", ".join(f"{float(c):g}" for c in current_xy) + "]"


def table1_cases(currents: Iterable[tuple[float, float]] = tuple(TABLE1_CURRENTS),
                 missions: Iterable[str] = TABLE1_MISSIONS,
                 methods: Iterable[str] = TABLE1_METHODS,
                 figure_current: tuple[float, float] | None = FIGURE_CURRENT) -> list[Case]:
    """The cases of Table I in the paper's order: current, then mission, then method.

    Parameters
    ----------
    currents : iterable of (float, float)
        Currents ``(V_c^x, V_c^y)`` (m/s).
    missions, methods : iterable of str
    figure_current : (float, float) or None
        Cases at this current keep their full result (``Case.keep_result``).

    Returns
    -------
    list of Case
    """
    missions, methods = tuple(missions), tuple(methods)
    fig_key = None if figure_current is None else current_key(figure_current)
    return [Case(m, meth, (float(c[0]), float(c[1])), current_key(c) == fig_key)
            for c in currents for m in missions for meth in methods]


def current_key(current_xy: Sequence[float]) -> tuple[float, float]:
    """Hashable key of a current ``(V_c^x, V_c^y)``: rounded to 1e-6 m/s, -0.0 as 0.0."""
    return (round(float(current_xy[0]), 6) + 0.0, round(float(current_xy[1]), 6) + 0.0)


def run_case(mission_name: str, method: str, current_xy: Sequence[float],
             vehicle: Vehicle | None = None, keep_result: bool = False,
             settings: SimulationSettings | None = None) -> dict:
    """Run one mission with one method under a constant current.

    Parameters
    ----------
    mission_name : str
        Built-in mission name or mission file.
    method : str
        ``"proposed"`` or ``"los"``.
    current_xy : sequence of float
        Constant current ``(V_c^x, V_c^y)`` (m/s, NED); the controller knows it exactly (the
        paper's setting).
    vehicle : Vehicle or None
        Plant and controller model; ``None`` is DROP-Sphere (:func:`default_vehicle`).
    keep_result : bool
        Also return the :class:`~auvpf.simulation.SimulationResult` under ``"result"``.
    settings : SimulationSettings or None
        Closed-loop settings (time step, time limit).

    Returns
    -------
    dict
        :func:`auvpf.metrics.summarize` (``energy_J`` in J, ``travel_time_s`` in s or None if
        not completed, ``cross_track_m`` in m, ``completed``, ``energy_by_dof_J`` ...) plus
        ``current_x_mps`` and ``current_y_mps`` (m/s), and ``result`` if ``keep_result``.
    """
    vehicle = default_vehicle() if vehicle is None else vehicle
    mission = get_mission(mission_name)
    current = ConstantCurrent(float(current_xy[0]), float(current_xy[1]))
    controller = make_controller(method, vehicle, ControllerSettings().for_mission(mission))
    result = simulate(vehicle, mission, controller, current, settings=settings)
    row = summarize(result)
    if keep_result:
        row["result"] = result
    return row


def _run_case_worker(index: int, case: Case, vehicle: Vehicle | None,
                     settings: SimulationSettings | None) -> tuple[int, dict, float]:
    """Process-pool entry point: ``(index, row, wall time in s)``."""
    start = time.perf_counter()
    row = run_case(case.mission, case.method, case.current_xy, vehicle=vehicle,
                   keep_result=case.keep_result, settings=settings)
    return index, row, time.perf_counter() - start


#: ``progress(done, total, case, wall_time_s)``, called in the parent after each finished case.
ProgressCallback = Callable[[int, int, Case, float], None]


@dataclass
class Table1Run:
    """Outcome of :func:`run_table1`.

    Attributes
    ----------
    rows : list of dict
        One :func:`run_case` row per case (without ``result``), in the order of the cases,
        whatever the number of processes.
    cases : list of Case
    results : dict
        ``{Case: SimulationResult}`` for the cases with ``keep_result``.
    wall_time_s : list of float
        Wall-clock time of each case (s), in the order of the cases.
    """

    cases: list[Case]
    rows: list[dict]
    results: dict[Case, SimulationResult] = field(default_factory=dict)
    wall_time_s: list[float] = field(default_factory=list)

    def results_for(self, mission: str,
                    current_xy: Sequence[float] = FIGURE_CURRENT) -> dict[str, SimulationResult]:
        """``{method: SimulationResult}`` of one mission at one current (kept results only).

        ``mission`` is the mission's name (``Mission.name``, as in the rows), which for a
        built-in mission is the name the case was given.
        """
        key = current_key(current_xy)
        return {c.method: r for c, r in self.results.items()
                if r.mission.name == mission and current_key(c.current_xy) == key}


def default_jobs() -> int:
    """Default number of worker processes: ``min(2, CPU count)``."""
    return max(1, min(2, os.cpu_count() or 1))


def run_table1(jobs: int | None = None, progress: ProgressCallback | None = None,
               vehicle: Vehicle | None = None, cases: Sequence[Case] | None = None,
               settings: SimulationSettings | None = None) -> Table1Run:
    """Run the cases of Table I, in parallel processes.

    Parameters
    ----------
    jobs : int or None
        Worker processes (``None``: :func:`default_jobs`). ``1`` runs in this process.
    progress : callable or None
        ``progress(done, total, case, wall_time_s)`` after each case finishes (in completion
        order, in this process).
    vehicle : Vehicle or None
        ``None``: DROP-Sphere.
    cases : sequence of Case or None
        ``None``: :func:`table1_cases` (the 20 cases of Table I).
    settings : SimulationSettings or None
        Closed-loop settings for every case.

    Returns
    -------
    Table1Run
        Rows in the order of ``cases`` (independent of ``jobs`` and of completion order).

    Raises
    ------
    ValueError
        ``jobs < 1``.
    Exception
        The first exception raised by a case; cases not started yet are cancelled.
    """
    cases = list(table1_cases() if cases is None else cases)
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    total = len(cases)
    rows: list[dict | None] = [None] * total
    walls: list[float] = [math.nan] * total
    results: dict[Case, SimulationResult] = {}

    def collect(index: int, row: dict, wall: float, done: int) -> None:
        result = row.pop("result", None)
        if result is not None:
            results[cases[index]] = result
        rows[index] = row
        walls[index] = wall
        if progress is not None:
            progress(done, total, cases[index], wall)

    if jobs == 1 or total <= 1:
        for i, case in enumerate(cases):
            collect(*_run_case_worker(i, case, vehicle, settings), done=i + 1)
    else:
        pool = ProcessPoolExecutor(max_workers=min(jobs, total))
        try:
            pending: set[Future] = {pool.submit(_run_case_worker, i, case, vehicle, settings)
                                    for i, case in enumerate(cases)}
            done = 0
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                # several may finish together: report them in case order
                for fut in sorted(finished, key=lambda f: f.result()[0]):
                    done += 1
                    collect(*fut.result(), done=done)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    ordered_results = {c: results[c] for c in cases if c in results}
    return Table1Run(cases=cases, rows=[r for r in rows if r is not None],
                     results=ordered_results, wall_time_s=walls)


# ---------------------------------------------------------------------- the paper's table
def load_paper_table(path: Path | str | None = None) -> list[dict]:
    """Read the paper's Table I.

    Parameters
    ----------
    path : path-like or None
        A CSV with exactly :data:`PAPER_COLUMNS`; ``None`` reads the copy shipped with auvpf
        (``auvpf/data/paper_table1.csv``).

    Returns
    -------
    list of dict
        One row per case: currents (m/s), energy (J), travel time (s) and 3D cross-track
        error (m) as floats; mission and method as str.

    Raises
    ------
    InputError
        Missing file, wrong header, non-numeric or non-finite value, empty table.
    """
    if path is None:
        source = "auvpf/data/paper_table1.csv"
        text = resources.files("auvpf").joinpath("data/paper_table1.csv").read_text("utf-8")
    else:
        source = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError(source, "", "file not found") from None
        except IsADirectoryError:
            raise InputError(source, "", "is a directory, expected a file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(source, "", f"cannot read: {exc}") from None
    lines = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    if not lines:
        raise InputError(source, "", "empty file")
    header = [h.strip() for h in lines[0]]
    if tuple(header) != PAPER_COLUMNS:
        raise InputError(source, "header",
                         f"expected {','.join(PAPER_COLUMNS)}, got {','.join(header)}")
    rows = []
    for lineno, cells in enumerate(lines[1:], start=2):
        if len(cells) != len(PAPER_COLUMNS):
            raise InputError(source, f"line {lineno}",
                             f"expected {len(PAPER_COLUMNS)} values, got {len(cells)}")
        row: dict = {}
        for name, cell in zip(PAPER_COLUMNS, cells, strict=True):
            cell = cell.strip()
            if name in ("mission", "method"):
                if not cell:
                    raise InputError(source, f"line {lineno}: {name}", "empty")
                row[name] = cell
                continue
            try:
                value = float(cell)
            except ValueError:
                raise InputError(source, f"line {lineno}: {name}",
                                 f"expected a number, got {cell!r}") from None
            if not math.isfinite(value):
                raise InputError(source, f"line {lineno}: {name}",
                                 f"expected a finite number, got {cell!r}")
            row[name] = value
        rows.append(row)
    if not rows:
        raise InputError(source, "", "no data rows")
    return rows


# ---------------------------------------------------------------------- comparison
def _number(value) -> float | None:
    """``value`` as a finite float, or None (missing, None, NaN, inf, non-numeric)."""
    if value is None or isinstance(value, bool):
        return None
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) else None


def percent_difference(ours, paper) -> float | None:
    """``100 (ours - paper) / paper`` (%), None if either is missing or ``paper == 0``."""
    a, b = _number(ours), _number(paper)
    if a is None or b is None or b == 0.0:
        return None
    return 100.0 * (a - b) / b


def energy_saving(proposed_J, los_J) -> float | None:
    """Saving of the proposed method over LOS, ``100 (E_los - E_proposed) / E_los`` (%)."""
    p, q = _number(proposed_J), _number(los_J)
    if p is None or q is None or q == 0.0:
        return None
    return 100.0 * (q - p) / q


def _row_key(row: Mapping) -> tuple:
    return (str(row["mission"]), str(row["method"]),
            *current_key((row["current_x_mps"], row["current_y_mps"])))


def _case_key(row: Mapping) -> tuple:
    return (*current_key((row["current_x_mps"], row["current_y_mps"])), str(row["mission"]))


def compare_with_paper(rows: Iterable[Mapping], paper: Iterable[Mapping] | None = None
                       ) -> list[dict]:
    """Our rows with the paper's values, the differences and the per-case savings.

    Parameters
    ----------
    rows : iterable of mapping
        Our rows (:func:`run_case`): ``mission``, ``method``, ``current_x_mps``,
        ``current_y_mps``, ``energy_J``, ``travel_time_s``, ``cross_track_m``, ``completed``.
    paper : iterable of mapping or None
        The paper's rows (:func:`load_paper_table`); ``None`` loads the shipped copy.

    Returns
    -------
    list of dict
        Copies of ``rows`` in the same order, each with

        * ``paper_energy_J``, ``paper_travel_time_s``, ``paper_cross_track_m``: the paper's
          values for the same mission, method and current (None if the paper has no such
          case);
        * ``energy_diff_pct``, ``travel_time_diff_pct``, ``cross_track_diff_pct``:
          :func:`percent_difference` of ours against the paper's (None where either is
          missing);
        * ``energy_saving_pct``: our saving of proposed over LOS for this row's case (same
          current and mission), None unless both our runs completed;
          ``paper_energy_saving_pct``: the same from the paper's table.
    """
    paper_rows = load_paper_table() if paper is None else list(paper)
    paper_by_key = {_row_key(p): p for p in paper_rows}
    out = []
    for row in rows:
        new = dict(row)
        ref = paper_by_key.get(_row_key(row))
        for ours_key, paper_key, diff_key in METRICS:
            new[paper_key] = None if ref is None else _number(ref.get(ours_key))
            new[diff_key] = percent_difference(row.get(ours_key), new[paper_key])
        out.append(new)
    by_case: dict[tuple, dict[str, dict]] = {}
    for new in out:
        by_case.setdefault(_case_key(new), {})[str(new["method"])] = new
    for pair in by_case.values():
        prop, los = pair.get("proposed"), pair.get("los")
        ours = paper_saving = None
        if prop is not None and los is not None:
            if prop.get("completed", True) and los.get("completed", True):
                ours = energy_saving(prop.get("energy_J"), los.get("energy_J"))
            paper_saving = energy_saving(prop["paper_energy_J"], los["paper_energy_J"])
        for new in pair.values():
            new["energy_saving_pct"] = ours
            new["paper_energy_saving_pct"] = paper_saving
    return out


def savings_summary(compared: Sequence[Mapping]) -> dict:
    """Per-case savings of proposed over LOS and their averages, ours and the paper's.

    Parameters
    ----------
    compared : sequence of mapping
        Output of :func:`compare_with_paper`.

    Returns
    -------
    dict
        ``cases``: list of ``{current_x_mps, current_y_mps, mission, energy_saving_pct,
        paper_energy_saving_pct}`` in first-appearance order;
        ``mean_saving_pct`` / ``paper_mean_saving_pct``: mean of the per-case savings (%);
        ``summed_saving_pct`` / ``paper_summed_saving_pct``: saving on the summed energies of
        the same cases (%); ``n_cases`` / ``paper_n_cases``: cases that entered each average
        (ours: both runs completed; the paper's: both values known); ``n_cases_total``;
        ``paper_text_average_saving_pct``: 13.81, what the paper's text states.
        An average over no case is None.
    """
    cases: dict[tuple, dict] = {}
    for row in compared:
        key = _case_key(row)
        entry = cases.setdefault(key, {
            "current_x_mps": float(row["current_x_mps"]),
            "current_y_mps": float(row["current_y_mps"]),
            "mission": str(row["mission"]),
            "energy_saving_pct": row.get("energy_saving_pct"),
            "paper_energy_saving_pct": row.get("paper_energy_saving_pct"),
            "energies": {}, "paper_energies": {}})
        entry["energies"][str(row["method"])] = _number(row.get("energy_J"))
        entry["paper_energies"][str(row["method"])] = _number(row.get("paper_energy_J"))

    def averages(saving_key: str, energy_key: str) -> tuple[float | None, float | None, int]:
        used = [c for c in cases.values() if c[saving_key] is not None]
        if not used:
            return None, None, 0
        mean = sum(c[saving_key] for c in used) / len(used)
        prop = sum(c[energy_key]["proposed"] for c in used)
        los = sum(c[energy_key]["los"] for c in used)
        return mean, energy_saving(prop, los), len(used)

    mean, summed, n = averages("energy_saving_pct", "energies")
    p_mean, p_summed, p_n = averages("paper_energy_saving_pct", "paper_energies")
    return {
        "cases": [{k: v for k, v in c.items() if k not in ("energies", "paper_energies")}
                  for c in cases.values()],
        "mean_saving_pct": mean, "summed_saving_pct": summed, "n_cases": n,
        "paper_mean_saving_pct": p_mean, "paper_summed_saving_pct": p_summed,
        "paper_n_cases": p_n, "n_cases_total": len(cases),
        "paper_text_average_saving_pct": PAPER_TEXT_AVERAGE_SAVING_PCT,
    }


def table1_csv_rows(compared: Iterable[Mapping]) -> list[dict]:
    """Rows of ``table1.csv`` (:data:`TABLE1_CSV_COLUMNS`) from :func:`compare_with_paper`."""
    return [{c: row.get(c) for c in TABLE1_CSV_COLUMNS} for row in compared]


# ---------------------------------------------------------------------- formatting
#: (our key, paper key, diff key, header, unit, decimals) of the formatted tables.
_COLUMNS = (
    ("energy_J", "paper_energy_J", "energy_diff_pct", "Energy", "J", 1),
    ("travel_time_s", "paper_travel_time_s", "travel_time_diff_pct", "Travel time", "s", 1),
    ("cross_track_m", "paper_cross_track_m", "cross_track_diff_pct", "Cross-track", "m", 4),
)
_NA = "n/a"


def _fmt(value, decimals: int, signed: bool = False) -> str:
    x = _number(value)
    if x is None:
        return _NA
    return f"{x:+.{decimals}f}" if signed else f"{x:.{decimals}f}"


def _comparison_cells(compared: Sequence[Mapping]) -> tuple[list[str], list[list[str]]]:
    header = ["Current [Vx, Vy] (m/s)", "Mission", "Method"]
    for _o, _p, _d, name, unit, _n in _COLUMNS:
        header += [f"{name} ({unit})", f"paper ({unit})", "diff (%)"]
    header.append("Completed")
    body = []
    for row in compared:
        cells = [format_current((row["current_x_mps"], row["current_y_mps"])),
                 str(row["mission"]), str(row["method"])]
        for ours, paper, diff, _name, _unit, decimals in _COLUMNS:
            cells += [_fmt(row.get(ours), decimals), _fmt(row.get(paper), decimals),
                      _fmt(row.get(diff), 1, signed=True)]
        cells.append("yes" if row.get("completed") else "no")
        body.append(cells)
    return header, body


def _savings_cells(summary: Mapping) -> tuple[list[str], list[list[str]]]:
    header = ["Current [Vx, Vy] (m/s)", "Mission", "Saving (%)", "paper (%)"]
    body = [[format_current((c["current_x_mps"], c["current_y_mps"])), c["mission"],
             _fmt(c["energy_saving_pct"], 2), _fmt(c["paper_energy_saving_pct"], 2)]
            for c in summary["cases"]]
    return header, body


def _average_lines(summary: Mapping) -> list[str]:
    n, pn, total = summary["n_cases"], summary["paper_n_cases"], summary["n_cases_total"]
    return [
        f"Mean of the per-case savings: ours {_fmt(summary['mean_saving_pct'], 2)} % "
        f"({n}/{total} cases), paper's Table I {_fmt(summary['paper_mean_saving_pct'], 2)} % "
        f"({pn}/{total} cases)",
        f"Saving on the summed energies: ours {_fmt(summary['summed_saving_pct'], 2)} %, "
        f"paper's Table I {_fmt(summary['paper_summed_saving_pct'], 2)} %",
        f"(The paper's text states an average saving of "
        f"{summary['paper_text_average_saving_pct']:.2f} %, which neither average of its "
        f"own Table I reproduces.)",
    ]


def _markdown_table(header: list[str], body: list[list[str]], numeric_from: int) -> list[str]:
    align = ["---" if i < numeric_from else "---:" for i in range(len(header))]
    return ["| " + " | ".join(r) + " |" for r in (header, align, *body)]


def format_comparison_markdown(compared: Sequence[Mapping], summary: Mapping | None = None
                               ) -> str:
    """The comparison as Markdown: our value, the paper's value, difference (%) per cell.

    Parameters
    ----------
    compared : sequence of mapping
        Output of :func:`compare_with_paper`.
    summary : mapping or None
        Output of :func:`savings_summary` (computed from ``compared`` if None).

    Returns
    -------
    str
        A results table, a savings table and the two averages.
    """
    summary = savings_summary(compared) if summary is None else summary
    header, body = _comparison_cells(compared)
    lines = ["# Table I: ours vs the paper", "",
             "Difference = 100 (ours - paper) / paper. Energy in J, travel time in s, 3D "
             "cross-track error in m (mean distance to the active segment farther than 2 m "
             "from its waypoints).", ""]
    lines += _markdown_table(header, body, numeric_from=3)
    lines += ["", "## Energy saving of the proposed method over 3D LOS", "",
              "Saving = 100 (E_los - E_proposed) / E_los.", ""]
    s_header, s_body = _savings_cells(summary)
    lines += _markdown_table(s_header, s_body, numeric_from=2)
    lines += [""] + [f"- {line}" for line in _average_lines(summary)]
    return "\n".join(lines) + "\n"


def _text_table(header: list[str], body: list[list[str]], numeric_from: int) -> list[str]:
    widths = [max(len(r[i]) for r in (header, *body)) for i in range(len(header))]

    def line(cells):
        return "  ".join(c.ljust(w) if i < numeric_from else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    return [line(header), "  ".join("-" * w for w in widths)] + [line(r) for r in body]


def format_comparison_text(compared: Sequence[Mapping], summary: Mapping | None = None) -> str:
    """The comparison as a plain-text table for the terminal (same content as Markdown).

    Parameters
    ----------
    compared : sequence of mapping
        Output of :func:`compare_with_paper`.
    summary : mapping or None
        Output of :func:`savings_summary` (computed from ``compared`` if None).
    """
    summary = savings_summary(compared) if summary is None else summary
    header, body = _comparison_cells(compared)
    lines = ["Table I: ours vs the paper (diff = 100 (ours - paper) / paper)", ""]
    lines += _text_table(header, body, numeric_from=3)
    lines += ["", "Energy saving of proposed over LOS, 100 (E_los - E_proposed) / E_los", ""]
    s_header, s_body = _savings_cells(summary)
    lines += _text_table(s_header, s_body, numeric_from=2)
    lines += [""] + _average_lines(summary)
    return "\n".join(lines) + "\n"
