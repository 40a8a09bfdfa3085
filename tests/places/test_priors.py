import pytest

from intellimove.core.errors import MapFormatError
from intellimove.places.priors import PriorTables, Source, shipped_document, shipped_tables, tables_from_document


def tiny_tables() -> PriorTables:
    a = Source("a", ("kitchen", "bathroom"), 1.0, {"mug": {"kitchen": 1.0}, "soap": {"bathroom": 1.0}})
    b = Source("b", ("kitchen", "bedroom"), 0.5, {"mug": {"kitchen": 0.5, "bedroom": 1.0}})
    return PriorTables((a, b))


def test_plausibility_is_the_weighted_mean_of_the_sources_that_cover_a_category():
    t = tiny_tables()
    got = t.plausibility("mug")
    # with the pseudo-source of weight 0.25 saying 0: kitchen (1*1 + 0.5*0.5) / (1.5 + 0.25);
    # bathroom: a only, 0; bedroom: b only, 0.5 * 1 / (0.5 + 0.25)
    assert got == pytest.approx({"kitchen": 1.25 / 1.75, "bathroom": 0.0, "bedroom": 0.5 / 0.75})
    assert t.plausibility("soap") == {"kitchen": 0.0, "bathroom": 0.8}
    assert t.plausibility("sofa") == {}
    assert t.categories == ("kitchen", "bathroom", "bedroom")


def test_without_removes_the_label_from_every_source():
    t = tiny_tables().without(["Mugs"])
    assert not t.knows("mug") and t.knows("soap")
    assert tiny_tables().only(["b"]).labels() == {"mug"}


def test_shipped_tables_carry_provenance_and_licences():
    doc = shipped_document()
    for name, licence in (("procthor", "Apache-2.0"), ("housekeep", "MIT"), ("r2v", "MIT")):
        src = doc["sources"][name]
        assert src["licence"].startswith(licence) and src["url"].startswith("https://github.com/")
        assert src["citation"] and src["objects"]
    t = shipped_tables()
    assert max(t.plausibility("toilet").items(), key=lambda kv: kv[1])[0] == "bathroom"
    assert max(t.plausibility("microwave").items(), key=lambda kv: kv[1])[0] == "kitchen"


@pytest.mark.parametrize(("doc", "message"), [
    ({"schema_version": 2}, "schema_version must be 1"),
    ({"schema_version": 1, "sources": {}}, "no sources"),
    ({"schema_version": 1, "sources": {"x": {"categories": ["kitchen"], "weight": 1,
                                             "objects": {"mug": {"garage": 1}}}}}, "garage=1"),
    ({"schema_version": 1, "sources": {"x": {"categories": ["kitchen"], "weight": 1,
                                             "objects": {"mug": {"kitchen": 2}}}}}, r"value in \[0, 1\]"),
    ({"schema_version": 1, "sources": {"x": {"weight": 1, "objects": {}}}}, "source 'x' is malformed"),
])
def test_bad_documents(doc, message):
    with pytest.raises(MapFormatError, match=message):
        tables_from_document(doc, "t.json")
