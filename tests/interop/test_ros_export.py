"""ROS 2 bags written by IntelliMove, read back with rosbags."""

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml
from intellimove.core.errors import MapFormatError
from intellimove.exporters.ros import write_ros_bag
from intellimove.pipeline import import_floorplan
from intellimove.planning import SemanticPlanner

pytest.importorskip("rosbags", reason="rosbags not installed (pip install 'intellimove[ros]')")
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


def read_bag(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append((conn.msgtype, reader.deserialize(raw, conn.msgtype)))
    return out


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("floor") / "tiny.xml"
    path.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    smap, _ = import_floorplan(path, furnished=True, seed=4)
    return smap


def test_bag_holds_map_plan_and_markers(tiny, tmp_path):
    smap = tiny
    plan = SemanticPlanner(smap).plan(smap.rooms[1].anchor, "corridor 2")
    counts = write_ros_bag(smap, tmp_path / "run", waypoints=plan.waypoints, stamp=12.5)
    assert counts == {"/map": 1, "/plan": 1, "/rooms": 1, "/doors": 1, "/objects": 1}
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["metadata.yaml", "run.db3"]
    bag = read_bag(tmp_path / "run")
    (kind, grid), = bag["/map"]
    assert kind == "nav_msgs/msg/OccupancyGrid" and grid.header.frame_id == "map"
    assert grid.header.stamp.sec == 12 and grid.header.stamp.nanosec == 500_000_000
    g = smap.grid
    assert (grid.info.width, grid.info.height) == (g.width, g.height)
    assert grid.info.resolution == pytest.approx(g.resolution)
    assert (grid.info.origin.position.x, grid.info.origin.position.y) == pytest.approx(g.origin[:2])
    data = np.asarray(grid.data).reshape(g.height, g.width)
    assert np.array_equal(data[::-1], g.data)                    # ROS row 0 is the bottom row
    (kind, path), = bag["/plan"]
    assert kind == "nav_msgs/msg/Path" and len(path.poses) == len(plan.waypoints)
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in path.poses])
    assert np.allclose(xy, plan.waypoints)
    q = path.poses[0].pose.orientation
    d = plan.waypoints[1] - plan.waypoints[0]
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(math.atan2(d[1], d[0]))
    for topic, n, ns in (("/rooms", len(smap.rooms), "rooms"), ("/doors", len(smap.doors), "doors"),
                         ("/objects", len(smap.objects), "objects")):
        (kind, arr), = bag[topic]
        assert kind == "visualization_msgs/msg/MarkerArray" and len(arr.markers) == n
        assert {m.ns for m in arr.markers} == {ns}
    rooms = bag["/rooms"][0][1].markers
    assert [m.text for m in rooms] == [r.name for r in smap.rooms.values()]
    assert all(m.type == 9 for m in rooms)                       # TEXT_VIEW_FACING
    door = bag["/doors"][0][1].markers[0]
    assert door.type == 5 and len(door.points) == 2               # LINE_LIST across the opening
    ends = smap.doors[door.id].endpoints
    assert [(p.x, p.y) for p in door.points] == [pytest.approx(e) for e in ends]
    cubes = bag["/objects"][0][1].markers
    assert [m.text for m in cubes] == list(smap.objects) and all(m.type == 1 for m in cubes)


def test_bag_without_plan_and_existing_folder(tiny, tmp_path):
    assert "/plan" not in write_ros_bag(tiny, tmp_path / "map_only")
    assert sorted(read_bag(tmp_path / "map_only")) == ["/doors", "/map", "/objects", "/rooms"]
    with pytest.raises(MapFormatError, match="exists; a ROS 2 bag is written to a new folder"):
        write_ros_bag(tiny, tmp_path / "map_only")
    with pytest.raises(MapFormatError, match="does not exist"):
        write_ros_bag(tiny, tmp_path / "no" / "bag")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no temporary folder left


def test_without_rosbags_the_error_names_the_extra(tiny, tmp_path, monkeypatch):
    import sys

    from intellimove.core.errors import MissingExtraError

    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)
    with pytest.raises(MissingExtraError, match=r"writing ROS bags needs the 'ros' extra"):
        write_ros_bag(tiny, tmp_path / "bag")


def test_bag_metadata_is_version_8_with_latched_map_and_markers(tiny, tmp_path):
    import time

    import yaml

    before = time.time_ns()
    write_ros_bag(tiny, tmp_path / "bag", waypoints=np.array([[0.0, 0.0], [1.0, 0.0]]))
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 8                                  # ROS 2 Humble cannot read 9 (ros2/rosbag2#2013)
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in info["topics_with_message_count"]}
    assert set(qos) == {"/map", "/plan", "/rooms", "/doors", "/objects"}
    for topic in ("/map", "/rooms", "/doors", "/objects"):
        assert isinstance(qos[topic], str)                       # v8: a YAML string, not a list
        (profile,) = yaml.safe_load(qos[topic])
        assert (profile["durability"], profile["reliability"], profile["history"], profile["depth"]) == (1, 1, 1, 1)
    assert qos["/plan"] == ""
    (_, grid), = read_bag(tmp_path / "bag")["/map"]
    assert before <= grid.header.stamp.sec * 10**9 + grid.header.stamp.nanosec <= time.time_ns()   # default: now
