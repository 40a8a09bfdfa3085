"""What the navigation graph keeps per cell, and what it makes on demand (issue 28): compact
steps walk the same paths as the predecessor and skip tables, targets and the semantic graph's
fields made when asked for equal those computed whole, caches stay within their byte budgets."""

import dataclasses

import numpy as np
import pytest

from conftest import two_routes_map
from intellimove.core.geodesic import distance_fields, region_graph, steps_of, trace_steps
from intellimove.graph import build_graph, navgraph
from intellimove.graph.cache import ByteCache
from intellimove.graph.edges import semantic_edges
from intellimove.graph.navgraph import edge_layer
from intellimove.graph.spaces import reachable_cells
from intellimove.places.rankers import FurnishingRanker
from intellimove.planning import SemanticPlanner
from skiptables import preds_of, skip_links, tables, trace


@pytest.fixture
def smap(tmp_path):
    return two_routes_map(tmp_path)


def test_byte_cache_keeps_within_its_budget_and_evicts_the_least_recent():
    cache: ByteCache[np.ndarray] = ByteCache(1000)
    for k in range(5):
        cache.put(k, np.zeros(300, np.uint8))
    assert cache.nbytes <= 1000 and len(cache) == 3 and 0 not in cache and 4 in cache
    assert cache.get(2) is not None  # now the most recent: 3 goes next
    cache.put(9, np.zeros(300, np.uint8))
    assert 3 not in cache and 2 in cache
    big = np.zeros(2000, np.uint8)
    assert cache.put("big", big) is big and "big" not in cache  # larger than the budget: not kept
    made = []
    cache.get_or_make("m", lambda: made.append(1) or np.zeros(10))
    cache.get_or_make("m", lambda: made.append(1) or np.zeros(10))
    assert made == [1]
    report = cache.report()
    assert report["bytes"] == cache.nbytes and report["entries"] == len(cache) and report["max_bytes"] == 1000


def test_steps_round_trip_and_fall_back_to_int32_when_wide():
    rng = np.random.default_rng(0)
    mask = rng.random((40, 50)) > 0.3
    graph = region_graph(mask, 0.05)
    nodes = rng.choice(graph.n, 3, replace=False)
    _, pred = distance_fields(graph, [(np.array([n]), np.zeros(1)) for n in nodes], return_predecessors=True)
    step = steps_of(pred)
    assert step.dtype == np.int16
    assert (preds_of(step) == np.maximum(pred, -1)).all()
    wide = np.array([[-1, 0, 40000]], np.int32)
    assert steps_of(wide).dtype == np.int32 and (preds_of(steps_of(wide)) == wide).all()


