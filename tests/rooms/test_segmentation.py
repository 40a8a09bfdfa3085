import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from room_grids import RES, blank, carve, corridor_with_rooms, furnished_room, two_rooms, wide_opening

import intellimove.rooms as rooms
from intellimove.core.errors import MapValueError
from intellimove.core.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from intellimove.rooms import METHODS, segment_rooms


def assert_invariants(grid: OccupancyGrid, seg) -> None:
    labels = seg.labels
    assert labels.shape == grid.shape and labels.dtype == np.uint16
    assert not labels[~grid.free].any(), "only free cells are labelled"
    ids = set(np.unique(labels).tolist()) - {0}
    assert ids == set(range(1, seg.n_rooms + 1)), "ids are 1..N"
    # every free cell is in a room unless its free component is a speck of <= 0.25 m^2
    import cv2

    n, comp, stats, _ = cv2.connectedComponentsWithStats(grid.free.astype(np.uint8), connectivity=8)
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] * RES * RES > 0.25:
            assert labels[comp == k].all(), f"free component {k} has unlabelled cells"
    for d in seg.doors:
        assert d.rooms[0] in ids and d.rooms[1] in ids and d.width > 0


@pytest.mark.parametrize("method", list(METHODS))
@pytest.mark.parametrize("make", [lambda: two_rooms()[0], corridor_with_rooms, furnished_room, wide_opening])
def test_every_method_labels_every_free_cell(method, make):
    grid = make()
    assert_invariants(grid, segment_rooms(grid, method))


def test_two_rooms_and_a_door():
    grid, (row, col) = two_rooms()
    seg = segment_rooms(grid)
    assert seg.n_rooms == 2 and len(seg.doors) == 1
    door = seg.doors[0]
    assert door.rooms == (1, 2)
    x, y = grid.cell_to_world(row, col)
    assert math.dist(door.center, (float(x), float(y))) <= 1.5 * RES
    assert door.width == pytest.approx(0.9, abs=RES)
    assert abs(abs(door.yaw) - math.pi / 2) < 0.05  # the opening runs along the vertical wall
    areas = seg.areas(RES)
    assert areas == pytest.approx([16.0, 16.0], abs=0.1)
    # the rooms split at the wall: left room left of it, right room right of it
    left, right = seg.labels[row, col - 20], seg.labels[row, col + 20]
    assert {int(left), int(right)} == {1, 2}


def test_corridor_with_three_offices():
    grid = corridor_with_rooms()
    seg = segment_rooms(grid, "constriction")
    assert seg.n_rooms == 4 and len(seg.doors) == 3
    corridor = int(seg.labels[-5, 10])
    assert all(corridor in d.rooms for d in seg.doors)
    assert sorted(round(d.center[0], 1) for d in seg.doors) == pytest.approx([2.0, 6.0, 10.0], abs=0.1)
    assert all(abs(d.yaw) < 0.05 and d.width == pytest.approx(0.9, abs=RES) for d in seg.doors)


def test_furniture_does_not_split_a_room():
    assert segment_rooms(furnished_room(), "constriction").n_rooms == 1


def test_a_wide_opening_is_not_a_door():
    assert segment_rooms(wide_opening(), "constriction").n_rooms == 1
    # and a narrower door parameter keeps a 0.9 m door a door
    assert segment_rooms(two_rooms()[0], "constriction", door_width=1.0).n_rooms == 2
    assert segment_rooms(two_rooms()[0], "constriction", door_width=0.6).n_rooms == 1


def test_morphological_separates_large_rooms():
    # two 8 m x 8 m halls (64 m^2 each: above the 47 m^2 seed limit together and apart)
    data = blank(8.2, 16.3)
    carve(data, 0.1, 0.1, 8.0, 8.0)
    carve(data, 0.1, 8.2, 8.0, 8.0)
    carve(data, 3.6, 8.1, 0.9, 0.1)
    seg = segment_rooms(OccupancyGrid(data, RES), "morphological")
    assert seg.n_rooms == 2 and len(seg.doors) == 1


