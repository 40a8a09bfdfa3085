import math

import numpy as np
import pytest

from intellimove.core.errors import IntelliMoveError
from intellimove.core.semantic_map import Room
from intellimove.places.backends import make_ranker
from intellimove.places.priors import PriorTables, Source
from intellimove.places.rankers import FLOOR, UNCOVERED, PriorsRanker, RoomRanker, combine, scores_for_rooms
from intellimove.places.static_vectors import StaticVectors
from intellimove.planning import SemanticPlanner

ROOMS = [Room(i + 1, f"{c} 1", c, (0.0, 0.0), 10.0) for i, c in enumerate(("kitchen", "bathroom", "bedroom"))]


def tables() -> PriorTables:
    return PriorTables((Source("t", ("kitchen", "bathroom", "bedroom"), 1.0, {
        "mug": {"kitchen": 1.0, "bedroom": 0.5},
        "soap dish": {"bathroom": 1.0},
        "pillow": {"bedroom": 1.0},
    }),))


def test_scores_for_rooms_exact():
    got = scores_for_rooms({"kitchen": 1.0, "bedroom": 0.5}, ROOMS)
    z = (1.0 + FLOOR) + (0.5 + FLOOR) + (UNCOVERED + FLOOR)
    assert got == [(1, pytest.approx((1.0 + FLOOR) / z)), (3, pytest.approx((0.5 + FLOOR) / z)),
                   (2, pytest.approx((UNCOVERED + FLOOR) / z))]
    assert sum(s for _, s in got) == pytest.approx(1.0)
    unknown = Room(9, "room 1", "room", (0.0, 0.0), 5.0)  # unknown category: the mean plausibility
    assert dict(scores_for_rooms({"kitchen": 1.0, "bedroom": 0.5}, [*ROOMS, unknown]))[9] > 0
    # weak evidence keeps its order visibly: scores are relative to the best category at hand
    weak = dict(scores_for_rooms({"kitchen": 0.002, "bedroom": 0.001, "office": 1.0}, ROOMS))
    assert weak[1] == pytest.approx((1.0 + FLOOR) / (1.0 + 0.5 + UNCOVERED + 3 * FLOOR))
    assert weak[3] > 5 * FLOOR / (1.0 + 0.5 + UNCOVERED + 3 * FLOOR)
    stairs = Room(7, "stairs 1", "stairs", (0.0, 0.0), 5.0)  # a passage: the floor only
    got = dict(scores_for_rooms({"kitchen": 1.0, "bedroom": 0.0}, [*ROOMS, stairs]))
    assert got[7] == pytest.approx(got[3]) and got[7] < got[2]  # below the uncovered bathroom


def test_known_label_and_lexical_fallbacks():
    r = PriorsRanker(tables(), vectors=None, phrases=None, wordnet=None)
    assert isinstance(r, RoomRanker)
    assert r.rank("mugs", ROOMS)[0][0] == 1
    assert r.tables.plausibility("mug") == pytest.approx({"kitchen": 0.8, "bathroom": 0.0, "bedroom": 0.4})  # /1.25
    assert r.category_scores("mugs") == pytest.approx(r.tables.plausibility("mug"))  # a table holds it
    # its head: the lexical source alone, pooled (best category 1)
    assert r.sources("coffee mug") == {"lexical": pytest.approx(r.tables.plausibility("mug"))}
    assert r.category_scores("coffee mug") == pytest.approx(combine([(1.0, r.tables.plausibility("mug"))],
                                                                    r.categories))
    assert [e[1] for e in r.lexical_evidence("coffee mug")] == ["mug"]
    assert [w for w, *_ in r.lexical_evidence("coffee mug")] == [0.8]
    assert r.rank("soap bar", ROOMS)[0][0] == 2  # shares a word with "soap dish"
    assert r.rank("bedroom lamp", ROOMS)[0][0] == 3  # names a category
    assert not r.knows("xyzzy") and r.knows("Pillows")


def test_combine_is_a_log_linear_pool():
    got = combine([(1.0, {"a": 1.0, "b": 0.5}), (2.0, {"b": 1.0})], ["a", "b", "c"])
    u = UNCOVERED
    la = math.log(1.0 + u) + 2.0 * math.log(u + u)
    lb = math.log(0.5 + u) + 2.0 * math.log(1.0 + u)
    assert got == pytest.approx({"a": math.exp(la - lb), "b": 1.0})  # "c": no source covers it
    assert combine([], ["a"]) == {} and combine([(0.0, {"a": 1.0})], ["a"]) == {}


def test_word_vectors_fallback_exact():
    # 2-d token vectors: "cup" points like "mug", "towel" like "soap"; "xq" splits into 3 pieces
    toks = np.array(["mug", "cup", "soap", "dish", "pillow", "towel", "kitchen", "bathroom", "bedroom",
                     "x", "##q", "##z"])
    vecs = np.array([[100, 0], [90, 10], [0, 100], [0, 100], [-100, 0], [10, 90], [100, 0], [0, 100],
                     [-100, 0], [1, 1], [1, -1], [-1, 1]], np.int8)
    sv = StaticVectors(toks, vecs, np.full(len(toks), 0.01, np.float32))
    assert sv.pieces("xqz") == ["x", "##q", "##z"] and not sv.is_word("xqz") and sv.is_word("cup")
    r = PriorsRanker(tables(), vectors=sv, wordnet=None, phrases=None, weights={"vectors": 1.0}, k=1, beta=0.0)
    assert [e[1] for e in r.evidence("cup")] == ["vectors"]
    assert r.rank("cup", ROOMS)[0][0] == 1 and r.rank("towel", ROOMS)[0][0] == 2
    assert not r.knows("xqz")


def test_make_ranker_and_the_planner_default():
    assert make_ranker("priors").name == "priors"
    with pytest.raises(IntelliMoveError, match="unknown ranker 'magic'"):
        make_ranker("magic")


def test_default_planner_ranker_uses_the_real_priors():
    from intellimove.pipeline import example_office_path, import_floorplan

    smap, _ = import_floorplan(example_office_path())
    planner = SemanticPlanner(smap)
    assert planner.ranker.name == "priors"
    plan = planner.plan(smap.rooms[1].anchor, "toaster")
    assert plan.mode == "discovery" and plan.ranked_rooms[0].category == "kitchen"
    assert planner.plan(smap.rooms[1].anchor, "toilet brush").ranked_rooms[0].category == "bathroom"
