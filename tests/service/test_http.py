"""The HTTP API and the event stream against a real server on loopback (httpx, websockets)."""

from __future__ import annotations

import json
from pathlib import Path

import httpx
import pytest

from intellimove.io.bundle import load_bundle
from intellimove.live import MapService
from servicekit import tiny_bundle

websockets_sync = pytest.importorskip("websockets.sync.client", reason="the event stream needs 'websockets'")

RMF = (Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "buildings" / "rmf").resolve()
TOKEN = "s3cret-token-0123456789"
SENSOR = {"x": 4.0, "y": 2.0, "yaw": 0.0, "fov": 3.0, "range": 3.0}


@pytest.fixture
def office(tmp_path, serve):
    service = MapService(tiny_bundle(tmp_path / "two"))
    server = serve({"two": service})
    with httpx.Client(base_url=server.url + "/api/v1/maps/two", timeout=30) as c:
        yield server, service, c


def one_line_error(r: httpx.Response, status: int, *fragments: str) -> str:
    assert r.status_code == status, (r.status_code, r.text)
    doc = r.json()
    assert set(doc) == {"error"} and "\n" not in doc["error"] and "Traceback" not in doc["error"], doc
    for f in fragments:
        assert f in doc["error"], (f, doc["error"])
    return doc["error"]


def test_every_route(office, tmp_path):
    server, service, c = office
    root = httpx.get(server.url + "/healthz")
    assert root.status_code == 200 and root.json()["ok"] is True
    assert httpx.get(server.url + "/api/v1/maps").json() == {
        "maps": [{"name": "two", "kind": "floor", "floors": [], "version": 0}]}
    info = httpx.get(server.url + "/api/v1/maps/two").json()
    assert (info["rooms"], info["doors"], info["objects"], info["version"]) == (2, 1, 2, 0)
    assert [r["name"] for r in c.get("/rooms").json()["rooms"]] == ["office 1", "office 2"]
    assert c.get("/doors").json()["doors"][0]["open"] is True
    assert {o["id"] for o in c.get("/objects").json()["objects"]} == {"desk#1", "chair#1"}
    png = c.get("/picture.png")
    assert png.headers["content-type"] == "image/png" and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    plan = c.post("/plan", json={"goal": "chair", "start": {"xy": [1.0, 2.0]}}).json()
    assert plan["target"] == "object:chair#1" and plan["version"] == 0 and plan["waypoints"][0] == [1.0, 2.0]
    assert c.post("/plan", json={"goal": "office 2", "start": {"name": "desk#1"}, "cost": "time"}).json()[
        "objective"]["kind"] == "time"
    ranking = c.post("/rank-rooms", json={"object": "toilet", "rooms": ["kitchen", "bathroom"]}).json()
    assert ranking["ranking"][0]["room"] == "bathroom"
    # changes: each answers with its events and the new version
    r = c.post("/doors/1", json={"state": "closed"}).json()
    assert r["door"]["open"] is False and r["version"] == 1
    one_line_error(c.post("/plan", json={"goal": "chair", "start": {"xy": [1.0, 2.0]}}), 409, "cannot be reached")
    c.post("/doors/1", json={"state": "open"})
    added = c.post("/objects", json={"label": "sofa", "x": 2.0, "y": 3.0})
    assert added.status_code == 201 and added.json()["object"]["id"] == "sofa#1"
    moved = c.patch("/objects/sofa%231", json={"x": 4.5, "y": 3.0, "yaw": 0.5}).json()
    assert moved["object"]["room"] == 2 and moved["events"][0]["kind"] == "object_moved"
    assert c.delete("/objects/sofa%231").json()["version"] == 5
    room = c.patch("/rooms/2", json={"name": "lab 7", "category": "lab"}).json()
    assert room["room"]["category"] == "lab" and room["version"] == 6
    lines = [json.dumps({"time": 0.25 * k, "frame": k, "sensor": SENSOR, "label": "plant", "confidence": 0.9,
                         "position": {"frame": "map", "x": 4.5, "y": 3.0}}) for k in range(1, 9)]
    det = c.post("/detections", content="\n".join(lines) + "\n").json()
    # the plant appears; the chair, in view all along and never seen, goes
    assert det["frames"] == 8 and [(e["kind"], e.get("id")) for e in det["events"]] == [
        ("object_added", None), ("object_removed", "chair#1")] and det["version"] == 8
    robot = c.put("/robots/r%201", json={"pose": {"x": 1.0, "y": 2.0}, "goal": "lab 7"}).json()["robot"]
    assert robot["id"] == "r 1" and robot["plan"]["target"] == "room:2"
    assert [r["id"] for r in c.get("/robots").json()["robots"]] == ["r 1"]
    assert c.get("/robots/r%201").json()["robot"]["goal"] == "lab 7"
    assert c.delete("/robots/r%201").status_code == 204
    one_line_error(c.get("/robots/r%201"), 404, "no robot 'r 1'")
    # acknowledged means on disk: the folder loads as the map served
    loaded = load_bundle(service.path)
    assert loaded.rooms[2].name == "lab 7" and set(loaded.objects) == {"desk#1", "plant#1"}


