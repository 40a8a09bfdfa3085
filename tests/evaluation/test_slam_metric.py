import math

import numpy as np
import pytest

from intellimove.core.recording import Relations, Trajectory
from intellimove.core.se2 import between, compose
from intellimove.evaluation.slam import match_times, score_relations


def test_metric_on_hand_made_poses():
    # a square path; the estimate is right except that pose 2 is 0.1 m too far in x and 2° off
    truth = np.array([[0, 0, 0], [1, 0, math.pi / 2], [1, 1, math.pi], [0, 1, -math.pi / 2]], float)
    est = truth.copy()
    est[2] += [0.1, 0.0, math.radians(2)]
    t = np.array([10.0, 11.0, 12.0, 13.0])
    pairs = [(0, 1), (1, 2), (2, 3), (0, 3)]
    rel = Relations(t[[a for a, _ in pairs]], t[[b for _, b in pairs]],
                    np.array([between(truth[a], truth[b]) for a, b in pairs]))
    s = score_relations(Trajectory(t, est), rel)
    assert len(s) == 4
    # relation 1->2: pose 2 seen from pose 1 is 0.1 m off; relation 2->3: pose 3 (1 m behind pose 2)
    # seen from the shifted and turned pose 2 is off by (1.1 cos 2° - 1, -1.1 sin 2°)
    e23 = math.hypot(1.1 * math.cos(math.radians(2)) - 1.0, 1.1 * math.sin(math.radians(2)))
    assert s.translational.tolist() == pytest.approx([0.0, 0.1, e23, 0.0], abs=1e-12)
    assert np.degrees(s.rotational).tolist() == pytest.approx([0.0, 2.0, 2.0, 0.0])
    assert s.translational_mean == pytest.approx((0.1 + e23) / 4)
    assert s.translational_std == pytest.approx(np.std([0.0, 0.1, e23, 0.0]))
    assert s.rotational_mean_deg == pytest.approx(1.0)
    # the error does not depend on the frame the trajectory is expressed in
    moved = compose(np.array([5.0, -3.0, 1.0]), est)
    s2 = score_relations(Trajectory(t, moved), rel)
    assert s2.translational == pytest.approx(s.translational, abs=1e-9)


def test_time_matching_tolerance_offset_and_same_pose_relations():
    traj = Trajectory(np.array([100.0, 101.0, 102.0]), np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float))
    rel = Relations(np.array([1100.004, 1100.0, 1101.02, 1101.0]), np.array([1101.006, 1102.0, 1102.0, 1101.004]),
                    np.array([[1.0, 0, 0], [2.1, 0, 0], [1.0, 0, 0], [0.3, 0, 0]]))
    s = score_relations(traj, rel, time_offset=1000.0, tolerance=0.01)
    assert s.index.tolist() == [0, 1, 3]                  # relation 2 starts 0.02 s from any pose
    assert s.translational == pytest.approx([0.0, 0.1, 0.3])
    assert s.same_pose.tolist() == [False, False, True]
    assert s.distinct().index.tolist() == [0, 1]
    assert match_times(np.array([0.0, 1.0]), np.array([0.4, 0.6, 2.0]), 0.5).tolist() == [0, 1, -1]
