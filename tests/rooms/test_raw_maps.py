"""The raw-map stage (exterior, specks, wall gaps), stable room ids and the CLI options for them,
on small synthetic SLAM-like maps (unknown background, laser rays through a window)."""

from __future__ import annotations

import math
import subprocess
import sys

import cv2
import numpy as np
import pytest
from PIL import Image
from room_grids import RES, cells, corridor_with_rooms, two_rooms

from intellimove.core.errors import MapValueError
from intellimove.core.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from intellimove.evaluation.registration import register_similarity
from intellimove.evaluation.rooms import id_stability, rooms_from_colour_ground_truth
from intellimove.io.image_map import load_image_map
from intellimove.io.mapserver import save_map
from intellimove.rooms import keep_ids, previous_offset, raw, segment_rooms, translation_offset


def slam_like(rays: bool = True) -> tuple[OccupancyGrid, np.ndarray]:
    """Two 4 m x 4 m rooms (a 0.9 m door between them) in unknown space, walls one cell
    thick; a 1 m window in the left room's top wall through which a fan of 1-cell laser rays
    runs 5 m out into unknown space. Returns the grid and the mask of the ray cells outside."""
    h, w = cells(12.0), cells(10.0)
    data = np.full((h, w), UNKNOWN, np.int8)
    top, left = cells(6.0), cells(1.0)
    data[top - 1: top + cells(4.0) + 1, left - 1: left + cells(8.1) + 1] = OCCUPIED
    data[top: top + cells(4.0), left: left + cells(4.0)] = FREE
    data[top: top + cells(4.0), left + cells(4.1): left + cells(8.1)] = FREE
    data[top + cells(1.5): top + cells(2.4), left + cells(4.0): left + cells(4.1)] = FREE  # door
    wx = left + cells(1.5)
    data[top - 1, wx: wx + cells(1.0)] = FREE  # window
    outside = np.zeros((h, w), np.uint8)
    if rays:
        for deg in range(-40, 41, 4):
            a = math.radians(90 + deg)
            x0, y0 = wx + cells(0.5), top
            x1, y1 = int(x0 + cells(5.0) * math.cos(a)), int(y0 - cells(5.0) * math.sin(a))
            cv2.line(outside, (x0, y0 - 1), (x1, y1), 1, 1)
        outside[top - 1:, :] = 0
    data[outside > 0] = FREE
    return OccupancyGrid(data, RES), outside > 0


def test_rays_through_a_window_are_exterior_not_rooms():
    grid, rays = slam_like()
    seg = segment_rooms(grid)
    assert seg.exterior is not None
    far = rays.copy()
    far[cells(6.0) - cells(1.0):, :] = False  # more than 1 m out of the window
    assert seg.exterior[far].mean() > 0.95
    assert not (seg.labels[seg.exterior] > 0).any()
    assert seg.n_rooms == 2 and len(seg.doors) == 1
    inside = grid.free & ~rays
    inside[: cells(6.0)] = False  # the rooms, below the window's row
    assert (seg.labels[inside] > 0).mean() > 0.99  # the rooms lose nothing
    assert not seg.exterior[inside].any()
    assert seg.exterior_area(RES) == pytest.approx(float(seg.exterior.sum()) * RES**2)


def test_no_exterior_without_unknown_cells_or_without_the_stage():
    grid, _ = slam_like()
    known = OccupancyGrid(np.where(grid.data == UNKNOWN, OCCUPIED, grid.data).astype(np.int8), RES)
    seg = segment_rooms(known)
    assert seg.exterior is not None and not seg.exterior.any()
    off = segment_rooms(grid, prepare=False)
    assert off.exterior is None and off.exterior_area(RES) == 0.0
    assert (off.labels[grid.free] > 0).mean() > 0.99  # without the stage the rays are labelled


def test_rays_into_an_unexplored_room_inside_the_envelope_stay():
    grid, rays = slam_like()
    data = grid.data.copy()
    top, left = cells(6.0), cells(1.0)
    # walls of a room above the window enclose the rays: they are inside the building now
    data[top - cells(5.5): top, left - 1] = OCCUPIED
    data[top - cells(5.5): top, left + cells(4.0)] = OCCUPIED
    data[top - cells(5.5), left - 1: left + cells(4.0) + 1] = OCCUPIED
    seg = segment_rooms(OccupancyGrid(data, RES))
    inside_rays = rays & (np.arange(data.shape[1])[None, :] > left) & (np.arange(data.shape[1])[None, :] < left
                                                                       + cells(4.0))
    assert seg.exterior is not None
    assert seg.exterior[inside_rays].mean() < 0.05