def test_one_room_and_trivial_maps():
    data = blank(3.0, 3.0)
    carve(data, 0.1, 0.1, 2.8, 2.8)
    seg = segment_rooms(OccupancyGrid(data, RES))
    assert seg.n_rooms == 1 and seg.doors == ()
    for value in (OCCUPIED, UNKNOWN):
        seg = segment_rooms(OccupancyGrid(np.full((40, 50), value, np.int8), RES))
        assert seg.n_rooms == 0 and seg.doors == () and seg.labels.shape == (40, 50)
    # a map that is free everywhere is one room (the map edge counts as a wall)
    assert segment_rooms(OccupancyGrid(np.full((60, 80), FREE, np.int8), RES)).n_rooms == 1
    # free specks of <= 0.25 m^2 are noise, not rooms
    data = blank(3.0, 3.0)
    data[10:14, 10:14] = FREE
    assert segment_rooms(OccupancyGrid(data, RES)).n_rooms == 0


def test_unknown_cells_are_not_free():
    grid, _ = two_rooms()
    data = grid.data.copy()
    data[data == OCCUPIED] = UNKNOWN
    seg = segment_rooms(OccupancyGrid(data, RES))
    assert seg.n_rooms == 2


def test_parameters_in_metres_carry_across_resolutions():
    grid, _ = two_rooms()
    coarse = OccupancyGrid(grid.data[::2, ::2], RES * 2)
    for g in (grid, coarse):
        seg = segment_rooms(g, "constriction")
        assert seg.n_rooms == 2 and seg.doors[0].width == pytest.approx(0.9, abs=2 * g.resolution)


def test_bad_requests_raise_clear_errors(monkeypatch):
    grid, _ = two_rooms()
    with pytest.raises(MapValueError, match=r"unknown segmentation method 'magic'.*constriction"):
        segment_rooms(grid, "magic")
    with pytest.raises(MapValueError, match=r"no parameter 'door'.*door_width"):
        segment_rooms(grid, "constriction", door=1.0)
    with pytest.raises(MapValueError, match="'door_width' must be a finite number >= 0"):
        segment_rooms(grid, "constriction", door_width=float("nan"))
    with pytest.raises(MapValueError, match="too coarse"):
        segment_rooms(OccupancyGrid(grid.data, 0.5))
    monkeypatch.setattr(rooms, "MAX_CELLS", 1000)
    with pytest.raises(MapValueError, match=r"too large to segment.*coarser resolution"):
        segment_rooms(grid)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 59), st.integers(0, 79), st.integers(1, 25), st.integers(1, 25)),
                max_size=12),
       st.sampled_from(list(METHODS)))
def test_invariants_hold_on_random_maps(boxes, method):
    data = np.full((60, 80), FREE, np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = OCCUPIED
    for r, c, h, w in boxes:
        data[r: r + h, c: c + w] = OCCUPIED if (r + c) % 3 else UNKNOWN
    grid = OccupancyGrid(data, 0.1)
    assert_invariants(grid, segment_rooms(grid, method))


def test_a_space_whose_peak_equals_a_level_keeps_its_cells():
    # clearance (cells) along a strip: a wide space (peak 10), a pass of 4 and a narrow space
    # whose plateau is exactly 5 cells, one of the levels (0.5 m at 0.1 m); float rounding of
    # the levels once left such a plateau without a seed, and its room vanished
    from intellimove.rooms._common import cells
    from intellimove.rooms.constriction import merge_tree_seeds

    profile = [10, 10, 9, 8, 7, 6, 5, 4, 4, 5, 5, 5, 4]
    dist = np.tile(np.array(profile, np.float32), (3, 1))
    free = np.ones(dist.shape, bool)
    levels = [cells(0.7 - i * 0.05, 0.1) for i in range(12)]
    seeds, deferred = merge_tree_seeds(free, dist, levels, ratio=1.5, margin=1.0, half_door=7.0,
                                       room_clearance=4.0)
    wide, narrow = int(seeds[1, 0]), int(seeds[1, 10])
    assert wide > 0 and narrow > 0 and wide != narrow and deferred == []
