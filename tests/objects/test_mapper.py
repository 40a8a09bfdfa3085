import math

import numpy as np
import pytest

from intellimove.core.errors import MapValueError
from intellimove.core.semantic_map import ObjectInstance
from intellimove.objects.existence import ExistenceModel
from intellimove.objects.mapper import EventKind, MapperConfig, ObjectMapper, summarise
from tinymaps import Clock, det, sensor, two_rooms

EX = ExistenceModel()


def hits_then_misses(mapper, clock, s, d, n_hits, n_empty):
    for _ in range(n_hits):
        mapper.process(clock(s, d))
    for _ in range(n_empty):
        mapper.process(clock(s))


def misses_to_remove(logodds: float) -> int:
    k = 0
    while logodds >= EX.delete:
        logodds += EX.miss
        k += 1
    return k


def test_confirmed_after_min_hits_and_not_before():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.0)
    for _ in range(EX.min_hits - 1):
        assert mapper.process(clock(s, det("chair", 2.0, 1.0))) == []
        assert not smap.objects and len(mapper.tracks(tentative=True)) == 1
    events = mapper.process(clock(s, det("chair", 2.0, 1.0)))
    assert [(e.kind, e.id, e.room) for e in events] == [(EventKind.ADDED, "chair#1", 1)]
    assert list(smap.objects) == ["chair#1"] and smap.objects["chair#1"].source == "detected"


def test_nothing_seen_once_survives():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.0)
    mapper.process(clock(s, det("plant", 2.5, 0.5)))
    assert len(mapper.tracks(tentative=True)) == 1
    for _ in range(misses_to_remove(EX.hit)):
        mapper.process(clock(s))
    assert mapper.tracks(tentative=True) == [] and not smap.objects and mapper.events == []


def test_fused_position_and_covariance_are_the_kalman_values():
    smap = two_rooms()
    mapper = ObjectMapper(smap, config=MapperConfig(process_noise=0.0))
    clock, s = Clock(), sensor(1.0, 1.0)
    for x, y in [(2.0, 1.0), (2.2, 1.0), (2.1, 1.3)]:
        mapper.process(clock(s, det("chair", x, y)))
    mapper.flush()
    obj = smap.objects["chair#1"]
    assert (obj.x, obj.y) == pytest.approx((2.1, 1.1))
    assert obj.covariance == pytest.approx((0.01 / 3, 0.0, 0.01 / 3), rel=1e-5, abs=1e-12)
    assert obj.label_counts == (("chair", 3),)


def test_label_distribution_and_majority_label():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.0)
    labels = ["chair", "chair", "chair", "sofa", "chair", "chair", "sofa", "chair", "chair", "chair"]
    for lab in labels:
        mapper.process(clock(s, det(lab, 2.0, 1.0)))
    mapper.flush()
    (obj,) = smap.objects.values()
    assert obj.label == "chair" and obj.label_counts == (("chair", 8), ("sofa", 2))


def test_removed_when_expected_in_view_but_not_seen():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.0)
    hits_then_misses(mapper, clock, s, det("chair", 2.0, 1.0), 3, 0)
    n = misses_to_remove(3 * EX.hit)
    for _ in range(n - 1):
        mapper.process(clock(s))
    assert "chair#1" in smap.objects
    (event,) = mapper.process(clock(s))
    assert event.kind is EventKind.REMOVED and event.id == "chair#1" and not smap.objects


def test_an_object_seen_for_long_needs_more_misses_but_no_more_than_the_cap_allows():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.0)
    hits_then_misses(mapper, clock, s, det("chair", 2.0, 1.0), 30, EX.misses_to_delete - 1)
    assert "chair#1" in smap.objects
    mapper.process(clock(s))
    assert not smap.objects


def test_a_removed_object_glimpsed_near_the_range_limit_in_several_frames_is_removed():
    smap = two_rooms()
    mapper, clock = ObjectMapper(smap), Clock()
    hits_then_misses(mapper, clock, sensor(0.5, 1.0), det("chair", 2.5, 1.0), 30, 0)
    edge = sensor(0.5, 1.0, rng=2.1)  # the chair's place 0.1 m inside the range limit: a partial miss each
    assert mapper.tracks()[0].existence == pytest.approx(EX.probability(EX.maximum))  # long known
    events = []
    for _ in range(EX.misses_to_delete + 2):
        events += mapper.process(clock(edge))
    assert [e.kind for e in events] == [EventKind.REMOVED] and not smap.objects


