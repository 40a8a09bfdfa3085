"""Existence of a mapped instance: a binary Bayes filter in log-odds, like an occupancy cell.

Each frame in which an instance is detected adds ``hit = ln(p_detect / p_false)``; each
frame in which it was *expected in view* — inside the field of view and range, not hidden
behind walls on the grid — but not detected adds ``miss = ln((1 - p_detect) / (1 - p_false))``.
``p_detect`` is the probability that the detector reports an object it has in view,
``p_false`` the probability that a detection at an instance's place is spurious. A frame that
had the instance in view only with probability ``q`` (its place near the edge of the view or
the range) adds :meth:`ExistenceModel.partial_miss`, ``ln((1 - q p_detect) / (1 - q p_false))``:
the full miss at ``q = 1``, nothing at ``q = 0``. Frames that could not have seen the instance
change nothing.

An instance is *confirmed* (it enters the map) once it has ``min_hits`` detections and its
log-odds reach ``confirm``; it is *deleted* (and leaves the map, if it was in it) when they
fall below ``delete``. Log-odds are capped at ``maximum``, which bounds how many misses in a
row remove even a long-known object: ``ceil((maximum - delete) / -miss)`` (6 by default) —
and the chance that a present object is missed that often in a row, ``(1 - p_detect)^6``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import MapValueError


@dataclass(frozen=True)
class ExistenceModel:
    """Parameters of the filter (probabilities in (0, 1); thresholds in log-odds)."""

    p_detect: float = 0.9
    p_false: float = 0.1
    confirm: float = 4.0
    delete: float = -2.2
    maximum: float = 9.0
    min_hits: int = 3

    def __post_init__(self) -> None:
        for name in ("p_detect", "p_false"):
            v = getattr(self, name)
            if not 0.0 < v < 1.0:
                raise MapValueError(f"{name} must lie strictly between 0 and 1, got {v}")
        if self.p_detect <= self.p_false:
            raise MapValueError(f"p_detect ({self.p_detect}) must exceed p_false ({self.p_false}): "
                                "otherwise a detection would be evidence against an object")
        if not self.delete < self.confirm <= self.maximum:
            raise MapValueError(f"thresholds must satisfy delete < confirm <= maximum, got {self.delete}, "
                                f"{self.confirm}, {self.maximum}")
        if self.min_hits < 2:
            raise MapValueError(f"min_hits must be >= 2 (nothing seen once is confirmed), got {self.min_hits}")

    @property
    def hit(self) -> float:
        """Log-odds added by a detection."""
        return math.log(self.p_detect / self.p_false)

    @property
    def miss(self) -> float:
        """Log-odds added (a negative number) by a frame that should have seen the instance but did not."""
        return math.log((1.0 - self.p_detect) / (1.0 - self.p_false))

    def partial_miss(self, q: np.ndarray) -> np.ndarray:
        """Log-odds added (<= 0) by a frame that had the instance in view with probability
        ``q`` (in [0, 1]) and did not detect it; ``partial_miss(1) == miss``."""
        q = np.asarray(q, dtype=float)
        return np.log1p(-q * self.p_detect) - np.log1p(-q * self.p_false)

    @property
    def misses_to_delete(self) -> int:
        """Misses in a row that delete an instance at the cap."""
        return math.ceil((self.maximum - self.delete) / -self.miss)

    @staticmethod
    def probability(logodds: float) -> float:
        """``P(exists)`` of a log-odds value."""
        return 1.0 / (1.0 + math.exp(-logodds))
