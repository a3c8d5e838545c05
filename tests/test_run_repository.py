"""What a clone holds and what running its examples leaves in it (issue 20, item 8).

* ``examples/spar_current.py`` wrote ``spar.nc`` into the folder it ran in (the repository
  root), where git did not ignore it;
* ``shared/drop-sphere.md`` was cited five times but is not in the repository: the facts are
  in ``docs/vehicle_parameters.md`` now, and every cited ``docs/`` page exists.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CITING = [*sorted((ROOT / "src").rglob("*.py")), *sorted((ROOT / "src").rglob("*.yaml")),
          *sorted((ROOT / "tests").glob("*.py")), *sorted((ROOT / "examples").glob("*")),
          ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _texts():
    for path in CITING:
        if path.is_file() and path.suffix in (".py", ".yaml", ".md"):
            yield path, path.read_text("utf-8")


def test_the_spar_example_writes_into_results(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "spar_current.py")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]
    assert (tmp_path / "results" / "spar.nc").stat().st_size > 10_000
    assert "/spar.nc" in (ROOT / ".gitignore").read_text().split()


def test_no_file_outside_the_repository_is_cited():
    this = Path(__file__).name
    for path, text in _texts():
        if path.name == this:
            continue
        assert "drop-sphere.md" not in text, path


def test_every_cited_docs_page_exists():
    pages = set()
    for _path, text in _texts():
        pages.update(re.findall(r"docs/[\w./-]+\.md", text))
    assert "docs/vehicle_parameters.md" in pages
    for page in pages:
        assert (ROOT / page).is_file(), page


def test_the_vehicle_page_has_the_shipped_values():
    import yaml

    page = (ROOT / "docs" / "vehicle_parameters.md").read_text("utf-8")
    shipped = yaml.safe_load((ROOT / "src" / "auvpf" / "data" / "drop_sphere.yaml").read_text())
    for key, entry in shipped["parameters"].items():
        value = entry["value"]
        assert re.search(rf"`{key}`|, `{key}`", page), key
        assert str(value) in page or f"{value:g}" in page, (key, value)
