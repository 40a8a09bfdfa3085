import heapq
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intellimove.core.geodesic import distance_fields, region_graph
from intellimove.core.grid import OccupancyGrid, inflate
from intellimove.core.semantic_map import Door, ObjectInstance, Room, SemanticMap
from intellimove.graph import build_graph, door_reach, object_reach


def brute_geodesic(mask, sources, res):
    """Plain Dijkstra over 8-neighbours (no corner cutting) from {cell: start distance}."""
    h, w = mask.shape
    dist = np.full(mask.shape, np.inf)
    heap = []
    for (r, c), d0 in sources.items():
        if d0 < dist[r, c]:
            dist[r, c] = d0
            heapq.heappush(heap, (d0, r, c))
    while heap:
        d, r, c = heapq.heappop(heap)
        if d > dist[r, c]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr or dc) and 0 <= rr < h and 0 <= cc < w and mask[rr, cc]:
                    if dr and dc and not (mask[r, cc] and mask[rr, c]):
                        continue
                    nd = d + res * (math.sqrt(2) if dr and dc else 1.0)
                    if nd < dist[rr, cc] - 1e-12:
                        dist[rr, cc] = nd
                        heapq.heappush(heap, (nd, rr, cc))
    return dist


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.2, 0.8))
def test_distance_fields_equal_brute_force(seed, density):
    rng = np.random.default_rng(seed)
    mask = rng.random((14, 19)) > density * 0.5
    graph = region_graph(mask, 0.05)
    if graph.n == 0:
        return
    picks = rng.choice(graph.n, size=min(3, graph.n), replace=False)
    offsets = rng.random(len(picks))
    field = distance_fields(graph, [(picks, offsets)])[0]
    sources = {tuple(graph.cells[p]): o for p, o in zip(picks, offsets, strict=True)}
    expected = brute_geodesic(mask, sources, 0.05)
    got = np.full(mask.shape, np.inf)
    got[graph.cells[:, 0], graph.cells[:, 1]] = field
    finite = np.isfinite(expected)
    assert np.array_equal(finite, np.isfinite(got))
    assert np.allclose(got[finite], expected[finite], atol=1e-6)


def small_map():
    """Two rooms (0.1 m cells): a 6 x 4 m room with an inner wall, and a 3 x 4 m room."""
    res = 0.1
    data = np.zeros((42, 92), np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    data[:, 61] = 100          # wall between the rooms
    data[18:24, 61] = 0        # 0.6 m door in it
    data[12:42, 30] = 100      # inner wall of room 1, open 1.1 m at the top
    labels = np.zeros(data.shape, np.uint16)
    labels[:, :61] = 1
    labels[:, 61:] = 2
    labels[:, 61][data[:, 61] == 100] = 1
    grid = OccupancyGrid(data, res)
    rooms = [Room(1, "office 1", "office", (1.0, 1.0), 24.0), Room(2, "kitchen 1", "kitchen", (7.5, 2.0), 12.0)]
    door = Door(1, (1, 2), grid_point(grid, 20.5, 61), 0.6, math.pi / 2)
    obj = ObjectInstance("desk#1", "desk", 4.0, 0.8, size=(1.0, 0.5, 0.7), room=1)
    return SemanticMap(grid, labels, rooms, [door], [obj], robot_radius=0.1)


def grid_point(grid, row, col):
    x, y = grid.cell_to_world(row, col)
    return (float(x), float(y))


def test_graph_weights_equal_brute_force_geodesics():
    smap = build_graph(small_map())
    costmap = inflate(smap.grid, 0.1)
    trav = costmap.traversable
    res = smap.grid.resolution

    def seeds(rooms, point, reach):
        """Walkable cells of ``rooms`` within reach, 4-connected (inside a box of reach plus
        3 cells around the point) to the walkable cell nearest the point."""
        k = math.ceil(reach / res) + 3
        pr, pc = (int(v) for v in smap.grid.world_to_cell(*point))
        box = np.zeros(trav.shape, bool)
        box[max(0, pr - k):pr + k + 1, max(0, pc - k):pc + k + 1] = True
        walk = trav & np.isin(smap.room_labels, rooms) & box
        rows, cols = np.nonzero(walk)
        x, y = smap.grid.cell_to_world(rows, cols)
        dx, dy = np.abs(x - point[0]), np.abs(y - point[1])
        euclid = np.hypot(dx, dy)
        d = np.maximum(dx, dy) + (math.sqrt(2) - 1) * np.minimum(dx, dy)  # octile, as the planner counts
        start = (int(rows[np.argmin(euclid)]), int(cols[np.argmin(euclid)]))
        seen, todo = {start}, [start]
        while todo:
            r, c = todo.pop()
            for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= rr < walk.shape[0] and 0 <= cc < walk.shape[1] and walk[rr, cc] and (rr, cc) not in seen:
                    seen.add((rr, cc))
                    todo.append((rr, cc))
        return {(int(r), int(c)): float(v) for r, c, v, e in zip(rows, cols, d, euclid, strict=True)
                if e <= reach and (r, c) in seen and smap.room_labels[r, c] == rooms[0]}

    def brute(room, p, rp, q, rq, p_rooms=None):
        mask = trav & (smap.room_labels == room)
        dist = brute_geodesic(mask, seeds(p_rooms or [room], p, rp), res)
        return min(dist[cell] + off for cell, off in seeds([room], q, rq).items())

    door, desk = smap.doors[1], smap.objects["desk#1"]
    anchor1, anchor2 = smap.rooms[1].anchor, smap.rooms[2].anchor
    reach = door_reach(0.6, res)
    want = {
        ("door:1", "room:1"): brute(1, door.center, reach, anchor1, 2 * res, [1, 2]),
        ("door:1", "room:2"): brute(2, door.center, reach, anchor2, 2 * res, [2, 1]),
        ("object:desk#1", "room:1"): brute(1, anchor1, 2 * res, (desk.x, desk.y), object_reach(desk.size)),
        ("door:1", "object:desk#1"): brute(1, door.center, reach, (desk.x, desk.y), object_reach(desk.size),
                                           [1, 2]),
    }
    got = {(e.u, e.v): e for e in smap.edges}
    assert set(got) == set(want)
    for key, value in want.items():
        assert got[key].weight == pytest.approx(value, abs=1e-3), key
    # the inner wall forces a detour: the door-to-anchor walk is far longer than the straight line,
    # and the desk counts as reached only from its own side of that wall
    assert got[("door:1", "room:1")].weight > math.dist(door.center, anchor1) + 1.0
    assert got[("object:desk#1", "room:1")].weight > math.dist(anchor1, (desk.x, desk.y)) + 1.0
    assert got[("door:1", "room:1")].kind.value == "connects"
    assert got[("object:desk#1", "room:1")].kind.value == "contains"
    assert got[("door:1", "object:desk#1")].kind.value == "traverse"


def test_a_robot_too_wide_for_the_door_gets_no_edge_and_a_warning():
    smap = build_graph(small_map(), robot_radius=0.35)
    assert not any("door:1" in (e.u, e.v) for e in smap.edges)
    assert any("door:1 (office 1 - kitchen 1, 0.60 m wide) is too narrow" in w for w in smap.warnings)
    assert smap.robot_radius == 0.35


def test_graph_is_a_rustworkx_graph_with_edge_payloads():
    smap = build_graph(small_map())
    g = smap.graph
    assert g.num_nodes() == 4 and g.num_edges() == len(smap.edges)
    i = smap.graph_index["door:1"]
    assert sorted(g[n] for n in g.neighbors(i)) == ["object:desk#1", "room:1", "room:2"]
