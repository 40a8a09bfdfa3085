"""Sensor recordings as one typed stream: timed 2D laser scans and wheel odometry.

Readers in :mod:`intellimove.io` (CARMEN logs, ROS bags) produce a :class:`Recording`; the
mapper in :mod:`intellimove.slam` consumes it. Nothing here reads files.

Frames and units:

* **odometry frame**: the frame the wheel odometry integrates in (metres, radians). Odometry
  poses are poses of the robot base in that frame; they drift, and only their increments are
  used.
* **base frame**: the robot, x forward, y left.
* **sensor frame**: the laser, x along the beam at angle 0, angles counter-clockwise in radians.
  :attr:`LaserScan.sensor_offset` is the pose of the sensor frame in the base frame.
* Times are seconds (float), on whatever clock the recording used.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import RecordingFormatError

Pose2 = tuple[float, float, float]


def _readonly(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view


@dataclass(frozen=True, eq=False)
class LaserScan:
    """One planar laser scan.

    Parameters
    ----------
    timestamp : float
        Acquisition time in seconds.
    ranges : (N,) array
        Range of each beam in metres. Beam ``i`` points at ``angle_min + i * angle_increment``
        (radians, sensor frame). Readings that are not finite, below ``range_min`` or at/above
        ``range_max`` are "no return".
    angle_min, angle_increment : float
        Angle of beam 0 and the step between beams (radians).
    range_min, range_max : float
        Valid range interval in metres.
    odometry : (x, y, theta) or None
        Pose of the robot base in the odometry frame at ``timestamp`` when the recording
        carries it with the scan (CARMEN ``FLASER``/``ROBOTLASER1``); ``None`` when it must be
        interpolated from the odometry stream.
    sensor_offset : (x, y, theta)
        Pose of the laser in the base frame (metres, radians).
    source : str
        Where the scan came from (``file:line`` or ``bag:topic``), for messages.
    """

    timestamp: float
    ranges: np.ndarray
    angle_min: float
    angle_increment: float
    range_min: float = 0.0
    range_max: float = math.inf
    odometry: Pose2 | None = None
    sensor_offset: Pose2 = (0.0, 0.0, 0.0)
    source: str = ""

    def __post_init__(self) -> None:
        ranges = np.asarray(self.ranges, dtype=np.float64)
        if ranges.ndim != 1:
            raise RecordingFormatError(f"{self.source or 'scan'}: ranges must be a 1D array, got shape {ranges.shape}")
        object.__setattr__(self, "ranges", _readonly(ranges))

    @property
    def angles(self) -> np.ndarray:
        """Beam angles in radians (sensor frame)."""
        return self.angle_min + self.angle_increment * np.arange(self.ranges.size)

    def valid(self, max_range: float = math.inf) -> np.ndarray:
        """Mask of beams with a return in ``[range_min, min(range_max, max_range))``."""
        r = self.ranges
        with np.errstate(invalid="ignore"):
            return np.isfinite(r) & (r >= self.range_min) & (r < self.range_max) & (r < max_range)

    def points(self, max_range: float = math.inf, *, frame: str = "base") -> np.ndarray:
        """``(M, 2)`` end points of the returns in metres, in the ``base`` or ``sensor`` frame."""
        keep = self.valid(max_range)
        r = self.ranges[keep]
        a = self.angles[keep]
        pts = np.column_stack([r * np.cos(a), r * np.sin(a)])
        if frame == "sensor":
            return pts
        if frame != "base":
            raise ValueError(f"frame must be 'base' or 'sensor', got {frame!r}")
        x, y, t = self.sensor_offset
        c, s = math.cos(t), math.sin(t)
        return pts @ np.array([[c, s], [-s, c]]) + (x, y)


@dataclass(frozen=True)
class OdometryPose:
    """Pose of the robot base in the odometry frame at ``timestamp`` (s, m, m, rad)."""

    timestamp: float
    x: float
    y: float
    theta: float


@dataclass(frozen=True, eq=False)
class Recording:
    """Time-ordered scans and odometry of one recording, with what the reader noticed.

    ``warnings`` are human-readable notes (reordered records, gaps, ignored streams); the
    library never prints them, callers decide.
    """

    scans: tuple[LaserScan, ...]
    odometry: tuple[OdometryPose, ...] = ()
    warnings: tuple[str, ...] = ()
    source: str = ""
    duration: float = field(init=False)

    def __post_init__(self) -> None:
        t = [s.timestamp for s in self.scans]
        object.__setattr__(self, "duration", float(max(t) - min(t)) if t else 0.0)

    @property
    def timestamps(self) -> np.ndarray:
        """Scan times in seconds."""
        return np.array([s.timestamp for s in self.scans], dtype=np.float64)

    def scan_odometry(self) -> np.ndarray:
        """``(N, 3)`` odometry pose of the base at every scan (m, m, rad; odometry frame).

        Uses the pose carried with each scan when every scan has one, otherwise interpolates
        the odometry stream at the scan times (linear in x, y and in the wrapped angle).
        Raises :class:`RecordingFormatError` when neither is available or a scan lies
        outside the odometry stream's time span.
        """
        if self.scans and all(s.odometry is not None for s in self.scans):
            return np.array([s.odometry for s in self.scans], dtype=np.float64)
        if len(self.odometry) == 0:
            raise RecordingFormatError(
                f"{self.source}: the scans carry no odometry and the recording has no odometry stream "
                "(expected CARMEN ODOM lines, a nav_msgs/Odometry topic or /tf odom -> base transforms)"
            )
        return interpolate_odometry(self.odometry, self.timestamps, source=self.source)


def interpolate_odometry(odometry: Sequence[OdometryPose], times: np.ndarray, *, source: str = "",
                         tolerance: float = 0.5) -> np.ndarray:
    """Odometry poses ``(N, 3)`` at ``times`` (s), interpolated between the two nearest readings.

    Times up to ``tolerance`` seconds outside the stream take the first/last reading; farther
    ones raise :class:`RecordingFormatError`.
    """
    t = np.array([o.timestamp for o in odometry], dtype=np.float64)
    poses = np.array([(o.x, o.y, o.theta) for o in odometry], dtype=np.float64)
    order = np.argsort(t, kind="stable")
    t, poses = t[order], poses[order]
    times = np.asarray(times, dtype=np.float64)
    outside = (times < t[0] - tolerance) | (times > t[-1] + tolerance)
    if outside.any():
        bad = times[outside]
        raise RecordingFormatError(
            f"{source}: {int(outside.sum())} scan(s) lie outside the odometry stream "
            f"({t[0]:.3f} .. {t[-1]:.3f} s), first at {bad[0]:.3f} s"
        )
    if len(t) == 1:
        return np.repeat(poses, len(times), axis=0)
    hi = np.clip(np.searchsorted(t, times, side="right"), 1, len(t) - 1)
    lo = hi - 1
    span = t[hi] - t[lo]
    w = np.where(span > 0, (times - t[lo]) / np.where(span > 0, span, 1.0), 0.0)
    w = np.clip(w, 0.0, 1.0)
    dth = np.arctan2(np.sin(poses[hi, 2] - poses[lo, 2]), np.cos(poses[hi, 2] - poses[lo, 2]))
    out = np.empty((len(times), 3))
    out[:, :2] = poses[lo, :2] + w[:, None] * (poses[hi, :2] - poses[lo, :2])
    th = poses[lo, 2] + w * dth
    out[:, 2] = np.arctan2(np.sin(th), np.cos(th))
    return out


def finish_recording(scans: Sequence[LaserScan], odometry: Sequence[OdometryPose], *, source: str,
                     warnings: Sequence[str] = (), gap_seconds: float | None = None) -> Recording:
    """Sort scans and odometry by time, report reordering and gaps, and check there are scans.

    A gap is a pause between consecutive scans longer than ``gap_seconds`` (default: five
    times the median scan interval, at least one second). Gaps are reported, not filled.
    """
    warnings = list(warnings)
    if not scans:
        raise RecordingFormatError(f"{source}: no laser scans found")
    scans = list(scans)
    t = np.array([s.timestamp for s in scans], dtype=np.float64)
    back = int(np.sum(np.diff(t) < 0))
    if back:
        order = np.argsort(t, kind="stable")
        scans = [scans[i] for i in order]
        t = t[order]
        warnings.append(f"{back} scan(s) had timestamps earlier than the scan before them; "
                        "scans were sorted by time")
    odometry = list(odometry)
    if odometry:
        to = np.array([o.timestamp for o in odometry])
        back_o = int(np.sum(np.diff(to) < 0))
        if back_o:
            odometry = [odometry[i] for i in np.argsort(to, kind="stable")]
            warnings.append(f"{back_o} odometry reading(s) were out of time order; sorted by time")
    if len(t) > 1:
        dt = np.diff(t)
        limit = gap_seconds if gap_seconds is not None else max(1.0, 5.0 * float(np.median(dt)))
        gaps = np.flatnonzero(dt > limit)
        if gaps.size:
            listed = ", ".join(f"{dt[i]:.2f} s after t={t[i]:.3f} ({scans[i].source})" for i in gaps[:5])
            more = f" and {gaps.size - 5} more" if gaps.size > 5 else ""
            warnings.append(f"{gaps.size} gap(s) longer than {limit:.2f} s between scans: {listed}{more}")
    return Recording(tuple(scans), tuple(odometry), tuple(warnings), source)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Poses of the robot base in the map frame at given times.

    ``timestamps`` is ``(N,)`` seconds, ``poses`` is ``(N, 3)`` ``(x, y, theta)`` in metres
    and radians (map frame).
    """

    timestamps: np.ndarray
    poses: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.timestamps, dtype=np.float64).reshape(-1)
        p = np.asarray(self.poses, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] != t.shape[0]:
            raise ValueError(f"poses must be (N, 3) for N timestamps; got {p.shape} for {t.shape[0]} timestamps")
        object.__setattr__(self, "timestamps", _readonly(t))
        object.__setattr__(self, "poses", _readonly(p))

    def __len__(self) -> int:
        return int(self.timestamps.shape[0])

    @property
    def path_length(self) -> float:
        """Length of the polyline through the positions, in metres."""
        if len(self) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.poses[:, :2], axis=0), axis=1).sum())


@dataclass(frozen=True, eq=False)
class Relations:
    """Ground-truth relative poses: ``t1``, ``t2`` (N,) in seconds, ``delta`` (N, 3) ``x y yaw``."""

    t1: np.ndarray
    t2: np.ndarray
    delta: np.ndarray

    def __len__(self) -> int:
        return int(self.t1.shape[0])
