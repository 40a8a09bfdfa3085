"""One owner of map edits: after any edits the map saves, loads, and plans like a fresh map."""

import numpy as np
import pytest

from conftest import two_routes_map
from intellimove.core.semantic_map import ObjectInstance
from intellimove.graph import MapEditor, build_graph, navgraph
from intellimove.io.bundle import load_bundle, save_bundle
from intellimove.pipeline import example_office_path, import_floorplan
from intellimove.planning import SemanticPlanner

GOALS = ["desk", "desk#2", "printer", "sink in kitchen", "office 2", "corridor", "lamp", "door:1"]
STARTS = [(1.5, 1.5), (9.5, 3.0), (5.5, 3.0)]


@pytest.fixture
def smap(tmp_path):
    return build_graph(two_routes_map(tmp_path))


def plans(planner):
    out = []
    for start in STARTS:
        for goal in GOALS:
            p = planner.plan(start, goal)
            out.append((p.mode, p.target, p.semantic_path, round(p.cost, 6), np.round(p.waypoints, 6).tolist()))
    return out


def edges(smap):
    return sorted((e.u, e.v, e.kind.value, e.weight) for e in smap.edges)


def test_every_edit_saves_loads_and_plans_like_a_fresh_map(smap, tmp_path):
    planner = SemanticPlanner(smap)
    planner.add_object(ObjectInstance("lamp#1", "lamp", 2.0, 3.0))  # room found from its place
    planner.move_object("desk#1", 6.0, 3.2)  # office 2 -> kitchen
    planner.remove_object("bookcase#1")
    planner.close_door(2)
    planner.open_door(2)
    planner.close_door(3)
    assert smap.objects["lamp#1"].room == 1 and smap.objects["desk#1"].room == 2
    after = plans(planner)

    save_bundle(smap, tmp_path / "edited")
    loaded = load_bundle(tmp_path / "edited")
    assert edges(loaded) == edges(smap) == edges(build_graph(loaded))
    assert plans(SemanticPlanner(loaded)) == after
    assert not loaded.doors[3].is_open and loaded.doors[2].is_open


def test_remove_object_then_save_loads(tmp_path):
    """The issue's repro: removing an object through the planner left edges naming it."""
    smap, _ = import_floorplan(example_office_path(), furnished=True)
    planner = SemanticPlanner(smap)
    gone = next(iter(smap.objects))
    planner.remove_object(gone)
    save_bundle(smap, tmp_path / "out")
    loaded = load_bundle(tmp_path / "out")
    assert gone not in loaded.objects
    assert not [e for e in loaded.edges if gone in (e.u, e.v)]


def test_editor_without_navgraph_defers_edges(smap):
    editor = MapEditor(smap)
    editor.add_object(ObjectInstance("lamp#1", "lamp", 2.0, 3.0))
    assert not [e for e in smap.edges if "object:lamp#1" in (e.u, e.v)]  # waiting for the navigation graph
    editor.complete_edges()
    assert edges(smap) == edges(build_graph(smap))


def test_the_planner_plans_on_the_graph_the_map_was_built_with(smap):
    assert SemanticPlanner(smap).navgraph is navgraph(smap)  # computed once, by build_graph


def test_listeners_hear_every_change(smap):
    heard = []
    editor = MapEditor(smap)
    editor.subscribe(lambda change: heard.append((change.kind.value, change.node)))
    editor.add_object(ObjectInstance("lamp#1", "lamp", 2.0, 3.0))
    editor.move_object("lamp#1", 3.0, 3.0)
    editor.remove_object("lamp#1")
    editor.close_door(1)
    assert heard == [("object added", "object:lamp#1"), ("object added", "object:lamp#1"),
                     ("object removed", "object:lamp#1"), ("door", "door:1")]


def test_a_map_keeps_its_navigation_graph_and_not_the_reverse(tmp_path):
    import gc
    import weakref

    smap = two_routes_map(tmp_path)  # not the fixture's: pytest keeps that one alive
    navgraph(smap)
    copy = build_graph(smap)  # the copy's graph is the map's (same layers)
    nav = weakref.ref(navgraph(copy))
    del copy
    gc.collect()
    assert navgraph(smap) is nav()  # still the map's, now of the map itself
    assert navgraph(smap).smap is smap
    probe = weakref.ref(smap)
    del smap
    gc.collect()
    assert probe() is None and nav() is None  # nothing keeps a map alive through its graph
