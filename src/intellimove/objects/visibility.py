"""What a sensor can see: field of view, range and line of sight on the occupancy grid.

Used both ways round: the simulator asks which objects a camera sees, the mapper how likely a
frame had an instance in view (to weigh a miss when none was detected: :func:`view_probability`,
with the line of sight in :class:`ViewModel`), and whether earlier frames had clearly seen a
place (:class:`SensorHistory`, :meth:`ViewModel.seen_clearly`). Everything is in the map frame
(metres, radians); the grid is indexed ``(row, col)`` as in :mod:`intellimove.core.grid`.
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


#: In view less likely than this: no miss (< 0.4 % of one) and no line of sight computed.
NEGLIGIBLE_VIEW = 0.01
#: At most this much (m) of the end of a line of sight to an object is not checked (half its footprint).
MAX_STOP_SHORT = 0.3


class SensorHistory:
    """The sensor of every frame so far, in time order: rows ``(time, x, y, yaw, fov, range,
    min_range)`` (s, m, rad; map frame), in an array that grows as needed."""

    def __init__(self, capacity: int = 1024) -> None:
        self._rows = np.empty((capacity, 7))
        self._n = 0

    def append(self, time: float, sensor: Sensor) -> None:
        """Add the sensor of the frame at ``time`` (s)."""
        if self._n == len(self._rows):
            self._rows = np.concatenate([self._rows, np.empty_like(self._rows)])
        self._rows[self._n] = (time, sensor.x, sensor.y, sensor.yaw, sensor.fov, sensor.range, sensor.min_range)
        self._n += 1

    def last(self) -> np.ndarray:
        """The latest frame's sensor as a row ``(x, y, yaw, fov, range, min_range)`` of
        :func:`view_probability`."""
        return self._rows[self._n - 1, 1:]

    def before(self, time: float) -> np.ndarray:
        """The sensors of the frames before ``time`` (s), as rows of :func:`view_probability`."""
        rows = self._rows[: self._n]
        return rows[rows[:, 0] < time, 1:]


class ViewModel:
    """How likely sensors had objects of uncertain position in view: :func:`view_probability`
    with the limits blurred by ``range_edge`` (m) and ``angle_edge`` (rad), and the line of
    sight ``sight`` on the grid, which need not reach the last half of an object's footprint
    radius (at most :data:`MAX_STOP_SHORT`). Sensors are rows of :func:`view_probability`;
    points, covariances and radii are map frame (m, m², m)."""

    def __init__(self, sight: LineOfSight, *, range_edge: float, angle_edge: float) -> None:
        self.sight = sight
        self.range_edge = range_edge
        self.angle_edge = angle_edge

    def probability(self, sensor: np.ndarray, points: np.ndarray, cov: np.ndarray, radius: np.ndarray) -> np.ndarray:
        """The probability that ``sensor`` had each of ``points`` (``(n, 2)``, covariances
        ``(n, 2, 2)``, footprint radii ``(n,)``) in view: 0 where the line of sight is blocked
        or the chance is below :data:`NEGLIGIBLE_VIEW`."""
        q = view_probability(sensor, points, cov, range_edge=self.range_edge, angle_edge=self.angle_edge)
        q[q < NEGLIGIBLE_VIEW] = 0.0
        idx = np.flatnonzero(q)
        if len(idx):
            q[idx] *= self.sight.clear((sensor[0], sensor[1]), points[idx],
                                       stop_short=np.minimum(0.5 * radius[idx], MAX_STOP_SHORT))
        return q

    def seen_clearly(self, sensors: np.ndarray, point: np.ndarray, cov: np.ndarray, radius: float, *,
                     clear_view: float, frames: int, latest: int = 200) -> bool:
        """Whether at least ``frames`` of ``sensors`` had ``point`` (``(2,)``, covariance
        ``(2, 2)``, footprint radius) clearly in view (probability >= ``clear_view``) and in line
        of sight. Lines of sight are checked latest frame first, and only as needed, in at most
        the ``latest`` frames with the point clearly in view."""
        if len(sensors) < frames:
            return False
        clear = view_probability(sensors, point, cov, range_edge=self.range_edge,
                                 angle_edge=self.angle_edge) >= clear_view
        seen = 0
        stop = min(0.5 * float(radius), MAX_STOP_SHORT)
        x, y = point
        for k in np.flatnonzero(clear)[::-1][:latest].tolist():
            seen += bool(self.sight.clear((sensors[k, 0], sensors[k, 1]), np.array([[x, y]]), stop_short=stop)[0])
            if seen >= frames:
                return True
        return False
