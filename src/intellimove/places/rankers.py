"""Room rankers for discovery: where is an object the map does not hold?

Every ranker follows :class:`intellimove.planning.discovery.RoomRanker`: ``name``,
``knows(label)`` and ``rank(label, rooms) -> [(room id, score), ...]`` best first, scores in
[0, 1] summing to 1. They differ in how they get a plausibility per room *category* for a
label (:meth:`category_scores`); turning that into room scores is shared
(:func:`scores_for_rooms`).

* :class:`PriorsRanker` (``priors``, the default): the shipped tables, then a lexical
  fallback for labels no table holds -- synonyms, the head of a compound (``"coffee mug"`` ->
  ``"mug"``), table labels sharing a word, words that name a category (``"bathroom mirror"``),
  and static word vectors distilled from MiniLM (shipped, no extra);
* :class:`EmbeddingRanker` (``embedding``, extra ``[embed]``): the tables for labels they hold,
  else the MiniLM sentence embedding of the label against every table label (similarity-
  weighted nearest neighbours) and against a phrase per category
  (:data:`CATEGORY_PHRASE`, e.g. ``"objects found in a kitchen"``);
* :class:`~intellimove.places.llm.LLMRanker` (``llm``, extra ``[llm]``): asks a chat model.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from ..core.semantic_map import Room
from ..core.vocabulary import VOCABULARY, candidates, function_words_only, normal_form, words
from ..objects.furnish import FURNISHING
from .priors import PriorTables, shipped_tables

#: Score every room keeps whatever the evidence (so a search tour still visits it last).
FLOOR = 0.01
#: Plausibility of a category no source covers for the label (e.g. ``stairs`` for a mug).
UNCOVERED = 0.05
_STOP = frozenset({"a", "an", "the", "of", "for", "and", "with", "in", "on", "to", "set", "box", "item"})
#: What the embedding ranker compares an unseen label with, per category: the question it
#: answers. MiniLM similarity of object name to this phrase picks the best ProcTHOR room for
#: 73 % of its objects, to the bare category name for 63.5 % (``benchmarks/places.py``).
CATEGORY_PHRASE = "objects found in a {}"


class WordVectors(Protocol):
    """Phrase vectors for :class:`PriorsRanker`'s last fallback, like
    :class:`~.static_vectors.StaticVectors`."""

    @property
    def dims(self) -> int:
        """Length of every vector."""
        ...

    def embed(self, phrase: str) -> np.ndarray | None:
        """Unit vector of ``phrase`` (``None``: no known piece)."""
        ...

    def is_word(self, word: str) -> bool:
        """Whether ``word`` looks like a word the vectors know."""
        ...


class TextEncoder(Protocol):
    """Sentence embeddings for :class:`EmbeddingRanker`, like :class:`~.minilm.MiniLMEncoder`."""

    def encode(self, texts: Sequence[str]) -> np.ndarray:
        """One unit-length row per text."""
        ...


def scores_for_rooms(cat_scores: Mapping[str, float], rooms: Sequence[Room]) -> list[tuple[int, float]]:
    """Room scores from category plausibilities: a room of category c gets
    ``cat_scores[c]`` (``UNCOVERED`` if absent; a room of unknown category ``room`` the mean),
    plus :data:`FLOOR`, normalised over ``rooms``; best first, ties by room id."""
    if not rooms:
        return []
    mean = float(np.mean(list(cat_scores.values()))) if cat_scores else UNCOVERED
    raw = []
    for r in rooms:
        v = mean if r.category == "room" else cat_scores.get(r.category, UNCOVERED)
        raw.append(max(0.0, float(v)) + FLOOR)
    total = sum(raw)
    pairs = [(r.id, v / total) for r, v in zip(rooms, raw, strict=True)]
    return sorted(pairs, key=lambda p: (-p[1], p[0]))


def _mean_rows(rows: Sequence[tuple[float, Mapping[str, float]]]) -> dict[str, float]:
    """Weighted mean per category over the rows that cover it."""
    num: dict[str, float] = {}
    den: dict[str, float] = {}
    for w, row in rows:
        for c, v in row.items():
            num[c] = num.get(c, 0.0) + w * v
            den[c] = den.get(c, 0.0) + w
    return {c: num[c] / den[c] for c in num if den[c] > 0}


def neighbour_scores(q: np.ndarray, key_vectors: np.ndarray, rows: Sequence[Mapping[str, float]],
                     categories: Sequence[str], cat_vectors: np.ndarray, *, k: int, tau: float,
                     beta: float) -> dict[str, float]:
    """Category scores for a query vector ``q`` (unit length): the ``k`` table labels most
    similar to it vote with weights ``exp((s - s_max) / tau)`` for their plausibilities
    (weighted mean per category); the category names add ``beta * (sim - max) / 0.05`` to
    the log of that mean (+0.05). Scores are relative, the best is 1."""
    sims = key_vectors @ q
    top = np.argsort(-sims)[:k]
    w = np.exp((sims[top] - sims[top].max()) / tau)
    knn = _mean_rows([(float(wi), rows[i]) for wi, i in zip(w, top, strict=True)])
    cs = cat_vectors @ q
    cmax = float(cs.max())
    logits = {c: math.log(knn.get(c, UNCOVERED) + 0.05) + beta * (float(v) - cmax) / 0.05
              for c, v in zip(categories, cs, strict=True)}
    top_logit = max(logits.values())
    return {c: math.exp(v - top_logit) for c, v in logits.items()}


class PriorsRanker:
    """The shipped priors tables with a lexical fallback (see module docstring).

    The last step of the fallback, for a label no table, head or word matches, is the
    static word vectors (:mod:`.static_vectors`): the same nearest-neighbour vote as
    :class:`EmbeddingRanker`, on vectors that cost microseconds. They count only when every
    word of the label looks like a word (at most two WordPiece tokens), so a string of
    letters that is no word stays unknown. ``beta`` = 0 (no category-name term: without
    context, static vectors of room names mislead) and ``tau`` = 0.3 are the best on the
    Housekeep objects left out one at a time for every ``k`` of 10-40; ``k`` stays 20, as
    Housekeep cannot tell those apart (``docs/places.md``).
    """

    name = "priors"

    def __init__(self, tables: PriorTables | None = None, *,
                 vectors: WordVectors | Literal["shipped"] | None = "shipped", k: int = 20, tau: float = 0.3,
                 beta: float = 0.0) -> None:
        from .static_vectors import shipped_vectors

        self.tables = tables or shipped_tables()
        self.vectors = shipped_vectors() if vectors == "shipped" else vectors
        self.k, self.tau, self.beta = k, tau, beta
        self._keys: list[str] = []
        if self.vectors is not None:
            embedded = [(key, self.vectors.embed(key)) for key in sorted(self.tables.labels())]
            known = [(key, v) for key, v in embedded if v is not None]
            self._keys = [key for key, _ in known]
            self._key_vectors = np.stack([v for _, v in known]) if known else np.zeros((0, self.vectors.dims))
            self._rows = [self.tables.plausibility(key) for key in self._keys]
            cats = [(c, self.vectors.embed(c)) for c in self.tables.categories]
            self._cats = [c for c, v in cats if v is not None]
            self._cat_vectors = np.stack([v for c, v in cats if v is not None])
        self._coverage = {c: {c: 1.0} for c in self.tables.categories}
        self._by_word: dict[str, list[str]] = {}
        for key in self.tables.labels():
            for w in set(key.split()) - _STOP:
                self._by_word.setdefault(w, []).append(key)
        self._cache: dict[str, dict[str, float]] = {}

    def evidence(self, label: str) -> list[tuple[float, str, dict[str, float]]]:
        """``(weight, what, plausibilities)`` the tables give for ``label``: the label itself
        (alone, when a table holds it), else compound heads, labels sharing a word, and
        words naming a category. Nothing for a phrase of function words alone (``"in"``,
        ``"the"``: :func:`~intellimove.core.vocabulary.function_words_only`), which names no
        object even where word vectors know its words."""
        if function_words_only(label):
            return []
        tables = self.tables
        cands = candidates(label)
        if cands and tables.knows(cands[0][0]):
            return [(1.0, cands[0][0], tables.plausibility(cands[0][0]))]
        key = normal_form(label)
        if key != (cands[0][0] if cands else "") and tables.knows(key):
            return [(1.0, key, tables.plausibility(key))]
        out: list[tuple[float, str, dict[str, float]]] = []
        for cand, weight in cands[1:]:
            if tables.knows(cand):
                out.append((weight, cand, tables.plausibility(cand)))
                break  # the longest known head says most
        ws = [w for w in key.split() if w not in _STOP]
        seen = {o for _, o, _ in out}
        for w in ws:
            for other in self._by_word.get(w, ()):
                if other in seen:
                    continue
                seen.add(other)
                shared = len(set(ws) & set(other.split()))
                out.append((0.4 * shared / max(len(ws), len(other.split())), other, tables.plausibility(other)))
        phrase = " ".join(words(label))
        for cat in VOCABULARY:
            if cat != "room" and (f" {cat} " in f" {phrase} " or f" {cat} " in f" {key} "):
                out.append((1.0, f"category {cat}", {cat: 1.0}))
        if self._keys and self.vectors is not None:  # (keys come from the vectors)
            ws = words(label)
            q = self.vectors.embed(label) if ws and all(self.vectors.is_word(w) for w in ws) else None
            if q is not None:
                scores = neighbour_scores(q, self._key_vectors, self._rows, self._cats, self._cat_vectors,
                                          k=self.k, tau=self.tau, beta=self.beta)
                out.append((0.5 if out else 1.0, "word vectors", scores))
        return out

    def category_scores(self, label: str) -> dict[str, float]:
        """``{category: plausibility in [0, 1]}`` for ``label`` (empty when nothing is known)."""
        hit = self._cache.get(label)
        if hit is None:
            hit = self._cache[label] = _mean_rows([(w, row) for w, _, row in self.evidence(label)])
        return hit

    def knows(self, label: str) -> bool:
        return bool(self.category_scores(label))

    def rank(self, label: str, rooms: Sequence[Room]) -> list[tuple[int, float]]:
        return scores_for_rooms(self.category_scores(label), rooms)


class EmbeddingRanker:
    """Tables for labels they hold, else MiniLM nearest neighbours (see module docstring).

    For an unseen label with embedding q: the ``k`` table labels most similar to q (cosine)
    vote with weights ``exp((s - s_max) / tau)`` for their plausibilities; the categories
    vote through ``beta * (sim(q, phrase) - max) / 0.05`` added to the log of that mean, the
    phrase being :data:`CATEGORY_PHRASE` of the category. ``beta`` = 0.02 is the best of
    {0, 0.02, 0.05, 0.1} on the Housekeep objects, left out one at a time (``docs/places.md``).
    The encoder and the table-label embeddings are computed once per process.
    """

    name = "embedding"

    def __init__(self, tables: PriorTables | None = None, *, k: int = 20, tau: float = 0.1,
                 beta: float = 0.02, encoder: TextEncoder | None = None, cache_queries: bool = True) -> None:
        from .minilm import load_encoder

        self.tables = tables or shipped_tables()
        self.encoder = encoder or load_encoder()
        self.k, self.tau, self.beta = k, tau, beta
        self.cache_queries = cache_queries
        self.keys = sorted(self.tables.labels())
        self.key_vectors = _vectors(self.encoder, self.keys)
        self.categories = [c for c in self.tables.categories]
        self.cat_vectors = _vectors(self.encoder, [CATEGORY_PHRASE.format(c) for c in self.categories])
        self._rows = [self.tables.plausibility(k) for k in self.keys]
        self._cache: dict[str, dict[str, float]] = {}

    def category_scores(self, label: str) -> dict[str, float]:
        hit = self._cache.get(label) if self.cache_queries else None
        if hit is not None:
            return hit
        key = normal_form(label)
        if self.tables.knows(key):
            out = self.tables.plausibility(key)
        else:
            text = " ".join(words(label)) or label
            q = _vectors(self.encoder, [text])[0] if self.cache_queries else self.encoder.encode([text])[0]
            out = neighbour_scores(q, self.key_vectors, self._rows, self.categories, self.cat_vectors,
                                   k=self.k, tau=self.tau, beta=self.beta)
        if self.cache_queries:
            self._cache[label] = out
        return out

    def knows(self, label: str) -> bool:
        """Whether ``label`` has a word that is no function word (the encoder embeds any text)."""
        return not function_words_only(label)

    def rank(self, label: str, rooms: Sequence[Room]) -> list[tuple[int, float]]:
        return scores_for_rooms(self.category_scores(label), rooms)


_VEC_LOCK = threading.Lock()
_VEC_CACHE: dict[tuple[int, str], np.ndarray] = {}


def _vectors(encoder: TextEncoder, texts: Sequence[str]) -> np.ndarray:
    """Embeddings of ``texts``, each computed once per encoder and process."""
    with _VEC_LOCK:
        todo = [t for t in dict.fromkeys(texts) if (id(encoder), t) not in _VEC_CACHE]
        if todo:
            for t, v in zip(todo, encoder.encode(todo), strict=True):
                _VEC_CACHE[(id(encoder), t)] = v
        return np.stack([_VEC_CACHE[(id(encoder), t)] for t in texts]) if texts else np.zeros((0, 0))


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
