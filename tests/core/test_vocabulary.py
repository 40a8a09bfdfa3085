from intellimove.core.vocabulary import (
    CATEGORY_SYNONYMS,
    KINDS,
    OBJECT_SYNONYMS,
    STAND_INS,
    VOCABULARY,
    candidates,
    canonical_object_label,
    category_table,
    normal_form,
    singular,
    words,
)


def test_singular_and_words():
    assert [singular(w) for w in ("knives", "mugs", "dishes", "boxes", "batteries", "glass", "scissors", "bus")] \
        == ["knife", "mug", "dish", "box", "battery", "glass", "scissors", "bus"]
    assert words("CoffeeMachine") == ["coffee", "machine"]
    assert words("tv-stand_2") == ["tv", "stand", "2"]


def test_normal_form_resolves_synonyms_and_stand_ins():
    assert normal_form("Fridges") == "refrigerator"
    assert normal_form("  Coffee   MUGS ") == "coffee mug"
    assert normal_form("TrashCan") == "trash can"
    assert normal_form("oven") == "stove"  # a stand-in: the priors answer with the stove's row


def test_goals_and_priors_share_one_canonical_name():
    for canon, alts in OBJECT_SYNONYMS.items():
        assert normal_form(canon) == canon == canonical_object_label(canon)
        for alt in alts:
            assert canonical_object_label(alt) == canon
            assert normal_form(alt) == canon


def test_the_tables_are_consistent():
    alts = [a for names in OBJECT_SYNONYMS.values() for a in names]
    assert len(alts) == len(set(alts)), "an other name belongs to two objects"
    assert not set(alts) & set(OBJECT_SYNONYMS), "an other name is also a canonical name"
    assert not set(STAND_INS) & (set(alts) | set(OBJECT_SYNONYMS))
    for general, kinds in KINDS.items():
        assert canonical_object_label(general) == general
        assert all(canonical_object_label(k) == k for k in kinds)
    assert set(CATEGORY_SYNONYMS) <= set(VOCABULARY)


def test_stand_ins_are_not_synonyms_in_goals():
    assert canonical_object_label("oven") == "oven"
    assert canonical_object_label("bedside table") == "bedside table"


def test_category_table():
    assert category_table()["meeting room"] == "conference room"
    assert all(category_table()[c] == c for c in VOCABULARY)
    assert category_table()["space"] == category_table()["unnamed room"] == "room"  # the generic category


def test_candidates_are_the_label_then_its_heads():
    assert candidates("big coffee mug") == [("big coffee mug", 1.0), ("coffee mug", 0.8), ("mug", 0.4)]
    assert candidates("kitchen couch")[-1] == ("sofa", 0.8)  # head "couch" and its synonym
