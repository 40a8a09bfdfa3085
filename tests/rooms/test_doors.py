import math

import numpy as np
import pytest
from room_grids import RES, blank, carve, two_rooms

from intellimove.core.errors import MapValueError
from intellimove.core.grid import OccupancyGrid
from intellimove.core.semantic_map import DoorKind
from intellimove.rooms import find_doors


def test_one_stretch_of_contact_is_one_door():
    grid = OccupancyGrid(np.zeros((10, 20), np.int8), 0.1)
    labels = np.zeros((10, 20), np.uint16)
    labels[:, :10] = 1
    labels[:, 10:] = 2
    (door,) = find_doors(labels, grid)
    assert door.rooms == (1, 2)
    assert door.width == pytest.approx(1.0)  # ten cells of 0.1 m
    assert abs(door.yaw - math.pi / 2) < 1e-6  # along the column: y direction in the map frame
    assert door.center[0] == pytest.approx(1.0, abs=0.051)


def test_two_separate_contacts_are_two_doors_and_corners_are_none():
    grid = OccupancyGrid(np.zeros((30, 20), np.int8), 0.1)
    labels = np.zeros((30, 20), np.uint16)
    labels[:, :10] = 1
    labels[:, 10:] = 2
    labels[5:25, 9:11] = 0  # a wall between the rooms except at both ends
    doors = find_doors(labels, grid)
    assert len(doors) == 2 and all(d.rooms == (1, 2) for d in doors)
    assert sorted(d.width for d in doors) == pytest.approx([0.5, 0.5])
    # rooms meeting at one corner cell only: no door
    corner = np.zeros((10, 10), np.uint16)
    corner[:5, :5] = 1
    corner[5:, 5:] = 2
    assert find_doors(corner, OccupancyGrid(np.zeros((10, 10), np.int8), 0.1)) == []


def test_door_between_segmented_rooms_is_on_a_free_cell():
    from intellimove.rooms import segment_rooms

    grid, _ = two_rooms(door=1.2)
    (door,) = segment_rooms(grid).doors
    r, c = grid.world_to_cell(*door.center)
    assert grid.free[int(r), int(c)]
    assert door.width == pytest.approx(1.2, abs=RES)


def test_three_rooms_in_a_row():
    data = blank(3.2, 9.4)
    for i in range(3):
        carve(data, 0.1, 0.1 + 3.1 * i, 3.0, 3.0)
    carve(data, 1.0, 3.1, 0.8, 0.1)
    carve(data, 1.0, 6.2, 0.8, 0.1)
    from intellimove.rooms import segment_rooms

    seg = segment_rooms(OccupancyGrid(data, RES))
    assert seg.n_rooms == 3
    assert sorted(d.rooms for d in seg.doors) == [(1, 2), (2, 3)]


def test_wide_contacts_are_openings_and_shapes_must_agree():
    grid = OccupancyGrid(np.zeros((30, 10), np.int8), 0.1)
    labels = np.zeros((30, 10), np.uint16)
    labels[:, :5] = 1
    labels[:, 5:] = 2
    (cut,) = find_doors(labels, grid)
    assert cut.kind is DoorKind.OPENING and cut.width == pytest.approx(3.0)
    (door,) = find_doors(labels, grid, opening_width=3.5)
    assert door.kind is DoorKind.DOOR
    with pytest.raises(MapValueError, match="shape"):
        find_doors(labels[:5], grid)