def test_specks_do_not_split_a_room():
    grid, _ = two_rooms(door=0.9)
    data = grid.data.copy()
    rng = np.random.default_rng(0)
    free_r, free_c = np.nonzero(grid.free)
    pick = rng.choice(len(free_r), 300, replace=False)
    data[free_r[pick], free_c[pick]] = OCCUPIED  # single-cell noise
    seg = segment_rooms(OccupancyGrid(data, RES))
    assert seg.n_rooms == 2 and len(seg.doors) == 1
    filled = raw.fill_specks(OccupancyGrid(data, RES).free, 4)
    alone = cv2.erode(grid.free.astype(np.uint8), np.ones((3, 3), np.uint8))[free_r[pick], free_c[pick]] > 0
    assert alone.sum() > 250 and filled[free_r[pick][alone], free_c[pick][alone]].mean() > 0.97


def test_frontier_share_tells_a_plan_from_a_slam_map():
    plan = corridor_with_rooms()
    assert raw.frontier_share(plan.free, plan.unknown) == 0.0
    grid, _ = slam_like()
    assert raw.frontier_share(grid.free, grid.unknown) > raw.DEFAULTS["raw_frontier"]


def test_wall_line_gaps_are_closed_but_not_across_a_passage():
    # a long wall with a 2 m gap between a hall and a 2.4 m deep office: closed; a corridor
    # running on through the gap of a cross wall: left open
    data = np.full((cells(8.0), cells(14.0)), OCCUPIED, np.int8)
    data[cells(0.1): cells(7.9), cells(0.1): cells(13.9)] = FREE
    data[cells(5.5), cells(0.1): cells(6.0)] = OCCUPIED
    data[cells(5.5), cells(8.0): cells(13.9)] = OCCUPIED  # the 2 m gap at 6..8 m
    free = data == FREE
    lines = raw.wall_lines(~free, RES, gap=5.0, space=free, passage=3.0)
    assert lines[cells(5.5) - 1: cells(5.5) + 2, cells(6.2): cells(7.8)].any(axis=0).all()
    narrow = raw.wall_lines(~free, RES, gap=1.5, space=free, passage=3.0)  # the gap is wider than that
    assert not narrow[cells(5.5) - 1: cells(5.5) + 2, cells(6.2): cells(7.8)].any()
    corridor = np.full((cells(3.0), cells(14.0)), OCCUPIED, np.int8)
    corridor[cells(0.1): cells(2.9), cells(0.1): cells(13.9)] = FREE
    corridor[:cells(0.9), cells(7.0)] = OCCUPIED  # stubs of a cross wall, 1.2 m apart
    corridor[cells(2.1):, cells(7.0)] = OCCUPIED
    cfree = corridor == FREE
    assert not raw.wall_lines(~cfree, RES, gap=5.0, space=cfree, passage=3.0)[cells(1.0): cells(2.0)].any()


def test_keep_ids_keeps_rooms_that_did_not_change_and_numbers_new_ones_fresh():
    old = np.zeros((20, 30), np.uint16)
    old[:, :10] = 5
    old[:, 10:20] = 9
    new = np.zeros((20, 45), np.int32)
    new[:, :10] = 1
    new[:, 10:20] = 2
    new[:, 20:30] = 3
    new[:, 30:] = 4
    out = keep_ids(new, old)
    assert out[0, 0] == 5 and out[0, 15] == 9
    assert out[0, 25] == 10 and out[0, 40] == 11  # fresh ids above every previous id
    assert out.dtype == np.uint16
    # a room that split keeps its id for its larger part only
    split = np.zeros((20, 30), np.int32)
    split[:, :7] = 1
    split[:, 7:10] = 2
    split[:, 10:] = 3
    out = keep_ids(split, old)
    assert out[0, 0] == 5 and out[0, 8] == 10 and out[0, 15] == 9


