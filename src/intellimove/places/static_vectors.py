"""Static word vectors for the priors ranker's fallback (no extra needed).

``data/static_vectors.npz`` holds one 128-d vector per WordPiece token of the MiniLM
vocabulary, distilled from the full model (``sentence-transformers/all-MiniLM-L6-v2``,
Apache-2.0) by :func:`intellimove.places.build.distill_static_vectors`: each token encoded
alone, mean-pooled, centred, projected on the principal axes, stored as int8 with a scale
per token (the Model2Vec recipe). A phrase's vector is the mean of its tokens' vectors
(greedy longest-match WordPiece, as BERT tokenises), unit length. It is far cruder than the
full encoder -- no context -- but costs microseconds and ships with the package.
"""

from __future__ import annotations

from functools import cache
from importlib import resources

import numpy as np

from ..core.errors import MapFormatError
from ..core.vocabulary import words


class StaticVectors:
    """Token table: ``embed(phrase) -> unit vector | None`` (``None``: no known piece)."""

    def __init__(self, tokens: np.ndarray, vectors: np.ndarray, scales: np.ndarray) -> None:
        if vectors.ndim != 2 or len(tokens) != len(vectors) or len(scales) != len(vectors):
            raise MapFormatError("static vectors: tokens, vectors and scales do not match")
        self.index = {str(t): i for i, t in enumerate(tokens.tolist())}
        #: Longest token, in letters (a ``##`` continuation prefix not counted): no longer piece
        #: can match, so :meth:`pieces` never tries one (linear time in the word's length).
        self.max_piece = max((len(t) - 2 if t.startswith("##") else len(t) for t in self.index), default=0)
        self.vectors = vectors.astype(np.float32) * scales.astype(np.float32)[:, None]
        self._cache: dict[str, np.ndarray | None] = {}

    @property
    def dims(self) -> int:
        return int(self.vectors.shape[1])

    def pieces(self, word: str) -> list[str]:
        """Greedy longest-match-first WordPiece split of one lower-case word ([] if impossible).

        Only pieces up to the longest token (:attr:`max_piece` letters) are tried, so a word
        of n letters costs O(n * max_piece**2), not O(n**3)."""
        out: list[str] = []
        start = 0
        while start < len(word):
            end = min(len(word), start + self.max_piece)
            piece = None
            while end > start:
                sub = word[start:end] if start == 0 else "##" + word[start:end]
                if sub in self.index:
                    piece = sub
                    break
                end -= 1
            if piece is None:
                return []
            out.append(piece)
            start = end
        return out

    def is_word(self, word: str, max_pieces: int = 2) -> bool:
        """Whether ``word`` splits into at most ``max_pieces`` WordPiece tokens: true of
        common English words (whole tokens) and most rarer ones, false of most strings of
        letters that are no word (``"xyzzy"`` -> x ##y ##z ##zy)."""
        n = len(self.pieces(word))
        return 0 < n <= max_pieces

    def forget(self, phrase: str) -> None:
        """Drop ``phrase`` from the cache (for timing cold queries)."""
        self._cache.pop(phrase, None)

    def embed(self, phrase: str) -> np.ndarray | None:
        if phrase in self._cache:
            return self._cache[phrase]
        toks = [p for w in words(phrase) for p in self.pieces(w)]
        vec = None
        if toks:
            v = self.vectors[[self.index[t] for t in toks]].mean(axis=0)
            n = float(np.linalg.norm(v))
            vec = v / n if n > 0 else None
        self._cache[phrase] = vec
        return vec


@cache
def shipped_vectors() -> StaticVectors | None:
    """The shipped table, or ``None`` when the package was built without it."""
    path = resources.files("intellimove.places") / "data" / "static_vectors.npz"
    if not path.is_file():
        return None
    try:
        with path.open("rb") as f, np.load(f) as z:
            return StaticVectors(z["tokens"], z["vectors"], z["scales"])
    except (OSError, ValueError, KeyError) as err:
        raise MapFormatError(f"intellimove/places/data/static_vectors.npz: cannot be read ({err})") from None
