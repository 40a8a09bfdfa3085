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
import weakref
from collections.abc import Mapping, Sequence
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from ..core.semantic_map import Room
from ..core.vocabulary import PASSAGES, VOCABULARY, candidates, function_words_only, normal_form, words
from ..objects.furnish import FURNISHING
from .phrase_vectors import PhraseVectors
from .priors import PriorTables, shipped_tables
from .wordnet import LEXNAMES, WordNetNouns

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
    ``cat_scores[c]`` plus :data:`FLOOR`, normalised over ``rooms``; best first, ties by room id.
    A category absent from ``cat_scores`` gets :data:`UNCOVERED`, except the passages
    (:data:`~intellimove.core.vocabulary.PASSAGES`: no table covers them and things are not
    kept there), which get the floor alone; a room of the generic category ``room`` the mean."""
    if not rooms:
        return []
    # relative to the best category at hand, so the floor does not drown a weak but clear order
    top = max((cat_scores[r.category] for r in rooms if r.category in cat_scores), default=0.0)
    scale = 1.0 / top if top > 0 else 1.0
    mean = float(np.mean(list(cat_scores.values()))) if cat_scores else UNCOVERED
    raw = []
    for r in rooms:
        absent = 0.0 if r.category in PASSAGES else UNCOVERED
        v = mean * scale if r.category == "room" else cat_scores[r.category] * scale \
            if r.category in cat_scores else absent
        raw.append(min(1.0, max(0.0, float(v))) + FLOOR)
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


def knn_vote(sims: np.ndarray, rows: Sequence[Mapping[str, float]], *, k: int, tau: float,
             strength: np.ndarray | None = None) -> dict[str, float]:
    """Category plausibilities voted by the ``k`` rows most similar to a query: weights
    ``strength * exp((s - s_max) / tau)`` of similarity ``s``, weighted mean per category
    over the rows that cover it. Empty when there are no rows."""
    if len(sims) == 0:
        return {}
    top = np.argsort(-sims, kind="stable")[:k]
    w = np.exp((sims[top] - sims[top].max()) / tau)
    if strength is not None:
        w = w * strength[top]
    return _mean_rows([(float(wi), rows[i]) for wi, i in zip(w, top, strict=True)])


def combine(parts: Sequence[tuple[float, Mapping[str, float]]], categories: Sequence[str]) -> dict[str, float]:
    """Log-linear pool of category plausibilities: ``exp(sum w_s log(p_s(c) + UNCOVERED))``
    over the sources (a category a source does not cover counts as ``UNCOVERED`` there),
    scaled so the best category is 1. Empty when no source says anything."""
    parts = [(w, p) for w, p in parts if p and w > 0]
    if not parts:
        return {}
    cats = [c for c in categories if any(c in p for _, p in parts)]
    logit = {c: sum(w * math.log(p.get(c, UNCOVERED) + UNCOVERED) for w, p in parts) for c in cats}
    top = max(logit.values())
    return {c: math.exp(v - top) for c, v in logit.items()}


#: The weights of :class:`PriorsRanker`'s sources for a label no table holds, chosen on the
#: tuning half of the objects (``benchmarks/discovery.py --tune``; ``docs/places.md``).
DEFAULT_WEIGHTS: dict[str, float] = {"lexical": 1.0, "wordnet": 0.5, "vectors": 0.0, "minilm": 4.0}
#: Weight of a fallback table's row (the synthetic furnishing table) pooled with the other
#: sources: it decides where it speaks (office furniture in offices), the others order the rest.
FALLBACK_TABLE_WEIGHT = 3.0
#: WordNet noun files of things a detector can see: a phrase counts as an object name through
#: WordNet only in one of these senses (``find`` is a noun.act, ``in`` a noun.quantity).
THING_LEXNAMES: frozenset[str] = frozenset({
    "noun.artifact", "noun.food", "noun.plant", "noun.animal", "noun.object", "noun.substance", "noun.body",
    "noun.person", "noun.possession", "noun.communication"})
#: How much a table label counts as a neighbour, by the strongest source holding it: the
#: expert ProcTHOR weights and the R2V counts fully, Housekeep's saturated crowd votes and the
#: synthetic furnishing table less (tuned with :data:`DEFAULT_WEIGHTS`).
SOURCE_STRENGTH: dict[str, float] = {"procthor": 1.0, "r2v": 1.0, "housekeep": 0.3, "furnishing": 0.3}


class PriorsRanker:
    """The shipped priors tables, generalised by lexical knowledge (see module docstring).

    A label a table holds gets the table's plausibilities. Any other label is scored by three
    sources, pooled log-linearly (:func:`combine`) with :data:`DEFAULT_WEIGHTS`:

    * ``lexical`` -- compound heads, table labels sharing a word, words naming a category
      (:meth:`lexical_evidence`);
    * ``wordnet`` -- the ``k_wn`` table labels whose WordNet senses share most hypernyms with
      the label's (:mod:`.wordnet`: ``lettuce`` is a vegetable, like the table's tomato and
      potato) vote with weights ``exp((s - s_max) / tau_wn)``; a later WordNet sense counts
      ``sense_decay`` per rank less;
    * ``vectors`` -- the same vote by the static word vectors (:mod:`.static_vectors`), only
      when every word of the label looks like a word (at most two WordPiece tokens).

    A label is known (:meth:`knows`) when a table, WordNet (the whole phrase or its head noun)
    or the lexical rules know it; a phrase of function words alone never is, nor a string
    of letters no source knows (``xqzv``).
    """

    name = "priors"

    def __init__(self, tables: PriorTables | None = None, *,
                 vectors: WordVectors | Literal["shipped"] | None = "shipped",
                 wordnet: WordNetNouns | Literal["shipped"] | None = "shipped",
                 phrases: PhraseVectors | Literal["shipped"] | None = "shipped",
                 k_ph: int = 20, tau_ph: float = 0.1, beta_ph: float = 0.02,
                 weights: Mapping[str, float] | None = None, k: int = 20, tau: float = 0.3,
                 k_wn: int = 20, tau_wn: float = 0.1, sense_decay: float = 0.85,
                 strength: Mapping[str, float] | None = None, sharpen: float = 1.0,
                 beta: float = 0.0) -> None:
        from .phrase_vectors import shipped_phrase_vectors
        from .static_vectors import shipped_vectors
        from .wordnet import shipped_wordnet

        self.tables = tables or shipped_tables()
        self.vectors = shipped_vectors() if vectors == "shipped" else vectors
        self.wordnet = shipped_wordnet() if wordnet == "shipped" else wordnet
        self.phrases = shipped_phrase_vectors() if phrases == "shipped" else phrases
        self.k_ph, self.tau_ph, self.beta_ph = k_ph, tau_ph, beta_ph
        self.weights = dict(DEFAULT_WEIGHTS if weights is None else weights)
        self.k, self.tau, self.beta = k, tau, beta
        self.k_wn, self.tau_wn, self.sense_decay = k_wn, tau_wn, sense_decay
        self.categories = self.tables.categories
        self.strength = dict(SOURCE_STRENGTH if strength is None else strength)
        self.sharpen = sharpen
        labels = sorted(self.tables.labels())
        self._keys: list[str] = []
        if self.vectors is not None:
            embedded = [(key, self.vectors.embed(key)) for key in labels]
            known = [(key, v) for key, v in embedded if v is not None]
            self._keys = [key for key, _ in known]
            self._key_vectors = np.stack([v for _, v in known]) if known else np.zeros((0, self.vectors.dims))
            self._rows = [self.neighbour_row(key) for key in self._keys]
            cats = [(c, self.vectors.embed(c)) for c in self.tables.categories]
            self._cats = [c for c, v in cats if v is not None]
            self._cat_vectors = np.stack([v for c, v in cats if v is not None])
        self._wn_labels: list[str] = []
        if self.wordnet is not None:
            self._build_wordnet_index(labels)
        self._ph_keys: list[str] = []
        if self.phrases is not None:
            known_ph = [(key, self.phrases.embed(key)) for key in labels]
            self._ph_keys = [key for key, v in known_ph if v is not None]
            self._ph_vectors = np.stack([v for _, v in known_ph if v is not None]) if self._ph_keys else \
                np.zeros((0, self.phrases.dims))
            self._ph_rows = [self.neighbour_row(key) for key in self._ph_keys]
            pc = {c: i for i, c in enumerate(self.phrases.categories)}
            self._ph_cats = [c for c in self.tables.categories if c in pc]
            self._ph_cat_vectors = self.phrases.category_vectors[[pc[c] for c in self._ph_cats]]
        self._by_word: dict[str, list[str]] = {}
        for key in self.tables.labels():
            for w in set(key.split()) - _STOP:
                self._by_word.setdefault(w, []).append(key)
        self._cache: dict[str, dict[str, float]] = {}

    # --- WordNet ---------------------------------------------------------------------------
    def label_senses(self, label: str, max_senses: int = 3) -> list[tuple[int, float]]:
        """``(synset, weight)`` for a label: WordNet's senses of the whole phrase, else of its
        longest tail WordNet knows (the compound's head, ``"desk lamp"`` -> lamp, weight 0.8),
        ``sense_decay`` less per later sense; at most ``max_senses``."""
        wn = self.wordnet
        if wn is None:
            return []
        ws = words(label)
        for k in range(len(ws)):
            if function_words_only(" ".join(ws[k:])):
                break  # "find a": the tail "a" (vitamin A in WordNet) is a function word here
            syn = [x for x in wn.senses(label if k == 0 else " ".join(ws[k:]))
                   if LEXNAMES[wn.lexname[x]] in THING_LEXNAMES]
            if syn:
                base = 1.0 if k == 0 else 0.8
                return [(s, base * self.sense_decay ** i) for i, s in enumerate(syn[:max_senses])]
        return []

    def _build_wordnet_index(self, labels: Sequence[str]) -> None:
        from scipy.sparse import csr_matrix

        wn = self.wordnet
        assert wn is not None
        owner, weight, indptr, indices = [], [], [0], []
        self._wn_labels = []
        for key in labels:
            senses = self.label_senses(key)
            if not senses:
                continue
            li = len(self._wn_labels)
            self._wn_labels.append(key)
            for s, w in senses:
                anc = sorted(wn.ancestors(s))
                owner.append(li)
                weight.append(w)
                indices.extend(anc)
                indptr.append(len(indices))
        idx = np.array(indices, np.int64)
        self._wn_owner = np.array(owner, np.int64)
        self._wn_weight = np.array(weight)
        self._wn_matrix = csr_matrix((wn.information[idx], idx, np.array(indptr)), shape=(len(owner), wn.n_synsets))
        self._wn_size = np.asarray(self._wn_matrix.sum(axis=1)).ravel()
        self._wn_rows = [self.neighbour_row(key) for key in self._wn_labels]
        self._wn_strength = np.array([self.label_strength(key) for key in self._wn_labels])

    def neighbour_row(self, key: str) -> dict[str, float]:
        """A table label's plausibilities as a neighbour votes them: divided by the row's
        largest and raised to ``sharpen``, so a saturated row (Housekeep: 10/10 in three rooms,
        9/10 in a fourth) still says which rooms it prefers."""
        row = self.tables.plausibility(key)
        top = max(row.values(), default=0.0)
        return {c: (v / top) ** self.sharpen for c, v in row.items()} if top > 0 else row

    def label_strength(self, key: str) -> float:
        """How much a table label's row counts as a neighbour: the largest
        :data:`SOURCE_STRENGTH` of the sources that hold it."""
        return max((self.strength.get(s.name, 1.0) for s in self.tables.sources if key in s.objects), default=0.0)

    def wordnet_similarities(self, label: str) -> np.ndarray:
        """Similarity of ``label`` to every table label WordNet knows (``_wn_labels`` order):
        the best pair of senses, ``2|A∩B| / (|A|+|B|)`` of their hypernym closures times both
        senses' weights. Empty when WordNet does not know the label."""
        wn = self.wordnet
        senses = self.label_senses(label)
        if wn is None or not senses or not self._wn_labels:
            return np.zeros(0)
        best = np.zeros(len(self._wn_labels))
        q = np.zeros(wn.n_synsets)
        for s, w in senses:
            anc = np.fromiter(wn.ancestors(s), np.int64)
            q[:] = 0.0
            q[anc] = 1.0
            inter = self._wn_matrix @ q
            sim = 2.0 * inter / np.maximum(self._wn_size + wn.information[anc].sum(), 1e-9) * self._wn_weight * w
            np.maximum.at(best, self._wn_owner, sim)
        return best

    def wordnet_scores(self, label: str) -> dict[str, float]:
        sims = self.wordnet_similarities(label)
        if len(sims) == 0 or sims.max() <= 0:
            return {}
        return knn_vote(sims, self._wn_rows, k=self.k_wn, tau=self.tau_wn, strength=self._wn_strength)

    # --- the other sources -----------------------------------------------------------------
    def phrase_scores(self, label: str) -> dict[str, float]:
        """The distilled MiniLM vectors' neighbour vote (:mod:`.phrase_vectors`): the label's
        vector (or that of its longest tail the table holds) against the table labels', with
        the category phrases' term (``beta_ph``), as :class:`EmbeddingRanker` votes."""
        if self.phrases is None or not self._ph_keys:
            return {}
        ws = words(label)
        q = None
        for k in range(len(ws)):
            if function_words_only(" ".join(ws[k:])):
                break
            q = self.phrases.embed(label if k == 0 else " ".join(ws[k:]))
            if q is not None:
                break
        if q is None:
            return {}
        return neighbour_scores(q, self._ph_vectors, self._ph_rows, self._ph_cats, self._ph_cat_vectors,
                                k=self.k_ph, tau=self.tau_ph, beta=self.beta_ph)

    def vector_scores(self, label: str) -> dict[str, float]:
        """The static word vectors' neighbour vote (empty when a word of the label looks like no word)."""
        if not self._keys or self.vectors is None:
            return {}
        ws = words(label)
        q = self.vectors.embed(label) if ws and all(self.vectors.is_word(w) for w in ws) else None
        if q is None:
            return {}
        return neighbour_scores(q, self._key_vectors, self._rows, self._cats, self._cat_vectors,
                                k=self.k, tau=self.tau, beta=self.beta)

    def direct(self, label: str) -> tuple[str, dict[str, float]] | None:
        """``(key, plausibilities)`` when a table holds the label itself (or a synonym of it)."""
        cands = candidates(label)
        if cands and self.tables.knows(cands[0][0]):
            return cands[0][0], self.tables.plausibility(cands[0][0])
        key = normal_form(label)
        if self.tables.knows(key):
            return key, self.tables.plausibility(key)
        return None

    def only_fallback(self, key: str) -> bool:
        """Whether only fallback sources (the synthetic furnishing table) hold ``key``: then the
        other sources are pooled with it, so a ``desk`` the table puts only in offices still
        gets an order over the rooms of a home."""
        holders = [s for s in self.tables.sources if key in s.objects]
        return bool(holders) and all(s.fallback for s in holders)

    def lexical_evidence(self, label: str) -> list[tuple[float, str, dict[str, float]]]:
        """``(weight, what, plausibilities)`` from the tables' words for a label they do not
        hold: the longest compound head a table holds, table labels sharing a word, words
        naming a category."""
        tables = self.tables
        out: list[tuple[float, str, dict[str, float]]] = []
        for cand, weight in candidates(label)[1:]:
            if tables.knows(cand):
                out.append((weight, cand, tables.plausibility(cand)))
                break  # the longest known head says most
        key = normal_form(label)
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
        return out

    def sources(self, label: str) -> dict[str, dict[str, float]]:
        """Each source's category plausibilities for ``label`` (``table`` alone when a table
        holds it; nothing for a phrase of function words alone, ``"in"``, ``"the"``)."""
        if function_words_only(label):
            return {}
        hit = self.direct(label)
        if hit is not None and not self.only_fallback(hit[0]):
            return {"table": hit[1]}
        out = {"table": hit[1] if hit is not None else {},
               "lexical": _mean_rows([(w, row) for w, what, row in self.lexical_evidence(label)
                                      if hit is None or what != hit[0]]),
               "wordnet": self.wordnet_scores(label) if self.weights.get("wordnet", 0.0) > 0 else {},
               "vectors": self.vector_scores(label) if self.weights.get("vectors", 0.0) > 0 or self.wordnet is None
               else {},
               "minilm": self.phrase_scores(label) if self.weights.get("minilm", 0.0) > 0 else {}}
        return {k: v for k, v in out.items() if v}

    def evidence(self, label: str) -> list[tuple[float, str, dict[str, float]]]:
        """``(weight, source, plausibilities)`` behind :meth:`category_scores`."""
        src = self.sources(label)
        if list(src) == ["table"]:
            return [(1.0, "table", src["table"])]
        return [(self.weights.get(k, FALLBACK_TABLE_WEIGHT if k == "table" else 0.0), k, v)
                for k, v in src.items()]

    def category_scores(self, label: str) -> dict[str, float]:
        """``{category: plausibility in [0, 1]}`` for ``label`` (empty when nothing is known)."""
        hit = self._cache.get(label)
        if hit is None and function_words_only(label):
            hit = self._cache[label] = {}
        if hit is None:
            src = self.sources(label)
            if list(src) == ["table"]:
                hit = src["table"]
            elif "table" in src or "lexical" in src or "minilm" in src or (src and self.wordnet is None):
                # (a fallback table's row, pooled with the other sources; or the lexical rules)
                hit = combine([(w, row) for w, _, row in self.evidence(label)], self.categories)
            elif self.label_senses(label):  # WordNet knows the thing: its neighbours speak if nothing else
                hit = combine([(w, row) for w, _, row in self.evidence(label)], self.categories) if src else {}
                hit = hit or self.wordnet_scores(label)
            else:
                hit = {}  # a phrase WordNet and the tables do not know (nor its head noun) is no object name
            self._cache[label] = hit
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
# per encoder object (not its id(): a freed encoder's address may be reused by another)
_VEC_CACHE: weakref.WeakKeyDictionary[TextEncoder, dict[str, np.ndarray]] = weakref.WeakKeyDictionary()


def _vectors(encoder: TextEncoder, texts: Sequence[str]) -> np.ndarray:
    """Embeddings of ``texts``, each computed once per encoder (while it lives) and process."""
    with _VEC_LOCK:
        cache = _VEC_CACHE.setdefault(encoder, {})
        todo = [t for t in dict.fromkeys(texts) if t not in cache]
        if todo:
            for t, v in zip(todo, encoder.encode(todo), strict=True):
                cache[t] = v
        return np.stack([cache[t] for t in texts]) if texts else np.zeros((0, 0))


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
