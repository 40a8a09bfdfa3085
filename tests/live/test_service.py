"""The map service as a library object, without a socket: versions, the journal, events, robots."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from intellimove.core.errors import DetectionFormatError, GoalNotFound, MapValueError, NoPathError, UnknownIdError
from intellimove.core.semantic_map import ObjectInstance
from intellimove.graph import build_graph
from intellimove.io.bundle import load_bundle, save_bundle
from intellimove.io.journal import JOURNAL, map_version, read_journal
from intellimove.live import MapService, PlanOptions, Pose
from tinymaps import two_rooms

SENSOR = {"x": 4.0, "y": 2.0, "yaw": 0.0, "fov": 3.0, "range": 3.0}


@pytest.fixture
def bundle(tmp_path: Path) -> Path:
    smap = build_graph(two_rooms([ObjectInstance("desk#1", "desk", 1.5, 1.0, room=1),
                                  ObjectInstance("chair#1", "chair", 5.0, 1.0, room=2)]))
    return save_bundle(smap, tmp_path / "two")


def frames(*spec: tuple[float, list[tuple[str, float, float]]]) -> str:
    """Detections JSON Lines: one frame per (time, [(label, x, y)]), numbered from 1."""
    lines = []
    for k, (t, dets) in enumerate(spec, start=1):
        if not dets:
            lines.append({"time": t, "frame": k, "sensor": SENSOR})
        for label, x, y in dets:
            lines.append({"time": t, "frame": k, "sensor": SENSOR, "label": label, "confidence": 0.9,
                          "position": {"frame": "map", "x": x, "y": y}})
    return "\n".join(json.dumps(line) for line in lines) + "\n"


def same_layers(a, b) -> None:
    assert a.objects == b.objects
    assert a.doors == b.doors
    assert a.rooms == b.rooms
    key = lambda e: (e.u, e.v, e.kind.value, round(e.weight, 9))  # noqa: E731
    assert sorted(map(key, a.edges)) == sorted(map(key, b.edges))


def test_every_change_is_a_version_on_disk_and_an_event(bundle):
    s = MapService(bundle)
    got = []
    assert s.subscribe(got.append, since=0) == []
    assert s.summary() == {"name": "two", "kind": "floor", "floors": [], "version": 0}
    s.set_door(1, False)
    added = s.add_object("plant", 2.0, 3.0)["object"]
    s.move_object(added["id"], 4.5, 3.0, yaw=1.0)
    s.update_room(2, name="lab 7", category="lab")
    s.remove_object("desk#1")
    assert s.version == 5
    assert [e["kind"] for e in got] == ["door", "object_added", "object_moved", "room", "object_removed"]
    assert [e["version"] for e in got] == [1, 2, 3, 4, 5]
    assert got[2]["object"]["room"] == 2 and "edges" not in got[2]
    assert [r["v"] for r in read_journal(bundle)] == [1, 2, 3, 4, 5]
    # the folder loads as the map the service holds, and a new service resumes it
    loaded = load_bundle(bundle)
    same_layers(loaded, s.floor(None).smap)
    assert map_version(loaded) == 5
    again = MapService(bundle)
    assert again.version == 5 and again.events_since(2) == got[2:]
    assert again.plan("lab 7", (4.0, 1.0))["target"] == "room:2"  # the new name, after a restart


def test_a_plan_says_its_version_and_follows_changes(bundle):
    s = MapService(bundle)
    p = s.plan("chair", (1.0, 2.0))
    assert (p["target"], p["version"]) == ("object:chair#1", 0)
    s.set_door(1, False)
    with pytest.raises(NoPathError):
        s.plan("chair", (1.0, 2.0))
    s.set_door(1, True)
    assert s.plan("chair", "desk#1")["version"] == 2
    with pytest.raises(GoalNotFound, match="closest"):
        s.plan("chiar", (1.0, 2.0))
    p = s.plan("office 2", (1.0, 2.0), options=PlanOptions(cost="time"))
    assert p["objective"]["kind"] == "time"


def test_rejected_requests_change_nothing(bundle):
    s = MapService(bundle)
    before = json.dumps(s.layer("objects")), json.dumps(s.layer("doors")), json.dumps(s.layer("rooms"))
    bad = [
        (UnknownIdError, lambda: s.set_door(9, False)),
        (UnknownIdError, lambda: s.move_object("sofa#9", 1.0, 1.0)),
        (UnknownIdError, lambda: s.remove_object("sofa#9")),
        (MapValueError, lambda: s.add_object("plant", 99.0, 1.0)),                 # outside the map
        (MapValueError, lambda: s.add_object("plant", float("nan"), 1.0)),
        (MapValueError, lambda: s.add_object("", 1.0, 1.0)),
        (MapValueError, lambda: s.add_object("x" * 300, 1.0, 1.0)),
        (MapValueError, lambda: s.add_object("plant", 1.0, 1.0, object_id="desk#1")),  # taken
        (MapValueError, lambda: s.update_room(1, category="dungeon")),
        (MapValueError, lambda: s.update_room(1, name="Office_2")),              # room 2's name, other spelling
        (UnknownIdError, lambda: s.update_room(7, name="x")),
        (MapValueError, lambda: s.plan("chair", (1.0, 2.0), floor="L1")),         # a floor's map has no floors
        (MapValueError, lambda: s.plan("chair", (1.0, 2.0), options=PlanOptions(closed=("Lift1",)))),
        (DetectionFormatError, lambda: s.detections('{"time": 1}\n')),               # no sensor
        (DetectionFormatError, lambda: s.detections(frames((1.0, [("chair", 5.0, 1.0)])) + "{bad json\n")),
    ]
    for error, call in bad:
        with pytest.raises(error):
            call()
    assert s.version == 0 and not read_journal(bundle)
    assert (json.dumps(s.layer("objects")), json.dumps(s.layer("doors")), json.dumps(s.layer("rooms"))) == before


def test_detections_add_and_remove_objects_and_keep_time_order(bundle):
    s = MapService(bundle)
    seen = [(0.25 * k, [("plant", 2.0, 3.0)]) for k in range(1, 9)]
    r = s.detections(frames(*seen))
    added = [e for e in r["events"] if e["kind"] == "object_added"]
    assert len(added) == 1 and added[0]["object"]["label"] == "plant" and r["version"] == s.version >= 1
    version = s.version
    with pytest.raises(MapValueError, match=r"time: expected frames at or after 2\.0 s"):
        s.detections(frames((1.0, [("plant", 2.0, 3.0)])))
    assert s.version == version
    # looking at the plant's place for a while without seeing it removes it
    empty = "\n".join(json.dumps({"time": 2.0 + 0.25 * k, "frame": 100 + k,
                                  "sensor": {"x": 2.0, "y": 2.0, "yaw": 1.5708, "fov": 2.0, "range": 3.0}})
                      for k in range(1, 40)) + "\n"
    r = s.detections(empty)
    assert any(e["kind"] == "object_removed" and e["id"] == added[0]["object"]["id"] for e in r["events"])
    same_layers(load_bundle(bundle), s.floor(None).smap)


def test_compaction_writes_the_bundle_and_empties_the_journal(bundle):
    s = MapService(bundle, compact_every=3)
    for k in range(4):
        s.add_object("plant", 1.0 + 0.5 * k, 3.0)
    s.compact()
    assert map_version(load_bundle(bundle)) == 4
    assert read_journal(bundle) == [] and (bundle / JOURNAL).read_bytes() == b""
    s.set_door(1, False)
    assert [r["v"] for r in read_journal(bundle)] == [5]
    same_layers(load_bundle(bundle), s.floor(None).smap)
    s.close()
    assert read_journal(bundle) == [] and map_version(load_bundle(bundle)) == 5
    assert MapService(bundle).events_since(0) is None  # compacted away: the client reloads
    assert MapService(bundle).events_since(5) == []


def test_a_torn_last_journal_line_is_dropped_and_a_bad_one_named(bundle):
    s = MapService(bundle)
    s.set_door(1, False)
    with (bundle / JOURNAL).open("ab") as f:
        f.write(b'{"v": 2, "kind": "do')  # killed while writing: never acknowledged
    assert MapService(bundle).version == 1
    (bundle / JOURNAL).write_bytes(b'{"v": 1, "kind": "teleport"}\n')
    with pytest.raises(Exception, match=r"journal.jsonl:1: \(record\).kind"):
        load_bundle(bundle)


def test_robots_are_replanned_when_a_change_makes_their_plan_wrong(bundle):
    s = MapService(bundle)
    got = []
    s.subscribe(got.append)
    r = s.put_robot("r1", Pose(1.0, 2.0), goal="chair")["robot"]
    assert r["plan"]["target"] == "object:chair#1" and r["error"] is None
    # progress with the same goal keeps the plan; a moved target replaces it
    s.put_robot("r1", Pose(2.0, 2.0), goal="chair")
    s.move_object("chair#1", 5.0, 3.0)
    replaced = [e for e in got if e["kind"] == "plan_replaced"]
    assert len(replaced) == 1 and replaced[0]["robot"] == "r1"
    assert replaced[0]["plan"]["start"]["x"] == pytest.approx(2.0, abs=0.2)  # from where it last was
    assert replaced[0]["plan"]["waypoints"][-1][1] > 2.0
    s.set_door(1, False)  # the only door: no plan
    last = [e for e in got if e["kind"] == "plan_replaced"][-1]
    assert last["plan"] is None and "cannot be reached" in last["error"]
    assert s.robot("r1")["robot"]["plan"] is None
    s.remove_robot("r1")
    with pytest.raises(UnknownIdError):
        s.robot("r1")


def test_rank_rooms_of_the_map_and_of_categories(bundle):
    s = MapService(bundle)
    r = s.rank_rooms("toilet")
    assert {e["id"] for e in r["ranking"]} == {1, 2} and r["version"] == 0
    r = s.rank_rooms("toilet", rooms=["kitchen", "bathroom"])
    assert r["ranking"][0]["room"] == "bathroom"
    with pytest.raises(GoalNotFound):
        s.rank_rooms("in")
