"""Yaw <-> unit quaternion for rotations about z (up), as ROS and Spark-DSG store orientations."""

from __future__ import annotations

import math


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """``(w, x, y, z)`` of the rotation by ``yaw`` radians about the z axis."""
    return math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)


def quaternion_yaw(w: float, x: float, y: float, z: float) -> float:
    """Yaw (radians, about z) of the unit quaternion ``w + xi + yj + zk``:
    ``atan2(2(wz + xy), 1 - 2(y² + z²))``."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
