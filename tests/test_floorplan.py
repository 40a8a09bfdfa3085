import cv2
import numpy as np
import pytest

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml, needs_floors, shared_floors
from intellimove.core.errors import MapFormatError
from intellimove.core.semantic_map import DoorKind
from intellimove.core.vocabulary import VOCABULARY
from intellimove.importers.floorplan import rasterise_floorplan
from intellimove.io.floorplan_xml import read_floorplan_xml


def free_components(smap, rooms):
    """8-connected pieces of free cells restricted to ``rooms``."""
    mask = smap.grid.free & np.isin(smap.room_labels, list(rooms))
    return cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)[1]


def room_adjacency(smap):
    """Pairs of rooms whose free cells touch (8-neighbours)."""
    lab = smap.room_labels.astype(np.int64)
    free = smap.grid.free
    pairs = set()
    for a_sl, b_sl in [((slice(None), slice(None, -1)), (slice(None), slice(1, None))),
                       ((slice(None, -1), slice(None)), (slice(1, None), slice(None))),
                       ((slice(None, -1), slice(None, -1)), (slice(1, None), slice(1, None))),
                       ((slice(None, -1), slice(1, None)), (slice(1, None), slice(None, -1)))]:
        a, b = lab[a_sl], lab[b_sl]
        m = free[a_sl] & free[b_sl] & (a != b) & (a > 0) & (b > 0)
        pairs |= {(int(min(x, y)), int(max(x, y))) for x, y in zip(a[m], b[m], strict=True)}
    return pairs


def test_parse_scale_and_frame(tiny_floor):
    plan = read_floorplan_xml(tiny_floor)
    assert plan.metres_per_source_unit == pytest.approx(0.09)
    office = plan.spaces[0]
    # image y down -> map y up; the plan's lower-left corner at (0, 0)
    assert office.polygon[0] == pytest.approx((0.0, 60 * 0.09))
    assert plan.portals[0].point == pytest.approx((50 * 0.09, 45 * 0.09))
    assert [p.implicit for p in plan.portals] == [False, True]


def test_rasterised_tiny_floor(tiny_floor):
    result = rasterise_floorplan(read_floorplan_xml(tiny_floor), resolution=0.05)
    smap = result.map
    assert [r.category for r in smap.rooms.values()] == ["office", "corridor", "corridor", "kitchen"]
    assert [r.name for r in smap.rooms.values()] == ["office 1", "corridor 1", "corridor 2", "kitchen 1"]
    assert smap.rooms[1].label == "OFFICE"
    assert smap.rooms[1].area == pytest.approx(4.5 * 2.7, rel=0.03)
    # the door: 0.9 m gap in the office/corridor wall at x = 4.5 m
    door, cut = smap.doors[1], smap.doors[2]
    assert door.rooms == (1, 2) and door.kind is DoorKind.DOOR
    assert door.width == pytest.approx(0.9, abs=0.06)
    assert door.center[0] == pytest.approx(4.5, abs=0.05) and door.center[1] == pytest.approx(4.05, abs=0.05)
    # the cut opens the whole shared corridor wall (2.7 m minus the corners)
    assert cut.rooms == (2, 3) and cut.kind is DoorKind.OPENING and cut.width > 2.3
    assert [p.connected for p in result.report.portals] == [True, True]
    assert result.report.connected_fraction == 1.0
    # rooms joined only where a portal joins them: the kitchen stays walled off
    assert room_adjacency(smap) == {(1, 2), (2, 3)}
    comp = free_components(smap, [1, 2, 3, 4])
    ids = {rid: set(np.unique(comp[(smap.room_labels == rid) & smap.grid.free]).tolist()) for rid in (1, 2, 3, 4)}
    assert ids[1] == ids[2] == ids[3] and ids[4].isdisjoint(ids[1])
    # walls lie on the polygon edges and the outside is unknown
    assert smap.grid.unknown[0, 0] and smap.grid.occupied[smap.grid.world_to_cell(2.0, 5.39)]


