"""What a sensor can see: field of view, range and line of sight on the occupancy grid.

Used both ways round: the simulator asks which objects a camera sees, the mapper how likely a
frame had an instance in view (to weigh a miss when none was detected: :func:`view_probability`). Everything
is in the map frame (metres, radians); the grid is indexed ``(row, col)`` as in
:mod:`intellimove.core.grid`.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from scipy.special import ndtr

from ..core.detections import Sensor
from ..core.grid import OccupancyGrid


def in_view(sensor: Sensor, points: np.ndarray) -> np.ndarray:
    """Which map-frame ``points`` (``(n, 2)``, m) lie inside ``sensor``'s field of view and range."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    r, b = sensor.range_bearing(points[:, 0], points[:, 1])
    ok = (r >= sensor.min_range) & (r <= sensor.range)
    if sensor.fov < 2 * math.pi - 1e-9:
        ok &= np.abs(b) <= sensor.fov / 2.0
    return ok


def view_probability(sensors: np.ndarray, points: np.ndarray, cov: np.ndarray, *, range_edge: float = 0.0,
                     angle_edge: float = 0.0) -> np.ndarray:
    """Probability that objects at uncertain places lie inside sensors' field of view and range.

    ``sensors`` holds rows ``(x, y, yaw, fov, range, min_range)`` (m, rad; map frame; the
    fields of :class:`~.detections.Sensor`), ``points`` the objects' mean positions (``(n, 2)``,
    m, map frame) and ``cov`` their 2x2 position covariances (``(n, 2, 2)``, m²); the three
    broadcast along their first axis (one sensor and many points, or one point and many
    sensors). The true position is taken as Gaussian, linearised in range and bearing; the
    limits themselves are blurred by ``range_edge`` (m) and ``angle_edge`` (rad) standard
    deviations, how gradually the detector's range and field of view end. Walls are not
    considered (:class:`LineOfSight`).

    Examples
    --------
    >>> s = np.array([0.0, 0.0, 0.0, math.pi / 2, 4.0, 0.0])
    >>> p = view_probability(s, np.array([[2.0, 0.0], [4.0, 0.0], [5.0, 0.0]]), 0.01 * np.eye(2))
    >>> np.round(p, 3).tolist()
    [1.0, 0.5, 0.0]
    """
    sensors = np.atleast_2d(np.asarray(sensors, dtype=float))
    points = np.atleast_2d(np.asarray(points, dtype=float))
    d = points - sensors[:, :2]
    cov = np.broadcast_to(np.asarray(cov, dtype=float).reshape(-1, 2, 2), (len(d), 2, 2))
    r = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
    u = d / r[:, None]  # radial unit vector; the tangential one is (-u_y, u_x)
    var_r = np.einsum("ni,nij,nj->n", u, cov, u)
    v = u[:, ::-1] * (-1.0, 1.0)
    var_t = np.einsum("ni,nij,nj->n", v, cov, v)
    sig_r = np.maximum(np.sqrt(var_r + range_edge ** 2), 1e-9)
    sig_b = np.maximum(np.sqrt(var_t / r ** 2 + angle_edge ** 2), 1e-9)
    p = ndtr((sensors[:, 4] - r) / sig_r) - ndtr((sensors[:, 5] - r) / sig_r)
    b = (np.arctan2(d[:, 1], d[:, 0]) - sensors[:, 2] + math.pi) % (2 * math.pi) - math.pi
    half = sensors[:, 3] / 2.0
    p_b = ndtr((half - b) / sig_b) - ndtr((-half - b) / sig_b)
    return p * np.where(sensors[:, 3] >= 2 * math.pi - 1e-9, 1.0, p_b)


class LineOfSight:
    """Straight lines of sight on an occupancy grid.

    A line is blocked by occupied cells (value >= the obstacle threshold) and, with
    ``unknown_blocks``, by unknown cells; ``grow`` widens every blocking cell by that many
    cells (a conservative test: what it calls clear is clear with room to spare). Lines are
    sampled every ``step`` cells; a line that leaves the grid is blocked.

    Examples
    --------
    >>> g = OccupancyGrid(np.array([[0, 0, 0, 0], [0, 0, 100, 0], [0, 0, 0, 0]], np.int8), 1.0)
    >>> LineOfSight(g).clear((0.5, 1.5), np.array([[3.5, 1.5], [1.5, 0.5]])).tolist()
    [False, True]
    """

    def __init__(self, grid: OccupancyGrid, *, unknown_blocks: bool = True, grow: int = 0,
                 step: float = 0.25) -> None:
        blocked = grid.occupied | grid.unknown if unknown_blocks else grid.occupied
        if grow > 0:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow + 1, 2 * grow + 1))
            blocked = cv2.dilate(blocked.astype(np.uint8), kernel) > 0
        self.grid = grid
        self.blocked = np.ascontiguousarray(blocked)
        self.grow = grow
        self.step = step * grid.resolution

    def clear(self, origin: tuple[float, float], points: np.ndarray, *,
              stop_short: float | np.ndarray = 0.0) -> np.ndarray:
        """Whether the segment from map point ``origin`` to each of ``points`` (``(n, 2)``, m)
        crosses no blocking cell; the last ``stop_short`` metres before each point (a scalar or
        one per point: e.g. the object's own footprint) are not checked, nor, when the grid is
        grown, the first ``grow + 1`` cells around the origin."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        n = len(points)
        if n == 0:
            return np.zeros(0, bool)
        grid = self.grid
        ox, oy = float(origin[0]), float(origin[1])
        length = np.hypot(points[:, 0] - ox, points[:, 1] - oy)
        start = (self.grow + 1) * grid.resolution if self.grow else 0.0
        end = np.maximum(length - stop_short, 0.0)
        span = np.maximum(end - start, 0.0)
        counts = (span / self.step).astype(np.int64) + 2
        seg = np.repeat(np.arange(n), counts)
        first = np.cumsum(counts) - counts
        t = (np.arange(counts.sum()) - first[seg]) / (counts[seg] - 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            along = np.where(length[seg] > 0, (start + t * span[seg]) / length[seg], 0.0)
        x = ox + along * (points[seg, 0] - ox)
        y = oy + along * (points[seg, 1] - oy)
        rows, cols = grid.world_to_cell(x, y)
        inside = (rows >= 0) & (cols >= 0) & (rows < grid.height) & (cols < grid.width)
        ok = np.zeros(len(seg), bool)
        ok[inside] = ~self.blocked[rows[inside], cols[inside]]
        return np.minimum.reduceat(ok, first).astype(bool)

    def visible(self, sensor: Sensor, points: np.ndarray) -> np.ndarray:
        """:func:`in_view` and :meth:`clear` together: the points ``sensor`` sees."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        ok = in_view(sensor, points)
        idx = np.flatnonzero(ok)
        if len(idx):
            ok[idx] = self.clear((sensor.x, sensor.y), points[idx])
        return ok
