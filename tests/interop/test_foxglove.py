"""Foxglove: MCAP recordings read back and decoded with their schemas, and the live WebSocket
server spoken to with the Foxglove protocol (subscribe, the plan service, the /goal topic)."""

from __future__ import annotations

import base64
import json
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove", reason="Foxglove output needs the 'foxglove' extra (pip install '.[foxglove]')")
mcap_reader = pytest.importorskip("mcap.reader", reason="reading MCAP back needs 'mcap' (pip install '.[test]')")
mcap_protobuf = pytest.importorskip("mcap_protobuf.decoder", reason="needs 'mcap-protobuf-support' (the test extra)")
ws_client = pytest.importorskip("websockets.sync.client", reason="the live test needs 'websockets'")

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory  # noqa: E402

from intellimove.core.semantic_map import ObjectInstance  # noqa: E402
from intellimove.graph import build_graph  # noqa: E402
from intellimove.io.bundle import load_bundle, save_bundle  # noqa: E402
from tinymaps import two_rooms  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
RMF = (ROOT / ".." / "shared" / "data" / "buildings" / "rmf").resolve()


@pytest.fixture
def bundle(tmp_path: Path) -> Path:
    smap = build_graph(two_rooms([ObjectInstance("desk#1", "desk", 1.5, 1.0, room=1),
                                  ObjectInstance("chair#1", "chair", 5.0, 1.0, room=2)]))
    return save_bundle(smap, tmp_path / "two")


def read_mcap(path: Path) -> dict[str, list]:
    """Every message of an MCAP file decoded with the schema the file carries, by topic."""
    out: dict[str, list] = {}
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_protobuf.DecoderFactory()])
        for schema, channel, _, proto in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((schema.name, proto))
    return out


def grid_cells(grid) -> np.ndarray:
    """A foxglove.Grid's cells as a (row, col) array, row 0 at the top like the bundle's grid."""
    dtype = {2: np.int8, 1: np.uint8}[grid.fields[0].type]
    rows = len(grid.data) // grid.row_stride
    return np.frombuffer(grid.data, dtype).reshape(rows, grid.column_count)[::-1]


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "intellimove", *map(str, args)], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)


def test_export_mcap_decodes_to_the_bundle(bundle, tmp_path):
    out = tmp_path / "two.mcap"
    proc = run_cli("export-mcap", bundle, "-o", out, "--plan", "chair", "--from", "desk#1")
    assert proc.returncode == 0, proc.stderr
    msgs = read_mcap(out)
    smap = load_bundle(bundle)
    (name, grid), = msgs["/two/grid"]
    assert name == "foxglove.Grid" and grid.frame_id == "two"
    assert np.array_equal(grid_cells(grid), smap.grid.data)
    assert grid.cell_size.x == pytest.approx(smap.grid.resolution)
    assert (grid.pose.position.x, grid.pose.position.y) == pytest.approx(smap.grid.origin[:2])
    (_, cost), = msgs["/two/costmap"]
    assert grid_cells(cost).shape == smap.grid.shape and grid_cells(cost).max() == 254
    for topic, n in (("/two/rooms", len(smap.rooms)), ("/two/doors", len(smap.doors)),
                     ("/two/objects", len(smap.objects))):
        (name, scene), = msgs[topic]
        assert name == "foxglove.SceneUpdate" and len(scene.entities) == n, topic
    rooms = msgs["/two/rooms"][0][1].entities
    assert {kv.key: kv.value for kv in rooms[0].metadata}["category"] == "office"
    assert rooms[0].lines[0].type == 1 and len(rooms[0].lines[0].points) >= 4  # a line loop
    (_, plan), = msgs["/two/plan"]
    assert plan.entities[0].lines[0].points[-1].x == pytest.approx(5.0, abs=0.7)
    (name, poses), = msgs["/two/plan/poses"]
    assert name == "foxglove.PosesInFrame" and len(poses.poses) >= 2
    assert msgs["/tf"][0][1].transforms[0].child_frame_id == "two"
    # bad input: one line, exit 2, nothing written
    proc = run_cli("export-mcap", bundle, "-o", tmp_path / "x.mcap", "--plan", "chair")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and not (tmp_path / "x.mcap").exists()


@pytest.mark.skipif(not RMF.is_dir(), reason=f"shared RMF buildings not found at {RMF}")
def test_export_mcap_of_the_hotel_stacks_its_floors(tmp_path):
    from intellimove.io.building import save_building
    from intellimove.pipeline import import_building

    building, _ = import_building(RMF / "hotel" / "hotel.building.yaml")
    save_building(building, tmp_path / "hotel")
    out = tmp_path / "hotel.mcap"
    proc = run_cli("export-mcap", tmp_path / "hotel", "-o", out, "--plan", "master suite on L3", "--from", "lobby")
    assert proc.returncode == 0, proc.stderr
    msgs = read_mcap(out)
    tf = {t.child_frame_id: t.translation.z for t in msgs["/tf"][0][1].transforms}
    assert tf == {f"hotel/{f.name}": f.elevation for f in building.floors}
    for f in building.floors:
        assert len(msgs[f"/hotel/{f.name}/rooms"][0][1].entities) == len(f.map.rooms)
        assert np.array_equal(grid_cells(msgs[f"/hotel/{f.name}/grid"][0][1]), f.map.grid.data)
    stops = msgs["/hotel/connectors"][0][1].entities
    assert len(stops) == sum(len(c.stops) for c in building.connectors)
    assert {kv.key: kv.value for kv in stops[0].metadata}["floors"] == "L1,L2,L3"
    legs = msgs["/hotel/plan"][0][1].entities
    assert [e.frame_id for e in legs] == ["hotel/L1", "hotel/L3"]


