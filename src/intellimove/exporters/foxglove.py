"""Maps and plans as Foxglove messages, on channels of a ``foxglove-sdk`` context (extra ``foxglove``).

:class:`FoxglovePublisher` logs, in the map frame of each floor (metres; a building's floors
stacked at their elevations by ``FrameTransforms`` on ``/tf``, parent frame ``world``):

=============================  ==================================================================
topic (a floor's map ``M``;    message
a building's floor ``M/F``)
=============================  ==================================================================
``/M/grid``                    ``foxglove.Grid``: the occupancy grid, one ``int8`` field
                               ``occupancy`` (0 free ... 100 occupied, -1 unknown, as
                               ``nav_msgs/OccupancyGrid``); row 0 at the map origin (y up)
``/M/costmap``                 ``foxglove.Grid``: the inflated costmap, ``uint8`` field ``cost``
                               (Nav2 values: 253 inscribed, 254 lethal, 255 unknown)
``/M/rooms``                   ``foxglove.SceneUpdate``: per room an outline (line loop) and its
                               name (text); metadata ``id``, ``name``, ``category``, ``label``
``/M/doors``                   ``SceneUpdate``: per door a bar across the opening (green open,
                               red closed, thicker), metadata ``id``, ``rooms``, ``width``, ``open``
``/M/objects``                 ``SceneUpdate``: per object a cube of its size and its label
``/M/connectors``              ``SceneUpdate`` (buildings): each lift/stairs stop, a cylinder-like
                               cube and its name, metadata ``connector``, ``kind``, ``floors``
``/M/plan``                    ``SceneUpdate``: the latest plan as a line strip per floor walked
``/M/plan/poses``              ``foxglove.PosesInFrame``: its waypoints (yaw along the path)
``/tf``                        ``foxglove.FrameTransforms``: ``world`` -> each floor's frame
=============================  ==================================================================

The messages are the SDK's own (``foxglove.messages``, protobuf-encoded by it); nothing here
speaks a wire protocol. The frame of a floor's map is ``M`` and of a building's floor ``M/F``.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..core.errors import MissingExtraError
from ..core.grid import inflate
from ..core.semantic_map import Door, ObjectInstance, Room, SemanticMap

#: Parent frame of every floor's frame.
WORLD = "world"


def _sdk() -> Any:
    try:
        import foxglove
        import foxglove.channels
        import foxglove.messages
    except ImportError as err:
        raise MissingExtraError(f"Foxglove output needs the 'foxglove' extra ({err.name} is missing): "
                                "pip install 'intellimove[foxglove]'") from None
    return foxglove


@dataclass(frozen=True)
class FloorView:
    """What is published of one floor: its map name (``map``), floor name (``None`` on a floor's
    map), elevation (m) and its layers."""

    map: str
    floor: str | None
    elevation: float
    smap: SemanticMap

    @property
    def frame(self) -> str:
        return self.map if self.floor is None else f"{self.map}/{self.floor}"

    @property
    def topic(self) -> str:
        return f"/{self.frame}"


def _hex(colour: str, alpha: float = 1.0) -> Any:
    from foxglove.messages import Color

    v = colour.lstrip("#")
    return Color(r=int(v[0:2], 16) / 255, g=int(v[2:4], 16) / 255, b=int(v[4:6], 16) / 255, a=alpha)


def _pose(x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> Any:
    from foxglove.messages import Pose, Quaternion, Vector3

    return Pose(position=Vector3(x=x, y=y, z=z),
                orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))


def _meta(**values: object) -> list[Any]:
    from foxglove.messages import KeyValuePair

    return [KeyValuePair(key=k, value=str(v)) for k, v in values.items()]


def room_outlines(smap: SemanticMap) -> dict[int, list[tuple[float, float]]]:
    """Each room's outline (map frame, m): its source polygon, else the outer contour of its
    cells (OpenCV), simplified to half a cell."""
    out: dict[int, list[tuple[float, float]]] = {}
    g = smap.grid
    for r in smap.rooms.values():
        if r.polygon:
            out[r.id] = [(float(x), float(y)) for x, y in r.polygon]
            continue
        mask = (smap.room_labels == r.id).astype(np.uint8)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if not contours:
            continue
        c = cv2.approxPolyDP(max(contours, key=cv2.contourArea), 0.5, True).reshape(-1, 2)
        xs, ys = g.cell_to_world(c[:, 1], c[:, 0])
        out[r.id] = [(float(x), float(y)) for x, y in zip(np.atleast_1d(xs), np.atleast_1d(ys), strict=True)]
    return out


class FoxglovePublisher:
    """Channels on a ``foxglove.Context`` (created on first use) and the messages logged on them.
    ``latest`` keeps the last message of each topic (for clients that subscribe later)."""

    def __init__(self, context: Any | None = None) -> None:
        fg = _sdk()
        self.context = context if context is not None else fg.Context()
        self.channels: dict[str, Any] = {}
        self.latest: dict[str, Any] = {}
        self._outlines: dict[str, dict[int, list[tuple[float, float]]]] = {}

    def _log(self, kind: str, topic: str, message: Any) -> None:
        import foxglove.channels as ch

        channel = self.channels.get(topic)
        if channel is None:
            channel = self.channels[topic] = getattr(ch, f"{kind}Channel")(topic, context=self.context)
        channel.log(message)
        self.latest[topic] = message

    def republish(self, topic: str) -> None:
        """Log the last message of ``topic`` again (for a client that just subscribed)."""
        if topic in self.latest:
            self.channels[topic].log(self.latest[topic])

    # --- a floor --------------------------------------------------------------------------
    def publish_floor(self, view: FloorView, *, robot_radius: float | None = None) -> None:
        """Every channel of one floor: grid, costmap, rooms, doors, objects."""
        self.publish_grids(view, robot_radius=robot_radius)
        smap = view.smap
        for layer, items in (("rooms", smap.rooms), ("doors", smap.doors), ("objects", smap.objects)):
            self.publish_layer(view, layer, items)

    def publish_grids(self, view: FloorView, *, robot_radius: float | None = None) -> None:
        from foxglove.messages import Grid, PackedElementField, PackedElementFieldNumericType, Vector2

        g = view.smap.grid
        ox, oy, yaw = g.origin
        cost = inflate(g, view.smap.robot_radius if robot_radius is None else robot_radius)
        for topic, name, data, numeric in (
                ("grid", "occupancy", g.data.astype(np.int8), PackedElementFieldNumericType.Int8),
                ("costmap", "cost", cost.data.astype(np.uint8), PackedElementFieldNumericType.Uint8)):
            self._log("Grid", f"{view.topic}/{topic}", Grid(
                frame_id=view.frame, pose=_pose(ox, oy, 0.0, yaw), column_count=g.width,
                cell_size=Vector2(x=g.resolution, y=g.resolution), row_stride=g.width, cell_stride=1,
                fields=[PackedElementField(name=name, offset=0, type=numeric)],
                data=np.ascontiguousarray(data[::-1]).tobytes()))  # foxglove rows run up from the origin

    def publish_layer(self, view: FloorView, layer: str, items: Mapping[Any, Any]) -> None:
        """One of ``rooms``, ``doors``, ``objects`` (``items``: that layer of the floor, by id) as
        a ``SceneUpdate`` replacing the last one."""
        self._log("SceneUpdate", f"{view.topic}/{layer}", _scene(getattr(self, f"_{layer}")(view, items)))

    def _rooms(self, view: FloorView, rooms: Mapping[int, Room]) -> list[Any]:
        from foxglove.messages import LinePrimitive, LinePrimitiveLineType, Point3, SceneEntity, TextPrimitive

        from .web import category_hex

        colours = category_hex()
        outlines = self._outlines.get(view.frame)
        if outlines is None:  # the room cells never change: their outlines once per floor
            outlines = self._outlines[view.frame] = room_outlines(view.smap)
        out = []
        for r in rooms.values():
            colour = _hex(colours.get(r.category, "#cccccc"))
            lines = [LinePrimitive(type=LinePrimitiveLineType.LineLoop, thickness=0.06, color=colour,
                                   points=[Point3(x=x, y=y, z=0.01) for x, y in outlines.get(r.id, [])])]
            texts = [TextPrimitive(pose=_pose(r.anchor[0], r.anchor[1], 0.3), billboard=True, font_size=14.0,
                                   scale_invariant=True, color=_hex("#202020"), text=r.name)]
            out.append(SceneEntity(frame_id=view.frame, id=f"room:{r.id}", lines=lines, texts=texts,
                                   metadata=_meta(id=r.id, name=r.name, category=r.category, label=r.label)))
        return out

    def _doors(self, view: FloorView, doors: Mapping[int, Door]) -> list[Any]:
        from foxglove.messages import CubePrimitive, SceneEntity, Vector3

        out = []
        for d in doors.values():
            colour = _hex("#2e9d4a") if d.is_open else _hex("#d62728")
            thick, tall = (0.12, 0.1) if d.is_open else (0.25, 0.6)
            cube = CubePrimitive(pose=_pose(d.center[0], d.center[1], tall / 2, d.yaw),
                                 size=Vector3(x=d.width, y=thick, z=tall), color=colour)
            out.append(SceneEntity(frame_id=view.frame, id=f"door:{d.id}", cubes=[cube],
                                   metadata=_meta(id=d.id, rooms=f"{d.rooms[0]},{d.rooms[1]}", width=d.width,
                                                  open=str(d.is_open).lower(), kind=d.kind.value)))
        return out

    def _objects(self, view: FloorView, objects: Mapping[str, ObjectInstance]) -> list[Any]:
        from foxglove.messages import CubePrimitive, SceneEntity, TextPrimitive, Vector3

        out = []
        for o in objects.values():
            sx, sy, sz = (max(float(v), 0.05) for v in o.size)
            cube = CubePrimitive(pose=_pose(o.x, o.y, sz / 2, o.yaw), size=Vector3(x=sx, y=sy, z=sz),
                                 color=_hex("#1f77b4", 0.8))
            text = TextPrimitive(pose=_pose(o.x, o.y, sz + 0.2), billboard=True, font_size=11.0, scale_invariant=True,
                                 color=_hex("#1f3f77"), text=o.label)
            out.append(SceneEntity(frame_id=view.frame, id=f"object:{o.id}", cubes=[cube], texts=[text],
                                   metadata=_meta(id=o.id, label=o.label, room="" if o.room is None else o.room,
                                                  source=o.source)))
        return out

    # --- a building -----------------------------------------------------------------------
    def publish_building(self, name: str, views: Sequence[FloorView], connectors: Sequence[Any]) -> None:
        """``/tf`` stacking the floors and ``/M/connectors``: each lift or stairs stop on its floor."""
        from foxglove.messages import (
            CubePrimitive,
            FrameTransform,
            FrameTransforms,
            Quaternion,
            SceneEntity,
            TextPrimitive,
            Vector3,
        )

        self._log("FrameTransforms", "/tf", FrameTransforms(transforms=[
            FrameTransform(parent_frame_id=WORLD, child_frame_id=v.frame,
                           translation=Vector3(x=0.0, y=0.0, z=v.elevation),
                           rotation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)) for v in views]))
        frame = {v.floor: v.frame for v in views}
        entities = []
        for c in connectors:
            floors = ",".join(s.floor for s in c.stops)
            for s in c.stops:
                entities.append(SceneEntity(
                    frame_id=frame[s.floor], id=f"{c.kind}:{c.name}:{s.floor}",
                    cubes=[CubePrimitive(pose=_pose(s.x, s.y, 1.0), size=Vector3(x=0.8, y=0.8, z=2.0),
                                         color=_hex("#9467bd", 0.6))],
                    texts=[TextPrimitive(pose=_pose(s.x, s.y, 2.3), billboard=True, font_size=13.0,
                                         scale_invariant=True, color=_hex("#4b2c72"), text=f"{c.kind} {c.name}")],
                    metadata=_meta(connector=c.name, kind=c.kind, floors=floors, room=s.room)))
        self._log("SceneUpdate", f"/{name}/connectors", _scene(entities))

    # --- plans ------------------------------------------------------------------------------
    def publish_plan(self, name: str, plan: dict[str, Any], frames: dict[str | None, str]) -> None:
        """The latest plan of map ``name`` (the JSON ``plan --json`` prints, a floor's or a
        building's): a line strip per floor walked on ``/M/plan``, the waypoints of its first
        leg with a heading on ``/M/plan/poses`` (of the floor it starts on)."""
        from foxglove.messages import LinePrimitive, LinePrimitiveLineType, Point3, PosesInFrame, SceneEntity

        legs = plan.get("legs") or [{"floor": None, "waypoints": plan["waypoints"]}]
        entities = []
        for k, leg in enumerate(legs):
            pts = [Point3(x=float(x), y=float(y), z=0.15) for x, y in leg["waypoints"]]
            goal = plan.get("goal", "")
            entities.append(SceneEntity(frame_id=frames[leg["floor"]], id=f"plan:{k}", lines=[LinePrimitive(
                type=LinePrimitiveLineType.LineStrip, thickness=0.12, color=_hex("#ff7f0e"), points=pts)],
                metadata=_meta(goal=goal["text"] if isinstance(goal, dict) else goal, target=plan.get("target", ""),
                               leg=k, version=plan.get("version", ""))))
        self._log("SceneUpdate", f"/{name}/plan", _scene(entities))
        wp = legs[0]["waypoints"]
        heads = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in itertools.pairwise(wp)] or [0.0]
        heads.append(heads[-1])  # the last pose keeps the last heading
        poses = [_pose(float(x), float(y), 0.15, h) for (x, y), h in zip(wp, heads, strict=False)]
        self._log("PosesInFrame", f"/{name}/plan/poses", PosesInFrame(frame_id=frames[legs[0]["floor"]], poses=poses))


def _scene(entities: list[Any]) -> Any:
    from foxglove.messages import SceneEntityDeletion, SceneEntityDeletionType, SceneUpdate

    return SceneUpdate(deletions=[SceneEntityDeletion(type=SceneEntityDeletionType.All)], entities=entities)


def views_of(name: str, smap: SemanticMap | None = None, building: Any | None = None) -> list[FloorView]:
    """The floor views of a floor's map or of a building (its floors in order)."""
    if building is not None:
        return [FloorView(name, f.name, f.elevation, f.map) for f in building.floors]
    assert smap is not None
    return [FloorView(name, None, 0.0, smap)]


def publish_all(pub: FoxglovePublisher, name: str, views: Sequence[FloorView], connectors: Sequence[Any] = ()) -> None:
    """Every floor's channels, and for a building (or a single floor) the frames on ``/tf``."""
    for v in views:
        pub.publish_floor(v)
    pub.publish_building(name, views, connectors)


def write_mcap(path: str | os.PathLike, name: str, *, smap: SemanticMap | None = None, building: Any | None = None,
               plan: dict[str, Any] | None = None) -> Path:
    """An MCAP file at ``path`` (written under a temporary name and renamed into place) with the
    channels of a floor's map (``smap``) or a building, and ``plan`` (a plan's JSON) if given."""
    from ..io.atomic import atomic_file

    fg = _sdk()
    views = views_of(name, smap=smap, building=building)
    with atomic_file(path) as handle:
        context = fg.Context()
        writer = fg.open_mcap(handle, context=context)
        pub = FoxglovePublisher(context)
        publish_all(pub, name, views, building.connectors if building is not None else ())
        if plan is not None:
            pub.publish_plan(name, plan, {v.floor: v.frame for v in views})
        writer.close()
    return Path(path)
