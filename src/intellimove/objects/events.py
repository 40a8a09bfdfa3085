"""What the object mapper reports: :class:`MapEvent` per change of the object layer, and
:func:`summarise`, what a whole run changed, for people."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from ..core.semantic_map import ObjectInstance


class EventKind(StrEnum):
    ADDED = "added"  # a new instance entered the map
    MERGED = "merged"  # a duplicate instance (``other``) was fused into ``id``
    MOVED = "moved"  # instance ``id`` is now at (x, y), it was at ``origin``
    REMOVED = "removed"  # instance ``id`` was expected in view but not seen, and left the map


@dataclass(frozen=True)
class MapEvent:
    """A change of the object layer, at ``frame`` (its number) and ``time`` (s); positions
    are map frame (m). For ``moved``: ``origin`` is where it was, ``other`` the id the new
    place had been added under (if it had been). For ``merged``: ``other`` is the duplicate."""

    kind: EventKind
    frame: int
    time: float
    id: str
    label: str
    x: float
    y: float
    room: int | None
    other: str | None = None
    origin: tuple[float, float] | None = None


def summarise(before: dict[str, ObjectInstance], after: dict[str, ObjectInstance], events: list[MapEvent], *,
              moved_at: float = 0.5) -> dict[str, list[Any]]:
    """What a run changed in an object layer, for people: ``added`` (ids new in ``after``),
    ``removed`` (ids gone), ``moved`` (ids whose position changed by more than ``moved_at``
    metres: ``(id, from, to)``), ``merged`` (duplicates fused: ``(kept id, fused id)``),
    ``updated`` (ids re-observed that stayed within ``moved_at``) and ``unchanged``."""
    added = sorted(set(after) - set(before))
    removed = sorted(set(before) - set(after))
    moved, updated, unchanged = [], [], []
    for oid in sorted(set(before) & set(after)):
        a, b = before[oid], after[oid]
        if a == b:
            unchanged.append(oid)
        elif math.hypot(a.x - b.x, a.y - b.y) > moved_at:
            moved.append((oid, a, b))
        else:
            updated.append(oid)
    merged = [(e.id, e.other) for e in events if e.kind is EventKind.MERGED]
    return {"added": added, "removed": removed, "moved": moved, "merged": merged, "updated": updated,
            "unchanged": unchanged}
