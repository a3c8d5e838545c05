"""The ``auvpf bench`` arguments and results file: what the command line needs to build its
parser, without the benchmark's machinery (:mod:`auvpf.bench.suite` runs it).
"""

from __future__ import annotations

import argparse
import os

#: Default results file of ``auvpf bench`` (committed: the README quotes it).
DEFAULT_OUT = os.path.join("bench", "results.json")
#: Default results file of ``auvpf bench --quick``: in the ignored ``results/`` folder, so a
#: quick look never replaces the committed :data:`DEFAULT_OUT` (that needs ``--out``).
DEFAULT_QUICK_OUT = os.path.join("results", "bench_quick.json")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--out FILE`` and ``--quick`` to the ``auvpf bench`` parser."""
    parser.add_argument("--out", default=None, metavar="FILE",
                        help=f"results file (default: {DEFAULT_OUT}; with --quick "
                             f"{DEFAULT_QUICK_OUT}, so a quick run never replaces the "
                             f"committed {DEFAULT_OUT} unless --out names it)")
    parser.add_argument("--quick", action="store_true",
                        help="skip Table I, the waypoint scaling and the NMPC loop; "
                             f"6 states side by side; written to {DEFAULT_QUICK_OUT} by "
                             f"default")


def out_file(args: argparse.Namespace) -> str:
    """The results file of ``auvpf bench``: ``--out``, else :data:`DEFAULT_QUICK_OUT` with
    ``--quick`` and :data:`DEFAULT_OUT` without."""
    if args.out is not None:
        return args.out
    return DEFAULT_QUICK_OUT if args.quick else DEFAULT_OUT
