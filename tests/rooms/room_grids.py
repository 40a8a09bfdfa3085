"""Tiny hand-drawn occupancy grids with known rooms and doors (0.05 m cells)."""

from __future__ import annotations

import numpy as np

from intellimove.core.grid import FREE, OCCUPIED, OccupancyGrid

RES = 0.05


def blank(h_m: float, w_m: float) -> np.ndarray:
    """An all-occupied canvas of ``h_m`` x ``w_m`` metres."""
    return np.full((round(h_m / RES), round(w_m / RES)), OCCUPIED, np.int8)


def cells(m: float) -> int:
    return round(m / RES)


def carve(data: np.ndarray, top: float, left: float, height: float, width: float) -> None:
    """Make a rectangle free; arguments in metres from the top-left corner (rows down, cols right)."""
    data[cells(top): cells(top + height), cells(left): cells(left + width)] = FREE


def two_rooms(door: float = 0.9) -> tuple[OccupancyGrid, tuple[int, int]]:
    """Two 4 m x 4 m rooms side by side, a 0.1 m wall between them with a ``door`` metres wide
    gap centred 2 m from the top. Returns the grid and the (row, col) of the gap's centre."""
    data = blank(4.2, 8.3)
    carve(data, 0.1, 0.1, 4.0, 4.0)
    carve(data, 0.1, 4.2, 4.0, 4.0)
    carve(data, 2.1 - door / 2, 4.1, door, 0.1)
    return OccupancyGrid(data, RES), (cells(2.1), cells(4.15))


def corridor_with_rooms() -> OccupancyGrid:
    """A 1.5 m wide, 12 m long corridor along the bottom and three 4 m x 3.5 m offices above
    it, each with a 0.9 m door in the corridor wall."""
    data = blank(5.4, 12.2)
    carve(data, 3.8, 0.1, 1.5, 12.0)  # corridor
    for i in range(3):
        left = 0.1 + i * 4.0
        carve(data, 0.2, left + 0.05, 3.5, 3.9)  # office
        carve(data, 3.7, left + 1.5, 0.1, 0.9)  # its door
    return OccupancyGrid(data, RES)


def furnished_room() -> OccupancyGrid:
    """One 6 m x 5 m room with chairs (0.4 m squares) and a desk standing in it."""
    data = blank(5.2, 6.2)
    carve(data, 0.1, 0.1, 5.0, 6.0)
    for top, left in ((1.0, 1.0), (1.0, 1.8), (1.0, 2.6), (3.5, 4.5), (2.4, 0.5)):
        data[cells(top): cells(top + 0.4), cells(left): cells(left + 0.4)] = OCCUPIED
    data[cells(2.0): cells(2.6), cells(2.5): cells(3.4)] = OCCUPIED  # a 0.9 m desk
    return OccupancyGrid(data, RES)


def wide_opening() -> OccupancyGrid:
    """Two 4 m x 4 m areas joined by a 2.5 m wide opening: one open space, not two rooms."""
    grid, _ = two_rooms(door=2.5)
    return grid
