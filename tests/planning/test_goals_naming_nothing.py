"""Goals that name nothing -- function words alone, request verbs alone, a dangling relation,
gibberish -- raise GoalNotFound with suggestions; real goals resolve as before."""

from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml
from intellimove.core.errors import GoalNotFound, IntelliMoveError
from intellimove.core.semantic_map import ObjectInstance
from intellimove.core.vocabulary import FUNCTION_WORDS
from intellimove.pipeline import import_floorplan, rank_room_names
from intellimove.places.rankers import PriorsRanker
from intellimove.planning import Goal, GoalResolver
from intellimove.planning.goals import why_names_nothing

_RANKER = PriorsRanker()


@pytest.fixture(scope="module")
def resolver(tmp_path_factory):
    path = tmp_path_factory.mktemp("goals") / "f.xml"
    path.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    smap, _ = import_floorplan(path)
    smap = smap.with_objects([
        ObjectInstance("desk#1", "desk", 2.0, 1.3, room=1),
        ObjectInstance("chair#1", "chair", 2.5, 1.3, room=1),
        ObjectInstance("chair#2", "chair", 11.0, 1.0, room=3),
    ])
    return GoalResolver(smap, _RANKER.knows)


def _one_line_with_suggestions(err: Exception) -> str:
    msg = str(err)
    assert "\n" not in msg and "closest known: '" in msg, msg
    return msg


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("in", r"'in' names no object, room or category"),
        ("find a", r"'a' names no object"),
        ("go to the", r"'the' names no object"),
        ("go to", r"'to' names no object"),
        ("it", r"only function words"),
        ("on the", r"only function words"),
        ("find", r"only a request verb"),
        ("please navigate", r"only a request verb"),
        ("chair in", r"dangling relation \(nothing after 'in'\); closest known: 'chair'"),
        ("the chair in", r"dangling relation"),
        ("in kitchen", r"dangling relation \(nothing before 'in'\); closest known: 'kitchen'"),
        ("desk on", r"nothing after 'on'"),
        ("desk in the", r"'the' names no object"),
        ("in in kitchen", r"'in' names no object"),
        ("this desk", r"stray 'this'.*closest known: 'desk'"),
    ],
)
def test_goals_naming_nothing_raise_with_suggestions(resolver, text, match):
    with pytest.raises(GoalNotFound, match=match) as caught:
        resolver.resolve(text)
    _one_line_with_suggestions(caught.value)


def test_gibberish_the_word_vectors_do_not_know_is_not_found(resolver):
    with pytest.raises(GoalNotFound, match="'xqzvbn' matches nothing in this map"):
        resolver.resolve("xqzvbn")


def test_structured_goals_naming_nothing(resolver):
    with pytest.raises(GoalNotFound, match="names no object"):
        resolver.resolve(Goal(label="the"))
    with pytest.raises(GoalNotFound, match="names no object"):
        resolver.resolve(Goal(label="desk", room="in"))


def test_real_goals_still_resolve(resolver):
    """Object, instance, room, category and ``X in Y`` goals; discovery of a known unseen label."""
    assert resolver.resolve("chair").nodes == ("object:chair#1", "object:chair#2")
    assert resolver.resolve("go to the chairs").nodes == ("object:chair#1", "object:chair#2")
    assert resolver.resolve("chair in office 1").nodes == ("object:chair#1",)
    assert resolver.resolve("desk#1").kind == "instance"
    assert resolver.resolve("office 1").kind == "room"
    assert resolver.resolve("a kitchen").kind == "category"
    r = resolver.resolve("find a microwave")
    assert r.is_discovery and r.label == "microwave"
    r = resolver.resolve("a can in the kitchen")  # "can" is an object, not the auxiliary
    assert r.is_discovery and r.label == "can" and r.rooms == (4,)


def test_a_maps_own_names_win_over_the_function_word_rule(resolver):
    """A room named "room a", an object labelled "on" (a map may say anything) stay goals."""
    smap = resolver.smap
    first = next(iter(smap.rooms.values()))
    rooms = {**smap.rooms, first.id: replace(first, name="room a")}
    odd = replace(smap, rooms=rooms).with_objects([ObjectInstance("on#1", "on", 2.0, 1.3, room=first.id)])
    r = GoalResolver(odd, _RANKER.knows)
    assert r.resolve("room a").nodes == (f"room:{first.id}",)
    assert r.resolve("on in room a").nodes == ("object:on#1",)
    assert r.resolve("on").nodes == ("object:on#1",)


def test_rank_room_names_refuses_names_of_nothing():
    with pytest.raises(IntelliMoveError, match=r"'in' names no object.*closest known: '"):
        rank_room_names(_RANKER, "in", ["kitchen", "bedroom"])
    with pytest.raises(IntelliMoveError, match=r"dangling relation.*closest known: 'chair'"):
        rank_room_names(_RANKER, "chair in", ["kitchen", "bedroom"])
    with pytest.raises(IntelliMoveError, match=r"knows nothing about 'bokcasse'.*closest known: 'bookcase'"):
        rank_room_names(_RANKER, "bokcasse", ["kitchen", "bedroom"])
    assert rank_room_names(_RANKER, "a mug", ["kitchen", "bedroom"])[0][0] == "kitchen"


def test_why_names_nothing_passes_object_names_with_inner_function_words():
    for name in ("knocker (on a door)", "coach (part of a train)", "can opener", "watering can",
                 "one dollar bill", "jack in the box", "desk in office 1"):
        assert why_names_nothing(name) is None, name


_FUNCTION = sorted(FUNCTION_WORDS)
_PREFIXES = st.sampled_from(["", "go to ", "find ", "please navigate to the ", "search for a ", "take me to "])
_PHRASES = st.lists(st.sampled_from(_FUNCTION), min_size=1, max_size=6).map(" ".join)
_CASE = st.sampled_from([str.lower, str.upper, str.title])
_END = st.sampled_from(["", ".", "!", "?", "  "])


@settings(max_examples=150, deadline=None)
@given(prefix=_PREFIXES, phrase=_PHRASES, case=_CASE, end=_END, around=st.sampled_from(["", "chair", "kitchen"]))
def test_phrases_of_function_words_name_nothing(resolver, prefix, phrase, case, end, around):
    """Function words alone, after any request, in any case; or a real word with function
    words after it (a relation or a stray word with nothing after it): never a plan."""
    text = case(f"{prefix}{around} {phrase}{end}" if around else f"{prefix}{phrase}{end}")
    with pytest.raises(GoalNotFound) as caught:
        resolver.resolve(text)
    _one_line_with_suggestions(caught.value)
    if not around:
        assert not _RANKER.knows(phrase)
        with pytest.raises(IntelliMoveError) as ranked:
            rank_room_names(_RANKER, text, ["kitchen", "bedroom"])
        _one_line_with_suggestions(ranked.value)
