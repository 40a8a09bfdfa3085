"""Matterport3D .house files: the shared real house and tiny hand-written ones."""

import pytest

from conftest import PORTAL, SHARED_DATA, tiny_house
from intellimove.core.errors import MapFormatError, MapValueError
from intellimove.io.mp3d_house import read_house
from intellimove.pipeline import floorplan_format, import_floorplan, import_house
from intellimove.planning import SemanticPlanner

HOUSE = SHARED_DATA / "scene_graphs" / "example_mp3d_scene.house"
needs_house = pytest.mark.skipif(not HOUSE.is_file(), reason=f"shared Matterport house not found at {HOUSE}")


@pytest.fixture(scope="module")
def house():
    return import_floorplan(HOUSE)


@needs_house
def test_the_shared_house(house):
    smap, report = house
    assert floorplan_format(HOUSE) == "house"
    assert (len(smap.rooms), len(smap.doors), len(smap.objects)) == (10, 9, 120)
    assert smap.summary()["categories"] == {"bathroom": 3, "living room": 3, "bedroom": 1, "dining room": 1,
                                            "kitchen": 1, "lobby": 1}
    assert [r.label for r in smap.rooms.values()][:3] == ["bedroom", "bathroom", "toilet"]
    assert all(p.connected for p in report.portals) and len(report.portals) == 10
    prov = smap.provenance
    assert prov["importer"] == "mp3d-house" and prov["doors_from"] == "door objects"
    assert prov["objects_skipped"] == {"void": 15, "wall": 10, "ceiling": 10, "floor": 12, "unknown": 10,
                                       "unlabeled": 1, "doors to the outside or within one region": 2}
    assert sum("inferred an opening" in w for w in smap.warnings) == 3
    assert ("doors: door:4 (living room 1 - lobby 1) is 2 door objects (lines 1828, 1859) close together between "
            "the same two rooms, merged (a door and its frame?)") in smap.warnings     # 10 portals, 9 doors
    labels = {o.label for o in smap.objects.values()}
    assert {"bed", "oven", "toilet", "sofa chair", "trash can", "television", "sofa"} <= labels   # tv, couch: synonyms
    assert not labels & {"tv", "couch"}
    assert not labels & {"wall", "floor", "ceiling", "door", "remove", "unknown"}
    bed = next(o for o in smap.objects.values() if o.label == "bed")
    assert smap.rooms[bed.room].category == "bedroom"


@needs_house
def test_plans_on_the_house(house):
    smap, _ = house
    planner = SemanticPlanner(smap)
    plan = planner.plan("bed", "oven")
    names = [r["name"] for r in plan.to_json()["rooms"]]
    assert names[0] == "bedroom 1" and names[-1] == "kitchen 1" and plan.mode == "targeted"
    assert 10 < plan.cost < 16
    found = planner.plan("bed", "find a hair dryer")     # not in the house: discovery
    assert found.mode == "discovery" and len(found.visiting_order) == 10


@needs_house
def test_house_cannot_be_furnished():
    with pytest.raises(MapValueError, match="a Matterport3D house has its real objects"):
        import_floorplan(HOUSE, furnished=True)


def write(tmp_path, text, name="tiny.house"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_portal_lines_make_doors_of_their_width(tmp_path):
    smap, report = import_house(write(tmp_path, tiny_house("b", PORTAL)))
    assert [(r.name, r.label) for r in smap.rooms.values()] == [("kitchen 1", "kitchen"), ("bedroom 1", "bedroom")]
    (door,) = smap.doors.values()
    assert door.rooms == (1, 2) and door.width == pytest.approx(0.9, abs=0.06) and report.portals[0].connected
    fridge, bed = smap.objects["refrigerator#1"], smap.objects["bed#1"]
    assert (fridge.room, bed.room) == (1, 2)
    assert bed.size == (2.0, 1.6, 0.6) and bed.yaw == pytest.approx(1.5708, abs=1e-3)  # long axis along y
    assert smap.provenance["doors_from"] == "portals" and smap.provenance["objects_skipped"] == {"wall": 1}


def test_no_portals_no_doors_infers_one_opening(tmp_path):
    smap, _ = import_house(write(tmp_path, tiny_house("b", "")))
    (door,) = smap.doors.values()
    assert door.source_id == "inferred opening region 0 - region 1" and door.width == pytest.approx(3.0, abs=0.1)
    assert any("inferred an opening between region 0 and region 1" in w for w in smap.warnings)
    house = read_house(write(tmp_path, tiny_house("b", "")), infer_openings=False)
    assert house.plan.portals == ()


def test_only_floor_surfaces_shape_regions(tmp_path):
    text = tiny_house("b", PORTAL).replace("S  1 1  0  F", "S  1 1  0  C")   # region 1's surface is a ceiling
    house = read_house(write(tmp_path, text))
    assert "region 1 (bedroom): no floor surface; used its bounding box" in house.plan.warnings


def test_unknown_region_code_is_a_room(tmp_path):
    house = read_house(write(tmp_path, tiny_house("Q", PORTAL)))
    assert house.plan.spaces[1].category == "room"
    assert "region 1: unknown region code 'Q', category 'room'" in house.plan.warnings


def test_bad_house_files(tmp_path):
    with pytest.raises(MapFormatError, match=r"bad.house:1: expected the 'ASCII 1.1' line"):
        read_house(write(tmp_path, "H x\n", "bad.house"))
    text = tiny_house("b", PORTAL)
    cut = text[: text.index("O  1 1 2") + 30]
    with pytest.raises(MapFormatError, match=r"cut.house:21: a O line needs at least 16 fields, got \d+ \(truncated"):
        read_house(write(tmp_path, cut, "cut.house"))
    with pytest.raises(MapFormatError, match=r"p.house:16: a P line needs at least 11 fields, got 10 \(truncated"):
        read_house(write(tmp_path, text.replace(PORTAL, " ".join(PORTAL.split()[:10]) + "\n"), "p.house"))
    with pytest.raises(MapFormatError, match=r"cat.house:21: object 1 names category 7, which no C line defines"):
        read_house(write(tmp_path, text.replace("O  1 1 2", "O  1 1 7"), "cat.house"))
    with pytest.raises(MapFormatError, match=r"num.house:4: region box must be numbers"):
        read_house(write(tmp_path, text.replace("0 0 0  2.9 3 2.5", "0 0 x  2.9 3 2.5"), "num.house"))
    with pytest.raises(MapFormatError, match=r"lev.house: no level 3 \(levels: 0\)"):
        read_house(write(tmp_path, text, "lev.house"), level=3)
    short = text[: text.index("O  2 0 0")]                   # cut at a line boundary: the H line says so
    with pytest.raises(MapFormatError,
                       match=r"^\S*short.house: H line declares 3 objects, found 2 \(truncated file\?\)$"):
        read_house(write(tmp_path, short, "short.house"))
    with pytest.raises(MapFormatError, match=r"^\S*more.house: H line declares 1 portals, found 2$"):
        read_house(write(tmp_path, text.replace(PORTAL, PORTAL * 2), "more.house"))
    with pytest.raises(MapFormatError, match=r"twice.house:5: region 0 is defined twice \(first on line 4\)$"):
        read_house(write(tmp_path, text.replace("R  1 0  0 0  b", "R  0 0  0 0  b"), "twice.house"))
    with pytest.raises(MapFormatError, match=r"nohead.house: no H \(header\) line"):
        read_house(write(tmp_path, "\n".join(ln for ln in text.splitlines() if not ln.startswith("H")), "nohead.house"))
    with pytest.raises(MapFormatError, match="house file does not exist"):
        read_house(tmp_path / "none.house")