def test_errors_are_one_line_with_the_right_status(office):
    server, service, c = office
    one_line_error(httpx.get(server.url + "/api/v1/maps/nope"), 404, "no map 'nope'", "two")
    one_line_error(httpx.get(server.url + "/api/v1/nothing"), 404, "no such route")
    one_line_error(httpx.delete(server.url + "/api/v1/maps/two/plan"), 405, "method not allowed")
    one_line_error(c.post("/plan", json={"goal": "chiar", "start": {"xy": [1.0, 2.0]}}), 404, "closest known: 'chair'")
    one_line_error(c.post("/plan", json={"goal": "B2-114", "start": {"xy": [1.0, 2.0]}}), 404, "looks like a name")
    one_line_error(c.post("/plan", json={"goal": "chair"}), 422, "start: Field required")
    one_line_error(c.post("/plan", content=b'{"goal": "chair", "start": {"xy": [NaN, 1]}}'), 422, "start.xy.0",
                   "finite")
    one_line_error(c.post("/plan", content=b'{"goal": '), 422, "not valid JSON")
    one_line_error(c.post("/doors/7", json={"state": "closed"}), 404, "no door 7")
    one_line_error(c.post("/doors/1", json={"state": "ajar"}), 422, "state")
    one_line_error(c.patch("/objects/nope%231", json={"x": 1.0, "y": 1.0}), 404, "no object 'nope#1'")
    one_line_error(c.post("/objects", json={"label": "sofa", "x": 90.0, "y": 1.0}), 422, "outside the map")
    one_line_error(c.post("/detections", content=b'{"time": 1, "frame": 1}\n'), 422, "request body:1: sensor")
    one_line_error(c.post("/plan", content=b"x" * (65 * 1024)), 413, "more than 65,536 bytes")
    one_line_error(c.post("/detections", content=b"\n" * (8 * 1024 * 1024 + 1)), 413, "8,388,608")
    assert service.version == 0  # nothing rejected changed the map