def test_keep_ids_aligns_through_the_map_frame():
    old = np.zeros((10, 10), np.uint16)
    old[:, :5] = 3
    old[:, 5:] = 4
    g_old = OccupancyGrid(np.zeros((10, 10), np.int8), 0.1, (1.0, 2.0, 0.0))
    new = np.zeros((14, 16), np.int32)  # 0.4 m more to the left and 0.2 m more below
    new[2:12, 4:9] = 1
    new[2:12, 9:14] = 2
    g_new = OccupancyGrid(np.zeros((14, 16), np.int8), 0.1, (0.6, 1.8, 0.0))
    out = keep_ids(new, old, grid=g_new, previous_grid=g_old)
    assert out[5, 5] == 3 and out[5, 10] == 4
    with pytest.raises(MapValueError, match="resolution"):
        keep_ids(new, old, grid=OccupancyGrid(np.zeros((14, 16), np.int8), 0.05), previous_grid=g_old)


def test_segment_rooms_with_previous_keeps_ids_as_the_map_grows():
    full = corridor_with_rooms()
    part = OccupancyGrid(np.where(np.arange(full.width)[None, :] < cells(8.1), full.data, OCCUPIED)
                         .astype(np.int8), RES)
    first = segment_rooms(part)
    second = segment_rooms(full, previous=first.labels)
    kept, total = id_stability([first.labels.astype(np.int32), second.labels.astype(np.int32)],
                               [first.labels, second.labels], min_pixels=100)
    assert total >= 3 and kept == total
    assert second.n_rooms == first.n_rooms + 1
    assert int(second.labels.max()) == int(first.labels.max()) + 1


def test_colour_ground_truth_and_id_stability_metric():
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[:, :3] = (255, 0, 0)
    rgb[:, 4:] = (0, 0, 9)
    lab = rooms_from_colour_ground_truth(rgb)
    assert lab[0, 0] != lab[0, 5] and lab[0, 3] == 0 and lab.max() == 2
    t = np.zeros((10, 10), np.int32)
    t[:, :5], t[:, 5:] = 1, 2
    p0 = np.where(t == 1, 7, 8)
    p1 = np.where(t == 1, 7, 3)  # the second room changed its id
    assert id_stability([t, t], [p0, p1], min_pixels=10) == (1, 2)


def test_registration_recovers_a_rotation_and_shift():
    grid, _ = two_rooms(door=0.9)
    fixed = np.pad(grid.free, 40)
    m = cv2.getRotationMatrix2D((fixed.shape[1] / 2, fixed.shape[0] / 2), 30.0, 1.0)
    moving = cv2.warpAffine(fixed.astype(np.uint8), m, (fixed.shape[1], fixed.shape[0]),
                            flags=cv2.INTER_NEAREST).astype(bool)
    sim = register_similarity(moving, fixed, scale_range=(0.9, 1.1))
    assert abs(math.degrees(sim.angle) + 30.0) < 1.5 and abs(sim.scale - 1.0) < 0.03
    back = sim.warp(moving.astype(np.uint8), fixed.shape).astype(bool)
    assert (back & fixed).sum() / fixed.sum() > 0.9