def test_a_present_object_at_the_edge_of_the_view_loses_only_part_of_a_miss():
    smap = two_rooms()
    mapper, clock = ObjectMapper(smap), Clock()
    hits_then_misses(mapper, clock, sensor(0.5, 1.0), det("chair", 2.5, 1.0), 30, 0)
    # the chair's centre right on the range limit: as likely out of view as in, a miss is
    # weak evidence; as many such frames as would remove a chair in full view keep it
    for _ in range(EX.misses_to_delete + 1):
        mapper.process(clock(sensor(0.5, 1.0, rng=2.0)))
    assert "chair#1" in smap.objects
    # glimpsed once in full view and missed (p 0.1 for a present object): kept, and seen again
    mapper.process(clock(sensor(0.5, 1.0)))
    mapper.process(clock(sensor(0.5, 1.0), det("chair", 2.5, 1.0)))
    assert list(smap.objects) == ["chair#1"] and mapper.events[1:] == []


def test_a_chair_just_beside_the_view_is_not_missed():
    smap = two_rooms()
    mapper, clock = ObjectMapper(smap), Clock()
    hits_then_misses(mapper, clock, sensor(0.5, 1.0), det("chair", 2.5, 1.0), 30, 0)
    beside = sensor(0.5, 1.0, math.radians(45 + 8))  # the chair 8 degrees beyond the view's right edge
    for _ in range(100):
        mapper.process(clock(beside))
    (track,) = mapper.tracks()
    assert track.existence == pytest.approx(EX.probability(EX.maximum)) and mapper.stats["misses"] == 0


@pytest.mark.parametrize("where", ["behind the wall", "out of range", "beside the view", "behind the sensor"])
def test_not_removed_when_it_could_not_be_seen(where):
    smap = two_rooms()
    mapper, clock = ObjectMapper(smap), Clock()
    # confirmed from inside room 2, then looked for from elsewhere
    hits_then_misses(mapper, clock, sensor(5.0, 1.6, math.pi), det("box", 4.0, 1.6), 3, 0)
    looks = {"behind the wall": sensor(1.0, 1.0),
             "out of range": sensor(3.5, 2.0, 0.0, rng=0.5),
             "beside the view": sensor(4.0, 3.0, 0.0, fov=math.radians(60)),
             "behind the sensor": sensor(5.0, 1.0, 0.0)}[where]
    for _ in range(40):
        mapper.process(clock(looks))
    assert "box#1" in smap.objects, where
    # the same place, seen through the open doorway: removed
    for _ in range(EX.misses_to_delete + 1):
        mapper.process(clock(sensor(1.0, 2.0, math.atan2(1.6 - 2.0, 4.0 - 1.0))))
    assert not smap.objects


def test_moved_object_keeps_its_id_and_the_map_follows():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 2.0, 0.0, fov=math.radians(120))
    hits_then_misses(mapper, clock, s, det("chair", 2.0, 1.0), 5, 0)
    for _ in range(12):  # the old place is seen empty and the chair elsewhere, in the same frames
        mapper.process(clock(s, det("chair", 2.2, 3.2)))
    # the new place was confirmed first (a chair#2), then the old one found empty: one chair moved
    assert [(e.kind, e.id, e.other) for e in mapper.events] == [
        (EventKind.ADDED, "chair#1", None), (EventKind.ADDED, "chair#2", None),
        (EventKind.MOVED, "chair#1", "chair#2")]
    moved = mapper.events[-1]
    assert moved.origin == pytest.approx((2.0, 1.0), abs=0.05)
    mapper.flush()
    assert list(smap.objects) == ["chair#1"]
    assert (smap.objects["chair#1"].x, smap.objects["chair#1"].y) == pytest.approx((2.2, 3.2), abs=1e-6)
    change = summarise({"chair#1": ObjectInstance("chair#1", "chair", 2.0, 1.0)}, smap.objects, mapper.events)
    assert [oid for oid, _, _ in change["moved"]] == ["chair#1"] and not change["added"] and not change["removed"]


def test_an_object_that_vanished_and_turns_up_later_is_moved():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.0)
    hits_then_misses(mapper, clock, s, det("chair", 2.0, 1.0), 5, EX.misses_to_delete)
    assert [e.kind for e in mapper.events] == [EventKind.ADDED, EventKind.REMOVED] and not smap.objects
    hits_then_misses(mapper, clock, sensor(5.5, 1.5, math.pi), det("chair", 4.5, 3.2), 3, 0)
    assert [(e.kind, e.id) for e in mapper.events[2:]] == [(EventKind.MOVED, "chair#1")]
    assert smap.objects["chair#1"].room == 2


