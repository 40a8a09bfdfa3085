"""Names as users type them: a source's own room labels, other spellings of a room name, and
names or codes that are never a discovery."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from intellimove.core.errors import GoalNotFound
from intellimove.core.semantic_map import ObjectInstance
from intellimove.core.vocabulary import looks_like_name, name_key
from intellimove.places.rankers import PriorsRanker
from intellimove.planning import GoalResolver
from tinymaps import two_rooms

RMF = (Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "buildings" / "rmf").resolve()


@pytest.fixture(scope="module")
def resolver() -> GoalResolver:
    smap = two_rooms([ObjectInstance("toilet#1", "toilet", 4.0, 1.0, room=2)])
    rooms = {1: dataclasses.replace(smap.rooms[1], name="master suite", category="bedroom", label="L3_master_suite"),
             2: dataclasses.replace(smap.rooms[2], name="living room 1", category="living room", label="tv room")}
    return GoalResolver(dataclasses.replace(smap, rooms=rooms), PriorsRanker().knows)


@pytest.mark.parametrize(("text", "node"), [
    ("L3_master_suite", "room:1"),      # the source's own label
    ("l3 master suite", "room:1"),      # ... in other spacing and case
    ("master suite", "room:1"),         # the display name
    ("Master_Suite", "room:1"),         # ... spelled with underscores
    ("go to the tv room", "room:2"),    # a label that is a category's synonym names its own room
    ("living room 1", "room:2"),
    ("livingroom1", "room:2"),
    ("toilet", "object:toilet#1"),      # an object of the map before a room label
])
def test_source_labels_and_spellings_reach_their_room(resolver, text, node):
    assert resolver.resolve(text).nodes == (node,)


def test_a_category_name_stays_a_category(resolver):
    assert resolver.resolve("bedroom").kind == "category"


@pytest.mark.parametrize(("text", "match"), [
    ("L2_master_suite", r"looks like a name or a code .*closest names: 'l3_master_suite'"),
    ("B2-114", r"looks like a name or a code .*closest names: "),
    ("office_12", r"looks like a name or a code .*closest names: "),
    ("room15", r"no room named 'room15'.*closest room names: "),
    ("desk in L4_lobby", r"'l4_lobby' matches no room name or category; closest known: 'lobby'"),
])
def test_names_and_codes_are_errors_with_the_closest_names_never_a_discovery(resolver, text, match):
    with pytest.raises(GoalNotFound, match=match):
        resolver.resolve(text)


def test_an_underscored_detector_label_is_told_how_to_write_it(resolver):
    with pytest.raises(GoalNotFound, match=r"write it in words: 'alarm clock'"):
        resolver.resolve("alarm_clock")
    assert resolver.resolve("alarm clock").is_discovery


def test_name_key_and_looks_like_name():
    assert name_key("L3_master_suite") == name_key("l3 Master-Suite") == "l3mastersuite"
    assert name_key("room1") == name_key("Room #1") == "room1"
    assert [looks_like_name(t) for t in ("B2-114", "room15", "a_b", "coffee mug", "CoffeeMachine")] == \
        [True, True, True, False, False]


@pytest.fixture(scope="module")
def hotel(tmp_path_factory):
    if not RMF.is_dir():
        pytest.skip(f"shared RMF buildings not found at {RMF}")
    from intellimove.pipeline import import_building
    from intellimove.planning.building import BuildingPlanner

    building, _ = import_building(RMF / "hotel" / "hotel.building.yaml")
    return BuildingPlanner(building)


@pytest.mark.parametrize("goal", ["L3_master_suite", "master suite on L3", "l3 master suite"])
def test_hotel_suite_by_its_drawing_name_display_name_and_floor(hotel, goal):
    plan = hotel.plan("L1", "lobby", goal)
    assert (plan.goal_floor, plan.target, plan.mode) == ("L3", "room:18", "targeted")


def test_hotel_start_by_name_without_a_floor(hotel):
    assert hotel.start_floor("lobby") == "L1"
    assert hotel.plan(None, "lobby", "master suite on L3").legs[0].floor == "L1"
    with pytest.raises(GoalNotFound, match=r"start 'Lift1' is on 3 floors .*\(L1, L2, L3\)"):
        hotel.plan(None, "Lift1", "lobby")
    with pytest.raises(GoalNotFound, match="needs its floor"):
        hotel.plan(None, (1.0, 1.0), "lobby")


def test_hotel_room_names_are_unique_by_key_on_every_floor(hotel):
    for f in hotel.building.floors:
        keys = [name_key(r.name) for r in f.map.rooms.values()]
        assert len(keys) == len(set(keys)), f.name
    l3 = hotel.building.floor("L3").map
    corridor = next(r for r in l3.rooms.values() if r.label == "L3_room1")
    assert corridor.name == "room1" and not any(r.name == "room 1" for r in l3.rooms.values())
    # "room 1" and "room1" both reach that corridor now
    assert hotel.planners["L3"].resolve("room 1").nodes == (f"room:{corridor.id}",)
