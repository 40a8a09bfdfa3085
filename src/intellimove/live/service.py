"""A map held live: plans on the current version, changes applied one at a time, durable, pushed.

:class:`MapService` is what ``intellimove serve`` puts behind HTTP and a WebSocket (the service
layer only translates requests into these calls and their results into JSON; a test drives a
``MapService`` directly). One serves one bundle (a floor) or one building folder:

* **Versions.** The map has a version that every change increments: one change is one object
  added, moved or removed, one door opened or closed, one room renamed or recategorised. A
  detection frame may make several. Every call runs under the map's lock, so a plan is made on
  one version (and says which) and never sees a change half applied; changes are applied in
  the order they are acknowledged.
* **Durable.** The records of a call's changes are appended to the journal of the floor's bundle
  (:mod:`intellimove.io.journal`) and fsynced before the call returns: a call that returned has
  its changes on disk. Every ``compact_every`` records (and on :meth:`close`) the changed floors'
  ``semantic.json`` is rewritten (outside the lock, by the bundle's commit protocol) and the
  records it holds leave the journal. The folder is always a bundle that ``load_bundle`` (which
  replays the journal), ``plan`` and Nav2's ``map_server`` load.
* **Events.** Each change is an event (its journal record without the edges), kept in order with
  its version; :meth:`events_since` gives every event after a version, or ``None`` when some were
  dropped from memory (the client reloads). :meth:`subscribe` pushes new ones, and transient
  ``plan_replaced`` events for robots (not versioned: they do not change the map).
* **Robots.** :meth:`put_robot` records a robot's pose and, optionally, the goal it executes; the
  service plans it and, after every change that can concern it (a door, an object of its goal or
  its target, a room), plans again from its last pose and pushes ``plan_replaced`` when the
  route changed (the remaining path from where the robot last said it was).
"""

from __future__ import annotations

import math
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from ..core.errors import GoalNotFound, IntelliMoveError, MapValueError, NoPathError, UnknownIdError, brief
from ..core.semantic_map import Door, ObjectInstance, Room, SemanticMap, object_node
from ..core.vocabulary import VOCABULARY, name_key
from ..graph.costs import CostModel
from ..graph.editor import ChangeKind, MapChange
from ..io.building import is_building, load_building
from ..io.bundle import door_json, edge_json, load_bundle, object_json, room_json, semantic_document, update_semantic
from ..io.detections import parse_detections
from ..io.journal import VERSION_KEY, JournalWriter, map_version, read_journal
from ..objects.mapper import ObjectMapper
from ..places.rankers import RoomRanker
from ..planning.building import BuildingCosts, BuildingPlanner
from ..planning.goals import MAX_GOAL_LENGTH, object_label_error
from ..planning.planner import SemanticPlanner
from .robots import PlanOptions, Pose, Robot, plan_signature

#: Records a map's journals take before the changed floors' bundles are rewritten.
COMPACT_EVERY = 2000
#: Events kept in memory for streams that resume (older ones: the client reloads the map).
EVENT_BACKLOG = 50_000
#: Longest name, label or id (characters) a request may give.
MAX_NAME = MAX_GOAL_LENGTH

Start = tuple[float, float] | str
Event = dict[str, Any]


class ServiceUnavailable(IntelliMoveError):
    """The map can no longer be changed (its journal could not be written); it still answers plans."""


@dataclass
class _Floor:
    """One floor's live state: its bundle folder, planner (whose editor owns its edits), journal
    writer, object mapper (made on the first detections) and the records since its last snapshot."""

    name: str | None
    folder: Path
    planner: SemanticPlanner
    journal: JournalWriter
    known: set[str]
    mapper: ObjectMapper | None = None
    unsaved: list[dict[str, Any]] = field(default_factory=list)

    @property
    def smap(self) -> SemanticMap:
        return self.planner.smap


