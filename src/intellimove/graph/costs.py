"""Semantic costs: what a plan minimises, and per-request preferences.

A plan minimises the sum over the rooms it crosses of ``factor(room) * metres walked in the
room``. With ``kind="distance"`` the factor is 1 (metres); with ``kind="time"`` it is
``1 / speed(category)`` (seconds), speeds from :data:`DEFAULT_SPEEDS` unless given.
Preferences scale it: rooms to *avoid* cost ``avoid_factor`` times more, rooms to *forbid* and
closed doors cannot be crossed at all (the start room can always be left).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from ..core.errors import MapValueError

#: Cruise speed in m/s per room category, for ``kind="time"``: fast in open circulation,
#: slower where people sit or work. Chosen by hand; override per request.
DEFAULT_SPEEDS: Mapping[str, float] = {
    "corridor": 1.0, "lobby": 0.8, "gym": 0.7, "office": 0.5, "conference room": 0.5,
    "classroom": 0.5, "library": 0.5, "dining room": 0.5, "shop": 0.5, "living room": 0.5,
    "lab": 0.4, "kitchen": 0.4, "bathroom": 0.4, "storage": 0.4, "utility room": 0.4,
    "bedroom": 0.4, "balcony": 0.4, "stairs": 0.3, "elevator": 0.3, "room": 0.5,
}
KINDS = ("distance", "time")


@dataclass(frozen=True)
class CostModel:
    """What to minimise. Room sets hold room ids; ``closed_doors`` door ids."""

    kind: str = "distance"
    speeds: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_SPEEDS))
    avoid: frozenset[int] = frozenset()
    avoid_factor: float = 5.0
    forbid: frozenset[int] = frozenset()
    closed_doors: frozenset[int] = frozenset()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise MapValueError(f"cost kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if not (math.isfinite(self.avoid_factor) and self.avoid_factor >= 1.0):
            raise MapValueError(f"avoid_factor must be a finite number >= 1, got {self.avoid_factor}")
        for cat, v in self.speeds.items():
            if not (math.isfinite(v) and v > 0):
                raise MapValueError(f"speed for {cat!r} must be > 0 m/s, got {v}")
        object.__setattr__(self, "avoid", frozenset(self.avoid))
        object.__setattr__(self, "forbid", frozenset(self.forbid))
        object.__setattr__(self, "closed_doors", frozenset(self.closed_doors))

    @property
    def unit(self) -> str:
        return "m" if self.kind == "distance" else "s"

    def factor(self, room_id: int, category: str) -> float:
        """Cost per metre walked in room ``room_id`` (``inf`` when forbidden)."""
        if room_id in self.forbid:
            return math.inf
        f = 1.0 if self.kind == "distance" else 1.0 / self.speeds.get(category, self.speeds.get("room", 0.5))
        return f * (self.avoid_factor if room_id in self.avoid else 1.0)

    def key(self) -> tuple:
        """A hashable identity of everything that changes edge weights."""
        speeds = tuple(sorted(self.speeds.items())) if self.kind == "time" else ()
        return (self.kind, speeds, self.avoid, self.avoid_factor if self.avoid else 1.0, self.forbid,
                self.closed_doors)

    def describe(self) -> dict:
        return {"kind": self.kind, "unit": self.unit, "avoid": sorted(self.avoid), "forbid": sorted(self.forbid),
                "avoid_factor": self.avoid_factor, "closed_doors": sorted(self.closed_doors)}
