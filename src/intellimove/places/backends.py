"""The discovery backends by name: one factory that knows them all."""

from __future__ import annotations

from typing import Any

from ..core.errors import IntelliMoveError
from .rankers import EmbeddingRanker, PriorsRanker, RoomRanker

#: The backends :func:`make_ranker` builds.
RANKER_NAMES = ("priors", "embedding", "llm")


def make_ranker(name: str = "priors", **options: Any) -> RoomRanker:
    """The ranker called ``name`` (``priors``, ``embedding`` or ``llm``)."""
    if name == "priors":
        return PriorsRanker(**options)
    if name == "embedding":
        return EmbeddingRanker(**options)
    if name == "llm":
        from .llm import LLMRanker

        return LLMRanker(**options)
    raise IntelliMoveError(f"unknown ranker {name!r} (expected one of {', '.join(RANKER_NAMES)})")
