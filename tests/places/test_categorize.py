"""Room categorization on tiny hand-made maps with exact answers."""

import numpy as np
import pytest

from intellimove.core.errors import MapFormatError
from intellimove.core.semantic_map import ObjectInstance
from intellimove.importers.floorplan import rasterise_floorplan
from intellimove.importers.r2v import rasterise_wallplan
from intellimove.io.floorplan_r2v import read_r2v
from intellimove.io.floorplan_xml import read_floorplan_xml
from intellimove.places.categorize import (
    CategorizerModel,
    categorize,
    categorize_rooms,
    geometric_category,
    is_corridor,
    map_domain,
    room_features,
    shipped_models,
    slenderness,
    train_categorizer,
)

LABELLED = [
    "0\t0\t200\t0\twall\t1\t1", "200\t0\t200\t150\twall\t1\t1", "200\t150\t0\t150\twall\t1\t1",
    "0\t150\t0\t0\twall\t1\t1", "100\t0\t100\t150\twall\t1\t1", "100\t50\t100\t90\tdoor\t1\t1",
    "30\t60\t70\t80\tbedroom\t1\t1", "130\t100\t170\t120\trestroom\t1\t1", "120\t20\t160\t40\ttoilet\t1\t1",
]


def r2v_map(tmp_path, lines, name):
    p = tmp_path / f"{name}.txt"
    p.write_text("\n".join(lines) + "\n")
    return rasterise_wallplan(read_r2v(p)).map


def test_room_features_of_the_tiny_floor(tiny_floor):
    smap = rasterise_floorplan(read_floorplan_xml(tiny_floor)).map
    feats = room_features(smap)
    office = next(r for r in smap.rooms.values() if r.category == "office")
    f = feats[office.id]
    assert np.exp(f.geometry["log_area"]) == pytest.approx(12.15, rel=0.05)  # 4.5 m x 2.7 m
    assert f.geometry["doors"] == 1 and f.geometry["one_door"] == 1 and f.geometry["opening"] == 0
    assert 0.3 < f.geometry["elongation"] < 0.5  # 1 - 2.7/4.5 = 0.4
    assert np.exp(f.geometry["log_width"]) == pytest.approx(2.7, abs=0.2)
    corridors = [feats[r.id] for r in smap.rooms.values() if r.category == "corridor"]
    assert all(c.geometry["opening"] == 1 for c in corridors)
    assert all(0 < v.geometry["exposure"] <= 1 for v in feats.values())
    assert feats[office.id].neighbours == tuple(sorted(d.other(office.id) for d in smap.doors_of(office.id)))


def test_objects_decide_between_rooms_of_equal_shape(tmp_path):
    train = r2v_map(tmp_path, LABELLED, "train")
    model = train_categorizer([(train, {r.id: r.category for r in train.rooms.values()})], domain="residential")
    assert model.classes == ("bathroom", "bedroom") and model.uses_objects
    assert model.llr["toilet"]["bathroom"] > 0 > model.llr["toilet"]["bedroom"]
    unlabelled = r2v_map(tmp_path, [ln for ln in LABELLED if "room\t" not in ln], "test")
    assert sorted(r.category for r in unlabelled.rooms.values()) == ["room", "room"]
    out = categorize_rooms(unlabelled, model=model)
    toilet_room = next(iter(unlabelled.objects.values())).room
    assert out.rooms[toilet_room].category == "bathroom" and out.rooms[toilet_room].name == "bathroom 1"
    (other,) = set(out.rooms) - {toilet_room}
    assert out.rooms[other].category == "bedroom"
    cat = out.provenance["categorisation"]
    assert sorted(cat["changed"]) == sorted(out.rooms) and cat["domain"] == "residential"
    assert sum(cat["rooms"][str(toilet_room)].values()) == pytest.approx(1.0, abs=1e-3)
    # a labelled room keeps its category unless all rooms are asked for
    half = r2v_map(tmp_path, [ln for ln in LABELLED if "bedroom" not in ln], "half")
    kept = categorize_rooms(half, model=model)
    assert {r.label: r.category for r in kept.rooms.values()} == {"restroom": "bathroom", "": "bedroom"}


def test_model_json_round_trip(tmp_path):
    train = r2v_map(tmp_path, LABELLED, "train")
    model = train_categorizer([(train, {r.id: r.category for r in train.rooms.values()})], domain="residential")
    again = CategorizerModel.from_json(model.to_json())
    a, b = model.predict_proba(room_features(train)), again.predict_proba(room_features(train))
    assert all(np.allclose(a[r], b[r], atol=1e-4) for r in a)
    broken = model.to_json()
    broken["theta2"] = broken["theta2"][:-1]
    with pytest.raises(MapFormatError, match="do not fit 2 classes"):
        CategorizerModel.from_json(broken)
    with pytest.raises(MapFormatError, match="malformed"):
        CategorizerModel.from_json({"geometry": list(model.to_json()["geometry"])})


