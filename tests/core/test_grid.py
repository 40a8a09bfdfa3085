import math

import numpy as np
import pytest

from intellimove.core.errors import MapValueError
from intellimove.core.grid import (
    COST_INSCRIBED,
    COST_LETHAL,
    COST_UNKNOWN,
    OccupancyGrid,
    costmap_to_occupancy,
    inflate,
)


def test_cell_world_round_trip_follows_map_server_origin():
    g = OccupancyGrid(np.zeros((4, 6), np.int8), 0.5, (10.0, -2.0, 0.0))
    # the bottom-left cell (row H-1, col 0) has its lower-left corner at the origin
    x, y = g.cell_to_world(3, 0)
    assert (float(x), float(y)) == (10.25, -1.75)
    # the top-right cell
    x, y = g.cell_to_world(0, 5)
    assert (float(x), float(y)) == (12.75, -0.25)
    rows, cols = np.meshgrid(np.arange(4), np.arange(6), indexing="ij")
    r, c = g.world_to_cell(*g.cell_to_world(rows, cols))
    assert np.array_equal(r, rows) and np.array_equal(c, cols)
    assert not g.in_bounds(*g.world_to_cell(9.99, -1.0))
    assert g.extent == (10.0, 13.0, -2.0, 0.0)


def test_yawed_origin_rotates_about_the_origin():
    g = OccupancyGrid(np.zeros((2, 2), np.int8), 1.0, (0.0, 0.0, math.pi / 2))
    x, y = g.cell_to_world(1, 1)  # grid-local (1.5, 0.5) rotated by +90 degrees
    assert float(x) == pytest.approx(-0.5) and float(y) == pytest.approx(1.5)
    r, c = g.world_to_cell(x, y)
    assert (int(r), int(c)) == (1, 1)


def test_masks():
    g = OccupancyGrid(np.array([[-1, 0, 30, 65, 100]], np.int8), 0.1)
    assert g.unknown.tolist() == [[True, False, False, False, False]]
    assert g.free.tolist() == [[False, True, True, False, False]]
    assert g.occupied.tolist() == [[False, False, False, True, True]]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"data": np.zeros((0, 3), np.int8), "resolution": 0.1}, "non-empty 2D"),
        ({"data": np.zeros((2, 2), np.float32), "resolution": 0.1}, "integers"),
        ({"data": np.full((2, 2), 101), "resolution": 0.1}, "-1..100"),
        ({"data": np.zeros((2, 2), np.int8), "resolution": 0.0}, "resolution"),
        ({"data": np.zeros((2, 2), np.int8), "resolution": float("nan")}, "resolution"),
        ({"data": np.zeros((2, 2), np.int8), "resolution": 0.1, "origin": (0, float("nan"), 0)}, "origin"),
    ],
)
def test_invalid_grids_are_refused(kwargs, match):
    with pytest.raises(MapValueError, match=match):
        OccupancyGrid(**kwargs)


def test_grid_data_is_read_only():
    g = OccupancyGrid(np.zeros((2, 2), np.int8), 0.1)
    with pytest.raises(ValueError):
        g.data[0, 0] = 100


def test_inflation_follows_nav2_values():
    data = np.zeros((1, 12), np.int8)
    data[0, 0] = 100
    data[0, 11] = -1
    c = inflate(OccupancyGrid(data, 0.1), 0.2, inflation_radius=0.5, cost_scaling_factor=3.0)
    assert c.data[0, 0] == COST_LETHAL
    assert c.data[0, 1:3].tolist() == [COST_INSCRIBED, COST_INSCRIBED]  # 0.1 and 0.2 m
    # 0.3 .. 0.5 m: 252 * exp(-3 (d - 0.2)), truncated like Nav2's cast to unsigned char
    expected = [int(252 * math.exp(-3.0 * (d - 0.2))) for d in (0.3, 0.4, 0.5)]
    assert c.data[0, 3:6].tolist() == pytest.approx(expected, abs=1)
    assert c.data[0, 6:11].tolist() == [0] * 5
    assert c.data[0, 11] == COST_UNKNOWN
    assert c.traversable.tolist() == [[False] * 3 + [True] * 8 + [False]]


def test_inflation_of_unknown_on_request_and_round_trip_to_occupancy():
    data = np.zeros((3, 3), np.int8)
    data[1, 1] = -1
    g = OccupancyGrid(data, 0.1)
    assert inflate(g, 0.1).data[0, 0] == 0
    assert inflate(g, 0.1, unknown_is_obstacle=True).data[0, 1] == COST_INSCRIBED
    back = costmap_to_occupancy(inflate(g, 0.1))
    assert np.array_equal(back.data, data)


def test_inflation_rejects_bad_radii():
    g = OccupancyGrid(np.zeros((2, 2), np.int8), 0.1)
    with pytest.raises(MapValueError, match="robot_radius"):
        inflate(g, -0.1)
    with pytest.raises(MapValueError, match="inflation_radius"):
        inflate(g, 0.3, inflation_radius=0.2)
