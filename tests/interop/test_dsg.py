"""Spark-DSG scene graphs in and out: the shared Hydra graph, tiny hand-made graphs, bad input."""

import json

import pytest

from conftest import SHARED_DATA
from intellimove.core.errors import MapFormatError
from intellimove.exporters.dsg import map_to_dsg
from intellimove.importers.dsg import dsg_to_map
from intellimove.io.dsg import node_symbol, parse_dsg_json, read_dsg, symbol_value, write_dsg_json
from intellimove.pipeline import import_dsg, import_house
from intellimove.planning import SemanticPlanner

GRAPHS = SHARED_DATA / "scene_graphs"
APARTMENT = GRAPHS / "apartment_dsg.json"
HOUSE = GRAPHS / "example_mp3d_scene.house"
needs_apartment = pytest.mark.skipif(not APARTMENT.is_file(), reason=f"shared scene graph not found at {APARTMENT}")
needs_house = pytest.mark.skipif(not HOUSE.is_file(), reason=f"shared Matterport house not found at {HOUSE}")


def test_node_symbols():
    assert node_symbol(symbol_value("O", 12)) == "O(12)"
    assert node_symbol(8070450532247928838) == "p(6)"
    assert node_symbol(7) == "7"


@pytest.fixture(scope="module")
def apartment():
    return import_dsg(APARTMENT)


@needs_apartment
def test_apartment_counts_and_metric_layer(apartment):
    smap, report = apartment
    assert (len(smap.rooms), len(smap.doors), len(smap.objects)) == (1, 0, 7)
    assert report.places_total == 185 and report.places_used == 69
    assert report.floor_z == pytest.approx(0.95, abs=0.01) and report.slice_z == pytest.approx(1.45, abs=0.01)
    assert report.disconnected_edges == 0 and report.rooms_from == "graph"
    assert 35 < smap.summary()["grid"]["free_area_m2"] < 50
    assert smap.rooms[1].source_id == "R(0)"
    # no label space in the file: the documented fall-back, with a warning naming the nodes
    assert sorted({o.label for o in smap.objects.values()}) == ["label 11", "label 16", "label 5"]
    assert any("O(24), O(33): semantic_label 16 is not in the graph's label space" in w for w in smap.warnings)
    assert all(o.room == 1 for o in smap.objects.values())


@needs_apartment
def test_plan_on_the_apartment(apartment):
    smap, _ = apartment
    plan = SemanticPlanner(smap).plan(smap.rooms[1].anchor, "label 16")
    assert plan.mode == "multi-target" and plan.target.startswith("object:label_16#")
    assert [r for r in plan.to_json()["rooms"]] == [{"id": 1, "name": smap.rooms[1].name}]
    assert plan.cost > 0


@needs_apartment
def test_labels_table_names_objects():
    smap, _ = import_dsg(APARTMENT, labels={5: "chair", 11: "lamp", 16: "table"}, categorize=False)
    assert sorted(o.label for o in smap.objects.values()) == ["chair"] * 3 + ["lamp"] * 2 + ["table"] * 2
    assert not any("label space" in w for w in smap.warnings)


@needs_apartment
def test_round_trip_keeps_the_layers(apartment, tmp_path):
    smap, _ = apartment
    path = write_dsg_json(map_to_dsg(smap), tmp_path / "apt.json")
    again, report = import_dsg(path)
    assert (len(again.rooms), len(again.doors), len(again.objects)) == (1, 0, 7)
    assert again.rooms[1].category == smap.rooms[1].category and report.floor_z == 0.0
    assert sorted(o.label for o in again.objects.values()) == sorted(o.label for o in smap.objects.values())


