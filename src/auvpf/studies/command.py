"""``auvpf sweep SPEC --out DIR [--jobs N] [--fresh] [--dask ADDRESS|local]``.

Everything is validated before anything is written: the spec (every key, file and number),
the output folder (it must be new, empty, or hold this spec's sweep), every run's drawn
controller model, and the Dask scheduler (connected with a short timeout). A bad input is one
``error:`` line and exit code 2, with nothing written. The output folder is locked before
anything is printed (:class:`auvpf.io.OutputLock`, a hidden ``.<DIR>.auvpf.lock`` beside it):
a second sweep on the same folder prints only its ``error:`` line, exit code 1 (the folder is
in use: try again later).

Results are kept as they arrive (:mod:`auvpf.studies.store`): a sweep that is interrupted
(SIGINT, SIGTERM, even SIGKILL) resumes where it stopped when run again; a finished sweep run
again does nothing and says so. A rerun whose input files changed since (a mission, the
vehicle, a current field or any file it refers to) is refused with a line naming the file;
``--fresh`` discards what the earlier sweep wrote and runs everything.
"""

from __future__ import annotations

import argparse
import os
from typing import TextIO

from ..inputs import MAX_JOBS, check_path_text, parse_jobs

#: Exit codes of a sweep ended by SIGINT and by SIGTERM (as ``auvpf run``).
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


def add_parser(sub) -> argparse.ArgumentParser:
    """Add the ``sweep`` subcommand to ``sub`` (the CLI's subparsers)."""
    p = sub.add_parser(
        "sweep", help="run a Monte-Carlo sweep from a spec file into DIR/results.parquet",
        description="Run the Cartesian product of a spec's missions, methods, currents and "
                    "Monte-Carlo samples (with optional current-estimate, navigation and "
                    "model errors); write DIR/results.parquet, DIR/summary.md and figures. "
                    "An interrupted sweep resumes when run again.")
    p.add_argument("spec", metavar="SPEC.yaml", help="sweep spec (YAML)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--jobs", default=None, metavar="N",
                   help=f"worker processes, 1 to {MAX_JOBS} (default: min(2, CPUs); never "
                        f"more than the runs to do)")
    p.add_argument("--fresh", action="store_true",
                   help="discard what an earlier sweep wrote in DIR (another spec's results, "
                        "or runs of input files that changed since) and run everything")
    p.add_argument("--dask", default=None, metavar="ADDRESS|local",
                   help="run on Dask: 'local' starts a local cluster of --jobs workers, "
                        "tcp://HOST:8786 uses a running scheduler (needs Dask: pip install "
                        "'.[cluster]' in a clone)")
    return p


def cmd_sweep(args: argparse.Namespace, stdout: TextIO, stderr: TextIO) -> int:
    """Run ``auvpf sweep``; returns the exit code (InputError propagates: exit 2)."""
    from ..io import OutputError, prepare_output
    from ..workers import Terminated, raise_if_signalled
    from .engine import check_dask_address, make_engine
    from .runs import check_model_draws
    from .spec import load_spec
    from .sweep import SweepProgress, prepare, run_sweep

    jobs = parse_jobs(args.jobs)
    if args.dask is not None:
        args.dask = check_dask_address(args.dask)
    spec = load_spec(check_path_text(args.spec, "SPEC"))
    # checked and locked (beside the folder) before anything is printed or written; a folder
    # in use is OutputBusyError, exit code 1
    out_dir = prepare_output(args.out)
    store, runs, pending = prepare(spec, out_dir, fresh=args.fresh, locked=True)
    if not pending and store.results_complete(runs) and (out_dir / "summary.md").is_file():
        stdout.write(f"nothing to do: all {len(runs)} runs of this spec are in "
                     f"{store.results_path}\n")
        return 0
    check_model_draws(spec)
    newline = "\n" if stderr.isatty() else ""  # end the progress bar's line
    engine = None
    try:
        engine = make_engine(spec, jobs, args.dask, len(pending)) if pending else None
        workers = engine.workers if engine is not None else 1
        where = f"Dask ({args.dask})" if args.dask else (
            f"{workers} worker processes" if workers > 1 else "this process")
        stdout.write(f"sweep {spec.name}: {len(runs)} runs, {len(runs) - len(pending)} "
                     f"already done, {len(pending)} to run on {where}\n")
        stdout.flush()
        progress = SweepProgress(stderr, len(runs), len(runs) - len(pending))
        engine, handed = None, engine  # run_sweep closes it, whatever happens
        outcome = run_sweep(spec, out_dir, jobs=jobs, dask=args.dask, progress=progress,
                            engine=handed, fresh=args.fresh, locked=True)
        raise_if_signalled()  # a stop signal that a finalizer swallowed still stops
    except (KeyboardInterrupt, Terminated, SystemError, OutputError) as exc:
        if engine is not None:
            engine.close(kill=True)
        if isinstance(exc, SystemError):  # a signal inside a compiled (numba) call
            exc = exc.__cause__ or exc.__context__
            if not isinstance(exc, KeyboardInterrupt | Terminated):
                raise
        kept = len(runs) - len(store.pending(runs))
        resume = (f"{kept} of {len(runs)} runs are kept in {store.parts_dir}; run the same "
                  f"command again to resume")
        if isinstance(exc, OutputError):  # a lost worker, a full disk ... (WorkerLost too)
            stderr.write(f"{newline}error: {' '.join(str(exc).split())}; {resume}\n")
            return 1
        sigint = isinstance(exc, KeyboardInterrupt)
        stderr.write(f"{newline}error: {'interrupted (SIGINT)' if sigint else 'terminated '}"
                     f"{'' if sigint else '(SIGTERM)'}; {resume}\n")
        return EXIT_SIGINT if sigint else EXIT_SIGTERM
    done = os.path.join(str(out_dir), "")
    names = ", ".join(sorted({p.name for p in outcome.written}, key=_report_order))
    stdout.write(f"ran {outcome.ran} runs in {outcome.wall_time_s:.1f} s; written to {done}: "
                 f"{names}\n")
    return 0


def _report_order(name: str) -> tuple:
    """results.parquet, summary.md, then the figures by name."""
    first = ("results.parquet", "summary.md")
    return (first.index(name), "") if name in first else (len(first), name)
