"""What Nav2's Route Server accepts as a GeoJSON route graph, written from its rules (issue 26
and ``nav2_route``'s ``GeoJsonGraphFileLoader``, ``route_planner.cpp``), not from our writer;
and a plain Dijkstra on such a graph. ``benchmarks/route_graph.py`` uses both too.

The loader (nlohmann::json): ``features`` whose ``geometry.type`` is ``Point`` are nodes
(``properties.id`` as ``unsigned int``, ``geometry.coordinates[0]``/``[1]`` as float, optional
``properties.frame``), ``MultiLineString`` or ``LineString`` edges (``id``, ``startid``,
``endid``: an unknown node id throws), optional ``cost`` (float) and ``overridable`` (bool,
default true); ``metadata`` objects recurse, other values must be numbers (unsigned, signed and
float become different C++ types), bools or strings, arrays hold only those (a null, an array
of arrays or of objects throws); ``operations`` are iterated by value, each needs a string
``type`` and a ``trigger`` (an unknown trigger string silently reads as ``NODE``, so only the
three names pass here) and may hold ``metadata``. No nodes or no edges: the graph is refused.
The planner then refuses a fixed cost (``overridable: false``) that is not > 0.
"""

from __future__ import annotations

import heapq
import json
import math
from pathlib import Path
from typing import Any

TRIGGERS = ("NODE", "ON_ENTER", "ON_EXIT")
UINT16 = 65535


