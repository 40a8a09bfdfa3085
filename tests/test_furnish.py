import math
from collections import Counter

from conftest import needs_floors, shared_floors
from intellimove.floorplan import rasterise_floorplan
from intellimove.io.floorplan_xml import read_floorplan_xml
from intellimove.objects.furnish import FURNISHING, categories_holding, furnish


def check_placement(smap, objects):
    for o in objects:
        row, col = smap.grid.world_to_cell(o.x, o.y)
        assert smap.grid.free[row, col], o
        assert int(smap.room_labels[row, col]) == o.room, o
        assert o.source == "synthetic" and o.label in {f.label for f in FURNISHING[smap.rooms[o.room].category]}


def test_furnishing_is_deterministic_and_on_free_cells(tiny_floor):
    smap = rasterise_floorplan(read_floorplan_xml(tiny_floor)).map
    a, b, c = furnish(smap, seed=1), furnish(smap, seed=1), furnish(smap, seed=2)
    assert a == b and a != c
    check_placement(smap, a)
    kitchen = Counter(o.label for o in a if smap.rooms[o.room].category == "kitchen")
    assert {"refrigerator", "microwave", "sink"} <= set(kitchen)
    office = Counter(o.label for o in a if smap.rooms[o.room].category == "office")
    assert office["desk"] >= 1 and office["monitor"] == office["desk"]
    ids = [o.id for o in a]
    assert len(ids) == len(set(ids)) and all("#" in i and " " not in i for i in ids)


def test_monitors_stand_on_desks_and_chairs_at_them(tiny_floor):
    objects = furnish(rasterise_floorplan(read_floorplan_xml(tiny_floor)).map)
    desks = [o for o in objects if o.label == "desk"]
    assert desks and {(o.x, o.y) for o in objects if o.label == "monitor"} == {(d.x, d.y) for d in desks}
    chairs = [o for o in objects if o.label == "office chair"]
    assert len(chairs) == len(desks)
    assert all(min(math.dist((c.x, c.y), (d.x, d.y)) for d in desks) < 1.0 for c in chairs)


def test_categories_holding():
    assert set(categories_holding("microwave")) == {"kitchen"}
    assert "bathroom" in categories_holding("toilet")


@needs_floors
def test_furniture_on_every_shared_floor_stays_in_its_room():
    for path in shared_floors()[::6]:
        smap = rasterise_floorplan(read_floorplan_xml(path)).map
        objects = furnish(smap, seed=0)
        assert objects, path.name
        check_placement(smap, objects)