def test_traces_on_steps_keep_the_nodes_of_traces_on_skip_tables(smap):
    """trace_steps with the skip classes keeps exactly the nodes trace keeps with the
    skip_table links, with and without an early stop."""
    nav = navgraph(smap)
    checked = 0
    for rf in nav.fields.values():
        pred, jump = tables(rf)
        for row in range(len(rf.kinds)):
            for node in range(0, rf.space.graph.n, 7):
                want = trace(pred[row], node, jump=jump[row])
                assert trace_steps(rf.step[row], node, open_=rf.open) == want
                assert trace_steps(rf.step[row], node) == trace(pred[row], node)
                stop = (lambda n, w=want: n == w[len(w) // 2])  # noqa: E731
                assert (trace_steps(rf.step[row], node, open_=rf.open, stop=stop, first=2)
                        == trace(pred[row], node, jump=jump[row], stop=stop, first=2))
                checked += 1
    assert checked > 1000
    assert (skip_links(pred, 1) == pred).all()


def test_targets_compute_offsets_and_points_as_the_seeds_were_measured(smap):
    nav = navgraph(smap)
    for t in nav.targets.values():
        obj = smap.objects.get(t.node.removeprefix("object:"))
        if obj is None:
            continue
        rf = nav.fields[t.room]
        seeds, offsets = rf.space.seeds(nav.costmap, smap.room_labels, obj.x, obj.y,
                                        max(obj.size[0], obj.size[1]) / 2.0 + 1.0)
        assert t.seeds.dtype == np.int32 and (t.seeds == seeds).all()
        assert np.array_equal(t.offsets, offsets)  # bit for bit: recomputed the same way
        rows, cols, _ = reachable_cells(nav.costmap, smap.room_labels, (obj.x, obj.y),
                                        max(obj.size[0], obj.size[1]) / 2.0 + 1.0, (t.room,))
        x, y = nav.costmap.cell_to_world(rows, cols)
        assert np.array_equal(np.sort(t.points, axis=0), np.sort(np.stack([x, y], axis=1), axis=0))
        assert np.array_equal(t.sample_points, t.points[t.sample])
        assert np.array_equal(t.sample_offsets, t.offsets[t.sample])
        assert t.approach == int(t.seeds[int(np.argmin(t.offsets))])


def test_semantic_graph_fields_are_made_on_demand_and_bounded(smap):
    nav = navgraph(smap)
    assert nav.memory()["edge field cache"] == 0  # none made with the planner's fields
    for src in nav.edge_sources.values():
        live = src.live()
        want = distance_fields(src.space.graph, [s for _, s in live])
        assert np.array_equal(src.dist(), want)
        assert src.dist() is src.dist()  # kept in the cache
    assert 0 < nav.memory()["edge field cache"] <= next(iter(nav.edge_sources.values())).cache.max_bytes


def test_edges_without_the_planners_fields_equal_those_read_off_the_navigation_graph(smap):
    layer_edges, layer_warnings = semantic_edges(edge_layer(smap))
    copy = dataclasses.replace(smap)  # a map of its own: the navigation graph is built afresh
    nav_edges, nav_warnings = semantic_edges(navgraph(copy))
    key = lambda e: (e.u, e.v)  # noqa: E731
    assert sorted(layer_edges, key=key) == sorted(nav_edges, key=key) and layer_warnings == nav_warnings
    assert sorted(build_graph(smap).edges, key=key) == sorted(layer_edges, key=key)


def test_the_planner_reports_what_it_holds_and_bounds_its_routing_cache(smap):
    planner = SemanticPlanner(smap, ranker=FurnishingRanker())
    held = planner.navgraph.memory()
    assert held["field distances"] > 0 and held["field steps"] > 0 and held["routing cache"] > 0
    cache = planner.navgraph._routing
    for factor in range(2, 40):  # many cost models: the cache keeps within its budget
        planner.plan((1.5, 3.0), "desk", costs=planner.cost_model("distance", avoid=[1]) if factor % 2 else
                     planner.cost_model("time", speeds={"room": 0.1 * factor}))
        assert cache.nbytes <= cache.max_bytes
    rf = next(iter(planner.navgraph.fields.values()))
    assert rf.dist.dtype == np.float32 and rf.step.dtype == np.int16 and rf.open.dtype == np.uint8


def test_a_build_in_worker_processes_gives_the_graph_of_a_build_in_the_process(smap, monkeypatch):
    from intellimove.graph import parallel
    from intellimove.graph.navgraph import build_navgraph, build_navgraphs

    monkeypatch.setattr(parallel, "MIN_PARALLEL_WORK", 0)
    serial = build_navgraph(smap, workers=1)
    par = build_navgraph(smap, workers=2)
    assert parallel.can_fork()  # the test runs no other thread: the workers really were forked
    assert serial.fields.keys() == par.fields.keys() and serial.hops == par.hops
    for rid, rf in serial.fields.items():
        assert np.array_equal(rf.dist, par.fields[rid].dist) and np.array_equal(rf.step, par.fields[rid].step)
        assert rf.kinds == par.fields[rid].kinds and rf.portal_rows == par.fields[rid].portal_rows
    maps = [dataclasses.replace(smap) for _ in range(2)]
    navs = build_navgraphs(maps, workers=2)
    assert [n.smap for n in navs] == maps and all(navgraph(m) is n for m, n in zip(maps, navs, strict=True))
    for nav in navs:
        assert nav.hops == serial.hops and nav._hop_paths  # the default model's portal paths came back too
        for rid, rf in serial.fields.items():
            assert np.array_equal(rf.dist, nav.fields[rid].dist)
    planner = SemanticPlanner(maps[0], ranker=FurnishingRanker())
    assert planner.navgraph is navs[0]
    fresh = SemanticPlanner(dataclasses.replace(smap), ranker=FurnishingRanker())
    a, b = planner.plan((1.5, 3.0), "desk"), fresh.plan((1.5, 3.0), "desk")
    assert a.semantic_path == b.semantic_path and np.array_equal(a.waypoints, b.waypoints)


def test_fields_within_a_budget_are_made_again_on_demand_and_plan_the_same(smap):
    free = SemanticPlanner(dataclasses.replace(smap), ranker=FurnishingRanker())
    sizes = [rf.dist.nbytes + rf.step.nbytes for rf in free.navgraph.fields.values()]
    budget = max(sizes) + min(sizes)  # the largest room's fields and little more
    tight = SemanticPlanner(dataclasses.replace(smap), ranker=FurnishingRanker(), field_bytes=budget)
    store = next(iter(tight.navgraph.fields.values())).store
    assert store is not None and store.cache.nbytes <= budget
    assert tight.navgraph.memory()["field distances"] == 0  # all of them in the store
    rng = np.random.default_rng(1)
    cm = free.navgraph.costmap
    cells = np.argwhere(cm.traversable & (smap.room_labels > 0))
    for r, c in cells[rng.choice(len(cells), 25, replace=False)]:
        start = tuple(float(v) for v in cm.cell_to_world(r, c))
        for goal in ("desk", "room:2", "kitchen"):
            a, b = free.plan(start, goal), tight.plan(start, goal)
            assert (a.mode, a.target, a.semantic_path, a.cost) == (b.mode, b.target, b.semantic_path, b.cost)
            assert np.array_equal(a.waypoints, b.waypoints)
    assert store.remade > 0 and store.cache.nbytes <= budget
    for rid, rf in free.navgraph.fields.items():
        assert np.array_equal(rf.dist, tight.navgraph.fields[rid].dist)

