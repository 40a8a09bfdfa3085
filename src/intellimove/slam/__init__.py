"""Metric SLAM from a planar laser and odometry: the occupancy grid and the robot's trajectory.

One idea per module:

* :mod:`.se2` — planar poses ``(x, y, theta)``: compose, invert, relative pose.
* :mod:`.scan_matching` — correlative search (branch and bound) and point-to-line ICP.
* :mod:`.loop_closure` — revisit candidates and their verification.
* :mod:`.pose_graph` — the pose graph, optimised with GTSAM (the ``slam`` extra).
* :mod:`.slam` — :class:`~.slam.GraphSlam`: front end + loop closure + optimisation.
* :mod:`.occupancy` — log-odds ray casting into an occupancy grid.
* :mod:`.evaluation` — the relative-pose metric of Kümmerle et al. 2009.
* :mod:`.simulate` — synthetic scans and noisy odometry for tests and benchmarks.

See ``docs/slam.md`` for formats, algorithms, parameters and figures.
"""
