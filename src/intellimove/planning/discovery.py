"""Discovery: where might an object the map does not hold be?

A :class:`RoomRanker` scores the map's rooms for an object label; the planner plans to the
best room and proposes a visiting order that trades probability against travel cost.

The planner's default is :class:`intellimove.places.rankers.PriorsRanker` (object-room
priors from real data with a lexical fallback; ``intellimove.places`` also has the
``embedding`` and ``llm`` backends, see ``docs/places.md``). :class:`FurnishingRanker`
stays available: it knows what the synthetic-furnishing table puts in each room category
(``intellimove.objects.furnish``), a room's score being the number of such objects a room
of its category and area would typically hold, normalised over the map -- useful to check
the plumbing on synthetically furnished maps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from ..objects.furnish import FURNISHING
from ..semantic_map import Room


@runtime_checkable
class RoomRanker(Protocol):
    """Scores rooms for how likely they hold an object."""

    name: str

    def knows(self, label: str) -> bool:
        """Whether the ranker can say anything about ``label`` (else: unknown word)."""
        ...

    def rank(self, label: str, rooms: Sequence[Room]) -> list[tuple[int, float]]:
        """``(room id, score)`` for every room, best first; scores in [0, 1] summing to 1
        over rooms with any chance (rooms with no chance score 0)."""
        ...


def _expected_count(label: str, room: Room) -> float:
    for item in FURNISHING.get(room.category, ()):
        if item.label == label:
            return float(min(item.max_count, item.fixed + math.floor(room.area * item.per_m2)))
    return 0.0


class FurnishingRanker:
    """Scores rooms by the synthetic-furnishing table (see module docstring)."""

    name = "furnishing-table"

    def __init__(self) -> None:
        self._labels = {f.label for items in FURNISHING.values() for f in items}

    def knows(self, label: str) -> bool:
        return label in self._labels

    def rank(self, label: str, rooms: Sequence[Room]) -> list[tuple[int, float]]:
        counts = np.array([_expected_count(label, r) for r in rooms])
        total = counts.sum()
        scores = counts / total if total > 0 else np.zeros(len(rooms))
        order = sorted(range(len(rooms)), key=lambda i: (-scores[i], rooms[i].id))
        return [(rooms[i].id, float(scores[i])) for i in order]


def visiting_order(rooms: Sequence[int], scores: np.ndarray, start_cost: np.ndarray, between: np.ndarray, *,
                   min_score: float = 1e-9) -> list[int]:
    """Greedy search tour: repeatedly go to the unvisited room with the highest
    probability per unit of travel cost (+ 1 m) from where the robot is; ties go to the lower
    room id.

    ``rooms`` are room ids; ``scores[i]`` is room i's probability, ``start_cost[i]`` the cost
    from the start to it, ``between[i, j]`` from room i to room j (``inf``: unreachable).
    Rooms scoring below ``min_score`` or unreachable are left out. Returns room ids in order.
    """
    ids = np.asarray(rooms, dtype=np.int64)
    scores = np.asarray(scores, dtype=float)
    between = np.asarray(between, dtype=float)
    cost = np.asarray(start_cost, dtype=float)
    todo = (scores >= min_score) & np.isfinite(cost)
    order: list[int] = []
    while todo.any():
        rate = np.where(todo, scores / (cost + 1.0), -np.inf)
        top = rate.max()
        if top <= 0.0:
            break
        tied = np.flatnonzero(rate == top)
        i = int(tied[np.argmin(ids[tied])])
        order.append(int(ids[i]))
        todo[i] = False
        cost = between[i]
    return order
