import pytest

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml
from intellimove.core.errors import GoalNotFound
from intellimove.core.semantic_map import ObjectInstance
from intellimove.pipeline import import_floorplan
from intellimove.places.rankers import FurnishingRanker
from intellimove.planning import Goal, GoalResolver
from intellimove.planning.goals import normalise


@pytest.fixture
def resolver(tmp_path):
    path = tmp_path / "f.xml"
    path.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    smap, _ = import_floorplan(path)
    smap = smap.with_objects([
        ObjectInstance("desk#1", "desk", 2.0, 1.3, room=1),
        ObjectInstance("desk#2", "desk", 11.0, 1.3, room=3),
        ObjectInstance("office_chair#1", "office chair", 2.5, 1.3, room=1),
        ObjectInstance("sofa#1", "sofa", 12.0, 1.0, room=3),
        ObjectInstance("trash_can#1", "trash can", 6.0, 0.5, room=2),
    ])
    return GoalResolver(smap, FurnishingRanker().knows)


@pytest.mark.parametrize(
    ("text", "kind", "nodes"),
    [
        ("object:desk#2", "instance", ["object:desk#2"]),
        ("desk#1", "instance", ["object:desk#1"]),
        ("room:2", "room", ["room:2"]),
        ("door:1", "door", ["door:1"]),
        ("office 1", "room", ["room:1"]),
        ("Office 1", "room", ["room:1"]),
        ("desk", "object", ["object:desk#1", "object:desk#2"]),
        ("go to the Desks", "object", ["object:desk#1", "object:desk#2"]),
        ("couch", "object", ["object:sofa#1"]),
        ("a bin", "object", ["object:trash_can#1"]),
        ("chairs", "object", ["object:office_chair#1"]),  # head noun of "office chair"
        ("corridor", "category", ["room:2", "room:3"]),
        ("a hallway", "category", ["room:2", "room:3"]),
        ("kitchen", "category", ["room:4"]),
        ("desk in office 1", "object in room", ["object:desk#1"]),
        ("the desk in a corridor", "object in room", ["object:desk#2"]),
        ("sofa in corridors", "object in room", ["object:sofa#1"]),
    ],
)
def test_goal_forms(resolver, text, kind, nodes):
    r = resolver.resolve(text)
    assert (r.kind, sorted(r.nodes)) == (kind, nodes)


def test_unknown_object_known_to_the_ranker_is_discovery(resolver):
    r = resolver.resolve("find a microwave")
    assert r.is_discovery and r.label == "microwave" and r.nodes == () and set(r.rooms) == {1, 2, 3, 4}
    r = resolver.resolve("refrigerators in the kitchen")
    assert r.is_discovery and r.label == "refrigerator" and r.rooms == (4,)
    r = resolver.resolve("desk in kitchen 1")  # desks exist, none in the kitchen
    assert r.is_discovery and r.rooms == (4,)


def test_a_maps_own_labels_are_matched_through_synonyms(resolver):
    """A map whose detector says "tv" and "couch" answers both words and their synonyms."""
    smap = resolver.smap.with_objects([ObjectInstance("tv#1", "tv", 2.0, 1.3, room=1),
                                       ObjectInstance("couch#1", "Couch", 12.0, 1.0, room=3)])
    r = GoalResolver(smap)
    for text, node in [("tv", "object:tv#1"), ("television", "object:tv#1"), ("a sofa", "object:couch#1"),
                       ("couches", "object:couch#1")]:
        assert r.resolve(text).nodes == (node,), text


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("stapler", r"'stapler' matches nothing in this map"),
        ("deks", r"closest known: 'desk'"),
        ("desk in the attic", r"'attic' matches no room name or category"),
        ("desk in lab", r"this map has no lab"),
        ("room:99", "no such node"),
        ("object:desk#9", "no such node"),
        ("", "goal is empty"),
        ("stapler in office 1", r"'stapler' matches no object label"),
    ],
)
def test_unknown_goals_raise_goal_not_found_with_suggestions(resolver, text, match):
    with pytest.raises(GoalNotFound, match=match):
        resolver.resolve(text)


def test_structured_goals(resolver):
    assert resolver.resolve(Goal(label="desk", room="office 1")).nodes == ("object:desk#1",)
    assert resolver.resolve(Goal(instance="sofa#1")).nodes == ("object:sofa#1",)
    assert resolver.resolve(Goal(room="kitchen")).nodes == ("room:4",)
    assert resolver.resolve(Goal(door=2)).nodes == ("door:2",)
    with pytest.raises(GoalNotFound):
        resolver.resolve(Goal())


def test_normalise():
    assert normalise("  Please go to the  Desk! ") == "desk"
    assert normalise("find some chairs") == "chairs"


@pytest.mark.parametrize("text", ["room 3", "go to room 3", "office 12", "corridor 9", "the hallway 4",
                                  "meeting room 2", "office #7", "room no 5"])
def test_a_room_name_the_map_lacks_is_not_found_with_the_closest_names(resolver, text):
    """A category (or a synonym of one) and a number names a room; when the map has no such
    room the goal fails -- it never becomes a discovery of an object called "room 3"."""
    with pytest.raises(GoalNotFound, match="this map has no room named") as err:
        resolver.resolve(text)
    assert "closest room names: '" in str(err.value)
    assert "\n" not in str(err.value)


def test_the_missing_room_suggests_its_category_nearest_in_number_first(resolver):
    with pytest.raises(GoalNotFound) as err:
        resolver.resolve("corridor 9")
    msg = str(err.value)
    assert "its 2 rooms of category 'corridor': 'corridor 1' ... 'corridor 2'" in msg
    assert "closest room names: 'corridor 2', 'corridor 1'" in msg  # nearest number first
    with pytest.raises(GoalNotFound, match="it has no room of category 'lab'"):
        resolver.resolve("lab 1")


def test_room_shaped_phrases_still_resolve_when_the_map_has_them(resolver):
    assert resolver.resolve("corridor 2").nodes == ("room:3",)
    for spelling in ("corridor #2", "corridor no. 2", "corridor2", "hallway 2", "the hallway number 2"):
        assert resolver.resolve(spelling).nodes == ("room:3",), spelling
    assert resolver.resolve("desk in hallway #2").nodes == ("object:desk#2",)
    assert resolver.resolve("a hallway").kind == "category"
    smap = resolver.smap.with_objects([ObjectInstance("room_3#1", "room 3", 2.0, 1.3, room=1)])
    assert GoalResolver(smap).resolve("room 3").nodes == ("object:room_3#1",)  # a map's own label wins
    # an unknown object (no category word) is still a discovery
    r = resolver.resolve("find a microwave")
    assert r.is_discovery and r.label == "microwave"
