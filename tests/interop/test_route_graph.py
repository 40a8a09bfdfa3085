"""``export-route-graph``: Nav2 Route Server GeoJSON graphs that its loader accepts (checked by
``route_graph_rules``, written from the loader's rules) and on which a plain Dijkstra finds the
planner's rooms and cost (within 1 %)."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys

import pytest
from click.testing import CliRunner
from route_graph_rules import agreement, anchors, check_route_graph, disagreements, load_strict, room_pairs

from conftest import SHARED_DATA, needs_floors, shared_floors
from intellimove.cli import app
from intellimove.core.errors import IntelliMoveError, MapValueError
from intellimove.core.semantic_map import DoorKind
from intellimove.exporters.route_graph import building_route_graphs, route_graph
from intellimove.io.building import save_building
from intellimove.io.bundle import save_bundle
from intellimove.pipeline import import_building, import_floorplan
from intellimove.planning import SemanticPlanner

HOTEL = SHARED_DATA / "buildings" / "rmf" / "hotel" / "hotel.building.yaml"
needs_hotel = pytest.mark.skipif(not HOTEL.is_file(), reason=f"shared Open-RMF hotel not found at {HOTEL}")
#: Three quick shared floors for the default run (benchmarks/route_graph.py sweeps all of them):
#: the first has a door too narrow for the robot, the third a tie (a route along an opening that
#: names another room at the planner's cost) among its 50 goals.
FLOORS = ("office__324-Elm-Furn-Plan.xml", "office__chewlane.xml", "office__floorplanLOWER.xml")


def _node(i, x=0.0, **props):
    return {"type": "Feature", "geometry": {"type": "Point", "coordinates": [x, 0.0]},
            "properties": {"id": i, "frame": "map", **props}}


def _edge(i, a, b, **props):
    return {"type": "Feature", "geometry": {"type": "MultiLineString", "coordinates": [[[0.0, 0.0], [1.0, 0.0]]]},
            "properties": {"id": i, "startid": a, "endid": b, "cost": 1.0, "overridable": False, **props}}


GOOD = {"type": "FeatureCollection", "features": [
    _node(0, metadata={"region": {"x_values": [1.0, -1.0], "class": "living_room"}, "width": 0.9}),
    _node(1, 1.0),
    _edge(2, 0, 1, metadata={"speed_limit": 0.85, "aisle": 14},
          operations={"open_door": {"type": "open_door", "trigger": "ON_ENTER", "metadata": {"door_id": 54}}}),
    _edge(3, 1, 0)]}


def _broken(change) -> list[str]:
    doc = copy.deepcopy(GOOD)
    change(doc["features"])
    return check_route_graph(doc)


@pytest.mark.parametrize(("change", "problem"), [
    (lambda f: f[0]["properties"].update(metadata={"a": None}), "is not an object, string, bool, number"),
    (lambda f: f[0]["properties"].update(metadata={"a": [{"b": 1}]}), "an array may hold only"),
    (lambda f: f[0]["properties"].update(metadata={"width": 1}), "must be written as a float"),
    (lambda f: f[2]["properties"].update(cost=10), "cost must be a float > 0"),
    (lambda f: f[2]["properties"].update(cost=0.0), "cost must be a float > 0"),
    (lambda f: f[2]["properties"].pop("overridable"), "overridable must be a bool"),
    (lambda f: f[2]["properties"].update(endid=7), "endid 7 names no node"),
    (lambda f: f[3]["properties"].update(id=1), "id 1 is taken"),
    (lambda f: f[1]["properties"].update(id=70000), "node id 70000 > 65535"),
    (lambda f: f[1]["properties"].update(frame="odom"), "frame must be 'map'"),
    (lambda f: f[2]["properties"]["operations"]["open_door"].update(trigger="ENTER"), "needs a string type"),
    (lambda f: f.pop(3), "has no edge back"),
    (lambda f: f[1]["geometry"].update(type="Polygon"), "neither a node"),
    (lambda f: [f.pop(3), f.pop(2)], "the loader needs at least one of each"),
])
def test_the_checker_refuses_what_the_loader_refuses(change, problem):
    assert check_route_graph(GOOD) == []
    assert any(problem in p for p in _broken(change)), _broken(change)


def _export(smap, **kw):
    planner = SemanticPlanner(smap)
    return planner, route_graph(planner, **kw)


def _assert_agrees(planner, doc, n=50):
    rows = agreement(planner, doc, room_pairs(doc, n))
    assert rows and disagreements(rows) == []
    return rows


def test_tiny_floor(tiny_floor):
    smap, _ = import_floorplan(tiny_floor)
    planner, doc = _export(smap, name="tiny")
    assert check_route_graph(doc) == []
    nodes = {f["properties"]["id"]: f["properties"]["metadata"] for f in doc["features"]
             if f["geometry"]["type"] == "Point"}
    door = next(d for d in smap.doors.values() if d.kind == DoorKind.DOOR)
    for f in doc["features"]:
        p = f["properties"]
        if "startid" in p:  # an edge into a doorway's crossing opens the door; into an opening, nothing
            into = nodes[p["endid"]]
            assert ("operations" in p) == (into.get("kind") == "door")
            if "operations" in p:
                assert p["operations"]["open_door"] == {"type": "open_door", "trigger": "ON_ENTER",
                                                         "metadata": {"door_id": door.id}}
    # every pair of rooms, the kitchen (no portal) unreachable on both
    rows = _assert_agrees(planner, doc, n=100)
    assert len(rows) == 12 and sum(math.isinf(r["graph"]) for r in rows) == 6
    assert doc["intellimove"]["doors_left_out"] == {"closed": [], "too_narrow": []}


def test_a_closed_door_is_left_out_and_a_map_without_passages_refused(tiny_floor):
    smap, _ = import_floorplan(tiny_floor)
    door = next(d for d in smap.doors.values() if d.kind == DoorKind.DOOR)
    planner = SemanticPlanner(smap)
    planner.close_door(door.id)
    doc = route_graph(planner)
    assert check_route_graph(doc) == []
    assert doc["intellimove"]["doors_left_out"]["closed"] == [door.id]
    assert all(f["properties"].get("metadata", {}).get("door") != door.id for f in doc["features"])
    _assert_agrees(planner, doc, n=100)  # the office is now reachable from nowhere, on both
    for d in smap.doors.values():
        planner.close_door(d.id)
    with pytest.raises(MapValueError, match=r"^tiny: the route graph has 4 node\(s\) and no edge .*refuses a graph "
                                            "without edges$"):
        route_graph(planner, name="tiny")


@pytest.fixture(scope="module")
def floors():
    paths = [p for p in shared_floors() if p.name in FLOORS]
    return [import_floorplan(p)[0] for p in paths]


@needs_floors
def test_shared_floors(floors):
    assert len(floors) == len(FLOORS)
    for smap in floors:
        planner, doc = _export(smap)
        assert check_route_graph(doc) == []
        assert doc["intellimove"]["doors_left_out"]["too_narrow"] == sorted(planner.closed_by_radius)
        doors = {f["properties"]["metadata"].get("door") for f in doc["features"] if f["geometry"]["type"] == "Point"}
        assert not doors & set(planner.closed_by_radius)
        _assert_agrees(planner, doc)
    assert SemanticPlanner(floors[0]).closed_by_radius


@pytest.fixture(scope="module")
def hotel():
    return import_building(HOTEL)[0]


@needs_hotel
def test_hotel_floors_and_lifts(hotel):
    graphs, connectors = building_route_graphs(hotel)
    assert list(graphs) == ["L1.geojson", "L2.geojson", "L3.geojson"]
    for doc, floor in zip(graphs.values(), hotel.floors, strict=True):
        assert check_route_graph(doc) == []
        stops = {f["properties"]["id"]: f["properties"]["metadata"] for f in doc["features"]
                 if "connector" in f["properties"].get("metadata", {})}
        # a lift keeps its node id on every floor: its place in the building's list, plus one
        assert {i: m["connector"]["name"] for i, m in stops.items()} == {1: "Lift1", 2: "Lift2"}
        assert all(m["connector"] == {"name": m["connector"]["name"], "kind": "lift", "floors": ["L1", "L2", "L3"]}
                   and m["floor"] == floor.name for m in stops.values())
        _assert_agrees(SemanticPlanner(floor.map), doc)
    assert [c["name"] for c in connectors["connectors"]] == ["Lift1", "Lift2"]
    for k, c in enumerate(connectors["connectors"], start=1):
        assert c["node_id"] == k and [(s["floor"], s["graph"], s["node_id"]) for s in c["stops"]] == [
            (f, f"{f}.geojson", k) for f in ("L1", "L2", "L3")]


def invoke(*args):
    result = CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=True)
    if result.exception and not isinstance(result.exception, SystemExit | IntelliMoveError):
        raise result.exception
    return result


def test_cli_bundle(tiny_floor, tmp_path):
    smap, _ = import_floorplan(tiny_floor)
    save_bundle(smap, tmp_path / "tiny")
    r = invoke("export-route-graph", tmp_path / "tiny", "-o", tmp_path / "tiny.geojson")
    assert r.exit_code == 0, r.output
    assert "4 room anchors, 8 crossings of 2 doors, 0 lift/stairs stops" in r.output
    doc = load_strict(tmp_path / "tiny.geojson")
    assert check_route_graph(doc) == [] and doc["name"] == "tiny" and len(anchors(doc)) == 4
    r = invoke("export-route-graph", tmp_path / "tiny", "-o", tmp_path / "odom.geojson", "--frame", "odom")
    assert r.exit_code == 0 and check_route_graph(load_strict(tmp_path / "odom.geojson"), frame="odom") == []
    r = invoke("export-route-graph", tmp_path / "tiny", "-o", tmp_path / "tiny.txt")
    assert isinstance(r.exception, IntelliMoveError) and "must be a .geojson file" in str(r.exception)


@needs_hotel
def test_cli_building(hotel, tmp_path):
    save_building(hotel, tmp_path / "hotel")
    r = invoke("export-route-graph", tmp_path / "hotel", "-o", tmp_path / "graphs", "--frame", "map")
    assert r.exit_code == 0, r.output
    assert "2 connector(s) in connectors.json" in r.output and "L2.geojson" in r.output
    assert sorted(p.name for p in (tmp_path / "graphs").iterdir()) == [
        "L1.geojson", "L2.geojson", "L3.geojson", "connectors.json"]
    for name in ("L1", "L2", "L3"):
        assert check_route_graph(load_strict(tmp_path / "graphs" / f"{name}.geojson")) == []
    assert json.loads((tmp_path / "graphs" / "connectors.json").read_text())["building"] == hotel.name
    r = invoke("export-route-graph", tmp_path / "hotel", "-o", tmp_path / "graphs")
    assert isinstance(r.exception, IntelliMoveError) and "exists and is not empty" in str(r.exception)


@pytest.mark.parametrize(("what", "message"), [
    ("missing", "{tmp}/missing: bundle directory does not exist"),
    ("empty", "{tmp}/empty/semantic.json: missing; {tmp}/empty is not a bundle"),
])
def test_cli_bad_input_is_one_line(tmp_path, what, message):
    (tmp_path / "empty").mkdir()
    proc = subprocess.run([sys.executable, "-m", "intellimove", "export-route-graph", str(tmp_path / what), "-o",
                           str(tmp_path / "out.geojson")], capture_output=True, text=True, timeout=120)
    assert (proc.returncode, proc.stderr.strip()) == (2, "intellimove: error: " + message.format(tmp=tmp_path))
    assert not (tmp_path / "out.geojson").exists()
