"""Rendering of the comparison: ``table1.csv`` rows, Markdown, plain text, incomplete cells.

The columns come from the one table of compared metrics,
:data:`auvpf.experiments.paper.METRICS` (keys, title, unit, decimals).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from .cases import Case, format_current
from .paper import METRICS, PAPER_COLUMNS, _number

#: Columns of our ``table1.csv``: the paper's, then ours-only and the paper's values, then
#: eco's savings in the row's pair (empty without eco; the paper has no eco values).
TABLE1_CSV_COLUMNS: tuple[str, ...] = (
    *PAPER_COLUMNS, "completed", *(m.paper_key for m in METRICS), "eco_saving_vs_los_pct",
    "eco_saving_vs_proposed_pct")
_NA = "n/a"


def table1_csv_rows(compared: Iterable[Mapping]) -> list[dict]:
    """Rows of ``table1.csv`` (:data:`TABLE1_CSV_COLUMNS`) from ``compare_with_paper``."""
    return [{c: row.get(c) for c in TABLE1_CSV_COLUMNS} for row in compared]


def _fmt(value, decimals: int, signed: bool = False) -> str:
    x = _number(value)
    if x is None:
        return _NA
    return f"{x:+.{decimals}f}" if signed else f"{x:.{decimals}f}"


def _comparison_cells(compared: Sequence[Mapping]) -> tuple[list[str], list[list[str]]]:
    header = ["Current [Vx, Vy] (m/s)", "Mission", "Method"]
    for m in METRICS:
        header += [f"{m.title} ({m.unit})", f"paper ({m.unit})", "diff (%)"]
    header.append("Completed")
    body = []
    for row in compared:
        cells = [format_current((row["current_x_mps"], row["current_y_mps"])),
                 str(row["mission"]), str(row["method"])]
        for m in METRICS:
            cells += [_fmt(row.get(m.key), m.decimals), _fmt(row.get(m.paper_key), m.decimals),
                      _fmt(row.get(m.diff_key), 1, signed=True)]
        cells.append("yes" if row.get("completed") else "no")
        body.append(cells)
    return header, body


def _savings_cells(summary: Mapping) -> tuple[list[str], list[list[str]]]:
    eco = "eco_energy_ratio" in summary
    header = ["Current [Vx, Vy] (m/s)", "Mission", "Saving (%)", "paper (%)"]
    if eco:
        header += ["Eco vs LOS (%)", "Eco vs proposed (%)"]
    body = []
    for c in summary["cases"]:
        cells = [format_current((c["current_x_mps"], c["current_y_mps"])), c["mission"],
                 _fmt(c["energy_saving_pct"], 2), _fmt(c["paper_energy_saving_pct"], 2)]
        if eco:
            cells += [_fmt(c["eco_saving_vs_los_pct"], 2),
                      _fmt(c["eco_saving_vs_proposed_pct"], 2)]
        body.append(cells)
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
    ] + ([
        f"Eco (not in the paper): mean saving over LOS "
        f"{_fmt(summary['eco_mean_saving_vs_los_pct'], 2)} %, over proposed "
        f"{_fmt(summary['eco_mean_saving_vs_proposed_pct'], 2)} %; summed energy eco / "
        f"proposed {_fmt(summary['eco_energy_ratio'], 3)} ({summary['eco_n_cases']}/{total} "
        f"cases; the paper has no eco values)",
    ] if "eco_energy_ratio" in summary else [])


def _markdown_table(header: list[str], body: list[list[str]], numeric_from: int) -> list[str]:
    align = ["---" if i < numeric_from else "---:" for i in range(len(header))]
    return ["| " + " | ".join(r) + " |" for r in (header, align, *body)]


def format_comparison_markdown(compared: Sequence[Mapping], summary: Mapping) -> str:
    """The comparison as Markdown: our value, the paper's value, difference (%) per cell.

    Parameters
    ----------
    compared : sequence of mapping
        Output of :func:`~auvpf.experiments.paper.compare_with_paper`.
    summary : mapping
        Output of :func:`~auvpf.experiments.paper.savings_summary`.

    Returns
    -------
    str
        A results table, a savings table and the two averages.
    """
    header, body = _comparison_cells(compared)
    lines = ["# Table I: ours vs the paper", "",
             "Difference = 100 (ours - paper) / paper. Energy in J, travel time in s, 3D "
             "cross-track error in m (mean distance to the active segment farther than 2 m "
             "from its waypoints).", ""]
    lines += _markdown_table(header, body, numeric_from=3)
    lines += ["", "## Energy saving of the proposed method over 3D LOS", "",
              "Saving = 100 (E_los - E_proposed) / E_los."
              + (" Eco vs X = 100 (E_X - E_eco) / E_X." if "eco_energy_ratio" in summary
                 else ""), ""]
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


def format_comparison_text(compared: Sequence[Mapping], summary: Mapping) -> str:
    """The comparison as a plain-text table for the terminal (same content as Markdown).

    Parameters
    ----------
    compared : sequence of mapping
        Output of :func:`~auvpf.experiments.paper.compare_with_paper`.
    summary : mapping
        Output of :func:`~auvpf.experiments.paper.savings_summary`.
    """
    header, body = _comparison_cells(compared)
    lines = ["Table I: ours vs the paper (diff = 100 (ours - paper) / paper)", ""]
    lines += _text_table(header, body, numeric_from=3)
    lines += ["", "Energy saving of proposed over LOS, 100 (E_los - E_proposed) / E_los", ""]
    s_header, s_body = _savings_cells(summary)
    lines += _text_table(s_header, s_body, numeric_from=2)
    lines += [""] + _average_lines(summary)
    return "\n".join(lines) + "\n"


def format_simulated(row: Mapping) -> str:
    """``"completed, 981.4 s simulated"``: a run's outcome and its simulated time (s)."""
    return f"{row['termination']}, {simulated_time_s(row):.1f} s simulated"


def format_incomplete(case: Case, row: Mapping) -> str:
    """Why a case did not complete, on one line.

    ``"inspection los [0, 0]: timeout, 3000.0 s simulated, 5/12 waypoints reached"``
    (``missed_waypoints`` also says how many were missed).
    """
    text = (f"{case.label}: {format_simulated(row)}, {row['waypoints_reached']}/"
            f"{row['waypoints_total']} waypoints reached")
    if row.get("missed_waypoints"):
        text += f", {row['missed_waypoints']} missed"
    return text


def simulated_time_s(row: Mapping) -> float:
    """Simulated time of a run (s): its control steps times the control period."""
    return round(int(row["steps"]) * float(row["provenance"]["control_period_s"]), 9)
