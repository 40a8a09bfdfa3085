"""Where a robot can stand in each room: walkable cells, their move graphs, and how points of
interest (door centres, anchors, objects) enter them.

A point of interest enters the walkable cells through the cells of its room within a *reach*
of it that a robot there can get to (see :func:`reachable_cells`); the straight step from the
point to such a cell is part of any distance measured from it, counted in octile metres (the
grid's own metric). Doors reach ``width / 2`` plus a cell, anchors two cells, objects
``max(size) / 2 + OBJECT_REACH`` metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from ..core.geodesic import RegionGraph, region_graph
from ..core.grid import COST_INSCRIBED, Costmap
from ..core.semantic_map import SemanticMap

#: How far (m) beyond its half-size a robot may stop from an object to count as at it.
OBJECT_REACH = 1.0


@dataclass(frozen=True, eq=False)
class RoomSpace:
    """The walkable cells of one room and the move graph over them (a crop of the grid)."""

    room: int
    window: tuple[slice, slice]
    graph: RegionGraph

    def seeds(self, costmap: Costmap, labels: np.ndarray, x: float, y: float, reach: float,
              rooms: tuple[int, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """This room's nodes among :func:`reachable_cells` of map point ``(x, y)`` (m) and
        their distances to it; ``rooms`` are the rooms the point joins (default: this one)."""
        rows, cols, dist = reachable_cells(costmap, labels, (x, y), reach, rooms or (self.room,))
        r0, c0 = self.window[0].start, self.window[1].start
        h, w = self.graph.index.shape
        lr, lc = rows - r0, cols - c0
        inside = (lr >= 0) & (lr < h) & (lc >= 0) & (lc < w)
        idx = np.full(len(rows), -1, np.int64)
        idx[inside] = self.graph.index[lr[inside], lc[inside]]
        keep = idx >= 0
        return idx[keep], dist[keep]


def reachable_cells(costmap: Costmap, labels: np.ndarray, point: tuple[float, float], reach: float,
                    rooms: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Walkable cells of ``rooms`` within ``reach`` metres of map point ``point`` that a robot
    standing there can get to without leaving them: of the 4-connected pieces (the move
    model's connectivity: no corner cutting) of such cells in a window around the point, the
    one spanning the most of ``rooms``, then the one nearest the point. Returns global
    ``rows, cols`` and each cell's distance (m) to the point in the move model's own metric
    (octile: what an 8-connected move there would cost); empty when none."""
    res = costmap.resolution
    row, col = (int(v) for v in costmap.world_to_cell(*point))
    k = math.ceil(reach / res) + 3
    r0, c0 = max(0, row - k), max(0, col - k)
    r1, c1 = min(costmap.height, row + k + 1), min(costmap.width, col + k + 1)
    empty = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    if r0 >= r1 or c0 >= c1:
        return empty
    lab = labels[r0:r1, c0:c1]
    ours = lab == rooms[0]
    for r in rooms[1:]:
        ours |= lab == r
    walk = (costmap.data[r0:r1, c0:c1] < COST_INSCRIBED) & ours
    rr, cc = np.nonzero(walk)
    if len(rr) == 0:
        return empty
    x, y = costmap.cell_to_world(rr + r0, cc + c0)
    dx, dy = np.abs(x - point[0]), np.abs(y - point[1])
    near = np.hypot(dx, dy) <= reach
    d = np.maximum(dx, dy) + (math.sqrt(2.0) - 1.0) * np.minimum(dx, dy)
    if not near.any():
        return empty
    _, comp = cv2.connectedComponents(walk.astype(np.uint8), connectivity=4)
    pieces = comp[rr, cc]
    candidates = np.unique(pieces[near])
    if len(candidates) == 1:  # one piece within reach: it is the one
        m = near & (pieces == candidates[0])
        return rr[m] + r0, cc[m] + c0, d[m]
    best, best_key = -1, None
    for piece in candidates:
        m = near & (pieces == piece)
        spans = 1 if len(rooms) == 1 else len(np.unique(lab[rr[m], cc[m]]))
        key = (-spans, float(d[m].min()))
        if best_key is None or key < best_key:
            best, best_key = int(piece), key
    m = near & (pieces == best)
    return rr[m] + r0, cc[m] + c0, d[m]


def room_spaces(smap: SemanticMap, costmap: Costmap) -> dict[int, RoomSpace]:
    """The walkable cells of every room as :class:`RoomSpace` crops."""
    labels = smap.room_labels.astype(np.int32)
    boxes = ndimage.find_objects(labels)
    trav = costmap.traversable
    out: dict[int, RoomSpace] = {}
    for rid in smap.rooms:
        if rid > len(boxes) or boxes[rid - 1] is None:
            continue
        win = boxes[rid - 1]
        mask = trav[win] & (labels[win] == rid)
        out[rid] = RoomSpace(rid, win, region_graph(mask, costmap.resolution))
    return out


def door_passable(costmap: Costmap, labels: np.ndarray, center: tuple[float, float], width: float,
                  rooms: tuple[int, int]) -> bool:
    """Whether the robot can cross between the two rooms at ``center`` (m): the cells it can
    get to within ``width / 2`` (plus a cell) of it hold cells of both rooms."""
    rows, cols, _ = reachable_cells(costmap, labels, center, door_reach(width, costmap.resolution), rooms)
    return len(np.unique(labels[rows, cols])) == 2


def door_reach(width: float, resolution: float) -> float:
    return width / 2.0 + resolution


def object_reach(size: tuple[float, float, float]) -> float:
    return max(size[0], size[1]) / 2.0 + OBJECT_REACH
