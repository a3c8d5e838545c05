"""Every code block of the README and of the pages in ``docs/`` runs, and every page is linked.

* ``python`` blocks are executed as scripts, each in a fresh interpreter;
* ``sh`` blocks: each line starting with ``auvpf`` is run through ``auvpf.cli.main`` in this
  process (the command line's own code, without a fresh interpreter's seconds of imports and
  compiled-kernel loading; ``python -m auvpf`` as a program is run by the CLI tests) and each
  ``python examples/...`` line with this interpreter, in order within a page; a trailing
  ``# exit N`` comment states the expected exit code (default 0); ``make`` lines are the quick
  start, which CI runs itself, and ``source``/``pip`` lines set up a shell, so both are skipped;
* ``text`` and ``yaml`` blocks are output, synopses or file contents, not run.

Each page's blocks run in a temporary folder holding a copy of ``examples/``, so relative paths
(``examples/survey.yaml``) work and nothing is written into the checkout.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from auvpf import cli

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")

pytestmark = pytest.mark.slow


def _name(page: Path) -> str:
    return str(page.relative_to(ROOT))


def _blocks(page: Path, language: str) -> list[str]:
    return [body for lang, body in BLOCK.findall(page.read_text("utf-8")) if lang == language]


def _commands(page: Path) -> list[tuple[str, int]]:
    out = []
    for body in _blocks(page, "sh"):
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


PYTHON_BLOCKS = [(page, i) for page in PAGES for i in range(len(_blocks(page, "python")))]
SHELL_PAGES = [page for page in PAGES if _commands(page)]


@pytest.fixture
def workdir(tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    (tmp_path / "results").mkdir()
    return tmp_path


def test_the_pages_have_the_blocks_this_test_runs():
    assert len(PYTHON_BLOCKS) >= 2
    assert _commands(README)
    quick = [b for b in _blocks(README, "sh") if "make reproduce" in b]
    assert quick and "make test" in quick[0]  # the quick start's two commands


def test_readme_is_short_and_maps_every_page():
    text = README.read_text("utf-8")
    assert len(text.splitlines()) <= 250
    linked = {target for target in LINK.findall(text)}
    for page in PAGES[1:]:
        assert _name(page) in linked, f"{_name(page)} is not linked from the README"


@pytest.mark.parametrize("page", PAGES, ids=_name)
def test_relative_links_resolve(page):
    for target in LINK.findall(page.read_text("utf-8")):
        if "://" in target or target.startswith("mailto:"):
            continue
        assert (page.parent / target).exists(), f"{_name(page)}: broken link {target}"


@pytest.mark.parametrize("page,index", PYTHON_BLOCKS,
                         ids=[f"{_name(p)}-{i}" for p, i in PYTHON_BLOCKS])
def test_python_block_runs(page, index, workdir):
    code = _blocks(page, "python")[index]
    proc = subprocess.run([sys.executable, "-c", code], cwd=workdir, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, f"{_name(page)} python block {index}:\n{code}\n{proc.stderr}"


@pytest.mark.parametrize("page", SHELL_PAGES, ids=_name)
def test_shell_commands_run_in_order(page, workdir, monkeypatch, capsys):
    # in order and in one folder: a command may use what an earlier one wrote
    monkeypatch.chdir(workdir)
    for command, expected in _commands(page):
        argv = shlex.split(command)
        if argv[0] == "auvpf":
            code = cli.main(argv[1:])  # an unexpected exception propagates: the test fails
            stderr = capsys.readouterr().err
        else:
            proc = subprocess.run([sys.executable, *argv[1:]], cwd=workdir, capture_output=True,
                                  text=True, timeout=600)
            code, stderr = proc.returncode, proc.stderr
        assert code == expected, f"{_name(page)}: {command}\n{stderr}"
        assert "Traceback" not in stderr
