"""Semantic-graph construction: geodesic edge weights on the inflated costmap.

For each room, one geodesic distance field is computed from each of its doors and from its
anchor over the room's traversable cells (the robot's centre stays off inscribed and lethal
cells of the costmap). Distances to objects are read off those fields, so a room with D
doors costs D + 1 searches however many objects it holds.

A point of interest (door centre, anchor, object) enters the walkable cells through the
cells of its room within a *reach* of it; the straight step from the point to such a cell is
part of the distance. Doors reach ``width / 2`` (plus one cell), anchors two cells, objects
``max(size) / 2 + object_reach`` metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from .geodesic import RegionGraph, distance_fields, region_graph
from .grid import Costmap, inflate
from .semantic_map import Edge, EdgeKind, SemanticMap

#: How far (m) beyond its half-size a robot may stop from an object to count as at it.
OBJECT_REACH = 1.0


@dataclass(frozen=True, eq=False)
class RoomSpace:
    """The walkable cells of one room and the move graph over them (a crop of the grid)."""

    room: int
    window: tuple[slice, slice]
    graph: RegionGraph

    def seeds(self, costmap: Costmap, x: float, y: float, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """Nodes within ``reach`` metres of map point ``(x, y)`` and their distances to it."""
        row, col = costmap.world_to_cell(x, y)
        r0, c0 = self.window[0].start, self.window[1].start
        k = math.ceil(reach / costmap.resolution) + 1
        h, w = self.graph.index.shape
        lr, lc = int(row) - r0, int(col) - c0
        rs, re = max(0, lr - k), min(h, lr + k + 1)
        cs, ce = max(0, lc - k), min(w, lc + k + 1)
        if rs >= re or cs >= ce:
            return np.zeros(0, np.int64), np.zeros(0)
        idx = self.graph.index[rs:re, cs:ce]
        rr, cc = np.nonzero(idx >= 0)
        if len(rr) == 0:
            return np.zeros(0, np.int64), np.zeros(0)
        cx, cy = costmap.cell_to_world(rr + rs + r0, cc + cs + c0)
        d = np.hypot(cx - x, cy - y)
        keep = d <= reach
        return idx[rr[keep], cc[keep]].astype(np.int64), d[keep]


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


def door_passable(costmap: Costmap, center: tuple[float, float], width: float, yaw: float) -> bool:
    """Whether the robot's centre fits through the opening: a traversable cell lies on the
    door line (within one cell of it, and within ``width / 2`` metres of the centre along
    the direction ``yaw``)."""
    row, col = costmap.world_to_cell(*center)
    k = math.ceil(width / 2.0 / costmap.resolution)
    r0, r1 = max(0, int(row) - k), min(costmap.height, int(row) + k + 1)
    c0, c1 = max(0, int(col) - k), min(costmap.width, int(col) + k + 1)
    if r0 >= r1 or c0 >= c1:
        return False
    rr, cc = np.nonzero(costmap.traversable[r0:r1, c0:c1])
    x, y = costmap.cell_to_world(rr + r0, cc + c0)
    dx, dy = x - center[0], y - center[1]
    along = dx * math.cos(yaw) + dy * math.sin(yaw)
    across = -dx * math.sin(yaw) + dy * math.cos(yaw)
    return bool(((np.abs(along) <= width / 2.0) & (np.abs(across) <= costmap.resolution * 1.01)).any())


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
        if not door_passable(costmap, d.center, d.width, d.yaw):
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
        sources = [(room.node_id, space.seeds(costmap, *room.anchor, 2 * res))]
        sources += [(d.node_id, space.seeds(costmap, *d.center, door_reach(d.width, res))) for d in doors]
        targets = [(o.node_id, space.seeds(costmap, o.x, o.y, object_reach(o.size))) for o in objects]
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