@needs_house
def test_house_round_trip_through_json(tmp_path):
    smap, _ = import_house(HOUSE)
    doc = map_to_dsg(smap)
    again, report = import_dsg(write_dsg_json(doc, tmp_path / "house.json"))
    assert (len(again.rooms), len(again.doors), len(again.objects)) == (10, 9, 120)
    assert [r.name for r in again.rooms.values()] == [r.name for r in smap.rooms.values()]
    assert report.disconnected_edges == 0
    fields = {o.id: (o.label, o.source, o.confidence, o.room is not None) for o in smap.objects.values()}
    assert {o.id: (o.label, o.source, o.confidence, o.room is not None) for o in again.objects.values()} == fields
    assert {o.source for o in again.objects.values()} == {"annotated"} and "television#1" in again.objects
    plan = SemanticPlanner(again).plan("bed", "oven")
    assert plan.to_json()["rooms"][0]["name"] == "bedroom 1"
    assert plan.to_json()["rooms"][-1]["name"] == "kitchen 1"


@needs_house
def test_spark_dsg_reads_the_export_with_the_same_counts(tmp_path):
    dsg = pytest.importorskip("spark_dsg", reason="spark_dsg not installed (pip install 'intellimove[dsg]')")
    smap, _ = import_house(HOUSE)
    doc = map_to_dsg(smap)
    path = write_dsg_json(doc, tmp_path / "house.json")
    graph = dsg.DynamicSceneGraph.load(str(path))
    per_layer = {}
    for n in doc["nodes"]:
        per_layer[n["layer"]] = per_layer.get(n["layer"], 0) + 1
    assert graph.num_nodes() == len(doc["nodes"]) and graph.num_edges() == len(doc["edges"])
    assert {layer.id: layer.num_nodes() for layer in graph.layers if layer.num_nodes()} == per_layer
    assert per_layer[4] == 10 and per_layer[2] == 120
    assert sum(graph.get_node(n["id"]).attributes.name.startswith("door:") for n in doc["nodes"]) == 9
    # spark_dsg's own save, read back by ours (binary too)
    graph.save(str(tmp_path / "again.json"), include_mesh=False)
    graph.save(str(tmp_path / "again.sparkdsg"), include_mesh=False)
    graph.save(str(tmp_path / "again.bson"), include_mesh=False)
    for name in ("again.json", "again.sparkdsg", "again.bson"):
        again, _ = import_dsg(tmp_path / name)
        assert (len(again.rooms), len(again.doors), len(again.objects)) == (10, 9, 120), name


# --- tiny hand-made graphs ------------------------------------------------------------
def place(i, x, y, d=0.6, z=0.5):
    return {"id": symbol_value("p", i), "layer": 3,
            "attributes": {"type": "PlaceNodeAttributes", "position": [x, y, z], "distance": d}}


def room(i, label=0):
    return {"id": symbol_value("R", i), "layer": 4,
            "attributes": {"type": "RoomNodeAttributes", "position": [0, 0, 0], "semantic_label": label,
                           "name": f"R({i})"}}


def obj(i, x, y, label, **extra):
    attrs = {"type": "ObjectNodeAttributes", "position": [x, y, 0.5], "semantic_label": label, "name": f"O({i})"}
    attrs.update(extra)
    return {"id": symbol_value("O", i), "layer": 2, "attributes": attrs}


def edge(a, b):
    return {"source": a["id"], "target": b["id"], "info": {"weight": 1.0}}


def two_rooms(with_rooms=True):
    """Two rooms of places in a row, 0.5 m apart, joined by one edge at x = 2.25."""
    ps = [place(k, 0.5 * k, 0.0) for k in range(10)]
    nodes, edges = list(ps), [edge(ps[k], ps[k + 1]) for k in range(9)]
    if with_rooms:
        rooms = [room(0, 1), room(1, 2)]
        nodes += rooms
        edges += [edge(rooms[0 if k < 5 else 1], p) for k, p in enumerate(ps)]
    cup, bed = obj(1, 0.5, 0.3, 7), obj(2, 4.0, 0.2, 9)
    nodes += [cup, bed]
    edges += [edge(ps[1], cup), edge(ps[8], bed)]
    return {"nodes": nodes, "edges": edges, "metadata": {"labelspaces": {
        "_l2p0": [[7, "coffee_mug"]], "_l4p0": [[1, "kitchen"], [2, "bedroom"]]}}}


