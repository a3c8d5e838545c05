"""``auvpf table1``: the paper's Table I (and eco's rows), compared with the paper."""

from __future__ import annotations

import argparse
import re
from typing import TextIO

from ..inputs import MAX_JOBS, parse_jobs
from .common import (
    COMPILING_MESSAGE,
    EXIT_INCOMPLETE,
    _import_plots,
    _note,
    _note_replaced,
    previous_outputs,
)

#: The fixed files ``auvpf table1`` writes into ``--out``.
TABLE1_OUTPUTS = ("table1.csv", "table1.md")


def add_parser(sub) -> None:
    """The ``table1`` subcommand's arguments."""
    t1 = sub.add_parser(
        "table1", help="run the 20 cases of the paper's Table I (and eco's 10) and compare "
                       "with the paper",
        description="Run the 20 cases of Table I (5 currents x 2 missions x 2 methods), and "
                    "the same 10 with our eco method, and write table1.csv, table1.md and the "
                    "figures of the [0.0417, 0.0963] case.")
    t1.add_argument("--out", default="results", metavar="DIR",
                    help="output folder (default: results/)")
    t1.add_argument("--jobs", default=None, metavar="N",
                    help=f"worker processes, 1 to {MAX_JOBS} (default: min(2, CPUs); never "
                         f"more than the cases)")


class Progress:
    """Progress of the Table I cases on a stream: a bar on a TTY, plain lines otherwise.

    Each case is reported with its outcome and the time it simulated (s), never the wall
    time: ``[3/20] lawnmower proposed [0.0417, 0.0963]: completed, 981.4 s simulated``.

    Parameters
    ----------
    stream : text stream
        Usually ``sys.stderr``.
    tty : bool or None
        Force the bar (True) or the plain lines (False); None asks ``stream.isatty()``.
    width : int
        Characters of the bar.
    """

    def __init__(self, stream: TextIO, tty: bool | None = None, width: int = 30):
        self.stream = stream
        self.tty = bool(stream.isatty()) if tty is None else tty
        self.width = width

    def __call__(self, done: int, total: int, case, row: dict) -> None:
        """Report that ``case`` finished (``done`` of ``total``) with the summary ``row``."""
        from ..experiments import format_simulated

        outcome = format_simulated(row)
        if not self.tty:
            self.stream.write(f"[{done}/{total}] {case.label}: {outcome}\n")
        else:
            filled = int(round(self.width * done / max(total, 1)))
            bar = "#" * filled + "." * (self.width - filled)
            self.stream.write(f"\r[{bar}] {done}/{total}  last: {case.label} ({outcome})"
                              f"\x1b[K")
            if done == total:
                self.stream.write("\n")
        self.stream.flush()


def cmd_table1(args: argparse.Namespace, stdout: TextIO, stderr: TextIO) -> int:
    """``auvpf table1``: the 20 cases, the comparison with the paper, tables and figures.

    Returns :data:`EXIT_INCOMPLETE` (3) when a case did not complete; the outputs are written
    all the same (the tables mark the case), and stderr has one ``incomplete:`` line per such
    case saying why.
    """
    from .. import experiments as ex
    from ..io import OutputSet, prepare_output

    jobs = parse_jobs(args.jobs)
    out_dir = prepare_output(args.out, names=TABLE1_OUTPUTS)  # checked, probed and locked
    replaced = previous_outputs(out_dir, TABLE1_OUTPUTS)
    paper = ex.load_paper_table()
    plot_trajectory, plot_energy_by_dof, _ = _import_plots()

    run = ex.run_table1(jobs=jobs, progress=Progress(stderr),
                        cases=ex.table1_cases(methods=ex.TABLE1_ALL_METHODS),
                        on_compile=lambda: _note(stderr, COMPILING_MESSAGE))
    compared = ex.compare_with_paper(run.cases, run.rows, paper)
    summary = ex.savings_summary(run.cases, compared)
    stdout.write(ex.format_comparison_text(compared, summary))

    with OutputSet(out_dir) as out:
        out.write_csv("table1.csv", ex.table1_csv_rows(compared), ex.TABLE1_CSV_COLUMNS)
        out.write_text("table1.md", ex.format_comparison_markdown(compared, summary))
        for mission in run.missions:
            results = run.results_for(mission, ex.FIGURE_CURRENT)
            if not results:
                continue
            stem = re.sub(r"[^\w.-]", "_", mission.name)
            plot_trajectory(results, mission, out.path(f"trajectory_{stem}.png"))
            plot_energy_by_dof(run.rows_for(mission, ex.FIGURE_CURRENT),
                               out.path(f"energy_by_dof_{stem}.png"))
    _note_replaced(stderr, out_dir, replaced)
    stdout.write(f"\nwritten to {out_dir}: table1.csv, table1.md, trajectory_*.png, "
                 f"energy_by_dof_*.png\n")
    incomplete = run.incomplete()
    for case, row in incomplete:
        stderr.write(f"incomplete: {ex.format_incomplete(case, row)}\n")
    return EXIT_INCOMPLETE if incomplete else 0
