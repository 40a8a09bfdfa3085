"""The one owner of changes to a semantic map.

Objects are added, moved and removed, doors closed and opened, and rooms renamed or
recategorised through a :class:`MapEditor`, which keeps the layers, the semantic graph's edges and the navigation
graph (:class:`~.navgraph.NavGraph`) consistent with each other, and tells its listeners (a
planner, say) what changed. The planner and the object mapper both edit through it; after any
sequence of edits the map saves as a valid bundle whose edges are those a fresh
:func:`~.edges.build_graph` of the edited map gives, and plans on it are those of a fresh
planner.

An editor builds the navigation graph only when asked for it (:attr:`MapEditor.navgraph`):
until then an object added or moved has no edges yet; :meth:`MapEditor.complete_edges` (or the
first use of the navigation graph) gives them theirs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import StrEnum

from ..core.semantic_map import Door, ObjectInstance, Room, SemanticMap, assign_room, door_node, object_node, room_node
from .edges import object_edges
from .navgraph import NavGraph, Target, navgraph, remember


class ChangeKind(StrEnum):
    OBJECT_ADDED = "object added"  # added, or replaced by a moved copy
    OBJECT_REMOVED = "object removed"
    DOOR = "door"  # opened or closed
    ROOM = "room"  # renamed or given another category


@dataclass(frozen=True)
class MapChange:
    """What an edit changed: ``node`` is the object's or door's graph node; ``target`` an added
    object's place in the navigation graph (``None`` when it cannot be reached or the
    navigation graph is not built yet)."""

    kind: ChangeKind
    node: str
    target: Target | None = None


Listener = Callable[[MapChange], None]


class MapEditor:
    """Edits one :class:`~intellimove.core.semantic_map.SemanticMap` in place (module docstring).

    ``robot_radius`` (m, default the map's) and ``opening_spacing`` (m) are those of the
    navigation graph it keeps; ``field_bytes`` bounds its fields if it builds it
    (:func:`~.navgraph.build_navgraph`).
    """

    def __init__(self, smap: SemanticMap, *, robot_radius: float | None = None,
                 opening_spacing: float = 0.5, field_bytes: int | None = None) -> None:
        self.smap = smap
        self.robot_radius = smap.robot_radius if robot_radius is None else float(robot_radius)
        self.opening_spacing = opening_spacing
        self.field_bytes = field_bytes
        self._nav: NavGraph | None = None
        self._pending: set[str] = set()  # objects whose edges wait for the navigation graph
        self._listeners: list[Listener] = []

    # --- the navigation graph -----------------------------------------------------------
    @property
    def navgraph(self) -> NavGraph:
        """The navigation graph of the map as it is now (built on first use)."""
        if self._nav is None:
            self._nav = navgraph(self.smap, robot_radius=self.robot_radius, opening_spacing=self.opening_spacing,
                                 field_bytes=self.field_bytes)
            self._add_pending_edges()
        return self._nav

    def complete_edges(self) -> None:
        """Give every object added or moved so far its edges (builds the navigation graph)."""
        _ = self.navgraph

    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(change)`` after every edit."""
        self._listeners.append(listener)

    # --- edits -----------------------------------------------------------------------------
    def add_object(self, obj: ObjectInstance) -> ObjectInstance:
        """Add (or replace) an object; its room is found from its position (map frame, m) when
        not given. Returns the object as stored."""
        if obj.room is None:
            obj = replace(obj, room=assign_room(self.smap, obj.x, obj.y))
        self._forget(obj.node_id)
        self.smap.objects[obj.id] = obj
        target = None
        if self._nav is None:
            self._pending.add(obj.id)
        else:
            target = self._nav.target_for_object(obj)
            if target is not None:
                self._nav.targets[target.node] = target
            self.smap.edges.extend(object_edges(self._nav, obj))
            remember(self._nav, self.smap, self.opening_spacing)
        self._changed(MapChange(ChangeKind.OBJECT_ADDED, obj.node_id, target))
        return obj

    def move_object(self, object_id: str, x: float, y: float, yaw: float | None = None) -> ObjectInstance:
        """Move an object to map point ``(x, y)`` (m), yaw in radians (default: kept); it
        changes room if it crossed one."""
        obj = self.smap.object(object_id)
        moved = replace(obj, x=float(x), y=float(y), yaw=obj.yaw if yaw is None else float(yaw), room=None)
        return self.add_object(moved)

    def remove_object(self, object_id: str) -> None:
        """Remove an object with its edges."""
        self.smap.object(object_id)
        node = object_node(object_id)
        self._forget(node)
        del self.smap.objects[object_id]
        if self._nav is not None:
            remember(self._nav, self.smap, self.opening_spacing)
        self._changed(MapChange(ChangeKind.OBJECT_REMOVED, node))

    def close_door(self, door_id: int) -> None:
        """Close a door: plans stop using it until :meth:`open_door`."""
        self._set_door(self.smap.door(door_id), False)

    def open_door(self, door_id: int) -> None:
        self._set_door(self.smap.door(door_id), True)

    def update_room(self, room_id: int, *, name: str | None = None, category: str | None = None) -> Room:
        """Rename a room and/or give it another category (any string; the vocabulary's
        categories are what rankers and cost models know). Its cells, doors and edges stay.
        Returns the room as stored."""
        room = self.smap.room(room_id)
        new = replace(room, name=room.name if name is None else name,
                      category=room.category if category is None else category)
        if new != room:
            self.smap.rooms[room_id] = new
            self._changed(MapChange(ChangeKind.ROOM, room_node(room_id)))
        return new

    # --- internals -------------------------------------------------------------------------
    def _set_door(self, door: Door, is_open: bool) -> None:
        self.smap.doors[door.id] = replace(door, is_open=is_open)
        self._changed(MapChange(ChangeKind.DOOR, door_node(door.id)))

    def _forget(self, node: str) -> None:
        """Drop an object node's edges, warnings and target (if it has any)."""
        smap = self.smap
        if any(e.u == node or e.v == node for e in smap.edges):
            smap.edges = [e for e in smap.edges if e.u != node and e.v != node]
        prefix = f"graph: {node} "
        if any(w.startswith(prefix) for w in smap.warnings):
            smap.warnings = [w for w in smap.warnings if not w.startswith(prefix)]
        self._pending.discard(node.removeprefix("object:"))
        if self._nav is not None:
            self._nav.targets.pop(node, None)

    def _add_pending_edges(self) -> None:
        assert self._nav is not None
        for oid in sorted(self._pending):
            obj = self.smap.objects.get(oid)
            if obj is not None:
                self.smap.edges.extend(object_edges(self._nav, obj))
        self._pending.clear()
        self.smap.invalidate_graph()

    def _changed(self, change: MapChange) -> None:
        self.smap.invalidate_graph()
        for listener in self._listeners:
            listener(change)
