"""Place categorization and discovery priors (see ``docs/places.md``).

* :func:`categorize_rooms` / :func:`categorize` -- a category (and a probability per
  category) for each room from its objects, geometry and neighbours;
* :func:`make_ranker` -- discovery rankers ``priors`` (default), ``embedding``, ``llm``;
* :func:`shipped_tables` -- the object-room priors built from real data, with provenance.

Names are imported on first use, so ``import intellimove.places.rankers`` does not pull in
the categorizer's scipy/OpenCV imports.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "categorize": "categorize", "categorize_rooms": "categorize", "room_features": "categorize",
    "train_categorizer": "categorize", "PriorTables": "priors", "shipped_tables": "priors",
    "RANKER_NAMES": "backends", "make_ranker": "backends", "EmbeddingRanker": "rankers", "PriorsRanker": "rankers",
    "FurnishingRanker": "rankers", "RoomRanker": "rankers",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'intellimove.places' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{module}", __name__), name)
