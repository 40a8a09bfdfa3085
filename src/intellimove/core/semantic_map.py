"""The semantic map: metric, object and room layers joined by one graph.

Graph nodes have stable string ids: ``room:3``, ``door:7``, ``object:desk#2`` (names shown
to people, like ``"office 3"``, are attributes). Edges:

* ``connects`` room - door: the door joins the room to another; weight = geodesic metres
  from the room's anchor point to the door centre;
* ``contains`` room - object: weight = geodesic metres from the anchor to the object;
* ``traverse`` door - door (two doors of one room) and door - object (an object in a room
  of the door): geodesic metres inside that room.

Weights are walking distances of the robot's centre on the inflated costmap, in metres;
a pair with no walkable path gets no edge. All coordinates are map frame (metres, radians).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import MapValueError, UnknownIdError
from .grid import OccupancyGrid

if TYPE_CHECKING:
    import rustworkx as rx


class NodeKind(StrEnum):
    ROOM = "room"
    DOOR = "door"
    OBJECT = "object"


class EdgeKind(StrEnum):
    CONNECTS = "connects"
    CONTAINS = "contains"
    TRAVERSE = "traverse"


class DoorKind(StrEnum):
    DOOR = "door"  # a doorway in a wall
    OPENING = "opening"  # an open cut between two spaces of one open area


def room_node(room_id: int) -> str:
    return f"room:{room_id}"


def door_node(door_id: int) -> str:
    return f"door:{door_id}"


def object_node(object_id: str) -> str:
    return f"object:{object_id}"


def parse_node(node: str) -> tuple[NodeKind, str]:
    """Split ``"room:3"`` into ``(NodeKind.ROOM, "3")``."""
    kind, sep, key = node.partition(":")
    if not sep or kind not in NodeKind.__members__.values() or not key:
        raise MapValueError(f"not a node id: {node!r} (expected room:N, door:N or object:LABEL#K)")
    return NodeKind(kind), key


#: Robot radius (m) a map's graph is weighted for unless told otherwise.
DEFAULT_ROBOT_RADIUS = 0.2


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not isinstance(v, int | float) or not math.isfinite(v):
            raise MapValueError(f"{name} must be finite numbers, got {values!r}")


@dataclass(frozen=True)
class Room:
    """A room of the room layer.

    ``id`` is the room's value in the room label image (>= 1). ``anchor`` is a map-frame
    point (m) well inside the room that stands for it in the graph; ``area`` is in m^2.
    ``polygon`` (map frame) is the source outline when there is one.
    """

    id: int
    name: str
    category: str
    anchor: tuple[float, float]
    area: float
    label: str = ""
    polygon: tuple[tuple[float, float], ...] | None = None
    source_id: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.id, int) or not 1 <= self.id <= 65535:
            raise MapValueError(f"room id must be an integer in 1..65535, got {self.id!r}")
        _finite(f"room {self.id} anchor", *self.anchor)
        _finite(f"room {self.id} area", self.area)

    @property
    def node_id(self) -> str:
        return room_node(self.id)


@dataclass(frozen=True)
class Door:
    """A passage between two rooms.

    ``center`` is the map-frame middle of the opening (m), ``width`` its clear width (m) and
    ``yaw`` the direction along the opening (radians, map frame). ``kind`` tells a doorway
    from an open cut between spaces of one open area.
    """

    id: int
    rooms: tuple[int, int]
    center: tuple[float, float]
    width: float
    yaw: float = 0.0
    kind: DoorKind = DoorKind.DOOR
    is_open: bool = True
    source_id: str = ""

    def __post_init__(self) -> None:
        a, b = self.rooms
        if a == b:
            raise MapValueError(f"door {self.id} joins room {a} to itself")
        object.__setattr__(self, "rooms", (min(a, b), max(a, b)))
        object.__setattr__(self, "kind", DoorKind(self.kind))
        _finite(f"door {self.id} center", *self.center)
        _finite(f"door {self.id} width/yaw", self.width, self.yaw)
        if self.width <= 0:
            raise MapValueError(f"door {self.id} width must be > 0 metres, got {self.width}")

    @property
    def node_id(self) -> str:
        return door_node(self.id)

    def other(self, room_id: int) -> int:
        """The room on the other side of the door from ``room_id``."""
        a, b = self.rooms
        if room_id not in self.rooms:
            raise MapValueError(f"door {self.id} does not touch room {room_id}")
        return b if room_id == a else a

    @property
    def endpoints(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The two ends of the opening, map frame (m)."""
        h = self.width / 2.0
        dx, dy = h * math.cos(self.yaw), h * math.sin(self.yaw)
        x, y = self.center
        return (x - dx, y - dy), (x + dx, y + dy)


