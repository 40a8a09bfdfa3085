import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from conftest import needs_floors, shared_floors, two_routes_map
from intellimove.core.errors import GoalNotFound, NoPathError
from intellimove.core.geodesic import region_graph
from intellimove.core.grid import COST_INSCRIBED
from intellimove.core.semantic_map import ObjectInstance, parse_node
from intellimove.graph import object_reach
from intellimove.graph.metric import polyline_length, segments_clear
from intellimove.pipeline import example_office_path, import_floorplan
from intellimove.places.rankers import FurnishingRanker
from intellimove.planning import SemanticPlanner, visiting_order
from skiptables import tables


@pytest.fixture
def planner(tmp_path):
    smap = two_routes_map(tmp_path)
    return SemanticPlanner(smap, ranker=FurnishingRanker())  # exact scores for the mechanics


def brute_cost(planner, start, nodes):
    """Optimal 8-connected cost over every walkable cell to the cheapest of ``nodes``."""
    cm = planner.navgraph.costmap
    graph = region_graph(cm.traversable & (planner.smap.room_labels > 0), cm.resolution)
    u, v, w = graph.edges
    matrix = csr_matrix((w, (u, v)), shape=(graph.n, graph.n))
    r, c = cm.world_to_cell(*start)
    dist = dijkstra(matrix, directed=False, indices=int(graph.index[r, c]))
    best = math.inf
    for node in nodes:
        t = planner.navgraph.targets[node]
        rf = planner.navgraph.fields[t.room]
        cells = rf.space.graph.cells[t.seeds] + [rf.space.window[0].start, rf.space.window[1].start]
        idx = graph.index[cells[:, 0], cells[:, 1]]
        best = min(best, float((dist[idx] + t.offsets).min()))
    return best


def assert_valid(planner, plan, start):
    wp = plan.waypoints
    assert np.allclose(wp[0], start)
    assert plan.cost == pytest.approx(polyline_length(wp))
    cm = planner.navgraph.costmap
    for a, b in itertools.pairwise(wp):
        t = np.linspace(0.0, 1.0, int(math.dist(a, b) / 0.01) + 2)[:, None]
        pts = a + t * (b - a)
        rows, cols = cm.world_to_cell(pts[:, 0], pts[:, 1])
        assert (cm.data[rows, cols] < COST_INSCRIBED).all(), "the robot's centre comes within its radius of an obstacle"
    kind, key = parse_node(plan.target)
    if kind.value == "object":
        obj = planner.smap.objects[key]
        assert math.dist(wp[-1], (obj.x, obj.y)) <= object_reach(obj.size) + 1e-9
    elif kind.value == "room":
        assert math.dist(wp[-1], planner.smap.rooms[int(key)].anchor) <= 1.5
    # the search cost is an 8-connected length: never shorter than the polyline it produced
    assert plan.objective["value"] >= plan.cost - 1e-3 or plan.objective["kind"] != "distance"


def test_targeted_plan_through_the_kitchen(planner):
    start = (1.5, 3.0)
    plan = planner.plan(start, "desk in office 2")
    assert plan.mode == "targeted" and plan.target == "object:desk#1"
    doors = {d.rooms: d.id for d in planner.smap.doors.values()}
    assert plan.semantic_path == ["room:1", f"door:{doors[(1, 2)]}", "room:2", f"door:{doors[(2, 4)]}", "room:4",
                                  "object:desk#1"]
    assert plan.room_names == ["office 1", "kitchen 1", "office 2"]
    assert plan.objective["value"] == pytest.approx(brute_cost(planner, start, ["object:desk#1"]), rel=0.02)
    assert_valid(planner, plan, start)


def test_start_named_like_a_goal(planner):
    plan = planner.plan("bookcase in office 1", "sink")
    assert plan.start_node == "object:bookcase#1"
    assert plan.semantic_path == ["object:bookcase#1", "room:1", "door:1", "room:2", "object:sink#1"]


