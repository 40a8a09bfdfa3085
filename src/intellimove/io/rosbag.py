"""ROS 1 and ROS 2 bags through the ``rosbags`` library (the ``ros`` extra).

Read from a bag (a ROS 1 ``.bag`` file, or a ROS 2 bag folder / ``.db3`` / ``.mcap``):

* scans: one ``sensor_msgs/LaserScan`` topic (``scan_topic``, or the only one in the bag);
* odometry: one ``nav_msgs/Odometry`` topic (``odom_topic``, or the only one), else the
  ``/tf`` transforms from ``odom_frame`` to the base frame (``base_frame``, or the only
  child of ``odom_frame``);
* the laser's mounting pose: the chain of ``/tf_static`` transforms from the base frame to
  the scan's ``header.frame_id`` (a frame equal to the base frame needs none). Without one
  the laser is taken to sit at the base origin, and a warning says so.

Times are the messages' ``header.stamp`` (the bag's receive time when a stamp is zero).
Orientation quaternions become yaw ``atan2(2(wz + xy), 1 - 2(y² + z²))``. A missing topic, an
ambiguous choice or an unreadable bag raises :class:`~intellimove.core.errors.RecordingFormatError`
naming what was expected and what the bag holds.
"""

from __future__ import annotations

import math
import os
from collections import deque
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from ..core.errors import MissingExtraError, RecordingFormatError, brief
from ..core.recording import LaserScan, OdometryPose, Recording, finish_recording
from .quaternion import quaternion_yaw

SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TF = "tf2_msgs/msg/TFMessage"
BAG_SUFFIXES = (".bag", ".db3", ".mcap")


def import_rosbags(what: str) -> ModuleType:
    """The ``rosbags`` package with the modules IntelliMove uses (``highlevel``, ``rosbag2``,
    ``typesys``, ``interfaces``), or :class:`MissingExtraError` saying which extra to install."""
    try:
        import rosbags.highlevel
        import rosbags.interfaces
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError as err:
        raise MissingExtraError(f"{what} needs the 'ros' extra: pip install 'intellimove[ros]'") from err
    return rosbags


def _yaw(q: Any) -> float:
    """Yaw (radians) of a ``geometry_msgs/Quaternion`` message."""
    return quaternion_yaw(q.w, q.x, q.y, q.z)


def _stamp(header: Any, fallback_ns: int) -> float:
    """Seconds of a ``std_msgs/Header`` stamp, or of ``fallback_ns`` (the bag's time) when it is 0."""
    sec, nsec = int(header.stamp.sec), int(header.stamp.nanosec)
    return sec + nsec * 1e-9 if (sec or nsec) else fallback_ns * 1e-9


def _finite(where: str, topic: str, index: int, **values: float) -> None:
    """Raise naming the bag, topic and message (1-based ``index``) when a value is NaN or infinite."""
    for name, value in values.items():
        if not math.isfinite(value):
            raise RecordingFormatError(f"{where}: topic {brief(topic)} message {index}: {name} is {value}, "
                                       "expected a finite number")


def _frame(name: str) -> str:
    return name.lstrip("/")


def _pick(kind: str, wanted: str | None, conns: list, option: str, where: str, topics: str) -> list:
    if wanted is not None:
        chosen = [c for c in conns if c.topic == wanted]
        if not chosen:
            raise RecordingFormatError(f"{where}: no {kind} topic {brief(wanted)} in the bag (topics: {topics})")
        return chosen
    names = sorted({c.topic for c in conns})
    if len(names) > 1:
        raise RecordingFormatError(f"{where}: several {kind} topics ({', '.join(names)}); choose one with {option}")
    return conns


