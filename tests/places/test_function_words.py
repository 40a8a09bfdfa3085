"""Function words name no object: the rankers do not know them, and every real object name
(LVIS names and synonyms, the priors tables' labels) answers exactly as without that rule."""

import csv

import pytest

import intellimove.places.rankers as rankers
from conftest import SHARED_DATA
from intellimove.core.vocabulary import FUNCTION_WORDS, function_words_only, words
from intellimove.places.priors import shipped_tables
from intellimove.places.rankers import EmbeddingRanker, PriorsRanker

LVIS = SHARED_DATA / "discovery" / "lvis_v1_categories.csv"


def _lvis_names() -> list[str]:
    if not LVIS.is_file():
        pytest.skip(f"{LVIS} is not there (the shared data)")
    names: set[str] = set()
    with LVIS.open(newline="") as f:
        for row in csv.DictReader(f):
            names.add(row["name"])
            names.update(s for s in row["synonyms"].split(";") if s)
    return sorted(names)


@pytest.mark.parametrize("word", ["in", "a", "the", "on the", "it", "of", "and", "is", "  ", "?!"])
def test_priors_ranker_knows_no_function_words(word):
    ranker = PriorsRanker()
    assert not ranker.knows(word) and ranker.category_scores(word) == {}


def test_embedding_ranker_knows_no_function_words():
    ranker = EmbeddingRanker.__new__(EmbeddingRanker)  # knows() needs no encoder
    assert not ranker.knows("in") and not ranker.knows("the a") and ranker.knows("mug")


def test_no_real_object_name_is_function_words_only():
    names = _lvis_names() + sorted(shipped_tables().labels())
    assert [n for n in names if function_words_only(n)] == []
    assert "can" not in FUNCTION_WORDS and "one" not in FUNCTION_WORDS  # tin can, one dollar bill


def test_every_real_object_name_answers_as_before(monkeypatch):
    """Every LVIS name and synonym and every table label: known/unknown and the category scores
    are those of the ranker without the function-word rule (to rounding of summation order)."""
    names = _lvis_names() + sorted(shipped_tables().labels())
    now = PriorsRanker()
    answers = {n: now.category_scores(n) for n in names}
    monkeypatch.setattr(rankers, "function_words_only", lambda _label: False)
    before = PriorsRanker()
    assert before.knows("in")  # the rule really is off
    known = 0
    for n in names:
        old = before.category_scores(n)
        assert answers[n].keys() == old.keys(), n
        assert all(abs(answers[n][c] - old[c]) < 1e-9 for c in old), n
        known += bool(old)
    assert known > 0.85 * len(names)


def test_function_words_are_single_lower_case_words():
    assert all(words(w) == [w] for w in FUNCTION_WORDS)
