"""The documented tables list what the code does."""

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