@dataclass(frozen=True)
class ObjectInstance:
    """An object of the object layer.

    ``x, y`` map-frame position of its centre (m), ``yaw`` heading (radians), ``size`` its
    extent ``(length along yaw, width, height)`` in metres (0 = unknown), ``confidence`` in
    [0, 1], ``room`` the id of the room that holds it. ``source`` says where it came from
    (``synthetic``, ``detected``, ``annotated``...). Mapped objects also carry the
    ``covariance`` of their position as ``(var_x, cov_xy, var_y)`` in m^2 (map frame) and
    ``label_counts``, how many detections gave each label (most frequent first).
    """

    id: str
    label: str
    x: float
    y: float
    yaw: float = 0.0
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    confidence: float = 1.0
    room: int | None = None
    source: str = "annotated"
    covariance: tuple[float, float, float] | None = None
    label_counts: tuple[tuple[str, int], ...] = ()

    def __post_init__(self) -> None:
        if not self.id or ":" in self.id:
            raise MapValueError(f"object id must be non-empty and free of ':', got {self.id!r}")
        if not self.label:
            raise MapValueError(f"object {self.id} has an empty label")
        _finite(f"object {self.id} pose", self.x, self.y, self.yaw)
        _finite(f"object {self.id} size", *self.size)
        if not 0.0 <= self.confidence <= 1.0:
            raise MapValueError(f"object {self.id} confidence must lie in [0, 1], got {self.confidence}")
        if self.covariance is not None:
            _finite(f"object {self.id} covariance", *self.covariance)
            sxx, sxy, syy = self.covariance
            if sxx < 0 or syy < 0 or sxx * syy - sxy * sxy < 0:
                raise MapValueError(f"object {self.id} covariance must be positive semi-definite, "
                                    f"got {self.covariance}")
        for lab, n in self.label_counts:
            if not lab or not isinstance(n, int) or n < 0:
                raise MapValueError(f"object {self.id} label counts must be (label, count >= 0) pairs, "
                                    f"got {self.label_counts}")

    @property
    def node_id(self) -> str:
        return object_node(self.id)


@dataclass(frozen=True)
class Edge:
    """An undirected graph edge with its weight in metres."""

    u: str
    v: str
    kind: EdgeKind
    weight: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", EdgeKind(self.kind))
        if not (math.isfinite(self.weight) and self.weight >= 0):
            raise MapValueError(f"edge {self.u} - {self.v} weight must be finite and >= 0, got {self.weight}")


