import math

import numpy as np
import pytest

from intellimove.core.se2 import transform_points
from intellimove.evaluation.odometry import simulate_scan
from intellimove.slam.scan_matching import LikelihoodField, PointMap, align, correlative_search

# a rectangular room with a box in it, so that every direction is constrained
ROOM = np.array([[0, 0, 8, 0], [8, 0, 8, 5], [8, 5, 0, 5], [0, 5, 0, 0],
                 [3, 2, 4, 2], [4, 2, 4, 3], [4, 3, 3, 3], [3, 3, 3, 2]], float)
ANGLES = np.radians(np.arange(-90.0, 90.0, 1.0))


def scan_points(world, pose, angles=ANGLES):
    r = simulate_scan(world, pose, angles, max_range=20.0)
    keep = r < 20.0
    return np.column_stack([r * np.cos(angles), r * np.sin(angles)])[keep]


@pytest.fixture
def reference():
    p0 = np.array([1.5, 1.0, 0.4])
    return transform_points(p0, scan_points(ROOM, p0))


def test_icp_recovers_a_known_offset(reference):
    truth = np.array([2.0, 1.4, 0.55])
    pts = scan_points(ROOM, truth)
    for offset in ([0.15, -0.1, 0.05], [-0.2, 0.2, -0.08], [0.0, 0.0, 0.0]):
        res = align(PointMap.from_points(reference), pts, truth + offset)
        assert np.hypot(*(res.pose[:2] - truth[:2])) < 0.005
        assert abs(res.pose[2] - truth[2]) < math.radians(0.1)
        assert res.inlier_fraction > 0.9
        assert np.all(np.linalg.eigvalsh(res.information) > 0)


def test_correlative_search_finds_a_large_offset_then_icp_finishes(reference):
    truth = np.array([2.0, 1.4, 0.55])
    pts = scan_points(ROOM, truth)
    field = LikelihoodField.from_points(reference, margin=2.0)
    guess = truth + [0.6, -0.45, math.radians(12)]
    found = correlative_search(field, pts, guess, linear_window=0.8, angular_window=math.radians(15),
                               angular_step=math.radians(1))
    assert np.hypot(*(found.pose[:2] - truth[:2])) < 0.1
    assert abs(found.pose[2] - truth[2]) < math.radians(1.5)
    res = align(PointMap.from_points(reference), pts, found.pose)
    assert np.hypot(*(res.pose[:2] - truth[:2])) < 0.005


def test_branch_and_bound_equals_brute_force(reference):
    pts = scan_points(ROOM, np.array([2.2, 1.2, 0.3]))[::3]
    field = LikelihoodField.from_points(reference, margin=1.0)
    center = np.array([2.3, 1.1, 0.35])
    found = correlative_search(field, pts, center, linear_window=0.3, angular_window=math.radians(4),
                               angular_step=math.radians(1))
    # the grid the search covers: offsets -W .. (last block start + block - 1) cells, 9 angles
    W = math.ceil(0.3 / field.resolution)
    last = np.arange(-W, W + 1, field.block)[-1] + field.block - 1
    offsets = np.arange(-W, last + 1)
    best = -1.0
    for th in center[2] + math.radians(1) * np.arange(-4, 5):
        c, s = math.cos(th), math.sin(th)
        w = pts @ np.array([[c, s], [-s, c]]) + center[:2]
        ix0 = np.floor((w[:, 0] - field.x0) / field.resolution).astype(int)
        iy0 = np.floor((w[:, 1] - field.y0) / field.resolution).astype(int)
        for dx in offsets:
            for dy in offsets:
                ix = np.clip(ix0 + dx, 0, field.fine.shape[0] - 1)
                iy = np.clip(iy0 + dy, 0, field.fine.shape[1] - 1)
                best = max(best, float(field.fine[ix, iy].sum()) / len(pts))
    assert found.score == pytest.approx(best, rel=1e-5)
    # and it got there without refining every block
    assert found.evaluated_blocks < 9 * (len(offsets) // field.block) ** 2


def test_information_is_weak_along_a_featureless_corridor():
    corridor = np.array([[-20, 0, 20, 0], [-20, 2, 20, 2]], float)
    p0 = np.array([0.0, 1.0, 0.0])
    angles = np.radians(np.arange(-80.0, 80.0, 1.0))
    ref = transform_points(p0, scan_points(corridor, p0, angles))
    truth = np.array([0.3, 1.0, 0.0])
    res = align(PointMap.from_points(ref), scan_points(corridor, truth, angles), truth + [0.0, 0.05, 0.02])
    assert abs(res.pose[1] - truth[1]) < 0.005 and abs(res.pose[2]) < math.radians(0.1)
    vals, vecs = np.linalg.eigh(res.information)
    weakest = vecs[:, 0]
    assert abs(weakest[0]) > 0.99          # the unconstrained direction is x, along the corridor
    assert vals[0] < 1e-3 * vals[1]


def test_motion_prior_decides_between_poses_the_scan_cannot_tell_apart():
    corridor = np.array([[-20, 0.02, 20, 0.02], [-20, 1.98, 20, 1.98]], float)
    angles = np.radians(np.arange(-80.0, 80.0, 1.0))
    ref = transform_points(np.array([0.0, 1.0, 0.0]), scan_points(corridor, np.array([0.0, 1.0, 0.0]), angles))
    pts = scan_points(corridor, np.array([0.4, 1.0, 0.0]), angles)
    field = LikelihoodField.from_points(ref, margin=1.0)
    guess = np.array([0.45, 1.1, 0.0])
    found = correlative_search(field, pts, guess, linear_window=0.5, angular_window=0.05, angular_step=0.01,
                               prior=(0.1, 0.05))
    assert abs(found.pose[0] - guess[0]) < 0.15            # along the corridor: stays near the guess
    assert abs(found.pose[1] - 1.0) < 0.03                  # across it: the walls decide
    # without the prior the along-corridor position is whatever the beam sampling favours
    free = correlative_search(field, pts, guess, linear_window=0.5, angular_window=0.05, angular_step=0.01)
    assert abs(free.pose[1] - 1.0) < 0.03 and abs(free.pose[0] - guess[0]) > 0.3
