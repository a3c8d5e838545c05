"""Command line: ``auvpf table1`` (the paper's Table I and figures) and ``auvpf run`` (one run).

Every input is validated before anything is simulated or written. A bad input ends with one
line on stderr, ``error: <file or argument>: <field>: <what is wrong>``, and exit code 2; no
output file is written. ``--out`` is checked for real before anything is simulated (a file is
created in it and removed; a dangling symbolic link, or a folder where an output file goes, is
refused), and it is locked for the whole command (:class:`auvpf.io.OutputLock`), so a second
run on the same folder stops at once. Outputs are staged and published together
(:class:`auvpf.io.OutputSet`), so a run that fails later writes nothing either (exit code 1).

Besides ``error:`` lines, stderr may carry ``note:`` lines: that the numba kernels are being
compiled (a first run waits about a minute; also when stderr is not a terminal), and that the
outputs of a previous run in ``--out`` were replaced.

An environment fault (a full disk, a closed or full stdout, an output folder that cannot be
written or is in use) is one ``error:`` line on stderr and exit code 1, never a traceback; text
the terminal's encoding cannot show is written with backslash escapes. When ``auvpf`` runs as a
program, an unexpected exception is one ``error: internal error: <type>: <message>`` line
(exit code 1); ``AUVPF_DEBUG=1`` adds its traceback.

SIGINT (Ctrl-C) and SIGTERM end a run cleanly: the staged outputs are deleted, one ``error:``
line is printed and the exit code is 130 or 143 (128 + the signal number, as a shell reports
a process killed by it). Worker processes of ``table1`` are stopped too.

Exit codes
----------
0
    completed.
3
    the run ended without completing (outputs written; the summary says why).
2
    bad input or usage (nothing written).
1
    an internal error or an environment fault (one ``error:`` line), e.g. a full disk, stdout
    closed (the outputs are written, the line says where), or ``--out`` in use by another run
    (nothing written: the input is fine, try again later).
130, 143
    interrupted (SIGINT), terminated (SIGTERM); nothing written.

``table1`` exits with 3 when a case did not complete (one ``incomplete:`` line per case on
stderr); its worker processes also end when the main process is killed outright (SIGKILL).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import traceback
from collections.abc import Sequence
from typing import TextIO

from .. import __version__
from ..inputs import InputError, parse_jobs
from ..workers import Terminated
from .common import (
    COMPILING_MESSAGE,
    EXIT_INCOMPLETE,
    MAX_SIMULATED_TIME_S,
    _one_line,
    check_current_speed,
    check_time_limit,
    parse_max_time,
    previous_outputs,
)
from .plan import PLAN_OUTPUTS, cmd_plan
from .plan import add_parser as add_plan_parser
from .run import RUN_OUTPUTS, cmd_run, format_run_summary, incomplete_reason
from .run import add_parser as add_run_parser
from .signals import (
    EXIT_SIGINT,
    EXIT_SIGTERM,
    _fill_closed_standard_fds,
    _internal_error,
    _os_error_line,
    _safe_standard_streams,
    _signal_handlers,
)
from .table1 import TABLE1_OUTPUTS, Progress, cmd_table1
from .table1 import add_parser as add_table1_parser

__all__ = ["COMPILING_MESSAGE", "EXIT_CODES_HELP", "EXIT_INCOMPLETE", "EXIT_SIGINT",
           "EXIT_SIGTERM", "MAX_SIMULATED_TIME_S", "PLAN_OUTPUTS", "RUN_OUTPUTS",
           "TABLE1_OUTPUTS", "Progress", "build_parser", "check_current_speed",
           "check_time_limit", "cmd_plan", "cmd_run", "cmd_table1", "format_run_summary",
           "incomplete_reason", "main", "parse_jobs", "parse_max_time", "previous_outputs"]

#: The exit codes, as ``auvpf --help`` lists them.
EXIT_CODES_HELP = """\
exit codes:
  0         completed
  3         the run ended without completing (outputs written; the summary says why)
  2         bad input or usage (nothing written)
  1         internal error or environment fault, one 'error:' line on stderr: e.g. a
            full disk, stdout closed (outputs written, the line says where), --out in
            use by another auvpf run (nothing written; try again later)
  130, 143  interrupted (SIGINT), terminated (SIGTERM); nothing written

