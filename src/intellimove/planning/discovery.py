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

from collections.abc import Sequence

import numpy as np

#: Added to every travel cost in :func:`visiting_order` (cost units: metres for the distance
#: cost model): the larger, the more the order follows the ranking rather than proximity.
#: 20 (of 1, 5, 20) gave the best SPL of closed-loop discovery on six furnished shared floors
#: (seed 1, not the benchmark's queries; success within 3 rooms was the same for all three):
#: ``benchmarks/discovery.py``, docs/places.md.
TRAVEL_OFFSET = 20.0


def visiting_order(rooms: Sequence[int], scores: np.ndarray, start_cost: np.ndarray, between: np.ndarray, *,
                   min_score: float = 1e-9, offset: float | None = None) -> list[int]:
    """Greedy search tour: repeatedly go to the unvisited room with the highest
    probability per unit of travel cost (+ ``offset``, default :data:`TRAVEL_OFFSET`) from
    where the robot is; ties go to the lower room id.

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
    off = TRAVEL_OFFSET if offset is None else offset
    while todo.any():
        rate = np.where(todo, scores / (cost + off), -np.inf)
        top = rate.max()
        if top <= 0.0:
            break
        tied = np.flatnonzero(rate == top)
        i = int(tied[np.argmin(ids[tied])])
        order.append(int(ids[i]))
        todo[i] = False
        cost = between[i]
    return order
