"""The bag reader on bags written here with rosbags (ROS 1 .bag and ROS 2 sqlite3 folders)."""

import math

import numpy as np
import pytest

from intellimove.core.errors import RecordingFormatError
from intellimove.io.recording import is_bag, read_recording

rosbags = pytest.importorskip("rosbags", reason="rosbags not installed (pip install 'intellimove[ros]')")
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402


class BagWriter:
    """Messages for one ROS distribution, written to a ROS 1 or ROS 2 bag."""

    def __init__(self, ros: int):
        self.ros = ros
        self.ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
        if "tf2_msgs/msg/TFMessage" not in self.ts.types:   # the Noetic store lacks tf2_msgs
            self.ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms",
                                                "tf2_msgs/msg/TFMessage"))
        self.T = self.ts.types
        self.items = []   # (topic, msgtype, t_ns, msg)

    def header(self, t, frame):
        stamp = self.T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=round((t % 1) * 1e9))
        if self.ros == 1:
            return self.T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def quat(self, yaw):
        return self.T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))

    def vec(self, x=0.0, y=0.0):
        return self.T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0)

    def scan(self, t, ranges, topic="/scan", frame="laser", received=None):
        msg = self.T["sensor_msgs/msg/LaserScan"](
            header=self.header(t, frame), angle_min=-math.pi / 2, angle_max=math.pi / 2,
            angle_increment=math.pi / (len(ranges) - 1), time_increment=0.0, scan_time=0.1, range_min=0.05,
            range_max=20.0, ranges=np.asarray(ranges, np.float32), intensities=np.zeros(0, np.float32))
        self.items.append((topic, "sensor_msgs/msg/LaserScan", t if received is None else received, msg))

    def odom(self, t, x, y, yaw, topic="/odom"):
        T = self.T
        pose = T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                                             orientation=self.quat(yaw)), covariance=np.zeros(36))
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=self.vec(), angular=self.vec()), covariance=np.zeros(36))
        msg = T["nav_msgs/msg/Odometry"](header=self.header(t, "odom"), child_frame_id="base_link", pose=pose,
                                         twist=twist)
        self.items.append((topic, "nav_msgs/msg/Odometry", t, msg))

    def tf(self, t, parent, child, x, y, yaw, topic="/tf"):
        T = self.T
        tr = T["geometry_msgs/msg/TransformStamped"](
            header=self.header(t, parent), child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](translation=self.vec(x, y), rotation=self.quat(yaw)))
        self.items.append((topic, "tf2_msgs/msg/TFMessage", t, T["tf2_msgs/msg/TFMessage"](transforms=[tr])))

    def write(self, path):
        if self.ros == 1:
            from rosbags.rosbag1 import Writer
            writer, ser = Writer(path), self.ts.serialize_ros1
        else:
            from rosbags.rosbag2 import Writer
            writer, ser = Writer(path, version=9), self.ts.serialize_cdr
        with writer:
            conns = {}
            for topic, msgtype, t, msg in sorted(self.items, key=lambda i: i[2]):
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, msgtype, typestore=self.ts)
                writer.write(conns[topic], int(t * 1e9), ser(msg, msgtype))
        return path


def bag_path(tmp_path, ros):
    return tmp_path / ("run.bag" if ros == 1 else "run_ros2")


@pytest.mark.parametrize("ros", [1, 2])
def test_scans_and_odometry_topic(tmp_path, ros):
    w = BagWriter(ros)
    for k, t in enumerate([10.0, 10.5, 11.0, 10.75]):   # the last scan arrives late (after the third)
        w.scan(t, [1.0, 2.0, float("inf"), 4.0 + k], received=10.0 + 0.4 * k)
    for t in np.arange(9.8, 11.3, 0.1):
        w.odom(t, x=t - 10.0, y=0.0, yaw=0.1 * (t - 10.0))
    w.tf(0.0, "base_link", "laser", 0.2, 0.0, 0.0, topic="/tf_static")
    path = w.write(bag_path(tmp_path, ros))
    assert is_bag(path)
    rec = read_recording(path)
    assert rec.timestamps.tolist() == pytest.approx([10.0, 10.5, 10.75, 11.0])
    assert rec.scans[2].ranges[3] == 7.0                          # the late-stamped scan, sorted into place
    s = rec.scans[0]
    assert s.angle_min == pytest.approx(-math.pi / 2) and s.range_max == 20.0
    assert s.valid().tolist() == [True, True, False, True]
    assert s.sensor_offset == pytest.approx((0.2, 0.0, 0.0))
    odo = rec.scan_odometry()
    assert odo[:, 0] == pytest.approx([0.0, 0.5, 0.75, 1.0], abs=1e-6)
    assert odo[:, 2] == pytest.approx([0.0, 0.05, 0.075, 0.1], abs=1e-6)
    assert any("earlier than the scan before" in m for m in rec.warnings)