class FoxgloveClient:
    """The client side of the Foxglove WebSocket protocol as its spec (foxglove/ws-protocol, docs/spec.md)
    says; foxglove-sdk 0.30 names it foxglove.sdk.v1, with the same messages."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.channels: dict[str, dict] = {}
        self.services: dict[str, dict] = {}
        self.info: dict = {}
        self.classes: dict[int, type] = {}

    def read(self, timeout: float = 10.0):
        msg = self.ws.recv(timeout=timeout)
        if isinstance(msg, str):
            doc = json.loads(msg)
            if doc["op"] == "serverInfo":
                self.info = doc
            elif doc["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in doc["channels"]})
            elif doc["op"] == "advertiseServices":
                self.services.update({s["name"]: s for s in doc["services"]})
            return doc
        return msg

    def until(self, predicate, timeout: float = 20.0):
        """The first message (``None``: what was read so far) for which ``predicate`` holds."""
        if predicate(None):
            return None
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.read(timeout=max(0.1, deadline - time.monotonic()))
            if predicate(msg):
                return msg
        raise AssertionError("timed out")

    def subscribe(self, sub_id: int, topic: str) -> None:
        channel = self.channels[topic]["id"]
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": channel}]}))
        c = self.channels[topic]
        fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(c["schema"]))
        pool = descriptor_pool.DescriptorPool()
        for fd in fds.file:
            pool.Add(fd)
        self.classes[sub_id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(c["schemaName"]))

    def message(self, sub_id: int, timeout: float = 20.0):
        """The next Message Data of subscription ``sub_id``, decoded."""
        def mine(m) -> bool:
            return isinstance(m, bytes) and m[0] == 1 and struct.unpack_from("<I", m, 1)[0] == sub_id

        data = self.until(mine, timeout)
        return self.classes[sub_id].FromString(data[13:])

    def call(self, service: str, request: dict, call_id: int = 7) -> dict:
        sid = self.services[service]["id"]
        enc = b"json"
        self.ws.send(struct.pack("<BIII", 2, sid, call_id, len(enc)) + enc + json.dumps(request).encode())
        data = self.until(lambda m: isinstance(m, bytes) and m[0] == 3)
        _, got_sid, got_call, n = struct.unpack_from("<BIII", data, 0)
        assert (got_sid, got_call) == (sid, call_id)
        return json.loads(data[13 + n:])


def test_the_live_server_speaks_foxglove(bundle, tmp_path):
    from intellimove.live import MapService
    from intellimove.service.foxglove import FoxgloveBridge

    service = MapService(bundle)
    record = tmp_path / "live.mcap"
    bridge = FoxgloveBridge({"two": service}, port=0, record=record)
    try:
        with ws_client.connect(f"ws://127.0.0.1:{bridge.port}", open_timeout=10,
                               subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"]) as ws:
            foxglove_session(FoxgloveClient(ws), service)
    finally:
        bridge.close()
    assert "/two/objects" in read_mcap(record)  # the recording holds what was published


def foxglove_session(client: FoxgloveClient, service) -> None:
    """Advertisement, subscriptions, a change arriving, the plan service and /goal."""
    client.until(lambda m: client.info and "/two/grid" in client.channels and "plan" in client.services)
    assert "services" in client.info["capabilities"] and "clientPublish" in client.info["capabilities"]
    assert client.channels["/two/grid"]["schemaName"] == "foxglove.Grid"
    client.subscribe(1, "/two/grid")
    grid = client.message(1)
    assert np.array_equal(grid_cells(grid), service.floor(None).smap.grid.data)
    client.subscribe(2, "/two/objects")
    assert len(client.message(2).entities) == 2
    # a change the service makes is published as it happens
    service.move_object("chair#1", 4.5, 3.0)
    moved = client.message(2)
    chair = next(e for e in moved.entities if e.id == "object:chair#1")
    assert (chair.cubes[0].pose.position.x, chair.cubes[0].pose.position.y) == pytest.approx((4.5, 3.0))
    # the plan service, and the plan it made on the plan channel
    answer = client.call("plan", {"goal": "chair", "start": {"xy": [1.0, 2.0]}})
    assert answer["target"] == "object:chair#1" and answer["version"] == 1
    client.until(lambda m: "/two/plan" in client.channels)
    client.subscribe(3, "/two/plan")
    line = client.message(3).entities[0].lines[0]
    assert np.allclose([(p.x, p.y) for p in line.points], answer["waypoints"])
    assert "error" in client.call("plan", {"goal": "chiar", "start": {"xy": [1.0, 2.0]}}, call_id=8)
    # a goal published on /goal by the client makes a plan
    client.ws.send(json.dumps({"op": "advertise", "channels": [
        {"id": 5, "topic": "/goal", "encoding": "json", "schemaName": "intellimove/goal"}]}))
    time.sleep(0.2)
    client.ws.send(struct.pack("<BI", 1, 5) + json.dumps({"goal": "desk", "start": {"xy": [5.0, 1.0]}}).encode())
    plan = client.message(3)
    assert plan.entities[0].lines[0].points[-1].x < 3.0  # to the desk, left of the wall
