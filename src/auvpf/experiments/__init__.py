"""The paper's Table I experiment (Sec. IV-B): 5 currents x 2 missions x 2 methods, and eco.

``auvpf table1`` also runs our third method, ``eco`` (:data:`TABLE1_ALL_METHODS`), in the
same cases; :func:`table1_cases` lists the paper's 20 by default.

Data flow, one module per step:

* :mod:`~auvpf.experiments.cases`: :func:`table1_cases` lists the 20 cases in the paper's
  order (current, then mission, then method); a :class:`Case` holds its
  :class:`~auvpf.missions.Mission` and :class:`~auvpf.currents.ConstantCurrent`;
* :mod:`~auvpf.experiments.runs`: :func:`run_table1` runs them on the package's parallel
  engine (:mod:`auvpf.parallel`), in this process or in worker processes, after
  :func:`warm_up` has compiled the kernels once;
* :mod:`~auvpf.experiments.paper`: :func:`load_paper_table` reads the paper's Table I,
  :func:`compare_with_paper` joins it with our rows on :attr:`Case.key` and
  :func:`savings_summary` computes the energy savings of the proposed method over LOS;
* :mod:`~auvpf.experiments.report`: ``table1.csv`` rows, Markdown and plain text.
"""

from .cases import (
    EXTENSION_METHODS,
    FIGURE_CURRENT,
    TABLE1_ALL_METHODS,
    TABLE1_CURRENTS,
    TABLE1_METHODS,
    TABLE1_MISSIONS,
    Case,
    CaseKey,
    as_current,
    as_mission,
    distinct_missions,
    format_current,
    table1_cases,
)
from .paper import (
    METRICS,
    PAPER_COLUMNS,
    PAPER_TEXT_AVERAGE_SAVING_PCT,
    Metric,
    compare_with_paper,
    energy_saving,
    load_paper_table,
    paper_key,
    percent_difference,
    savings_summary,
)
from .report import (
    TABLE1_CSV_COLUMNS,
    format_comparison_markdown,
    format_comparison_text,
    format_incomplete,
    format_simulated,
    simulated_time_s,
    table1_csv_rows,
)
from .runs import (
    ProgressCallback,
    Table1Run,
    default_jobs,
    run_case,
    run_table1,
    warm_up,
)

__all__ = [
    "EXTENSION_METHODS", "FIGURE_CURRENT", "METRICS", "TABLE1_ALL_METHODS", "PAPER_COLUMNS",
    "PAPER_TEXT_AVERAGE_SAVING_PCT",
    "TABLE1_CSV_COLUMNS", "TABLE1_CURRENTS", "TABLE1_METHODS", "TABLE1_MISSIONS", "Case",
    "CaseKey", "Metric", "ProgressCallback", "Table1Run", "as_current", "as_mission",
    "compare_with_paper", "default_jobs", "distinct_missions", "energy_saving",
    "format_comparison_markdown", "format_comparison_text", "format_current",
    "format_incomplete", "format_simulated", "load_paper_table", "paper_key",
    "percent_difference", "run_case", "run_table1", "savings_summary", "simulated_time_s",
    "table1_cases", "table1_csv_rows", "warm_up",
]
