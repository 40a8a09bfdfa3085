"""Detections as JSON Lines: one detection per line (``docs/objects.md`` is the reference).

::

    {"format": "intellimove-detections", "version": 1}                      optional header
    {"time": 0.25, "frame": 1, "sensor": {"x": 2.0, "y": 1.5, "yaw": 0.0, "fov": 1.5708, "range": 4.0},
     "label": "chair", "confidence": 0.9, "position": {"frame": "sensor", "range": 2.1, "bearing": 0.3},
     "covariance": [[0.01, 0.0], [0.0, 0.0004]], "size": [0.5, 0.5, 0.9]}
    {"time": 0.5, "frame": 2, "sensor": {"x": 2.1, "y": 1.5, "yaw": 0.0, "fov": 1.5708, "range": 4.0}}

Lines that share a ``frame`` number (or, in files without frame numbers, a ``time``) form one
frame; a line without a ``label`` declares a frame in which nothing was detected. Every
malformed line raises :class:`~intellimove.core.errors.DetectionFormatError` naming the file, the
line number and the field — or, with ``skip_invalid=True``, is skipped and listed in
:attr:`DetectionLog.skipped`, so a run never drops a line without saying so.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.detections import Detection, Frame, Sensor, rotate_cov
from ..core.errors import DetectionFormatError, MapValueError, brief
from .atomic import atomic_file
from .jsontext import json_problem, show_json

FORMAT = "intellimove-detections"
VERSION = 1
#: How a writer expresses positions: map frame, sensor-frame x/y, or sensor-frame range/bearing.
POSITION_MODES = ("map", "sensor-xy", "sensor-polar")

_RECORD_KEYS = {"time", "frame", "sensor", "label", "confidence", "position", "covariance", "size", "extra"}
_SENSOR_KEYS = {"x", "y", "yaw", "fov", "range", "min_range"}
_POSITION_KEYS = {"frame", "x", "y", "range", "bearing"}


@dataclass(frozen=True)
class LineError:
    """A line that was skipped, and why."""

    line: int
    message: str


@dataclass
class DetectionLog:
    """Everything read from one detections file."""

    path: Path
    frames: list[Frame]
    header: dict[str, Any]
    lines: int
    skipped: list[LineError] = field(default_factory=list)

    @property
    def n_detections(self) -> int:
        return sum(len(f.detections) for f in self.frames)


class _Bad(Exception):
    def __init__(self, field: str, expected: str, got: Any = None, *, shown: str | None = None) -> None:
        if shown is None:
            shown = "nothing" if got is _MISSING else _show(got)
        super().__init__(f"{field}: expected {expected}, got {shown}")


_MISSING = object()


def _show(value: Any) -> str:
    return show_json(value)


def _finite(v: Any) -> bool:
    """A JSON number that is finite as a float (not a bool; a 400-digit integer is not)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _number(obj: dict, key: str, where: str, *, default: Any = _MISSING, minimum: float | None = None,
            maximum: float | None = None, above: float | None = None) -> float:
    v = obj.get(key, _MISSING)
    if v is _MISSING and default is not _MISSING:
        return default
    name = f"{where}.{key}" if where else key
    if not _finite(v):
        raise _Bad(name, "a finite number", v)
    if minimum is not None and v < minimum:
        raise _Bad(name, f"a number >= {minimum}", v)
    if above is not None and v <= above:
        raise _Bad(name, f"a number > {above}", v)
    if maximum is not None and v > maximum:
        raise _Bad(name, f"a number <= {maximum:.6g}", v)
    return float(v)


def _unknown_keys(obj: dict, allowed: set[str], where: str) -> None:
    extra = sorted(set(obj) - allowed)
    if extra:
        name = f"{where}.{extra[0]}" if where else extra[0]
        raise _Bad(name, f"one of the known fields ({', '.join(sorted(allowed))})",
                   shown=f"unknown field {brief(extra[0])}")


def _sensor(rec: dict) -> Sensor:
    s = rec.get("sensor", _MISSING)
    if not isinstance(s, dict):
        raise _Bad("sensor", "an object with x, y, yaw, fov, range", s)
    _unknown_keys(s, _SENSOR_KEYS, "sensor")
    x, y, yaw = _number(s, "x", "sensor"), _number(s, "y", "sensor"), _number(s, "yaw", "sensor")
    fov = _number(s, "fov", "sensor", above=0.0, maximum=2 * math.pi + 1e-9)
    rng = _number(s, "range", "sensor", above=0.0)
    min_range = _number(s, "min_range", "sensor", default=0.0, minimum=0.0)
    if min_range >= rng:
        raise _Bad("sensor.min_range", f"a number below sensor.range ({rng})", min_range)
    return Sensor(x, y, yaw, fov, rng, min_range)


