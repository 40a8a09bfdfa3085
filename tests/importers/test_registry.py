"""The importer registry: one result shape, the format chosen by content, options checked."""

import itertools
import json

import pytest

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml, tiny_house
from intellimove.core.errors import MapFormatError, MapValueError
from intellimove.importers.dsg import DsgReport
from intellimove.importers.floorplan import FloorplanReport
from intellimove.importers.house import HouseReport
from intellimove.importers.r2v import WallplanReport
from intellimove.importers.registry import BY_FORMAT, FLOORPLAN_FORMATS, IMPORTERS, import_any, importer_for
from intellimove.importers.result import ImportResult
from intellimove.io.dsg import symbol_value
from intellimove.pipeline import floorplan_format, import_floorplan

# A 4 m x 3 m flat at 50 px/m: bedroom | restroom with a door, a front door, a toilet.
R2V = "".join(f"{row}\t\n" for row in [
    "0\t0\t200\t0\twall\t1\t1", "200\t0\t200\t150\twall\t1\t1", "200\t150\t0\t150\twall\t1\t1",
    "0\t150\t0\t0\twall\t1\t1", "100\t0\t100\t150\twall\t1\t1", "100\t50\t100\t90\tdoor\t1\t1",
    "0\t60\t0\t100\tdoor\t2\t1", "30\t60\t70\t80\tbedroom\t1\t1", "130\t100\t170\t120\trestroom\t1\t1",
    "120\t20\t160\t40\ttoilet\t1\t1",
])


def dsg_json() -> str:
    """Four Hydra places in a row (0.5 m apart, 0.6 m from obstacles) under one kitchen."""
    places = [{"id": symbol_value("p", k), "layer": 3,
               "attributes": {"type": "PlaceNodeAttributes", "position": [0.5 * k, 0.0, 0.5], "distance": 0.6}}
              for k in range(4)]
    room = {"id": symbol_value("R", 0), "layer": 4,
            "attributes": {"type": "RoomNodeAttributes", "position": [0.75, 0.0, 0.0], "semantic_label": 1}}
    edges = [{"source": a["id"], "target": b["id"]} for a, b in itertools.pairwise(places)]
    edges += [{"source": room["id"], "target": p["id"]} for p in places]
    return json.dumps({"nodes": [*places, room], "edges": edges,
                       "metadata": {"labelspaces": {"_l4p0": [[1, "kitchen"]]}}})


CONTENTS = {
    "xml": lambda: floorplan_xml(TINY_SPACES, TINY_PORTALS),
    "r2v": lambda: R2V,
    "house": tiny_house,
    "dsg": dsg_json,
}
REPORTS = {"xml": FloorplanReport, "r2v": WallplanReport, "house": HouseReport, "dsg": DsgReport}


def write(tmp_path, fmt, name="input.dat"):
    """The tiny file of ``fmt`` under a suffix that tells nothing."""
    path = tmp_path / name
    path.write_text(CONTENTS[fmt]())
    return path


def test_every_format_has_one_importer():
    assert sorted(BY_FORMAT) == sorted(CONTENTS) and len(IMPORTERS) == len(BY_FORMAT)


@pytest.mark.parametrize("fmt", sorted(CONTENTS))
def test_the_registry_picks_each_format_by_content(tmp_path, fmt):
    path = write(tmp_path, fmt)
    assert importer_for(path).format == fmt
    if fmt in FLOORPLAN_FORMATS:
        assert floorplan_format(path) == fmt


def test_suffixes_and_the_fallback(tmp_path):
    assert importer_for(tmp_path / "none.house").format == "house"       # suffix alone, even before the file exists
    assert importer_for(tmp_path / "none.sparkdsg").format == "dsg"
    assert importer_for(tmp_path / "none.json").format == "dsg"
    assert importer_for(tmp_path / "none.xml").format == "xml"           # nothing recognised: XML's reader says why
    (tmp_path / "notes.txt").write_text("some words\n")
    assert importer_for(tmp_path / "notes.txt").format == "r2v"          # a .txt that is not XML
    # among the floor-plan formats a scene graph is not recognised: the XML reader refuses it, as it always has
    graph = write(tmp_path, "dsg", "graph.json")
    assert floorplan_format(graph) == "xml"
    with pytest.raises(MapFormatError, match="not well-formed XML"):
        import_floorplan(graph)
    with pytest.raises(MapFormatError, match=r"input.dat: not a house or r2v file"):
        importer_for(write(tmp_path, "xml"), formats=("house", "r2v"))
    with pytest.raises(MapValueError, match=r"no importer for format\(s\) 'pdf'; the formats are house, dsg, r2v, xml"):
        importer_for(graph, formats=("pdf",))


@pytest.mark.parametrize("fmt", sorted(CONTENTS))
def test_every_importer_returns_an_import_result_without_edges(tmp_path, fmt):
    path = write(tmp_path, fmt)
    result = import_any(path)
    assert isinstance(result, ImportResult) and result.format == fmt and isinstance(result.report, REPORTS[fmt])
    assert result.map.rooms and not result.map.edges
    assert result.source == str(path) and result.map.provenance["source"] == str(path)
    assert result.warnings == tuple(result.map.warnings)


def test_import_any_passes_the_options_a_format_takes(tmp_path):
    assert BY_FORMAT["r2v"].options == ("resolution", "pixels_per_metre")
    result = import_any(write(tmp_path, "r2v"), resolution=0.1, pixels_per_metre=25.0)
    assert result.map.grid.resolution == 0.1 and result.map.provenance["pixels_per_metre"] == 25.0
    assert import_any(write(tmp_path, "house"), level=0).report.level == 0


@pytest.mark.parametrize(("fmt", "option"), [("xml", "pixels_per_metre"), ("r2v", "level"), ("house", "labels"),
                                             ("dsg", "pixels_per_metre")])
def test_import_any_rejects_an_option_the_format_does_not_take(tmp_path, fmt, option):
    takes = ", ".join(BY_FORMAT[fmt].options)
    with pytest.raises(MapValueError, match=rf"input.dat: the {fmt} importer takes no option '{option}' "
                                            rf"\(it takes {takes}\)$"):
        import_any(write(tmp_path, fmt), **{option: 1})


def test_an_import_result_holds_no_graph(tmp_path):
    smap, _ = import_floorplan(write(tmp_path, "xml"))
    assert smap.edges
    with pytest.raises(MapValueError, match="importers return layers only"):
        ImportResult(smap, "f.xml", "xml", FloorplanReport(()), ())
