import doctest

import pytest

import intellimove.evaluation.rooms as evaluation
import intellimove.rooms as rooms
import intellimove.rooms.stable as stable


@pytest.mark.parametrize("module", [rooms, evaluation, stable])
def test_docstring_examples(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0


def test_every_constriction_parameter_is_documented_with_its_default():
    from pathlib import Path

    from intellimove.rooms import method_parameters

    text = (Path(__file__).resolve().parents[2] / "docs" / "rooms.md").read_text()
    for name, default in method_parameters("constriction").items():
        row = next((line for line in text.splitlines() if line.startswith(f"| `{name}` |")), "")
        assert f"| {default:g}" in row.replace(".0 ", " ") or f"| {default}" in row, (name, default, row)
