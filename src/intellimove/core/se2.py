"""Planar rigid motions (SE(2)) as ``(x, y, theta)`` arrays: metres and radians.

``compose(a, b)`` is the pose ``b`` expressed in ``a``'s frame carried into the frame ``a``
lives in (``a ⊕ b``); ``between(a, b) = a⁻¹ ⊕ b`` is ``b`` seen from ``a``. All functions
accept a single pose ``(3,)`` or a stack ``(N, 3)`` and broadcast.

>>> between(np.array([1.0, 0.0, np.pi / 2]), np.array([1.0, 1.0, np.pi / 2])).round(6).tolist()
[1.0, 0.0, 0.0]
"""

from __future__ import annotations

import numpy as np


def wrap(angle: np.ndarray | float) -> np.ndarray:
    """Angle(s) wrapped to ``[-pi, pi)`` (radians)."""
    return (np.asarray(angle, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a ⊕ b``."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap(a[..., 2] + b[..., 2])], axis=-1)


def inverse(a: np.ndarray) -> np.ndarray:
    """``a⁻¹``."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack([x, y, wrap(-a[..., 2])], axis=-1)


def between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a⁻¹ ⊕ b``: pose ``b`` in the frame of pose ``a``."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap(b[..., 2] - a[..., 2])], axis=-1)


def transform_points(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points ``(M, 2)`` given in the frame of ``pose`` expressed in the parent frame."""
    x, y, t = (float(v) for v in pose)
    c, s = np.cos(t), np.sin(t)
    pts = np.asarray(points, dtype=np.float64)
    return pts @ np.array([[c, s], [-s, c]]) + (x, y)


def rotation(theta: float) -> np.ndarray:
    """2x2 rotation matrix of ``theta`` radians."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])