def test_two_objects_of_one_label_seen_together_stay_two():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.5)
    rng = np.random.default_rng(4)
    for _ in range(20):  # 0.35 m apart: within each other's gate, told apart by the assignment
        d = [det("chair", 2.0 + rng.normal(0, 0.1), 1.5 + rng.normal(0, 0.1)),
             det("chair", 2.0 + rng.normal(0, 0.1), 1.85 + rng.normal(0, 0.1))]
        mapper.process(clock(s, *d[:: 1 if rng.random() < 0.5 else -1]))
    mapper.flush()
    ys = sorted(o.y for o in smap.objects.values())
    assert len(ys) == 2 and ys == pytest.approx([1.5, 1.85], abs=0.08)


def test_global_assignment_beats_nearest_first():
    """Nearest-first would give the detection at 1.17 to the instance at 1.3 (0.13 m away) and
    leave the one at 1.45, which only that instance's gate holds, to start a new track; the
    frame's global assignment gives each instance one detection."""
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap, config=MapperConfig(process_noise=0.0)), Clock(), sensor(1.0, 1.0)
    for _ in range(3):
        mapper.process(clock(s, det("bin", 2.0, 1.0), det("bin", 2.0, 1.3)))
    assert len(smap.objects) == 2
    events = mapper.process(clock(s, det("bin", 2.0, 1.17), det("bin", 2.0, 1.45)))
    tracks = sorted(mapper.tracks(tentative=True), key=lambda t: t.y)
    assert events == [] and len(tracks) == 2 and [t.hits for t in tracks] == [4, 4]
    assert tracks[0].y == pytest.approx((3 * 1.0 + 1.17) / 4) and tracks[1].y == pytest.approx((3 * 1.3 + 1.45) / 4)


def test_an_outlier_first_detection_does_not_leave_a_duplicate():
    smap = two_rooms()
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.0)
    mapper.process(clock(s, det("chair", 2.45, 1.0)))
    rng = np.random.default_rng(1)
    for _ in range(30):
        mapper.process(clock(s, det("chair", 2.0 + rng.normal(0, 0.1), 1.0 + rng.normal(0, 0.1))))
    mapper.flush()
    (obj,) = smap.objects.values()
    assert math.dist((obj.x, obj.y), (2.0, 1.0)) < 0.1


def test_rooms_are_assigned_from_the_position():
    smap = two_rooms()
    mapper, clock = ObjectMapper(smap), Clock()
    hits_then_misses(mapper, clock, sensor(5.0, 1.0, math.pi), det("box", 4.0, 1.0), 3, 0)
    hits_then_misses(mapper, clock, sensor(1.0, 1.0), det("desk", 3.04, 1.0), 3, 0)  # on the wall's cells
    rooms = {o.label: o.room for o in smap.objects.values()}
    assert rooms == {"box": 2, "desk": 2} or rooms == {"box": 2, "desk": 1}
    assert smap.objects["box#1"].room == 2


def test_objects_of_the_input_map_are_kept_updated_or_removed():
    prior = [ObjectInstance("desk#4", "desk", 2.0, 1.0, size=(1.4, 0.7, 0.75), room=1, source="annotated"),
             ObjectInstance("plant#1", "plant", 5.0, 3.0, room=2, source="annotated")]
    smap = two_rooms(prior)
    mapper, clock, s = ObjectMapper(smap), Clock(), sensor(1.0, 1.0)
    hits_then_misses(mapper, clock, s, det("desk", 2.05, 1.0), 4, 0)
    mapper.flush()
    desk = smap.objects["desk#4"]
    assert desk.source == "detected" and 2.0 < desk.x < 2.05 and desk.size == (1.4, 0.7, 0.75)
    assert smap.objects["plant#1"] == prior[1]  # never in view: as it was
    for _ in range(EX.misses_to_delete + 1):  # the plant's place, seen empty
        mapper.process(clock(sensor(3.5, 2.0, math.atan2(1.0, 1.5))))
    assert "plant#1" not in smap.objects and "desk#4" in smap.objects
    assert [e.kind for e in mapper.events] == [EventKind.REMOVED]


