"""WordNet nouns: the build from WordNet's database files, the shipped arrays, and how the
priors ranker uses them (coverage, non-objects, last-resort neighbours)."""

from pathlib import Path

import numpy as np
import pytest

from intellimove.core.errors import MapFormatError
from intellimove.core.semantic_map import Room
from intellimove.places.build import build_wordnet
from intellimove.places.priors import PriorTables, Source
from intellimove.places.rankers import PriorsRanker
from intellimove.places.wordnet import LEXNAMES, WordNetNouns, shipped_wordnet

# A tiny WordNet in the database format: offset lex_filenum n w_cnt(hex) word lex_id ... p_cnt ptrs | gloss
DATA = """  1 This software and database is being provided to you, the LICENSEE, by
00000010 03 n 01 entity 0 000 | that which exists
00000020 06 n 01 artifact 0 001 @ 00000010 n 0000 | a man-made object
00000030 13 n 01 food 0 001 @ 00000010 n 0000 | any substance that can be eaten
00000040 13 n 02 vegetable 0 veg 0 001 @ 00000030 n 0000 | edible plant
00000050 13 n 01 lettuce 0 001 @ 00000040 n 0000 | leaves of a lettuce plant
00000060 13 n 01 tomato 0 001 @ 00000040 n 0000 | a red fruit
00000070 06 n 01 soap_dish 0 001 @ 00000020 n 0000 | a dish for soap
00000080 04 n 01 find 0 000 | a productive insight
"""
INDEX = """  1 This software and database is being provided to you
entity n 1 0 1 0 00000010
artifact n 1 1 @ 1 0 00000020
food n 1 1 @ 1 0 00000030
vegetable n 1 1 @ 1 0 00000040
veg n 1 1 @ 1 0 00000040
lettuce n 1 1 @ 1 0 00000050
tomato n 1 1 @ 1 0 00000060
soap_dish n 1 1 @ 1 0 00000070
find n 1 0 1 0 00000080
"""


def tiny_wordnet(tmp_path: Path) -> WordNetNouns:
    (tmp_path / "data.noun").write_text(DATA)
    (tmp_path / "index.noun").write_text(INDEX)
    (tmp_path / "lvis.csv").write_text("id,name,synonyms,synset,frequency,definition\n"
                                       "1,salad green,salad green;lettuce_leaf,lettuce.n.01,c,x\n")
    a = build_wordnet(tmp_path, tmp_path / "lvis.csv")
    return WordNetNouns(*(a[k] for k in ("lemmas", "lemma_ptr", "lemma_synsets", "hyper_ptr", "hypernyms",
                                         "lexname", "lvis_names", "lvis_synsets", "information")))


def test_build_reads_synsets_hypernyms_and_lvis(tmp_path):
    wn = tiny_wordnet(tmp_path)
    assert wn.n_synsets == 8
    lettuce, tomato, food, entity = (wn.senses(w)[0] for w in ("lettuce", "tomato", "food", "entity"))
    assert wn.ancestors(lettuce) == {lettuce, wn.senses("veg")[0], food, entity}
    assert wn.senses("lettuces") == [lettuce] and wn.senses("salad green") == [lettuce]  # plural; LVIS name
    assert wn.senses("lettuce leaf") == [lettuce] and wn.senses("Soap-Dishes") == wn.senses("soap dish") != []
    assert LEXNAMES[wn.lexname[lettuce]] == "noun.food" and LEXNAMES[wn.lexname[wn.senses("find")[0]]] == "noun.act"
    # information content: a leaf 1, the root (everything below it) 0
    assert wn.information[lettuce] == pytest.approx(1.0)  # six synsets below the root, of eight
    assert wn.information[entity] == pytest.approx(1 - np.log(7) / np.log(8))
    assert 0 < wn.similarity(lettuce, tomato) < 1 and wn.similarity(lettuce, lettuce) == 1.0
    assert wn.senses("xqzv") == [] and wn.senses("") == []


def test_build_refuses_a_folder_without_wordnet(tmp_path):
    with pytest.raises(MapFormatError, match=r"no WordNet data\.noun"):
        build_wordnet(tmp_path)


def test_wordnet_neighbours_when_nothing_else_speaks(tmp_path):
    wn = tiny_wordnet(tmp_path)
    t = PriorTables((Source("procthor", ("kitchen", "bathroom"), 1.0, {
        "tomato": {"kitchen": 1.0}, "soap dish": {"bathroom": 1.0}}),))
    r = PriorsRanker(t, vectors=None, wordnet=wn, phrases=None)
    rooms = [Room(1, "bath", "bathroom", (0.0, 0.0), 5.0), Room(2, "kit", "kitchen", (0.0, 0.0), 5.0)]
    assert set(r.sources("lettuce")) == {"wordnet"}  # no table or word of it: WordNet alone
    assert r.rank("lettuce", rooms)[0][0] == 2  # a vegetable, like the tomato
    assert r.knows("salad green")  # through its LVIS synset
    assert not r.knows("find") and not r.knows("find a")  # a noun.act is no thing; "a" a function word
    assert not r.knows("xqzv") and not r.knows("in")


def test_shipped_wordnet_knows_the_issue_examples():
    wn = shipped_wordnet()
    assert wn is not None and wn.n_synsets == 82115  # WordNet 3.0 nouns
    lettuce_food = [s for s in wn.senses("lettuce") if LEXNAMES[wn.lexname[s]] == "noun.food"]
    assert lettuce_food and set(wn.senses("vegetable")) & wn.ancestors(lettuce_food[0])
    assert set(wn.senses("food")) & wn.ancestors(lettuce_food[0])
    r = PriorsRanker()
    for name in ("lettuce", "apricot", "calculator", "chandelier", "bathrobe", "crutch"):
        assert r.knows(name), name
    for phrase in ("in", "a", "the", "find a", "xqzv", "qwrtp"):
        assert not r.knows(phrase), phrase
    assert np.all((wn.information >= 0) & (wn.information <= 1))


def test_non_objects_get_an_error_with_suggestions():
    from intellimove.planning.goals import object_label_error

    r = PriorsRanker()
    for phrase in ("in", "find a", "xqzv"):
        err = object_label_error(phrase, r)
        assert err is not None and "closest known" in str(err), phrase
    assert object_label_error("lettuce", r) is None and object_label_error("chandelier", r) is None
