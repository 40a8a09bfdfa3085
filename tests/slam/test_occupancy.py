import math

import numpy as np
import pytest

from intellimove.core.recording import LaserScan
from intellimove.slam.occupancy import LogOddsGrid, OccupancyConfig, integrate_scans, logit


def beam(ranges, angles_deg, *, range_max=10.0, offset=(0.0, 0.0, 0.0)):
    """A scan with beams at arbitrary angles (given as consecutive angle_min + k*inc)."""
    a = np.radians(angles_deg)
    inc = float(a[1] - a[0]) if len(a) > 1 else 1.0
    return LaserScan(0.0, np.asarray(ranges, float), float(a[0]), inc, 0.0, range_max, (0, 0, 0), offset)


def test_one_ray_marks_free_cells_then_the_hit():
    cfg = OccupancyConfig(resolution=0.1, margin=0.0, no_return_range=0.0)
    # sensor at the centre of a cell, beam along +x, 1.0 m: cells 0..9 free, cell 10 hit
    g = integrate_scans([beam([1.0], [0.0])], np.array([[0.05, 0.05, 0.0]]), cfg)
    occ = g.to_occupancy()
    assert occ.shape == (1, 11)
    row, col = occ.world_to_cell(1.05, 0.05)
    assert (int(row), int(col)) == (0, 10)
    assert occ.data[0, 10] == 100
    assert np.all(occ.data[0, :10] == 0)      # one miss (p = 0.4) reaches the free threshold
    assert g.log_odds[0, 10] == pytest.approx(logit(0.7))
    assert g.log_odds[0, 3] == pytest.approx(logit(0.4))


def test_cells_beyond_the_hit_and_beside_the_ray_stay_unknown():
    cfg = OccupancyConfig(resolution=0.1, margin=0.3, no_return_range=0.0)
    g = integrate_scans([beam([1.0], [90.0])], np.array([[0.05, 0.05, 0.0]]), cfg)   # beam along +y
    occ = g.to_occupancy()
    r_hit, c_hit = (int(v) for v in occ.world_to_cell(0.05, 1.05))
    assert occ.data[r_hit, c_hit] == 100
    assert occ.data[r_hit - 1, c_hit] == -1          # beyond the wall (row - 1 is larger y)
    assert occ.data[r_hit + 3, c_hit] == 0           # between sensor and wall
    assert occ.data[r_hit + 3, c_hit + 1] == -1      # beside the ray
    assert int(g.observed.sum()) == 11


def test_no_return_clears_up_to_its_range_and_marks_nothing():
    cfg = OccupancyConfig(resolution=0.1, margin=0.0, no_return_range=0.5)
    g = integrate_scans([beam([81.83, 81.83], [0.0, 1e-6], range_max=81.83)], np.array([[0.05, 0.05, 0.0]]), cfg)
    occ = g.to_occupancy()
    assert occ.shape == (1, 6)
    assert np.all(occ.data == 0)
    none = integrate_scans([beam([81.83, 1.0], [0.0, 90.0], range_max=81.83)], np.array([[0.05, 0.05, 0.0]]),
                           OccupancyConfig(resolution=0.1, margin=0.0, no_return_range=0.0))
    assert (none.to_occupancy().data == 0).sum() == 10   # only the +y ray's free cells


def test_a_cell_is_updated_once_per_scan_and_repeated_hits_accumulate():
    cfg = OccupancyConfig(resolution=0.1, margin=0.0, no_return_range=0.0, clamp=10.0)
    many = beam(np.full(9, 1.0), np.linspace(-0.4, 0.4, 9))         # nine beams through the first cells
    g = integrate_scans([many], np.array([[0.05, 0.05, 0.0]]), cfg)
    assert g.log_odds[g.log_odds.shape[0] // 2, 1] == pytest.approx(logit(0.4))
    g3 = integrate_scans([beam([1.0], [0.0])] * 3, np.zeros((3, 3)) + [0.05, 0.05, 0.0], cfg)
    assert g3.log_odds.max() == pytest.approx(3 * logit(0.7))
    clamped = integrate_scans([beam([1.0], [0.0])] * 20, np.zeros((20, 3)) + [0.05, 0.05, 0.0],
                              OccupancyConfig(resolution=0.1, margin=0.0, no_return_range=0.0, clamp=2.0))
    assert clamped.log_odds.max() == pytest.approx(2.0)


def test_sensor_offset_and_pose_place_the_hit():
    cfg = OccupancyConfig(resolution=0.1, margin=0.2, no_return_range=0.0)
    # robot at (1, 1) facing +y, laser 0.5 m ahead of it; beam straight ahead 1 m -> hit at (1, 2.5)
    g = integrate_scans([beam([1.0], [0.0], offset=(0.5, 0.0, 0.0))], np.array([[1.05, 1.05, math.pi / 2]]), cfg)
    occ = g.to_occupancy()
    r, c = np.argwhere(occ.data == 100)[0]
    x, y = occ.cell_to_world(r, c)
    assert (round(float(x), 2), round(float(y), 2)) == (1.05, 2.55)


def test_probability_and_trinary_outputs():
    L = np.array([[0.0, logit(0.9), logit(0.2), logit(0.5)]], np.float32)
    g = LogOddsGrid(L, np.array([[False, True, True, True]]), 0.1, (0.0, 0.0, 0.0))
    assert g.to_occupancy().data.tolist() == [[-1, 100, 0, -1]]
    assert g.to_occupancy(trinary=False).data.tolist() == [[-1, 90, 20, 50]]


def test_config_is_validated():
    with pytest.raises(ValueError, match="resolution"):
        OccupancyConfig(resolution=0.0)
    with pytest.raises(ValueError, match="p_hit"):
        OccupancyConfig(p_hit=0.4)


def test_a_thin_wall_crossed_by_more_rays_than_end_in_it_stays_a_wall_by_counts():
    # a wall cell at x = 1.0 m seen head-on by 1 scan out of 5; the other 4 scans pass rays
    # through it (a return beyond it, as a pose a few cm off or a grazing beam gives)
    cfg = OccupancyConfig(resolution=0.1, margin=0.0, no_return_range=0.0)
    scans = [beam([1.0], [0.0])] + [beam([1.5], [0.0])] * 4
    g = integrate_scans(scans, np.zeros((5, 3)) + [0.05, 0.05, 0.0], cfg)
    row, col = (int(v) for v in g.to_occupancy().world_to_cell(1.05, 0.05))
    assert g.reflection[row, col] == pytest.approx(0.2)
    assert g.to_grid(cfg).data[row, col] == 100                     # counts: 20 % >= 5 %
    assert g.to_grid(OccupancyConfig(model="log_odds")).data[row, col] == 0   # log-odds: 1 hit, 4 misses: free
    assert g.to_grid(cfg, trinary=False).data[row, col] == g.to_occupancy(trinary=False).data[row, col]
    with pytest.raises(ValueError, match="model"):
        OccupancyConfig(model="bayes")  # type: ignore[arg-type]