# 4 m x 3 m at 50 px/m: a 3 m x 3 m room, and beside it two 1 m x 1.5 m rooms, one with a toilet
FLAT = [
    "0\t0\t200\t0\twall\t1\t1", "200\t0\t200\t150\twall\t1\t1", "200\t150\t0\t150\twall\t1\t1",
    "0\t150\t0\t0\twall\t1\t1", "150\t0\t150\t150\twall\t1\t1", "150\t75\t200\t75\twall\t1\t1",
    "150\t20\t150\t60\tdoor\t1\t1", "150\t90\t150\t130\tdoor\t1\t1", "155\t10\t195\t30\ttoilet\t1\t1",
    "0\t50\t0\t90\tdoor\t2\t1",
]


def test_shipped_models_categorize_an_unlabelled_flat(tmp_path):
    assert set(shipped_models()) == {"residential", "office"}
    smap = r2v_map(tmp_path, FLAT, "flat")
    assert len(smap.rooms) == 3
    assert map_domain(smap) == "residential"
    probs = categorize(smap)
    toilet_room = next(iter(smap.objects.values())).room
    assert max(probs[toilet_room].items(), key=lambda kv: kv[1])[0] == "bathroom"


# 0.09 m/px: an 18 m x 2.25 m corridor with three 4.5 m x 4.5 m rooms above it, none labelled
# with a known word (so all of category "room" before categorisation).
BARE_SPACES = [
    ("c", "FOO", [(0, 50), (200, 50), (200, 75), (0, 75)]),
    ("a", "FOO", [(0, 0), (50, 0), (50, 50), (0, 50)]),
    ("b", "FOO", [(75, 0), (125, 0), (125, 50), (75, 50)]),
    ("d", "FOO", [(150, 0), (200, 0), (200, 50), (150, 50)]),
]
BARE_PORTALS = [("ca", "c", "a", (25, 50), "EXPLICIT"), ("cb", "c", "b", (100, 50), "EXPLICIT"),
                ("cd", "c", "d", (175, 50), "EXPLICIT")]


def test_the_corridor_rule_reads_shape_alone():
    def geo(area, width):
        return {"log_area": np.log(area), "log_width": np.log(width), "elongation": 0.0,
                "slenderness": area / width**2}

    assert slenderness(geo(40.0, 2.0)) == pytest.approx(10.0)
    assert is_corridor(geo(40.0, 2.0))  # 20 m x 2 m
    assert not is_corridor(geo(25.0, 5.0))  # a 5 m square room
    assert not is_corridor(geo(6.0, 1.0))  # slender but small: a closet, not a corridor
    assert geometric_category(geo(40.0, 2.0)) == "corridor" and geometric_category(geo(25.0, 5.0)) == "room"


def test_rooms_without_objects_are_corridors_or_plain_rooms_never_a_guess(tmp_path):
    from conftest import floorplan_xml

    p = tmp_path / "bare.xml"
    p.write_text(floorplan_xml(BARE_SPACES, BARE_PORTALS))
    smap = rasterise_floorplan(read_floorplan_xml(p)).map
    assert {r.category for r in smap.rooms.values()} == {"room"} and map_domain(smap) == "office"
    assert not shipped_models()["office"].uses_objects
    out = categorize_rooms(smap)
    corridor = max(smap.rooms.values(), key=lambda r: r.area).id
    assert out.rooms[corridor].category == "corridor" and out.rooms[corridor].name == "corridor 1"
    others = sorted(r.name for rid, r in out.rooms.items() if rid != corridor)
    assert others == ["room 1", "room 2", "room 3"]
    assert set(out.provenance["categorisation"]["basis"].values()) == {"geometry"}
    # a room holding an object is evidence: the model's category, whatever it is, not the generic one
    office = next(rid for rid in smap.rooms if rid != corridor)
    x, y = smap.rooms[office].anchor
    furnished = smap.with_objects([ObjectInstance("toilet#1", "toilet", x, y, room=office)])
    out = categorize_rooms(furnished)
    assert out.provenance["categorisation"]["basis"][str(office)] == "objects"
    assert out.rooms[office].category == "bathroom"


def test_objects_named_only_by_an_id_are_no_evidence(tmp_path):
    from conftest import floorplan_xml

    p = tmp_path / "bare.xml"
    p.write_text(floorplan_xml(BARE_SPACES, BARE_PORTALS))
    smap = rasterise_floorplan(read_floorplan_xml(p)).map
    room = min(smap.rooms.values(), key=lambda r: r.area).id
    x, y = smap.rooms[room].anchor
    out = categorize_rooms(smap.with_objects([ObjectInstance("label_16#1", "label 16", x, y, room=room)]))
    assert out.rooms[room].category == "room" and out.provenance["categorisation"]["basis"][str(room)] == "geometry"
