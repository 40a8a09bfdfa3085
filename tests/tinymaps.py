"""A hand-made two-room map for exact object-mapping tests.

6 m x 4 m at 0.1 m cells, origin (0, 0): border walls, and a wall at x = 3.0-3.1 m with a
doorway at y = 1.5-2.5 m. Room 1 (office 1) is left of the wall, room 2 (office 2) right of it
(the doorway's cells belong to room 2).
"""

from __future__ import annotations

import math

import numpy as np

from intellimove.core.detections import Detection, Frame, Sensor
from intellimove.core.grid import OccupancyGrid
from intellimove.core.semantic_map import Door, Room, SemanticMap

RES = 0.1


def two_rooms(objects=()) -> SemanticMap:
    h, w = 40, 60
    data = np.zeros((h, w), np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[:, 30] = 100
    data[15:25, 30] = 0  # doorway: rows 15-24 are y = 1.5 .. 2.5 m
    grid = OccupancyGrid(data, RES, (0.0, 0.0, 0.0))
    labels = np.zeros((h, w), np.uint16)
    labels[1:-1, 1:30] = 1
    labels[1:-1, 30:-1] = 2
    labels[data == 100] = 0
    rooms = [Room(1, "office 1", "office", (1.5, 2.0), float((labels == 1).sum()) * RES ** 2),
             Room(2, "office 2", "office", (4.5, 2.0), float((labels == 2).sum()) * RES ** 2)]
    doors = [Door(1, (1, 2), (3.05, 2.0), 1.0, math.pi / 2)]
    return SemanticMap(grid, labels, rooms, doors, list(objects))


def sensor(x: float, y: float, yaw: float = 0.0, *, fov: float = math.radians(90), rng: float = 5.0) -> Sensor:
    return Sensor(x, y, yaw, fov, rng, 0.0)


def det(label: str, x: float, y: float, sigma: float = 0.1, **kw) -> Detection:
    return Detection(label, x, y, (sigma ** 2, 0.0, sigma ** 2), **kw)


class Clock:
    """Frames numbered 0, 1, ... at 0.25 s."""

    def __init__(self) -> None:
        self.k = 0

    def __call__(self, s: Sensor, *dets: Detection) -> Frame:
        f = Frame(self.k, self.k * 0.25, s, tuple(dets))
        self.k += 1
        return f