def test_multi_target_picks_the_nearest(planner):
    start = (9.5, 1.5)  # in office 2, next to desk#1
    plan = planner.plan(start, "desk")
    assert plan.mode == "multi-target" and plan.target == "object:desk#1"
    far = planner.plan((1.5, 1.5), "desk")
    assert far.target == "object:desk#2" and far.rooms == [1]
    each = {n: planner.plan(start, parse_node(n)[1]).objective["value"] for n in ("object:desk#1", "object:desk#2")}
    assert plan.objective["value"] == pytest.approx(min(each.values()))


def test_forbid_avoid_and_time_change_the_route(planner):
    start = (1.5, 3.0)
    plain = planner.plan(start, "office 2")
    assert "room:2" in plain.semantic_path
    forbid = planner.plan(start, "office 2", costs=planner.cost_model(forbid=["kitchen"]))
    assert "room:2" not in forbid.semantic_path and "room:3" in forbid.semantic_path
    assert forbid.objective["forbid"] == [2]
    avoid = planner.plan(start, "office 2", costs=planner.cost_model(avoid=["kitchen 1"]))
    assert "room:3" in avoid.semantic_path
    timed = planner.plan(start, "office 2", costs=planner.cost_model("time"))
    assert timed.objective["unit"] == "s" and "room:3" in timed.semantic_path  # corridors are faster
    with pytest.raises(NoPathError, match="forbidden rooms"):
        planner.plan(start, "sink", costs=planner.cost_model(forbid=["kitchen"]))
    with pytest.raises(GoalNotFound):
        planner.cost_model(avoid=["attic"])


def test_closing_and_reopening_doors(planner):
    start = (1.5, 3.0)
    doors = {d.rooms: d.id for d in planner.smap.doors.values()}
    kitchen_door, corridor_door = doors[(1, 2)], doors[(3, 4)]
    planner.close_door(kitchen_door)
    plan = planner.plan(start, "office 2")
    assert f"door:{kitchen_door}" not in plan.semantic_path and "room:3" in plan.semantic_path
    planner.close_door(corridor_door)
    with pytest.raises(NoPathError, match="closed doors"):
        planner.plan(start, "office 2")
    planner.open_door(kitchen_door)
    assert planner.plan(start, "office 2").semantic_path[:3] == ["room:1", f"door:{kitchen_door}", "room:2"]
    planner.open_door(corridor_door)
    per_request = planner.plan(start, "office 2", costs=planner.cost_model(closed_doors=[kitchen_door]))
    assert "room:3" in per_request.semantic_path and planner.smap.doors[kitchen_door].is_open


def test_moving_adding_and_removing_objects(planner):
    start = (1.5, 3.0)
    assert planner.plan(start, "sink").rooms == [1, 2]
    planner.move_object("sink#1", 2.5, 0.8)
    moved = planner.plan(start, "sink")
    assert moved.rooms == [1] and planner.smap.objects["sink#1"].room == 1
    planner.remove_object("sink#1")
    plan = planner.plan(start, "sink")  # gone from the map: now a discovery
    assert plan.mode == "discovery"
    planner.add_object(ObjectInstance("plant#1", "plant", 6.0, 1.0))
    assert planner.smap.objects["plant#1"].room == 3
    assert planner.plan(start, "plant").target == "object:plant#1"


def test_many_object_updates_plan_like_a_fresh_planner(planner):
    """The planner patches its target tables in place; after many moves (enough to compact
    them) its plans must equal those of a planner built from scratch on the same map."""
    rng = np.random.default_rng(3)
    planner.plan((1.5, 3.0), "desk")  # build the tables before updating
    for _ in range(150):
        planner.move_object("desk#2", float(rng.uniform(0.5, 3.0)), float(rng.uniform(0.5, 3.0)))
        planner.move_object("desk#1", float(rng.uniform(7.5, 10.5)), float(rng.uniform(0.5, 3.0)))
    fresh = SemanticPlanner(planner.smap.with_objects(list(planner.smap.objects.values())))
    for start in [(1.5, 3.0), (10.0, 3.0), (5.5, 0.8)]:
        for goal in ["desk", "desk#1", "object:desk#2", "sink"]:
            a, b = planner.plan(start, goal), fresh.plan(start, goal)
            assert a.target == b.target and a.cost == pytest.approx(b.cost, abs=1e-9)