@dataclass(eq=False)
class SemanticMap:
    """The three layers and the semantic graph of one floor.

    ``room_labels`` is a ``uint16`` image of the grid's shape: the room id of each cell
    (0 = no room). ``robot_radius`` (m) is the radius the graph weights were computed for.
    ``rooms``, ``doors`` and ``objects`` may be given as mappings keyed by id or as iterables
    of values; they are stored as dicts keyed by id. Invariants are checked on construction;
    a broken one raises :class:`MapValueError`.
    """

    grid: OccupancyGrid
    room_labels: np.ndarray
    rooms: dict[int, Room]
    doors: dict[int, Door] = field(default_factory=dict)
    objects: dict[str, ObjectInstance] = field(default_factory=dict)
    edges: list[Edge] = field(default_factory=list)
    robot_radius: float = DEFAULT_ROBOT_RADIUS
    provenance: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    if TYPE_CHECKING:
        # What the generated __init__ accepts: __post_init__ keys rooms, doors and objects by
        # id, so iterables of values are welcome too (dataclass fields cannot say so).
        def __init__(self, grid: OccupancyGrid, room_labels: np.ndarray,
                     rooms: Mapping[int, Room] | Iterable[Room],
                     doors: Mapping[int, Door] | Iterable[Door] = ...,
                     objects: Mapping[str, ObjectInstance] | Iterable[ObjectInstance] = ...,
                     edges: list[Edge] = ..., robot_radius: float = ..., provenance: dict[str, Any] = ...,
                     warnings: list[str] = ...) -> None: ...

    def __post_init__(self) -> None:
        labels = np.asarray(self.room_labels)
        if labels.shape != self.grid.shape:
            raise MapValueError(
                f"room label image has shape {labels.shape} but the grid has {self.grid.shape}"
            )
        if labels.dtype != np.uint16:
            raise MapValueError(f"room label image must be uint16, got {labels.dtype}")
        self.room_labels = labels
        self.rooms = _keyed(self.rooms, "room")
        self.doors = _keyed(self.doors, "door")
        self.objects = _keyed(self.objects, "object")
        present = {int(v) for v in np.unique(labels)} - {0}
        if present - self.rooms.keys():
            raise MapValueError(f"room label image holds ids with no room: {sorted(present - self.rooms.keys())}")
        if self.rooms.keys() - present:
            raise MapValueError(f"rooms with no cells in the room label image: {sorted(self.rooms.keys() - present)}")
        for door in self.doors.values():
            for r in door.rooms:
                if r not in self.rooms:
                    raise MapValueError(f"door {door.id} names room {r}, which does not exist")
        for obj in self.objects.values():
            if obj.room is not None and obj.room not in self.rooms:
                raise MapValueError(f"object {obj.id} is in room {obj.room}, which does not exist")
        nodes = self.node_ids()
        for e in self.edges:
            for n in (e.u, e.v):
                if n not in nodes:
                    raise MapValueError(f"edge {e.u} - {e.v} names node {n}, which does not exist")

    # --- nodes -------------------------------------------------------------------------
    def node_ids(self) -> set[str]:
        """Every graph node id."""
        return (
            {r.node_id for r in self.rooms.values()}
            | {d.node_id for d in self.doors.values()}
            | {o.node_id for o in self.objects.values()}
        )

    def node_position(self, node: str) -> tuple[float, float]:
        """Map-frame position (m) a node stands for: room anchor, door centre, object centre."""
        kind, key = parse_node(node)
        if kind is NodeKind.ROOM:
            return self.room(int(key)).anchor
        if kind is NodeKind.DOOR:
            return self.door(int(key)).center
        obj = self.object(key)
        return (obj.x, obj.y)

    def room(self, room_id: int) -> Room:
        try:
            return self.rooms[room_id]
        except KeyError:
            raise UnknownIdError(f"no room {room_id}") from None

    def door(self, door_id: int) -> Door:
        try:
            return self.doors[door_id]
        except KeyError:
            raise UnknownIdError(f"no door {door_id}") from None

    def object(self, object_id: str) -> ObjectInstance:
        try:
            return self.objects[object_id]
        except KeyError:
            raise UnknownIdError(f"no object {object_id!r}") from None

    def room_at(self, x: float, y: float) -> int | None:
        """Id of the room whose cell holds map-frame point ``(x, y)``, or ``None``."""
        row, col = self.grid.world_to_cell(x, y)
        if not self.grid.in_bounds(row, col):
            return None
        value = int(self.room_labels[row, col])
        return value or None

    def doors_of(self, room_id: int) -> list[Door]:
        return [d for d in self.doors.values() if room_id in d.rooms]

    def objects_in(self, room_id: int) -> list[ObjectInstance]:
        return [o for o in self.objects.values() if o.room == room_id]

    def with_objects(self, objects: Iterable[ObjectInstance]) -> SemanticMap:
        """A copy holding ``objects`` instead of the current object layer (edges dropped)."""
        return replace(self, objects={o.id: o for o in objects}, edges=[], warnings=list(self.warnings))

    # --- graph -------------------------------------------------------------------------
    @cached_property
    def graph(self) -> rx.PyGraph[str, Edge]:
        """The semantic graph as a ``rustworkx.PyGraph``; node payloads are node ids and
        edge payloads :class:`Edge` values. ``graph_index[node_id]`` gives the node index."""
        import rustworkx as rx

        g: rx.PyGraph[str, Edge] = rx.PyGraph(multigraph=False)
        index = {n: g.add_node(n) for n in sorted(self.node_ids())}
        for e in self.edges:
            g.add_edge(index[e.u], index[e.v], e)
        self.__dict__["graph_index"] = index
        return g

    @property
    def graph_index(self) -> dict[str, int]:
        _ = self.graph
        return self.__dict__["graph_index"]

    def invalidate_graph(self) -> None:
        """Forget the cached graph after the layers or edges changed."""
        self.__dict__.pop("graph", None)
        self.__dict__.pop("graph_index", None)

    def room_connectivity(self) -> list[tuple[int, int, list[int]]]:
        """``(room_a, room_b, [door ids])`` for every pair of rooms joined by open doors."""
        pairs: dict[tuple[int, int], list[int]] = {}
        for d in self.doors.values():
            if d.is_open:
                pairs.setdefault(d.rooms, []).append(d.id)
        return [(a, b, ids) for (a, b), ids in sorted(pairs.items())]

    def room_components(self) -> list[list[int]]:
        """The connected parts of the room graph (rooms joined by open doors), each as sorted
        room ids, largest first."""
        import rustworkx as rx

        g: rx.PyGraph[int, None] = rx.PyGraph()
        idx = {rid: g.add_node(rid) for rid in self.rooms}
        for a, b, _ in self.room_connectivity():
            g.add_edge(idx[a], idx[b], None)
        return sorted((sorted(g[i] for i in comp) for comp in rx.connected_components(g)), key=len, reverse=True)

    def describe(self) -> dict[str, Any]:
        """:meth:`summary` plus ``connectivity`` (room pairs joined by doors, the connected parts
        of the room graph: how many, the rooms of the largest, the names of the rooms alone in
        theirs), ``warnings`` and ``provenance``: what ``intellimove info`` shows."""
        parts = self.room_components()
        out = self.summary()
        out["connectivity"] = {
            "room_pairs_with_doors": len(self.room_connectivity()),
            "components": len(parts),
            "largest_component_rooms": len(parts[0]) if parts else 0,
            "isolated_rooms": [self.rooms[p[0]].name for p in parts if len(p) == 1],
        }
        out["warnings"] = self.warnings
        out["provenance"] = self.provenance
        return out

    def summary(self) -> dict[str, Any]:
        """Counts and categories, for ``intellimove info``."""
        cats: dict[str, int] = {}
        for r in self.rooms.values():
            cats[r.category] = cats.get(r.category, 0) + 1
        labels: dict[str, int] = {}
        for o in self.objects.values():
            labels[o.label] = labels.get(o.label, 0) + 1
        kinds: dict[str, int] = {}
        for e in self.edges:
            kinds[e.kind.value] = kinds.get(e.kind.value, 0) + 1
        h, w = self.grid.shape
        return {
            "grid": {"rows": h, "cols": w, "resolution": self.grid.resolution,
                     "size_m": [round(w * self.grid.resolution, 2), round(h * self.grid.resolution, 2)],
                     "free_area_m2": round(float(self.grid.free.sum()) * self.grid.resolution ** 2, 1)},
            "rooms": len(self.rooms),
            "doors": len(self.doors),
            "objects": len(self.objects),
            "edges": kinds,
            "categories": dict(sorted(cats.items(), key=lambda kv: (-kv[1], kv[0]))),
            "object_labels": dict(sorted(labels.items(), key=lambda kv: (-kv[1], kv[0]))),
        }


