import numpy as np
import pytest

from intellimove.core.errors import SlamError
from intellimove.evaluation.odometry import OdometryNoise
from intellimove.pipeline import map_recording
from intellimove.slam.pose_graph import gtsam_available
from intellimove.slam.slam import GraphSlam, SlamConfig, run_slam
from slam_world import loop_poses, simulate_recording

needs_gtsam = pytest.mark.skipif(not gtsam_available(), reason="GTSAM not installed (pip install 'intellimove[slam]')")


@pytest.fixture(scope="module")
def world():
    truth = loop_poses()
    return truth, simulate_recording(truth, seed=2)


def position_errors(poses, truth):
    return np.hypot(*(poses[:, :2] - truth[:, :2]).T)


def test_scan_matching_alone_beats_noisy_odometry_by_far(world):
    truth, rec = world
    slam, traj = run_slam(rec, SlamConfig(loop_closure=False))
    odo = position_errors(rec.scan_odometry(), truth)
    err = position_errors(traj.poses, truth)
    assert odo.max() > 2.0                     # 5 % / 3 deg per metre odometry is far off
    assert err.max() < 0.1
    assert slam.stats.loop_closures == 0 and slam.stats.failed_matches == 0


@needs_gtsam
def test_full_pipeline_closes_the_loop(world):
    truth, rec = world
    result = map_recording(rec)
    err = position_errors(result.trajectory.poses, truth)
    assert result.stats.loop_closures > 0
    assert err.max() < 0.05 and err.mean() < 0.02
    # the grid shows the walls where they are: the inner block's bottom wall at y = 4
    g = result.grid
    x = np.linspace(5, 15, 50)
    below, above = g.world_to_cell(x, np.full(50, 3.99)), g.world_to_cell(x, np.full(50, 4.01))
    assert (g.occupied[below] | g.occupied[above]).mean() > 0.9
    r, c = g.world_to_cell(np.linspace(5, 15, 50), np.full(50, 3.0))     # the corridor is free
    assert g.free[r, c].mean() > 0.95


def test_keyframes_skip_scans_that_barely_moved():
    truth = loop_poses()[:10]
    slow = np.repeat(truth, 3, axis=0)        # every pose three times: only the first is a keyframe
    rec = simulate_recording(slow, noise=OdometryNoise())
    slam, traj = run_slam(rec, SlamConfig(loop_closure=False))
    assert slam.stats.scans == 30 and slam.stats.keyframes == 10
    assert len(traj) == 30
    assert position_errors(traj.poses, slow).max() < 0.05


def test_no_scans_is_an_error():
    with pytest.raises(SlamError, match="no scans"):
        GraphSlam().finish()


def test_a_featureless_corridor_leaves_the_along_corridor_motion_to_odometry():
    import math

    from intellimove.core.recording import LaserScan, Recording
    from intellimove.evaluation.odometry import noisy_odometry, simulate_scan

    walls = np.array([[-100, -1.5, 100, -1.5], [-100, 1.5, 100, 1.5]], float)
    truth = np.column_stack([np.arange(60) * 0.5, np.zeros(60), np.zeros(60)])
    angles = np.radians(np.arange(-90.0, 90.0, 1.0))
    odo = noisy_odometry(truth, OdometryNoise.level(0.05, 1.0), 0)
    rng = np.random.default_rng(0)
    scans = []
    for i, (p, o) in enumerate(zip(truth, odo, strict=True)):
        r = simulate_scan(walls, p, angles, max_range=20.0, no_return=81.83)
        r = np.where(r < 20.0, r + rng.normal(0.0, 0.01, r.shape), r)
        scans.append(LaserScan(float(i), r, -math.pi / 2, math.pi / 180, 0.0, 81.83, tuple(o)))
    _, traj = run_slam(Recording(tuple(scans)), SlamConfig(loop_closure=False))
    steps = np.diff(traj.poses[:, 0])
    # across the corridor and in heading the walls fix the pose; along it, the steps follow
    # odometry (0.5 m + 2.5 % bias + noise) instead of jumping around inside the search window
    assert np.abs(traj.poses[:, 1]).max() < 0.03 and np.abs(traj.poses[:, 2]).max() < math.radians(0.5)
    assert np.abs(steps - np.diff(odo[:, 0])).max() < 0.25
    assert abs(traj.poses[-1, 0] - truth[-1, 0]) < abs(odo[-1, 0] - truth[-1, 0]) + 0.3


def test_fuse_keeps_constrained_directions_and_takes_odometry_in_weak_ones():
    from intellimove.slam.slam import fuse

    measured = np.array([1.0, 2.0, 0.0])
    predicted = np.array([1.3, 2.1, 0.02])
    prior = np.diag([100.0, 100.0, 1000.0])
    strong = np.diag([1e6, 1e6, 1e7])
    assert np.allclose(fuse(measured, strong, predicted, prior), measured)
    corridor = np.diag([1e-3, 1e6, 1e7])     # nothing along x
    out = fuse(measured, corridor, predicted, prior)
    assert out[0] == pytest.approx(1.3, abs=1e-4) and out[1] == pytest.approx(2.0) and out[2] == pytest.approx(0.0)
    equal = np.diag([50.0, 1e6, 1e7])        # half as strong as odometry along x: 2/3 of the way
    assert fuse(measured, equal, predicted, prior)[0] == pytest.approx(1.2)
