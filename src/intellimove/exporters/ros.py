"""A semantic map (and a plan) as a ROS 2 bag, through ``rosbags`` (the ``ros`` extra).

:func:`write_ros_bag` writes a ROS 2 bag folder (sqlite3, rosbag2 metadata version 8, which
ROS 2 Humble and later read; CDR; message definitions of ROS 2 Humble) that RViz
(``ros2 bag play``) and Foxglove open as-is. Topics, all in frame ``map`` (the bundle's map
frame, metres), one message each at time ``stamp`` (default: when the bag is written):

=================  ==================================  ============================================
topic              type                                content
=================  ==================================  ============================================
``/map``           ``nav_msgs/msg/OccupancyGrid``      the metric layer: -1 unknown, 0 free ... 100
                                                       occupied; row 0 of ``data`` is the *bottom*
                                                       row (ROS), ``info.origin`` the grid origin
``/plan``          ``nav_msgs/msg/Path``               the plan's waypoints (only with a plan);
                                                       each pose faces along the next segment
``/rooms``         ``visualization_msgs/msg/MarkerArray``  per room a ``TEXT_VIEW_FACING`` marker
                                                       (its name) at the anchor, ``ns = "rooms"``,
                                                       ``id`` = room id
``/doors``         ``visualization_msgs/msg/MarkerArray``  per door a ``LINE_LIST`` marker across the
                                                       opening, ``ns = "doors"``, ``id`` = door id
``/objects``       ``visualization_msgs/msg/MarkerArray``  per object a ``CUBE`` (centre, yaw, size;
                                                       0.3 m where unknown) standing on the floor
                                                       (z = 0: the map has no object heights),
                                                       ``ns = "objects"``, ``text`` = the object id
=================  ==================================  ============================================

``/map`` and the three marker topics offer a latched QoS profile (reliable, transient local,
keep last 1, like ``map_server``), so ``ros2 bag play`` republishes them the way RViz's default
map display subscribes; ``/plan`` has the default profile.

The bag is written into a temporary folder next to ``path`` and renamed into place, so a
crash never leaves half a bag.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from ..core.errors import MapFormatError
from ..core.semantic_map import SemanticMap
from ..io.atomic import atomic_directory
from ..io.quaternion import yaw_quaternion
from ..io.rosbag import import_rosbags

MAP_TOPIC, PLAN_TOPIC, ROOMS_TOPIC, DOORS_TOPIC, OBJECTS_TOPIC = "/map", "/plan", "/rooms", "/doors", "/objects"
OCCUPANCY_GRID, PATH, MARKER_ARRAY = "nav_msgs/msg/OccupancyGrid", "nav_msgs/msg/Path", \
    "visualization_msgs/msg/MarkerArray"
#: Marker colours (r, g, b, a), 0..1.
ROOM_COLOR, DOOR_COLOR, OBJECT_COLOR = (1.0, 1.0, 1.0, 1.0), (0.9, 0.35, 0.05, 1.0), (0.2, 0.5, 0.9, 0.8)


#: rosbag2 metadata version written: 9 stores ``offered_qos_profiles`` as a YAML list, which
#: ROS 2 Humble's reader rejects (ros2/rosbag2#2013); 8 keeps the string every release reads.
BAG_VERSION = 8


def _latched_qos(interfaces: ModuleType) -> Any:
    """Reliable, transient-local, keep-last-1 (``map_server``'s profile): RViz's default map
    subscription and a late marker display still get the one message."""
    never = interfaces.QosTime(sec=0, nsec=0)
    return interfaces.Qos(history=interfaces.QosHistory.KEEP_LAST, depth=1,
                          reliability=interfaces.QosReliability.RELIABLE,
                          durability=interfaces.QosDurability.TRANSIENT_LOCAL, deadline=never, lifespan=never,
                          liveliness=interfaces.QosLiveliness.AUTOMATIC, liveliness_lease_duration=never,
                          avoid_ros_namespace_conventions=False)


class _Messages:
    """Builders for the few ROS 2 Humble messages the bag holds (``rosbags`` message objects,
    which carry no type information: hence ``Any``)."""

    def __init__(self, typestore: Any, stamp_ns: int, frame: str) -> None:
        self.T = typestore.types
        self.stamp = self.T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        self.frame = frame

    def header(self) -> Any:
        return self.T["std_msgs/msg/Header"](stamp=self.stamp, frame_id=self.frame)

    def point(self, x: float, y: float, z: float = 0.0) -> Any:
        return self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))

    def pose(self, x: float, y: float, yaw: float, z: float = 0.0) -> Any:
        w, qx, qy, qz = yaw_quaternion(yaw)
        q = self.T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=w)
        return self.T["geometry_msgs/msg/Pose"](position=self.point(x, y, z), orientation=q)

    def occupancy(self, smap: SemanticMap) -> Any:
        g = smap.grid
        info = self.T["nav_msgs/msg/MapMetaData"](map_load_time=self.stamp, resolution=float(g.resolution),
                                                  width=g.width, height=g.height,
                                                  origin=self.pose(g.origin[0], g.origin[1], g.origin[2]))
        data = np.ascontiguousarray(np.flipud(g.data)).ravel().astype(np.int8)
        return self.T[OCCUPANCY_GRID](header=self.header(), info=info, data=data)

    def path(self, waypoints: np.ndarray) -> Any:
        poses = []
        wp = np.asarray(waypoints, dtype=float)
        for k, (x, y) in enumerate(wp):
            j = min(k + 1, len(wp) - 1)
            i = j - 1 if j > 0 else 0
            yaw = math.atan2(wp[j, 1] - wp[i, 1], wp[j, 0] - wp[i, 0]) if j != i else 0.0
            poses.append(self.T["geometry_msgs/msg/PoseStamped"](header=self.header(), pose=self.pose(x, y, yaw)))
        return self.T[PATH](header=self.header(), poses=poses)

    def marker(self, ns: str, mid: int, kind: int, pose: Any, scale: tuple[float, float, float],
               color: tuple[float, float, float, float], *, points: Sequence[Any] = (), text: str = "") -> Any:
        T = self.T
        return T["visualization_msgs/msg/Marker"](
            header=self.header(), ns=ns, id=int(mid), type=kind, action=0, pose=pose,
            scale=T["geometry_msgs/msg/Vector3"](x=float(scale[0]), y=float(scale[1]), z=float(scale[2])),
            color=T["std_msgs/msg/ColorRGBA"](r=color[0], g=color[1], b=color[2], a=color[3]),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
            points=list(points), colors=[], texture_resource="",
            texture=T["sensor_msgs/msg/CompressedImage"](header=self.header(), format="",
                                                         data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text=text, mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)

    def array(self, markers: list[Any]) -> Any:
        return self.T[MARKER_ARRAY](markers=markers)


def write_ros_bag(smap: SemanticMap, path: str | os.PathLike, *, waypoints: np.ndarray | None = None,
                  stamp: float | None = None, frame: str = "map") -> dict[str, int]:
    """Write ``smap`` (and a plan's ``waypoints``, (N, 2) map-frame metres) as a ROS 2 bag
    folder at ``path`` (see the module docstring). ``stamp`` is the message time (s since the
    Unix epoch; default: now). Returns the number of messages per topic. An existing folder is
    never replaced."""
    path = Path(path)
    if path.exists():
        raise MapFormatError(f"{path}: exists; a ROS 2 bag is written to a new folder")
    if not path.parent.is_dir():
        raise MapFormatError(f"{path}: folder {path.parent} does not exist")
    rosbags = import_rosbags("writing ROS bags")
    typestore = rosbags.typesys.get_typestore(rosbags.typesys.Stores.ROS2_HUMBLE)
    latched = [_latched_qos(rosbags.interfaces)]
    stamp_ns = time.time_ns() if stamp is None else round(stamp * 1e9)
    m = _Messages(typestore, stamp_ns, frame)
    M = m.T["visualization_msgs/msg/Marker"]
    rooms = [m.marker("rooms", r.id, M.TEXT_VIEW_FACING, m.pose(*r.anchor, 0.0, z=0.5), (0.0, 0.0, 0.4),
                      ROOM_COLOR, text=r.name) for r in smap.rooms.values()]
    doors = []
    for d in smap.doors.values():
        (x0, y0), (x1, y1) = d.endpoints
        doors.append(m.marker("doors", d.id, M.LINE_LIST, m.pose(0.0, 0.0, 0.0), (0.08, 0.0, 0.0), DOOR_COLOR,
                              points=[m.point(x0, y0, 0.05), m.point(x1, y1, 0.05)],
                              text=f"door:{d.id} {d.kind.value}"))
    objects = []
    for k, o in enumerate(smap.objects.values(), start=1):  # objects rest on the floor (no z in the map)
        length, width, height = (v if v > 0 else 0.3 for v in o.size)
        size = (length, width, height)
        objects.append(m.marker("objects", k, M.CUBE, m.pose(o.x, o.y, o.yaw, z=size[2] / 2), size, OBJECT_COLOR,
                                text=o.id))
    messages = [(MAP_TOPIC, OCCUPANCY_GRID, m.occupancy(smap), latched)]
    if waypoints is not None:
        messages.append((PLAN_TOPIC, PATH, m.path(waypoints), []))
    messages += [(ROOMS_TOPIC, MARKER_ARRAY, m.array(rooms), latched),
                 (DOORS_TOPIC, MARKER_ARRAY, m.array(doors), latched),
                 (OBJECTS_TOPIC, MARKER_ARRAY, m.array(objects), latched)]
    counts: dict[str, int] = {}
    with atomic_directory(path, fresh=True) as tmp, \
            rosbags.rosbag2.Writer(tmp, version=BAG_VERSION) as writer:  # names the .db3 after its folder
        for topic, msgtype, msg, qos in messages:
            conn = writer.add_connection(topic, msgtype, typestore=typestore, offered_qos_profiles=qos)
            writer.write(conn, stamp_ns, typestore.serialize_cdr(msg, msgtype))
            counts[topic] = counts.get(topic, 0) + 1
    return counts
