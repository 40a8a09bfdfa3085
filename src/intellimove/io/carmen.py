"""CARMEN log files: planar laser scans and odometry, one message per line.

Messages read (SI units: metres, radians, seconds):

* ``FLASER n r_1 .. r_n x y theta odom_x odom_y odom_theta ipc_timestamp ipc_hostname logger_timestamp``
  A front laser scan of ``n`` beams over a 180° field of view starting at -90°: an even ``n``
  spaces the beams by ``pi / n`` (180 beams: beam ``i`` at ``(i - 90)°``), an odd ``n`` by
  ``pi / (n - 1)`` (181 beams: -90° .. +90°). ``odom_*`` is the odometry pose at the scan. A
  reading of ``flaser_max_range`` or more (default 81.83 m, the SICK LMS "no return" code) is
  no return. The laser sits ``robot_frontlaser_offset`` metres ahead of the base when a
  ``PARAM robot_frontlaser_offset`` line says so, else at the base origin.
* ``ROBOTLASER1 laser_type start_angle fov angular_resolution max_range accuracy remission_mode
  n r_1 .. r_n m v_1 .. v_m laser_x laser_y laser_theta robot_x robot_y robot_theta tv rv
  forward_safety side_safety turn_axis ipc_timestamp ipc_hostname logger_timestamp``
  Beam ``i`` at ``start_angle + i * angular_resolution``; readings of ``max_range`` or more are no
  return; ``robot_*`` is the odometry pose of the base and ``laser_*`` that of the laser, so the
  laser's mounting offset is ``robot^-1 * laser``.
* ``RAWLASER1 laser_type start_angle fov angular_resolution max_range accuracy remission_mode
  n r_1 .. r_n m v_1 .. v_m ipc_timestamp ipc_hostname logger_timestamp``: a scan without a pose;
  its odometry is interpolated from the ``ODOM`` lines.
* ``ODOM x y theta tv rv accel ipc_timestamp ipc_hostname logger_timestamp``.

When a log holds several kinds of laser message for the front laser (CARMEN's logger writes
``ROBOTLASER1`` and ``RAWLASER1`` for one scan), one kind is used, in the order
``ROBOTLASER1``, ``FLASER``, ``RAWLASER1``; the others are reported in the warnings. Other
known CARMEN messages (``PARAM``, ``SYNC``, ``NEFF``, ``TRUEPOS``, other lasers, ...) are
skipped; blank lines and lines starting with ``#`` are comments. Any other first word is an
error naming the file and line, as is a line with too few fields or a field that is not a
finite number. Scan times are the ``ipc_timestamp`` field.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..core.errors import RecordingFormatError, brief
from ..core.recording import LaserScan, OdometryPose, Recording, finish_recording

FLASER_MAX_RANGE = 81.83
LASER_PRIORITY = ("ROBOTLASER1", "FLASER", "RAWLASER1")
#: CARMEN messages that are valid in a log but carry nothing the mapper uses.
SKIPPED = frozenset({
    "PARAM", "SYNC", "NEFF", "TRUEPOS", "RLASER", "LASER3", "LASER4", "ROBOTLASER2", "RAWLASER2",
    "RAWLASER3", "RAWLASER4", "REMISSIONFLASER", "REMISSIONRLASER", "REMISSIONLASER3",
    "REMISSIONLASER4", "NMEAGGA", "NMEARMC", "GPSNMEA", "SONAR", "BUMPER", "SCANMARK",
    "POSITIONLASER", "IMU", "VECTORMOVE", "VECTORSTOP", "BASEVELOCITY", "ROBOTVELOCITY",
    "GLOBALPOS", "LOCALIZE", "SIMPOSE", "FUSEDODOM", "ARM", "PANTILT", "EXTERNALPOSE",
})
_ODOM_FIELDS = ("x", "y", "theta", "tv", "rv", "accel", "ipc_timestamp")


class _Line:
    """Field access for one log line with errors that name the file, line and field."""

    def __init__(self, path: str, lineno: int, fields: list[str]) -> None:
        self.where = f"{path}:{lineno}"
        self.fields = fields
        self.kind = fields[0]

    def need(self, count: int, what: str) -> None:
        if len(self.fields) < count:
            raise RecordingFormatError(
                f"{self.where}: {self.kind} line has {len(self.fields) - 1} fields, expected at least "
                f"{count - 1} ({what})"
            )

    def number(self, index: int, name: str) -> float:
        if index >= len(self.fields):
            raise RecordingFormatError(f"{self.where}: {self.kind} line ends before field '{name}'")
        text = self.fields[index]
        try:
            value = float(text)
        except ValueError:
            raise RecordingFormatError(
                f"{self.where}: {self.kind} field '{name}' (field {index}) is {brief(text)}, expected a number"
            ) from None
        if not math.isfinite(value):
            raise RecordingFormatError(
                f"{self.where}: {self.kind} field '{name}' is {brief(text)}, expected a finite number")
        return value

    def count(self, index: int, name: str) -> int:
        value = self.number(index, name)
        if value < 0 or value != int(value):
            raise RecordingFormatError(
                f"{self.where}: {self.kind} field '{name}' is {brief(self.fields[index])}, expected a count >= 0"
            )
        return int(value)

    def ranges(self, start: int, n: int) -> np.ndarray:
        self.need(start + n, f"{n} range readings")
        try:
            values = np.array(self.fields[start:start + n], dtype=np.float64)
        except ValueError:
            for k in range(start, start + n):
                self.number(k, f"range {k - start + 1}")
            raise
        bad = ~np.isfinite(values)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise RecordingFormatError(f"{self.where}: {self.kind} range {k + 1} is {brief(self.fields[start + k])}, "
                                       "expected a finite number")
        return values


#: Fields after a FLASER line's ranges: x y theta odom_x odom_y odom_theta ipc_timestamp ipc_hostname
#: logger_timestamp.
_FLASER_TAIL = 9


def _flaser(line: _Line, max_range: float, offset: float) -> LaserScan:
    n = line.count(1, "num_readings")
    if n == 0:
        raise RecordingFormatError(f"{line.where}: FLASER line has 0 readings")
    ranges = line.ranges(2, n)
    line.need(2 + n + 7, "x y theta odom_x odom_y odom_theta ipc_timestamp after the ranges")
    k = 2 + n
    if len(line.fields) != k + _FLASER_TAIL:
        raise RecordingFormatError(
            f"{line.where}: FLASER line declares {n} readings but holds {len(line.fields) - 2} fields after the "
            f"count; expected exactly {n} ranges + {_FLASER_TAIL} fields (x y theta odom_x odom_y odom_theta "
            "ipc_timestamp ipc_hostname logger_timestamp)")
    odom = (line.number(k + 3, "odom_x"), line.number(k + 4, "odom_y"), line.number(k + 5, "odom_theta"))
    inc = math.pi / (n - 1) if n % 2 == 1 and n > 1 else math.pi / n
    return LaserScan(line.number(k + 6, "ipc_timestamp"), ranges, -math.pi / 2, inc, 0.0, max_range,
                     odom, (offset, 0.0, 0.0), line.where)


def _laser_header(line: _Line) -> tuple[float, float, float, int, np.ndarray, int]:
    start = line.number(2, "start_angle")
    line.number(3, "field_of_view")
    res = line.number(4, "angular_resolution")
    max_range = line.number(5, "maximum_range")
    n = line.count(8, "num_readings")
    if n == 0:
        raise RecordingFormatError(f"{line.where}: {line.kind} line has 0 readings")
    if res == 0:
        raise RecordingFormatError(f"{line.where}: {line.kind} angular_resolution is 0")
    ranges = line.ranges(9, n)
    m = line.count(9 + n, "num_remissions")
    return start, res, max_range if max_range > 0 else math.inf, n, ranges, 10 + n + m


def _robotlaser(line: _Line) -> LaserScan:
    start, res, max_range, _, ranges, k = _laser_header(line)
    line.need(k + 12, "laser pose, robot pose, tv, rv, safety distances, turn_axis, ipc_timestamp")
    laser = [line.number(k + i, n) for i, n in enumerate(("laser_pose_x", "laser_pose_y", "laser_pose_theta"))]
    robot = [line.number(k + 3 + i, n) for i, n in enumerate(("robot_pose_x", "robot_pose_y", "robot_pose_theta"))]
    c, s = math.cos(robot[2]), math.sin(robot[2])
    dx, dy = laser[0] - robot[0], laser[1] - robot[1]
    dth = math.atan2(math.sin(laser[2] - robot[2]), math.cos(laser[2] - robot[2]))
    offset = (c * dx + s * dy, -s * dx + c * dy, dth)
    return LaserScan(line.number(k + 11, "ipc_timestamp"), ranges, start, res, 0.0, max_range,
                     (robot[0], robot[1], robot[2]), offset, line.where)


def _rawlaser(line: _Line, offset: float) -> LaserScan:
    start, res, max_range, _, ranges, k = _laser_header(line)
    return LaserScan(line.number(k, "ipc_timestamp"), ranges, start, res, 0.0, max_range, None,
                     (offset, 0.0, 0.0), line.where)


def read_carmen(path: str | os.PathLike, *, flaser_max_range: float = FLASER_MAX_RANGE,
                gap_seconds: float | None = None) -> Recording:
    """Read a CARMEN log into a :class:`~intellimove.core.recording.Recording`.

    Scans and odometry are sorted by time (reordering is reported in the warnings, as are
    gaps between scans longer than ``gap_seconds``; see
    :func:`~intellimove.core.recording.finish_recording`). Raises
    :class:`~intellimove.core.errors.RecordingFormatError` naming the file and line for a missing
    file, an unknown message type, a malformed line, or a log without laser scans.
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingFormatError(f"{path}: log file does not exist")
    where = str(path)
    lasers: dict[str, list[_Line]] = {k: [] for k in LASER_PRIORITY}
    odometry: list[OdometryPose] = []
    front_offset = 0.0
    try:
        handle = path.open("r", encoding="utf-8", errors="strict")
        with handle:
            for lineno, text in enumerate(handle, start=1):
                fields = text.split()
                if not fields or fields[0].startswith("#"):
                    continue
                line = _Line(where, lineno, fields)
                kind = fields[0]
                if kind in lasers:
                    lasers[kind].append(line)
                elif kind == "ODOM":
                    line.need(8, " ".join(_ODOM_FIELDS))
                    x, y, th = (line.number(1 + i, n) for i, n in enumerate(_ODOM_FIELDS[:3]))
                    odometry.append(OdometryPose(line.number(7, "ipc_timestamp"), x, y, th))
                elif kind == "PARAM":
                    if len(fields) >= 3 and fields[1] == "robot_frontlaser_offset":
                        front_offset = line.number(2, "robot_frontlaser_offset")
                elif kind not in SKIPPED:
                    shown = kind if len(kind) <= 40 else kind[:40] + "..."
                    raise RecordingFormatError(
                        f"{where}:{lineno}: unknown message type {shown!r} (expected FLASER, ROBOTLASER1, "
                        "RAWLASER1, ODOM, a comment, or another CARMEN message such as PARAM, SYNC, NEFF)"
                    )
    except UnicodeDecodeError as err:
        raise RecordingFormatError(f"{where}: not a text CARMEN log ({err.reason} at byte {err.start})") from err
    except OSError as err:
        raise RecordingFormatError(f"{where}: cannot read ({err.strerror})") from err

    used = next((k for k in LASER_PRIORITY if lasers[k]), None)
    if used is None:
        raise RecordingFormatError(f"{where}: no laser scans found (expected FLASER, ROBOTLASER1 or RAWLASER1 lines)")
    warnings = [f"ignored {len(lasers[k])} {k} line(s); using the {len(lasers[used])} {used} scans"
                for k in LASER_PRIORITY if k != used and lasers[k]]
    if used == "FLASER":
        scans = [_flaser(line, flaser_max_range, front_offset) for line in lasers[used]]
    elif used == "ROBOTLASER1":
        scans = [_robotlaser(line) for line in lasers[used]]
    else:
        scans = [_rawlaser(line, front_offset) for line in lasers[used]]
        if not odometry:
            raise RecordingFormatError(f"{where}: RAWLASER1 scans carry no pose and the log has no ODOM lines")
    return finish_recording(scans, odometry, source=where, warnings=warnings, gap_seconds=gap_seconds)