def _integer(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _number(v: Any) -> bool:
    return (_integer(v) or isinstance(v, float)) and math.isfinite(v)


def _primitive(v: Any) -> bool:
    return isinstance(v, str | bool) or _number(v)


def _metadata(where: str, meta: Any, floats: tuple[str, ...], problems: list[str]) -> None:
    if not isinstance(meta, dict):
        problems.append(f"{where}: metadata must be an object, got {type(meta).__name__}")
        return
    for key, value in meta.items():
        at = f"{where}.{key}"
        if isinstance(value, dict):
            _metadata(at, value, floats, problems)
        elif isinstance(value, list):
            if not all(_primitive(x) for x in value):
                problems.append(f"{at}: an array may hold only strings, bools and numbers, got {value!r}")
        elif not _primitive(value):
            problems.append(f"{at}: {value!r} is not an object, string, bool, number or array")
        if key in floats and not isinstance(value, float):
            problems.append(f"{at}: {value!r} must be written as a float (the plugins read it as one)")


def check_route_graph(doc: Any, *, frame: str = "map", floats: tuple[str, ...] = ("width", "yaw")) -> list[str]:
    """Every way ``doc`` (parsed JSON) breaks the loader's rules; ``[]`` when the route server
    can load it. ``frame``: the frame every node must name; ``floats``: metadata keys whose
    values must be JSON floats."""
    problems: list[str] = []
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection" or not isinstance(doc.get("features"), list):
        return ["not a FeatureCollection with a features array"]
    nodes: dict[int, tuple[float, float]] = {}
    edges: list[tuple[str, dict[str, Any]]] = []
    seen: set[int] = set()
    for k, f in enumerate(doc["features"]):
        at = f"features[{k}]"
        geom, props = (f.get("geometry"), f.get("properties")) if isinstance(f, dict) else (None, None)
        if not (isinstance(f, dict) and f.get("type") == "Feature" and isinstance(geom, dict)
                and isinstance(props, dict)):
            problems.append(f"{at}: not a Feature with a geometry and properties")
            continue
        fid = props.get("id")
        if not _integer(fid) or fid < 0:
            problems.append(f"{at}: properties.id must be an integer >= 0, got {fid!r}")
            continue
        if fid in seen:
            problems.append(f"{at}: id {fid} is taken (node and edge ids are unique together)")
        seen.add(fid)
        if "metadata" in props:
            _metadata(f"{at}.metadata", props["metadata"], floats, problems)
        if geom.get("type") == "Point":
            xy = geom.get("coordinates")
            if fid > UINT16:
                problems.append(f"{at}: node id {fid} > {UINT16} (ComputeRoute's start_id/goal_id are uint16)")
            if not (isinstance(xy, list) and len(xy) == 2 and all(_number(v) for v in xy)):
                problems.append(f"{at}: coordinates must be [x, y] in metres, got {xy!r}")
                continue
            if props.get("frame") != frame:
                problems.append(f"{at}: frame must be {frame!r}, got {props.get('frame')!r}")
            nodes[fid] = (float(xy[0]), float(xy[1]))
        elif geom.get("type") == "MultiLineString":
            lines = geom.get("coordinates")
            if not (isinstance(lines, list) and lines and all(
                    isinstance(ln, list) and len(ln) >= 2 and all(
                        isinstance(p, list) and len(p) == 2 and all(_number(v) for v in p) for p in ln)
                    for ln in lines)):
                problems.append(f"{at}: a MultiLineString's coordinates must be lines of [x, y] points")
            edges.append((at, props))
        else:
            problems.append(f"{at}: geometry {geom.get('type')!r} is neither a node (Point) nor an edge "
                            "(MultiLineString)")
    if not nodes or not edges:
        problems.append(f"{len(nodes)} node(s) and {len(edges)} edge(s): the loader needs at least one of each")
    pairs = set()
    for at, props in edges:
        for end in ("startid", "endid"):
            if not _integer(props.get(end)) or props[end] not in nodes:
                problems.append(f"{at}: {end} {props.get(end)!r} names no node")
        cost = props.get("cost")
        if not (isinstance(cost, float) and math.isfinite(cost) and cost > 0):
            problems.append(f"{at}: cost must be a float > 0, got {cost!r}")
        if not isinstance(props.get("overridable"), bool):
            problems.append(f"{at}: overridable must be a bool, got {props.get('overridable')!r}")
        ops = props.get("operations", {})
        if not isinstance(ops, dict):
            problems.append(f"{at}: operations must be an object of named operations")
            ops = {}
        for name, op in ops.items():
            if not (isinstance(op, dict) and isinstance(op.get("type"), str) and op.get("trigger") in TRIGGERS):
                problems.append(f"{at}: operation {name!r} needs a string type and a trigger in {TRIGGERS}, got {op!r}")
            elif "metadata" in op:
                _metadata(f"{at}.operations.{name}.metadata", op["metadata"], floats, problems)
        pairs.add((props.get("startid"), props.get("endid")))
    for a, b in sorted(p for p in pairs if (p[1], p[0]) not in pairs):
        problems.append(f"edge {a} -> {b} has no edge back ({b} -> {a}): write both directions of a passage")
    return problems


def load_strict(path: Path) -> Any:
    """Parse a graph file as nlohmann::json would: ``NaN``/``Infinity`` are not JSON."""
    def refuse(token: str) -> None:
        raise ValueError(f"{path}: {token} is not JSON")

    return json.loads(Path(path).read_text(encoding="utf-8"), parse_constant=refuse)


def anchors(doc: dict[str, Any]) -> dict[int, int]:
    """Room id -> the node id of its anchor (nodes with ``room`` and ``category`` metadata)."""
    return {f["properties"]["metadata"]["room"]: f["properties"]["id"] for f in doc["features"]
            if f["geometry"]["type"] == "Point" and "category" in f["properties"].get("metadata", {})}


def dijkstra(doc: dict[str, Any], start: int, goal: int) -> tuple[float, list[int]]:
    """Cheapest route (sum of ``cost``) from node ``start`` to node ``goal`` over the directed
    edges, and the ``metadata.room`` of each edge on it, repeats merged (``inf, []``: none)."""
    out: dict[int, list[tuple[int, float, int]]] = {}
    for f in doc["features"]:
        p = f["properties"]
        if f["geometry"]["type"] != "Point":
            out.setdefault(p["startid"], []).append((p["endid"], p["cost"], p["metadata"]["room"]))
    best = {start: 0.0}
    back: dict[int, tuple[int, int]] = {}
    heap = [(0.0, start)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == goal:
            rooms: list[int] = []
            while u != start:
                u, room = back[u]
                if not rooms or rooms[-1] != room:
                    rooms.append(room)
            return d, rooms[::-1]
        if d > best[u]:
            continue
        for v, c, room in out.get(u, ()):
            if d + c < best.get(v, math.inf):
                best[v] = d + c
                back[v] = (u, room)
                heapq.heappush(heap, (d + c, v))
    return math.inf, []


def agreement(planner, doc: dict[str, Any], pairs: list[tuple[int, int]]) -> list[dict[str, Any]]:
    """For each room pair (a, b): the planner's plan from room a to room b (its rooms and the
    cost it minimised; ``inf`` when it finds none) beside Dijkstra's on ``doc``."""
    from intellimove.core.errors import NoPathError

    ids = anchors(doc)
    rows = []
    for a, b in pairs:
        try:
            plan = planner.plan(f"room:{a}", f"room:{b}")
            want, rooms = float(plan.objective["value"]), list(plan.rooms)
        except NoPathError:
            want, rooms = math.inf, []
        got, graph_rooms = dijkstra(doc, ids[a], ids[b])
        rows.append({"pair": (a, b), "planner": want, "graph": got, "rooms": rooms, "graph_rooms": graph_rooms})
    return rows


def room_pairs(doc: dict[str, Any], n: int = 50, seed: int = 0) -> list[tuple[int, int]]:
    """``n`` random ordered pairs of two different rooms with anchors in ``doc`` (all of them
    when there are fewer), fixed by ``seed``."""
    import itertools
    import random

    every = list(itertools.permutations(sorted(anchors(doc)), 2))
    return every if len(every) <= n else random.Random(seed).sample(every, n)


def _kind(r: dict[str, Any], tolerance: float) -> str:
    if math.isinf(r["planner"]) or math.isinf(r["graph"]):
        return "agree" if math.isinf(r["planner"]) and math.isinf(r["graph"]) else "off"
    if abs(r["graph"] - r["planner"]) > tolerance * r["planner"]:
        return "off"
    if r["rooms"] == r["graph_rooms"]:
        return "agree"
    return "tie" if abs(r["graph"] - r["planner"]) <= TIE else "off"


#: Metres within which two routes through different rooms are one optimum (costs are written
#: to 0.1 mm): a route along a wide opening passes its crossing points, which lie on one line,
#: so p -> q and p -> r -> q cost the same, and the room named on the short hop may differ.
TIE = 1e-3


def disagreements(rows: list[dict[str, Any]], tolerance: float = 0.01) -> list[dict[str, Any]]:
    """The rows of :func:`agreement` where the graph is not the planner's: one finds a route and
    the other none, or the costs differ by more than ``tolerance`` of the planner's, or the room
    sequences differ and the costs by more than :data:`TIE` (then both routes are optimal)."""
    return [r for r in rows if _kind(r, tolerance) == "off"]


def ties(rows: list[dict[str, Any]], tolerance: float = 0.01) -> list[dict[str, Any]]:
    """The rows where the graph's route runs through other rooms at the planner's cost (within :data:`TIE`)."""
    return [r for r in rows if _kind(r, tolerance) == "tie"]