def test_portal_with_missing_segment_is_placed_on_the_shared_wall(tmp_path):
    path = tmp_path / "f.xml"
    path.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS, missing_segments=("p_door",)))
    plan = read_floorplan_xml(path)
    assert plan.portals[0].point is None
    assert any("linesegment is missing" in w for w in plan.warnings)
    result = rasterise_floorplan(plan)
    assert result.report.portals[0].connected and result.map.doors[1].rooms == (1, 2)


def test_gap_between_polygons_is_bridged(tmp_path):
    spaces = [("a", "OFFICE", [(0, 0), (40, 0), (40, 30), (0, 30)]),
              ("b", "OFFICE", [(42, 0), (80, 0), (80, 30), (42, 30)])]  # 0.18 m apart
    path = tmp_path / "f.xml"
    path.write_text(floorplan_xml(spaces, [("p", "a", "b", (41, 15), "EXPLICIT")]))
    result = rasterise_floorplan(read_floorplan_xml(path))
    assert result.report.portals[0].method == "bridge" and result.report.portals[0].connected


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("<building><floor/>", "not well-formed XML"),
        ("<house/>", "root element must be <building>"),
        (floorplan_xml(TINY_SPACES, TINY_PORTALS, scale=None), "<scale> is missing"),
        (floorplan_xml(TINY_SPACES, TINY_PORTALS, scale="<scale><represented_distance><value>0</value>"
                       "<um>pixel</um></represented_distance><real_distance><value>90</value><um>cm</um>"
                       "</real_distance></scale>"), "<scale> values must be > 0"),
        (floorplan_xml(TINY_SPACES, TINY_PORTALS, scale="<scale><represented_distance><value>ten</value>"
                       "<um>pixel</um></represented_distance><real_distance><value>90</value><um>cm</um>"
                       "</real_distance></scale>"), "needs numeric"),
        (floorplan_xml(TINY_SPACES, [("p", "s_office", "s_ghost", (50, 15), "EXPLICIT")]),
         "portal p .* targets space s_ghost, which does not exist"),
        (floorplan_xml([("a", "OFFICE", [(0, 0), (10, 0), (10, "x")])], []), "needs numeric x and y"),
        (floorplan_xml([], []), "no <floor>/<spaces>/<space> elements"),
    ],
)
def test_bad_floorplans_name_file_and_field(tmp_path, text, match):
    path = tmp_path / "bad.xml"
    path.write_text(text)
    with pytest.raises(MapFormatError, match=match) as info:
        read_floorplan_xml(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(MapFormatError, match="floor-plan file does not exist"):
        read_floorplan_xml(tmp_path / "none.xml")


def test_degenerate_space_is_skipped_with_a_warning(tmp_path):
    spaces = [*TINY_SPACES, ("dot", "CLOSET", [(5, 5)])]
    path = tmp_path / "f.xml"
    path.write_text(floorplan_xml(spaces, TINY_PORTALS))
    plan = read_floorplan_xml(path)
    assert len(plan.spaces) == 4 and any("degenerate polygon" in w for w in plan.warnings)


@needs_floors
def test_every_shared_floor_imports_with_connected_portals():
    total = connected = 0
    for path in shared_floors():
        result = rasterise_floorplan(read_floorplan_xml(path))
        smap = result.map
        assert smap.rooms, path.name
        assert {r.category for r in smap.rooms.values()} <= set(VOCABULARY)
        assert all(r.label for r in smap.rooms.values())
        total += len(result.report.portals)
        connected += sum(p.connected for p in result.report.portals)
        # no two rooms touch unless a portal joins them
        portal_pairs = {tuple(sorted(p.rooms)) for p in result.report.portals}
        assert room_adjacency(smap) <= portal_pairs, path.name
        # every door stands on a free cell and joins rooms that exist
        for d in smap.doors.values():
            assert smap.grid.free[smap.grid.world_to_cell(*d.center)], (path.name, d)
    assert total > 2000
    assert connected / total >= 0.99, f"{connected}/{total} portals connect their rooms"