def run(*args):
    return subprocess.run([sys.executable, "-m", "intellimove", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def test_cli_segment_reads_unknown_reports_exterior_and_keeps_ids(tmp_path):
    grid, _ = slam_like()
    grey = np.where(grid.data == FREE, 254, np.where(grid.data == UNKNOWN, 205, 0)).astype(np.uint8)
    Image.fromarray(grey).save(tmp_path / "slam.png")
    loaded = load_image_map(tmp_path / "slam.png", RES, free_threshold=231, unknown_tolerance=3)
    assert loaded.unknown.sum() == (grid.data == UNKNOWN).sum()
    proc = run("segment", tmp_path / "slam.png", "--resolution", RES, "--free-threshold", 231,
               "--unknown-tolerance", 3, "-o", tmp_path / "a.png")
    assert proc.returncode == 0, proc.stderr
    assert "2 rooms, 1 doors" in proc.stdout and "exterior (label 0)" in proc.stdout
    # without flags the image's own greys say the same (map_saver's 205 is its unknown)
    proc = run("segment", tmp_path / "slam.png", "--resolution", RES, "-o", tmp_path / "auto.png")
    assert proc.returncode == 0, proc.stderr
    assert "read as grey >= 231 free, 205 +- 3 unknown" in proc.stdout and "2 rooms, 1 doors" in proc.stdout
    with Image.open(tmp_path / "a.png") as a, Image.open(tmp_path / "auto.png") as b:
        assert (np.asarray(a) == np.asarray(b)).all()
    # the same map again with the first result as previous: the same ids
    save_map(loaded, tmp_path / "map.yaml")
    proc = run("segment", tmp_path / "map.yaml", "-o", tmp_path / "b.png", "--previous", tmp_path / "a.png")
    assert proc.returncode == 0, proc.stderr
    assert "2 room ids kept from a.png, 0 new" in proc.stdout
    with Image.open(tmp_path / "a.png") as a, Image.open(tmp_path / "b.png") as b:
        assert (np.asarray(a) == np.asarray(b)).all()
    proc = run("segment", tmp_path / "map.yaml", "-o", tmp_path / "c.png", "--previous", tmp_path / "map.yaml")
    assert proc.returncode == 2 and "--previous must be a bundle directory or a room-id .png" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_unchanged_rooms_keep_their_cells_but_a_split_the_new_map_undoes_is_released():
    old = np.zeros((20, 30), np.uint16)
    old[:, :10], old[:, 10:20], old[:, 20:] = 4, 6, 8
    free = np.ones((20, 30), bool)
    noisy = np.zeros((20, 30), np.int32)
    noisy[:, :12], noisy[:, 12:20], noisy[:, 20:] = 1, 2, 3  # a boundary moved by two cells: noise
    out = keep_ids(noisy, old, free=free)
    assert (out == old).all()  # every room kept its cells and id
    joined = np.zeros((20, 30), np.int32)
    joined[:, :10], joined[:, 10:] = 1, 2  # the last two rooms became one
    out = keep_ids(joined, old, free=free)
    assert (out[:, :10] == 4).all() and len(np.unique(out[:, 10:])) == 1 and out[0, 20] in (6, 8)
    gone = np.ones((20, 30), bool)
    gone[:, 10:12] = False  # part of room 6 is no longer free: it changed, nothing is locked there
    out = keep_ids(np.where(gone, noisy, 0), old, free=gone)
    assert (out[:, 10:12] == 0).all()  # no id where there is no free cell
    assert (out[:, 12:20] == 6).all()  # the segment left of room 6 still matches it
    assert (out[:, :10] == 4).all() and (out[:, 20:] == 8).all()


def test_an_unchanged_room_keeps_its_id_but_writes_none_on_cells_now_obstacles():
    old = np.zeros((20, 30), np.uint16)
    old[:, :10], old[:, 10:20], old[:, 20:] = 4, 6, 8
    free = np.ones((20, 30), bool)
    free[5:7, 14:16] = False  # a box now stands in room 6: 4 of its 200 cells (< 5 %), it is unchanged
    noisy = np.zeros((20, 30), np.int32)
    noisy[:, :12], noisy[:, 12:20], noisy[:, 20:] = 1, 2, 3
    out = keep_ids(np.where(free, noisy, 0), old, free=free)
    assert (out[~free] == 0).all()  # no id on a cell that is not free
    assert (out[free] == old[free]).all()  # every room kept its (free) cells and id


def test_keep_ids_with_ids_near_65535_needs_no_big_matrices():
    import tracemalloc

    old = np.zeros((40, 60), np.uint16)
    old[:, :20], old[:, 20:40], old[:, 40:] = 60000, 65000, 65535
    new = np.zeros((40, 90), np.int32)
    new[:, :20], new[:, 20:40], new[:, 40:60] = 1, 30000, 60000
    free = np.ones(new.shape, bool)
    tracemalloc.start()
    try:
        out = keep_ids(new, old, free=free)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20  # dense matrices sized by the ids would take tens of GiB
    assert out[0, 0] == 60000 and out[0, 30] == 65000 and out[0, 50] == 65535 and out[0, 70] == 0
    more = new.copy()
    more[:, 60:] = 7  # a new room: no 16-bit id is left above 65535
    with pytest.raises(MapValueError, match="16 bits"):
        keep_ids(more, old)
    t = np.where(new > 0, new, 0)
    assert id_stability([t, t], [new * 1, np.where(new == 30000, 65535, new)], min_pixels=10) == (2, 3)


def _grown_left_and_down() -> tuple[OccupancyGrid, OccupancyGrid, tuple[int, int]]:
    """A corridor with three offices and a hall below it (9 m x 12.2 m), and the part of it a
    robot saw first: the top right (two offices and the corridor's right end). Returns the full
    grid, the part, and the part's cell (0, 0) in the full grid."""
    data = np.full((cells(9.0), cells(12.2)), OCCUPIED, np.int8)
    data[:cells(5.4)] = corridor_with_rooms().data
    data[cells(5.5): cells(8.9), cells(0.1): cells(12.1)] = FREE  # the hall
    data[cells(5.3): cells(5.5), cells(6.0): cells(6.9)] = FREE  # its door from the corridor
    r0, c0 = 0, cells(4.0)
    part = data[:cells(5.4), c0:].copy()
    part[:, 0] = OCCUPIED
    return OccupancyGrid(data, RES), OccupancyGrid(part, RES), (r0, c0)


def test_previous_without_a_grid_is_aligned_when_the_map_grew_left_and_down():
    full, part, offset = _grown_left_and_down()
    first = segment_rooms(part)
    assert previous_offset(first.labels, full.free) == offset
    assert previous_offset(first.labels, full.free) != (full.height - part.height, 0)  # not the bottom-left
    second = segment_rooms(full, previous=first.labels)  # a PNG's ids: no grid
    r0, c0 = offset
    for r, c in ((cells(2.0), cells(2.0)), (cells(2.0), cells(6.0)), (cells(4.5), cells(6.0))):
        assert second.labels[r + r0, c + c0] == first.labels[r, c] > 0  # both offices, the corridor
    top = int(first.labels.max())
    assert int(second.labels[cells(2.0), cells(2.0)]) > top and int(second.labels[cells(7.0), cells(6.0)]) > top
    assert not second.labels[~full.free].any()
    assert translation_offset(part.free, full.free) == offset


def test_cli_previous_png_aligns_a_map_that_grew_left_and_down(tmp_path):
    full, part, (r0, c0) = _grown_left_and_down()
    first = segment_rooms(part)
    Image.fromarray(first.labels).save(tmp_path / "rooms1.png")
    save_map(OccupancyGrid(full.data, RES, (-4.0, -3.6, 0.0)), tmp_path / "map.yaml")
    proc = run("segment", tmp_path / "map.yaml", "-o", tmp_path / "rooms2.png", "--previous", tmp_path / "rooms1.png")
    assert proc.returncode == 0, proc.stderr
    assert f"3 room ids kept from rooms1.png, 2 new (aligned by its rooms: its cell (0, 0) at row {r0}, col {c0})" \
        in proc.stdout
    with Image.open(tmp_path / "rooms2.png") as img:
        second = np.asarray(img)
    assert second[cells(2.0) + r0, cells(2.0) + c0] == first.labels[cells(2.0), cells(2.0)] > 0


def test_a_room_cut_from_its_furniture_to_a_wall_is_one_room_but_a_wall_seen_in_pieces_keeps_two():
    h, w = cells(6.0), cells(8.0)
    labels = np.zeros((h, w), np.int32)
    wall = np.zeros((h, w), bool)
    # one 6 m x 8 m room cut by a 3 m line: from a desk (its inside unseen, no wall) in the
    # middle to the right wall, which runs across the line
    labels[:, :] = 1
    labels[cells(3.0):, :] = 2
    wall[:, -1] = True
    labels[cells(2.6): cells(3.4), : cells(4.0)] = 0  # the desk: no room, no seen wall inside
    merged = raw.join_wide_contacts(labels, wall, RES, 1.4)
    assert len(np.unique(merged[merged > 0])) == 1
    # the same cut, but seen wall continues its line beyond both ends: a wall with a 3 m gap
    wall2 = np.zeros((h, w), bool)
    wall2[cells(3.0), : cells(2.0)] = True
    wall2[cells(3.0), cells(5.0):] = True
    labels2 = np.ones((h, w), np.int32)
    labels2[cells(3.0):, :] = 2
    labels2[wall2] = 0
    kept = raw.join_wide_contacts(labels2, wall2, RES, 1.4)
    assert len(np.unique(kept[kept > 0])) == 2
    # a door-wide contact is never joined, walls or not
    labels3 = labels2.copy()
    labels3[cells(3.0) - 1: cells(3.0) + 1, cells(2.0): cells(5.0)] = 0
    labels3[cells(3.0) - 1: cells(3.0) + 1, cells(3.0): cells(3.9)] = 1
    assert len(np.unique(raw.join_wide_contacts(labels3, np.zeros_like(wall), RES, 1.4))) == 3
