"""The exception family of IntelliMove.

Every error the library raises on purpose derives from :class:`IntelliMoveError`, and its
message names the file, field or goal at fault and what was expected. The CLI prints the
message as one line on stderr and exits with code 2.
"""

from __future__ import annotations

from collections.abc import Callable


class IntelliMoveError(Exception):
    """Base class of every error IntelliMove raises on purpose."""


class MapFormatError(IntelliMoveError):
    """A map file (map_server YAML/image, floor plan, bundle) is missing, corrupt or inconsistent."""


class MapValueError(IntelliMoveError, ValueError):
    """A value passed to the library breaks a documented invariant (shape, range, id)."""


class UnknownIdError(MapValueError):
    """An id (room, door, object, floor, connector) that the map does not hold."""


class GoalNotFound(IntelliMoveError):
    """A goal names nothing the map holds.

    ``hint``, when given, makes the end of the message (the closest names) when the message is
    first read, not when the error is raised: a building asks every floor for a goal and reads
    only the messages of a goal no floor knows, and the suggestions cost milliseconds."""

    def __init__(self, message: str, hint: Callable[[], str] | None = None) -> None:
        super().__init__(message)
        self._hint = hint

    def __str__(self) -> str:
        if self._hint is not None:
            self.args = (self.args[0] + self._hint(),)
            self._hint = None
        return str(self.args[0]) if self.args else ""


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



def _small_scalar(value: object) -> bool:
    """Whether ``value`` is a number, bool, None or a string of at most 20 characters."""
    if isinstance(value, str):
        return len(value) <= 20
    if isinstance(value, bool) or value is None or isinstance(value, float):
        return True
    return isinstance(value, int) and value.bit_length() <= 64


def brief(value: object, limit: int = 80) -> str:
    """``repr(value)`` for an error message, at most ``limit`` characters (cut with ``...``).

    Never formats an unbounded value whole: a container is shown whole only when it holds at
    most 8 small scalars, otherwise by type and length, before any ``repr`` is taken (so a
    YAML alias bomb of 9**9 items costs nothing); strings are cut before ``repr`` and huge
    integers are summarised by their digit count. Use it for every piece of input an error
    message quotes.
    """
    shown: str
    if isinstance(value, str | bytes):
        shown = repr(value[: limit + 1])
    elif isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 256:
        shown = f"<an integer of about {int(value.bit_length() * 0.30103)} digits>"
    elif _small_scalar(value) or isinstance(value, int):
        shown = repr(value)
    elif isinstance(value, list | tuple | dict | set | frozenset):
        items = list(value.items()) if isinstance(value, dict) else list(value) if len(value) <= 8 else []
        flat = [x for kv in items for x in kv] if isinstance(value, dict) else items
        if 0 < len(value) <= 8 and all(_small_scalar(x) for x in flat):
            shown = repr(value)
        else:
            shown = f"<a {type(value).__name__} of {len(value)} item{'' if len(value) == 1 else 's'}>"
    else:
        shown = f"<{type(value).__name__}>"
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."