def _matrix2(v: Any, name: str) -> tuple[float, float, float]:
    ok = (isinstance(v, list) and len(v) == 2 and all(isinstance(r, list) and len(r) == 2 for r in v)
          and all(_finite(x) for r in v for x in r))
    if not ok:
        raise _Bad(name, "a 2x2 list of finite numbers [[a, b], [b, c]]", v)
    (a, b), (b2, c) = v
    if abs(b - b2) > 1e-9 * max(1.0, abs(b)):
        raise _Bad(name, "a symmetric matrix", v)
    if a <= 0 or c <= 0 or a * c - b * b <= 0:
        raise _Bad(name, "a positive definite matrix", v)
    return float(a), float(b), float(c)


def _detection(rec: dict, sensor: Sensor, line: int) -> Detection | None:
    label = rec.get("label")
    if label is None:
        for key in ("position", "confidence", "covariance", "size"):
            if key in rec:
                raise _Bad("label", f"a label (the line gives a {key})", shown="nothing")
        return None
    if not isinstance(label, str) or not label.strip():
        raise _Bad("label", "a non-empty string", label)
    label = " ".join(label.split())
    confidence = _number(rec, "confidence", "", default=1.0, minimum=0.0, maximum=1.0)
    size = rec.get("size")
    if size is not None:
        if (not isinstance(size, list) or len(size) != 3
                or any(not _finite(v) or v < 0 for v in size)):
            raise _Bad("size", "[length, width, height]: three finite numbers >= 0 (m)", size)
        size = tuple(float(v) for v in size)
    pos = rec.get("position", _MISSING)
    if not isinstance(pos, dict):
        raise _Bad("position", 'an object {"frame": "map"|"sensor", "x", "y"} or {"frame": "sensor", '
                   '"range", "bearing"}', pos)
    _unknown_keys(pos, _POSITION_KEYS, "position")
    frame = pos.get("frame", _MISSING)
    if frame not in ("map", "sensor"):
        raise _Bad("position.frame", '"map" or "sensor"', frame)
    cov_v = rec.get("covariance")
    cov = None if cov_v is None else _matrix2(cov_v, "covariance")
    polar = "range" in pos or "bearing" in pos
    if polar and ("x" in pos or "y" in pos):
        raise _Bad("position", "either x and y or range and bearing", shown="both")
    if polar:
        if frame == "map":
            raise _Bad("position.frame", '"sensor" for range and bearing', frame)
        r = _number(pos, "range", "position", minimum=0.0)
        b = _number(pos, "bearing", "position")
        return Detection.from_range_bearing(sensor, label, r, b, cov=cov, confidence=confidence, size=size,
                                            line=line)
    x, y = _number(pos, "x", "position"), _number(pos, "y", "position")
    if frame == "map":
        return Detection(label, x, y, cov, confidence, size, line)
    return Detection.from_sensor_xy(sensor, label, x, y, cov=cov, confidence=confidence, size=size, line=line)


@dataclass
class _Open:
    key: Any
    index: int
    time: float
    sensor: Sensor
    line: int
    detections: list[Detection]

    def close(self) -> Frame:
        return Frame(self.index, self.time, self.sensor, tuple(self.detections), self.line)


def iter_detections(path: str | os.PathLike, *, skip_invalid: bool = False,
                    skipped: list[LineError] | None = None, header: dict | None = None,
                    progress: Callable[[int], None] | None = None,
                    counts: dict[str, int] | None = None) -> Iterator[Frame]:
    """Frames of a detections file, one at a time (see :func:`read_detections`).

    ``skipped`` (a list) receives the lines skipped with ``skip_invalid``; ``header`` (a dict)
    receives the header line's fields; ``progress`` is called with the bytes read so far;
    ``counts`` (a dict) receives ``lines``, the number of lines read.
    """
    path = Path(path)
    if not path.is_file():
        raise DetectionFormatError(f"{path}: detections file does not exist")
    try:
        handle = path.open("rb")
    except OSError as err:
        raise DetectionFormatError(f"{path}: cannot read ({err.strerror})") from err
    with handle:
        yield from iter_detection_lines(handle, str(path), skip_invalid=skip_invalid, skipped=skipped, header=header,
                                        progress=progress, counts=counts)


