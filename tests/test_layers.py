"""The package's layers: no import runs back up, there are no circles, and the contract bites.

The layers are the import-linter contract in ``pyproject.toml`` (``lint-imports``, run by
``make test``); docs/architecture.md describes them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

grimp = pytest.importorskip("grimp", reason="import-linter (the dev extra) is not installed")
pytest.importorskip("importlinter", reason="import-linter (the dev extra) is not installed")

import auvpf  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(auvpf.__file__).resolve().parent


def _lint_imports(cwd: Path, pythonpath: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on the package found first on ``pythonpath``, with the contract of
    ``cwd/pyproject.toml``."""
    code = ("import sys; from importlinter.cli import lint_imports; "
            "sys.exit(lint_imports(no_cache=True, no_logo=True))")
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120)


def _copy_package(tmp_path: Path) -> Path:
    """A copy of the package and of pyproject.toml in ``tmp_path`` (sources only)."""
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    shutil.copytree(PACKAGE, tmp_path / "src" / "auvpf",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    return tmp_path / "src" / "auvpf"


def test_the_layers_contract_is_kept():
    done = _lint_imports(ROOT, PACKAGE.parent)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "1 kept, 0 broken" in done.stdout


@pytest.mark.parametrize("module, upward", [
    ("simulation.py", "from . import metrics"),           # the loop computing its summary
    ("io.py", "from .simulation import simulate"),         # atomic files needing the loop
    ("runlog.py", "from .simulation import simulate"),     # the log's layout needing the loop
    ("metrics.py", "from .plots import save_figure"),      # two siblings of one layer
    ("studies/command.py", "from ..cli import main"),      # a subcommand needing the CLI
])
def test_an_import_back_up_breaks_the_contract(tmp_path, module, upward):
    package = _copy_package(tmp_path)
    assert _lint_imports(tmp_path, package.parent).returncode == 0  # the copy is as kept
    source = package / module
    # inside a function, as lazy imports are: still an arrow back up
    source.write_text(source.read_text() + f"\n\ndef _upward():\n    {upward}\n")
    done = _lint_imports(tmp_path, package.parent)
    assert done.returncode != 0 and "BROKEN" in done.stdout, done.stdout + done.stderr


def test_a_new_module_must_be_placed_in_a_layer(tmp_path):
    package = _copy_package(tmp_path)
    (package / "unplaced.py").write_text('"""A module the contract does not name."""\n')
    done = _lint_imports(tmp_path, package.parent)
    assert done.returncode != 0 and "unplaced" in done.stdout, done.stdout + done.stderr


def test_no_import_circles_between_any_two_modules():
    graph = grimp.build_graph("auvpf", cache_dir=None)
    circles = [(a, b) for a in sorted(graph.modules) for b in
               sorted(graph.find_modules_directly_imported_by(a))
               if a < b and graph.chain_exists(importer=b, imported=a)]
    assert circles == []


def test_method_names_and_labels_agree_with_the_controllers():
    # methods.py holds the names and labels as data for the layers below the controllers;
    # the registry of classes must name the same methods with the same labels
    from auvpf import controllers, methods

    assert methods.METHODS == controllers.METHODS
    assert {name: cls.label for name, cls in controllers.CONTROLLERS.items()} \
        == methods.METHOD_LABELS
    assert methods.method_label("other") == "other"
