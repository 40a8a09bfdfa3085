"""Detections: what an object detector reports, frame by frame, in the map frame.

Frames and units:

* The **map frame** is the semantic map's (metres, x right, y up, yaw in radians).
* The **sensor frame** is the camera's: origin at the sensor, x forward (the optical axis
  projected on the floor), y to the left. A point there can also be given as **range**
  (metres from the sensor) and **bearing** (radians, counter-clockwise from x, so positive
  bearings are to the left).

A :class:`Frame` is one sensor reading: the sensor's pose and field of view, and every
detection made in it, possibly none. An empty frame still says something: whatever the
sensor should have seen in it was not there. Detections are stored in the map frame; the
constructors :meth:`Detection.from_sensor_xy` and :meth:`Detection.from_range_bearing`
convert (covariances too, to first order). ``docs/objects.md`` documents the JSON Lines
form of the same data (read and written by :mod:`intellimove.io.detections`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import MapValueError

#: A 2x2 covariance as ``(var_x, cov_xy, var_y)`` (m^2, map frame).
Cov2 = tuple[float, float, float]


def _check_cov(cov: Cov2, what: str) -> None:
    sxx, sxy, syy = cov
    if not all(math.isfinite(v) for v in cov):
        raise MapValueError(f"{what}: covariance must be finite, got {cov}")
    if sxx <= 0 or syy <= 0 or sxx * syy - sxy * sxy <= 0:
        raise MapValueError(f"{what}: covariance must be positive definite, got {cov}")


def rotate_cov(cov: tuple[float, float, float], jacobian: np.ndarray) -> Cov2:
    """``J C J^T`` for a 2x2 covariance ``cov = (c_00, c_01, c_11)`` and a 2x2 ``jacobian``."""
    c = np.array([[cov[0], cov[1]], [cov[1], cov[2]]])
    m = jacobian @ c @ jacobian.T
    return float(m[0, 0]), float(0.5 * (m[0, 1] + m[1, 0])), float(m[1, 1])


@dataclass(frozen=True, slots=True)
class Sensor:
    """Pose and field of view of the sensor for one frame.

    ``x, y`` (m) and ``yaw`` (rad) are the sensor's pose in the map frame; ``fov`` is the
    full horizontal field of view (rad, in ``(0, 2*pi]``); the sensor sees from
    ``min_range`` to ``range`` metres.
    """

    x: float
    y: float
    yaw: float
    fov: float
    range: float
    min_range: float = 0.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.x, self.y, self.yaw, self.fov, self.range, self.min_range)):
            raise MapValueError(f"sensor pose and field of view must be finite, got {self}")
        if not 0 < self.fov <= 2 * math.pi + 1e-9:
            raise MapValueError(f"sensor fov must lie in (0, 2 pi] radians, got {self.fov}")
        if not 0 <= self.min_range < self.range:
            raise MapValueError(f"sensor ranges must satisfy 0 <= min_range < range, got {self.min_range}, "
                                f"{self.range}")

    def to_map(self, x: float, y: float) -> tuple[float, float]:
        """Map-frame point (m) of sensor-frame point ``(x, y)`` (m, x forward, y left)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * x - s * y, self.y + s * x + c * y

    def to_sensor(self, x: float, y: float) -> tuple[float, float]:
        """Sensor-frame point (m) of map-frame point ``(x, y)`` (m)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.x, y - self.y
        return c * dx + s * dy, -s * dx + c * dy

    def range_bearing(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """Range (m) and bearing (rad, in ``(-pi, pi]``) of map-frame point(s) ``(x, y)``."""
        dx, dy = np.asarray(x, float) - self.x, np.asarray(y, float) - self.y
        bearing = np.arctan2(dy, dx) - self.yaw
        return np.hypot(dx, dy), np.arctan2(np.sin(bearing), np.cos(bearing))


@dataclass(frozen=True, slots=True)
class Detection:
    """One detected object, in the map frame.

    ``x, y`` is the object's centre (m, map frame); ``cov`` the covariance of that position
    as ``(var_x, cov_xy, var_y)`` in m^2, map frame (``None``: the detector gave none; the
    mapper then assumes its configured default). ``confidence`` is the detector's score in
    [0, 1]; ``size`` an optional ``(length, width, height)`` in metres. ``line`` is the
    line of the detections file it came from (0 when it did not come from a file).
    """

    label: str
    x: float
    y: float
    cov: Cov2 | None = None
    confidence: float = 1.0
    size: tuple[float, float, float] | None = None
    line: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.label, str) or not self.label.strip():
            raise MapValueError(f"detection label must be a non-empty string, got {self.label!r}")
        if not (math.isfinite(self.x) and math.isfinite(self.y)):
            raise MapValueError(f"detection position must be finite, got ({self.x}, {self.y})")
        if not 0.0 <= self.confidence <= 1.0:
            raise MapValueError(f"detection confidence must lie in [0, 1], got {self.confidence}")
        if self.cov is not None:
            _check_cov(self.cov, f"detection of {self.label!r}")
        if self.size is not None and (len(self.size) != 3 or not all(math.isfinite(v) and v >= 0
                                                                        for v in self.size)):
            raise MapValueError(f"detection size must be three finite lengths >= 0 (m), got {self.size}")

    @classmethod
    def from_sensor_xy(cls, sensor: Sensor, label: str, x: float, y: float, *, cov: Cov2 | None = None,
                       confidence: float = 1.0, size: tuple[float, float, float] | None = None,
                       line: int = 0) -> Detection:
        """A detection at sensor-frame point ``(x, y)`` (m, x forward, y left); ``cov`` is
        given in the sensor frame (m^2) and rotated into the map frame."""
        mx, my = sensor.to_map(x, y)
        if cov is not None:
            c, s = math.cos(sensor.yaw), math.sin(sensor.yaw)
            cov = rotate_cov(cov, np.array([[c, -s], [s, c]]))
        return cls(label, mx, my, cov, confidence, size, line)

    @classmethod
    def from_range_bearing(cls, sensor: Sensor, label: str, range_: float, bearing: float, *,
                           cov: Cov2 | None = None, confidence: float = 1.0,
                           size: tuple[float, float, float] | None = None, line: int = 0) -> Detection:
        """A detection at ``range_`` metres and ``bearing`` radians (counter-clockwise from the
        sensor's x axis); ``cov`` is ``(var_range m^2, cov m*rad, var_bearing rad^2)``,
        propagated to the map frame through the Jacobian of the polar-to-map transform."""
        heading = sensor.yaw + bearing
        c, s = math.cos(heading), math.sin(heading)
        mx, my = sensor.x + range_ * c, sensor.y + range_ * s
        if cov is not None:
            cov = rotate_cov(cov, np.array([[c, -range_ * s], [s, range_ * c]]))
        return cls(label, mx, my, cov, confidence, size, line)


@dataclass(frozen=True, slots=True)
class Frame:
    """One sensor reading: its number, time (s), sensor and detections (possibly none).

    ``line`` is the first line of the detections file that belongs to the frame (0 when it
    did not come from a file).
    """

    index: int
    time: float
    sensor: Sensor
    detections: tuple[Detection, ...] = ()
    line: int = 0

    def __post_init__(self) -> None:
        if not math.isfinite(self.time):
            raise MapValueError(f"frame {self.index}: time must be finite, got {self.time}")
