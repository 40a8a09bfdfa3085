"""The package's layer contract (docs/architecture.md): every module imports only from its own
layer or the layers below it, including imports inside functions."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "intellimove"

#: Lowest first. A module of layer k may import layers 0..k.
LAYERS = ("core", "io", "slam", "rooms", "importers", "graph", "objects", "places", "planning", "exporters",
          "evaluation", "pipeline", "live", "service", "cli")
#: The front door (``intellimove/__init__.py``) and ``python -m intellimove`` sit on top.
TOP = ("__init__", "__main__")


def _layer(parts: tuple[str, ...]) -> int:
    """Index of the layer of module ``intellimove.<parts>``."""
    if parts[0] in TOP:
        return len(LAYERS)
    return LAYERS.index(parts[0])


def _imports(path: Path) -> list[tuple[int, tuple[str, ...]]]:
    """``(line, module parts below intellimove)`` of every intellimove import in ``path``."""
    rel = path.relative_to(PACKAGE).with_suffix("").parts
    package = rel[:-1]  # the package a relative import starts from (a module's or an __init__'s own)
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
                target = (*base, *(node.module.split(".") if node.module else ()))
                if not target:  # ``from . import x`` at the top: x is a subpackage
                    target = (node.names[0].name,)
            elif node.module and node.module.split(".")[0] == "intellimove":
                target = tuple(node.module.split(".")[1:]) or (node.names[0].name,)
            else:
                continue
            out.append((node.lineno, target))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "intellimove" and len(parts) > 1:
                    out.append((node.lineno, tuple(parts[1:])))
    return out


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_module_is_in_a_layer() -> None:
    stray = [str(p.relative_to(PACKAGE)) for p in MODULES
             if p.relative_to(PACKAGE).parts[0].removesuffix(".py") not in LAYERS + TOP]
    assert not stray, f"modules outside the layers of docs/architecture.md: {stray}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_run_downward(path: Path) -> None:
    rel = path.relative_to(PACKAGE).with_suffix("").parts
    own = _layer(rel)
    upward = [f"line {line}: intellimove.{'.'.join(target)} ({LAYERS[_layer(target)]})"
              for line, target in _imports(path) if _layer(target) > own]
    assert not upward, f"{'.'.join(rel)} ({LAYERS[own] if own < len(LAYERS) else 'top'}) imports upward: {upward}"


def test_no_module_imports_a_private_module_of_another_package() -> None:
    bad = []
    for path in MODULES:
        rel = path.relative_to(PACKAGE).with_suffix("").parts
        for line, target in _imports(path):
            if any(p.startswith("_") and not p.startswith("__") for p in target) and target[0] != rel[0]:
                bad.append(f"{'/'.join(rel)}:{line} imports intellimove.{'.'.join(target)}")
    assert not bad, bad
