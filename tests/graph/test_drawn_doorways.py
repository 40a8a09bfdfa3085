"""On a map whose doorways are drawn leaves (provenance ``door_crossing: centre``: RMF levels) a
door is crossed at its centre whatever its width; elsewhere a contact as wide gets portals along it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from intellimove.core.grid import OccupancyGrid
from intellimove.graph.navgraph import build_navgraph
from intellimove.rooms import RoomSegmentation, find_doors, room_layer


def _two_rooms():
    data = np.full((42, 82), 100, np.int8)
    data[1:41, 1:40] = 0
    data[1:41, 42:81] = 0
    data[13:28, 40:42] = 0  # a 1.5 m gap in the wall at x = 4 m
    grid = OccupancyGrid(data, 0.1)
    labels = np.where(data == 0, 1, 0).astype(np.uint16)
    labels[:, 41:][data[:, 41:] == 0] = 2
    smap = room_layer(grid, RoomSegmentation(labels, tuple(find_doors(labels, grid)), "given"))
    assert len(smap.rooms) == 2 and len(smap.doors) == 1
    return smap


def test_a_drawn_doorway_has_one_portal_at_its_centre_a_found_one_several():
    smap = _two_rooms()
    (door,) = smap.doors.values()
    assert door.width > 0.75
    found = build_navgraph(smap)
    assert len(found.door_portals(door.id)) > 1
    named = type(smap)(smap.grid, smap.room_labels, smap.rooms, {door.id: replace(door, source_id="door1")})
    assert len(build_navgraph(named).door_portals(door.id)) > 1  # a floor plan's named door: as before
    drawn = replace(named, provenance={"door_crossing": "centre"})
    nav = build_navgraph(drawn)
    (portal,) = nav.door_portals(door.id)
    assert nav.portals[portal].point == door.center
