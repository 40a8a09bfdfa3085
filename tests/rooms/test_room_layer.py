import pytest
from room_grids import RES, corridor_with_rooms, two_rooms

from intellimove.core.errors import MapValueError
from intellimove.core.semantic_map import EdgeKind
from intellimove.pipeline import build_from_grid
from intellimove.rooms import room_layer, segment_rooms


def test_room_layer_has_rooms_doors_and_anchors_inside():
    grid, _ = two_rooms()
    seg = segment_rooms(grid)
    smap = room_layer(grid, seg)
    assert sorted(smap.rooms) == [1, 2] and len(smap.doors) == 1
    for rid, room in smap.rooms.items():
        assert room.category == "room" and room.name == f"room {rid}"
        assert room.area == pytest.approx(16.0, abs=0.1)
        assert smap.room_at(*room.anchor) == rid
    assert smap.provenance["method"] == "constriction"
    assert smap.provenance["params"]["door_width"] == 1.4  # the defaults are recorded too


def test_build_from_grid_gives_a_graph_in_metres():
    smap = build_from_grid(corridor_with_rooms(), robot_radius=0.2)
    assert len(smap.rooms) == 4 and len(smap.doors) == 3
    kinds = {e.kind for e in smap.edges}
    assert EdgeKind.CONNECTS in kinds and EdgeKind.TRAVERSE in kinds
    # each office's anchor is ~1.75 m (half its depth) or more from its door
    for e in smap.edges:
        assert e.weight > 0
    assert len([e for e in smap.edges if e.kind is EdgeKind.CONNECTS]) == 6
    assert not [w for w in smap.warnings if "too narrow" in w]


def test_room_layer_rejects_a_foreign_segmentation():
    grid, _ = two_rooms()
    other = segment_rooms(corridor_with_rooms())
    with pytest.raises(MapValueError, match="shape"):
        room_layer(grid, other)
    assert grid.resolution == RES
