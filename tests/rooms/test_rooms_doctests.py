import doctest

import pytest

import intellimove.rooms as rooms
import intellimove.rooms.evaluation as evaluation


@pytest.mark.parametrize("module", [rooms, evaluation])
def test_docstring_examples(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0
