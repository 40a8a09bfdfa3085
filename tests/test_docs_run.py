"""The README's and the docs' shell blocks run: no command a user copies fails.

Each page's ```bash blocks run in order as one script (``set -e``: a command that fails fails
the test) in a scratch folder of their own, next to a link to the shared data, so that
``../shared/data/...`` and the files earlier blocks wrote resolve as they do for a user at the
repository root. Lines that install or activate (``pip install``, ``.venv/bin/pip install``, ``python3 -m venv``, ``.
.venv/bin/activate``) are left out: the test runs the ``intellimove`` of the environment it
runs in. A block preceded by ``<!-- docs-run: skip REASON -->`` does not run (a server that
runs until stopped, a hardware port, a file the page does not make); a block of any language
preceded by ``<!-- docs-run: file NAME -->`` is written to ``NAME`` before the page's commands
run (a manifest the page shows and then imports); a page whose first
lines hold ``<!-- docs-run: slow -->`` runs only in CI (``CI`` set) or with
``INTELLIMOVE_SLOW_DOCS=1``. A page whose commands need the shared data is skipped with the
reason when it is absent.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = (ROOT / ".." / "shared").resolve()
PAGES = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").glob("*.md"))]
_BLOCK = re.compile(r"(?P<marks>(?:<!--[^\n]*-->\n)*)```bash\n(?P<body>.*?)```", re.S)
_FILE = re.compile(r"<!-- docs-run: file (?P<name>[^ >]+) -->\n```[a-z]*\n(?P<body>.*?)```", re.S)
_SETUP = re.compile(r"^\s*((\S*/)?pip install|python3 -m venv|\.\s+\.venv/bin/activate|source \.venv)")


def blocks(page: Path) -> list[tuple[str, str | None]]:
    """``(script, skip reason or None)`` of each bash block of ``page``."""
    out = []
    for m in _BLOCK.finditer(page.read_text(encoding="utf-8")):
        skip = re.search(r"<!-- docs-run: skip ([^>]*?) -->", m.group("marks"))
        lines = [ln for ln in m.group("body").splitlines() if not _SETUP.match(ln)]
        out.append(("\n".join(lines), skip.group(1).strip() if skip else None))
    return out


def slow(page: Path) -> bool:
    return "<!-- docs-run: slow -->" in "\n".join(page.read_text(encoding="utf-8").splitlines()[:5])


def runnable(page: Path) -> list[str]:
    return [script for script, skip in blocks(page) if skip is None and script.strip()]


@pytest.mark.parametrize("page", [p for p in PAGES if runnable(p)], ids=lambda p: p.relative_to(ROOT).as_posix())
def test_the_shell_blocks_of_a_page_run(page: Path, tmp_path: Path) -> None:
    if slow(page) and not (os.environ.get("CI") or os.environ.get("INTELLIMOVE_SLOW_DOCS")):
        pytest.skip(f"{page.name} is marked slow: it runs in CI (CI=1) or with INTELLIMOVE_SLOW_DOCS=1")
    scripts = runnable(page)
    if any("../shared" in s for s in scripts) and not SHARED.is_dir():
        pytest.skip(f"{page.name} uses the shared data, not found at {SHARED}")
    work = tmp_path / "repo"
    work.mkdir()
    if SHARED.is_dir():
        (tmp_path / "shared").symlink_to(SHARED)
    for name in ("benchmarks", "pyproject.toml", "src"):  # what a page may run or install from the root
        (work / name).symlink_to(ROOT / name)
    for m in _FILE.finditer(page.read_text(encoding="utf-8")):
        (work / m.group("name")).write_text(m.group("body"), encoding="utf-8")
    bindir = Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{bindir}{os.pathsep}{os.environ.get('PATH', '')}", "MPLBACKEND": "Agg",
           "PYTHONPATH": str(ROOT / "src")}
    script = "set -euo pipefail\n" + "\n".join(scripts) + "\n"
    proc = subprocess.run(["bash", "-c", script], cwd=work, env=env, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, (f"{page.name}: a command failed (exit {proc.returncode})\n--- script:\n{script}\n"
                                  f"--- stdout (end):\n{proc.stdout[-3000:]}\n--- stderr (end):\n{proc.stderr[-3000:]}")

