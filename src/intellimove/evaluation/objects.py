"""Scoring a mapped object layer against the truth (for tests and benchmarks).

A mapped instance is a *true positive* when it is matched to a truth object of the same
label within ``radius`` metres; matching is one optimal assignment per label
(:func:`scipy.optimize.linear_sum_assignment` on distances), so one truth object counts once.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..core.semantic_map import ObjectInstance

#: Default distance (m) within which a mapped instance can match a truth object.
MATCH_RADIUS = 0.5


@dataclass(frozen=True)
class Matching:
    """``pairs`` of (mapped, truth, distance in m); mapped instances that matched nothing
    (false positives) and truth objects nothing matched (misses)."""

    pairs: list[tuple[ObjectInstance, ObjectInstance, float]]
    unmatched: list[ObjectInstance]
    missed: list[ObjectInstance]

    @property
    def precision(self) -> float:
        n = len(self.pairs) + len(self.unmatched)
        return len(self.pairs) / n if n else 1.0

    @property
    def recall(self) -> float:
        n = len(self.pairs) + len(self.missed)
        return len(self.pairs) / n if n else 1.0

    @property
    def rmse(self) -> float:
        """Root mean square position error (m) of the matched pairs."""
        return math.sqrt(float(np.mean([d * d for _, _, d in self.pairs]))) if self.pairs else math.nan

    @property
    def room_accuracy(self) -> float:
        """Fraction of matched pairs whose mapped room is the truth's room."""
        return float(np.mean([m.room == t.room for m, t, _ in self.pairs])) if self.pairs else math.nan


def match_objects(mapped: Iterable[ObjectInstance], truth: Iterable[ObjectInstance], *,
                  radius: float = MATCH_RADIUS) -> Matching:
    """Match ``mapped`` to ``truth`` (module docstring).

    Examples
    --------
    >>> a = ObjectInstance("chair#1", "chair", 1.0, 1.0)
    >>> m = match_objects([a], [ObjectInstance("chair#9", "chair", 1.3, 1.4)])
    >>> round(m.pairs[0][2], 3), m.precision, m.recall
    (0.5, 1.0, 1.0)
    """
    mapped, truth = list(mapped), list(truth)
    pairs, unmatched, missed = [], [], []
    for label in sorted({o.label for o in mapped} | {o.label for o in truth}):
        m = [o for o in mapped if o.label == label]
        t = [o for o in truth if o.label == label]
        if not m or not t:
            unmatched += m
            missed += t
            continue
        d = np.hypot(np.array([o.x for o in m])[:, None] - np.array([o.x for o in t])[None, :],
                     np.array([o.y for o in m])[:, None] - np.array([o.y for o in t])[None, :])
        cost = np.where(d <= radius + 1e-9, d, 1e6)
        rows, cols = linear_sum_assignment(cost)
        hit_m, hit_t = set(), set()
        for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
            if d[r, c] <= radius + 1e-9:
                pairs.append((m[r], t[c], float(d[r, c])))
                hit_m.add(r)
                hit_t.add(c)
        unmatched += [o for i, o in enumerate(m) if i not in hit_m]
        missed += [o for i, o in enumerate(t) if i not in hit_t]
    return Matching(pairs, unmatched, missed)