def test_discovery_ranks_rooms_and_plans_to_the_best(planner):
    plan = planner.plan((1.5, 3.0), "find a refrigerator")
    assert plan.mode == "discovery" and plan.target == "room:2"
    assert plan.ranked_rooms[0].name == "kitchen 1" and plan.ranked_rooms[0].score == 1.0
    assert plan.visiting_order == [2]
    plan = planner.plan((1.5, 3.0), "monitor")
    assert plan.mode == "discovery" and {r.category for r in plan.ranked_rooms[:2]} == {"office"}
    assert plan.visiting_order[0] == 1  # the office the robot is in comes first
    assert sorted(plan.visiting_order) == [1, 4]


def test_visiting_order_trades_probability_against_travel():
    inf = math.inf
    between = np.array([[0, 1, 9, 2], [1, 0, 9, 2], [9, 9, 0, inf], [2, 2, inf, 0]], float)
    # from the start: room 7 is likely but far (0.5 / 21), room 3 less likely but near (0.3 / 2);
    # from room 3, 5 (0.1 / 2) beats 7 (0.5 / 10); 9 is unreachable from the start and scores 0
    order = visiting_order([3, 5, 7, 9], np.array([0.3, 0.1, 0.5, 0.0]), np.array([1.0, 4.0, 20.0, inf]), between,
                           offset=1.0)
    assert order == [3, 5, 7]
    # the default offset (20 m) follows the ranking more: from room 3, 7 (0.5 / 29) beats 5 (0.1 / 21)
    assert visiting_order([3, 5, 7, 9], np.array([0.3, 0.1, 0.5, 0.0]), np.array([1.0, 4.0, 20.0, inf]),
                          between) == [3, 7, 5]
    # a tie goes to the lower id; a room unreachable from where the robot is ends the tour
    assert visiting_order([4, 2], np.array([0.5, 0.5]), np.array([1.0, 1.0]), np.array([[0, inf], [inf, 0]])) == [2]


def test_plan_is_json_serialisable(planner):
    plan = planner.plan((1.5, 3.0), "microwave")
    doc = json.loads(json.dumps(plan.to_json()))
    assert doc["mode"] == "discovery" and doc["ranked_rooms"][0]["name"] == "kitchen 1"
    assert doc["waypoints"][0] == [1.5, 3.0] and doc["objective"]["unit"] == "m"


def test_trace_skips_go_back_along_the_field_and_their_chords_stay_walkable(planner):
    """Every skip link leads up to 16 moves back along its field's predecessors, and the
    straight chord to it touches only walkable cells; the open offices get 16-move skips."""
    cm, longest = planner.navgraph.costmap, 0
    for rf in planner.navgraph.fields.values():
        cells = (rf.space.graph.cells + [rf.space.window[0].start, rf.space.window[1].start]).astype(float)
        for pred, jump in zip(*tables(rf), strict=True):
            nodes = np.flatnonzero((jump >= 0) & (jump != pred))
            cur, moves, todo = nodes.copy(), np.zeros(len(nodes), int), np.ones(len(nodes), bool)
            for k in range(1, 17):
                cur[todo] = pred[cur[todo]]
                moves[todo] = k
                todo &= cur != jump[nodes]
            assert not todo.any() and (cur >= 0).all()
            longest = max(longest, int(moves.max(initial=0)))
            assert segments_clear(cm.data, cells[nodes], cells[jump[nodes]]).all()
    assert longest == 16


