"""Place categorisation and discovery priors (see ``docs/places.md``).

* :func:`categorize_rooms` / :func:`categorise` -- a category (and a probability per
  category) for each room from its objects, geometry and neighbours;
* :func:`make_ranker` -- discovery rankers ``priors`` (default), ``embedding``, ``llm``;
* :func:`shipped_tables` -- the object-room priors built from real data, with provenance.
"""

from .categorise import categorise, categorize_rooms, room_features, train_categoriser
from .priors import PriorTables, shipped_tables
from .rankers import RANKER_NAMES, EmbeddingRanker, PriorsRanker, make_ranker

__all__ = [
    "RANKER_NAMES",
    "EmbeddingRanker",
    "PriorTables",
    "PriorsRanker",
    "categorise",
    "categorize_rooms",
    "make_ranker",
    "room_features",
    "shipped_tables",
    "train_categoriser",
]
