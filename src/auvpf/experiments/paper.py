"""The paper's Table I, and our rows set against it: differences and energy savings.

The paper's rows (:func:`load_paper_table`, a copy of ``shared/paper/table1.csv`` shipped as
package data ``auvpf/data/paper_table1.csv``) are joined with our cases on
:class:`~auvpf.experiments.cases.CaseKey` ``(mission name, method, current)``, built from each
:class:`~auvpf.experiments.cases.Case` and from each paper row (:func:`paper_key`); the
currents are compared as :class:`~auvpf.currents.ConstantCurrent` objects, exactly (the
paper's and our currents are the same decimal literals), never rounded.

Definitions (all in %):

* difference of a cell: ``100 (ours - paper) / paper``;
* saving of a pair (one current, one mission): ``100 (E_los - E_proposed) / E_los``;
* eco's savings in a pair (not in the paper): ``100 (E_los - E_eco) / E_los`` and
  ``100 (E_proposed - E_eco) / E_proposed``, and over all pairs the ratio of the summed
  energies ``sum E_eco / sum E_proposed``;
* average saving, two ways: the mean of the per-pair savings, and the saving on the summed
  energies ``100 (sum E_los - sum E_proposed) / sum E_los``.

The paper's text states an average saving of 13.81 % (:data:`PAPER_TEXT_AVERAGE_SAVING_PCT`);
its own Table I gives 19.66 % as the mean of the per-pair savings and 18.69 % on the summed
energies. Our averages are compared with the ones computed from the paper's table.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import NamedTuple

from ..currents import ConstantCurrent
from ..inputs import InputError
from .cases import Case, CaseKey

#: Average energy saving stated in the paper's text (%), for reference.
PAPER_TEXT_AVERAGE_SAVING_PCT = 13.81


class Metric(NamedTuple):
    """A compared metric of Table I: its keys and how it is shown."""

    #: Our key (in :func:`auvpf.metrics.summarize`'s rows and the paper's table).
    key: str
    #: The paper's value of it in a compared row.
    paper_key: str
    #: Its difference ``100 (ours - paper) / paper`` (%) in a compared row.
    diff_key: str
    #: Column title and SI unit in the rendered tables.
    title: str
    unit: str
    #: Decimals shown.
    decimals: int


#: The compared metrics, in column order: the one table of metric keys.
METRICS: tuple[Metric, ...] = (
    Metric("energy_J", "paper_energy_J", "energy_diff_pct", "Energy", "J", 1),
    Metric("travel_time_s", "paper_travel_time_s", "travel_time_diff_pct", "Travel time", "s",
           1),
    Metric("cross_track_m", "paper_cross_track_m", "cross_track_diff_pct", "Cross-track", "m",
           4),
)
#: Columns of the paper's table (``paper_table1.csv``): the case, then the metrics.
PAPER_COLUMNS: tuple[str, ...] = (
    "current_x_mps", "current_y_mps", "mission", "method", *(m.key for m in METRICS))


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


def paper_key(row: Mapping) -> CaseKey:
    """The :class:`~auvpf.experiments.cases.CaseKey` of a paper row (its current exactly)."""
    return CaseKey(str(row["mission"]), str(row["method"]),
                   ConstantCurrent(row["current_x_mps"], row["current_y_mps"]))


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


def _check_aligned(cases: Sequence[Case], rows: Sequence) -> None:
    if len(cases) != len(rows):
        raise ValueError(f"expected one row per case, got {len(rows)} rows for "
                         f"{len(cases)} cases")


def compare_with_paper(cases: Sequence[Case], rows: Sequence[Mapping],
                       paper: Iterable[Mapping] | None = None) -> list[dict]:
    """Our rows with the paper's values, the differences and the per-pair savings.

    Parameters
    ----------
    cases : sequence of Case
        The case of each row; rows are matched with the paper's on :attr:`Case.key`.
    rows : sequence of mapping
        Our rows (:func:`auvpf.experiments.runs.run_case`), one per case:
        ``energy_J``, ``travel_time_s``, ``cross_track_m``, ``completed`` ...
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
        * ``energy_saving_pct``: our saving of proposed over LOS for this row's pair (same
          mission and current), None unless both our runs completed;
          ``paper_energy_saving_pct``: the same from the paper's table;
        * ``eco_saving_vs_los_pct``, ``eco_saving_vs_proposed_pct``: eco's saving over LOS and
          over proposed for the pair, None unless eco and that method both completed (and
          for a pair without eco). The paper has no eco values.

    Raises
    ------
    ValueError
        ``cases`` and ``rows`` differ in length.
    """
    _check_aligned(cases, rows)
    paper_rows = load_paper_table() if paper is None else list(paper)
    paper_by_key = {paper_key(p): p for p in paper_rows}
    out = []
    for case, row in zip(cases, rows, strict=True):
        new = dict(row)
        ref = paper_by_key.get(case.key)
        for metric in METRICS:
            new[metric.paper_key] = None if ref is None else _number(ref.get(metric.key))
            new[metric.diff_key] = percent_difference(row.get(metric.key),
                                                      new[metric.paper_key])
        out.append(new)
    by_pair: dict[tuple, dict[str, dict]] = {}
    for case, new in zip(cases, out, strict=True):
        by_pair.setdefault(case.key.pair, {})[case.method] = new
    for pair in by_pair.values():
        prop, los = pair.get("proposed"), pair.get("los")
        ours = paper_saving = None
        if prop is not None and los is not None:
            if prop.get("completed", True) and los.get("completed", True):
                ours = energy_saving(prop.get("energy_J"), los.get("energy_J"))
            paper_saving = energy_saving(prop["paper_energy_J"], los["paper_energy_J"])
        eco = pair.get("eco")
        versus = {}
        for method in ("los", "proposed"):
            other = pair.get(method)
            versus[method] = None
            if eco is not None and other is not None and eco.get("completed", True) \
                    and other.get("completed", True):
                versus[method] = energy_saving(eco.get("energy_J"), other.get("energy_J"))
        for new in pair.values():
            new["energy_saving_pct"] = ours
            new["paper_energy_saving_pct"] = paper_saving
            new["eco_saving_vs_los_pct"] = versus["los"]
            new["eco_saving_vs_proposed_pct"] = versus["proposed"]
    return out


def savings_summary(cases: Sequence[Case], compared: Sequence[Mapping]) -> dict:
    """Per-pair savings of proposed over LOS and their averages, ours and the paper's.

    Parameters
    ----------
    cases : sequence of Case
        The case of each compared row (the same as given to :func:`compare_with_paper`).
    compared : sequence of mapping
        Output of :func:`compare_with_paper`.

    Returns
    -------
    dict
        ``cases``: list of ``{current_x_mps, current_y_mps, mission, energy_saving_pct,
        paper_energy_saving_pct}``, one per (mission, current) pair in first-appearance
        order; ``mean_saving_pct`` / ``paper_mean_saving_pct``: mean of the per-pair savings
        (%); ``summed_saving_pct`` / ``paper_summed_saving_pct``: saving on the summed
        energies of the same pairs (%); ``n_cases`` / ``paper_n_cases``: pairs that entered
        each average (ours: both runs completed; the paper's: both values known);
        ``n_cases_total``; ``paper_text_average_saving_pct``: 13.81, what the paper's text
        states. An average over no pair is None.

        With eco cases also: each pair's ``eco_saving_vs_los_pct`` and
        ``eco_saving_vs_proposed_pct``; ``eco_mean_saving_vs_los_pct``,
        ``eco_mean_saving_vs_proposed_pct`` (means over the pairs where each is known),
        ``eco_energy_ratio`` (``sum E_eco / sum E_proposed`` over the pairs where eco and
        proposed both completed) and ``eco_n_cases`` (those pairs). Without eco these keys
        are absent.

    Raises
    ------
    ValueError
        ``cases`` and ``compared`` differ in length.
    """
    _check_aligned(cases, compared)
    pairs: dict[tuple, dict] = {}
    for case, row in zip(cases, compared, strict=True):
        entry = pairs.setdefault(case.key.pair, {
            "current_x_mps": case.current.vx,
            "current_y_mps": case.current.vy,
            "mission": case.mission.name,
            "energy_saving_pct": row.get("energy_saving_pct"),
            "paper_energy_saving_pct": row.get("paper_energy_saving_pct"),
            "eco_saving_vs_los_pct": row.get("eco_saving_vs_los_pct"),
            "eco_saving_vs_proposed_pct": row.get("eco_saving_vs_proposed_pct"),
            "energies": {}, "paper_energies": {}})
        entry["energies"][case.method] = _number(row.get("energy_J"))
        entry["paper_energies"][case.method] = _number(row.get("paper_energy_J"))

    def averages(saving_key: str, energy_key: str) -> tuple[float | None, float | None, int]:
        used = [p for p in pairs.values() if p[saving_key] is not None]
        if not used:
            return None, None, 0
        mean = sum(p[saving_key] for p in used) / len(used)
        prop = sum(p[energy_key]["proposed"] for p in used)
        los = sum(p[energy_key]["los"] for p in used)
        return mean, energy_saving(prop, los), len(used)

    mean, summed, n = averages("energy_saving_pct", "energies")
    p_mean, p_summed, p_n = averages("paper_energy_saving_pct", "paper_energies")
    has_eco = any("eco" in p["energies"] for p in pairs.values())
    out = {
        "cases": [{k: v for k, v in p.items()
                   if k not in ("energies", "paper_energies")
                   and (has_eco or not k.startswith("eco_"))}
                  for p in pairs.values()],
        "mean_saving_pct": mean, "summed_saving_pct": summed, "n_cases": n,
        "paper_mean_saving_pct": p_mean, "paper_summed_saving_pct": p_summed,
        "paper_n_cases": p_n, "n_cases_total": len(pairs),
        "paper_text_average_saving_pct": PAPER_TEXT_AVERAGE_SAVING_PCT,
    }
    if has_eco:
        for versus in ("los", "proposed"):
            key = f"eco_saving_vs_{versus}_pct"
            known = [p[key] for p in pairs.values() if p[key] is not None]
            out[f"eco_mean_saving_vs_{versus}_pct"] = sum(known) / len(known) if known else None
        used = [p for p in pairs.values() if p["eco_saving_vs_proposed_pct"] is not None]
        prop = sum(p["energies"]["proposed"] for p in used)
        out["eco_energy_ratio"] = sum(p["energies"]["eco"] for p in used) / prop \
            if used and prop else None
        out["eco_n_cases"] = len(used)
    return out
