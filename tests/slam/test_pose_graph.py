import math

import numpy as np
import pytest

from intellimove.core.se2 import between, compose
from intellimove.slam.pose_graph import Edge, EdgeKind, PoseGraph, gtsam_available

pytestmark = pytest.mark.skipif(not gtsam_available(),
                                reason="GTSAM not installed (pip install 'intellimove[slam]')")


def square(n_side=5, step=1.0):
    poses = [np.zeros(3)]
    for side in range(4):
        for i in range(n_side):
            turn = math.pi / 2 if i == n_side - 1 else 0.0
            poses.append(compose(poses[-1], np.array([step, 0.0, turn])))
        del side
    return np.array(poses[:-1])


def test_loop_closure_pulls_drifting_odometry_back_onto_the_square():
    truth = square()
    n = len(truth)
    info = np.diag([1 / 0.05 ** 2, 1 / 0.05 ** 2, 1 / 0.02 ** 2])
    graph = PoseGraph()
    pose = truth[0]
    graph.add_node(pose)
    for k in range(1, n):
        z = between(truth[k - 1], truth[k]) + [0.01, 0.0, math.radians(1.5)]   # biased odometry
        pose = compose(pose, z)
        graph.add_node(pose)
        graph.add_edge(Edge(k - 1, k, z, info, EdgeKind.ODOMETRY))
    drifted = np.hypot(*(graph.array[-1, :2] - truth[-1, :2]))
    graph.add_edge(Edge(n - 1, 0, between(truth[n - 1], truth[0]), info * 100, EdgeKind.LOOP))
    est = graph.optimize()
    assert drifted > 0.5
    assert np.hypot(*(est[:, :2] - truth[:, :2]).T).max() < 0.15
    assert np.allclose(est[0], truth[0], atol=1e-6)
    assert graph.residuals(EdgeKind.LOOP)[0] < 1.0


def test_incremental_update_matches_batch():
    truth = square(3)
    info = np.eye(3) * 100.0
    g1, g2 = PoseGraph(), PoseGraph()
    for g in (g1, g2):
        g.add_node(truth[0])
    for k in range(1, len(truth)):
        z = between(truth[k - 1], truth[k]) + [0.02, -0.01, 0.01]
        for g in (g1, g2):
            g.add_node(compose(g.poses[-1], z))
            g.add_edge(Edge(k - 1, k, z, info, EdgeKind.ODOMETRY))
        g2.update()
    for g in (g1, g2):
        g.add_edge(Edge(len(truth) - 1, 0, between(truth[-1], truth[0]), info, EdgeKind.LOOP))
    g2.update()
    g2.update()
    assert np.allclose(g1.optimize(), g2.array, atol=5e-3)   # iSAM2 relinearises only what moved (0.01)


def test_edges_must_join_existing_nodes():
    g = PoseGraph()
    g.add_node(np.zeros(3))
    with pytest.raises(ValueError, match="two different existing nodes"):
        g.add_edge(Edge(0, 1, np.zeros(3), np.eye(3), EdgeKind.ODOMETRY))