def test_bad_starts_and_unreachable_goals(planner):
    with pytest.raises(NoPathError, match="outside the map"):
        planner.plan((-50.0, 0.0), "desk")
    with pytest.raises(NoPathError, match="not on free space"):
        planner.plan((-0.3, 1.0), "desk")  # outside the building, 0.55 m from walkable cells
    with pytest.raises(GoalNotFound, match="stapler"):
        planner.plan((1.5, 3.0), "stapler")
    with pytest.raises(NoPathError, match="not a finite"):
        planner.plan((float("nan"), 1.0), "desk")


# --- property tests on the bundled example office ---------------------------------------------
@pytest.fixture(scope="module")
def office():
    smap, _ = import_floorplan(example_office_path(), furnished=True, seed=0)
    planner = SemanticPlanner(smap)
    free = np.argwhere(planner.navgraph.costmap.traversable & (smap.room_labels > 0))
    labels = sorted({o.label for o in smap.objects.values()})
    return planner, free, labels


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 10**9), st.integers(0, 10**9), st.sampled_from(["label", "room", "category"]))
def test_plans_on_a_real_floor_are_valid_and_optimal_enough(office, i, j, kind):
    planner, free, labels = office
    smap = planner.smap
    r, c = free[i % len(free)]
    start = tuple(float(v) for v in smap.grid.cell_to_world(r, c))
    if kind == "label":
        goal = labels[j % len(labels)]
    elif kind == "room":
        goal = list(smap.rooms.values())[j % len(smap.rooms)].name
    else:
        goal = sorted({r.category for r in smap.rooms.values()})[j % 10]
    try:
        plan = planner.plan(start, goal)
    except NoPathError:
        assert math.isinf(brute_cost(planner, start, [n for n in planner.resolve(goal).nodes
                                                      if n in planner.navgraph.targets]))
        return
    assert_valid(planner, plan, start)
    # multi-target picks the true nearest: no candidate is cheaper by brute force
    nodes = [n for n in plan.goal.nodes if n in planner.navgraph.targets]
    best = brute_cost(planner, start, nodes)
    # straight approaches count octile metres, a hair under the grid path they stand for
    assert best * 0.995 - 0.05 <= plan.objective["value"] <= best * 1.08 + 0.2


def test_doorways_are_crossed_beside_the_jambs_and_plans_are_near_optimal(office):
    planner, free, labels = office
    data = planner.navgraph
    for door in planner.smap.doors.values():
        points = [p.point for p in data.portals if p.door == door.id]
        if door.id in data.closed_by_radius:
            assert not points
        elif door.width > 0.75:
            # both ends of the walkable stretch: a path rounding a jamb need not detour via the centre
            assert len(points) >= 2
            assert all(math.dist(p, door.center) <= door.width / 2 for p in points)
    rng = np.random.default_rng(0)
    for r, c in free[rng.choice(len(free), 12, replace=False)]:
        start = tuple(float(v) for v in planner.smap.grid.cell_to_world(r, c))
        for goal in (labels[int(rng.integers(len(labels)))], "office 3"):
            plan = planner.plan(start, goal)
            assert_valid(planner, plan, start)
            best = brute_cost(planner, start, [n for n in plan.goal.nodes if n in data.targets])
            assert best * 0.995 - 0.05 <= plan.objective["value"] <= best * 1.02 + 0.02


@needs_floors
def test_every_door_crossing_point_is_walkable():
    """A doorway's centre can lie on a cell within the robot radius of its jamb (on
    school__Vipiteno2 one did, and paths stepped onto it): crossing points are walkable cells."""
    floor = next(p for p in shared_floors() if "Vipiteno2" in p.name)
    smap, _ = import_floorplan(floor)
    planner = SemanticPlanner(smap)
    cm = planner.navgraph.costmap
    points = np.array([p.point for p in planner.navgraph.portals])
    rows, cols = cm.world_to_cell(points[:, 0], points[:, 1])
    assert (cm.data[rows, cols] < COST_INSCRIBED).all()
