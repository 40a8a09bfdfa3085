import math

import pytest

from intellimove.core.semantic_map import ObjectInstance as O
from intellimove.evaluation.objects import match_objects


def test_matching_is_per_label_one_to_one_and_within_the_radius():
    truth = [O("chair#1", "chair", 0.0, 0.0, room=1), O("chair#2", "chair", 0.6, 0.0, room=1),
             O("desk#1", "desk", 5.0, 5.0, room=2), O("plant#1", "plant", 9.0, 9.0, room=2)]
    mapped = [O("a", "chair", 0.35, 0.0, room=1),  # nearer chair#2, but chair#2 has a better partner
              O("b", "chair", 0.6, 0.1, room=1),
              O("c", "desk", 5.0, 5.6, room=2),  # 0.6 m: too far
              O("d", "sofa", 9.0, 9.0, room=2)]  # wrong label
    m = match_objects(mapped, truth)
    assert sorted((a.id, t.id) for a, t, _ in m.pairs) == [("a", "chair#1"), ("b", "chair#2")]
    assert sorted(o.id for o in m.unmatched) == ["c", "d"]
    assert sorted(o.id for o in m.missed) == ["desk#1", "plant#1"]
    assert m.precision == 0.5 and m.recall == 0.5 and m.room_accuracy == 1.0
    assert m.rmse == pytest.approx(math.sqrt((0.35 ** 2 + 0.1 ** 2) / 2))
    empty = match_objects([], [])
    assert empty.precision == 1.0 and empty.recall == 1.0 and math.isnan(empty.rmse)
