"""The semantic graph's edges, read off the navigation graph.

The map's graph (:attr:`~intellimove.core.semantic_map.SemanticMap.edges`) is a view of the
:class:`~intellimove.graph.navgraph.NavGraph` the planner plans on: for each room, the fields
from its anchor and from each of its door centres over the room's walkable cells (the robot's
centre stays off inscribed and lethal cells of the costmap; see :mod:`.spaces` for how a point
enters them) give room-door (``connects``), room-object (``contains``) and door-door /
door-object (``traverse``) weights in metres. Doors too narrow for the robot and points it
cannot reach are reported as ``graph:`` warnings and get no edge.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..core.semantic_map import Edge, EdgeKind, ObjectInstance, SemanticMap
from .navgraph import EdgeLayer, NavGraph, edge_layer, kept_navgraph, remember


def _edge(u: str, v: str, room_node: str, d: float) -> Edge:
    kind = EdgeKind.TRAVERSE
    if u == room_node:
        kind = EdgeKind.CONNECTS if v.startswith("door:") else EdgeKind.CONTAINS
    key = (u, v) if u < v else (v, u)
    return Edge(key[0], key[1], kind, round(d, 4))


def object_edges(nav: NavGraph, obj: ObjectInstance) -> list[Edge]:
    """The edges of ``obj`` from the sources of its room (none when it cannot be reached)."""
    src = nav.edge_sources.get(obj.room) if obj.room is not None else None
    target = nav.targets.get(obj.node_id)
    if src is None or target is None:
        return []
    room_node = src.nodes[0]
    out = []
    dist = src.dist()
    offsets = target.offsets
    for row, (u, _) in enumerate(src.live()):
        d = float(np.min(dist[row][target.seeds] + offsets))
        if math.isfinite(d):
            out.append(_edge(u, obj.node_id, room_node, d))
    return out


def semantic_edges(nav: EdgeLayer) -> tuple[list[Edge], list[str]]:
    """The semantic graph's edges of ``nav``'s map and the ``graph:`` warnings (module docstring).
    Of two doors between the same rooms the shorter edge is kept."""
    smap, radius = nav.smap, nav.robot_radius
    best: dict[tuple[str, str], Edge] = {}
    warnings = []
    for door_id in nav.closed_by_radius:
        door = smap.doors[door_id]
        names = " - ".join(smap.rooms[r].name for r in door.rooms)
        warnings.append(f"graph: door:{door.id} ({names}, {door.width:.2f} m wide) is too narrow for a robot "
                        f"of radius {radius} m")
    for rid, room in smap.rooms.items():
        src = nav.edge_sources.get(rid)
        if src is None:
            warnings.append(f"graph: {room.name} (room:{rid}) has no cell a robot of radius {radius} m can stand on")
            continue
        objects = smap.objects_in(rid)
        empty = (np.zeros(0, np.int64), np.zeros(0))
        targets = []
        for o in objects:
            seeds = nav.object_seeds(o)
            targets.append((o.node_id, seeds if seeds is not None else empty))
        for node, (nodes, _) in list(zip(src.nodes, src.seeds, strict=True)) + targets:
            if len(nodes) == 0:
                warnings.append(f"graph: {node} cannot be reached from {room.name} (room:{rid}) by a "
                                f"robot of radius {radius} m")
        live = src.live()
        ends = live + targets
        dist = src.dist() if live else np.zeros((0, src.space.graph.n))
        for i, (u, _) in enumerate(live):
            for j in range(i + 1, len(ends)):
                v, (nodes, offsets) = ends[j]
                if len(nodes) == 0:
                    continue
                d = float(np.min(dist[i][nodes] + offsets))
                if not math.isfinite(d):
                    continue
                edge = _edge(u, v, room.node_id, d)
                key = (edge.u, edge.v)
                if key not in best or d < best[key].weight:
                    best[key] = edge
    return list(best.values()), warnings


def build_graph(smap: SemanticMap, *, robot_radius: float | None = None) -> SemanticMap:
    """A copy of ``smap`` whose edges are read off its navigation graph for ``robot_radius``
    metres (default: the map's) when the map keeps one (:func:`~.navgraph.navgraph`; the copy
    then keeps it too), else off the fields of the semantic graph's sources alone
    (:func:`~.navgraph.edge_layer`: the planner's fields are built by the planner). Doors or
    objects the robot cannot reach from a room are reported in ``warnings`` and get no edge there."""
    nav = kept_navgraph(smap, robot_radius=robot_radius)
    layer = edge_layer(smap, robot_radius=robot_radius) if nav is None else nav
    edges, found = semantic_edges(layer)
    warnings = [w for w in smap.warnings if not w.startswith("graph: ")] + found
    out = replace(smap, edges=edges, robot_radius=layer.robot_radius, warnings=warnings)
    if nav is not None:
        remember(nav, out)
    return out
