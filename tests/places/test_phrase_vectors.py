"""Distilled MiniLM phrase vectors: lookup, the neighbour vote in the priors ranker, the shipped table."""

import numpy as np
import pytest

from intellimove.core.errors import MapFormatError
from intellimove.core.semantic_map import Room
from intellimove.places.build import phrase_vocabulary
from intellimove.places.phrase_vectors import PhraseVectors, phrase_key, shipped_phrase_vectors
from intellimove.places.priors import PriorTables, Source, shipped_tables
from intellimove.places.rankers import PriorsRanker

CATS = ("kitchen", "bathroom")


def tiny() -> PhraseVectors:
    # "griddle" points like "pan", "shampoo" like "soap dish"; the category phrases along the axes
    phrases = np.array(["pan", "soap dish", "griddle", "shampoo"])
    vecs = np.array([[100, 0], [0, 100], [90, 20], [10, 95]], np.int8)
    return PhraseVectors(phrases, vecs, np.full(4, 0.01, np.float32), np.array(CATS),
                         np.array([[1.0, 0.0], [0.0, 1.0]], np.float32))


def test_lookup_and_keys():
    pv = tiny()
    assert phrase_key("Soap-Dish") == "soap dish"
    assert pv.lookup("Griddles") == 2 and pv.lookup("soap dishes") == 1 and pv.lookup("wok") is None
    v = pv.embed("pan")
    assert v is not None and np.linalg.norm(v) == pytest.approx(1.0) and pv.dims == 2
    with pytest.raises(MapFormatError, match="do not match"):
        PhraseVectors(np.array(["a"]), np.zeros((2, 2), np.int8), np.ones(2, np.float32), np.array(CATS),
                      np.eye(2, dtype=np.float32))


def test_the_ranker_votes_with_the_nearest_table_labels():
    t = PriorTables((Source("procthor", CATS, 1.0, {"pan": {"kitchen": 1.0}, "soap dish": {"bathroom": 1.0}}),))
    r = PriorsRanker(t, vectors=None, wordnet=None, phrases=tiny(), k_ph=1, beta_ph=0.0)
    rooms = [Room(1, "bath", "bathroom", (0.0, 0.0), 5.0), Room(2, "kit", "kitchen", (0.0, 0.0), 5.0)]
    assert set(r.sources("griddle")) == {"minilm"} and r.rank("griddle", rooms)[0][0] == 2
    assert r.rank("shampoo", rooms)[0][0] == 1
    assert r.rank("cast iron griddle", rooms)[0][0] == 2  # its longest tail the table holds
    assert not r.knows("wok")  # no table, no vector, no WordNet: unknown


def test_shipped_phrase_vectors_cover_the_tables():
    pv = shipped_phrase_vectors()
    assert pv is not None and pv.dims == 96 and len(pv.index) > 20000
    missing = [k for k in shipped_tables().labels() if pv.lookup(k) is None]
    assert missing == []
    assert {"kitchen", "bathroom", "bedroom", "living room"} <= set(pv.categories)


def test_phrase_vocabulary_takes_household_nouns(tmp_path):
    from test_wordnet import tiny_wordnet

    wn = tiny_wordnet(tmp_path)
    doc = {"sources": {"t": {"objects": {"Coffee Mug": {}}}}}
    got = phrase_vocabulary(wn, doc, tmp_path / "lvis.csv")
    assert {"lettuce", "soap dish", "artifact", "coffee mug", "salad green", "lettuce leaf"} <= set(got)
    assert "find" not in got and "entity" not in got  # a noun.act; noun.Tops
