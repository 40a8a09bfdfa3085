"""The tour simulator: a laser over a rasterised floor, panes, seeded odometry, the logs it writes, scores."""

import math

import numpy as np
import pytest

from intellimove.core.grid import OccupancyGrid
from intellimove.core.semantic_map import ObjectInstance
from intellimove.evaluation.odometry import OdometryNoise, simulate_scan
from intellimove.evaluation.tours import LaserModel, PaneModel, World, object_footprints, simulate_tour
from intellimove.io.carmen import read_carmen, write_carmen

RES = 0.05


def box_grid(width=4.0, height=3.0, wall=0.1, margin=0.2):
    """A closed room ``width`` x ``height`` m (inside), walls ``wall`` m thick, unknown round it;
    the room's inner lower-left corner is at the map origin."""
    w, h, m = (round(v / RES) for v in (width, height, margin))
    t = round(wall / RES)
    data = np.full((h + 2 * (t + m), w + 2 * (t + m)), -1, np.int8)
    data[m:-m, m:-m] = 100
    data[m + t:-(m + t), m + t:-(m + t)] = 0
    origin = (-(t + m) * RES, -(t + m) * RES, 0.0)
    return OccupancyGrid(data, RES, origin)


def test_scans_hit_the_walls_where_the_segments_are():
    grid = box_grid()
    world = World.from_grid(grid)
    inner = np.array([[0, 0, 4, 0], [4, 0, 4, 3], [4, 3, 0, 3], [0, 3, 0, 0]], float)
    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(0.3, 3.7, 20), rng.uniform(0.3, 2.7, 20), rng.uniform(-math.pi, math.pi, 20)])
    angles = np.radians(np.arange(0.0, 360.0, 1.0))
    got = world.cast(poses[:, :2], poses[:, 2:3] + angles[None, :], 30.0)
    want = np.array([simulate_scan(inner, p, angles) for p in poses])
    assert np.all(np.isfinite(got))
    assert np.abs(got - want).max() < RES / 20  # to a fraction of a cell


def test_beams_that_leave_the_building_return_nothing_and_range_limits_hold():
    data = np.array(box_grid().data)
    data[30:40, 3:8] = 0  # a gap in the west wall: beams through it leave the grid
    world = World.from_grid(OccupancyGrid(data, RES, box_grid().origin))
    r = world.cast(np.array([[1.0, 1.35]]), np.array([[math.pi, 0.0]]), 30.0)
    assert math.isinf(r[0, 0]) and r[0, 1] == pytest.approx(3.0, abs=0.01)
    assert math.isinf(world.cast(np.array([[1.0, 1.35]]), np.array([[0.0]]), 2.5)[0, 0])  # beyond max range


def test_panes_return_a_beam_now_and_then_and_are_seeded():
    grid = box_grid()
    world = World.from_grid(grid, panes=PaneModel(window_share=1.0, glass_share=1.0))
    assert world.pane.sum() == grid.occupied.sum()  # every wall piece glass
    origins = np.tile([[2.0, 1.5]], (2000, 1))
    r = world.cast(origins, np.zeros((2000, 1)), 30.0, pane_return=0.3, rng=np.random.default_rng(1))
    back = np.isfinite(r[:, 0])
    assert 0.25 < back.mean() < 0.35  # the rest pass the pane and leave the building
    assert np.allclose(r[back, 0], 2.0, atol=0.01)
    again = world.cast(origins, np.zeros((2000, 1)), 30.0, pane_return=0.3, rng=np.random.default_rng(1))
    assert np.array_equal(r, again, equal_nan=True)
    none = World.from_grid(grid, panes=PaneModel(window_share=0.0, glass_share=0.0))
    assert not none.pane.any()


def test_furniture_is_an_obstacle_box_at_its_pose():
    grid = box_grid()
    desk = ObjectInstance("desk#1", "desk", 2.0, 1.5, math.pi / 2, (1.4, 0.7, 0.75))  # width 0.7 m along +y
    mask = object_footprints(grid.shape, RES, grid.origin, [desk])
    rows, cols = np.nonzero(mask)
    x, y = grid.cell_to_world(rows, cols)
    assert x.max() - x.min() == pytest.approx(1.4, abs=1.1 * RES)  # to a cell
    assert y.max() - y.min() == pytest.approx(0.7, abs=1.1 * RES)
    world = World.from_grid(grid, objects=[desk])
    r = world.cast(np.array([[2.0, 0.5]]), np.array([[math.pi / 2]]), 30.0)
    assert r[0, 0] == pytest.approx(1.5 - 0.35 - 0.5, abs=RES)