def test_two_rooms_give_one_door_and_named_objects():
    result = dsg_to_map(parse_dsg_json(two_rooms(), "two.json"))
    smap = result.map
    assert [(r.name, r.category) for r in smap.rooms.values()] == [("kitchen 1", "kitchen"), ("bedroom 1", "bedroom")]
    (door,) = smap.doors.values()
    assert door.rooms == (1, 2) and door.center[0] == pytest.approx(2.25, abs=0.05)
    assert door.width == pytest.approx(2 * (0.6**2 - 0.1**2) ** 0.5, abs=1e-3)   # the disk cut at 0.4 m
    labels = {o.label: o.room for o in smap.objects.values()}
    assert labels == {"coffee mug": 1, "label 9": 2}          # 9 is not in the label space
    assert any("O(2): semantic_label 9 is not in the graph's label space" in w for w in smap.warnings)
    assert result.report.floor_z == pytest.approx(-0.1) and result.report.disconnected_edges == 0


def test_no_rooms_falls_back_to_segmentation(tmp_path):
    result = dsg_to_map(parse_dsg_json(two_rooms(with_rooms=False), "bare.json"))
    assert result.report.rooms_from == "segmentation" and len(result.map.rooms) >= 1
    assert any("no room node holds a place" in w for w in result.warnings)
    path = write_dsg_json(two_rooms(with_rooms=False), tmp_path / "bare.json")
    smap, _ = import_dsg(path)      # build_graph keeps the warning (it drops only its own "graph: ")
    assert "rooms: no room node holds a place on the floor slice; rooms were segmented from the metric layer " \
           "(constriction)" in smap.warnings


def test_object_without_position_uses_its_box_or_fails():
    doc = two_rooms()
    doc["nodes"][-1]["attributes"].pop("position")
    doc["nodes"][-1]["attributes"]["bounding_box"] = {"type": "AABB", "min": [3.5, 0.0, 0.0], "max": [4.5, 0.4, 1.0]}
    smap = dsg_to_map(parse_dsg_json(doc, "g.json")).map
    assert smap.objects["label_9#1"].x == pytest.approx(4.0) and smap.objects["label_9#1"].size == (1.0, 0.4, 1.0)
    doc["nodes"][-1]["attributes"].pop("bounding_box")
    with pytest.raises(MapFormatError, match=r"g.json: nodes\[13\] \(object O\(2\)\): no position"):
        dsg_to_map(parse_dsg_json(doc, "g.json"))


def test_bad_graphs_name_the_fault(tmp_path):
    doc = two_rooms()
    doc["nodes"].append(dict(doc["nodes"][0]))
    with pytest.raises(MapFormatError,
                       match=r"nodes\[14\]: id 8070450532247928832 \(p\(0\)\) collides with nodes\[0\]"):
        parse_dsg_json(doc, "g.json")
    doc = two_rooms()
    doc["edges"].append({"source": symbol_value("p", 99), "target": doc["nodes"][0]["id"]})
    with pytest.raises(MapFormatError, match=r"edges\[21\].source: 8070450532247928931 \(p\(99\)\) names no node"):
        parse_dsg_json(doc, "g.json")
    doc = two_rooms()
    doc["nodes"] = [n for n in doc["nodes"] if n["layer"] != 3]
    doc["edges"] = []
    with pytest.raises(MapFormatError, match="the graph has no places"):
        dsg_to_map(parse_dsg_json(doc, "g.json"))
    doc = two_rooms()
    doc["nodes"][3]["attributes"]["distance"] = None
    with pytest.raises(MapFormatError, match=r"place p\(3\)\): attributes.distance: expected a finite number"):
        dsg_to_map(parse_dsg_json(doc, "g.json"))
    with pytest.raises(MapFormatError, match="no place reaches the plane"):
        dsg_to_map(parse_dsg_json(two_rooms(), "g.json"), floor_z=5.0)
    path = tmp_path / "cut.json"
    path.write_text(json.dumps(two_rooms())[:500])
    with pytest.raises(MapFormatError, match=r"cut.json: not valid JSON \(truncated file\?\)"):
        read_dsg(path)
    path.write_text('{"nodes": 3, "edges": []}')
    with pytest.raises(MapFormatError, match="'nodes': expected a list; not a Spark-DSG scene graph"):
        read_dsg(path)
    with pytest.raises(MapFormatError, match="scene graph file does not exist"):
        read_dsg(tmp_path / "none.json")


