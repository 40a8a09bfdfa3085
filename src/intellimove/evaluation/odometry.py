"""Synthetic laser data and noisy odometry, for tests, examples and the benchmark.

* :func:`simulate_scan` casts the beams of a planar laser against a world made of line
  segments (metres, map frame) and returns exact ranges.
* :func:`noisy_odometry` turns a trajectory into wheel odometry with seeded, documented
  drift (:class:`OdometryNoise`), as a benchmark needs when a recording only holds
  corrected poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.se2 import between, compose, wrap


def simulate_scan(segments: np.ndarray, pose: np.ndarray, angles: np.ndarray, *,
                  max_range: float = 30.0, no_return: float | None = None) -> np.ndarray:
    """Ranges (m) of beams at ``angles`` (rad, sensor frame) from a sensor at ``pose`` (map frame).

    ``segments`` is ``(S, 4)``: ``x0 y0 x1 y1`` per wall in metres. A beam that hits nothing
    within ``max_range`` gets ``no_return`` (default ``max_range``).
    """
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    x, y, th = (float(v) for v in pose)
    a = th + np.asarray(angles, dtype=np.float64)
    d = np.column_stack([np.cos(a), np.sin(a)])                  # (B, 2) beam directions
    p0 = seg[:, :2]
    e = seg[:, 2:] - p0                                          # (S, 2)
    w = p0 - (x, y)                                              # (S, 2)
    # solve t*d = w + u*e for t (range) and u (position on the segment)
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]    # (B, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        u = (w[None, :, 0] * d[:, None, 1] - w[None, :, 1] * d[:, None, 0]) / den
    hit = (np.abs(den) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0)
    t = np.where(hit, t, np.inf)
    r = t.min(axis=1) if t.shape[1] else np.full(len(a), np.inf)
    fill = max_range if no_return is None else no_return
    return np.where(r <= max_range, r, fill)


@dataclass(frozen=True)
class OdometryNoise:
    """Drift of simulated wheel odometry, per step of length ``d`` metres turning ``dθ`` radians.

    The measured increment (robot frame) is the true one with

    * its translation scaled by ``1 + translation_bias`` (a wrong wheel radius), plus Gaussian
      noise of standard deviation ``translation * d`` along and across the motion;
    * its rotation plus ``rotation_bias * d`` (a wheel-base mismatch: steady curvature) plus
      Gaussian noise of standard deviation ``sqrt((rotation * d)² + (turn * dθ)²)``.

    ``translation`` and ``translation_bias`` are fractions (0.05 = 5 %), ``rotation`` and
    ``rotation_bias`` are radians per metre, ``turn`` is a fraction of the turned angle.
    """

    translation: float = 0.0
    rotation: float = 0.0
    turn: float = 0.0
    translation_bias: float = 0.0
    rotation_bias: float = 0.0

    @classmethod
    def level(cls, translation: float, rotation_deg_per_m: float) -> OdometryNoise:
        """The benchmark's noise level: ``translation`` (fraction) and ``rotation_deg_per_m``
        standard deviations, with biases of half of each and a turn noise equal to
        ``translation``."""
        rot = math.radians(rotation_deg_per_m)
        return cls(translation, rot, translation, 0.5 * translation, 0.5 * rot)


def noisy_odometry(poses: np.ndarray, noise: OdometryNoise, seed: int) -> np.ndarray:
    """Odometry poses ``(N, 3)`` integrated from the increments of ``poses`` with ``noise``.

    Starts at ``poses[0]``; ``seed`` makes the draw reproducible (numpy ``default_rng``).
    """
    poses = np.asarray(poses, dtype=np.float64)
    rng = np.random.default_rng(seed)
    inc = between(poses[:-1], poses[1:])
    d = np.hypot(inc[:, 0], inc[:, 1])
    n = len(inc)
    heading = np.arctan2(inc[:, 1], inc[:, 0])
    along = rng.standard_normal(n) * noise.translation * d
    across = rng.standard_normal(n) * noise.translation * d
    scale = 1.0 + noise.translation_bias
    ch, sh = np.cos(heading), np.sin(heading)
    dx = inc[:, 0] * scale + ch * along - sh * across
    dy = inc[:, 1] * scale + sh * along + ch * across
    rot_sd = np.sqrt((noise.rotation * d) ** 2 + (noise.turn * inc[:, 2]) ** 2)
    dth = inc[:, 2] + noise.rotation_bias * d + rng.standard_normal(n) * rot_sd
    out = np.empty_like(poses)
    out[0] = poses[0]
    steps = np.column_stack([dx, dy, wrap(dth)])
    for i in range(n):
        out[i + 1] = compose(out[i], steps[i])
    return out