@pytest.mark.parametrize("ros", [1, 2])
def test_odometry_from_tf_and_a_missing_static_transform(tmp_path, ros):
    w = BagWriter(ros)
    w.scan(1.0, [1.0, 2.0, 3.0])
    w.scan(2.0, [1.0, 2.0, 3.0])
    for t in (0.5, 1.5, 2.5):
        w.tf(t, "odom", "base_footprint", x=2.0 * t, y=1.0, yaw=0.0)
    rec = read_recording(w.write(bag_path(tmp_path, ros)))
    assert rec.scan_odometry()[:, 0] == pytest.approx([2.0, 4.0])
    assert any("no /tf_static transform from 'base_footprint' to the laser frame 'laser'" in m for m in rec.warnings)


def test_missing_and_ambiguous_topics_are_named(tmp_path):
    w = BagWriter(2)
    w.odom(1.0, 0.0, 0.0, 0.0)
    with pytest.raises(RecordingFormatError, match=r"no sensor_msgs/LaserScan topic in the bag \(topics: /odom"):
        read_recording(w.write(tmp_path / "no_scan"))
    w = BagWriter(2)
    w.scan(1.0, [1.0, 2.0])
    with pytest.raises(RecordingFormatError, match=r"no odometry in the bag: expected a nav_msgs/Odometry topic"):
        read_recording(w.write(tmp_path / "no_odom"))
    w = BagWriter(1)
    w.scan(1.0, [1.0, 2.0], topic="/front")
    w.scan(1.0, [1.0, 2.0], topic="/rear")
    w.odom(1.0, 0.0, 0.0, 0.0)
    path = w.write(tmp_path / "two.bag")
    with pytest.raises(RecordingFormatError, match=r"several sensor_msgs/LaserScan topics \(/front, /rear\)"):
        read_recording(path)
    assert len(read_recording(path, scan_topic="/rear").scans) == 1
    with pytest.raises(RecordingFormatError, match="no sensor_msgs/LaserScan topic '/side'"):
        read_recording(path, scan_topic="/side")


def test_not_a_bag(tmp_path):
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all")
    with pytest.raises(RecordingFormatError, match=r"junk\.bag: not a readable ROS bag"):
        read_recording(tmp_path / "junk.bag")


def test_slam_from_a_ros2_bag_with_an_offset_laser(tmp_path):
    """A laser mounted 0.3 m ahead of the base: the trajectory is the base's, not the laser's."""
    from intellimove.core.se2 import compose
    from intellimove.evaluation.odometry import simulate_scan
    from intellimove.pipeline import slam_recording
    from intellimove.slam.slam import SlamConfig
    from slam_world import WALLS, loop_poses

    truth = loop_poses()[:40]
    offset = np.array([0.3, 0.0, 0.0])
    w = BagWriter(2)
    w.tf(0.0, "base_link", "laser", *offset, topic="/tf_static")
    angles = -math.pi / 2 + math.pi / 180 * np.arange(181)
    for k, pose in enumerate(truth):
        w.odom(k * 0.5, *pose)
        w.scan(k * 0.5 + 0.01, simulate_scan(WALLS, compose(pose, offset), angles, max_range=19.0,
                                             no_return=float("inf")))
    result = slam_recording(w.write(tmp_path / "offset_bag"), config=SlamConfig(loop_closure=False))
    est = result.trajectory.poses
    assert np.hypot(*(est[:, :2] - truth[:, :2]).T).max() < 0.03
    g = result.grid
    for x, y in [(20.0, 3.0), (10.0, 0.0)]:          # right wall x = 20 and bottom wall y = 0
        near = [g.occupied[g.world_to_cell(x + dx, y + dy)] for dx in (-0.02, 0.02) for dy in (-0.02, 0.02)]
        assert any(near), (x, y)
