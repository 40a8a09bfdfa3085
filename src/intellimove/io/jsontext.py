"""One way to parse JSON text for every reader: all that ``json.loads`` can raise, described.

``json.loads`` raises :class:`json.JSONDecodeError` for bad syntax, a plain :class:`ValueError`
for an integer of more than ``sys.get_int_max_str_digits()`` (4300) digits, and
:class:`RecursionError` for arrays or objects nested deeper than the interpreter's recursion
limit. :func:`parse_json` turns each into :class:`JsonProblem`, which carries the 1-based line
of the fault and a one-line description; the reader then raises its own error class naming
its file.
"""

from __future__ import annotations

import json
import math
import re
import sys
from typing import Any

from ..core.errors import brief

#: Nesting deeper than this (arrays and objects) is reported as too deep; ``json`` fails near
#: the recursion limit (1000 by default), and no IntelliMove format nests more than ~10 levels.
_DEPTH_SHOWN = 500


class JsonProblem(Exception):
    """Why some JSON text cannot be parsed: ``line`` (1-based, or None) and ``message``, which
    names the line when it is known."""

    def __init__(self, message: str, line: int | None) -> None:
        super().__init__(message)
        self.message = message
        self.line = line


def _line_of(text: str, pos: int) -> int:
    return text.count("\n", 0, pos) + 1


def _deep_position(text: str) -> int:
    """Index in ``text`` of the bracket that first opens level ``_DEPTH_SHOWN`` (outside strings)."""
    depth, i, n = 0, 0, len(text)
    token = re.compile(r'"(?:[^"\\]|\\.)*"|[\[{]|[\]}]')
    while i < n:
        m = token.search(text, i)
        if m is None:
            break
        ch = m.group()
        if ch in "[{":
            depth += 1
            if depth >= _DEPTH_SHOWN:
                return m.start()
        elif ch in "]}":
            depth -= 1
        i = m.end()
    return 0


def json_problem(err: ValueError | RecursionError, text: str) -> JsonProblem:
    """The :class:`JsonProblem` of an error ``json.loads(text)`` raised."""
    if isinstance(err, json.JSONDecodeError):
        return JsonProblem(f"{err.msg} at line {err.lineno} column {err.colno}", err.lineno)
    if isinstance(err, RecursionError):
        line = _line_of(text, _deep_position(text))
        return JsonProblem(f"arrays/objects nested more than {_DEPTH_SHOWN} levels deep at line {line}", line)
    limit = sys.get_int_max_str_digits()  # the only other ValueError: an integer too long to convert
    m = re.search(rf"\d{{{limit + 1},}}", text) if limit else None
    if m is None:
        return JsonProblem(f"an integer of more than {limit} digits", None)
    line = _line_of(text, m.start())
    return JsonProblem(f"an integer of more than {limit} digits at line {line}", line)


def parse_json(text: str) -> Any:
    """``json.loads(text)``, raising :class:`JsonProblem` for anything the parser rejects."""
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as err:  # JSONDecodeError is a ValueError
        raise json_problem(err, text) from None


def show_json(value: Any, limit: int = 60) -> str:
    """A JSON value as an error message quotes it: at most ``limit`` characters, containers of
    more than 8 items (or nested ones) summarised by their length, so that no message costs
    more than a few hundred characters of formatting."""
    if isinstance(value, dict | list):
        small = len(value) <= 8 and all(
            not isinstance(v, dict | list) and not (isinstance(v, str) and len(v) > limit)
            for v in (value.values() if isinstance(value, dict) else value))
        if not small:
            kind = "object" if isinstance(value, dict) else "array"
            return f"an {kind} of {len(value)} item{'' if len(value) == 1 else 's'}"
    elif isinstance(value, str) and len(value) > limit:
        value = value[:limit]
    try:
        text = json.dumps(value)
    except (TypeError, ValueError, RecursionError):
        text = brief(value, limit)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def is_finite_number(value: Any) -> bool:
    """Whether a parsed JSON value is a number (not a bool) that is finite as a float; an
    integer too large for a float (``1e400`` written out) is not."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False
