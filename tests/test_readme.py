"""Every code block of the README runs.

* ``python`` blocks are executed as scripts, each in a fresh interpreter;
* ``sh`` blocks: each line starting with ``auvpf`` is run as ``python -m auvpf ...`` and each
  ``python examples/...`` line with this interpreter, in order; a trailing ``# exit N``
  comment states the expected exit code (default 0); ``make`` lines are the quick start,
  which CI runs itself, and are skipped;
* ``text`` blocks are output or synopses, not run.

The blocks run in a temporary folder holding a copy of ``examples/``, so relative paths in the
README (``examples/survey.yaml``) work and nothing is written into the checkout.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)

pytestmark = pytest.mark.slow


def _blocks(language: str) -> list[str]:
    return [body for lang, body in BLOCK.findall(README.read_text("utf-8")) if lang == language]


def _commands() -> list[tuple[str, int]]:
    out = []
    for body in _blocks("sh"):
        for line in body.splitlines():
            line = line.strip()
            if not line.startswith(("auvpf ", "python examples/")):
                continue
            code = 0
            match = re.search(r"#\s*exit\s+(\d+)\s*$", line)
            if match:
                code = int(match[1])
            out.append((line.split("#")[0].strip(), code))
    return out


@pytest.fixture
def workdir(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    return tmp_path


def test_readme_has_the_blocks_this_test_runs():
    assert len(_blocks("python")) >= 2
    assert len(_commands()) >= 2
    quick = [b for b in _blocks("sh") if "make reproduce" in b]
    assert quick and "make test" in quick[0]  # the quick start's two commands


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_python_block_runs(index, workdir):
    code = _blocks("python")[index]
    proc = subprocess.run([sys.executable, "-c", code], cwd=workdir, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, f"README python block {index}:\n{code}\n{proc.stderr}"


def test_shell_commands_run_in_order(workdir):
    # in order and in one folder: a command may use what an earlier one wrote
    for command, expected in _commands():
        argv = shlex.split(command)
        head = [sys.executable, "-m", "auvpf"] if argv[0] == "auvpf" else [sys.executable]
        proc = subprocess.run([*head, *argv[1:]], cwd=workdir, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == expected, f"{command}\n{proc.stderr}"
        assert "Traceback" not in proc.stderr