def test_binary_graphs_without_the_extra_say_which_to_install(tmp_path, monkeypatch):
    import sys

    from intellimove.core.errors import MissingExtraError

    monkeypatch.setitem(sys.modules, "spark_dsg", None)    # import spark_dsg now raises ImportError
    (tmp_path / "g.sparkdsg").write_bytes(b"\x00")
    with pytest.raises(MissingExtraError, match=r"needs the 'dsg' extra: pip install 'intellimove\[dsg\]'"):
        read_dsg(tmp_path / "g.sparkdsg")


def test_an_outlier_place_is_refused_before_the_grid_is_allocated():
    doc = two_rooms()
    doc["nodes"][3]["attributes"]["position"] = [1e7, 0.0, 0.5]
    with pytest.raises(MapFormatError, match=r"g.json: the places span 1e\+07 m x 2.183 m "
                       r"\(200000044 x 44 cells at 0.05 m\): more than 25,000,000 cells; the place furthest out is "
                       r"nodes\[3\] \(place p\(3\)\) at "
                       r"x = 1e\+07 m, y = 0 m with distance 0.6 m; check that place or --resolution"):
        dsg_to_map(parse_dsg_json(doc, "g.json"))
    doc = two_rooms()
    doc["nodes"][5]["attributes"]["distance"] = 1e9
    with pytest.raises(MapFormatError,
                       match=r"the place furthest out is nodes\[5\] \(place p\(5\)\) .* distance 1e\+09 m"):
        dsg_to_map(parse_dsg_json(doc, "g.json"))
    with pytest.raises(MapFormatError, match=r"more than 25,000,000 cells"):
        dsg_to_map(parse_dsg_json(two_rooms(), "g.json"), resolution=0.0005)


def test_object_metadata_survives_and_booleans_are_not_label_ids():
    doc = two_rooms()
    cup, bed = doc["nodes"][-2:]
    cup["attributes"]["metadata"] = {"intellimove": {"id": "mug-7", "source": "annotated", "confidence": 0.4}}
    bed["attributes"]["semantic_label"] = True             # isinstance(True, int): not label 1
    doc["nodes"][10]["attributes"]["semantic_label"] = True  # room R(0)
    doc["metadata"]["labelspaces"]["_l2p0"].append([1, "tv"])
    smap = dsg_to_map(parse_dsg_json(doc, "g.json")).map
    mug = smap.objects["mug-7"]
    assert (mug.label, mug.source, mug.confidence) == ("coffee mug", "annotated", 0.4)
    assert smap.objects["object#1"].source == "detected"
    assert "objects O(2): no integer semantic_label and no name; labelled 'object'" in smap.warnings
    assert smap.rooms[1].label == "" and smap.rooms[2].label == "bedroom"


def test_ids_follow_the_canonical_label():
    doc = two_rooms()
    doc["metadata"]["labelspaces"]["_l2p0"] = [[7, "tv"], [9, "couch"]]
    smap = dsg_to_map(parse_dsg_json(doc, "g.json")).map
    assert sorted((o.id, o.label) for o in smap.objects.values()) == [("sofa#1", "sofa"),
                                                                       ("television#1", "television")]