def parse_detections(text: str | bytes, where: str) -> list[Frame]:
    """The frames of detections given as JSON Lines text (a request body, say); errors name
    ``where`` and the line: ``"request body:3: label: expected ..."``."""
    data = text.encode("utf-8") if isinstance(text, str) else text
    return list(iter_detection_lines(data.splitlines(keepends=True), where))


def iter_detection_lines(lines: Iterable[bytes], where: str, *, skip_invalid: bool = False,
                         skipped: list[LineError] | None = None, header: dict | None = None,
                         progress: Callable[[int], None] | None = None,
                         counts: dict[str, int] | None = None) -> Iterator[Frame]:
    """Frames of detections read from ``lines`` (bytes, one record each), as
    :func:`iter_detections` reads a file; errors name ``where`` and the line number."""
    mode: str | None = None  # "frame" (records carry frame numbers) or "time"
    current: _Open | None = None
    last_key: Any = None
    last_time = -math.inf
    seen_record = False
    done = 0
    for lineno, raw in enumerate(lines, start=1):
        done += len(raw)
        if counts is not None:
            counts["lines"] = lineno
        if progress is not None and lineno % 1000 == 0:
            progress(done)
        try:
            text = raw.decode("utf-8").strip()
        except UnicodeDecodeError as err:
            problem = f"not UTF-8 text ({err.reason} at byte {err.start})"
            if not skip_invalid:
                raise DetectionFormatError(f"{where}:{lineno}: {problem}") from None
            if skipped is not None:
                skipped.append(LineError(lineno, problem))
            continue
        if not text:
            continue
        try:
            try:
                rec = json.loads(text)
            except json.JSONDecodeError as err:
                raise _Bad("(line)", "one JSON object", shown=f"invalid JSON ({err.msg} at column {err.colno})")\
                    from None
            except (ValueError, RecursionError) as err:
                raise _Bad("(line)", "one JSON object",
                           shown=f"invalid JSON ({json_problem(err, text).message})") from None
            if not isinstance(rec, dict):
                raise _Bad("(line)", "one JSON object", rec)
            if "format" in rec:
                if seen_record:
                    raise _Bad("format", "the header to be the first line", shown=f"it on line {lineno}")
                if rec["format"] != FORMAT:
                    raise _Bad("format", f'"{FORMAT}"', rec["format"])
                if rec.get("version") != VERSION:
                    raise _Bad("version", f"{VERSION} (this IntelliMove reads version {VERSION})",
                               rec.get("version", _MISSING))
                seen_record = True
                if header is not None:
                    header.update(rec)
                continue
            seen_record = True
            _unknown_keys(rec, _RECORD_KEYS, "")
            time = _number(rec, "time", "")
            if mode is None:
                mode = "frame" if "frame" in rec else "time"
            if mode == "frame":
                number = rec.get("frame", _MISSING)
                if isinstance(number, bool) or not isinstance(number, int):
                    raise _Bad("frame", "an integer frame number (the file's first record has one)", number)
                frame: int | None = number
                key: float = number  # frames are told apart by frame number, else by time (s)
            else:
                if "frame" in rec:
                    raise _Bad("frame", "no frame number (the file's first record has none: frames are "
                               "told apart by time)", rec["frame"])
                frame, key = None, time
            sensor = _sensor(rec)
            if current is not None and key == current.key:
                if time != current.time:
                    raise _Bad("time", f"{current.time} like line {current.line} of the same frame", time)
                if sensor != current.sensor:
                    raise _Bad("sensor", f"the sensor of line {current.line}, which starts the same frame",
                               rec.get("sensor"))
                det = _detection(rec, sensor, lineno)
                if det is not None:
                    current.detections.append(det)
                continue
            if last_key is not None and key <= last_key:
                what = "frame numbers" if mode == "frame" else "times"
                raise _Bad(mode, f"{what} that increase from frame to frame (last was {last_key})", key)
            if time < last_time:
                raise _Bad("time", f"times that never decrease (last frame was at {last_time})", time)
            det = _detection(rec, sensor, lineno)
        except (_Bad, MapValueError) as err:
            problem = str(err)
            if not skip_invalid:
                raise DetectionFormatError(f"{where}:{lineno}: {problem}") from None
            if skipped is not None:
                skipped.append(LineError(lineno, problem))
            continue
        if current is not None:
            yield current.close()
        index = frame if frame is not None else (0 if current is None else current.index + 1)
        current = _Open(key, index, time, sensor, lineno, [] if det is None else [det])
        last_key, last_time = key, time
    if progress is not None:
        progress(done)
    if current is not None:
        yield current.close()


