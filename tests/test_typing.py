"""The package type-checks: mypy, configured by pyproject.toml's ``[tool.mypy]``, finds no error."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_finds_no_errors() -> None:
    api = pytest.importorskip("mypy.api", reason="mypy is not installed (the 'test' extra brings it)")
    stdout, stderr, status = api.run(["--config-file", str(ROOT / "pyproject.toml"),
                                      "--cache-dir", str(ROOT / ".mypy_cache"), str(ROOT / "src" / "intellimove")])
    assert status == 0, f"mypy exited with {status}:\n{stdout}{stderr}"