def _chain(static: dict[tuple[str, str], np.ndarray], start: str, goal: str) -> np.ndarray | None:
    """Pose of frame ``goal`` in frame ``start`` through static transforms (either direction)."""
    from ..core.se2 import compose, inverse

    edges: dict[str, list[tuple[str, np.ndarray]]] = {}
    for (parent, child), t in static.items():
        edges.setdefault(parent, []).append((child, t))
        edges.setdefault(child, []).append((parent, inverse(t)))
    seen = {start: np.zeros(3)}
    todo = deque([start])
    while todo:
        f = todo.popleft()
        if f == goal:
            return seen[f]
        for g, t in edges.get(f, []):
            if g not in seen:
                seen[g] = compose(seen[f], t)
                todo.append(g)
    return None


def read_bag(path: str | os.PathLike, *, scan_topic: str | None = None, odom_topic: str | None = None,
             odom_frame: str = "odom", base_frame: str | None = None,
             gap_seconds: float | None = None) -> Recording:
    """Read scans and odometry from a ROS 1/ROS 2 bag into a :class:`~intellimove.core.recording.Recording`."""
    rosbags = import_rosbags("reading ROS bags")
    AnyReader, Stores, get_typestore = rosbags.highlevel.AnyReader, rosbags.typesys.Stores, \
        rosbags.typesys.get_typestore
    path = Path(path)
    where = str(path)
    if not path.exists():
        raise RecordingFormatError(f"{where}: bag does not exist")
    bag_path = path.parent if path.suffix in (".db3", ".mcap") and (path.parent / "metadata.yaml").is_file() else path
    try:
        reader = AnyReader([bag_path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as err:  # rosbags raises its own classes per format; report them all alike
        raise RecordingFormatError(f"{where}: not a readable ROS bag ({' '.join(str(err).split())})") from err
    try:
        return _read(reader, where, scan_topic, odom_topic, odom_frame, base_frame, gap_seconds)
    finally:
        reader.close()


def _read(reader: Any, where: str, scan_topic: str | None, odom_topic: str | None, odom_frame: str,
          base_frame: str | None, gap_seconds: float | None) -> Recording:
    """The recording in an open ``rosbags`` ``AnyReader`` (see :func:`read_bag`); messages are
    ``rosbags`` objects, which carry no type information."""
    conns = reader.connections
    topics = ", ".join(sorted(f"{c.topic} [{c.msgtype}]" for c in conns)) or "none"
    scans_c = _pick("sensor_msgs/LaserScan", scan_topic, [c for c in conns if c.msgtype == SCAN],
                    "scan_topic", where, topics)
    if scan_topic is None and not scans_c:
        raise RecordingFormatError(f"{where}: no sensor_msgs/LaserScan topic in the bag (topics: {topics})")
    if scan_topic is not None and any(c.msgtype != SCAN for c in scans_c):
        raise RecordingFormatError(f"{where}: topic {brief(scan_topic)} is not a sensor_msgs/LaserScan topic")
    odom_c = [c for c in conns if c.msgtype == ODOMETRY]
    if odom_topic is not None:
        odom_c = _pick("nav_msgs/Odometry", odom_topic, odom_c, "odom_topic", where, topics)
    elif len({c.topic for c in odom_c}) > 1:
        _pick("nav_msgs/Odometry", None, odom_c, "odom_topic", where, topics)
    tf_c = [c for c in conns if c.msgtype == TF and c.topic in ("/tf", "tf")]
    static_c = [c for c in conns if c.msgtype == TF and c.topic in ("/tf_static", "tf_static")]
    if not odom_c and not tf_c:
        raise RecordingFormatError(
            f"{where}: no odometry in the bag: expected a nav_msgs/Odometry topic or /tf transforms "
            f"(topics: {topics})"
        )

    static: dict[tuple[str, str], np.ndarray] = {}
    # (rosbags reads every connection when given an empty list: guard each call)
    for index, (conn, _, raw) in enumerate(reader.messages(connections=static_c) if static_c else (), start=1):
        for tr in reader.deserialize(raw, conn.msgtype).transforms:
            t = tr.transform
            mount = np.array([t.translation.x, t.translation.y, _yaw(t.rotation)], dtype=np.float64)
            _finite(where, conn.topic, index, x=mount[0], y=mount[1], yaw=mount[2])
            static[(_frame(tr.header.frame_id), _frame(tr.child_frame_id))] = mount

    odometry: list[OdometryPose] = []
    if odom_c:
        for index, (conn, ts, raw) in enumerate(reader.messages(connections=odom_c), start=1):
            msg = reader.deserialize(raw, conn.msgtype)
            p = msg.pose.pose
            pose = OdometryPose(_stamp(msg.header, ts), p.position.x, p.position.y, _yaw(p.orientation))
            _finite(where, conn.topic, index, **{"pose.position.x": pose.x, "pose.position.y": pose.y,
                                                 "yaw of pose.orientation": pose.theta})
            odometry.append(pose)
            if base_frame is None and msg.child_frame_id:
                base_frame = _frame(msg.child_frame_id)
    else:
        moving = []
        for index, (conn, ts, raw) in enumerate(reader.messages(connections=tf_c), start=1):
            for tr in reader.deserialize(raw, conn.msgtype).transforms:
                if _frame(tr.header.frame_id) == odom_frame:
                    t = tr.transform
                    _finite(where, conn.topic, index, **{"transform.translation.x": t.translation.x,
                                                         "transform.translation.y": t.translation.y,
                                                         "yaw of transform.rotation": _yaw(t.rotation)})
                    moving.append((_frame(tr.child_frame_id), _stamp(tr.header, ts), tr.transform))
        children = sorted({m[0] for m in moving})
        if base_frame is None:
            if len(children) != 1:
                found = ", ".join(children) if children else "none"
                raise RecordingFormatError(
                    f"{where}: cannot tell the base frame from /tf: children of {brief(odom_frame)} are {found}; "
                    "name it with base_frame"
                )
            base_frame = children[0]
        for child, stamp, t in moving:
            if child == base_frame:
                odometry.append(OdometryPose(stamp, t.translation.x, t.translation.y, _yaw(t.rotation)))
        if not odometry:
            raise RecordingFormatError(
                f"{where}: /tf has no transform {brief(odom_frame)} -> {brief(base_frame)} "
                f"(children of {brief(odom_frame)}: "
                f"{', '.join(children) or 'none'})"
            )

    warnings: list[str] = []
    offsets: dict[str, tuple[float, float, float]] = {}
    scans: list[LaserScan] = []
    for index, (conn, ts, raw) in enumerate(reader.messages(connections=scans_c), start=1):
        msg = reader.deserialize(raw, conn.msgtype)
        _finite(where, conn.topic, index, angle_min=float(msg.angle_min),
                angle_increment=float(msg.angle_increment))
        if float(msg.angle_increment) == 0:
            raise RecordingFormatError(f"{where}: topic {brief(conn.topic)} message {index}: angle_increment is 0, "
                                       "expected the angle between beams (radians)")
        frame = _frame(msg.header.frame_id)
        if frame not in offsets:
            chain = None if base_frame is None else (np.zeros(3) if frame == base_frame
                                                     else _chain(static, base_frame, frame))
            if chain is None:
                warnings.append(f"no /tf_static transform from {brief(base_frame)} to the laser frame {brief(frame)}; "
                                "assuming the laser at the base origin")
                chain = np.zeros(3)
            dx, dy, dyaw = (float(v) for v in chain)
            offsets[frame] = (dx, dy, dyaw)
        scans.append(LaserScan(_stamp(msg.header, ts), np.asarray(msg.ranges, dtype=np.float64),
                               float(msg.angle_min), float(msg.angle_increment), float(msg.range_min),
                               float(msg.range_max), None, offsets[frame], f"{where}:{conn.topic}"))
    return finish_recording(scans, odometry, source=where, warnings=warnings, gap_seconds=gap_seconds)


def write_bag(path: str | os.PathLike, recording: Recording, *, scan_topic: str = "/scan",
              odom_topic: str = "/odom", base_frame: str = "base_link", laser_frame: str = "laser") -> Path:
    """Write ``recording`` as a ROS 2 bag folder (sqlite3, rosbag2 metadata version 8, ROS 2
    Humble messages) that :func:`read_bag` reads back: each scan a ``sensor_msgs/LaserScan`` on
    ``scan_topic`` in ``laser_frame`` (no return as ``inf``), its odometry pose a
    ``nav_msgs/Odometry`` on ``odom_topic`` (``odom`` -> ``base_frame``) at the same stamp, and the
    laser's mounting pose (the first scan's ``sensor_offset``) one ``/tf_static`` transform
    ``base_frame`` -> ``laser_frame``. Every scan needs its odometry pose; ``path`` must not
    exist. Returns ``path``."""
    from .atomic import atomic_directory
    from .quaternion import yaw_quaternion

    path = Path(path)
    if path.exists():
        raise RecordingFormatError(f"{path}: exists; a ROS 2 bag is written to a new folder")
    rosbags = import_rosbags("writing ROS bags")
    ts = rosbags.typesys.get_typestore(rosbags.typesys.Stores.ROS2_HUMBLE)
    T = ts.types

    def stamp(t: float) -> Any:
        ns = round(t * 1e9)
        return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)

    def quat(yaw: float) -> Any:
        w, x, y, z = yaw_quaternion(yaw)
        return T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def vec(x: float = 0.0, y: float = 0.0) -> Any:
        return T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=0.0)

    scans = recording.scans
    if not scans:
        raise RecordingFormatError(f"{path}: the recording holds no scans")
    zero_cov = np.zeros(36)
    with atomic_directory(path, fresh=True) as tmp, rosbags.rosbag2.Writer(tmp, version=8) as writer:
        c_static = writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=ts)
        c_scan = writer.add_connection(scan_topic, "sensor_msgs/msg/LaserScan", typestore=ts)
        c_odom = writer.add_connection(odom_topic, "nav_msgs/msg/Odometry", typestore=ts)
        ox, oy, oth = scans[0].sensor_offset
        t0 = scans[0].timestamp
        mount = T["geometry_msgs/msg/TransformStamped"](
            header=T["std_msgs/msg/Header"](stamp=stamp(t0), frame_id=base_frame), child_frame_id=laser_frame,
            transform=T["geometry_msgs/msg/Transform"](translation=vec(ox, oy), rotation=quat(oth)))
        writer.write(c_static, round(t0 * 1e9), ts.serialize_cdr(T["tf2_msgs/msg/TFMessage"](transforms=[mount]),
                                                                   "tf2_msgs/msg/TFMessage"))
        for s in scans:
            if s.odometry is None:
                raise RecordingFormatError(f"{s.source or 'scan'}: a scan without an odometry pose cannot be written")
            ns = round(s.timestamp * 1e9)
            ranges = np.where(s.valid(), s.ranges, np.inf).astype(np.float32)
            n = s.ranges.size
            msg = T["sensor_msgs/msg/LaserScan"](
                header=T["std_msgs/msg/Header"](stamp=stamp(s.timestamp), frame_id=laser_frame),
                angle_min=float(s.angle_min), angle_max=float(s.angle_min + (n - 1) * s.angle_increment),
                angle_increment=float(s.angle_increment), time_increment=0.0, scan_time=0.0,
                range_min=float(s.range_min), range_max=float(s.range_max if math.isfinite(s.range_max) else 1e9),
                ranges=ranges, intensities=np.zeros(0, np.float32))
            writer.write(c_scan, ns, ts.serialize_cdr(msg, "sensor_msgs/msg/LaserScan"))
            x, y, th = s.odometry
            pose = T["geometry_msgs/msg/PoseWithCovariance"](
                pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                                                 orientation=quat(th)), covariance=zero_cov)
            twist = T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=vec(), angular=vec()), covariance=zero_cov)
            header = T["std_msgs/msg/Header"](stamp=stamp(s.timestamp), frame_id="odom")
            odom = T["nav_msgs/msg/Odometry"](header=header, child_frame_id=base_frame, pose=pose, twist=twist)
            writer.write(c_odom, ns, ts.serialize_cdr(odom, "nav_msgs/msg/Odometry"))
    return path
