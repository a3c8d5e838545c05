"""A fast start: ``auvpf --help`` and the subcommands' help import none of the numerical
machinery (NumPy, SciPy, numba, pandas, xarray, matplotlib, the controllers, the studies);
each subcommand imports what it needs when it runs.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: What building the parser must not import (each costs from 0.1 s to several seconds).
HEAVY = ("numpy", "scipy", "numba", "pandas", "xarray", "matplotlib", "pyarrow", "netCDF4",
         "auvpf.controllers", "auvpf.simulation", "auvpf.studies.spec", "auvpf.bench.suite",
         "auvpf.experiments", "auvpf.plots", "auvpf.planning")


def _modules_after(argv: list[str]) -> tuple[int, list[str]]:
    """Exit code of ``auvpf ARGV`` in a fresh interpreter, and the heavy modules it loaded."""
    code = ("import json, sys\n"
            "from auvpf.cli import main\n"
            f"rc = main({argv!r})\n"
            f"heavy = [m for m in {HEAVY!r} if m in sys.modules]\n"
            "print(json.dumps([rc, heavy]), file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    rc, heavy = json.loads(done.stderr.strip().splitlines()[-1])
    return int(rc), heavy


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["table1", "--help"],
                                  ["plan", "--help"], ["sweep", "--help"], ["bench", "--help"],
                                  ["--version"]])
def test_help_imports_no_numerical_machinery(argv):
    assert _modules_after(argv) == (0, [])


def test_a_usage_error_imports_no_numerical_machinery():
    rc, heavy = _modules_after(["run", "--mission", "lawnmower", "--method", "nope"])
    assert rc == 2 and heavy == []