def _text(value: object, what: str, *, limit: int = MAX_NAME, empty: bool = False) -> str:
    if not isinstance(value, str):
        raise MapValueError(f"{what}: expected a string, got {brief(value)}")
    if len(value) > limit:
        raise MapValueError(f"{what}: {value[:40]!r}... is {len(value):,} characters long; at most {limit}")
    if not empty and not value.strip():
        raise MapValueError(f"{what}: expected a non-empty string")
    return value


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MapValueError(f"{what}: expected a finite number, got {brief(value)}")
    return float(value)


class MapService:
    """One bundle or building folder held live (see the module docstring).

    ``path`` is a bundle folder or a building folder; ``name`` what it is served as (default:
    the folder's name); ``robot_radius`` (m) and ``ranker`` as for :class:`SemanticPlanner`.
    """

    def __init__(self, path: str | Path, *, name: str | None = None, robot_radius: float | None = None,
                 ranker: RoomRanker | None = None, compact_every: int = COMPACT_EVERY) -> None:
        self.path = Path(path)
        self.name = name or self.path.resolve().name
        self.compact_every = compact_every
        self._lock = threading.RLock()
        self._compacting = threading.Lock()
        self._listeners: list[Callable[[Event], None]] = []
        self._plan_listeners: list[Callable[[dict[str, Any]], None]] = []
        self._pending: list[tuple[_Floor, dict[str, Any]]] = []
        self._pictures: dict[tuple[str | None, int], bytes] = {}
        self._images: dict[tuple[str, int], bytes] = {}
        self.robots: dict[str, Robot] = {}
        self.failed: str | None = None
        self.building_planner: BuildingPlanner | None = None
        self.floors: dict[str | None, _Floor] = {}
        if is_building(self.path):
            building = load_building(self.path)
            self.kind: Literal["floor", "building"] = "building"
            self.building_planner = BuildingPlanner(building, robot_radius=robot_radius, ranker=ranker)
            for fl in building.floors:
                self._add_floor(fl.name, Path(fl.source), self.building_planner.planners[fl.name])
        else:
            self.kind = "floor"
            smap = load_bundle(self.path)
            self._add_floor(None, self.path, SemanticPlanner(smap, robot_radius=robot_radius, ranker=ranker))
        self.version = max(map_version(f.smap) for f in self.floors.values())
        for f in self.floors.values():
            f.unsaved = read_journal(f.folder)  # (load_bundle replayed them)
        records = sorted((r for f in self.floors.values() for r in f.unsaved), key=lambda r: r["v"])
        self._events: deque[Event] = deque((self._public(r) for r in records), maxlen=EVENT_BACKLOG)

    def _add_floor(self, name: str | None, folder: Path, planner: SemanticPlanner) -> None:
        floor = _Floor(name, folder, planner, JournalWriter(folder), set(planner.smap.objects))
        planner.editor.subscribe(lambda change: self._record(floor, change))
        self.floors[name] = floor

    # --- reading ------------------------------------------------------------------------------
    def floor(self, name: str | None) -> _Floor:
        """The floor ``name`` (``None``: a floor's map, or a building's only floor)."""
        if self.kind == "floor":
            if name is not None:
                raise MapValueError(f"floor: map {self.name!r} is one floor's map; give no floor")
            return self.floors[None]
        if name is None:
            if len(self.floors) == 1:
                return next(iter(self.floors.values()))
            raise MapValueError(f"floor: building {self.name!r} has {len(self.floors)} floors; give one of "
                                f"{', '.join(str(f) for f in self.floors)}")
        assert self.building_planner is not None
        return self.floors[self.building_planner.building.floor(_text(name, "floor")).name]

    def summary(self) -> dict[str, Any]:
        """What ``GET /maps`` lists of this map."""
        with self._lock:
            return {"name": self.name, "kind": self.kind, "floors": [f for f in self.floors if f is not None],
                    "version": self.version}

    def info(self) -> dict[str, Any]:
        """What ``intellimove info --json`` prints, plus ``name``, ``kind`` and ``version``."""
        with self._lock:
            if self.building_planner is not None:
                doc = self.building_planner.building.describe()
            else:
                doc = self.floors[None].smap.describe()
            return {**doc, "name": self.name, "kind": self.kind, "version": self.version}

    def layer(self, which: Literal["rooms", "doors", "objects"], floor: str | None = None) -> dict[str, Any]:
        """The rooms, doors or objects of a floor as ``semantic.json`` holds them, with the version."""
        with self._lock:
            f = self.floor(floor)
            smap = f.smap
            items: list[dict[str, Any]]
            if which == "rooms":
                items = [room_json(r) for r in smap.rooms.values()]
            elif which == "doors":
                items = [door_json(d) for d in smap.doors.values()]
            else:
                items = [object_json(o) for o in smap.objects.values()]
            return {"version": self.version, "floor": f.name, which: items}

    def copy_layers(self, floor: str | None = None
                    ) -> tuple[dict[int, Room], dict[int, Door], dict[str, ObjectInstance]]:
        """Copies of a floor's rooms, doors and objects (by id) at one version, for a client that
        draws them outside the lock."""
        with self._lock:
            smap = self.floor(floor).smap
            return dict(smap.rooms), dict(smap.doors), dict(smap.objects)

    def picture(self, floor: str | None = None) -> bytes:
        """The floor drawn as ``intellimove render`` draws it (PNG bytes; one render per version)."""
        from ..exporters.render import render_map

        with self._lock:
            f = self.floor(floor)
            key = (f.name, self.version)
            hit = self._pictures.get(key)
            if hit is not None:
                return hit
            smap, rooms, doors, objects, edges = (f.smap, dict(f.smap.rooms), dict(f.smap.doors),
                                                  dict(f.smap.objects), list(f.smap.edges))
        # (a copy checks its layers against the grid: outside the lock)
        snapshot = replace(smap, rooms=rooms, doors=doors, objects=objects, edges=edges)
        with tempfile.TemporaryDirectory(prefix="intellimove-picture-") as tmp:
            out = Path(tmp) / "map.png"
            render_map(snapshot, out, title=f"{self.name}{'' if f.name is None else ' ' + f.name} (version {key[1]})")
            data = out.read_bytes()
        with self._lock:
            self._pictures = {k: v for k, v in self._pictures.items() if k[0] != f.name}
            self._pictures[key] = data
        return data

    def layout(self, floor: str | None = None) -> dict[str, Any]:
        """Everything a web map draws of a floor, with the version: the grid's geometry (cells,
        metres, the images' ``step`` in cells per pixel), the layers, the lifts and stairs stopping
        on it, category colours and the names a goal box completes from."""
        from ..exporters.web import category_hex, image_step

        with self._lock:
            f = self.floor(floor)
            smap, g = f.smap, f.smap.grid
            x0, x1, y0, y1 = g.extent
            connectors = []
            if self.building_planner is not None:
                for c in self.building_planner.building.connectors_on(f.name or ""):
                    stop = next(s for s in c.stops if s.floor == f.name)
                    connectors.append({"name": c.name, "type": c.kind, "room": stop.room, "x": stop.x, "y": stop.y,
                                       "floors": [s.floor for s in c.stops]})
            return {
                "map": self.name, "kind": self.kind, "version": self.version, "floor": f.name,
                "floors": [n for n in self.floors if n is not None],
                "grid": {"width": g.width, "height": g.height, "resolution": g.resolution, "origin": list(g.origin),
                         "extent": [x0, x1, y0, y1], "step": image_step(g)},
                "rooms": [room_json(r) for r in smap.rooms.values()],
                "doors": [door_json(d) for d in smap.doors.values()],
                "objects": [object_json(o) for o in smap.objects.values()],
                "connectors": connectors, "colors": category_hex(), "categories": list(VOCABULARY),
                "names": self._names(f),
            }

    @staticmethod
    def _names(f: _Floor, limit: int = 2000) -> list[str]:
        """Goal phrases of a floor: room names, categories, object labels and ``label in room``."""
        smap = f.smap
        names = dict.fromkeys(sorted(r.name for r in smap.rooms.values()))
        names.update(dict.fromkeys(sorted({r.category for r in smap.rooms.values()})))
        names.update(dict.fromkeys(sorted({o.label for o in smap.objects.values()})))
        names.update(dict.fromkeys(sorted({f"{o.label} in {smap.rooms[o.room].name}" for o in smap.objects.values()
                                           if o.room in smap.rooms})))
        return list(names)[:limit]

    def image(self, which: Literal["grid", "rooms"], floor: str | None = None) -> bytes:
        """The floor's grid or its rooms (filled by category) as a PNG for a web map
        (:mod:`intellimove.exporters.web`): the grid once, the rooms once per version."""
        from ..exporters.web import grid_png, image_step, rooms_png

        with self._lock:
            f = self.floor(floor)
            key = (f"{which}:{f.name}", 0 if which == "grid" else self.version)
            hit = self._images.get(key)
            if hit is not None:
                return hit
            step = image_step(f.smap.grid)
            data = grid_png(f.smap.grid, step) if which == "grid" else rooms_png(f.smap, step)
            self._images = {k: v for k, v in self._images.items() if k[0] != key[0]}
            self._images[key] = data
            return data

    # --- plans -------------------------------------------------------------------------------
    def plan(self, goal: str, start: Start, *, floor: str | None = None,
             options: PlanOptions | None = None) -> dict[str, Any]:
        """The JSON ``intellimove plan --json`` prints, plus ``version``: from ``start`` (a
        map-frame point of ``floor`` in metres, or a name) to ``goal``. On a building ``floor``
        is the start's floor (a named start on one floor only needs none)."""
        goal = _text(goal, "goal")
        options = options or PlanOptions()
        with self._lock:
            plan = {**self._plan(goal, start, floor, options), "version": self.version}
            for listener in self._plan_listeners:
                listener(plan)
            return plan

    def on_plan(self, listener: Callable[[dict[str, Any]], None]) -> None:
        """Call ``listener(plan)`` with every plan :meth:`plan` makes (under the lock: be quick).
        Plans are not events: they change no map and are not sent on the event stream."""
        with self._lock:
            self._plan_listeners.append(listener)

    def _plan(self, goal: str, start: Start, floor: str | None, options: PlanOptions) -> dict[str, Any]:
        if isinstance(start, str):
            _text(start, "start.name")
        if self.building_planner is not None:
            if options.avoid or options.forbid:
                raise MapValueError("avoid/forbid: name rooms of one floor's map, not of a building")
            closed = tuple(_text(c, "closed[]") for c in options.closed)
            start_floor = None if floor is None else self.floor(floor).name
            plan = self.building_planner.plan(start_floor, start, goal,
                                              costs=BuildingCosts(stairs=options.stairs, closed=frozenset(closed)),
                                              floor_costs=CostModel(kind=options.cost))
            return plan.to_json()
        planner = self.floor(floor).planner
        if options.stairs:
            raise MapValueError("stairs: is for a building")
        doors = []
        for d in options.closed:
            if isinstance(d, bool) or not isinstance(d, int):
                raise MapValueError(f"closed[]: expected door ids (integers) on a floor's map, got {brief(d)}")
            doors.append(d)
        costs = planner.cost_model(options.cost, avoid=[_text(a, "avoid[]") for a in options.avoid],
                                   forbid=[_text(a, "forbid[]") for a in options.forbid], closed_doors=doors)
        return planner.plan(start, goal, costs=costs).to_json()

    def rank_rooms(self, obj: str, *, floor: str | None = None, rooms: Sequence[str] | None = None) -> dict[str, Any]:
        """Rooms ranked by how likely they hold ``obj``: the map's rooms (of ``floor``; every floor
        of a building when none), or the room categories ``rooms`` as ``rank-rooms --json``
        ranks them. ``ranking`` is ``[{"room", "score", ...}]``, best first."""
        obj = _text(obj, "object")
        with self._lock:
            planner = next(iter(self.floors.values())).planner
            problem = object_label_error(obj, planner.ranker)
            if problem is not None:
                raise GoalNotFound(str(problem))
            if rooms is not None:
                from ..pipeline import rank_room_names

                names = [_text(r, "rooms[]") for r in rooms]
                if not names or len(set(names)) != len(names):
                    raise MapValueError("rooms: expected distinct room categories")
                ranked = rank_room_names(planner.ranker, obj, names)
                return {"object": obj, "version": self.version,
                        "ranking": [{"room": n, "score": round(s, 6)} for n, s in ranked]}
            floors = [self.floor(floor)] if floor is not None or self.kind == "floor" else list(self.floors.values())
            # one ranking over the rooms of every floor asked for (renumbered for the ranker)
            rooms_of = [(f, r) for f in floors for r in f.smap.rooms.values()]
            numbered = [replace(r, id=k + 1) for k, (_, r) in enumerate(rooms_of)]
            ranking = []
            for k, score in planner.ranker.rank(obj, numbered):
                f, r = rooms_of[k - 1]
                ranking.append({"room": r.name, "score": round(score, 6), "id": r.id, "category": r.category,
                                "floor": f.name})
            return {"object": obj, "version": self.version, "ranking": ranking}

    # --- changes -------------------------------------------------------------------------------
    def _change(self, apply: Callable[[], Any]) -> tuple[Any, list[Event]]:
        """Run ``apply`` (edits through the floors' editors) under the lock, then make its
        changes durable and known: versions, journal (fsynced), events, robots."""
        with self._lock:
            if self.failed is not None:
                raise ServiceUnavailable(f"map {self.name!r} takes no more changes: {self.failed}")
            self._pending = []
            try:
                result = apply()
            finally:
                events = self._commit()
        self._maybe_compact()
        return result, events

    def _record(self, floor: _Floor, change: MapChange) -> None:
        """The editor's listener: a journal record (version still unset) of each change."""
        smap = floor.smap
        rec: dict[str, Any] = {"v": 0, "kind": "", "time": round(time.time(), 3), "floor": floor.name}
        if change.kind is ChangeKind.OBJECT_ADDED:
            oid = change.node.removeprefix("object:")
            rec["kind"] = "object_moved" if oid in floor.known else "object_added"
            rec["object"] = object_json(smap.objects[oid])
            rec["edges"] = [edge_json(e) for e in smap.edges if e.u == change.node or e.v == change.node]
            floor.known.add(oid)
        elif change.kind is ChangeKind.OBJECT_REMOVED:
            oid = change.node.removeprefix("object:")
            rec.update(kind="object_removed", id=oid)
            floor.known.discard(oid)
        elif change.kind is ChangeKind.DOOR:
            door = smap.door(int(change.node.removeprefix("door:")))
            rec.update(kind="door", id=door.id, open=door.is_open)
        else:
            room = smap.room(int(change.node.removeprefix("room:")))
            rec.update(kind="room", id=room.id, name=room.name, category=room.category)
        self._pending.append((floor, rec))

    def _commit(self) -> list[Event]:
        pending, self._pending = self._pending, []
        if not pending:
            return []
        by_floor: dict[str | None, list[dict[str, Any]]] = {}
        for floor, rec in pending:
            self.version += 1
            rec["v"] = self.version
            floor.smap.provenance = {**floor.smap.provenance, VERSION_KEY: self.version}
            by_floor.setdefault(floor.name, []).append(rec)
        try:
            for name, recs in by_floor.items():
                self.floors[name].journal.append(recs)
                self.floors[name].unsaved.extend(recs)
        except OSError as err:
            self.failed = f"its journal could not be written ({err.strerror or err}); restart the service"
            raise ServiceUnavailable(f"map {self.name!r}: {self.failed}") from err
        events = [self._public(rec) for _, rec in pending]
        self._events.extend(events)
        for e in events:
            self._emit(e)
        self._follow_robots(pending)
        return events

    @staticmethod
    def _public(rec: dict[str, Any]) -> Event:
        event = {k: v for k, v in rec.items() if k not in ("v", "edges")}
        return {"version": rec["v"], **event}

    def detections(self, body: str | bytes, *, floor: str | None = None) -> dict[str, Any]:
        """Fuse detection frames (JSON Lines as ``map-objects`` reads them) into a floor's object
        layer; the changes they made (``events``) and the new ``version``. A malformed line or a
        frame older than the last one fused changes nothing."""
        frames = parse_detections(body, "request body")
        for fr in frames:
            for d in fr.detections:
                _text(d.label, f"request body:{fr.line}: label")

        def apply() -> None:
            f = self.floor(floor)
            if f.mapper is None:
                f.mapper = ObjectMapper(f.smap, planner=f.planner)
            last = f.mapper.last_time
            for fr in frames:
                if fr.time < last:
                    raise MapValueError(f"request body:{fr.line}: time: expected frames at or after {last} s "
                                        f"(the last frame fused), got {fr.time}")
                last = fr.time
            for fr in frames:
                f.mapper.process(fr)

        _, events = self._change(apply)
        return {"events": events, "version": self.version, "frames": len(frames)}

    def set_door(self, door_id: int, is_open: bool, *, floor: str | None = None) -> dict[str, Any]:
        """Open or close a door; the door and the new version."""
        def apply() -> dict[str, Any]:
            f = self.floor(floor)
            door = f.smap.door(door_id)
            if door.is_open != is_open:
                (f.planner.open_door if is_open else f.planner.close_door)(door_id)
            return door_json(f.smap.door(door_id))

        door, events = self._change(apply)
        return {"door": door, "events": events, "version": self.version}

    def add_object(self, label: str, x: float, y: float, *, yaw: float = 0.0, floor: str | None = None,
                   object_id: str | None = None, size: tuple[float, float, float] | None = None,
                   room: int | None = None) -> dict[str, Any]:
        """Add an object (map frame, m; its room found from its place unless given; an id made
        from its label unless given); the object and the new version."""
        label = _text(label, "label").strip()
        x, y, yaw = _number(x, "x"), _number(y, "y"), _number(yaw, "yaw")
        if size is not None:
            size = (_number(size[0], "size[0]"), _number(size[1], "size[1]"), _number(size[2], "size[2]"))

        def apply() -> dict[str, Any]:
            f = self.floor(floor)
            self._inside(f, x, y)
            if room is not None:
                f.smap.room(room)
            oid = object_id
            if oid is None:
                stem, n = label.replace(" ", "_"), 1
                while f"{stem}#{n}" in f.smap.objects:
                    n += 1
                oid = f"{stem}#{n}"
            elif _text(oid, "id") in f.smap.objects:
                raise MapValueError(f"id: map {self.name!r} already has an object {oid!r}")
            obj = ObjectInstance(oid, label, x, y, yaw, size or (0.5, 0.5, 0.5), 1.0, room, "manual")
            f.mapper = None  # the mapper restarts from the map's objects, this one included
            return object_json(f.planner.add_object(obj))

        obj, events = self._change(apply)
        return {"object": obj, "events": events, "version": self.version}

    def move_object(self, object_id: str, x: float, y: float, *, yaw: float | None = None,
                    room: int | None = None, floor: str | None = None) -> dict[str, Any]:
        """Move an object to map point ``(x, y)`` (m; ``yaw`` rad, kept unless given; its room
        found from its place unless given); the object and the new version."""
        x, y = _number(x, "x"), _number(y, "y")
        yaw = None if yaw is None else _number(yaw, "yaw")

        def apply() -> dict[str, Any]:
            f = self.floor(floor)
            old = f.smap.object(object_id)
            self._inside(f, x, y)
            if room is not None:
                f.smap.room(room)
            f.mapper = None
            moved = replace(old, x=x, y=y, yaw=old.yaw if yaw is None else yaw, room=room)
            return object_json(f.planner.add_object(moved))

        obj, events = self._change(apply)
        return {"object": obj, "events": events, "version": self.version}

    def remove_object(self, object_id: str, *, floor: str | None = None) -> dict[str, Any]:
        """Remove an object; the new version."""
        def apply() -> None:
            f = self.floor(floor)
            f.smap.object(object_id)
            f.mapper = None
            f.planner.remove_object(object_id)

        _, events = self._change(apply)
        return {"events": events, "version": self.version}

    def update_room(self, room_id: int, *, name: str | None = None, category: str | None = None,
                    floor: str | None = None) -> dict[str, Any]:
        """Rename a room (a name no other room of its floor has, in any spelling) and/or set its
        category (one of the vocabulary's); the room and the new version."""
        if name is not None:
            name = " ".join(_text(name, "name").split())
        if category is not None and category not in VOCABULARY:
            raise MapValueError(f"category: expected one of {', '.join(VOCABULARY)}, got {brief(category)}")

        def apply() -> dict[str, Any]:
            f = self.floor(floor)
            f.smap.room(room_id)
            if name is not None:
                clash = next((r for r in f.smap.rooms.values()
                              if r.id != room_id and name_key(r.name) == name_key(name)), None)
                if clash is not None:
                    raise MapValueError(f"name: room {clash.id} is already called {clash.name!r}")
            return room_json(f.planner.update_room(room_id, name=name, category=category))

        room, events = self._change(apply)
        return {"room": room, "events": events, "version": self.version}

    @staticmethod
    def _inside(f: _Floor, x: float, y: float) -> None:
        if not f.smap.grid.in_bounds(*f.smap.grid.world_to_cell(x, y)):
            x0, x1, y0, y1 = f.smap.grid.extent
            raise MapValueError(f"x, y: ({x:.3f}, {y:.3f}) is outside the map "
                                f"(x {x0:.2f}..{x1:.2f}, y {y0:.2f}..{y1:.2f} m)")

    # --- robots -----------------------------------------------------------------------------------
    def put_robot(self, robot_id: str, pose: Pose, *, goal: str | None = None,
                  options: PlanOptions | None = None) -> dict[str, Any]:
        """Record a robot's pose (and floor) and the goal it executes (``None``: none). A new
        goal (or other options) is planned from the pose; the same goal keeps its plan (the robot
        is making progress). The robot with its plan (or why there is none) and the version."""
        robot_id = _text(robot_id, "robot id")
        if goal is not None:
            goal = _text(goal, "goal")
        options = options or PlanOptions()
        with self._lock:
            if pose.floor is not None or self.kind == "building":
                pose = replace(pose, floor=self.floor(pose.floor).name)
            self._inside(self.floor(pose.floor), pose.x, pose.y)
            robot = self.robots.get(robot_id)
            fresh = robot is None or robot.goal != goal or robot.options != options or (
                robot.pose.floor != pose.floor)
            robot = Robot(robot_id, pose, goal, options, robot.plan if robot else None,
                          robot.error if robot else None, time.time())
            self.robots[robot_id] = robot
            if goal is None:
                robot.plan = robot.error = None
            elif fresh:
                self._replan(robot)
            return {"robot": robot.to_json(), "version": self.version}

    def robot(self, robot_id: str) -> dict[str, Any]:
        with self._lock:
            robot = self.robots.get(robot_id)
            if robot is None:
                raise UnknownIdError(f"no robot {robot_id!r} (robots: {', '.join(sorted(self.robots)) or 'none'})")
            return {"robot": robot.to_json(), "version": self.version}

    def remove_robot(self, robot_id: str) -> None:
        with self._lock:
            self.robot(robot_id)
            del self.robots[robot_id]

    def _replan(self, robot: Robot) -> None:
        assert robot.goal is not None
        try:
            robot.plan = self._plan(robot.goal, (robot.pose.x, robot.pose.y), robot.pose.floor, robot.options)
            robot.plan["version"] = self.version
            robot.error = None
        except (GoalNotFound, NoPathError, MapValueError) as err:
            robot.plan, robot.error = None, str(err)

    def _follow_robots(self, pending: list[tuple[_Floor, dict[str, Any]]]) -> None:
        """Plan again the robots a change can concern; push ``plan_replaced`` where the route changed."""
        for robot in self.robots.values():
            if robot.goal is None or not self._concerns(robot, pending):
                continue
            before, error = plan_signature(robot.plan), robot.error
            self._replan(robot)
            if plan_signature(robot.plan) != before or robot.error != error:
                self._emit({"version": self.version, "kind": "plan_replaced", "robot": robot.id,
                            "plan": robot.plan, "error": robot.error, "time": round(time.time(), 3)})

    def _concerns(self, robot: Robot, pending: list[tuple[_Floor, dict[str, Any]]]) -> bool:
        plan = robot.plan
        for floor, rec in pending:
            if rec["kind"] in ("door", "room") or plan is None:
                return True
            oid = rec["object"]["id"] if "object" in rec else rec["id"]
            if object_node(oid) == plan.get("target"):
                return True
            label = rec["object"]["label"] if "object" in rec else None
            try:
                resolved = floor.planner.resolve(robot.goal or "")
            except IntelliMoveError:
                return True
            if object_node(oid) in resolved.nodes or (label is not None and resolved.label is not None
                                                      and name_key(label) == name_key(resolved.label)):
                return True
        return False

    # --- events -------------------------------------------------------------------------------
    def subscribe(self, listener: Callable[[Event], None], *, since: int | None = None) -> list[Event] | None:
        """Call ``listener(event)`` for every event from now on (under the map's lock: it must be
        quick). With ``since``, atomically also returns the events after that version (or
        ``None`` when some of them are no longer in memory: reload the map, then subscribe)."""
        with self._lock:
            backlog = self.events_since(since) if since is not None else []
            self._listeners.append(listener)
            return backlog

    def unsubscribe(self, listener: Callable[[Event], None]) -> None:
        with self._lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    def events_since(self, version: int) -> list[Event] | None:
        """The events after ``version``, in order, or ``None`` when the oldest of them is gone."""
        with self._lock:
            if version >= self.version:
                return []
            oldest = self._events[0]["version"] if self._events else self.version + 1
            if version < oldest - 1 or version < 0:
                return None
            return [e for e in self._events if e["version"] > version]

    def _emit(self, event: Event) -> None:
        for listener in list(self._listeners):
            listener(event)

    # --- saving -------------------------------------------------------------------------------
    def _maybe_compact(self) -> None:
        if sum(len(f.unsaved) for f in self.floors.values()) >= self.compact_every:
            threading.Thread(target=self.compact, kwargs={"wait": False}, name=f"compact {self.name}",
                             daemon=True).start()

    def compact(self, *, wait: bool = True) -> None:
        """Rewrite the changed floors' ``semantic.json`` at the current version (outside the map's
        lock), then drop from their journals the records those hold. Without ``wait``, nothing
        when a compaction is under way already."""
        if not self._compacting.acquire(blocking=wait):
            return
        try:
            with self._lock:
                version = self.version
                todo = [(f, semantic_document(f.smap)) for f in self.floors.values() if f.unsaved]
            for f, doc in todo:
                update_semantic(f.folder, f.smap.grid, doc)
            with self._lock:
                for f, _ in todo:
                    f.unsaved = [r for r in f.unsaved if r["v"] > version]
                    f.journal.keep(f.unsaved)
        finally:
            self._compacting.release()

    def close(self) -> None:
        """Save what the journals hold into the bundles and close the journals."""
        self.compact()
        with self._lock:
            for f in self.floors.values():
                f.journal.close()


def open_services(paths: Sequence[str | Path], **kwargs: Any) -> dict[str, MapService]:
    """One :class:`MapService` per bundle or building folder, by name (the folder's name); two
    folders of one name are a :class:`MapValueError`."""
    out: dict[str, MapService] = {}
    for p in paths:
        service = MapService(p, **kwargs)
        if service.name in out:
            raise MapValueError(f"two maps would be served as {service.name!r} ({out[service.name].path}, {p})")
        out[service.name] = service
    return out
