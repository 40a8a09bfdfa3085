"""The exception family of IntelliMove.

Every error the library raises on purpose derives from :class:`IntelliMoveError`, and its
message names the file, field or goal at fault and what was expected. The CLI prints the
message as one line on stderr and exits with code 2.
"""

from __future__ import annotations


class IntelliMoveError(Exception):
    """Base class of every error IntelliMove raises on purpose."""


class MapFormatError(IntelliMoveError):
    """A map file (map_server YAML/image, floor plan, bundle) is missing, corrupt or inconsistent."""


class MapValueError(IntelliMoveError, ValueError):
    """A value passed to the library breaks a documented invariant (shape, range, id)."""


class GoalNotFound(IntelliMoveError):
    """A goal names nothing the map holds."""


class NoPathError(IntelliMoveError):
    """The goal exists but cannot be reached from the start."""


class MissingExtraError(IntelliMoveError):
    """An optional part was asked for but its extra is not installed."""


class DetectionFormatError(IntelliMoveError):
    """A detections file (JSON Lines) holds a malformed line; the message names file, line and field."""


class RecordingFormatError(IntelliMoveError):
    """A sensor recording (CARMEN log, ROS bag, relations file) is missing, malformed or lacks a stream."""


class SlamError(IntelliMoveError):
    """Mapping from a recording cannot proceed (e.g. no usable laser returns)."""
