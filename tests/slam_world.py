"""A small synthetic building for SLAM tests: a loop corridor around a block, with recesses and
pillars so that scans are not featureless, a known trajectory around it and simulated scans."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from intellimove.core.recording import LaserScan, Recording
from intellimove.core.se2 import wrap
from intellimove.evaluation.odometry import OdometryNoise, noisy_odometry, simulate_scan


def _box(x0, y0, x1, y1):
    return [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]


# outer walls 20 m x 12 m with recesses, an inner block 12 m x 4 m, pillars in the corridors
WALLS = np.array(
    [[0, 0, 6, 0], [6, 0, 6, -1], [6, -1, 8, -1], [8, -1, 8, 0], [8, 0, 20, 0],
     [20, 0, 20, 5], [20, 5, 21, 5], [21, 5, 21, 7], [21, 7, 20, 7], [20, 7, 20, 12],
     [20, 12, 13, 12], [13, 12, 13, 13], [13, 13, 11, 13], [11, 13, 11, 12], [11, 12, 0, 12],
     [0, 12, 0, 0]]
    + _box(4, 4, 16, 8) + _box(10, 1.2, 10.4, 1.6) + _box(17.5, 9.0, 17.9, 9.4) + _box(3.0, 9.5, 3.3, 9.8)
    + _box(1.0, 6.0, 1.3, 6.6) + _box(16.6, 2.5, 17.0, 3.1),
    dtype=float,
)
ANGLES = np.radians(np.arange(-90.0, 90.0, 1.0))


def loop_poses(step: float = 0.5, turn_step: float = math.radians(30.0), extra: float = 6.0) -> np.ndarray:
    """Counter-clockwise round the block at 2 m from the walls, then ``extra`` metres more."""
    corners = [(2.0, 2.0), (18.0, 2.0), (18.0, 10.0), (2.0, 10.0), (2.0, 2.0), (2.0 + extra, 2.0)]
    poses = []
    heading = 0.0
    for (x0, y0), (x1, y1) in itertools.pairwise(corners):
        target = math.atan2(y1 - y0, x1 - x0)
        while abs(float(wrap(target - heading))) > 1e-9:
            d = float(wrap(target - heading))
            heading += math.copysign(min(abs(d), turn_step), d)
            poses.append((x0, y0, float(wrap(heading))))
        length = math.hypot(x1 - x0, y1 - y0)
        n = max(1, round(length / step))
        for i in range(n):
            f = i / n
            poses.append((x0 + f * (x1 - x0), y0 + f * (y1 - y0), target))
    poses.append((*corners[-1], heading))
    return np.array(poses)


HARSH = OdometryNoise.level(0.05, 3.0)


def simulate_recording(poses: np.ndarray, *, noise: OdometryNoise = HARSH, seed: int = 0,
                       range_noise: float = 0.01, dt: float = 1.0) -> Recording:
    """Scans along ``poses`` (180 beams, 1°, Gaussian range noise) with noisy odometry."""
    rng = np.random.default_rng(seed + 1)
    odo = noisy_odometry(poses, noise, seed)
    scans = []
    for i, (p, o) in enumerate(zip(poses, odo, strict=True)):
        r = simulate_scan(WALLS, p, ANGLES, max_range=40.0, no_return=81.83)
        r = np.where(r < 40.0, np.round(r + rng.normal(0.0, range_noise, r.shape), 2), r)
        scans.append(LaserScan(i * dt, r, -math.pi / 2, math.pi / 180, 0.0, 81.83, tuple(o), (0.0, 0.0, 0.0),
                               f"sim:{i}"))
    return Recording(tuple(scans), (), (), "sim")


def write_carmen(path: Path, recording: Recording) -> Path:
    """Write ``recording`` as FLASER lines (odometry in both pose fields)."""
    lines = ["# synthetic CARMEN log"]
    for s in recording.scans:
        x, y, th = s.odometry
        ranges = " ".join(f"{v:.2f}" for v in s.ranges)
        lines.append(f"FLASER {s.ranges.size} {ranges} {x:.6f} {y:.6f} {th:.6f} {x:.6f} {y:.6f} {th:.6f} "
                     f"{s.timestamp:.6f} sim {s.timestamp:.6f}")
    path.write_text("\n".join(lines) + "\n")
    return path
