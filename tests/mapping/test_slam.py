import numpy as np
import pytest

from intellimove.errors import SlamError
from intellimove.mapping.pose_graph import gtsam_available
from intellimove.mapping.simulate import OdometryNoise
from intellimove.mapping.slam import GraphSlam, SlamConfig, run_slam
from intellimove.pipeline import map_recording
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