def read_detections(path: str | os.PathLike, *, skip_invalid: bool = False,
                    progress: Callable[[int], None] | None = None) -> DetectionLog:
    """Read a whole detections file.

    Raises :class:`DetectionFormatError` ("FILE:LINE: field: expected ..., got ...") at the
    first malformed line, before anything is returned; with ``skip_invalid`` malformed lines
    are skipped instead and listed in :attr:`DetectionLog.skipped`.
    """
    skipped: list[LineError] = []
    header: dict[str, Any] = {}
    counts = {"lines": 0}
    frames = list(iter_detections(path, skip_invalid=skip_invalid, skipped=skipped, header=header,
                                  progress=progress, counts=counts))
    return DetectionLog(Path(path), frames, header, counts["lines"], skipped)


# --- writing ---------------------------------------------------------------------------
def _r(v: float, digits: int) -> float:
    out = round(float(v), digits)
    return 0.0 if out == 0 else out


def frame_records(frame: Frame, *, position: str = "sensor-polar", digits: int = 6) -> list[dict[str, Any]]:
    """The JSON records (one per detection, or one declaring an empty frame) of ``frame``,
    with positions and covariances expressed as ``position`` says (:data:`POSITION_MODES`)."""
    if position not in POSITION_MODES:
        raise MapValueError(f"position mode must be one of {', '.join(POSITION_MODES)}, got {brief(position)}")
    s = frame.sensor
    sensor = {"x": _r(s.x, digits), "y": _r(s.y, digits), "yaw": _r(s.yaw, digits), "fov": _r(s.fov, digits),
              "range": _r(s.range, digits)}
    if s.min_range:
        sensor["min_range"] = _r(s.min_range, digits)
    base = {"time": _r(frame.time, digits), "frame": frame.index, "sensor": sensor}
    if not frame.detections:
        return [base]
    out = []
    c, sn = math.cos(s.yaw), math.sin(s.yaw)
    for d in frame.detections:
        rec = dict(base)
        rec["label"] = d.label
        rec["confidence"] = _r(d.confidence, digits)
        cov = d.cov
        if position == "map":
            rec["position"] = {"frame": "map", "x": _r(d.x, digits), "y": _r(d.y, digits)}
        elif position == "sensor-xy":
            x, y = s.to_sensor(d.x, d.y)
            rec["position"] = {"frame": "sensor", "x": _r(x, digits), "y": _r(y, digits)}
            if cov is not None:
                cov = rotate_cov(cov, np.array([[c, sn], [-sn, c]]))
        else:
            r, b = s.range_bearing(d.x, d.y)
            r, b = float(r), float(b)
            rec["position"] = {"frame": "sensor", "range": _r(r, digits), "bearing": _r(b, digits)}
            if cov is not None:
                h = s.yaw + b
                jac = np.array([[math.cos(h), -r * math.sin(h)], [math.sin(h), r * math.cos(h)]])
                if r < 1e-9:
                    raise MapValueError(f"detection of {brief(d.label)} lies on the sensor: no bearing to write")
                cov = rotate_cov(cov, np.linalg.inv(jac))
        if cov is not None:
            rec["covariance"] = [[float(f"{cov[0]:.{digits}g}"), float(f"{cov[1]:.{digits}g}")],
                                 [float(f"{cov[1]:.{digits}g}"), float(f"{cov[2]:.{digits}g}")]]
        if d.size is not None:
            rec["size"] = [_r(v, digits) for v in d.size]
        out.append(rec)
    return out


def write_detections(path: str | os.PathLike, frames: Iterable[Frame], *, position: str = "sensor-polar",
                     header: dict[str, Any] | None = None, digits: int = 6) -> int:
    """Write ``frames`` as a detections file (atomically: a temporary file renamed into place).

    ``header`` adds metadata to the header line. Returns the number of lines written.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise DetectionFormatError(f"{path}: folder {path.parent} does not exist")
    n = 0
    with atomic_file(path, "w") as handle:
        head = {"format": FORMAT, "version": VERSION, **(header or {})}
        handle.write(json.dumps(head, allow_nan=False) + "\n")
        n += 1
        for frame in frames:
            for rec in frame_records(frame, position=position, digits=digits):
                handle.write(json.dumps(rec, allow_nan=False) + "\n")
                n += 1
    return n
