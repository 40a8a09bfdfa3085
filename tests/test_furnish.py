import math
from collections import Counter

from conftest import needs_floors, shared_floors
from intellimove.importers.floorplan import rasterise_floorplan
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


def _floor_objects_keep_their_gap(smap, objects):
    """Floor objects (all but ``on X``) keep GAP between footprints, except a chair and its desk."""
    from intellimove.objects.furnish import GAP

    spec = {(cat, f.label): f for cat, items in FURNISHING.items() for f in items}
    floor = [(o, spec[(smap.rooms[o.room].category, o.label)]) for o in objects]
    floor = [(o, f) for o, f in floor if not f.placement.startswith("on ")]
    tol = 1.5 * smap.grid.resolution  # positions are cell centres; checks are made in cells
    for i, (a, fa) in enumerate(floor):
        for b, fb in floor[i + 1:]:
            if a.room != b.room:
                continue
            d = math.dist((a.x, a.y), (b.x, b.y))
            ra, rb = max(fa.size[:2]) / 2, max(fb.size[:2]) / 2
            host_pair = fa.placement == f"at {b.label}" or fb.placement == f"at {a.label}"
            if host_pair and abs(d - (fa.size[1] + fb.size[1]) / 2 - 0.1) < 0.05:
                continue  # a chair in front of its own desk
            assert d >= ra + rb + GAP - tol, (a, b, d)


def test_chairs_at_desks_keep_clear_of_other_furniture(tiny_floor):
    smap = rasterise_floorplan(read_floorplan_xml(tiny_floor)).map
    for seed in range(4):
        _floor_objects_keep_their_gap(smap, furnish(smap, seed=seed))


@needs_floors
def test_no_two_floor_objects_overlap_on_shared_floors():
    for path in shared_floors()[1::12]:
        smap = rasterise_floorplan(read_floorplan_xml(path)).map
        _floor_objects_keep_their_gap(smap, furnish(smap, seed=0))
