"""The navigation graph as a Nav2 Route Server graph: the GeoJSON that ``nav2_route``'s
``GeoJsonGraphFileLoader`` loads (``graph_filepath``, or the ``set_route_graph`` service).

A ``FeatureCollection`` whose ``Point`` features are nodes and ``MultiLineString`` features
directed edges, every coordinate ``[x, y]`` in metres in the map frame (``properties.frame``,
default ``"map"``: the route server transforms nodes of any other frame into its
``route_frame`` through TF). Per map (one floor of a building):

* **nodes** (integer ids, at most 65535: ``ComputeRoute``'s ``start_id``/``goal_id`` are
  ``uint16``): a node at each room's anchor (metadata ``room``, ``name``, ``category``), one
  at each point where the planner crosses a door (metadata ``door``, ``kind``, ``width`` in
  metres, ``rooms``): a doorway the planner crosses at one point (narrower than 0.75 m, every
  door of an Open-RMF map) is one node at its centre, a wider doorway or an opening one node
  per crossing point (both ends of its walkable stretch and one every 0.5 m), so that routes on
  the graph cost what the planner's cost; on a building, one node at each lift or stairs stop
  of the floor (metadata ``connector``: ``name``, ``kind``, ``floors``), whose id is the
  connector's place in the building's list plus one on every floor it serves;
* **edges**, both directions of every passage, weighted by the planner's geodesic metres
  (``cost``; ``overridable: false``, so the route server's edge scorers keep them): room
  anchor <-> crossing (leaving a room costs what a plan from the room pays, entering it what
  a plan to it pays), crossing <-> crossing through a room (the planner's portal-to-portal
  metres, the cheapest room where two rooms join the same pair), stop <-> crossing and
  stop <-> anchor in the stop's room; metadata ``room`` = the room the edge runs through. An
  edge that ends at a crossing of a doorway (kind ``door``) carries the operation
  ``open_door`` (trigger ``ON_ENTER``, metadata ``door_id``). Closed doors
  (``Door.is_open`` false) and doors too narrow for the robot are left out, nodes and edges,
  and listed in the collection's ``intellimove`` member (which the loader ignores).

Metadata holds only objects, strings, bools, numbers and arrays of them, each float written as a
float (``0.9``, ``10.0``): the loader reads integers and floats into different C++ types.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..core.building import Building, Connector
from ..core.errors import IntelliMoveError, MapValueError
from ..core.semantic_map import DoorKind, room_node
from ..io.atomic import atomic_directory, write_file
from ..io.building import floor_file_name
from ..planning.planner import SemanticPlanner

FRAME = "map"
#: Largest node id: the ``ComputeRoute`` action names its start and goal nodes as ``uint16``.
MAX_NODE_ID = 65535
#: Smallest edge cost (m): the route server refuses a fixed cost <= 0.
MIN_COST = 1e-4
#: The file beside a building's floor graphs that says which nodes its lifts and stairs are.
CONNECTORS_FILE = "connectors.json"

Point = tuple[float, float]


def _xy(p: Sequence[float]) -> list[float]:
    return [round(float(p[0]), 4), round(float(p[1]), 4)]


def route_graph(planner: SemanticPlanner, *, name: str = "", floor: str | None = None,
                connectors: Sequence[Connector] = (), frame: str = FRAME) -> dict[str, Any]:
    """The Nav2 route graph (a GeoJSON ``FeatureCollection``, see the module docstring) of
    ``planner``'s map for its robot radius; coordinates in metres in map frame ``frame``.

    ``floor`` names the building floor the map is (added to the nodes' metadata);
    ``connectors`` are the building's lifts and stairs (all of them, in the building's order:
    the stop on ``floor`` of ``connectors[k]`` is node ``k + 1``). Raises
    :class:`MapValueError` when the graph would have no edge or a node id above 65535.
    """
    smap, nav = planner.smap, planner.navgraph
    here: dict[str, Any] = {} if floor is None else {"floor": floor}
    closed = sorted(d for d in planner.closed if d in smap.doors)
    portals = [p for p in nav.portals if p.door not in planner.closed
               and any(p.index in rf.portal_rows for rf in nav.fields.values())]
    ids: dict[str, int] = {f"stop:{k}": k + 1 for k, c in enumerate(connectors)
                           if floor is not None and c.stop_on(floor) is not None}
    nodes: list[tuple[str, Point, dict[str, Any]]] = []
    edges: list[tuple[str, str, float, int]] = []
    warnings: list[str] = []

    def link(a: str, b: str, ab: float, ba: float, room: int) -> None:
        if math.isfinite(ab) and math.isfinite(ba):  # a passage is written both ways or not at all
            edges.extend([(a, b, ab, room), (b, a, ba, room)])

    # room anchors <-> crossing points
    for r, rm in sorted(smap.rooms.items()):
        target = nav.targets.get(room_node(r))
        if target is None:
            continue
        key = room_node(r)
        nodes.append((key, rm.anchor, {"room": r, "name": rm.name, "category": rm.category, **here}))
        _, leave = planner.exit_costs(planner.start_point(key))
        rows = nav.fields[r].portal_rows
        for p in portals:
            if p.index in rows:
                link(key, f"portal:{p.index}", leave.get(p.index, math.inf), float(target.via[rows[p.index]]), r)
    # crossing points: one node each; edges between two of one room (the cheapest room per pair)
    for p in portals:
        d = smap.doors[p.door]
        meta = {"door": d.id, "kind": str(d.kind), "width": round(float(d.width), 4), "rooms": list(d.rooms), **here}
        nodes.append((f"portal:{p.index}", p.point, meta))
    keep = {p.index for p in portals}
    best: dict[tuple[int, int], tuple[float, int]] = {}
    for (i, j, r), (metres, _) in nav.hops.items():
        pair = (min(i, j), max(i, j))
        if i in keep and j in keep and (pair not in best or metres < best[pair][0]):
            best[pair] = (metres, r)
    for (i, j), (metres, r) in best.items():
        link(f"portal:{i}", f"portal:{j}", metres, metres, r)
    # lift and stairs stops of this floor
    for k, c in enumerate(connectors):
        stop = c.stop_on(floor) if floor is not None else None
        if stop is None:
            continue
        try:
            room_id, leave = planner.exit_costs(stop.point)
        except IntelliMoveError as e:
            warnings.append(f"{c.kind} {c.name}: its stop is left out ({e})")
            del ids[f"stop:{k}"]
            continue
        key = f"stop:{k}"
        nodes.append((key, stop.point, {"connector": {"name": c.name, "kind": c.kind, "floors": list(c.floors)},
                                        "room": room_id, "yaw": round(float(stop.yaw), 6), **here}))
        for p in portals:
            if p.index in leave:
                link(key, f"portal:{p.index}", leave[p.index], leave[p.index], room_id)
        if room_node(room_id) in nav.targets:
            to_anchor = float(planner.route_costs(stop.point, [room_node(room_id)])[0])
            link(key, room_node(room_id), to_anchor, to_anchor, room_id)

    next_id = len(connectors) + 1
    for key, _, _ in nodes:
        if key not in ids:
            ids[key] = next_id
            next_id += 1
    where = name or "the map"
    if max(ids.values(), default=0) > MAX_NODE_ID:
        raise MapValueError(f"{where}: {len(ids)} route graph nodes need ids above {MAX_NODE_ID}, which "
                            "ComputeRoute's uint16 start_id/goal_id cannot name")
    if not edges:
        raise MapValueError(f"{where}: the route graph has {len(nodes)} node(s) and no edge (the map has no "
                            "passage between two places); Nav2's graph loader refuses a graph without edges")
    nodes.sort(key=lambda n: ids[n[0]])
    point = {key: p for key, p, _ in nodes}
    features: list[dict[str, Any]] = [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": _xy(p)},
         "properties": {"id": ids[key], "frame": frame, "metadata": meta}} for key, p, meta in nodes]
    doors = {f"portal:{p.index}": smap.doors[p.door] for p in portals}
    for n, (u, v, cost, room) in enumerate(edges, start=next_id):
        props: dict[str, Any] = {"id": n, "startid": ids[u], "endid": ids[v], "cost": round(max(cost, MIN_COST), 4),
                                 "overridable": False, "metadata": {"room": room}}
        door = doors.get(v)
        if door is not None and door.kind == DoorKind.DOOR:
            props["operations"] = {"open_door": {"type": "open_door", "trigger": "ON_ENTER",
                                                 "metadata": {"door_id": door.id}}}
        features.append({"type": "Feature", "properties": props,
                         "geometry": {"type": "MultiLineString", "coordinates": [[_xy(point[u]), _xy(point[v])]]}})
    info: dict[str, Any] = {"frame": frame, "units": "m", "robot_radius": float(planner.robot_radius), **here,
                            "doors_left_out": {"closed": closed, "too_narrow": sorted(planner.closed_by_radius)}}
    if warnings:
        info["warnings"] = warnings
    return {"type": "FeatureCollection", "name": name, "intellimove": info, "features": features}


def building_route_graphs(building: Building, *, robot_radius: float | None = None,
                          frame: str = FRAME) -> tuple[dict[str, dict[str, Any]], dict[str, Any]]:
    """One route graph per floor of ``building`` (file name ``<floor>.geojson`` -> graph, in
    floor order; :func:`route_graph`) and the connectors document (``connectors.json``):
    floors with their graph file and elevation (m), and per lift or stairway its kind, name and
    stops (floor, graph file, node id, room, pose in that floor's map frame: m, rad)."""
    taken: set[str] = {CONNECTORS_FILE.casefold()}
    files = {f.name: floor_file_name(f.name, taken, prefix="") + ".geojson" for f in building.floors}
    graphs: dict[str, dict[str, Any]] = {}
    for f in building.floors:
        planner = SemanticPlanner(f.map, robot_radius=robot_radius)
        graphs[files[f.name]] = route_graph(planner, name=f.name, floor=f.name, connectors=building.connectors,
                                            frame=frame)
    written = {(f, ft["properties"]["id"]) for f, g in graphs.items() for ft in g["features"]
               if ft["geometry"]["type"] == "Point"}
    doc = {
        "building": building.name, "frame": frame,
        "floors": [{"name": f.name, "elevation": float(f.elevation), "graph": files[f.name]} for f in building.floors],
        "connectors": [{"name": c.name, "kind": c.kind, "node_id": k + 1,
                        "stops": [{"floor": s.floor, "graph": files[s.floor], "node_id": k + 1, "room": s.room,
                                   "x": round(s.x, 4), "y": round(s.y, 4), "yaw": round(s.yaw, 6)}
                                  for s in c.stops if (files[s.floor], k + 1) in written]}
                       for k, c in enumerate(building.connectors)],
    }
    return graphs, doc


def geojson_text(doc: dict[str, Any]) -> str:
    """``doc`` as JSON text, one feature per line (no NaN or infinity)."""
    head = {k: v for k, v in doc.items() if k != "features"}
    lines = ",\n".join(json.dumps(f, allow_nan=False) for f in doc.get("features", []))
    return json.dumps(head, allow_nan=False)[:-1] + ', "features": [\n' + lines + "\n]}\n"


def write_route_graph(doc: dict[str, Any], path: str | os.PathLike) -> Path:
    """Write one route graph to ``path`` atomically (a temporary file renamed into place)."""
    return write_file(path, geojson_text(doc).encode("utf-8"))


def write_building_route_graphs(graphs: dict[str, dict[str, Any]], connectors: dict[str, Any],
                                path: str | os.PathLike) -> Path:
    """Write a building's floor graphs and ``connectors.json`` into the new (or empty) folder
    ``path``, built under a hidden name and renamed into place in one step."""
    with atomic_directory(path) as tmp:
        for name, doc in graphs.items():
            write_route_graph(doc, tmp / name)
        write_file(tmp / CONNECTORS_FILE, (json.dumps(connectors, indent=2, allow_nan=False) + "\n").encode("utf-8"))
    return Path(path)
