from intellimove.places.lexicon import candidates, normal_form, singular, words


def test_singular_and_words():
    assert [singular(w) for w in ("knives", "mugs", "dishes", "boxes", "batteries", "glass", "scissors", "bus")] \
        == ["knife", "mug", "dish", "box", "battery", "glass", "scissors", "bus"]
    assert words("CoffeeMachine") == ["coffee", "machine"]
    assert words("tv-stand_2") == ["tv", "stand", "2"]


def test_normal_form_resolves_synonyms():
    assert normal_form("Refrigerators") == "fridge"
    assert normal_form("  Coffee   MUGS ") == "coffee mug"
    assert normal_form("TrashCan") == "waste basket"


def test_candidates_are_the_label_then_its_heads():
    assert candidates("big coffee mug") == [("big coffee mug", 1.0), ("coffee mug", 0.8), ("mug", 0.4)]
    assert candidates("kitchen couch")[-1] == ("sofa", 0.8)  # head "couch" and its synonym
