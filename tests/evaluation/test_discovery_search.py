"""Closed-loop discovery: the robot follows the visiting order and stops when the camera sees."""

import math

import pytest

from intellimove.evaluation.detections import CameraModel
from intellimove.evaluation.discovery import SearchResult, path_length, search, shortest_to, viewpoints
from intellimove.pipeline import example_office_path, import_floorplan
from intellimove.planning import SemanticPlanner


def test_spl_and_path_length():
    assert SearchResult(True, 10.0, [1], 5.0).spl == 0.5
    assert SearchResult(True, 3.0, [1], 5.0).spl == 1.0  # seen from afar: never above 1
    assert SearchResult(False, 3.0, [1], 5.0).spl == 0.0 and SearchResult(True, 3.0, [1]).spl == 0.0
    assert path_length([[0, 0], [3, 4], [3, 5]]) == 6.0 and path_length([[1, 1]]) == 0.0


@pytest.fixture(scope="module")
def office():
    smap, _ = import_floorplan(example_office_path(), furnished=True, seed=0)
    return SemanticPlanner(smap)


def test_search_finds_a_hidden_object_and_stops(office):
    planner = office
    smap = planner.smap
    obj = next(o for o in smap.objects.values() if o.label == "toilet")
    far = max(smap.rooms.values(), key=lambda r: math.dist(r.anchor, (obj.x, obj.y)))
    start = tuple(far.anchor)
    short = shortest_to(planner, start, [obj])
    hidden = [smap.objects[i] for i in sorted(smap.objects) if smap.objects[i].label == "toilet"]
    for o in hidden:
        planner.remove_object(o.id)
    try:
        res = search(planner, start, "toilet", hidden, budget=len(smap.rooms), shortest_m=short)
        blind = search(planner, start, "toilet", hidden, budget=len(smap.rooms),
                       camera=CameraModel(fov=math.radians(10), range=0.5, min_range=0.3))
    finally:
        for o in hidden:
            planner.add_object(o)
    assert res.found and res.rooms and 0 < res.spl <= 1 and math.isfinite(short) and res.path_m > 0
    assert smap.rooms[res.rooms[-1]].category == "bathroom"  # the priors send it to a bathroom
    # a camera that sees nothing: every room of the visiting order entered, no success
    assert not blind.found and blind.spl == 0.0 and len(blind.rooms) > len(res.rooms)


def test_viewpoints_cover_large_rooms(office):
    smap = office.smap
    big = max(smap.rooms.values(), key=lambda r: r.area)
    pts = viewpoints(smap, big.id, CameraModel(range=2.0))
    assert pts[0] == tuple(big.anchor) and len(pts) > 1
    assert all(smap.room_at(*p) == big.id for p in pts)
    small = min(smap.rooms.values(), key=lambda r: r.area)
    assert viewpoints(smap, small.id, CameraModel(range=50.0)) == [tuple(small.anchor)]
