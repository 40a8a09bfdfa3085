"""The pipeline functions the verbs print: the connectivity ``info`` shows, ``rank-rooms``' ranking."""

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml
from intellimove.pipeline import import_floorplan, rank_room_names
from intellimove.places.rankers import PriorsRanker


def test_describe_map_counts_connected_parts_and_isolated_rooms(tmp_path):
    (tmp_path / "tiny.xml").write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    smap, _ = import_floorplan(tmp_path / "tiny.xml")
    info = smap.describe()
    assert info["connectivity"] == {"room_pairs_with_doors": 2, "components": 2, "largest_component_rooms": 3,
                                    "isolated_rooms": ["kitchen 1"]}
    assert info["rooms"] == 4 and info["warnings"] == smap.warnings and info["provenance"] == smap.provenance


def test_rank_room_names_keeps_the_names_given():
    ranked = rank_room_names(PriorsRanker(), "toilet", ["Kitchen", "bathroom", "Living Room"])
    assert ranked[0][0] == "bathroom" and {n for n, _ in ranked} == {"Kitchen", "bathroom", "Living Room"}
    assert [s for _, s in ranked] == sorted((s for _, s in ranked), reverse=True)
