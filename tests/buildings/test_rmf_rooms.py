"""RMF rooms follow the drawing: the free components with every drawn door shut are the rooms,
each drawn door a Door between the two rooms it joins, at its position and width."""

from __future__ import annotations

import math

import pytest
from tinybuilding import _px, building_doc, write

from intellimove.core.semantic_map import DoorKind
from intellimove.importers.rmf import read_rmf_building


def _rooms_named(level) -> dict[str, int]:
    return {r.name: rid for rid, r in level.map.rooms.items()}


def _wide(doc: dict, *, door: bool) -> dict:
    """L1's wall at x = 6 m opened from y = 1 to 7 m (6 of its 8 m): with a door drawn across
    the gap, or left an open gap."""
    lv = doc["levels"]["L1"]
    lv["vertices"][5][:2] = _px(6.0, 1.0)
    lv["vertices"][6][:2] = _px(6.0, 7.0)
    if not door:
        lv["doors"] = []
    return doc


@pytest.fixture(scope="module")
def levels(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rmfrooms")
    out = {}
    for key, doc in (("tiny", building_doc()), ("wide door", _wide(building_doc(), door=True)),
                     ("open gap", _wide(building_doc(), door=False))):
        rb = read_rmf_building(write(folder / f"{key.replace(' ', '_')}.building.yaml", doc), resolution=0.1)
        out[key] = {lv.name: lv for lv in rb.levels}
    return out


def test_a_drawn_door_is_one_door_between_its_two_rooms_at_its_place_and_width(levels):
    l1 = levels["tiny"]["L1"]
    names = _rooms_named(l1)
    lobby, kitchen = names["lobby"], names["kitchen"]
    (door,) = [d for d in l1.map.doors.values() if d.source_id == "door1"]
    assert door.rooms == tuple(sorted((lobby, kitchen)))
    assert math.dist(door.center, (6.0, 4.0)) < 1e-6 and door.width == pytest.approx(1.0)
    assert door.kind == DoorKind.DOOR and abs(abs(door.yaw) - math.pi / 2) < 1e-6  # along the wall (y)
    # the rooms are the two sides of the wall, whole: every free cell west of it is the lobby
    for x, y in ((1.0, 1.0), (5.5, 7.5), (3.0, 4.0)):
        assert l1.map.room_at(x, y) == lobby
    for x, y in ((6.5, 0.5), (11.5, 7.5), (9.0, 4.0)):
        assert l1.map.room_at(x, y) == kitchen


def test_a_door_wider_than_the_segmentation_sees_still_separates_two_rooms(levels):
    l1 = levels["wide door"]["L1"]
    names = _rooms_named(l1)
    assert {"lobby", "kitchen"} <= set(names) and names["lobby"] != names["kitchen"]
    (door,) = [d for d in l1.map.doors.values() if d.source_id == "door1"]
    assert door.rooms == tuple(sorted((names["lobby"], names["kitchen"])))
    assert math.dist(door.center, (6.0, 4.0)) < 1e-6 and door.width == pytest.approx(6.0)


def test_a_gap_with_no_door_is_left_to_the_segmentation(levels):
    l1 = levels["open gap"]["L1"]
    # the same 6 m gap without a door: one open space, the second name a place inside it
    lobby = l1.map.room_at(3.0, 3.0)
    assert lobby == l1.map.room_at(9.0, 4.0)
    assert l1.map.rooms[lobby].name == "lobby"
    assert "kitchen" in {o.label for o in l1.map.objects.values()}
    assert {d.source_id for d in l1.map.doors.values()} == {"lift A door"}  # only the cabin's door


def test_the_lift_cabin_is_one_room_joined_by_its_door(levels):
    for level in levels["tiny"].values():
        cabin = _rooms_named(level)["lift A"]
        doors = [d for d in level.map.doors.values() if cabin in d.rooms]
        assert [d.source_id for d in doors] == ["lift A door"]
        (d,) = doors
        assert d.width == pytest.approx(1.0)
        other = d.rooms[0] if d.rooms[1] == cabin else d.rooms[1]
        assert level.map.rooms[other].category != "elevator"
