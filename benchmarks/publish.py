"""Run a benchmark and write what it prints into docs/benchmarks.md, never retyped.

    python benchmarks/publish.py planning [ARGS...]      # runs benchmarks/planning.py ARGS, then
                                                         # replaces its section of docs/benchmarks.md
    python benchmarks/publish.py --list                  # the benchmarks and the date of their section

Each run has one section in ``docs/benchmarks.md`` between ``<!-- bench:KEY -->`` and
``<!-- /bench:KEY -->``, its key the benchmark's name and its arguments (``room_segmentation
--no-clean`` is a section of its own beside ``room_segmentation``): its protocol (the
benchmark's own docstring), the command that ran, the commit it ran on (``+dirty`` when the tree
had changes), the date, the machine's load and what the benchmark printed on stdout, verbatim.
The section is written only when the benchmark exits 0, and the page is replaced in one rename:
a figure in the docs is always one a benchmark printed on a named commit (the page's own changes
do not make a commit dirty).
``tests/test_docs.py`` checks that every benchmark has a section and that the README's headline
figures appear in the section of the command they name.
"""

from __future__ import annotations

import argparse
import ast
import datetime
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "benchmarks.md"
HEAD = """# Benchmarks

Every table below is what a benchmark printed, written here by `python benchmarks/publish.py NAME`
on the commit it names (never retyped). Each section gives the protocol (the benchmark's own
docstring) and the command; run the command to reproduce the figure. Times were measured on a
2-core machine shared with other work: the load average beside each table says how shared.
"""


def benchmarks() -> list[str]:
    """The benchmark scripts (``benchmarks/*.py`` not starting with ``_``, this one aside)."""
    return sorted(p.stem for p in (ROOT / "benchmarks").glob("*.py") if not p.stem.startswith("_")
                  and p.stem != "publish")


def protocol(name: str) -> str:
    doc = ast.get_docstring(ast.parse((ROOT / "benchmarks" / f"{name}.py").read_text(encoding="utf-8"))) or ""
    return doc.strip()


def commit() -> str:
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    rev = git("rev-parse", "--short=12", "HEAD") or "unknown"
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".", f":!{PAGE.relative_to(ROOT)}")
    return rev + ("+dirty" if dirty else "")


def section(name: str, key: str, command: str, output: str, rev: str) -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    when = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    body = protocol(name)
    return (f"<!-- bench:{key} -->\n## {key}\n\n{body}\n\n`{command}` on commit `{rev}`, {when}, load average "
            f"{load:.1f} at the end:\n\n````text\n{output.rstrip()}\n````\n<!-- /bench:{key} -->\n")


def replace_section(page: str, key: str, text: str) -> str:
    pattern = re.compile(rf"<!-- bench:{re.escape(key)} -->.*?<!-- /bench:{re.escape(key)} -->\n", re.S)
    if pattern.search(page):
        return pattern.sub(lambda _: text, page)
    return page.rstrip("\n") + "\n\n" + text


def write_page(text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=PAGE.parent, prefix=".benchmarks.", suffix=".md")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, PAGE)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("name", nargs="?", help="the benchmark (a file name in benchmarks/, without .py)")
    ap.add_argument("args", nargs=argparse.REMAINDER, help="its arguments")
    ap.add_argument("--list", action="store_true")
    a = ap.parse_args()
    page = PAGE.read_text(encoding="utf-8") if PAGE.is_file() else HEAD
    if a.list or a.name is None:
        for name in benchmarks():
            pattern = rf"<!-- bench:({re.escape(name)}(?: [^>]*?)?) -->.*?on commit `([^`]*)`, ([^,]*),"
            runs = re.findall(pattern, page, re.S)
            for key, rev, when in runs or [(name, "(no section yet)", "")]:
                print(f"{key:<36} {rev}{', ' + when if when else ''}")
        return
    if a.name not in benchmarks():
        raise SystemExit(f"publish.py: no benchmark {a.name!r} (benchmarks: {', '.join(benchmarks())})")
    rev = commit()
    command = " ".join(["python", f"benchmarks/{a.name}.py", *a.args])
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / f"{a.name}.py"), *a.args], cwd=ROOT,
                          stdout=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"publish.py: {command} exited with {proc.returncode}; {PAGE.name} left as it was")
    sys.stdout.write(proc.stdout)
    key = " ".join([a.name, *a.args])
    page = PAGE.read_text(encoding="utf-8") if PAGE.is_file() else HEAD  # another run may have written meanwhile
    write_page(replace_section(page, key, section(a.name, key, command, proc.stdout, rev)))
    print(f"\n(written to {PAGE.relative_to(ROOT)}, section '{key}', commit {rev})")


if __name__ == "__main__":
    main()