def test_an_object_seen_for_the_first_time_is_not_the_new_place_of_a_vanished_one():
    """One chair removed while another, never looked at before, is first seen: that is a
    removal and an addition, not a move (the other chair keeps its own identity)."""
    smap = two_rooms()
    mapper, clock = ObjectMapper(smap), Clock()
    s = sensor(1.0, 2.0, 0.0, fov=math.radians(120))
    hits_then_misses(mapper, clock, s, det("chair", 2.0, 1.0), 4, 0)
    for _ in range(12):
        mapper.process(clock(s))  # chair#1 gone ...
        mapper.process(clock(sensor(5.5, 1.5, math.pi, fov=math.radians(150)), det("chair", 4.5, 3.2)))
    kinds = sorted(e.kind for e in mapper.events)
    assert kinds == sorted([EventKind.ADDED, EventKind.ADDED, EventKind.REMOVED]), mapper.events
    assert list(smap.objects) == ["chair#2"] and smap.objects["chair#2"].room == 2


def test_fresh_mapping_clears_the_object_layer_and_numbers_after_the_old_ids():
    smap = two_rooms([ObjectInstance("chair#7", "chair", 5.0, 3.0, room=2)])
    mapper, clock, s = ObjectMapper(smap, keep_objects=False), Clock(), sensor(1.0, 1.0)
    assert not smap.objects
    hits_then_misses(mapper, clock, s, det("chair", 2.0, 1.0), 3, 0)
    assert list(smap.objects) == ["chair#8"]


def test_frames_must_come_in_time_order_and_configs_are_checked():
    mapper, clock = ObjectMapper(two_rooms()), Clock()
    clock.k = 10
    mapper.process(clock(sensor(1.0, 1.0)))
    clock.k = 3
    with pytest.raises(MapValueError, match="time order"):
        mapper.process(clock(sensor(1.0, 1.0)))
    with pytest.raises(MapValueError, match="gate"):
        MapperConfig(gate=-1.0)
    with pytest.raises(MapValueError, match="min_hits"):
        ExistenceModel(min_hits=1)
    with pytest.raises(MapValueError, match="clear_view"):
        MapperConfig(clear_view=0.0)
    with pytest.raises(MapValueError, match="range_edge"):
        MapperConfig(range_edge=-0.1)


def test_a_partial_miss_is_the_bayes_update_of_a_frame_that_saw_the_place_with_probability_q():
    q = np.array([0.0, 0.5, 1.0])
    if_there = 1 - q * EX.p_detect  # P(no detection | the object is there)
    if_gone = 1 - q * EX.p_false  # P(no detection | it is not)
    assert EX.partial_miss(q) == pytest.approx(np.log(if_there / if_gone))
    assert EX.partial_miss(1.0) == pytest.approx(EX.miss) and EX.partial_miss(0.0) == 0.0


def test_the_planner_plans_to_where_the_object_is_now():
    from intellimove.planning import SemanticPlanner

    smap = two_rooms()
    planner = SemanticPlanner(smap)
    mapper, clock = ObjectMapper(smap, planner=planner), Clock()
    s = sensor(1.0, 2.0, 0.0, fov=math.radians(120))
    hits_then_misses(mapper, clock, s, det("chair", 2.0, 1.0), 4, 0)
    before = planner.plan((5.0, 2.0), "chair")
    assert math.dist(before.waypoints[-1], (2.0, 1.0)) < 1.2
    s2 = sensor(5.5, 1.5, math.pi, fov=math.radians(150))
    for _ in range(3):  # room 2 seen without a chair: a chair that shows up there later appeared
        mapper.process(clock(s2))
    for _ in range(12):  # the chair went to room 2
        mapper.process(clock(s))
        mapper.process(clock(s2, det("chair", 4.5, 3.2)))
    after = planner.plan((5.0, 2.0), "chair")
    assert planner.smap is smap and list(smap.objects) == ["chair#1"] and smap.objects["chair#1"].room == 2
    assert math.dist(after.waypoints[-1], (4.5, 3.2)) < 1.2 and after.rooms == [2]
    assert before.rooms == [2, 1] and after.cost < before.cost


def test_an_input_map_whose_label_counts_name_many_labels_is_kept():
    """A bundle written by map-objects carries label counts; more labels than the track store
    has columns at first must widen them, not fail."""
    labels = [f"thing {k}" for k in range(12)]
    prior = [ObjectInstance(f"thing_{k}#1", lab, 0.4 + 0.45 * k, 3.5, label_counts=((lab, 5), ("box", 1)))
             for k, lab in enumerate(labels)]
    mapper = ObjectMapper(two_rooms(prior))
    assert [(t.id, t.label, t.label_counts) for t in mapper.tracks()] == [
        (f"thing_{k}#1", lab, ((lab, 5), ("box", 1))) for k, lab in enumerate(labels)]