def _keyed(values: Mapping | Iterable, what: str) -> dict:
    if isinstance(values, Mapping):
        items = list(values.values())
        for k, v in values.items():
            if k != v.id:
                raise MapValueError(f"{what} stored under key {k!r} has id {v.id!r}")
    else:
        items = list(values)
    out: dict = {}
    for v in items:
        if v.id in out:
            raise MapValueError(f"duplicate {what} id {v.id!r}")
        out[v.id] = v
    return out


#: How far (m) from a point to look for a room cell when the point itself is in none
#: (an estimate that fell on a wall cell or just outside the labelled area).
ROOM_SEARCH = 1.0


def assign_room(smap: SemanticMap, x: float, y: float, *, search: float = ROOM_SEARCH) -> int | None:
    """The id of the room whose cell holds map point ``(x, y)`` (m); if that cell is in no
    room, the room of the nearest labelled cell within ``search`` metres; else ``None``."""
    room = smap.room_at(x, y)
    if room is not None:
        return room
    grid = smap.grid
    row, col = (int(v) for v in grid.world_to_cell(x, y))
    k = math.ceil(search / grid.resolution)
    h, w = grid.shape
    r0, c0 = max(0, row - k), max(0, col - k)
    r1, c1 = min(h, row + k + 1), min(w, col + k + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    win = smap.room_labels[r0:r1, c0:c1]
    rr, cc = np.nonzero(win)
    if len(rr) == 0:
        return None
    cx, cy = grid.cell_to_world(rr + r0, cc + c0)
    d = np.hypot(cx - x, cy - y)
    i = int(np.argmin(d))
    return int(win[rr[i], cc[i]]) if d[i] <= search else None