def write_carmen(path: str | os.PathLike, recording: Recording, *, host: str = "intellimove",
                 comment: str | None = None) -> Path:
    """Write ``recording`` as a CARMEN log of ``ROBOTLASER1`` lines, one per scan, that
    :func:`read_carmen` reads back: the scan's angles and range limit, no remissions, the laser's
    pose (the odometry pose composed with the scan's ``sensor_offset``) and the base's odometry
    pose, zero velocities, the scan time as both timestamps. Ranges are written in millimetres
    (3 decimals); a reading that is no return is written as the range limit (``range_max``, or
    81.83 m when it is unbounded). Every scan needs its odometry pose. Returns ``path``."""
    path = Path(path)
    lines = [f"# {comment}" if comment else "# CARMEN log written by intellimove"]
    for s in recording.scans:
        if s.odometry is None:
            raise RecordingFormatError(f"{s.source or 'scan'}: a scan without an odometry pose cannot be written "
                                       "as ROBOTLASER1")
        limit = s.range_max if math.isfinite(s.range_max) else FLASER_MAX_RANGE
        r = np.where(s.valid(), s.ranges, limit)
        x, y, th = s.odometry
        ox, oy, oth = s.sensor_offset
        c, sn = math.cos(th), math.sin(th)
        lx, ly, lth = x + c * ox - sn * oy, y + sn * ox + c * oy, math.atan2(math.sin(th + oth), math.cos(th + oth))
        n = s.ranges.size
        fov = s.angle_increment * n
        ranges = " ".join(f"{v:.3f}" for v in r.tolist())
        lines.append(f"ROBOTLASER1 0 {s.angle_min:.9f} {fov:.9f} {s.angle_increment:.9f} {limit:.3f} 0.01 0 {n} "
                     f"{ranges} 0 {lx:.6f} {ly:.6f} {lth:.6f} {x:.6f} {y:.6f} {th:.6f} 0 0 0 0 0 "
                     f"{s.timestamp:.6f} {host} {s.timestamp:.6f}")
    with path.open("w", encoding="utf-8") as handle:
        handle.write("\n".join(lines) + "\n")
    return path
