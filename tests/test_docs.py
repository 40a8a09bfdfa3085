"""The documented tables list what the code does."""

import re
import shlex
from pathlib import Path

from intellimove.core.vocabulary import label_table
from intellimove.objects.furnish import FURNISHING

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_label_normalisation_table_is_documented():
    text = (DOCS / "floorplans.md").read_text()
    for label, category in label_table().items():
        row = next((line for line in text.splitlines() if line.startswith(f"| {category} |")), "")
        assert f"`{label}`" in row, (label, category)


def test_furnishing_table_is_documented():
    text = (DOCS / "furnishing.md").read_text()
    for category, items in FURNISHING.items():
        for f in items:
            assert f"| {category} | {f.label} |" in text and f.placement in text, (category, f.label)


def test_matterport_region_codes_are_documented():
    from intellimove.io.mp3d_house import REGION_CODES

    rows = [line for line in (DOCS / "interop.md").read_text().splitlines() if line.startswith("  | `")]
    for code, (_, category) in REGION_CODES.items():
        row = next((r for r in rows if f"`{code}`" in r), "")
        assert row.endswith(f"| {category} |") or row.endswith(f"| {category} (then the categorizer) |"), code


def test_the_changelog_names_the_package_version():
    import re
    import tomllib
    from importlib import metadata

    root = DOCS.parent
    version = tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"]
    newest = re.search(r"^## \[([^\]]+)\]", (root / "CHANGELOG.md").read_text(), re.M)
    assert newest is not None and newest.group(1) == version
    assert metadata.version("intellimove") == version  # what `intellimove --version` prints



def test_the_docs_index_lists_every_page():
    import re

    index = (DOCS / "README.md").read_text()
    listed = set(re.findall(r"\]\(([a-z_]+\.md)\)", index))
    pages = {p.name for p in DOCS.glob("*.md")} - {"README.md"}
    assert pages <= listed, f"docs/README.md does not list {sorted(pages - listed)}"
    assert listed <= pages, f"docs/README.md lists pages that do not exist: {sorted(listed - pages)}"


def test_the_readme_is_a_front_page():
    lines = (DOCS.parent / "README.md").read_text().splitlines()
    assert len(lines) <= 200, f"README.md has {len(lines)} lines; the front page keeps to 200"


def _publish():
    import importlib.util

    spec = importlib.util.spec_from_file_location("publish", DOCS.parent / "benchmarks" / "publish.py")
    assert spec is not None and spec.loader is not None
    publish = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(publish)
    return publish


def test_every_benchmark_has_its_section_in_the_benchmarks_page():
    page = (DOCS / "benchmarks.md").read_text()
    missing = [b for b in _publish().benchmarks() if not re.search(rf"<!-- bench:{b}( [^>]*)? -->", page)]
    assert not missing, f"docs/benchmarks.md has no section for {missing}: run python benchmarks/publish.py NAME"


def test_the_readme_headline_figures_are_what_the_benchmarks_printed():
    """Each number of the README's headline figures appears in the output its command printed
    into docs/benchmarks.md (so the front page cannot drift from the code)."""
    readme = (DOCS.parent / "README.md").read_text()
    table = readme.split("<!-- headline-figures -->", 1)[1].strip().split("\n\n", 1)[0]
    page = (DOCS / "benchmarks.md").read_text()
    rows = table.splitlines()[2:]
    assert rows, "README: the headline figures table is empty"
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        ours, command = cells[1], cells[3].strip("`")
        m = re.fullmatch(r"python benchmarks/(\w+)\.py ?(.*)", command)
        assert m is not None, f"README: {command!r} ({cells[0]}) is not a 'python benchmarks/NAME.py ARGS' command"
        key = " ".join([m.group(1), *shlex.split(m.group(2))])  # as publish.py names the run
        section = re.search(rf"<!-- bench:{re.escape(key)} -->(.*?)<!-- /bench:{re.escape(key)} -->", page, re.S)
        assert section is not None, f"docs/benchmarks.md has no section {key!r}: python benchmarks/publish.py {key}"
        for number in re.findall(r"\d+(?:[.,]\d+)*", ours):
            assert number in section.group(1), f"README: {number!r} ({cells[0]}) is not in what {command} printed"
