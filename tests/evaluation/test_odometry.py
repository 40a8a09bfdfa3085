import math

import numpy as np

from intellimove.core.se2 import between
from intellimove.evaluation.odometry import OdometryNoise, noisy_odometry, simulate_scan

SQUARE = np.array([[0, 0, 4, 0], [4, 0, 4, 4], [4, 4, 0, 4], [0, 4, 0, 0]], float)


def test_ranges_in_a_square_room():
    r = simulate_scan(SQUARE, np.array([1.0, 1.0, 0.0]), np.radians([0, 90, 180, -90, 45]))
    assert np.allclose(r, [3.0, 3.0, 1.0, 1.0, 3.0 * math.sqrt(2)])
    far = simulate_scan(SQUARE, np.array([1.0, 1.0, 0.0]), np.array([0.0]), max_range=2.0, no_return=81.83)
    assert far.tolist() == [81.83]


def test_noise_free_odometry_reproduces_the_trajectory():
    poses = np.array([[0, 0, 0], [1, 0, 0.1], [2, 0.5, 0.3], [2.5, 1.5, 1.2]], float)
    assert np.allclose(noisy_odometry(poses, OdometryNoise(), seed=1), poses)


def test_noisy_odometry_is_seeded_and_biased():
    poses = np.column_stack([np.arange(101) * 0.5, np.zeros(101), np.zeros(101)])
    noise = OdometryNoise.level(0.05, 3.0)
    a, b = noisy_odometry(poses, noise, 7), noisy_odometry(poses, noise, 7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, noisy_odometry(poses, noise, 8))
    steps = between(a[:-1], a[1:])
    # translation bias +2.5 %, rotation bias +1.5 deg per metre, on average
    assert abs(np.hypot(steps[:, 0], steps[:, 1]).mean() / 0.5 - 1.025) < 0.01
    assert abs(np.degrees(steps[:, 2].mean()) / 0.5 - 1.5) < 0.4
    assert noise.translation == 0.05 and math.isclose(noise.rotation_bias, math.radians(1.5))