Set AUVPF_DEBUG=1 to get the traceback of an internal error."""


class _ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line ``error: ...`` usage errors (exit code 2)."""

    def error(self, message: str):
        """Print ``error: <message>`` on one line and exit with code 2."""
        self.exit(2, f"error: {_one_line(message)} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``auvpf`` argument parser with its subcommands (table1, run, plan, bench, sweep)."""
    parser = _ArgumentParser(
        prog="auvpf",
        description="Energy-optimal 3D path following of an AUV under ocean currents: "
                    "reproduce the paper's Table I or run one mission.",
        epilog=EXIT_CODES_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"auvpf {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_ArgumentParser)
    sub.required = True

    add_table1_parser(sub)
    add_run_parser(sub)
    add_plan_parser(sub)

    bench = sub.add_parser(
        "bench", help="run the benchmark suite, write bench/results.json (--quick: "
                      "results/bench_quick.json)",
        description="Time the controller step, the plant, Table I and the waypoint-count "
                    "scaling, and compare our MPC with CasADi + IPOPT and do-mpc on the same "
                    "problems (those two need the optional extra: pip install 'auvpf[bench]').")
    from ..bench.command import add_arguments as add_bench_arguments

    add_bench_arguments(bench)

    from ..studies.command import add_parser as add_sweep_parser

    add_sweep_parser(sub)
    return parser


def _join_negative_values(argv: list[str], options: Sequence[str] = ("--current", "--origin")
                          ) -> list[str]:
    """Turn ``--current -0.05,0.1`` into ``--current=-0.05,0.1``.

    argparse takes a value that starts with ``-`` and is not a plain number for an option and
    stops with "expected one argument"; a current pair often starts with a minus sign.
    """
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if arg in options and i + 1 < len(argv) and re.match(r"-[\d.]", argv[i + 1]):
            out.append(f"{arg}={argv[i + 1]}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out


def main(argv: Sequence[str] | None = None, *,
         report_internal_errors: bool | None = None) -> int:
    """Run the ``auvpf`` command line.

    Parameters
    ----------
    argv : sequence of str or None
        Arguments without the program name; None reads ``sys.argv[1:]``.
    report_internal_errors : bool or None
        Turn an unexpected exception into one ``error: internal error: ...`` line and exit
        code 1 (True), or let it propagate (False). None: True when ``argv`` is None (``auvpf``
        run as a program), False when called with arguments (from Python, e.g. tests).

    Returns
    -------
    int
        Exit code: 0 completed, 3 ended without completing (outputs written), 2 bad input or
        usage, 1 internal error or environment fault (a full disk, stdout closed, ``--out`` in
        use by another run ...), 130 interrupted (SIGINT), 143 terminated (SIGTERM).
    """
    from ..io import RunningCommand

    if report_internal_errors is None:
        report_internal_errors = argv is None
    _fill_closed_standard_fds()
    with _safe_standard_streams() as (stdout, stderr), RunningCommand() as command:
        try:
            with command.cleanup:  # the output lock (auvpf.io.prepare_output)
                code = _main(argv, stdout, stderr, report_internal_errors)
        except OSError as exc:  # releasing the lock failed
            stderr.write(_os_error_line(exc))
            code = 1
        stdout.flush()
        if stdout.error is not None and code in _EXIT_OUTPUTS_WRITTEN:
            where = f"; outputs are in {command.out_dir}" if command.out_dir else ""
            stderr.write(f"error: cannot write to stdout ({stdout.error}){where}\n")
            code = 1
    return code


#: Exit codes after which the outputs are published (a failed stdout turns them into 1).
_EXIT_OUTPUTS_WRITTEN = (0, 3)


def _main(argv: Sequence[str] | None, stdout: TextIO, stderr: TextIO,
          report_internal_errors: bool) -> int:
    """:func:`main` once the standard streams are safe: parse, run, map exceptions to codes."""
    from ..io import OutputError

    parser = build_parser()
    try:
        args = parser.parse_args(_join_negative_values(
            list(sys.argv[1:] if argv is None else argv)))
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code) if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    newline = "\n" if stderr.isatty() else ""  # end the line of the terminal's "^C"
    with _signal_handlers():
        try:
            if args.command == "run":
                return cmd_run(args, stdout)
            if args.command == "plan":
                return cmd_plan(args, stdout, stderr)
            if args.command == "sweep":
                from ..studies.command import cmd_sweep
                return cmd_sweep(args, stdout, stderr)
            if args.command == "bench":
                from ..bench.suite import run as bench_run

                return bench_run(args, stdout, stderr)
            return cmd_table1(args, stdout, stderr)
        except InputError as exc:
            stderr.write(f"error: {_one_line(exc)}\n")
            return 2
        except OutputError as exc:
            stderr.write(f"error: {_one_line(exc)}\n")
            return 1
        except KeyboardInterrupt:
            stderr.write(f"{newline}error: interrupted (SIGINT); no output written\n")
            return EXIT_SIGINT
        except Terminated:
            stderr.write(f"{newline}error: terminated (SIGTERM); no output written\n")
            return EXIT_SIGTERM
        except SystemError as exc:
            # A signal that lands inside a compiled (numba) call surfaces as SystemError
            # "returned a result with an exception set", with the handler's exception as cause.
            cause = exc.__cause__ or exc.__context__
            if isinstance(cause, KeyboardInterrupt):
                stderr.write(f"{newline}error: interrupted (SIGINT); no output written\n")
                return EXIT_SIGINT
            if isinstance(cause, Terminated):
                stderr.write(f"{newline}error: terminated (SIGTERM); no output written\n")
                return EXIT_SIGTERM
            if not report_internal_errors:
                raise
            return _internal_error(exc, stderr)
        except OSError as exc:  # an environment fault outside the outputs
            if os.environ.get("AUVPF_DEBUG", "") not in ("", "0"):
                stderr.write("".join(traceback.format_exception(exc)))
            stderr.write(_os_error_line(exc))
            return 1
        except Exception as exc:
            if not report_internal_errors:
                raise
            return _internal_error(exc, stderr)