def bad_bodies() -> list[tuple[str, str, object]]:
    """Generated bad requests: (method, route, JSON body), each one a 4xx that changes nothing."""
    plan = {"goal": "chair", "start": {"xy": [1.0, 2.0]}}
    junk = [None, True, "x", "", "y" * 300, [], [1, 2, 3], {}, {"a": 1}, ["a"] * 300, 1e400]
    numbers = [v for v in junk if not isinstance(v, float)] + [1e400, 99.0, -50.0]  # not numbers, or off the map
    texts = [None, True, 3, 1.5, "", "y" * 300, [], ["a"], {}, 1e400]
    out: list[tuple[str, str, object]] = []
    for key, bad in (("goal", texts), ("start", junk + [{"xy": [1, 2], "name": "a"}, {"name": ""}]),
                     ("avoid", [None, True, "x", {}, ["y" * 300], ["a"] * 300, [1]]),
                     ("forbid", [None, "x", {}, ["nowhere"]]), ("closed", [None, "x", {}, [99], ["Lift1"], [True]]),
                     ("cost", texts + ["speed"]), ("stairs", [None, 1, "yes", True]), ("floor", texts[1:]),
                     ("unknown", [1])):
        out += [("POST", "/plan", {**plan, key: v}) for v in bad]
    out += [("POST", "/plan", {**plan, "start": {"xy": v}}) for v in numbers]
    out += [("POST", "/plan", v) for v in junk if not isinstance(v, dict)]
    out += [("POST", "/doors/1", {"state": v}) for v in texts + ["ajar"]]
    out += [("POST", "/objects", {"label": "sofa", "x": v, "y": 1.0}) for v in numbers]
    out += [("POST", "/objects", {"label": v, "x": 1.0, "y": 1.0}) for v in texts]
    out += [("PATCH", "/objects/desk%231", {"x": 1.0, "y": v}) for v in numbers]
    out += [("PATCH", "/rooms/1", {"category": v}) for v in texts + ["dungeon"]]
    out += [("PATCH", "/rooms/1", {"name": v}) for v in texts + ["Office_2"]]
    out += [("PUT", "/robots/r1", {"pose": {"x": v, "y": 1.0}}) for v in numbers]
    out += [("PUT", "/robots/r1", {"pose": {"x": 1.0, "y": 1.0}, "goal": v}) for v in texts if v is not None]
    out += [("POST", "/rank-rooms", {"object": v}) for v in texts + ["in", "find a"]]
    return out


def test_a_hundred_bad_bodies_are_refused_and_change_nothing(office):
    _, service, c = office
    cases = bad_bodies()
    assert len(cases) >= 100
    for method, route, body in cases:
        text = json.dumps(body).replace("Infinity", "1e400")
        r = c.request(method, route, content=text.encode())
        assert 400 <= r.status_code < 500 and r.status_code != 413, (method, route, body, r.status_code, r.text)
        assert set(r.json()) == {"error"} and "\n" not in r.json()["error"], r.text
    assert service.version == 0 and not service.robots
    assert c.post("/plan", json={"goal": "chair", "start": {"xy": [1.0, 2.0]}}).status_code == 200  # still serving


def test_the_token_guards_every_route_but_health(tmp_path, serve):
    service = MapService(tiny_bundle(tmp_path / "two"))
    server = serve({"two": service}, token=TOKEN)
    assert httpx.get(server.url + "/healthz").status_code == 200
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": TOKEN}):
        r = httpx.post(server.url + "/api/v1/maps/two/doors/1", json={"state": "closed"}, headers=headers)
        one_line_error(r, 401, "token")
        assert r.headers["www-authenticate"] == "Bearer"
        one_line_error(httpx.get(server.url + "/api/v1/maps", headers=headers), 401)
    assert service.version == 0
    ok = httpx.post(server.url + "/api/v1/maps/two/doors/1", json={"state": "closed"},
                    headers={"Authorization": f"Bearer {TOKEN}"})
    assert ok.status_code == 200 and service.version == 1
    ws = server.url.replace("http", "ws") + "/api/v1/maps/two/events"
    with pytest.raises(Exception), websockets_sync.connect(ws, open_timeout=5) as conn:  # noqa: B017
        conn.recv(timeout=5)  # (closed with 1008 before the hello)
    with websockets_sync.connect(ws + f"?token={TOKEN}", open_timeout=5) as conn:
        assert json.loads(conn.recv(timeout=5))["kind"] == "hello"
    with websockets_sync.connect(ws, additional_headers={"Authorization": f"Bearer {TOKEN}"}, open_timeout=5) as conn:
        assert json.loads(conn.recv(timeout=5))["version"] == 1


