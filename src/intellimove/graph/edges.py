"""Semantic-graph construction: geodesic edge weights on the inflated costmap.

For each room, one geodesic distance field is computed from each of its doors and from its
anchor over the room's traversable cells (the robot's centre stays off inscribed and lethal
cells of the costmap). Distances to objects are read off those fields, so a room with D
doors costs D + 1 searches however many objects it holds.

A point of interest (door centre, anchor, object) enters the walkable cells through the
cells of its room within a *reach* of it that a robot there can get to (see
:func:`reachable_cells`); the straight step from the point to such a cell is part of the
distance, counted in octile metres (the grid's own metric). Doors reach ``width / 2`` plus a
cell, anchors two cells, objects ``max(size) / 2 + OBJECT_REACH`` metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy import ndimage

from ..core.geodesic import RegionGraph, distance_fields, region_graph
from ..core.grid import COST_INSCRIBED, Costmap, inflate
from ..core.semantic_map import Edge, EdgeKind, SemanticMap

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
    walk = (costmap.data[r0:r1, c0:c1] < COST_INSCRIBED) & np.isin(lab, rooms)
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
    best, best_key = -1, None
    for piece in np.unique(pieces[near]):
        m = near & (pieces == piece)
        key = (-len(np.unique(lab[rr[m], cc[m]])), float(d[m].min()))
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


def build_graph(smap: SemanticMap, *, robot_radius: float | None = None) -> SemanticMap:
    """A copy of ``smap`` whose edges are recomputed on the costmap inflated by
    ``robot_radius`` metres (default: the map's own). Doors or objects the robot cannot
    reach from a room are reported in ``warnings`` and get no edge there."""
    radius = smap.robot_radius if robot_radius is None else float(robot_radius)
    costmap = inflate(smap.grid, radius)
    spaces = room_spaces(smap, costmap)
    res = costmap.resolution
    best: dict[tuple[str, str], Edge] = {}  # two doors between the same rooms: keep the shorter
    warnings = [w for w in smap.warnings if not w.startswith("graph: ")]
    closed = set()
    for d in smap.doors.values():
        if not door_passable(costmap, smap.room_labels, d.center, d.width, d.rooms):
            closed.add(d.id)
            names = " - ".join(smap.rooms[r].name for r in d.rooms)
            warnings.append(f"graph: door:{d.id} ({names}, {d.width:.2f} m wide) is too narrow for a robot "
                            f"of radius {radius} m")
    for rid, room in smap.rooms.items():
        space = spaces.get(rid)
        doors = [d for d in smap.doors_of(rid) if d.id not in closed]
        objects = smap.objects_in(rid)
        if space is None or space.graph.n == 0:
            warnings.append(f"graph: {room.name} (room:{rid}) has no cell a robot of radius {radius} m can stand on")
            continue
        labels = smap.room_labels
        sources = [(room.node_id, space.seeds(costmap, labels, *room.anchor, 2 * res))]
        sources += [(d.node_id, space.seeds(costmap, labels, *d.center, door_reach(d.width, res), d.rooms))
                    for d in doors]
        targets = [(o.node_id, space.seeds(costmap, labels, o.x, o.y, object_reach(o.size))) for o in objects]
        for node, (nodes, _) in sources + targets:
            if len(nodes) == 0:
                warnings.append(f"graph: {node} cannot be reached from {room.name} (room:{rid}) by a "
                                f"robot of radius {radius} m")
        live = [(n, s) for n, s in sources if len(s[0])]
        fields = distance_fields(space.graph, [s for _, s in live])
        for i, (u, _) in enumerate(live):
            for j in range(i + 1, len(live) + len(targets)):
                v, (nodes, offsets) = (live + targets)[j]
                if len(nodes) == 0:
                    continue
                d = float(np.min(fields[i][nodes] + offsets))
                if not math.isfinite(d):
                    continue
                kind = EdgeKind.TRAVERSE
                if u == room.node_id:
                    kind = EdgeKind.CONNECTS if v.startswith("door:") else EdgeKind.CONTAINS
                key = (u, v) if u < v else (v, u)
                if key not in best or d < best[key].weight:
                    best[key] = Edge(key[0], key[1], kind, round(d, 4))
    return replace(smap, edges=list(best.values()), robot_radius=radius, warnings=warnings)
