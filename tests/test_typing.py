"""The package type-checks: mypy, configured by pyproject.toml's ``[tool.mypy]``, finds no error.

mypy is pinned in the ``test`` extra, but what it reports also depends on the type stubs the
libraries ship (numpy's, OpenCV's, tokenizers' and the others in :data:`KNOWN_GOOD`), which move
with their releases inside the ranges pyproject.toml allows. The test fails on any error when
those libraries are the releases it is known to pass with; with other releases it fails only
where it can tell the error is ours, and otherwise skips, naming the releases that differ
(CONTRIBUTING.md: moving a pin).
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Releases of the stub-shipping libraries the package type-checks against with no error.
KNOWN_GOOD = {
    "numpy": "2.4.6", "opencv-python-headless": "5.1.0.95", "tokenizers": "1.0.0", "Pillow": "13.0.0",
    "click": "8.5.1", "rich": "15.0.0", "matplotlib": "3.11.2", "scipy": "1.17.1", "rustworkx": "0.18.1",
    "types-PyYAML": "6.0.12.20261217",
}


def _installed(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def test_mypy_finds_no_errors() -> None:
    api = pytest.importorskip("mypy.api", reason="mypy is not installed (the 'test' extra brings it)")
    stdout, stderr, status = api.run(["--config-file", str(ROOT / "pyproject.toml"),
                                      "--cache-dir", str(ROOT / ".mypy_cache"), str(ROOT / "src" / "intellimove")])
    if status == 0:
        return
    moved = {d: (v, _installed(d)) for d, v in KNOWN_GOOD.items() if _installed(d) not in (v, None)}
    # an error that names none of these libraries' types or modules is ours whatever their stubs
    libs = ("numpy", "ndarray", "dtype", "cv2", "Mat", "tokenizers", "Tokenizer", "PIL", "Image", "click",
            "rich", "matplotlib", "scipy", "rustworkx", "yaml")
    errors = [line for line in stdout.splitlines() if ": error:" in line]
    ours = [line for line in errors if not any(name in line for name in libs)]
    if moved and not ours:
        pytest.skip(f"mypy reports {len(errors)} error(s) involving library types, with stubs of releases the "
                    "package was not checked against: "
                    + ", ".join(f"{d} {now} (known good: {v})" for d, (v, now) in sorted(moved.items()))
                    + "; see CONTRIBUTING.md, 'Moving a pin'")
    assert status == 0, f"mypy exited with {status}:\n{stdout}{stderr}"