def test_laser_model_beams():
    full = LaserModel(step=math.radians(1.0))
    assert full.beams == 360 and full.angles[0] == pytest.approx(-math.pi)
    part = LaserModel(fov=math.radians(270.0), step=math.radians(0.5))
    assert part.beams == 541 and part.angles[-1] == pytest.approx(math.radians(135.0))
    with pytest.raises(Exception, match="dropout"):
        LaserModel(dropout=1.5)


@pytest.fixture(scope="module")
def two_rooms():
    """Two rooms joined by a door, as the importer would give them (for a tour)."""
    from intellimove.pipeline import build_from_grid

    data = np.full((70, 130), -1, np.int8)
    data[2:-2, 2:-2] = 100
    data[4:-4, 4:63] = 0
    data[4:-4, 67:-4] = 0
    data[30:48, 63:67] = 0  # a 0.9 m door
    return build_from_grid(OccupancyGrid(data, RES), categorize=False)


def test_a_tour_is_seeded_and_its_odometry_starts_at_zero(two_rooms, tmp_path):
    laser = LaserModel(step=math.radians(2.0))
    noise = OdometryNoise.level(0.05, 3.0)
    a = simulate_tour(two_rooms, laser=laser, noise=noise, seed=4)
    b = simulate_tour(two_rooms, laser=laser, noise=noise, seed=4)
    c = simulate_tour(two_rooms, laser=laser, noise=noise, seed=5)
    assert sorted(a.rooms_visited) == [1, 2] and not a.rooms_skipped
    assert np.array_equal(a.odometry, b.odometry) and not np.array_equal(a.odometry, c.odometry)
    assert np.array_equal(np.stack([s.ranges for s in a.recording.scans]),
                          np.stack([s.ranges for s in b.recording.scans]))
    assert np.allclose(a.odometry[0], 0.0) and np.array_equal(a.truth, c.truth)  # same route, other noise
    drift = np.hypot(*(a.odometry[-1, :2] - (a.truth[-1, :2] - a.truth[0, :2])))
    assert drift > 0.01  # the odometry drifts
    # the log a robot writes, read back as the CLI reads it
    log = write_carmen(tmp_path / "tour.log", a.recording)
    back = read_carmen(log)
    assert len(back.scans) == len(a.recording.scans)
    s0, t0 = back.scans[3], a.recording.scans[3]
    assert s0.angle_min == pytest.approx(t0.angle_min) and s0.angle_increment == pytest.approx(t0.angle_increment)
    assert s0.sensor_offset == pytest.approx(t0.sensor_offset, abs=1e-5)
    assert np.allclose(back.scan_odometry(), a.odometry, atol=1e-5)
    assert np.array_equal(s0.valid(), t0.valid()) and np.allclose(s0.ranges, t0.ranges, atol=5e-4)


def test_a_tour_as_a_ros2_bag_reads_back(two_rooms, tmp_path):
    pytest.importorskip("rosbags")
    from intellimove.io.recording import read_recording
    from intellimove.io.rosbag import write_bag

    tour = simulate_tour(two_rooms, laser=LaserModel(fov=math.radians(270.0), step=math.radians(2.0)), seed=1)
    rec = read_recording(write_bag(tmp_path / "tour_bag", tour.recording))
    assert len(rec.scans) == len(tour.recording.scans) and not rec.warnings
    assert rec.scans[0].sensor_offset == pytest.approx(tour.recording.scans[0].sensor_offset, abs=1e-6)
    assert np.allclose(rec.scan_odometry(), tour.odometry, atol=1e-6)
    assert np.array_equal(rec.scans[5].valid(), tour.recording.scans[5].valid())


def test_score_of_the_floor_itself_is_perfect(two_rooms):
    from intellimove.evaluation.tours import score_map

    s = score_map(two_rooms, two_rooms, np.zeros(3))
    assert s.warped.recall == 1.0 and s.warped.precision == 1.0 and s.laid.recall == 1.0
    assert s.doors_found == s.doors_drawn == 1 and s.doors_false == 0
    # a map built in a frame that starts elsewhere, laid back by its first pose
    from intellimove.evaluation.tours import map_to_floor

    first = np.array([1.0, 0.5, 0.0])
    moved = OccupancyGrid(two_rooms.grid.data, RES, (-1.0, -0.5, 0.0))
    back = map_to_floor(moved, two_rooms.room_labels, two_rooms.grid, first)
    assert np.array_equal(back, two_rooms.room_labels)
