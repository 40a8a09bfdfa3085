import math

import numpy as np
import pytest

from intellimove.core.errors import MapValueError
from intellimove.evaluation.detections import CONFUSABLE, Changes, NoiseModel, RouteModel, simulate
from intellimove.pipeline import import_floorplan

EXACT = NoiseModel(position_sigma=0.0, miss_rate=0.0, false_positive_rate=0.0)


@pytest.fixture(scope="module")
def floor(tmp_path_factory):
    from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml

    path = tmp_path_factory.mktemp("sim") / "tiny.xml"
    path.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    smap, _ = import_floorplan(path, furnished=True, seed=2)
    return smap


def kitchen(smap):
    return next(r for r in smap.rooms.values() if r.category == "kitchen").id


def test_an_exact_detector_reports_exactly_the_objects_in_view(floor):
    sim = simulate(floor, noise=EXACT, seed=0)
    assert sim.rooms_skipped == [kitchen(floor)] and len(sim.rooms_visited) == 3  # the kitchen has no door
    seen = set()
    for frame, ids in zip(sim.frames, sim.visible, strict=True):
        got = sorted((d.label, d.x, d.y) for d in frame.detections)
        want = sorted((floor.objects[i].label, floor.objects[i].x, floor.objects[i].y) for i in ids)
        assert got == want
        seen.update(ids)
        s = frame.sensor
        row, col = floor.grid.world_to_cell(s.x, s.y)
        assert floor.grid.free[row, col]
    in_kitchen = {o.id for o in floor.objects.values() if o.room == kitchen(floor)}
    assert in_kitchen and not seen & in_kitchen  # behind walls, never seen
    assert len(seen) >= 0.8 * (len(floor.objects) - len(in_kitchen))
    # frames every 1/rate seconds, the robot never faster than its speed
    times = np.array([f.time for f in sim.frames])
    assert np.allclose(np.diff(times), 0.25)
    steps = np.hypot(*np.diff([(f.sensor.x, f.sensor.y) for f in sim.frames], axis=0).T)
    assert steps.max() <= 0.5 * 0.25 + 1e-9


def test_runs_are_reproducible_for_a_seed(floor):
    noisy = NoiseModel(0.1, 0.2, 0.3, 0.1)
    a, b, c = (simulate(floor, noise=noisy, seed=s) for s in (5, 5, 6))
    assert a.frames == b.frames and a.frames != c.frames


def test_noise_misses_and_false_positives_have_their_rates(floor):
    detected = views = fp = 0
    expected_fp = 0.0
    errors = []
    for seed in (1, 2):  # pooled: one route's ~800 views leave the rate up to 0.05 off
        sim = simulate(floor, noise=NoiseModel(0.1, 0.3, 0.5, 0.0), route=RouteModel(passes=2), seed=seed)
        for frame, ids in zip(sim.frames, sim.visible, strict=True):
            used = set()
            for i in ids:
                o = floor.objects[i]
                views += 1
                near = [(math.dist((o.x, o.y), (d.x, d.y)), k) for k, d in enumerate(frame.detections)
                        if d.label == o.label and k not in used and math.dist((o.x, o.y), (d.x, d.y)) < 0.6]
                if near:
                    detected += 1
                    errors.append(min(near)[0])
                    used.add(min(near)[1])
            for k, d in enumerate(frame.detections):
                if k not in used:
                    fp += 1
                    assert sim.sight.visible(frame.sensor, np.array([[d.x, d.y]]))[0]  # in view, not behind walls
        expected_fp += sum(0.5 * max(1, len(ids)) for ids in sim.visible)
    assert detected / views == pytest.approx(0.7, abs=0.03)
    assert fp == pytest.approx(expected_fp, rel=0.15)
    # 2D Gaussian noise: the mean distance is sigma * sqrt(pi / 2)
    assert float(np.mean(errors)) == pytest.approx(0.1 * math.sqrt(math.pi / 2), rel=0.1)


def test_label_confusion_picks_a_similar_label(floor):
    sim = simulate(floor, noise=NoiseModel(0.0, 0.0, 0.0, 1.0), seed=0)
    for frame, ids in zip(sim.frames, sim.visible, strict=True):
        truth = sorted(floor.objects[i].label for i in ids)
        for d in frame.detections:
            assert d.label not in truth or len(set(truth)) > 1
    group = next(g for g in CONFUSABLE if "office chair" in g)
    labels = {d.label for f, ids in zip(sim.frames, sim.visible, strict=True) for d in f.detections
              if any(floor.objects[i].label == "office chair" and math.dist((floor.objects[i].x, floor.objects[i].y),
                                                                            (d.x, d.y)) < 1e-9 for i in ids)}
    assert labels and labels <= group - {"office chair"}


def test_changes_move_and_remove_objects_part_way(floor):
    desk = next(o for o in floor.objects.values() if o.label == "desk")
    bin_ = next(o for o in floor.objects.values() if o.label == "trash can" and o.room != kitchen(floor))
    sim = simulate(floor, noise=EXACT, route=RouteModel(passes=2),
                   changes=Changes(move=(desk.id,), remove=(bin_.id,), at=0.5), seed=3)
    assert [(c.id, c.target is None) for c in sim.changes] == [(bin_.id, True), (desk.id, False)]
    change = sim.changes[1]
    assert change.frame == len(sim.frames) // 2 and sim.passes[change.frame - 1] == 0
    moved = sim.truth_after[desk.id]
    assert math.dist((moved.x, moved.y), (desk.x, desk.y)) >= 1.5 and moved.room == change.room_to
    assert floor.rooms[moved.room].category == "office" and bin_.id not in sim.truth_after
    assert floor.objects[desk.id] == desk  # the map itself is not touched
    after = [f for f in sim.frames[change.frame:] if f.detections]
    assert not any(math.dist((d.x, d.y), (bin_.x, bin_.y)) < 1e-9 for f in after for d in f.detections)
    assert any(math.dist((d.x, d.y), (moved.x, moved.y)) < 1e-9 for f in after for d in f.detections)
    with pytest.raises(MapValueError, match="no such object"):
        simulate(floor, changes=Changes(move=("unicorn#1",)))
    random = simulate(floor, noise=EXACT, changes=Changes(count=3, remove_share=1 / 3), seed=4)
    assert len(random.changes) == 3 and sum(c.target is None for c in random.changes) == 1