def test_the_event_stream_resumes_without_gaps(office):
    server, service, c = office
    ws = server.url.replace("http", "ws") + "/api/v1/maps/two/events"
    with websockets_sync.connect(ws, open_timeout=5) as conn:
        assert json.loads(conn.recv(timeout=5)) == {"kind": "hello", "map": "two", "version": 0}
        c.post("/doors/1", json={"state": "closed"})
        c.post("/objects", json={"label": "sofa", "x": 2.0, "y": 3.0})
        first = [json.loads(conn.recv(timeout=5)) for _ in range(2)]
    assert [(e["version"], e["kind"]) for e in first] == [(1, "door"), (2, "object_added")]
    # while the client is away
    c.post("/doors/1", json={"state": "open"})
    c.patch("/objects/sofa%231", json={"x": 4.5, "y": 3.0})
    with websockets_sync.connect(ws + "?since=2", open_timeout=5) as conn:
        assert json.loads(conn.recv(timeout=5))["version"] == 4
        missed = [json.loads(conn.recv(timeout=5)) for _ in range(2)]
        assert [(e["version"], e["kind"]) for e in missed] == [(3, "door"), (4, "object_moved")]
        c.put("/robots/r1", json={"pose": {"x": 1.0, "y": 2.0}, "goal": "sofa"})
        c.post("/doors/1", json={"state": "closed"})
        live = [json.loads(conn.recv(timeout=5)) for _ in range(2)]
        assert live[0]["version"] == 5 and live[0]["kind"] == "door"
        assert live[1]["kind"] == "plan_replaced" and live[1]["robot"] == "r1" and live[1]["plan"] is None
    service.compact()
    with websockets_sync.connect(ws + "?since=0", open_timeout=5) as conn:  # still in memory: no gap
        conn.recv(timeout=5)
        assert [json.loads(conn.recv(timeout=5))["version"] for _ in range(5)] == [1, 2, 3, 4, 5]


@pytest.mark.skipif(not RMF.is_dir(), reason=f"shared RMF buildings not found at {RMF}")
def test_a_building_plans_across_floors_and_takes_floors(tmp_path, serve):
    from intellimove.io.building import save_building
    from intellimove.pipeline import import_building

    building, _ = import_building(RMF / "hotel" / "hotel.building.yaml")
    save_building(building, tmp_path / "hotel")
    service = MapService(tmp_path / "hotel")
    server = serve({"hotel": service})
    c = httpx.Client(base_url=server.url + "/api/v1/maps/hotel", timeout=60)
    assert httpx.get(server.url + "/api/v1/maps/hotel").json()["kind"] == "building"
    plan = c.post("/plan", json={"goal": "L3_master_suite", "start": {"name": "lobby"}}).json()
    assert (plan["goal_floor"], plan["target"], plan["version"]) == ("L3", "room:18", 0)
    assert [t["name"] for t in plan["transitions"]] == ["Lift2"]
    closed = c.post("/plan", json={"goal": "master suite on L3", "start": {"name": "lobby"}, "closed": ["Lift2"]})
    assert [t["name"] for t in closed.json()["transitions"]] == ["Lift1"]
    one_line_error(c.get("/rooms"), 422, "give one of L1, L2, L3")
    one_line_error(c.get("/rooms?floor=L9"), 404, "no floor 'L9'")
    assert len(c.get("/rooms?floor=L3").json()["rooms"]) == 25
    door = c.get("/doors?floor=L3").json()["doors"][0]["id"]
    r = c.post(f"/doors/{door}?floor=L3", json={"state": "closed"}).json()
    assert r["events"][0]["floor"] == "L3" and r["version"] == 1
    assert MapService(tmp_path / "hotel").version == 1  # its floor's journal holds it
