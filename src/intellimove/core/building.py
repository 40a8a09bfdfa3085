"""A building: floors, each one semantic map in its own frame, and the connectors between them.

* A :class:`Floor` has a ``name`` (``"L1"``, ``"2"``), an ``elevation`` (metres) and one
  :class:`~intellimove.core.semantic_map.SemanticMap` in its own map frame (metres, x right,
  y up). Floors are never re-projected into one frame: each stays a ROS ``map_server`` map.
* A :class:`Connector` is a lift (one cabin stop per floor served) or a stairway (one end per
  floor it reaches). Each :class:`Stop` carries the pose of that end in its floor's map frame
  (``x``, ``y`` in metres, ``yaw`` in radians) and the room of that floor's map it stands in.

:meth:`Building.graph` joins the floors' semantic graphs into one graph over the building:
every node id is prefixed with its floor (``L2/room:3``) and each connector adds edges between
its stops (``kind`` = ``lift`` or ``stairs``, ``weight`` = its cost in walking-metre
equivalents, ``floors`` = floors travelled).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

from .errors import MapValueError, UnknownIdError, brief
from .semantic_map import SemanticMap, room_node

if TYPE_CHECKING:
    import rustworkx as rx

ConnectorKind = Literal["lift", "stairs"]
KINDS: tuple[ConnectorKind, ...] = ("lift", "stairs")
#: Default connector costs, walking-metre equivalents: a lift ride's wait, per floor ridden, per
#: floor walked on stairs (the defaults of ``planning.building.BuildingCosts``).
LIFT_WAIT = 15.0
LIFT_PER_FLOOR = 2.0
STAIRS_PER_FLOOR = 12.0


@dataclass(frozen=True)
class Stop:
    """One end of a connector: on ``floor``, in room ``room`` of that floor's map, at map-frame
    pose ``(x, y, yaw)`` (metres, radians) of that floor."""

    floor: str
    room: int
    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in (self.x, self.y, self.yaw)):
            raise MapValueError(f"stop on floor {self.floor!r}: pose must be finite numbers, got "
                                f"{brief((self.x, self.y, self.yaw))}")

    @property
    def point(self) -> tuple[float, float]:
        return (float(self.x), float(self.y))

    @property
    def node(self) -> str:
        """The stop's room node in its floor's graph (``room:N``)."""
        return room_node(self.room)


@dataclass(frozen=True)
class Connector:
    """A lift or a stairway: ``kind``, a ``name`` unique in the building, and its stops (one
    per floor, in the order of the building's floors)."""

    kind: ConnectorKind
    name: str
    stops: tuple[Stop, ...]

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise MapValueError(f"connector {self.name!r}: type must be one of {', '.join(KINDS)}, got "
                                f"{brief(self.kind)}")
        if not self.name:
            raise MapValueError("a connector needs a name")
        floors = [s.floor for s in self.stops]
        if len(floors) < 2:
            raise MapValueError(f"{self.kind} {self.name!r} serves {len(floors)} floor(s); a connector joins "
                                "at least two floors")
        if len(set(floors)) != len(floors):
            raise MapValueError(f"{self.kind} {self.name!r} has two stops on one floor ({', '.join(floors)})")

    def stop_on(self, floor: str) -> Stop | None:
        return next((s for s in self.stops if s.floor == floor), None)

    @property
    def floors(self) -> tuple[str, ...]:
        return tuple(s.floor for s in self.stops)


@dataclass
class Floor:
    """One floor: ``name``, ``elevation`` (m) and its semantic map (its own map frame).
    ``source`` is where the floor was read from (a file, or its bundle folder)."""

    name: str
    elevation: float
    map: SemanticMap
    source: str = ""


@dataclass
class Building:
    """Floors (sorted by elevation) and the connectors between them; see the module docstring.

    Invariants (checked on construction, a :class:`MapValueError` naming what is wrong): floor
    names are unique and elevations finite; connector names are unique; every stop names a floor
    of the building and a room of that floor's map, and its pose lies in that room.
    """

    name: str
    floors: list[Floor]
    connectors: list[Connector] = field(default_factory=list)
    provenance: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.floors:
            raise MapValueError(f"building {self.name!r} has no floor")
        names = [f.name for f in self.floors]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise MapValueError(f"building {self.name!r}: floor name(s) {', '.join(map(repr, dup))} appear twice")
        for f in self.floors:
            if not isinstance(f.elevation, int | float) or not math.isfinite(f.elevation):
                raise MapValueError(f"floor {f.name!r}: elevation must be a finite number of metres, got "
                                    f"{brief(f.elevation)}")
        self.floors = sorted(self.floors, key=lambda f: (f.elevation, names.index(f.name)))
        cnames = [c.name.casefold() for c in self.connectors]
        dup = sorted({n for n in cnames if cnames.count(n) > 1})
        if dup:
            raise MapValueError(f"building {self.name!r}: connector name(s) {', '.join(map(repr, dup))} appear twice")
        by_name = self.floor_index
        for c in self.connectors:
            for s in c.stops:
                if s.floor not in by_name:
                    raise MapValueError(f"{c.kind} {c.name!r}: stop on floor {s.floor!r}, which the building does "
                                        f"not have (floors: {', '.join(names)})")
                smap = self.floors[by_name[s.floor]].map
                if s.room not in smap.rooms:
                    raise MapValueError(f"{c.kind} {c.name!r}: stop on floor {s.floor!r} is in room {s.room}, which "
                                        "that floor's map does not have")
                problem = stop_pose_problem(smap, s.room, s.x, s.y)
                if problem:
                    raise MapValueError(f"{c.kind} {c.name!r}: stop on floor {s.floor!r}: {problem}")

    @property
    def floor_index(self) -> dict[str, int]:
        """Floor name -> its index in :attr:`floors` (lowest floor first)."""
        return {f.name: i for i, f in enumerate(self.floors)}

    def floor(self, name: str) -> Floor:
        """The floor called ``name`` (exactly, else case-insensitively, else ``L<name>``/``<n>``
        spellings: ``"2"`` finds ``L2`` and ``"l2"`` finds ``2``)."""
        found = self.find_floor(name)
        if found is None:
            raise UnknownIdError(f"building {self.name!r} has no floor {brief(name)} "
                               f"(floors: {', '.join(f.name for f in self.floors)})")
        return found

    def find_floor(self, name: str) -> Floor | None:
        """Like :meth:`floor` but ``None`` when no floor has that name."""
        want = _floor_key(name)
        for f in self.floors:
            if f.name == name:
                return f
        for f in self.floors:
            if _floor_key(f.name) == want:
                return f
        return None

    def connector(self, name: str) -> Connector:
        """The connector called ``name`` (case-insensitive)."""
        for c in self.connectors:
            if c.name.casefold() == name.strip().casefold():
                return c
        raise UnknownIdError(f"building {self.name!r} has no lift or stairway {brief(name)} (connectors: "
                           f"{', '.join(c.name for c in self.connectors) or 'none'})")

    def connectors_on(self, floor: str) -> list[Connector]:
        return [c for c in self.connectors if c.stop_on(floor) is not None]

    def graph(self, *, lift_wait: float = LIFT_WAIT, lift_per_floor: float = LIFT_PER_FLOOR,
              stairs_per_floor: float = STAIRS_PER_FLOOR) -> rx.PyGraph[str, dict[str, Any]]:
        """One graph over the building, every weight in walking metres (or metre equivalents):
        each floor's semantic graph with node ids prefixed by the floor (``L1/room:3``; edge
        data ``{"kind", "weight"}``, weights in metres), plus an edge between every two stops of
        a lift and between consecutive stops of a stairway (edge data ``kind`` lift/stairs,
        ``name``, ``floors`` = floors between them, ``weight`` = ``lift_wait + lift_per_floor *
        floors`` for a lift, ``stairs_per_floor * floors`` for stairs; defaults as
        ``BuildingCosts``)."""
        import rustworkx as rx

        g: rx.PyGraph[str, dict[str, Any]] = rx.PyGraph()
        index: dict[str, int] = {}

        def node(name: str) -> int:
            if name not in index:
                index[name] = g.add_node(name)
            return index[name]

        for f in self.floors:
            for n in sorted(f.map.node_ids()):
                node(f"{f.name}/{n}")
            for e in f.map.edges:
                g.add_edge(node(f"{f.name}/{e.u}"), node(f"{f.name}/{e.v}"),
                           {"kind": str(e.kind), "weight": float(e.weight)})
        order = self.floor_index
        for c in self.connectors:
            stops = sorted(c.stops, key=lambda s: order[s.floor])
            pairs: Iterable[tuple[Stop, Stop]] = (
                ((a, b) for i, a in enumerate(stops) for b in stops[i + 1:]) if c.kind == "lift"
                else itertools.pairwise(stops))
            for a, b in pairs:
                hops = abs(order[a.floor] - order[b.floor])
                weight = lift_wait + lift_per_floor * hops if c.kind == "lift" else stairs_per_floor * hops
                g.add_edge(node(f"{a.floor}/{a.node}"), node(f"{b.floor}/{b.node}"),
                           {"kind": c.kind, "name": c.name, "floors": hops, "weight": float(weight)})
        return g

    def describe(self) -> dict[str, Any]:
        """A JSON-ready summary: floors (name, elevation, counts) and connectors (stops)."""
        return {
            "name": self.name,
            "floors": [{"name": f.name, "elevation_m": f.elevation, "rooms": len(f.map.rooms),
                        "doors": len(f.map.doors), "objects": len(f.map.objects),
                        "connectors": [c.name for c in self.connectors_on(f.name)]} for f in self.floors],
            "connectors": [{"type": c.kind, "name": c.name,
                            "stops": [{"floor": s.floor, "room": s.room,
                                       "room_name": self.floor(s.floor).map.rooms[s.room].name,
                                       "x": round(s.x, 4), "y": round(s.y, 4), "yaw": round(s.yaw, 4)}
                                      for s in c.stops]} for c in self.connectors],
            "warnings": list(self.warnings),
        }


def _floor_key(name: str) -> str:
    """``"L2"``, ``"l2"``, ``"2"``, ``"floor 2"``, ``"level 2"`` -> ``"2"``; other names casefolded."""
    key = name.strip().casefold()
    for prefix in ("floor ", "level ", "storey ", "story "):
        if key.startswith(prefix):
            key = key[len(prefix):].strip()
    if len(key) > 1 and key[0] == "l" and key[1:].lstrip("-").isdigit():
        key = key[1:]
    if key.lstrip("-").isdigit():
        key = str(int(key))
    return key


def stop_pose_problem(smap: SemanticMap, room: int, x: float, y: float) -> str | None:
    """Why map-frame point ``(x, y)`` (m) cannot be the pose of a stop in room ``room`` of
    ``smap`` (outside the map, or in no/another room), or ``None`` when it can."""
    at = f"pose ({x:.2f}, {y:.2f})"
    row, col = smap.grid.world_to_cell(x, y)
    if not smap.grid.in_bounds(row, col):
        x0, x1, y0, y1 = smap.grid.extent
        return f"{at} lies outside that floor's map (x {x0:.2f}..{x1:.2f}, y {y0:.2f}..{y1:.2f} m at yaw 0)"
    here = smap.room_at(x, y)
    if here != room:
        name = smap.rooms[room].name if room in smap.rooms else str(room)
        there = "no room" if here is None else f"room {smap.rooms[here].name!r} ({here})" \
            if here in smap.rooms else f"room {here}"
        return f"{at} is in {there}, not in its room {name!r} ({room})"
    return None
